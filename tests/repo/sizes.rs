//! Files that do one thing: no Rust source file in the repository is over
//! 600 lines, tables aside (issue 25). A file that grows past it splits by
//! what it does, each part with a module doc that says what that is. The
//! functions' own limit (80 lines) is clippy's `too_many_lines`, set in
//! `clippy.toml` and denied by the workspace's lints.

use std::path::{Path, PathBuf};

/// The most lines a source file may have.
const MAX_LINES: usize = 600;

/// Files exempt from the limit, each with the reason: tables (rows of data
/// of one shape), not code.
const TABLES: &[(&str, &str)] = &[];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn no_source_file_is_over_600_lines_tables_aside() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["src", "crates", "tests", "benches", "examples"] {
        rust_files(&root.join(dir), &mut files);
    }
    assert!(files.len() > 100, "found only {} Rust files", files.len());
    let mut over = Vec::new();
    for path in &files {
        let rel = path.strip_prefix(root).expect("under the root");
        let rel = rel.to_string_lossy().replace('\\', "/");
        if rel.contains("/target/") || TABLES.iter().any(|(t, _)| *t == rel) {
            continue;
        }
        let lines = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("{rel}: {e}"))
            .lines()
            .count();
        if lines > MAX_LINES {
            over.push(format!("{rel}: {lines} lines"));
        }
    }
    over.sort();
    assert!(
        over.is_empty(),
        "source files over {MAX_LINES} lines (split them by what they do):\n{}",
        over.join("\n")
    );
}

#[test]
fn every_exempt_table_exists_and_is_over_the_limit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (rel, why) in TABLES {
        let text = std::fs::read_to_string(root.join(rel))
            .unwrap_or_else(|e| panic!("{rel} ({why}): {e}"));
        assert!(
            text.lines().count() > MAX_LINES,
            "{rel} is within {MAX_LINES} lines: drop its exemption"
        );
    }
}
