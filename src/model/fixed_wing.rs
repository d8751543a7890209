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

use crate::math::{Real, UnitQuaternion, Vector3};
use crate::model::{Dynamics, OdeState, RigidBody, RigidBodyState, rk4_step};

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
    fn rate(&self, pos: Real, cmd: Real) -> Real {
        let target = if cmd.is_finite() {
            cmd.clamp(self.min, self.max)
        } else {
            pos
        };
        ((target - pos.clamp(self.min, self.max)) / self.tau_s).clamp(-self.rate_max, self.rate_max)
    }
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
    /// Air data of a body state in wind `wind_ned_mps`.
    pub fn air_data(&self, body: &RigidBodyState, wind_ned_mps: &Vector3) -> AirData {
        let q = UnitQuaternion::new_unchecked(body.quat);
        let air = body.vel_frd_mps - q.inverse_transform_vector(wind_ned_mps);
        let va = air.norm();
        let alpha = air.z.atan2(air.x);
        let beta = if va > 1e-9 {
            (air.y / va).clamp(-1.0, 1.0).asin()
        } else {
            0.0
        };
        AirData {
            air_frd_mps: air,
            airspeed_mps: va,
            alpha_rad: alpha,
            beta_rad: beta,
        }
    }

    /// The stall blend σ(α) ∈ [0, 1]: 0 attached flow, 1 flat plate.
    pub fn stall_blend(&self, alpha_rad: Real) -> Real {
        let m = self.aero.stall_sharpness;
        let a0 = self.aero.stall_alpha_rad;
        // Exponents are clamped so the blend stays finite for any α.
        let t1 = (-m * (alpha_rad - a0)).clamp(-50.0, 50.0).exp();
        let t2 = (m * (alpha_rad + a0)).clamp(-50.0, 50.0).exp();
        ((1.0 + t1 + t2) / ((1.0 + t1) * (1.0 + t2))).clamp(0.0, 1.0)
    }

    /// Static lift and drag coefficients at `alpha_rad` (no rate or
    /// elevator terms), with the stall blend.
    pub fn lift_drag_coeffs(&self, alpha_rad: Real) -> (Real, Real) {
        let a = &self.aero;
        let sigma = self.stall_blend(alpha_rad);
        let cl_lin = a.c_l0 + a.c_l_alpha * alpha_rad;
        let (s, c) = alpha_rad.sin_cos();
        let cl_plate = 2.0 * s.signum() * s * s * c;
        let cl = (1.0 - sigma) * cl_lin + sigma * cl_plate;
        let cd_att = if a.drag_polar {
            let ar = self.span_m * self.span_m / self.wing_area_m2;
            a.c_d_p + cl_lin * cl_lin / (std::f64::consts::PI * a.oswald * ar)
        } else {
            a.c_d0 + a.c_d_alpha * alpha_rad
        };
        let cd_plate = a.c_d_p + 2.0 * s * s;
        let cd = (1.0 - sigma) * cd_att + sigma * cd_plate;
        (cl, cd)
    }

    /// The largest static lift coefficient (scanning α from 0 to 45°).
    pub fn c_l_max(&self) -> Real {
        (0..=450)
            .map(|k| {
                self.lift_drag_coeffs(Real::from(k) * 0.1_f64.to_radians())
                    .0
            })
            .fold(Real::MIN, Real::max)
    }

    /// Level-flight stall speed at the model's mass and density, m/s.
    pub fn stall_speed_mps(&self) -> Real {
        let w = self.body.mass_kg * self.body.gravity_mps2;
        (2.0 * w / (self.air_density_kg_m3 * self.wing_area_m2 * self.c_l_max())).sqrt()
    }

    /// Propeller speed (rad/s), thrust (N) and torque (N·m) at airspeed
    /// `va_mps` and throttle `throttle` (0..1). The quadratic C_T(J) fit is
    /// valid only up to the windmill advance ratio; beyond it the
    /// propeller freewheels: no thrust and no torque.
    pub fn propeller(&self, va_mps: Real, throttle: Real) -> (Real, Real, Real) {
        let p = &self.prop;
        let rho = self.air_density_kg_m3;
        let d = p.prop_diameter_m;
        let tau = std::f64::consts::TAU;
        let va = va_mps.max(0.0);
        let v_in = p.voltage_max_v * throttle.clamp(0.0, 1.0);
        let [a, b, c_aero, c_idle] = self.motor_balance(va);
        let c = c_aero - p.k_q_nm_per_a / p.resistance_ohm * v_in + c_idle;
        let disc = b * b - 4.0 * a * c;
        let omega = if disc > 0.0 && a.abs() > 1e-15 {
            ((-b + disc.sqrt()) / (2.0 * a)).max(0.0)
        } else {
            0.0
        };
        if omega < 1e-6 {
            return (0.0, 0.0, 0.0);
        }
        let j = tau * va / (omega * d);
        let ct = p.c_t[0] + p.c_t[1] * j + p.c_t[2] * j * j;
        let cq = p.c_q[0] + p.c_q[1] * j + p.c_q[2] * j * j;
        let n = omega / tau;
        let thrust = rho * n * n * d.powi(4) * ct;
        let torque = rho * n * n * d.powi(5) * cq;
        (omega, thrust.max(0.0), torque.max(0.0))
    }

    /// The motor balance `a ω² + b ω + c_aero − (k_Q / R) V + c_idle = 0` of
    /// [`FixedWingModel::propeller`] at airspeed `va` (m/s, ≥ 0): its
    /// coefficients `[a, b, c_aero, c_idle]`.
    fn motor_balance(&self, va: Real) -> [Real; 4] {
        let p = &self.prop;
        let rho = self.air_density_kg_m3;
        let d = p.prop_diameter_m;
        let tau = std::f64::consts::TAU;
        [
            p.c_q[0] * rho * d.powi(5) / (tau * tau),
            p.c_q[1] * rho * d.powi(4) / tau * va
                + p.k_q_nm_per_a * p.k_v_vs_per_rad / p.resistance_ohm,
            p.c_q[2] * rho * d.powi(3) * va * va,
            p.k_q_nm_per_a * p.no_load_current_a,
        ]
    }

    /// The throttle (0..1) that gives `thrust_n` at `va_mps` (the thrust
    /// grows with throttle at fixed airspeed). Solved in closed form: the
    /// thrust is quadratic in the propeller speed ω, and the motor balance
    /// is linear in the voltage; bisection where that does not apply.
    pub fn throttle_for_thrust(&self, va_mps: Real, thrust_n: Real) -> Real {
        if !thrust_n.is_finite() || thrust_n <= 0.0 {
            return 0.0;
        }
        if self.propeller(va_mps, 1.0).1 <= thrust_n {
            return 1.0;
        }
        if let Some(t) = self.throttle_closed_form(va_mps, thrust_n) {
            return t;
        }
        self.throttle_bisection(va_mps, thrust_n)
    }

    /// [`FixedWingModel::throttle_for_thrust`] in closed form, when the
    /// inversion is well posed: thrust `K (C_T0 ω² + C_T1 u ω + C_T2 u²)`
    /// with `K = ρ d⁴ / (2π)²` and `u = 2π V_a / d` gives ω, and the motor
    /// balance of [`FixedWingModel::propeller`] gives the voltage.
    fn throttle_closed_form(&self, va_mps: Real, thrust_n: Real) -> Option<Real> {
        let p = &self.prop;
        let rho = self.air_density_kg_m3;
        let d = p.prop_diameter_m;
        let tau = std::f64::consts::TAU;
        let va = va_mps.max(0.0);
        let k = rho * d.powi(4) / (tau * tau);
        let u = tau * va / d;
        let (a, b, c) = (p.c_t[0], p.c_t[1] * u, p.c_t[2] * u * u - thrust_n / k);
        let disc = b * b - 4.0 * a * c;
        if !(a > 0.0 && disc >= 0.0) {
            return None;
        }
        let omega = (-b + disc.sqrt()) / (2.0 * a);
        // Past the thrust's minimum (2 a ω + b > 0), where it grows with ω.
        if !(omega > 1e-6 && 2.0 * a * omega + b > 0.0) {
            return None;
        }
        let [qa, qb, q_aero, q_idle] = self.motor_balance(va);
        let v_in =
            (qa * omega * omega + qb * omega + q_aero + q_idle) * p.resistance_ohm / p.k_q_nm_per_a;
        let throttle = v_in / p.voltage_max_v;
        (throttle.is_finite() && (0.0..=1.0).contains(&throttle)).then_some(throttle)
    }

    /// [`FixedWingModel::throttle_for_thrust`] by bisection, to 1e-6 of
    /// full throttle, for a thrust below the full-throttle thrust.
    fn throttle_bisection(&self, va_mps: Real, thrust_n: Real) -> Real {
        let (mut lo, mut hi) = (0.0, 1.0);
        // 20 halvings: 1e-6 of full throttle.
        for _ in 0..20 {
            let mid = 0.5 * (lo + hi);
            if self.propeller(va_mps, mid).1 < thrust_n {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Body-frame aerodynamic plus propulsive force (N) and moment (N·m) of
    /// a state with actuator positions `s`, equations (7)–(9).
    pub fn forces_moments(
        &self,
        body: &RigidBodyState,
        s: &Surfaces,
        wind_ned_mps: &Vector3,
    ) -> (Vector3, Vector3) {
        let act = &self.actuators;
        let de = s.elevator_rad.clamp(act[0].min, act[0].max);
        let da = s.aileron_rad.clamp(act[1].min, act[1].max);
        let dr = s.rudder_rad.clamp(act[2].min, act[2].max);
        let dt = s.throttle.clamp(act[3].min, act[3].max);
        let ad = self.air_data(body, wind_ned_mps);
        let va = ad.airspeed_mps;
        let (alpha, beta) = (ad.alpha_rad, ad.beta_rad);
        let (p, q, r) = (
            body.rates_frd_radps.x,
            body.rates_frd_radps.y,
            body.rates_frd_radps.z,
        );
        let a = &self.aero;
        let qbar_s = 0.5 * self.air_density_kg_m3 * va * va * self.wing_area_m2;
        let va_nd = va.max(VA_MIN_MPS);
        let qc = self.chord_m / (2.0 * va_nd) * q;
        let (pb, rb) = (
            self.span_m / (2.0 * va_nd) * p,
            self.span_m / (2.0 * va_nd) * r,
        );
        let (cl, cd) = self.lift_drag_coeffs(alpha);
        let lift = qbar_s * (cl + a.c_l_q * qc + a.c_l_de * de);
        let drag = qbar_s * (cd + a.c_d_q * qc + a.c_d_de * de);
        let (sa, ca) = alpha.sin_cos();
        let fx = -ca * drag + sa * lift;
        let fz = -sa * drag - ca * lift;
        let fy = qbar_s
            * (a.c_y0
                + a.c_y_beta * beta
                + a.c_y_p * pb
                + a.c_y_r * rb
                + a.c_y_da * da
                + a.c_y_dr * dr);
        let l = qbar_s
            * self.span_m
            * (a.c_ell0
                + a.c_ell_beta * beta
                + a.c_ell_p * pb
                + a.c_ell_r * rb
                + a.c_ell_da * da
                + a.c_ell_dr * dr);
        let m =
            qbar_s * self.chord_m * (a.c_m0 + a.c_m_alpha * alpha + a.c_m_q * qc + a.c_m_de * de);
        let n = qbar_s
            * self.span_m
            * (a.c_n0
                + a.c_n_beta * beta
                + a.c_n_p * pb
                + a.c_n_r * rb
                + a.c_n_da * da
                + a.c_n_dr * dr);
        let (_, thrust, torque) = self.propeller(va, dt);
        (
            Vector3::new(fx + thrust, fy, fz),
            Vector3::new(l - torque, m, n),
        )
    }

    /// The actuator positions clamped to their limits.
    pub fn clamp_surfaces(&self, s: &Surfaces) -> Surfaces {
        let a = &self.actuators;
        let c = |x: Real, k: usize| {
            if x.is_finite() {
                x.clamp(a[k].min, a[k].max)
            } else {
                0.0_f64.clamp(a[k].min, a[k].max)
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
        let was_on_ground = state.body.pos_ned_m.z >= ground_down_m - 1e-9;
        let sink_before = state.body.vel_ned_mps().z;
        let next = rk4_step(self, state, input, dt_s);
        *state = next;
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

impl Dynamics for FixedWingModel {
    type State = FixedWingState;
    type Input = FixedWingInput;

    fn derivative(&self, s: &FixedWingState, input: &FixedWingInput) -> FixedWingState {
        let (force, moment) = self.forces_moments(&s.body, &s.surfaces, &input.env.wind_ned_mps);
        let a = &self.actuators;
        let c = &input.cmd;
        let p = &s.surfaces;
        FixedWingState {
            body: self.body.derivative(&s.body, &force, &moment),
            surfaces: Surfaces {
                elevator_rad: a[0].rate(p.elevator_rad, c.elevator_rad),
                aileron_rad: a[1].rate(p.aileron_rad, c.aileron_rad),
                rudder_rad: a[2].rate(p.rudder_rad, c.rudder_rad),
                throttle: a[3].rate(p.throttle, c.throttle),
            },
        }
    }
}

/// A straight-and-level trim.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trim {
    /// Airspeed, m/s.
    pub airspeed_mps: Real,
    /// Angle of attack (= pitch, level flight), rad.
    pub alpha_rad: Real,
    /// Sideslip, rad.
    pub beta_rad: Real,
    /// Actuator positions.
    pub surfaces: Surfaces,
    /// Largest |residual| of (u̇, v̇, ẇ, ṗ, q̇, ṙ) at the solution.
    pub residual: Real,
}

impl Trim {
    /// The rigid-body state of this trim at `pos_ned_m` heading `yaw_rad`.
    pub fn body_state(&self, pos_ned_m: Vector3, yaw_rad: Real) -> RigidBodyState {
        let va = self.airspeed_mps;
        let (a, b) = (self.alpha_rad, self.beta_rad);
        RigidBodyState {
            pos_ned_m,
            vel_frd_mps: Vector3::new(va * a.cos() * b.cos(), va * b.sin(), va * a.sin() * b.cos()),
            quat: UnitQuaternion::from_euler_angles(0.0, a, yaw_rad).into_inner(),
            rates_frd_radps: Vector3::zeros(),
        }
    }

    /// The full state (body plus actuators at trim).
    pub fn state(&self, pos_ned_m: Vector3, yaw_rad: Real) -> FixedWingState {
        FixedWingState {
            body: self.body_state(pos_ned_m, yaw_rad),
            surfaces: self.surfaces,
        }
    }
}

impl FixedWingModel {
    /// Solves straight, wings-level, constant-altitude flight at
    /// `airspeed_mps` in still air: unknowns α, δe, δt, β, δa, δr; residuals
    /// u̇, ẇ, q̇, v̇, ṗ, ṙ. Newton's method with a finite-difference
    /// Jacobian, started from α = 0.05, δe = −0.1, δt = 0.8 (where the propeller still gives thrust). Returns None
    /// when it does not converge (for example below the stall speed) or the
    /// solution is outside the actuator limits.
    pub fn trim(&self, airspeed_mps: Real) -> Option<Trim> {
        if !(airspeed_mps.is_finite() && airspeed_mps > 0.0) {
            return None;
        }
        let resid = |x: &[Real; 6]| -> [Real; 6] {
            let t = Trim {
                airspeed_mps,
                alpha_rad: x[0],
                beta_rad: x[3],
                surfaces: Surfaces {
                    elevator_rad: x[1],
                    aileron_rad: x[4],
                    rudder_rad: x[5],
                    throttle: x[2],
                },
                residual: 0.0,
            };
            let b = t.body_state(Vector3::zeros(), 0.0);
            let (f, m) = self.forces_moments(&b, &t.surfaces, &Vector3::zeros());
            let d = self.body.derivative(&b, &f, &m);
            [
                d.vel_frd_mps.x,
                d.vel_frd_mps.z,
                d.rates_frd_radps.y,
                d.vel_frd_mps.y,
                d.rates_frd_radps.x,
                d.rates_frd_radps.z,
            ]
        };
        let mut x = [0.05, -0.1, 0.8, 0.0, 0.0, 0.0];
        for _ in 0..50 {
            let r = resid(&x);
            let rn = r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            if !rn.is_finite() {
                return None;
            }
            if rn < 1e-11 {
                break;
            }
            let mut jac = nalgebra::SMatrix::<Real, 6, 6>::zeros();
            for j in 0..6 {
                let h = 1e-7;
                let mut xp = x;
                xp[j] += h;
                let mut xm = x;
                xm[j] -= h;
                let (rp, rm) = (resid(&xp), resid(&xm));
                for i in 0..6 {
                    jac[(i, j)] = (rp[i] - rm[i]) / (2.0 * h);
                }
            }
            let rv = nalgebra::SVector::<Real, 6>::from_column_slice(&r);
            let dx = jac.lu().solve(&rv)?;
            for i in 0..6 {
                // Damped steps keep the first iterations inside the
                // attached-flow region.
                x[i] -= dx[i].clamp(-0.2, 0.2);
            }
        }
        let r = resid(&x);
        let residual = r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let a = &self.actuators;
        let inside = x[1] >= a[0].min
            && x[1] <= a[0].max
            && x[2] >= a[3].min
            && x[2] <= a[3].max
            && x[4] >= a[1].min
            && x[4] <= a[1].max
            && x[5] >= a[2].min
            && x[5] <= a[2].max;
        if residual > 1e-6 || !inside || x[0] >= self.aero.stall_alpha_rad {
            return None;
        }
        Some(Trim {
            airspeed_mps,
            alpha_rad: x[0],
            beta_rad: x[3],
            surfaces: Surfaces {
                elevator_rad: x[1],
                aileron_rad: x[4],
                rudder_rad: x[5],
                throttle: x[2],
            },
            residual,
        })
    }

    /// The Euler-angle state derivative used for linearisation:
    /// x = [pn, pe, pd, u, v, w, φ, θ, ψ, p, q, r], actuators held at `s`.
    pub fn euler_derivative(&self, x: &[Real; 12], s: &Surfaces) -> [Real; 12] {
        let (phi, theta, psi) = (x[6], x[7], x[8]);
        let b = RigidBodyState {
            pos_ned_m: Vector3::new(x[0], x[1], x[2]),
            vel_frd_mps: Vector3::new(x[3], x[4], x[5]),
            quat: UnitQuaternion::from_euler_angles(phi, theta, psi).into_inner(),
            rates_frd_radps: Vector3::new(x[9], x[10], x[11]),
        };
        let (f, m) = self.forces_moments(&b, s, &Vector3::zeros());
        let d = self.body.derivative(&b, &f, &m);
        let (p, q, r) = (x[9], x[10], x[11]);
        // Equation (5).
        let (sp, cp) = phi.sin_cos();
        let (tt, ct) = (theta.tan(), theta.cos());
        let phi_dot = p + sp * tt * q + cp * tt * r;
        let theta_dot = cp * q - sp * r;
        let psi_dot = (sp * q + cp * r) / ct;
        [
            d.pos_ned_m.x,
            d.pos_ned_m.y,
            d.pos_ned_m.z,
            d.vel_frd_mps.x,
            d.vel_frd_mps.y,
            d.vel_frd_mps.z,
            phi_dot,
            theta_dot,
            psi_dot,
            d.rates_frd_radps.x,
            d.rates_frd_radps.y,
            d.rates_frd_radps.z,
        ]
    }

    /// Numerical linearisation about a trim (actuators fixed): the
    /// longitudinal matrix in [u, w, q, θ, h] and the lateral one in
    /// [v, p, r, φ, ψ] (central differences).
    pub fn linearise(
        &self,
        trim: &Trim,
    ) -> (nalgebra::SMatrix<Real, 5, 5>, nalgebra::SMatrix<Real, 5, 5>) {
        let b = trim.body_state(Vector3::zeros(), 0.0);
        let x0 = [
            0.0,
            0.0,
            0.0,
            b.vel_frd_mps.x,
            b.vel_frd_mps.y,
            b.vel_frd_mps.z,
            0.0,
            trim.alpha_rad,
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        // h = −pd: index 2 with a sign flip on both sides.
        let lon = [(3, 1.0), (5, 1.0), (10, 1.0), (7, 1.0), (2, -1.0)];
        let lat = [(4, 1.0), (9, 1.0), (11, 1.0), (6, 1.0), (8, 1.0)];
        let build = |idx: &[(usize, Real); 5]| {
            let mut a = nalgebra::SMatrix::<Real, 5, 5>::zeros();
            for (j, &(xj, sj)) in idx.iter().enumerate() {
                let h = 1e-6;
                let mut xp = x0;
                xp[xj] += h * sj;
                let mut xm = x0;
                xm[xj] -= h * sj;
                let fp = self.euler_derivative(&xp, &trim.surfaces);
                let fm = self.euler_derivative(&xm, &trim.surfaces);
                for (i, &(xi, si)) in idx.iter().enumerate() {
                    a[(i, j)] = si * (fp[xi] - fm[xi]) / (2.0 * h);
                }
            }
            a
        };
        (build(&lon), build(&lat))
    }
}
