//! The validation report (`mavswarm validate --report`): the environment
//! checks and the flight comparison (the model checks are asserted in
//! tests/physics.rs, fixed_wing.rs, ground.rs and control.rs, on the same
//! `mavswarm::validate` rows), the whole report, and the command line.

use std::process::Command;

use mavswarm::validate::{self, Report};

mod common;
use common::assert_checks;

#[test]
fn isa_matches_the_standard_table() {
    assert_checks(&validate::environment::isa());
}

#[test]
fn dryden_scales_match_mil_f_8785c() {
    assert_checks(&validate::environment::dryden_scales());
}

#[test]
fn generated_turbulence_has_the_configured_sigma_and_scale_length() {
    assert_checks(&validate::environment::dryden_statistics());
}

#[test]
fn flight_comparison_is_within_the_project_limits() {
    let flights = validate::flight::compare();
    assert_eq!(flights.len(), validate::flight::VEHICLES.len());
    assert_checks(&validate::flight::checks(&flights));
}

#[test]
fn the_report_passes_and_lists_every_check() {
    let r = Report::run();
    let (pass, fail) = r.counts();
    assert_eq!(fail, 0, "{:#?}", r.failures().collect::<Vec<_>>());
    assert!(pass >= 60, "only {pass} checks");
    let md = r.markdown();
    for c in &r.checks {
        assert!(
            md.contains(&c.name.replace('|', "\\|")),
            "{} missing",
            c.name
        );
    }
    for needle in [
        "short period",
        "phugoid",
        "roll subsidence",
        "spiral",
        "Dutch roll",
        "no published figure",
        "land (from 10 m) to disarm",
    ] {
        assert!(md.contains(needle), "report lacks {needle}");
    }
    // Every group the issue names is there.
    for g in [
        "multirotor",
        "fixed wing",
        "rover",
        "boat",
        "atmosphere",
        "turbulence",
        "flight",
    ] {
        assert!(r.checks.iter().any(|c| c.group == g), "no {g} checks");
    }
}

fn mavswarm(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mavswarm"))
        .args(args)
        .output()
        .expect("run mavswarm")
}

#[test]
fn validate_report_prints_the_table_and_writes_the_file() {
    let out = mavswarm(&["validate", "--report"]);
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8(out.stdout).expect("utf-8");
    assert!(
        text.contains("| model | check | reference | source | measured | tolerance | result |")
    );
    assert!(text.contains("## Flight comparison"));
    assert!(!text.contains("FAIL"), "{text}");
    let dir = std::env::temp_dir().join(format!("mavswarm-validate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let path = dir.join("report.md");
    let out = mavswarm(&[
        "validate",
        "--report",
        "--out",
        path.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{out:?}");
    let file = std::fs::read_to_string(&path).expect("report written");
    assert_eq!(file, text, "--out writes what standard output shows");
    assert!(String::from_utf8_lossy(&out.stdout).contains("0 failed"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn validate_still_checks_a_scenario_and_refuses_mixed_forms() {
    let dir = std::env::temp_dir().join(format!("mavswarm-validate-s-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let path = dir.join("s.toml");
    std::fs::write(&path, "[[fleet]]\nparams = \"quad\"\ncount = 2\n").expect("write");
    let out = mavswarm(&["validate", path.to_str().expect("utf-8")]);
    assert!(out.status.success(), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("ok, 2 vehicles"));
    // Neither a scenario nor --report; both; --out without --report.
    assert!(!mavswarm(&["validate"]).status.success());
    assert!(
        !mavswarm(&["validate", "--report", path.to_str().expect("utf-8")])
            .status
            .success()
    );
    assert!(
        !mavswarm(&["validate", "--out", "x.md", path.to_str().expect("utf-8")])
            .status
            .success()
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Replaces the text between `begin` and `end` in `text` by `body`.
fn splice(text: &str, begin: &str, end: &str, body: &str) -> String {
    let a = text.find(begin).expect("begin marker") + begin.len();
    let b = text[a..].find(end).expect("end marker") + a;
    format!("{}\n{body}{}", &text[..a], &text[b..])
}

#[test]
fn the_docs_show_the_current_report() {
    let r = Report::run();
    let (pass, fail) = r.counts();
    let full = r.markdown().replace("\n## ", "\n### ");
    let full = full
        .strip_prefix("## ")
        .map_or(full.clone(), |f| format!("### {f}"));
    let flight = validate::flight::markdown(&r.flights);
    let flight = flight
        .split_once("\n\n")
        .map_or(flight.as_str(), |(_, rest)| rest)
        .to_string();
    let readme_body =
        format!("{pass} checks pass, {fail} fail. The flight comparison:\n\n{flight}");
    let update = std::env::var_os("MAVSWARM_UPDATE_DOCS").is_some();
    for (path, begin, end, body) in [
        (
            "docs/validation.md",
            "<!-- report:begin -->",
            "<!-- report:end -->",
            full,
        ),
        (
            "README.md",
            "<!-- validation:begin -->",
            "<!-- validation:end -->",
            readme_body,
        ),
    ] {
        let text = std::fs::read_to_string(path).expect(path);
        let want = splice(&text, begin, end, &body);
        if update {
            std::fs::write(path, &want).expect(path);
        } else {
            assert!(
                text == want,
                "{path} does not show the current validation report: run \
                 MAVSWARM_UPDATE_DOCS=1 cargo test --release --test validation"
            );
        }
    }
}
