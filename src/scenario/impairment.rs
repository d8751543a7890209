//! `[link_impairment]`, its `[[link_impairment.outage]]` and the
//! `[[fleet]]` key `link_impairment`: checked and resolved into an
//! [`ImpairmentPlan`].

use std::path::Path;

use serde::Deserialize;

use super::MAX_DURATION_S;
use super::parse::Expanded;
use super::sections::FleetEntry;
use crate::config::{Checker, ConfigError, from_value};
use crate::link::impair::{
    ImpairmentPlan, ImpairmentSpec, LinkChoice, Outage, RangeError, ScheduledOutage,
};

/// `[[link_impairment.outage]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutageSection {
    at_s: f64,
    duration_s: f64,
    vehicles: Option<Vec<usize>>,
    #[serde(default)]
    links: LinkChoice,
}

fn range(file: &Path, prefix: &str, e: RangeError) -> ConfigError {
    ConfigError::invalid(
        file,
        format!("{prefix}.{}", e.key),
        format!("expected {}, got {}", e.expected, e.got),
    )
}

/// The scenario's impairment: `table` is `[link_impairment]` as read,
/// `fleet` the `[[fleet]]` entries, `expanded` the vehicles they expand to.
pub(super) fn plan(
    file: &Path,
    table: Option<&toml::Value>,
    fleet: &[FleetEntry],
    expanded: &[Expanded],
) -> Result<ImpairmentPlan, ConfigError> {
    const KEY: &str = "link_impairment";
    let mut spec = ImpairmentSpec::default();
    let mut outages = Vec::new();
    if let Some(table) = table {
        let mut table = table.clone();
        let raw_outages = match table.as_table_mut() {
            Some(t) => t.remove("outage"),
            None => return Err(ConfigError::invalid(file, KEY, "expected a table")),
        };
        spec = from_value(file, KEY, table)?;
        if let Some(list) = raw_outages {
            let list: Vec<OutageSection> = from_value(file, "link_impairment.outage", list)?;
            for (k, o) in list.into_iter().enumerate() {
                let c = Checker::new(file, format!("{KEY}.outage[{k}]"));
                c.within("at_s", o.at_s, 0.0, MAX_DURATION_S)?;
                c.positive("duration_s", o.duration_s)?;
                c.within("duration_s", o.duration_s, 0.0, MAX_DURATION_S)?;
                if let Some(v) = &o.vehicles
                    && let Some(bad) = v.iter().find(|i| **i >= expanded.len())
                {
                    return Err(c.fail(
                        "vehicles",
                        format!(
                            "expected 0-based indices below {} (the expanded fleet), got {bad}",
                            expanded.len()
                        ),
                    ));
                }
                outages.push(ScheduledOutage {
                    outage: Outage {
                        start_s: o.at_s,
                        duration_s: o.duration_s,
                    },
                    vehicles: o.vehicles,
                    links: o.links,
                });
            }
        }
    }
    let default = spec.resolve().map_err(|e| range(file, KEY, e))?;
    let per_entry = fleet
        .iter()
        .enumerate()
        .map(|(i, f)| {
            f.link_impairment
                .as_ref()
                .map(|s| {
                    s.resolve()
                        .map_err(|e| range(file, &format!("fleet[{i}].{KEY}"), e))
                })
                .transpose()
        })
        .collect::<Result<Vec<_>, _>>()?;
    let vehicles = expanded
        .iter()
        .map(|e| {
            e.entry
                .and_then(|i| per_entry.get(i).copied().flatten())
                .unwrap_or(default)
        })
        .collect();
    Ok(ImpairmentPlan {
        default,
        vehicles,
        outages,
    })
}
