//! The International Standard Atmosphere (ISO 2533, ICAO), troposphere and
//! lower stratosphere (geopotential altitude −1 km to 20 km), with the
//! sea-level temperature and pressure offsets a scenario may set.
//!
//! T = T0 + ΔT − 0.0065 h (K) up to 11 km, constant above; p from the
//! hydrostatic equation with the standard lapse rate, ρ = p / (R T),
//! a = √(γ R T). The geometric altitude of a vehicle is converted to
//! geopotential altitude (h = r z / (r + z), r = 6 356 766 m) first.

use serde::Deserialize;

use crate::math::Real;

/// Standard sea-level temperature, K.
pub const T0_K: Real = 288.15;
/// Standard sea-level pressure, Pa.
pub const P0_PA: Real = 101_325.0;
/// Standard sea-level density, kg/m³ (the density at which the params'
/// rotor and propeller coefficients are given).
pub const RHO0_KG_M3: Real = crate::math::SEA_LEVEL_DENSITY_KG_M3;
/// Specific gas constant of dry air, J/(kg·K).
pub const R_AIR: Real = 287.053;
/// Ratio of specific heats of air.
pub const GAMMA: Real = 1.4;
/// Standard gravity, m/s².
pub const G0_MPS2: Real = 9.80665;
/// Temperature lapse rate of the troposphere, K/m.
pub const LAPSE_K_PER_M: Real = 0.0065;
/// Geopotential altitude of the tropopause, m.
pub const TROPOPAUSE_M: Real = 11_000.0;
/// Highest geopotential altitude the model covers, m (clamped above).
pub const ALT_MAX_M: Real = 20_000.0;
/// Lowest geopotential altitude the model covers, m (clamped below).
pub const ALT_MIN_M: Real = -1_000.0;
/// Earth radius for geopotential altitude, m.
const R_EARTH_M: Real = 6_356_766.0;

/// The air at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirState {
    /// Static temperature, K.
    pub temperature_k: Real,
    /// Static pressure, Pa.
    pub pressure_pa: Real,
    /// Density, kg/m³.
    pub density_kg_m3: Real,
    /// Speed of sound, m/s.
    pub speed_of_sound_mps: Real,
}

impl AirState {
    /// Density over the standard sea-level density (what scales rotor
    /// thrust and torque).
    pub fn density_ratio(&self) -> Real {
        self.density_kg_m3 / RHO0_KG_M3
    }
}

impl Default for AirState {
    /// Standard sea level.
    fn default() -> Self {
        Atmosphere::default().at_geometric(0.0)
    }
}

/// The atmosphere of a scenario (`[env.atmosphere]`): ISA with offsets.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Atmosphere {
    /// Sea-level temperature offset from ISA, K (−50..50; the lapse rate
    /// is kept, so the whole column is shifted).
    pub temperature_offset_k: Real,
    /// Sea-level pressure, Pa (80 000..110 000; the QNH).
    pub sea_level_pressure_pa: Real,
    /// False: the standard sea-level air everywhere (density 1.225 kg/m³
    /// at any altitude), as before the atmosphere was modelled.
    pub enabled: bool,
}

impl Default for Atmosphere {
    fn default() -> Self {
        Self {
            temperature_offset_k: 0.0,
            sea_level_pressure_pa: P0_PA,
            enabled: true,
        }
    }
}

/// Range of [`Atmosphere::temperature_offset_k`], K.
pub const TEMPERATURE_OFFSET_RANGE_K: (Real, Real) = (-50.0, 50.0);
/// Range of [`Atmosphere::sea_level_pressure_pa`], Pa.
pub const SEA_LEVEL_PRESSURE_RANGE_PA: (Real, Real) = (80_000.0, 110_000.0);

impl Atmosphere {
    /// The air at geopotential altitude `h_m` (clamped to
    /// [`ALT_MIN_M`]..[`ALT_MAX_M`]).
    pub fn at_geopotential(&self, h_m: Real) -> AirState {
        let h = if h_m.is_finite() {
            h_m.clamp(ALT_MIN_M, ALT_MAX_M)
        } else {
            0.0
        };
        let h = if self.enabled { h } else { 0.0 };
        let (dt, p_sl) = if self.enabled {
            (self.temperature_offset_k, self.sea_level_pressure_pa)
        } else {
            (0.0, P0_PA)
        };
        let t_sl = T0_K + dt;
        let exponent = G0_MPS2 / (LAPSE_K_PER_M * R_AIR);
        let (t, p) = if h <= TROPOPAUSE_M {
            let t = t_sl - LAPSE_K_PER_M * h;
            (t, p_sl * (t / t_sl).powf(exponent))
        } else {
            let t11 = t_sl - LAPSE_K_PER_M * TROPOPAUSE_M;
            let p11 = p_sl * (t11 / t_sl).powf(exponent);
            (
                t11,
                p11 * (-G0_MPS2 * (h - TROPOPAUSE_M) / (R_AIR * t11)).exp(),
            )
        };
        AirState {
            temperature_k: t,
            pressure_pa: p,
            density_kg_m3: p / (R_AIR * t),
            speed_of_sound_mps: (GAMMA * R_AIR * t).sqrt(),
        }
    }

    /// The air at geometric altitude above mean sea level `alt_msl_m`.
    pub fn at_geometric(&self, alt_msl_m: Real) -> AirState {
        self.at_geopotential(R_EARTH_M * alt_msl_m / (R_EARTH_M + alt_msl_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(got: Real, want: Real, rel: Real) -> bool {
        ((got - want) / want).abs() <= rel
    }

    // The ISA against the standard table is a validation check:
    // `crate::validate::environment::isa` (tests/flight/validation.rs, and
    // `mavswarm validate --report`).

    #[test]
    fn offsets_shift_the_column_and_disabling_gives_sea_level() {
        let hot = Atmosphere {
            temperature_offset_k: 20.0,
            ..Atmosphere::default()
        };
        let std = Atmosphere::default();
        assert!(hot.at_geometric(500.0).density_kg_m3 < std.at_geometric(500.0).density_kg_m3);
        let low = Atmosphere {
            sea_level_pressure_pa: 99_000.0,
            ..Atmosphere::default()
        };
        assert!(close(low.at_geometric(0.0).pressure_pa, 99_000.0, 1e-9));
        let off = Atmosphere {
            enabled: false,
            ..Atmosphere::default()
        };
        assert_eq!(off.at_geometric(3000.0), AirState::default());
        assert!(close(
            off.at_geometric(3000.0).density_kg_m3,
            RHO0_KG_M3,
            1e-3
        ));
        // Geometric 1000 m is geopotential 999.84 m: slightly denser air.
        assert!(std.at_geometric(1000.0).pressure_pa > std.at_geopotential(1000.0).pressure_pa);
        // Out of range and non-finite inputs are clamped, never NaN.
        assert!(std.at_geometric(1e9).density_kg_m3.is_finite());
        assert!(std.at_geometric(Real::NAN).density_kg_m3.is_finite());
    }
}
