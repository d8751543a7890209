//! Aerodynamics: air data, lift and drag with the stall blend, and the
//! body-frame forces and moments of equations (7)–(9).

use super::*;
use crate::model::lanes::F;

impl FixedWingModel {
    /// Air data of a body state in wind `wind_ned_mps`.
    pub fn air_data(&self, body: &RigidBodyState, wind_ned_mps: &Vector3) -> AirData {
        let air = Self::air_frd_mps(body, wind_ned_mps);
        let va = air.norm();
        AirData {
            air_frd_mps: air,
            airspeed_mps: va,
            alpha_rad: Self::alpha_rad(&air),
            beta_rad: Self::sideslip_rad(&air, va),
        }
    }

    /// The air-relative velocity of a body state in wind `wind_ned_mps`,
    /// body FRD, m/s: [`AirData::air_frd_mps`] alone (its norm is the
    /// airspeed), for callers that need neither α nor β.
    #[inline]
    pub fn air_frd_mps(body: &RigidBodyState, wind_ned_mps: &Vector3) -> Vector3 {
        if is_calm(wind_ned_mps) {
            // The rotation of (+0, +0, +0) is (+0, +0, +0) exactly (every
            // product is a signed zero and the last sum adds +0), and
            // v − (+0) is v for every v: the same vector without the
            // rotation.
            return body.vel_frd_mps;
        }
        let q = UnitQuaternion::new_unchecked(body.quat);
        body.vel_frd_mps - q.inverse_transform_vector(wind_ned_mps)
    }

    /// Angle of attack α of the air-relative velocity `air` (body FRD),
    /// rad: atan2(w, u), taken as atan(w / u) when u > 0 (the same angle
    /// to an ulp or two, with the atan the planes' lanes take, within two
    /// ulps of libm's; the wing flies with u > 0, and the other half-plane
    /// keeps libm's `atan2`).
    #[inline]
    pub fn alpha_rad(air: &Vector3) -> Real {
        alpha_rows(F([air.x]), F([air.z]), 1).0[0]
    }

    /// Sideslip β = asin(v / Va) of the air-relative velocity `air` whose
    /// norm is `va_mps`, rad (0 below 1e-9 m/s), with the planes' lanes'
    /// asin.
    #[inline]
    pub fn sideslip_rad(air: &Vector3, va_mps: Real) -> Real {
        sideslip_rows(F([air.y]), F([va_mps])).0[0]
    }

    /// The stall blend σ(α) ∈ [0, 1]: 0 attached flow, 1 flat plate.
    #[inline]
    pub fn stall_blend(&self, alpha_rad: Real) -> Real {
        self.stall_blend_with(self.stall_exp(), alpha_rad)
    }

    /// e^(2 M α₀), the product of the stall blend's two exponentials
    /// ([`FixedWingModel::stall_blend_with`]).
    #[inline]
    pub(super) fn stall_exp(&self) -> Real {
        (2.0 * self.aero.stall_sharpness * self.aero.stall_alpha_rad).exp()
    }

    /// The stall blend σ(α) = (1 + t₁ + t₂) / ((1 + t₁)(1 + t₂)) with
    /// t₁ = e^(−M(α − α₀)), t₂ = e^(M(α + α₀)), given `e` = t₁ t₂ =
    /// e^(2 M α₀) ([`FixedWingModel::stall_exp`]): t₂ = e / t₁, so
    /// σ = (t₁ + t₁² + e) / ((1 + t₁)(t₁ + e)), one exponential instead
    /// of two. Where an exponent leaves ±50 (|α| past about 30° for the
    /// built-in planes) both are clamped there, so the blend stays finite
    /// for any α, and each is taken alone. The exponentials are the planes'
    /// lanes'.
    #[inline(always)]
    pub(super) fn stall_blend_with(&self, e: Real, alpha_rad: Real) -> Real {
        let (m, a0) = (self.aero.stall_sharpness, self.aero.stall_alpha_rad);
        stall_blend_rows(F([m]), F([a0]), F([e]), F([alpha_rad]), 1).0[0]
    }

