//! Scheduled faults of a scenario (`[[fault]]`): at a simulated time, a
//! vehicle (or every vehicle) loses a unit, optionally for a while.
//!
//! ```toml
//! [[fault]]
//! t_s = 20.0          # when, simulated seconds
//! vehicle = 0         # fleet index (all vehicles when absent)
//! unit = "motor"      # gyro accel mag baro gps airspeed battery motor servo rc_signal mavlink_signal
//! type = "off"        # ok off stuck garbage wrong slow delayed intermittent (default off)
//! instance = 1        # 1-based; 0 (default) every instance
//! value = 0.0         # battery `wrong`: the state of charge it reads (0..1)
//! duration_s = 10.0   # cleared after this long (kept when absent)
//! ```
//!
//! Each entry is checked against the vehicles it names when the scenario
//! is read: a unit or instance a vehicle lacks is an error naming the key.

use std::path::Path;

use serde::Deserialize;

use crate::config::ConfigError;
use crate::math::Real;
use crate::scenario::VehicleSpec;
use crate::vehicle::faults::{FaultEntry, FaultType, FaultUnit, MAX_FAULT_INSTANCE};
use crate::world::World;

/// The largest `value` a scheduled fault may carry (an offset in the
/// sensor's unit).
pub const MAX_FAULT_VALUE: Real = 1.0e6;

/// One `[[fault]]` table as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSection {
    /// When, simulated seconds from the start.
    pub t_s: Real,
    /// Which vehicle (fleet index); all vehicles when absent.
    pub vehicle: Option<usize>,
    /// The unit's name ([`FaultUnit::name`]).
    pub unit: String,
    /// The type's name ([`FaultType::name`]); `off` when absent.
    #[serde(rename = "type")]
    pub ty: Option<String>,
    /// The instance, 1-based (0 or absent: every instance).
    #[serde(default)]
    pub instance: u32,
    /// The value that goes with the fault.
    #[serde(default)]
    pub value: Real,
    /// Cleared after this long, s (kept when absent).
    pub duration_s: Option<Real>,
}

/// A fault due at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduledFault {
    /// When, simulated seconds from the start.
    pub t_s: Real,
    /// Which vehicle (fleet index); all when absent.
    pub vehicle: Option<usize>,
    /// The fault (type `ok` clears one).
    pub fault: FaultEntry,
}

/// The schedule of `sections` (a timed fault becomes two entries: the
/// fault, and its clearing), checked against the fleet's `vehicles`.
///
/// # Errors
/// [`ConfigError`] naming `fault[i]` and the key.
pub fn schedule(
    file: &Path,
    sections: &[FaultSection],
    vehicles: &[VehicleSpec],
) -> Result<Vec<ScheduledFault>, ConfigError> {
    let mut out = Vec::new();
    for (i, s) in sections.iter().enumerate() {
        let c = crate::config::Checker::new(file, format!("fault[{i}]"));
        c.within("t_s", s.t_s, 0.0, super::MAX_DURATION_S)?;
        let unit = FaultUnit::from_name(&s.unit).ok_or_else(|| {
            let names: Vec<&str> = FaultUnit::ALL.iter().map(|u| u.name()).collect();
            c.fail("unit", format!("expected one of {}", names.join(", ")))
        })?;
        let ty = match &s.ty {
            None => FaultType::Off,
            Some(t) => FaultType::from_name(t).ok_or_else(|| {
                let names: Vec<&str> = FaultType::ALL.iter().map(|t| t.name()).collect();
                c.fail("type", format!("expected one of {}", names.join(", ")))
            })?,
        };
        if s.instance > MAX_FAULT_INSTANCE {
            return Err(c.fail(
                "instance",
                format!(
                    "expected 0 (all) … {MAX_FAULT_INSTANCE}, got {}",
                    s.instance
                ),
            ));
        }
        c.within("value", s.value, -MAX_FAULT_VALUE, MAX_FAULT_VALUE)?;
        if let Some(d) = s.duration_s {
            c.positive("duration_s", d)?;
            c.within("duration_s", d, 0.0, super::MAX_DURATION_S)?;
        }
        let targets: Vec<usize> = match s.vehicle {
            Some(v) if v >= vehicles.len() => {
                return Err(c.fail(
                    "vehicle",
                    format!("expected a fleet index below {}, got {v}", vehicles.len()),
                ));
            }
            Some(v) => vec![v],
            None => (0..vehicles.len()).collect(),
        };
        let fault = FaultEntry {
            unit,
            ty,
            instance: s.instance,
            value: s.value,
        };
        for v in targets {
            let t = crate::vehicle::body::fault_targets_of(&vehicles[v].params, &vehicles[v].agent);
            t.check(&fault)
                .map_err(|e| c.fail("unit", format!("vehicle {v}: {e}")))?;
        }
        out.push(ScheduledFault {
            t_s: s.t_s,
            vehicle: s.vehicle,
            fault,
        });
        if let Some(d) = s.duration_s {
            out.push(ScheduledFault {
                t_s: s.t_s + d,
                vehicle: s.vehicle,
                fault: FaultEntry {
                    ty: FaultType::Ok,
                    ..fault
                },
            });
        }
    }
    Ok(out)
}

/// Applies the schedule to a world as simulated time passes.
#[derive(Debug, Clone, Default)]
pub struct FaultRunner {
    items: Vec<ScheduledFault>,
    next: usize,
}

impl FaultRunner {
    /// A runner over `items` (sorted by time, stable for equal times).
    pub fn new(items: &[ScheduledFault]) -> Self {
        let mut items = items.to_vec();
        items.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        Self { items, next: 0 }
    }

    /// Injects every fault due at the world's current time. A vehicle
    /// removed or replaced since (with another kind) that cannot take the
    /// fault is skipped.
    pub fn apply_due(&mut self, world: &mut World) {
        let now = world.time_s();
        while let Some(item) = self.items.get(self.next) {
            if item.t_s > now + 1e-9 {
                break;
            }
            let n = world.agents.len();
            let range = match item.vehicle {
                Some(i) if i < n => i..i + 1,
                Some(_) => 0..0,
                None => 0..n,
            };
            for a in &mut world.agents[range] {
                // Checked against the fleet when the scenario was read.
                let _ = a.inject_fault(item.fault);
            }
            self.next += 1;
        }
    }
}
