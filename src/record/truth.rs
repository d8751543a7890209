//! The ground-truth log: one CSV per vehicle with the simulated state as the
//! physics has it (not as the autopilot reports it), at the recording's
//! truth rate. The columns are [`TRUTH_COLUMNS`], documented one by one in
//! `docs/recording.md`; every name carries its unit.
//!
//! Numbers are written with a fixed number of decimals per column (see
//! `docs/recording.md`), so one input gives the same bytes on every run; a
//! value that is absent (airspeed of a rover, no active target, an unused
//! actuator) is an empty field.

use std::fmt::Write as _;

use crate::math::{UnitQuaternion, Vector3};
use crate::vehicle::{ActiveTarget, FlightMode, LandedState};

/// Actuator columns per row (`act0_norm` … `act7_norm`). Which actuator each
/// holds depends on the kind; see [`TruthRow::actuators`].
pub const ACTUATOR_COLUMNS: usize = 8;

/// The truth CSV header, in order. `docs/recording.md` lists the same names
/// (checked by `tests/protocol/record/`).
pub const TRUTH_COLUMNS: [&str; 54] = [
    "time_s",
    "pos_n_m",
    "pos_e_m",
    "pos_d_m",
    "lat_deg",
    "lon_deg",
    "alt_msl_m",
    "vel_n_mps",
    "vel_e_mps",
    "vel_d_mps",
    "q_w",
    "q_x",
    "q_y",
    "q_z",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
    "p_radps",
    "q_radps",
    "r_radps",
    "airspeed_mps",
    "alpha_deg",
    "beta_deg",
    "act0_norm",
    "act1_norm",
    "act2_norm",
    "act3_norm",
    "act4_norm",
    "act5_norm",
    "act6_norm",
    "act7_norm",
    "target_n_m",
    "target_e_m",
    "target_d_m",
    "mode",
    "armed",
    "landed",
    "wind_n_mps",
    "wind_e_mps",
    "wind_d_mps",
    "power_w",
    "speed_mps",
    "tracking_error_m",
    "target_dist_m",
    "cross_track_m",
    "along_track_m",
    "mission_seq",
    "battery_v",
    "battery_a",
    "battery_soc",
    "battery_power_w",
    "local_n_m",
    "local_e_m",
    "local_d_m",
];

/// One vehicle's state at one instant, as the runner fills it from the
/// agent (`Agent::pos_ned_m`, `vel_ned_mps`, `attitude`, `rates_frd_radps`,
/// `airspeed_mps`, `throttle`, `active_target`, `mode`, `armed`,
/// `landed_state`, `power_w`, `battery`) and the environment (geodesy,
/// wind).
#[derive(Debug, Clone, PartialEq)]
pub struct TruthRow {
    /// Simulated time, s.
    pub time_s: f64,
    /// Position, NED from the scenario origin, m.
    pub pos_ned_m: [f64; 3],
    /// Latitude, WGS84, degrees.
    pub lat_deg: f64,
    /// Longitude, WGS84, degrees.
    pub lon_deg: f64,
    /// Altitude above mean sea level, m.
    pub alt_msl_m: f64,
    /// Velocity, NED, m/s.
    pub vel_ned_mps: [f64; 3],
    /// Attitude body (FRD) → NED as a quaternion `[w, x, y, z]`; the Euler
    /// columns (ZYX: yaw, then pitch, then roll) are derived from it.
    pub attitude_wxyz: [f64; 4],
    /// Body rates p, q, r (FRD), rad/s.
    pub rates_frd_radps: [f64; 3],
    /// True airspeed, m/s; None for ground and surface vehicles.
    pub airspeed_mps: Option<f64>,
    /// Angle of attack, rad (written in degrees); None for non-aircraft.
    pub alpha_rad: Option<f64>,
    /// Sideslip angle, rad (written in degrees); None for non-aircraft.
    pub beta_rad: Option<f64>,
    /// Actuator commands, normalised. Multirotor: rotor i's speed over its
    /// maximum, 0..1, one per rotor. Fixed wing: aileron, elevator, rudder
    /// (−1..1), throttle (0..1). Rover: steering (−1..1), throttle
    /// (−1..1). Boat: rudder (−1..1), throttle (−1..1). Unused: None.
    pub actuators: [Option<f64>; ACTUATOR_COLUMNS],
    /// The active reference (`Agent::active_target`): a point, maybe the
    /// end of a leg or the centre of a circle; None when the mode holds
    /// none (disarmed, manual modes, velocity or attitude setpoints).
    pub target: Option<ActiveTarget>,
    /// Flight mode.
    pub mode: FlightMode,
    /// Armed.
    pub armed: bool,
    /// Landed state.
    pub landed: LandedState,
    /// Wind the vehicle feels, NED, m/s (zeros without wind).
    pub wind_ned_mps: [f64; 3],
    /// Shaft power the propulsion draws, W (0 where not modelled).
    pub power_w: f64,
    /// The battery's terminal voltage, V (the truth); None without one.
    pub battery_v: Option<f64>,
    /// The current drawn from it, A.
    pub battery_a: Option<f64>,
    /// Its state of charge, 0..1.
    pub battery_soc: Option<f64>,
    /// Position in the vehicle's own local frame, NED m from its local
    /// origin (`Agent::local_pos_ned_m`: where it first had a position, or
    /// the scenario origin with a fleet frame).
    pub local_ned_m: [f64; 3],
}

