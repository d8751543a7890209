//! The fleet expanded to one entry per vehicle: each `[[fleet]]` group
//! (its params, mission, sensors, failsafe and positions checked) and each
//! `--fleet PARAMS:COUNT` argument, and the `base` indices between them.

use std::path::Path;

use crate::airframe;
use crate::config::{Checker, ConfigError};
use crate::env::bounds;
use crate::link::Flavor;
use crate::math::Real;
use crate::mission_file::{self, MissionPlan};
use crate::params::VehicleParams;
use crate::scenario::sections::FleetEntry;
use crate::scenario::{MAX_TIME_CONSTANT_S, MAX_VEHICLES};
use crate::vehicle::{FailsafeAction, SensorConfig};

/// `--fleet PARAMS:COUNT` groups, appended to `expanded`.
pub(in crate::scenario) fn expand_fleet_args(
    fleet_args: &[String],
    start_alt_m: Real,
    expanded: &mut Vec<Expanded>,
) -> Result<(), ConfigError> {
    for arg in fleet_args {
        let bad = |m: &str| ConfigError::invalid(Path::new("--fleet"), arg.clone(), m.to_string());
        if arg.contains(',')
            && !Path::new(arg.rsplit_once(':').map_or(arg.as_str(), |p| p.0)).is_file()
        {
            return Err(bad(&format!(
                "expected one PARAMS:COUNT group per --fleet: repeat the flag, as in {}",
                repeat_hint(arg)
            )));
        }
        let (name, count) = arg
            .rsplit_once(':')
            .ok_or_else(|| bad("expected PARAMS:COUNT, for example quad:3"))?;
        let count: u32 = count
            .parse()
            .map_err(|_| bad("expected a whole number after the colon"))?;
        if count == 0 {
            return Err(bad("expected a count of at least 1"));
        }
        if expanded.len() + count as usize > MAX_VEHICLES {
            return Err(bad(&format!(
                "{} vehicles in all: expected at most {MAX_VEHICLES}",
                expanded.len() + count as usize
            )));
        }
        let params = airframe::load(name, Path::new(".")).map_err(|e| match e {
            ConfigError::Read { .. } => bad(&e.to_string()),
            other => other,
        })?;
        for _ in 0..count {
            expanded.push(Expanded {
                params: params.clone(),
                flavor: Flavor::Px4,
                start_alt_m,
                position: None,
                heading_rad: 0.0,
                mission: None,
                base: None,
                entry: None,
                datalink_loss_action: FailsafeAction::Disabled,
                datalink_loss_timeout_s: Flavor::Px4.default_datalink_loss_timeout_s(),
                collision_radius_m: None,
                sensors: SensorConfig::default(),
                battery_soc: None,
            });
        }
    }
    Ok(())
}