    /// Static lift and drag coefficients at `alpha_rad` (no rate or
    /// elevator terms), with the stall blend.
    pub fn lift_drag_coeffs(&self, alpha_rad: Real) -> (Real, Real) {
        self.lift_drag_coeffs_sin_cos(&self.consts(), alpha_rad, alpha_rad.sin_cos())
    }

    /// The static drag coefficient alone at `alpha_rad`: the second of
    /// [`FixedWingModel::lift_drag_coeffs`], bit for bit (the flat plate's
    /// drag needs sin α only).
    pub fn drag_coeff(&self, alpha_rad: Real) -> Real {
        self.drag_coeff_with(&self.consts(), alpha_rad)
    }

    /// [`FixedWingModel::drag_coeff`] with this model's constants `k`:
    /// the same value.
    #[inline]
    pub(crate) fn drag_coeff_with(&self, k: &Consts, alpha_rad: Real) -> Real {
        let sigma = self.stall_blend_with(k.stall_e, alpha_rad);
        self.drag_blend(k, alpha_rad, sigma, alpha_rad.sin())
    }

    /// The drag of [`FixedWingModel::lift_drag_coeffs_sin_cos`] with the
    /// blend σ and sin α given.
    #[inline(always)]
    fn drag_blend(&self, k: &Consts, alpha_rad: Real, sigma: Real, s: Real) -> Real {
        let a = &self.aero;
        let cd_att = if a.drag_polar {
            let cl_lin = a.c_l0 + a.c_l_alpha * alpha_rad;
            a.c_d_p + cl_lin * cl_lin / k.polar_k
        } else {
            a.c_d0 + a.c_d_alpha * alpha_rad
        };
        let cd_plate = a.c_d_p + 2.0 * s * s;
        (1.0 - sigma) * cd_att + sigma * cd_plate
    }

