//! Issue 26: the default spawn layout places each kind in its own compact
//! block where the kinds' first moves do not cross: the default fleet and
//! a fleet of 500 of each kind keep every pair apart, each kind's block
//! compact (not one line), the boats on the water, every plane's runway
//! clear of the others; and the shipped missions flown together (the real
//! binary, `batch missions/all_kinds.toml`) record no collision.

use std::path::Path;
use std::process::Command;

use mavswarm::params::VehicleKind;
use mavswarm::scenario::Scenario;

/// Closer than this is unsafe at the start, m (the default spacing inside
/// a block is 5 m; the vehicles' collision spheres are ≤ 1.5 m).
const SAFE_M: f64 = 4.9;
/// Blocks of different kinds are at least this far apart, m.
const BLOCK_GAP_M: f64 = 15.0;
/// The length of runway checked ahead of each plane, m (roll and climb-out
/// to well above the other kinds).
const RUNWAY_M: f64 = 500.0;

struct Spot {
    kind: VehicleKind,
    ne: (f64, f64),
    yaw_rad: f64,
}

fn spots(s: &Scenario) -> Vec<Spot> {
    s.vehicles
        .iter()
        .map(|v| Spot {
            kind: v.params.kind(),
            ne: (v.agent.spawn_ned_m.x, v.agent.spawn_ned_m.y),
            yaw_rad: v.agent.spawn_yaw_rad,
        })
        .collect()
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// Distance from `p` to the segment from `a` along `yaw` for `len` m.
fn to_runway(p: (f64, f64), a: (f64, f64), yaw: f64, len: f64) -> f64 {
    let (dn, de) = (yaw.cos(), yaw.sin());
    let t = ((p.0 - a.0) * dn + (p.1 - a.1) * de).clamp(0.0, len);
    dist(p, (a.0 + t * dn, a.1 + t * de))
}

/// Every check of the layout on `s`; `compact`: each kind's bounding box
/// at most this much longer than wide (for blocks of more than 10).
fn check_layout(s: &Scenario, compact: f64) {
    let v = spots(s);
    check_pairs_apart(&v);
    check_compact_blocks(&v, compact);
    check_boats_on_water(s, &v);
    check_runways_clear(&v);
}

/// Every pair apart; pairs of different kinds a block gap apart.
fn check_pairs_apart(v: &[Spot]) {
    for (i, a) in v.iter().enumerate() {
        for b in &v[i + 1..] {
            let d = dist(a.ne, b.ne);
            assert!(
                d >= SAFE_M,
                "{:?} {:?} and {:?} {:?}: {d:.2} m",
                a.kind,
                a.ne,
                b.kind,
                b.ne
            );
            if a.kind != b.kind {
                assert!(
                    d >= BLOCK_GAP_M,
                    "{:?} {:?} and {:?} {:?}: {d:.2} m",
                    a.kind,
                    a.ne,
                    b.kind,
                    b.ne
                );
            }
        }
    }
}

/// Each kind's block of more than 10 at most `compact` times longer than
/// wide, with no other kind inside its bounding box.
fn check_compact_blocks(v: &[Spot], compact: f64) {
    for kind in VehicleKind::ALL {
        let block: Vec<_> = v.iter().filter(|x| x.kind == kind).collect();
        if block.len() <= 10 {
            continue;
        }
        let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
        for x in &block {
            lo = (lo.0.min(x.ne.0), lo.1.min(x.ne.1));
            hi = (hi.0.max(x.ne.0), hi.1.max(x.ne.1));
        }
        let (h, w) = (hi.0 - lo.0, hi.1 - lo.1);
        let aspect = h.max(w) / h.min(w).max(1e-9);
        assert!(
            aspect <= compact,
            "{kind:?}: block {h:.0} m × {w:.0} m, aspect {aspect:.1}"
        );
        // A compact block: no other kind inside its bounding box.
        for o in v.iter().filter(|o| o.kind != kind) {
            let inside = (lo.0..=hi.0).contains(&o.ne.0) && (lo.1..=hi.1).contains(&o.ne.1);
            assert!(
                !inside,
                "{:?} at {:?} inside the {kind:?} block",
                o.kind, o.ne
            );
        }
    }
}

/// Boats on the water, 2 m in from any shore.
fn check_boats_on_water(s: &Scenario, v: &[Spot]) {
    let water = &s.environment.water;
    if !water.is_empty() {
        for b in v.iter().filter(|x| x.kind == VehicleKind::Boat) {
            for (dn, de) in [(0.0, 0.0), (2.0, 0.0), (-2.0, 0.0), (0.0, 2.0), (0.0, -2.0)] {
                assert!(
                    water
                        .at(b.ne.0 + dn, b.ne.1 + de, s.home.alt_msl_m)
                        .is_some(),
                    "boat at {:?} not on the water",
                    b.ne
                );
            }
        }
    }
}

/// Each plane's runway is clear of every other kind and of the planes of
/// other lanes (the planes behind it in its own lane follow it).
fn check_runways_clear(v: &[Spot]) {
    for p in v.iter().filter(|x| x.kind == VehicleKind::FixedWing) {
        for o in v {
            if std::ptr::eq(o, p) {
                continue;
            }
            let d = to_runway(o.ne, p.ne, p.yaw_rad, RUNWAY_M);
            let same_lane = o.kind == VehicleKind::FixedWing && (o.ne.1 - p.ne.1).abs() < 1e-6;
            if !same_lane {
                assert!(
                    d >= 10.0,
                    "{:?} at {:?} is {d:.1} m from the runway of the plane at {:?}",
                    o.kind,
                    o.ne,
                    p.ne
                );
            }
        }
    }
}

#[test]
fn the_default_fleet_is_laid_out_by_kind_and_apart() {
    let s = Scenario::default_fleet();
    check_layout(&s, 1.0);
    let v = spots(&s);
    // The quads where PX4 SITL's scripts expect them: home, 5 m apart east.
    let quads: Vec<_> = v
        .iter()
        .filter(|x| x.kind == VehicleKind::Multirotor)
        .map(|x| x.ne)
        .collect();
    assert_eq!(quads, [(0.0, 0.0), (0.0, 5.0), (0.0, 10.0)]);
}

#[test]
fn a_fleet_of_500_of_each_kind_is_four_compact_blocks() {
    let fleet: Vec<String> = ["quad:500", "plane:500", "rover:500", "boat:500"]
        .iter()
        .map(|s| (*s).to_string())
        .collect();
    let s = Scenario::from_fleet_args(&fleet, Path::new(".")).expect("loads");
    check_layout(&s, 1.5);
    // With water: the boats move onto it, the rest stays put.
    let text = "fleet = []\n\n[[water.area]]\ncircle_ned_m = [-400.0, 600.0]\nradius_m = 150.0\n";
    let wet = Scenario::parse(Path::new("./lake.toml"), text, &fleet).expect("loads");
    check_layout(&wet, 1.5);
    let boats = |s: &Scenario| -> Vec<(f64, f64)> {
        spots(s)
            .iter()
            .filter(|x| x.kind == VehicleKind::Boat)
            .map(|x| x.ne)
            .collect()
    };
    assert_ne!(boats(&s), boats(&wet));
}

#[test]
fn explicit_layouts_and_positions_are_kept() {
    let text = "[spawn]\nlayout = \"line\"\nspacing_m = 10.0\n\n[[fleet]]\nparams = \"quad\"\n\n\
                [[fleet]]\nparams = \"plane\"\n\n[[fleet]]\nparams = \"rover\"\npositions_ned_m = [[7.0, -3.0]]\n";
    let s = Scenario::parse(Path::new("./line.toml"), text, &[]).expect("loads");
    let ne: Vec<_> = spots(&s).iter().map(|x| x.ne).collect();
    assert_eq!(ne, [(0.0, 0.0), (0.0, 10.0), (7.0, -3.0)]);
}

#[test]
fn the_shipped_missions_flown_together_record_no_collision() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario = root.join("missions").join("all_kinds.toml");
    let s = Scenario::load(&scenario).expect("loads");
    check_layout(&s, 1.0);
    let rec = std::env::temp_dir().join(format!("mavswarm-layout-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&rec);
    let out = Command::new(env!("CARGO_BIN_EXE_mavswarm"))
        .args([
            "batch".as_ref(),
            scenario.as_os_str(),
            "--record".as_ref(),
            rec.as_os_str(),
        ])
        .output()
        .expect("run mavswarm");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = rec.join("run-0000");
    let summary = mavswarm::record::read_summary(&run).expect("summary");
    let got: Vec<_> = summary
        .vehicles
        .iter()
        .map(|v| (v.kind.as_str(), v.mission_complete, v.collisions, v.crashed))
        .collect();
    assert_eq!(
        got,
        [
            ("multirotor", true, 0, false),
            ("fixed_wing", true, 0, false),
            ("rover", true, 0, false),
            ("boat", true, 0, false),
        ]
    );
    let events = mavswarm::record::read_events(&run).expect("events");
    let collisions: Vec<_> = events
        .iter()
        .filter(|e| matches!(e.event, mavswarm::record::EventRecord::Collision { .. }))
        .collect();
    assert!(collisions.is_empty(), "{collisions:?}");
    std::fs::remove_dir_all(&rec).ok();
}
