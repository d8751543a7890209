//! Environment checks: the ISA against the standard table and Dryden
//! turbulence (MIL-F-8785C) scales and generated statistics,
//! entry C4.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::Check;
use crate::env::atmosphere::Atmosphere;
use crate::env::turbulence::{Dryden, TurbulenceConfig, TurbulencePreset, mil_f_8785c};
use crate::math::Real;

const G_ISA: &str = "atmosphere";
const G_TURB: &str = "turbulence";
const ISA_SRC: &str = "ISA / MathWorks atmosisa [C4]";
const MIL: &str = "MIL-F-8785C [C4]";

/// The ISA at 0, 1, 11 and 20 km (geopotential) against the standard
/// table, each quantity within 0.1 % (0.2 % for the 20 km density, given
/// to three digits).
pub fn isa() -> Vec<Check> {
    let a = Atmosphere::default();
    let mut out = Vec::new();
    let rows: [(Real, &str, Real, Real, &str); 13] = [
        (0.0, "T", 288.15, 1e-3, "K"),
        (0.0, "p", 101_325.0, 1e-3, "Pa"),
        (0.0, "ρ", 1.225, 1e-3, "kg/m³"),
        (0.0, "a", 340.294, 1e-3, "m/s"),
        (1000.0, "T", 281.65, 1e-3, "K"),
        (1000.0, "a", 336.434, 1e-3, "m/s"),
        (1000.0, "p", 89_875.0, 1e-3, "Pa"),
        (1000.0, "ρ", 1.1116, 1e-3, "kg/m³"),
        (11_000.0, "T", 216.65, 1e-3, "K"),
        (11_000.0, "p", 22_632.0, 1e-3, "Pa"),
        (11_000.0, "ρ", 0.3639, 1e-3, "kg/m³"),
        (20_000.0, "p", 5_475.0, 1e-3, "Pa"),
        (20_000.0, "ρ", 0.0880, 2e-3, "kg/m³"),
    ];
    for (h, q, want, tol, unit) in rows {
        let s = a.at_geopotential(h);
        let got = match q {
            "T" => s.temperature_k,
            "p" => s.pressure_pa,
            "ρ" => s.density_kg_m3,
            _ => s.speed_of_sound_mps,
        };
        out.push(Check::rel(
            G_ISA,
            &format!("ISA {q} at {} m", super::num(h)),
            ISA_SRC,
            got,
            want,
            tol,
            unit,
        ));
    }
    out
}

/// The MIL-F-8785C scales at 50 m: moderate L_u = L_v = 202 m, L_w = 50
/// m, σ_u/σ_w = 1.59, σ_w 1.54 and σ_u 2.46 m/s; light σ_w 0.77 and σ_u
/// 1.23 m/s; each within 1 %.
pub fn dryden_scales() -> Vec<Check> {
    let m = TurbulenceConfig {
        preset: Some(TurbulencePreset::Moderate),
        ..Default::default()
    }
    .scales(50.0);
    let l = mil_f_8785c(50.0, TurbulencePreset::Light.w20_mps());
    let c = |name: &str, got: Real, want: Real, unit: &str| {
        Check::rel(G_TURB, name, MIL, got, want, 0.01, unit)
    };
    vec![
        c("L_u = L_v at 50 m", m.length_m[0], 202.0, "m"),
        c("L_w at 50 m", m.length_m[2], 50.0, "m"),
        c("σ_u/σ_w at 50 m", m.sigma_mps[0] / m.sigma_mps[2], 1.59, ""),
        c("moderate σ_w at 50 m", m.sigma_mps[2], 1.54, "m/s"),
        c("moderate σ_u at 50 m", m.sigma_mps[0], 2.46, "m/s"),
        c("light σ_w at 50 m", l.sigma_mps[2], 0.77, "m/s"),
        c("light σ_u at 50 m", l.sigma_mps[0], 1.23, "m/s"),
    ]
}

/// Statistics of the generated field: moderate turbulence at 50 m flown
/// through at 25 m/s, 400 000 samples 0.4 s apart (10 m, 20 000 km of
/// field, seed 1). The sample σ of u, v, w over the configured σ, and the
/// measured scale length over L: for u the separation where the
/// autocorrelation falls to e⁻¹ (ρ_u = e^{−ξ/L}), for v and w where it falls to
/// ½e⁻¹ (ρ = (1 − ξ/2L) e^{−ξ/L} at ξ = L). Each ratio within 5 %.
pub fn dryden_statistics() -> Vec<Check> {
    let scales = TurbulenceConfig {
        preset: Some(TurbulencePreset::Moderate),
        ..Default::default()
    }
    .scales(50.0);
    let (v, dt, n) = (25.0, 0.4, 400_000usize);
    let step_m = v * dt;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut d = Dryden::new();
    // Start in the stationary distribution: let it run 100 L first.
    for _ in 0..(100.0 * scales.length_m[0] / step_m) as usize {
        d.step(&scales, dt, v, &mut rng);
    }
    let mut x: [Vec<Real>; 3] = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for _ in 0..n {
        let g = d.step(&scales, dt, v, &mut rng);
        for (i, xi) in x.iter_mut().enumerate() {
            xi.push(g[i]);
        }
    }
    let mut out = Vec::new();
    for (i, axis) in ["u", "v", "w"].iter().enumerate() {
        let s = &x[i];
        let mean = s.iter().sum::<Real>() / n as Real;
        let var = s.iter().map(|y| (y - mean) * (y - mean)).sum::<Real>() / n as Real;
        out.push(Check::rel(
            G_TURB,
            &format!("generated σ_{axis} / σ_{axis} (moderate, 50 m)"),
            "Dryden forming filters, MIL-F-8785C [C4]",
            var.sqrt() / scales.sigma_mps[i],
            1.0,
            0.05,
            "",
        ));
        let target = if i == 0 {
            (-1.0 as Real).exp()
        } else {
            0.5 * (-1.0 as Real).exp()
        };
        let rho = |lag: usize| {
            s[..n - lag]
                .iter()
                .zip(&s[lag..])
                .map(|(a, b)| (a - mean) * (b - mean))
                .sum::<Real>()
                / (n - lag) as Real
                / var
        };
        // First lag below the target, linearly interpolated.
        let mut prev = (0usize, 1.0);
        let mut xi = Real::NAN;
        for lag in 1..(5.0 * scales.length_m[i] / step_m) as usize {
            let r = rho(lag);
            if r < target {
                let f = (prev.1 - target) / (prev.1 - r);
                xi = (prev.0 as Real + f * (lag - prev.0) as Real) * step_m;
                break;
            }
            prev = (lag, r);
        }
        out.push(Check::rel(
            G_TURB,
            &format!("generated L_{axis} / L_{axis} (autocorrelation)"),
            "Dryden autocorrelation, MIL-F-8785C [C4]",
            xi / scales.length_m[i],
            1.0,
            0.05,
            "",
        ));
    }
    out
}
