//! The requests of the control API and their checks: spawn (with its
//! params confined to the scenario's folder), teleport, faults, battery
//! and link impairment, every value refused outside its range.

use super::ControlError;
use serde::Deserialize;

use crate::math::Real;
use crate::vehicle::faults::FaultEntry;

/// A vehicle to add while running.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpawnRequest {
    /// A built-in airframe name (`quad`, `hexa`) or a params TOML path.
    pub params: String,
    /// Start position, NED from home, m (default: on the ground at home).
    #[serde(default)]
    pub position_ned_m: Option<[Real; 3]>,
    /// Heading, degrees (default 0, north).
    #[serde(default)]
    pub yaw_deg: Option<Real>,
    /// `px4` (default) or `ardupilot`.
    #[serde(default)]
    pub flavor: crate::link::Flavor,
    /// `params` loaded already (the HTTP endpoint reads and checks the file
    /// before queueing the spawn, so the runner's tick never waits on it).
    #[serde(skip)]
    pub loaded: Option<std::sync::Arc<crate::params::VehicleParams>>,
}

/// Spawns applied at most per tick (the rest wait in the runner's queue,
/// in order): a storm of spawn requests slows the fleet's growth, never
/// the clock.
pub const SPAWNS_PER_TICK: usize = 2;

/// Spawns waiting at most; one more is answered 409 (retry later).
pub const SPAWN_QUEUE_MAX: usize = 1024;

/// Largest |yaw_deg| of a spawn or teleport, degrees.
pub const YAW_MAX_DEG: Real = 360.0;

/// Checks a spawn or teleport pose: the position inside the world bound
/// ([`crate::env::bounds::check_ned`]) and not below the flat ground (down ≤ 0),
/// the yaw finite within ±[`YAW_MAX_DEG`].
///
/// # Errors
/// [`ControlError::BadRequest`] naming the field (`position_ned_m`,
/// `yaw_deg`) and its range.
pub fn check_pose(position_ned_m: &[Real; 3], yaw_deg: Option<Real>) -> Result<(), ControlError> {
    let [n, e, d] = *position_ned_m;
    crate::env::bounds::check_ned(&crate::math::Vector3::new(n, e, d))
        .map_err(|why| ControlError::BadRequest(format!("position_ned_m: {why}")))?;
    if d > 0.0 {
        return Err(ControlError::BadRequest(format!(
            "position_ned_m: down = {d} m is below the ground (z = 0 at home; negative is up)"
        )));
    }
    if let Some(y) = yaw_deg
        && !(y.is_finite() && y.abs() <= YAW_MAX_DEG)
    {
        return Err(ControlError::BadRequest(format!(
            "yaw_deg: expected a number of degrees in [-{YAW_MAX_DEG}, {YAW_MAX_DEG}], got {y}"
        )));
    }
    Ok(())
}

impl SpawnRequest {
    /// Checks the pose fields ([`check_pose`]).
    ///
    /// # Errors
    /// [`ControlError::BadRequest`] naming the field.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_pose(&self.position_ned_m.unwrap_or([0.0; 3]), self.yaw_deg)
    }

    /// Confines `params` to what a spawn may load: a built-in airframe name,
    /// or a file under `root` (the scenario's folder; relative paths are
    /// taken from it). The path is canonicalised (symbolic links and `..`
    /// resolved) and must stay under the canonical `root` unless `anywhere`;
    /// on success `params` holds the canonical path, so the file checked is
    /// the file loaded. A name that is neither a file nor a built-in is left
    /// for the loader, whose error lists the built-ins.
    ///
    /// # Errors
    /// [`ControlError::Forbidden`] for a file outside `root`;
    /// [`ControlError::BadRequest`] with the I/O error when the path cannot
    /// be resolved.
    pub fn confine_params(
        &mut self,
        root: &std::path::Path,
        anywhere: bool,
    ) -> Result<(), ControlError> {
        let path = root.join(&self.params);
        let root_c = || {
            root.canonicalize().map_err(|e| {
                ControlError::BadRequest(format!(
                    "params: the scenario folder {}: {e}",
                    root.display()
                ))
            })
        };
        let outside = |root_c: &std::path::Path| {
            ControlError::Forbidden(format!(
                "params: {} is outside the scenario folder {}; spawn accepts built-in \
                 airframes and params files under that folder (start mavswarm with \
                 --allow-params-anywhere to lift this)",
                self.params,
                root_c.display()
            ))
        };
        if std::fs::symlink_metadata(&path).is_err() {
            // Not a file: a built-in name, or a missing file the loader
            // reports (with the OS's reason and the built-in names). A
            // missing path that leaves the folder on its face (absolute, or
            // `..` climbing out) is refused all the same, so the answer
            // does not tell an outsider which files exist.
            if !anywhere {
                let root_c = root_c()?;
                if !lexically_under(&root_c.join(&self.params), &root_c) {
                    return Err(outside(&root_c));
                }
            }
            return Ok(());
        }
        let canonical = path.canonicalize().map_err(|e| {
            ControlError::BadRequest(format!("params: {}: cannot read: {e}", path.display()))
        })?;
        if !anywhere {
            let root_c = root_c()?;
            if !canonical.starts_with(&root_c) {
                return Err(outside(&root_c));
            }
        }
        self.params = canonical.to_string_lossy().into_owned();
        Ok(())
    }
}

