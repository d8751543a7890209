//! The control endpoint's routes (the table in [the module docs](super)):
//! each handler reads its request, checks it and turns it into a
//! [`Control`] command for the runner.

use crate::link::ids::SystemId;
use std::net::SocketAddr;
use std::sync::Arc;

use axum::body::Bytes;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::IntoResponse;
use axum::routing::{delete, get, post, put};
use axum::{Json, Router};
use serde::Deserialize;
use serde::de::DeserializeOwned;

use super::{ApiError, HttpOptions, MAX_NETWORK, bad, guarded};
use crate::sim::control::{
    BatteryRequest, Control, ControlHandle, FaultRequest, LinkRequest, SpawnRequest,
    TeleportRequest, VehicleRef,
};

type ApiResult<T> = Result<Json<T>, ApiError>;

/// Deserialises a JSON body, naming the field of any error
/// (`flavor: unknown variant ...`).
fn json_body<T: DeserializeOwned>(body: &Bytes) -> Result<T, ApiError> {
    if body.iter().all(u8::is_ascii_whitespace) {
        return Err(bad("expected a JSON object body, got none"));
    }
    let mut de = serde_json::Deserializer::from_slice(body);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path.is_empty() || path == "." {
            bad(format!("invalid JSON body: {inner}"))
        } else {
            bad(format!("{path}: {inner}"))
        }
    })?;
    de.end()
        .map_err(|e| bad(format!("invalid JSON body: {e}")))?;
    Ok(value)
}

/// `PUT /vehicles/{sysid}/link`: the impairment keys and `cut`.
fn link_request(body: &Bytes) -> Result<LinkRequest, ApiError> {
    let mut v: serde_json::Value = json_body(body)?;
    let Some(obj) = v.as_object_mut() else {
        return Err(bad("expected a JSON object body"));
    };
    let cut = match obj.remove("cut") {
        None => None,
        Some(serde_json::Value::Bool(b)) => Some(b),
        Some(other) => return Err(bad(format!("cut: expected true or false, got {other}"))),
    };
    if cut.is_some() && v.as_object().is_some_and(serde_json::Map::is_empty) {
        return Ok(LinkRequest { spec: None, cut });
    }
    let spec = serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path.is_empty() || path == "." {
            bad(format!("invalid body: {inner}"))
        } else {
            bad(format!("{path}: {inner}"))
        }
    })?;
    Ok(LinkRequest {
        spec: Some(spec),
        cut,
    })
}

/// Routes that take no body accept an empty one or `{}`.
fn no_body(body: &Bytes) -> Result<(), ApiError> {
    if body.iter().all(u8::is_ascii_whitespace) {
        return Ok(());
    }
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Empty {}
    json_body::<Empty>(body)
        .map(|_| ())
        .map_err(|e| bad(format!("this route takes no body (or {{}}): {}", e.1)))
}

/// `GET /events?since=N`: the events after sequence number N (0: from
/// the oldest kept).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EventsQuery {
    #[serde(default)]
    since: u64,
}

