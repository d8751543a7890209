//! A link's send path on 127.0.0.1: frames encoded into the link's buffer
//! and one flush, to 1 or 3 destinations (the remote, or the remote and two
//! peers), 1 or 4 datagrams a flush, with the batched send (`sendmmsg`
//! where the OS has it) and with one `send_to` per datagram. Throughput is
//! in datagrams sent (one per datagram and destination). The receivers are
//! bound and never read, as in `mavswarm bench`: the kernel queues until
//! their buffers are full and drops the rest.

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use mavswarm::link::ids::{ComponentId, SystemId};
use std::net::{SocketAddr, UdpSocket};
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mavswarm::link::dialect::*;
use mavswarm::link::udp::UdpLink;

fn loopback() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 0))
}

fn bench(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .build()
        .expect("runtime");
    let _enter = rt.enter();
    let sinks: Vec<UdpSocket> = (0..3)
        .map(|_| UdpSocket::bind(loopback()).unwrap())
        .collect();
    let attitude = MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: 1234,
        roll: 0.1,
        pitch: -0.2,
        yaw: 1.5,
        rollspeed: 0.01,
        pitchspeed: 0.02,
        yawspeed: 0.03,
    });
    let mut g = c.benchmark_group("udp_flush");
    for dests in [1usize, 3] {
        for datagrams in [1usize, 4] {
            for batched in [true, false] {
                let mut link = UdpLink::bind(loopback(), sinks[0].local_addr().unwrap()).unwrap();
                link.set_batched(batched);
                for s in &sinks[1..dests] {
                    link.note_peer(s.local_addr().unwrap(), Instant::now());
                }
                // ATTITUDE frames are 40 bytes: 35 fill a datagram.
                let frames = 35 * (datagrams - 1) + 3;
                g.throughput(Throughput::Elements((datagrams * dests) as u64));
                let name = format!(
                    "{dests}dest_{datagrams}dgram_{}",
                    if batched { "batched" } else { "send_to" }
                );
                g.bench_function(name, |b| {
                    b.iter(|| {
                        for _ in 0..frames {
                            link.send(SystemId::MIN, ComponentId::AUTOPILOT1, &attitude);
                        }
                        link.flush();
                    });
                });
            }
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
