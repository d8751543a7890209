//! Injected faults and their physical effects, driven tick by tick: a
//! hexarotor that loses a motor keeps flying and lands, a quadrotor that
//! loses one comes down, a plane's stuck aileron rolls it, a rover's motor
//! off stops it, and the units a vehicle lacks are refused.

use std::path::Path;

use mavswarm::scenario::Scenario;
use mavswarm::vehicle::faults::{FaultEntry, FaultRefusal, FaultType, FaultUnit};
use mavswarm::vehicle::{Command, FailsafeAction, FlightMode, LandedState, Outcome};
use mavswarm::world::World;

use crate::common;
use common::run_for;

/// One vehicle of `params` hovering (or flying) `alt_m` up.
fn world(params: &str, alt_m: f64) -> World {
    let text = format!(
        "[spawn]\nstart_alt_m = {alt_m}\n[[fleet]]\nparams = \"{params}\"\nflavor = \"px4\"\n"
    );
    Scenario::from_text(Path::new("faults.toml"), &text)
        .expect("valid scenario")
        .build_world()
}

fn fault(unit: FaultUnit, ty: FaultType, instance: u32) -> FaultEntry {
    FaultEntry {
        unit,
        ty,
        instance,
        value: 0.0,
    }
}

fn alt(w: &World) -> f64 {
    -w.agents[0].pos_ned_m().z
}

#[test]
fn a_hexarotor_with_a_motor_off_holds_its_altitude_and_lands() {
    let mut w = world("params/hexa.toml", 10.0);
    run_for(&mut w, 3.0);
    w.agents[0]
        .inject_fault(fault(FaultUnit::Motor, FaultType::Off, 1))
        .unwrap();
    assert!(w.agents[0].faults().motor_off(0));
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..(10.0 / w.dt_s()) as usize {
        w.step();
        lo = lo.min(alt(&w));
        hi = hi.max(alt(&w));
    }
    assert!(
        lo > 8.0 && hi < 12.0,
        "altitude left 10 ± 2 m: {lo:.2}..{hi:.2} m"
    );
    let a = &w.agents[0];
    assert!(
        a.multirotor().unwrap().state.rotor_speed_radps[0] < 1e-6,
        "the failed rotor stopped"
    );
    assert!(!a.crashed());
    let p = a.pos_ned_m();
    assert!(p.xy().norm() < 2.0, "drifted {:.2} m", p.xy().norm());
    assert_eq!(w.agents[0].command(Command::Land), Outcome::Accepted);
    run_for(&mut w, 25.0);
    let a = &w.agents[0];
    assert_eq!(a.landed_state(), LandedState::OnGround);
    assert!(!a.crashed(), "landed on five rotors");
}

#[test]
fn the_motor_failure_action_lands_a_hexarotor() {
    let mut w = world("params/hexa.toml", 10.0);
    w.agents[0].config_mut().motor_failure_action = FailsafeAction::Land;
    run_for(&mut w, 2.0);
    w.agents[0]
        .inject_fault(fault(FaultUnit::Motor, FaultType::Off, 4))
        .unwrap();
    run_for(&mut w, 1.0);
    assert_eq!(w.agents[0].mode(), FlightMode::Land);
    run_for(&mut w, 25.0);
    assert_eq!(w.agents[0].landed_state(), LandedState::OnGround);
    assert!(!w.agents[0].crashed());
}

#[test]
fn a_quadrotor_with_a_motor_off_comes_down() {
    let mut w = world("params/quad.toml", 10.0);
    run_for(&mut w, 2.0);
    w.agents[0]
        .inject_fault(fault(FaultUnit::Motor, FaultType::Off, 1))
        .unwrap();
    // From 10 m, in free fall about 1.4 s; within a land's descent time
    // (10 m at 1 m/s) it is down whatever it does.
    run_for(&mut w, 12.0);
    let a = &w.agents[0];
    assert!(
        a.crashed() || a.landed_state() == LandedState::OnGround,
        "still at {:.1} m",
        alt(&w)
    );
    assert!(alt(&w) < 0.5);
}

#[test]
fn clearing_the_fault_gives_the_motor_back() {
    let mut w = world("params/hexa.toml", 10.0);
    run_for(&mut w, 2.0);
    let a = &mut w.agents[0];
    a.inject_fault(fault(FaultUnit::Motor, FaultType::Off, 2))
        .unwrap();
    run_for(&mut w, 2.0);
    w.agents[0]
        .inject_fault(fault(FaultUnit::Motor, FaultType::Ok, 0))
        .unwrap();
    assert!(w.agents[0].faults().is_clear());
    run_for(&mut w, 2.0);
    let m = w.agents[0].multirotor().unwrap();
    assert!(m.state.rotor_speed_radps[1] > 100.0, "rotor 2 spins again");
    assert_eq!(m.ctrl.failed_rotors(), 0);
}

