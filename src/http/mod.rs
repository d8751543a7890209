//! The local control endpoint: HTTP with JSON on 127.0.0.1, for what MAVLink
//! has no message for (list, spawn, remove, teleport; pause, resume, step,
//! speed; reset). Every handler turns its request into a
//! [`Control`](crate::sim::control::Control) command for the runner and
//! waits for the answer; errors come back as `{"error": "..."}` with a
//! status code.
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
//!
//! The module's parts: [`routes`] (the handlers and their bodies),
//! [`guard`](mod@guard) (the checks every request passes) and
//! [`serve`](mod@serve) (the accept loop and its connection limits).

use std::path::PathBuf;
use std::time::Duration;

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use crate::sim::control::ControlError;

pub mod guard;
pub mod routes;
pub mod serve;

pub use guard::{check_bind, guarded};
pub use routes::router;
pub use serve::{serve, serve_router};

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

/// A 400 answer with `message`.
fn bad(message: impl Into<String>) -> ApiError {
    ApiError(StatusCode::BAD_REQUEST, message.into())
}
