//! Recordings (issue 14, phase 1: the writers, the recorder, `plot` and
//! `summary`, without the run loop): the documented layout and columns,
//! byte-identical files from identical inputs, errors that name the path,
//! a writer that survives a full disk and a `kill -9`, and plots that
//! decode.
//!
//! The shared set-ups (a recorded flight, the binary, batch recordings)
//! live here; the tests are in `writers` (the files, the recorder and its
//! failures), `commands` (`plot` and `summary`), `batch` (`batch
//! --record`) and `missions` (a scenario's missions recorded).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use mavlink::MavHeader;
use mavlink::dialects::common::{GLOBAL_POSITION_INT_DATA, HEARTBEAT_DATA, MavMessage};
use mavswarm::record::tlog::read_records;
use mavswarm::record::truth::{TRUTH_COLUMNS, TruthTable};
use mavswarm::record::{
    EventRecord, RecordConfig, RecordError, Recorder, TruthRow, WhenFull, read_events,
    read_summary, tlog_path, truth_path,
};
use mavswarm::vehicle::{ActiveTarget, FlightMode, LandedState};

/// 2026-01-01T00:00:00Z, the scenario default, in µs.
const EPOCH_US: u64 = 1_767_225_600_000_000;
/// Truth and position rate of the synthetic flights, Hz.
const RATE_HZ: u32 = 10;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mavswarm-record-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn frame(sysid: u8, seq: u8, msg: &MavMessage) -> Vec<u8> {
    let mut buf = Vec::new();
    let header = MavHeader {
        system_id: u32::from(sysid),
        component_id: 1,
        sequence: seq,
    };
    mavlink::write_v2_msg(&mut buf, header, msg).expect("serialise");
    buf
}

/// Vehicle `sysid` at time `t`: a climb to 10 m at 1 m/s while flying
/// north at `sysid` m/s, holding a target 10 m up.
fn truth_row(sysid: u8, t: f64) -> TruthRow {
    let up = t.min(10.0);
    TruthRow {
        time_s: t,
        pos_ned_m: [f64::from(sysid) * t, 5.0 * f64::from(sysid), -up],
        lat_deg: 47.397742 + f64::from(sysid) * t * 1e-5,
        lon_deg: 8.545594,
        alt_msl_m: 488.0 + up,
        vel_ned_mps: [f64::from(sysid), 0.0, if t < 10.0 { -1.0 } else { 0.0 }],
        attitude_wxyz: [1.0, 0.0, 0.0, 0.0],
        rates_frd_radps: [0.0; 3],
        airspeed_mps: None,
        alpha_rad: None,
        beta_rad: None,
        actuators: [
            Some(0.6),
            Some(0.6),
            Some(0.6),
            Some(0.6),
            None,
            None,
            None,
            None,
        ],
        target: Some(point([f64::from(sysid) * t, 5.0 * f64::from(sysid), -10.0])),
        mode: FlightMode::Guided,
        armed: true,
        landed: if t == 0.0 {
            LandedState::OnGround
        } else {
            LandedState::InAir
        },
        wind_ned_mps: [0.0; 3],
        power_w: 200.0,
        // 200 W drawn from the pack: 16 V × 12.5 A.
        battery_v: Some(16.0),
        battery_a: Some(12.5),
        battery_soc: Some(1.0 - t / 1000.0),
        local_ned_m: [f64::from(sysid) * t, 0.0, -up],
    }
}

/// A target at a point, no leg, no circle.
fn point(p: [f64; 3]) -> ActiveTarget {
    ActiveTarget {
        pos_ned_m: p.into(),
        leg_from_ned_m: None,
        mission_seq: None,
        radius_m: None,
        horizontal_only: false,
        vertical_only: false,
    }
}