/// Whether `path`, with `.` and `..` resolved by their names alone (no file
/// system access), stays under `root`.
fn lexically_under(path: &std::path::Path, root: &std::path::Path) -> bool {
    use std::path::Component;
    let mut parts: Vec<Component<'_>> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if matches!(parts.last(), Some(Component::Normal(_))) {
                    parts.pop();
                } else {
                    return false;
                }
            }
            other => parts.push(other),
        }
    }
    parts
        .iter()
        .collect::<std::path::PathBuf>()
        .starts_with(root)
}

impl TeleportRequest {
    /// Checks the pose fields ([`check_pose`]).
    ///
    /// # Errors
    /// [`ControlError::BadRequest`] naming the field.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_pose(&self.position_ned_m, self.yaw_deg)
    }
}

/// Where to move a vehicle.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeleportRequest {
    /// New position, NED from home, m.
    pub position_ned_m: [Real; 3],
    /// New heading, degrees (default: keep the current one).
    #[serde(default)]
    pub yaw_deg: Option<Real>,
}

/// A fault to inject or clear (`POST /vehicles/{sysid}/faults`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultRequest {
    /// The unit (`motor`, `gps`, …).
    pub unit: String,
    /// The type (`off` when absent; `ok` clears).
    #[serde(rename = "type", default)]
    pub ty: Option<String>,
    /// The instance, 1-based (0 or absent: every instance).
    #[serde(default)]
    pub instance: u32,
    /// The value that goes with it (a `wrong` battery: the charge it reads).
    #[serde(default)]
    pub value: Real,
}

impl FaultRequest {
    /// The fault asked for, with its names and ranges checked (whether
    /// the vehicle has the unit is checked when it is injected).
    ///
    /// # Errors
    /// [`ControlError::BadRequest`] naming the field.
    pub fn entry(&self) -> Result<FaultEntry, ControlError> {
        use crate::vehicle::faults::{FaultType, FaultUnit, MAX_FAULT_INSTANCE};
        let bad = ControlError::BadRequest;
        let unit = FaultUnit::from_name(&self.unit).ok_or_else(|| {
            let names: Vec<&str> = FaultUnit::ALL.iter().map(|u| u.name()).collect();
            bad(format!("unit: expected one of {}", names.join(", ")))
        })?;
        let ty = match &self.ty {
            None => FaultType::Off,
            Some(t) => FaultType::from_name(t).ok_or_else(|| {
                let names: Vec<&str> = FaultType::ALL.iter().map(|t| t.name()).collect();
                bad(format!("type: expected one of {}", names.join(", ")))
            })?,
        };
        if self.instance > MAX_FAULT_INSTANCE {
            return Err(bad(format!(
                "instance: expected 0 (all) … {MAX_FAULT_INSTANCE}, got {}",
                self.instance
            )));
        }
        let max = crate::scenario::faults::MAX_FAULT_VALUE;
        if !(self.value.is_finite() && self.value.abs() <= max) {
            return Err(bad(format!(
                "value: expected a number within ±{max:e}, got {}",
                self.value
            )));
        }
        Ok(FaultEntry {
            unit,
            ty,
            instance: self.instance,
            value: self.value,
        })
    }
}

