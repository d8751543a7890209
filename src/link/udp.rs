//! UDP links: one socket per vehicle link, bound to a fixed local port,
//! streaming to a fixed remote and to every peer that has sent to it.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use tokio::net::UdpSocket;
use tokio::sync::mpsc;

use crate::link::LinkError;
use crate::link::codec::{Frame, decode, encode, encode_raw_command_ack};
use crate::link::dialect::MavMessage;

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
    /// Datagrams sent.
    pub tx_datagrams: AtomicU64,
    /// Send errors (nobody listening, buffer full…).
    pub tx_errors: AtomicU64,
}

/// A decoded inbound message and where it came from.
#[derive(Debug)]
pub struct Inbound {
    /// Index of the vehicle in the fleet.
    pub vehicle: usize,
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
    socket: Arc<UdpSocket>,
    /// The fixed remote.
    pub remote: SocketAddr,
    /// The local address.
    pub local: SocketAddr,
    peers: Vec<(SocketAddr, Instant)>,
    sequence: u8,
    buf: Vec<u8>,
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
        let socket = UdpSocket::from_std(std_socket).map_err(err)?;
        Ok(Self {
            socket: Arc::new(socket),
            remote,
            local,
            peers: Vec::new(),
            sequence: 0,
            buf: Vec::with_capacity(300),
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

    /// Encodes and sends `msg` to the remote and every peer, without
    /// blocking. Errors are counted, never fatal.
    pub fn send(&mut self, sysid: u8, compid: u8, msg: &MavMessage) {
        encode(&mut self.buf, sysid, compid, self.sequence, msg);
        self.sequence = self.sequence.wrapping_add(1);
        self.send_buf();
    }

    fn send_buf(&self) {
        for to in std::iter::once(self.remote).chain(self.peers.iter().map(|(a, _)| *a)) {
            let counter = match self.socket.try_send_to(&self.buf, to) {
                Ok(_) => &self.counters.tx_datagrams,
                Err(_) => &self.counters.tx_errors,
            };
            counter.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Sends a COMMAND_ACK for a command ID the dialect does not know.
    pub fn send_raw_ack(&mut self, sysid: u8, compid: u8, command: u16, result: u8, to: (u8, u8)) {
        encode_raw_command_ack(
            &mut self.buf,
            sysid,
            compid,
            self.sequence,
            command,
            result,
            to,
        );
        self.sequence = self.sequence.wrapping_add(1);
        self.send_buf();
    }

    /// Starts the receive task of this link: every datagram is decoded and
    /// its messages sent to `tx`. Malformed input is counted and dropped.
    pub fn spawn_receiver(
        &self,
        vehicle: usize,
        link: usize,
        tx: mpsc::Sender<Inbound>,
    ) -> tokio::task::JoinHandle<()> {
        let socket = Arc::clone(&self.socket);
        let counters = Arc::clone(&self.counters);
        tokio::spawn(async move {
            let mut buf = vec![0u8; 65_536];
            loop {
                let (n, from) = match socket.recv_from(&mut buf).await {
                    Ok(r) => r,
                    // ICMP port-unreachable from an earlier send and similar
                    // transient errors: keep listening.
                    Err(_) => {
                        tokio::task::yield_now().await;
                        continue;
                    }
                };
                counters.rx_datagrams.fetch_add(1, Ordering::Relaxed);
                let decoded = decode(&buf[..n]);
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
