//! Geofences: the stored FENCE list (or the scenario's `[[fence]]`) is
//! enforced per flavor (PX4 GF_ACTION, ArduPilot FENCE_ACTION), once per
//! breach, with the SYS_STATUS geofence bits following it.

use mavswarm::link::ids::{LinkIndex, SystemId};
use std::path::Path;

use mavswarm::env::fence::Breach;
use mavswarm::link::dialect::*;
use mavswarm::link::{Endpoint, Flavor};
use mavswarm::math::Vector3;
use mavswarm::scenario::Scenario;
use mavswarm::vehicle::mission::{AltitudeRef, MissionCommand, MissionTarget};
use mavswarm::vehicle::{Command, Event, FenceAction, FlightMode, MissionItem, MissionType};
use mavswarm::world::World;

use crate::common;
use common::params::{GCS, set};
use common::{run_for, run_for_each, world_of};

/// One quad of `flavor`, 10 m up (armed, holding), with the scenario
/// `extra` sections.
fn world(flavor: &str, extra: &str) -> World {
    let text = format!(
        "[spawn]\nstart_alt_m = 10.0\n{extra}\n[[fleet]]\nparams = \"quad\"\nflavor = \"{flavor}\"\n"
    );
    Scenario::from_text(Path::new("fence.toml"), &text)
        .expect("valid scenario")
        .build_world()
}

const CIRCLE_20: &str =
    "[[fence]]\ntype = \"inclusion\"\ncircle = { center_ned_m = [0.0, 0.0], radius_m = 20.0 }\n";

/// The fence breaches among the events so far.
fn breaches(w: &mut World) -> Vec<(Breach, FenceAction)> {
    w.agents[0]
        .drain_events()
        .filter_map(|e| match e {
            Event::FenceBreach { breach, action } => Some((breach, action)),
            _ => None,
        })
        .collect()
}

fn fly_to(w: &mut World, n: f64, e: f64, alt_m: f64) {
    let out = w.agents[0].command(Command::Reposition {
        pos_ned_m: Vector3::new(n, e, -alt_m),
        yaw_rad: None,
    });
    assert_eq!(out, mavswarm::vehicle::Outcome::Accepted);
}

#[test]
fn px4_holds_once_at_an_inclusion_circle() {
    let mut w = world("px4", CIRCLE_20);
    assert!(w.agents[0].has_fence() && w.agents[0].fence_enabled());
    assert_eq!(w.agents[0].mission().items(MissionType::Fence).len(), 1);
    run_for(&mut w, 2.0);
    assert!(breaches(&mut w).is_empty(), "inside at the start");
    fly_to(&mut w, 40.0, 0.0, 10.0);
    let mut max_n: f64 = 0.0;
    run_for_each(&mut w, 30.0, |w| {
        max_n = max_n.max(w.agents[0].pos_ned_m().x);
    });
    let b = breaches(&mut w);
    assert_eq!(b, [(Breach::OutsideInclusion, FenceAction::Hold)], "once");
    let a = &w.agents[0];
    assert_eq!(a.mode(), FlightMode::Hold);
    let p = a.pos_ned_m();
    assert!(
        p.x > 20.0 && max_n < 28.0,
        "stops near the fence: {p} (max {max_n})"
    );
    assert!(a.vel_ned_mps().norm() < 0.3, "at rest");
    assert!(a.fence_breach().is_some(), "still outside: breached");
}

#[test]
fn ardupilot_returns_to_launch_and_rearms_the_fence_inside() {
    let mut w = world("ardupilot", CIRCLE_20);
    run_for(&mut w, 2.0);
    fly_to(&mut w, 40.0, 0.0, 10.0);
    let mut rtl_at = None;
    run_for_each(&mut w, 20.0, |w| {
        if rtl_at.is_none() && w.agents[0].mode() == FlightMode::ReturnToLaunch {
            rtl_at = Some(w.agents[0].pos_ned_m());
        }
    });
    let p = rtl_at.expect("RTL");
    assert!(p.x > 19.0 && p.x < 23.0, "RTL at the fence: {p}");
    assert_eq!(
        breaches(&mut w),
        [(Breach::OutsideInclusion, FenceAction::ReturnToLaunch)]
    );
    run_for(&mut w, 60.0);
    let a = &w.agents[0];
    assert!(a.fence_breach().is_none(), "back inside");
    assert!(a.pos_ned_m().xy().norm() < 2.0, "home: {}", a.pos_ned_m());
    assert!(breaches(&mut w).is_empty());
}

