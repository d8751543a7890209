//! The live view's routes on the control endpoint: the frame stream, the
//! world's geometry and the uploaded plans. Each asks the runner through
//! the [`ControlHandle`] like every other route; the runner copies a few
//! numbers per vehicle between two ticks and the encoding runs here.
//!
//! A client that reads slower than it asked gets fewer frames, never a
//! queue: the next frame is asked for only once the previous one was
//! taken by the connection, and ticks missed meanwhile are skipped. At
//! most [`MAX_STREAMS`] streams run at once (each holds one of the
//! endpoint's connections); one more is answered 503.

use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;

use axum::Json;
use axum::Router;
use axum::extract::{Query, State};
use axum::http::StatusCode;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use serde::Deserialize;
use serde_json::{Value, json};

use super::frame::Encoder;
use crate::env::fence::{Fence, Zone};
use crate::env::obstacles::Obstacle;
use crate::env::water::WaterShape;
use crate::sim::control::{Control, ControlHandle};
use crate::sim::view::{ViewPlan, ViewWorld};

/// Most frame streams served at once.
pub const MAX_STREAMS: usize = 8;
/// Frame rates a stream may ask for, Hz.
pub const RATE_RANGE_HZ: std::ops::RangeInclusive<f64> = 1.0..=30.0;
/// The stream's rate when the page names none, Hz.
pub const DEFAULT_RATE_HZ: f64 = 10.0;
/// Half the side of the square the terrain is sampled over, m.
pub const TERRAIN_HALF_SIDE_M: f64 = 1000.0;
/// Terrain samples per side.
pub const TERRAIN_SAMPLES: usize = 101;

#[derive(Clone)]
struct LiveState {
    control: ControlHandle,
    streams: Arc<tokio::sync::Semaphore>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StreamQuery {
    #[serde(default)]
    hz: Option<f64>,
}

fn error(code: StatusCode, message: String) -> Response {
    (code, Json(json!({ "error": message }))).into_response()
}

fn stopped() -> Response {
    error(
        StatusCode::SERVICE_UNAVAILABLE,
        "the simulation is not running".into(),
    )
}

/// The live view's routes (add [`super::static_routes`] for the page).
pub fn routes<S: Clone + Send + Sync + 'static>(control: ControlHandle) -> Router<S> {
    let state = LiveState {
        control,
        streams: Arc::new(tokio::sync::Semaphore::new(MAX_STREAMS)),
    };
    Router::new()
        .route(
            "/view/info",
            get(|| async { Json(json!({ "mode": "live" })) }),
        )
        .route("/view/stream", get(stream))
        .route(
            "/view/world",
            get(|State(s): State<LiveState>| async move {
                match s.control.call(Control::ViewWorld).await {
                    Ok(w) => Json(world_json(&w)).into_response(),
                    Err(_) => stopped(),
                }
            }),
        )
        .route(
            "/view/plans",
            get(|State(s): State<LiveState>| async move {
                match s.control.call(Control::ViewPlans).await {
                    Ok(p) => Json(plans_json(&p)).into_response(),
                    Err(_) => stopped(),
                }
            }),
        )
        .with_state(state)
}

async fn stream(State(s): State<LiveState>, Query(q): Query<StreamQuery>) -> Response {
    let hz = q.hz.unwrap_or(DEFAULT_RATE_HZ);
    if !(hz.is_finite() && RATE_RANGE_HZ.contains(&hz)) {
        return error(
            StatusCode::BAD_REQUEST,
            format!(
                "hz: expected a frame rate in [{}, {}] Hz, got {hz}",
                RATE_RANGE_HZ.start(),
                RATE_RANGE_HZ.end()
            ),
        );
    }
    let Ok(permit) = s.streams.clone().try_acquire_owned() else {
        return error(
            StatusCode::SERVICE_UNAVAILABLE,
            format!("too many view streams (at most {MAX_STREAMS}); close one"),
        );
    };
    let mut every = tokio::time::interval(Duration::from_secs_f64(1.0 / hz));
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let st = (s.control, Encoder::new(), every, permit);
    let frames =
        futures_util::stream::unfold(st, |(control, mut enc, mut every, permit)| async move {
            every.tick().await;
            let known = enc.known_gen();
            let f = control.call(|r| Control::ViewFrame(known, r)).await.ok()?;
            let text = enc.encode(&f);
            Some((
                Ok::<_, Infallible>(Event::default().data(text)),
                (control, enc, every, permit),
            ))
        });
    Sse::new(frames)
        .keep_alive(KeepAlive::new().interval(Duration::from_secs(5)))
        .into_response()
}

fn zone_json(z: &Zone) -> Value {
    match z {
        Zone::Polygon(p) => json!({ "poly": p.vertices_ne_m() }),
        Zone::Circle {
            center_ne_m,
            radius_m,
        } => json!({ "circle": [center_ne_m[0], center_ne_m[1], radius_m] }),
    }
}

