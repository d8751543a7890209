//! The mission files: shipped `.plan` and `.waypoints` files round-trip
//! and agree, a plan's required sections are named, and a scenario's
//! mission, fence and rally reach the vehicle.

use super::*;

fn mission_files(ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("missions")
        .expect("missions/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    v.sort();
    v
}

#[test]
fn shipped_plans_and_waypoints_rewrite_byte_exact() {
    let plans = mission_files("plan");
    let wpls = mission_files("waypoints");
    assert!(plans.len() >= 4 && wpls.len() >= 4, "{plans:?} {wpls:?}");
    for p in &plans {
        let text = std::fs::read_to_string(p).expect("read");
        let plan = mission_file::parse_plan(p, &text).expect("parses");
        assert_eq!(mission_file::write_plan(&plan), text, "{}", p.display());
    }
    for w in &wpls {
        let text = std::fs::read_to_string(w).expect("read");
        assert!(!text.contains('\r') && text.lines().skip(1).all(|l| l.split('\t').count() == 12));
        let plan = mission_file::parse_wpl(w, &text).expect("parses");
        assert_eq!(mission_file::write_wpl(&plan), text, "{}", w.display());
        // WPL → plan → WPL.
        let json = mission_file::write_plan(&plan);
        let back = mission_file::parse_plan(w, &json).expect("own plan parses");
        assert_eq!(
            mission_file::write_wpl(&back),
            text,
            "{} via .plan",
            w.display()
        );
    }
}

#[test]
fn each_plan_and_its_waypoints_hold_the_same_mission_items() {
    for p in mission_files("plan") {
        let w = p.with_extension("waypoints");
        let plan = mission_file::load(&p).expect("plan");
        let wpl = mission_file::load(&w).expect("waypoints beside the plan");
        // A PX4 WPL has no home row, so only ArduPilot files carry home.
        let with_home: &[bool] = if plan.firmware_type == mission_file::FIRMWARE_ARDUPILOT {
            &[false, true]
        } else {
            &[false]
        };
        for &home_item in with_home {
            let a = plan.mission_items(home_item);
            let b = wpl.mission_items(home_item);
            assert_eq!(a.len(), b.len(), "{}", p.display());
            for (x, y) in a.iter().zip(&b) {
                assert_eq!(
                    (x.seq, x.frame, x.command, x.x, x.y, x.autocontinue),
                    (y.seq, y.frame, y.command, y.x, y.y, y.autocontinue),
                    "{}",
                    p.display()
                );
                assert!(x.z == y.z || (x.z.is_nan() && y.z.is_nan()));
                for k in 0..4 {
                    assert!(
                        x.params[k] == y.params[k]
                            || (x.params[k].is_nan() && y.params[k].is_nan()),
                        "{} item {} p{}",
                        p.display(),
                        x.seq,
                        k + 1
                    );
                }
            }
        }
        // The plane's DO_JUMP targets the first waypoint in both.
        for it in plan.mission_items(false) {
            if it.command == cmd::DO_JUMP {
                assert_eq!(it.params[0], 1.0);
            }
        }
    }
}

#[test]
fn plan_requires_geofence_and_rally_and_names_the_key() {
    let p = Path::new("x.plan");
    let text = std::fs::read_to_string("missions/quad_square.plan").expect("read");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("json");
    v.as_object_mut().expect("object").remove("rallyPoints");
    let e = mission_file::parse_plan(p, &v.to_string()).expect_err("rallyPoints is mandatory");
    assert_eq!(e.key(), Some("rallyPoints"));
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("json");
    v["mission"]["items"][2]["params"] = serde_json::json!([1, 2, 3]);
    let e = mission_file::parse_plan(p, &v.to_string()).expect_err("7 params");
    assert_eq!(e.key(), Some("mission.items[2].params"));
    let e = mission_file::parse_wpl(Path::new("x.waypoints"), "QGC WPL 110\n0\t1\t0\n")
        .expect_err("12 fields");
    assert_eq!(e.key(), Some("line 2"));
}

#[test]
fn the_quad_scenario_starts_with_its_mission_fence_and_rally() {
    let s = Scenario::load(Path::new("missions/quad_mission.toml")).expect("loads");
    let w = s.build_world();
    let m = w.agents[0].mission();
    assert!(m.is_valid());
    assert_eq!(m.state(), VState::NotStarted);
    let plan: &MissionPlan = s.vehicles[0].mission.as_ref().expect("mission");
    assert_eq!(m.items(MissionType::Mission).len(), plan.mission.len());
    assert_eq!(
        m.items(MissionType::Fence).len(),
        5,
        "4 polygon vertices and 1 circle"
    );
    assert_eq!(m.items(MissionType::Rally).len(), 1);
    let bad = scenario_error("[[fleet]]\nparams = \"quad\"\nmission = \"missing.plan\"\n");
    assert!(
        bad.contains("fleet[0].mission") && bad.contains("missing.plan"),
        "{bad}"
    );
}

fn scenario_error(text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("mavswarm-mission-err-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let f = dir.join("bad.toml");
    std::fs::write(&f, text).expect("write");
    Scenario::load(&f).expect_err("must fail").to_string()
}
