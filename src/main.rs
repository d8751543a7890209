//! The `mavswarm` command line: parses arguments, loads the scenario, binds
//! the links and runs. All printing and process exit codes live here.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use mavswarm::scenario::Scenario;
use mavswarm::sim::clock::{SPEED_MAX, valid_speed};
use mavswarm::sim::{ClockState, RunOptions, Runner};
use mavswarm::text::{count, count_of};

mod cli;

/// How often the achieved real-time factor is printed while running.
const STATUS_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

/// Standard output, a line at a time. A write that fails (the reader went
/// away: `mavswarm run | head -1` gives EPIPE, since Rust ignores SIGPIPE)
/// marks the output closed: later lines are dropped and [`Out::closed`]
/// resolves, which stops the run cleanly with exit code 0, as `yes | head`
/// stops `yes`.
#[derive(Clone)]
struct Out {
    broken: std::sync::Arc<std::sync::atomic::AtomicBool>,
    closed: std::sync::Arc<tokio::sync::Notify>,
}

impl Out {
    fn new() -> Self {
        Self {
            broken: std::sync::Arc::default(),
            closed: std::sync::Arc::default(),
        }
    }

    /// Writes `text` (a newline is added unless `raw`) and flushes; false
    /// once standard output is closed.
    fn write(&self, text: &str, raw: bool) -> bool {
        use std::sync::atomic::Ordering;
        if self.broken.load(Ordering::Relaxed) {
            return false;
        }
        let mut out = std::io::stdout().lock();
        let nl: &[u8] = if raw { b"" } else { b"\n" };
        let written = out
            .write_all(text.as_bytes())
            .and_then(|()| out.write_all(nl))
            .and_then(|()| out.flush());
        if written.is_err() {
            self.broken.store(true, Ordering::Relaxed);
            self.closed.notify_one();
        }
        written.is_ok()
    }

    /// [`Out::write`] of one line.
    fn line(&self, text: &str) -> bool {
        self.write(text, false)
    }

    /// Resolves once a write has failed.
    async fn closed(&self) {
        self.closed.notified().await;
    }
}

fn status_line(c: &ClockState) -> String {
    let behind = if !c.paused && c.real_time_factor < 0.9 * c.speed {
        " (falling behind: the machine cannot keep up with this speed)"
    } else {
        ""
    };
    format!(
        "clock: sim {:.2} s, speed {}, {}real-time factor {:.2}, {}{behind}",
        c.sim_time_s,
        c.speed,
        if c.paused { "paused, " } else { "" },
        c.real_time_factor,
        count_of(c.vehicles, "vehicle")
    )
}

/// MAVLink software-in-the-loop emulator for heterogeneous drone fleets.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Cmd>,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Run a fleet in real time (or accelerated with --speed).
    Run(RunArgs),
    /// Run a scenario as fast as possible, without sockets: N copies over
    /// sweeps, across all cores, with a CSV summary per run.
    Batch(BatchArgs),
    /// Print the MAVLink parameters of an airframe (built-in name or params
    /// file): name, params-file key, type, value.
    Params {
        /// A built-in airframe (quad, hexa, plane, rover, rover_skid, boat)
        /// or a params TOML path.
        airframe: String,
    },
    /// Measure: vehicle-steps per second per kind and thread count, then
    /// fleets with sockets on 127.0.0.1 (largest holding real time, CPU and
    /// memory per vehicle, datagrams per second).
    Bench(cli::bench::BenchArgs),
    /// Check a scenario and its params files, then exit; or, with
    /// --report, run every model and autopilot check against its reference
    /// and print the validation report (Markdown; exit 1 on a failure).
    Validate {
        /// The scenario TOML.
        #[arg(required_unless_present = "report", conflicts_with = "report")]
        scenario: Option<PathBuf>,
        /// Run the validation report instead of checking a scenario.
        #[arg(long)]
        report: bool,
        /// With --report: write the report to FILE (the verdict line still
        /// goes to standard output).
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Plot a recording: trajectories on a map, altitude, speed and
    /// tracking error over time, on one PNG or SVG sheet.
    Plot(cli::plot::PlotArgs),
    /// Print a recording's run summary as a table.
    Summary {
        /// The recording directory.
        dir: PathBuf,
    },
    /// Serve a recording (made with `run --record DIR`) in the live view's
    /// page, with a time slider: `view http://127.0.0.1:PORT/`.
    View(ViewArgs),
    /// Convert a mission between QGC .plan and WPL 110 (.waypoints), by
    /// file extension.
    Convert {
        /// The mission file to read.
        input: PathBuf,
        /// The mission file to write.
        output: PathBuf,
    },
}

