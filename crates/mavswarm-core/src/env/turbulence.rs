//! Dryden turbulence, MIL-F-8785C: the scales σ and L from altitude and the
//! wind at 20 ft, and the forming filters, discretised exactly.
//!
//! # Scales ([`TurbulenceConfig::scales`])
//!
//! With h the height above ground in feet:
//!
//! - h below [`H_FLOOR_M`] (10 ft) is taken as 10 ft (the low-altitude
//!   formulas give L_w = h → 0 on the ground, where a frozen-turbulence
//!   filter would have an infinitely short scale);
//! - h ≤ 1000 ft, the low-altitude forms: L_w = h,
//!   L_u = L_v = h / (0.177 + 0.000823 h)^1.2, σ_w = 0.1 W20,
//!   σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4;
//! - h ≥ 2000 ft: L_u = L_v = L_w = 1750 ft and σ_u = σ_v = σ_w = 0.1 W20,
//!   the low-altitude value at 1000 ft (the standard's
//!   probability-of-exceedance table for high altitude is not used);
//! - 1000–2000 ft: L interpolated linearly between its 1000 ft value
//!   (1000 ft on every axis) and 1750 ft; σ stays 0.1 W20 (it is already
//!   isotropic at 1000 ft).
//!
//! An explicit `sigma_mps` or `length_m` replaces the altitude law for that
//! quantity (constant at every height).
//!
//! # Filters ([`Dryden`])
//!
//! The forming filters, with T = L/V:
//! H_u(s) = σ_u √(2L_u/(πV)) / (1 + T_u s) and
//! H_v,w(s) = σ √(L/(πV)) (1 + √3 T s) / (1 + T s)².
//! They are written in the distance flown through the frozen field,
//! η = V t / L, so each step advances η by h = V dt / L, and each filter
//! is discretised exactly as a stochastic process (transition e^{A h},
//! noise covariance ∫₀ʰ e^{Aτ} B Bᵀ e^{Aᵀτ} dτ): the stationary σ and the
//! autocorrelation hold for any dt, V and L, and V or L may change between
//! steps. The normalised autocorrelations are ρ_u(ξ) = e^{−ξ/L_u} and
//! ρ_v,w(ξ) = (1 − ξ/(2L)) e^{−ξ/L} at separation ξ = V τ.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

use crate::math::{Real, Vector3};

/// One foot, m.
pub const FT_M: Real = 0.3048;
/// One knot, m/s.
pub const KT_MPS: Real = 1852.0 / 3600.0;
/// The lowest height the altitude law is evaluated at, m (10 ft).
pub const H_FLOOR_M: Real = 10.0 * FT_M;
/// Top of the low-altitude band, m (1000 ft).
pub const H_LOW_TOP_M: Real = 1000.0 * FT_M;
/// Bottom of the medium/high-altitude band, m (2000 ft).
pub const H_HIGH_BOTTOM_M: Real = 2000.0 * FT_M;
/// The scale length above 2000 ft on every axis, m (1750 ft).
pub const L_HIGH_M: Real = 1750.0 * FT_M;
/// The lowest speed through the frozen field, m/s: a hovering vehicle in
/// calm air still sees the field change (over L / 1 m/s seconds).
pub const V_MIN_MPS: Real = 1.0;

/// MIL-F-8785C's intensities, named by the wind at 20 ft.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TurbulencePreset {
    /// W20 = 15 kt (7.72 m/s).
    Light,
    /// W20 = 30 kt (15.43 m/s).
    Moderate,
    /// W20 = 45 kt (23.15 m/s).
    Severe,
}

impl TurbulencePreset {
    /// The wind at 20 ft of this intensity, m/s.
    pub fn w20_mps(self) -> Real {
        let kt = match self {
            Self::Light => 15.0,
            Self::Moderate => 30.0,
            Self::Severe => 45.0,
        };
        kt * KT_MPS
    }
}

