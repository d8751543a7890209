//! The surface vessel (USV): Fossen's 3-DOF manoeuvring model in surge,
//! sway and yaw, with two thrusters.
//!
//! With ν_r = ν − ν_c the velocity relative to an irrotational, constant
//! water current V_c (NED):
//!
//! ```text
//! M ν̇_r + C(ν_r) ν_r + D(ν_r) ν_r = τ
//! η̇ = R(ψ) ν_r + V_c
//! M = M_RB + M_A = [[m11, 0, 0], [0, m22, m23], [0, m23, m33]]
//! C(ν) = [[0, 0, −m22 v − m23 r], [0, 0, m11 u], [m22 v + m23 r, −m11 u, 0]]
//! D(ν) = diag(X_u, Y_v, N_r) + diag(X_uu |u|, Y_vv |v|, N_rr |r|)
//! τ = (T1 + T2, 0, l (T1 − T2))
//! T_i = k_pos n_i |n_i| (n_i ≥ 0) or k_neg n_i |n_i| (n_i < 0)
//! ṅ_i = (sat(n_cmd,i) − n_i) / T_n
//! ```
//!
//! Thruster 1 is the port one (y = −l), thruster 2 starboard (y = +l).

use crate::math::{Matrix3, Real, UnitQuaternion, Vector3, wrap_pi};
use crate::model::{Dynamics, OdeState, rk4_step};

/// The vessel's figures (3-DOF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoatModel {
    /// Mass matrix M = M_RB + M_A over (u, v, r), kg and kg·m, kg·m².
    pub mass: Matrix3,
    /// Its inverse.
    pub mass_inv: Matrix3,
    /// Linear damping (X_u, Y_v, N_r) as positive numbers, N·s/m and N·m·s.
    pub damping_linear: Vector3,
    /// Quadratic damping (X_uu, Y_vv, N_rr) as positive numbers.
    pub damping_quadratic: Vector3,
    /// Thruster arm l (half the thruster spacing), m.
    pub thruster_arm_m: Real,
    /// Thrust coefficient forward, N/(rad/s)².
    pub k_pos: Real,
    /// Thrust coefficient reverse, N/(rad/s)².
    pub k_neg: Real,
    /// Highest propeller speed, rad/s.
    pub n_max_radps: Real,
    /// Lowest (most negative) propeller speed, rad/s.
    pub n_min_radps: Real,
    /// Propeller time constant, s.
    pub tau_n_s: Real,
    /// Deck height above the waterline, m.
    pub deck_height_m: Real,
    /// Deck radius, m.
    pub deck_radius_m: Real,
}

/// The integrated boat state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoatState {
    /// Position NED, m (z stays on the water surface).
    pub pos_ned_m: Vector3,
    /// Heading ψ, rad.
    pub yaw_rad: Real,
    /// Velocity relative to the water (u_r, v_r, r), m/s, m/s, rad/s.
    pub nu_rel: Vector3,
    /// Propeller speeds (port, starboard), rad/s.
    pub n_radps: [Real; 2],
}

impl OdeState for BoatState {
    fn add_scaled(&self, d: &Self, h: Real) -> Self {
        Self {
            pos_ned_m: self.pos_ned_m + d.pos_ned_m * h,
            yaw_rad: self.yaw_rad + d.yaw_rad * h,
            nu_rel: self.nu_rel + d.nu_rel * h,
            n_radps: [
                self.n_radps[0] + d.n_radps[0] * h,
                self.n_radps[1] + d.n_radps[1] * h,
            ],
        }
    }

    fn project(&mut self) {
        self.yaw_rad = wrap_pi(self.yaw_rad);
    }

    fn is_zero(&self) -> bool {
        self.pos_ned_m == Vector3::zeros()
            && self.yaw_rad == 0.0
            && self.nu_rel == Vector3::zeros()
            && self.n_radps == [0.0, 0.0]
    }
}

/// Water current, the water surface height and the wind over it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WaterEnv {
    /// Current velocity, NED, m/s (horizontal).
    pub current_ned_mps: Vector3,
    /// Water surface as NED down, m.
    pub surface_down_m: Real,
    /// The wind, NED m/s: it pushes on the hull above the water.
    pub wind_ned_mps: Vector3,
}

/// Drag area of the hull above the water, head-on and side-on, m² (C_D
/// 1; an Otter-sized boat: 0.3 and 0.8).
pub const WIND_AREA_M2: [Real; 2] = [0.3, 0.8];

/// Propeller speed commands (port, starboard), rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ThrusterCommand(pub [Real; 2]);

/// The held input of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoatInput {
    /// Propeller commands.
    pub cmd: ThrusterCommand,
    /// Water.
    pub water: WaterEnv,
}

