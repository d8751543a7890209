//! Rover and boat checks: ArduPilot's rover SITL figures (top speed,
//! acceleration, turning) and Fossen's Otter (steady surge, drift with the
//! current), entry C3.

use super::Check;
use crate::math::{Real, Vector3};
use crate::model::ground::{GroundSurface, RoverCommand, RoverInput, RoverState};
use crate::model::surface::{BoatInput, BoatState, ThrusterCommand, WaterEnv};
use crate::params::{BoatParams, RoverParams, VehicleParams};
use crate::vehicle::{Command, FlightMode, Setpoint};

const G_ROVER: &str = "rover";
const G_BOAT: &str = "boat";
const SITL: &str = "ArduPilot SIM_Rover.cpp [C3]";
const OTTER: &str = "Fossen Otter, otter.py [C3]";

/// A built-in rover's params (`rover` or `rover_skid`).
pub fn rover_params(name: &str) -> RoverParams {
    let VehicleParams::Rover(p) =
        crate::airframe::load(name, std::path::Path::new(".")).expect("built-in")
    else {
        panic!("{name} is not a rover")
    };
    *p
}

/// The built-in boat's params (the Otter).
pub fn boat_params() -> BoatParams {
    let VehicleParams::Boat(p) =
        crate::airframe::load("boat", std::path::Path::new(".")).expect("built-in")
    else {
        panic!("boat is not a boat")
    };
    *p
}

fn straight(throttle: Real) -> RoverInput {
    RoverInput {
        cmd: RoverCommand {
            throttle,
            steering: 0.0,
        },
        ground: GroundSurface::default(),
        wind_ned_mps: Vector3::zeros(),
    }
}

/// Full throttle on the flat: the mean acceleration from rest to 10 % of
/// the top speed (SITL max_accel) and the speed after 30 s (SITL max_speed), for the
/// Ackermann and the skid-steer rover.
pub fn rover_top_speed_and_acceleration() -> Vec<Check> {
    let mut out = Vec::new();
    for name in ["rover", "rover_skid"] {
        let p = rover_params(name);
        let m = p.model();
        // Mean acceleration from rest to 10 % of the top speed (the
        // crossing interpolated): 0.1 a / atanh 0.1 = 0.9967 a for
        // u̇ = a (1 − u²/v²).
        let dt = 0.001;
        let mut s = RoverState::default();
        let target = 0.1 * p.chassis.speed_max_mps;
        let mut t = 0.0;
        while s.speed_mps < target && t < 10.0 {
            let before = s.speed_mps;
            m.step(&mut s, &straight(1.0), dt);
            t += dt;
            if s.speed_mps >= target {
                t -= dt * (s.speed_mps - target) / (s.speed_mps - before);
            }
        }
        let accel = target / t;
        for _ in 0..(30.0 / dt) as usize {
            m.step(&mut s, &straight(1.0), dt);
        }
        out.push(Check::rel(
            G_ROVER,
            &format!("{name} acceleration from rest, full throttle"),
            SITL,
            accel,
            p.chassis.accel_max_mps2,
            0.02,
            "m/s²",
        ));
        out.push(Check::rel(
            G_ROVER,
            &format!("{name} top speed, full throttle"),
            SITL,
            s.speed_mps,
            p.chassis.speed_max_mps,
            0.01,
            "m/s",
        ));
    }
    out
}

/// The closed-loop speed step 0 → 5 m/s of the rover autopilot: the time
/// to 90 % against the acceleration-limited time
/// t = (v_max/a_max) atanh(0.9·5/v_max) (−2 ticks / +10 % + 2 controller ticks).
pub fn rover_speed_step() -> Vec<Check> {
    let p = rover_params("rover");
    let mut w = super::multirotor::world_of("rover");
    let v_t = 5.0;
    let sp = Setpoint {
        vel_ned_mps: [Some(v_t), Some(0.0), None],
        ..Setpoint::default()
    };
    let a = &mut w.agents[0];
    a.command(Command::Arm);
    a.command(Command::Setpoint(sp));
    a.command(Command::SetMode(FlightMode::Guided));
    let dt = w.dt_s();
    let mut t90 = None;
    for k in 0..(3.0 / dt) as usize {
        if k % 25 == 0 {
            w.agents[0].command(Command::Setpoint(sp));
        }
        w.step();
        if t90.is_none() && w.agents[0].vel_ned_mps().x >= 0.9 * v_t {
            t90 = Some(w.time_s());
        }
    }
    let (vm, am) = (p.chassis.speed_max_mps, p.chassis.accel_max_mps2);
    let implied = vm / am * (0.9 * v_t / vm).atanh();
    let t90 = t90.unwrap_or(Real::INFINITY);
    vec![
        Check::within(
            G_ROVER,
            "rover speed step 0 → 5 m/s: time to 90 %",
            &format!("{} s (acceleration-limited)", super::num(implied)),
            SITL,
            t90,
            implied - 2.0 * dt,
            implied * 1.10 + 0.04,
            "s",
        ),
        Check::abs(
            G_ROVER,
            "rover speed step 0 → 5 m/s: speed after 3 s",
            "speed command",
            w.agents[0].vel_ned_mps().x,
            v_t,
            0.1,
            "m/s",
        ),
    ]
}

