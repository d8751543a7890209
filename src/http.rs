//! The local control endpoint: HTTP with JSON on 127.0.0.1, for what MAVLink
//! has no message for (list, spawn, remove, teleport; pause, resume, step,
//! speed; reset). Every handler turns its request into a
//! [`Control`] command for the runner and waits for the answer; errors come
//! back as `{"error": "..."}` with a status code.
//!
//! | route | body | answer |
//! | --- | --- | --- |
//! | `GET /vehicles` | | every vehicle with its ground-truth state |
//! | `POST /vehicles` | `{"params": "quad", "position_ned_m": [n, e, d], "yaw_deg": 0, "flavor": "px4"}` | the new vehicle's sysid and ports (201) |
//! | `DELETE /vehicles/{sysid}[?network=k]` | | the removed vehicle |
//! | `POST /vehicles/{sysid}/teleport[?network=k]` | `{"position_ned_m": [n, e, d], "yaw_deg": 90}` | its new state |
//! | `GET /vehicles/{sysid}/faults[?network=k]` | | its active faults: `[{"unit": "motor", "type": "off", "instance": 1, "value": 0}]` |
//! | `POST /vehicles/{sysid}/faults[?network=k]` | `{"unit": "motor", "type": "off", "instance": 1, "value": 0}` | its active faults (type `ok` clears) |
//! | `PUT /vehicles/{sysid}/battery[?network=k]` | `{"soc": 0.3}` | its new state (with `battery`) |
//! | `GET /vehicles/{sysid}/link[?network=k]` | | its link impairment: `gcs`/`api` × `up`/`down` channels, `cut`, `outages` |
//! | `PUT /vehicles/{sysid}/link[?network=k]` | `{"preset": "sik", "links": "api", "loss": 0.2, "latency_ms": 200, "jitter_ms": 20, "bandwidth_bytes_per_s": 5760, "queue_bytes": 4096, "burst": {...}, "up": {...}, "down": {...}, "cut": false}` (every key optional; `{}` a perfect link; `{"cut": true}` alone cuts and keeps the rest) | the new impairment (README "Link impairment") |
//! | `GET /clock` | | sim time, speed, paused, achieved real-time factor |
//! | `POST /pause`, `POST /resume` | none, or `{}` | the clock |
//! | `POST /step` | `{"seconds": 2.0}` | the clock, once the steps ran |
//! | `POST /speed` | `{"speed": 5.0}` | the clock |
//! | `POST /reset` | none, or `{}` | the clock (time 0, the scenario's fleet) |
//! | `GET /events?since=N` | | the world events after N |
//!
//! With [`HttpOptions::view`] (`--view`) also the live view's page and
//! routes (`GET /`, `/view/stream`, `/view/world`, `/view/plans`; see
//! [`crate::view`]), behind the same checks.
//!
//! # Fields and their ranges
//!
//! A value outside its range is refused with 400 and an error naming the
//! field; nothing changes.
//!
//! | field | range |
//! | --- | --- |
//! | `position_ned_m` (spawn, teleport) | three finite numbers: north and east within ±1000 km of home, down from −100 km to 0 (not below the flat ground) ([`crate::env::bounds`]) |
//! | `yaw_deg` (spawn, teleport) | finite, −360 … 360° |
//! | `params` (spawn) | a built-in airframe (`quad`, `hexa`, `plane`, `rover`, `rover_skid`, `boat`) or a params file under the scenario's folder (the current folder without a scenario); `..` and symbolic links are resolved first, and a file outside (or a missing path that climbs out of the folder or is absolute) is refused with 403 unless `mavswarm run --allow-params-anywhere` |
//! | `flavor` (spawn) | `px4` or `ardupilot` |
//! | `soc` (battery) | 0 … 1 (the state of charge; the failsafe levels above it re-arm) |
//! | `{sysid}` | 1 … 255 |
//! | `network` | 0 … [`MAX_NETWORK`]; a network the fleet does not have answers 404 |
//! | `unit` (faults) | `gyro`, `accel`, `mag`, `baro`, `gps`, `airspeed`, `battery`, `motor`, `servo`, `rc_signal`, `mavlink_signal`, one the vehicle has (else 400 naming why) |
//! | `type` (faults) | `ok`, `off` (default), `stuck`, `garbage`, `wrong`, `slow`, `delayed`, `intermittent`, one the unit takes |
//! | `instance` (faults) | 0 (all, default) … 16, one the vehicle has |
//! | `value` (faults) | finite, ±10⁶ |
//! | `loss`, `burst.*` (link) | 0 … 1 |
//! | `latency_ms` (link) | 0 … 60 000 ms |
//! | `jitter_ms` (link) | 0 … 10 000 ms |
//! | `bandwidth_bytes_per_s` (link) | 0 (unlimited) or 10 … 10⁹ bytes/s |
//! | `queue_bytes` (link) | 0 … 10⁸ bytes |
//! | `seconds` (step) | > 0 … [`crate::scenario::MAX_DURATION_S`] (10⁶ s) |
//!
//! # What it refuses
//!
//! The endpoint listens on one concrete local address (127.0.0.1 unless
//! `--bind` names another; [`check_bind`] refuses every spelling of "any
//! address", `::ffff:0.0.0.0` included, and any address this machine does
//! not have), and also refuses what a web page could send it (DNS
//! rebinding, cross-origin requests):
//!
//! - a `Host` other than the bound address with its port (`127.0.0.1:PORT`,
//!   `[::1]:PORT`, `192.0.2.7:PORT`), or `localhost:PORT` when that address
//!   is a loopback one: 403;
//! - any request with an `Origin` other than `http://` and one of those
//!   hosts: 403;
//! - a request body whose `Content-Type` is not `application/json`: 415
//!   (routes without a body take an empty body or `{}`);
//! - a body over [`MAX_BODY_BYTES`] (64 KiB): 413;
//! - a body not complete within [`BODY_READ_TIMEOUT`]: 408;
//! - an unknown route: 404; a known route with another method: 405.
//!
//! # Connections
//!
//! At most [`MAX_CONNECTIONS`] (64) connections are served at once. A
//! connection still sending its request (head or body) after
//! [`SLOW_AFTER`] (1 s) is *slow*: one peer address keeps at most
//! [`UNFINISHED_PER_PEER`] (4) unfinished connections once they are slow (a
//! new connection from it closes that peer's oldest slow ones), and when
//! all 64 places are taken, a new connection closes the oldest slow
//! connection of any peer. So slow or idle clients (a slowloris) cannot
//! lock the operator out: a client that sends its request at once always
//! gets a place. Only when all 64 are complete requests waiting for their
//! answer does a new connection get a 503 answer, closed at once (the
//! client may retry). A client has [`HEADER_READ_TIMEOUT`] (5 s) to send its
//! request head, else the connection is closed. Each connection carries one
//! request (no keep-alive).

