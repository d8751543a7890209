//! Autopilot personalities (issue 13): what a client can tell of PX4 and
//! ArduPilot in the core: start modes, the mode after takeoff and landing,
//! refusals, the land detector, descent profiles and the tilt limit.

use std::path::Path;

use mavswarm::scenario::Scenario;
use mavswarm::vehicle::{Command, FlightMode, LandedState, Outcome, Setpoint};
use mavswarm::world::World;

use crate::common;
use common::{run_for, run_for_each, world_of};

fn world_flavored(params: &str, flavor: &str) -> World {
    let text = format!("[[fleet]]\nparams = \"{params}\"\nflavor = \"{flavor}\"\n");
    Scenario::parse(Path::new("./personality.toml"), &text, &[])
        .expect("scenario")
        .build_world()
}

fn takeoff(world: &mut World, alt: f64) {
    let a = &mut world.agents[0];
    assert_eq!(a.command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        a.command(Command::Takeoff {
            alt_rel_m: Some(alt)
        }),
        Outcome::Accepted
    );
    run_for(world, 15.0);
}

#[test]
fn start_modes_per_flavor_and_kind() {
    let px4 = world_of(&["quad:1", "rover:1", "plane:1"]);
    for a in &px4.agents {
        assert_eq!(a.mode(), FlightMode::Hold, "PX4 {}", a.name());
    }
    for (params, mode) in [
        ("quad", FlightMode::Stabilized),
        ("rover", FlightMode::Manual),
        ("plane", FlightMode::Manual),
    ] {
        let w = world_flavored(params, "ardupilot");
        assert_eq!(w.agents[0].mode(), mode, "ArduPilot {params}");
    }
}

#[test]
fn ardupilot_arms_in_stabilize_and_guided_takeoff_stays_guided() {
    let mut w = world_flavored("quad", "ardupilot");
    assert_eq!(w.agents[0].mode(), FlightMode::Stabilized);
    assert_eq!(w.agents[0].command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        w.agents[0].command(Command::Disarm { force: false }),
        Outcome::Accepted
    );
    assert_eq!(
        w.agents[0].command(Command::SetMode(FlightMode::Guided)),
        Outcome::Accepted
    );
    takeoff(&mut w, 10.0);
    let a = &w.agents[0];
    assert_eq!(a.mode(), FlightMode::Guided, "mode after takeoff + 15 s");
    assert!((a.pos_ned_m().z + 10.0).abs() < 0.3, "{}", a.pos_ned_m());
    // A position target is flown (no stream needed under ArduPilot).
    let sp = Setpoint {
        pos_ned_m: [Some(10.0), Some(0.0), Some(-10.0)],
        ..Setpoint::default()
    };
    assert_eq!(
        w.agents[0].command(Command::Setpoint(sp)),
        Outcome::Accepted
    );
    run_for(&mut w, 20.0);
    let p = w.agents[0].pos_ned_m();
    assert!(
        (p - mavswarm::math::Vector3::new(10.0, 0.0, -10.0)).norm() < 0.5,
        "{p}"
    );
    assert_eq!(w.agents[0].mode(), FlightMode::Guided);
}

#[test]
fn px4_takeoff_ends_in_hold() {
    let mut w = world_of(&["quad:1"]);
    takeoff(&mut w, 5.0);
    assert_eq!(w.agents[0].mode(), FlightMode::Hold);
}

#[test]
fn ardupilot_refuses_takeoff_in_rtl_and_keeps_rtl_after_disarm() {
    let mut w = world_flavored("quad", "ardupilot");
    w.agents[0].command(Command::SetMode(FlightMode::Guided));
    takeoff(&mut w, 10.0);
    assert_eq!(
        w.agents[0].command(Command::ReturnToLaunch),
        Outcome::Accepted
    );
    run_for(&mut w, 1.0);
    assert_eq!(
        w.agents[0].command(Command::Takeoff {
            alt_rel_m: Some(20.0)
        }),
        Outcome::Failed
    );
    assert_eq!(w.agents[0].mode(), FlightMode::ReturnToLaunch);
    run_for(&mut w, 60.0);
    let a = &w.agents[0];
    assert!(!a.armed(), "disarmed after the RTL landing");
    assert_eq!(a.mode(), FlightMode::ReturnToLaunch, "keeps RTL");
}

