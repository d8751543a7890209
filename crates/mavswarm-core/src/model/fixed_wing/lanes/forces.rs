//! The planes' forces and moments in lanes: the operations of
//! [`FixedWingModel::forces_moments_with`] lane-wise.

use super::{FixedWingLanes, QUAT, RATES, Rows, SURF, VEL};
use crate::math::Real;
use crate::model::fixed_wing::aero::{alpha_rows, sideslip_rows, stall_blend_rows};
use crate::model::fixed_wing::{Consts, FixedWingModel};
use crate::model::lanes::{F, cross};

/// A block's force-model coefficients, one row each ([`AeroCoeffs`](crate::model::fixed_wing::AeroCoeffs),
/// the geometry, and the constants of [`Consts`] the forces take).
#[derive(Debug, Clone, Copy)]
pub(super) struct AeroRows<const N: usize> {
    c_l0: F<N>,
    c_l_alpha: F<N>,
    c_l_q: F<N>,
    c_l_de: F<N>,
    c_d0: F<N>,
    c_d_alpha: F<N>,
    c_d_q: F<N>,
    c_d_de: F<N>,
    c_d_p: F<N>,
    drag_polar: [bool; N],
    c_m0: F<N>,
    c_m_alpha: F<N>,
    c_m_q: F<N>,
    c_m_de: F<N>,
    /// C_Y, C_ℓ and C_n: the constant, β, p, r, δa and δr terms.
    c_y: [F<N>; 6],
    c_ell: [F<N>; 6],
    c_n: [F<N>; 6],
    wing_area: F<N>,
    span: F<N>,
    chord: F<N>,
    half_rho: F<N>,
    polar_k: F<N>,
    /// The propeller and motor ([`FixedWingModel::propeller_with`]).
    prop: PropRows<N>,
}

/// A block's propeller and motor constants, one row each.
#[derive(Debug, Clone, Copy)]
struct PropRows<const N: usize> {
    voltage_max: F<N>,
    diameter: F<N>,
    c_t: [F<N>; 3],
    c_q: [F<N>; 3],
    rho: F<N>,
    d4: F<N>,
    d5: F<N>,
    mb_2a: F<N>,
    mb_4a: F<N>,
    mb_a_ok: [bool; N],
    mb_b_va: F<N>,
    mb_b0: F<N>,
    mb_c_va2: F<N>,
    mb_idle: F<N>,
    kq_per_r: F<N>,
}

impl<const N: usize> Default for PropRows<N> {
    fn default() -> Self {
        let z = F::ZERO;
        Self {
            voltage_max: z,
            diameter: z,
            c_t: [z; 3],
            c_q: [z; 3],
            rho: z,
            d4: z,
            d5: z,
            mb_2a: z,
            mb_4a: z,
            mb_a_ok: [false; N],
            mb_b_va: z,
            mb_b0: z,
            mb_c_va2: z,
            mb_idle: z,
            kq_per_r: z,
        }
    }
}

impl<const N: usize> PropRows<N> {
    /// Loads lane `l` with `model`'s propeller and `k`'s constants.
    fn load(&mut self, l: usize, model: &FixedWingModel, k: &Consts) {
        let p = &model.prop;
        let set = |row: &mut F<N>, v: Real| row.0[l] = v;
        set(&mut self.voltage_max, p.voltage_max_v);
        set(&mut self.diameter, p.prop_diameter_m);
        for i in 0..3 {
            self.c_t[i].0[l] = p.c_t[i];
            self.c_q[i].0[l] = p.c_q[i];
        }
        set(&mut self.rho, k.rho);
        set(&mut self.d4, k.d4);
        set(&mut self.d5, k.d5);
        set(&mut self.mb_2a, k.mb_2a);
        set(&mut self.mb_4a, k.mb_4a);
        set(&mut self.mb_b_va, k.mb_b_va);
        set(&mut self.mb_b0, k.mb_b0);
        set(&mut self.mb_c_va2, k.mb_c_va2);
        set(&mut self.mb_idle, k.mb_idle);
        set(&mut self.kq_per_r, k.kq_per_r);
        self.mb_a_ok[l] = k.mb_a_ok;
    }

