//! Batch and Monte Carlo runs: the same core as real time, with no sockets,
//! stepping as fast as the machine allows. `N` copies of a scenario, over
//! the cartesian product of `--sweep` values, each with its own seed derived
//! from `(seed, run index)`, spread over a rayon pool; the results come back
//! in run order, so serial and parallel runs give the same table, byte for
//! byte.
//!
//! A batch holds at most [`MAX_RUNS`] runs (`--runs` × the product of the
//! sweep sizes, each sweep at most
//! [`crate::scenario::overrides::MAX_SWEEP_STEPS`] values), and a run lasts
//! at most [`MAX_DURATION_S`] simulated seconds: larger plans are refused
//! before any list of runs is built.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::config::ConfigError;
use crate::math::{Real, Vector3};
use crate::record::{RecordConfig, RecordError, Recorder, WhenFull, run_dir};
use crate::scenario::overrides::{Sweep, parse_value, set};
use crate::scenario::{MAX_DURATION_S, Scenario};
use crate::sim::scripted::ScriptedRun;
use crate::sim::tap::Tap;
use crate::vehicle::LandedState;

/// Why a batch could not run.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// A run's scenario or the pool.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A run's recording.
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// Most runs in one batch: `--runs` × the product of the `--sweep` sizes.
pub const MAX_RUNS: usize = 100_000;

/// Most worker threads a batch may ask for (`--jobs`): each is an OS
/// thread with its own stack, and more than the machine has cores only
/// adds switching. A larger `--jobs` is refused before any run starts.
pub const MAX_JOBS: usize = 1024;

/// Checks `--jobs` (0: one per core) against [`MAX_JOBS`].
///
/// # Errors
/// A message naming `--jobs` and the bound.
pub fn check_jobs(jobs: usize) -> Result<usize, String> {
    if jobs > MAX_JOBS {
        Err(format!(
            "--jobs: expected 0 (one per core) to {MAX_JOBS} worker threads, got {jobs}"
        ))
    } else {
        Ok(jobs)
    }
}

fn pool(jobs: usize) -> Result<rayon::ThreadPool, ConfigError> {
    let invalid = |e: String| ConfigError::invalid(Path::new("--jobs"), "jobs", e);
    rayon::ThreadPoolBuilder::new()
        .num_threads(check_jobs(jobs).map_err(invalid)?)
        .build()
        .map_err(|e| invalid(e.to_string()))
}

/// One run of a batch: its index, seed and swept values.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Index in the whole batch (0-based).
    pub index: usize,
    /// The run's seed.
    pub seed: u64,
    /// `(key, value)` of every sweep, in the order given.
    pub values: Vec<(String, toml::Value)>,
}

/// What one run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The run.
    pub spec: RunSpec,
    /// Every scripted command ran and every vehicle ended disarmed on the
    /// ground.
    pub completed: bool,
    /// Airborne time summed over the fleet, s.
    pub flight_time_s: Real,
    /// Collisions reported: vehicle pairs whose collision spheres touched
    /// (once per pair and contact) and contacts with obstacles.
    pub collisions: u32,
    /// Largest distance from a held target, 10 s or more after the target
    /// was set, m.
    pub worst_tracking_error_m: Real,
    /// Propulsion energy used by the fleet, J.
    pub energy_j: Real,
    /// Hash of the final state of every vehicle.
    pub state_hash: u64,
}

/// A batch: a scenario document, its overrides and the run plan.
#[derive(Debug, Clone)]
pub struct Batch {
    file: PathBuf,
    doc: toml::Value,
    sweeps: Vec<Sweep>,
    runs_per_point: usize,
    seed: u64,
    duration_s: Real,
    /// The first run's fleet size, for [`Batch::group_size`].
    vehicles_per_run: usize,
}