/// Records `seconds` of a synthetic flight of vehicles 1 and 2: a HEARTBEAT
/// per second and a GLOBAL_POSITION_INT and a truth row per tick, with
/// events around it.
fn record_flight(dir: &Path, seconds: u32) -> mavswarm::record::RecordReport {
    let mut config = RecordConfig::new(dir, EPOCH_US);
    config.when_full = WhenFull::Block;
    let rec = Recorder::create(config).expect("create");
    let sink = rec.sink();
    for sysid in [1u8, 2] {
        sink.event(
            sysid,
            0.0,
            EventRecord::Spawn {
                kind: "quad".into(),
                name: format!("quad-{sysid}"),
            },
        );
        sink.event(
            sysid,
            0.0,
            EventRecord::MissionUploaded {
                items: 2,
                waypoints_ned_m: vec![[0.0, 0.0, -10.0], [f64::from(sysid) * 10.0, 0.0, -10.0]],
            },
        );
        sink.event(sysid, 0.0, EventRecord::Arm);
    }
    for tick in 0..=seconds * RATE_HZ {
        let t = f64::from(tick) / f64::from(RATE_HZ);
        for sysid in [1u8, 2] {
            let seq = tick as u8;
            if tick % RATE_HZ == 0 {
                let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
                assert!(sink.frame(sysid, t, &frame(sysid, seq, &hb)));
            }
            let row = truth_row(sysid, t);
            let gpi = MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: (t * 1000.0) as u32,
                lat: (row.lat_deg * 1e7).round() as i32,
                lon: (row.lon_deg * 1e7).round() as i32,
                alt: (row.alt_msl_m * 1000.0).round() as i32,
                relative_alt: (-row.pos_ned_m[2] * 1000.0).round() as i32,
                ..GLOBAL_POSITION_INT_DATA::default()
            });
            assert!(sink.frame(sysid, t, &frame(sysid, seq, &gpi)));
            assert!(sink.truth(sysid, row));
        }
    }
    let end = f64::from(seconds);
    for sysid in [1u8, 2] {
        sink.event(sysid, end, EventRecord::MissionItemReached { seq: 0 });
        sink.event(sysid, end, EventRecord::MissionItemReached { seq: 1 });
        sink.event(sysid, end, EventRecord::MissionComplete);
        sink.event(
            sysid,
            end,
            EventRecord::ModeChange {
                mode: "land".into(),
            },
        );
        sink.event(sysid, end, EventRecord::Disarm);
    }
    rec.finish().expect("finish")
}

/// The column names listed in docs/recording.md between the truth-column
/// markers: the first backticked name of each table row.
fn documented_truth_columns() -> Vec<String> {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/recording.md"))
            .expect("docs/recording.md");
    let start = doc
        .find("<!-- truth-columns:begin -->")
        .expect("begin marker");
    let end = doc.find("<!-- truth-columns:end -->").expect("end marker");
    doc[start..end]
        .lines()
        .filter_map(|l| {
            let cell = l.strip_prefix("| `")?;
            Some(cell[..cell.find('`')?].to_string())
        })
        .collect()
}

fn mavswarm(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mavswarm"))
        .args(args)
        .output()
        .expect("run mavswarm")
}

/// Every file under `dir`, by relative path, with its bytes.
fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                out.push((p.strip_prefix(dir).unwrap().to_path_buf(), bytes));
            }
        }
    }
    out.sort();
    out
}

fn batch_record(name: &str, extra: &[&str]) -> PathBuf {
    let dir = temp_dir(name);
    let st = Command::new(env!("CARGO_BIN_EXE_mavswarm"))
        .args([
            "batch",
            "missions/batch_gusts.toml",
            "--duration",
            "20",
            "--runs",
            "3",
            "--seed",
            "3",
            "--record",
        ])
        .arg(&dir)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    dir
}

/// A scenario of a quad, a plane, a rover and a boat flying the shipped
/// `.plan` missions, started by `[[script]]` (issue 23), written into
/// `dir`; the missions by absolute path.
fn four_mission_scenario(dir: &Path) -> PathBuf {
    let missions = Path::new(env!("CARGO_MANIFEST_DIR")).join("missions");
    let m = |f: &str| missions.join(f).display().to_string();
    let text = format!(
        r#"
[home]
lat_deg = 47.397742
lon_deg = 8.545594
alt_msl_m = 488.0

[spawn]
layout = "line"
spacing_m = 10.0

[[fleet]]
params = "quad"
mission = "{}"

[[fleet]]
params = "plane"
mission = "{}"

[[fleet]]
params = "rover"
mission = "{}"

[[fleet]]
params = "boat"
mission = "{}"

[[script]]
t_s = 1.0
action = "arm"

[[script]]
t_s = 2.0
action = "mission"
"#,
        m("quad_square.plan"),
        m("plane_box.plan"),
        m("rover_loop.plan"),
        m("boat_loop.plan"),
    );
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("four.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs `scenario` as a one-run batch for `duration` s recording into
/// `dir/rec`; the run's directory.
fn batch_run(scenario: &Path, dir: &Path, duration: &str) -> PathBuf {
    let rec = dir.join("rec");
    let out = mavswarm(&[
        "batch".as_ref(),
        scenario.as_os_str(),
        "--runs".as_ref(),
        "1".as_ref(),
        "--duration".as_ref(),
        duration.as_ref(),
        "--record".as_ref(),
        rec.as_os_str(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    rec.join("run-0000")
}

mod batch;
mod commands;
mod missions;
mod writers;