#[derive(Debug, Deserialize)]
struct NetworkQuery {
    #[serde(default)]
    network: usize,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StepBody {
    seconds: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpeedBody {
    speed: f64,
}

fn vehicle_ref(sysid: &str, q: &NetworkQuery) -> Result<VehicleRef, ApiError> {
    let sysid = sysid
        .parse::<u8>()
        .ok()
        .and_then(SystemId::new)
        .ok_or_else(|| {
            bad(format!(
                "sysid: expected a system ID in 1..=255, got {sysid:?}"
            ))
        })?;
    if q.network > MAX_NETWORK {
        return Err(bad(format!(
            "network: expected a network index in 0..={MAX_NETWORK}, got {}",
            q.network
        )));
    }
    Ok(VehicleRef {
        network: q.network,
        sysid,
    })
}

#[derive(Clone)]
struct AppState {
    control: ControlHandle,
    options: Arc<HttpOptions>,
}

/// The routes, over a handle to the runner, for an endpoint listening on
/// `local` (the `Host` and `Origin` it accepts name that address and port).
pub fn router(control: ControlHandle, options: HttpOptions, local: SocketAddr) -> Router {
    guarded(routes(control, options), local)
}

/// The routes, unguarded.
pub(super) fn routes(control: ControlHandle, options: HttpOptions) -> Router {
    let view = options.view.then(|| {
        crate::view::static_routes::<AppState>()
            .merge(crate::view::live::routes::<AppState>(control.clone()))
    });
    let state = AppState {
        control,
        options: Arc::new(options),
    };
    let base = view.unwrap_or_default();
    base.route("/vehicles", get(list_vehicles).post(spawn_vehicle))
        .route("/vehicles/{sysid}", delete(remove_vehicle))
        .route("/vehicles/{sysid}/teleport", post(teleport))
        .route("/vehicles/{sysid}/faults", get(faults).post(inject_fault))
        .route("/vehicles/{sysid}/link", get(get_link).put(put_link))
        .route("/vehicles/{sysid}/battery", put(battery))
        .route("/events", get(events))
        .route("/clock", get(clock))
        .route("/pause", post(pause))
        .route("/resume", post(resume))
        .route("/step", post(step))
        .route("/speed", post(speed))
        .route("/reset", post(reset))
        .fallback(|| async {
            ApiError(
                StatusCode::NOT_FOUND,
                "no such route; see the README's control interface section".into(),
            )
        })
        .with_state(state)
}

/// `GET /vehicles`.
async fn list_vehicles(State(s): State<AppState>) -> ApiResult<impl serde::Serialize> {
    ApiResult::Ok(Json(s.control.call(Control::Vehicles).await?))
}

/// `POST /vehicles`: the params are read and checked here, off the
/// runner's thread.
async fn spawn_vehicle(
    State(s): State<AppState>,
    body: Bytes,
) -> Result<impl IntoResponse, ApiError> {
    let mut req: SpawnRequest = json_body(&body)?;
    req.validate()?;
    req.confine_params(&s.options.params_root, s.options.allow_params_anywhere)?;
    // Read and check the params here, off the runner's thread.
    let (name, root) = (req.params.clone(), s.options.params_root.clone());
    let defaults = crate::scenario::flavor_param_defaults(req.flavor);
    let loaded =
        tokio::task::spawn_blocking(move || crate::airframe::load_with(&name, &root, defaults))
            .await
            .map_err(|e| bad(format!("params: {e}")))?
            .map_err(|e| bad(format!("params: {e}")))?;
    req.loaded = Some(Arc::new(loaded));
    let info = s.control.call(|r| Control::Spawn(req, r)).await?;
    Ok::<_, ApiError>((StatusCode::CREATED, Json(info)))
}

/// `DELETE /vehicles/{sysid}`.
async fn remove_vehicle(
    State(s): State<AppState>,
    Path(sysid): Path<String>,
    Query(q): Query<NetworkQuery>,
    body: Bytes,
) -> ApiResult<impl serde::Serialize> {
    no_body(&body)?;
    let v = vehicle_ref(&sysid, &q)?;
    ApiResult::Ok(Json(s.control.call(|r| Control::Remove(v, r)).await?))
}

/// `POST /vehicles/{sysid}/teleport`.
async fn teleport(
    State(s): State<AppState>,
    Path(sysid): Path<String>,
    Query(q): Query<NetworkQuery>,
    body: Bytes,
) -> ApiResult<impl serde::Serialize> {
    let v = vehicle_ref(&sysid, &q)?;
    let t: TeleportRequest = json_body(&body)?;
    t.validate()?;
    ApiResult::Ok(Json(s.control.call(|r| Control::Teleport(v, t, r)).await?))
}

/// `GET /vehicles/{sysid}/faults`.
async fn faults(
    State(s): State<AppState>,
    Path(sysid): Path<String>,
    Query(q): Query<NetworkQuery>,
) -> ApiResult<impl serde::Serialize> {
    let v = vehicle_ref(&sysid, &q)?;
    ApiResult::Ok(Json(s.control.call(|r| Control::Faults(v, r)).await?))
}

/// `POST /vehicles/{sysid}/faults`.
async fn inject_fault(
    State(s): State<AppState>,
    Path(sysid): Path<String>,
    Query(q): Query<NetworkQuery>,
    body: Bytes,
) -> ApiResult<impl serde::Serialize> {
    let v = vehicle_ref(&sysid, &q)?;
    let f: FaultRequest = json_body(&body)?;
    let f = f.entry()?;
    ApiResult::Ok(Json(
        s.control.call(|r| Control::InjectFault(v, f, r)).await?,
    ))
}

/// `GET /vehicles/{sysid}/link`.
async fn get_link(
    State(s): State<AppState>,
    Path(sysid): Path<String>,
    Query(q): Query<NetworkQuery>,
) -> ApiResult<impl serde::Serialize> {
    let v = vehicle_ref(&sysid, &q)?;
    ApiResult::Ok(Json(s.control.call(|r| Control::GetLink(v, r)).await?))
}

/// `PUT /vehicles/{sysid}/link`.
async fn put_link(
    State(s): State<AppState>,
    Path(sysid): Path<String>,
    Query(q): Query<NetworkQuery>,
    body: Bytes,
) -> ApiResult<impl serde::Serialize> {
    let v = vehicle_ref(&sysid, &q)?;
    let req = link_request(&body)?;
    if let Some(spec) = &req.spec {
        spec.resolve().map_err(|e| bad(e.to_string()))?;
    }
    ApiResult::Ok(Json(
        s.control
            .call(|r| Control::PutLink(v, Box::new(req), r))
            .await?,
    ))
}

/// `PUT /vehicles/{sysid}/battery`.
async fn battery(
    State(s): State<AppState>,
    Path(sysid): Path<String>,
    Query(q): Query<NetworkQuery>,
    body: Bytes,
) -> ApiResult<impl serde::Serialize> {
    let v = vehicle_ref(&sysid, &q)?;
    let b: BatteryRequest = json_body(&body)?;
    b.validate()?;
    ApiResult::Ok(Json(s.control.call(|r| Control::Battery(v, b, r)).await?))
}

/// `GET /events?since=N`.
async fn events(
    State(s): State<AppState>,
    Query(q): Query<EventsQuery>,
) -> ApiResult<impl serde::Serialize> {
    ApiResult::Ok(Json(s.control.call(|r| Control::Events(q.since, r)).await?))
}

/// `GET /clock`.
async fn clock(State(s): State<AppState>) -> ApiResult<impl serde::Serialize> {
    ApiResult::Ok(Json(s.control.call(Control::Clock).await?))
}

/// `POST /pause`.
async fn pause(State(s): State<AppState>, body: Bytes) -> ApiResult<impl serde::Serialize> {
    no_body(&body)?;
    ApiResult::Ok(Json(s.control.call(Control::Pause).await?))
}

/// `POST /resume`.
async fn resume(State(s): State<AppState>, body: Bytes) -> ApiResult<impl serde::Serialize> {
    no_body(&body)?;
    ApiResult::Ok(Json(s.control.call(Control::Resume).await?))
}

/// `POST /step`.
async fn step(State(s): State<AppState>, body: Bytes) -> ApiResult<impl serde::Serialize> {
    let b: StepBody = json_body(&body)?;
    let max = crate::scenario::MAX_DURATION_S;
    if !(b.seconds.is_finite() && b.seconds <= max) {
        return Err(bad(format!(
            "seconds: expected a number of seconds in (0, {max}], got {}",
            b.seconds
        )));
    }
    ApiResult::Ok(Json(s.control.call(|r| Control::Step(b.seconds, r)).await?))
}

/// `POST /speed`.
async fn speed(State(s): State<AppState>, body: Bytes) -> ApiResult<impl serde::Serialize> {
    let b: SpeedBody = json_body(&body)?;
    ApiResult::Ok(Json(s.control.call(|r| Control::Speed(b.speed, r)).await?))
}

/// `POST /reset`.
async fn reset(State(s): State<AppState>, body: Bytes) -> ApiResult<impl serde::Serialize> {
    no_body(&body)?;
    ApiResult::Ok(Json(s.control.call(Control::Reset).await?))
}