/// SplitMix64: the seed of run `index` from the batch seed.
pub fn run_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(index as u64 + 1));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Batch {
    /// A batch of `file` with `--set` overrides and sweeps.
    ///
    /// # Errors
    /// A bad file, override or sweep, or a run whose scenario does not
    /// validate (every run is checked before any runs).
    pub fn new(
        file: &Path,
        sets: &[String],
        sweeps: &[String],
        runs_per_point: usize,
        seed: u64,
        duration_s: Option<Real>,
    ) -> Result<Self, ConfigError> {
        let text = crate::config::read_file(file)?;
        let mut doc: toml::Value = crate::config::parse_toml(file, &text)?;
        for s in sets {
            let (k, v) = s.split_once('=').ok_or_else(|| {
                ConfigError::invalid(Path::new("--set"), s.clone(), "expected KEY=VALUE")
            })?;
            set(&mut doc, k, parse_value(v))?;
        }
        if runs_per_point == 0 || runs_per_point > MAX_RUNS {
            return Err(ConfigError::invalid(
                Path::new("--runs"),
                "",
                format!("expected 1 to {MAX_RUNS} runs, got {runs_per_point}"),
            ));
        }
        let sweeps = sweeps
            .iter()
            .map(|s| Sweep::parse(s))
            .collect::<Result<Vec<_>, _>>()?;
        // Runs = runs per point × the product of the sweep sizes, checked
        // before any list of runs is built.
        let total = sweeps.iter().try_fold(runs_per_point, |acc, s| {
            acc.checked_mul(s.values.len()).filter(|t| *t <= MAX_RUNS)
        });
        if total.is_none() {
            let sizes: Vec<String> = sweeps.iter().map(|s| s.values.len().to_string()).collect();
            return Err(ConfigError::invalid(
                Path::new("--runs"),
                "",
                format!(
                    "{runs_per_point} runs × sweep sizes [{}] is more than the {MAX_RUNS} runs a batch may hold",
                    sizes.join(", ")
                ),
            ));
        }
        let mut b = Self {
            file: file.to_path_buf(),
            doc,
            sweeps,
            runs_per_point,
            seed,
            duration_s: 0.0,
            vehicles_per_run: 0,
        };
        let first = b.scenario(&b.specs()[0])?;
        b.vehicles_per_run = first.vehicles.len();
        b.duration_s = match duration_s.or(first.duration_s) {
            Some(d) if d.is_finite() && d > 0.0 && d <= MAX_DURATION_S => d,
            other => {
                let got = other.map_or_else(|| "none".to_string(), |d| d.to_string());
                return Err(ConfigError::invalid(
                    Path::new("--duration"),
                    "",
                    format!(
                        "expected a number of seconds in (0, {MAX_DURATION_S}] \
                         (--duration or [sim] duration_s), got {got}"
                    ),
                ));
            }
        };
        // Copies of one sweep point share its scenario: check each point once.
        for spec in b.specs().iter().step_by(b.runs_per_point) {
            b.scenario(spec)?;
        }
        Ok(b)
    }

    /// Every run, in order: the sweep points (first sweep slowest), each
    /// repeated `runs` times.
    pub fn specs(&self) -> Vec<RunSpec> {
        let mut points: Vec<Vec<(String, toml::Value)>> = vec![vec![]];
        for s in &self.sweeps {
            points = points
                .into_iter()
                .flat_map(|p| {
                    s.values.iter().map(move |v| {
                        let mut q = p.clone();
                        q.push((s.key.clone(), v.clone()));
                        q
                    })
                })
                .collect();
        }
        let mut out = Vec::new();
        for p in points {
            for _ in 0..self.runs_per_point {
                let index = out.len();
                out.push(RunSpec {
                    index,
                    seed: run_seed(self.seed, index),
                    values: p.clone(),
                });
            }
        }
        out
    }

    /// The scenario of one run.
    ///
    /// # Errors
    /// A sweep value the scenario rejects.
    pub fn scenario(&self, spec: &RunSpec) -> Result<Scenario, ConfigError> {
        let mut doc = self.doc.clone();
        for (k, v) in &spec.values {
            set(&mut doc, k, v.clone())?;
        }
        let text = toml::to_string(&doc)
            .map_err(|e| ConfigError::invalid(&self.file, "(document)", e.to_string()))?;
        let mut s = Scenario::parse(&self.file, &text, &[])?;
        s.seed = spec.seed;
        Ok(s)
    }

    /// The CSV header.
    pub fn header(&self) -> String {
        let mut h = vec!["run".to_string(), "seed".to_string()];
        h.extend(self.sweeps.iter().map(|s| s.key.clone()));
        h.extend(
            [
                "completed",
                "flight_time_s",
                "collisions",
                "worst_tracking_error_m",
                "energy_j",
                "state_hash",
            ]
            .map(String::from),
        );
        h.join(",")
    }

    /// [`Batch::run`], recording each run into `DIR/run-NNNN/` when `dir`
    /// is given (truth rows, events and the run summary; a batch has no
    /// MAVLink links, so no `.tlog`).
    ///
    /// # Errors
    /// [`BatchError::Config`] as [`Batch::run`]; [`BatchError::Record`]
    /// when a run's recording directory cannot be created.
    pub fn run_recorded(
        &self,
        specs: &[RunSpec],
        jobs: usize,
        dir: Option<&Path>,
        progress: &(dyn Fn() + Sync),
    ) -> Result<Vec<RunResult>, BatchError> {
        let Some(dir) = dir else {
            return Ok(self.run(specs, jobs, progress)?);
        };
        std::fs::create_dir_all(dir).map_err(|source| RecordError::CreateDir {
            path: dir.to_path_buf(),
            source,
        })?;
        self.in_groups(specs, jobs, progress, |scenarios, specs| {
            Ok(run_recorded_group(scenarios, specs, self.duration_s, dir)?)
        })
    }

    /// Runs `specs` on `jobs` threads (0: all cores), calling `progress`
    /// after each run, and returns the results in run order.
    ///
    /// Runs of a few vehicles go a few at a time on one thread, their
    /// worlds stepped together ([`ScriptedRun::tick_together`]) so that
    /// their multirotors fill the physics lanes; each run's result is the
    /// same, bit for bit, as when it runs alone.
    ///
    /// # Errors
    /// A run whose scenario does not validate.
    pub fn run(
        &self,
        specs: &[RunSpec],
        jobs: usize,
        progress: &(dyn Fn() + Sync),
    ) -> Result<Vec<RunResult>, ConfigError> {
        self.in_groups(specs, jobs, progress, |scenarios, specs| {
            Ok(run_group(scenarios, specs, self.duration_s, &[]))
        })
    }

    /// `specs` in groups of [`Batch::group_size`] on `jobs` threads, each
    /// group's scenarios run by `run`, `progress` called for each run of a
    /// finished group; the results in run order.
    fn in_groups<E: From<ConfigError> + Send>(
        &self,
        specs: &[RunSpec],
        jobs: usize,
        progress: &(dyn Fn() + Sync),
        run: impl Fn(&[Scenario], &[RunSpec]) -> Result<Vec<RunResult>, E> + Sync,
    ) -> Result<Vec<RunResult>, E> {
        let pool = pool(jobs)?;
        let group = self.group_size(specs.len(), pool.current_num_threads());
        pool.install(|| {
            let groups: Vec<Vec<RunResult>> = specs
                .par_chunks(group)
                .map(|specs| {
                    let scenarios: Vec<Scenario> = specs
                        .iter()
                        .map(|s| self.scenario(s))
                        .collect::<Result<_, _>>()?;
                    let r = run(&scenarios, specs)?;
                    r.iter().for_each(|_| progress());
                    Ok(r)
                })
                .collect::<Result<_, E>>()?;
            Ok(groups.into_iter().flatten().collect())
        })
    }

    /// How many of `runs` runs one thread of `threads` steps together: up
    /// to [`GROUP_RUNS`] while a run holds fewer than
    /// [`GROUP_MAX_VEHICLES`] vehicles (as the first run's scenario has
    /// it), and never so many that a thread is left without runs.
    fn group_size(&self, runs: usize, threads: usize) -> usize {
        if self.vehicles_per_run >= GROUP_MAX_VEHICLES {
            return 1;
        }
        runs.div_ceil(threads.max(1)).clamp(1, GROUP_RUNS)
    }
}