use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::body::{Body, Bytes};
use axum::extract::{Path, Query, Request, State};
use axum::http::{HeaderMap, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::routing::{delete, get, post, put};
use axum::{Json, Router};
use http_body_util::BodyExt;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::sim::control::{
    BatteryRequest, Control, ControlError, ControlHandle, FaultRequest, LinkRequest, SpawnRequest,
    TeleportRequest, VehicleRef,
};

/// Most connections served at once.
pub const MAX_CONNECTIONS: usize = 64;
/// Most slow connections of one peer address still sending their request;
/// a new one closes the oldest.
pub const UNFINISHED_PER_PEER: usize = 4;
/// A connection still sending its request after this long is slow: a new
/// connection may close it (a request sent at once is never closed so).
pub const SLOW_AFTER: Duration = Duration::from_secs(1);
/// Time a client has to send its request line and headers.
pub const HEADER_READ_TIMEOUT: Duration = Duration::from_secs(5);
/// Time a client has to send its request body.
pub const BODY_READ_TIMEOUT: Duration = Duration::from_secs(10);
/// Largest request body, bytes (64 KiB).
pub const MAX_BODY_BYTES: usize = 64 * 1024;
/// A body over [`MAX_BODY_BYTES`] is still read (and dropped) up to this
/// many bytes before the 413 answer, so that the client, still sending,
/// sees the answer rather than a reset connection.
const DRAIN_MAX_BYTES: usize = 4 * 1024 * 1024;
/// Highest `network` index a request may name (the fleet cap split into
/// networks of 254).
pub const MAX_NETWORK: usize =
    crate::scenario::MAX_VEHICLES.div_ceil(crate::scenario::ports::NETWORK_SIZE);

/// What the endpoint needs to know besides the runner.
#[derive(Debug, Clone)]
pub struct HttpOptions {
    /// The folder params files of `POST /vehicles` must be under (the
    /// scenario's folder).
    pub params_root: PathBuf,
    /// `--allow-params-anywhere`: params files from any folder.
    pub allow_params_anywhere: bool,
    /// `--view`: also serve the live view's page and routes
    /// ([`crate::view`]).
    pub view: bool,
}

/// An error answer: a status and `{"error": message}`.
#[derive(Debug)]
pub struct ApiError(StatusCode, String);

impl From<ControlError> for ApiError {
    fn from(e: ControlError) -> Self {
        let code = match e {
            ControlError::BadRequest(_) => StatusCode::BAD_REQUEST,
            ControlError::Forbidden(_) => StatusCode::FORBIDDEN,
            ControlError::NotFound(_) => StatusCode::NOT_FOUND,
            ControlError::Conflict(_) => StatusCode::CONFLICT,
            ControlError::Stopped => StatusCode::SERVICE_UNAVAILABLE,
        };
        Self(code, e.to_string())
    }
}

#[derive(Serialize)]
struct ErrorBody<'a> {
    error: &'a str,
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.0, Json(ErrorBody { error: &self.1 })).into_response()
    }
}

