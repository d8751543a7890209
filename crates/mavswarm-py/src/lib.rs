//! `mavswarm._world`: the emulator's world in-process from Python, the
//! paper's "one instance per vehicle, then step" for Python users. The
//! module holds the core the binary runs (the same scenario parser, the
//! same [`ScriptedRun`] a batch run steps); `python/mavswarm/world.py`
//! wraps it into `mavswarm.World` with numpy arrays.
//!
//! Every value that comes in is checked here or by the core, as over
//! MAVLink: commands go through [`Agent::command`], which refuses what the
//! vehicle cannot do with the same [`Outcome`] a COMMAND_ACK carries.

use std::path::{Path, PathBuf};

use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use mavswarm::link::mission_items::{WireItem, decode_list};
use mavswarm::math::{Real, Vector3};
use mavswarm::record::events::{EventLine, format_line};
use mavswarm::record::truth::{landed_name, mode_name};
use mavswarm::record::{RecordConfig, Recorder, WhenFull};
use mavswarm::scenario::Scenario;
use mavswarm::sim::runner::Lockstep;
use mavswarm::sim::scripted::ScriptedRun;
use mavswarm::sim::tap::{Tap, event_record};
use mavswarm::vehicle::{Agent, Command, Event, FlightMode, MissionType, Outcome, Setpoint};

/// Bytes of one row of [`World::state_bytes`]; `python/mavswarm/world.py`
/// builds the numpy dtype of the same layout and checks this size.
const ROW_BYTES: usize = 1 + 4 * KIND_CHARS + 8 * 16 + 1 + 4 * MODE_CHARS + 4 * LANDED_CHARS + 8;
/// Characters of the `kind` field (numpy `U10`).
const KIND_CHARS: usize = 10;
/// Characters of the `mode` field (numpy `U16`).
const MODE_CHARS: usize = 16;
/// Characters of the `landed` field (numpy `U9`).
const LANDED_CHARS: usize = 9;
/// The `[link]` table of `ports="os"`: every linked vehicle's sockets on
/// ports the OS picks, and no fixed remote (each link answers the peers
/// that send to it).
const OS_LINK_TABLE: &str = "\n[link]\ngcs_local_port = 0\napi_local_port = 0\ngcs_remote = \"127.0.0.1:0\"\napi_remote_port = 0\n";
/// Most events kept between two calls of `events()`; older ones are
/// dropped (and counted) so that a script that never reads them cannot
/// grow the process without bound.
const MAX_EVENTS: usize = 100_000;
/// Most ticks one `step` call may ask for (an hour at 250 Hz ×1000).
const MAX_TICKS: u64 = 1_000_000_000;
/// Fleets of at least this many vehicles step on the world's threads
/// (the same states either way: the world's stepping is deterministic).
const PARALLEL_MIN_VEHICLES: usize = 128;
/// Physics rates a fleet world accepts, Hz (as a scenario's `[sim]`).
const PHYSICS_RATE_HZ: (Real, Real) = (50.0, 10_000.0);

/// A recording into a run directory, as `batch --record` writes one.
struct Recording {
    recorder: Recorder,
    tap: Tap,
}

/// The world of a scenario or a fleet, stepped from Python.
#[pyclass(module = "mavswarm._world", unsendable)]
struct World {
    scenario: Scenario,
    run: ScriptedRun,
    /// Agent index of each sysid.
    index: Box<[Option<u32>; 256]>,
    events: Vec<(u8, Real, Event)>,
    events_dropped: u64,
    record_dir: Option<PathBuf>,
    recording: Option<Recording>,
    names: std::cell::RefCell<Names>,
    /// The MAVLink links of the vehicles `links=` chose.
    links: Option<Lockstep>,
}

fn config_err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

