//! Fixed-wing dynamics: the rigid body of equations (1)–(6) under the
//! aerodynamic forces and moments of (7), with α, β and airspeed from (8)
//! and non-dimensional coefficients linear in the state and the surface
//! deflections around trim, as in (9) (the small-UAV form of Beard & McLain).
//!
//! - Lift and drag act in the wind frame and are rotated into the body frame
//!   by α; past the stall, lift and drag blend (sigmoid of sharpness `M`
//!   around ±α₀) to flat-plate coefficients, so lift falls instead of
//!   growing without bound.
//! - Thrust acts along body X, from throttle through a motor/propeller model
//!   whose speed, thrust and torque depend on the airspeed.
//! - Four first-order actuator lags (elevator, aileron, rudder, throttle)
//!   with deflection and rate limits (the saturation blocks of Figure 4b).
//! - Ground contact: a runway plane at a given NED down; wheels roll with
//!   friction, a nose wheel steers with the rudder; a touchdown that is too
//!   hard or far from level is a crash.
//!
//! Split by concern: `aero` (air data, coefficients, forces and moments),
//! `consts` (the per-step constants), `lanes` (several planes' steps at
//! once), `propulsion` (propeller and throttle), `stages` (the model as the RK4
//! integrator sees it) and `trim` (trim and linearisation); the types, the
//! step and the ground contact are here.

mod aero;
mod consts;
mod lanes;
mod propulsion;
mod stages;
mod trim;

pub use trim::Trim;

use crate::math::{Real, UnitQuaternion, Vector3};
use crate::model::{OdeState, RigidBody, RigidBodyState};
pub(crate) use consts::Consts;
pub(crate) use lanes::{FixedWingLanes, lanes_key};
pub(crate) use stages::Prepared;
use stages::{Staged, rk4_staged};

/// Non-dimensional aerodynamic coefficients (stability and control
/// derivatives). Angles in rad, rates made non-dimensional with c/2Va
/// (pitch) or b/2Va (roll, yaw).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AeroCoeffs {
    /// Lift at α = 0.
    pub c_l0: Real,
    /// Lift slope, 1/rad.
    pub c_l_alpha: Real,
    /// Lift due to pitch rate.
    pub c_l_q: Real,
    /// Lift due to elevator, 1/rad.
    pub c_l_de: Real,
    /// Drag at α = 0 (linear drag model).
    pub c_d0: Real,
    /// Drag slope (linear drag model), 1/rad.
    pub c_d_alpha: Real,
    /// Drag due to pitch rate.
    pub c_d_q: Real,
    /// Drag due to elevator, 1/rad.
    pub c_d_de: Real,
    /// Parasitic drag of the quadratic polar.
    pub c_d_p: Real,
    /// Use the quadratic polar C_D = C_Dp + C_L,lin² / (π e AR) (true, the
    /// 2nd-edition model) instead of C_D0 + C_Dα α.
    pub drag_polar: bool,
    /// Oswald efficiency.
    pub oswald: Real,
    /// Pitching moment at α = 0.
    pub c_m0: Real,
    /// Pitch stiffness, 1/rad.
    pub c_m_alpha: Real,
    /// Pitch damping.
    pub c_m_q: Real,
    /// Elevator power, 1/rad.
    pub c_m_de: Real,
    /// Stall blend sharpness M.
    pub stall_sharpness: Real,
    /// Stall angle α₀, rad.
    pub stall_alpha_rad: Real,
    /// Side force at β = 0.
    pub c_y0: Real,
    /// Side force due to sideslip, 1/rad.
    pub c_y_beta: Real,
    /// Side force due to roll rate.
    pub c_y_p: Real,
    /// Side force due to yaw rate.
    pub c_y_r: Real,
    /// Side force due to aileron, 1/rad.
    pub c_y_da: Real,
    /// Side force due to rudder, 1/rad.
    pub c_y_dr: Real,
    /// Rolling moment at β = 0.
    pub c_ell0: Real,
    /// Dihedral effect, 1/rad.
    pub c_ell_beta: Real,
    /// Roll damping.
    pub c_ell_p: Real,
    /// Roll due to yaw rate.
    pub c_ell_r: Real,
    /// Aileron power, 1/rad.
    pub c_ell_da: Real,
    /// Roll due to rudder, 1/rad.
    pub c_ell_dr: Real,
    /// Yawing moment at β = 0.
    pub c_n0: Real,
    /// Weathercock stability, 1/rad.
    pub c_n_beta: Real,
    /// Yaw due to roll rate.
    pub c_n_p: Real,
    /// Yaw damping.
    pub c_n_r: Real,
    /// Adverse yaw of the aileron, 1/rad.
    pub c_n_da: Real,
    /// Rudder power, 1/rad.
    pub c_n_dr: Real,
}

