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

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{Map, Value, json};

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

// ---------------------------------------------------------------- .plan

fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Null => Some(f64::NAN),
        Value::Number(n) => n.as_f64(),
        _ => None,
    }
}

fn get<'a>(file: &Path, obj: &'a Value, path: &str, key: &str) -> Result<&'a Value, ConfigError> {
    obj.get(key)
        .ok_or_else(|| err(file, format!("{path}{key}"), "missing"))
}

fn get_f64(file: &Path, obj: &Value, path: &str, key: &str) -> Result<f64, ConfigError> {
    get(file, obj, path, key)?
        .as_f64()
        .ok_or_else(|| err(file, format!("{path}{key}"), "expected a number"))
}

fn get_u(file: &Path, obj: &Value, path: &str, key: &str, max: u64) -> Result<u64, ConfigError> {
    get(file, obj, path, key)?
        .as_u64()
        .filter(|v| *v <= max)
        .ok_or_else(|| {
            err(
                file,
                format!("{path}{key}"),
                format!("expected a whole number 0..={max}"),
            )
        })
}

fn get_array<'a>(
    file: &Path,
    obj: &'a Value,
    path: &str,
    key: &str,
) -> Result<&'a Vec<Value>, ConfigError> {
    get(file, obj, path, key)?
        .as_array()
        .ok_or_else(|| err(file, format!("{path}{key}"), "expected a list"))
}

fn expect_version(file: &Path, obj: &Value, path: &str, want: u64) -> Result<(), ConfigError> {
    let v = get_u(file, obj, path, "version", u64::MAX)?;
    if v != want {
        return Err(err(
            file,
            format!("{path}version"),
            format!("expected {want}, got {v}"),
        ));
    }
    Ok(())
}

fn latlon(file: &Path, v: &Value, key: &str, n: usize) -> Result<Vec<f64>, ConfigError> {
    let a = v
        .as_array()
        .filter(|a| a.len() == n)
        .ok_or_else(|| err(file, key, format!("expected a list of {n} numbers")))?;
    a.iter()
        .map(|x| {
            x.as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| err(file, key, "expected finite numbers"))
        })
        .collect()
}