/// `[env.turbulence]`: Dryden turbulence. The intensity comes from exactly
/// one of `preset`, `w20_mps` or `sigma_mps` (checked by
/// [`crate::env::wind::WindConfig::check`]); `length_m` optionally replaces
/// the altitude law for the scale lengths.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TurbulenceConfig {
    /// `"light"`, `"moderate"` or `"severe"`: W20 from the standard's table.
    pub preset: Option<TurbulencePreset>,
    /// The wind at 20 ft (6.1 m) above ground, m/s, 0 … 100.
    pub w20_mps: Option<Real>,
    /// σ along, across and down the mean wind (u, v, w), m/s, each 0 … 50,
    /// at every height.
    pub sigma_mps: Option<[Real; 3]>,
    /// L along, across and down the mean wind (u, v, w), m, each 1 … 10000,
    /// at every height.
    pub length_m: Option<[Real; 3]>,
}

/// Turbulence intensities and scale lengths at one height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    /// σ of u, v, w (along, across, down the mean wind), m/s.
    pub sigma_mps: [Real; 3],
    /// Scale length L of u, v, w, m.
    pub length_m: [Real; 3],
}

/// MIL-F-8785C σ and L at height `alt_agl_m` (m above ground) for the wind
/// at 20 ft `w20_mps` (m/s), with the floor and bands of the module docs.
pub fn mil_f_8785c(alt_agl_m: Real, w20_mps: Real) -> Scales {
    let h_m = if alt_agl_m.is_finite() {
        alt_agl_m.max(H_FLOOR_M)
    } else {
        H_FLOOR_M
    };
    let sigma_w = 0.1 * w20_mps;
    if h_m <= H_LOW_TOP_M {
        let h_ft = h_m / FT_M;
        let k = 0.177 + 0.000823 * h_ft;
        let l_uv = h_ft / k.powf(1.2) * FT_M;
        let sigma_uv = sigma_w / k.powf(0.4);
        Scales {
            sigma_mps: [sigma_uv, sigma_uv, sigma_w],
            length_m: [l_uv, l_uv, h_m],
        }
    } else {
        let f = ((h_m - H_LOW_TOP_M) / (H_HIGH_BOTTOM_M - H_LOW_TOP_M)).min(1.0);
        let l = H_LOW_TOP_M + f * (L_HIGH_M - H_LOW_TOP_M);
        Scales {
            sigma_mps: [sigma_w; 3],
            length_m: [l; 3],
        }
    }
}

impl TurbulenceConfig {
    /// The wind at 20 ft this config names, m/s: `w20_mps`, else the
    /// preset's, else 0.
    pub fn w20_mps(&self) -> Real {
        self.w20_mps
            .or_else(|| self.preset.map(TurbulencePreset::w20_mps))
            .unwrap_or(0.0)
    }

    /// σ and L at height `alt_agl_m` (m above ground): the altitude law
    /// with explicit `sigma_mps` / `length_m` taking precedence.
    pub fn scales(&self, alt_agl_m: Real) -> Scales {
        let law = mil_f_8785c(alt_agl_m, self.w20_mps());
        Scales {
            sigma_mps: self.sigma_mps.unwrap_or(law.sigma_mps),
            length_m: self.length_m.unwrap_or(law.length_m),
        }
    }

    /// True when this config makes no turbulence at any height (σ = 0).
    pub fn is_calm(&self) -> bool {
        match self.sigma_mps {
            Some(s) => s.iter().all(|x| *x == 0.0),
            None => self.w20_mps() == 0.0,
        }
    }
}

/// 1 − e^{−x} Σ_{k=0}^{n} x^k/k! for x ≥ 0, without cancellation for
/// small x (then summed as e^{−x} Σ_{k>n} x^k/k!).
fn exp_tail(n: u32, x: Real) -> Real {
    if x >= 1.0 {
        let mut term = 1.0;
        let mut sum = 1.0;
        for k in 1..=n {
            term *= x / Real::from(k);
            sum += term;
        }
        1.0 - (-x).exp() * sum
    } else {
        let mut term = 1.0;
        for k in 1..=n {
            term *= x / Real::from(k);
        }
        let mut sum = 0.0;
        let mut k = n + 1;
        loop {
            term *= x / Real::from(k);
            sum += term;
            if term <= sum * 1e-17 || k > n + 60 {
                break;
            }
            k += 1;
        }
        (-x).exp() * sum
    }
}

