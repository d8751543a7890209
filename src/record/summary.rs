//! The run summary: per vehicle, distance, flight time, tracking error
//! (overall and per mode), battery energy and charge, collisions and
//! mission progress, accumulated from the truth rows and events the
//! recorder sees. Written as `summary.json` (the whole run) and
//! `vehicles.csv` (one row per vehicle; the per-mode figures are in the
//! JSON only).

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::record::events::{EventLine, EventRecord};
use crate::record::truth::{TruthRow, mode_name};
use crate::vehicle::LandedState;

/// The `vehicles.csv` header, in order (the fields of [`VehicleSummary`]).
pub const VEHICLE_COLUMNS: [&str; 19] = [
    "sysid",
    "kind",
    "name",
    "recorded_s",
    "distance_m",
    "flight_time_s",
    "max_tracking_error_m",
    "rms_tracking_error_m",
    "energy_j",
    "collisions",
    "crashed",
    "mission_items",
    "mission_items_reached",
    "mission_complete",
    "truth_rows",
    "shaft_energy_j",
    "battery_used_mah",
    "battery_min_v",
    "battery_soc_end",
];

/// Tracking figures over the truth rows of one mode that had a target.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ModeTracking {
    /// Rows with a target in this mode.
    pub rows: u64,
    /// Largest tracking error, m.
    pub max_m: f64,
    /// Root mean square of the tracking error, m.
    pub rms_m: f64,
    #[serde(skip)]
    sum_sq: f64,
}

/// What one vehicle did over the run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct VehicleSummary {
    /// MAVLink system ID.
    pub sysid: u8,
    /// Kind (`quad`, `plane`, …), from its spawn.
    pub kind: String,
    /// Name, from its spawn.
    pub name: String,
    /// Time between its first and last truth rows, s.
    pub recorded_s: f64,
    /// Path length over the truth rows (chords between samples), m.
    pub distance_m: f64,
    /// Time not on the ground (landed state other than on-ground at the
    /// start of each sample interval), s.
    pub flight_time_s: f64,
    /// Largest tracking error (`truth::TruthRow::tracking_error_m`: the
    /// distance to the active leg, circle or point) over the rows that had
    /// a target, in every mode, m (None if no row had a target).
    pub max_tracking_error_m: Option<f64>,
    /// Root mean square of it over the same rows, m.
    pub rms_tracking_error_m: Option<f64>,
    /// The same figures per mode (the truth CSV's mode names), for the
    /// modes that had a target.
    #[serde(default)]
    pub tracking_by_mode: BTreeMap<String, ModeTracking>,
    /// Energy drawn from the battery, the trapezoidal integral of its
    /// voltage × current over the truth rows, J.
    pub energy_j: f64,
    /// Propulsion shaft energy, the trapezoidal integral of `power_w`, J
    /// (less than `energy_j` by the losses and the avionics).
    #[serde(default)]
    pub shaft_energy_j: f64,
    /// Charge drawn from the battery, the integral of its current, mAh.
    #[serde(default)]
    pub battery_used_mah: f64,
    /// Lowest terminal voltage seen, V (None without a battery).
    #[serde(default)]
    pub battery_min_v: Option<f64>,
    /// State of charge at the last truth row, 0..1 (None without a
    /// battery).
    #[serde(default)]
    pub battery_soc_end: Option<f64>,
    /// Collisions reported.
    pub collisions: u32,
    /// True if it crashed.
    pub crashed: bool,
    /// Items of the last mission uploaded (0 without a mission).
    pub mission_items: u16,
    /// Distinct items of it reached.
    pub mission_items_reached: u16,
    /// True once the mission's last item was done.
    pub mission_complete: bool,
    /// Truth rows seen.
    pub truth_rows: u64,
}

/// The whole run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Last simulated time recorded, s.
    pub duration_s: f64,
    /// Records dropped because the writer fell behind (see
    /// `docs/recording.md`): the summary then misses those samples.
    pub dropped_records: u64,
    /// True if a write failed and recording stopped early.
    pub write_failed: bool,
    /// One entry per vehicle, by system ID.
    pub vehicles: Vec<VehicleSummary>,
}