#[test]
fn exclusion_polygon_is_a_breach_when_entered() {
    let extra = "[[fence]]\ntype = \"exclusion\"\n\
                 polygon_ned_m = [[15.0, -5.0], [25.0, -5.0], [25.0, 5.0], [15.0, 5.0]]\n";
    let mut w = world("px4", extra);
    fly_to(&mut w, 40.0, 0.0, 10.0);
    run_for(&mut w, 30.0);
    assert_eq!(
        breaches(&mut w),
        [(Breach::InsideExclusion { index: 0 }, FenceAction::Hold)]
    );
    let p = w.agents[0].pos_ned_m();
    assert!(p.x > 14.0 && p.x < 23.0, "held near the zone: {p}");
    // Flying east of the zone, off it: no new breach.
    let mut w = world("px4", extra);
    fly_to(&mut w, 0.0, 40.0, 10.0);
    run_for(&mut w, 30.0);
    assert!(breaches(&mut w).is_empty());
}

#[test]
fn max_altitude_is_a_breach_and_its_parameter_sets_it() {
    let mut w = world("px4", "[fence_limits]\nmax_alt_m = 20.0\n");
    assert!(w.agents[0].has_fence());
    assert_eq!(w.agents[0].config().fence.max_alt_m, Some(20.0));
    fly_to(&mut w, 0.0, 0.0, 40.0);
    run_for(&mut w, 30.0);
    let b = breaches(&mut w);
    assert_eq!(b.len(), 1, "{b:?}");
    assert!(matches!(
        b[0],
        (Breach::AboveMaxAltitude { max_alt_m, .. }, FenceAction::Hold) if max_alt_m == 20.0
    ));
    let alt = -w.agents[0].pos_ned_m().z;
    assert!(alt > 20.0 && alt < 25.0, "held just above: {alt}");
}

#[test]
fn gf_action_none_and_fence_enable_zero_do_nothing() {
    for (flavor, name, kind) in [
        ("px4", "GF_ACTION", MavParamType::MAV_PARAM_TYPE_INT32),
        (
            "ardupilot",
            "FENCE_ENABLE",
            MavParamType::MAV_PARAM_TYPE_INT8,
        ),
    ] {
        let mut w = world(flavor, CIRCLE_20);
        let fl = if flavor == "px4" {
            Flavor::Px4
        } else {
            Flavor::Ardupilot
        };
        let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, fl, *w.frame());
        assert_eq!(set(&mut ep, &mut w, name, 0.0, kind), 0.0);
        assert!(!w.agents[0].fence_enabled());
        fly_to(&mut w, 40.0, 0.0, 10.0);
        run_for(&mut w, 30.0);
        assert!(breaches(&mut w).is_empty(), "{flavor}");
        assert!(w.agents[0].pos_ned_m().x > 38.0, "{flavor} flew on");
        assert!(w.agents[0].fence_breach().is_none());
    }
}

#[test]
fn warning_reports_without_changing_mode_and_land_lands() {
    let mut w = world("px4", CIRCLE_20);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    let int32 = MavParamType::MAV_PARAM_TYPE_INT32;
    assert_eq!(set(&mut ep, &mut w, "GF_ACTION", 1.0, int32), 1.0);
    fly_to(&mut w, 40.0, 0.0, 10.0);
    run_for(&mut w, 25.0);
    assert_eq!(
        breaches(&mut w),
        [(Breach::OutsideInclusion, FenceAction::Warn)]
    );
    assert!(w.agents[0].pos_ned_m().x > 38.0);
    assert_eq!(set(&mut ep, &mut w, "GF_ACTION", 5.0, int32), 5.0);
    // Back inside re-arms the check; out again: Land.
    fly_to(&mut w, 0.0, 0.0, 10.0);
    run_for(&mut w, 25.0);
    assert!(w.agents[0].fence_breach().is_none());
    fly_to(&mut w, 40.0, 0.0, 10.0);
    run_for(&mut w, 25.0);
    assert_eq!(
        breaches(&mut w),
        [(Breach::OutsideInclusion, FenceAction::Land)]
    );
    assert!(matches!(
        w.agents[0].mode(),
        FlightMode::Land | FlightMode::Hold
    ));
}

