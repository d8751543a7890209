//! Mission files: QGroundControl `.plan` JSON and QGC WPL 110 text
//! (`.waypoints`, Mission Planner and MAVProxy), read and written, and their
//! conversion to the vehicle's [`MissionItem`] lists.
//!
//! The file model, [`MissionPlan`], keeps degrees and metres as `f64` the
//! way the files do, so reading and writing a file written by this module
//! gives the same bytes. Conversion to [`MissionItem`] rounds latitude and
//! longitude to degE7 and params to `f32`, as the MAVLink protocol does.
//!
//! Formats (see `shared/mavlink-client-requirements.md` §7.5):
//! * `.plan`: `fileType` "Plan", `version` 1, `mission` (version 2) with
//!   `SimpleItem`s whose `params` hold `[p1, p2, p3, p4, lat, lon, alt]`
//!   (`null` is NaN), mandatory `geoFence` (polygons → items 5001/5002,
//!   circles → 5003/5004) and `rallyPoints` (→ 5100). DO_JUMP p1 holds the
//!   target's `doJumpId` (1-based item number) in the file, the target seq
//!   on the vehicle. Written like QGroundControl: keys sorted, four-space
//!   indentation, integral numbers without a fraction.
//! * WPL: header `QGC WPL 110`, then 12 TAB-separated fields per line, LF,
//!   latitude and longitude in degrees, written with 8 decimals. Under
//!   ArduPilot (`firmwareType` 3) row 0 is home; a file whose row 0 is
//!   `0 1 0 16 0 0 0 0 lat lon alt 1` is read as having a home row.

mod plan;
mod wpl;

pub use plan::{parse_plan, write_plan};
pub use wpl::{parse_wpl, write_wpl};

use std::path::Path;

use crate::config::ConfigError;
use crate::env::geodesy::GeoPoint;
use crate::link::mission_items::{self, DecodeError, WireItem, cmd, frame};
use crate::vehicle::mission::{MissionItem, MissionType};

/// MAV_AUTOPILOT_PX4.
pub const FIRMWARE_PX4: u8 = 12;
/// MAV_AUTOPILOT_ARDUPILOTMEGA.
pub const FIRMWARE_ARDUPILOT: u8 = 3;

/// The mission, fence and rally lists of a plan as the vehicle stores them.
pub type VehicleLists = [(MissionType, Vec<MissionItem>); 3];

/// An item of a plan the vehicle refuses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{kind:?} item {index}: {error}")]
pub struct RefusedItem {
    /// Its list.
    pub kind: MissionType,
    /// Its index in the list the vehicle stores (home included).
    pub index: usize,
    /// Why.
    pub error: DecodeError,
}

/// One item of a mission file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FileItem {
    /// MAV_CMD.
    pub command: u16,
    /// MAV_FRAME.
    pub frame: u8,
    /// Params 1–4 (NaN: unset, `null` in a plan). For DO_JUMP, p1 is the
    /// target's vehicle seq.
    pub params: [f64; 4],
    /// Latitude, degrees (x).
    pub lat_deg: f64,
    /// Longitude, degrees (y).
    pub lon_deg: f64,
    /// Altitude, m, in the meaning of `frame` (z).
    pub alt_m: f64,
    /// Continue with the next item when done.
    pub autocontinue: bool,
}

impl FileItem {
    fn is_nav_position(&self) -> bool {
        mission_items::has_position(self.command) && !matches!(self.command, 5001..=5004 | 5100)
    }
}

/// A mission file's content: the plan without its home item, the fence and
/// the rally points.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionPlan {
    /// MAV_AUTOPILOT the plan is for (12 PX4, 3 ArduPilot).
    pub firmware_type: u8,
    /// MAV_TYPE the plan is for (2 quadrotor, 1 fixed wing, 10 rover, 11 boat).
    pub vehicle_type: u8,
    /// Cruise speed of fixed wings and ground vehicles, m/s (QGC default 15).
    pub cruise_speed_mps: f64,
    /// Hover (cruise) speed of multirotors, m/s (QGC default 5).
    pub hover_speed_mps: f64,
    /// The planned home position (altitude AMSL).
    pub home: GeoPoint,
    /// The mission items, home not included.
    pub mission: Vec<FileItem>,
    /// Fence items (5001–5004).
    pub fence: Vec<FileItem>,
    /// Rally items (5100).
    pub rally: Vec<FileItem>,
}

/// The file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// QGroundControl `.plan` JSON.
    Plan,
    /// QGC WPL 110 text.
    Wpl,
}

impl Format {
    /// The format of a path by extension: `.plan`, or `.waypoints` /
    /// `.wpl` / `.txt` / `.mission`.
    pub fn of(path: &Path) -> Option<Self> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "plan" => Some(Self::Plan),
            "waypoints" | "wpl" | "txt" | "mission" => Some(Self::Wpl),
            _ => None,
        }
    }
}

