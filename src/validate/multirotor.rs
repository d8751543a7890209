//! Multirotor model and autopilot checks: hover trim, free fall, the
//! torque-free rigid body, RK4's order and the position step response.

use super::Check;
use crate::math::{GRAVITY_MPS2, Matrix3, Real, UnitQuaternion, Vector3};
use crate::model::multirotor::{
    MAX_ROTORS, MultirotorEnv, MultirotorModel, MultirotorState, RotorCommand,
};
use crate::model::rigid_body::FreeBody;
use crate::model::{RigidBody, RigidBodyState, rk4_step};
use crate::params::VehicleParams;
use crate::vehicle::{Command, FlightMode, Outcome, Setpoint};
use crate::world::World;

const G: &str = "multirotor";

/// The built-in quad's model.
pub fn quad() -> MultirotorModel {
    model_of("quad")
}

fn model_of(name: &str) -> MultirotorModel {
    match crate::airframe::load(name, std::path::Path::new(".")).expect("built-in airframe") {
        VehicleParams::Multirotor(p) => p.model(),
        other => panic!("{name} is a multirotor, got {}", other.name()),
    }
}

fn speeds(model: &MultirotorModel, w: Real) -> [Real; MAX_ROTORS] {
    let mut s = [0.0; MAX_ROTORS];
    s[..model.rotor_count()].iter_mut().for_each(|x| *x = w);
    s
}

/// Hover trim of the quad and hexa: thrust at the hover speed equals the
/// weight, and 10 s at trim from 10 m drifts less than 1 cm.
pub fn hover() -> Vec<Check> {
    let mut out = Vec::new();
    for name in ["quad", "hexa"] {
        let m = model_of(name);
        let w = m.hover_speed_radps();
        let weight = m.body.mass_kg * m.body.gravity_mps2;
        let thrust = m.total_thrust_n(&speeds(&m, w));
        out.push(Check::rel(
            G,
            &format!("{name} hover thrust = weight m g"),
            "Newton (eq. 1, 10)",
            thrust,
            weight,
            1e-3,
            "N",
        ));
        let mut s = MultirotorState::default();
        s.body.pos_ned_m = Vector3::new(0.0, 0.0, -10.0);
        s.rotor_speed_radps = speeds(&m, w);
        let cmd = RotorCommand(speeds(&m, w));
        let dt = 1.0 / 250.0;
        for _ in 0..2500 {
            m.step(&mut s, &cmd, &MultirotorEnv::default(), dt, 0.0);
        }
        let drift = (s.body.pos_ned_m - Vector3::new(0.0, 0.0, -10.0)).norm();
        out.push(Check::within(
            G,
            &format!("{name} drift in 10 s at hover trim"),
            "0 m (equilibrium)",
            "Newton (eq. 1)",
            drift,
            Real::NEG_INFINITY,
            0.01,
            "m",
        ));
    }
    out
}

/// Free fall with the rotors stopped and no drag: ½ g t² after 4 s.
pub fn free_fall() -> Vec<Check> {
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
    let t = n as Real * dt;
    let expected = 0.5 * GRAVITY_MPS2 * t * t;
    let fallen = s.body.pos_ned_m.z + 1000.0;
    vec![Check::rel(
        G,
        "free fall in 4 s = ½ g t²",
        "kinematics (eq. 1, 2, 6)",
        fallen,
        expected,
        1e-6,
        "m",
    )]
}