impl World {
    fn build(
        scenario: &Scenario,
        record_dir: Option<&Path>,
    ) -> PyResult<(ScriptedRun, Option<Recording>)> {
        let recording = match record_dir {
            None => None,
            Some(dir) => {
                let mut cfg = RecordConfig::new(
                    dir.to_path_buf(),
                    scenario.epoch_unix_s.saturating_mul(1_000_000),
                );
                cfg.when_full = WhenFull::Block;
                cfg.queue_len = 4096;
                let recorder =
                    Recorder::create(cfg).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
                let tap = Tap::new(
                    recorder.sink(),
                    1.0 / scenario.physics_rate_hz,
                    scenario.truth_rate_hz,
                );
                Some(Recording { recorder, tap })
            }
        };
        let mut run = ScriptedRun::new(scenario, recording.as_ref().map(|r| &r.tap));
        // The world's threads pay for themselves from a few chunks of 16
        // vehicles on: below, handing each tick to the pool costs more than
        // it saves (measured: 100 quads step 25 % slower in parallel).
        let parallel = run.world.agents.len() >= PARALLEL_MIN_VEHICLES;
        run.world.set_parallel(parallel);
        Ok((run, recording))
    }

    fn reindex(&mut self) {
        let mut index = Box::new([None; 256]);
        for (i, &s) in self.run.sysids().iter().enumerate() {
            index[usize::from(s)] = u32::try_from(i).ok();
        }
        self.index = index;
    }

    fn agent_index(&self, sysid: u8) -> PyResult<usize> {
        self.index[usize::from(sysid)]
            .map(|i| i as usize)
            .ok_or_else(|| PyKeyError::new_err(format!("no vehicle with sysid {sysid}")))
    }

    /// Checks every sysid first, so that a bad one changes nothing.
    fn indices(&self, sysids: &[u8]) -> PyResult<Vec<usize>> {
        sysids.iter().map(|&s| self.agent_index(s)).collect()
    }

    fn finish_recording(&mut self) -> PyResult<()> {
        if let Some(r) = self.recording.take() {
            drop(r.tap);
            let report = r
                .recorder
                .finish()
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            if let Some(e) = report.error {
                return Err(PyRuntimeError::new_err(format!("recording: {e}")));
            }
        }
        Ok(())
    }

    /// The same command to every vehicle of `sysids`.
    fn command_all(&mut self, sysids: &[u8], cmd: Command) -> PyResult<Vec<&'static str>> {
        self.command_each(sysids, std::iter::repeat(Some(cmd)))
    }

    /// One command per vehicle of `sysids`, through [`Agent::command`]
    /// (which denies values outside the world bound); `None`, a target the
    /// link would refuse to decode, is denied as well. Every sysid is
    /// checked first.
    fn command_each(
        &mut self,
        sysids: &[u8],
        cmds: impl IntoIterator<Item = Option<Command>>,
    ) -> PyResult<Vec<&'static str>> {
        let idx = self.indices(sysids)?;
        let agents = &mut self.run.world.agents;
        Ok(idx
            .into_iter()
            .zip(cmds)
            .map(|(i, c)| outcome_name(c.map_or(Outcome::Denied, |c| agents[i].command(c))))
            .collect())
    }

    fn tick_n(&mut self, ticks: u64) {
        let tap = self.recording.as_ref().map(|r| &r.tap);
        let (run, events) = (&mut self.run, &mut self.events);
        for _ in 0..ticks {
            run.tick(tap, Some(events), self.links.as_mut());
        }
        if self.events.len() > MAX_EVENTS {
            let extra = self.events.len() - MAX_EVENTS;
            self.events.drain(..extra);
            self.events_dropped += extra as u64;
        }
    }
}

/// Removes the files a recording of `sysids` wrote into `dir` (truth,
/// tlogs, events, summaries); a file that is not there is no error.
fn remove_recording(dir: &Path, sysids: &[u8]) -> PyResult<()> {
    use mavswarm::record::{EVENTS_FILE, SUMMARY_FILE, VEHICLES_FILE, tlog_path, truth_path};
    let mut files = vec![
        dir.join(EVENTS_FILE),
        dir.join(SUMMARY_FILE),
        dir.join(VEHICLES_FILE),
    ];
    for &s in sysids {
        files.push(truth_path(dir, s));
        files.push(tlog_path(dir, s));
    }
    for f in files {
        match std::fs::remove_file(&f) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(PyRuntimeError::new_err(format!(
                    "reset: cannot remove {}: {e}",
                    f.display()
                )));
            }
            _ => {}
        }
    }
    Ok(())
}

