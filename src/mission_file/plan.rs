//! QGroundControl `.plan` JSON, read through serde structs (the key path
//! of an error tracked by `serde_path_to_error`) and written the way
//! QGroundControl writes it.

use std::path::Path;

use serde::Deserialize;
use serde_json::{Map, Value, json};

use super::{FIRMWARE_ARDUPILOT, FileItem, MissionPlan, err};
use crate::config::ConfigError;
use crate::env::geodesy::GeoPoint;
use crate::link::mission_items::{cmd, frame};

/// The document (`fileType` and the items' `type` are checked on the JSON
/// value first). Keys this reader does not use (`groundStation`,
/// `Altitude`, …) are ignored, as QGroundControl writes many.
#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct PlanDoc {
    version: u64,
    mission: MissionDoc,
    geo_fence: FenceDoc,
    rally_points: RallyDoc,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct MissionDoc {
    version: u64,
    firmware_type: u8,
    vehicle_type: u8,
    cruise_speed: f64,
    hover_speed: f64,
    /// Latitude, longitude (degrees), altitude AMSL (m). JSON numbers are
    /// always finite.
    planned_home_position: [f64; 3],
    items: Vec<ItemDoc>,
}

/// A `SimpleItem` (the `type` is checked before the document is read into
/// these structs).
#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct ItemDoc {
    command: u16,
    frame: u8,
    auto_continue: bool,
    /// `[p1, p2, p3, p4, lat, lon, alt]`, `null` for unset.
    params: Vec<Option<f64>>,
    do_jump_id: Option<u64>,
}

#[derive(Deserialize)]
struct FenceDoc {
    version: u64,
    polygons: Vec<PolygonDoc>,
    circles: Vec<CircleDoc>,
}

#[derive(Deserialize)]
struct PolygonDoc {
    inclusion: bool,
    /// Vertices, latitude and longitude in degrees.
    polygon: Vec<[f64; 2]>,
}

#[derive(Deserialize)]
struct CircleDoc {
    inclusion: bool,
    circle: CircleShape,
}

#[derive(Deserialize)]
struct CircleShape {
    /// Latitude, longitude, degrees.
    center: [f64; 2],
    /// Radius, m.
    radius: f64,
}

#[derive(Deserialize)]
struct RallyDoc {
    version: u64,
    /// Latitude, longitude (degrees), altitude (m, relative to home).
    points: Vec<[f64; 3]>,
}

/// The error of reading the document into [`PlanDoc`]: the key path and
/// serde's message; a missing field is named as its own key ("missing").
fn doc_error(file: &Path, e: serde_path_to_error::Error<serde_json::Error>) -> ConfigError {
    let path = match e.path().to_string() {
        p if p == "." => String::new(),
        p => p,
    };
    let message = e.into_inner().to_string();
    let missing = message
        .strip_prefix("missing field `")
        .and_then(|m| m.strip_suffix('`'));
    match (missing, path.is_empty()) {
        (Some(field), true) => err(file, field, "missing"),
        (Some(field), false) => err(file, format!("{path}.{field}"), "missing"),
        (None, true) => err(file, "(document)", message),
        (None, false) => err(file, path, message),
    }
}

/// `fileType` must be "Plan", and every mission item a `SimpleItem`:
/// checked first, so that a survey is named as such rather than by the
/// fields it lacks.
fn check_types(file: &Path, root: &Value) -> Result<(), ConfigError> {
    if root.get("fileType").and_then(Value::as_str) != Some("Plan") {
        return Err(err(file, "fileType", "expected \"Plan\""));
    }
    let items = root.pointer("/mission/items").and_then(Value::as_array);
    for (i, it) in items.into_iter().flatten().enumerate() {
        let key = format!("mission.items[{i}].type");
        match it.get("type").and_then(Value::as_str) {
            Some("SimpleItem") => {}
            Some("ComplexItem") => {
                return Err(err(
                    file,
                    key,
                    "ComplexItem (survey, corridor) is not supported: expand it to SimpleItems",
                ));
            }
            _ => return Err(err(file, key, "expected \"SimpleItem\"")),
        }
    }
    Ok(())
}