fn err(file: &Path, key: impl Into<String>, msg: impl Into<String>) -> ConfigError {
    ConfigError::invalid(file, key, msg)
}

/// Loads a mission file, the format chosen by extension.
///
/// # Errors
/// [`ConfigError`] naming the file and the key (or line) that is wrong.
pub fn load(file: &Path) -> Result<MissionPlan, ConfigError> {
    // The name is checked before anything is read; the read itself takes
    // only a regular file of at most `config::MAX_FILE_BYTES`.
    let format = Format::of(file)
        .ok_or_else(|| err(file, "(file name)", "expected a .plan or .waypoints file"))?;
    let text = crate::config::read_file(file)?;
    match format {
        Format::Plan => parse_plan(file, &text),
        Format::Wpl => parse_wpl(file, &text),
    }
}

/// Writes a mission file, the format chosen by extension.
///
/// # Errors
/// [`ConfigError::Read`] (an I/O error) naming the file, or an unknown
/// extension.
pub fn save(plan: &MissionPlan, file: &Path) -> Result<(), ConfigError> {
    let text = match Format::of(file) {
        Some(Format::Plan) => write_plan(plan),
        Some(Format::Wpl) => write_wpl(plan),
        None => {
            return Err(err(
                file,
                "(file name)",
                "expected a .plan or .waypoints file",
            ));
        }
    };
    std::fs::write(file, text).map_err(|source| ConfigError::Read {
        file: file.to_path_buf(),
        source,
    })
}

// ---------------------------------------------------------------- items

fn deg_e7(v: f64) -> i32 {
    if v.is_finite() {
        (v * 1e7).round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
    } else {
        0
    }
}

fn to_item(seq: usize, f: &FileItem) -> WireItem {
    let global = mission_items::is_global_frame(f.frame);
    let (x, y) = if global {
        (deg_e7(f.lat_deg), deg_e7(f.lon_deg))
    } else {
        (f.lat_deg.round() as i32, f.lon_deg.round() as i32)
    };
    WireItem {
        seq: seq as u16,
        frame: f.frame,
        command: f.command,
        current: seq == 0,
        autocontinue: f.autocontinue,
        params: f.params.map(|p| p as f32),
        x,
        y,
        z: f.alt_m as f32,
    }
}

impl MissionPlan {
    /// The mission list on the wire: with a home item at seq 0 when
    /// `home_item` (ArduPilot), DO_JUMP targets shifted to match.
    pub fn mission_items(&self, home_item: bool) -> Vec<WireItem> {
        let file_offset = f64::from(u16::from(self.firmware_type == FIRMWARE_ARDUPILOT));
        let offset = usize::from(home_item);
        let mut out = Vec::with_capacity(self.mission.len() + offset);
        if home_item {
            out.push(to_item(
                0,
                &FileItem {
                    command: cmd::NAV_WAYPOINT,
                    frame: frame::GLOBAL,
                    params: [0.0; 4],
                    lat_deg: self.home.lat_deg,
                    lon_deg: self.home.lon_deg,
                    alt_m: self.home.alt_msl_m,
                    autocontinue: true,
                },
            ));
        }
        for (i, f) in self.mission.iter().enumerate() {
            let mut f = *f;
            if f.command == cmd::DO_JUMP && f.params[0].is_finite() {
                f.params[0] = f.params[0] - file_offset + offset as f64;
            }
            out.push(to_item(i + offset, &f));
        }
        out
    }

    /// The fence list on the wire.
    pub fn fence_items(&self) -> Vec<WireItem> {
        self.fence
            .iter()
            .enumerate()
            .map(|(i, f)| to_item(i, f))
            .collect()
    }

    /// The rally list on the wire.
    pub fn rally_items(&self) -> Vec<WireItem> {
        self.rally
            .iter()
            .enumerate()
            .map(|(i, f)| to_item(i, f))
            .collect()
    }

    /// The three lists for a vehicle (with a home item when `home_item`),
    /// decoded by the link's decoder exactly as an upload would be.
    ///
    /// # Errors
    /// The first item the vehicle refuses.
    pub fn vehicle_lists(&self, home_item: bool) -> Result<VehicleLists, RefusedItem> {
        let decode = |kind: MissionType, items: Vec<WireItem>| {
            mission_items::decode_list(&items)
                .map(|v| (kind, v))
                .map_err(|(index, error)| RefusedItem { kind, index, error })
        };
        Ok([
            decode(MissionType::Mission, self.mission_items(home_item))?,
            decode(MissionType::Fence, self.fence_items())?,
            decode(MissionType::Rally, self.rally_items())?,
        ])
    }
}
