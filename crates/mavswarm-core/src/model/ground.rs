//! The ground rover (UGV): Ackermann or skid-steer, on the ground surface.
//!
//! Planar state: north/east position, heading ψ, forward speed u and a
//! normalised steering state s ∈ [−1, 1] that lags its command with time
//! constant τ_s. Longitudinal dynamics (per unit mass):
//!
//! ```text
//! u̇ = F/m − C_rr g tanh(u/u_ε) − k_d u|u| − g sin θ
//! F = throttle · m (a_max + C_rr g)            (driving, throttle·u ≥ 0)
//! F = throttle · m a_brake · tanh(|u|/u_ε)     (braking, throttle·u < 0)
//! |F| ≤ μ m g                                  (traction)
//! k_d = a_max / v_max²                         (drag that sets the top speed)
//! ```
//!
//! so full throttle from rest on the flat gives exactly `a_max`, and the
//! speed approaches `v_max` as `u̇ = a_max (1 − u²/v_max²)`.
//!
//! Yaw: Ackermann (kinematic bicycle) `r = u tan(s δ_max) / L`; skid-steer
//! `r = s r_max`. Either way the lateral acceleration |u r| is capped at μ g
//! (beyond that the tyres slide and the turn widens). The body stays on the
//! surface: z follows the ground height, pitch and roll its slope.

use crate::math::{GRAVITY_MPS2, Real, UnitQuaternion, Vector3, wrap_pi};
use crate::model::{Dynamics, OdeState, rk4_step};

/// How the rover steers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Steering {
    /// Front wheels turned by up to `steer_max_rad` (car-like).
    Ackermann,
    /// Left and right tracks driven differentially (tank-like).
    Skid,
}

/// The rover's physical figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoverModel {
    /// Steering kind.
    pub steering: Steering,
    /// Mass, kg.
    pub mass_kg: Real,
    /// Top speed on the flat, m/s (ArduPilot SITL 20).
    pub speed_max_mps: Real,
    /// Acceleration at full throttle from rest on the flat, m/s² (SITL 10).
    pub accel_max_mps2: Real,
    /// Largest braking deceleration, m/s².
    pub brake_max_mps2: Real,
    /// Tyre-ground friction coefficient μ (traction limit μ g).
    pub friction_coeff: Real,
    /// Rolling-resistance coefficient C_rr.
    pub rolling_coeff: Real,
    /// Wheelbase L, m (Ackermann; SITL 0.335).
    pub wheelbase_m: Real,
    /// Track width, m (skid-steer figures, informative).
    pub track_m: Real,
    /// Largest front-wheel angle δ_max, rad (Ackermann; SITL 35°).
    pub steer_max_rad: Real,
    /// Yaw rate at full differential, rad/s (skid-steer; SITL 140°/s).
    pub yaw_rate_max_radps: Real,
    /// Steering lag time constant, s.
    pub steer_tau_s: Real,
    /// Deck height above the ground, m (where a multirotor lands on it).
    pub deck_height_m: Real,
    /// Deck radius: a multirotor within it lands on the deck, m.
    pub deck_radius_m: Real,
    /// Gravity, m/s².
    pub gravity_mps2: Real,
}

/// Speed scale of the smoothed sign in rolling resistance and braking, m/s.
const SPEED_EPS_MPS: Real = 0.05;

/// The integrated rover state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RoverState {
    /// Position NED, m (z is set from the ground surface after each step).
    pub pos_ned_m: Vector3,
    /// Heading ψ, rad.
    pub yaw_rad: Real,
    /// Forward speed u along the heading, m/s.
    pub speed_mps: Real,
    /// Normalised steering state s ∈ [−1, 1] (wheel angle / δ_max, or yaw
    /// rate / r_max for skid-steer).
    pub steer: Real,
    /// Pitch of the surface along the heading, rad (output).
    pub pitch_rad: Real,
    /// Roll of the surface across the heading, rad (output).
    pub roll_rad: Real,
}

impl OdeState for RoverState {
    fn add_scaled(&self, d: &Self, h: Real) -> Self {
        Self {
            pos_ned_m: self.pos_ned_m + d.pos_ned_m * h,
            yaw_rad: self.yaw_rad + d.yaw_rad * h,
            speed_mps: self.speed_mps + d.speed_mps * h,
            steer: self.steer + d.steer * h,
            pitch_rad: self.pitch_rad,
            roll_rad: self.roll_rad,
        }
    }

    fn project(&mut self) {
        self.yaw_rad = wrap_pi(self.yaw_rad);
        self.steer = self.steer.clamp(-1.0, 1.0);
    }

    fn is_zero(&self) -> bool {
        self.pos_ned_m == Vector3::zeros()
            && self.yaw_rad == 0.0
            && self.speed_mps == 0.0
            && self.steer == 0.0
            && self.pitch_rad == 0.0
            && self.roll_rad == 0.0
    }
}

