//! `mavswarm._world`: the emulator's world in-process from Python, the
//! paper's "one instance per vehicle, then step" for Python users. The
//! module holds the core the binary runs (the same scenario parser, the
//! same [`ScriptedRun`] a batch run steps); `python/mavswarm/world.py`
//! wraps it into `mavswarm.World` with numpy arrays.
//!
//! Every value that comes in is checked here or by the core, as over
//! MAVLink: commands go through [`Agent::command`], which refuses what the
//! vehicle cannot do with the same [`Outcome`](mavswarm::vehicle::Outcome)
//! a COMMAND_ACK carries.

use std::path::PathBuf;

use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use mavswarm::link::mission_items::{WireItem, decode_list};
use mavswarm::math::{Real, Vector3};
use mavswarm::record::Recorder;
use mavswarm::record::events::{EventLine, format_line};
use mavswarm::scenario::Scenario;
use mavswarm::sim::runner::Lockstep;
use mavswarm::sim::scripted::ScriptedRun;
use mavswarm::sim::tap::{Tap, event_record};
use mavswarm::vehicle::{Agent, Command, Event, MissionType, Setpoint};

mod attitude;
mod inner;
mod state;

use inner::{config_err, mode_of, remove_recording, vectors};

use state::{ROW_BYTES, StateRows};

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
    /// The rows `state_bytes` writes, kept between calls.
    rows: std::cell::RefCell<StateRows>,
    /// The MAVLink links of the vehicles `links=` chose.
    links: Option<Lockstep>,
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
                    let i = s.vehicles.iter().position(|v| v.sysid.get() == id);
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
            rows: Default::default(),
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

    /// For each vehicle, in the world's order: true for a kind that flies
    /// (the kind's policy, `VehicleKind::is_aircraft`).
    fn aircraft(&self) -> Vec<bool> {
        self.run
            .world
            .agents
            .iter()
            .map(|a| a.kind().is_aircraft())
            .collect()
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
        let rows = &mut *self.rows.borrow_mut();
        // One copy of the world's buffer into a new bytes object, which the
        // returned array owns.
        Ok(PyBytes::new(
            py,
            rows.fill(agents, self.run.sysids(), estimate),
        ))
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
                        p.sysid.get(),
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
