//! `mavswarm bench`: the figures of the README's benchmark table, measured
//! on this machine. Step figures are in-process without sockets; fleet
//! figures run the real runner with every vehicle's two links on 127.0.0.1
//! and default telemetry.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context;

use mavswarm::scenario::Scenario;
use mavswarm::sim::{RunOptions, Runner};

/// Options of `mavswarm bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Seconds of simulated time per fleet run.
    #[arg(long, default_value_t = 5.0, value_parser = super::args::number, allow_negative_numbers = true)]
    seconds: f64,
    /// Fleet sizes to try, smallest first (quads, hexas, planes, rovers and
    /// boats in equal shares), each 1 … 20 000.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "500,1000,2000,2500,3000,3500,4000"
    )]
    sizes: Vec<usize>,
    /// Vehicles per step measurement (1 … 100 000).
    #[arg(long, default_value_t = 1000, value_parser = super::args::whole, allow_negative_numbers = true)]
    step_vehicles: usize,
    /// Record every fleet run (tlogs of every frame and truth at 10 Hz,
    /// events and summary) into a temporary directory, as `run --record`
    /// does, and report the largest fleet holding real time while recording.
    #[arg(long)]
    record: bool,
    /// Skip the vehicle-steps table (fleets only).
    #[arg(long)]
    fleets_only: bool,
    /// Live-view clients watching every fleet run (0 … 8): each asks the
    /// runner for a frame 10 times a second and encodes it, as a browser's
    /// stream does (`run --view`), without the HTTP.
    #[arg(long, default_value_t = 0, value_name = "N", value_parser = super::args::whole, allow_negative_numbers = true)]
    view_clients: usize,
    /// Instead of the tables: step a fixed workload of `--step-vehicles`
    /// vehicles of this kind (quad, hexa, plane, rover, boat, or `mixed`
    /// in equal shares; `+sensors` and `+terrain` turn those on, e.g.
    /// `mixed+terrain`; `+parked` starts every vehicle disarmed on the
    /// ground or the water) for `--ticks` ticks on one thread, no sockets, and
    /// print its state hash. Deterministic: the instruction-count guard
    /// (scripts/instructions.py) counts it under callgrind.
    #[arg(long, value_name = "KIND")]
    workload: Option<String>,
    /// Ticks of a `--workload` (1 … 1 000 000).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    ticks: u64,
}