fn expect_version(file: &Path, key: &str, got: u64, want: u64) -> Result<(), ConfigError> {
    if got == want {
        Ok(())
    } else {
        Err(err(file, key, format!("expected {want}, got {got}")))
    }
}

/// Parses `.plan` JSON text (that came from `file`).
///
/// # Errors
/// [`ConfigError::Invalid`] naming the key path (`mission.items[2].params`).
pub fn parse_plan(file: &Path, text: &str) -> Result<MissionPlan, ConfigError> {
    // serde_json's message ends with `at line L column C` already.
    let root: Value =
        serde_json::from_str(text).map_err(|e| err(file, "(document)", e.to_string()))?;
    check_types(file, &root)?;
    let doc: PlanDoc = serde_path_to_error::deserialize(root).map_err(|e| doc_error(file, e))?;
    expect_version(file, "version", doc.version, 1)?;
    expect_version(file, "mission.version", doc.mission.version, 2)?;
    expect_version(file, "geoFence.version", doc.geo_fence.version, 2)?;
    expect_version(file, "rallyPoints.version", doc.rally_points.version, 2)?;
    let m = &doc.mission;
    let [lat_deg, lon_deg, alt_msl_m] = m.planned_home_position;
    Ok(MissionPlan {
        firmware_type: m.firmware_type,
        vehicle_type: m.vehicle_type,
        cruise_speed_mps: m.cruise_speed,
        hover_speed_mps: m.hover_speed,
        home: GeoPoint {
            lat_deg,
            lon_deg,
            alt_msl_m,
        },
        mission: mission_of(file, m)?,
        fence: fence_of(file, &doc.geo_fence)?,
        rally: doc
            .rally_points
            .points
            .iter()
            .map(|&[lat_deg, lon_deg, alt_m]| FileItem {
                command: cmd::NAV_RALLY_POINT,
                frame: frame::GLOBAL_RELATIVE_ALT,
                params: [0.0; 4],
                lat_deg,
                lon_deg,
                alt_m,
                autocontinue: true,
            })
            .collect(),
    })
}

/// The mission items; DO_JUMP's p1, the target's `doJumpId` in the file,
/// becomes the target's vehicle seq.
fn mission_of(file: &Path, m: &MissionDoc) -> Result<Vec<FileItem>, ConfigError> {
    let home_offset = u16::from(m.firmware_type == FIRMWARE_ARDUPILOT);
    let mut mission = Vec::with_capacity(m.items.len());
    let mut jump_ids = Vec::with_capacity(m.items.len());
    for (i, it) in m.items.iter().enumerate() {
        let v: [f64; 7] = it
            .params
            .iter()
            .map(|p| p.unwrap_or(f64::NAN))
            .collect::<Vec<_>>()
            .try_into()
            .map_err(|_| {
                err(
                    file,
                    format!("mission.items[{i}].params"),
                    "expected 7 params (null for unset)",
                )
            })?;
        jump_ids.push(it.do_jump_id.unwrap_or(i as u64 + 1));
        mission.push(FileItem {
            command: it.command,
            frame: it.frame,
            params: [v[0], v[1], v[2], v[3]],
            lat_deg: v[4],
            lon_deg: v[5],
            alt_m: v[6],
            autocontinue: it.auto_continue,
        });
    }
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
    Ok(mission)
}

