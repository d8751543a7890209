//! A scenario's missions recorded: items counted, tracked and plotted,
//! empty target columns without a target, and the energy as the integral
//! of the battery power.

use super::*;

/// Issue 23: a scenario's own missions are announced, counted and
/// plotted, and their legs give a tracking error.
#[test]
fn a_scenario_mission_is_counted_tracked_and_plotted() {
    let dir = temp_dir("scenario-mission");
    let run = batch_run(&four_mission_scenario(&dir), &dir, "200");
    let summary = missions_are_counted_and_announced(&run);
    legs_give_a_tracking_error(&run, &summary);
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

    plot_layout_shows_every_track(&dir, &run);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every vehicle's mission items counted and reached, and its upload
/// announced with the items and waypoints; the summary.
fn missions_are_counted_and_announced(run: &Path) -> mavswarm::record::RunSummary {
    let summary = read_summary(run).unwrap();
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
    let events = read_events(run).unwrap();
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
    summary
}

/// The legs count: a non-zero tracking error in mission mode, and the
/// cross-track column filled on them.
fn legs_give_a_tracking_error(run: &Path, summary: &mavswarm::record::RunSummary) {
    for sysid in [1u8, 2] {
        let v = &summary.vehicles[usize::from(sysid) - 1];
        let mission = &v.tracking_by_mode["mission"];
        assert!(
            mission.rows > 100 && mission.rms_m > 0.0,
            "{sysid}: {mission:?}"
        );
        assert!(v.max_tracking_error_m.unwrap() > 0.0);
        let t =
            TruthTable::parse(&std::fs::read_to_string(truth_path(run, sysid)).unwrap()).unwrap();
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
}

/// The plot: per-vehicle maps (a 700 m plane circuit and 20 m loops),
/// each track at least a tenth of its panel, waypoints in, colours kept
/// whatever --vehicles selects.
fn plot_layout_shows_every_track(dir: &Path, run: &Path) {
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