fn rot(yaw: Real) -> (Real, Real) {
    (yaw.cos(), yaw.sin())
}

impl BoatState {
    /// Velocity over ground, NED, m/s.
    pub fn vel_ned_mps(&self, current_ned_mps: &Vector3) -> Vector3 {
        let (c, s) = rot(self.yaw_rad);
        let (u, v) = (self.nu_rel.x, self.nu_rel.y);
        Vector3::new(
            c * u - s * v + current_ned_mps.x,
            s * u + c * v + current_ned_mps.y,
            0.0,
        )
    }

    /// Attitude body → NED (level on calm water).
    pub fn attitude(&self) -> UnitQuaternion {
        UnitQuaternion::from_euler_angles(0.0, 0.0, self.yaw_rad)
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.pos_ned_m.iter().all(|x| x.is_finite())
            && self.yaw_rad.is_finite()
            && self.nu_rel.iter().all(|x| x.is_finite())
            && self.n_radps.iter().all(|x| x.is_finite())
    }
}

/// The propeller diameter the boat's power is computed with, m (the
/// Otter's thrusters).
pub const PROPELLER_DIAMETER_M: Real = 0.2;
/// Ideal (momentum-theory) power over shaft power of the boat's
/// propellers.
pub const PROPELLER_EFFICIENCY: Real = 0.7;
/// Sea-water density, kg/m³.
pub const WATER_DENSITY_KG_M3: Real = 1025.0;

impl BoatModel {
    /// Thrust of one propeller at speed `n`, N.
    pub fn thrust_n(&self, n_radps: Real) -> Real {
        let k = if n_radps >= 0.0 {
            self.k_pos
        } else {
            self.k_neg
        };
        k * n_radps * n_radps.abs()
    }

    /// The propeller speed giving thrust `t` (inverse of [`Self::thrust_n`],
    /// saturated), rad/s.
    pub fn speed_for_thrust(&self, t_n: Real) -> Real {
        let n = if t_n >= 0.0 {
            (t_n / self.k_pos).sqrt()
        } else {
            -(-t_n / self.k_neg).sqrt()
        };
        n.clamp(self.n_min_radps, self.n_max_radps)
    }

    /// The shaft power the two propellers draw, W, from momentum theory:
    /// each thrust T at advance speed V through the water needs the ideal
    /// power |T| (|V|/2 + √(V²/4 + |T| / (2 ρ A))) over a propeller
    /// efficiency ([`PROPELLER_DIAMETER_M`], [`PROPELLER_EFFICIENCY`],
    /// sea water).
    pub fn shaft_power_w(&self, s: &BoatState) -> Real {
        let area = std::f64::consts::PI * 0.25 * PROPELLER_DIAMETER_M * PROPELLER_DIAMETER_M;
        let v = s.nu_rel.x.abs();
        s.n_radps
            .iter()
            .map(|&n| {
                let t = self.thrust_n(n).abs();
                t * (0.5 * v + (0.25 * v * v + t / (2.0 * WATER_DENSITY_KG_M3 * area)).sqrt())
            })
            .sum::<Real>()
            / PROPELLER_EFFICIENCY
    }

    /// Largest forward and reverse thrust of one propeller, N.
    pub fn thrust_limits_n(&self) -> (Real, Real) {
        (
            self.thrust_n(self.n_max_radps),
            self.thrust_n(self.n_min_radps),
        )
    }

    /// Generalised force (X, Y, N) of the propellers.
    pub fn tau(&self, n: &[Real; 2]) -> Vector3 {
        let t1 = self.thrust_n(n[0]);
        let t2 = self.thrust_n(n[1]);
        Vector3::new(t1 + t2, 0.0, self.thruster_arm_m * (t1 - t2))
    }

    /// Damping force magnitude in surge at relative speed `u`, N (positive
    /// opposes motion).
    pub fn surge_damping_n(&self, u: Real) -> Real {
        (self.damping_linear.x + self.damping_quadratic.x * u.abs()) * u
    }

    /// The steady surge speed through the water under total thrust `x_n`:
    /// the root of (X_u + X_uu |u|) u = X, m/s.
    pub fn steady_surge_mps(&self, x_n: Real) -> Real {
        let (a, b) = (self.damping_quadratic.x, self.damping_linear.x);
        let s = x_n.signum();
        let x = x_n.abs();
        let u = if a > 0.0 {
            (-b + (b * b + 4.0 * a * x).sqrt()) / (2.0 * a)
        } else {
            x / b
        };
        s * u
    }

    /// Advances by one RK4 step of `dt_s`; z stays on the water surface.
    pub fn step(&self, s: &mut BoatState, input: &BoatInput, dt_s: Real) {
        *s = rk4_step(self, s, input, dt_s);
        s.pos_ned_m.z = input.water.surface_down_m;
    }
}

