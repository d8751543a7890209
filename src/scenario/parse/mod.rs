//! `Scenario::parse` section by section: each `[section]` checked (or
//! turned into its part of the scenario) by one function, in the order the
//! file's errors are reported. The sections that stand alone are checked
//! here; the fleet, its links, its placement and the fences have their own
//! files.

mod fences;
mod fleet;
mod links;
mod place;

pub(super) use fences::{check_fence_limits, parse_fences};
pub(super) use fleet::{Expanded, check_bases, expand_entry, expand_fleet_args};
pub(super) use links::{LinkLayout, plan_links};
pub(super) use place::place_vehicles;

use std::path::Path;

use super::sections::{HomeSection, RecordSection, SimSection, SpawnSection, WaterSection};
use super::{DEFAULT_HOME, MAX_DURATION_S, MAX_EPOCH_UNIX_S, MAX_SPACING_M};
use crate::config::{Checker, ConfigError};
use crate::env::atmosphere::Atmosphere;
use crate::env::bounds;
use crate::env::geodesy::GeoPoint;
use crate::env::wind::WindConfig;
use crate::math::{Real, Vector3};
use crate::scenario::script::ScriptItem;

/// `[sim]`: the physics rate, duration, collision radius and epoch.
pub(super) fn check_sim(file: &Path, sim: &SimSection) -> Result<(), ConfigError> {
    let chk = Checker::new(file, "sim");
    chk.within("physics_rate_hz", sim.physics_rate_hz, 50.0, 10_000.0)?;
    if let Some(d) = sim.duration_s {
        chk.positive("duration_s", d)?;
        chk.within("duration_s", d, 0.0, MAX_DURATION_S)?;
    }
    chk.within("collision_radius_m", sim.collision_radius_m, 0.0, 100.0)?;
    if sim.epoch_unix_s > MAX_EPOCH_UNIX_S {
        return Err(chk.fail(
            "epoch_unix_s",
            format!(
                "expected a Unix time in [0, {MAX_EPOCH_UNIX_S}] (up to 2100-01-01), got {}",
                sim.epoch_unix_s
            ),
        ));
    }
    Ok(())
}

/// `[record]`: the truth rate, within [`super::MIN_TRUTH_RATE_HZ`] and
/// [`super::MAX_TRUTH_RATE_HZ`] and not above the physics rate.
pub(super) fn check_record(
    file: &Path,
    rec: &RecordSection,
    physics_rate_hz: Real,
) -> Result<(), ConfigError> {
    let chk = Checker::new(file, "record");
    let max = super::MAX_TRUTH_RATE_HZ.min(physics_rate_hz);
    chk.within(
        "truth_rate_hz",
        rec.truth_rate_hz,
        super::MIN_TRUTH_RATE_HZ,
        max,
    )
}

/// `[env]`: the steady wind, its schedule, turbulence and gusts (ranges in
/// [`WindConfig::check`]).
pub(super) fn check_env(file: &Path, env: &WindConfig) -> Result<(), ConfigError> {
    env.check(&crate::params::check::Checker::new("env"))
        .map_err(|e| ConfigError::from_param(file, e))
}

/// `[atmosphere]`: the sea-level offsets of the ISA.
pub(super) fn check_atmosphere(file: &Path, a: &Atmosphere) -> Result<(), ConfigError> {
    use crate::env::atmosphere::{
        SEA_LEVEL_PRESSURE_RANGE_PA as P, TEMPERATURE_OFFSET_RANGE_K as T,
    };
    let c = Checker::new(file, "atmosphere");
    c.within("temperature_offset_k", a.temperature_offset_k, T.0, T.1)?;
    c.within("sea_level_pressure_pa", a.sea_level_pressure_pa, P.0, P.1)?;
    Ok(())
}

/// `[[script]]`: times, altitudes, speeds and positions.
pub(super) fn check_script(file: &Path, script: &[ScriptItem]) -> Result<(), ConfigError> {
    for (i, item) in script.iter().enumerate() {
        let c = Checker::new(file, format!("script[{i}]"));
        c.within("t_s", item.t_s, 0.0, MAX_DURATION_S)?;
        if let Some(a) = item.alt_m {
            c.positive("alt_m", a)?;
            c.within("alt_m", a, 0.0, bounds::ALT_MAX_M)?;
        }
        if let Some(v) = item.speed_mps {
            c.positive("speed_mps", v)?;
            c.within("speed_mps", v, 0.0, bounds::SPEED_MAX_MPS)?;
        }
        if let Some(p) = item.pos_ned_m {
            bounds::check_ned(&Vector3::new(p[0], p[1], p[2]))
                .map_err(|e| c.fail("pos_ned_m", e))?;
        }
        if let Some(soc) = item.soc {
            c.within("soc", soc, 0.0, 1.0)?;
        }
        if item.action == crate::scenario::script::Action::Battery && item.soc.is_none() {
            return Err(c.fail(
                "soc",
                "missing key: `battery` needs soc = a state of charge in [0, 1]",
            ));
        }
        if item.action == crate::scenario::script::Action::Goto && item.pos_ned_m.is_none() {
            return Err(c.fail(
                "pos_ned_m",
                "missing key: `goto` needs pos_ned_m = [north, east, down]",
            ));
        }
    }
    Ok(())
}

/// `[home]`, or the default home.
pub(super) fn parse_home(file: &Path, home: Option<&HomeSection>) -> Result<GeoPoint, ConfigError> {
    let home = match home {
        Some(h) => {
            let c = Checker::new(file, "home");
            bounds::check_lat_lon(h.lat_deg, h.lon_deg).map_err(|e| {
                let key = if h.lat_deg.is_finite() && h.lat_deg.abs() <= 90.0 {
                    "lon_deg"
                } else {
                    "lat_deg"
                };
                c.fail(key, e)
            })?;
            c.within("alt_msl_m", h.alt_msl_m, -500.0, 10_000.0)?;
            GeoPoint {
                lat_deg: h.lat_deg,
                lon_deg: h.lon_deg,
                alt_msl_m: h.alt_msl_m,
            }
        }
        None => DEFAULT_HOME,
    };
    Ok(home)
}

/// `[water]` and `[spawn]`.
pub(super) fn check_water_spawn(
    file: &Path,
    water: &WaterSection,
    spawn: &SpawnSection,
) -> Result<(), ConfigError> {
    let wc = Checker::new(file, "water");
    for (k, v) in water.current_ned_mps.iter().enumerate() {
        wc.within(&format!("current_ned_mps[{k}]"), *v, -10.0, 10.0)?;
    }
    let sp = Checker::new(file, "spawn");
    sp.positive("spacing_m", spawn.spacing_m)?;
    sp.within("spacing_m", spawn.spacing_m, 0.0, MAX_SPACING_M)?;
    sp.within("start_alt_m", spawn.start_alt_m, 0.0, 10_000.0)?;
    Ok(())
}

/// `[[script]]` vehicle indices: inside the fleet of `n`.
pub(super) fn check_script_vehicles(
    file: &Path,
    script: &[ScriptItem],
    n: usize,
) -> Result<(), ConfigError> {
    for (i, item) in script.iter().enumerate() {
        if let Some(v) = item.vehicle
            && v >= n
        {
            return Err(ConfigError::invalid(
                file,
                format!("script[{i}].vehicle"),
                format!("expected a fleet index below {n}, got {v}"),
            ));
        }
    }
    Ok(())
}
