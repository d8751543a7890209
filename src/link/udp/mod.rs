//! UDP links: one socket per vehicle link, bound to a fixed local port,
//! streaming to a fixed remote and to every peer that has sent to it.
//!
//! The send path allocates nothing once warm: frames are encoded straight
//! into one reused buffer per link, packed into datagrams of at most
//! [`MAX_DATAGRAM`] bytes, and the datagrams of one flush leave for every
//! destination in one `sendmmsg(2)` call where the OS has it (Linux,
//! Android, FreeBSD, NetBSD; through `nix`), one `send_to` each elsewhere.
//!
//! Split by path: `send` (encode, pack, flush), `recv` (the receive task),
//! `impairment` (the link's impairment and what it holds back) and
//! `counters`.

mod counters;
mod impairment;
mod recv;
mod send;

pub use counters::{LinkCounters, LinkSnapshot};
pub use recv::{FrameBudget, INBOUND_BURST, INBOUND_RATE_FPS, Inbound};

use smallvec::SmallVec;
use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::link::LinkError;
use crate::link::ids::LinkIndex;
use crate::link::impair::{LinkImpairment, Verdict};
use crate::link::signing::{SigningMode, VehicleSigning};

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

/// The most datagrams a link holds for one `sendmmsg` call: a flush of more
/// (a burst of replies, a backlog released by the impairment) goes out in
/// several calls of at most this many, so a link's buffer stays below
/// `MAX_BATCH * MAX_DATAGRAM` bytes plus one frame.
pub const MAX_BATCH: usize = 8;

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
    /// Where each sealed datagram of `out` ends (at most [`MAX_BATCH`]),
    /// inline: every flush of every link reads it.
    ends: SmallVec<[usize; MAX_BATCH]>,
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
    /// `tap` as the send path reads it: set with it by
    /// [`UdpLink::set_tap`], its only writer, so that a frame sent reads
    /// no shared memory.
    tapping: bool,
    /// Frames queued and not yet added to [`LinkCounters::tx_frames`]
    /// (added on the next transmit, with the datagrams).
    frames_unpublished: u64,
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
            peers: Vec::new(),
            sequence: 0,
            out: Vec::with_capacity(MAX_DATAGRAM + 300),
            ends: SmallVec::new(),
            frame: Vec::new(),
            batched: true,
            index: LinkIndex::GCS,
            signing: VehicleSigning::unassigned(),
            counters: Arc::new(LinkCounters::default()),
            tap: Arc::default(),
            tapping: false,
            frames_unpublished: 0,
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
        self.tapping = on;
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

    /// Sends with one `sendmmsg` call per flush (`true`, the default where
    /// the OS has it: Linux, Android, FreeBSD, NetBSD) or with one
    /// `send_to` per datagram and destination (`false`, and always
    /// elsewhere). Both send the same datagrams in the same order and count
    /// them alike.
    pub fn set_batched(&mut self, on: bool) {
        self.batched = on;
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::dialect::MavMessage;
    use crate::link::ids::{ComponentId, SystemId};
    use crate::link::signing::{SigningKey, Verdict};
    use mavlink::Message;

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

    /// A message sent on both links once (`send_both`) leaves each link's
    /// buffer with the bytes a send on each writes: for every message of
    /// the dialect, with the links' sequence numbers apart, and signed.
    #[tokio::test]
    async fn send_both_writes_what_two_sends_write() {
        let pair = || {
            [LinkIndex::GCS, LinkIndex::API].map(|i| {
                let mut l = UdpLink::bind(addr(0), addr(9)).unwrap();
                l.index = i;
                l
            })
        };
        let (mut once, mut twice) = (pair(), pair());
        for l in [&mut once[1], &mut twice[1]] {
            l.sequence = 200;
        }
        let sysid = SystemId::new(7).expect("a system ID");
        let c = ComponentId::AUTOPILOT1;
        let mut n = 0;
        for id in 0..=u32::from(u16::MAX) {
            if let Some(m) = MavMessage::default_message_from_id(id) {
                UdpLink::send_both(&mut once, sysid, c, &m);
                twice[0].send(sysid, c, &m);
                twice[1].send_untapped(sysid, c, &m);
                n += 1;
            }
        }
        assert!(n > 200);
        for (a, b) in once.iter().zip(&twice) {
            assert_eq!((&a.out, &a.ends, a.sequence), (&b.out, &b.ends, b.sequence));
        }
        // Signed, each link's frame is its own (the signature names it).
        let policy = crate::link::signing::SigningPolicy {
            key: Some(SigningKey::new([5; 32])),
            require: false,
        };
        let signing = VehicleSigning::new(sysid, policy);
        let mut signed = pair().map(|l| {
            let i = l.index;
            l.with_signing(i, Arc::clone(&signing))
        });
        let hb = MavMessage::default_message_from_id(0).expect("HEARTBEAT");
        UdpLink::send_both(&mut signed, sysid, c, &hb);
        for (l, id) in signed.iter().zip([0u8, 1]) {
            assert_eq!(l.out[2] & 1, 1, "signed flag");
            assert_eq!(l.out[l.out.len() - 13], id, "the signature's link ID");
        }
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
