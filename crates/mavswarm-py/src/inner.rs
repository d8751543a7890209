//! The parts of `World` Python does not call: building a world and its
//! recording, the sysid index, commands to many vehicles, the stepping;
//! and the conversions of names and buffers the methods share.

use std::path::Path;

use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use mavswarm::math::{Real, Vector3};
use mavswarm::record::truth::mode_name;
use mavswarm::record::{RecordConfig, Recorder, WhenFull};
use mavswarm::scenario::Scenario;
use mavswarm::sim::scripted::ScriptedRun;
use mavswarm::sim::tap::Tap;
use mavswarm::vehicle::{Command, FlightMode, Outcome};

use super::{MAX_EVENTS, PARALLEL_MIN_VEHICLES, Recording, World};

pub(crate) fn config_err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

impl World {
    pub(crate) fn build(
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

    pub(crate) fn reindex(&mut self) {
        let mut index = Box::new([None; 256]);
        for (i, &s) in self.run.sysids().iter().enumerate() {
            index[usize::from(s)] = u32::try_from(i).ok();
        }
        self.index = index;
    }

    pub(crate) fn agent_index(&self, sysid: u8) -> PyResult<usize> {
        self.index[usize::from(sysid)]
            .map(|i| i as usize)
            .ok_or_else(|| PyKeyError::new_err(format!("no vehicle with sysid {sysid}")))
    }

    /// Checks every sysid first, so that a bad one changes nothing.
    pub(crate) fn indices(&self, sysids: &[u8]) -> PyResult<Vec<usize>> {
        sysids.iter().map(|&s| self.agent_index(s)).collect()
    }

    pub(crate) fn finish_recording(&mut self) -> PyResult<()> {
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
    pub(crate) fn command_all(
        &mut self,
        sysids: &[u8],
        cmd: Command,
    ) -> PyResult<Vec<&'static str>> {
        self.command_each(sysids, std::iter::repeat(Some(cmd)))
    }

    /// One command per vehicle of `sysids`, through
    /// [`Agent::command`](mavswarm::vehicle::Agent::command) (which denies
    /// values outside the world bound); `None`, a target the link would
    /// refuse to decode, is denied as well. Every sysid is
    /// checked first.
    pub(crate) fn command_each(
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

    pub(crate) fn tick_n(&mut self, ticks: u64) {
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
pub(crate) fn remove_recording(dir: &Path, sysids: &[u8]) -> PyResult<()> {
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
pub(crate) fn outcome_name(o: Outcome) -> &'static str {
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
pub(crate) fn mode_of(name: &str) -> Option<FlightMode> {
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
    alias.or_else(|| FlightMode::ALL.into_iter().find(|m| mode_name(*m) == n))
}

/// A 3-vector per sysid from a flat little-endian f64 buffer.
pub(crate) fn vectors(n: usize, data: &[u8]) -> PyResult<Vec<Vector3>> {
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
