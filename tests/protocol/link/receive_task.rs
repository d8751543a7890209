//! A link's receive task on a real loopback socket: the inbound budget and
//! the signature check drop and count before anything reaches the runner.

use std::net::SocketAddr;
use std::sync::atomic::Ordering;
use std::time::Duration;

use mavlink::MavHeader;
use mavswarm::link::dialect::*;
use mavswarm::link::ids::{LinkIndex, SystemId};
use mavswarm::link::signing::{SigningKey, SigningPolicy, VehicleSigning};
use mavswarm::link::udp::{Inbound, UdpLink};
use tokio::sync::mpsc;

fn loopback() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 0))
}

fn frames(n: usize, signer: &VehicleSigning) -> Vec<u8> {
    let msg = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        target_system: 1,
        target_component: 1,
        ..PARAM_REQUEST_READ_DATA::default()
    });
    let mut buf = Vec::new();
    for k in 0..n {
        let h = MavHeader {
            system_id: 250,
            component_id: 191,
            sequence: k as u8,
        };
        signer.encode_append(LinkIndex::GCS, &mut buf, h, &msg);
    }
    buf
}

async fn until(what: &str, mut f: impl FnMut() -> bool) {
    for _ in 0..1000 {
        if f() {
            return;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    panic!("timed out waiting for {what}");
}

fn drain(rx: &mut mpsc::Receiver<Inbound>) -> usize {
    let mut n = 0;
    while rx.try_recv().is_ok() {
        n += 1;
    }
    n
}

#[tokio::test]
async fn a_flood_is_cut_to_the_budget_before_decoding() {
    let link = UdpLink::bind(loopback(), SocketAddr::from(([127, 0, 0, 1], 9))).unwrap();
    let (tx, mut rx) = mpsc::channel(100_000);
    let task = link.spawn_receiver(0, LinkIndex::GCS, tx);
    let client = std::net::UdpSocket::bind(loopback()).unwrap();
    let unsigned = VehicleSigning::new(
        SystemId::new(250).expect("a system ID"),
        SigningPolicy::default(),
    );
    let datagram = frames(40, &unsigned);
    for _ in 0..2000 {
        let _ = client.send_to(&datagram, link.local);
    }
    let c = &link.counters;
    until("over-budget drops", || {
        c.rx_over_budget.load(Ordering::Relaxed) > 0
    })
    .await;
    // The burst (1000 frames) got through; far from the 80 000 sent.
    until("the burst", || {
        c.rx_messages.load(Ordering::Relaxed) >= 1000
    })
    .await;
    let passed = drain(&mut rx);
    assert!((1000..40_000).contains(&passed), "{passed} frames passed");
    task.abort();
}

#[tokio::test]
async fn required_signing_drops_unsigned_and_wrong_keys() {
    let key = |b: u8| SigningPolicy {
        key: Some(SigningKey::new([b; 32])),
        require: true,
    };
    let link = UdpLink::bind(loopback(), SocketAddr::from(([127, 0, 0, 1], 9)))
        .unwrap()
        .with_signing(LinkIndex::GCS, VehicleSigning::new(SystemId::MIN, key(1)));
    let (tx, mut rx) = mpsc::channel(1000);
    let task = link.spawn_receiver(0, LinkIndex::GCS, tx);
    let client = std::net::UdpSocket::bind(loopback()).unwrap();
    let plain = VehicleSigning::new(
        SystemId::new(250).expect("a system ID"),
        SigningPolicy::default(),
    );
    let wrong = VehicleSigning::new(SystemId::new(250).expect("a system ID"), key(2));
    let right = VehicleSigning::new(SystemId::new(250).expect("a system ID"), key(1));
    for s in [&plain, &wrong, &right] {
        client.send_to(&frames(3, s), link.local).unwrap();
    }
    let c = &link.counters;
    until("the signed frames", || {
        c.rx_messages.load(Ordering::Relaxed) == 3
    })
    .await;
    assert_eq!(c.rx_unsigned.load(Ordering::Relaxed), 3);
    assert_eq!(c.rx_bad_signature.load(Ordering::Relaxed), 3);
    assert_eq!(drain(&mut rx), 3);
    // A replay of the signed datagram is refused.
    let replay = frames(1, &right);
    client.send_to(&replay, link.local).unwrap();
    client.send_to(&replay, link.local).unwrap();
    until("the replay", || {
        c.rx_bad_signature.load(Ordering::Relaxed) == 4
    })
    .await;
    assert_eq!(c.rx_messages.load(Ordering::Relaxed), 4);
    task.abort();
}
