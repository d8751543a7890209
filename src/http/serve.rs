//! The accept loop: binds the listener, admits at most
//! [`MAX_CONNECTIONS`] connections (closing slow ones first; see
//! [Connections](super#connections)) and serves one request on each.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;

use super::guard::guarded;
use super::routes::routes;
use super::{HEADER_READ_TIMEOUT, HttpOptions, MAX_CONNECTIONS, SLOW_AFTER, UNFINISHED_PER_PEER};
use crate::sim::control::ControlHandle;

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

/// Binds `addr` (127.0.0.1, or an address [`check_bind`](super::check_bind) let through) and returns the bound address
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
/// with [`check_bind`](super::check_bind) first.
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
pub(super) struct Ticket {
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
    pub(super) fn finished(&self) -> bool {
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

/// Accepts connections until `shutdown` resolves, each served on its own
/// task with `app`; then asks the open ones to finish.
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