#[test]
fn parameters_have_ranges_and_flavor_codes() {
    let int32 = MavParamType::MAV_PARAM_TYPE_INT32;
    let int8 = MavParamType::MAV_PARAM_TYPE_INT8;
    let real = MavParamType::MAV_PARAM_TYPE_REAL32;
    let mut w = world("px4", "");
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    assert!(!w.agents[0].has_fence(), "no fence without zones or limits");
    assert_eq!(get(&ep, &w, "GF_ACTION"), 2.0, "PX4 default Hold");
    assert_eq!(
        set(&mut ep, &mut w, "GF_ACTION", 6.0, int32),
        2.0,
        "refused"
    );
    assert_eq!(set(&mut ep, &mut w, "GF_ACTION", 3.0, int32), 3.0);
    assert_eq!(
        w.agents[0].config().fence.action,
        FenceAction::ReturnToLaunch
    );
    assert_eq!(set(&mut ep, &mut w, "GF_ACTION", 4.0, int32), 4.0);
    assert_eq!(w.agents[0].config().fence.action, FenceAction::Terminate);
    assert_eq!(set(&mut ep, &mut w, "GF_MAX_VER_DIST", 50.0, real), 50.0);
    assert_eq!(w.agents[0].config().fence.max_alt_m, Some(50.0));
    assert!(w.agents[0].has_fence());
    assert_eq!(
        set(&mut ep, &mut w, "GF_MAX_VER_DIST", -1.0, real),
        50.0,
        "refused"
    );
    assert_eq!(set(&mut ep, &mut w, "GF_MAX_VER_DIST", 0.0, real), 0.0);
    assert!(!w.agents[0].has_fence());

    let mut w = world("ardupilot", "");
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Ardupilot, *w.frame());
    assert_eq!(get(&ep, &w, "FENCE_ACTION"), 1.0, "ArduPilot default RTL");
    assert_eq!(get(&ep, &w, "FENCE_ENABLE"), 1.0);
    assert_eq!(set(&mut ep, &mut w, "FENCE_ACTION", 3.0, int8), 3.0);
    assert_eq!(
        w.agents[0].config().fence.action,
        FenceAction::ReturnToLaunch,
        "SmartRTL is RTL"
    );
    assert_eq!(set(&mut ep, &mut w, "FENCE_ACTION", 4.0, int8), 4.0);
    assert_eq!(w.agents[0].config().fence.action, FenceAction::Hold);
    assert_eq!(set(&mut ep, &mut w, "FENCE_ACTION", 2.0, int8), 2.0);
    assert_eq!(w.agents[0].config().fence.action, FenceAction::Land);
    assert_eq!(
        set(&mut ep, &mut w, "FENCE_ACTION", 7.0, int8),
        2.0,
        "refused"
    );
    assert_eq!(
        set(&mut ep, &mut w, "FENCE_ENABLE", 2.0, int8),
        1.0,
        "refused"
    );
    assert_eq!(set(&mut ep, &mut w, "FENCE_ALT_MAX", 120.0, real), 120.0);
    assert_eq!(
        set(&mut ep, &mut w, "FENCE_ALT_MAX", 20_000.0, real),
        120.0,
        "refused"
    );
}

#[test]
fn sys_status_geofence_bits_follow_the_fence() {
    use mavswarm::link::endpoint::{GEOFENCE_SENSOR, enabled_bits, health_bits, sensor_bits};
    let mut w = world("px4", CIRCLE_20);
    let a = &w.agents[0];
    assert!(sensor_bits(a).contains(GEOFENCE_SENSOR));
    assert!(enabled_bits(a).contains(GEOFENCE_SENSOR));
    assert!(health_bits(a).contains(GEOFENCE_SENSOR));
    fly_to(&mut w, 40.0, 0.0, 10.0);
    run_for(&mut w, 20.0);
    assert!(
        !health_bits(&w.agents[0]).contains(GEOFENCE_SENSOR),
        "breached"
    );
    let plain = world_of(&["quad:1"]);
    assert!(!sensor_bits(&plain.agents[0]).contains(GEOFENCE_SENSOR));
    assert!(!enabled_bits(&plain.agents[0]).contains(GEOFENCE_SENSOR));
}

#[test]
fn an_upload_rebuilds_the_fence_and_a_clear_removes_it() {
    let mut w = world_of(&["quad:1"]);
    let frame = *w.frame();
    let g = frame.to_geo(&Vector3::new(0.0, 0.0, 0.0));
    let target = MissionTarget::Global {
        lat_lon_deg: Some((g.lat_deg, g.lon_deg)),
        alt_m: Some(0.0),
        alt_ref: AltitudeRef::Home,
    };
    let circle = |r: f64| {
        MissionItem::new(
            0,
            MissionCommand::FenceCircle {
                target,
                inclusion: true,
                radius_m: r,
            },
        )
    };
    let a = &mut w.agents[0];
    a.set_mission_items(MissionType::Fence, vec![circle(30.0)], &frame)
        .expect("stored");
    assert_eq!(a.fence().inclusions.len(), 1);
    assert!(a.fence().inclusions[0].contains(29.0, 0.0));
    // A bad radius is refused and the old fence stays.
    assert!(
        a.set_mission_items(MissionType::Fence, vec![circle(-1.0)], &frame)
            .is_err()
    );
    assert_eq!(a.mission().items(MissionType::Fence).len(), 1);
    assert!(a.has_fence());
    a.clear_mission_items(MissionType::Fence);
    assert!(!a.has_fence() && a.fence().is_empty());
}