#[derive(Debug, Default, clap::Args)]
struct RunArgs {
    /// The scenario TOML (without it, the built-in default fleet, unless
    /// --fleet is given).
    scenario: Option<PathBuf>,
    /// Add vehicles: PARAMS:COUNT, where PARAMS is a built-in airframe
    /// (quad, hexa, plane, rover, rover_skid, boat) or a params TOML path. Repeatable.
    #[arg(long = "fleet", value_name = "PARAMS:COUNT")]
    fleet: Vec<String>,
    /// Stop after this many seconds of simulated time.
    #[arg(long, value_name = "SECONDS", value_parser = cli::args::number, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Simulated seconds per wall-clock second (1 = real time).
    #[arg(long, default_value_t = 1.0, value_name = "X", value_parser = cli::args::number, allow_negative_numbers = true)]
    speed: f64,
    /// Serve the HTTP control interface on 127.0.0.1:PORT (off unless
    /// given; 0 picks a free port, printed as `control http://...`).
    #[arg(long, value_name = "PORT", value_parser = cli::args::port, allow_negative_numbers = true)]
    control_port: Option<u16>,
    /// Move the fleet's UDP ports: vehicle i's API remote (MAVSDK) port is
    /// PORT + i, the GCS port PORT + 10, API local PORT + 40 + i, GCS
    /// local PORT + 4030 + i (1024 … 61000; default 14540, PX4 SITL's
    /// ports). For a second fleet beside a first: --port-base 15540.
    #[arg(long, value_name = "PORT", value_parser = cli::args::port_base, allow_negative_numbers = true)]
    port_base: Option<u16>,
    /// Let `POST /vehicles` load params files from anywhere (by default
    /// only built-in airframes and files under the scenario's folder, or
    /// the current folder without a scenario).
    #[arg(long)]
    allow_params_anywhere: bool,
    /// Record the run into DIR: per vehicle a .tlog of every MAVLink frame
    /// and a ground-truth CSV, events.jsonl, summary.json and vehicles.csv
    /// (docs/recording.md).
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// No status line (on a terminal) and no 10 s clock lines (otherwise).
    #[arg(long)]
    quiet: bool,
    /// Serve the live view (a page with the map, the vehicle list and the
    /// clock's controls) on the control endpoint, printed as
    /// `view http://127.0.0.1:PORT/`; without --control-port on a free port.
    #[arg(long)]
    view: bool,
    /// The address the control endpoint (and the view) listens on: a
    /// loopback or one specific address of this machine, not 0.0.0.0, ::
    /// or ::ffff:0.0.0.0 (anyone who reaches it drives the fleet).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1")]
    bind: Option<std::net::IpAddr>,
}

#[derive(Debug, clap::Args)]
struct ViewArgs {
    /// The recording directory.
    dir: PathBuf,
    /// The port to serve on (0: a free one).
    #[arg(long, default_value_t = 0, value_name = "PORT", value_parser = cli::args::port, allow_negative_numbers = true)]
    port: u16,
    /// The address to listen on (as `run --bind`).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1")]
    bind: std::net::IpAddr,
}

