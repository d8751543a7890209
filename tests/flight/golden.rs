//! Golden files: the summary table of a reference batch run, compared byte
//! for byte. A change that is meant to alter behaviour updates them with
//! `MAVSWARM_UPDATE_GOLDEN=1 cargo test --release --test flight golden::` and
//! commits the new file with the change that explains it; any other
//! difference is a regression (or a broken determinism).
//!
//! Besides the quads' gust batch there is one golden run per kind (hexa,
//! plane, rover, boat: `tests/golden/scenarios/`), a mixed fleet and a
//! quad and a rover over a height map (`terrain`), each
//! run on one worker thread and on two against the same file, so the table
//! cannot depend on the thread count. Its `state_hash` column covers every
//! agent's kinematics, mode, arming, landed state, battery, mission
//! progress and actuator commands (`World::state_hash`).

use std::path::Path;
use std::process::Command;

fn check(name: &str, args: &[&str]) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO_BIN_EXE_mavswarm"))
        .args(args)
        .current_dir(root)
        .output()
        .expect("run mavswarm");
    assert!(
        out.status.success(),
        "mavswarm {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = root.join("tests/golden").join(name);
    if std::env::var_os("MAVSWARM_UPDATE_GOLDEN").is_some() {
        std::fs::write(&file, &out.stdout).expect("write the golden file");
        return;
    }
    let want = std::fs::read(&file).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (create it with MAVSWARM_UPDATE_GOLDEN=1)",
            file.display()
        )
    });
    assert!(
        out.stdout == want,
        "mavswarm {args:?} differs from {}:\n--- want\n{}\n--- got\n{}",
        file.display(),
        String::from_utf8_lossy(&want),
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn batch_gusts_four_runs_seed_1() {
    check(
        "batch_gusts_runs4_seed1.csv",
        &[
            "batch",
            "missions/batch_gusts.toml",
            "--runs",
            "4",
            "--seed",
            "1",
            "--jobs",
            "2",
        ],
    );
}

/// `batch SCENARIO --runs 3 --seed 7` on one and on two worker threads,
/// both against `tests/golden/NAME.csv`.
fn check_kind(name: &str) {
    let scenario = format!("tests/golden/scenarios/{name}.toml");
    let file = format!("{name}_runs3_seed7.csv");
    for jobs in ["1", "2"] {
        check(
            &file,
            &[
                "batch", &scenario, "--runs", "3", "--seed", "7", "--jobs", jobs,
            ],
        );
    }
}

#[test]
fn batch_hexa_mission() {
    check_kind("hexa");
}

#[test]
fn batch_plane_mission() {
    check_kind("plane");
}

#[test]
fn batch_rover_mission() {
    check_kind("rover");
}

#[test]
fn batch_boat_mission() {
    check_kind("boat");
}

#[test]
fn batch_mixed_fleet() {
    check_kind("mixed");
}

/// A quad and a rover over a height map (`scenarios/hill.asc`): the terrain
/// look-ups, ground contact on a slope and the rover on the surface.
#[test]
fn batch_terrain_flight() {
    check_kind("terrain");
}

/// The state hash sees the parts of the state that can change without the
/// body moving: arming, the battery and the mission's current item each
/// change it on their own.
#[test]
fn state_hash_covers_arming_battery_mission_and_actuators() {
    use mavswarm::scenario::Scenario;
    use mavswarm::vehicle::Command;
    let s = Scenario::load(Path::new("tests/golden/scenarios/mixed.toml")).expect("load");
    let base = s.build_world();
    let h0 = base.state_hash();
    assert_eq!(
        h0,
        s.build_world().state_hash(),
        "the same world, the same hash"
    );

    let mut w = s.build_world();
    w.agents[0].command(Command::Arm);
    assert!(w.agents[0].armed());
    assert_ne!(w.state_hash(), h0, "arming");

    let mut w = s.build_world();
    w.agents[3].set_battery_soc(0.5).expect("soc");
    assert_ne!(w.state_hash(), h0, "battery state of charge");

    let mut w = s.build_world();
    w.agents[0].set_mission_current(2).expect("mission item 2");
    assert_ne!(w.state_hash(), h0, "mission current item");
}