fn fence_json(f: &Fence) -> Value {
    json!({
        "inc": f.inclusions.iter().map(zone_json).collect::<Vec<_>>(),
        "exc": f.exclusions.iter().map(zone_json).collect::<Vec<_>>(),
        "max_alt_m": f.max_alt_m,
    })
}

/// `GET /view/plans`: per vehicle with a mission or fence, its waypoints
/// (north, east, up m), the item flown and an index into `fences` (one
/// entry per distinct fence, so a fleet sharing one sends it once).
pub fn plans_json(plans: &[ViewPlan]) -> Value {
    let mut fences: Vec<Value> = Vec::new();
    let vehicles: Vec<Value> = plans
        .iter()
        .map(|p| {
            let f =
                (!(p.fence.inclusions.is_empty() && p.fence.exclusions.is_empty())).then(|| {
                    let v = fence_json(&p.fence);
                    fences.iter().position(|x| *x == v).unwrap_or_else(|| {
                        fences.push(v);
                        fences.len() - 1
                    })
                });
            json!({
                "id": p.id,
                "wp": p.waypoints_ned_m.iter().map(|w| [w[0], w[1], -w[2]]).collect::<Vec<_>>(),
                "cur": p.current,
                "fence": f,
            })
        })
        .collect();
    json!({ "vehicles": vehicles, "fences": fences })
}

fn obstacle_json(o: &Obstacle) -> Value {
    match o {
        Obstacle::Box {
            center_ned_m: c,
            half_size_m: h,
            yaw_rad,
        } => {
            json!({ "box": [c.x, c.y, -c.z], "half": [h.x, h.y, h.z], "yaw_deg": yaw_rad.to_degrees() })
        }
        Obstacle::Cylinder {
            center_ne_m,
            radius_m,
            top_down_m,
            ..
        } => {
            json!({ "cylinder": [center_ne_m[0], center_ne_m[1], radius_m], "top_m": -top_down_m })
        }
        Obstacle::Sphere {
            center_ned_m: c,
            radius_m,
        } => json!({ "sphere": [c.x, c.y, radius_m], "top_m": -c.z + radius_m }),
        Obstacle::Prism {
            footprint,
            top_down_m,
            ..
        } => json!({ "poly": footprint.vertices_ne_m(), "top_m": -top_down_m }),
    }
}

/// `GET /view/world`: home, where the vehicles' local frames start
/// (`local_origin`: `"vehicle"`, each its own spawn point, or `"fleet"`,
/// home), obstacles, water areas, and the terrain
/// sampled on a [`TERRAIN_SAMPLES`]² grid over ±[`TERRAIN_HALF_SIDE_M`]
/// around home (heights above home, m; `null` without a terrain or on a
/// flat one).
pub fn world_json(w: &ViewWorld) -> Value {
    let env = &w.env;
    let home_alt = w.origin.alt_msl_m;
    let water: Vec<Value> = env
        .water
        .areas()
        .iter()
        .map(|a| {
            let level = a.surface_msl_m - home_alt;
            match &a.shape {
                WaterShape::Polygon(p) => json!({ "poly": p.vertices_ne_m(), "level_m": level }),
                WaterShape::Circle {
                    center_ne_m,
                    radius_m,
                } => json!({ "circle": [center_ne_m[0], center_ne_m[1], radius_m], "level_m": level }),
                WaterShape::BelowSurface => json!({ "below": true, "level_m": level }),
            }
        })
        .collect();
    let terrain = env.terrain.as_ref().and_then(|t| {
        let n = TERRAIN_SAMPLES;
        let step = 2.0 * TERRAIN_HALF_SIDE_M / (n - 1) as f64;
        let mut h = Vec::with_capacity(n * n);
        for i in 0..n {
            let north = TERRAIN_HALF_SIDE_M - i as f64 * step;
            for j in 0..n {
                let east = -TERRAIN_HALF_SIDE_M + j as f64 * step;
                let v = t.height_msl_m(north, east) - home_alt;
                h.push(if v.is_finite() {
                    (v * 10.0).round() / 10.0
                } else {
                    0.0
                });
            }
        }
        let (lo, hi) = h
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        (hi - lo > 0.05).then(|| {
            json!({
                "north_m": TERRAIN_HALF_SIDE_M,
                "west_m": -TERRAIN_HALF_SIDE_M,
                "step_m": step,
                "n": n,
                "heights_m": h,
            })
        })
    });
    json!({
        "home": { "lat_deg": w.origin.lat_deg, "lon_deg": w.origin.lon_deg, "alt_msl_m": home_alt },
        "local_origin": match w.local_origin {
            crate::vehicle::LocalOrigin::Vehicle => "vehicle",
            crate::vehicle::LocalOrigin::Fleet => "fleet",
        },
        "obstacles": env.obstacles.items().iter().map(obstacle_json).collect::<Vec<_>>(),
        "water": water,
        "terrain": terrain,
    })
}
