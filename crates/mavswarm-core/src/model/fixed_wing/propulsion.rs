//! Propulsion: the motor/propeller model and the throttle for a thrust.

use super::*;

impl FixedWingModel {
    /// Propeller speed (rad/s), thrust (N) and torque (N·m) at airspeed
    /// `va_mps` and throttle `throttle` (0..1). The quadratic C_T(J) fit is
    /// valid only up to the windmill advance ratio; beyond it the
    /// propeller freewheels: no thrust and no torque.
    pub fn propeller(&self, va_mps: Real, throttle: Real) -> (Real, Real, Real) {
        self.propeller_with(&self.consts(), va_mps, throttle)
    }

    /// [`FixedWingModel::propeller`] with the step's constants `k` (of this
    /// model, [`FixedWingModel::consts`]): the same operations in the same
    /// order, the parts that depend on the params and the density alone
    /// taken from `k`.
    #[inline(always)]
    pub(crate) fn propeller_with(
        &self,
        k: &Consts,
        va_mps: Real,
        throttle: Real,
    ) -> (Real, Real, Real) {
        let p = &self.prop;
        let tau = std::f64::consts::TAU;
        let va = va_mps.max(0.0);
        let v_in = p.voltage_max_v * clamp(throttle, 0.0, 1.0);
        // The motor balance of `motor_balance`, term by term.
        let b = k.mb_b_va * va + k.mb_b0;
        let c_aero = k.mb_c_va2 * va * va;
        let c = c_aero - k.kq_per_r * v_in + k.mb_idle;
        let disc = b * b - k.mb_4a * c;
        let omega = if disc > 0.0 && k.mb_a_ok {
            ((-b + disc.sqrt()) / k.mb_2a).max(0.0)
        } else {
            0.0
        };
        if omega < 1e-6 {
            return (0.0, 0.0, 0.0);
        }
        let d = p.prop_diameter_m;
        let j = tau * va / (omega * d);
        let ct = p.c_t[0] + p.c_t[1] * j + p.c_t[2] * j * j;
        let cq = p.c_q[0] + p.c_q[1] * j + p.c_q[2] * j * j;
        let n = omega / tau;
        let thrust = k.rho * n * n * k.d4 * ct;
        let torque = k.rho * n * n * k.d5 * cq;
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
        self.throttle_for_thrust_with(&self.consts(), va_mps, thrust_n)
    }

    /// [`FixedWingModel::throttle_for_thrust`] with this model's constants
    /// `k`: the same throttle.
    pub(crate) fn throttle_for_thrust_with(
        &self,
        k: &Consts,
        va_mps: Real,
        thrust_n: Real,
    ) -> Real {
        if !thrust_n.is_finite() || thrust_n <= 0.0 {
            return 0.0;
        }
        if self.propeller_with(k, va_mps, 1.0).1 <= thrust_n {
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
}