#[test]
fn scenario_fence_keys_are_checked() {
    for (extra, key) in [
        (
            "[[fence]]\ntype = \"inclusion\"\ncircle = { center_ned_m = [0.0, 0.0], radius_m = -1.0 }\n",
            "fence[0].circle.radius_m",
        ),
        (
            "[[fence]]\ntype = \"inclusion\"\ncircle = { center_ned_m = [0.0, 0.0], radius_m = 5.0 }\n\
             polygon_ned_m = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]\n",
            "fence[0].polygon_ned_m",
        ),
        (
            "[[fence]]\ntype = \"exclusion\"\npolygon_ned_m = [[0.0, 0.0], [1.0, 0.0]]\n",
            "fence[0].polygon_ned_m",
        ),
        (
            "[[fence]]\ntype = \"exclusion\"\npolygon_lat_lon = [[95.0, 0.0], [1.0, 0.0], [0.0, 1.0]]\n",
            "fence[0].polygon_lat_lon",
        ),
        (
            "[[fence]]\ntype = \"exclusion\"\ncircle = { center_ned_m = [0.0, 0.0], radius_m = 5.0 }\nvehicles = [3]\n",
            "fence[0].vehicles[0]",
        ),
        (
            "[fence_limits]\nmax_alt_m = 0.0\n",
            "fence_limits.max_alt_m",
        ),
        (
            "[fence_limits]\nmax_alt_m = 1e5\n",
            "fence_limits.max_alt_m",
        ),
    ] {
        let text = format!("{extra}\n[[fleet]]\nparams = \"quad\"\n");
        let e = Scenario::from_text(Path::new("bad.toml"), &text).expect_err(extra);
        assert_eq!(e.key(), Some(key), "{e}");
        assert!(e.to_string().contains("bad.toml"), "{e}");
    }
}

#[test]
fn scenario_fences_apply_to_the_vehicles_listed() {
    let text = "[[fence]]\ntype = \"inclusion\"\n\
                polygon_lat_lon = [[47.3970, 8.5450], [47.3990, 8.5450], [47.3990, 8.5470], [47.3970, 8.5470]]\n\
                vehicles = [1]\n\
                [[fleet]]\nparams = \"quad\"\ncount = 2\n";
    let w = Scenario::from_text(Path::new("f.toml"), text)
        .expect("valid")
        .build_world();
    assert!(!w.agents[0].has_fence());
    assert_eq!(w.agents[1].mission().items(MissionType::Fence).len(), 4);
    let f = w.agents[1].fence();
    assert_eq!(f.inclusions.len(), 1);
    // Home (47.397742, 8.545594) is inside.
    assert!(f.inclusions[0].contains(0.0, 0.0));
}

fn get(ep: &Endpoint, w: &World, name: &str) -> f64 {
    let mut ep = ep.clone();
    let mut out = Vec::new();
    let mut a = w.agents[0].clone();
    ep.handle(
        &mut a,
        &GCS,
        &MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
        }),
        LinkIndex::GCS,
        &mut out,
    );
    match out.as_slice() {
        [(_, MavMessage::PARAM_VALUE(p))] => ep.params.decode(p.param_type, p.param_value),
        other => panic!("{name}: {other:?}"),
    }
}

#[test]
fn terminate_disarms_in_the_air_and_the_vehicle_falls() {
    let mut w = world("px4", CIRCLE_20);
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    let int32 = MavParamType::MAV_PARAM_TYPE_INT32;
    assert_eq!(set(&mut ep, &mut w, "GF_ACTION", 4.0, int32), 4.0);
    fly_to(&mut w, 40.0, 0.0, 10.0);
    run_for(&mut w, 30.0);
    assert_eq!(
        breaches(&mut w),
        [(Breach::OutsideInclusion, FenceAction::Terminate)]
    );
    let a = &w.agents[0];
    assert!(!a.armed(), "disarmed");
    assert!(a.pos_ned_m().z > -0.5, "on the ground: {}", a.pos_ned_m());
    assert!(a.pos_ned_m().x < 35.0, "fell short of the target");
}

#[test]
fn a_rover_holds_at_the_fence() {
    let text = format!("{CIRCLE_20}\n[[fleet]]\nparams = \"rover\"\n");
    let mut w = Scenario::from_text(Path::new("fence.toml"), &text)
        .expect("valid scenario")
        .build_world();
    assert_eq!(
        w.agents[0].command(Command::Arm),
        mavswarm::vehicle::Outcome::Accepted
    );
    fly_to(&mut w, 40.0, 0.0, 0.0);
    run_for(&mut w, 40.0);
    assert_eq!(
        breaches(&mut w),
        [(Breach::OutsideInclusion, FenceAction::Hold)]
    );
    let p = w.agents[0].pos_ned_m();
    assert!(p.x > 19.0 && p.x < 30.0, "stopped near the fence: {p}");
}