/// The state of one second-order Dryden filter (v or w), unit variance,
/// in normalised distance η = ξ/L: ẋ₁ = −x₁ + x₂, ẋ₂ = −x₂ + n, output
/// (1 − √3) x₁ + √3 x₂ = (1 + √3 s)/(1 + s)² n.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Second {
    x1: Real,
    x2: Real,
}

impl Second {
    /// Advances by `h` (normalised distance) with two unit normals.
    fn step(&mut self, h: Real, n1: Real, n2: Real) -> Real {
        let e = (-h).exp();
        // Exact transition e^{Ah} = e^{−h} [[1, h], [0, 1]].
        let x1 = e * (self.x1 + h * self.x2);
        let x2 = e * self.x2;
        // Q = ∫₀ʰ e^{−2τ} [[τ², τ], [τ, 1]] dτ.
        let x = 2.0 * h;
        let q22 = exp_tail(0, x) / 2.0;
        let q12 = exp_tail(1, x) / 4.0;
        let q11 = exp_tail(2, x) / 4.0;
        // Cholesky on x₂ first: w₂ = a n₂, w₁ = b n₂ + c n₁.
        let a = q22.max(0.0).sqrt();
        let b = if a > 0.0 { q12 / a } else { 0.0 };
        let c = (q11 - b * b).max(0.0).sqrt();
        self.x1 = x1 + b * n2 + c * n1;
        self.x2 = x2 + a * n2;
        self.output()
    }

    fn output(&self) -> Real {
        let r3 = Real::sqrt(3.0);
        (1.0 - r3) * self.x1 + r3 * self.x2
    }
}

/// Dryden turbulence of one agent: unit-variance filter states for u, v, w
/// (scaled by σ on output, so σ, L and V may change between steps).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dryden {
    u: Real,
    v: Second,
    w: Second,
}

impl Dryden {
    /// Calm filter states.
    pub fn new() -> Self {
        Self::default()
    }