/// Most runs stepped together on one thread: four runs hold a multiple of
/// the four physics lanes, whatever their fleet.
pub const GROUP_RUNS: usize = 4;

/// Runs of this many vehicles or more fill their lanes alone and are
/// stepped one at a time.
pub const GROUP_MAX_VEHICLES: usize = 16;

/// Records each run of a group into `dir` (blocking when a writer falls
/// behind, so that every record is written and two batches give identical
/// files).
fn run_recorded_group(
    scenarios: &[Scenario],
    specs: &[RunSpec],
    duration_s: Real,
    dir: &Path,
) -> Result<Vec<RunResult>, RecordError> {
    let mut recorders = Vec::with_capacity(specs.len());
    for (scenario, spec) in scenarios.iter().zip(specs) {
        let mut cfg = RecordConfig::new(
            run_dir(dir, spec.index),
            scenario.epoch_unix_s.saturating_mul(1_000_000),
        );
        cfg.when_full = WhenFull::Block;
        cfg.queue_len = 4096;
        recorders.push(Recorder::create(cfg)?);
    }
    let taps: Vec<Tap> = scenarios
        .iter()
        .zip(&recorders)
        .map(|(s, rec)| Tap::new(rec.sink(), 1.0 / s.physics_rate_hz, s.truth_rate_hz))
        .collect();
    let tap_refs: Vec<Option<&Tap>> = taps.iter().map(Some).collect();
    let results = run_group(scenarios, specs, duration_s, &tap_refs);
    drop(tap_refs);
    drop(taps);
    for (recorder, r) in recorders.into_iter().zip(&results) {
        let report = recorder.finish()?;
        if let Some(e) = report.error {
            tracing::error!("recording of run {}: {e}", r.spec.index);
        }
    }
    Ok(results)
}

/// Runs one scenario for `duration_s` of simulated time, serially.
pub fn run_one(scenario: &Scenario, spec: RunSpec, duration_s: Real) -> RunResult {
    let mut r = run_group(std::slice::from_ref(scenario), &[spec], duration_s, &[]);
    r.pop().expect("one run")
}

