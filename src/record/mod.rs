//! Recording: what a run leaves behind for analysis, in formats other tools
//! read. An edge of the crate (it writes files and runs a thread); the core
//! never imports it.
//!
//! - [`tlog`]: per vehicle, every MAVLink frame, as MAVProxy's `.tlog`.
//! - [`truth`]: per vehicle, the true simulated state as CSV.
//! - [`events`]: arm, modes, commands, mission progress, … as JSON Lines.
//! - [`summary`]: per vehicle, distance, flight time, tracking error,
//!   energy, as `summary.json` and `vehicles.csv`.
//! - [`Recorder`]: owns the files on a writer thread fed through a bounded
//!   channel, so the tick never waits on a disk.
//!
//! ## Layout of a recording directory
//!
//! ```text
//! DIR/vehicle-<sysid>.tlog   every frame the vehicle sent and received
//! DIR/truth-<sysid>.csv      its ground truth (columns: truth::TRUTH_COLUMNS)
//! DIR/events.jsonl           every vehicle's events, in run order
//! DIR/summary.json           the run summary (rewritten once a second, final at close)
//! DIR/vehicles.csv           the summary, one row per vehicle
//! ```
//!
//! A batch puts each run's recording in `DIR/run-NNNN/` ([`run_dir`]).
//! `docs/recording.md` documents every file and column.

pub mod events;
mod recorder;
pub mod summary;
pub mod tlog;
pub mod truth;

use std::path::{Path, PathBuf};

pub use events::{EventLine, EventRecord};
pub use recorder::{RecordConfig, RecordReport, RecordSink, Recorder, WhenFull};
pub use summary::{RunSummary, VehicleSummary};
pub use truth::TruthRow;

/// The event log's file name.
pub const EVENTS_FILE: &str = "events.jsonl";
/// The run summary's file name.
pub const SUMMARY_FILE: &str = "summary.json";
/// The per-vehicle summary table's file name.
pub const VEHICLES_FILE: &str = "vehicles.csv";

/// `DIR/vehicle-<sysid>.tlog`.
pub fn tlog_path(dir: &Path, sysid: u8) -> PathBuf {
    dir.join(format!("vehicle-{sysid}.tlog"))
}

/// `DIR/truth-<sysid>.csv`.
pub fn truth_path(dir: &Path, sysid: u8) -> PathBuf {
    dir.join(format!("truth-{sysid}.csv"))
}

/// A batch run's recording directory, `DIR/run-NNNN` (`index` from 0,
/// four digits at least).
///
/// # Example
/// ```
/// use std::path::Path;
/// assert_eq!(mavswarm::record::run_dir(Path::new("out"), 7), Path::new("out/run-0007"));
/// ```
pub fn run_dir(dir: &Path, index: usize) -> PathBuf {
    dir.join(format!("run-{index:04}"))
}

/// What went wrong with a recording or while reading one back. Every
/// variant names the file or directory.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The recording directory could not be created.
    #[error("cannot create recording directory {path}: {source}")]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file in it could not be created (the directory is not writable).
    #[error("cannot create recording file {path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing failed (a full disk, a vanished directory).
    #[error("cannot write recording file {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The writer thread could not be started or died.
    #[error("recording writer thread: {0}")]
    Thread(String),
    /// A recording file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A recording file does not hold what it should.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The 1-based line (0: the whole file).
        line: usize,
        /// What was wrong.
        message: String,
    },
}

fn read_text(path: &Path) -> Result<String, RecordError> {
    std::fs::read_to_string(path).map_err(|source| RecordError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads `DIR/summary.json`.
///
/// # Errors
/// [`RecordError::Read`] when it cannot be read, [`RecordError::Parse`]
/// when it is not a summary.
pub fn read_summary(dir: &Path) -> Result<RunSummary, RecordError> {
    let path = dir.join(SUMMARY_FILE);
    serde_json::from_str(&read_text(&path)?).map_err(|e| RecordError::Parse {
        line: e.line(),
        message: e.to_string(),
        path,
    })
}

/// Reads `DIR/events.jsonl` (an absent file is no events).
///
/// # Errors
/// [`RecordError::Read`] or [`RecordError::Parse`], with the file.
pub fn read_events(dir: &Path) -> Result<Vec<EventLine>, RecordError> {
    let path = dir.join(EVENTS_FILE);
    if !path.exists() {
        return Ok(Vec::new());
    }
    events::parse_lines(&read_text(&path)?).map_err(|(line, message)| RecordError::Parse {
        path,
        line,
        message,
    })
}

/// Reads every `DIR/truth-<sysid>.csv`, by system ID.
///
/// # Errors
/// [`RecordError::Read`] when `dir` or a file cannot be read,
/// [`RecordError::Parse`] for a malformed line.
pub fn read_truth_dir(dir: &Path) -> Result<Vec<(u8, truth::TruthTable)>, RecordError> {
    let read_err = |source| RecordError::Read {
        path: dir.to_path_buf(),
        source,
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(read_err)? {
        let path = entry.map_err(read_err)?.path();
        let Some(sysid) = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("truth-")?.strip_suffix(".csv")?.parse().ok())
        else {
            continue;
        };
        let table = truth::TruthTable::parse(&read_text(&path)?).map_err(|(line, message)| {
            RecordError::Parse {
                path: path.clone(),
                line,
                message,
            }
        })?;
        out.push((sysid, table));
    }
    out.sort_by_key(|(s, _)| *s);
    Ok(out)
}