    /// Advances the field by `dt_s` at speed `speed_mps` through it (m/s,
    /// floored at [`V_MIN_MPS`]) with scales `s`, drawing five standard
    /// normals from `rng`, and returns (u, v, w) in m/s: along, across
    /// and down the mean wind.
    pub fn step(
        &mut self,
        s: &Scales,
        dt_s: Real,
        speed_mps: Real,
        rng: &mut ChaCha8Rng,
    ) -> Vector3 {
        let v = if speed_mps.is_finite() {
            speed_mps.max(V_MIN_MPS)
        } else {
            V_MIN_MPS
        };
        let dist_m = v * dt_s.max(0.0);
        let h = |i: usize| dist_m / s.length_m[i].max(1e-3);
        let mut n = [0.0; 5];
        for x in &mut n {
            *x = StandardNormal.sample(rng);
        }
        let hu = h(0);
        self.u = (-hu).exp() * self.u + (-(-2.0 * hu).exp_m1()).max(0.0).sqrt() * n[0];
        let yv = self.v.step(h(1), n[1], n[2]);
        let yw = self.w.step(h(2), n[3], n[4]);
        Vector3::new(
            s.sigma_mps[0] * self.u,
            s.sigma_mps[1] * yv,
            s.sigma_mps[2] * yw,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn close(a: Real, b: Real, rel: Real) -> bool {
        ((a - b) / b).abs() < rel
    }

    // The scales at 50 m against the references are a validation check:
    // `crate::validate::environment::dryden_scales` (tests/flight/validation.rs,
    // and `mavswarm validate --report`).
    #[test]
    fn severe_is_45_kt() {
        assert!(close(TurbulencePreset::Severe.w20_mps(), 23.15, 0.001));
    }

    #[test]
    fn the_altitude_law_is_continuous_and_floored() {
        let w20 = 10.0;
        let at = |h| mil_f_8785c(h, w20);
        // Continuous at 1000 ft, isotropic there.
        let below = at(H_LOW_TOP_M - 1e-9);
        let above = at(H_LOW_TOP_M + 1e-9);
        for i in 0..3 {
            assert!(close(below.length_m[i], above.length_m[i], 1e-6));
            assert!(close(below.sigma_mps[i], above.sigma_mps[i], 1e-6));
            assert!(close(below.length_m[i], H_LOW_TOP_M, 1e-6));
        }
        // 1750 ft from 2000 ft up, halfway at 1500 ft.
        assert_eq!(at(5000.0).length_m, [L_HIGH_M; 3]);
        assert!(close(at(H_HIGH_BOTTOM_M).length_m[0], L_HIGH_M, 1e-12));
        let mid = at(1500.0 * FT_M).length_m[2];
        assert!(close(mid, 1375.0 * FT_M, 1e-9), "{mid}");
        // The floor: the ground and below it are 10 ft.
        assert_eq!(at(0.0), at(H_FLOOR_M));
        assert_eq!(at(-5.0), at(H_FLOOR_M));
        assert_eq!(at(Real::NAN), at(H_FLOOR_M));
        assert!(close(at(0.0).length_m[2], H_FLOOR_M, 1e-12));
    }

    #[test]
    fn explicit_scales_replace_the_law() {
        let t = TurbulenceConfig {
            preset: Some(TurbulencePreset::Severe),
            sigma_mps: Some([1.0, 2.0, 3.0]),
            length_m: Some([10.0, 20.0, 30.0]),
            ..Default::default()
        };
        assert_eq!(t.scales(7.0).sigma_mps, [1.0, 2.0, 3.0]);
        assert_eq!(t.scales(700.0).length_m, [10.0, 20.0, 30.0]);
        assert!(!t.is_calm());
        assert!(TurbulenceConfig::default().is_calm());
    }

    #[test]
    fn exp_tail_matches_the_direct_form_where_that_is_accurate() {
        for n in 0..3 {
            for x in [1e-8, 1e-3, 0.3, 0.99, 1.0, 2.0, 30.0] {
                let direct = {
                    let mut term = 1.0;
                    let mut sum = 1.0;
                    for k in 1..=n {
                        term *= x / Real::from(k);
                        sum += term;
                    }
                    1.0 - (-x).exp() * sum
                };
                let t = exp_tail(n, x);
                if x > 0.1 {
                    assert!(close(t, direct, 1e-12), "n {n} x {x}: {t} vs {direct}");
                }
                // Leading term x^{n+1}/(n+1)! for small x.
                if x < 1e-2 {
                    let mut lead = 1.0;
                    for k in 1..=n + 1 {
                        lead *= x / Real::from(k);
                    }
                    assert!(close(t, lead, 1e-2), "n {n} x {x}: {t} vs {lead}");
                }
            }
        }
    }

    #[test]
    fn a_second_order_filter_is_stable_and_unit_variance_for_huge_and_tiny_steps() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for h in [1e-9, 1e-4, 1.0, 1e3] {
            let mut f = Second::default();
            let (mut s2, n) = (0.0, 20_000);
            // Start in the stationary distribution: for tiny h the chain
            // barely moves, so only check finiteness there.
            for _ in 0..n {
                let y = f.step(
                    h,
                    StandardNormal.sample(&mut rng),
                    StandardNormal.sample(&mut rng),
                );
                assert!(y.is_finite());
                s2 += y * y;
            }
            if h >= 1.0 {
                let std = (s2 / Real::from(n)).sqrt();
                assert!(close(std, 1.0, 0.05), "h {h}: std {std}");
            }
        }
    }
}
