//! UDP links: one socket per vehicle link, bound to a fixed local port,
//! streaming to a fixed remote and to every peer that has sent to it.
//!
//! The send path allocates nothing once warm: frames are encoded straight
//! into one reused buffer per link, packed into datagrams of at most
//! [`MAX_DATAGRAM`] bytes, and the datagrams of one flush leave for every
//! destination in one `sendmmsg(2)` call where the OS has it (Linux,
//! Android, FreeBSD, NetBSD; through `nix`), one `send_to` each elsewhere.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use mavlink::MessageData;

use tokio::sync::mpsc;

use crate::link::LinkError;
use crate::link::codec::{Frame, decode_kept, encode_raw_command_ack};
use crate::link::dialect::{COMMAND_ACK_DATA, MavMessage};
use crate::link::ids::{ComponentId, LinkIndex, SystemId};
use crate::link::impair::{LinkImpairment, MAX_DELAYED, Verdict};
use crate::link::signing::{SetupOutcome, SigningMode, VehicleSigning};

/// The socket as the runtime sees it. On Unix the reactor watches it for
/// reading only: sends are plain non-blocking `sendto` calls, so the write
/// space freed after every datagram does not wake the reactor (with a
/// read+write registration that wake-up cost more than the send itself
/// in fleets of thousands).
#[cfg(unix)]
type Shared = tokio::io::unix::AsyncFd<std::net::UdpSocket>;
#[cfg(not(unix))]
type Shared = tokio::net::UdpSocket;

#[cfg(unix)]
fn share(s: std::net::UdpSocket) -> std::io::Result<Shared> {
    // SAFETY: the `UdpSocket` owns its descriptor, keeps it open until it
    // is dropped (which the `AsyncFd` does first) and always returns the
    // same one from `as_raw_fd`.
    unsafe { tokio::io::unix::AsyncFd::register_with_interest(s, tokio::io::Interest::READABLE) }
        .map_err(std::io::Error::from)
}
#[cfg(not(unix))]
fn share(s: std::net::UdpSocket) -> std::io::Result<Shared> {
    tokio::net::UdpSocket::from_std(s)
}

#[cfg(unix)]
fn try_send_to(s: &Shared, buf: &[u8], to: SocketAddr) -> std::io::Result<usize> {
    s.get_ref().send_to(buf, to)
}
#[cfg(not(unix))]
fn try_send_to(s: &Shared, buf: &[u8], to: SocketAddr) -> std::io::Result<usize> {
    s.try_send_to(buf, to)
}

/// The largest UDP payload.
const RX_BUF: usize = 65_536;

/// The most datagrams a link holds for one `sendmmsg` call: a flush of more
/// (a burst of replies, a backlog released by the impairment) goes out in
/// several calls of at most this many, so a link's buffer stays below
/// `MAX_BATCH * MAX_DATAGRAM` bytes plus one frame.
pub const MAX_BATCH: usize = 8;

#[cfg(any(
    target_os = "linux",
    target_os = "android",
    target_os = "freebsd",
    target_os = "netbsd"
))]
mod mmsg {
    //! The batched send: every (datagram, destination) pair of a flush in
    //! one `sendmmsg(2)` call.

    use std::cell::RefCell;
    use std::io::IoSlice;
    use std::net::SocketAddr;
    use std::os::fd::AsRawFd;
    use std::sync::atomic::{AtomicBool, Ordering};

    use nix::errno::Errno;
    use nix::sys::socket::{MsgFlags, MultiHeaders, SockaddrStorage, sendmmsg};

    use super::{MAX_BATCH, MAX_PEERS};

    /// The most messages (datagram and destination pairs) of one call.
    const MAX_MESSAGES: usize = MAX_BATCH * (1 + MAX_PEERS);

    /// Set once the kernel answered ENOSYS: every link sends one datagram
    /// per call from then on.
    static UNSUPPORTED: AtomicBool = AtomicBool::new(false);

    thread_local! {
        /// The message headers and addresses of one call, per thread (the
        /// runner flushes links on its worker threads): no allocation per
        /// flush, and none per link.
        static SCRATCH: RefCell<(MultiHeaders<SockaddrStorage>, Vec<Option<SockaddrStorage>>)> =
            RefCell::new((
                MultiHeaders::preallocate(MAX_MESSAGES, None),
                Vec::with_capacity(MAX_MESSAGES),
            ));
    }

    /// True while the batched send is worth trying.
    pub(super) fn available() -> bool {
        !UNSUPPORTED.load(Ordering::Relaxed)
    }