type ApiResult<T> = Result<Json<T>, ApiError>;

fn bad(message: impl Into<String>) -> ApiError {
    ApiError(StatusCode::BAD_REQUEST, message.into())
}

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
    let sysid = sysid.parse::<u8>().ok().filter(|s| *s > 0).ok_or_else(|| {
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
fn routes(control: ControlHandle, options: HttpOptions) -> Router {
    let view = options.view.then(|| {
        crate::view::static_routes::<AppState>()
            .merge(crate::view::live::routes::<AppState>(control.clone()))
    });
    let state = AppState {
        control,
        options: Arc::new(options),
    };
    let base = view.unwrap_or_default();
    base.route(
        "/vehicles",
        get(|State(s): State<AppState>| async move {
            ApiResult::Ok(Json(s.control.call(Control::Vehicles).await?))
        })
        .post(|State(s): State<AppState>, body: Bytes| async move {
            let mut req: SpawnRequest = json_body(&body)?;
            req.validate()?;
            req.confine_params(&s.options.params_root, s.options.allow_params_anywhere)?;
            // Read and check the params here, off the runner's thread.
            let (name, root) = (req.params.clone(), s.options.params_root.clone());
            let defaults = crate::scenario::flavor_param_defaults(req.flavor);
            let loaded = tokio::task::spawn_blocking(move || {
                crate::airframe::load_with(&name, &root, defaults)
            })
            .await
            .map_err(|e| bad(format!("params: {e}")))?
            .map_err(|e| bad(format!("params: {e}")))?;
            req.loaded = Some(Arc::new(loaded));
            let info = s.control.call(|r| Control::Spawn(req, r)).await?;
            Ok::<_, ApiError>((StatusCode::CREATED, Json(info)))
        }),
    )
    .route(
        "/vehicles/{sysid}",
        delete(
            |State(s): State<AppState>,
             Path(sysid): Path<String>,
             Query(q): Query<NetworkQuery>,
             body: Bytes| async move {
                no_body(&body)?;
                let v = vehicle_ref(&sysid, &q)?;
                ApiResult::Ok(Json(s.control.call(|r| Control::Remove(v, r)).await?))
            },
        ),
    )
    .route(
        "/vehicles/{sysid}/teleport",
        post(
            |State(s): State<AppState>,
             Path(sysid): Path<String>,
             Query(q): Query<NetworkQuery>,
             body: Bytes| async move {
                let v = vehicle_ref(&sysid, &q)?;
                let t: TeleportRequest = json_body(&body)?;
                t.validate()?;
                ApiResult::Ok(Json(s.control.call(|r| Control::Teleport(v, t, r)).await?))
            },
        ),
    )
    .route(
        "/vehicles/{sysid}/faults",
        get(
            |State(s): State<AppState>,
             Path(sysid): Path<String>,
             Query(q): Query<NetworkQuery>| async move {
                let v = vehicle_ref(&sysid, &q)?;
                ApiResult::Ok(Json(s.control.call(|r| Control::Faults(v, r)).await?))
            },
        )
        .post(
            |State(s): State<AppState>,
             Path(sysid): Path<String>,
             Query(q): Query<NetworkQuery>,
             body: Bytes| async move {
                let v = vehicle_ref(&sysid, &q)?;
                let f: FaultRequest = json_body(&body)?;
                let f = f.entry()?;
                ApiResult::Ok(Json(
                    s.control.call(|r| Control::InjectFault(v, f, r)).await?,
                ))
            },
        ),
    )
    .route(
        "/vehicles/{sysid}/link",
        get(
            |State(s): State<AppState>,
             Path(sysid): Path<String>,
             Query(q): Query<NetworkQuery>| async move {
                let v = vehicle_ref(&sysid, &q)?;
                ApiResult::Ok(Json(s.control.call(|r| Control::GetLink(v, r)).await?))
            },
        )
        .put(
            |State(s): State<AppState>,
             Path(sysid): Path<String>,
             Query(q): Query<NetworkQuery>,
             body: Bytes| async move {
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
            },
        ),
    )
    .route(
        "/vehicles/{sysid}/battery",
        put(
            |State(s): State<AppState>,
             Path(sysid): Path<String>,
             Query(q): Query<NetworkQuery>,
             body: Bytes| async move {
                let v = vehicle_ref(&sysid, &q)?;
                let b: BatteryRequest = json_body(&body)?;
                b.validate()?;
                ApiResult::Ok(Json(s.control.call(|r| Control::Battery(v, b, r)).await?))
            },
        ),
    )
    .route(
        "/events",
        get(
            |State(s): State<AppState>, Query(q): Query<EventsQuery>| async move {
                ApiResult::Ok(Json(s.control.call(|r| Control::Events(q.since, r)).await?))
            },
        ),
    )
    .route(
        "/clock",
        get(|State(s): State<AppState>| async move {
            ApiResult::Ok(Json(s.control.call(Control::Clock).await?))
        }),
    )
    .route(
        "/pause",
        post(|State(s): State<AppState>, body: Bytes| async move {
            no_body(&body)?;
            ApiResult::Ok(Json(s.control.call(Control::Pause).await?))
        }),
    )
    .route(
        "/resume",
        post(|State(s): State<AppState>, body: Bytes| async move {
            no_body(&body)?;
            ApiResult::Ok(Json(s.control.call(Control::Resume).await?))
        }),
    )
    .route(
        "/step",
        post(|State(s): State<AppState>, body: Bytes| async move {
            let b: StepBody = json_body(&body)?;
            let max = crate::scenario::MAX_DURATION_S;
            if !(b.seconds.is_finite() && b.seconds <= max) {
                return Err(bad(format!(
                    "seconds: expected a number of seconds in (0, {max}], got {}",
                    b.seconds
                )));
            }
            ApiResult::Ok(Json(s.control.call(|r| Control::Step(b.seconds, r)).await?))
        }),
    )
    .route(
        "/speed",
        post(|State(s): State<AppState>, body: Bytes| async move {
            let b: SpeedBody = json_body(&body)?;
            ApiResult::Ok(Json(s.control.call(|r| Control::Speed(b.speed, r)).await?))
        }),
    )
    .route(
        "/reset",
        post(|State(s): State<AppState>, body: Bytes| async move {
            no_body(&body)?;
            ApiResult::Ok(Json(s.control.call(Control::Reset).await?))
        }),
    )
    .fallback(|| async {
        ApiError(
            StatusCode::NOT_FOUND,
            "no such route; see the README's control interface section".into(),
        )
    })
    .with_state(state)
}

/// `router` behind the endpoint's checks (`Host`, `Origin`, body type and
/// size; JSON errors) for an endpoint bound to `local`: the `Host` must
/// name that address and port (or `localhost` and the port, when it is a
/// loopback address).
pub fn guarded(router: Router, local: SocketAddr) -> Router {
    router.layer(axum::middleware::from_fn_with_state(
        Arc::new(Guard::new(local)),
        guard,
    ))
}

/// Refuses a listening address that is not one concrete address of this
/// machine: every spelling of "any address" (`0.0.0.0`, `::`, the
/// IPv4-mapped `::ffff:0.0.0.0`, `::0.0.0.0`), multicast and broadcast
/// addresses, and one no interface here has. An IPv4-mapped address
/// (`::ffff:127.0.0.1`) comes back as the IPv4 address it maps.
/// (Bracketed and zero-padded spellings never parse as an address.)
///
/// # Errors
/// A message naming the address and what is expected instead.
pub fn check_bind(ip: std::net::IpAddr) -> Result<std::net::IpAddr, String> {
    use std::net::IpAddr;
    let expected = "give one address of this machine (127.0.0.1, or the interface's own address)";
    let c = ip.to_canonical();
    if c.is_unspecified() {
        return Err(format!(
            "--bind: {ip} listens on every interface; {expected}"
        ));
    }
    let why = match c {
        IpAddr::V4(a) if a.is_broadcast() => Some("is the broadcast address"),
        IpAddr::V6(a) if a.segments()[..6] == [0; 6] && !a.is_loopback() => {
            Some("is an IPv4-compatible IPv6 address (deprecated; give the IPv4 address)")
        }
        _ if c.is_multicast() => Some("is a multicast group"),
        _ => None,
    };
    if let Some(why) = why {
        return Err(format!(
            "--bind: {ip} {why}, not one local address; {expected}"
        ));
    }
    if let Err(e) = std::net::TcpListener::bind((c, 0)) {
        return Err(format!(
            "--bind: {ip} is not an address of this machine ({e}); {expected}"
        ));
    }
    Ok(c)
}

/// The names and origins the endpoint answers to.
struct Guard {
    hosts: Vec<String>,
    origins: Vec<String>,
}

impl Guard {
    fn new(local: SocketAddr) -> Self {
        let ip = local.ip().to_canonical();
        let port = local.port();
        let mut names = vec![match ip {
            std::net::IpAddr::V4(a) => a.to_string(),
            std::net::IpAddr::V6(a) => format!("[{a}]"),
        }];
        if ip.is_loopback() {
            names.push("localhost".into());
        }
        let mut hosts: Vec<String> = names.iter().map(|n| format!("{n}:{port}")).collect();
        if port == 80 {
            hosts.extend(names.iter().cloned());
        }
        let origins = hosts.iter().map(|h| format!("http://{h}")).collect();
        Self { hosts, origins }
    }

    /// Why the request's headers are refused, if they are.
    fn check(&self, headers: &HeaderMap) -> Result<(), ApiError> {
        let forbidden = |m: String| ApiError(StatusCode::FORBIDDEN, m);
        let host = headers
            .get(header::HOST)
            .and_then(|h| h.to_str().ok())
            .map(str::to_ascii_lowercase);
        match host {
            Some(h) if self.hosts.contains(&h) => {}
            other => {
                return Err(forbidden(format!(
                    "Host {:?} is not this endpoint: expected {} (the control endpoint \
                     answers local clients only)",
                    other.unwrap_or_default(),
                    self.hosts.join(" or ")
                )));
            }
        }
        if let Some(origin) = headers.get(header::ORIGIN) {
            let o = origin.to_str().unwrap_or("").to_ascii_lowercase();
            if !self.origins.contains(&o) {
                return Err(forbidden(format!(
                    "cross-origin request from Origin {o:?} refused: expected no Origin or {}",
                    self.origins.join(" or ")
                )));
            }
        }
        Ok(())
    }
}

/// `application/json`, with or without parameters (`; charset=utf-8`).
fn is_json(headers: &HeaderMap) -> bool {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .is_some_and(|m| m.trim().eq_ignore_ascii_case("application/json"))
}

/// Reads the whole body: at most [`MAX_BODY_BYTES`], within
/// [`BODY_READ_TIMEOUT`].
async fn read_body(body: Body, declared: Option<u64>) -> Result<Bytes, ApiError> {
    let too_large = || {
        ApiError(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!("request body larger than {MAX_BODY_BYTES} bytes (64 KiB)"),
        )
    };
    let read = async {
        let mut body = body;
        let mut kept = Vec::new();
        let mut seen = 0usize;
        while let Some(frame) = body.frame().await {
            let frame = frame.map_err(|e| bad(format!("reading the request body: {e}")))?;
            if let Ok(data) = frame.into_data() {
                seen = seen.saturating_add(data.len());
                if seen <= MAX_BODY_BYTES {
                    kept.extend_from_slice(&data);
                } else if seen > DRAIN_MAX_BYTES {
                    break;
                }
            }
        }
        if seen > MAX_BODY_BYTES {
            Err(too_large())
        } else {
            Ok(Bytes::from(kept))
        }
    };
    if declared.is_some_and(|n| n > DRAIN_MAX_BYTES as u64) {
        return Err(too_large());
    }
    tokio::time::timeout(BODY_READ_TIMEOUT, read)
        .await
        .unwrap_or_else(|_| {
            Err(ApiError(
                StatusCode::REQUEST_TIMEOUT,
                format!(
                    "request body not complete within {} s",
                    BODY_READ_TIMEOUT.as_secs()
                ),
            ))
        })
}

/// Every request passes here: `Host` and `Origin`, the body's type and
/// size; and every error answer leaves as JSON.
async fn guard(State(g): State<Arc<Guard>>, req: Request, next: Next) -> Response {
    let (parts, body) = req.into_parts();
    if let Err(e) = g.check(&parts.headers) {
        return e.into_response();
    }
    let declared = parts
        .headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    let bytes = match read_body(body, declared).await {
        Ok(b) => b,
        Err(e) => return e.into_response(),
    };
    // The request is complete: its connection is no longer one a new
    // connection may close.
    if let Some(t) = parts.extensions.get::<Arc<Ticket>>() {
        t.finished();
    }
    if !bytes.is_empty() && !is_json(&parts.headers) {
        return ApiError(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            format!(
                "expected Content-Type: application/json for a request body, got {:?}",
                parts
                    .headers
                    .get(header::CONTENT_TYPE)
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or("none")
            ),
        )
        .into_response();
    }
    let (method, path) = (parts.method.clone(), parts.uri.path().to_string());
    let res = next
        .run(Request::from_parts(parts, Body::from(bytes)))
        .await;
    as_json_error(res, &method, &path).await
}

/// An error answer that is not JSON yet (axum's 405, an extractor's
/// rejection) as `{"error": ...}`, status and `Allow` kept.
async fn as_json_error(res: Response, method: &Method, path: &str) -> Response {
    let status = res.status();
    if !(status.is_client_error() || status.is_server_error()) || is_json(res.headers()) {
        return res;
    }
    let allow = res.headers().get(header::ALLOW).cloned();
    let text = axum::body::to_bytes(res.into_body(), 4096)
        .await
        .map(|b| String::from_utf8_lossy(&b).trim().to_string())
        .unwrap_or_default();
    let message = match status {
        StatusCode::METHOD_NOT_ALLOWED => format!(
            "method {method} not allowed on {path}; allowed: {}",
            allowed_methods(path)
        ),
        _ if !text.is_empty() => text,
        _ => status
            .canonical_reason()
            .unwrap_or("error")
            .to_ascii_lowercase(),
    };
    let mut out = ApiError(status, message).into_response();
    if let Some(a) = allow {
        out.headers_mut().insert(header::ALLOW, a);
    }
    out
}

/// The methods of a route, for the 405 message (axum adds the `Allow`
/// header itself, after the middleware).
fn allowed_methods(path: &str) -> &'static str {
    let segs: Vec<&str> = path.trim_matches('/').split('/').collect();
    match segs.as_slice() {
        ["vehicles"] => "GET, POST",
        ["vehicles", _] => "DELETE",
        ["vehicles", _, "faults"] => "GET, POST",
        ["vehicles", _, "battery"] => "PUT",
        ["vehicles", _, "link"] => "GET, PUT",
        ["clock" | "events" | "" | "view.js" | "view.css"] | ["view", _] => "GET",
        _ => "POST",
    }
}

/// The answer to a connection beyond [`MAX_CONNECTIONS`], before it is
/// closed.
fn busy_answer() -> Vec<u8> {
    let body = format!(
        "{{\"error\": \"too many connections (at most {MAX_CONNECTIONS}); try again shortly\"}}"
    );
    format!(
        "HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/json\r\n\
         connection: close\r\ncontent-length: {}\r\n\r\n{body}",
        body.len()
    )
    .into_bytes()
}

/// Binds `addr` (127.0.0.1, or an address [`check_bind`] let through) and returns the bound address
/// and the server future, which runs until `shutdown` resolves.
///
/// The server accepts at most [`MAX_CONNECTIONS`] connections at once,
/// gives each [`HEADER_READ_TIMEOUT`] to send its request head and serves
/// one request per connection (see the module docs).
///
/// # Errors
/// The bind error.
pub async fn serve(
    addr: SocketAddr,
    control: ControlHandle,
    options: HttpOptions,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<(SocketAddr, impl Future<Output = std::io::Result<()>>)> {
    serve_router(addr, |_| routes(control, options), shutdown).await
}

/// Binds `addr` and serves the router `make` builds for the bound port,
/// behind the endpoint's checks ([`guarded`]) and with its connection
/// limits, until `shutdown` resolves (what [`serve`] does for the control
/// routes; `mavswarm view DIR` serves its replay this way). The `Host` it
/// accepts names the bound address ([`guarded`]); the caller checks `addr`
/// with [`check_bind`] first.
///
/// # Errors
/// The bind error.
pub async fn serve_router(
    addr: SocketAddr,
    make: impl FnOnce(u16) -> Router,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<(SocketAddr, impl Future<Output = std::io::Result<()>>)> {
    let listener = tokio::net::TcpListener::bind(addr).await?;
    let local = listener.local_addr()?;
    let app = guarded(make(local.port()), local);
    Ok((local, accept_loop(listener, app, shutdown)))
}

/// The connections served now, and which of them are still unfinished
/// (sending their request), oldest first.
#[derive(Default)]
struct Admission {
    inner: std::sync::Mutex<AdmissionState>,
}

#[derive(Default)]
struct AdmissionState {
    next_id: u64,
    /// Connections alive and not closed by a newer one.
    live: usize,
    /// The unfinished ones, oldest first: id, peer, and what closes it.
    unfinished: std::collections::VecDeque<(
        u64,
        std::net::IpAddr,
        std::time::Instant,
        tokio::sync::oneshot::Sender<()>,
    )>,
    /// Closed by a newer connection, their tasks not ended yet.
    closed: std::collections::HashSet<u64>,
}

/// One admitted connection's place.
struct Ticket {
    id: u64,
    admission: Arc<Admission>,
}

impl Admission {
    /// A place for a new connection from `peer`, and the receiver that
    /// fires when a newer connection closes it; `None` when every place is
    /// a complete request (503).
    fn admit(
        self: &Arc<Self>,
        peer: std::net::IpAddr,
    ) -> Option<(Arc<Ticket>, tokio::sync::oneshot::Receiver<()>)> {
        let peer = peer.to_canonical();
        let now = std::time::Instant::now();
        let mut st = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        // Closes the oldest slow unfinished connection (of `of_peer`, or of
        // anyone); false when there is none.
        let close_oldest = |st: &mut AdmissionState, of_peer: Option<std::net::IpAddr>| {
            let at = st.unfinished.iter().position(|(_, p, t, _)| {
                of_peer.is_none_or(|q| *p == q) && now.duration_since(*t) >= SLOW_AFTER
            });
            match at.and_then(|i| st.unfinished.remove(i)) {
                Some((id, _, _, close)) => {
                    let _ = close.send(());
                    st.closed.insert(id);
                    st.live -= 1;
                    true
                }
                None => false,
            }
        };
        while st
            .unfinished
            .iter()
            .filter(|(_, p, _, _)| *p == peer)
            .count()
            >= UNFINISHED_PER_PEER
        {
            if !close_oldest(&mut st, Some(peer)) {
                break;
            }
        }
        if st.live >= MAX_CONNECTIONS {
            close_oldest(&mut st, None);
        }
        if st.live >= MAX_CONNECTIONS {
            return None;
        }
        let id = st.next_id;
        st.next_id += 1;
        st.live += 1;
        let (tx, rx) = tokio::sync::oneshot::channel();
        st.unfinished.push_back((id, peer, now, tx));
        drop(st);
        Some((
            Arc::new(Ticket {
                id,
                admission: Arc::clone(self),
            }),
            rx,
        ))
    }
}

impl Ticket {
    /// Takes the connection off the unfinished list (its request is in).
    /// False when a newer connection already closed it.
    fn finished(&self) -> bool {
        let mut st = self
            .admission
            .inner
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        match st
            .unfinished
            .iter()
            .position(|(id, _, _, _)| *id == self.id)
        {
            Some(i) => {
                st.unfinished.remove(i);
                true
            }
            None => false,
        }
    }
}

impl Drop for Ticket {
    fn drop(&mut self) {
        let mut st = self
            .admission
            .inner
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if let Some(i) = st
            .unfinished
            .iter()
            .position(|(id, _, _, _)| *id == self.id)
        {
            // Still unfinished (it timed out or hung up): its place goes.
            st.unfinished.remove(i);
            st.live -= 1;
        } else if !st.closed.remove(&self.id) {
            st.live -= 1;
        }
    }
}

async fn accept_loop(
    listener: tokio::net::TcpListener,
    app: Router,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    use hyper_util::rt::{TokioIo, TokioTimer};
    use hyper_util::service::TowerToHyperService;
    let admission = Arc::new(Admission::default());
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let mut shutdown = std::pin::pin!(shutdown);
    let busy = busy_answer();
    loop {
        let stream = tokio::select! {
            r = listener.accept() => match r {
                Ok(s) => s,
                Err(e) => {
                    // Out of file descriptors and the like: the error is
                    // the listener's, not the peer's; back off a moment.
                    tracing::warn!("control endpoint: accept: {e}");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        let (stream, peer) = stream;
        let Some((ticket, closed)) = admission.admit(peer.ip()) else {
            let _ = stream.try_write(&busy);
            drop(stream);
            continue;
        };
        let inner = TowerToHyperService::new(app.clone());
        let t = Arc::clone(&ticket);
        let svc =
            hyper::service::service_fn(move |mut req: hyper::Request<hyper::body::Incoming>| {
                req.extensions_mut().insert(Arc::clone(&t));
                hyper::service::Service::call(&inner, req)
            });
        let mut stop = stop_rx.clone();
        tokio::spawn(async move {
            let _ticket = ticket;
            let conn = hyper::server::conn::http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(HEADER_READ_TIMEOUT)
                .keep_alive(false)
                .serve_connection(TokioIo::new(stream), svc);
            let mut conn = std::pin::pin!(conn);
            tokio::select! {
                r = conn.as_mut() => {
                    if let Err(e) = r {
                        tracing::debug!("control endpoint: connection: {e}");
                    }
                }
                _ = stop.changed() => {
                    conn.as_mut().graceful_shutdown();
                    let _ = conn.await;
                }
                // A newer connection took its place while it was still
                // sending its request: closed.
                Ok(()) = closed => {}
            }
        });
    }
    let _ = stop_tx.send(true);
    Ok(())
}
