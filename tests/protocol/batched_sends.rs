//! A link's flush on real UDP sockets on 127.0.0.1: every datagram of a
//! long flush reaches the remote and every peer intact and in order, with
//! the batched send (`sendmmsg`) and with the portable one (a `send_to`
//! per datagram), and both count the same.

use mavswarm::link::ids::{ComponentId, SystemId};
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use mavswarm::link::codec::{Frame, decode};
use mavswarm::link::dialect::*;
use mavswarm::link::udp::{MAX_BATCH, MAX_DATAGRAM, UdpLink};

/// Messages queued before the one flush: many datagrams, more than one
/// call's worth ([`MAX_BATCH`]).
const MESSAGES: i64 = 1200;

fn loopback() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 0))
}

fn receiver() -> UdpSocket {
    let s = UdpSocket::bind(loopback()).unwrap();
    // Only so that a lost datagram fails the test instead of hanging it.
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s
}

/// What one destination got: the datagrams' sizes and the TIMESYNC `tc1`
/// values and MAVLink sequence numbers of its frames, in arrival order.
fn receive_all(s: &UdpSocket, from: SocketAddr) -> (Vec<usize>, Vec<(i64, u8)>) {
    let mut buf = vec![0u8; 65_536];
    let (mut sizes, mut got) = (Vec::new(), Vec::new());
    while got.len() < MESSAGES as usize {
        let (n, sender) = s.recv_from(&mut buf).expect("every datagram arrives");
        assert_eq!(sender, from, "sent from the link's socket");
        let d = decode(&buf[..n]);
        assert_eq!(d.bad_frames, 0, "intact");
        assert!(!d.frames.is_empty(), "a datagram of whole frames");
        sizes.push(n);
        for (h, f) in d.frames {
            match f {
                Frame::Message(MavMessage::TIMESYNC(t)) => {
                    assert_eq!((h.system_id, h.component_id), (7, 1));
                    assert_eq!(t.ts1, -t.tc1, "payload intact");
                    got.push((t.tc1, h.sequence));
                }
                other => panic!("unexpected frame {other:?}"),
            }
        }
    }
    (sizes, got)
}

async fn one_long_flush(batched: bool) {
    let remote = receiver();
    let peers = [receiver(), receiver()];
    let mut link = UdpLink::bind(loopback(), remote.local_addr().unwrap()).unwrap();
    link.set_batched(batched);
    for p in &peers {
        link.note_peer(p.local_addr().unwrap(), Instant::now());
    }
    for k in 0..MESSAGES {
        let msg = MavMessage::TIMESYNC(TIMESYNC_DATA {
            tc1: k + 1,
            ts1: -(k + 1),
            ..TIMESYNC_DATA::default()
        });
        link.send(
            SystemId::new(7).expect("a system ID"),
            ComponentId::AUTOPILOT1,
            &msg,
        );
    }
    link.flush();
    let c = std::sync::Arc::clone(&link.counters);
    assert_eq!(c.tx_frames.load(Ordering::Relaxed), MESSAGES as u64);
    assert_eq!(c.tx_errors.load(Ordering::Relaxed), 0);
    let want: Vec<(i64, u8)> = (0..MESSAGES).map(|k| (k + 1, k as u8)).collect();
    let mut datagrams = None;
    for s in std::iter::once(&remote).chain(&peers) {
        let (sizes, got) = receive_all(s, link.local);
        assert_eq!(got, want, "every frame once, in order");
        assert!(sizes.iter().all(|&n| n <= MAX_DATAGRAM), "{sizes:?}");
        assert!(
            sizes.len() > MAX_BATCH,
            "several calls' worth: {}",
            sizes.len()
        );
        // Packed as full as they go: every datagram but the last would
        // overflow with one more frame.
        let frame = sizes.iter().sum::<usize>() / MESSAGES as usize;
        assert!(
            sizes[..sizes.len() - 1]
                .iter()
                .all(|&n| n + frame > MAX_DATAGRAM)
        );
        assert_eq!(*datagrams.get_or_insert(sizes.len()), sizes.len());
    }
    // Each datagram counted once per destination.
    let datagrams = datagrams.unwrap() as u64;
    assert_eq!(c.tx_datagrams.load(Ordering::Relaxed), 3 * datagrams);
    // Nothing left over: a second flush sends nothing.
    link.flush();
    assert_eq!(c.tx_datagrams.load(Ordering::Relaxed), 3 * datagrams);
}

#[tokio::test]
async fn a_long_flush_arrives_whole_and_in_order_batched() {
    one_long_flush(true).await;
}

#[tokio::test]
async fn a_long_flush_arrives_whole_and_in_order_one_send_per_datagram() {
    one_long_flush(false).await;
}

#[tokio::test]
async fn a_destination_that_is_gone_costs_its_datagrams_only() {
    // A peer whose socket is closed: whether the kernel takes its
    // datagrams or refuses some, every attempt is counted once, and the
    // remote still gets everything, in order.
    let remote = receiver();
    let gone = UdpSocket::bind(loopback()).unwrap().local_addr().unwrap();
    let mut link = UdpLink::bind(loopback(), remote.local_addr().unwrap()).unwrap();
    link.note_peer(gone, Instant::now());
    for k in 0..MESSAGES {
        let msg = MavMessage::TIMESYNC(TIMESYNC_DATA {
            tc1: k + 1,
            ts1: -(k + 1),
            ..TIMESYNC_DATA::default()
        });
        link.send(
            SystemId::new(7).expect("a system ID"),
            ComponentId::AUTOPILOT1,
            &msg,
        );
    }
    link.flush();
    let (sizes, got) = receive_all(&remote, link.local);
    assert_eq!(got.len(), MESSAGES as usize);
    assert!(got.windows(2).all(|w| w[1].0 == w[0].0 + 1), "in order");
    let c = &link.counters;
    let counted = c.tx_datagrams.load(Ordering::Relaxed) + c.tx_errors.load(Ordering::Relaxed);
    assert_eq!(counted, 2 * sizes.len() as u64, "every attempt counted");
}