/// Refuses an address that is not one concrete address of this machine
/// (every spelling of "any address" included).
fn check_bind(ip: std::net::IpAddr) -> Result<std::net::IpAddr, String> {
    mavswarm::http::check_bind(ip)
}

/// `mavswarm view DIR`: loads the recording, serves it until Ctrl-C.
fn view(args: &ViewArgs) -> anyhow::Result<ExitCode> {
    let ip = match check_bind(args.bind) {
        Ok(ip) => ip,
        Err(e) => {
            eprintln!("mavswarm: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let doc = match mavswarm::view::replay::load(&args.dir) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("mavswarm: view: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    rt.block_on(async move {
        let out = Out::new();
        let addr = std::net::SocketAddr::new(ip, args.port);
        let router = mavswarm::view::replay::router(&doc);
        let (local, server) = mavswarm::http::serve_router(addr, |_| router, shutdown_signal())
            .await
            .with_context(|| format!("binding {addr}"))?;
        let n = doc["vehicles"].as_array().map_or(0, Vec::len);
        let lines = [
            format!("replay {}: {}", args.dir.display(), count_of(n, "vehicle")),
            format!("view http://{local}/"),
            "ready".to_string(),
        ];
        if !lines.iter().all(|l| out.line(l)) {
            return Ok(ExitCode::SUCCESS);
        }
        tokio::select! {
            r = server => r.context("serving the view")?,
            () = out.closed() => {}
        }
        Ok(ExitCode::SUCCESS)
    })
}

#[derive(Debug, clap::Args)]
struct BatchArgs {
    /// The scenario TOML (its [[script]] and missions drive the vehicles).
    scenario: PathBuf,
    /// Simulated seconds per run (default: the scenario's [sim] duration_s).
    #[arg(long, value_name = "SECONDS", value_parser = cli::args::number, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Copies of every sweep point.
    #[arg(long, default_value_t = 1, value_name = "N", value_parser = cli::args::whole, allow_negative_numbers = true)]
    runs: usize,
    /// Batch seed; run i gets a seed derived from (seed, i).
    #[arg(long, default_value_t = 0, value_name = "S", value_parser = cli::args::whole_u64, allow_negative_numbers = true)]
    seed: u64,
    /// Override a scenario key: KEY=VALUE (sim.physics_rate_hz=500,
    /// fleet[0].count=4, env.gust_std_mps=1.5). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Sweep a key over STEPS values from FROM to TO: KEY=FROM..TO:STEPS.
    /// Repeatable; the runs cover every combination.
    #[arg(long = "sweep", value_name = "KEY=FROM..TO:STEPS")]
    sweeps: Vec<String>,
    /// Worker threads (0: one per core; at most 1024).
    #[arg(long, default_value_t = 0, value_name = "J", value_parser = cli::args::whole, allow_negative_numbers = true)]
    jobs: usize,
    /// Write the summary to DIR/summary.csv instead of standard output,
    /// and each run's recording (truth, events, summary) to DIR/run-NNNN/.
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// With --record: only DIR/summary.csv, no per-run recordings.
    #[arg(long, requires = "record")]
    record_summary_only: bool,
    /// Run only shard K of N (0-based, contiguous blocks of runs); shards
    /// other than 0 print no header, so their tables concatenate.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
}

fn batch(args: BatchArgs) -> anyhow::Result<ExitCode> {
    use mavswarm::sim::batch::{Batch, check_jobs, shard};
    if let Err(e) = check_jobs(args.jobs) {
        eprintln!("mavswarm: {e}");
        return Ok(ExitCode::from(2));
    }
    let plan = match Batch::new(
        &args.scenario,
        &args.sets,
        &args.sweeps,
        args.runs,
        args.seed,
        args.duration,
    ) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("mavswarm: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let mut specs = plan.specs();
    let mut header = true;
    if let Some(sh) = &args.shard {
        let parsed = sh
            .split_once('/')
            .and_then(|(k, n)| Some((k.parse::<usize>().ok()?, n.parse::<usize>().ok()?)))
            .filter(|&(k, n)| n > 0 && k < n);
        let Some((k, n)) = parsed else {
            eprintln!("mavswarm: --shard: expected K/N with 0 <= K < N, got {sh}");
            return Ok(ExitCode::from(2));
        };
        specs = shard(specs, k, n);
        header = k == 0;
    }
    let bar = indicatif::ProgressBar::new(specs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta}",
        )
        .expect("valid template"),
    );
    let rec_dir = args.record.as_deref().filter(|_| !args.record_summary_only);
    let results = match plan.run_recorded(&specs, args.jobs, rec_dir, &|| bar.inc(1)) {
        Ok(r) => r,
        Err(mavswarm::sim::batch::BatchError::Record(e)) => {
            bar.finish_and_clear();
            eprintln!("mavswarm: {e}");
            return Ok(ExitCode::from(1));
        }
        Err(mavswarm::sim::batch::BatchError::Config(e)) => return Err(e.into()),
    };
    bar.finish_and_clear();
    let mut table = String::new();
    if header {
        table.push_str(&plan.header());
        table.push('\n');
    }
    for r in &results {
        table.push_str(&r.csv_row());
        table.push('\n');
    }
    match &args.record {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let path = dir.join("summary.csv");
            std::fs::write(&path, table).with_context(|| format!("writing {}", path.display()))?;
            eprintln!(
                "mavswarm: {}, summary in {}",
                count_of(results.len(), "run"),
                path.display()
            );
        }
        None => {
            // A closed pipe just ends the table (exit 0).
            Out::new().write(&table, true);
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn params(airframe: &str) -> anyhow::Result<ExitCode> {
    use mavswarm::params::VehicleParams;
    use mavswarm::params::ranges::{Schema, number, range_of};
    use mavswarm::params::table::{LeafKind, MULTIROTOR, leaves};
    let p = match mavswarm::airframe::load(airframe, std::path::Path::new(".")) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("mavswarm: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let rows: Vec<(String, String, &str, f64)> = match &p {
        VehicleParams::Multirotor(m) => MULTIROTOR
            .iter()
            .map(|s| (s.name.to_string(), s.key.to_string(), "REAL32", (s.get)(m)))
            .collect(),
        other => {
            let l = match other {
                VehicleParams::FixedWing(x) => leaves(x.as_ref()),
                VehicleParams::Rover(x) => leaves(x.as_ref()),
                VehicleParams::Boat(x) => leaves(x.as_ref()),
                VehicleParams::Multirotor(_) => unreachable!("handled above"),
            };
            l.into_iter()
                .map(|l| {
                    let t = if l.kind == LeafKind::Real {
                        "REAL32"
                    } else {
                        "INT32"
                    };
                    (l.name, l.key, t, l.value)
                })
                .collect()
        }
    };
    // The `[battery]` table: in the params file, not served as airframe
    // parameters (the flavors' BAT1_* / BATT_* parameters show the pack).
    #[derive(serde::Serialize)]
    struct Battery<'a> {
        battery: &'a mavswarm::params::battery::BatteryParams,
    }
    let mut rows = rows;
    rows.extend(
        leaves(&Battery {
            battery: p.battery(),
        })
        .into_iter()
        .map(|l| {
            let t = if l.kind == LeafKind::Real {
                "REAL32"
            } else {
                "INT32"
            };
            ("(file only)".to_string(), l.key, t, l.value)
        }),
    );
    let schema = match &p {
        VehicleParams::Multirotor(_) => Schema::Multirotor,
        VehicleParams::FixedWing(_) => Schema::FixedWing,
        VehicleParams::Rover(_) => Schema::Rover,
        VehicleParams::Boat(_) => Schema::Boat,
    };
    let mut out = std::io::stdout().lock();
    // A closed pipe (`| head`) just ends the listing.
    let _ = writeln!(
        out,
        "| parameter | params file key | type | value | min | max | unit |"
    )
    .and_then(|()| writeln!(out, "| --- | --- | --- | --- | --- | --- | --- |"))
    .and_then(|()| {
        rows.iter().try_for_each(|(n, k, t, v)| {
            let (lo, hi, unit) = range_of(schema, k)
                .map_or(("?".to_string(), "?".to_string(), "?"), |r| {
                    (number(r.min), number(r.max), r.unit)
                });
            writeln!(out, "| {n} | {k} | {t} | {v} | {lo} | {hi} | {unit} |")
        })
    });
    Ok(ExitCode::SUCCESS)
}

fn load(args: &RunArgs) -> Result<Scenario, mavswarm::config::ConfigError> {
    Scenario::load_run(args.scenario.as_deref(), &args.fleet, args.port_base)
}

/// The folder a scenario's relative paths resolve from (`.` for a bare
/// file name or the command-line fleet).
fn scenario_folder(file: &std::path::Path) -> PathBuf {
    match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

/// A number as typed in messages: `1e300` rather than its 301 digits.
fn short(v: f64) -> String {
    if v.is_finite() && v != 0.0 && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// `--speed` within (0, [`SPEED_MAX`]] and `--duration` within (0,
/// [`mavswarm::scenario::MAX_DURATION_S`]]: the message for the first flag
/// outside its range.
fn check_run_args(speed: f64, duration: Option<f64>) -> Result<(), String> {
    if !valid_speed(speed) {
        return Err(format!(
            "--speed: expected a number in (0, {SPEED_MAX}], got {}",
            short(speed)
        ));
    }
    let max = mavswarm::scenario::MAX_DURATION_S;
    if let Some(d) = duration
        && !(d.is_finite() && d > 0.0 && d <= max)
    {
        return Err(format!(
            "--duration: expected a number of seconds in (0, {max}], got {}",
            short(d)
        ));
    }
    Ok(())
}

fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    if let Err(e) = check_run_args(args.speed, args.duration) {
        eprintln!("mavswarm: {e}");
        return Ok(ExitCode::from(2));
    }
    if let Some(Err(e)) = args.bind.map(check_bind) {
        eprintln!("mavswarm: {e}");
        return Ok(ExitCode::from(2));
    }
    let scenario = match load(&args) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("mavswarm: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let opts = RunOptions {
        speed: args.speed,
        duration_s: args.duration.or(scenario.duration_s),
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    // The recording directory is checked before any socket is opened.
    let recorder = match &args.record {
        Some(dir) => {
            let cfg = mavswarm::record::RecordConfig::new(
                dir,
                scenario.epoch_unix_s.saturating_mul(1_000_000),
            );
            match mavswarm::record::Recorder::create(cfg) {
                Ok(r) => Some(r),
                Err(e) => {
                    eprintln!("mavswarm: --record: {e}");
                    return Ok(ExitCode::from(1));
                }
            }
        }
        None => None,
    };
    rt.block_on(async move {
        let launched = std::time::Instant::now();
        let out = Out::new();
        let mut runner = Runner::bind(&scenario).context("binding the vehicle links")?;
        if let Some(r) = &recorder {
            runner.set_recording(r.sink());
        }
        for w in scenario.link.security_warnings() {
            eprintln!("mavswarm: warning: {w}");
        }
        // The worst per-tick cost of the range sensors against the
        // obstacles, said at start when it is over the bound.
        let world = runner.world();
        let sensors = world.agents.iter().map(|a| {
            let c = a.config().sensors;
            let rays = u32::from(c.ring_sectors)
                + u32::from(c.rangefinder_down)
                + u32::from(c.rangefinder_forward);
            (rays, c.max_range_m)
        });
        if let Some(w) =
            mavswarm::env::obstacles::tick_cost_warning(&world.environment().obstacles, sensors)
        {
            eprintln!("mavswarm: warning: {w}");
        }
        // Vehicles spawned or removed through the control endpoint get
        // their line too, flushed before the request is answered.
        let mode = if args.quiet {
            StatusMode::Off
        } else if std::io::stdout().is_terminal() {
            StatusMode::Live
        } else {
            StatusMode::Lines
        };
        let announce = out.clone();
        runner.set_announcer(Box::new(move |line| {
            if mode == StatusMode::Live {
                // Over the live status line, which the next second redraws.
                announce.write("\r\x1b[2K", true);
            }
            announce.line(line);
        }));
        let (stop_http, control_url) = serve_control(&args, &scenario, &runner).await?;
        let mut start = vec![format!(
            "mavswarm {}: {}, physics {} Hz, speed {}",
            env!("CARGO_PKG_VERSION"),
            count_of(scenario.vehicles.len(), "vehicle"),
            scenario.physics_rate_hz,
            opts.speed
        )];
        start.extend(runner.describe());
        start.extend(runner.describe_networks());
        if let Some(url) = &control_url {
            start.push(format!("control {url}"));
            if args.view {
                start.push(format!("view {url}/"));
            }
        }
        start.push(format!(
            "ready in {:.0} ms",
            launched.elapsed().as_secs_f64() * 1000.0
        ));
        start.push("ready".to_string());
        if !start.iter().all(|line| out.line(line)) {
            // Nobody reads the output: nothing to run for.
            let _ = stop_http.send(());
            return Ok(ExitCode::SUCCESS);
        }
        let status = spawn_status(out.clone(), runner.clock_watch(), runner.live_stats(), mode);
        let closed = out.clone();
        let stop = async move {
            tokio::select! {
                () = shutdown_signal() => {}
                () = closed.closed() => {}
            }
        };
        let report = runner.run(opts, stop).await;
        status.abort();
        if mode == StatusMode::Live {
            out.write("\r\x1b[2K", true);
        }
        let _ = stop_http.send(());
        // Ctrl-C, SIGTERM and the end of the run all get here: the
        // recording is closed (queued records written, summary, flush).
        if let Some(r) = recorder {
            let dir = r.dir().display().to_string();
            match r.finish() {
                Ok(rep) => {
                    if let Some(e) = &rep.error {
                        eprintln!("mavswarm: recording into {dir} stopped early: {e}");
                    }
                    if rep.dropped > 0 {
                        eprintln!(
                            "mavswarm: recording dropped {} (the writer fell behind)",
                            count(rep.dropped, "record")
                        );
                    }
                }
                Err(e) => eprintln!("mavswarm: recording into {dir}: {e}"),
            }
        }
        report_lines(&out, &report);
        Ok(ExitCode::SUCCESS)
    })
}

/// Serves the control endpoint when `--control-port` asks for it: the
/// sender that stops it and its URL.
async fn serve_control(
    args: &RunArgs,
    scenario: &Scenario,
    runner: &Runner,
) -> anyhow::Result<(tokio::sync::oneshot::Sender<()>, Option<String>)> {
    let (stop_http, http_stopped) = tokio::sync::oneshot::channel::<()>();
    let ip = check_bind(args.bind.unwrap_or(std::net::Ipv4Addr::LOCALHOST.into()))
        .map_err(anyhow::Error::msg)?;
    let port = args.control_port.or(args.view.then_some(0));
    let control_url = match port {
        Some(port) => {
            let addr = std::net::SocketAddr::new(ip, port);
            let options = mavswarm::http::HttpOptions {
                params_root: scenario_folder(&scenario.file),
                allow_params_anywhere: args.allow_params_anywhere,
                view: args.view,
            };
            let (local, server) = mavswarm::http::serve(addr, runner.control(), options, async {
                let _ = http_stopped.await;
            })
            .await
            .map_err(|e| {
                let hint = if e.kind() == std::io::ErrorKind::AddrInUse {
                    " (already in use: --control-port 0 picks a free port, printed as `control http://...`)"
                } else {
                    ""
                };
                anyhow::anyhow!("binding the control endpoint {addr}{hint}: {e}")
            })?;
            tokio::spawn(async move {
                if let Err(e) = server.await {
                    eprintln!("mavswarm: control endpoint: {e}");
                }
            });
            Some(format!("http://{local}"))
        }
        None => None,
    };
    Ok((stop_http, control_url))
}

/// How the run reports its progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum StatusMode {
    /// `--quiet`: nothing.
    Off,
    /// Standard output is not a terminal: a clock line every
    /// [`STATUS_EVERY`].
    Lines,
    /// A terminal: one line rewritten every second.
    Live,
}

/// The live status line: vehicles, simulated time, achieved real-time
/// factor, datagrams in and out, events in the last second.
fn live_line(c: &ClockState, rx: u64, tx: u64, events_1s: u64) -> String {
    format!(
        "{} | sim {:.1} s | {}RTF {:.2} | datagrams in {rx} out {tx} | {events_1s} events/s",
        count_of(c.vehicles, "vehicle"),
        c.sim_time_s,
        if c.paused { "paused | " } else { "" },
        c.real_time_factor,
    )
}

/// Prints the status (see [`StatusMode`]) until nobody reads.
fn spawn_status(
    status_out: Out,
    mut clock: tokio::sync::watch::Receiver<mavswarm::sim::ClockState>,
    live: std::sync::Arc<mavswarm::sim::LiveStats>,
    mode: StatusMode,
) -> tokio::task::JoinHandle<()> {
    use std::sync::atomic::Ordering;
    tokio::spawn(async move {
        let period = match mode {
            StatusMode::Off => return,
            StatusMode::Lines => STATUS_EVERY,
            StatusMode::Live => std::time::Duration::from_secs(1),
        };
        let mut every = tokio::time::interval(period);
        every.tick().await;
        let mut last_events = live.events.load(Ordering::Relaxed);
        loop {
            every.tick().await;
            let c = *clock.borrow_and_update();
            let ok = match mode {
                StatusMode::Live => {
                    let ev = live.events.load(Ordering::Relaxed);
                    let line = live_line(
                        &c,
                        live.datagrams_in.load(Ordering::Relaxed),
                        live.datagrams_out.load(Ordering::Relaxed),
                        ev - last_events,
                    );
                    last_events = ev;
                    status_out.write(&format!("\r\x1b[2K{line}"), true)
                }
                _ => status_out.line(&status_line(&c)),
            };
            if !ok {
                break;
            }
        }
    })
}

/// The two closing lines: what the run did and what it dropped.
fn report_lines(out: &Out, report: &mavswarm::sim::RunReport) {
    out.line(&format!(
        "stopped: {:.2} s simulated in {:.2} s wall ({:.2} s paused; real-time factor {:.2}), {} datagrams in ({} malformed), {} out carrying {} frames",
        report.sim_time_s,
        report.wall_time_s,
        report.paused_s,
        report.real_time_factor(),
        report.rx_datagrams,
        report.rx_malformed,
        report.tx_datagrams,
        report.tx_frames
    ));
    out.line(&format!(
        "dropped inbound: {} unsigned frames, {} bad signatures, {} datagrams over budget, {} messages on a full queue",
        report.rx_unsigned, report.rx_bad_signature, report.rx_over_budget, report.rx_dropped
    ));
    if report.rays_skipped > 0 {
        out.line(&format!(
            "range sensors: {} rays skipped over the per-tick budget of {} obstacle shape tests (they kept their previous readings)",
            report.rays_skipped,
            mavswarm::env::obstacles::RAY_BUDGET_PER_TICK
        ));
    }
}

/// The line every help page ends with, built from `airframe::BUILTIN` so
/// it names every built-in airframe (tests/cli_help.rs).
fn airframes_help() -> String {
    let names: Vec<&str> = mavswarm::airframe::BUILTIN
        .iter()
        .map(|(n, _)| *n)
        .collect();
    format!(
        "Built-in airframes: {} (anywhere a params file is accepted; `mavswarm params NAME` lists one's parameters).\nDocumentation: README.md and docs/ (docs/README.md is the index).",
        names.join(", ")
    )
}

/// Parses the command line with the airframe list after every help page.
fn parse_cli() -> Cli {
    let help = airframes_help();
    let cmd = Cli::command()
        .after_help(help.clone())
        .mut_subcommands(|s| s.after_help(help.clone()));
    Cli::from_arg_matches(&cmd.get_matches()).unwrap_or_else(|e| e.exit())
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let cli = parse_cli();
    let result = match cli.command {
        None => run(RunArgs::default_speed()),
        Some(Cmd::Run(args)) => run(args),
        Some(Cmd::Batch(args)) => batch(args),
        Some(Cmd::Params { airframe }) => params(&airframe),
        Some(Cmd::Bench(args)) => cli::bench::run(&args),
        Some(Cmd::Plot(args)) => cli::plot::run(&args),
        Some(Cmd::Summary { dir }) => cli::summary::run(&dir),
        Some(Cmd::View(args)) => view(&args),
        Some(Cmd::Validate {
            report: true, out, ..
        }) => cli::validate::run(out.as_deref()),
        Some(Cmd::Validate {
            report: false,
            out: Some(_),
            ..
        }) => {
            eprintln!("mavswarm: validate: --out needs --report");
            Ok(ExitCode::from(2))
        }
        Some(Cmd::Validate {
            scenario: Some(scenario),
            ..
        }) => match Scenario::load(&scenario) {
            Ok(s) => {
                Out::new().line(&format!(
                    "{}: ok, {}",
                    scenario.display(),
                    count_of(s.vehicles.len(), "vehicle")
                ));
                Ok(ExitCode::SUCCESS)
            }
            Err(e) => {
                eprintln!("mavswarm: {e}");
                Ok(ExitCode::from(2))
            }
        },
        Some(Cmd::Validate { .. }) => unreachable!("clap requires a scenario without --report"),
        Some(Cmd::Convert { input, output }) => {
            match mavswarm::mission_file::load(&input)
                .and_then(|p| mavswarm::mission_file::save(&p, &output))
            {
                Ok(()) => Ok(ExitCode::SUCCESS),
                Err(e) => {
                    eprintln!("mavswarm: {e}");
                    Ok(ExitCode::from(2))
                }
            }
        }
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("mavswarm: {}", error_text(&e));
            ExitCode::FAILURE
        }
    }
}

/// An error and its causes joined by `: `, leaving out a cause whose text
/// the message already holds (an error that prints its source, as most of
/// ours do, would otherwise say it twice: `No such file or directory (os
/// error 2): No such file or directory (os error 2)`).
fn error_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let t = cause.to_string();
        if out.contains(&t) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&t);
    }
    out
}

impl RunArgs {
    fn default_speed() -> Self {
        Self {
            speed: 1.0,
            ..Self::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::check_run_args;

    #[test]
    fn regress_hostile_speed_and_duration_flags_are_bounded() {
        assert!(check_run_args(1.0, None).is_ok());
        assert!(check_run_args(1000.0, Some(1e6)).is_ok());
        for (speed, duration, flag) in [
            (0.0, None, "--speed"),
            (1e-30, Some(-1.0), "--duration"),
            (1001.0, None, "--speed"),
            (f64::NAN, None, "--speed"),
            (1.0, Some(1e300), "--duration"),
            (1.0, Some(0.0), "--duration"),
            (1.0, Some(f64::INFINITY), "--duration"),
        ] {
            let e = check_run_args(speed, duration).expect_err(flag);
            assert!(e.starts_with(flag), "{speed} {duration:?}: {e}");
        }
    }
}
