//! QGC WPL 110 text (`.waypoints`: Mission Planner, MAVProxy).

use std::fmt::Write as _;
use std::path::Path;

use super::{FIRMWARE_ARDUPILOT, FIRMWARE_PX4, FileItem, MissionPlan, err};
use crate::config::ConfigError;
use crate::env::geodesy::GeoPoint;
use crate::link::mission_items::{cmd, frame};

const WPL_HEADER: &str = "QGC WPL 110";

fn is_home_row(f: &[f64; 12]) -> bool {
    f[0] == 0.0
        && f[2] == f64::from(frame::GLOBAL)
        && f[3] == f64::from(cmd::NAV_WAYPOINT)
        && f[4..8].iter().all(|p| *p == 0.0)
}

/// The 12 numbers of a row (`key` names its line).
fn parse_row(file: &Path, key: &str, line: &str) -> Result<[f64; 12], ConfigError> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    if fields.len() != 12 {
        return Err(err(
            file,
            key,
            format!("expected 12 fields, got {}", fields.len()),
        ));
    }
    let mut f = [0.0; 12];
    for (k, s) in fields.iter().enumerate() {
        f[k] = s
            .parse::<f64>()
            .map_err(|_| err(file, key, format!("field {}: expected a number", k + 1)))?;
    }
    let int_ok = |k: usize, max: f64| f[k].fract() == 0.0 && f[k] >= 0.0 && f[k] <= max;
    for (k, max, what) in [
        (0, 65535.0, "seq"),
        (1, 1.0, "current"),
        (2, 255.0, "frame"),
        (3, 65535.0, "command"),
        (11, 1.0, "autocontinue"),
    ] {
        if !int_ok(k, max) {
            return Err(err(
                file,
                key,
                format!(
                    "field {} ({what}): expected a whole number 0..={max}",
                    k + 1
                ),
            ));
        }
    }
    Ok(f)
}

/// Parses QGC WPL 110 text (that came from `file`). Fields may be separated
/// by tabs or spaces on reading (pymavlink accepts both); the writer uses
/// tabs.
///
/// # Errors
/// [`ConfigError::Invalid`] naming the line (`line 3`) and the field.
pub fn parse_wpl(file: &Path, text: &str) -> Result<MissionPlan, ConfigError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim_end() == WPL_HEADER => {}
        _ => return Err(err(file, "line 1", format!("expected \"{WPL_HEADER}\""))),
    }
    let mut rows = Vec::new();
    for (n, line) in lines {
        if !line.trim().is_empty() {
            rows.push(parse_row(file, &format!("line {}", n + 1), line)?);
        }
    }
    let has_home = rows.first().is_some_and(is_home_row);
    let home = match rows.first() {
        Some(r) if has_home => GeoPoint {
            lat_deg: r[8],
            lon_deg: r[9],
            alt_msl_m: r[10],
        },
        _ => {
            // No home row: the first item with a position gives it.
            let r = rows.iter().find(|r| r[8] != 0.0 || r[9] != 0.0);
            GeoPoint {
                lat_deg: r.map_or(0.0, |r| r[8]),
                lon_deg: r.map_or(0.0, |r| r[9]),
                alt_msl_m: 0.0,
            }
        }
    };
    let skip = usize::from(has_home);
    let mission = rows[skip.min(rows.len())..]
        .iter()
        .map(|f| FileItem {
            command: f[3] as u16,
            frame: f[2] as u8,
            params: [f[4], f[5], f[6], f[7]],
            lat_deg: f[8],
            lon_deg: f[9],
            alt_m: f[10],
            autocontinue: f[11] != 0.0,
        })
        .collect();
    Ok(MissionPlan {
        firmware_type: if has_home {
            FIRMWARE_ARDUPILOT
        } else {
            FIRMWARE_PX4
        },
        vehicle_type: 2,
        cruise_speed_mps: 15.0,
        hover_speed_mps: 5.0,
        home,
        mission,
        fence: Vec::new(),
        rally: Vec::new(),
    })
}

fn wfmt(v: f64) -> String {
    format!("{v:.8}")
}

/// The WPL 110 text of a plan's mission (fence and rally are not part of
/// the format). Under ArduPilot (`firmware_type` 3) row 0 is home.
pub fn write_wpl(plan: &MissionPlan) -> String {
    let mut s = String::from(WPL_HEADER);
    s.push('\n');
    let ardupilot = plan.firmware_type == FIRMWARE_ARDUPILOT;
    let mut seq = 0usize;
    if ardupilot {
        let h = plan.home;
        let _ = writeln!(
            s,
            "0\t1\t0\t16\t{z}\t{z}\t{z}\t{z}\t{}\t{}\t{}\t1",
            wfmt(h.lat_deg),
            wfmt(h.lon_deg),
            wfmt(h.alt_msl_m),
            z = wfmt(0.0)
        );
        seq = 1;
    }
    for (i, it) in plan.mission.iter().enumerate() {
        let current = u8::from(!ardupilot && i == 0);
        let _ = writeln!(
            s,
            "{}\t{current}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}",
            seq + i,
            it.frame,
            it.command,
            wfmt(it.params[0]),
            wfmt(it.params[1]),
            wfmt(it.params[2]),
            wfmt(it.params[3]),
            wfmt(it.lat_deg),
            wfmt(it.lon_deg),
            wfmt(it.alt_m),
            u8::from(it.autocontinue)
        );
    }
    s
}
