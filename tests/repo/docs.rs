//! The documentation cannot drift from the code:
//! - `docs/scenario-keys.md` is generated from the serde structs the
//!   scenario parser reads (every field with its doc comment: unit,
//!   default, range); a key the parser accepts but the file lacks fails
//!   here. Regenerate with `MAVSWARM_UPDATE_DOCS=1 cargo test --release
//!   --test repo docs::`.
//! - every scenario key is also named in the hand-written scenario docs
//!   (README, `src/scenario/mod.rs` key table, docs/*.md) or the generated
//!   table;
//! - `docs/mavlink.md` names every stream of `STREAMS` with its rates, and
//!   `docs/control.md` every route of `src/http/mod.rs`;
//! - `docs/README.md` links every page and README.md links it;
//! - `docs/parameters.md` names every parameter and params key of every
//!   built-in airframe (`mavswarm params NAME`).

use std::path::Path;

/// The files holding the scenario's serde structs, in table order.
const SOURCES: &[&str] = &[
    "src/scenario/sections.rs",
    "src/scenario/geometry.rs",
    "src/scenario/script.rs",
    "src/scenario/faults.rs",
    "crates/mavswarm-core/src/env/mod.rs",
    "crates/mavswarm-core/src/env/wind/mod.rs",
    "crates/mavswarm-core/src/env/turbulence.rs",
    "crates/mavswarm-core/src/env/atmosphere.rs",
];

/// Where each struct sits in a scenario file.
const SECTIONS: &[(&str, &str)] = &[
    ("ScenarioFile", "top level (sections)"),
    ("SimSection", "[sim]"),
    ("HomeSection", "[home]"),
    ("SpawnSection", "[spawn]"),
    ("LinkSection", "[link]"),
    ("SigningSection", "[link.signing]"),
    ("VehicleSigningSection", "[[link.signing.vehicle]]"),
    ("WaterSection", "[water]"),
    ("WaterAreaSection", "[[water.area]]"),
    ("RecordSection", "[record]"),
    ("FenceSection", "[[fence]]"),
    ("FenceCircleSection", "[[fence]] circle = { … }"),
    ("FenceLimitsSection", "[fence_limits]"),
    ("FleetEntry", "[[fleet]]"),
    ("BatterySection", "[battery]"),
    ("TerrainSection", "[terrain]"),
    ("ObstacleSection", "[[obstacle]] (by type)"),
    ("ScriptItem", "[[script]]"),
    ("FaultSection", "[[fault]]"),
    ("CollisionConfig", "[collisions]"),
    ("WindConfig", "[env]"),
    ("WindChange", "[[env.schedule]]"),
    ("DiscreteGust", "[[env.gusts]]"),
    ("TurbulenceConfig", "[env.turbulence]"),
    ("Atmosphere", "[atmosphere]"),
];

/// One key: struct, variant (for tagged enums), TOML name, doc text.
struct Key {
    owner: String,
    variant: Option<String>,
    name: String,
    doc: String,
    file: &'static str,
}

fn snake(s: &str) -> String {
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if c.is_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.extend(c.to_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

fn attr_value(line: &str, key: &str) -> Option<String> {
    let i = line.find(&format!("{key} = \""))? + key.len() + 4;
    let rest = &line[i..];
    Some(rest[..rest.find('"')?].to_string())
}

/// Every field of every `Deserialize` struct (and struct variant of a
/// `Deserialize` enum) in `file`.
fn keys_of(file: &'static str) -> Vec<Key> {
    let text = std::fs::read_to_string(file).expect("source");
    let text = text.split("\n#[cfg(test)]").next().unwrap_or("");
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i].trim();
        if !(l.starts_with("#[derive(") && l.contains("Deserialize")) {
            i += 1;
            continue;
        }
        // The item line after the attributes.
        let mut j = i + 1;
        let mut rename_all = None;
        while j < lines.len() && lines[j].trim_start().starts_with("#[") {
            rename_all = rename_all.or(attr_value(lines[j], "rename_all"));
            j += 1;
        }
        let item = lines.get(j).copied().unwrap_or("");
        let words: Vec<&str> = item.split_whitespace().collect();
        let Some(pos) = words.iter().position(|w| *w == "struct" || *w == "enum") else {
            i = j;
            continue;
        };
        let is_enum = words[pos] == "enum";
        let owner = words[pos + 1]
            .trim_end_matches('{')
            .split('<')
            .next()
            .unwrap_or("")
            .to_string();
        if !item.trim_end().ends_with('{') {
            i = j + 1;
            continue;
        }
        let k = item_keys(
            &lines,
            j + 1,
            (&owner, is_enum),
            rename_all.as_deref(),
            file,
            &mut out,
        );
        i = k;
    }
    out
}