impl TruthRow {
    /// Ground speed, m/s (norm of the velocity).
    pub fn speed_mps(&self) -> f64 {
        norm(self.vel_ned_mps)
    }

    fn pos(&self) -> Vector3 {
        Vector3::from(self.pos_ned_m)
    }

    /// The target point, NED m; None without a target.
    pub fn target_ned_m(&self) -> Option<[f64; 3]> {
        self.target.map(|t| t.pos_ned_m.into())
    }

    /// The tracking error, m ([`ActiveTarget::error_m`]: the distance to
    /// the leg on a leg, from the circle on a circle, to the point
    /// otherwise); None without a target.
    pub fn tracking_error_m(&self) -> Option<f64> {
        Some(self.target?.error_m(self.pos()))
    }

    /// Distance to the target point, m (horizontal only when landing and
    /// for ground vehicles, vertical only in altitude hold).
    pub fn target_dist_m(&self) -> Option<f64> {
        Some(self.target?.distance_m(self.pos()))
    }

    /// Cross-track and along-track distances to the active leg, m.
    pub fn leg_track_m(&self) -> Option<(f64, f64)> {
        self.target?.leg_track_m(self.pos())
    }

    /// Electrical power drawn from the battery, W (voltage × current).
    pub fn battery_power_w(&self) -> Option<f64> {
        Some(self.battery_v? * self.battery_a?)
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The CSV name of a mode (`pos_hold`, `return_to_launch`, …).
pub fn mode_name(mode: FlightMode) -> &'static str {
    match mode {
        FlightMode::Manual => "manual",
        FlightMode::Stabilized => "stabilized",
        FlightMode::AltHold => "alt_hold",
        FlightMode::PosHold => "pos_hold",
        FlightMode::Guided => "guided",
        FlightMode::Mission => "mission",
        FlightMode::Takeoff => "takeoff",
        FlightMode::Land => "land",
        FlightMode::ReturnToLaunch => "return_to_launch",
        FlightMode::Hold => "hold",
        FlightMode::Orbit => "orbit",
        FlightMode::Follow => "follow",
    }
}

/// The CSV name of a landed state (`on_ground`, `in_air`, `takeoff`,
/// `landing`).
pub fn landed_name(landed: LandedState) -> &'static str {
    match landed {
        LandedState::OnGround => "on_ground",
        LandedState::InAir => "in_air",
        LandedState::Takeoff => "takeoff",
        LandedState::Landing => "landing",
    }
}