/// The motor and propeller (McLain's addendum to Beard & McLain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Propulsion {
    /// Propeller diameter, m.
    pub prop_diameter_m: Real,
    /// Motor back-EMF constant, V·s/rad.
    pub k_v_vs_per_rad: Real,
    /// Motor torque constant, N·m/A.
    pub k_q_nm_per_a: Real,
    /// Winding resistance, Ω.
    pub resistance_ohm: Real,
    /// No-load current, A.
    pub no_load_current_a: Real,
    /// Battery voltage at full throttle, V (V_in = V_max δt).
    pub voltage_max_v: Real,
    /// `C_T(J) = c_t[0] + c_t[1] J + c_t[2] J²`.
    pub c_t: [Real; 3],
    /// `C_Q(J) = c_q[0] + c_q[1] J + c_q[2] J²`.
    pub c_q: [Real; 3],
}

/// One actuator channel: first-order lag with limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// Lowest deflection (rad) or throttle.
    pub min: Real,
    /// Highest deflection (rad) or throttle.
    pub max: Real,
    /// Time constant, s.
    pub tau_s: Real,
    /// Largest rate, per second.
    pub rate_max: Real,
}

impl Actuator {
    #[inline]
    fn rate(&self, pos: Real, cmd: Real) -> Real {
        self.rate_to(pos, self.target(cmd))
    }

    /// Where a command `cmd` drives the channel: the command within the
    /// limits, or NaN (hold the position) when it is not finite.
    #[inline]
    fn target(&self, cmd: Real) -> Real {
        if cmd.is_finite() {
            clamp(cmd, self.min, self.max)
        } else {
            Real::NAN
        }
    }

    /// The rate from `pos` towards `target` ([`Actuator::target`]; NaN
    /// holds the position).
    #[inline(always)]
    fn rate_to(&self, pos: Real, target: Real) -> Real {
        let target = if target.is_nan() { pos } else { target };
        clamp(
            (target - clamp(pos, self.min, self.max)) / self.tau_s,
            -self.rate_max,
            self.rate_max,
        )
    }
}

/// `x.clamp(lo, hi)` for `lo ≤ hi` (the params are validated), without the
/// check of the bounds: the same value for every `x`.
#[inline(always)]
pub(crate) fn clamp(x: Real, lo: Real, hi: Real) -> Real {
    let x = if x < lo { lo } else { x };
    if x > hi { hi } else { x }
}

/// True when the wind is exactly (+0, +0, +0): its rotation into the body
/// frame is then (+0, +0, +0) too, and the air-relative velocity is the
/// body velocity itself.
#[inline(always)]
fn is_calm(wind_ned_mps: &Vector3) -> bool {
    (wind_ned_mps.x.to_bits() | wind_ned_mps.y.to_bits() | wind_ned_mps.z.to_bits()) == 0
}

/// Runway, wheels and touchdown limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    /// Rolling friction coefficient of the wheels.
    pub rolling_friction: Real,
    /// Braking friction coefficient (applied when the throttle is idle).
    pub brake_friction: Real,
    /// Nose-wheel steering: yaw rate per unit groundspeed per rad of rudder,
    /// 1/(m·rad) (positive rudder steers left, like its yaw moment).
    pub steer_per_m: Real,
    /// Pitch attitude while resting on the wheels, rad.
    pub pitch_on_wheels_rad: Real,
    /// Largest pitch before the tail strikes, rad.
    pub pitch_max_rad: Real,
    /// Hardest survivable touchdown, m/s of sink.
    pub touchdown_sink_max_mps: Real,
    /// Largest roll at touchdown, rad.
    pub touchdown_roll_max_rad: Real,
}

/// The four actuator positions.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Surfaces {
    /// Elevator, rad (positive trailing edge down: nose down).
    pub elevator_rad: Real,
    /// Aileron, rad (positive rolls right).
    pub aileron_rad: Real,
    /// Rudder, rad (positive yaws left, as in the references).
    pub rudder_rad: Real,
    /// Throttle, 0..1.
    pub throttle: Real,
}

impl Surfaces {
    fn add_scaled(&self, d: &Self, h: Real) -> Self {
        Self {
            elevator_rad: self.elevator_rad + h * d.elevator_rad,
            aileron_rad: self.aileron_rad + h * d.aileron_rad,
            rudder_rad: self.rudder_rad + h * d.rudder_rad,
            throttle: self.throttle + h * d.throttle,
        }
    }

    /// True when every channel is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.elevator_rad,
            self.aileron_rad,
            self.rudder_rad,
            self.throttle,
        ]
        .iter()
        .all(|x| x.is_finite())
    }
}

