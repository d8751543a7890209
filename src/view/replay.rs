//! `mavswarm view DIR`: the live view's page over a recording made with
//! `--record` (the truth CSVs, `events.jsonl` and `summary.json`), with a
//! time slider. The whole recording is read once and served as one JSON
//! document (`GET /view/replay`); the page interpolates in it.

use std::path::Path;
use std::sync::Arc;

use axum::Json;
use axum::Router;
use axum::routing::get;
use serde_json::{Value, json};

use crate::params::VehicleKind;
use crate::record::{EventRecord, RecordError};

/// Most samples kept per vehicle track (longer tracks are thinned evenly).
pub const MAX_SAMPLES: usize = 20_000;

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A file could not be read or parsed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// No `truth-<sysid>.csv` in the directory.
    #[error("{0}: no truth-<sysid>.csv files: not a recording made with --record")]
    Empty(String),
    /// A truth CSV lacks a column the view needs.
    #[error("{file}: no column {column}")]
    Column {
        /// The file.
        file: String,
        /// The column.
        column: &'static str,
    },
}

/// The page's kind for a recorded kind (`fixed_wing` → `plane`); a
/// recording's unknown kind is shown as a multirotor.
fn page_kind(recorded: &str) -> &'static str {
    VehicleKind::ALL
        .into_iter()
        .find(|k| k.name() == recorded)
        .unwrap_or(VehicleKind::Multirotor)
        .view_name()
}

/// Rounds to a decimetre (or `null`).
fn r1(v: Option<f64>) -> Value {
    v.filter(|x| x.is_finite())
        .map_or(Value::Null, |x| json!((x * 10.0).round() / 10.0))
}

/// Reads `dir` into the document `GET /view/replay` serves: per vehicle
/// its sysid, kind, airframe and columns `t`, `n`, `e`, `up`, `yaw`,
/// `spd` (numbers), `mode` (index into `modes`), `st` (state bits as in
/// the live frames), target `tn`, `te`, `tu`; the events; the summary.
///
/// # Errors
/// [`ReplayError`] naming the file.
pub fn load(dir: &Path) -> Result<Value, ReplayError> {
    let events = crate::record::read_events(dir)?;
    let truth = crate::record::read_truth_dir(dir)?;
    if truth.is_empty() {
        return Err(ReplayError::Empty(dir.display().to_string()));
    }
    let mut modes: Vec<String> = Vec::new();
    let mut vehicles = Vec::new();
    for (sysid, table) in &truth {
        let file = dir.join(format!("truth-{sysid}.csv")).display().to_string();
        for column in [
            "time_s", "pos_n_m", "pos_e_m", "pos_d_m", "yaw_deg", "mode", "armed",
        ] {
            if table.column(column).is_none() {
                return Err(ReplayError::Column { file, column });
            }
        }
        let (kind, airframe) = events
            .iter()
            .find_map(|e| match &e.event {
                EventRecord::Spawn { kind, name } if e.sysid == *sysid => {
                    Some((page_kind(kind), name.clone()))
                }
                _ => None,
            })
            .unwrap_or((VehicleKind::Multirotor.view_name(), String::new()));
        vehicles.push(vehicle_track(*sysid, kind, &airframe, table, &mut modes));
    }
    let summary = std::fs::read_to_string(dir.join(crate::record::SUMMARY_FILE))
        .ok()
        .and_then(|s| serde_json::from_str::<Value>(&s).ok())
        .unwrap_or(Value::Null);
    Ok(json!({
        "dir": dir.display().to_string(),
        "modes": modes,
        "vehicles": vehicles,
        "events": events,
        "summary": summary,
    }))
}

/// The rows of a track of `rows` kept: all, or [`MAX_SAMPLES`] spread
/// evenly from the first to the last.
fn kept_rows(rows: usize) -> Vec<usize> {
    if rows > MAX_SAMPLES {
        (0..MAX_SAMPLES)
            .map(|k| k * (rows - 1) / (MAX_SAMPLES - 1))
            .collect()
    } else {
        (0..rows).collect()
    }
}

/// One vehicle's entry of the document from its truth `table`: its
/// identity and the kept rows' columns (mode names added to `modes` as
/// they first appear).
fn vehicle_track(
    sysid: u8,
    kind: &str,
    airframe: &str,
    table: &crate::record::truth::TruthTable,
    modes: &mut Vec<String>,
) -> Value {
    let keep = kept_rows(table.rows.len());
    let col = |name: &str| table.numbers(name);
    let (t, n, e, d, yaw, spd) = (
        col("time_s"),
        col("pos_n_m"),
        col("pos_e_m"),
        col("pos_d_m"),
        col("yaw_deg"),
        col("speed_mps"),
    );
    let (tn, te, td) = (col("target_n_m"), col("target_e_m"), col("target_d_m"));
    let (mode_c, armed_c, landed_c) = (
        table.column("mode"),
        table.column("armed"),
        table.column("landed"),
    );
    let mut mode_idx = Vec::with_capacity(keep.len());
    let mut state = Vec::with_capacity(keep.len());
    for &i in &keep {
        let row = &table.rows[i];
        let m = mode_c.map_or("", |c| row[c].as_str());
        let k = modes.iter().position(|x| x == m).unwrap_or_else(|| {
            modes.push(m.to_string());
            modes.len() - 1
        });
        mode_idx.push(k);
        let armed = armed_c.is_some_and(|c| row[c] == "1");
        let air = landed_c.is_some_and(|c| row[c] != "on_ground" && !row[c].is_empty());
        state.push(u8::from(armed) | (u8::from(air) << 1));
    }
    let pick = |v: &[Option<f64>]| -> Vec<Value> { keep.iter().map(|&i| r1(v[i])).collect() };
    let up: Vec<Option<f64>> = d.iter().map(|x| x.map(|x| -x)).collect();
    let tu: Vec<Option<f64>> = td.iter().map(|x| x.map(|x| -x)).collect();
    let times: Vec<Value> = keep
        .iter()
        .map(|&i| t[i].map_or(Value::Null, |x| json!((x * 1000.0).round() / 1000.0)))
        .collect();
    json!({
        "sysid": sysid,
        "kind": kind,
        "airframe": airframe,
        "t": times,
        "n": pick(&n),
        "e": pick(&e),
        "up": pick(&up),
        "yaw": pick(&yaw),
        "spd": pick(&spd),
        "mode": mode_idx,
        "st": state,
        "tn": pick(&tn),
        "te": pick(&te),
        "tu": pick(&tu),
    })
}

/// The replay's routes: the page's files, `/view/info` and
/// `/view/replay` (the document of [`load`]).
pub fn router(doc: &Value) -> Router {
    use axum::http::header::CONTENT_TYPE;
    let info = json!({ "mode": "replay", "dir": doc["dir"] });
    let body: Arc<str> = Arc::from(doc.to_string());
    super::static_routes()
        .route("/view/info", get(move || async move { Json(info.clone()) }))
        .route(
            "/view/replay",
            get(move || {
                let body = Arc::clone(&body);
                async move { ([(CONTENT_TYPE, "application/json")], body.to_string()) }
            }),
        )
}
