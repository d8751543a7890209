//! Autopilot and mixer tests: the step-response spec of the multirotor
//! cascade, takeoff and landing, and the mixer's round trip.

use mavswarm::control::mixer::{Mixer, Wrench};
use mavswarm::model::multirotor::MAX_ROTORS;
use mavswarm::scenario::Scenario;
use mavswarm::vehicle::{Command, FlightMode, LandedState};
use mavswarm::world::World;

use crate::common;
use common::{assert_checks, run_for, world_of};

fn takeoff(world: &mut World, alt: f64) {
    let a = &mut world.agents[0];
    assert_eq!(
        a.command(Command::Arm),
        mavswarm::vehicle::Outcome::Accepted
    );
    assert_eq!(
        a.command(Command::Takeoff {
            alt_rel_m: Some(alt)
        }),
        mavswarm::vehicle::Outcome::Accepted
    );
    run_for(world, 12.0);
    let z = world.agents[0].pos_ned_m().z;
    assert!((z + alt).abs() < 0.3, "takeoff altitude {z}");
}

#[test]
fn step_of_10_m_settles_within_half_a_metre_in_10_s_with_little_overshoot() {
    assert_checks(&mavswarm::validate::multirotor::step_response());
}

#[test]
fn land_descends_and_disarms_on_the_ground() {
    let mut w = world_of(&["quad:1"]);
    takeoff(&mut w, 5.0);
    assert_eq!(
        w.agents[0].command(Command::Land),
        mavswarm::vehicle::Outcome::Accepted
    );
    run_for(&mut w, 15.0);
    let a = &w.agents[0];
    assert_eq!(a.landed_state(), LandedState::OnGround);
    assert!(!a.armed(), "disarmed after touchdown");
    assert!(
        a.pos_ned_m().z.abs() < 1e-9,
        "resting on the ground: {}",
        a.pos_ned_m()
    );
}

#[test]
fn vehicle_on_the_ground_never_sinks_and_rests_when_disarmed() {
    let mut w = world_of(&["quad:1"]);
    run_for(&mut w, 3.0);
    let a = &w.agents[0];
    assert_eq!(a.pos_ned_m().z, 0.0);
    assert_eq!(a.landed_state(), LandedState::OnGround);
}

#[test]
fn mixer_round_trips_a_wrench() {
    let s = Scenario::from_fleet_args(
        &["hexa:1".to_string(), "quad:1".to_string()],
        std::path::Path::new("."),
    )
    .unwrap();
    for v in &s.vehicles {
        let mavswarm::params::VehicleParams::Multirotor(p) = &v.params else {
            panic!("multirotor fleet");
        };
        let m = p.model();
        let mixer = Mixer::new(&m.rotors, m.thrust_coeff, m.torque_coeff);
        let w = Wrench {
            thrust_n: 22.0,
            moment_frd_nm: [0.3, -0.2, 0.05],
        };
        let t = mixer.mix_unlimited(&w);
        let back = mixer.wrench_of(&t);
        assert!((back.thrust_n - w.thrust_n).abs() < 1e-9);
        for k in 0..3 {
            assert!(
                (back.moment_frd_nm[k] - w.moment_frd_nm[k]).abs() < 1e-9,
                "{back:?}"
            );
        }
        // The limited mixer gives the same when nothing saturates.
        let tl = mixer.mix(&w, 0.0, 100.0);
        for i in 0..MAX_ROTORS {
            assert!((tl[i] - t[i]).abs() < 1e-9);
        }
    }
}

#[test]
fn mixer_keeps_roll_and_pitch_when_saturated() {
    let s = Scenario::from_fleet_args(&["quad:1".to_string()], std::path::Path::new(".")).unwrap();
    let mavswarm::params::VehicleParams::Multirotor(p) = &s.vehicles[0].params else {
        panic!("multirotor fleet");
    };
    let m = p.model();
    let mixer = Mixer::new(&m.rotors, m.thrust_coeff, m.torque_coeff);
    let t_max = m.thrust_coeff * m.speed_max_radps.powi(2);
    // Near full collective with a roll demand and a large yaw demand.
    let w = Wrench {
        thrust_n: 4.0 * t_max * 0.95,
        moment_frd_nm: [0.5, 0.0, 0.3],
    };
    let t = mixer.mix(&w, 0.0, t_max);
    let got = mixer.wrench_of(&t);
    assert!(
        (got.moment_frd_nm[0] - 0.5).abs() < 1e-9,
        "roll kept: {got:?}"
    );
    assert!(got.moment_frd_nm[2].abs() < 0.3, "yaw reduced: {got:?}");
    assert!(t[..4].iter().all(|&x| x <= t_max + 1e-9 && x >= -1e-9));
}

#[test]
fn attitude_target_is_followed_with_the_commanded_thrust() {
    use mavswarm::math::{UnitQuaternion, Vector3};
    use mavswarm::vehicle::AttitudeTarget;
    let mut w = world_of(&["quad:1"]);
    takeoff(&mut w, 10.0);
    let hover = {
        let m = &w.agents[0].multirotor().unwrap().model;
        let t_max = m.rotor_count() as f64 * m.thrust_coeff * m.speed_max_radps.powi(2);
        // The rotors' maximum thrust falls with the density of the air at
        // home's 488 m (ISA): hover takes a larger share of it.
        m.body.mass_kg * m.body.gravity_mps2 / (t_max * w.agents[0].air().density_ratio())
    };
    let roll = 15f64.to_radians();
    let t = AttitudeTarget {
        attitude: Some(UnitQuaternion::from_euler_angles(roll, 0.0, 0.3)),
        rates_frd_radps: None,
        thrust: hover / roll.cos(),
    };
    let a = &mut w.agents[0];
    a.config_mut().setpoint_timeout_s = f64::INFINITY;
    assert_eq!(
        a.command(Command::Attitude(t)),
        mavswarm::vehicle::Outcome::Accepted
    );
    assert_eq!(
        a.command(Command::SetMode(FlightMode::Guided)),
        mavswarm::vehicle::Outcome::Accepted
    );
    run_for(&mut w, 2.0);
    let (r, p, y) = w.agents[0].attitude().euler_angles();
    assert!(
        (r - roll).abs() < 1f64.to_radians(),
        "roll {:.2}°",
        r.to_degrees()
    );
    assert!(p.abs() < 1f64.to_radians(), "pitch {:.2}°", p.to_degrees());
    assert!(
        (y - 0.3).abs() < 2f64.to_radians(),
        "yaw {:.2}°",
        y.to_degrees()
    );
    // Tilted thrust with its vertical part equal to the weight: altitude kept.
    let vz = w.agents[0].vel_ned_mps().z;
    assert!(vz.abs() < 0.5, "vertical speed {vz}");
    // Body rates only (all-zero quaternion masked): a yaw rate of 0.5 rad/s.
    let rates = AttitudeTarget {
        attitude: None,
        rates_frd_radps: Some(Vector3::new(0.0, 0.0, 0.5)),
        thrust: hover,
    };
    w.agents[0].command(Command::Attitude(rates));
    run_for(&mut w, 1.0);
    let wz = w.agents[0].rates_frd_radps().z;
    assert!((wz - 0.5).abs() < 0.05, "yaw rate {wz}");
}
