//! The validation report (`mavswarm validate --report`): the environment
//! checks and the flight comparison (the model checks are asserted in
//! tests/flight/physics.rs, fixed_wing.rs, ground.rs and control.rs, on the same
//! `mavswarm::validate` rows), the whole report, and the command line.

use std::process::Command;

use mavswarm::validate::{self, Report};

use crate::common;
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
        "## ArduPilot reference flight",
        "### Consistency: the model against itself",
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
        "ardupilot",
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

/// Issue 23: every validation row cites an entry of docs/references.md
/// and links to it; the rows that check the model against itself are
/// consistency rows; a citation of a missing entry, or a validation row
/// without one, fails the report.
#[test]
fn every_validation_row_cites_an_entry_of_references_md() {
    let r = Report::run();
    assert!(
        r.reference_problems.is_empty(),
        "{:#?}",
        r.reference_problems
    );
    let ids = validate::reference_ids(validate::REFERENCES_MD);
    for id in ["C1", "C2", "C3", "C4", "F1"] {
        assert!(ids.iter().any(|i| i == id), "{id} in {ids:?}");
    }
    let (validation, consistency) = r.kinds();
    assert!(
        validation >= 30 && consistency >= 30,
        "{validation} / {consistency}"
    );
    for c in r.checks.iter().filter(|c| !c.consistency) {
        assert!(!validate::cited_ids(&c.source).is_empty(), "{}", c.name);
    }
    // The tautologies of the issue are consistency rows.
    for name in ["rover top speed", "boat sway and yaw rate", "hover thrust"] {
        assert!(
            r.checks
                .iter()
                .filter(|c| c.name.contains(name))
                .all(|c| c.consistency),
            "{name}"
        );
    }
    let md = r.markdown();
    assert!(md.contains("[C1](references.md#c1)") && md.contains("[F1](references.md#f1)"));
    assert!(!md.contains("references.md C"), "old unlinked citations");

    // A row citing an entry the file lacks, and one citing nothing.
    let mut checks = r.checks.clone();
    checks.push(validate::Check::abs(
        "rover",
        "made up",
        "Nobody [C99]",
        1.0,
        1.0,
        0.1,
        "m",
    ));
    checks.push(validate::Check::abs(
        "rover", "uncited", "a blog", 1.0, 1.0, 0.1, "m",
    ));
    let bad = Report::from_checks(
        checks,
        r.flights.clone(),
        r.ardupilot.clone(),
        validate::REFERENCES_MD,
    );
    assert_eq!(
        bad.reference_problems.len(),
        2,
        "{:#?}",
        bad.reference_problems
    );
    assert!(bad.reference_problems[0].contains("[C99]"));
    assert_eq!(bad.counts().1, 2, "each problem is a failed row");
    assert!(bad.markdown().contains("**FAIL**"));
    // An entry removed from the file: every row citing it fails.
    let without_c4 = validate::REFERENCES_MD.replace("### C4.", "### X4.");
    let bad = Report::from_checks(
        r.checks.clone(),
        r.flights.clone(),
        r.ardupilot.clone(),
        &without_c4,
    );
    assert!(bad.counts().1 > 5, "{:#?}", bad.reference_problems);
}

/// Issue 23: the ArduPilot-flavoured quad flown by the procedure of the
/// ArduCopter SITL flight meets every limit, and the comparison fails
/// when a flight falls outside them (the quad's own, untuned gains do).
#[test]
fn the_ardupilot_comparison_meets_its_limits_and_fails_outside_them() {
    use validate::ardupilot;
    let tuned = ardupilot::fly();
    assert_checks(&ardupilot::checks(&tuned));
    // The reference data is the measured flight.
    let track = ardupilot::reference_track();
    assert!(track.len() > 250, "{}", track.len());
    let last = track.last().unwrap().1;
    assert!((last[0] - 20.0).abs() < 0.1 && (last[2] + 10.0).abs() < 0.1);
    let (shift, at) = ardupilot::best_shift(&tuned.track, &track);
    let rms = ardupilot::move_rms_m(&tuned.track, &track);
    assert!(
        shift.abs() <= 2.0 && at <= rms,
        "shift {shift} s, {at} m, {rms} m"
    );

    let untuned = ardupilot::fly_world(ardupilot::world_untuned());
    let rows = ardupilot::checks(&untuned);
    assert!(rows.iter().any(|c| !c.pass), "the untuned quad is outside");
    let r = Report::run();
    let mut checks = r.checks.clone();
    checks.retain(|c| c.group != "ardupilot");
    checks.extend(rows);
    let bad = Report::from_checks(checks, r.flights.clone(), untuned, validate::REFERENCES_MD);
    assert!(bad.counts().1 > 0);
    // And one milestone pushed past its limit fails that row.
    let mut late = tuned.clone();
    late.land_to_disarm_s *= 1.3;
    assert!(
        ardupilot::checks(&late)
            .iter()
            .any(|c| !c.pass && c.name.contains("LAND → disarmed"))
    );
}

/// The prose figures of docs/validation.md's summary, from the report.
fn summary_figures(r: &Report) -> String {
    let find = |s: &str| {
        r.checks
            .iter()
            .find(|c| c.name.contains(s))
            .unwrap_or_else(|| panic!("no check {s}"))
    };
    let n = validate::num;
    let pct = |got: f64, want: f64| ((got - want) / want).abs() * 100.0;
    let alpha = pct(find("trim α").value, 0.050011);
    let de = pct(find("trim δe").value, -0.124778);
    let modes = ["short period", "roll subsidence", "Dutch roll", "spiral"]
        .iter()
        .map(|m| find(&format!("{m} eigenvalue")).value * 100.0)
        .fold(0.0, f64::max);
    let phugoid = find("phugoid eigenvalue").value * 100.0;
    let settle = find("quad 10 m step: settling").value;
    let over = find("quad 10 m step: overshoot").value;
    let ap = &r.ardupilot;
    let rms = validate::ardupilot::move_rms_m(&ap.track, &validate::ardupilot::reference_track());
    format!(
        "Validation figures (from `mavswarm validate --report`, sources in\n\
         [references.md](references.md)): the Aerosonde trim at 25 m/s\n\
         gives α within {} % and δe within {} % of Beard & McLain's [C1], its\n\
         short-period, roll, Dutch-roll and spiral eigenvalues within {} %\n\
         (phugoid {} %); the ArduPilot-flavoured quad, flown by the procedure of\n\
         a flight measured on ArduCopter 4.8 SITL [F1], reaches 0.2 m of a 20 m\n\
         step in {} s (ArduCopter 5.45 s), settles in {} s (9.7 s) and lands to\n\
         disarm in {} s (22.6 s), its trajectory within {} m RMS of ArduCopter's.\n\
         Consistency checks (the model against its own equations): the quad\n\
         settles a 10 m step within 0.5 m in {} s with {} % overshoot.\n",
        n(alpha),
        n(de),
        n(modes),
        n(phugoid),
        n(ap.within_s[3]),
        n(ap.move_settled_s),
        n(ap.land_to_disarm_s),
        n(rms),
        n(settle),
        n(over),
    )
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
    let summary_body =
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
            "docs/validation.md",
            "<!-- validation:begin -->",
            "<!-- validation:end -->",
            summary_body,
        ),
        (
            "docs/validation.md",
            "<!-- validation-figures:begin -->",
            "<!-- validation-figures:end -->",
            summary_figures(&r),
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
                 MAVSWARM_UPDATE_DOCS=1 cargo test --release --test flight validation::"
            );
        }
    }
}