/// A viewer in process: a frame 10 times a second, encoded; the bytes
/// encoded.
async fn view_client(control: mavswarm::sim::ControlHandle) -> u64 {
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
const BENCH_TRUTH_RATE_HZ: f64 = 10.0;

/// The kinds a mixed bench fleet holds, in equal shares.
const KINDS: [&str; 5] = ["quad", "hexa", "plane", "rover", "boat"];

/// A fleet from `fleet` arguments: aircraft armed and airborne 10 m up
/// (holding, the plane orbiting), rovers and boats disarmed at rest.
fn scenario(fleet: &[(&str, usize)]) -> anyhow::Result<Scenario> {
    scenario_placed(fleet, false)
}

/// A fleet from `fleet` arguments as [`scenario`] places it, or with
/// every vehicle disarmed at rest on the ground or the water (`parked`).
fn scenario_placed(fleet: &[(&str, usize)], parked: bool) -> anyhow::Result<Scenario> {
    let mut text = String::from("[spawn]\nlayout = \"grid\"\n");
    for (p, n) in fleet.iter().filter(|(_, n)| *n > 0) {
        let alt = if parked || matches!(*p, "rover" | "rover_skid" | "boat") {
            0.0
        } else {
            10.0
        };
        text.push_str(&format!(
            "[[fleet]]\nparams = \"{p}\"\ncount = {n}\nstart_alt_m = {alt:.1}\n"
        ));
    }
    Scenario::from_text(Path::new("<bench>"), &text).context("building the bench scenario")
}

/// Vehicle-steps per second of `n` vehicles of `kind` on `threads` threads.
fn steps_per_s(kind: &str, n: usize, threads: usize, seconds: f64) -> anyhow::Result<f64> {
    steps_per_s_of(scenario(&workload_fleet(kind, n)?)?, threads, seconds)
}

/// Vehicle-steps per second of scenario `s` on `threads` threads.
fn steps_per_s_of(s: Scenario, threads: usize, seconds: f64) -> anyhow::Result<f64> {
    let n = s.vehicles.len();
    let mut world = s.build_world();
    // One thread steps the fleet in order, as a batch run does; more
    // threads share it through rayon.
    world.set_parallel(threads > 1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting the thread pool")?;
    pool.install(|| {
        for _ in 0..50 {
            world.step(); // warm up
        }
        let start = Instant::now();
        let mut ticks = 0u64;
        while start.elapsed().as_secs_f64() < seconds {
            for _ in 0..10 {
                world.step();
            }
            ticks += 10;
        }
        Ok(ticks as f64 * n as f64 / start.elapsed().as_secs_f64())
    })
}

/// The fleet of a workload: `n` of `kind`, or of every kind in equal
/// shares for `mixed`.
fn workload_fleet(kind: &str, n: usize) -> anyhow::Result<Vec<(&'static str, usize)>> {
    if kind == "mixed" {
        return Ok(KINDS
            .iter()
            .enumerate()
            .map(|(i, k)| (*k, n / KINDS.len() + usize::from(i < n % KINDS.len())))
            .collect());
    }
    KINDS
        .iter()
        .find(|k| **k == kind)
        .map(|k| vec![(*k, n)])
        .ok_or_else(|| {
            anyhow::anyhow!(
                "--workload: expected one of {} or mixed, got {kind:?}",
                KINDS.join(", ")
            )
        })
}

/// Steps `world` by `ticks` on this thread. Not inlined: the
/// instruction-count guard counts this function alone
/// (`--toggle-collect`), not the set-up.
#[inline(never)]
pub fn workload_steps(world: &mut mavswarm::world::World, ticks: u64) {
    for _ in 0..ticks {
        world.step();
    }
}

/// Runs a `--workload`: prints the fleet, the ticks and the state hash.
fn run_workload(name: &str, args: &BenchArgs) -> anyhow::Result<std::process::ExitCode> {
    let mut parts = name.split('+');
    let kind = parts.next().unwrap_or_default();
    let fleet = workload_fleet(kind, args.step_vehicles)?;
    let features: Vec<&str> = parts.collect();
    let mut s = scenario_placed(&fleet, features.contains(&"parked"))?;
    for feature in features {
        match feature {
            "sensors" => with_sensors(&mut s),
            "terrain" => with_terrain(&mut s)?,
            "parked" => {}
            f => anyhow::bail!("--workload: expected +sensors, +terrain or +parked, got +{f}"),
        }
    }
    let mut world = s.build_world();
    world.set_parallel(false);
    workload_steps(&mut world, args.ticks);
    println!(
        "workload {name}: {} vehicles, {} ticks, state hash {:016x}",
        world.agents.len(),
        args.ticks,
        world.state_hash()
    );
    Ok(std::process::ExitCode::SUCCESS)
}

/// CPU µs per vehicle per simulated second of a step rate at 250 Hz.
fn us_per_vehicle_s(steps_per_s: f64) -> f64 {
    1e6 / steps_per_s * 250.0
}

/// Every vehicle's sensors on the `typical` preset.
fn with_sensors(s: &mut Scenario) {
    use mavswarm::params::VehicleParams as P;
    use mavswarm::params::sensors::SensorPreset;
    for v in &mut s.vehicles {
        let sensors = match &mut v.params {
            P::Multirotor(p) => &mut p.sensors,
            P::Rover(p) => &mut p.sensors,
            P::Boat(p) => &mut p.sensors,
            P::FixedWing(p) => &mut p.sensors,
        };
        sensors.preset = SensorPreset::Typical;
    }
}

/// A height map under every vehicle: 101 × 101 samples 10 m apart
/// around home, rising 0.1 m per row towards north (a 1 % slope), so
/// every look-up interpolates.
fn with_terrain(s: &mut Scenario) -> anyhow::Result<()> {
    use mavswarm::env::geodesy::LocalFrame;
    use mavswarm::env::terrain::{HeightGrid, Terrain};
    let frame = LocalFrame::new(s.home);
    let (n, step_deg) = (101usize, 10.0 / 111_320.0);
    let (north, west) = (
        s.home.lat_deg + 50.0 * step_deg,
        s.home.lon_deg - 50.0 * step_deg,
    );
    // Row 0 is the northernmost: heights fall by 0.1 m a row southwards.
    let heights: Vec<f32> = (0..n * n)
        .map(|k| (s.home.alt_msl_m + 5.0 - (k / n) as f64 * 0.1) as f32)
        .collect();
    let grid = HeightGrid::from_samples(n, n, west, north, step_deg, step_deg, heights)
        .context("building the bench terrain")?;
    s.environment.terrain = Some(Terrain::placed(grid, &frame));
    Ok(())
}

/// The cost of the battery model alone: one vehicle's pack stepped as
/// every tick steps it (a tick's shaft energy, the pack and its reading
/// at 50 Hz), CPU µs per vehicle per simulated second at 250 Hz.
fn battery_us_per_vehicle_s() -> f64 {
    use mavswarm::params::battery::BatteryParams;
    use mavswarm::vehicle::battery::Battery;
    let mut packs: Vec<Battery> = (0..1000)
        .map(|_| Battery::new(BatteryParams::multirotor(), 1.0))
        .collect();
    let ticks = 2500u32;
    let start = Instant::now();
    let mut sink = 0.0;
    for t in 0..ticks {
        let p = 250.0 + f64::from(t % 7);
        for b in &mut packs {
            if b.accumulate(std::hint::black_box(p), 0.004) {
                sink += b.reading().voltage_v;
            }
        }
    }
    std::hint::black_box(sink);
    let per_step = start.elapsed().as_secs_f64() / (f64::from(ticks) * 1000.0);
    per_step * 250.0 * 1e6
}

/// The table of what each feature costs: the mixed fleet of
/// `--step-vehicles` on one thread with the feature on, less the same
/// fleet with every default, in CPU µs per vehicle per simulated second;
/// recording and the view on the real runner with sockets.
fn features(args: &BenchArgs) -> anyhow::Result<()> {
    let n = args.step_vehicles;
    let mixed = || -> anyhow::Result<Scenario> { scenario(&workload_fleet("mixed", n)?) };
    println!();
    println!(
        "what each feature costs ({n} vehicles in equal shares of every kind, one thread, no sockets; CPU µs per vehicle per simulated s)"
    );
    println!("| feature | µs per vehicle per sim s | of the defaults' |");
    println!("| --- | ---: | ---: |");
    let base = us_per_vehicle_s(steps_per_s_of(mixed()?, 1, 2.0)?);
    println!(
        "| every default (battery, collisions at 50 Hz, exact sensors, flat ground) | {base:.1} | 100 % |"
    );
    let row = |name: &str, cost: f64| {
        println!("| {name} | {cost:+.1} | {:+.1} % |", cost / base * 100.0);
    };
    row(
        "battery (alone: pack and failsafe levels at 50 Hz)",
        battery_us_per_vehicle_s(),
    );
    let mut s = mixed()?;
    with_sensors(&mut s);
    row(
        "sensors on (`typical`: GPS, baro, IMU, mag noise and the estimate)",
        us_per_vehicle_s(steps_per_s_of(s, 1, 2.0)?) - base,
    );
    let mut s = mixed()?;
    s.environment.collisions.enabled = false;
    row(
        "collisions (checks on, against off)",
        base - us_per_vehicle_s(steps_per_s_of(s, 1, 2.0)?),
    );
    let mut s = mixed()?;
    with_terrain(&mut s)?;
    row(
        "terrain (a height map under every vehicle)",
        us_per_vehicle_s(steps_per_s_of(s, 1, 2.0)?) - base,
    );
    row(
        "parked (every vehicle disarmed at rest, against the defaults with the aircraft in flight)",
        us_per_vehicle_s(steps_per_s_of(
            scenario_placed(&workload_fleet("mixed", n)?, true)?,
            1,
            2.0,
        )?) - base,
    );
    Ok(())
}

/// User + system CPU time of this process, s (Linux /proc; USER_HZ 100).
fn cpu_s() -> f64 {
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
fn rss_bytes() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb * 1024.0)
}

struct FleetRun {
    n: usize,
    bind_ms: f64,
    rtf: f64,
    cpu_us_per_vehicle_s: f64,
    mem_kib_per_vehicle: f64,
    rss_mib: f64,
    datagrams_per_s: f64,
    frames_per_datagram: f64,
    busy: f64,
    /// Records written and dropped (`--record`).
    recorded: Option<(u64, u64)>,
}

async fn fleet_run(n: usize, args: &BenchArgs) -> anyhow::Result<FleetRun> {
    let shares: Vec<(&str, usize)> = KINDS
        .iter()
        .enumerate()
        .map(|(i, k)| (*k, n / KINDS.len() + usize::from(i < n % KINDS.len())))
        .collect();
    let mut s = scenario(&shares)?;
    // Every vehicle binds two OS-chosen loopback ports (no clash with
    // anything else on the machine) and streams to a GCS socket and an API
    // socket that are bound but never read: the kernel queues datagrams
    // until their buffers are full and drops the rest, the cheapest
    // faithful stand-in for a listening client.
    let gcs_sink = std::net::UdpSocket::bind("127.0.0.1:0").context("binding the GCS sink")?;
    let api_sink = std::net::UdpSocket::bind("127.0.0.1:0").context("binding the API sink")?;
    let any = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
    for v in &mut s.vehicles {
        v.gcs.local = any;
        v.api.local = any;
        v.gcs.remote = gcs_sink.local_addr()?;
        v.api.remote = api_sink.local_addr()?;
    }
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
    let mut runner = match Runner::bind(&s) {
        Ok(r) => r,
        Err(_) => {
            // The previous run's sockets may still be closing.
            tokio::time::sleep(Duration::from_secs(1)).await;
            Runner::bind(&s).context("binding the bench fleet")?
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
    drop((gcs_sink, api_sink));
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

/// The largest fleet `--sizes` may ask for (two sockets per vehicle).
const MAX_BENCH_FLEET: usize = 20_000;

/// The most vehicles `--step-vehicles` may ask for.
const MAX_STEP_VEHICLES: usize = 100_000;

/// Runs the benchmark and prints its table.
///
/// # Errors
/// A scenario or socket problem.
pub fn run(args: &BenchArgs) -> anyhow::Result<std::process::ExitCode> {
    if !(args.seconds.is_finite() && args.seconds > 0.0) || args.sizes.is_empty() {
        anyhow::bail!("--seconds must be > 0 and --sizes must name at least one fleet size");
    }
    if let Some(n) = args
        .sizes
        .iter()
        .find(|n| !(1..=MAX_BENCH_FLEET).contains(*n))
    {
        anyhow::bail!("--sizes: expected fleet sizes of 1 to {MAX_BENCH_FLEET}, got {n}");
    }
    if !(1..=MAX_STEP_VEHICLES).contains(&args.step_vehicles) {
        anyhow::bail!(
            "--step-vehicles: expected 1 to {MAX_STEP_VEHICLES}, got {}",
            args.step_vehicles
        );
    }
    if args.view_clients > mavswarm::view::live::MAX_STREAMS {
        anyhow::bail!(
            "--view-clients: expected 0 to {} (the endpoint's stream cap), got {}",
            mavswarm::view::live::MAX_STREAMS,
            args.view_clients
        );
    }
    if let Some(kind) = &args.workload {
        return run_workload(kind, args);
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("mavswarm bench: {cores} cores, physics 250 Hz");
    if !args.fleets_only {
        println!();
        println!(
            "vehicle-steps per second ({} vehicles, no sockets)",
            args.step_vehicles
        );
        println!("| kind | 1 thread | 2 threads | 2 threads / 1 |");
        println!("| --- | ---: | ---: | ---: |");
        for kind in KINDS {
            let one = steps_per_s(kind, args.step_vehicles, 1, 2.0)?;
            let two = steps_per_s(kind, args.step_vehicles, 2, 2.0)?;
            println!("| {kind} | {one:.0} | {two:.0} | {:.2}× |", two / one);
        }
        features(args)?;
    }
    println!();
    let mut recording = if args.record {
        format!("; recording tlogs of every frame and truth at {BENCH_TRUTH_RATE_HZ} Hz")
    } else {
        String::new()
    };
    if args.view_clients > 0 {
        recording.push_str(&format!(
            "; {} live-view client(s) at 10 Hz",
            args.view_clients
        ));
    }
    println!(
        "fleets in real time (quad, hexa, plane, rover, boat in equal shares; default telemetry on both links; 127.0.0.1; {} s each{recording})",
        args.seconds
    );
    let (rec_h, rec_sep) = if args.record {
        (" truth rows | records dropped |", " ---: | ---: |")
    } else {
        ("", "")
    };
    println!(
        "| vehicles | bind ms | real-time factor | tick busy | CPU µs per vehicle per sim s | RSS growth KiB per vehicle | process RSS MiB | datagrams/s | frames per datagram |{rec_h}"
    );
    println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |{rec_sep}");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    let mut largest = None;
    for &n in &args.sizes {
        let r = rt.block_on(fleet_run(n.max(2), args))?;
        let rec = r.recorded.map_or(String::new(), |(rows, dropped)| {
            format!(" {rows} | {dropped} |")
        });
        println!(
            "| {} | {:.0} | {:.3} | {:.0} % | {:.0} | {:.1} | {:.0} | {:.0} | {:.2} |{rec}",
            r.n,
            r.bind_ms,
            r.rtf,
            r.busy * 100.0,
            r.cpu_us_per_vehicle_s,
            r.mem_kib_per_vehicle,
            r.rss_mib,
            r.datagrams_per_s,
            r.frames_per_datagram
        );
        if r.rtf >= 0.98 {
            largest = Some(r.n);
        } else {
            break;
        }
    }
    if !args.fleets_only && !args.record && args.view_clients == 0 {
        let n = args.sizes[0].max(2);
        println!();
        println!(
            "what recording and the view cost ({n} vehicles on the runner with sockets, {} s each; CPU µs per vehicle per simulated s)",
            args.seconds
        );
        println!("| run | µs per vehicle per sim s | real-time factor | more than plain |");
        println!("| --- | ---: | ---: | ---: |");
        let plain = rt.block_on(fleet_run(n, args))?;
        let rec = rt.block_on(fleet_run(
            n,
            &BenchArgs {
                record: true,
                ..args.clone()
            },
        ))?;
        let view = rt.block_on(fleet_run(
            n,
            &BenchArgs {
                view_clients: 1,
                ..args.clone()
            },
        ))?;
        let p = plain.cpu_us_per_vehicle_s;
        for (name, r) in [
            ("plain (default telemetry)", &plain),
            ("recording (tlogs of every frame, truth at 10 Hz)", &rec),
            ("one live-view client at 10 Hz", &view),
        ] {
            println!(
                "| {name} | {:.0} | {:.3} | {:+.0} |",
                r.cpu_us_per_vehicle_s,
                r.rtf,
                r.cpu_us_per_vehicle_s - p
            );
        }
    }
    println!();
    match largest {
        Some(n) => println!(
            "largest fleet holding real time (factor >= 0.98){}: {n} vehicles",
            if args.record { " while recording" } else { "" }
        ),
        None => println!("no fleet size tried held real time"),
    }
    Ok(std::process::ExitCode::SUCCESS)
}