/// Turning: the Ackermann rover's full-lock radius (the diameter of its
/// circle over 10 s at 1 m/s) against L / tan δ_max from SITL's wheelbase
/// and wheel lock, and the skid-steer yaw rate at full differential
/// against SITL's 140 °/s.
pub fn turning() -> Vec<Check> {
    let p = rover_params("rover");
    let m = p.model();
    let mut s = RoverState {
        speed_mps: 1.0,
        steer: 1.0,
        ..RoverState::default()
    };
    let dt = 0.004;
    let input = RoverInput {
        cmd: RoverCommand {
            throttle: (m.rolling_coeff * m.gravity_mps2 + m.drag_coeff_per_m())
                / (m.accel_max_mps2 + m.rolling_coeff * m.gravity_mps2),
            steering: 1.0,
        },
        ground: GroundSurface::default(),
        wind_ned_mps: Vector3::zeros(),
    };
    let mut pts = Vec::new();
    for _ in 0..(10.0 / dt) as usize {
        m.step(&mut s, &input, dt);
        pts.push(s.pos_ned_m);
    }
    let mut diam: Real = 0.0;
    for (i, a) in pts.iter().enumerate().step_by(5) {
        for b in pts[i..].iter().step_by(5) {
            diam = diam.max((a - b).xy().norm());
        }
    }
    let expect = p.chassis.wheelbase_m / p.chassis.steer_max_deg.to_radians().tan();
    let skid = rover_params("rover_skid");
    let ms = skid.model();
    let mut ss = RoverState::default();
    let spin = RoverInput {
        cmd: RoverCommand::from_tracks(1.0, -1.0),
        ground: GroundSurface::default(),
        wind_ned_mps: Vector3::zeros(),
    };
    for _ in 0..500 {
        ms.step(&mut ss, &spin, 0.004);
    }
    let r = ms.yaw_rate_radps(ss.steer, ss.speed_mps).to_degrees();
    vec![
        Check::rel(
            G_ROVER,
            "rover full-lock turning radius = L / tan δ_max",
            SITL,
            0.5 * diam,
            expect,
            0.02,
            "m",
        ),
        Check::rel(
            G_ROVER,
            "rover_skid yaw rate at full differential",
            SITL,
            r,
            skid.chassis.yaw_rate_max_degps,
            0.01,
            "°/s",
        ),
        Check::within(
            G_ROVER,
            "rover_skid forward speed turning on the spot",
            "0 m/s",
            SITL,
            ss.speed_mps.abs(),
            Real::NEG_INFINITY,
            1e-9,
            "m/s",
        ),
    ]
}

/// Steady surge of the boat after 60 s with both thrusters at n: at full
/// speed (n_max) the Otter's design speed U_max = 6 kn, at part speed the
/// damping equilibrium X = X_u u + X_uu u|u|; sway and yaw stay zero.
pub fn boat_surge() -> Vec<Check> {
    let m = boat_params().model();
    let mut out = Vec::new();
    for n in [40.0, 70.0, m.n_max_radps] {
        let mut s = BoatState::default();
        let input = BoatInput {
            cmd: ThrusterCommand([n, n]),
            water: WaterEnv::default(),
        };
        for _ in 0..(60.0 / 0.004) as usize {
            m.step(&mut s, &input, 0.004);
        }
        let x = 2.0 * m.thrust_n(n);
        if n == m.n_max_radps {
            out.push(Check::rel(
                G_BOAT,
                "boat steady surge at full thrust = U_max (6 kn)",
                OTTER,
                s.nu_rel.x,
                6.0 * 1852.0 / 3600.0,
                0.01,
                "m/s",
            ));
        } else {
            out.push(Check::rel(
                G_BOAT,
                &format!("boat steady surge at n = {n} rad/s (X {} N)", super::num(x)),
                OTTER,
                s.nu_rel.x,
                m.steady_surge_mps(x),
                0.01,
                "m/s",
            ));
        }
        out.push(Check::within(
            G_BOAT,
            &format!("boat sway and yaw rate at n = {} rad/s", super::num(n)),
            "0 (symmetric thrust)",
            OTTER,
            s.nu_rel.y.abs().max(s.nu_rel.z.abs()),
            Real::NEG_INFINITY,
            1e-6,
            "",
        ));
    }
    out
}

/// With the thrusters off, the boat drifts with the current (0.3, −0.4)
/// m/s: mean velocity over 20 s.
pub fn boat_current_drift() -> Vec<Check> {
    let mut w = super::multirotor::world_of("boat");
    let current = Vector3::new(0.3, -0.4, 0.0);
    w.agents[0].boat_mut().expect("boat").water.current_ned_mps = current;
    let p0 = w.agents[0].pos_ned_m();
    for _ in 0..(20.0 / w.dt_s()).round() as usize {
        w.step();
    }
    let drift = (w.agents[0].pos_ned_m() - p0) / 20.0;
    vec![Check::within(
        G_BOAT,
        "boat drift with thrusters off − current (0.3, −0.4) m/s",
        "0 m/s (moves with the water)",
        "Fossen (relative velocity ν_r = ν − ν_c)",
        (drift - current).norm(),
        Real::NEG_INFINITY,
        1e-6,
        "m/s",
    )]
}
