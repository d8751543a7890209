//! The bench's fleets stepped in process, without sockets: the bench
//! airframes, their scenarios, step rates, the `--workload` runs of the
//! instruction-count guard and the features' set-ups.

use std::path::Path;
use std::time::Instant;

use anyhow::Context;

use super::BenchArgs;
use mavswarm::scenario::Scenario;

/// The built-in airframes a mixed bench fleet holds, in equal shares:
/// every kind of the registration (`VehicleKind::ALL`, checked by a test
/// below) and both multirotors.
pub(super) const KINDS: [&str; 5] = ["quad", "hexa", "plane", "rover", "boat"];

/// A fleet from `fleet` arguments: aircraft armed and airborne 10 m up
/// (holding, the plane orbiting), rovers and boats disarmed at rest.
pub(super) fn scenario(fleet: &[(&str, usize)]) -> anyhow::Result<Scenario> {
    scenario_placed(fleet, false)
}

/// A fleet from `fleet` arguments as [`scenario`] places it, or with
/// every vehicle disarmed at rest on the ground or the water (`parked`).
pub(super) fn scenario_placed(fleet: &[(&str, usize)], parked: bool) -> anyhow::Result<Scenario> {
    let mut text = String::from("[spawn]\nlayout = \"grid\"\n");
    for (p, n) in fleet.iter().filter(|(_, n)| *n > 0) {
        // The airframe's kind says whether it flies (the registration's
        // `KindPolicy::aircraft`), not a list of names here.
        let aircraft = mavswarm::airframe::load(p, Path::new("."))
            .context("loading a bench airframe")?
            .kind()
            .is_aircraft();
        let alt = if parked || !aircraft { 0.0 } else { 10.0 };
        text.push_str(&format!(
            "[[fleet]]\nparams = \"{p}\"\ncount = {n}\nstart_alt_m = {alt:.1}\n"
        ));
    }
    Scenario::from_text(Path::new("<bench>"), &text).context("building the bench scenario")
}

/// Vehicle-steps per second of `n` vehicles of `kind` on `threads` threads.
pub(super) fn steps_per_s(
    kind: &str,
    n: usize,
    threads: usize,
    seconds: f64,
) -> anyhow::Result<f64> {
    steps_per_s_of(scenario(&workload_fleet(kind, n)?)?, threads, seconds)
}

/// Vehicle-steps per second of scenario `s` on `threads` threads.
pub(super) fn steps_per_s_of(s: Scenario, threads: usize, seconds: f64) -> anyhow::Result<f64> {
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
pub(super) fn workload_fleet(kind: &str, n: usize) -> anyhow::Result<Vec<(&'static str, usize)>> {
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
pub(super) fn run_workload(name: &str, args: &BenchArgs) -> anyhow::Result<std::process::ExitCode> {
    let mut parts = name.split('+');
    let kind = parts.next().unwrap_or_default();
    let fleet = workload_fleet(kind, args.step_vehicles)?;
    let features: Vec<&str> = parts.collect();
    let mut s = scenario_placed(&fleet, features.contains(&"parked"))?;
    for &feature in &features {
        match feature {
            "sensors" => with_sensors(&mut s),
            "terrain" => with_terrain(&mut s)?,
            "parked" | "telemetry" => {}
            f => anyhow::bail!(
                "--workload: expected +sensors, +terrain, +parked or +telemetry, got +{f}"
            ),
        }
    }
    if features.contains(&"telemetry") {
        return run_telemetry_workload(name, s, args.ticks);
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

/// Runs `ticks` ticks of `runner` on this thread. Not inlined, and named
/// so that the guard's pattern for the stepping (`*workload_steps*`)
/// counts it alone, not the binding of the sockets.
#[inline(never)]
pub fn workload_steps_with_links(
    runner: &mut mavswarm::sim::runner::Runner,
    ticks: u64,
) -> mavswarm::sim::runner::RunReport {
    runner.step_ticks(ticks)
}

/// A `+telemetry` workload: the fleet of `s` on the real runner, every
/// vehicle's two links streaming the default telemetry to sinks that are
/// never read (as the bench's fleets do, [`super::fleet::stream_to_sinks`]),
/// stepped without pacing. Prints the
/// frames and datagrams sent beside the state hash.
fn run_telemetry_workload(
    name: &str,
    mut s: Scenario,
    ticks: u64,
) -> anyhow::Result<std::process::ExitCode> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the runtime")?;
    let _in_runtime = rt.enter();
    let _sinks = super::fleet::stream_to_sinks(&mut s)?;
    let mut runner =
        mavswarm::sim::runner::Runner::bind_owned(s).context("binding the workload's fleet")?;
    let report = workload_steps_with_links(&mut runner, ticks);
    println!(
        "workload {name}: {} vehicles, {} ticks, state hash {:016x}, {} frames in {} datagrams",
        runner.world().agents.len(),
        ticks,
        runner.world().state_hash(),
        report.tx_frames,
        report.tx_datagrams,
    );
    Ok(std::process::ExitCode::SUCCESS)
}

/// CPU µs per vehicle per simulated second of a step rate at 250 Hz.
pub(super) fn us_per_vehicle_s(steps_per_s: f64) -> f64 {
    1e6 / steps_per_s * 250.0
}

/// Every vehicle's sensors on the `typical` preset.
pub(super) fn with_sensors(s: &mut Scenario) {
    use mavswarm::params::sensors::SensorPreset;
    for v in &mut s.vehicles {
        v.params.common_mut().sensors.preset = SensorPreset::Typical;
    }
}

/// A height map under every vehicle: 101 × 101 samples 10 m apart
/// around home, rising 0.1 m per row towards north (a 1 % slope), so
/// every look-up interpolates.
pub(super) fn with_terrain(s: &mut Scenario) -> anyhow::Result<()> {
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
pub(super) fn battery_us_per_vehicle_s() -> f64 {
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

#[cfg(test)]
mod tests {
    use super::KINDS;
    use mavswarm::params::VehicleKind;
    use std::path::Path;

    /// Issue 25: the bench's airframes cover every kind of the
    /// registration, so a new kind cannot go unmeasured.
    #[test]
    fn the_bench_airframes_cover_every_kind() {
        let kinds: Vec<VehicleKind> = KINDS
            .iter()
            .map(|a| {
                mavswarm::airframe::load(a, Path::new("."))
                    .expect("a built-in airframe")
                    .kind()
            })
            .collect();
        for k in VehicleKind::ALL {
            assert!(kinds.contains(&k), "no bench airframe of kind {}", k.name());
        }
    }
}
