//! UDP links: one socket per vehicle link, bound to a fixed local port,
//! streaming to a fixed remote and to every peer that has sent to it.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use tokio::sync::mpsc;

use crate::link::LinkError;
use crate::link::codec::{Decoded, Frame, decode, encode_append, encode_raw_command_ack};
use crate::link::dialect::MavMessage;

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

#[cfg(unix)]
thread_local! {
    /// One receive buffer per runtime thread: on Unix a datagram is read
    /// and decoded synchronously once the socket is readable, so thousands
    /// of links need no 64 KiB buffer each.
    static RX: std::cell::RefCell<Vec<u8>> = std::cell::RefCell::new(vec![0u8; RX_BUF]);
}

/// Waits for one datagram and decodes it: its size, sender and frames.
#[cfg(unix)]
async fn recv_decoded(
    s: &Shared,
    _buf: &mut Vec<u8>,
) -> std::io::Result<(usize, SocketAddr, Decoded)> {
    loop {
        let mut ready = s.readable().await?;
        let r = ready.try_io(|inner| {
            RX.with_borrow_mut(|buf| {
                let (n, from) = inner.get_ref().recv_from(buf)?;
                Ok((n, from, decode(&buf[..n])))
            })
        });
        if let Ok(r) = r {
            return r;
        }
    }
}
#[cfg(not(unix))]
async fn recv_decoded(
    s: &Shared,
    buf: &mut Vec<u8>,
) -> std::io::Result<(usize, SocketAddr, Decoded)> {
    buf.resize(RX_BUF, 0);
    let (n, from) = s.recv_from(buf).await?;
    Ok((n, from, decode(&buf[..n])))
}

/// Frames are packed into datagrams of at most this many bytes (below the
/// 1500-byte Ethernet MTU with room for IP and UDP headers).
pub const MAX_DATAGRAM: usize = 1400;

/// Peers silent for this long are dropped (MAVSDK drops remotes after 10 s).
pub const PEER_TIMEOUT: Duration = Duration::from_secs(10);

/// Counters shared between a link's receive task and its owner.
#[derive(Debug, Default)]
pub struct LinkCounters {
    /// Datagrams received.
    pub rx_datagrams: AtomicU64,
    /// Messages decoded.
    pub rx_messages: AtomicU64,
    /// Datagrams that held no valid frame, plus frames that did not decode.
    pub rx_malformed: AtomicU64,
    /// Datagrams sent (each may hold several frames).
    pub tx_datagrams: AtomicU64,
    /// Frames queued for sending.
    pub tx_frames: AtomicU64,
    /// Send errors (nobody listening, buffer full…).
    pub tx_errors: AtomicU64,
}

/// A decoded inbound message and where it came from.
#[derive(Debug)]
pub struct Inbound {
    /// The vehicle's stable ID (its index at creation).
    pub vehicle: u32,
    /// Which of its links (0 GCS, 1 API).
    pub link: usize,
    /// The sender.
    pub from: SocketAddr,
    /// The frame header.
    pub header: mavlink::MavHeader,
    /// The decoded frame.
    pub frame: Frame,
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
    peers: Vec<(SocketAddr, Instant)>,
    sequence: u8,
    /// Frames waiting to go out in one datagram (reused).
    pending: Vec<u8>,
    /// One frame being encoded (reused).
    frame: Vec<u8>,
    /// Counters.
    pub counters: Arc<LinkCounters>,
}

impl UdpLink {
    /// Binds `local`; streams will go to `remote`. Must run inside a tokio
    /// runtime.
    ///
    /// # Errors
    /// [`LinkError::Bind`] naming the address.
    pub fn bind(local: SocketAddr, remote: SocketAddr) -> Result<Self, LinkError> {
        let err = |source: std::io::Error| {
            let hint = if source.kind() == std::io::ErrorKind::AddrInUse {
                " (already in use: is another mavswarm or PX4 SITL running? the scenario's [link] table sets other ports)"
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
            pending: Vec::with_capacity(MAX_DATAGRAM + 300),
            frame: Vec::with_capacity(300),
            counters: Arc::new(LinkCounters::default()),
        })
    }

