//! Physics tests of the rigid body, the integrator and the multirotor model:
//! hover equilibrium, free fall, torque-free rotation, RK4's order.

use mavswarm::airframe;
use mavswarm::math::{GRAVITY_MPS2, Matrix3, UnitQuaternion, Vector3};
use mavswarm::model::multirotor::{
    MAX_ROTORS, MultirotorEnv, MultirotorModel, MultirotorState, RotorCommand,
};
use mavswarm::model::rigid_body::FreeBody;
use mavswarm::model::{RigidBody, RigidBodyState, rk4_step};
use mavswarm::params::VehicleParams;

fn quad() -> MultirotorModel {
    match airframe::load("quad", std::path::Path::new(".")).expect("built-in quad") {
        VehicleParams::Multirotor(p) => p.model(),
        other => panic!("quad is a multirotor, got {}", other.name()),
    }
}

fn speeds(model: &MultirotorModel, w: f64) -> [f64; MAX_ROTORS] {
    let mut s = [0.0; MAX_ROTORS];
    s[..model.rotor_count()].iter_mut().for_each(|x| *x = w);
    s
}

#[test]
fn hover_trim_carries_the_weight_and_holds_still() {
    let m = quad();
    let w = m.hover_speed_radps();
    let weight = m.body.mass_kg * m.body.gravity_mps2;
    let thrust = m.total_thrust_n(&speeds(&m, w));
    let rel = (thrust - weight).abs() / weight;
    assert!(
        rel < 1e-3,
        "thrust {thrust} N vs weight {weight} N: {rel:e} relative (limit 0.1 %)"
    );
    let mut s = MultirotorState::default();
    s.body.pos_ned_m = Vector3::new(0.0, 0.0, -10.0);
    s.rotor_speed_radps = speeds(&m, w);
    let cmd = RotorCommand(speeds(&m, w));
    let dt = 1.0 / 250.0;
    for _ in 0..2500 {
        m.step(&mut s, &cmd, &MultirotorEnv::default(), dt, 0.0);
    }
    let drift = (s.body.pos_ned_m - Vector3::new(0.0, 0.0, -10.0)).norm();
    assert!(
        drift < 0.01,
        "drifted {drift} m in 10 s at trim (limit 1 cm)"
    );
}

#[test]
fn free_fall_with_rotors_stopped_is_half_g_t_squared() {
    let mut m = quad();
    m.drag_frd_n_per_mps = Vector3::zeros();
    let mut s = MultirotorState::default();
    s.body.pos_ned_m = Vector3::new(0.0, 0.0, -1000.0);
    let dt = 1.0 / 250.0;
    let n = 1000;
    for _ in 0..n {
        m.step(
            &mut s,
            &RotorCommand::default(),
            &MultirotorEnv::default(),
            dt,
            0.0,
        );
    }
    let t = n as f64 * dt;
    let expected = 0.5 * GRAVITY_MPS2 * t * t;
    let fallen = s.body.pos_ned_m.z + 1000.0;
    let rel = (fallen - expected).abs() / expected;
    assert!(
        rel < 1e-6,
        "fell {fallen} m, expected {expected} m: {rel:e} relative (limit 1e-6)"
    );
}

fn spinning_body() -> (FreeBody, RigidBodyState) {
    let inertia = Matrix3::new(
        0.03, 0.002, -0.001, 0.002, 0.05, 0.0015, -0.001, 0.0015, 0.07,
    );
    let mut body = RigidBody::new(1.5, inertia);
    body.gravity_mps2 = 0.0;
    let mut s = RigidBodyState {
        rates_frd_radps: Vector3::new(1.0, 3.0, -0.5),
        ..RigidBodyState::default()
    };
    s.set_attitude(UnitQuaternion::from_euler_angles(0.2, -0.4, 1.0));
    (FreeBody(body), s)
}

#[test]
fn torque_free_body_keeps_its_angular_momentum_and_unit_quaternion() {
    let (model, mut s) = spinning_body();
    let h0 = model.0.angular_momentum_ned(&s);
    let zero = (Vector3::zeros(), Vector3::zeros());
    let dt = 1e-3;
    let mut worst_norm: f64 = 0.0;
    for _ in 0..100_000 {
        s = rk4_step(&model, &s, &zero, dt);
        worst_norm = worst_norm.max((s.quat.norm() - 1.0).abs());
    }
    let h = model.0.angular_momentum_ned(&s);
    let rel = (h - h0).norm() / h0.norm();
    assert!(
        rel < 1e-6,
        "angular momentum changed by {rel:e} relative over 1e5 steps (limit 1e-6)"
    );
    assert!(
        worst_norm < 1e-9,
        "quaternion norm off by {worst_norm:e} (limit 1e-9)"
    );
}

#[test]
fn rk4_error_drops_about_sixteen_fold_when_the_step_halves() {
    let (model, s0) = spinning_body();
    let zero = (Vector3::zeros(), Vector3::zeros());
    let run = |dt: f64, steps: usize| {
        let mut s = s0;
        for _ in 0..steps {
            s = rk4_step(&model, &s, &zero, dt);
        }
        s
    };
    // Reference with a much smaller step; errors measured at t = 2 s.
    let reference = run(2.0 / 32_000.0, 32_000);
    let err = |s: RigidBodyState| {
        (s.rates_frd_radps - reference.rates_frd_radps).norm() + (s.quat - reference.quat).norm()
    };
    let e1 = err(run(2.0 / 100.0, 100));
    let e2 = err(run(2.0 / 200.0, 200));
    let ratio = e1 / e2;
    assert!(
        (12.0..20.0).contains(&ratio),
        "error ratio {ratio} (expected about 16 for a 4th-order method)"
    );
}

#[test]
fn rotor_wrench_follows_equation_10() {
    let m = quad();
    // Front-right rotor (index 0) alone: lifts, rolls left (negative roll),
    // pitches up, and yaws clockwise (it spins counter-clockwise).
    let mut w = [0.0; MAX_ROTORS];
    w[0] = 800.0;
    let (f, mo) = m.rotor_wrench(&w);
    let t = m.thrust_coeff * 800.0 * 800.0;
    assert!((f.z + t).abs() < 1e-12);
    assert!(mo.x < 0.0 && mo.y > 0.0 && mo.z > 0.0, "{mo}");
    let arm = 0.246 / 2f64.sqrt();
    assert!((mo.x + arm * t).abs() < 1e-9 && (mo.y - arm * t).abs() < 1e-9);
}
