//! The command line's help names every built-in airframe, on the top-level
//! page and on every subcommand's, so the list cannot drift from
//! `airframe::BUILTIN`.

use std::process::Command;

use mavswarm::airframe::BUILTIN;

fn help(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_mavswarm"))
        .args(args)
        .output()
        .expect("run mavswarm");
    assert!(out.status.success(), "{args:?}: {out:?}");
    String::from_utf8(out.stdout).expect("utf-8 help")
}

/// The subcommands listed on the top-level help page.
fn subcommands() -> Vec<String> {
    let top = help(&["--help"]);
    let mut names = Vec::new();
    let mut inside = false;
    for line in top.lines() {
        if line.starts_with("Commands:") {
            inside = true;
            continue;
        }
        if inside {
            let Some(rest) = line.strip_prefix("  ") else {
                break;
            };
            if let Some(name) = rest.split_whitespace().next()
                && !rest.starts_with(' ')
                && name != "help"
            {
                names.push(name.to_string());
            }
        }
    }
    names
}

#[test]
fn every_help_page_names_every_built_in_airframe() {
    let subs = subcommands();
    for want in [
        "run", "batch", "params", "bench", "validate", "plot", "summary", "convert",
    ] {
        assert!(subs.iter().any(|s| s == want), "{want} not in {subs:?}");
    }
    let mut pages: Vec<Vec<String>> = vec![vec!["--help".to_string()], vec!["-h".to_string()]];
    for s in &subs {
        pages.push(vec![s.clone(), "--help".to_string()]);
        pages.push(vec!["help".to_string(), s.clone()]);
    }
    for args in pages {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let text = help(&args);
        for (name, _) in BUILTIN {
            assert!(
                text.contains(name),
                "`mavswarm {}` does not name the built-in airframe {name}:\n{text}",
                args.join(" ")
            );
        }
    }
}