    /// Sends each datagram `out[start..end]` of `spans` to every one of
    /// `dests`, datagram by datagram (the order a loop of `send_to` would
    /// take), in as few calls as the kernel takes them. Returns the
    /// messages sent and failed; `None` when the kernel has no
    /// `sendmmsg` (nothing sent: the caller falls back).
    ///
    /// A message the kernel refuses (buffer full, WouldBlock, unreachable)
    /// is counted as failed and the rest are tried after it, as a loop
    /// of `send_to` would.
    pub(super) fn send<S: AsRawFd>(
        socket: &S,
        out: &[u8],
        spans: &[(usize, usize)],
        dests: &[SocketAddr],
    ) -> Option<(u64, u64)> {
        let total = spans.len() * dests.len();
        debug_assert!(total <= MAX_MESSAGES);
        let fd = socket.as_raw_fd();
        SCRATCH.with_borrow_mut(|(headers, addrs)| {
            addrs.clear();
            for _ in spans {
                addrs.extend(dests.iter().map(|d| Some(SockaddrStorage::from(*d))));
            }
            let (mut sent, mut failed) = (0u64, 0u64);
            let mut next = 0;
            while next < total {
                // The I/O slices of the messages still to go, rebuilt on
                // the rare retry after a refused one.
                let mut iov = [[IoSlice::new(&[])]; MAX_MESSAGES];
                for (k, slot) in iov.iter_mut().enumerate().take(total).skip(next) {
                    let (a, b) = spans[k / dests.len()];
                    *slot = [IoSlice::new(&out[a..b])];
                }
                match sendmmsg(
                    fd,
                    headers,
                    &iov[next..total],
                    &addrs[next..total],
                    [],
                    MsgFlags::empty(),
                ) {
                    Ok(done) => {
                        // At least one: the kernel reports an error only
                        // when the first message fails.
                        let n = done.count().max(1);
                        sent += n as u64;
                        next += n;
                    }
                    Err(Errno::ENOSYS) if sent + failed == 0 => {
                        UNSUPPORTED.store(true, Ordering::Relaxed);
                        return None;
                    }
                    Err(_) => {
                        failed += 1;
                        next += 1;
                    }
                }
            }
            Some((sent, failed))
        })
    }
}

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

/// Frames are packed into datagrams of at most this many bytes (below the
/// 1500-byte Ethernet MTU with room for IP and UDP headers).
pub const MAX_DATAGRAM: usize = 1400;

/// Peers silent for this long are dropped (MAVSDK drops remotes after 10 s).
pub const PEER_TIMEOUT: Duration = Duration::from_secs(10);

/// The most peers a link answers besides its fixed remote. A new sender
/// beyond this evicts the peer heard from least recently, so every outbound
/// datagram goes to at most `1 + MAX_PEERS` addresses, however many source
/// ports write to the link. Eight is more than a vehicle's real clients (a
/// GCS, a MAVSDK program, a MAVProxy or a logger or two).
pub const MAX_PEERS: usize = 8;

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

/// Counters shared between a link's receive task and its owner.
#[derive(Debug, Default)]
pub struct LinkCounters {
    /// Datagrams received (dropped ones included).
    pub rx_datagrams: AtomicU64,
    /// Messages decoded and passed on.
    pub rx_messages: AtomicU64,
    /// Datagrams that held no valid frame, plus frames that did not decode.
    pub rx_malformed: AtomicU64,
    /// Unsigned (or MAVLink 1) frames dropped because signing is required.
    pub rx_unsigned: AtomicU64,
    /// Signed frames dropped: wrong key, replayed or stale timestamp.
    pub rx_bad_signature: AtomicU64,
    /// Datagrams dropped undecoded because the link was over its inbound
    /// budget ([`INBOUND_RATE_FPS`], [`INBOUND_BURST`]).
    pub rx_over_budget: AtomicU64,
    /// Decoded messages dropped because the runner's inbound queue was
    /// full.
    pub rx_dropped: AtomicU64,
    /// Messages dropped because the vehicle's link is cut (an injected
    /// MAVLink signal failure).
    pub rx_cut: AtomicU64,
    /// SETUP_SIGNING messages that changed the key.
    pub rx_signing_setups: AtomicU64,
    /// SETUP_SIGNING messages refused (see
    /// [`crate::link::signing::VehicleSigning::setup`]).
    pub rx_signing_refused: AtomicU64,
    /// Receive errors (an ICMP port-unreachable from an earlier send, and
    /// the like); the link keeps listening.
    pub rx_errors: AtomicU64,
    /// Datagrams sent (each may hold several frames).
    pub tx_datagrams: AtomicU64,
    /// Frames queued for sending.
    pub tx_frames: AtomicU64,
    /// Send errors (nobody listening, buffer full…).
    pub tx_errors: AtomicU64,
    /// Outbound datagrams dropped by the link impairment (loss, outage,
    /// cut; [`crate::link::impair`]).
    pub tx_impair_dropped: AtomicU64,
    /// Outbound datagrams dropped on a full impairment queue (bandwidth
    /// queue or [`crate::link::impair::MAX_DELAYED`]).
    pub tx_impair_queue_full: AtomicU64,
    /// Outbound datagrams held back for later delivery (latency or
    /// bandwidth).
    pub tx_impair_delayed: AtomicU64,
    /// Inbound messages dropped by the link impairment (loss, outage, cut).
    pub rx_impair_dropped: AtomicU64,
    /// Inbound messages dropped on a full impairment queue.
    pub rx_impair_queue_full: AtomicU64,
    /// Inbound messages held back for later delivery.
    pub rx_impair_delayed: AtomicU64,
}