/// The name of an outcome, as `mavswarm.World` returns it (`accepted`,
/// `temporarily_rejected`, `denied`, `unsupported`, `failed`).
fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Accepted => "accepted",
        Outcome::TemporarilyRejected => "temporarily_rejected",
        Outcome::Denied => "denied",
        Outcome::Unsupported => "unsupported",
        Outcome::Failed => "failed",
    }
}

/// The flight mode of a name: the truth CSV's names (`guided`, `mission`,
/// `hold`, `return_to_launch`, …) and the usual aliases (`offboard`,
/// `auto`, `loiter`, `rtl`, `position`, `altitude`).
fn mode_of(name: &str) -> Option<FlightMode> {
    const ALL: [FlightMode; 12] = [
        FlightMode::Manual,
        FlightMode::Stabilized,
        FlightMode::AltHold,
        FlightMode::PosHold,
        FlightMode::Guided,
        FlightMode::Mission,
        FlightMode::Takeoff,
        FlightMode::Land,
        FlightMode::ReturnToLaunch,
        FlightMode::Hold,
        FlightMode::Orbit,
        FlightMode::Follow,
    ];
    let n = name.to_ascii_lowercase();
    let alias = match n.as_str() {
        "offboard" => Some(FlightMode::Guided),
        "auto" => Some(FlightMode::Mission),
        "loiter" => Some(FlightMode::Hold),
        "rtl" => Some(FlightMode::ReturnToLaunch),
        "position" => Some(FlightMode::PosHold),
        "altitude" => Some(FlightMode::AltHold),
        _ => None,
    };
    alias.or_else(|| ALL.into_iter().find(|m| mode_name(*m) == n))
}

/// Appends `s` as `chars` UCS-4 code points (numpy's `U` fields), cut or
/// padded with NULs.
fn put_ucs4(out: &mut Vec<u8>, s: &str, chars: usize) {
    let mut n = 0;
    for c in s.chars().take(chars) {
        out.extend_from_slice(&u32::from(c).to_le_bytes());
        n += 1;
    }
    out.resize(out.len() + 4 * (chars - n), 0);
}

/// The UCS-4 encodings of the names rows carry (a few dozen static
/// strings), kept once encoded: a row copies them instead of encoding them.
/// Each field remembers its last name, which the next row mostly repeats.
#[derive(Default)]
struct Names {
    encoded: Vec<(NameKey, Box<[u8]>)>,
    last: [Option<usize>; 3],
}

/// A name's address and field width.
type NameKey = (usize, usize);

impl Names {
    /// Writes `s` into `out` (exactly `4 * chars` bytes) as field `field`
    /// (0: kind, 1: mode, 2: landed) encodes it.
    #[inline]
    fn put(&mut self, out: &mut [u8], field: usize, s: &'static str, chars: usize) {
        let key = (s.as_ptr() as usize, chars);
        let hit = match self.last[field] {
            Some(i) if self.encoded[i].0 == key => i,
            _ => {
                let i = match self.encoded.iter().position(|(k, _)| *k == key) {
                    Some(i) => i,
                    None => {
                        let mut b = Vec::with_capacity(4 * chars);
                        put_ucs4(&mut b, s, chars);
                        self.encoded.push((key, b.into_boxed_slice()));
                        self.encoded.len() - 1
                    }
                };
                self.last[field] = Some(i);
                i
            }
        };
        out.copy_from_slice(&self.encoded[hit].1);
    }
}

/// Writes into a row, field after field.
struct RowWriter<'a> {
    row: &'a mut [u8],
    at: usize,
}

impl RowWriter<'_> {
    #[inline]
    fn take(&mut self, n: usize) -> &mut [u8] {
        let s = &mut self.row[self.at..self.at + n];
        self.at += n;
        s
    }

    #[inline]
    fn f64s(&mut self, xs: &[Real]) {
        for (c, x) in self.take(8 * xs.len()).chunks_exact_mut(8).zip(xs) {
            c.copy_from_slice(&x.to_le_bytes());
        }
    }
}

