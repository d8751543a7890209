//! The checks every request passes before its route (`Host`, `Origin`,
//! body type, size and time; see [What it refuses](super#what-it-refuses)),
//! every error answer as JSON, and the check of the listening address.

use std::net::SocketAddr;
use std::sync::Arc;

use axum::Router;
use axum::body::{Body, Bytes};
use axum::extract::{Request, State};
use axum::http::{HeaderMap, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use http_body_util::BodyExt;

use super::serve::Ticket;
use super::{ApiError, BODY_READ_TIMEOUT, DRAIN_MAX_BYTES, MAX_BODY_BYTES, bad};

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
