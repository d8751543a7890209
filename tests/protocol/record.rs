//! Recordings (issue 14, phase 1: the writers, the recorder, `plot` and
//! `summary`, without the run loop): the documented layout and columns,
//! byte-identical files from identical inputs, errors that name the path,
//! a writer that survives a full disk and a `kill -9`, and plots that
//! decode.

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

#[test]
fn truth_header_is_exactly_the_documented_column_list() {
    assert_eq!(documented_truth_columns(), TRUTH_COLUMNS);
    let dir = temp_dir("header");
    record_flight(&dir, 1);
    let text = std::fs::read_to_string(truth_path(&dir, 1)).unwrap();
    assert_eq!(text.lines().next().unwrap(), TRUTH_COLUMNS.join(","));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_recording_has_the_documented_layout_and_reads_back() {
    let dir = temp_dir("layout");
    let report = record_flight(&dir, 12);
    assert_eq!(report.dropped, 0);
    assert_eq!(report.error, None);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "events.jsonl",
            "summary.json",
            "truth-1.csv",
            "truth-2.csv",
            "vehicle-1.tlog",
            "vehicle-2.tlog",
            "vehicles.csv"
        ]
    );

    // tlog: stamps are the epoch plus simulated time; frames parse.
    let bytes = std::fs::read(tlog_path(&dir, 1)).unwrap();
    let (records, used) = read_records(&bytes);
    assert_eq!(used, bytes.len());
    assert_eq!(records.len(), 13 + 121, "13 HEARTBEATs and 121 positions");
    let mut heartbeats = 0;
    for r in &records {
        let t = (r.stamp_us - EPOCH_US) as f64 / 1e6;
        let mut reader = mavlink::MavlinkReader::new(r.frame);
        let (h, msg): (MavHeader, MavMessage) = reader
            .read_message(mavlink::MavlinkVersion::V2)
            .expect("a whole frame");
        assert_eq!(h.system_id, 1);
        match msg {
            MavMessage::HEARTBEAT(_) => {
                assert_eq!(r.stamp_us, EPOCH_US + heartbeats * 1_000_000);
                heartbeats += 1;
            }
            MavMessage::GLOBAL_POSITION_INT(p) => {
                assert_eq!(i64::from(p.time_boot_ms), (t * 1000.0).round() as i64);
            }
            other => panic!("unexpected {other:?}"),
        }
    }
    assert_eq!(heartbeats, 13);

    // Truth: a commanded 10 m climb shows in pos_d_m.
    let truth = TruthTable::parse(&std::fs::read_to_string(truth_path(&dir, 2)).unwrap()).unwrap();
    assert_eq!(truth.rows.len(), 121);
    let d = truth.numbers("pos_d_m");
    assert_eq!(d[0], Some(0.0));
    assert_eq!(d[120], Some(-10.0));

    // Events: in order, with non-decreasing times.
    let events = read_events(&dir).unwrap();
    let of_1: Vec<&EventRecord> = events
        .iter()
        .filter(|e| e.sysid == 1)
        .map(|e| &e.event)
        .collect();
    assert!(matches!(of_1[0], EventRecord::Spawn { .. }));
    assert_eq!(of_1[2], &EventRecord::Arm);
    assert_eq!(of_1.last(), Some(&&EventRecord::Disarm));
    assert!(events.windows(2).all(|w| w[0].t_s <= w[1].t_s));

    // Summary: file and report agree; the figures of vehicle 2.
    let summary = read_summary(&dir).unwrap();
    assert_eq!(summary, report.summary);
    let v = &summary.vehicles[1];
    assert_eq!(
        (v.sysid, v.kind.as_str(), v.name.as_str()),
        (2, "quad", "quad-2")
    );
    // 10 s climbing at (2, 0, -1) m/s, then 2 s level at 2 m/s.
    let expected_m = 10.0 * 5f64.sqrt() + 4.0;
    assert!(
        (v.distance_m - expected_m).abs() < 1e-4,
        "{} vs {expected_m}",
        v.distance_m
    );
    // On the ground for the first interval (t = 0 to 0.1 s).
    assert!((v.flight_time_s - 11.9).abs() < 1e-9, "{}", v.flight_time_s);
    assert!((v.energy_j - 2400.0).abs() < 1e-3);
    assert!((v.shaft_energy_j - 2400.0).abs() < 1e-3);
    // 12.5 A for 12 s.
    assert!((v.battery_used_mah - 12.5 * 12.0 / 3.6).abs() < 1e-3);
    assert_eq!(v.battery_min_v, Some(16.0));
    assert_eq!(v.battery_soc_end, Some(0.988));
    assert!((v.max_tracking_error_m.unwrap() - 10.0).abs() < 1e-9);
    assert_eq!(
        (v.mission_items, v.mission_items_reached, v.mission_complete),
        (2, 2, true)
    );
    let csv = std::fs::read_to_string(dir.join("vehicles.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_same_inputs_give_byte_identical_files() {
    let (a, b) = (temp_dir("same-a"), temp_dir("same-b"));
    record_flight(&a, 5);
    record_flight(&b, 5);
    for name in [
        "events.jsonl",
        "summary.json",
        "vehicles.csv",
        "truth-1.csv",
        "truth-2.csv",
        "vehicle-1.tlog",
        "vehicle-2.tlog",
    ] {
        assert_eq!(
            std::fs::read(a.join(name)).unwrap(),
            std::fs::read(b.join(name)).unwrap(),
            "{name} differs"
        );
    }
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

#[test]
fn an_unusable_directory_is_an_error_that_names_it() {
    let base = temp_dir("unusable");
    std::fs::create_dir_all(&base).unwrap();
    let file = base.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let dir = file.join("rec");
    let err = Recorder::create(RecordConfig::new(&dir, EPOCH_US)).unwrap_err();
    assert!(matches!(err, RecordError::CreateDir { .. }), "{err:?}");
    assert!(err.to_string().contains(&*dir.to_string_lossy()), "{err}");
    std::fs::remove_dir_all(&base).unwrap();
}

/// An error at run time (the tlog turned into a link to /dev/full after the
/// start, which the recording refuses to open): one error, recording
/// stops, the senders are told, nothing panics, and the report says why.
/// (A link there before the start is refused by `Recorder::create`; a
/// real full disk: tests/python/test_hostile_round3.py.)
#[cfg(target_os = "linux")]
#[test]
fn a_write_error_at_run_time_stops_recording_but_not_the_caller() {
    let dir = temp_dir("full");
    std::fs::create_dir_all(&dir).unwrap();
    let rec = Recorder::create(RecordConfig::new(&dir, EPOCH_US)).unwrap();
    std::os::unix::fs::symlink("/dev/full", tlog_path(&dir, 1)).unwrap();
    let sink = rec.sink();
    let hb = frame(1, 0, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
    assert!(sink.frame(1, 0.0, &hb));
    sink.sync();
    assert!(sink.failed());
    assert!(!sink.frame(1, 0.1, &hb), "refused once stopped");
    assert!(!sink.event(1, 0.1, EventRecord::Arm));
    let report = rec.finish().unwrap();
    let error = report.error.expect("the error is reported");
    assert!(error.contains("vehicle-1.tlog"), "{error}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// With a tiny queue and a producer faster than the writer, records are
/// dropped, never waited for, and every one is either written or counted.
#[test]
fn a_full_queue_drops_and_counts_records() {
    let dir = temp_dir("drop");
    let mut config = RecordConfig::new(&dir, EPOCH_US);
    config.queue_len = 1;
    let rec = Recorder::create(config).unwrap();
    let sink = rec.sink();
    let hb = frame(1, 0, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
    let sent = 20_000u64;
    let mut queued = 0;
    for i in 0..sent {
        queued += u64::from(sink.frame(1, i as f64 * 1e-3, &hb));
    }
    let report = rec.finish().unwrap();
    assert_eq!(queued + report.dropped, sent);
    assert_eq!(report.summary.dropped_records, report.dropped);
    let bytes = std::fs::read(tlog_path(&dir, 1)).unwrap_or_default();
    assert_eq!(read_records(&bytes).0.len() as u64, queued);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The child of [`kill_9_leaves_files_readable_up_to_their_last_record`]:
/// records forever (until killed) into `MAVSWARM_RECORD_CHILD_DIR`.
#[test]
#[ignore = "run by kill_9_leaves_files_readable_up_to_their_last_record"]
fn kill_9_child_records_until_killed() {
    let Some(dir) = std::env::var_os("MAVSWARM_RECORD_CHILD_DIR") else {
        return;
    };
    let rec = Recorder::create(RecordConfig::new(PathBuf::from(dir), EPOCH_US)).unwrap();
    let sink = rec.sink();
    let hb = frame(1, 0, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
    for tick in 0u64.. {
        let t = tick as f64 * 0.01;
        sink.frame(1, t, &hb);
        sink.truth(1, truth_row(1, t));
        sink.event(
            1,
            t,
            EventRecord::Text {
                severity: "info".into(),
                text: format!("tick {tick}"),
            },
        );
        if tick % 100 == 0 {
            sink.sync();
        }
    }
}

#[cfg(unix)]
#[test]
fn kill_9_leaves_files_readable_up_to_their_last_record() {
    let dir = temp_dir("kill9");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "record::kill_9_child_records_until_killed",
            "--ignored",
            "--nocapture",
        ])
        .env("MAVSWARM_RECORD_CHILD_DIR", &dir)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait (with a timeout) until the child has written a good deal.
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::metadata(truth_path(&dir, 1)).map_or(0, |m| m.len()) < 200_000 {
        assert!(
            Instant::now() < deadline,
            "the child wrote too little in 60 s"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the child ended by itself"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();

    let bytes = std::fs::read(tlog_path(&dir, 1)).unwrap();
    let (records, used) = read_records(&bytes);
    assert!(!records.is_empty());
    assert!(
        bytes.len() - used < 8 + 21,
        "at most one cut record at the end"
    );
    assert!(records.windows(2).all(|w| w[0].stamp_us < w[1].stamp_us));
    let truth = TruthTable::parse(&std::fs::read_to_string(truth_path(&dir, 1)).unwrap())
        .expect("every whole line has every column");
    assert!(truth.rows.len() > 100);
    assert!(truth.numbers("time_s").iter().all(Option::is_some));
    let events = read_events(&dir).expect("every whole line is an event");
    assert!(!events.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// pymavlink reads the tlog: one HEARTBEAT per simulated second, stamps
/// from the epoch, positions as written. Runs when `MAVSWARM_PYTHON` names
/// a Python with pymavlink (the Python suite's venv).
#[test]
fn pymavlink_reads_the_tlog() {
    let Some(python) = std::env::var_os("MAVSWARM_PYTHON") else {
        eprintln!("MAVSWARM_PYTHON not set: pymavlink check skipped");
        return;
    };
    let dir = temp_dir("pymavlink");
    record_flight(&dir, 30);
    let script = r#"
import sys
from pymavlink import mavutil
m = mavutil.mavlink_connection(sys.argv[1])
hb, gpi = [], []
while True:
    msg = m.recv_match(blocking=False)
    if msg is None:
        break
    if msg.get_type() == "HEARTBEAT":
        hb.append(msg._timestamp)
    elif msg.get_type() == "GLOBAL_POSITION_INT":
        gpi.append((msg._timestamp, msg.lat, msg.relative_alt))
print(len(hb), "%.6f" % hb[0], "%.6f" % hb[-1], len(gpi))
for t, lat, rel in gpi:
    print("%.6f %d %d" % (t, lat, rel))
"#;
    let out = Command::new(python)
        .args(["-c", script])
        .arg(tlog_path(&dir, 2))
        .env("MAVLINK20", "1")
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(' ').collect();
    let epoch_s = EPOCH_US as f64 / 1e6;
    assert_eq!(
        head[0], "31",
        "one HEARTBEAT per second over 30 s, both ends"
    );
    assert_eq!(head[1].parse::<f64>().unwrap(), epoch_s);
    assert_eq!(head[2].parse::<f64>().unwrap(), epoch_s + 30.0);
    assert_eq!(head[3], "301");
    let truth = TruthTable::parse(&std::fs::read_to_string(truth_path(&dir, 2)).unwrap()).unwrap();
    let (lat, d) = (truth.numbers("lat_deg"), truth.numbers("pos_d_m"));
    for (i, line) in lines.enumerate() {
        let f: Vec<f64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
        assert!(
            (f[0] - epoch_s - i as f64 * 0.1).abs() < 1e-5,
            "stamp of row {i}"
        );
        // degE7 is ~1 cm; mm for altitude.
        assert!(
            (f[1] / 1e7 - lat[i].unwrap()).abs() < 1e-7,
            "lat of row {i}"
        );
        assert!(
            (f[2] / 1e3 + d[i].unwrap()).abs() < 1e-3,
            "altitude of row {i}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn mavswarm(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mavswarm"))
        .args(args)
        .output()
        .expect("run mavswarm")
}

#[test]
fn plot_writes_a_png_of_the_requested_size_and_an_svg_that_parses() {
    let dir = temp_dir("plot");
    record_flight(&dir, 12);
    let png_path = dir.join("sheet.png");
    let out = mavswarm(&[
        "plot".as_ref(),
        dir.as_os_str(),
        "--out".as_ref(),
        png_path.as_os_str(),
        "--width".as_ref(),
        "900".as_ref(),
        "--height".as_ref(),
        "700".as_ref(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png_path).unwrap(),
    ));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).expect("decodes");
    assert_eq!((info.width, info.height), (900, 700));
    // Not a blank sheet: some pixels are neither white nor black (lines).
    assert!(
        buf.chunks(3).any(|p| p[0] != p[1] || p[1] != p[2]),
        "coloured lines drawn"
    );

    let svg_path = dir.join("sheet.svg");
    let out = mavswarm(&[
        "plot".as_ref(),
        dir.as_os_str(),
        "--out".as_ref(),
        svg_path.as_os_str(),
        "--vehicles".as_ref(),
        "2".as_ref(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    assert_eq!(doc.root_element().attribute("width"), Some("1600"));
    assert!(
        svg.contains("sysid 2") && !svg.contains("sysid 1"),
        "only vehicle 2"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plot_handles_a_fleet_of_200() {
    let dir = temp_dir("plot200");
    let mut config = RecordConfig::new(&dir, EPOCH_US);
    config.when_full = WhenFull::Block;
    let rec = Recorder::create(config).unwrap();
    let sink = rec.sink();
    for tick in 0..=50 {
        for sysid in 1..=200u8 {
            sink.truth(sysid, truth_row(sysid, f64::from(tick) * 0.2));
        }
    }
    rec.finish().unwrap();
    let png_path = dir.join("fleet.png");
    let out = mavswarm(&[
        "plot".as_ref(),
        dir.as_os_str(),
        "--out".as_ref(),
        png_path.as_os_str(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("fleet.png"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plot_and_summary_of_a_missing_directory_fail_naming_it() {
    let dir = temp_dir("missing");
    for cmd in ["plot", "summary"] {
        let out = mavswarm(&[cmd.as_ref(), dir.as_os_str()]);
        assert_eq!(out.status.code(), Some(1), "{cmd}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&*dir.to_string_lossy()), "{cmd}: {err}");
    }
}

#[test]
fn summary_prints_a_row_per_vehicle() {
    let dir = temp_dir("summary");
    record_flight(&dir, 3);
    let out = mavswarm(&["summary".as_ref(), dir.as_os_str()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].starts_with("2 vehicles, 3.0 s simulated, 0 records dropped"),
        "{text}"
    );
    assert!(lines[1].starts_with("sysid"), "{text}");
    // The run, the header, two vehicles, then the tracking per mode.
    assert_eq!(lines.len(), 7, "{text}");
    assert!(
        lines[3].contains("quad-2") && lines[3].contains("2/2 done"),
        "{text}"
    );
    assert!(lines[4].starts_with("tracking error by mode"), "{text}");
    assert!(lines[6].contains("2: guided 10.00 /"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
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

#[test]
fn batch_record_with_2_jobs_and_1_job_writes_byte_identical_recordings() {
    let one = tree(&batch_record("batch-j1", &["--jobs", "1"]));
    let two = tree(&batch_record("batch-j2", &["--jobs", "2"]));
    let names: Vec<_> = one.iter().map(|(p, _)| p.clone()).collect();
    for want in [
        "summary.csv",
        "run-0000/events.jsonl",
        "run-0000/summary.json",
        "run-0000/vehicles.csv",
        "run-0000/truth-1.csv",
        "run-0002/truth-3.csv",
    ] {
        assert!(names.contains(&PathBuf::from(want)), "{want} in {names:?}");
    }
    assert_eq!(one.len(), two.len());
    for ((pa, a), (pb, b)) in one.iter().zip(&two) {
        assert_eq!(pa, pb);
        assert!(
            a == b,
            "{} differs between --jobs 1 and --jobs 2",
            pa.display()
        );
    }
    // The truth log of a run shows the scripted 5 m climb, at 50 Hz.
    let truth = String::from_utf8(
        one.iter()
            .find(|(p, _)| p == Path::new("run-0000/truth-1.csv"))
            .unwrap()
            .1
            .clone(),
    )
    .unwrap();
    let t = TruthTable::parse(&truth).unwrap();
    let d = t.numbers("pos_d_m");
    assert_eq!(d.len(), 20 * 50 + 1);
    assert!(d.iter().flatten().any(|z| *z < -4.5));
    // Recording does not change the batch's results, and
    // --record-summary-only writes the table alone.
    let only = tree(&batch_record("batch-only", &["--record-summary-only"]));
    assert_eq!(
        only.len(),
        1,
        "{:?}",
        only.iter().map(|(p, _)| p).collect::<Vec<_>>()
    );
    assert_eq!(
        only[0],
        one.iter()
            .find(|(p, _)| p == Path::new("summary.csv"))
            .unwrap()
            .clone()
    );
}

#[test]
fn a_bad_truth_rate_is_exit_2_naming_file_and_key() {
    let dir = temp_dir("bad-truth-rate");
    std::fs::create_dir_all(&dir).unwrap();
    for bad in ["0", "-5", "1e9", "300.0"] {
        let file = dir.join("s.toml");
        std::fs::write(
            &file,
            format!("[record]\ntruth_rate_hz = {bad}\n\n[[fleet]]\nparams = \"quad\"\n"),
        )
        .unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_mavswarm"))
            .arg("validate")
            .arg(&file)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("s.toml") && err.contains("truth_rate_hz"),
            "{bad}: {err}"
        );
    }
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

/// Issue 23: a scenario's own missions are announced, counted and
/// plotted, and their legs give a tracking error.
#[test]
fn a_scenario_mission_is_counted_tracked_and_plotted() {
    let dir = temp_dir("scenario-mission");
    let run = batch_run(&four_mission_scenario(&dir), &dir, "200");
    let summary = read_summary(&run).unwrap();
    let items: Vec<_> = summary
        .vehicles
        .iter()
        .map(|v| {
            (
                v.kind.as_str(),
                v.mission_items,
                v.mission_items_reached,
                v.mission_complete,
            )
        })
        .collect();
    // quad_square: takeoff, 4 waypoints, RTL; plane_box: takeoff, 4
    // waypoints, a jump; rover 4 waypoints; boat 4 waypoints and RTL.
    assert_eq!(
        items,
        [
            ("multirotor", 6, 6, true),
            ("fixed_wing", 6, 6, true),
            ("rover", 4, 4, true),
            ("boat", 5, 5, true),
        ]
    );
    let events = read_events(&run).unwrap();
    for v in &summary.vehicles {
        let uploaded = events.iter().find_map(|e| match &e.event {
            EventRecord::MissionUploaded {
                items,
                waypoints_ned_m,
            } if e.sysid == v.sysid => Some((*items, waypoints_ned_m.len())),
            _ => None,
        });
        assert!(
            matches!(uploaded, Some((n, w)) if n == v.mission_items && w >= 4),
            "{}: {uploaded:?}",
            v.sysid
        );
    }
    // The legs count: a non-zero tracking error in mission mode, and the
    // cross-track column filled on them.
    for sysid in [1u8, 2] {
        let v = &summary.vehicles[usize::from(sysid) - 1];
        let mission = &v.tracking_by_mode["mission"];
        assert!(
            mission.rows > 100 && mission.rms_m > 0.0,
            "{sysid}: {mission:?}"
        );
        assert!(v.max_tracking_error_m.unwrap() > 0.0);
        let t =
            TruthTable::parse(&std::fs::read_to_string(truth_path(&run, sysid)).unwrap()).unwrap();
        let (mode, cross, seq) = (
            t.column("mode").unwrap(),
            t.numbers("cross_track_m"),
            t.numbers("mission_seq"),
        );
        let on_legs: Vec<f64> = t
            .rows
            .iter()
            .zip(&cross)
            .filter(|(r, _)| r[mode] == "mission")
            .filter_map(|(_, c)| *c)
            .collect();
        assert!(on_legs.len() > 100, "{sysid}: {} leg rows", on_legs.len());
        assert!(on_legs.iter().any(|c| *c > 0.01), "{sysid}");
        assert!(
            seq.iter().flatten().any(|s| *s >= 2.0),
            "{sysid}: mission_seq"
        );
    }
    // vehicles.csv and `mavswarm summary` say the same.
    let csv = std::fs::read_to_string(run.join("vehicles.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().contains(",6,6,1,"), "{csv}");
    let out = mavswarm(&["summary".as_ref(), run.as_os_str()]);
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(
        table.contains("6/6 done") && table.contains("4/4 done"),
        "{table}"
    );
    assert!(table.contains("mission "), "per-mode line: {table}");

    // The plot: per-vehicle maps (a 700 m plane circuit and 20 m loops),
    // each track at least a tenth of its panel, waypoints in, colours
    // kept whatever --vehicles selects.
    let layout = |extra: &[&str]| -> serde_json::Value {
        let (png, json) = (dir.join("p.png"), dir.join("layout.json"));
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "plot".as_ref(),
            run.as_os_str(),
            "--out".as_ref(),
            png.as_os_str(),
            "--layout-json".as_ref(),
            json.as_os_str(),
        ];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        let out = mavswarm(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
    };
    let all = layout(&[]);
    assert_eq!(all["per_vehicle_maps"], true, "{all}");
    let pair = |v: &serde_json::Value| (v[0].as_f64().unwrap(), v[1].as_f64().unwrap());
    for t in all["tracks"].as_array().unwrap() {
        let sysid = t["sysid"].as_u64().unwrap();
        let panel = all["maps"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["sysids"].as_array().unwrap().iter().any(|s| s == sysid))
            .expect("a panel");
        let (e0, e1) = pair(&t["east_m"]);
        let (n0, n1) = pair(&t["north_m"]);
        let (pe0, pe1) = pair(&panel["east_m"]);
        let (pn0, pn1) = pair(&panel["north_m"]);
        let frac = ((e1 - e0) / (pe1 - pe0)).max((n1 - n0) / (pn1 - pn0));
        assert!(frac >= 0.1, "sysid {sysid} spans {frac:.3} of its panel");
        assert!(t["waypoints"].as_array().unwrap().len() >= 4, "{t}");
        let label = t["label"].as_str().unwrap();
        assert!(label.starts_with(&format!("sysid {sysid} ")), "{label}");
        assert!(t["events"].as_u64().unwrap() >= 2, "arm and mode marks");
    }
    let labels: Vec<&str> = all["tracks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["label"].as_str().unwrap())
        .collect();
    assert_eq!(
        labels,
        [
            "sysid 1 multirotor x500",
            "sysid 2 fixed_wing aerosonde",
            "sysid 3 rover sitl_rover",
            "sysid 4 boat otter"
        ]
    );
    let only3 = layout(&["--vehicles", "3"]);
    assert_eq!(only3["tracks"][0]["colour"], all["tracks"][2]["colour"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 23: a vehicle that never arms never has a target: its target
/// columns are empty (not zero) in every row, the mode still written, and
/// the summary has no tracking figures.
#[test]
fn a_run_without_a_target_leaves_the_target_columns_empty() {
    let dir = temp_dir("no-target");
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("idle.toml");
    std::fs::write(&scenario, "[[fleet]]\nparams = \"quad\"\n").unwrap();
    let run = batch_run(&scenario, &dir, "5");
    let t = TruthTable::parse(&std::fs::read_to_string(truth_path(&run, 1)).unwrap()).unwrap();
    assert!(t.rows.len() > 100);
    for c in [
        "target_n_m",
        "target_e_m",
        "target_d_m",
        "tracking_error_m",
        "target_dist_m",
        "cross_track_m",
        "along_track_m",
        "mission_seq",
    ] {
        let i = t.column(c).unwrap();
        assert!(t.rows.iter().all(|r| r[i].is_empty()), "{c} not empty");
    }
    let mode = t.column("mode").unwrap();
    assert!(t.rows.iter().all(|r| !r[mode].is_empty()));
    assert!(t.numbers("battery_v").iter().all(|v| v.unwrap() > 10.0));
    let v = &read_summary(&run).unwrap().vehicles[0];
    assert_eq!(v.max_tracking_error_m, None);
    assert!(v.tracking_by_mode.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 23: the summary's `energy_j` is the battery's: within 1 % of the
/// integral of its voltage × current over every physics step, and its
/// charge used matches the pack's own count.
#[test]
fn energy_j_is_the_integral_of_the_battery_power() {
    use mavswarm::record::summary::SummaryBuilder;
    use mavswarm::vehicle::{Command, Outcome};
    let mut w = mavswarm::validate::multirotor::world_of("quad");
    let frame = *w.frame();
    let dir = temp_dir("energy");
    let rec = Recorder::create(RecordConfig::new(&dir, EPOCH_US)).unwrap();
    // Only its truth decimation: 50 Hz, as a recording samples.
    let tap = mavswarm::sim::tap::Tap::new(rec.sink(), w.dt_s(), 50.0);
    let mut b = SummaryBuilder::new();
    assert_eq!(w.agents[0].command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        w.agents[0].command(Command::Takeoff {
            alt_rel_m: Some(10.0)
        }),
        Outcome::Accepted
    );
    let mut integral_j = 0.0;
    let t0_mah = w.agents[0].battery().consumed_mah();
    b.truth(1, &mavswarm::sim::tap::truth_row(&w.agents[0], &frame));
    for _ in 0..(30.0 / w.dt_s()).round() as usize {
        w.step();
        integral_j += w.agents[0].battery().power_w() * w.dt_s();
        if tap.truth_due(w.time_s()) {
            b.truth(1, &mavswarm::sim::tap::truth_row(&w.agents[0], &frame));
        }
    }
    let v = &b.summary(0, false).vehicles[0];
    assert!(integral_j > 1000.0, "{integral_j}");
    let err = (v.energy_j - integral_j).abs() / integral_j;
    assert!(err < 0.01, "energy_j {} vs {integral_j} J", v.energy_j);
    assert!(v.energy_j > v.shaft_energy_j, "losses and avionics on top");
    let used = w.agents[0].battery().consumed_mah() - t0_mah;
    assert!(
        (v.battery_used_mah - used).abs() / used < 0.01,
        "{} vs {used} mAh",
        v.battery_used_mah
    );
    assert!(v.battery_soc_end.unwrap() < 1.0);
    assert!(v.battery_min_v.unwrap() < w.agents[0].battery().open_circuit_v());
    rec.finish().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}
