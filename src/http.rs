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
//! | `GET /clock` | | sim time, speed, paused, achieved real-time factor |
//! | `POST /pause`, `POST /resume` | | the clock |
//! | `POST /step` | `{"seconds": 2.0}` | the clock, once the steps ran |
//! | `POST /speed` | `{"speed": 5.0}` | the clock |
//! | `POST /reset` | | the clock (time 0, the scenario's fleet) |

use std::future::Future;
use std::net::SocketAddr;

use axum::extract::rejection::JsonRejection;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::{delete, get, post};
use axum::{Json, Router};
use serde::{Deserialize, Serialize};

use crate::sim::control::{
    Control, ControlError, ControlHandle, SpawnRequest, TeleportRequest, VehicleRef,
};

/// An error answer: a status and `{"error": message}`.
#[derive(Debug)]
pub struct ApiError(StatusCode, String);

impl From<ControlError> for ApiError {
    fn from(e: ControlError) -> Self {
        let code = match e {
            ControlError::BadRequest(_) => StatusCode::BAD_REQUEST,
            ControlError::NotFound(_) => StatusCode::NOT_FOUND,
            ControlError::Conflict(_) => StatusCode::CONFLICT,
            ControlError::Stopped => StatusCode::SERVICE_UNAVAILABLE,
        };
        Self(code, e.to_string())
    }
}

impl From<JsonRejection> for ApiError {
    fn from(e: JsonRejection) -> Self {
        Self(StatusCode::BAD_REQUEST, e.body_text())
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        #[derive(Serialize)]
        struct Body {
            error: String,
        }
        (self.0, Json(Body { error: self.1 })).into_response()
    }
}

type ApiResult<T> = Result<Json<T>, ApiError>;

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
        ApiError(
            StatusCode::BAD_REQUEST,
            format!("expected a system ID in 1..=255, got {sysid:?}"),
        )
    })?;
    Ok(VehicleRef {
        network: q.network,
        sysid,
    })
}

/// The routes, over a handle to the runner.
pub fn router(control: ControlHandle) -> Router {
    Router::new()
        .route(
            "/vehicles",
            get(|State(c): State<ControlHandle>| async move {
                ApiResult::Ok(Json(c.call(Control::Vehicles).await?))
            })
            .post(
                |State(c): State<ControlHandle>,
                 body: Result<Json<SpawnRequest>, JsonRejection>| async move {
                    let Json(req) = body?;
                    let info = c.call(|r| Control::Spawn(req, r)).await?;
                    Ok::<_, ApiError>((StatusCode::CREATED, Json(info)))
                },
            ),
        )
        .route(
            "/vehicles/{sysid}",
            delete(
                |State(c): State<ControlHandle>,
                 Path(sysid): Path<String>,
                 Query(q): Query<NetworkQuery>| async move {
                    let v = vehicle_ref(&sysid, &q)?;
                    ApiResult::Ok(Json(c.call(|r| Control::Remove(v, r)).await?))
                },
            ),
        )
        .route(
            "/vehicles/{sysid}/teleport",
            post(
                |State(c): State<ControlHandle>,
                 Path(sysid): Path<String>,
                 Query(q): Query<NetworkQuery>,
                 body: Result<Json<TeleportRequest>, JsonRejection>| async move {
                    let v = vehicle_ref(&sysid, &q)?;
                    let Json(t) = body?;
                    ApiResult::Ok(Json(c.call(|r| Control::Teleport(v, t, r)).await?))
                },
            ),
        )
        .route(
            "/clock",
            get(|State(c): State<ControlHandle>| async move {
                ApiResult::Ok(Json(c.call(Control::Clock).await?))
            }),
        )
        .route(
            "/pause",
            post(|State(c): State<ControlHandle>| async move {
                ApiResult::Ok(Json(c.call(Control::Pause).await?))
            }),
        )
        .route(
            "/resume",
            post(|State(c): State<ControlHandle>| async move {
                ApiResult::Ok(Json(c.call(Control::Resume).await?))
            }),
        )
        .route(
            "/step",
            post(
                |State(c): State<ControlHandle>,
                 body: Result<Json<StepBody>, JsonRejection>| async move {
                    let Json(b) = body?;
                    ApiResult::Ok(Json(c.call(|r| Control::Step(b.seconds, r)).await?))
                },
            ),
        )
        .route(
            "/speed",
            post(
                |State(c): State<ControlHandle>,
                 body: Result<Json<SpeedBody>, JsonRejection>| async move {
                    let Json(b) = body?;
                    ApiResult::Ok(Json(c.call(|r| Control::Speed(b.speed, r)).await?))
                },
            ),
        )
        .route(
            "/reset",
            post(|State(c): State<ControlHandle>| async move {
                ApiResult::Ok(Json(c.call(Control::Reset).await?))
            }),
        )
        .fallback(|| async {
            ApiError(
                StatusCode::NOT_FOUND,
                "no such route; see the README's control interface section".into(),
            )
        })
        .with_state(control)
}

/// Binds `addr` (the caller passes 127.0.0.1) and returns the bound address
/// and the server future, which runs until `shutdown` resolves.
///
/// # Errors
/// The bind error.
pub async fn serve(
    addr: SocketAddr,
    control: ControlHandle,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<(SocketAddr, impl Future<Output = std::io::Result<()>>)> {
    let listener = tokio::net::TcpListener::bind(addr).await?;
    let local = listener.local_addr()?;
    let server = axum::serve(listener, router(control)).with_graceful_shutdown(shutdown);
    Ok((local, async move { server.await }))
}