/// Writes one row of `a` into `row` (exactly [`ROW_BYTES`] bytes).
fn put_row(row: &mut [u8], names: &mut Names, sysid: u8, a: &Agent, estimate: bool) {
    let mut w = RowWriter { row, at: 0 };
    w.take(1)[0] = sysid;
    names.put(w.take(4 * KIND_CHARS), 0, a.kind().name(), KIND_CHARS);
    let pos = if estimate {
        a.estimate_pos_ned_m()
    } else {
        a.pos_ned_m()
    };
    let q = a.attitude();
    let (r, p, y) = q.euler_angles();
    w.f64s(pos.as_slice());
    w.f64s(a.vel_ned_mps().as_slice());
    w.f64s(&[q.w, q.i, q.j, q.k]);
    w.f64s(&[r.to_degrees(), p.to_degrees(), y.to_degrees()]);
    w.f64s(a.rates_frd_radps().as_slice());
    w.take(1)[0] = u8::from(a.armed());
    names.put(w.take(4 * MODE_CHARS), 1, mode_name(a.mode()), MODE_CHARS);
    names.put(
        w.take(4 * LANDED_CHARS),
        2,
        landed_name(a.landed_state()),
        LANDED_CHARS,
    );
    w.f64s(&[a.battery().soc()]);
    debug_assert_eq!(w.at, ROW_BYTES);
}

/// A 3-vector per sysid from a flat little-endian f64 buffer.
fn vectors(n: usize, data: &[u8]) -> PyResult<Vec<Vector3>> {
    if data.len() != n * 24 {
        return Err(PyValueError::new_err(format!(
            "targets: expected {n} rows of 3 float64 ({} bytes), got {} bytes",
            n * 24,
            data.len()
        )));
    }
    Ok(data
        .chunks_exact(24)
        .map(|c| {
            let f =
                |k: usize| Real::from_le_bytes(c[8 * k..8 * k + 8].try_into().expect("8 bytes"));
            Vector3::new(f(0), f(1), f(2))
        })
        .collect())
}

#[pymethods]
impl World {
    /// World(scenario=None, fleet=None, seed=None, physics_rate_hz=None,
    /// record=None): from a scenario file, or from fleet entries
    /// (`"quad:100"`, `"plane:4"`, …, as `mavswarm run --fleet`); `seed`
    /// replaces the scenario's; `record` is a directory that receives the
    /// truth rows and events as `batch --record` writes a run.
    #[new]
    #[pyo3(signature = (scenario=None, fleet=None, seed=None, physics_rate_hz=None, record=None, links=None, ports=None))]
    fn new(
        scenario: Option<PathBuf>,
        fleet: Option<Vec<String>>,
        seed: Option<u64>,
        physics_rate_hz: Option<Real>,
        record: Option<PathBuf>,
        links: Option<Vec<u8>>,
        ports: Option<&str>,
    ) -> PyResult<Self> {
        let link_table = match ports {
            None | Some("plan") => "",
            Some("os") if scenario.is_some() => {
                return Err(PyValueError::new_err(
                    "ports: a scenario's ports come from its [link] table (gcs_local_port = 0, api_local_port = 0 for ports the OS picks)",
                ));
            }
            Some("os") => OS_LINK_TABLE,
            Some(other) => {
                return Err(PyValueError::new_err(format!(
                    "ports: expected \"plan\" (the port plan, PX4's ports by default) or \"os\" (ports the OS picks), got {other:?}"
                )));
            }
        };
        let mut s = match (scenario, fleet) {
            (Some(path), None) => {
                if physics_rate_hz.is_some() {
                    return Err(PyValueError::new_err(
                        "physics_rate_hz: set it in the scenario's [sim] table (physics_rate_hz), not here",
                    ));
                }
                Scenario::load(&path).map_err(config_err)?
            }
            (None, Some(fleet)) => {
                let rate = physics_rate_hz.unwrap_or(250.0);
                if !(rate.is_finite() && (PHYSICS_RATE_HZ.0..=PHYSICS_RATE_HZ.1).contains(&rate)) {
                    return Err(PyValueError::new_err(format!(
                        "physics_rate_hz: expected {} to {} Hz, got {rate}",
                        PHYSICS_RATE_HZ.0, PHYSICS_RATE_HZ.1
                    )));
                }
                let text = format!("fleet = []\n\n[sim]\nphysics_rate_hz = {rate:?}\n{link_table}");
                let cwd =
                    std::env::current_dir().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
                Scenario::parse(&cwd.join("<fleet>"), &text, &fleet).map_err(config_err)?
            }
            (Some(_), Some(_)) => {
                return Err(PyValueError::new_err(
                    "give either scenario or fleet, not both",
                ));
            }
            (None, None) => return Err(PyValueError::new_err("give a scenario file or a fleet")),
        };
        if let Some(seed) = seed {
            s.seed = seed;
        }
        let (run, recording) = Self::build(&s, record.as_deref())?;
        let links = match links {
            None => None,
            Some(sysids) => {
                let mut idx = Vec::with_capacity(sysids.len());
                for id in sysids {
                    let i = s.vehicles.iter().position(|v| v.sysid == id);
                    let i = i.ok_or_else(|| {
                        PyKeyError::new_err(format!("links: no vehicle with sysid {id}"))
                    })?;
                    idx.push(i);
                }
                let mut l = Lockstep::bind(&s, &run.world, &idx)
                    .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
                l.set_tap(recording.is_some());
                Some(l)
            }
        };
        let mut w = Self {
            scenario: s,
            run,
            index: Box::new([None; 256]),
            events: Vec::new(),
            events_dropped: 0,
            record_dir: record,
            recording,
            names: Default::default(),
            links,
        };
        w.reindex();
        Ok(w)
    }

