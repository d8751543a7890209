//! The plane as a vehicle of a world: takeoff from a runway, guided
//! orbits, landing and hard touchdowns, attitude targets, speed changes,
//! catapult launch, RTL, parking in wind and after landing, and its
//! MAVLink endpoint.

use super::*;
use mavswarm::link::ids::{LinkIndex, SystemId};

#[test]
fn takeoff_from_runway_then_hold() {
    let mut w = world_of("plane:1", None);
    let a = &mut w.agents[0];
    assert_eq!(a.command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        a.command(Command::Takeoff {
            alt_rel_m: Some(40.0)
        }),
        Outcome::Accepted
    );
    let mut lift_off = None;
    run_for_each(&mut w, 40.0, |w| {
        if lift_off.is_none() && w.agents[0].pos_ned_m().z < -0.5 {
            lift_off = Some((w.time_s(), w.agents[0].pos_ned_m().x));
        }
    });
    let a = &w.agents[0];
    println!(
        "lift-off {lift_off:?}, mode {:?}, z {:.1}",
        a.mode(),
        a.pos_ned_m().z
    );
    assert!(lift_off.is_some(), "never left the ground");
    assert_eq!(
        a.mode(),
        FlightMode::Hold,
        "takeoff should complete into Hold"
    );
    assert!((a.pos_ned_m().z + 40.0).abs() < 3.0);
}

#[test]
fn guided_global_style_setpoint_orbits_target() {
    let mut w = world_of("plane:1", Some(60.0));
    let target = Vector3::new(500.0, 0.0, -60.0);
    let sp = Setpoint {
        pos_ned_m: [Some(target.x), Some(target.y), Some(target.z)],
        ..Setpoint::default()
    };
    let every = (0.2 / w.dt_s()).round() as usize;
    w.agents[0].command(Command::Setpoint(sp));
    assert_eq!(
        w.agents[0].command(Command::SetMode(FlightMode::Guided)),
        Outcome::Accepted
    );
    let radius = plane_params().control.loiter_radius_m;
    let mut worst: Real = 0.0;
    let n = (90.0 / w.dt_s()) as usize;
    for k in 0..n {
        if k.is_multiple_of(every) {
            w.agents[0].command(Command::Setpoint(sp));
        }
        w.step();
        if w.time_s() > 60.0 {
            let p = w.agents[0].pos_ned_m();
            worst = worst.max(
                ((p - target).xy().norm() - radius)
                    .abs()
                    .max((p.z - target.z).abs()),
            );
        }
    }
    println!("guided orbit: worst radius/altitude error {worst:.2} m");
    assert_eq!(w.agents[0].mode(), FlightMode::Guided);
    assert!(worst < 5.0);
}

#[test]
fn landing_touches_down_on_the_runway_and_disarms() {
    let mut w = world_of("plane:1", Some(40.0));
    assert_eq!(w.agents[0].command(Command::Land), Outcome::Accepted);
    let mut touchdown = None;
    let mut last_air_vel = Vector3::zeros();
    run_for_each(&mut w, 240.0, |w| {
        let a = &w.agents[0];
        if touchdown.is_none() {
            if a.pos_ned_m().z >= -1e-6 {
                // The sink rate is the last one in the air (contact removes it).
                touchdown = Some((w.time_s(), a.pos_ned_m(), last_air_vel));
            } else {
                last_air_vel = a.vel_ned_mps();
            }
        }
    });
    let a = &w.agents[0];
    let (t_td, p, v) = touchdown.expect("never touched down");
    println!(
        "landing: touchdown at {t_td:.1} s, {:.1} m past the aim point, {:.2} m off the centre line, sink {:.2} m/s, groundspeed {:.1} m/s; stopped at {:.1} m, armed {}",
        p.x,
        p.y,
        v.z,
        v.xy().norm(),
        a.pos_ned_m().x,
        a.armed()
    );
    assert!(!a.fixed_wing().unwrap().crashed, "crashed on landing");
    assert!(
        p.y.abs() < 10.0,
        "touchdown {:.1} m off the runway centre line",
        p.y
    );
    assert!(v.z > 0.0 && v.z < 1.0, "touchdown sink {} m/s", v.z);
    assert!(!a.armed(), "disarms after landing");
}

#[test]
fn hard_touchdown_is_a_crash() {
    let mut w = world_of("plane:1", Some(30.0));
    // Nose down, full throttle into the ground.
    let q = mavswarm::math::from_euler_rpy(0.0, -30f64.to_radians(), 0.0);
    let t = AttitudeTarget {
        attitude: Some(q),
        rates_frd_radps: None,
        thrust: 1.0,
    };
    let a = &mut w.agents[0];
    a.command(Command::Attitude(t));
    assert_eq!(
        a.command(Command::SetMode(FlightMode::Guided)),
        Outcome::Accepted
    );
    let every = (0.2 / w.dt_s()).round() as usize;
    let n = (20.0 / w.dt_s()) as usize;
    for k in 0..n {
        if k % every == 0 {
            w.agents[0].command(Command::Attitude(t));
        }
        w.step();
    }
    let a = &w.agents[0];
    assert!(a.fixed_wing().unwrap().crashed);
    assert!(!a.armed());
    assert!(a.vel_ned_mps().norm() < 1e-9, "a crash stops the vehicle");
}

