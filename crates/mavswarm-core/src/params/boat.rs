//! The boat params file (`params/boat.toml`): Fossen's 3-DOF form.

use serde::Deserialize;

use crate::control::ground::GroundGains;
use crate::math::{Matrix3, Real, Vector3};
use crate::model::surface::BoatModel;
use crate::params::check::{Checker, ParamError};
use crate::params::ranges;
use crate::params::rover::check_gains;
use crate::params::sensors::SensorNoiseParams;

/// Largest ratio of largest to smallest eigenvalue of the mass matrix.
pub const MASS_CONDITION_MAX: Real = 1e6;
/// Largest damping per unit of the matching mass-matrix diagonal (linear:
/// 1/s; quadratic: 1/m or 1/rad).
pub const DAMPING_PER_MASS_MAX: Real = 100.0;
/// Largest surge acceleration the thrusters can give the hull from rest
/// (both at full thrust, forward or reverse, over M11), m/s² (the Otter:
/// 2.8 forward, 1.6 reverse).
pub const SURGE_ACCEL_MAX_MPS2: Real = 20.0;
/// Largest yaw acceleration the thrusters can give the hull from rest
/// (full forward on one side, full reverse on the other, over M33),
/// rad/s² (the Otter: 1.8).
pub const YAW_ACCEL_MAX_RADPS2: Real = 20.0;
/// Smallest damping time constant, in physics steps (see
/// [`ranges::PHYSICS_DT_REF_S`]): M_kk / D_k for the linear damping and
/// M_kk / (2 D_kk U) at the top speed U for the quadratic (the Otter:
/// 250, 20 and 30 steps).
pub const DAMPING_TIME_CONSTANT_MIN_STEPS: Real = ranges::TIME_CONSTANT_MIN_STEPS;
/// Largest product of a speed or yaw-rate P gain and the loop's lag (the
/// thruster time constant plus one controller period); the I gain at
/// most P / lag (the Routh bound of a PI loop on an integrator behind a
/// lag). The Otter: 0.12 surge, 0.48 yaw rate.
pub const LOOP_GAIN_LAG_MAX: Real = 2.0;

/// A surface vessel.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoatParams {
    /// Always `"boat"`.
    pub kind: String,
    /// A short name.
    pub name: String,
    /// Hull: mass matrix and damping.
    pub hull: Hull,
    /// The two thrusters.
    pub thrusters: Thrusters,
    /// Autopilot gains and limits.
    #[serde(default)]
    pub control: GroundGains,
    /// The battery pack (`[battery]`; every key optional, the kind's default
    /// pack otherwise). Not part of the generated parameters.
    #[serde(
        default = "crate::params::battery::default_boat",
        deserialize_with = "crate::params::battery::de_boat",
        skip_serializing
    )]
    pub battery: crate::params::battery::BatteryParams,
    /// Navigation-sensor noise and timing (`[sensors]`; absent: exact).
    #[serde(default, skip_serializing_if = "SensorNoiseParams::is_off")]
    pub sensors: SensorNoiseParams,
}

/// Hull figures in the 3-DOF (surge, sway, yaw) form.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Hull {
    /// Mass matrix M = M_RB + M_A over (u, v, r), rows.
    pub mass_matrix: [[Real; 3]; 3],
    /// Linear damping (X_u, Y_v, N_r), positive, N·s/m, N·s/m, N·m·s.
    pub damping_linear: [Real; 3],
    /// Quadratic damping (X_uu, Y_vv, N_rr), positive.
    pub damping_quadratic: [Real; 3],
    /// Deck height above the waterline, m.
    pub deck_height_m: Real,
    /// Deck radius, m.
    pub deck_radius_m: Real,
}

/// Two propellers, port and starboard.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Thrusters {
    /// Lateral offset of each propeller from the centre line, m.
    pub arm_m: Real,
    /// Thrust coefficient forward, N/(rad/s)².
    pub k_pos_n_per_radps2: Real,
    /// Thrust coefficient reverse, N/(rad/s)².
    pub k_neg_n_per_radps2: Real,
    /// Highest propeller speed, rad/s.
    pub speed_max_radps: Real,
    /// Lowest (reverse) propeller speed, rad/s (negative).
    pub speed_min_radps: Real,
    /// Propeller time constant, s.
    pub tau_s: Real,
}

