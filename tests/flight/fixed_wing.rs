//! Fixed-wing validation against the Aerosonde references
//! (`references.md` C1: `ref_*`) and closed-loop behaviour of the autopilot.
//! Run with `--nocapture` to see the measured figures. The `ref_*` checks
//! are those of `mavswarm validate --report` (`mavswarm::validate::fixed_wing`).

use mavswarm::airframe;
use mavswarm::control::fixed_wing::{FixedWingController, FwTarget, Lateral, Longitudinal, Speed};
use mavswarm::link::ids::{LinkIndex, SystemId};
use mavswarm::math::{Real, Vector3, wrap_pi};
use mavswarm::model::fixed_wing::{FixedWingInput, FixedWingModel, FixedWingState, Surfaces};
use mavswarm::params::{FixedWingParams, VehicleParams};
use mavswarm::scenario::Scenario;
use mavswarm::vehicle::{AttitudeTarget, Command, FlightMode, Outcome, Setpoint};
use mavswarm::world::World;

use crate::common;
use common::{assert_checks, run_for_each};
use mavswarm::validate;

fn plane_params() -> FixedWingParams {
    match airframe::load("plane", std::path::Path::new(".")).expect("built-in plane") {
        VehicleParams::FixedWing(p) => *p,
        other => panic!("not a plane: {}", other.name()),
    }
}

fn model() -> FixedWingModel {
    plane_params().model()
}

#[test]
fn throttle_for_thrust_inverts_the_propeller() {
    // The closed-form inversion gives back the asked thrust at every
    // airspeed the plane flies (and standing still), from 5 % to 95 % of
    // what full throttle gives there.
    let m = model();
    for va in [0.0, 8.0, 15.0, 20.0, 25.0, 30.0, 35.0] {
        let full = m.propeller(va, 1.0).1;
        for k in 1..20 {
            let want = full * f64::from(k) * 0.05;
            let t = m.throttle_for_thrust(va, want);
            let got = m.propeller(va, t).1;
            assert!(
                (got - want).abs() <= 1e-9 * full,
                "{va} m/s: asked {want} N, throttle {t} gives {got} N"
            );
        }
        assert_eq!(m.throttle_for_thrust(va, 2.0 * full), 1.0);
        assert_eq!(m.throttle_for_thrust(va, 0.0), 0.0);
    }
}

#[test]
fn ref_trim_at_25_mps_matches_aerosonde() {
    assert_checks(&validate::fixed_wing::trim());
}

#[test]
fn ref_linear_modes_match_aerosonde() {
    assert_checks(&validate::fixed_wing::modes());
}

#[test]
fn ref_open_loop_from_trim_holds_for_60_s() {
    assert_checks(&validate::fixed_wing::open_loop_trim_hold());
}

#[test]
fn ref_stall_loses_lift() {
    // The static lift curve falls past the stall angle instead of growing.
    let m = model();
    let a0 = m.aero.stall_alpha_rad;
    let (cl_pre, _) = m.lift_drag_coeffs(a0 - 0.1);
    let (cl_post, cd_post) = m.lift_drag_coeffs(a0 + 0.15);
    let (_, cd_pre) = m.lift_drag_coeffs(a0 - 0.1);
    println!("C_L {cl_pre:.3} → {cl_post:.3}, C_D {cd_pre:.3} → {cd_post:.3} across the stall");
    assert!(cl_post < 0.7 * cl_pre, "lift must fall past the stall");
    assert!(cd_post > cd_pre, "drag must rise past the stall");
    let linear = m.aero.c_l0 + m.aero.c_l_alpha * (a0 + 0.15);
    assert!(cl_post < 0.5 * linear);
}

fn step_ctrl(
    m: &FixedWingModel,
    c: &mut FixedWingController,
    s: &mut FixedWingState,
    target: &mut dyn FnMut(&FixedWingState) -> FwTarget,
    seconds: Real,
    mut each: impl FnMut(Real, &FixedWingState),
) {
    let dt = 1.0 / 250.0;
    let every = 2;
    let mut held = s.surfaces;
    let n = (seconds / dt).round() as usize;
    for k in 0..n {
        let apply = held;
        if k % every == 0 {
            let t = target(s);
            held = c.update(m, s, &Vector3::zeros(), &t, dt * every as Real);
        }
        m.step(
            s,
            &FixedWingInput {
                cmd: apply,
                ..FixedWingInput::default()
            },
            dt,
            1.0e6,
        );
        assert!(s.body.is_finite());
        each(k as Real * dt, s);
    }
}

