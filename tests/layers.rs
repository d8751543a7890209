//! The layer rule, checked on the source: the pure core (`model`, `control`,
//! `vehicle`, `env`, `world`, `math`, `params`) imports nothing from the
//! edges (`link`, `sim`, `scenario`, `config`, `airframe`, `http`, `cli`,
//! `mission_file`, `record`) nor any I/O or protocol crate, parses no file
//! format (GeoJSON and height maps are parsed in `scenario`), holds no
//! MAVLink scaling constants, and no two top-level modules import each
//! other, directly or through others.
//!
//! Unit-test modules (`#[cfg(test)]`, at the end of a file) are left out:
//! like a crate's dev-dependencies, they may load a params file to test
//! the core with it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const CORE: &[&str] = &[
    "model", "control", "vehicle", "env", "world", "math", "params",
];
const EDGE: &[&str] = &[
    "link",
    "sim",
    "scenario",
    "config",
    "airframe",
    "http",
    "cli",
    "mission_file",
    "record",
];
const EDGE_CRATES: &[&str] = &[
    "toml",
    "mavlink",
    "tokio",
    "axum",
    "hyper",
    "clap",
    "indicatif",
];
/// Crates that parse file formats: their parsers live at the edge
/// (`scenario::geojson`, `scenario::heightmap`, `config`), which hands the
/// core plain data.
const FORMAT_CRATES: &[&str] = &["serde_json"];
/// Core files allowed a format crate: `params/table.rs` walks the params
/// as a `serde_json::Value` tree (no text is parsed there).
const FORMAT_EXCEPTIONS: &[&str] = &["params/table.rs"];
/// MAVLink's encodings, which belong in `link`: degE7 scaling (a factor
/// next to `*` or `/`) and the force-disarm magic number (anywhere).
const WIRE_FACTORS: &[&str] = &["1e7", "1.0e7", "10_000_000", "1e-7", "1.0e-7"];
const WIRE_MAGIC: &[&str] = &["21196"];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("read src") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a file belongs to (`src/vehicle/agent.rs` →
/// `vehicle`, `src/world.rs` → `world`); None for the crate roots.
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).expect("under src");
    let first = rel.components().next()?.as_os_str().to_str()?.to_string();
    let name = first.strip_suffix(".rs").unwrap_or(&first).to_string();
    (!matches!(name.as_str(), "lib" | "main" | "bin")).then_some(name)
}

/// The code of a file without comments, string literals' contents, and
/// the unit-test module at its end.
fn code_of(text: &str) -> String {
    let body = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => text,
    };
    body.lines()
        .map(|line| {
            let code = match line.find("//") {
                Some(i) => &line[..i],
                None => line,
            };
            // Drop the contents of string literals (messages may name
            // modules or numbers).
            let mut out = String::new();
            let mut in_str = false;
            let mut prev = ' ';
            for c in code.chars() {
                if c == '"' && prev != '\\' {
                    in_str = !in_str;
                    out.push(c);
                } else if !in_str {
                    out.push(c);
                }
                prev = c;
            }
            out
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The top-level modules `code` names through `crate::`.
fn crate_refs(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    for (i, _) in code.match_indices("crate::") {
        let rest = code[i + "crate::".len()..].trim_start();
        if let Some(group) = rest.strip_prefix('{') {
            // `use crate::{a::X, b}`: the first segment of each entry at
            // depth one.
            let mut depth = 0;
            let mut start = true;
            for (j, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => start = true,
                    c if start && !c.is_whitespace() => {
                        out.insert(ident(&group[j..]));
                        start = false;
                    }
                    _ => {}
                }
            }
        } else {
            out.insert(ident(rest));
        }
    }
    out.retain(|m| !m.is_empty());
    out
}

/// External crates `code` names (`toml::`, `use mavlink`).
fn crate_uses<'a>(code: &str, crates: &[&'a str]) -> Vec<&'a str> {
    let ident_char = |c: char| c.is_alphanumeric() || c == '_';
    crates
        .iter()
        .copied()
        .filter(|name| {
            code.match_indices(&format!("{name}::")).any(|(i, _)| {
                let before = code[..i].chars().next_back();
                // `crate::toml_x::` or `my_toml::` are not the crate.
                !before.is_some_and(|c| ident_char(c) || c == ':')
            })
        })
        .collect()
}

struct Source {
    module: String,
    file: PathBuf,
    code: String,
}

fn sources() -> Vec<Source> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    files
        .into_iter()
        .filter_map(|file| {
            let module = module_of(&src, &file)?;
            let code = code_of(&std::fs::read_to_string(&file).expect("read"));
            Some(Source { module, file, code })
        })
        .collect()
}