/// The keys of the item whose body starts at line `start` (`owner`, an
/// enum or not), appended to `out`; the line of its closing brace.
fn item_keys(
    lines: &[&str],
    start: usize,
    (owner, is_enum): (&str, bool),
    rename_all: Option<&str>,
    file: &'static str,
    out: &mut Vec<Key>,
) -> usize {
    let mut doc = String::new();
    let mut rename = None;
    let mut variant = None;
    let mut k = start;
    while k < lines.len() && lines[k] != "}" {
        let raw = lines[k];
        let t = raw.trim();
        if let Some(d) = t.strip_prefix("///") {
            if !doc.is_empty() {
                doc.push(' ');
            }
            doc.push_str(d.trim());
        } else if t.starts_with("#[serde(") {
            rename = rename.or(attr_value(t, "rename"));
        } else if is_enum && t.ends_with('{') && t.chars().next().is_some_and(char::is_uppercase) {
            let v = t.trim_end_matches('{').trim();
            let v = match rename_all {
                Some("snake_case") => snake(v),
                Some("lowercase") => v.to_lowercase(),
                _ => v.to_string(),
            };
            variant = Some(v);
            doc.clear();
        } else if t == "}," || t == "}" {
            variant = None;
            doc.clear();
        } else if let Some((lhs, _)) = t.split_once(':') {
            let name = lhs
                .trim_start_matches("pub(super) ")
                .trim_start_matches("pub(crate) ")
                .trim_start_matches("pub ")
                .trim();
            let field_like = !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
                && (!is_enum || variant.is_some());
            if field_like {
                out.push(Key {
                    owner: owner.to_string(),
                    variant: variant.clone(),
                    name: rename.take().unwrap_or_else(|| name.to_string()),
                    doc: std::mem::take(&mut doc),
                    file,
                });
            }
            rename = None;
            doc.clear();
        } else if !t.is_empty() && !t.starts_with("//") {
            doc.clear();
        }
        k += 1;
    }
    k
}

fn all_keys() -> Vec<Key> {
    SOURCES.iter().flat_map(|f| keys_of(f)).collect()
}

/// The range table of `src/scenario/mod.rs`: dotted key (indices
/// dropped: `fleet.count`) → range text.
fn range_table() -> Vec<(String, String)> {
    let src = std::fs::read_to_string("src/scenario/mod.rs").expect("scenario/mod.rs");
    let mut out = Vec::new();
    for line in src.lines() {
        let Some(row) = line.strip_prefix("//! | `") else {
            continue;
        };
        let Some((keys, rest)) = row.split_once(" | ") else {
            continue;
        };
        let range = rest
            .trim_end_matches('|')
            .trim()
            .replace("[`", "`")
            .replace("`]", "`");
        for k in keys.split(", ") {
            let k = k.trim_matches('`').replace("[i]", "").replace("[k]", "");
            out.push((k, range.clone()));
        }
    }
    out
}