/// The header line, with its newline.
pub fn header() -> String {
    let mut s = TRUTH_COLUMNS.join(",");
    s.push('\n');
    s
}

/// Appends `v` with `decimals` decimals; nothing for a non-finite value;
/// `-0.000` is written `0.000` so the sign of a rounded zero never differs
/// between runs.
fn num(out: &mut String, v: f64, decimals: usize) {
    if v.is_finite() {
        let start = out.len();
        let _ = write!(out, "{v:.decimals$}");
        if out[start..].starts_with('-') && out[start + 1..].bytes().all(|b| b == b'0' || b == b'.')
        {
            out.remove(start);
        }
    }
}

fn opt(out: &mut String, v: Option<f64>, decimals: usize) {
    if let Some(v) = v {
        num(out, v, decimals);
    }
}

/// Appends `row` as one CSV line (with its newline) to `out`.
pub fn format_row(row: &TruthRow, out: &mut String) {
    format_motion(row, out);
    format_air_and_target(row, out);
    format_state(row, out);
    format_battery_and_local(row, out);
    out.push('\n');
}

/// A field separator.
#[inline]
fn sep(out: &mut String) {
    out.push(',');
}

/// The time, position (NED, geodetic), velocity, attitude (quaternion and
/// Euler angles) and body rates: the columns from `time_s` to `rates_frd`.
#[inline]
fn format_motion(row: &TruthRow, out: &mut String) {
    num(out, row.time_s, 6);
    for v in row.pos_ned_m {
        sep(out);
        num(out, v, 4);
    }
    sep(out);
    num(out, row.lat_deg, 9);
    sep(out);
    num(out, row.lon_deg, 9);
    sep(out);
    num(out, row.alt_msl_m, 4);
    for v in row.vel_ned_mps {
        sep(out);
        num(out, v, 4);
    }
    let [w, x, y, z] = row.attitude_wxyz;
    for v in [w, x, y, z] {
        sep(out);
        num(out, v, 7);
    }
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let (roll, pitch, yaw) = q.euler_angles();
    for v in [roll, pitch, yaw] {
        sep(out);
        num(out, v.to_degrees(), 4);
    }
    for v in row.rates_frd_radps {
        sep(out);
        num(out, v, 5);
    }
}

/// The air data (airspeed, angles of attack and sideslip), the actuators
/// and the target position.
#[inline]
fn format_air_and_target(row: &TruthRow, out: &mut String) {
    sep(out);
    opt(out, row.airspeed_mps, 4);
    sep(out);
    opt(out, row.alpha_rad.map(f64::to_degrees), 4);
    sep(out);
    opt(out, row.beta_rad.map(f64::to_degrees), 4);
    for a in row.actuators {
        sep(out);
        opt(out, a, 5);
    }
    let target = row.target_ned_m();
    for i in 0..3 {
        sep(out);
        opt(out, target.map(|t| t[i]), 4);
    }
}

/// The mode, armed and landed state, wind, power, speed, the tracking of
/// the target (error, distance, leg track) and the mission item.
#[inline]
fn format_state(row: &TruthRow, out: &mut String) {
    sep(out);
    out.push_str(mode_name(row.mode));
    sep(out);
    out.push(if row.armed { '1' } else { '0' });
    sep(out);
    out.push_str(landed_name(row.landed));
    for v in row.wind_ned_mps {
        sep(out);
        num(out, v, 4);
    }
    sep(out);
    num(out, row.power_w, 3);
    sep(out);
    num(out, row.speed_mps(), 4);
    sep(out);
    opt(out, row.tracking_error_m(), 4);
    sep(out);
    opt(out, row.target_dist_m(), 4);
    let track = row.leg_track_m();
    sep(out);
    opt(out, track.map(|t| t.0), 4);
    sep(out);
    opt(out, track.map(|t| t.1), 4);
    sep(out);
    if let Some(seq) = row.target.and_then(|t| t.mission_seq) {
        let _ = write!(out, "{seq}");
    }
}