/// The constant description of a fixed-wing airframe.
#[derive(Debug, Clone)]
pub struct FixedWingModel {
    /// Mass properties.
    pub body: RigidBody,
    /// Wing area S, m².
    pub wing_area_m2: Real,
    /// Span b, m.
    pub span_m: Real,
    /// Mean chord c, m.
    pub chord_m: Real,
    /// Air density ρ, kg/m³.
    pub air_density_kg_m3: Real,
    /// Aerodynamic coefficients.
    pub aero: AeroCoeffs,
    /// Motor and propeller.
    pub prop: Propulsion,
    /// Elevator, aileron, rudder, throttle.
    pub actuators: [Actuator; 4],
    /// Wheels and touchdown limits.
    pub ground: Ground,
}

/// The integrated state: rigid body plus actuator positions.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FixedWingState {
    /// The rigid body.
    pub body: RigidBodyState,
    /// Actuator positions.
    pub surfaces: Surfaces,
}

impl OdeState for FixedWingState {
    fn add_scaled(&self, d: &Self, h: Real) -> Self {
        Self {
            body: self.body.add_scaled(&d.body, h),
            surfaces: self.surfaces.add_scaled(&d.surfaces, h),
        }
    }
    fn project(&mut self) {
        self.body.project();
    }
}

/// The environment a step sees.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FixedWingEnv {
    /// Wind velocity in NED, m/s (zero unless the environment sets it).
    pub wind_ned_mps: Vector3,
}

/// The held input of one step: actuator commands and environment.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FixedWingInput {
    /// Actuator commands (the lags follow them).
    pub cmd: Surfaces,
    /// Environment.
    pub env: FixedWingEnv,
}

/// Air data of a state, equation (8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirData {
    /// Air-relative velocity, body FRD, m/s.
    pub air_frd_mps: Vector3,
    /// True airspeed, m/s.
    pub airspeed_mps: Real,
    /// Angle of attack α = atan2(w, u), rad.
    pub alpha_rad: Real,
    /// Sideslip β = asin(v / Va), rad.
    pub beta_rad: Real,
}

/// What the ground did in a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GroundContact {
    /// Flying.
    Airborne,
    /// On the wheels (rolling or at rest).
    OnWheels,
    /// Hit the ground too hard or not level: the vehicle stopped.
    Crashed,
}

/// Below this airspeed the aerodynamic rates are not made non-dimensional
/// (avoids dividing by zero at rest), m/s.
const VA_MIN_MPS: Real = 0.1;

impl FixedWingModel {
    /// The actuator positions clamped to their limits.
    pub fn clamp_surfaces(&self, s: &Surfaces) -> Surfaces {
        let a = &self.actuators;
        let c = |x: Real, k: usize| {
            if x.is_finite() {
                clamp(x, a[k].min, a[k].max)
            } else {
                clamp(0.0, a[k].min, a[k].max)
            }
        };
        Surfaces {
            elevator_rad: c(s.elevator_rad, 0),
            aileron_rad: c(s.aileron_rad, 1),
            rudder_rad: c(s.rudder_rad, 2),
            throttle: c(s.throttle, 3),
        }
    }

    /// Advances the state by one RK4 step of `dt_s`, then applies ground
    /// contact with a flat runway at NED down = `ground_down_m`.
    pub fn step(
        &self,
        state: &mut FixedWingState,
        input: &FixedWingInput,
        dt_s: Real,
        ground_down_m: Real,
    ) -> GroundContact {
        self.step_with(&self.consts(), state, input, dt_s, ground_down_m)
    }

    /// [`FixedWingModel::step`] with this model's constants `k` already
    /// worked out ([`FixedWingModel::consts`], kept by the vehicle while
    /// the model stays the same): the same result.
    pub(crate) fn step_with(
        &self,
        k: &Consts,
        state: &mut FixedWingState,
        input: &FixedWingInput,
        dt_s: Real,
        ground_down_m: Real,
    ) -> GroundContact {
        let prepared = self.prepare(input);
        let next = self.integrate(k, state, &prepared, dt_s);
        self.finish_step(state, &next, input, dt_s, ground_down_m)
    }

    /// The first part of [`FixedWingModel::step_with`]: the input as the
    /// integrator holds it over the step.
    #[inline]
    pub(crate) fn prepare(&self, input: &FixedWingInput) -> Prepared {
        let a = &self.actuators;
        let c = &input.cmd;
        Prepared {
            targets: [
                a[0].target(c.elevator_rad),
                a[1].target(c.aileron_rad),
                a[2].target(c.rudder_rad),
                a[3].target(c.throttle),
            ],
            wind_ned_mps: input.env.wind_ned_mps,
        }
    }

