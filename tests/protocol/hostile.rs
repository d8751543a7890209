//! Hostile values at the endpoint and the agent: positions outside the
//! world, homes at impossible latitudes, a heartbeat asked to go silent, and
//! the last line of defence that stops a vehicle whose state is no longer
//! finite.

use mavlink::{MavHeader, MessageData};
use mavswarm::link::dialect::*;
use mavswarm::link::ids::{LinkIndex, SystemId};
use mavswarm::link::{Endpoint, Flavor};
use mavswarm::math::Vector3;
use mavswarm::vehicle::{Command, Event, Outcome, Severity};
use mavswarm::world::World;

use crate::common;
use common::{run_for, world_of};

const GCS: MavHeader = MavHeader {
    system_id: 255,
    component_id: 190,
    sequence: 0,
};

fn command(world: &mut World, ep: &mut Endpoint, cmd: MavCmd, p: [f32; 7]) -> MavResult {
    let mut out = Vec::new();
    let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        param5: p[4],
        param6: p[5],
        param7: p[6],
        command: cmd,
        target_system: 1,
        target_component: 1,
        confirmation: 0,
    });
    ep.handle(&mut world.agents[0], &GCS, &msg, LinkIndex::GCS, &mut out);
    match out.first() {
        Some((_, MavMessage::COMMAND_ACK(a))) => a.result,
        other => panic!("expected an ACK, got {other:?}"),
    }
}

#[test]
fn homes_takeoffs_and_targets_outside_the_world_are_denied() {
    let mut w = world_of(&["quad:1"]);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    homes_outside_the_world_are_denied(&mut w, &mut ep);
    takeoff_to_an_impossible_altitude_is_denied(&mut w, &mut ep);
    run_for(&mut w, 8.0);
    a_global_target_outside_the_world_is_ignored(&mut w, &mut ep);
    core_commands_refuse_the_same_values(&mut w);
}