/// A battery's new state of charge (`PUT /vehicles/{sysid}/battery`).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryRequest {
    /// State of charge, 0..1.
    pub soc: Real,
}

impl BatteryRequest {
    /// Range check: `soc` finite and within 0..1.
    ///
    /// # Errors
    /// [`ControlError::BadRequest`] naming the field.
    pub fn validate(&self) -> Result<(), ControlError> {
        if self.soc.is_finite() && (0.0..=1.0).contains(&self.soc) {
            Ok(())
        } else {
            Err(ControlError::BadRequest(format!(
                "soc: expected a number in [0, 1], got {}",
                self.soc
            )))
        }
    }
}

/// `PUT /vehicles/{sysid}/link`: an impairment (the scenario's
/// `link_impairment` keys: `preset`, `links`, `loss`, `burst`,
/// `latency_ms`, `jitter_ms`, `bandwidth_bytes_per_s`, `queue_bytes`, `up`,
/// `down`) that replaces the vehicle's, and optionally `cut`.
#[derive(Debug, Clone, Default)]
pub struct LinkRequest {
    /// The impairment (`{}`: a perfect link); `None` (a body with `cut`
    /// only) keeps the vehicle's.
    pub spec: Option<crate::link::impair::ImpairmentSpec>,
    /// Cut (`true`) or restore (`false`) both links; unchanged if absent.
    pub cut: Option<bool>,
}

#[cfg(test)]
mod tests {
    use super::super::*;

    #[test]
    fn regress_hostile_poses_outside_the_world_are_refused_naming_the_field() {
        assert!(check_pose(&[10.0, -20.0, -30.0], Some(90.0)).is_ok());
        for (p, yaw, field) in [
            ([1e39, 0.0, 0.0], None, "position_ned_m"),
            ([1e308, 0.0, 0.0], None, "position_ned_m"),
            ([0.0, Real::NAN, 0.0], None, "position_ned_m"),
            ([0.0, 0.0, 5.0], None, "position_ned_m"),
            ([0.0, 0.0, -1e6], None, "position_ned_m"),
            ([0.0, 0.0, 0.0], Some(1e9), "yaw_deg"),
            ([0.0, 0.0, 0.0], Some(Real::INFINITY), "yaw_deg"),
        ] {
            let e = check_pose(&p, yaw).expect_err("out of range");
            assert!(
                matches!(&e, ControlError::BadRequest(m) if m.starts_with(field)),
                "{p:?} {yaw:?}: {e}"
            );
        }
    }

    #[test]
    fn regress_hostile_spawn_params_stay_under_the_scenario_folder() {
        let root = std::env::temp_dir().join(format!("mavswarm-confine-{}", std::process::id()));
        let inner = root.join("scenario");
        std::fs::create_dir_all(&inner).unwrap();
        std::fs::write(inner.join("mine.toml"), "").unwrap();
        std::fs::write(root.join("outside.toml"), "").unwrap();
        let req = |p: &str| SpawnRequest {
            params: p.into(),
            position_ned_m: None,
            yaw_deg: None,
            flavor: crate::link::Flavor::Px4,
            loaded: None,
        };
        let mut ok = req("mine.toml");
        ok.confine_params(&inner, false).unwrap();
        assert!(ok.params.ends_with("mine.toml"), "{}", ok.params);
        let mut builtin = req("quad");
        builtin.confine_params(&inner, false).unwrap();
        assert_eq!(builtin.params, "quad");
        for bad in [
            "../outside.toml",
            "/etc/passwd",
            "../../../../../../etc/passwd",
            // Missing files that leave the folder on their face: refused
            // the same way, whatever exists out there.
            "../no-such-file.toml",
            "/no/such/file.toml",
            "sub/../../no-such-file.toml",
        ] {
            let e = req(bad).confine_params(&inner, false).expect_err(bad);
            assert!(matches!(e, ControlError::Forbidden(_)), "{bad}: {e}");
        }
        let mut missing = req("sub/../no-such-file.toml");
        missing.confine_params(&inner, false).unwrap();
        let mut anywhere = req("../outside.toml");
        anywhere.confine_params(&inner, true).unwrap();
        assert!(!anywhere.params.contains(".."), "{}", anywhere.params);
    }
}