impl RunSummary {
    /// The `vehicles.csv` text: header and one line per vehicle.
    pub fn vehicles_csv(&self) -> String {
        let mut s = VEHICLE_COLUMNS.join(",");
        s.push('\n');
        let opt = |v: Option<f64>| v.map(|v| format!("{v:.4}")).unwrap_or_default();
        for v in &self.vehicles {
            let _ = writeln!(
                s,
                "{},{},{},{:.6},{:.4},{:.6},{},{},{:.3},{},{},{},{},{},{},{:.3},{:.3},{},{}",
                v.sysid,
                csv_text(&v.kind),
                csv_text(&v.name),
                v.recorded_s,
                v.distance_m,
                v.flight_time_s,
                opt(v.max_tracking_error_m),
                opt(v.rms_tracking_error_m),
                v.energy_j,
                v.collisions,
                u8::from(v.crashed),
                v.mission_items,
                v.mission_items_reached,
                u8::from(v.mission_complete),
                v.truth_rows,
                v.shaft_energy_j,
                v.battery_used_mah,
                v.battery_min_v
                    .map(|x| format!("{x:.3}"))
                    .unwrap_or_default(),
                v.battery_soc_end
                    .map(|x| format!("{x:.5}"))
                    .unwrap_or_default(),
            );
        }
        s
    }
}