    /// Thrust (N) and torque (N·m) at airspeed `va` and throttle
    /// `throttle`: [`FixedWingModel::propeller_with`] lane-wise, its
    /// branches as selections.
    #[inline(always)]
    fn thrust_torque(&self, va: F<N>, throttle: F<N>) -> (F<N>, F<N>) {
        let zero = F::ZERO;
        let tau = F::splat(std::f64::consts::TAU);
        let va = va.max(zero);
        let v_in = self.voltage_max * throttle.clamp(zero, F::splat(1.0));
        let b = self.mb_b_va * va + self.mb_b0;
        let c_aero = self.mb_c_va2 * va * va;
        let c = c_aero - self.kq_per_r * v_in + self.mb_idle;
        let disc = b * b - self.mb_4a * c;
        let root = ((-b + disc.sqrt()) / self.mb_2a).max(zero);
        let mut turns = [false; N];
        for (t, (d, ok)) in turns.iter_mut().zip(disc.0.iter().zip(self.mb_a_ok)) {
            *t = *d > 0.0 && ok;
        }
        let omega = F::select(turns, root, zero);
        let j = tau * va / (omega * self.diameter);
        let ct = self.c_t[0] + self.c_t[1] * j + self.c_t[2] * j * j;
        let cq = self.c_q[0] + self.c_q[1] * j + self.c_q[2] * j * j;
        let n = omega / tau;
        let thrust = self.rho * n * n * self.d4 * ct;
        let torque = self.rho * n * n * self.d5 * cq;
        // A propeller below 1e-6 rad/s gives nothing.
        let mut spins = [false; N];
        for (s, w) in spins.iter_mut().zip(omega.0) {
            *s = w >= 1e-6;
        }
        (
            F::select(spins, thrust.max(zero), zero),
            F::select(spins, torque.max(zero), zero),
        )
    }
}

impl<const N: usize> Default for AeroRows<N> {
    fn default() -> Self {
        let z = F::ZERO;
        Self {
            c_l0: z,
            c_l_alpha: z,
            c_l_q: z,
            c_l_de: z,
            c_d0: z,
            c_d_alpha: z,
            c_d_q: z,
            c_d_de: z,
            c_d_p: z,
            drag_polar: [false; N],
            c_m0: z,
            c_m_alpha: z,
            c_m_q: z,
            c_m_de: z,
            c_y: [z; 6],
            c_ell: [z; 6],
            c_n: [z; 6],
            wing_area: z,
            span: z,
            chord: z,
            half_rho: z,
            polar_k: z,
            prop: PropRows::default(),
        }
    }
}

impl<const N: usize> AeroRows<N> {
    /// Loads lane `l` with `model`'s coefficients and `k`'s constants.
    pub(super) fn load(&mut self, l: usize, model: &FixedWingModel, k: &Consts) {
        let a = &model.aero;
        let set = |row: &mut F<N>, v: Real| row.0[l] = v;
        set(&mut self.c_l0, a.c_l0);
        set(&mut self.c_l_alpha, a.c_l_alpha);
        set(&mut self.c_l_q, a.c_l_q);
        set(&mut self.c_l_de, a.c_l_de);
        set(&mut self.c_d0, a.c_d0);
        set(&mut self.c_d_alpha, a.c_d_alpha);
        set(&mut self.c_d_q, a.c_d_q);
        set(&mut self.c_d_de, a.c_d_de);
        set(&mut self.c_d_p, a.c_d_p);
        set(&mut self.c_m0, a.c_m0);
        set(&mut self.c_m_alpha, a.c_m_alpha);
        set(&mut self.c_m_q, a.c_m_q);
        set(&mut self.c_m_de, a.c_m_de);
        set(&mut self.wing_area, model.wing_area_m2);
        set(&mut self.span, model.span_m);
        set(&mut self.chord, model.chord_m);
        set(&mut self.half_rho, k.half_rho);
        set(&mut self.polar_k, k.polar_k);
        let y = [a.c_y0, a.c_y_beta, a.c_y_p, a.c_y_r, a.c_y_da, a.c_y_dr];
        let ell = [
            a.c_ell0,
            a.c_ell_beta,
            a.c_ell_p,
            a.c_ell_r,
            a.c_ell_da,
            a.c_ell_dr,
        ];
        let n = [a.c_n0, a.c_n_beta, a.c_n_p, a.c_n_r, a.c_n_da, a.c_n_dr];
        for i in 0..6 {
            self.c_y[i].0[l] = y[i];
            self.c_ell[i].0[l] = ell[i];
            self.c_n[i].0[l] = n[i];
        }
        self.drag_polar[l] = a.drag_polar;
        self.prop.load(l, model, k);
    }
}