impl RoverState {
    /// Velocity NED, m/s (horizontal; the vertical part follows the slope).
    pub fn vel_ned_mps(&self) -> Vector3 {
        if self.speed_mps == 0.0 {
            return Vector3::zeros();
        }
        Vector3::new(
            self.speed_mps * self.yaw_rad.cos(),
            self.speed_mps * self.yaw_rad.sin(),
            0.0,
        )
    }

    /// Attitude body → NED from heading and the surface's pitch and roll.
    pub fn attitude(&self) -> UnitQuaternion {
        UnitQuaternion::from_euler_angles(self.roll_rad, self.pitch_rad, self.yaw_rad)
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.pos_ned_m.iter().all(|x| x.is_finite())
            && self.yaw_rad.is_finite()
            && self.speed_mps.is_finite()
            && self.steer.is_finite()
    }
}

/// Throttle and steering, both normalised to [−1, 1] (positive: forward,
/// turn right).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RoverCommand {
    /// Throttle (negative brakes, then reverses).
    pub throttle: Real,
    /// Steering.
    pub steering: Real,
}

impl RoverCommand {
    /// The command of a skid-steer's two track motors (each −1..1), the
    /// ArduPilot convention: throttle = (left + right)/2, steering =
    /// (left − right)/2.
    pub fn from_tracks(left: Real, right: Real) -> Self {
        Self {
            throttle: 0.5 * (left + right),
            steering: 0.5 * (left - right),
        }
    }
}

/// The ground under the rover: a plane (flat now; terrain later supplies the
/// local height and slope).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GroundSurface {
    /// Ground height as NED down at the vehicle, m.
    pub down_m: Real,
    /// Slope: d(down)/d(north) and d(down)/d(east), dimensionless.
    pub gradient: (Real, Real),
}

/// The held input of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoverInput {
    /// Actuator command.
    pub cmd: RoverCommand,
    /// Ground surface.
    pub ground: GroundSurface,
    /// The wind, NED m/s.
    pub wind_ned_mps: Vector3,
}

impl RoverModel {
    /// Drag coefficient that makes `speed_max_mps` the top speed, 1/m.
    pub fn drag_coeff_per_m(&self) -> Real {
        self.accel_max_mps2 / (self.speed_max_mps * self.speed_max_mps)
    }

    /// The wind's push along the heading, m/s²: the air drag on the
    /// air-relative speed less the still-air drag already in
    /// [`RoverModel::drag_coeff_per_m`] (frontal area: the track by half a
    /// metre, C_D 1, sea-level air), so that still air adds nothing.
    pub fn wind_accel_mps2(&self, wind_along_mps: Real, speed_mps: Real) -> Real {
        let k = 0.5 * crate::math::SEA_LEVEL_DENSITY_KG_M3 * 0.5 * self.track_m / self.mass_kg;
        let rel = wind_along_mps - speed_mps;
        k * (rel * rel.abs() + speed_mps * speed_mps.abs())
    }

    /// The yaw rate of a steering state at a speed, before the traction cap,
    /// rad/s.
    pub fn kinematic_yaw_rate_radps(&self, steer: Real, speed_mps: Real) -> Real {
        match self.steering {
            Steering::Ackermann => {
                speed_mps * (steer * self.steer_max_rad).tan() / self.wheelbase_m
            }
            Steering::Skid => steer * self.yaw_rate_max_radps,
        }
    }

    /// The yaw rate including the traction cap |u r| ≤ μ g, rad/s.
    pub fn yaw_rate_radps(&self, steer: Real, speed_mps: Real) -> Real {
        let r = self.kinematic_yaw_rate_radps(steer, speed_mps);
        let cap = self.friction_coeff * self.gravity_mps2 / speed_mps.abs().max(1e-3);
        r.clamp(-cap, cap)
    }

    /// Smallest turning radius (Ackermann: L / tan δ_max; skid-steer: 0), m.
    pub fn min_turn_radius_m(&self) -> Real {
        match self.steering {
            Steering::Ackermann => self.wheelbase_m / self.steer_max_rad.tan(),
            Steering::Skid => 0.0,
        }
    }

    /// The acceleration the wheels give for `throttle` at speed `u_mps`,
    /// m/s²: the drive along the motion, the brakes against it (fading out
    /// as the vehicle stops, then the drive, so that a rover rolling back
    /// down a slope can still drive up it), within the traction limit.
    pub fn command_accel_mps2(&self, throttle: Real, u_mps: Real) -> Real {
        let g = self.gravity_mps2;
        let thr = throttle.clamp(-1.0, 1.0);
        let traction = self.friction_coeff * g;
        let drive = self.accel_max_mps2 + self.rolling_coeff * g;
        if thr * u_mps >= 0.0 {
            thr * drive
        } else {
            thr * (self.brake_max_mps2 * (u_mps.abs() / SPEED_EPS_MPS).tanh()).max(drive)
        }
        .clamp(-traction, traction)
    }