/// The counters and state of one link at one moment (for `GET /vehicles`).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct LinkSnapshot {
    /// Datagrams received (dropped ones included).
    pub rx_datagrams: u64,
    /// Messages decoded and passed on.
    pub rx_messages: u64,
    /// Malformed datagrams and frames.
    pub rx_malformed: u64,
    /// Unsigned frames dropped (signing required).
    pub rx_unsigned: u64,
    /// Frames with a bad signature dropped.
    pub rx_bad_signature: u64,
    /// Datagrams dropped over the inbound budget.
    pub rx_over_budget: u64,
    /// Messages dropped on a full inbound queue.
    pub rx_dropped: u64,
    /// Messages dropped while the link was cut by a fault.
    pub rx_cut: u64,
    /// SETUP_SIGNING messages applied.
    pub rx_signing_setups: u64,
    /// SETUP_SIGNING messages refused.
    pub rx_signing_refused: u64,
    /// Receive errors.
    pub rx_errors: u64,
    /// Datagrams sent.
    pub tx_datagrams: u64,
    /// Frames sent.
    pub tx_frames: u64,
    /// Send errors.
    pub tx_errors: u64,
    /// Outbound datagrams dropped by the impairment (loss, outage, cut).
    pub tx_impair_dropped: u64,
    /// Outbound datagrams dropped on a full impairment queue.
    pub tx_impair_queue_full: u64,
    /// Outbound datagrams delayed so far.
    pub tx_impair_delayed: u64,
    /// Outbound datagrams waiting now for their delivery time.
    pub tx_impair_waiting: usize,
    /// Inbound messages dropped by the impairment (loss, outage, cut).
    pub rx_impair_dropped: u64,
    /// Inbound messages dropped on a full impairment queue.
    pub rx_impair_queue_full: u64,
    /// Inbound messages delayed so far.
    pub rx_impair_delayed: u64,
    /// Inbound messages waiting now for their delivery time.
    pub rx_impair_waiting: usize,
    /// True while the link is impaired (anything but perfect).
    pub impaired: bool,
    /// Peers answered now besides the remote (at most [`MAX_PEERS`]).
    pub peers: usize,
    /// `off`, `optional` or `required`.
    pub signing: Option<SigningMode>,
}

impl LinkCounters {
    /// The counters now (`peers` and `signing` left for the link to fill).
    pub fn snapshot(&self) -> LinkSnapshot {
        let l = |c: &AtomicU64| c.load(Ordering::Relaxed);
        LinkSnapshot {
            rx_datagrams: l(&self.rx_datagrams),
            rx_messages: l(&self.rx_messages),
            rx_malformed: l(&self.rx_malformed),
            rx_unsigned: l(&self.rx_unsigned),
            rx_bad_signature: l(&self.rx_bad_signature),
            rx_over_budget: l(&self.rx_over_budget),
            rx_dropped: l(&self.rx_dropped),
            rx_cut: l(&self.rx_cut),
            rx_signing_setups: l(&self.rx_signing_setups),
            rx_signing_refused: l(&self.rx_signing_refused),
            rx_errors: l(&self.rx_errors),
            tx_datagrams: l(&self.tx_datagrams),
            tx_frames: l(&self.tx_frames),
            tx_errors: l(&self.tx_errors),
            tx_impair_dropped: l(&self.tx_impair_dropped),
            tx_impair_queue_full: l(&self.tx_impair_queue_full),
            tx_impair_delayed: l(&self.tx_impair_delayed),
            tx_impair_waiting: 0,
            rx_impair_dropped: l(&self.rx_impair_dropped),
            rx_impair_queue_full: l(&self.rx_impair_queue_full),
            rx_impair_delayed: l(&self.rx_impair_delayed),
            rx_impair_waiting: 0,
            impaired: false,
            peers: 0,
            signing: None,
        }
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

/// One bound UDP link of a vehicle.
#[derive(Debug)]
pub struct UdpLink {
    socket: Arc<Shared>,
    /// The fixed remote.
    pub remote: SocketAddr,
    /// The local address bound (with the port the OS chose when asked for
    /// port 0).
    pub local: SocketAddr,
    /// The local address asked for (the port plan's entry).
    pub requested_local: SocketAddr,
    /// At most [`MAX_PEERS`] peers with the time each was last heard, least
    /// recently heard first.
    peers: Vec<(SocketAddr, Instant)>,
    sequence: u8,
    /// The datagrams of the next flush end to end, then the open datagram
    /// (the frames queued since the last one was sealed). Frames are
    /// encoded straight into it; reused.
    out: Vec<u8>,
    /// Where each sealed datagram of `out` ends (at most [`MAX_BATCH`]).
    ends: Vec<usize>,
    /// One raw COMMAND_ACK being signed (reused; empty until the first).
    frame: Vec<u8>,
    /// Sends with one `sendmmsg` per flush where the OS has it
    /// ([`UdpLink::set_batched`]).
    #[cfg_attr(
        not(any(
            target_os = "linux",
            target_os = "android",
            target_os = "freebsd",
            target_os = "netbsd"
        )),
        allow(dead_code)
    )]
    batched: bool,
    /// Which link of its vehicle: the signature's link ID.
    index: LinkIndex,
    /// The vehicle's signing state (shared with its other link).
    signing: Arc<VehicleSigning>,
    /// Counters.
    pub counters: Arc<LinkCounters>,
    /// True while the link keeps a copy of the frames it sends and
    /// receives (for a recording; shared with its receive task).
    tap: Arc<AtomicBool>,
    /// Frames sent since the last [`UdpLink::drain_tap`], end to end, and
    /// where each ends (reused).
    tapped: Vec<u8>,
    tapped_ends: Vec<usize>,
    /// The next frame is not tapped (a copy of a frame tapped on the
    /// vehicle's other link).
    skip_tap: bool,
    /// The impairment, if the link has one ([`UdpLink::set_impairment`]).
    impair: Option<Box<LinkImpairment>>,
    /// The link clock (simulated time), s ([`UdpLink::set_time`]).
    now_s: f64,
    /// Outbound datagrams waiting for their delivery time, in order.
    delayed_out: VecDeque<(f64, Box<[u8]>)>,
    /// Inbound messages waiting for their delivery time, in order.
    delayed_in: VecDeque<(f64, Inbound)>,
    /// The fate of the last inbound datagram (its other messages share it).
    in_verdict: Verdict,
}