impl<const N: usize> FixedWingLanes<N> {
    /// Every lane's body-frame force and moment: the operations of
    /// [`FixedWingModel::forces_moments_with`] lane-wise (the propeller's
    /// branches as selections), with each lane's angles of attack and
    /// sideslip and its stall blend lane-wise too ([`FixedWingLanes::own_parts`]).
    #[inline(always)]
    pub(super) fn forces_moments(&self, s: &Rows<N>) -> ([F<N>; 3], [F<N>; 3]) {
        let c = &self.aero;
        let two = F::splat(2.0);
        let de = s[SURF].clamp(self.min[0], self.max[0]);
        let da = s[SURF + 1].clamp(self.min[1], self.max[1]);
        let dr = s[SURF + 2].clamp(self.min[2], self.max[2]);
        let dt = s[SURF + 3].clamp(self.min[3], self.max[3]);
        // The air-relative velocity: v − q⁻¹ w as nalgebra rotates by a
        // unit quaternion (t = 2 u × w, w + s t + u × t with u the
        // conjugate's vector part), or v itself in calm air.
        let v = [s[VEL], s[VEL + 1], s[VEL + 2]];
        let qs = s[QUAT];
        let u = [-s[QUAT + 1], -s[QUAT + 2], -s[QUAT + 3]];
        let wind = &self.wind;
        let uw = cross(&u, wind);
        let t = [uw[0] * two, uw[1] * two, uw[2] * two];
        let ut = cross(&u, &t);
        let mut air = v;
        for i in 0..3 {
            let rotated = t[i] * qs + ut[i] + wind[i];
            air[i] = F::select(self.calm, v[i], v[i] - rotated);
        }
        let va = (air[0] * air[0] + air[1] * air[1] + air[2] * air[2]).sqrt();
        let r_xz = (air[0] * air[0] + air[2] * air[2]).sqrt();
        let mut sa = air[2] / r_xz;
        let mut ca = air[0] / r_xz;
        let own = self.own_parts(&air, va, r_xz);
        let [alpha, beta, sigma] = own.rows;
        let (thrust, torque) = c.prop.thrust_torque(va, dt);
        for (l, sc) in own.sin_cos.iter().enumerate() {
            if let Some((s, c)) = *sc {
                sa.0[l] = s;
                ca.0[l] = c;
            }
        }
        let om = [s[RATES], s[RATES + 1], s[RATES + 2]];
        let qbar_s = c.half_rho * va * va * c.wing_area;
        let va_nd = va.max(F::splat(crate::model::fixed_wing::VA_MIN_MPS));
        let qc = c.chord / (two * va_nd) * om[1];
        let pb = c.span / (two * va_nd) * om[0];
        let rb = c.span / (two * va_nd) * om[2];
        // `lift_drag_coeffs_sin_cos`.
        let one = F::splat(1.0);
        let cl_lin = c.c_l0 + c.c_l_alpha * alpha;
        let mut sign = sa;
        for x in &mut sign.0 {
            *x = x.signum();
        }
        let cl_plate = two * sign * sa * sa * ca;
        let cl = (one - sigma) * cl_lin + sigma * cl_plate;
        // `drag_blend`.
        let cd_polar = c.c_d_p + cl_lin * cl_lin / c.polar_k;
        let cd_linear = c.c_d0 + c.c_d_alpha * alpha;
        let cd_att = F::select(c.drag_polar, cd_polar, cd_linear);
        let cd_plate = c.c_d_p + two * sa * sa;
        let cd = (one - sigma) * cd_att + sigma * cd_plate;
        let lift = qbar_s * (cl + c.c_l_q * qc + c.c_l_de * de);
        let drag = qbar_s * (cd + c.c_d_q * qc + c.c_d_de * de);
        let fx = -ca * drag + sa * lift;
        let fz = -sa * drag - ca * lift;
        let terms = [beta, pb, rb, da, dr];
        let sum = |k: &[F<N>; 6]| {
            let mut acc = k[0];
            for (ki, x) in k[1..].iter().zip(terms) {
                acc = acc + *ki * x;
            }
            acc
        };
        let fy = qbar_s * sum(&c.c_y);
        let l = qbar_s * c.span * sum(&c.c_ell);
        let m = qbar_s * c.chord * (c.c_m0 + c.c_m_alpha * alpha + c.c_m_q * qc + c.c_m_de * de);
        let n = qbar_s * c.span * sum(&c.c_n);
        ([fx + thrust, fy, fz], [l - torque, m, n])
    }

    /// α, β and the stall blend of every lane (the same functions as the
    /// scalar path's [`FixedWingModel::alpha_rad`],
    /// [`FixedWingModel::sideslip_rad`] and `stall_blend_with`, which take
    /// them on a lane of one), and sin α, cos α from α where the air
    /// vector has no x–z part (`r_xz` not > 0), as the scalar path does.
    #[inline(always)]
    fn own_parts(&self, air: &[F<N>; 3], va: F<N>, r_xz: F<N>) -> OwnParts<N> {
        let alpha = alpha_rows(air[0], air[2], self.len);
        let beta = sideslip_rows(air[1], va);
        let sigma = stall_blend_rows(self.stall_m, self.stall_a0, self.stall_e, alpha, self.len);
        let mut sin_cos = [None; N];
        for (l, sc) in sin_cos.iter_mut().enumerate().take(self.len) {
            if r_xz.0[l] > 0.0 {
                continue;
            }
            *sc = Some(alpha.0[l].sin_cos());
        }
        OwnParts {
            rows: [alpha, beta, sigma],
            sin_cos,
        }
    }
}

/// [`FixedWingLanes::own_parts`]: α, β and σ, and the
/// lanes' sin α and cos α where they come from α itself.
struct OwnParts<const N: usize> {
    rows: [F<N>; 3],
    sin_cos: [Option<(Real, Real)>; N],
}