/// What a run measures as it goes.
struct Tally {
    r: RunResult,
    ticks: u64,
    /// Each vehicle's held target and since when.
    targets: Vec<(Option<Vector3>, Real)>,
}

impl Tally {
    fn new(spec: RunSpec, run: &ScriptedRun, duration_s: Real) -> Self {
        let n = run.world.agents.len();
        Self {
            r: RunResult {
                spec,
                completed: false,
                flight_time_s: 0.0,
                collisions: 0,
                worst_tracking_error_m: 0.0,
                energy_j: 0.0,
                state_hash: 0,
            },
            ticks: (duration_s / run.world.dt_s()).round() as u64,
            targets: vec![(None, 0.0); n],
        }
    }

    fn after_tick(&mut self, world: &crate::world::World) {
        let (dt, now, r) = (world.dt_s(), world.time_s(), &mut self.r);
        for (a, target) in world.agents.iter().zip(&mut self.targets) {
            if a.landed_state() != LandedState::OnGround {
                r.flight_time_s += dt;
            }
            r.energy_j += a.power_w() * dt;
            let t = a.position_target();
            if t != target.0 {
                *target = (t, now);
            } else if let Some(t) = t
                && now - target.1 >= 10.0
            {
                r.worst_tracking_error_m = r.worst_tracking_error_m.max((a.pos_ned_m() - t).norm());
            }
        }
    }

    fn finish(mut self, run: &ScriptedRun) -> RunResult {
        let world = &run.world;
        self.r.collisions = u32::try_from(world.collisions()).unwrap_or(u32::MAX);
        self.r.completed = run.script_done()
            && world
                .agents
                .iter()
                .all(|a| !a.armed() && a.landed_state() == LandedState::OnGround);
        self.r.state_hash = world.state_hash();
        self.r
    }
}

/// Runs a group of scenarios for `duration_s` of simulated time each, on
/// this thread, their worlds stepped together while every one of them has
/// ticks to go (each alone after that), recording truth rows and events
/// into each run's tap when `taps` has them (as long as `scenarios`, or
/// empty). Each result equals the run's alone, bit for bit. Not inlined:
/// the instruction-count guard counts this function.
#[inline(never)]
pub fn run_group(
    scenarios: &[Scenario],
    specs: &[RunSpec],
    duration_s: Real,
    taps: &[Option<&Tap>],
) -> Vec<RunResult> {
    let tap = |i: usize| taps.get(i).copied().flatten();
    let mut runs: Vec<ScriptedRun> = scenarios
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut run = ScriptedRun::new(s, tap(i));
            run.world.set_parallel(false);
            run
        })
        .collect();
    let mut tallies: Vec<Tally> = runs
        .iter()
        .zip(specs)
        .map(|(run, spec)| Tally::new(spec.clone(), run, duration_s))
        .collect();
    let longest = tallies.iter().map(|t| t.ticks).max().unwrap_or(0);
    for tick in 0..longest {
        if tallies.iter().all(|t| tick < t.ticks) {
            ScriptedRun::tick_together(&mut runs, taps);
        } else {
            for (i, (run, t)) in runs.iter_mut().zip(&tallies).enumerate() {
                if tick < t.ticks {
                    run.tick(tap(i), None, None);
                }
            }
        }
        for (run, t) in runs.iter().zip(&mut tallies) {
            if tick < t.ticks {
                t.after_tick(&run.world);
            }
        }
    }
    tallies
        .into_iter()
        .zip(&runs)
        .map(|(t, run)| t.finish(run))
        .collect()
}

impl RunResult {
    /// The CSV row (fixed decimals, so the same run prints the same bytes).
    pub fn csv_row(&self) -> String {
        let mut f = vec![self.spec.index.to_string(), self.spec.seed.to_string()];
        f.extend(self.spec.values.iter().map(|(_, v)| v.to_string()));
        f.push(self.completed.to_string());
        f.push(format!("{:.3}", self.flight_time_s));
        f.push(self.collisions.to_string());
        f.push(format!("{:.4}", self.worst_tracking_error_m));
        f.push(format!("{:.1}", self.energy_j));
        f.push(format!("{:016x}", self.state_hash));
        f.join(",")
    }
}

/// The runs of shard `k` of `n` (0-based): contiguous blocks, so the shard
/// tables concatenated in order are the whole table.
pub fn shard(specs: Vec<RunSpec>, k: usize, n: usize) -> Vec<RunSpec> {
    let total = specs.len();
    let (lo, hi) = (k * total / n, (k + 1) * total / n);
    specs
        .into_iter()
        .filter(|s| s.index >= lo && s.index < hi)
        .collect()
}