impl UdpLink {
    /// Binds `local`; streams will go to `remote`. Unsigned until
    /// [`UdpLink::with_signing`]. Must run inside a tokio runtime.
    ///
    /// # Errors
    /// [`LinkError::Bind`] naming the address.
    pub fn bind(local: SocketAddr, remote: SocketAddr) -> Result<Self, LinkError> {
        let err = |source: std::io::Error| {
            let hint = if source.kind() == std::io::ErrorKind::AddrInUse {
                " (already in use: is another mavswarm or PX4 SITL running? `run --port-base N` moves the fleet's ports, e.g. --port-base 15540, or the scenario's [link] table sets them)"
            } else {
                ""
            };
            LinkError::Bind {
                addr: local,
                source,
                hint,
            }
        };
        let std_socket = std::net::UdpSocket::bind(local).map_err(err)?;
        std_socket.set_nonblocking(true).map_err(err)?;
        // The address bound: with port 0 the one the OS chose.
        let (requested_local, local) = (local, std_socket.local_addr().map_err(err)?);
        let socket = share(std_socket).map_err(err)?;
        Ok(Self {
            socket: Arc::new(socket),
            remote,
            local,
            requested_local,
            peers: Vec::with_capacity(MAX_PEERS),
            sequence: 0,
            out: Vec::with_capacity(MAX_DATAGRAM + 300),
            ends: Vec::with_capacity(MAX_BATCH),
            frame: Vec::new(),
            batched: true,
            index: LinkIndex::GCS,
            signing: VehicleSigning::unassigned(),
            counters: Arc::new(LinkCounters::default()),
            tap: Arc::default(),
            tapped: Vec::new(),
            tapped_ends: Vec::new(),
            skip_tap: false,
            impair: None,
            now_s: 0.0,
            delayed_out: VecDeque::new(),
            delayed_in: VecDeque::new(),
            in_verdict: Verdict::Deliver(0.0),
        })
    }

    /// Starts (or stops) keeping a copy of every frame sent, for
    /// [`UdpLink::drain_tap`], and of every frame received, in
    /// [`Inbound::raw`]. Off unless set.
    pub fn set_tap(&mut self, on: bool) {
        self.tap.store(on, Ordering::Relaxed);
    }

    /// Hands every frame sent since the last call to `f`, in order.
    pub fn drain_tap(&mut self, mut f: impl FnMut(&[u8])) {
        let mut start = 0;
        for &end in &self.tapped_ends {
            f(&self.tapped[start..end]);
            start = end;
        }
        self.tapped.clear();
        self.tapped_ends.clear();
    }

    /// [`UdpLink::send`] without tapping the frame: for the copy of a
    /// message the vehicle's other link has tapped already.
    pub fn send_untapped(&mut self, sysid: SystemId, compid: ComponentId, msg: &MavMessage) {
        self.skip_tap = true;
        self.send(sysid, compid, msg);
    }

    /// This link as link `index` of a vehicle whose signing state is
    /// `signing` (call before [`UdpLink::spawn_receiver`]).
    pub fn with_signing(mut self, index: LinkIndex, signing: Arc<VehicleSigning>) -> Self {
        self.index = index;
        self.signing = signing;
        self
    }

    /// How the link treats signatures now.
    pub fn signing_mode(&self) -> SigningMode {
        self.signing.mode()
    }

    /// The counters, peer count and signing mode now.
    pub fn snapshot(&self) -> LinkSnapshot {
        LinkSnapshot {
            peers: self.peers.len(),
            signing: Some(self.signing.mode()),
            tx_impair_waiting: self.delayed_out.len(),
            rx_impair_waiting: self.delayed_in.len(),
            impaired: self.impair.is_some(),
            ..self.counters.snapshot()
        }
    }

    /// Impairs the link (or, with `None` or a perfect impairment, makes it
    /// perfect again; datagrams already held back still go out when due).
    pub fn set_impairment(&mut self, impair: Option<LinkImpairment>) {
        self.impair = impair.filter(|i| !i.is_perfect()).map(Box::new);
    }

    /// The impairment, if any.
    pub fn impairment(&self) -> Option<&LinkImpairment> {
        self.impair.as_deref()
    }