#[test]
fn px4_accepts_takeoff_in_air_and_goes_hold_after_landing() {
    let mut w = world_of(&["quad:1"]);
    takeoff(&mut w, 5.0);
    w.agents[0].command(Command::Land);
    run_for(&mut w, 30.0);
    assert!(!w.agents[0].armed());
    assert_eq!(w.agents[0].mode(), FlightMode::Hold);
}

#[test]
fn arming_in_mission_mode_without_mission_is_refused() {
    for flavor in ["px4", "ardupilot"] {
        let text = format!(
            "[[fleet]]\nparams = \"quad\"\nflavor = \"{flavor}\"\nmission = \"missions/quad_square.plan\"\n"
        );
        let mut w = Scenario::parse(Path::new("./personality.toml"), &text, &[])
            .expect("scenario")
            .build_world();
        assert_eq!(
            w.agents[0].command(Command::SetMode(FlightMode::Mission)),
            Outcome::Accepted,
            "{flavor}"
        );
        // The mission is cleared while the vehicle sits in mission mode.
        w.agents[0].clear_mission_items(mavswarm::vehicle::MissionType::Mission);
        assert_eq!(w.agents[0].mode(), FlightMode::Mission);
        assert_eq!(
            w.agents[0].command(Command::Arm),
            Outcome::Failed,
            "{flavor}"
        );
        assert!(!w.agents[0].armed());
    }
}

/// A PX4 quad brought down to the ground by an offboard position setpoint
/// is detected landed and disarms after COM_DISARM_LAND.
#[test]
fn px4_land_detector_in_offboard() {
    let mut w = world_of(&["quad:1"]);
    takeoff(&mut w, 5.0);
    let sp = Setpoint {
        pos_ned_m: [Some(0.0), Some(0.0), Some(0.0)],
        yaw_rad: Some(0.0),
        ..Setpoint::default()
    };
    w.agents[0].command(Command::Setpoint(sp));
    assert_eq!(
        w.agents[0].command(Command::SetMode(FlightMode::Guided)),
        Outcome::Accepted
    );
    let disarm_land = w.agents[0].config().disarm_land_s;
    let mut landed_at = None;
    let mut disarmed_at = None;
    let every = (0.05 / w.dt_s()).round() as usize;
    for k in 0..((30.0 / w.dt_s()) as usize) {
        if k % every == 0 {
            w.agents[0].command(Command::Setpoint(sp));
        }
        w.step();
        let a = &w.agents[0];
        if landed_at.is_none() && a.landed_state() == LandedState::OnGround {
            landed_at = Some(w.time_s());
        }
        if disarmed_at.is_none() && !a.armed() {
            disarmed_at = Some(w.time_s());
            break;
        }
    }
    let (l, d) = (landed_at.expect("landed"), disarmed_at.expect("disarmed"));
    assert!(
        (d - l - disarm_land).abs() < 0.5,
        "landed {l}, disarmed {d}, COM_DISARM_LAND {disarm_land}"
    );
}

fn descent_speeds(w: &mut World) -> Vec<(f64, f64)> {
    let mut trace = Vec::new();
    run_for_each(w, 80.0, |w| {
        let a = &w.agents[0];
        trace.push((-a.pos_ned_m().z, a.vel_ned_mps().z));
    });
    trace
}

fn speed_between(trace: &[(f64, f64)], lo: f64, hi: f64) -> (f64, f64) {
    let v: Vec<f64> = trace
        .iter()
        .filter(|(h, _)| *h > lo && *h < hi)
        .map(|(_, vz)| *vz)
        .collect();
    assert!(!v.is_empty(), "no samples between {lo} and {hi} m");
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (min, max)
}

