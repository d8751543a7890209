//! The layer rule, where the compiler cannot see it. The pure core is its
//! own crate (`crates/mavswarm-core`): that it imports nothing from the
//! edges is a compiler fact (it does not depend on them), and which
//! crates it may use is its `Cargo.toml`, checked here against a short
//! list. What is left to check on the source, whole files: the core holds
//! no MAVLink scaling constants and names no I/O of the standard library,
//! and no two top-level modules of either crate import each other.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The crates the core may depend on: maths, serde's derives, seeded
/// generators, rayon, error types. `serde-content` is serde's data model
/// as a value, the neutral tree the params' name table walks
/// (`params/table.rs`; it parses no text, and no file format is in the
/// core: not `serde_json`, not `toml`).
const CORE_DEPENDENCIES: &[&str] = &[
    "nalgebra",
    "serde",
    "serde_content",
    "rayon",
    "thiserror",
    "rand",
    "rand_chacha",
    "rand_distr",
    "multiversion",
    "fnv",
];
/// The standard library's I/O, clock and process: never in the core.
const CORE_STD_DENIED: &[&str] = &[
    "std::fs",
    "std::net",
    "std::io::stdin",
    "std::env",
    "std::process",
    "Instant::now",
    "SystemTime",
    "thread::sleep",
];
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

/// The code of a file (the whole file, its tests too) without comments
/// and string literals' contents.
fn code_of(text: &str) -> String {
    text.lines()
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

struct Source {
    module: String,
    file: PathBuf,
    code: String,
}

/// The sources of the edge crate (`src`) or of the core
/// (`crates/mavswarm-core/src`).
fn sources(core: bool) -> Vec<Source> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let src = if core {
        root.join("crates/mavswarm-core/src")
    } else {
        root.join("src")
    };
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
fn the_core_crate_depends_only_on_its_listed_crates() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/mavswarm-core/Cargo.toml");
    let manifest: toml::Table = std::fs::read_to_string(&path)
        .expect("read the core's Cargo.toml")
        .parse()
        .expect("the core's Cargo.toml parses");
    let deps = manifest
        .get("dependencies")
        .and_then(toml::Value::as_table)
        .expect("[dependencies]");
    let bad: Vec<&String> = deps
        .keys()
        .filter(|d| !CORE_DEPENDENCIES.contains(&d.replace('-', "_").as_str()))
        .collect();
    assert!(
        bad.is_empty(),
        "the core depends on {bad:?}: its crates are {CORE_DEPENDENCIES:?} (I/O, protocols \
         and file formats belong in the mavswarm crate)"
    );
    for table in ["target", "build-dependencies"] {
        assert!(
            manifest.get(table).is_none(),
            "the core's Cargo.toml has [{table}]"
        );
    }
}

