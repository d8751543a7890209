//! The writers and the recorder: the documented columns and layout,
//! byte-identical files from identical inputs, errors that name the path,
//! a write error or a full queue at run time, `kill -9`, and a tlog that
//! pymavlink reads.

use super::*;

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

    tlog_stamps_and_frames(&dir);
    truth_shows_the_climb(&dir);
    events_in_order(&dir);
    summary_agrees_with_the_report(&dir, &report);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// tlog: stamps are the epoch plus simulated time; frames parse.
fn tlog_stamps_and_frames(dir: &Path) {
    let bytes = std::fs::read(tlog_path(dir, 1)).unwrap();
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
}

/// Truth: a commanded 10 m climb shows in pos_d_m.
fn truth_shows_the_climb(dir: &Path) {
    let truth = TruthTable::parse(&std::fs::read_to_string(truth_path(dir, 2)).unwrap()).unwrap();
    assert_eq!(truth.rows.len(), 121);
    let d = truth.numbers("pos_d_m");
    assert_eq!(d[0], Some(0.0));
    assert_eq!(d[120], Some(-10.0));
}

/// Events: in order, with non-decreasing times.
fn events_in_order(dir: &Path) {
    let events = read_events(dir).unwrap();
    let of_1: Vec<&EventRecord> = events
        .iter()
        .filter(|e| e.sysid == 1)
        .map(|e| &e.event)
        .collect();
    assert!(matches!(of_1[0], EventRecord::Spawn { .. }));
    assert_eq!(of_1[2], &EventRecord::Arm);
    assert_eq!(of_1.last(), Some(&&EventRecord::Disarm));
    assert!(events.windows(2).all(|w| w[0].t_s <= w[1].t_s));
}

/// Summary: file and report agree; the figures of vehicle 2.
fn summary_agrees_with_the_report(dir: &Path, report: &mavswarm::record::RecordReport) {
    let summary = read_summary(dir).unwrap();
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
            "record::writers::kill_9_child_records_until_killed",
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