fn trimmed() -> (FixedWingModel, FixedWingController, FixedWingState) {
    let p = plane_params();
    let m = p.model();
    let c = FixedWingController::new(&m, p.control);
    let t = m.trim(25.0).expect("trim");
    let s = t.state(Vector3::new(0.0, 0.0, -100.0), 0.0);
    (m, c, s)
}

#[test]
fn closed_loop_altitude_step_settles() {
    let (m, mut c, mut s) = trimmed();
    let mut tgt = |_: &FixedWingState| FwTarget {
        lateral: Lateral::Course {
            course_rad: 0.0,
            turn_rate_ff_radps: 0.0,
        },
        longitudinal: Longitudinal::AltitudeDown(-120.0),
        speed: Speed::Airspeed(25.0),
    };
    let mut worst_after_30: Real = 0.0;
    let mut overshoot: Real = 0.0;
    let mut settled_at: Real = 0.0;
    step_ctrl(&m, &mut c, &mut s, &mut tgt, 45.0, |t, s| {
        let e = s.body.pos_ned_m.z + 120.0;
        overshoot = overshoot.max(-e);
        if e.abs() >= 2.0 {
            settled_at = t;
        }
        if t >= 30.0 {
            worst_after_30 = worst_after_30.max(e.abs());
        }
    });
    println!(
        "20 m step: within 2 m from {settled_at:.1} s, overshoot {overshoot:.2} m, worst error after 30 s {worst_after_30:.3} m"
    );
    assert!(
        worst_after_30 < 2.0,
        "altitude error {worst_after_30} m after 30 s"
    );
}

#[test]
fn closed_loop_course_change_keeps_altitude() {
    let (m, mut c, mut s) = trimmed();
    let mut tgt = |_: &FixedWingState| FwTarget {
        lateral: Lateral::Course {
            course_rad: std::f64::consts::FRAC_PI_2,
            turn_rate_ff_radps: 0.0,
        },
        longitudinal: Longitudinal::AltitudeDown(-100.0),
        speed: Speed::Airspeed(25.0),
    };
    let mut loss: Real = 0.0;
    let mut course_err = 0.0;
    step_ctrl(&m, &mut c, &mut s, &mut tgt, 30.0, |_, s| {
        loss = loss.max(s.body.pos_ned_m.z + 100.0);
        let v = s.body.vel_ned_mps();
        course_err = wrap_pi(v.y.atan2(v.x) - std::f64::consts::FRAC_PI_2);
    });
    println!(
        "90° turn: largest altitude loss {loss:.2} m, final course error {:.2}°",
        course_err.to_degrees()
    );
    assert!(loss < 5.0, "lost {loss} m in the turn");
    assert!(course_err.abs() < 2f64.to_radians());
}

fn world_of(fleet: &str, start_alt_m: Option<Real>) -> World {
    let mut sc = Scenario::from_fleet_args(&[fleet.to_string()], std::path::Path::new("."))
        .expect("built-in fleet");
    if let Some(alt) = start_alt_m {
        for v in &mut sc.vehicles {
            v.agent.spawn_ned_m.z = -alt;
        }
    }
    sc.build_world()
}

#[test]
fn closed_loop_orbit_radius_is_held() {
    let mut w = world_of("plane:1", Some(80.0));
    let a = &w.agents[0];
    assert!(a.armed());
    assert_eq!(a.mode(), FlightMode::Hold);
    let centre = a.pos_ned_m();
    let radius = plane_params().control.loiter_radius_m;
    run_for_each(&mut w, 60.0, |_| {});
    let mut worst: Real = 0.0;
    let mut alt_worst: Real = 0.0;
    run_for_each(&mut w, 40.0, |w| {
        let p = w.agents[0].pos_ned_m();
        worst = worst.max(((p - centre).xy().norm() - radius).abs());
        alt_worst = alt_worst.max((p.z - centre.z).abs());
    });
    println!("orbit: radius error {worst:.2} m, altitude error {alt_worst:.2} m");
    assert!(worst < 5.0, "orbit radius error {worst} m");
    assert!(alt_worst < 5.0);
}