    /// Remembers `addr` as a peer to answer (refreshing its time).
    pub fn note_peer(&mut self, addr: SocketAddr, now: Instant) {
        if addr == self.remote {
            return;
        }
        match self.peers.iter_mut().find(|(a, _)| *a == addr) {
            Some(p) => p.1 = now,
            None => self.peers.push((addr, now)),
        }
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

    /// Encodes `msg` and queues it for the remote and every peer, without
    /// blocking. Queued frames go out in datagrams of at most
    /// [`MAX_DATAGRAM`] bytes, on [`UdpLink::flush`] or when the next frame
    /// would not fit. Errors are counted, never fatal.
    pub fn send(&mut self, sysid: u8, compid: u8, msg: &MavMessage) {
        self.frame.clear();
        encode_append(&mut self.frame, sysid, compid, self.sequence, msg);
        self.sequence = self.sequence.wrapping_add(1);
        self.queue_frame();
    }

    fn queue_frame(&mut self) {
        self.counters.tx_frames.fetch_add(1, Ordering::Relaxed);
        if !self.pending.is_empty() && self.pending.len() + self.frame.len() > MAX_DATAGRAM {
            self.flush();
        }
        self.pending.extend_from_slice(&self.frame);
    }

    /// Sends the queued frames as one datagram to the remote and every peer.
    pub fn flush(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        for to in std::iter::once(self.remote).chain(self.peers.iter().map(|(a, _)| *a)) {
            let counter = match try_send_to(&self.socket, &self.pending, to) {
                Ok(_) => &self.counters.tx_datagrams,
                Err(_) => &self.counters.tx_errors,
            };
            counter.fetch_add(1, Ordering::Relaxed);
        }
        self.pending.clear();
    }

    /// Queues a COMMAND_ACK for a command ID the dialect does not know.
    pub fn send_raw_ack(&mut self, sysid: u8, compid: u8, command: u16, result: u8, to: (u8, u8)) {
        encode_raw_command_ack(
            &mut self.frame,
            sysid,
            compid,
            self.sequence,
            command,
            result,
            to,
        );
        self.sequence = self.sequence.wrapping_add(1);
        self.queue_frame();
    }

    /// Starts the receive task of this link: every datagram is decoded and
    /// its messages sent to `tx`. Malformed input is counted and dropped.
    pub fn spawn_receiver(
        &self,
        vehicle: u32,
        link: usize,
        tx: mpsc::Sender<Inbound>,
    ) -> tokio::task::JoinHandle<()> {
        let socket = Arc::clone(&self.socket);
        let counters = Arc::clone(&self.counters);
        tokio::spawn(async move {
            let mut buf = Vec::new();
            loop {
                let (_, from, decoded) = match recv_decoded(&socket, &mut buf).await {
                    Ok(r) => r,
                    // ICMP port-unreachable from an earlier send and similar
                    // transient errors: keep listening.
                    Err(_) => {
                        tokio::task::yield_now().await;
                        continue;
                    }
                };
                counters.rx_datagrams.fetch_add(1, Ordering::Relaxed);
                let bad = u64::from(decoded.bad_frames)
                    + u64::from(decoded.frames.is_empty() && decoded.bad_frames == 0);
                counters.rx_malformed.fetch_add(bad, Ordering::Relaxed);
                for (header, frame) in decoded.frames {
                    counters.rx_messages.fetch_add(1, Ordering::Relaxed);
                    let inbound = Inbound {
                        vehicle,
                        link,
                        from,
                        header,
                        frame,
                    };
                    if tx.send(inbound).await.is_err() {
                        return;
                    }
                }
            }
        })
    }
}