#[test]
fn the_core_imports_no_edge_module_and_no_io_or_protocol_crate() {
    let mut bad = Vec::new();
    for s in sources()
        .iter()
        .filter(|s| CORE.contains(&s.module.as_str()))
    {
        for m in crate_refs(&s.code) {
            if EDGE.contains(&m.as_str()) {
                bad.push(format!("{}: imports crate::{m}", s.file.display()));
            }
        }
        for c in crate_uses(&s.code, EDGE_CRATES) {
            bad.push(format!("{}: uses the {c} crate", s.file.display()));
        }
    }
    assert!(
        bad.is_empty(),
        "the core reaches its edges:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_core_parses_no_file_format() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut bad = Vec::new();
    for s in sources()
        .iter()
        .filter(|s| CORE.contains(&s.module.as_str()))
    {
        let rel = s.file.strip_prefix(&src).expect("under src");
        if FORMAT_EXCEPTIONS.iter().any(|e| rel == Path::new(e)) {
            continue;
        }
        for c in crate_uses(&s.code, FORMAT_CRATES) {
            bad.push(format!("{}: uses the {c} crate", s.file.display()));
        }
    }
    assert!(
        bad.is_empty(),
        "the core parses a file format (parse it at the edge):\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_core_holds_no_mavlink_scaling() {
    let mut bad = Vec::new();
    for s in sources()
        .iter()
        .filter(|s| CORE.contains(&s.module.as_str()))
    {
        let ident_char = |c: char| c.is_alphanumeric() || c == '_' || c == '.';
        let found = |lit: &str, factor: bool| {
            s.code.match_indices(lit).any(|(i, _)| {
                let before = s.code[..i].trim_end().chars().next_back();
                let after = s.code[i + lit.len()..].trim_start().chars().next();
                let whole = !s.code[..i].chars().next_back().is_some_and(ident_char)
                    && !s.code[i + lit.len()..]
                        .chars()
                        .next()
                        .is_some_and(ident_char);
                let op = |c: Option<char>| matches!(c, Some('*' | '/'));
                whole && (!factor || op(before) || op(after))
            })
        };
        for (lits, factor) in [(WIRE_FACTORS, true), (WIRE_MAGIC, false)] {
            for lit in lits {
                if found(lit, factor) {
                    bad.push(format!("{}: {lit}", s.file.display()));
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "MAVLink encodings in the core (decode them in src/link):\n{}",
        bad.join("\n")
    );
}

#[test]
fn no_two_top_level_modules_import_each_other() {
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let all = sources();
    let modules: BTreeSet<String> = all.iter().map(|s| s.module.clone()).collect();
    for s in &all {
        let deps = graph.entry(s.module.clone()).or_default();
        for m in crate_refs(&s.code) {
            if m != s.module && modules.contains(&m) {
                deps.insert(m);
            }
        }
    }
    // Every cycle shows up as a back edge of a depth-first search.
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
        cycles: &mut Vec<String>,
    ) {
        if let Some(i) = path.iter().position(|p| p == m) {
            let mut c = path[i..].to_vec();
            c.push(m.to_string());
            cycles.push(c.join(" → "));
            return;
        }
        if !done.insert(m.to_string()) {
            return;
        }
        path.push(m.to_string());
        for d in graph.get(m).into_iter().flatten() {
            visit(d, graph, path, done, cycles);
        }
        path.pop();
    }
    let mut cycles = Vec::new();
    let mut done = BTreeSet::new();
    for m in graph.keys() {
        visit(m, &graph, &mut Vec::new(), &mut done, &mut cycles);
    }
    assert!(
        cycles.is_empty(),
        "import cycles between top-level modules:\n{}",
        cycles.join("\n")
    );
}

#[test]
fn the_checker_sees_imports_in_all_their_forms() {
    let code = code_of(
        "use crate::{link::Flavor, sim::{a, b}};\nlet x = crate::scenario::f();\n\
         // crate::http in a comment\nlet s = \"crate::cli\";\n#[cfg(test)]\nuse crate::config;",
    );
    let refs: Vec<String> = crate_refs(&code).into_iter().collect();
    assert_eq!(refs, ["link", "scenario", "sim"]);
    assert_eq!(
        crate_uses("let v: toml::Value; use mavlink;", EDGE_CRATES),
        ["toml"]
    );
    assert_eq!(crate_uses("use mavlink::common;", EDGE_CRATES), ["mavlink"]);
}