#[test]
fn px4_rtl_descent_profile() {
    let mut w = world_of(&["quad:1"]);
    takeoff(&mut w, 30.0);
    run_for(&mut w, 10.0);
    w.agents[0].command(Command::ReturnToLaunch);
    let t = descent_speeds(&mut w);
    let (lo, hi) = speed_between(&t, 12.0, 26.0);
    assert!(
        lo > 1.35 && hi < 1.65,
        "MPC_Z_V_AUTO_DN above ALT1: {lo}..{hi}"
    );
    let (lo, hi) = speed_between(&t, 0.5, 4.0);
    assert!(
        lo > 0.6 && hi < 0.8,
        "MPC_LAND_SPEED below ALT2: {lo}..{hi}"
    );
    assert!(!w.agents[0].armed());
}

#[test]
fn ardupilot_land_descent_profile() {
    let mut w = world_flavored("quad", "ardupilot");
    w.agents[0].command(Command::SetMode(FlightMode::Guided));
    takeoff(&mut w, 25.0);
    run_for(&mut w, 10.0);
    w.agents[0].command(Command::Land);
    let t = descent_speeds(&mut w);
    let (lo, hi) = speed_between(&t, 12.0, 22.0);
    assert!(
        lo > 1.35 && hi < 1.7,
        "WPNAV_SPEED_DN above LAND_ALT_LOW: {lo}..{hi}"
    );
    let (lo, hi) = speed_between(&t, 0.5, 8.0);
    assert!(
        lo > 0.4 && hi < 0.6,
        "LAND_SPEED below LAND_ALT_LOW: {lo}..{hi}"
    );
}

/// MAVSDK's offboard_velocity_ned.py: velocities with yaw reversals.
#[test]
fn tilt_limit_holds_under_velocity_and_yaw_reversals() {
    let mut w = world_of(&["quad:1"]);
    takeoff(&mut w, 5.0);
    let tilt_max = w.agents[0].multirotor().unwrap().ctrl.gains.tilt_max_deg;
    let steps: [([f64; 3], f64, f64); 7] = [
        ([0.0, 0.0, -2.0], 0.0, 4.0),
        ([2.0, 0.0, 0.0], 90.0, 4.0),
        ([-2.0, 0.0, 0.0], 270.0, 4.0),
        ([0.0, -2.0, 0.0], 90.0, 4.0),
        ([0.0, 2.0, 0.0], 0.0, 4.0),
        ([0.0, 0.0, 0.0], 180.0, 2.0),
        ([0.0, 0.0, 1.0], 0.0, 4.0),
    ];
    let every = (0.05 / w.dt_s()).round() as usize;
    let mut worst: f64 = 0.0;
    let mut worst_sink: f64 = 0.0;
    let mut first = true;
    for (v, yaw_deg, secs) in steps {
        let sp = Setpoint {
            vel_ned_mps: [Some(v[0]), Some(v[1]), Some(v[2])],
            yaw_rad: Some(yaw_deg.to_radians()),
            ..Setpoint::default()
        };
        for k in 0..((secs / w.dt_s()).round() as usize) {
            if k % every == 0 {
                w.agents[0].command(Command::Setpoint(sp));
                if first {
                    w.agents[0].command(Command::SetMode(FlightMode::Guided));
                    first = false;
                }
            }
            w.step();
            let a = &w.agents[0];
            let q = a.attitude();
            let z = q * mavswarm::math::Vector3::z();
            worst = worst.max(z.z.clamp(-1.0, 1.0).acos().to_degrees());
            if v[2] == 0.0 {
                worst_sink = worst_sink.max(a.vel_ned_mps().z);
            }
        }
    }
    eprintln!("worst tilt {worst:.1}°, worst sink {worst_sink:.2} m/s");
    assert!(
        worst <= tilt_max + 2.0,
        "tilt {worst:.1}° > {tilt_max}° + 2°"
    );
    assert!(
        worst_sink < 0.8,
        "sink {worst_sink:.2} m/s at level setpoints"
    );
}