fn generate(keys: &[Key]) -> String {
    let ranges = range_table();
    let mut out = String::from(
        "# Scenario keys (generated)\n\n\
         Generated from the serde structs the scenario parser reads, by\n\
         `MAVSWARM_UPDATE_DOCS=1 cargo test --release --test repo docs::`; `tests/repo/docs.rs`\n\
         fails when this file and the code differ. Each row is a key the parser\n\
         accepts, with its doc comment (unit, default, range). The ranges are\n\
         enforced when the scenario loads (a value outside is refused naming the\n\
         file and the key, exit code 2); the range table in\n\
         [scenarios.md](scenarios.md) and `src/scenario/mod.rs` collects them.\n\
         Unknown keys are errors.\n",
    );
    let mut owner = String::new();
    for k in keys {
        if k.owner != owner {
            owner = k.owner.clone();
            let section = SECTIONS
                .iter()
                .find(|(s, _)| *s == owner)
                .map_or("(unmapped)", |(_, p)| *p);
            out.push_str(&format!(
                "\n## `{section}`\n\n`{owner}` in `{}`.\n\n| key | meaning (unit, default, range) |\n| --- | --- |\n",
                k.file
            ));
        }
        let name = match &k.variant {
            Some(v) => format!("`{}` (type = \"{v}\")", k.name),
            None => format!("`{}`", k.name),
        };
        let section = SECTIONS
            .iter()
            .find(|(s, _)| *s == k.owner)
            .map_or("", |(_, p)| *p);
        let path = section
            .trim_start_matches('[')
            .split(']')
            .next()
            .unwrap_or("")
            .to_string();
        let dotted = format!("{path}.{}", k.name);
        let range = ranges
            .iter()
            .find(|(key, _)| *key == dotted)
            .map(|(_, r)| r);
        let mut doc = if k.doc.is_empty() && k.owner == "ScenarioFile" {
            format!("the `{}` section(s), below", k.name)
        } else {
            k.doc.clone()
        };
        if let Some(r) = range {
            if !doc.is_empty() {
                doc.push(' ');
            }
            doc.push_str(&format!("Range: {r}."));
        }
        if doc.is_empty() {
            doc =
                "(see the annotated example in [scenarios.md](scenarios.md#an-annotated-scenario))"
                    .to_string();
        }
        let doc = doc.replace('|', "\\|");
        out.push_str(&format!("| {name} | {doc} |\n"));
    }
    out
}

#[test]
fn scenario_keys_doc_is_generated_from_the_parser_structs() {
    let keys = all_keys();
    assert!(keys.len() > 60, "found only {} keys", keys.len());
    for k in &keys {
        assert!(
            SECTIONS.iter().any(|(s, _)| *s == k.owner),
            "{} ({}) is not mapped to a scenario section in tests/repo/docs.rs SECTIONS",
            k.owner,
            k.file
        );
    }
    let want = generate(&keys);
    let path = Path::new("docs/scenario-keys.md");
    if std::env::var_os("MAVSWARM_UPDATE_DOCS").is_some() {
        std::fs::write(path, &want).expect("write docs/scenario-keys.md");
    }
    let got = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        got == want,
        "docs/scenario-keys.md is out of date with the scenario parser: run \
         MAVSWARM_UPDATE_DOCS=1 cargo test --release --test repo docs::"
    );
    for k in &keys {
        assert!(
            got.contains(&format!("`{}`", k.name)),
            "scenario key {}.{} is not documented",
            k.owner,
            k.name
        );
    }
}

#[test]
fn every_scenario_key_has_a_documented_meaning() {
    // A key without a doc comment must at least be described in the
    // hand-written scenario docs.
    let mut hand = String::new();
    for f in ["README.md", "src/scenario/mod.rs", "docs/scenarios.md"] {
        hand.push_str(&std::fs::read_to_string(f).unwrap_or_default());
    }
    for d in std::fs::read_dir("docs").expect("docs") {
        let p = d.expect("entry").path();
        if p.extension().is_some_and(|e| e == "md") && !p.ends_with("scenario-keys.md") {
            hand.push_str(&std::fs::read_to_string(&p).unwrap_or_default());
        }
    }
    let missing: Vec<String> = all_keys()
        .iter()
        .filter(|k| k.doc.is_empty() && !hand.contains(&k.name))
        .map(|k| format!("{}.{}", k.owner, k.name))
        .collect();
    assert!(
        missing.is_empty(),
        "undocumented scenario keys: {missing:?}"
    );
}