/// A home at an impossible latitude, longitude or altitude is denied and
/// leaves home unchanged; one nearby is accepted.
fn homes_outside_the_world_are_denied(w: &mut World, ep: &mut Endpoint) {
    let home = w.agents[0].home_ned_m();
    use MavCmd::*;
    let nan = f32::NAN;
    for (lat, lon, alt) in [
        (91.0, 8.5, 488.0),
        (47.4, 1000.0, 488.0),
        (47.4, 8.5, 3.4e38),
    ] {
        assert_eq!(
            command(
                w,
                ep,
                MAV_CMD_DO_SET_HOME,
                [0.0, nan, nan, nan, lat, lon, alt]
            ),
            MavResult::MAV_RESULT_DENIED,
            "home at {lat}, {lon}, {alt}"
        );
    }
    assert_eq!(w.agents[0].home_ned_m(), home, "home unchanged");
    assert_eq!(
        command(
            w,
            ep,
            MAV_CMD_DO_SET_HOME,
            [0.0, nan, nan, nan, 47.3978, 8.5457, 488.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED,
        "a home nearby is fine"
    );
}

/// Armed, a takeoff to 3.4e38 m is denied and one to 5 m accepted.
fn takeoff_to_an_impossible_altitude_is_denied(w: &mut World, ep: &mut Endpoint) {
    use MavCmd::*;
    let nan = f32::NAN;
    assert_eq!(
        command(
            w,
            ep,
            MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        command(
            w,
            ep,
            MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, nan, nan, nan, 3.4e38]
        ),
        MavResult::MAV_RESULT_DENIED
    );
    assert_eq!(
        command(
            w,
            ep,
            MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, nan, nan, nan, 5.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
}

/// A global target at latitude 214.7° is ignored: the vehicle stays put.
fn a_global_target_outside_the_world_is_ignored(w: &mut World, ep: &mut Endpoint) {
    let before = w.agents[0].pos_ned_m();
    let mut out = Vec::new();
    let far = MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
        lat_int: 2_147_000_000,
        lon_int: 85_455_940,
        alt: 10.0,
        type_mask: PositionTargetTypemask::from_bits_truncate(0x0DF8),
        target_system: 1,
        target_component: 1,
        coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        ..SET_POSITION_TARGET_GLOBAL_INT_DATA::default()
    });
    w.agents[0].command(Command::SetMode(mavswarm::vehicle::FlightMode::Guided));
    ep.handle(&mut w.agents[0], &GCS, &far, LinkIndex::GCS, &mut out);
    run_for(w, 3.0);
    let after = w.agents[0].pos_ned_m();
    assert!(
        (after - before).xy().norm() < 1.0,
        "stayed put: {before} → {after}"
    );
}

/// Core commands refuse the same values whatever the edge.
fn core_commands_refuse_the_same_values(w: &mut World) {
    let a = &mut w.agents[0];
    assert_eq!(
        a.command(Command::Reposition {
            pos_ned_m: Vector3::new(1e39, 0.0, -10.0),
            yaw_rad: None
        }),
        Outcome::Denied
    );
    assert_eq!(
        a.command(Command::ChangeSpeed {
            speed_mps: Some(1e30)
        }),
        Outcome::Denied
    );
    assert!(!a.teleport(Vector3::new(0.0, 1e308, 0.0), 0.0));
    assert!(!a.set_home_ned(Vector3::new(f64::INFINITY, 0.0, 0.0)));
    assert!(a.pos_ned_m().iter().all(|x| x.is_finite()));
}

#[test]
fn the_heartbeat_cannot_be_silenced_or_slowed() {
    let mut w = world_of(&["quad:1"]);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    let hb = HEARTBEAT_DATA::ID as f32;
    use MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL as SMI;
    for us in [-1.0, 5e6, f32::INFINITY] {
        assert_eq!(
            command(&mut w, &mut ep, SMI, [hb, us, 0.0, 0.0, 0.0, 0.0, 0.0]),
            MavResult::MAV_RESULT_DENIED,
            "interval {us}"
        );
    }
    // Faster is fine, and so is back to the default.
    assert_eq!(
        command(
            &mut w,
            &mut ep,
            SMI,
            [hb, 500_000.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let mut beats = 0;
    let mut out = Vec::new();
    for _ in 0..(10.0 / w.dt_s()).round() as usize {
        w.step();
        out.clear();
        ep.tick(&mut w.agents[0], &mut out);
        beats += out
            .iter()
            .filter(|(_, m)| matches!(m, MavMessage::HEARTBEAT(_)))
            .count();
    }
    assert!(
        (19..=21).contains(&beats),
        "{beats} heartbeats in 10 s at 2 Hz"
    );
}

#[test]
fn a_vehicle_whose_state_goes_bad_is_stopped_as_crashed() {
    let mut w = world_of(&["quad:1"]);
    let ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    let a = &mut w.agents[0];
    a.command(Command::Arm);
    a.command(Command::Takeoff {
        alt_rel_m: Some(5.0),
    });
    run_for(&mut w, 6.0);
    let here = w.agents[0].pos_ned_m();
    // Something the ranges did not foresee poisons the state.
    let b = w.agents[0].multirotor_mut().expect("a quad");
    b.state.body.pos_ned_m.x = f64::NAN;
    w.step();
    let a = &mut w.agents[0];
    assert!(a.crashed());
    assert!(!a.armed());
    let p = a.pos_ned_m();
    assert!(p.iter().all(|x| x.is_finite()), "{p}");
    assert!((p.xy() - here.xy()).norm() < 0.5, "stopped where it was");
    let texts: Vec<String> = a
        .drain_events()
        .filter_map(|e| match e {
            Event::Text {
                severity: Severity::Emergency,
                text,
            } => Some(text),
            _ => None,
        })
        .collect();
    assert!(texts.iter().any(|t| t.starts_with("Crashed")), "{texts:?}");
    assert_eq!(a.command(Command::Arm), Outcome::Denied);
    match ep.heartbeat(a) {
        MavMessage::HEARTBEAT(h) => assert_eq!(h.system_status, MavState::MAV_STATE_EMERGENCY),
        m => panic!("{m:?}"),
    }
    run_for(&mut w, 2.0);
    assert!(w.agents[0].pos_ned_m().iter().all(|x| x.is_finite()));
    // A teleport brings it back.
    assert!(w.agents[0].teleport(Vector3::zeros(), 0.0));
    assert!(!w.agents[0].crashed());
    assert_eq!(w.agents[0].command(Command::Arm), Outcome::Accepted);
}

/// A fresh folder under the system's temporary directory.
fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mavswarm-hostile-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn mkfifo(path: &std::path::Path) {
    let ok = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo")
        .success();
    assert!(ok, "mkfifo {}", path.display());
}

/// A FIFO, a symbolic link out of the folder or a directory where the
/// recording writes a file is refused before the run starts, with an error
/// naming the file and what it is (a FIFO named `events.jsonl` blocked the
/// open for ever, one named `vehicle-1.tlog` hung the writer and with it the
/// end of the run).
#[test]
fn special_files_in_the_record_folder_are_refused_before_start() {
    use mavswarm::record::{RecordConfig, Recorder};
    let cases: [(&str, &str, &str); 4] = [
        ("events.jsonl", "fifo", "FIFO"),
        ("vehicle-1.tlog", "fifo", "FIFO"),
        ("truth-3.csv", "symlink", "symbolic link"),
        ("summary.json", "dir", "directory"),
    ];
    for (name, kind, says) in cases {
        let dir = temp_dir(&format!("special-{kind}-{}", name.replace('.', "_")));
        let path = dir.join(name);
        match kind {
            "fifo" => mkfifo(&path),
            "symlink" => std::os::unix::fs::symlink("/dev/null", &path).unwrap(),
            _ => std::fs::create_dir(&path).unwrap(),
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let d = dir.clone();
        std::thread::spawn(move || {
            let _ = tx.send(Recorder::create(RecordConfig::new(&d, 0)).map(|_| ()));
        });
        let got = rx
            .recv_timeout(std::time::Duration::from_secs(10))
            .unwrap_or_else(|_| panic!("{name} ({kind}): Recorder::create hung"));
        let err = got.expect_err(name).to_string();
        assert!(err.contains(name) && err.contains(says), "{name}: {err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// A FIFO that appears after the start (between two checks) makes the
/// writer fail at once instead of blocking: the run goes on, the report
/// names the file and `summary.json` says `"write_failed": true`.
#[test]
fn a_fifo_made_while_recording_fails_the_recording_not_the_run() {
    use mavswarm::record::{RecordConfig, Recorder};
    let dir = temp_dir("late-fifo");
    let rec = Recorder::create(RecordConfig::new(&dir, 0)).unwrap();
    mkfifo(&dir.join("vehicle-1.tlog"));
    let sink = rec.sink();
    let frame = [0xFDu8, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0];
    sink.frame(1, 0.0, &frame);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(rec.finish());
    });
    let report = rx
        .recv_timeout(std::time::Duration::from_secs(10))
        .expect("the recording hung on a FIFO")
        .unwrap();
    let err = report.error.expect("a write error");
    assert!(
        err.contains("vehicle-1.tlog") && err.contains("FIFO"),
        "{err}"
    );
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(summary.contains("\"write_failed\": true"), "{summary}");
    let _ = std::fs::remove_dir_all(&dir);
}