#[test]
fn the_core_names_no_io_of_the_standard_library() {
    let mut bad = Vec::new();
    for s in sources(true) {
        for name in CORE_STD_DENIED {
            if s.code.contains(name) {
                bad.push(format!("{}: {name}", s.file.display()));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "I/O or the clock in the core (they belong at the edge):\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_core_holds_no_mavlink_scaling() {
    let mut bad = Vec::new();
    for s in &sources(true) {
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
    for core in [true, false] {
        import_cycles(&sources(core));
    }
}

/// `code` without its `#[cfg(test)] mod … { … }` blocks (found by brace
/// matching, wherever they are): a unit test may reach any module of its
/// crate without making a cycle of the code itself.
fn without_test_modules(code: &str) -> String {
    let mut out = String::new();
    let mut rest = code;
    while let Some(i) = rest.find("#[cfg(test)]") {
        let after = &rest[i + "#[cfg(test)]".len()..];
        let is_mod = after.trim_start().starts_with("mod ");
        let open = after.find('{');
        match (is_mod, open) {
            (true, Some(o)) => {
                out.push_str(&rest[..i]);
                let mut depth = 0usize;
                let mut end = after.len();
                for (k, c) in after[o..].char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = o + k + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                rest = &after[end..];
            }
            _ => {
                out.push_str(&rest[..i + "#[cfg(test)]".len()]);
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// The files of unit-test modules declared out of line (`#[cfg(test)]
/// mod tests;` in `a/b.rs` or `a/b/mod.rs` is `a/b/tests.rs` or
/// `a/b/tests/mod.rs`): test code, as the inline test modules that
/// [`without_test_modules`] drops.
fn test_module_files(all: &[Source]) -> BTreeSet<PathBuf> {
    let mut out = BTreeSet::new();
    for s in all {
        let dir = match s.file.file_stem().and_then(|f| f.to_str()) {
            Some("mod" | "lib" | "main") => s.file.parent().map(Path::to_path_buf),
            Some(stem) => s.file.parent().map(|p| p.join(stem)),
            None => None,
        };
        let Some(dir) = dir else { continue };
        let mut rest = s.code.as_str();
        while let Some(i) = rest.find("#[cfg(test)]") {
            rest = &rest[i + "#[cfg(test)]".len()..];
            let decl = rest.trim_start();
            let Some(name) = decl
                .strip_prefix("mod ")
                .and_then(|d| d.split_once(';'))
                .map(|(n, _)| n.trim())
            else {
                continue;
            };
            if name.chars().all(|c| c.is_alphanumeric() || c == '_') {
                out.insert(dir.join(format!("{name}.rs")));
                out.insert(dir.join(name).join("mod.rs"));
            }
        }
    }
    out
}

/// Fails on a cycle among the top-level modules of one crate (their code
/// outside unit-test modules, inline or in their own files).
fn import_cycles(all: &[Source]) {
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let modules: BTreeSet<String> = all.iter().map(|s| s.module.clone()).collect();
    let test_files = test_module_files(all);
    for s in all {
        let deps = graph.entry(s.module.clone()).or_default();
        if test_files.contains(&s.file) {
            continue;
        }
        for m in crate_refs(&without_test_modules(&s.code)) {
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
    assert_eq!(refs, ["config", "link", "scenario", "sim"]);
    let code = code_of(
        "use crate::a::X;\n#[cfg(test)]\nmod tests {\n    use crate::b;\n    fn f() { g(); }\n}\n\
         fn h() -> u8 { crate::c::k() }",
    );
    let refs: Vec<String> = crate_refs(&without_test_modules(&code))
        .into_iter()
        .collect();
    assert_eq!(refs, ["a", "c"]);
}

/// The line (1-based) of every `match` in `code` that has an arm naming a
/// kind's variant and a wildcard arm (`_` or `_ if …`): the
/// silent default a new kind would fall into instead of a compile error.
fn wildcard_kind_matches(code: &str) -> Vec<usize> {
    kind_matches(code).1
}

/// True when an arm's pattern names a kind's variant: of `VehicleKind`,
/// or of an enum keyed by kind (`VehicleParams`, …).
fn names_a_kind(pattern: &str) -> bool {
    ["::Multirotor", "::FixedWing", "::Rover", "::Boat"]
        .iter()
        .any(|v| {
            pattern.match_indices(v).any(|(i, _)| {
                !pattern[i + v.len()..]
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_alphanumeric() || c == '_')
            })
        })
}

/// How many `match`es in `code` have an arm naming a kind's variant
/// ([`names_a_kind`]), and the lines of those with a wildcard arm.
fn kind_matches(code: &str) -> (usize, Vec<usize>) {
    let mut seen = 0;
    let b = code.as_bytes();
    let mut found = Vec::new();
    let is_ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut i = 0;
    while let Some(k) = code[i..].find("match") {
        let at = i + k;
        i = at + 5;
        if (at > 0 && is_ident(b[at - 1])) || b.get(at + 5).is_some_and(|&c| is_ident(c)) {
            continue;
        }
        let Some(j) = match_body(b, at) else {
            continue;
        };
        let patterns = arm_patterns(b, j);
        let names_kind = patterns.iter().any(|p| names_a_kind(p));
        let wildcard = patterns.iter().any(|p| p == "_" || p.starts_with("_ if"));
        seen += usize::from(names_kind);
        if names_kind && wildcard {
            found.push(code[..at].matches('\n').count() + 1);
        }
    }
    (seen, found)
}

/// Where the body of the `match` at `at` opens: the first `{` outside
/// brackets after the scrutinee (None for a `match` that is not one).
fn match_body(b: &[u8], at: usize) -> Option<usize> {
    let mut j = at + 5;
    let mut depth = 0i32;
    while j < b.len() && !(depth == 0 && b[j] == b'{') {
        match b[j] {
            b'(' | b'[' => depth += 1,
            b')' | b']' => depth -= 1,
            b';' if depth == 0 => break,
            _ => {}
        }
        j += 1;
    }
    (j < b.len() && b[j] == b'{').then_some(j)
}

/// The arm patterns of the `match` body that opens at `j`.
fn arm_patterns(b: &[u8], j: usize) -> Vec<String> {
    let mut patterns = Vec::new();
    let mut pat = String::new();
    let (mut in_pattern, mut block_arm, mut depth) = (true, false, 0i32);
    let mut p = j + 1;
    while p < b.len() {
        let c = b[p];
        if in_pattern {
            if depth == 0 && c == b'=' && b.get(p + 1) == Some(&b'>') {
                patterns.push(pat.trim().to_string());
                pat.clear();
                in_pattern = false;
                p += 2;
                while p < b.len() && b[p].is_ascii_whitespace() {
                    p += 1;
                }
                block_arm = b.get(p) == Some(&b'{');
                continue;
            }
            match c {
                b'(' | b'[' | b'{' => depth += 1,
                b')' | b']' => depth -= 1,
                b'}' if depth == 0 => break,
                b'}' => depth -= 1,
                _ => {}
            }
            pat.push(c as char);
        } else {
            match c {
                b'(' | b'[' | b'{' => depth += 1,
                b')' | b']' => depth -= 1,
                b'}' if depth == 0 => break,
                b'}' => {
                    depth -= 1;
                    if depth == 0 && block_arm {
                        in_pattern = true;
                        // An optional comma after the block.
                        let mut q = p + 1;
                        while q < b.len() && b[q].is_ascii_whitespace() {
                            q += 1;
                        }
                        if b.get(q) == Some(&b',') {
                            p = q;
                        }
                    }
                }
                b',' if depth == 0 => in_pattern = true,
                _ => {}
            }
        }
        p += 1;
    }
    patterns
}

#[test]
fn no_match_over_kinds_has_a_wildcard_arm() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["src", "crates/mavswarm-core/src", "crates/mavswarm-py/src"] {
        rust_files(&root.join(dir), &mut files);
    }
    files.sort();
    let (mut bad, mut seen) = (Vec::new(), 0);
    for f in &files {
        let code = code_of(&std::fs::read_to_string(f).expect("read"));
        let (n, lines) = kind_matches(&code);
        seen += n;
        for line in lines {
            bad.push(format!(
                "{}:{line}",
                f.strip_prefix(root).unwrap_or(f).display()
            ));
        }
    }
    // The kind seam's matches are there to be checked (vehicle/kind.rs,
    // flavor.rs, params, the CLI…).
    assert!(
        seen >= 20,
        "only {seen} matches over VehicleKind found: the scan is broken"
    );
    assert!(
        bad.is_empty(),
        "a match over VehicleKind with a `_` arm (a new kind would get this default silently; \
         name every kind, docs/adding_a_vehicle_kind.md): {bad:?}"
    );
}

#[test]
fn the_wildcard_check_sees_a_default_over_kinds() {
    let bad = "fn f(k: VehicleKind) -> u8 {\n    match k {\n        VehicleKind::Rover => { 1 }\n        \
               VehicleKind::Boat => 2,\n        _ => 3,\n    }\n}\n";
    assert_eq!(wildcard_kind_matches(bad), vec![2]);
    let guarded = "fn f(k: VehicleKind) { match (k, x) { (VehicleKind::Rover, _) => a(), _ if x => b(), (_, _) => c() } }";
    assert_eq!(wildcard_kind_matches(guarded), vec![1]);
    let good = "fn f(k: VehicleKind) -> u8 {\n    match k {\n        VehicleKind::Rover | VehicleKind::Boat => 1,\n        \
                VehicleKind::Multirotor => match m { Mode::A => 0, _ => 1 },\n        VehicleKind::FixedWing => 2,\n    }\n}\n";
    assert_eq!(wildcard_kind_matches(good), Vec::<usize>::new());
    let other = "fn g(m: Mode) { match m { Mode::A => {} _ => {} } }";
    assert_eq!(wildcard_kind_matches(other), Vec::<usize>::new());
}