/// A CSV field: quoted (quotes doubled) when it holds a comma, a quote or
/// a line break.
fn csv_text(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `v` rounded to `decimals` decimals.
fn round(v: f64, decimals: i32) -> f64 {
    let scale = 10f64.powi(decimals);
    (v * scale).round() / scale
}

/// Running sums of one vehicle.
#[derive(Debug, Default)]
struct Acc {
    out: VehicleSummary,
    first_t_s: Option<f64>,
    /// Time, position, landed state, shaft power, battery power and
    /// current of the previous row.
    last: Option<(f64, [f64; 3], LandedState, f64, f64, f64)>,
    tracked_rows: u64,
    sum_sq_error: f64,
    reached: BTreeSet<u16>,
}

/// Accumulates the summary as rows and events come in.
#[derive(Debug, Default)]
pub struct SummaryBuilder {
    vehicles: BTreeMap<u8, Acc>,
    duration_s: f64,
}

impl SummaryBuilder {
    /// An empty summary.
    pub fn new() -> Self {
        Self::default()
    }

    fn acc(&mut self, sysid: u8) -> &mut Acc {
        self.vehicles.entry(sysid).or_insert_with(|| Acc {
            out: VehicleSummary {
                sysid,
                ..VehicleSummary::default()
            },
            ..Acc::default()
        })
    }

    /// Adds a truth row of vehicle `sysid`. Rows of one vehicle come in time
    /// order; a row not later than the previous one only counts as a sample.
    pub fn truth(&mut self, sysid: u8, row: &TruthRow) {
        self.duration_s = self.duration_s.max(row.time_s);
        let a = self.acc(sysid);
        a.out.truth_rows += 1;
        let t0 = *a.first_t_s.get_or_insert(row.time_s);
        a.out.recorded_s = (row.time_s - t0).max(a.out.recorded_s);
        let battery_w = row
            .battery_power_w()
            .filter(|w| w.is_finite())
            .unwrap_or(0.0);
        let battery_a = row.battery_a.filter(|i| i.is_finite()).unwrap_or(0.0);
        if let Some((t, p, landed, power, bat_w, bat_a)) = a.last {
            let dt = row.time_s - t;
            if dt > 0.0 {
                let d = [
                    row.pos_ned_m[0] - p[0],
                    row.pos_ned_m[1] - p[1],
                    row.pos_ned_m[2] - p[2],
                ];
                a.out.distance_m += (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if landed != LandedState::OnGround {
                    a.out.flight_time_s += dt;
                }
                a.out.shaft_energy_j += 0.5 * (power + row.power_w) * dt;
                a.out.energy_j += 0.5 * (bat_w + battery_w) * dt;
                a.out.battery_used_mah += 0.5 * (bat_a + battery_a) * dt / 3.6;
            }
        }
        if let Some(v) = row.battery_v.filter(|v| v.is_finite()) {
            a.out.battery_min_v = Some(a.out.battery_min_v.map_or(v, |m| m.min(v)));
        }
        if let Some(soc) = row.battery_soc.filter(|s| s.is_finite()) {
            a.out.battery_soc_end = Some(soc);
        }
        if let Some(e) = row.tracking_error_m().filter(|e| e.is_finite()) {
            a.tracked_rows += 1;
            a.sum_sq_error += e * e;
            a.out.max_tracking_error_m = Some(a.out.max_tracking_error_m.map_or(e, |m| m.max(e)));
            a.out.rms_tracking_error_m = Some((a.sum_sq_error / a.tracked_rows as f64).sqrt());
            let m = match a.out.tracking_by_mode.get_mut(mode_name(row.mode)) {
                Some(m) => m,
                None => a
                    .out
                    .tracking_by_mode
                    .entry(mode_name(row.mode).to_string())
                    .or_default(),
            };
            m.rows += 1;
            m.sum_sq += e * e;
            m.max_m = m.max_m.max(e);
            m.rms_m = (m.sum_sq / m.rows as f64).sqrt();
        }
        a.last = Some((
            row.time_s,
            row.pos_ned_m,
            row.landed,
            row.power_w,
            battery_w,
            battery_a,
        ));
    }

    /// Adds an event.
    pub fn event(&mut self, line: &EventLine) {
        self.duration_s = self.duration_s.max(line.t_s);
        let a = self.acc(line.sysid);
        match &line.event {
            EventRecord::Spawn { kind, name } => {
                a.out.kind.clone_from(kind);
                a.out.name.clone_from(name);
            }
            EventRecord::MissionUploaded { items, .. } => {
                a.out.mission_items = *items;
                a.out.mission_items_reached = 0;
                a.out.mission_complete = false;
                a.reached.clear();
            }
            EventRecord::MissionItemReached { seq } => {
                a.reached.insert(*seq);
                a.out.mission_items_reached = u16::try_from(a.reached.len()).unwrap_or(u16::MAX);
            }
            EventRecord::MissionComplete => a.out.mission_complete = true,
            EventRecord::Collision { .. } => a.out.collisions += 1,
            EventRecord::Crash { .. } => a.out.crashed = true,
            _ => {}
        }
    }

    /// The summary so far, rounded as `vehicles.csv` writes it (times to
    /// 1 µs, lengths to 0.1 mm, energy to 1 mJ), so that `summary.json`
    /// reads back to the same values and shows `11.9`, not
    /// `11.899999999999999`.
    pub fn summary(&self, dropped_records: u64, write_failed: bool) -> RunSummary {
        let vehicles = self
            .vehicles
            .values()
            .map(|a| {
                let v = &a.out;
                VehicleSummary {
                    recorded_s: round(v.recorded_s, 6),
                    distance_m: round(v.distance_m, 4),
                    flight_time_s: round(v.flight_time_s, 6),
                    max_tracking_error_m: v.max_tracking_error_m.map(|e| round(e, 4)),
                    rms_tracking_error_m: v.rms_tracking_error_m.map(|e| round(e, 4)),
                    energy_j: round(v.energy_j, 3),
                    shaft_energy_j: round(v.shaft_energy_j, 3),
                    battery_used_mah: round(v.battery_used_mah, 3),
                    battery_min_v: v.battery_min_v.map(|x| round(x, 3)),
                    battery_soc_end: v.battery_soc_end.map(|x| round(x, 5)),
                    tracking_by_mode: v
                        .tracking_by_mode
                        .iter()
                        .map(|(k, m)| {
                            (
                                k.clone(),
                                ModeTracking {
                                    rows: m.rows,
                                    max_m: round(m.max_m, 4),
                                    rms_m: round(m.rms_m, 4),
                                    sum_sq: 0.0,
                                },
                            )
                        })
                        .collect(),
                    ..v.clone()
                }
            })
            .collect();
        RunSummary {
            duration_s: round(self.duration_s, 6),
            dropped_records,
            write_failed,
            vehicles,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::FlightMode;

    fn row(t: f64, n: f64, landed: LandedState, target: Option<[f64; 3]>) -> TruthRow {
        TruthRow {
            time_s: t,
            pos_ned_m: [n, 0.0, -5.0],
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_msl_m: 5.0,
            vel_ned_mps: [1.0, 0.0, 0.0],
            attitude_wxyz: [1.0, 0.0, 0.0, 0.0],
            rates_frd_radps: [0.0; 3],
            airspeed_mps: None,
            alpha_rad: None,
            beta_rad: None,
            actuators: [None; 8],
            target: target.map(crate::record::truth::tests::point),
            mode: FlightMode::Guided,
            armed: true,
            landed,
            wind_ned_mps: [0.0; 3],
            power_w: 100.0,
            battery_v: Some(20.0),
            battery_a: Some(6.0 + t),
            battery_soc: Some(1.0 - 0.01 * t),
            local_ned_m: [n, 0.0, -5.0],
        }
    }

    #[test]
    fn distance_flight_time_energy_and_tracking_error_add_up() {
        let mut b = SummaryBuilder::new();
        b.event(&EventLine {
            t_s: 0.0,
            sysid: 2,
            event: EventRecord::Spawn {
                kind: "quad".into(),
                name: "q, one".into(),
            },
        });
        b.truth(2, &row(0.0, 0.0, LandedState::OnGround, None));
        b.truth(
            2,
            &row(1.0, 3.0, LandedState::InAir, Some([3.0, 0.0, -1.0])),
        );
        b.truth(
            2,
            &row(2.0, 7.0, LandedState::InAir, Some([7.0, 0.0, -8.0])),
        );
        let s = b.summary(0, false);
        let v = &s.vehicles[0];
        assert_eq!(v.sysid, 2);
        assert!((v.distance_m - 7.0).abs() < 1e-12);
        assert!(
            (v.flight_time_s - 1.0).abs() < 1e-12,
            "the first second on the ground"
        );
        assert!((v.shaft_energy_j - 200.0).abs() < 1e-9);
        // Battery: 20 V × (6 + t) A over 0..2 s: 20 × (12 + 2) J.
        assert!((v.energy_j - 280.0).abs() < 1e-9, "{}", v.energy_j);
        assert!((v.battery_used_mah - 14.0 / 3.6).abs() < 1e-3);
        assert_eq!(v.battery_min_v, Some(20.0));
        assert_eq!(v.battery_soc_end, Some(0.98));
        assert_eq!(v.max_tracking_error_m, Some(4.0));
        let guided = &v.tracking_by_mode["guided"];
        assert_eq!((guided.rows, guided.max_m), (2, 4.0));
        let rms = ((16.0f64 + 9.0) / 2.0).sqrt();
        // Rounded to 0.1 mm in the summary.
        assert!((v.rms_tracking_error_m.unwrap() - rms).abs() < 0.5e-4);
        assert_eq!(s.duration_s, 2.0);
        let csv = s.vehicles_csv();
        assert!(csv.starts_with(&VEHICLE_COLUMNS.join(",")));
        assert!(csv.contains(",\"q, one\","), "{csv}");
    }

    #[test]
    fn mission_completion_counts_distinct_items() {
        let mut b = SummaryBuilder::new();
        let ev = |event| EventLine {
            t_s: 1.0,
            sysid: 1,
            event,
        };
        b.event(&ev(EventRecord::MissionUploaded {
            items: 3,
            waypoints_ned_m: vec![],
        }));
        for seq in [0, 1, 1, 2] {
            b.event(&ev(EventRecord::MissionItemReached { seq }));
        }
        b.event(&ev(EventRecord::MissionComplete));
        b.event(&ev(EventRecord::Collision { other_sysid: None }));
        let v = &b.summary(0, false).vehicles[0];
        assert_eq!((v.mission_items, v.mission_items_reached), (3, 3));
        assert!(v.mission_complete);
        assert_eq!(v.collisions, 1);
    }
}