    /// Steps `ticks` physics ticks (the script, faults and every vehicle),
    /// without the GIL, on the world's threads.
    #[pyo3(signature = (ticks=1))]
    fn step(&mut self, py: Python<'_>, ticks: u64) -> PyResult<()> {
        if ticks > MAX_TICKS {
            return Err(PyValueError::new_err(format!(
                "ticks: at most {MAX_TICKS}, got {ticks}"
            )));
        }
        // The world is not Send (its agents hold trait objects), so the
        // GIL is released around a plain borrow.
        let this = SendPtr(self as *mut Self);
        py.detach(move || {
            let this = this;
            // SAFETY: `self` is borrowed mutably for the whole call and
            // Python cannot reach it while the GIL is released (the class
            // is `unsendable`: only this thread may touch it).
            unsafe { (*this.0).tick_n(ticks) }
        });
        Ok(())
    }

    /// Steps until the simulated time reaches `sim_s` (nothing when it
    /// already has).
    fn run_until(&mut self, py: Python<'_>, sim_s: Real) -> PyResult<()> {
        if !sim_s.is_finite() || sim_s > mavswarm::scenario::MAX_DURATION_S {
            return Err(PyValueError::new_err(format!(
                "sim_s: expected a finite time up to {} s, got {sim_s}",
                mavswarm::scenario::MAX_DURATION_S
            )));
        }
        let dt = self.run.world.dt_s();
        let now = self.run.world.time_s();
        let ticks = ((sim_s - now) / dt).round().max(0.0) as u64;
        self.step(py, ticks)
    }

    /// The simulated time, s.
    #[getter]
    fn time_s(&self) -> Real {
        self.run.world.time_s()
    }

    /// The physics step, s.
    #[getter]
    fn dt_s(&self) -> Real {
        self.run.world.dt_s()
    }

    /// The seed in force.
    #[getter]
    fn seed(&self) -> u64 {
        self.scenario.seed
    }

    /// The vehicles' sysids, in the world's order.
    fn sysids(&self) -> Vec<u8> {
        self.run.sysids().to_vec()
    }