    /// Cuts the link (or restores it): every datagram both ways dropped
    /// until called with `false` ([`LinkImpairment::set_cut`]). A perfect
    /// link gets a perfect impairment to hold the cut.
    pub fn set_cut(&mut self, cut: bool, make: impl FnOnce() -> LinkImpairment) {
        match &mut self.impair {
            Some(i) => {
                i.set_cut(cut);
                if i.is_perfect() {
                    self.impair = None;
                }
            }
            None if cut => {
                let mut i = make();
                i.set_cut(true);
                self.impair = Some(Box::new(i));
            }
            None => {}
        }
    }

    /// True while the link is impaired or still holds delayed traffic.
    pub fn has_impairment_work(&self) -> bool {
        self.impair.is_some() || !self.delayed_out.is_empty() || !self.delayed_in.is_empty()
    }

    /// Sets the link clock (simulated time, s). When it goes back (a
    /// reset), everything held back is released at once.
    pub fn set_time(&mut self, now_s: f64) {
        if now_s < self.now_s {
            for d in &mut self.delayed_out {
                d.0 = now_s;
            }
            for d in &mut self.delayed_in {
                d.0 = now_s;
            }
            if let Some(i) = &mut self.impair {
                i.restart();
            }
        }
        self.now_s = now_s;
    }

    /// Sends the outbound datagrams due by the link clock (ahead of the
    /// frames queued and not yet flushed).
    pub fn flush_due(&mut self) {
        self.release_due();
        self.transmit();
    }

    /// Moves the held-back datagrams due by the link clock into the batch,
    /// in order, ahead of the open datagram.
    fn release_due(&mut self) {
        while self.delayed_out.front().is_some_and(|d| d.0 <= self.now_s) {
            if let Some((_, bytes)) = self.delayed_out.pop_front() {
                let at = self.open_start();
                self.out.splice(at..at, bytes.iter().copied());
                self.ends.push(at + bytes.len());
                if self.ends.len() >= MAX_BATCH {
                    self.transmit();
                }
            }
        }
    }

    /// Sends with one `sendmmsg` call per flush (`true`, the default where
    /// the OS has it: Linux, Android, FreeBSD, NetBSD) or with one
    /// `send_to` per datagram and destination (`false`, and always
    /// elsewhere). Both send the same datagrams in the same order and count
    /// them alike.
    pub fn set_batched(&mut self, on: bool) {
        self.batched = on;
    }

    /// Passes an inbound message through the impairment's `up` channel:
    /// `Some` to handle it now, `None` when it was dropped or held back
    /// (counted; held ones come from [`UdpLink::next_due_inbound`]). The
    /// messages of one datagram share the fate of its first.
    pub fn impair_inbound(&mut self, m: Inbound) -> Option<Inbound> {
        let Some(imp) = self.impair.as_deref_mut() else {
            if self.delayed_in.is_empty() {
                return Some(m);
            }
            let at = self.delayed_in.back().map_or(self.now_s, |d| d.0);
            self.delayed_in.push_back((at, m));
            return None;
        };
        if m.datagram_bytes > 0 {
            let blocked = imp.blocked(self.now_s);
            self.in_verdict = imp.up.offer(self.now_s, m.datagram_bytes as usize, blocked);
        }
        let c = &self.counters;
        match self.in_verdict {
            Verdict::Deliver(at) if at <= self.now_s && self.delayed_in.is_empty() => Some(m),
            Verdict::Deliver(at) => {
                if self.delayed_in.len() >= MAX_DELAYED {
                    c.rx_impair_queue_full.fetch_add(1, Ordering::Relaxed);
                } else {
                    c.rx_impair_delayed.fetch_add(1, Ordering::Relaxed);
                    self.delayed_in.push_back((at, m));
                }
                None
            }
            Verdict::Lost | Verdict::Outage => {
                c.rx_impair_dropped.fetch_add(1, Ordering::Relaxed);
                None
            }
            Verdict::QueueFull => {
                c.rx_impair_queue_full.fetch_add(1, Ordering::Relaxed);
                None
            }
        }
    }

    /// The next inbound message held back that is due by the link clock.
    pub fn next_due_inbound(&mut self) -> Option<Inbound> {
        if self.delayed_in.front().is_some_and(|d| d.0 <= self.now_s) {
            self.delayed_in.pop_front().map(|d| d.1)
        } else {
            None
        }
    }

    /// Remembers `addr` as a peer to answer (refreshing its time). The
    /// table is kept in the order peers were last heard, so when it is full
    /// ([`MAX_PEERS`]) the peer heard from least recently makes room and the
    /// newest sender is always answered (even when several arrive with the
    /// same `now`). O(`MAX_PEERS`).
    pub fn note_peer(&mut self, addr: SocketAddr, now: Instant) {
        if addr == self.remote {
            return;
        }
        if let Some(i) = self.peers.iter().position(|(a, _)| *a == addr) {
            self.peers.remove(i);
        } else if self.peers.len() >= MAX_PEERS {
            self.peers.remove(0);
        }
        self.peers.push((addr, now));
    }

