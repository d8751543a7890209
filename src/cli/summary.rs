//! `mavswarm summary DIR`: a recording's `summary.json` as a table.

use std::path::Path;
use std::process::ExitCode;

use anyhow::bail;

use mavswarm::record::{RunSummary, VehicleSummary, read_summary};

/// Prints the summary of the recording in `dir`.
///
/// # Errors
/// A missing directory or an unreadable or malformed `summary.json`, named.
pub fn run(dir: &Path) -> anyhow::Result<ExitCode> {
    if !dir.is_dir() {
        bail!("recording directory {} does not exist", dir.display());
    }
    print!("{}", table(&read_summary(dir)?));
    Ok(ExitCode::SUCCESS)
}

/// The summary as aligned text: a line about the run, one row per
/// vehicle (energy drawn from the battery, charge used, lowest voltage,
/// state of charge at the end; mission items reached of those uploaded),
/// then the tracking error per mode.
pub fn table(s: &RunSummary) -> String {
    let mut out = format!(
        "{}, {:.1} s simulated, {} dropped{}\n",
        mavswarm::text::count_of(s.vehicles.len(), "vehicle"),
        s.duration_s,
        mavswarm::text::count(s.dropped_records, "record"),
        if s.write_failed {
            ", recording stopped early (write error)"
        } else {
            ""
        }
    );
    let rows: Vec<[String; 14]> = s.vehicles.iter().map(vehicle_row).collect();
    out += &aligned(&rows);
    out += &tracking_by_mode(s);
    out
}

/// The columns of the vehicle table.
const HEAD: [&str; 14] = [
    "sysid",
    "kind",
    "name",
    "dist_m",
    "flight_s",
    "err_max_m",
    "err_rms_m",
    "energy_kJ",
    "used_mAh",
    "min_V",
    "soc_end",
    "collisions",
    "crashed",
    "mission",
];

/// One vehicle's cells, in the order of [`HEAD`].
fn vehicle_row(v: &VehicleSummary) -> [String; 14] {
    let opt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.2}"));
    [
        v.sysid.to_string(),
        v.kind.clone(),
        v.name.clone(),
        format!("{:.1}", v.distance_m),
        format!("{:.1}", v.flight_time_s),
        opt(v.max_tracking_error_m),
        opt(v.rms_tracking_error_m),
        format!("{:.2}", v.energy_j / 1000.0),
        format!("{:.0}", v.battery_used_mah),
        opt(v.battery_min_v),
        v.battery_soc_end
            .map_or_else(|| "-".to_string(), |x| format!("{:.0} %", x * 100.0)),
        v.collisions.to_string(),
        if v.crashed { "yes" } else { "no" }.to_string(),
        if v.mission_items == 0 {
            "-".to_string()
        } else {
            format!(
                "{}/{}{}",
                v.mission_items_reached,
                v.mission_items,
                if v.mission_complete { " done" } else { "" }
            )
        },
    ]
}

/// The header and `rows` in columns as wide as their widest cell: the
/// text columns (kind, name) left-aligned, the numbers right-aligned.
fn aligned(rows: &[[String; 14]]) -> String {
    let mut width: Vec<usize> = HEAD.iter().map(|h| h.len()).collect();
    for r in rows {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: &mut dyn Iterator<Item = &str>| -> String {
        let mut l = String::new();
        for (i, c) in cells.enumerate() {
            if i > 0 {
                l.push_str("  ");
            }
            // Text columns (kind, name) left, numbers right.
            if matches!(i, 1 | 2) {
                l.push_str(&format!("{c:<w$}", w = width[i]));
            } else {
                l.push_str(&format!("{c:>w$}", w = width[i]));
            }
        }
        l.trim_end().to_string() + "\n"
    };
    let mut out = line(&mut HEAD.iter().copied());
    for r in rows {
        out += &line(&mut r.iter().map(String::as_str));
    }
    out
}

/// The tracking error per mode of each vehicle that has one (nothing when
/// none has).
fn tracking_by_mode(s: &RunSummary) -> String {
    let mut out = String::new();
    if s.vehicles.iter().any(|v| !v.tracking_by_mode.is_empty()) {
        out += "tracking error by mode (max / rms m, rows with a target):\n";
        for v in &s.vehicles {
            if v.tracking_by_mode.is_empty() {
                continue;
            }
            let modes: Vec<String> = v
                .tracking_by_mode
                .iter()
                .map(|(m, t)| format!("{m} {:.2} / {:.2} ({})", t.max_m, t.rms_m, t.rows))
                .collect();
            out += &format!("  {}: {}\n", v.sysid, modes.join(", "));
        }
    }
    out
}