#[test]
fn attitude_target_bank_is_followed() {
    let mut w = world_of("plane:1", Some(100.0));
    let q = mavswarm::math::from_euler_rpy(30f64.to_radians(), 5f64.to_radians(), 0.0);
    let t = AttitudeTarget {
        attitude: Some(q),
        rates_frd_radps: None,
        thrust: 0.8,
    };
    w.agents[0].command(Command::Attitude(t));
    assert_eq!(
        w.agents[0].command(Command::SetMode(FlightMode::Guided)),
        Outcome::Accepted
    );
    let every = (0.1 / w.dt_s()).round() as usize;
    let n = (10.0 / w.dt_s()) as usize;
    for k in 0..n {
        if k % every == 0 {
            w.agents[0].command(Command::Attitude(t));
        }
        w.step();
    }
    let (roll, pitch, _) = w.agents[0].attitude().euler_angles();
    println!(
        "attitude target: roll {:.2}°, pitch {:.2}°",
        roll.to_degrees(),
        pitch.to_degrees()
    );
    assert!((roll.to_degrees() - 30.0).abs() < 3.0);
    assert!((pitch.to_degrees() - 5.0).abs() < 3.0);
}

#[test]
fn change_speed_never_goes_below_the_stall_margin() {
    let mut w = world_of("plane:1", Some(100.0));
    assert_eq!(
        w.agents[0].command(Command::ChangeSpeed {
            speed_mps: Some(5.0)
        }),
        Outcome::Accepted
    );
    run_for_each(&mut w, 40.0, |_| {});
    let b = w.agents[0].fixed_wing().unwrap();
    let floor = b.ctrl.airspeed_floor_mps();
    let va = w.agents[0].airspeed_mps();
    println!(
        "stall speed {:.2} m/s, floor {floor:.2} m/s, airspeed {va:.2}",
        b.model().stall_speed_mps()
    );
    assert!(floor >= 1.3 * b.model().stall_speed_mps() - 1e-9);
    assert!(va > floor - 1.0, "airspeed {va} below the floor {floor}");
}

#[test]
fn catapult_launch_climbs_out() {
    let mut p = plane_params();
    p.flight.launch = mavswarm::params::fixed_wing::LaunchMethod::Catapult;
    let agent = mavswarm::vehicle::Agent::new(
        &VehicleParams::FixedWing(Box::new(p)),
        mavswarm::vehicle::AgentConfig::default(),
    );
    let mut w = World::new(mavswarm::scenario::DEFAULT_HOME, 250.0, vec![agent]);
    let a = &mut w.agents[0];
    assert_eq!(a.command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        a.command(Command::Takeoff {
            alt_rel_m: Some(35.0)
        }),
        Outcome::Accepted
    );
    run_for_each(&mut w, 40.0, |_| {});
    let a = &w.agents[0];
    println!(
        "catapult: mode {:?}, z {:.1} m, x {:.1} m",
        a.mode(),
        a.pos_ned_m().z,
        a.pos_ned_m().x
    );
    assert!(!a.fixed_wing().unwrap().crashed);
    assert_eq!(a.mode(), FlightMode::Hold);
    assert!((a.pos_ned_m().z + 35.0).abs() < 3.0);
}

#[test]
fn rtl_orbits_home_at_rtl_altitude() {
    let mut w = world_of("plane:1", Some(50.0));
    // Fly away first.
    w.agents[0].command(Command::Reposition {
        pos_ned_m: Vector3::new(600.0, 300.0, -50.0),
        yaw_rad: None,
    });
    run_for_each(&mut w, 30.0, |_| {});
    assert_eq!(
        w.agents[0].command(Command::ReturnToLaunch),
        Outcome::Accepted
    );
    let rtl_alt = w.agents[0].config().rtl_alt_m;
    let radius = plane_params().control.loiter_radius_m;
    run_for_each(&mut w, 90.0, |_| {});
    let mut worst: Real = 0.0;
    run_for_each(&mut w, 20.0, |w| {
        let p = w.agents[0].pos_ned_m();
        let e_r = (p.xy().norm() - radius).abs();
        let e_z = (p.z + rtl_alt.max(50.0)).abs();
        worst = worst.max(e_r.max(e_z));
    });
    println!("RTL orbit error {worst:.2} m");
    assert_eq!(w.agents[0].mode(), FlightMode::ReturnToLaunch);
    assert!(worst < 5.0);
}