/// Parses `.plan` JSON text (that came from `file`).
///
/// # Errors
/// [`ConfigError::Invalid`] naming the key path (`mission.items[2].params`).
pub fn parse_plan(file: &Path, text: &str) -> Result<MissionPlan, ConfigError> {
    let root: Value = serde_json::from_str(text).map_err(|e| {
        err(
            file,
            "(document)",
            format!("{e} (line {}, column {})", e.line(), e.column()),
        )
    })?;
    match root.get("fileType").and_then(Value::as_str) {
        Some("Plan") => {}
        _ => return Err(err(file, "fileType", "expected \"Plan\"")),
    }
    expect_version(file, &root, "", 1)?;
    let m = get(file, &root, "", "mission")?;
    expect_version(file, m, "mission.", 2)?;
    let firmware_type = get_u(file, m, "mission.", "firmwareType", 255)? as u8;
    let vehicle_type = get_u(file, m, "mission.", "vehicleType", 255)? as u8;
    let cruise_speed_mps = get_f64(file, m, "mission.", "cruiseSpeed")?;
    let hover_speed_mps = get_f64(file, m, "mission.", "hoverSpeed")?;
    let h = latlon(
        file,
        get(file, m, "mission.", "plannedHomePosition")?,
        "mission.plannedHomePosition",
        3,
    )?;
    let home = GeoPoint {
        lat_deg: h[0],
        lon_deg: h[1],
        alt_msl_m: h[2],
    };
    let home_offset = u16::from(firmware_type == FIRMWARE_ARDUPILOT);
    let mut mission = Vec::new();
    let mut jump_ids = Vec::new();
    for (i, it) in get_array(file, m, "mission.", "items")?.iter().enumerate() {
        let path = format!("mission.items[{i}].");
        match it.get("type").and_then(Value::as_str) {
            Some("SimpleItem") => {}
            Some("ComplexItem") => {
                return Err(err(
                    file,
                    format!("{path}type"),
                    "ComplexItem (survey, corridor) is not supported: expand it to SimpleItems",
                ));
            }
            _ => return Err(err(file, format!("{path}type"), "expected \"SimpleItem\"")),
        }
        let command = get_u(file, it, &path, "command", u64::from(u16::MAX))? as u16;
        let frame = get_u(file, it, &path, "frame", 255)? as u8;
        let autocontinue = get(file, it, &path, "autoContinue")?
            .as_bool()
            .ok_or_else(|| {
                err(
                    file,
                    format!("{path}autoContinue"),
                    "expected true or false",
                )
            })?;
        let p = get_array(file, it, &path, "params")?;
        if p.len() != 7 {
            return Err(err(
                file,
                format!("{path}params"),
                "expected 7 params (null for unset)",
            ));
        }
        let mut v = [0.0; 7];
        for (k, x) in p.iter().enumerate() {
            v[k] = num(x).ok_or_else(|| {
                err(
                    file,
                    format!("{path}params[{k}]"),
                    "expected a number or null",
                )
            })?;
        }
        let jump_id = match it.get("doJumpId") {
            Some(j) => j
                .as_u64()
                .ok_or_else(|| err(file, format!("{path}doJumpId"), "expected a whole number"))?,
            None => i as u64 + 1,
        };
        jump_ids.push(jump_id);
        mission.push(FileItem {
            command,
            frame,
            params: [v[0], v[1], v[2], v[3]],
            lat_deg: v[4],
            lon_deg: v[5],
            alt_m: v[6],
            autocontinue,
        });
    }
    // DO_JUMP: file p1 = doJumpId of the target → vehicle seq.
    for (i, it) in mission.iter_mut().enumerate() {
        if it.command == cmd::DO_JUMP {
            let id = it.params[0];
            let k = jump_ids
                .iter()
                .position(|j| (*j as f64 - id).abs() < 0.5)
                .ok_or_else(|| {
                    err(
                        file,
                        format!("mission.items[{i}].params[0]"),
                        format!("DO_JUMP to doJumpId {id}, which no item has"),
                    )
                })?;
            it.params[0] = (k as u16 + home_offset) as f64;
        }
    }
    let g = get(file, &root, "", "geoFence")?;
    expect_version(file, g, "geoFence.", 2)?;
    let mut fence = Vec::new();
    for (i, p) in get_array(file, g, "geoFence.", "polygons")?
        .iter()
        .enumerate()
    {
        let path = format!("geoFence.polygons[{i}].");
        let inclusion = get(file, p, &path, "inclusion")?
            .as_bool()
            .ok_or_else(|| err(file, format!("{path}inclusion"), "expected true or false"))?;
        let verts = get_array(file, p, &path, "polygon")?;
        if verts.len() < 3 {
            return Err(err(
                file,
                format!("{path}polygon"),
                "expected at least 3 vertices",
            ));
        }
        for (k, v) in verts.iter().enumerate() {
            let ll = latlon(file, v, &format!("{path}polygon[{k}]"), 2)?;
            fence.push(FileItem {
                command: if inclusion {
                    cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
                } else {
                    cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
                },
                frame: frame::GLOBAL,
                params: [verts.len() as f64, 0.0, 0.0, 0.0],
                lat_deg: ll[0],
                lon_deg: ll[1],
                alt_m: 0.0,
                autocontinue: true,
            });
        }
    }
    for (i, c) in get_array(file, g, "geoFence.", "circles")?
        .iter()
        .enumerate()
    {
        let path = format!("geoFence.circles[{i}].");
        let inclusion = get(file, c, &path, "inclusion")?
            .as_bool()
            .ok_or_else(|| err(file, format!("{path}inclusion"), "expected true or false"))?;
        let circle = get(file, c, &path, "circle")?;
        let center = latlon(
            file,
            get(file, circle, &format!("{path}circle."), "center")?,
            &format!("{path}circle.center"),
            2,
        )?;
        let radius = get_f64(file, circle, &format!("{path}circle."), "radius")?;
        fence.push(FileItem {
            command: if inclusion {
                cmd::NAV_FENCE_CIRCLE_INCLUSION
            } else {
                cmd::NAV_FENCE_CIRCLE_EXCLUSION
            },
            frame: frame::GLOBAL,
            params: [radius, 0.0, 0.0, 0.0],
            lat_deg: center[0],
            lon_deg: center[1],
            alt_m: 0.0,
            autocontinue: true,
        });
    }
    let r = get(file, &root, "", "rallyPoints")?;
    expect_version(file, r, "rallyPoints.", 2)?;
    let mut rally = Vec::new();
    for (i, p) in get_array(file, r, "rallyPoints.", "points")?
        .iter()
        .enumerate()
    {
        let ll = latlon(file, p, &format!("rallyPoints.points[{i}]"), 3)?;
        rally.push(FileItem {
            command: cmd::NAV_RALLY_POINT,
            frame: frame::GLOBAL_RELATIVE_ALT,
            params: [0.0; 4],
            lat_deg: ll[0],
            lon_deg: ll[1],
            alt_m: ll[2],
            autocontinue: true,
        });
    }
    Ok(MissionPlan {
        firmware_type,
        vehicle_type,
        cruise_speed_mps,
        hover_speed_mps,
        home,
        mission,
        fence,
        rally,
    })
}

/// A JSON number as QGroundControl writes it: integral values without a
/// fraction, NaN as `null`.
fn jnum(v: f64) -> Value {
    if !v.is_finite() {
        Value::Null
    } else if v.fract() == 0.0 && v.abs() < 1e15 {
        json!(v as i64)
    } else {
        json!(v)
    }
}

