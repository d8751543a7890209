//! The parts of the force model that depend on the params and the air
//! density alone ([`Consts`]).

use super::FixedWingModel;
use crate::math::Real;

/// The parts of the force model that depend on the params and the air
/// density alone, computed once a step ([`FixedWingModel::consts`]) with
/// the operations the per-stage formulas used, so every stage sees the
/// same values bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Consts {
    /// ρ, kg/m³.
    pub(super) rho: Real,
    /// ½ ρ.
    pub(super) half_rho: Real,
    /// π e AR, the quadratic polar's denominator.
    pub(super) polar_k: Real,
    /// d⁴ and d⁵ of the propeller diameter.
    pub(super) d4: Real,
    pub(super) d5: Real,
    /// The motor balance of `motor_balance`: 2a, 4a, a ≠ 0, b = b_va·Va
    /// + b0, c_aero = c_va2·Va·Va, c_idle, and k_Q / R.
    pub(super) mb_2a: Real,
    pub(super) mb_4a: Real,
    pub(super) mb_a_ok: bool,
    pub(super) mb_b_va: Real,
    pub(super) mb_b0: Real,
    pub(super) mb_c_va2: Real,
    pub(super) mb_idle: Real,
    pub(super) kq_per_r: Real,
    /// e^(2 M α₀) of the stall blend ([`FixedWingModel::stall_exp`]).
    pub(super) stall_e: Real,
}

impl FixedWingModel {
    /// The step's constants of this model at its current density.
    #[inline]
    pub(crate) fn consts(&self) -> Consts {
        let p = &self.prop;
        let rho = self.air_density_kg_m3;
        let d = p.prop_diameter_m;
        let tau = std::f64::consts::TAU;
        let ar = self.span_m * self.span_m / self.wing_area_m2;
        let a = p.c_q[0] * rho * d.powi(5) / (tau * tau);
        Consts {
            rho,
            half_rho: 0.5 * rho,
            polar_k: std::f64::consts::PI * self.aero.oswald * ar,
            d4: d.powi(4),
            d5: d.powi(5),
            mb_2a: 2.0 * a,
            mb_4a: 4.0 * a,
            mb_a_ok: a.abs() > 1e-15,
            mb_b_va: p.c_q[1] * rho * d.powi(4) / tau,
            mb_b0: p.k_q_nm_per_a * p.k_v_vs_per_rad / p.resistance_ohm,
            mb_c_va2: p.c_q[2] * rho * d.powi(3),
            mb_idle: p.k_q_nm_per_a * p.no_load_current_a,
            kq_per_r: p.k_q_nm_per_a / p.resistance_ohm,
            stall_e: self.stall_exp(),
        }
    }
}
