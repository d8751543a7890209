//! One bench fleet on the real runner: every vehicle's two links on
//! 127.0.0.1 with default telemetry, optionally recorded or watched by
//! live-view clients, and what it cost (CPU, memory, datagrams).

use std::time::{Duration, Instant};

use anyhow::Context;

use super::BenchArgs;
use super::steps::{KINDS, scenario};
use mavswarm::sim::{RunOptions, Runner};

/// A viewer in process: a frame 10 times a second, encoded; the bytes
/// encoded.
pub(super) async fn view_client(control: mavswarm::sim::ControlHandle) -> u64 {
    use mavswarm::sim::Control;
    let mut enc = mavswarm::view::Encoder::new();
    let mut every = tokio::time::interval(Duration::from_millis(100));
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut bytes = 0u64;
    loop {
        every.tick().await;
        let known = enc.known_gen();
        match control.call(|r| Control::ViewFrame(known, r)).await {
            Ok(f) => bytes += enc.encode(&f).len() as u64,
            Err(_) => return bytes,
        }
    }
}

/// Truth rate of `bench --record`, Hz.
pub(super) const BENCH_TRUTH_RATE_HZ: f64 = 10.0;

/// User + system CPU time of this process, s (Linux /proc; USER_HZ 100).
pub(super) fn cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the command name (which is in parentheses).
    let rest = stat.rsplit_once(')').map_or("", |x| x.1);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / 100.0
}

/// Resident memory, bytes.
pub(super) fn rss_bytes() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb * 1024.0)
}

pub(super) struct FleetRun {
    pub(super) n: usize,
    pub(super) bind_ms: f64,
    pub(super) rtf: f64,
    pub(super) cpu_us_per_vehicle_s: f64,
    pub(super) mem_kib_per_vehicle: f64,
    pub(super) rss_mib: f64,
    pub(super) datagrams_per_s: f64,
    pub(super) frames_per_datagram: f64,
    pub(super) busy: f64,
    /// Records written and dropped (`--record`).
    pub(super) recorded: Option<(u64, u64)>,
}

/// Points every vehicle of `s` at sinks: each binds two OS-chosen
/// loopback ports (no clash with anything else on the machine) and
/// streams to a GCS socket and an API socket that are bound but never
/// read: the kernel queues datagrams until their buffers are full and
/// drops the rest, the cheapest faithful stand-in for a listening client.
/// The sinks are returned; the fleet streams to them while they live.
pub(super) fn stream_to_sinks(
    s: &mut mavswarm::scenario::Scenario,
) -> anyhow::Result<[std::net::UdpSocket; 2]> {
    let gcs_sink = std::net::UdpSocket::bind("127.0.0.1:0").context("binding the GCS sink")?;
    let api_sink = std::net::UdpSocket::bind("127.0.0.1:0").context("binding the API sink")?;
    point_at(s, [gcs_sink.local_addr()?, api_sink.local_addr()?]);
    Ok([gcs_sink, api_sink])
}

/// Binds every vehicle of `s` to two OS-chosen loopback ports streaming
/// to `[gcs, api]`.
fn point_at(s: &mut mavswarm::scenario::Scenario, [gcs, api]: [std::net::SocketAddr; 2]) {
    let any = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
    for v in &mut s.vehicles {
        v.gcs.local = any;
        v.api.local = any;
        v.gcs.remote = gcs;
        v.api.remote = api;
    }
}

pub(super) async fn fleet_run(n: usize, args: &BenchArgs) -> anyhow::Result<FleetRun> {
    let shares: Vec<(&str, usize)> = KINDS
        .iter()
        .enumerate()
        .map(|(i, k)| (*k, n / KINDS.len() + usize::from(i < n % KINDS.len())))
        .collect();
    let mut s = scenario(&shares)?;
    let sinks = stream_to_sinks(&mut s)?;
    let sink_addrs = [sinks[0].local_addr()?, sinks[1].local_addr()?];
    let recorder = if args.record {
        s.truth_rate_hz = BENCH_TRUTH_RATE_HZ;
        let dir = std::env::temp_dir().join(format!("mavswarm-bench-{}-{n}", std::process::id()));
        let cfg = mavswarm::record::RecordConfig::new(&dir, s.epoch_unix_s * 1_000_000);
        Some(mavswarm::record::Recorder::create(cfg).context("creating the bench recording")?)
    } else {
        None
    };
    let rss0 = rss_bytes();
    let t0 = Instant::now();
    // The runner keeps the scenario (as `mavswarm run`'s does): one copy.
    let mut runner = match Runner::bind_owned(s) {
        Ok(r) => r,
        Err(_) => {
            // The previous run's sockets may still be closing.
            tokio::time::sleep(Duration::from_secs(1)).await;
            let mut s = scenario(&shares)?;
            if args.record {
                s.truth_rate_hz = BENCH_TRUTH_RATE_HZ;
            }
            point_at(&mut s, sink_addrs);
            Runner::bind_owned(s).context("binding the bench fleet")?
        }
    };
    let bind_ms = t0.elapsed().as_secs_f64() * 1000.0;
    if let Some(r) = &recorder {
        runner.set_recording(r.sink());
    }
    let cpu0 = cpu_s();
    let opts = RunOptions {
        speed: 1.0,
        duration_s: Some(args.seconds),
    };
    let viewers: Vec<_> = (0..args.view_clients)
        .map(|_| tokio::spawn(view_client(runner.control())))
        .collect();
    let report = runner.run(opts, std::future::pending()).await;
    for v in viewers {
        let _ = v.await;
    }
    drop(sinks);
    let cpu = cpu_s() - cpu0;
    let recorded = match recorder {
        Some(r) => {
            let dir = r.dir().to_path_buf();
            let rep = r.finish().context("closing the bench recording")?;
            let rows: u64 = rep.summary.vehicles.iter().map(|v| v.truth_rows).sum();
            let _ = std::fs::remove_dir_all(dir);
            Some((rows, rep.dropped))
        }
        None => None,
    };
    let rss_end = rss_bytes();
    let rss = rss_end - rss0;
    tokio::time::sleep(Duration::from_millis(300)).await;
    Ok(FleetRun {
        n,
        bind_ms,
        rtf: report.real_time_factor(),
        cpu_us_per_vehicle_s: cpu / report.sim_time_s / n as f64 * 1e6,
        mem_kib_per_vehicle: rss / n as f64 / 1024.0,
        rss_mib: rss_end / 1024.0 / 1024.0,
        datagrams_per_s: report.tx_datagrams as f64 / report.wall_time_s,
        frames_per_datagram: report.tx_frames as f64 / report.tx_datagrams.max(1) as f64,
        busy: report.busy_s / report.wall_time_s,
        recorded,
    })
}