#[test]
fn mavlink_doc_names_every_default_stream_with_its_rates() {
    let src =
        std::fs::read_to_string("src/link/endpoint/telemetry/mod.rs").expect("telemetry/mod.rs");
    let start = src.find("const STREAMS").expect("STREAMS");
    let body = &src[start..start + src[start..].find("];").expect("end")];
    let doc = std::fs::read_to_string("docs/mavlink.md").expect("docs/mavlink.md");
    // "1.0" → "1", "0.5" → "0.5", "0.0" → "–" (off), as the table writes them.
    let shown = |hz: &str| {
        let v: f64 = hz.trim().parse().expect("a rate");
        if v == 0.0 {
            "–".to_string()
        } else {
            format!("{v}")
        }
    };
    let mut n = 0;
    for line in body.lines() {
        let Some(i) = line.find("_DATA::ID") else {
            continue;
        };
        let name = line[..i].trim().trim_start_matches('(');
        let rates: Vec<String> = line[i + "_DATA::ID".len()..]
            .split([',', '[', ']', '(', ')'])
            .filter(|t| !t.trim().is_empty())
            .map(shown)
            .collect();
        assert_eq!(rates.len(), 3, "{name}: {line}");
        n += 1;
        let row = format!("| `{name}` | {} | {} | {} |", rates[0], rates[1], rates[2]);
        assert!(
            doc.contains(&row),
            "docs/mavlink.md lacks the stream row starting {row:?}"
        );
    }
    assert!(n >= 10, "parsed {n} streams");
}

#[test]
fn readme_links_every_doc_page() {
    let readme = std::fs::read_to_string("README.md").expect("README");
    let index = std::fs::read_to_string("docs/README.md").expect("docs/README.md");
    assert!(
        readme.contains("docs/README.md"),
        "README links docs/README.md"
    );
    for d in std::fs::read_dir("docs").expect("docs") {
        let p = d.expect("entry").path();
        let name = p
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("")
            .to_string();
        if name.ends_with(".md") && name != "README.md" {
            assert!(
                index.contains(&format!("({name})")),
                "docs/README.md does not link {name}"
            );
        }
    }
}

#[test]
fn control_doc_names_every_http_route() {
    let src = std::fs::read_to_string("src/http/mod.rs").expect("http/mod.rs");
    let doc = std::fs::read_to_string("docs/control.md").expect("docs/control.md");
    let mut n = 0;
    for line in src.lines() {
        let Some(row) = line.strip_prefix("//! | `") else {
            continue;
        };
        let route = &row[..row.find('`').unwrap_or(0)];
        if route.starts_with("GET ") || route.starts_with("POST ") || route.starts_with("DELETE ") {
            n += 1;
            assert!(
                doc.contains(&format!("`{route}`")),
                "docs/control.md lacks {route}"
            );
        }
    }
    assert!(n >= 8, "parsed {n} routes");
}

#[test]
fn parameters_doc_names_every_parameter_and_key_of_every_built_in_airframe() {
    let doc = std::fs::read_to_string("docs/parameters.md").expect("docs/parameters.md");
    for (name, _) in mavswarm::airframe::BUILTIN {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_mavswarm"))
            .args(["params", name])
            .output()
            .expect("run mavswarm params");
        assert!(out.status.success(), "{name}: {out:?}");
        let text = String::from_utf8(out.stdout).expect("utf-8");
        let mut n = 0;
        for row in text.lines().skip(2) {
            let cells: Vec<&str> = row.split(" | ").collect();
            let (param, key) = (cells[0].trim_start_matches("| "), cells[1]);
            n += 1;
            // "(file only)": a params-file key with no MAVLink parameter.
            assert!(
                param == "(file only)" || doc.contains(param),
                "docs/parameters.md lacks {name}'s parameter {param}"
            );
            assert!(
                doc.contains(key),
                "docs/parameters.md lacks {name}'s params key {key}"
            );
        }
        assert!(n > 10, "{name}: {n} parameters");
    }
}