    /// The mechanical power the drive delivers at the wheels, W: the
    /// traction force times the speed while driving (m a u when the force
    /// is along the motion; braking draws none), plus, for a skid-steer,
    /// the power its tracks scrub turning (μ m g |r| b / 4, b the track
    /// width: half the weight on each side sliding at |r| b / 2, half the
    /// time).
    pub fn drive_power_w(&self, s: &RoverState, cmd: &RoverCommand) -> Real {
        let u = s.speed_mps;
        let a = self.command_accel_mps2(cmd.throttle, u);
        let traction = if a * u > 0.0 {
            self.mass_kg * a * u
        } else {
            0.0
        };
        let scrub = match self.steering {
            Steering::Ackermann => 0.0,
            Steering::Skid => {
                let r = self.yaw_rate_radps(s.steer.clamp(-1.0, 1.0), u);
                0.25 * self.friction_coeff
                    * self.mass_kg
                    * self.gravity_mps2
                    * r.abs()
                    * self.track_m
            }
        };
        traction + scrub
    }

    /// Advances by one RK4 step of `dt_s`, then puts the body on the surface.
    pub fn step(&self, s: &mut RoverState, input: &RoverInput, dt_s: Real) {
        *s = rk4_step(self, s, input, dt_s);
        self.follow_surface(s, &input.ground);
    }

    /// Sets z, pitch and roll from the surface.
    pub fn follow_surface(&self, s: &mut RoverState, g: &GroundSurface) {
        s.pos_ned_m.z = g.down_m;
        if g.gradient == (0.0, 0.0) {
            // Level ground: no pitch or roll (and no trigonometry).
            s.pitch_rad = 0.0;
            s.roll_rad = 0.0;
            return;
        }
        let (c, sn) = (s.yaw_rad.cos(), s.yaw_rad.sin());
        let along = g.gradient.0 * c + g.gradient.1 * sn;
        let across = -g.gradient.0 * sn + g.gradient.1 * c;
        // Down rising ahead means the nose points down: pitch = −atan(along).
        s.pitch_rad = -along.atan();
        s.roll_rad = across.atan();
    }
}

impl Dynamics for RoverModel {
    type State = RoverState;
    type Input = RoverInput;

    fn derivative(&self, s: &RoverState, input: &RoverInput) -> RoverState {
        let g = self.gravity_mps2;
        let u = s.speed_mps;
        let accel_cmd = self.command_accel_mps2(input.cmd.throttle, u);
        let (c, sn) = (s.yaw_rad.cos(), s.yaw_rad.sin());
        let along = input.ground.gradient.0 * c + input.ground.gradient.1 * sn;
        let slope = along / (1.0 + along * along).sqrt(); // sin of the climb angle
        let wind = if input.wind_ned_mps == Vector3::zeros() {
            0.0
        } else {
            self.wind_accel_mps2(input.wind_ned_mps.x * c + input.wind_ned_mps.y * sn, u)
        };
        let u_dot = accel_cmd
            - self.rolling_coeff * g * (u / SPEED_EPS_MPS).tanh()
            - self.drag_coeff_per_m() * u * u.abs()
            + g * slope
            + wind;
        let steer_cmd = input.cmd.steering.clamp(-1.0, 1.0);
        let steer_dot = (steer_cmd - s.steer.clamp(-1.0, 1.0)) / self.steer_tau_s;
        RoverState {
            pos_ned_m: Vector3::new(u * c, u * sn, 0.0),
            yaw_rad: self.yaw_rate_radps(s.steer.clamp(-1.0, 1.0), u),
            speed_mps: u_dot,
            steer: steer_dot,
            pitch_rad: 0.0,
            roll_rad: 0.0,
        }
    }
}

impl Default for RoverModel {
    /// The ArduPilot rover SITL figures (Ackermann).
    fn default() -> Self {
        Self {
            steering: Steering::Ackermann,
            mass_kg: 3.0,
            speed_max_mps: 20.0,
            accel_max_mps2: 10.0,
            brake_max_mps2: 10.0,
            friction_coeff: 1.2,
            rolling_coeff: 0.02,
            wheelbase_m: 0.335,
            track_m: 0.296,
            steer_max_rad: 35f64.to_radians(),
            yaw_rate_max_radps: 140f64.to_radians(),
            steer_tau_s: 0.1,
            deck_height_m: 0.3,
            deck_radius_m: 0.5,
            gravity_mps2: GRAVITY_MPS2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coasting_rover_stops_and_stays_finite() {
        let m = RoverModel::default();
        let mut s = RoverState {
            speed_mps: 5.0,
            ..RoverState::default()
        };
        let input = RoverInput {
            cmd: RoverCommand::default(),
            ground: GroundSurface::default(),
            wind_ned_mps: Vector3::zeros(),
        };
        for _ in 0..10_000 {
            m.step(&mut s, &input, 0.004);
        }
        assert!(s.is_finite());
        assert!(s.speed_mps.abs() < 0.05, "speed {}", s.speed_mps);
    }

    #[test]
    fn slope_sets_pitch() {
        let m = RoverModel::default();
        let mut s = RoverState::default();
        // Ground rises towards north (down decreases): nose up.
        m.follow_surface(
            &mut s,
            &GroundSurface {
                down_m: 0.0,
                gradient: (-0.1, 0.0),
            },
        );
        assert!((s.pitch_rad - 0.1f64.atan()).abs() < 1e-12);
    }
}
