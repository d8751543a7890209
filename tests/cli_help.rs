//! The command line's help names every built-in airframe wherever it
//! accepts one, so the list cannot drift from `airframe::BUILTIN`.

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

#[test]
fn run_and_params_help_name_every_built_in_airframe() {
    for args in [&["run", "--help"][..], &["params", "--help"][..]] {
        let text = help(args);
        for (name, _) in BUILTIN {
            assert!(
                text.contains(name),
                "`mavswarm {}` does not name the built-in airframe {name}:\n{text}",
                args.join(" ")
            );
        }
    }
}