    /// The second part of [`FixedWingModel::step_with`]: the RK4 step of
    /// `state` under `prepared` (what [`FixedWingLanes`] computes for
    /// several planes at once, bit for bit).
    #[inline]
    pub(crate) fn integrate(
        &self,
        k: &Consts,
        state: &FixedWingState,
        prepared: &Prepared,
        dt_s: Real,
    ) -> FixedWingState {
        let staged = Staged {
            model: self,
            k: *k,
            calm: is_calm(&prepared.wind_ned_mps),
        };
        rk4_staged(&staged, state, prepared, dt_s)
    }

    /// The last part of [`FixedWingModel::step_with`]: `state` (as it was
    /// before the step) becomes `next`, the integrated state, with the
    /// surfaces within their limits and the ground's contact.
    pub(crate) fn finish_step(
        &self,
        state: &mut FixedWingState,
        next: &FixedWingState,
        input: &FixedWingInput,
        dt_s: Real,
        ground_down_m: Real,
    ) -> GroundContact {
        let was_on_ground = state.body.pos_ned_m.z >= ground_down_m - 1e-9;
        // The sink before the step matters only to a touchdown from the
        // air.
        let sink_before = if !was_on_ground && next.body.pos_ned_m.z >= ground_down_m {
            state.body.vel_ned_mps().z
        } else {
            0.0
        };
        *state = *next;
        state.surfaces = self.clamp_surfaces(&state.surfaces);
        self.ground_contact(
            state,
            input,
            dt_s,
            ground_down_m,
            was_on_ground,
            sink_before,
        )
    }

    fn ground_contact(
        &self,
        s: &mut FixedWingState,
        input: &FixedWingInput,
        dt_s: Real,
        ground_down_m: Real,
        was_on_ground: bool,
        sink_before_mps: Real,
    ) -> GroundContact {
        if s.body.pos_ned_m.z < ground_down_m {
            return GroundContact::Airborne;
        }
        let g = &self.ground;
        let att = s.body.attitude();
        let (roll, pitch, yaw) = att.euler_angles();
        let vel_ned = s.body.vel_ned_mps();
        if !was_on_ground {
            let sink = vel_ned.z.max(sink_before_mps);
            let level = roll.abs() <= g.touchdown_roll_max_rad
                && pitch >= -g.touchdown_roll_max_rad.min(0.2)
                && pitch <= g.pitch_max_rad + 0.05;
            if sink > g.touchdown_sink_max_mps || !level {
                s.body.pos_ned_m.z = ground_down_m;
                s.body.vel_frd_mps = Vector3::zeros();
                s.body.rates_frd_radps = Vector3::zeros();
                return GroundContact::Crashed;
            }
        }
        s.body.pos_ned_m.z = ground_down_m;
        // On the wheels: level in roll, pitch between the resting attitude
        // and the tail-strike limit, no sink, no skid.
        let pitch = pitch.clamp(g.pitch_on_wheels_rad, g.pitch_max_rad);
        let heading = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        let mut v_h = heading.inverse_transform_vector(&Vector3::new(vel_ned.x, vel_ned.y, 0.0));
        let up = vel_ned.z.min(0.0);
        v_h.y = 0.0;
        // Wheel friction on the weight the wings do not carry.
        let (force, _) = self.forces_moments(&s.body, &s.surfaces, &input.env.wind_ned_mps);
        let lift_up = -(att * force).z;
        let weight = self.body.mass_kg * self.body.gravity_mps2;
        let normal = (weight - lift_up).max(0.0);
        let mu = if s.surfaces.throttle < 0.05 {
            g.brake_friction
        } else {
            g.rolling_friction
        };
        let dv = mu * normal / self.body.mass_kg * dt_s;
        v_h.x = if v_h.x > 0.0 {
            (v_h.x - dv).max(0.0)
        } else {
            (v_h.x + dv).min(0.0)
        };
        let yaw_rate = -g.steer_per_m * v_h.x * s.surfaces.rudder_rad;
        let pitch_rate = if pitch > g.pitch_on_wheels_rad + 1e-6 {
            s.body.rates_frd_radps.y
        } else {
            s.body.rates_frd_radps.y.max(0.0)
        };
        s.body
            .set_attitude(UnitQuaternion::from_euler_angles(0.0, pitch, yaw));
        s.body
            .set_vel_ned(heading * v_h + Vector3::new(0.0, 0.0, up));
        s.body.rates_frd_radps = Vector3::new(0.0, pitch_rate, yaw_rate);
        GroundContact::OnWheels
    }
}