/// Holds the nose 30° up (attitude pinned, body rates zeroed every step)
/// with the throttle at idle, from trim at 25 m/s; returns the largest α,
/// the largest height gained, and the height change and climb rate at the
/// end of `seconds`.
fn nose_held_high(m: &FixedWingModel, seconds: Real) -> (Real, Real, Real, Real) {
    let t = m.trim(25.0).expect("trim");
    let mut s = t.state(Vector3::new(0.0, 0.0, -300.0), 0.0);
    let pinned = mavswarm::math::from_euler_rpy(0.0, 30f64.to_radians(), 0.0);
    let v_ned = s.body.vel_ned_mps();
    s.body.set_attitude(pinned);
    s.body.set_vel_ned(v_ned);
    let cmd = Surfaces {
        throttle: 0.0,
        ..t.surfaces
    };
    let input = FixedWingInput {
        cmd,
        ..FixedWingInput::default()
    };
    let dt = 1.0 / 250.0;
    let (mut alpha_max, mut gain_max): (Real, Real) = (0.0, 0.0);
    for _ in 0..(seconds / dt).round() as usize {
        m.step(&mut s, &input, dt, 1.0e6);
        let v = s.body.vel_ned_mps();
        s.body.set_attitude(pinned);
        s.body.set_vel_ned(v);
        s.body.rates_frd_radps = Vector3::zeros();
        alpha_max = alpha_max.max(m.air_data(&s.body, &Vector3::zeros()).alpha_rad);
        gain_max = gain_max.max(-300.0 - s.body.pos_ned_m.z);
    }
    (
        alpha_max,
        gain_max,
        -300.0 - s.body.pos_ned_m.z,
        -s.body.vel_ned_mps().z,
    )
}

#[test]
fn closed_loop_stall_with_nose_high_and_idle_gives_no_climb() {
    // With the stall blend (the model as configured).
    let m = model();
    let (alpha_max, gain, dh, climb) = nose_held_high(&m, 12.0);
    println!(
        "stall (nose 30° up, idle): alpha max {:.1}°, peak gain {gain:.1} m, after 12 s {dh:.1} m at {climb:.2} m/s",
        alpha_max.to_degrees()
    );
    // The same airframe without a stall (lift linear in α for ever).
    let mut linear = model();
    linear.aero.stall_alpha_rad = 100.0;
    let (_, gain_lin, dh_lin, _) = nose_held_high(&linear, 12.0);
    println!("without the stall blend: peak gain {gain_lin:.1} m, after 12 s {dh_lin:.1} m");
    assert!(alpha_max > m.aero.stall_alpha_rad, "the wing must stall");
    assert!(
        dh < -20.0,
        "the stalled plane must lose height, changed {dh} m"
    );
    assert!(
        climb < -3.0,
        "the stalled plane must sink, climb rate {climb}"
    );
    // Both zoom at first (kinetic energy traded for height, bounded by
    // V²/2g ≈ 32 m); only the linear-lift model then stays up.
    assert!(gain < 32.0 && gain_lin < 32.0);
    assert!(
        dh_lin > 0.0,
        "the linear-lift control case should hold its height"
    );

    // The autopilot never flies its own modes below the stall margin, and
    // its pitch CAS cannot drive the Aerosonde past the stall (elevator
    // limited): with the nose commanded 30° up at idle, α stays below α₀.
    let mut w = world_of("plane:1", Some(150.0));
    let q = mavswarm::math::from_euler_rpy(0.0, 30f64.to_radians(), 0.0);
    let t = AttitudeTarget {
        attitude: Some(q),
        rates_frd_radps: None,
        thrust: 0.0,
    };
    w.agents[0].command(Command::Attitude(t));
    assert_eq!(
        w.agents[0].command(Command::SetMode(FlightMode::Guided)),
        Outcome::Accepted
    );
    let z0 = w.agents[0].pos_ned_m().z;
    let every = (0.1 / w.dt_s()).round() as usize;
    let mut alpha_cas: Real = 0.0;
    for k in 0..(60.0 / w.dt_s()).round() as usize {
        if k % every == 0 {
            w.agents[0].command(Command::Attitude(t));
        }
        w.step();
        let b = w.agents[0].fixed_wing().unwrap();
        alpha_cas = alpha_cas.max(m.air_data(&b.state.body, &Vector3::zeros()).alpha_rad);
    }
    let dz = z0 - w.agents[0].pos_ned_m().z;
    println!(
        "CAS nose-up at idle, 60 s: alpha max {:.1}°, height change {dz:.1} m",
        alpha_cas.to_degrees()
    );
    assert!(alpha_cas < m.aero.stall_alpha_rad);
    assert!(dz < 0.0, "idle power cannot gain height over a minute");
}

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
fn plane_params_errors_name_the_key() {
    let text = include_str!("../../params/plane.toml").replace("mass_kg = 11.0", "mass_kg = -1.0");
    let v: toml::Value = toml::from_str(&text).unwrap();
    let e = airframe::from_toml_value(
        &airframe::Source {
            file: "plane.toml".into(),
            prefix: String::new(),
        },
        v,
    )
    .unwrap_err();
    assert_eq!(e.key(), Some("airframe.mass_kg"), "{e}");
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
        b.model.stall_speed_mps()
    );
    assert!(floor >= 1.3 * b.model.stall_speed_mps() - 1e-9);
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