/// `quad:20,plane:10` as `--fleet quad:20 --fleet plane:10`.
fn repeat_hint(arg: &str) -> String {
    arg.split(',')
        .filter(|g| !g.trim().is_empty())
        .map(|g| format!("--fleet {}", g.trim()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// A fleet at all, and every mobile base a rover or boat of it.
pub(in crate::scenario) fn check_bases(
    file: &Path,
    expanded: &[Expanded],
) -> Result<(), ConfigError> {
    if expanded.is_empty() {
        return Err(ConfigError::invalid(
            file,
            "fleet",
            "expected at least one vehicle",
        ));
    }
    let n = expanded.len();
    for e in expanded {
        let (Some(b), Some(i)) = (e.base, e.entry) else {
            continue;
        };
        let c = Checker::new(file, format!("fleet[{i}]"));
        if !e.params.kind().lands_on_base() {
            return Err(c.fail("base", "only a multirotor can have a mobile base"));
        }
        if !expanded
            .get(b)
            .is_some_and(|x| x.params.kind().carries_deck())
        {
            return Err(c.fail(
                "base",
                format!("expected the index (0..{n}) of a rover or boat in the fleet, got {b}"),
            ));
        }
    }
    Ok(())
}

/// The expanded fleet: one entry per vehicle, with its group's settings.
pub(in crate::scenario) struct Expanded {
    pub(in crate::scenario) params: VehicleParams,
    pub(in crate::scenario) flavor: Flavor,
    pub(in crate::scenario) start_alt_m: Real,
    pub(in crate::scenario) position: Option<(Real, Real)>,
    pub(in crate::scenario) heading_rad: Real,
    pub(in crate::scenario) mission: Option<MissionPlan>,
    pub(in crate::scenario) base: Option<usize>,
    pub(in crate::scenario) entry: Option<usize>,
    pub(in crate::scenario) datalink_loss_action: FailsafeAction,
    pub(in crate::scenario) datalink_loss_timeout_s: Real,
    pub(in crate::scenario) collision_radius_m: Option<Real>,
    pub(in crate::scenario) sensors: SensorConfig,
    /// The battery's state of charge at the start (None: the scenario's
    /// `[battery] soc`, else full).
    pub(in crate::scenario) battery_soc: Option<Real>,
}

/// `[[fleet]]` entry `i`, checked and appended to `expanded` once per
/// vehicle; params and missions resolve from `base`.
pub(in crate::scenario) fn expand_entry(
    file: &Path,
    base: &Path,
    (i, entry): (usize, &FleetEntry),
    spawn_start_alt_m: Real,
    expanded: &mut Vec<Expanded>,
) -> Result<(), ConfigError> {
    let key = format!("fleet[{i}]");
    let c = Checker::new(file, key.clone());
    let params = entry_params(file, base, &key, entry)?;
    if entry.count == 0 {
        return Err(c.fail("count", "expected at least 1"));
    }
    if expanded.len() + entry.count as usize > MAX_VEHICLES {
        return Err(c.fail(
            "count",
            format!(
                "{} vehicles with the groups before: expected at most {MAX_VEHICLES} in all",
                expanded.len() + entry.count as usize
            ),
        ));
    }
    let start_alt = entry.start_alt_m.unwrap_or(spawn_start_alt_m);
    c.within("start_alt_m", start_alt, 0.0, 10_000.0)?;
    let heading = entry.heading_deg.unwrap_or(0.0);
    c.within("heading_deg", heading, -360.0, 360.0)?;
    let (dl_action, dl_timeout) = entry_failsafe(&c, entry, &params)?;
    let sensors = entry_sensors(&c, entry)?;
    check_positions(&c, entry)?;
    let mission = entry_mission(file, base, &key, entry)?;
    if let Some(soc) = entry.battery_soc {
        c.within("battery_soc", soc, 0.0, 1.0)?;
    }
    for k in 0..entry.count as usize {
        expanded.push(Expanded {
            mission: mission.clone(),
            params: params.clone(),
            flavor: entry.flavor,
            start_alt_m: start_alt,
            position: entry.positions_ned_m.as_ref().map(|p| (p[k][0], p[k][1])),
            heading_rad: heading.to_radians(),
            base: entry.base,
            entry: Some(i),
            datalink_loss_action: dl_action,
            datalink_loss_timeout_s: dl_timeout,
            collision_radius_m: entry.collision_radius_m,
            sensors,
            battery_soc: entry.battery_soc,
        });
    }
    Ok(())
}

/// An entry's sensors: rangefinders, ring, their range and rate, and the
/// traffic range, each checked against its range.
fn entry_sensors(c: &Checker<'_>, entry: &FleetEntry) -> Result<SensorConfig, ConfigError> {
    use crate::vehicle::{
        ADSB_RANGE_RANGE_M, MAX_RING_SECTORS, SENSOR_RANGE_RANGE_M, SENSOR_RATE_RANGE_HZ,
    };
    let mut s = SensorConfig::default();
    match entry.rangefinder.as_deref() {
        None | Some("none") => {}
        Some("down") => s.rangefinder_down = true,
        Some("forward") => s.rangefinder_forward = true,
        Some("both") => (s.rangefinder_down, s.rangefinder_forward) = (true, true),
        Some(other) => {
            return Err(c.fail(
                "rangefinder",
                format!("expected \"none\", \"down\", \"forward\" or \"both\", got {other:?}"),
            ));
        }
    }
    if let Some(n) = entry.proximity_ring_sectors {
        if !(0..=i64::from(MAX_RING_SECTORS)).contains(&n) {
            return Err(c.fail(
                "proximity_ring_sectors",
                format!("expected 0 (no ring) … {MAX_RING_SECTORS}, got {n}"),
            ));
        }
        s.ring_sectors = n as u8;
    }
    if let Some(r) = entry.proximity_range_m {
        let (lo, hi) = SENSOR_RANGE_RANGE_M;
        c.within("proximity_range_m", r, lo, hi)?;
        s.max_range_m = r;
    }
    if let Some(r) = entry.proximity_rate_hz {
        let (lo, hi) = SENSOR_RATE_RANGE_HZ;
        c.within("proximity_rate_hz", r, lo, hi)?;
        s.rate_hz = r;
    }
    if let Some(r) = entry.adsb_range_m {
        let (lo, hi) = ADSB_RANGE_RANGE_M;
        c.within("adsb_range_m", r, lo, hi)?;
        s.adsb_range_m = Some(r);
    }
    Ok(s)
}

/// An entry's params: a name or file, or an inline table.
fn entry_params(
    file: &Path,
    base: &Path,
    key: &str,
    entry: &FleetEntry,
) -> Result<VehicleParams, ConfigError> {
    let c = Checker::new(file, key.to_string());
    let defaults = crate::scenario::flavor_param_defaults(entry.flavor);
    match (&entry.params, &entry.inline) {
        // A missing file is named with the scenario key that named it.
        (Some(name), None) => airframe::load_with(name, base, defaults).map_err(|e| match e {
            ConfigError::Read { .. } => {
                ConfigError::invalid(file, format!("{key}.params"), e.to_string())
            }
            other => other,
        }),
        (None, Some(v)) => Ok(airframe::from_toml_value_with(
            &airframe::Source {
                file: file.to_path_buf(),
                prefix: format!("{key}.inline"),
            },
            v.clone(),
            defaults,
        )?),
        _ => Err(c.fail(
            "params",
            "expected exactly one of `params` (a name or file) or `inline` (a table)",
        )),
    }
}

/// An entry's data-link loss failsafe: its action (possible for the
/// vehicle kind) and timeout.
fn entry_failsafe(
    c: &Checker<'_>,
    entry: &FleetEntry,
    params: &VehicleParams,
) -> Result<(FailsafeAction, Real), ConfigError> {
    let dl_timeout = entry
        .datalink_loss_timeout_s
        .unwrap_or(entry.flavor.default_datalink_loss_timeout_s());
    c.positive("datalink_loss_timeout_s", dl_timeout)?;
    if let Some(r) = entry.collision_radius_m {
        c.positive("collision_radius_m", r)?;
        c.within("collision_radius_m", r, 0.0, 100.0)?;
    }
    c.within(
        "datalink_loss_timeout_s",
        dl_timeout,
        0.0,
        MAX_TIME_CONSTANT_S,
    )?;
    let dl_action = entry.datalink_loss_action.unwrap_or_default();
    let kind = params.kind();
    if !dl_action.possible_for(kind) {
        return Err(c.fail(
            "datalink_loss_action",
            format!(
                "a {} cannot land: expected \"disabled\", \"hold\" or \"return\"",
                kind.name()
            ),
        ));
    }
    Ok((dl_action, dl_timeout))
}

/// An entry's `positions_ned_m`: one [north, east] per vehicle, inside
/// the world.
fn check_positions(c: &Checker<'_>, entry: &FleetEntry) -> Result<(), ConfigError> {
    let Some(pos) = &entry.positions_ned_m else {
        return Ok(());
    };
    if pos.len() != entry.count as usize {
        return Err(c.fail(
            "positions_ned_m",
            format!(
                "expected {} (one per vehicle), got {}",
                crate::text::count(entry.count, "position"),
                pos.len()
            ),
        ));
    }
    for (k, p) in pos.iter().enumerate() {
        if p.len() != 2
            || !p
                .iter()
                .all(|x| x.is_finite() && x.abs() <= bounds::HORIZONTAL_M)
        {
            return Err(c.fail(
                &format!("positions_ned_m[{k}]"),
                format!(
                    "expected [north_m, east_m], each within ±{} m of home",
                    bounds::HORIZONTAL_M
                ),
            ));
        }
    }
    Ok(())
}

/// An entry's mission file, loaded and every item validated.
fn entry_mission(
    file: &Path,
    base: &Path,
    key: &str,
    entry: &FleetEntry,
) -> Result<Option<MissionPlan>, ConfigError> {
    let Some(m) = &entry.mission else {
        return Ok(None);
    };
    let path = base.join(m);
    let plan = mission_file::load(&path)
        .map_err(|e| ConfigError::invalid(file, format!("{key}.mission"), e.to_string()))?;
    plan.vehicle_lists(entry.flavor == Flavor::Ardupilot)
        .map_err(|e| {
            ConfigError::invalid(
                file,
                format!("{key}.mission"),
                format!("{}: {e}", path.display()),
            )
        })?;
    Ok(Some(plan))
}