    /// Drops peers silent for longer than [`PEER_TIMEOUT`], except the most
    /// recent one: a single client that sent once (a pymavlink `udpout`
    /// script) keeps its telemetry, as with PX4, which answers the last
    /// sender.
    pub fn expire_peers(&mut self, now: Instant) {
        let newest = self.peers.iter().max_by_key(|(_, t)| *t).map(|(a, _)| *a);
        self.peers
            .retain(|(a, t)| Some(*a) == newest || now.duration_since(*t) < PEER_TIMEOUT);
    }

    /// The current peers.
    pub fn peers(&self) -> impl Iterator<Item = SocketAddr> + '_ {
        self.peers.iter().map(|(a, _)| *a)
    }

    /// Encodes `msg` (signed when the vehicle has a key) and queues it for
    /// the remote and every peer, without blocking. Queued frames go out in
    /// datagrams of at most [`MAX_DATAGRAM`] bytes, on [`UdpLink::flush`]
    /// (or once [`MAX_BATCH`] datagrams are waiting). Errors are counted,
    /// never fatal.
    pub fn send(&mut self, sysid: SystemId, compid: ComponentId, msg: &MavMessage) {
        let header = mavlink::MavHeader {
            system_id: u32::from(sysid.get()),
            component_id: compid.0,
            sequence: self.sequence,
        };
        let start = self.out.len();
        self.signing
            .encode_append(self.index, &mut self.out, header, msg);
        self.sequence = self.sequence.wrapping_add(1);
        self.queued(start);
    }

    /// Where the open datagram starts in `out`.
    fn open_start(&self) -> usize {
        self.ends.last().copied().unwrap_or(0)
    }

    /// Books the frame just written at `out[start..]`: taps it, counts it,
    /// and seals the open datagram before it when the frame makes it too
    /// long.
    fn queued(&mut self, start: usize) {
        if !std::mem::take(&mut self.skip_tap) && self.tap.load(Ordering::Relaxed) {
            self.tapped.extend_from_slice(&self.out[start..]);
            self.tapped_ends.push(self.tapped.len());
        }
        self.counters.tx_frames.fetch_add(1, Ordering::Relaxed);
        let open = self.open_start();
        if start > open && self.out.len() - open > MAX_DATAGRAM {
            self.seal(start);
        }
    }

    /// Seals the open datagram at `end` (bytes after it are the next one's
    /// first frame). A perfect link batches it; an impaired one passes it
    /// through its `down` channel first: it goes now, or is held back
    /// until due (sent by [`UdpLink::flush_due`]), or is dropped (counted).
    fn seal(&mut self, end: usize) {
        let start = self.open_start();
        if end <= start {
            return;
        }
        enum Fate {
            Now,
            Hold(f64),
            Drop,
        }
        let c = &self.counters;
        let fate = match self.impair.as_deref_mut() {
            None if self.delayed_out.is_empty() => Fate::Now,
            // Behind what an earlier impairment still holds.
            None => Fate::Hold(self.delayed_out.back().map_or(self.now_s, |d| d.0)),
            Some(imp) => {
                let blocked = imp.blocked(self.now_s);
                match imp.down.offer(self.now_s, end - start, blocked) {
                    Verdict::Deliver(at) if at <= self.now_s && self.delayed_out.is_empty() => {
                        Fate::Now
                    }
                    Verdict::Deliver(at) => {
                        if self.delayed_out.len() >= MAX_DELAYED {
                            c.tx_impair_queue_full.fetch_add(1, Ordering::Relaxed);
                            Fate::Drop
                        } else {
                            c.tx_impair_delayed.fetch_add(1, Ordering::Relaxed);
                            Fate::Hold(at)
                        }
                    }
                    Verdict::Lost | Verdict::Outage => {
                        c.tx_impair_dropped.fetch_add(1, Ordering::Relaxed);
                        Fate::Drop
                    }
                    Verdict::QueueFull => {
                        c.tx_impair_queue_full.fetch_add(1, Ordering::Relaxed);
                        Fate::Drop
                    }
                }
            }
        };
        match fate {
            Fate::Now => {
                self.ends.push(end);
                if self.ends.len() >= MAX_BATCH {
                    self.transmit();
                }
            }
            Fate::Hold(at) => {
                self.delayed_out
                    .push_back((at, self.out[start..end].into()));
                self.out.drain(start..end);
            }
            Fate::Drop => {
                self.out.drain(start..end);
            }
        }
    }

    /// Sends the queued frames (in datagrams of at most [`MAX_DATAGRAM`]
    /// bytes) and the held-back datagrams now due to the remote and every
    /// peer: in one `sendmmsg` call where the OS has it
    /// ([`UdpLink::set_batched`]). An impaired link passes each datagram
    /// through its `down` channel first: it goes now, or is held back until
    /// due (sent by a later flush or [`UdpLink::flush_due`]), or is dropped
    /// (counted).
    pub fn flush(&mut self) {
        self.seal(self.out.len());
        self.release_due();
        self.transmit();
    }

    /// Sends the sealed datagrams to the remote (unless its port is 0: no
    /// fixed remote) and every peer now, datagram by datagram, and keeps
    /// the open one.
    fn transmit(&mut self) {
        let Some(&sealed) = self.ends.last() else {
            return;
        };
        let mut dests = [self.remote; 1 + MAX_PEERS];
        let mut n = 0;
        let remote = Some(self.remote).filter(|r| r.port() != 0);
        for to in remote.into_iter().chain(self.peers.iter().map(|(a, _)| *a)) {
            dests[n] = to;
            n += 1;
        }
        let dests = &dests[..n];
        if !dests.is_empty() {
            let mut spans = [(0, 0); MAX_BATCH];
            let mut a = 0;
            for (span, &b) in spans.iter_mut().zip(&self.ends) {
                *span = (a, b);
                a = b;
            }
            let spans = &spans[..self.ends.len()];
            let (sent, failed) = self
                .send_batched(spans, dests)
                .unwrap_or_else(|| self.send_each(spans, dests));
            let c = &self.counters;
            if sent > 0 {
                c.tx_datagrams.fetch_add(sent, Ordering::Relaxed);
            }
            if failed > 0 {
                c.tx_errors.fetch_add(failed, Ordering::Relaxed);
            }
        }
        self.out.drain(..sealed);
        self.ends.clear();
    }

    /// [`mmsg::send`] when batched and supported (`None` otherwise).
    #[cfg(any(
        target_os = "linux",
        target_os = "android",
        target_os = "freebsd",
        target_os = "netbsd"
    ))]
    fn send_batched(&self, spans: &[(usize, usize)], dests: &[SocketAddr]) -> Option<(u64, u64)> {
        // One message (the usual flush: a tick's frames in one datagram to
        // the remote) is one call either way, and `send_to` is the cheaper.
        if !self.batched || spans.len() * dests.len() < 2 || !mmsg::available() {
            return None;
        }
        mmsg::send(self.socket.get_ref(), &self.out, spans, dests)
    }
    #[cfg(not(any(
        target_os = "linux",
        target_os = "android",
        target_os = "freebsd",
        target_os = "netbsd"
    )))]
    fn send_batched(&self, _: &[(usize, usize)], _: &[SocketAddr]) -> Option<(u64, u64)> {
        None
    }

    /// The portable send: one `send_to` per datagram and destination.
    /// Returns the messages sent and failed.
    fn send_each(&self, spans: &[(usize, usize)], dests: &[SocketAddr]) -> (u64, u64) {
        let (mut sent, mut failed) = (0, 0);
        for &(a, b) in spans {
            for &to in dests {
                match try_send_to(&self.socket, &self.out[a..b], to) {
                    Ok(_) => sent += 1,
                    Err(_) => failed += 1,
                }
            }
        }
        (sent, failed)
    }

    /// Queues a COMMAND_ACK for a command ID the dialect does not know
    /// (signed when the vehicle has a key).
    pub fn send_raw_ack(
        &mut self,
        sysid: SystemId,
        compid: ComponentId,
        command: u16,
        result: u8,
        to: (u8, u8),
    ) {
        encode_raw_command_ack(
            &mut self.frame,
            sysid.get(),
            compid.0,
            self.sequence,
            command,
            result,
            to,
        );
        self.signing
            .sign_raw(self.index, &mut self.frame, COMMAND_ACK_DATA::EXTRA_CRC);
        self.sequence = self.sequence.wrapping_add(1);
        let start = self.out.len();
        self.out.extend_from_slice(&self.frame);
        self.queued(start);
    }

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
        let socket = Arc::clone(&self.socket);
        let counters = Arc::clone(&self.counters);
        let signing = Arc::clone(&self.signing);
        let tap = Arc::clone(&self.tap);
        let index = self.index;
        tokio::spawn(async move {
            let mut buf = Vec::new();
            let mut last_logged: Option<tokio::time::Instant> = None;
            let mut budget =
                FrameBudget::new(INBOUND_RATE_FPS, INBOUND_BURST, tokio::time::Instant::now());
            loop {
                let got = recv_with(&socket, &mut buf, |bytes, from| {
                    if !budget.admit(tokio::time::Instant::now()) {
                        return (from, None);
                    }
                    let checker = signing.checker(index);
                    let decoded = decode_kept(bytes, Some(&checker), tap.load(Ordering::Relaxed));
                    budget.spend(decoded.frames_seen());
                    (from, Some((decoded, bytes.len())))
                })
                .await;
                let (from, decoded) = match got {
                    Ok(r) => r,
                    // ICMP port-unreachable from an earlier send and similar
                    // transient errors: keep listening.
                    // Counted, and logged at most every RX_ERROR_LOG_EVERY.
                    Err(e) => {
                        counters.rx_errors.fetch_add(1, Ordering::Relaxed);
                        let now = tokio::time::Instant::now();
                        if last_logged.is_none_or(|t| now.duration_since(t) >= RX_ERROR_LOG_EVERY) {
                            last_logged = Some(now);
                            tracing::warn!(
                                "vehicle {vehicle} link {link}: receive error: {e} ({} so far)",
                                counters.rx_errors.load(Ordering::Relaxed)
                            );
                        }
                        tokio::task::yield_now().await;
                        continue;
                    }
                };
                counters.rx_datagrams.fetch_add(1, Ordering::Relaxed);
                let Some((decoded, decoded_len)) = decoded else {
                    counters.rx_over_budget.fetch_add(1, Ordering::Relaxed);
                    continue;
                };
                let add = |c: &AtomicU64, n: u32| {
                    if n > 0 {
                        c.fetch_add(u64::from(n), Ordering::Relaxed);
                    }
                };
                let empty = decoded.frames_seen() == 0;
                add(
                    &counters.rx_malformed,
                    decoded.bad_frames + u32::from(empty),
                );
                add(&counters.rx_unsigned, decoded.unsigned);
                add(&counters.rx_bad_signature, decoded.bad_signature);
                for (_, setup, signed) in &decoded.setup_signing {
                    let c = match signing.setup(setup, from, *signed) {
                        SetupOutcome::Applied => &counters.rx_signing_setups,
                        SetupOutcome::Refused => &counters.rx_signing_refused,
                    };
                    c.fetch_add(1, Ordering::Relaxed);
                }
                let mut raw = decoded.raw.into_iter();
                let mut datagram_bytes = u32::try_from(decoded_len).unwrap_or(u32::MAX);
                for (header, frame) in decoded.frames {
                    let inbound = Inbound {
                        vehicle,
                        link,
                        from,
                        header,
                        frame,
                        raw: raw.next(),
                        datagram_bytes: std::mem::take(&mut datagram_bytes),
                    };
                    match tx.try_send(inbound) {
                        Ok(()) => counters.rx_messages.fetch_add(1, Ordering::Relaxed),
                        Err(mpsc::error::TrySendError::Full(_)) => {
                            counters.rx_dropped.fetch_add(1, Ordering::Relaxed)
                        }
                        Err(mpsc::error::TrySendError::Closed(_)) => return,
                    };
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::signing::{SigningKey, Verdict};

    fn addr(port: u16) -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], port))
    }

    #[tokio::test]
    async fn peer_table_keeps_the_newest_up_to_the_cap() {
        let mut l = UdpLink::bind(addr(0), addr(9)).unwrap();
        let t0 = Instant::now();
        for k in 0..200u16 {
            l.note_peer(addr(10_000 + k), t0 + Duration::from_millis(u64::from(k)));
        }
        let peers: Vec<_> = l.peers().collect();
        assert_eq!(peers.len(), MAX_PEERS);
        for k in 200 - MAX_PEERS as u16..200 {
            assert!(peers.contains(&addr(10_000 + k)), "newest {k} kept");
        }
        assert!(!peers.contains(&addr(10_000)), "oldest evicted");
        // A peer heard again is refreshed, not added twice.
        l.note_peer(addr(10_199), t0 + Duration::from_secs(1));
        assert_eq!(l.peers().count(), MAX_PEERS);
        // Same-time arrivals: the first of them goes first.
        let t1 = t0 + Duration::from_secs(2);
        for k in 0..MAX_PEERS as u16 + 3 {
            l.note_peer(addr(20_000 + k), t1);
        }
        let peers: Vec<_> = l.peers().collect();
        assert_eq!(peers[0], addr(20_003));
        assert_eq!(*peers.last().unwrap(), addr(20_000 + MAX_PEERS as u16 + 2));
        // The remote is never a peer.
        l.note_peer(addr(9), t0);
        assert!(!l.peers().any(|a| a == addr(9)));
    }

    #[test]
    fn budget_counts_frames_and_refills() {
        let t0 = tokio::time::Instant::now();
        let mut b = FrameBudget::new(100.0, 10.0, t0);
        assert!(b.admit(t0));
        b.spend(100); // a datagram of 100 frames: deep in debt
        assert!(!b.admit(t0 + Duration::from_millis(500)));
        // 0.5 s + 0.5 s at 100/s repays the debt of 90 and more.
        assert!(b.admit(t0 + Duration::from_secs(1)));
        // The bucket never holds more than the burst.
        let mut b = FrameBudget::new(100.0, 10.0, t0);
        assert!(b.admit(t0 + Duration::from_secs(100)));
        for _ in 0..10 {
            b.spend(1);
        }
        assert!(!b.admit(t0 + Duration::from_secs(100)));
    }

    #[tokio::test]
    async fn raw_acks_are_signed_when_the_vehicle_has_a_key() {
        let policy = crate::link::signing::SigningPolicy {
            key: Some(SigningKey::new([5; 32])),
            require: true,
        };
        let mut l = UdpLink::bind(addr(0), addr(9))
            .unwrap()
            .with_signing(LinkIndex::API, VehicleSigning::new(SystemId::MIN, policy));
        assert_eq!(l.signing_mode(), SigningMode::Required);
        l.send_raw_ack(SystemId::MIN, ComponentId::AUTOPILOT1, 400, 3, (255, 190));
        let frame = l.out.clone();
        assert_eq!(frame[2] & 1, 1, "signed flag");
        let raw = mavlink::MavlinkReader::new(&frame[..])
            .read_any_raw_message::<MavMessage>()
            .unwrap();
        let peer = VehicleSigning::new(SystemId::new(9).expect("a system ID"), policy);
        assert_eq!(
            peer.checker(LinkIndex::API).check(&raw),
            Verdict::Accept { signed: true }
        );
        let d = crate::link::codec::decode(&frame);
        assert_eq!(d.frames.len(), 1, "{d:?}");
    }
}