impl Dynamics for BoatModel {
    type State = BoatState;
    type Input = BoatInput;

    fn derivative(&self, s: &BoatState, input: &BoatInput) -> BoatState {
        let (u, v, r) = (s.nu_rel.x, s.nu_rel.y, s.nu_rel.z);
        let m = &self.mass;
        let (m11, m22, m23) = (m[(0, 0)], m[(1, 1)], m[(1, 2)]);
        let c_nu = Vector3::new(
            (-m22 * v - m23 * r) * r,
            m11 * u * r,
            (m22 * v + m23 * r) * u - m11 * u * v,
        );
        let dl = self.damping_linear;
        let dq = self.damping_quadratic;
        let d_nu = Vector3::new(
            (dl.x + dq.x * u.abs()) * u,
            (dl.y + dq.y * v.abs()) * v,
            (dl.z + dq.z * r.abs()) * r,
        );
        let n = [
            s.n_radps[0].clamp(self.n_min_radps, self.n_max_radps),
            s.n_radps[1].clamp(self.n_min_radps, self.n_max_radps),
        ];
        let (c, sn) = rot(s.yaw_rad);
        let vc = input.water.current_ned_mps;
        let mut tau = self.tau(&n);
        let w = input.water.wind_ned_mps;
        if w != Vector3::zeros() {
            // The wind's push: air drag on the air-relative velocity less
            // that in still air (the hull's damping holds the rest), body
            // axes.
            let to_body = |x: Real, y: Real| (c * x + sn * y, -sn * x + c * y);
            let (cu, cv) = to_body(vc.x, vc.y);
            let (gu, gv) = (u + cu, v + cv);
            let (wu, wv) = to_body(w.x, w.y);
            let k = 0.5 * crate::math::SEA_LEVEL_DENSITY_KG_M3;
            let push = |rel: Real, still: Real, area: Real| {
                k * area * (rel * rel.abs() - still * still.abs())
            };
            tau.x += push(wu - gu, -gu, WIND_AREA_M2[0]);
            tau.y += push(wv - gv, -gv, WIND_AREA_M2[1]);
        }
        let nu_dot = self.mass_inv * (tau - c_nu - d_nu);
        let cmd = input.cmd.0;
        let n_dot = [0, 1]
            .map(|i| (cmd[i].clamp(self.n_min_radps, self.n_max_radps) - n[i]) / self.tau_n_s);
        BoatState {
            pos_ned_m: Vector3::new(c * u - sn * v + vc.x, sn * u + c * v + vc.y, 0.0),
            yaw_rad: r,
            nu_rel: nu_dot,
            n_radps: n_dot,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn otter() -> BoatModel {
        let mass = Matrix3::new(85.5, 0.0, 0.0, 0.0, 162.5, 12.25, 0.0, 12.25, 42.65);
        BoatModel {
            mass,
            mass_inv: mass.try_inverse().expect("invertible"),
            damping_linear: Vector3::new(77.55, 162.5, 42.65),
            damping_quadratic: Vector3::new(0.0, 100.0, 426.5),
            thruster_arm_m: 0.395,
            k_pos: 0.01108,
            k_neg: 0.006445,
            n_max_radps: 103.9,
            n_min_radps: -101.7,
            tau_n_s: 0.1,
            deck_height_m: 0.3,
            deck_radius_m: 0.5,
        }
    }

    #[test]
    fn coriolis_does_no_work() {
        // νᵀ C(ν) ν = 0 for the skew-symmetric C.
        let m = otter();
        let s = BoatState {
            nu_rel: Vector3::new(1.3, -0.4, 0.2),
            ..BoatState::default()
        };
        let input = BoatInput {
            cmd: ThrusterCommand::default(),
            water: WaterEnv::default(),
        };
        let d = m.derivative(&s, &input);
        // Power balance: νᵀ M ν̇ = −νᵀ D ν when τ = 0.
        let lhs = s.nu_rel.dot(&(m.mass * d.nu_rel));
        let (u, v, r) = (s.nu_rel.x, s.nu_rel.y, s.nu_rel.z);
        let dl = m.damping_linear;
        let dq = m.damping_quadratic;
        let diss = (dl.x + dq.x * u.abs()) * u * u
            + (dl.y + dq.y * v.abs()) * v * v
            + (dl.z + dq.z * r.abs()) * r * r;
        assert!((lhs + diss).abs() < 1e-9, "{lhs} vs {}", -diss);
    }

    #[test]
    fn thrust_inverse_round_trips() {
        let m = otter();
        for t in [-50.0, -1.0, 0.0, 3.0, 100.0] {
            assert!((m.thrust_n(m.speed_for_thrust(t)) - t).abs() < 1e-9);
        }
    }
}