/// The fence items: polygons (one item per vertex, p1 the vertex count),
/// then circles (p1 the radius).
fn fence_of(file: &Path, g: &FenceDoc) -> Result<Vec<FileItem>, ConfigError> {
    let item = |command, p1: f64, [lat_deg, lon_deg]: [f64; 2]| FileItem {
        command,
        frame: frame::GLOBAL,
        params: [p1, 0.0, 0.0, 0.0],
        lat_deg,
        lon_deg,
        alt_m: 0.0,
        autocontinue: true,
    };
    let mut fence = Vec::new();
    for (i, p) in g.polygons.iter().enumerate() {
        if p.polygon.len() < 3 {
            return Err(err(
                file,
                format!("geoFence.polygons[{i}].polygon"),
                "expected at least 3 vertices",
            ));
        }
        let command = if p.inclusion {
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
        } else {
            cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        };
        let n = p.polygon.len() as f64;
        fence.extend(p.polygon.iter().map(|v| item(command, n, *v)));
    }
    for c in &g.circles {
        let command = if c.inclusion {
            cmd::NAV_FENCE_CIRCLE_INCLUSION
        } else {
            cmd::NAV_FENCE_CIRCLE_EXCLUSION
        };
        fence.push(item(command, c.circle.radius, c.circle.center));
    }
    Ok(fence)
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

/// The `items` of a plan's mission (DO_JUMP p1 back to the target's
/// `doJumpId`).
fn items_json(plan: &MissionPlan) -> Vec<Value> {
    let home_offset = f64::from(u16::from(plan.firmware_type == FIRMWARE_ARDUPILOT));
    plan.mission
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
        .collect()
}

/// The `polygons` and `circles` of a plan's fence (consecutive vertex
/// items make one polygon of p1 vertices).
fn fence_json(plan: &MissionPlan) -> (Vec<Value>, Vec<Value>) {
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
    (polygons, circles)
}

/// The `.plan` JSON of a plan (LF line ends, a final newline).
pub fn write_plan(plan: &MissionPlan) -> String {
    let items = items_json(plan);
    let (polygons, circles) = fence_json(plan);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn key_of(edit: impl FnOnce(&mut Value)) -> (String, String) {
        let text = std::fs::read_to_string("missions/quad_square.plan").expect("read");
        let mut v: Value = serde_json::from_str(&text).expect("json");
        edit(&mut v);
        let e = parse_plan(Path::new("x.plan"), &v.to_string()).expect_err("refused");
        (e.key().unwrap_or("").to_string(), e.to_string())
    }

    #[test]
    fn errors_name_the_key_path_and_what_was_expected() {
        let (k, _) = key_of(|v| {
            v["mission"]
                .as_object_mut()
                .map(|m| m.remove("cruiseSpeed"));
        });
        assert_eq!(k, "mission.cruiseSpeed");
        let (k, m) = key_of(|v| v["mission"]["items"][1]["params"][3] = json!("x"));
        assert_eq!(k, "mission.items[1].params[3]");
        assert!(m.contains("expected f64"), "{m}");
        let (k, m) = key_of(|v| v["mission"]["items"][1]["type"] = json!("ComplexItem"));
        assert_eq!(k, "mission.items[1].type");
        assert!(m.contains("not supported"), "{m}");
        let (k, m) = key_of(|v| v["mission"]["firmwareType"] = json!(300));
        assert_eq!(k, "mission.firmwareType");
        assert!(m.contains("u8"), "{m}");
        let (k, m) = key_of(|v| v["geoFence"]["version"] = json!(3));
        assert_eq!(k, "geoFence.version");
        assert!(m.contains("expected 2, got 3"), "{m}");
        let (k, _) = key_of(|v| v["fileType"] = json!("Mission"));
        assert_eq!(k, "fileType");
        let (k, _) = key_of(|v| v["mission"]["plannedHomePosition"] = json!([1, 2]));
        assert_eq!(k, "mission.plannedHomePosition");
        let (k, _) = key_of(|v| {
            v["geoFence"]["polygons"] = json!([{"inclusion": true, "polygon": [[1, 2], [1, 2]]}]);
        });
        assert_eq!(k, "geoFence.polygons[0].polygon");
        let (k, m) = key_of(|v| v["mission"]["items"][0]["command"] = json!(177));
        assert!(k.starts_with("mission.items[0].params[0]"), "{k}: {m}");
    }
}
