//! The boat params file (`params/boat.toml`): Fossen's 3-DOF form.

use std::path::Path;

use serde::Deserialize;

use crate::config::{Checker, ConfigError};
use crate::control::ground::GroundGains;
use crate::math::{Matrix3, Real, Vector3};
use crate::model::surface::BoatModel;
use crate::params::ranges;
use crate::params::rover::check_gains;

/// Largest ratio of largest to smallest eigenvalue of the mass matrix.
pub const MASS_CONDITION_MAX: Real = 1e6;
/// Largest damping per unit of the matching mass-matrix diagonal (linear:
/// 1/s; quadratic: 1/m or 1/rad).
pub const DAMPING_PER_MASS_MAX: Real = 100.0;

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
    /// [`ConfigError::Invalid`] naming `file` and the key under `prefix`.
    pub fn validate(&self, file: &Path, prefix: &str) -> Result<(), ConfigError> {
        let join = |k: &str| {
            if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            }
        };
        let h = Checker::section(file, prefix, "hull");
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
        let t = Checker::section(file, prefix, "thrusters");
        let th = &self.thrusters;
        t.positive("arm_m", th.arm_m)?;
        t.positive("k_pos_n_per_radps2", th.k_pos_n_per_radps2)?;
        t.positive("k_neg_n_per_radps2", th.k_neg_n_per_radps2)?;
        t.positive("speed_max_radps", th.speed_max_radps)?;
        t.positive("tau_s", th.tau_s)?;
        if !(th.speed_min_radps.is_finite() && th.speed_min_radps <= 0.0) {
            return Err(t.fail("speed_min_radps", "expected a number ≤ 0 (reverse)"));
        }
        check_gains(file, &join("control"), &self.control)?;
        ranges::check(ranges::Schema::Boat, self, file, prefix)?;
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