    /// [`FixedWingModel::lift_drag_coeffs`] with sin α and cos α already
    /// computed (the force step needs them too).
    #[inline(always)]
    fn lift_drag_coeffs_sin_cos(
        &self,
        k: &Consts,
        alpha_rad: Real,
        (s, c): (Real, Real),
    ) -> (Real, Real) {
        let a = &self.aero;
        let sigma = self.stall_blend_with(k.stall_e, alpha_rad);
        let cl_lin = a.c_l0 + a.c_l_alpha * alpha_rad;
        let cl_plate = 2.0 * s.signum() * s * s * c;
        let cl = (1.0 - sigma) * cl_lin + sigma * cl_plate;
        (cl, self.drag_blend(k, alpha_rad, sigma, s))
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

    /// Body-frame aerodynamic plus propulsive force (N) and moment (N·m) of
    /// a state with actuator positions `s`, equations (7)–(9).
    pub fn forces_moments(
        &self,
        body: &RigidBodyState,
        s: &Surfaces,
        wind_ned_mps: &Vector3,
    ) -> (Vector3, Vector3) {
        self.forces_moments_with(&self.consts(), body, s, wind_ned_mps)
    }

    /// [`FixedWingModel::forces_moments`] with the step's constants `k`
    /// (of this model, [`FixedWingModel::consts`]).
    #[inline(always)]
    pub(super) fn forces_moments_with(
        &self,
        k: &Consts,
        body: &RigidBodyState,
        s: &Surfaces,
        wind_ned_mps: &Vector3,
    ) -> (Vector3, Vector3) {
        let act = &self.actuators;
        let de = clamp(s.elevator_rad, act[0].min, act[0].max);
        let da = clamp(s.aileron_rad, act[1].min, act[1].max);
        let dr = clamp(s.rudder_rad, act[2].min, act[2].max);
        let dt = clamp(s.throttle, act[3].min, act[3].max);
        let air = Self::air_frd_mps(body, wind_ned_mps);
        let va = air.norm();
        let alpha = Self::alpha_rad(&air);
        let beta = Self::sideslip_rad(&air, va);
        let (p, q, r) = (
            body.rates_frd_radps.x,
            body.rates_frd_radps.y,
            body.rates_frd_radps.z,
        );
        let a = &self.aero;
        let qbar_s = k.half_rho * va * va * self.wing_area_m2;
        let va_nd = va.max(VA_MIN_MPS);
        let qc = self.chord_m / (2.0 * va_nd) * q;
        let (pb, rb) = (
            self.span_m / (2.0 * va_nd) * p,
            self.span_m / (2.0 * va_nd) * r,
        );
        // sin α and cos α from the air vector itself (α of atan2(w, u)):
        // the same values as sin_cos(α) to an ulp, without the libm call.
        let r_xz = (air.x * air.x + air.z * air.z).sqrt();
        let (sa, ca) = if r_xz > 0.0 {
            (air.z / r_xz, air.x / r_xz)
        } else {
            alpha.sin_cos()
        };
        let (cl, cd) = self.lift_drag_coeffs_sin_cos(k, alpha, (sa, ca));
        let lift = qbar_s * (cl + a.c_l_q * qc + a.c_l_de * de);
        let drag = qbar_s * (cd + a.c_d_q * qc + a.c_d_de * de);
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
        let (_, thrust, torque) = self.propeller_with(k, va, dt);
        (
            Vector3::new(fx + thrust, fy, fz),
            Vector3::new(l - torque, m, n),
        )
    }
}

/// [`FixedWingModel::alpha_rad`] of each lane's air vector (its FRD rows
/// `u` and `w`), for the first `len` lanes: the one formula of the scalar
/// path (a lane of one) and the planes' lanes.
#[inline(always)]
pub(super) fn alpha_rows<const N: usize>(u: F<N>, w: F<N>, len: usize) -> F<N> {
    let mut alpha = (w / u).atan();
    for (l, a) in alpha.0.iter_mut().enumerate().take(len) {
        let (ul, wl) = (u.0[l], w.0[l]);
        if ul > 0.0 {
            continue;
        }
        *a = wl.atan2(ul);
    }
    alpha
}

/// [`FixedWingModel::sideslip_rad`] of each lane (`v` the air vector's
/// FRD y row, `va` its norm).
#[inline(always)]
pub(super) fn sideslip_rows<const N: usize>(v: F<N>, va: F<N>) -> F<N> {
    let one = F::splat(1.0);
    let ratio = (v / va).clamp(-one, one);
    va.gt_select(F::splat(1e-9), ratio.asin(), F::ZERO)
}

/// `FixedWingModel::stall_blend_with` of each lane (sharpness `m`, stall
/// angle `a0`, `e` = e^(2 M α₀), angle of attack `alpha`), for the first
/// `len` lanes: one exponential where both exponents are within ±50, both
/// (clamped) in a lane where one is not.
#[inline(always)]
pub(super) fn stall_blend_rows<const N: usize>(
    m: F<N>,
    a0: F<N>,
    e: F<N>,
    alpha: F<N>,
    len: usize,
) -> F<N> {
    let (zero, one) = (F::ZERO, F::splat(1.0));
    let x1 = -m * (alpha - a0);
    let x2 = m * (alpha + a0);
    let lim = F::splat(50.0);
    let t1 = x1.clamp(-lim, lim).exp();
    let mut sigma = ((t1 + t1 * t1 + e) / ((one + t1) * (t1 + e))).clamp(zero, one);
    let mut inside = [true; N];
    for (i, (a, b)) in inside.iter_mut().zip(x1.0.iter().zip(&x2.0)) {
        *i = a.abs() <= 50.0 && b.abs() <= 50.0;
    }
    if !inside[..len].iter().all(|i| *i) {
        let t2 = x2.clamp(-lim, lim).exp();
        let apart = ((one + t1 + t2) / ((one + t1) * (one + t2))).clamp(zero, one);
        sigma = F::select(inside, sigma, apart);
    }
    sigma
}