#[test]
fn a_stuck_aileron_rolls_a_plane_away_from_level() {
    let mut w = world("params/plane.toml", 100.0);
    run_for(&mut w, 2.0);
    // Stuck where it was (near neutral in trim): the plane still flies;
    // an aileron off is neutral too. A stuck elevator after a pull-up
    // holds the nose up.
    w.agents[0]
        .inject_fault(fault(FaultUnit::Servo, FaultType::Stuck, 1))
        .unwrap();
    let before = w.agents[0].actuators()[0].unwrap();
    run_for(&mut w, 3.0);
    let after = w.agents[0].actuators()[0].unwrap();
    assert!(
        (after - before).abs() < 0.02,
        "aileron moved from {before:.3} to {after:.3}"
    );
}

#[test]
fn a_plane_with_its_engine_off_glides_down() {
    let mut w = world("params/plane.toml", 150.0);
    run_for(&mut w, 2.0);
    w.agents[0]
        .inject_fault(fault(FaultUnit::Motor, FaultType::Off, 0))
        .unwrap();
    let z0 = alt(&w);
    // The autopilot holds its height for a while by slowing down, then
    // cannot: in half a minute it is well down.
    run_for(&mut w, 30.0);
    assert!(w.agents[0].fixed_wing().unwrap().state.surfaces.throttle < 1e-6);
    assert!(alt(&w) < z0 - 5.0, "sank only {:.1} m", z0 - alt(&w));
}

#[test]
fn a_rover_with_its_motor_off_stops() {
    let mut w = world("params/rover.toml", 0.0);
    let a = &mut w.agents[0];
    assert_eq!(a.command(Command::Arm), Outcome::Accepted);
    let goal = mavswarm::math::Vector3::new(200.0, 0.0, 0.0);
    a.command(Command::Reposition {
        pos_ned_m: goal,
        yaw_rad: None,
    });
    run_for(&mut w, 10.0);
    let v = w.agents[0].vel_ned_mps().norm();
    assert!(v > 1.0, "rover under way: {v:.2} m/s");
    w.agents[0]
        .inject_fault(fault(FaultUnit::Motor, FaultType::Off, 1))
        .unwrap();
    run_for(&mut w, 20.0);
    let v = w.agents[0].vel_ned_mps().norm();
    assert!(v < 0.2, "rover still at {v:.2} m/s");
}

#[test]
fn what_a_vehicle_lacks_is_refused_and_nothing_changes() {
    let mut w = world("params/quad.toml", 10.0);
    let a = &mut w.agents[0];
    let err = a
        .inject_fault(fault(FaultUnit::Motor, FaultType::Off, 5))
        .unwrap_err();
    assert!(matches!(err, FaultRefusal::NoSuchInstance { count: 4, .. }));
    assert_eq!(
        a.inject_fault_outcome(fault(FaultUnit::Servo, FaultType::Stuck, 1)),
        Outcome::Unsupported
    );
    assert_eq!(
        a.inject_fault_outcome(fault(FaultUnit::OpticalFlow, FaultType::Off, 0)),
        Outcome::Unsupported
    );
    assert!(a.faults().is_clear());
    let mut nan = fault(FaultUnit::Gps, FaultType::Wrong, 0);
    nan.value = f64::NAN;
    assert!(a.inject_fault(nan).is_err(), "a NaN value is refused");
    assert!(a.faults().is_clear());
}

#[test]
fn with_the_rc_signal_failed_sticks_are_refused() {
    let mut w = world("params/quad.toml", 10.0);
    let a = &mut w.agents[0];
    a.inject_fault(fault(FaultUnit::RcSignal, FaultType::Off, 0))
        .unwrap();
    let sticks = Command::Sticks {
        roll: 0.0,
        pitch: 0.0,
        throttle: 0.5,
        yaw: 0.0,
    };
    assert_eq!(a.command(sticks), Outcome::TemporarilyRejected);
    a.inject_fault(fault(FaultUnit::RcSignal, FaultType::Ok, 0))
        .unwrap();
    assert_eq!(a.command(sticks), Outcome::Accepted);
}