    /// The world as built again at time 0, with `seed` (default: the seed
    /// in force); a recording starts again in the same directory.
    #[pyo3(signature = (seed=None))]
    fn reset(&mut self, seed: Option<u64>) -> PyResult<()> {
        self.finish_recording()?;
        if let Some(seed) = seed {
            self.scenario.seed = seed;
        }
        if let Some(dir) = &self.record_dir {
            // A new recording refuses to overwrite the files of the last:
            // those files go (and nothing else of the directory).
            remove_recording(dir, self.run.sysids())?;
        }
        let (run, recording) = Self::build(&self.scenario, self.record_dir.as_deref())?;
        self.run = run;
        if let Some(l) = &mut self.links {
            l.rebuild(&self.scenario, &self.run.world);
            l.set_tap(recording.is_some());
        }
        self.recording = recording;
        self.events.clear();
        self.reindex();
        Ok(())
    }

    /// Bytes per row of `state_bytes`.
    #[staticmethod]
    fn row_bytes() -> usize {
        ROW_BYTES
    }

    /// One packed row per vehicle (the layout of `mavswarm.world.STATE_DTYPE`):
    /// the truth, or with `estimate` the position the vehicle believes
    /// (sensors on; refused otherwise).
    #[pyo3(signature = (estimate=false))]
    fn state_bytes<'py>(&self, py: Python<'py>, estimate: bool) -> PyResult<Bound<'py, PyBytes>> {
        let agents = &self.run.world.agents;
        if estimate && !agents.iter().all(Agent::sensors_modelled) {
            return Err(PyValueError::new_err(
                "estimate: every vehicle needs its sensors on (a [fleet.sensors] preset in the scenario)",
            ));
        }
        let names = &mut *self.names.borrow_mut();
        let sysids = self.run.sysids();
        // Written straight into the bytes object: one pass, no copy.
        PyBytes::new_with(py, ROW_BYTES * agents.len(), |out| {
            let rows = out.chunks_exact_mut(ROW_BYTES);
            for ((row, a), &sysid) in rows.zip(agents.iter()).zip(sysids) {
                put_row(row, names, sysid, a, estimate);
            }
            Ok(())
        })
    }

    /// Arms each vehicle; one outcome name per sysid.
    fn arm(&mut self, sysids: Vec<u8>) -> PyResult<Vec<&'static str>> {
        self.command_all(&sysids, Command::Arm)
    }

    /// Disarms each vehicle (in the air only with `force`).
    #[pyo3(signature = (sysids, force=false))]
    fn disarm(&mut self, sysids: Vec<u8>, force: bool) -> PyResult<Vec<&'static str>> {
        self.command_all(&sysids, Command::Disarm { force })
    }

    /// Takes off to `alt_m` above home (None: the vehicle's default).
    #[pyo3(signature = (sysids, alt_m=None))]
    fn takeoff(&mut self, sysids: Vec<u8>, alt_m: Option<Real>) -> PyResult<Vec<&'static str>> {
        self.command_all(&sysids, Command::Takeoff { alt_rel_m: alt_m })
    }

    /// Lands where the vehicle is.
    fn land(&mut self, sysids: Vec<u8>) -> PyResult<Vec<&'static str>> {
        self.command_all(&sysids, Command::Land)
    }

    /// Returns to launch.
    fn return_to_launch(&mut self, sysids: Vec<u8>) -> PyResult<Vec<&'static str>> {
        self.command_all(&sysids, Command::ReturnToLaunch)
    }

    /// Changes the flight mode (`guided`/`offboard`, `mission`/`auto`,
    /// `hold`/`loiter`, `land`, `return_to_launch`/`rtl`, …).
    fn set_mode(&mut self, sysids: Vec<u8>, mode: &str) -> PyResult<Vec<&'static str>> {
        let m = mode_of(mode).ok_or_else(|| {
            PyValueError::new_err(format!(
                "mode: unknown mode {mode:?} (expected manual, stabilized, alt_hold, pos_hold, guided, offboard, \
                 mission, auto, takeoff, land, return_to_launch, rtl, hold, loiter, orbit or follow)"
            ))
        })?;
        self.command_all(&sysids, Command::SetMode(m))
    }

    /// Position targets, NED m, one row per sysid (a little-endian float64
    /// buffer of `n × 3`), as SET_POSITION_TARGET_LOCAL_NED with a position:
    /// followed in guided (offboard) mode while they keep coming.
    fn set_position_targets(
        &mut self,
        sysids: Vec<u8>,
        targets: &[u8],
    ) -> PyResult<Vec<&'static str>> {
        let v = vectors(sysids.len(), targets)?;
        let cmds: Vec<Command> = v
            .iter()
            .map(|p| {
                Command::Setpoint(Setpoint {
                    pos_ned_m: [Some(p.x), Some(p.y), Some(p.z)],
                    ..Setpoint::default()
                })
            })
            .collect();
        self.command_each(&sysids, cmds.into_iter().map(Some))
    }

    /// Velocity targets, NED m/s, as `set_position_targets`.
    fn set_velocity_targets(
        &mut self,
        sysids: Vec<u8>,
        targets: &[u8],
    ) -> PyResult<Vec<&'static str>> {
        let v = vectors(sysids.len(), targets)?;
        let cmds: Vec<Command> = v
            .iter()
            .map(|u| {
                Command::Setpoint(Setpoint {
                    vel_ned_mps: [Some(u.x), Some(u.y), Some(u.z)],
                    ..Setpoint::default()
                })
            })
            .collect();
        self.command_each(&sysids, cmds.into_iter().map(Some))
    }

    /// Attitude targets, as SET_ATTITUDE_TARGET with an attitude: one
    /// quaternion (w, x, y, z; body FRD to NED) per sysid as an `n × 4`
    /// little-endian float64 buffer, and one collective thrust per sysid
    /// (fraction of the maximum, clamped to 0..1) as an `n` float64 buffer.
    /// A quaternion whose norm is not finite or under 0.5, or a thrust that
    /// is not finite, is denied (the link refuses the same messages).
    fn set_attitude_targets(
        &mut self,
        sysids: Vec<u8>,
        quats_wxyz: &[u8],
        thrust: &[u8],
    ) -> PyResult<Vec<&'static str>> {
        let n = sysids.len();
        if quats_wxyz.len() != n * 32 || thrust.len() != n * 8 {
            return Err(PyValueError::new_err(format!(
                "attitude targets: expected {n} rows of 4 float64 and {n} thrusts, got {} and {} bytes",
                quats_wxyz.len(),
                thrust.len()
            )));
        }
        let f = |b: &[u8], k: usize| {
            Real::from_le_bytes(b[8 * k..8 * k + 8].try_into().expect("8 bytes"))
        };
        let cmds: Vec<Option<Command>> = (0..n)
            .map(|i| {
                let q = mavswarm::math::Quaternion::new(
                    f(quats_wxyz, 4 * i),
                    f(quats_wxyz, 4 * i + 1),
                    f(quats_wxyz, 4 * i + 2),
                    f(quats_wxyz, 4 * i + 3),
                );
                let norm = q.norm();
                let t = f(thrust, i);
                (norm.is_finite() && norm >= 0.5 && t.is_finite()).then(|| {
                    Command::Attitude(mavswarm::vehicle::AttitudeTarget {
                        attitude: Some(mavswarm::math::UnitQuaternion::new_normalize(q)),
                        rates_frd_radps: None,
                        thrust: t.clamp(0.0, 1.0),
                    })
                })
            })
            .collect();
        self.command_each(&sysids, cmds)
    }

    /// Replaces the mission of `sysid` with `items`: each a tuple
    /// `(command, frame, params1_4, lat_deg, lon_deg, alt_m, autocontinue)`
    /// as MISSION_ITEM_INT carries it (`python/mavswarm/world.py` builds
    /// them from dicts). Raises ValueError naming the first bad item.
    #[allow(clippy::type_complexity)]
    fn upload_mission(
        &mut self,
        sysid: u8,
        items: Vec<(u16, u8, [f32; 4], f64, f64, f32, bool)>,
    ) -> PyResult<()> {
        let i = self.agent_index(sysid)?;
        if items.len() > usize::from(u16::MAX) {
            return Err(PyValueError::new_err("items: at most 65535"));
        }
        let mut wire = Vec::with_capacity(items.len());
        for (seq, (command, frame, params, lat, lon, alt, autocontinue)) in
            items.into_iter().enumerate()
        {
            let deg_e7 = |d: f64, what: &str, max: f64| -> PyResult<i32> {
                if d.is_finite() && d.abs() <= max {
                    Ok((d * 1e7).round() as i32)
                } else {
                    Err(PyValueError::new_err(format!(
                        "item {seq}: {what}: expected ±{max}°, got {d}"
                    )))
                }
            };
            let mut w = WireItem::new(
                seq as u16,
                command,
                frame,
                deg_e7(lat, "lat_deg", 90.0)?,
                deg_e7(lon, "lon_deg", 180.0)?,
                alt,
            );
            w.params = params;
            w.autocontinue = autocontinue;
            wire.push(w);
        }
        let decoded =
            decode_list(&wire).map_err(|(k, e)| PyValueError::new_err(format!("item {k}: {e}")))?;
        let frame = *self.run.world.frame();
        self.run.world.agents[i]
            .set_mission_items(MissionType::Mission, decoded, &frame)
            .map_err(|(k, e)| PyValueError::new_err(format!("item {k}: {e}")))
    }

    /// The events since the last call, as the lines of a recording's
    /// events.jsonl (bytes, one JSON object per line), and how many were
    /// dropped because more than 100 000 waited.
    fn events_jsonl<'py>(&mut self, py: Python<'py>) -> (Bound<'py, PyBytes>, u64) {
        let mut out = Vec::new();
        for (sysid, t_s, e) in self.events.drain(..) {
            if let Some(event) = event_record(&e) {
                format_line(&EventLine { t_s, sysid, event }, &mut out);
            }
        }
        (
            PyBytes::new(py, &out),
            std::mem::take(&mut self.events_dropped),
        )
    }

    /// Latitude and longitude, degrees, of the point `north_m`, `east_m`
    /// from the world's home (its local frame).
    fn geo_of_ned(&self, north_m: Real, east_m: Real) -> PyResult<(f64, f64)> {
        let p = Vector3::new(north_m, east_m, 0.0);
        if mavswarm::env::bounds::check_ned(&p).is_err() {
            return Err(PyValueError::new_err(format!(
                "north_m, east_m: ({north_m}, {east_m}) is outside the world bound"
            )));
        }
        let g = self.run.world.frame().to_geo(&p);
        Ok((g.lat_deg, g.lon_deg))
    }

    /// The bound ports of each linked vehicle: `(sysid, gcs_local,
    /// gcs_remote, api_local, api_remote)` as `"ip:port"` strings (a remote
    /// port 0: the link answers only the peers that send to it).
    fn link_ports(&self) -> Vec<(u8, String, String, String, String)> {
        self.links.as_ref().map_or_else(Vec::new, |l| {
            l.ports()
                .into_iter()
                .map(|p| {
                    (
                        p.sysid,
                        p.gcs_local.to_string(),
                        p.gcs_remote.to_string(),
                        p.api_local.to_string(),
                        p.api_remote.to_string(),
                    )
                })
                .collect()
        })
    }

    /// The world's state hash (as `batch` prints it).
    fn state_hash(&self) -> u64 {
        self.run.world.state_hash()
    }

    /// Ends the recording (its files complete); the world goes on without.
    fn close(&mut self) -> PyResult<()> {
        self.finish_recording()
    }

    fn __len__(&self) -> usize {
        self.run.world.agents.len()
    }
}

impl Drop for World {
    fn drop(&mut self) {
        let _ = self.finish_recording();
    }
}

/// A raw pointer that may cross into `Python::detach` (see `World::step`).
struct SendPtr(*mut World);
// SAFETY: only dereferenced on the thread that holds the `&mut World`, for
// the duration of that borrow.
unsafe impl Send for SendPtr {}

/// The extension module.
#[pymodule]
fn _world(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<World>()?;
    m.add("ROW_BYTES", ROW_BYTES)?;
    Ok(())
}