/// The battery (voltage, current, state of charge, power) and the local
/// position.
#[inline]
fn format_battery_and_local(row: &TruthRow, out: &mut String) {
    sep(out);
    opt(out, row.battery_v, 3);
    sep(out);
    opt(out, row.battery_a, 3);
    sep(out);
    opt(out, row.battery_soc, 5);
    sep(out);
    opt(out, row.battery_power_w(), 3);
    for v in row.local_ned_m {
        sep(out);
        num(out, v, 4);
    }
}

/// A truth CSV read back: its header and its whole lines (a last line
/// without its newline, cut short by a kill, is left out).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TruthTable {
    /// Column names, from the header.
    pub columns: Vec<String>,
    /// Each line's fields, as text.
    pub rows: Vec<Vec<String>>,
}

impl TruthTable {
    /// Parses CSV text with a header line.
    ///
    /// # Errors
    /// A line whose field count differs from the header's: (1-based line
    /// number, what was found).
    pub fn parse(text: &str) -> Result<Self, (usize, String)> {
        let whole = match text.rfind('\n') {
            Some(i) => &text[..=i],
            None => "",
        };
        let mut lines = whole.lines();
        let Some(head) = lines.next() else {
            return Ok(Self::default());
        };
        let columns: Vec<String> = head.split(',').map(str::to_string).collect();
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let fields: Vec<String> = line.split(',').map(str::to_string).collect();
            if fields.len() != columns.len() {
                return Err((
                    i + 2,
                    format!("{} fields, expected {}", fields.len(), columns.len()),
                ));
            }
            rows.push(fields);
        }
        Ok(Self { columns, rows })
    }

    /// Index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// Column `name` as numbers, one per row (None where empty or not a
    /// number, or when there is no such column).
    pub fn numbers(&self, name: &str) -> Vec<Option<f64>> {
        match self.column(name) {
            Some(c) => self.rows.iter().map(|r| r[c].parse().ok()).collect(),
            None => vec![None; self.rows.len()],
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn sample(time_s: f64) -> TruthRow {
        TruthRow {
            time_s,
            pos_ned_m: [1.0, 2.0, -10.0],
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_msl_m: 498.0,
            vel_ned_mps: [3.0, 4.0, -0.0],
            attitude_wxyz: [1.0, 0.0, 0.0, 0.0],
            rates_frd_radps: [0.0, 0.0, 0.1],
            airspeed_mps: None,
            alpha_rad: None,
            beta_rad: None,
            actuators: [
                Some(0.5),
                Some(0.5),
                Some(0.5),
                Some(0.5),
                None,
                None,
                None,
                None,
            ],
            target: Some(point([1.0, 2.0, -12.0])),
            mode: FlightMode::PosHold,
            armed: true,
            landed: LandedState::InAir,
            wind_ned_mps: [0.0; 3],
            power_w: 123.4567,
            battery_v: Some(15.2),
            battery_a: Some(10.0),
            battery_soc: Some(0.9),
            local_ned_m: [1.0, -3.0, -10.0],
        }
    }

    pub(crate) fn point(p: [f64; 3]) -> ActiveTarget {
        ActiveTarget {
            pos_ned_m: Vector3::from(p),
            leg_from_ned_m: None,
            mission_seq: None,
            radius_m: None,
            horizontal_only: false,
            vertical_only: false,
        }
    }

    #[test]
    fn a_row_has_one_field_per_column_and_reads_back() {
        let mut text = header();
        format_row(&sample(0.02), &mut text);
        let t = TruthTable::parse(&text).unwrap();
        assert_eq!(t.columns, TRUTH_COLUMNS);
        assert_eq!(t.rows.len(), 1);
        assert_eq!(t.numbers("pos_d_m"), vec![Some(-10.0)]);
        assert_eq!(t.numbers("speed_mps"), vec![Some(5.0)]);
        assert_eq!(t.numbers("tracking_error_m"), vec![Some(2.0)]);
        assert_eq!(t.numbers("airspeed_mps"), vec![None]);
        let row = &t.rows[0];
        assert_eq!(row[t.column("mode").unwrap()], "pos_hold");
        assert_eq!(row[t.column("landed").unwrap()], "in_air");
        assert_eq!(row[t.column("vel_d_mps").unwrap()], "0.0000", "no -0");
        assert_eq!(row[t.column("act4_norm").unwrap()], "");
        assert_eq!(t.numbers("battery_power_w"), vec![Some(152.0)]);
        assert_eq!(row[t.column("cross_track_m").unwrap()], "", "no leg");
    }

    #[test]
    fn without_a_target_the_target_columns_are_empty_not_zero() {
        let mut r = sample(0.0);
        r.target = None;
        let mut text = header();
        format_row(&r, &mut text);
        let t = TruthTable::parse(&text).unwrap();
        for c in [
            "target_n_m",
            "target_e_m",
            "target_d_m",
            "tracking_error_m",
            "target_dist_m",
            "cross_track_m",
            "along_track_m",
            "mission_seq",
        ] {
            assert_eq!(t.rows[0][t.column(c).unwrap()], "", "{c}");
        }
        assert_eq!(t.rows[0][t.column("mode").unwrap()], "pos_hold");
    }

    #[test]
    fn on_a_leg_the_error_is_the_cross_track_distance() {
        let mut r = sample(0.0);
        // Leg from (0, 0) to (100, 0) at 10 m; the vehicle 3 m east of it,
        // 40 m along.
        r.pos_ned_m = [40.0, 3.0, -10.0];
        r.target = Some(ActiveTarget {
            leg_from_ned_m: Some(Vector3::new(0.0, 0.0, -10.0)),
            mission_seq: Some(2),
            ..point([100.0, 0.0, -10.0])
        });
        let mut text = header();
        format_row(&r, &mut text);
        let t = TruthTable::parse(&text).unwrap();
        let n = |c: &str| t.numbers(c)[0].unwrap();
        assert!((n("tracking_error_m") - 3.0).abs() < 1e-9);
        assert!((n("cross_track_m") - 3.0).abs() < 1e-9);
        assert!((n("along_track_m") - 40.0).abs() < 1e-9);
        assert!((n("target_dist_m") - (60.0f64.hypot(3.0))).abs() < 1e-4);
        assert_eq!(n("mission_seq"), 2.0);
        // On a circle: the distance from it.
        r.target = Some(ActiveTarget {
            radius_m: Some(80.0),
            ..point([0.0, 0.0, -10.0])
        });
        r.pos_ned_m = [0.0, 90.0, -10.0];
        assert!((r.tracking_error_m().unwrap() - 10.0).abs() < 1e-9);
    }

    #[test]
    fn euler_columns_come_from_the_quaternion_in_degrees() {
        let mut r = sample(0.0);
        let q = UnitQuaternion::from_euler_angles(0.1, -0.2, 1.5);
        r.attitude_wxyz = [q.w, q.i, q.j, q.k];
        let mut text = header();
        format_row(&r, &mut text);
        let t = TruthTable::parse(&text).unwrap();
        let deg = |c: &str| t.numbers(c)[0].unwrap();
        assert!((deg("roll_deg") - 0.1f64.to_degrees()).abs() < 1e-3);
        assert!((deg("pitch_deg") + 0.2f64.to_degrees()).abs() < 1e-3);
        assert!((deg("yaw_deg") - 1.5f64.to_degrees()).abs() < 1e-3);
    }

    #[test]
    fn a_cut_last_line_is_left_out() {
        let mut text = header();
        format_row(&sample(0.0), &mut text);
        format_row(&sample(0.02), &mut text);
        for cut in 0..text.len() {
            let t = TruthTable::parse(&text[..cut]).unwrap();
            let whole_lines = text[..cut].matches('\n').count();
            assert_eq!(t.rows.len(), whole_lines.saturating_sub(1), "cut at {cut}");
        }
    }
}
