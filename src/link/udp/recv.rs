//! The receive path: one task per link reads datagrams, admits them
//! through a frame budget, decodes them, checks their signatures and
//! queues their messages for the runner ([`Inbound`]).

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use tokio::sync::mpsc;

use super::{LinkCounters, Shared, UdpLink};
use crate::link::codec::{Decoded, Frame, decode_kept};
use crate::link::ids::LinkIndex;
use crate::link::signing::SetupOutcome;
use crate::link::signing::VehicleSigning;

/// The largest UDP payload.
const RX_BUF: usize = 65_536;

#[cfg(unix)]
thread_local! {
    /// One receive buffer per runtime thread: on Unix a datagram is read
    /// and decoded synchronously once the socket is readable, so thousands
    /// of links need no 64 KiB buffer each.
    static RX: std::cell::RefCell<Vec<u8>> = std::cell::RefCell::new(vec![0u8; RX_BUF]);
}

/// Waits for one datagram and hands its bytes and sender to `f` (on Unix
/// in the thread's shared buffer, without a copy).
#[cfg(unix)]
async fn recv_with<R>(
    s: &Shared,
    _buf: &mut Vec<u8>,
    mut f: impl FnMut(&[u8], SocketAddr) -> R,
) -> std::io::Result<R> {
    loop {
        let mut ready = s.readable().await?;
        let r = ready.try_io(|inner| {
            RX.with_borrow_mut(|buf| {
                let (n, from) = inner.get_ref().recv_from(buf)?;
                Ok(f(&buf[..n], from))
            })
        });
        if let Ok(r) = r {
            return r;
        }
    }
}

#[cfg(not(unix))]
async fn recv_with<R>(
    s: &Shared,
    buf: &mut Vec<u8>,
    mut f: impl FnMut(&[u8], SocketAddr) -> R,
) -> std::io::Result<R> {
    buf.resize(RX_BUF, 0);
    let (n, from) = s.recv_from(buf).await?;
    Ok(f(&buf[..n], from))
}

/// Receive errors of one link are logged at most this often.
const RX_ERROR_LOG_EVERY: Duration = Duration::from_secs(10);

/// Frames per second a link accepts on average (wall time). Above it,
/// datagrams are dropped before decoding and counted in
/// [`LinkCounters::rx_over_budget`]. Real clients stay far below: offboard
/// setpoints at 100 Hz with a heartbeat and a few commands are ~110
/// frames/s, a MAVProxy `param load` of 1000 parameters ~1000 frames in a
/// burst, a MAVSDK mission upload one item per round trip.
pub const INBOUND_RATE_FPS: f64 = 2000.0;

/// Frames a link accepts at once after being quiet (the token bucket's
/// depth): a whole `param load` or mission upload burst fits.
pub const INBOUND_BURST: f64 = 1000.0;

/// A token bucket that counts frames: each datagram is let in while the
/// bucket holds a token and then costs the frames it held (the balance may
/// go negative, so a datagram of 100 frames costs 100).
#[derive(Debug, Clone, Copy)]
pub struct FrameBudget {
    tokens: f64,
    last: tokio::time::Instant,
    rate: f64,
    burst: f64,
}

impl FrameBudget {
    /// A full bucket of `burst` frames refilled at `rate` frames/s.
    pub fn new(rate: f64, burst: f64, now: tokio::time::Instant) -> Self {
        Self {
            tokens: burst,
            last: now,
            rate,
            burst,
        }
    }

    /// True when a datagram arriving `now` may be decoded.
    pub fn admit(&mut self, now: tokio::time::Instant) -> bool {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = now;
        self.tokens = (self.tokens + dt * self.rate).min(self.burst);
        self.tokens >= 1.0
    }

    /// Takes the cost of a decoded datagram (at least one frame).
    pub fn spend(&mut self, frames: u32) {
        self.tokens -= f64::from(frames.max(1));
    }
}

/// A decoded inbound message and where it came from.
#[derive(Debug)]
pub struct Inbound {
    /// The vehicle's stable ID (its index at creation).
    pub vehicle: u32,
    /// Which of its links.
    pub link: LinkIndex,
    /// The sender.
    pub from: SocketAddr,
    /// The frame header.
    pub header: mavlink::MavHeader,
    /// The decoded frame.
    pub frame: Frame,
    /// Its raw bytes, while the link is tapped ([`UdpLink::set_tap`]).
    pub raw: Option<Box<[u8]>>,
    /// The size of the datagram it came in, bytes, on the datagram's first
    /// message; 0 on the others (they share the first one's fate under
    /// [`crate::link::impair`]).
    pub datagram_bytes: u32,
}

impl UdpLink {
    /// Starts the receive task of this link: every datagram within the
    /// link's inbound budget is decoded, its signatures checked, and its
    /// messages sent to `tx`. Everything dropped is counted: malformed
    /// input, unsigned or badly signed frames, datagrams over the budget
    /// (dropped undecoded), and messages that find the inbound queue full
    /// (the task never waits on the queue, so one flooding link cannot hold
    /// the others back). SETUP_SIGNING is handled here, not by the runner.
    pub fn spawn_receiver(
        &self,
        vehicle: u32,
        link: LinkIndex,
        tx: mpsc::Sender<Inbound>,
    ) -> tokio::task::JoinHandle<()> {
        let receiver = Receiver {
            socket: Arc::clone(&self.socket),
            counters: Arc::clone(&self.counters),
            signing: Arc::clone(&self.signing),
            tap: Arc::clone(&self.tap),
            index: self.index,
            vehicle,
            link,
            tx,
            last_logged: None,
        };
        tokio::spawn(receiver.run())
    }
}

