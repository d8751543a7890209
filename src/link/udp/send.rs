//! The send path: frames encoded into the link's buffer, packed into
//! datagrams of at most [`MAX_DATAGRAM`] bytes, and flushed to the remote
//! and every peer (one `sendmmsg(2)` call where the OS has it).

use std::net::SocketAddr;
use std::sync::atomic::Ordering;

use mavlink::{Message, MessageData};

use super::{MAX_BATCH, MAX_DATAGRAM, MAX_PEERS, UdpLink, try_send_to};
use crate::link::codec::{encode_raw_command_ack, reseal};
use crate::link::dialect::{COMMAND_ACK_DATA, MavMessage};
use crate::link::ids::{ComponentId, SystemId};
use crate::link::impair::{MAX_DELAYED, Verdict};

impl UdpLink {
    /// [`UdpLink::send`] without tapping the frame: for the copy of a
    /// message the vehicle's other link has tapped already.
    pub fn send_untapped(&mut self, sysid: SystemId, compid: ComponentId, msg: &MavMessage) {
        self.skip_tap = true;
        self.send(sysid, compid, msg);
    }

    /// Encodes `msg` (signed when the vehicle has a key) and queues it for
    /// the remote and every peer, without blocking. Queued frames go out in
    /// datagrams of at most [`MAX_DATAGRAM`] bytes, on [`UdpLink::flush`]
    /// (or once [`MAX_BATCH`] datagrams are waiting). Errors are counted,
    /// never fatal. Returns the frame's length: it is the last bytes
    /// queued.
    pub fn send(&mut self, sysid: SystemId, compid: ComponentId, msg: &MavMessage) -> usize {
        let header = mavlink::MavHeader {
            system_id: u32::from(sysid.get()),
            component_id: compid.0,
            sequence: self.sequence,
        };
        let start = self.out.len();
        self.signing
            .encode_append(self.index, &mut self.out, header, msg);
        let len = self.out.len() - start;
        self.sequence = self.sequence.wrapping_add(1);
        self.queued(start);
        len
    }

    /// Sends `msg` on both of a vehicle's links (`links[0]` taps it, the
    /// copy on `links[1]` is not tapped), encoded once: an unsigned frame
    /// is copied to the second link with its own sequence number and the
    /// checksum that follows from it, the bytes [`UdpLink::send`] would
    /// write there. A signed frame (its signature names the link) is
    /// encoded for each link.
    pub fn send_both(
        links: &mut [Self; 2],
        sysid: SystemId,
        compid: ComponentId,
        msg: &MavMessage,
    ) {
        let [first, second] = links;
        let len = first.send(sysid, compid, msg);
        let frame = &first.out[first.out.len() - len..];
        if frame[2] != 0 || second.signing.signs_outgoing() {
            second.send_untapped(sysid, compid, msg);
            return;
        }
        second.skip_tap = true;
        let start = second.out.len();
        second.out.extend_from_slice(frame);
        let copy = &mut second.out[start..];
        copy[4] = second.sequence;
        reseal(copy, MavMessage::extra_crc(msg.message_id()));
        second.sequence = second.sequence.wrapping_add(1);
        second.queued(start);
    }

    /// Where the open datagram starts in `out`.
    pub(super) fn open_start(&self) -> usize {
        self.ends.last().copied().unwrap_or(0)
    }

    /// Books the frame just written at `out[start..]`: taps it, counts it,
    /// and seals the open datagram before it when the frame makes it too
    /// long.
    pub(super) fn queued(&mut self, start: usize) {
        if !std::mem::take(&mut self.skip_tap) && self.tapping {
            self.tapped.extend_from_slice(&self.out[start..]);
            self.tapped_ends.push(self.tapped.len());
        }
        self.frames_unpublished += 1;
        let open = self.open_start();
        if start > open && self.out.len() - open > MAX_DATAGRAM {
            self.seal(start);
        }
    }

    /// Seals the open datagram at `end` (bytes after it are the next one's
    /// first frame). A perfect link batches it; an impaired one passes it
    /// through its `down` channel first: it goes now, or is held back
    /// until due (sent by the first flush at or after that time), or is
    /// dropped (counted).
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
    /// due (sent by a later flush), or is dropped
    /// (counted).
    pub fn flush(&mut self) {
        self.seal(self.out.len());
        self.release_due();
        self.transmit();
    }

    /// Sends the sealed datagrams to the remote (unless its port is 0: no
    /// fixed remote) and every peer now, datagram by datagram, and keeps
    /// the open one.
    pub(super) fn transmit(&mut self) {
        if self.frames_unpublished > 0 {
            let n = std::mem::take(&mut self.frames_unpublished);
            self.counters.tx_frames.fetch_add(n, Ordering::Relaxed);
        }
        let Some(&sealed) = self.ends.last() else {
            return;
        };
        let remote = Some(self.remote).filter(|r| r.port() != 0);
        let all;
        let dests: &[SocketAddr] = match (&remote, self.peers.is_empty()) {
            // The common link: its fixed remote alone.
            (Some(r), true) => std::slice::from_ref(r),
            (None, true) => &[],
            (_, false) => {
                let mut d = [self.remote; 1 + MAX_PEERS];
                let mut n = 0;
                for to in remote.into_iter().chain(self.peers.iter().map(|(a, _)| *a)) {
                    d[n] = to;
                    n += 1;
                }
                all = (d, n);
                &all.0[..all.1]
            }
        };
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
}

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

    use crate::link::udp::{MAX_BATCH, MAX_PEERS};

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