/// The torque-free test body: asymmetric inertia with products, spinning
/// about all three axes.
pub fn spinning_body() -> (FreeBody, RigidBodyState) {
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

fn rotational_energy_j(body: &RigidBody, s: &RigidBodyState) -> Real {
    0.5 * s
        .rates_frd_radps
        .dot(&(body.inertia_kg_m2() * s.rates_frd_radps))
}

/// Torque-free rotation over 10⁵ RK4 steps of 1 ms: angular momentum (in
/// NED) and rotational energy are kept, the quaternion stays unit.
pub fn torque_free() -> Vec<Check> {
    let (model, mut s) = spinning_body();
    let h0 = model.0.angular_momentum_ned(&s);
    let e0 = rotational_energy_j(&model.0, &s);
    let zero = (Vector3::zeros(), Vector3::zeros());
    let mut worst_norm: Real = 0.0;
    for _ in 0..100_000 {
        s = rk4_step(&model, &s, &zero, 1e-3);
        worst_norm = worst_norm.max((s.quat.norm() - 1.0).abs());
    }
    let h_rel = (model.0.angular_momentum_ned(&s) - h0).norm() / h0.norm();
    let e_rel = ((rotational_energy_j(&model.0, &s) - e0) / e0).abs();
    let src = "Euler's equations (eq. 1), torque-free invariants";
    vec![
        Check::within(
            G,
            "torque-free: angular momentum change over 100 s",
            "0 (conserved)",
            src,
            h_rel,
            Real::NEG_INFINITY,
            1e-6,
            "relative",
        ),
        Check::within(
            G,
            "torque-free: rotational energy change over 100 s",
            "0 (conserved)",
            src,
            e_rel,
            Real::NEG_INFINITY,
            1e-6,
            "relative",
        ),
        Check::within(
            G,
            "torque-free: worst quaternion norm error",
            "0 (unit quaternion)",
            "attitude kinematics (eq. 3)",
            worst_norm,
            Real::NEG_INFINITY,
            1e-9,
            "",
        ),
    ]
}

/// RK4's convergence order: the error at t = 2 s falls about 16-fold when
/// the step halves (0.02 s → 0.01 s, against a 62.5 µs reference).
pub fn rk4_order() -> Vec<Check> {
    let (model, s0) = spinning_body();
    let zero = (Vector3::zeros(), Vector3::zeros());
    let run = |dt: Real, steps: usize| {
        let mut s = s0;
        for _ in 0..steps {
            s = rk4_step(&model, &s, &zero, dt);
        }
        s
    };
    let reference = run(2.0 / 32_000.0, 32_000);
    let err = |s: RigidBodyState| {
        (s.rates_frd_radps - reference.rates_frd_radps).norm() + (s.quat - reference.quat).norm()
    };
    let ratio = err(run(2.0 / 100.0, 100)) / err(run(2.0 / 200.0, 200));
    vec![Check::within(
        G,
        "RK4 error ratio when the step halves",
        "2⁴ = 16 (4th order)",
        "Runge-Kutta theory",
        ratio,
        12.0,
        20.0,
        "",
    )]
}

/// Arms and takes off to `alt_m` through the autopilot, then steps 12 s.
pub fn takeoff(world: &mut World, alt_m: Real) {
    let a = &mut world.agents[0];
    assert_eq!(a.command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        a.command(Command::Takeoff {
            alt_rel_m: Some(alt_m)
        }),
        Outcome::Accepted
    );
    for _ in 0..(12.0 / world.dt_s()).round() as usize {
        world.step();
    }
}

/// A position hold setpoint at NED (`n`, `e`, `d`) m, yaw north.
pub fn hold_at(n: Real, e: Real, d: Real) -> Setpoint {
    Setpoint {
        pos_ned_m: [Some(n), Some(e), Some(d)],
        yaw_rad: Some(0.0),
        ..Setpoint::default()
    }
}

/// Streams `sp` at 20 Hz in Guided for `seconds`; (time s, north m) per tick.
pub fn fly_setpoint(world: &mut World, sp: Setpoint, seconds: Real) -> Vec<(Real, Real)> {
    let mut trace = Vec::new();
    let n = (seconds / world.dt_s()).round() as usize;
    let every = ((0.05 / world.dt_s()).round() as usize).max(1);
    for k in 0..n {
        if k % every == 0 {
            world.agents[0].command(Command::Setpoint(sp));
            if k == 0 {
                world.agents[0].command(Command::SetMode(FlightMode::Guided));
            }
        }
        world.step();
        trace.push((world.time_s(), world.agents[0].pos_ned_m().x));
    }
    trace
}

/// A headless world of one built-in `airframe`.
pub fn world_of(airframe: &str) -> World {
    crate::scenario::Scenario::from_fleet_args(
        &[format!("{airframe}:1")],
        std::path::Path::new("."),
    )
    .expect("built-in fleet")
    .build_world()
}

/// The 10 m north step at 5 m of the quad and hexa cascades: settling
/// (last time outside ± 0.5 m) under 10 s, overshoot under 20 %, altitude
/// held within 0.2 m (the project's autopilot spec; no published figure).
pub fn step_response() -> Vec<Check> {
    let mut out = Vec::new();
    let src = "project spec (no published figure)";
    for name in ["quad", "hexa"] {
        let mut w = world_of(name);
        takeoff(&mut w, 5.0);
        let trace = fly_setpoint(&mut w, hold_at(10.0, 0.0, -5.0), 20.0);
        let t0 = trace[0].0;
        let max_north = trace.iter().map(|s| s.1).fold(Real::MIN, Real::max);
        let overshoot = (max_north - 10.0).max(0.0) / 10.0 * 100.0;
        let settle = trace
            .iter()
            .filter(|s| (s.1 - 10.0).abs() > 0.5)
            .map(|s| s.0)
            .fold(t0, Real::max)
            - t0;
        out.push(Check::within(
            G,
            &format!("{name} 10 m step: settling to ± 0.5 m"),
            "< 10 s",
            src,
            settle,
            0.0,
            10.0,
            "s",
        ));
        out.push(Check::within(
            G,
            &format!("{name} 10 m step: overshoot"),
            "< 20 %",
            src,
            overshoot,
            0.0,
            20.0,
            "%",
        ));
        let dz = w.agents[0].pos_ned_m().z + 5.0;
        out.push(Check::abs(
            G,
            &format!("{name} 10 m step: altitude held"),
            src,
            dz,
            0.0,
            0.2,
            "m",
        ));
    }
    out
}