/// The state of one link's receive task.
struct Receiver {
    socket: Arc<Shared>,
    counters: Arc<LinkCounters>,
    signing: Arc<VehicleSigning>,
    tap: Arc<AtomicBool>,
    /// The link's own index (its signatures' link ID).
    index: LinkIndex,
    vehicle: u32,
    /// The link the messages are stamped with.
    link: LinkIndex,
    tx: mpsc::Sender<Inbound>,
    /// When a receive error was last logged.
    last_logged: Option<tokio::time::Instant>,
}

impl Receiver {
    /// Receives until the inbound queue closes.
    async fn run(mut self) {
        let mut buf = Vec::new();
        let mut budget =
            FrameBudget::new(INBOUND_RATE_FPS, INBOUND_BURST, tokio::time::Instant::now());
        loop {
            let (signing, tap) = (&self.signing, &self.tap);
            let got = recv_with(&self.socket, &mut buf, |bytes, from| {
                if !budget.admit(tokio::time::Instant::now()) {
                    return (from, None);
                }
                let checker = signing.checker(self.index);
                let decoded = decode_kept(bytes, Some(&checker), tap.load(Ordering::Relaxed));
                budget.spend(decoded.frames_seen());
                (from, Some((decoded, bytes.len())))
            })
            .await;
            let (from, decoded) = match got {
                Ok(r) => r,
                // ICMP port-unreachable from an earlier send and similar
                // transient errors: keep listening.
                Err(e) => {
                    self.receive_error(&e);
                    tokio::task::yield_now().await;
                    continue;
                }
            };
            self.counters.rx_datagrams.fetch_add(1, Ordering::Relaxed);
            let Some((decoded, decoded_len)) = decoded else {
                self.counters.rx_over_budget.fetch_add(1, Ordering::Relaxed);
                continue;
            };
            self.count_drops(&decoded);
            self.setup_signing(&decoded, from);
            if !self.forward(decoded, decoded_len, from) {
                return;
            }
        }
    }

    /// Counts a receive error, and logs it at most every
    /// [`RX_ERROR_LOG_EVERY`].
    fn receive_error(&mut self, e: &std::io::Error) {
        let counters = &self.counters;
        counters.rx_errors.fetch_add(1, Ordering::Relaxed);
        let now = tokio::time::Instant::now();
        if self
            .last_logged
            .is_none_or(|t| now.duration_since(t) >= RX_ERROR_LOG_EVERY)
        {
            self.last_logged = Some(now);
            tracing::warn!(
                "vehicle {} link {}: receive error: {e} ({} so far)",
                self.vehicle,
                self.link,
                counters.rx_errors.load(Ordering::Relaxed)
            );
        }
    }

    /// Counts what decoding dropped: malformed input (an empty datagram
    /// too), unsigned and badly signed frames.
    fn count_drops(&self, decoded: &Decoded) {
        let add = |c: &AtomicU64, n: u32| {
            if n > 0 {
                c.fetch_add(u64::from(n), Ordering::Relaxed);
            }
        };
        let counters = &self.counters;
        let empty = decoded.frames_seen() == 0;
        add(
            &counters.rx_malformed,
            decoded.bad_frames + u32::from(empty),
        );
        add(&counters.rx_unsigned, decoded.unsigned);
        add(&counters.rx_bad_signature, decoded.bad_signature);
    }

    /// Hands the datagram's SETUP_SIGNING messages to the signing state,
    /// counting what it applied and refused.
    fn setup_signing(&self, decoded: &Decoded, from: SocketAddr) {
        for (_, setup, signed) in &decoded.setup_signing {
            let c = match self.signing.setup(setup, from, *signed) {
                SetupOutcome::Applied => &self.counters.rx_signing_setups,
                SetupOutcome::Refused => &self.counters.rx_signing_refused,
            };
            c.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Queues the datagram's messages for the runner (a full queue drops
    /// and counts them); false once the queue is closed.
    fn forward(&self, decoded: Decoded, decoded_len: usize, from: SocketAddr) -> bool {
        let counters = &self.counters;
        let mut raw = decoded.raw.into_iter();
        let mut datagram_bytes = u32::try_from(decoded_len).unwrap_or(u32::MAX);
        for (header, frame) in decoded.frames {
            let inbound = Inbound {
                vehicle: self.vehicle,
                link: self.link,
                from,
                header,
                frame,
                raw: raw.next(),
                datagram_bytes: std::mem::take(&mut datagram_bytes),
            };
            match self.tx.try_send(inbound) {
                Ok(()) => counters.rx_messages.fetch_add(1, Ordering::Relaxed),
                Err(mpsc::error::TrySendError::Full(_)) => {
                    counters.rx_dropped.fetch_add(1, Ordering::Relaxed)
                }
                Err(mpsc::error::TrySendError::Closed(_)) => return false,
            };
        }
        true
    }
}