fn altitude_mode(frame: u8) -> u64 {
    match frame {
        frame::GLOBAL | frame::GLOBAL_INT => 2,
        frame::GLOBAL_TERRAIN_ALT | frame::GLOBAL_TERRAIN_ALT_INT => 4,
        _ => 1,
    }
}

/// The `.plan` JSON of a plan (LF line ends, a final newline).
pub fn write_plan(plan: &MissionPlan) -> String {
    let home_offset = f64::from(u16::from(plan.firmware_type == FIRMWARE_ARDUPILOT));
    let items: Vec<Value> = plan
        .mission
        .iter()
        .enumerate()
        .map(|(i, it)| {
            let mut p = it.params;
            if it.command == cmd::DO_JUMP && p[0].is_finite() {
                p[0] = p[0] - home_offset + 1.0;
            }
            let mut o = Map::new();
            o.insert("autoContinue".into(), json!(it.autocontinue));
            o.insert("command".into(), json!(it.command));
            o.insert("doJumpId".into(), json!(i + 1));
            o.insert("frame".into(), json!(it.frame));
            o.insert(
                "params".into(),
                Value::Array(
                    [p[0], p[1], p[2], p[3], it.lat_deg, it.lon_deg, it.alt_m]
                        .into_iter()
                        .map(jnum)
                        .collect(),
                ),
            );
            o.insert("type".into(), json!("SimpleItem"));
            if it.is_nav_position() {
                o.insert("AMSLAltAboveTerrain".into(), Value::Null);
                o.insert("Altitude".into(), jnum(it.alt_m));
                o.insert("AltitudeMode".into(), json!(altitude_mode(it.frame)));
            }
            Value::Object(o)
        })
        .collect();
    let mut polygons = Vec::new();
    let mut circles = Vec::new();
    let mut i = 0;
    while i < plan.fence.len() {
        let f = plan.fence[i];
        match f.command {
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
                let n = (f.params[0].max(1.0) as usize).min(plan.fence.len() - i);
                let verts: Vec<Value> = plan.fence[i..i + n]
                    .iter()
                    .map(|v| json!([jnum(v.lat_deg), jnum(v.lon_deg)]))
                    .collect();
                polygons.push(json!({
                    "inclusion": f.command == cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                    "polygon": verts,
                    "version": 1,
                }));
                i += n;
            }
            cmd::NAV_FENCE_CIRCLE_INCLUSION | cmd::NAV_FENCE_CIRCLE_EXCLUSION => {
                circles.push(json!({
                    "circle": {
                        "center": [jnum(f.lat_deg), jnum(f.lon_deg)],
                        "radius": jnum(f.params[0]),
                    },
                    "inclusion": f.command == cmd::NAV_FENCE_CIRCLE_INCLUSION,
                    "version": 1,
                }));
                i += 1;
            }
            _ => i += 1,
        }
    }
    let points: Vec<Value> = plan
        .rally
        .iter()
        .map(|r| json!([jnum(r.lat_deg), jnum(r.lon_deg), jnum(r.alt_m)]))
        .collect();
    let root = json!({
        "fileType": "Plan",
        "geoFence": {
            "circles": circles,
            "polygons": polygons,
            "version": 2,
        },
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": jnum(plan.cruise_speed_mps),
            "firmwareType": plan.firmware_type,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": jnum(plan.hover_speed_mps),
            "items": items,
            "plannedHomePosition": [
                jnum(plan.home.lat_deg),
                jnum(plan.home.lon_deg),
                jnum(plan.home.alt_msl_m),
            ],
            "vehicleType": plan.vehicle_type,
            "version": 2,
        },
        "rallyPoints": {
            "points": points,
            "version": 2,
        },
        "version": 1,
    });
    let mut buf = Vec::new();
    let fmt = serde_json::ser::PrettyFormatter::with_indent(b"    ");
    let mut ser = serde_json::Serializer::with_formatter(&mut buf, fmt);
    serde::Serialize::serialize(&root, &mut ser).expect("a JSON value always serialises");
    let mut s = String::from_utf8(buf).expect("serde_json writes UTF-8");
    s.push('\n');
    s
}

// ---------------------------------------------------------------- WPL

const WPL_HEADER: &str = "QGC WPL 110";

fn is_home_row(f: &[f64; 12]) -> bool {
    f[0] == 0.0
        && f[2] == f64::from(frame::GLOBAL)
        && f[3] == f64::from(cmd::NAV_WAYPOINT)
        && f[4..8].iter().all(|p| *p == 0.0)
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
        let key = format!("line {}", n + 1);
        if line.trim().is_empty() {
            continue;
        }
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
                .map_err(|_| err(file, &key, format!("field {}: expected a number", k + 1)))?;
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
                    &key,
                    format!(
                        "field {} ({what}): expected a whole number 0..={max}",
                        k + 1
                    ),
                ));
            }
        }
        rows.push(f);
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