#[test]
fn endpoint_speaks_fixed_wing() {
    use mavlink::MessageData;
    use mavswarm::link::dialect::*;
    use mavswarm::link::{Endpoint, Flavor};
    let mut w = world_of("plane:1", Some(80.0));
    let frame = *w.frame();
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, frame);
    let a = &mut w.agents[0];
    let MavMessage::HEARTBEAT(hb) = ep.heartbeat(a) else {
        panic!("heartbeat")
    };
    assert_eq!(hb.mavtype, MavType::MAV_TYPE_FIXED_WING);
    let Some(MavMessage::VFR_HUD(hud)) = ep.message(a, VFR_HUD_DATA::ID) else {
        panic!("VFR_HUD")
    };
    assert!(
        (f64::from(hud.airspeed) - 25.0).abs() < 1e-3,
        "{}",
        hud.airspeed
    );
    assert!(hud.throttle > 50 && hud.throttle < 100);
    let header = mavlink::MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    let mut out = Vec::new();
    // Rates-only attitude target with an all-zero quaternion (masked).
    let msg = MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        target_system: 1,
        target_component: 1,
        q: [0.0; 4],
        body_roll_rate: 0.1,
        thrust: 0.6,
        type_mask: AttitudeTargetTypemask::from_bits_truncate(128 | 6),
        ..SET_ATTITUDE_TARGET_DATA::default()
    });
    ep.handle(a, &header, &msg, LinkIndex::GCS, &mut out);
    assert_eq!(ep.stats.rejected_setpoints, 0);
    // DO_CHANGE_SPEED and DO_REPOSITION are acknowledged as accepted.
    for (cmd, p) in [
        (
            MavCmd::MAV_CMD_DO_CHANGE_SPEED,
            [0.0, 20.0, -1.0, 0.0, 0.0, 0.0, 0.0],
        ),
        (
            MavCmd::MAV_CMD_DO_REPOSITION,
            [-1.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, 600.0],
        ),
    ] {
        out.clear();
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            target_system: 1,
            target_component: 1,
            command: cmd,
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            confirmation: 0,
        });
        ep.handle(a, &header, &msg, LinkIndex::GCS, &mut out);
        let ack = out.iter().find_map(|(_, m)| match m {
            MavMessage::COMMAND_ACK(k) => Some(k.result),
            _ => None,
        });
        assert_eq!(ack, Some(MavResult::MAV_RESULT_ACCEPTED), "{cmd:?}");
    }
    // The reposition (keep position, 600 m AMSL = 112 m above home) holds.
    assert_eq!(a.mode(), FlightMode::Hold);
    run_for_each(&mut w, 60.0, |_| {});
    let alt = -w.agents[0].pos_ned_m().z;
    println!("reposition to 600 m AMSL: altitude above home {alt:.2} m");
    assert!((alt - 112.0).abs() < 2.0, "{alt}");
}

/// A disarmed plane at rest on its wheels parks: its autopilot and physics
/// stop (it draws only the avionics' current), the brakes hold it in a
/// gusty 8 m/s wind, and it leaves the park when armed for a takeoff.
#[test]
fn disarmed_plane_parks_in_wind_and_takes_off_after() {
    let mut w = world_of("plane:1", None).with_environment(
        7,
        mavswarm::env::wind::WindConfig {
            wind_ned_mps: [6.0, 5.0, 0.0],
            gust_std_mps: 1.5,
            gust_tau_s: 2.0,
            ..Default::default()
        },
    );
    w.step();
    let a = &w.agents[0];
    assert!(a.parked(), "a plane placed disarmed at rest parks at once");
    let (pos, att) = (a.pos_ned_m(), a.attitude());
    let soc = a.battery().soc();
    common::run_for(&mut w, 10.0);
    let a = &w.agents[0];
    assert!(a.parked());
    assert_eq!(a.pos_ned_m(), pos, "held where it stood");
    assert_eq!(a.attitude(), att);
    assert_eq!(a.vel_ned_mps(), Vector3::zeros());
    assert_eq!(a.throttle(), 0.0);
    assert!(a.battery().soc() < soc, "the avionics still draw");
    let a = &mut w.agents[0];
    assert_eq!(a.command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        a.command(Command::Takeoff {
            alt_rel_m: Some(30.0)
        }),
        Outcome::Accepted
    );
    common::run_for(&mut w, 40.0);
    let a = &w.agents[0];
    assert!(!a.parked());
    assert!(
        a.pos_ned_m().z < -25.0,
        "took off from the park: z {:.1} m",
        a.pos_ned_m().z
    );
}

/// After a landing and the auto-disarm, the surfaces ease back to neutral
/// and the plane parks where it stopped; parked, it stays bit for bit.
#[test]
fn plane_parks_after_landing_and_disarming() {
    let mut w = world_of("plane:1", Some(40.0));
    assert_eq!(w.agents[0].command(Command::Land), Outcome::Accepted);
    let mut parked_at = None;
    run_for_each(&mut w, 300.0, |w| {
        if parked_at.is_none() && w.agents[0].parked() {
            parked_at = Some(w.time_s());
        }
    });
    let a = &w.agents[0];
    let t = parked_at.expect("never parked after the landing");
    assert!(
        !a.armed() && a.parked(),
        "parked at {t:.1} s, then unparked"
    );
    let pos = a.pos_ned_m();
    common::run_for(&mut w, 5.0);
    assert_eq!(w.agents[0].pos_ned_m(), pos);
}