impl BoatParams {
    /// The mass matrix.
    pub fn mass(&self) -> Matrix3 {
        let m = self.hull.mass_matrix;
        Matrix3::new(
            m[0][0], m[0][1], m[0][2], //
            m[1][0], m[1][1], m[1][2], //
            m[2][0], m[2][1], m[2][2],
        )
    }

    /// Range checks, naming the key of the first failure.
    ///
    /// # Errors
    /// [`ParamError`] naming the key under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let join = |k: &str| {
            if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            }
        };
        let h = Checker::section(prefix, "hull");
        let m = self.mass();
        if !m.iter().all(|x| x.is_finite()) || (m - m.transpose()).abs().max() > 1e-9 {
            return Err(h.fail("mass_matrix", "expected a finite symmetric 3×3 matrix"));
        }
        if m[(0, 1)] != 0.0 || m[(0, 2)] != 0.0 {
            return Err(h.fail(
                "mass_matrix",
                "expected surge decoupled from sway and yaw (M12 = M13 = 0) in the 3-DOF form",
            ));
        }
        if m.symmetric_eigenvalues().iter().any(|&e| e <= 0.0) {
            return Err(h.fail("mass_matrix", "expected a positive-definite matrix"));
        }
        // A hull's sway mass (rigid body plus the large sway added mass)
        // exceeds its surge mass; the reverse makes the Munk moment
        // (M22 − M11) u v a strong destabilising yaw moment.
        if m[(0, 0)] > m[(1, 1)] {
            return Err(h.fail(
                "mass_matrix",
                format!(
                    "expected mass_matrix[0][0] (surge, {}) at most mass_matrix[1][1] (sway, {}): sway added mass exceeds surge added mass",
                    ranges::number(m[(0, 0)]),
                    ranges::number(m[(1, 1)])
                ),
            ));
        }
        // Before `model()` inverts it.
        ranges::check_spd(&m, 1e-2, MASS_CONDITION_MAX).map_err(|e| h.fail("mass_matrix", e))?;
        for k in 0..3 {
            h.positive(&format!("damping_linear[{k}]"), self.hull.damping_linear[k])?;
            h.non_negative(
                &format!("damping_quadratic[{k}]"),
                self.hull.damping_quadratic[k],
            )?;
        }
        h.non_negative("deck_height_m", self.hull.deck_height_m)?;
        h.positive("deck_radius_m", self.hull.deck_radius_m)?;
        let t = Checker::section(prefix, "thrusters");
        let th = &self.thrusters;
        t.positive("arm_m", th.arm_m)?;
        t.positive("k_pos_n_per_radps2", th.k_pos_n_per_radps2)?;
        t.positive("k_neg_n_per_radps2", th.k_neg_n_per_radps2)?;
        t.positive("speed_max_radps", th.speed_max_radps)?;
        t.positive("tau_s", th.tau_s)?;
        if !(th.speed_min_radps.is_finite() && th.speed_min_radps <= 0.0) {
            return Err(t.fail("speed_min_radps", "expected a number ≤ 0 (reverse)"));
        }
        check_gains(&join("control"), &self.control)?;
        ranges::check(crate::params::VehicleKind::Boat, self, prefix)?;
        self.battery
            .validate(crate::params::VehicleKind::Boat, prefix)?;
        // Damping per unit of inertia: how fast each motion relaxes. The
        // allocation and the fixed-step integrator need it bounded.
        let hl = &self.hull;
        for k in 0..3 {
            let per = hl.damping_linear[k] / m[(k, k)];
            if per > DAMPING_PER_MASS_MAX {
                return Err(h.fail(
                    &format!("damping_linear[{k}]"),
                    format!(
                        "damping / mass_matrix[{k}][{k}] = {per:.3e} 1/s exceeds {DAMPING_PER_MASS_MAX} 1/s"
                    ),
                ));
            }
            let per = hl.damping_quadratic[k] / m[(k, k)];
            if per > DAMPING_PER_MASS_MAX {
                return Err(h.fail(
                    &format!("damping_quadratic[{k}]"),
                    format!(
                        "damping / mass_matrix[{k}][{k}] = {per:.3e} per m (or rad) exceeds {DAMPING_PER_MASS_MAX}"
                    ),
                ));
            }
        }
        let (t_max, t_min) = (
            th.k_pos_n_per_radps2 * th.speed_max_radps.powi(2),
            th.k_neg_n_per_radps2 * th.speed_min_radps.powi(2),
        );
        if !(t_max.is_finite() && t_min.is_finite()) {
            return Err(t.fail("speed_max_radps", "the thrust limits are not finite"));
        }
        // Thruster authority against the hull's inertia.
        for (key, thrust, what) in [
            ("k_pos_n_per_radps2", t_max, "forward"),
            ("k_neg_n_per_radps2", t_min, "reverse"),
        ] {
            let accel = 2.0 * thrust / m[(0, 0)];
            if accel > SURGE_ACCEL_MAX_MPS2 {
                return Err(t.fail(
                    key,
                    format!(
                        "full {what} thrust 2 × {} N over mass_matrix[0][0] gives a surge acceleration of {} m/s², expected at most {SURGE_ACCEL_MAX_MPS2} m/s²",
                        ranges::number(thrust),
                        ranges::number(accel)
                    ),
                ));
            }
        }
        let yaw_accel = (t_max + t_min) * th.arm_m / m[(2, 2)];
        if yaw_accel > YAW_ACCEL_MAX_RADPS2 {
            return Err(t.fail(
                "arm_m",
                format!(
                    "the thrusters give a yaw acceleration of {} rad/s² over mass_matrix[2][2], expected at most {YAW_ACCEL_MAX_RADPS2} rad/s²",
                    ranges::number(yaw_accel)
                ),
            ));
        }
        // Damping time constants at the speeds the thrusters reach: the
        // top speed U solves thrust = D U + D_q U² (surge, also used for
        // sway) and the top yaw rate the same for the yaw moment.
        let top = |force: Real, d: Real, q: Real| {
            if q > 0.0 {
                (-d + (d * d + 4.0 * q * force).sqrt()) / (2.0 * q)
            } else {
                force / d
            }
        };
        let u_top = top(2.0 * t_max, hl.damping_linear[0], hl.damping_quadratic[0]);
        let r_top = top(
            (t_max + t_min) * th.arm_m,
            hl.damping_linear[2],
            hl.damping_quadratic[2],
        );
        let tau_min = DAMPING_TIME_CONSTANT_MIN_STEPS * ranges::PHYSICS_DT_REF_S;
        let speeds = [("m/s", u_top), ("m/s", u_top), ("rad/s", r_top)];
        for (k, (unit, speed)) in speeds.into_iter().enumerate() {
            let mk = m[(k, k)];
            let tau = mk / hl.damping_linear[k];
            if tau < tau_min {
                return Err(h.fail(
                    &format!("damping_linear[{k}]"),
                    format!(
                        "expected at most {} (time constant mass_matrix[{k}][{k}] / damping_linear[{k}] = {} s, at least {} s = {DAMPING_TIME_CONSTANT_MIN_STEPS} physics steps of 1/250 s), got {}",
                        ranges::number(mk / tau_min),
                        ranges::number(tau),
                        ranges::number(tau_min),
                        ranges::number(hl.damping_linear[k])
                    ),
                ));
            }
            let q = hl.damping_quadratic[k];
            if q > 0.0 {
                let tau = mk / (2.0 * q * speed);
                if tau.is_nan() || tau < tau_min {
                    return Err(h.fail(
                        &format!("damping_quadratic[{k}]"),
                        format!(
                            "expected at most {} (time constant mass_matrix[{k}][{k}] / (2 damping_quadratic[{k}] U) = {} s at the top speed U = {} {unit} the thrusters reach, at least {} s = {DAMPING_TIME_CONSTANT_MIN_STEPS} physics steps of 1/250 s), got {}",
                            ranges::number(mk / (2.0 * tau_min * speed)),
                            ranges::number(tau),
                            ranges::number(speed),
                            ranges::number(tau_min),
                            ranges::number(q)
                        ),
                    ));
                }
            }
        }
        // Coupled: the sway–yaw entries of the mass matrix mix the motions,
        // so the fastest mode is the largest eigenvalue of M⁻¹ D (D the
        // damping slope at the top speeds), computed in the symmetric form
        // D^½ M⁻¹ D^½.
        let d_eff: Vec<Real> = (0..3)
            .map(|k| hl.damping_linear[k] + 2.0 * hl.damping_quadratic[k] * speeds[k].1)
            .collect();
        let d_half = Matrix3::from_diagonal(&Vector3::new(
            d_eff[0].sqrt(),
            d_eff[1].sqrt(),
            d_eff[2].sqrt(),
        ));
        let Some(m_inv) = m.try_inverse() else {
            return Err(h.fail("mass_matrix", "expected an invertible matrix"));
        };
        let sym = d_half * m_inv * d_half;
        let sym = (sym + sym.transpose()) * 0.5;
        let fastest = sym.symmetric_eigenvalues().max();
        if !fastest.is_finite() || fastest * tau_min > 1.0 {
            return Err(h.fail(
                "mass_matrix",
                format!(
                    "with the damping, the fastest coupled motion relaxes in {} s (1 / largest eigenvalue of M⁻¹ D at the top speeds), expected at least {} s = {DAMPING_TIME_CONSTANT_MIN_STEPS} physics steps of 1/250 s",
                    ranges::number(1.0 / fastest),
                    ranges::number(tau_min)
                ),
            ));
        }
        // The control loops act through the thrusters' lag.
        let c = Checker::section(prefix, "control");
        let g = &self.control;
        let lag = th.tau_s + 1.0 / g.rate_hz;
        for (kp, p, ki, i) in [
            ("speed_p", g.speed_p, "speed_i", g.speed_i),
            ("yaw_rate_p", g.yaw_rate_p, "yaw_rate_i", g.yaw_rate_i),
        ] {
            if p * lag > LOOP_GAIN_LAG_MAX {
                return Err(c.fail(
                    kp,
                    format!(
                        "expected at most {} ({LOOP_GAIN_LAG_MAX} / (thrusters.tau_s + 1 / control.rate_hz) = {LOOP_GAIN_LAG_MAX} / {} s), got {}: the loop would diverge",
                        ranges::number(LOOP_GAIN_LAG_MAX / lag),
                        ranges::number(lag),
                        ranges::number(p)
                    ),
                ));
            }
            if i * lag > p {
                return Err(c.fail(
                    ki,
                    format!(
                        "expected at most control.{kp} / (thrusters.tau_s + 1 / control.rate_hz) = {}, got {}: the loop would diverge",
                        ranges::number(p / lag),
                        ranges::number(i)
                    ),
                ));
            }
        }
        ranges::check_nested_loops(
            &c,
            &[
                (g.heading_p, g.yaw_rate_p, "heading_p", "yaw_rate_p"),
                (g.station_p, g.speed_p, "station_p", "speed_p"),
            ],
        )?;
        Ok(())
    }

    /// The model these params describe.
    pub fn model(&self) -> BoatModel {
        let mass = self.mass();
        let d = self.hull.damping_linear;
        let q = self.hull.damping_quadratic;
        let th = &self.thrusters;
        BoatModel {
            mass,
            mass_inv: mass.try_inverse().expect("validated positive definite"),
            damping_linear: Vector3::new(d[0], d[1], d[2]),
            damping_quadratic: Vector3::new(q[0], q[1], q[2]),
            thruster_arm_m: th.arm_m,
            k_pos: th.k_pos_n_per_radps2,
            k_neg: th.k_neg_n_per_radps2,
            n_max_radps: th.speed_max_radps,
            n_min_radps: th.speed_min_radps,
            tau_n_s: th.tau_s,
            deck_height_m: self.hull.deck_height_m,
            deck_radius_m: self.hull.deck_radius_m,
        }
    }
}
