//! The [`Recorder`]: a writer thread that owns every recording file, fed
//! through a bounded channel so that the tick only copies a record into a
//! queue and never waits on a disk.
//!
//! Why records survive a `kill -9`: each record (a tlog stamp and frame, a
//! CSV line, a JSON line) is formatted into a reused buffer and handed to
//! its file's `BufWriter` in one `write_all`. A `BufWriter` passes whole
//! buffers on, so the file only ever receives whole records, and it is
//! flushed at least once per wall second. A kill can at worst cut the last
//! write short; the readers in this module drop a cut last record.
//!
//! Why a recording cannot hang the run: every file is opened with
//! `O_NOFOLLOW | O_NONBLOCK` and must then be a regular file
//! ([`open_new`](files::open_new)), so a FIFO, a device or a symbolic link in the folder is
//! refused instead of blocking the open or a write; [`Recorder::create`]
//! looks for such entries among the recording's file names before the run
//! starts. A write error stops the recording (not the run), says so on
//! standard error at once, and `summary.json` says `"write_failed": true`.

mod files;
mod writer;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::record::events::{EventLine, EventRecord};
use crate::record::summary::RunSummary;
use crate::record::tlog::MAX_FRAME_LEN;
use crate::record::truth::TruthRow;
use crate::record::{EVENTS_FILE, RecordError};
use files::{create, refuse_special_files};
use writer::{Out, Writer};

/// What a sender does when the writer has fallen behind and the queue is
/// full.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WhenFull {
    /// Drop the record and count it ([`Recorder::dropped`]): real-time
    /// runs, where the tick must not wait.
    #[default]
    Drop,
    /// Wait for room: batch and lock-step runs, where every record must be
    /// written so that two runs give identical files.
    Block,
}

/// How to record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordConfig {
    /// The recording directory (created if absent).
    pub dir: PathBuf,
    /// Unix time of simulated t = 0, µs: the scenario's `[sim]
    /// epoch_unix_s` × 10⁶. Stamps the tlogs.
    pub epoch_unix_us: u64,
    /// Records the queue holds before [`WhenFull`] applies (about 400 bytes
    /// each, allocated up front); default 16 384, 0.7 s of 200 vehicles at
    /// a 50 Hz truth rate with their telemetry.
    pub queue_len: usize,
    /// What senders do when the queue is full.
    pub when_full: WhenFull,
    /// Wall time between flushes of every file, at most 1 s.
    pub flush_every: Duration,
    /// Write the per-vehicle tlogs.
    pub tlog: bool,
    /// Write the per-vehicle truth CSVs.
    pub truth: bool,
}

impl RecordConfig {
    /// Everything recorded into `dir`, stamped from `epoch_unix_us`,
    /// dropping (and counting) records when the writer falls behind.
    pub fn new(dir: impl Into<PathBuf>, epoch_unix_us: u64) -> Self {
        Self {
            dir: dir.into(),
            epoch_unix_us,
            queue_len: 16_384,
            when_full: WhenFull::Drop,
            flush_every: Duration::from_secs(1),
            tlog: true,
            truth: true,
        }
    }
}

/// What the writer thread is sent. Frames and truth rows, the common
/// records, travel inline: nothing is allocated per record (events, rare,
/// own their strings). The queue holds `queue_len` of these, about 512
/// bytes each (the truth row is the largest: boxing it would allocate per
/// row, which the queue is there to avoid).
#[allow(clippy::large_enum_variant)]
enum Msg {
    /// A frame copied inline: no allocation per frame.
    Frame {
        sysid: u8,
        time_s: f64,
        len: u16,
        bytes: [u8; MAX_FRAME_LEN],
    },
    Truth {
        sysid: u8,
        row: TruthRow,
    },
    Event(EventLine),
    /// Flush every file, then answer.
    Sync(SyncSender<()>),
    /// Write the summary, close every file and stop.
    Close,
}

/// Counters shared by the senders and the writer.
#[derive(Debug, Default)]
struct Shared {
    dropped: AtomicU64,
    failed: AtomicBool,
}

/// A cloneable, `Send` handle that queues records for a [`Recorder`] (one
/// per thread or task that produces records). Every method returns at once
/// and tells whether the record was queued.
#[derive(Debug, Clone)]
pub struct RecordSink {
    tx: SyncSender<Msg>,
    shared: Arc<Shared>,
    when_full: WhenFull,
    tlog: bool,
    truth: bool,
}

impl RecordSink {
    fn send(&self, msg: Msg) -> bool {
        if self.shared.failed.load(Ordering::Relaxed) {
            return false;
        }
        match self.when_full {
            WhenFull::Block => self.tx.send(msg).is_ok(),
            WhenFull::Drop => match self.tx.try_send(msg) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) => {
                    self.shared.dropped.fetch_add(1, Ordering::Relaxed);
                    false
                }
                Err(TrySendError::Disconnected(_)) => false,
            },
        }
    }

    /// Queues a raw MAVLink frame that vehicle `sysid` sent or received at
    /// simulated time `time_s`, for its tlog. A frame longer than
    /// [`MAX_FRAME_LEN`] is not a MAVLink frame and is refused.
    pub fn frame(&self, sysid: u8, time_s: f64, frame: &[u8]) -> bool {
        if !self.tlog || frame.len() > MAX_FRAME_LEN {
            return false;
        }
        let mut bytes = [0u8; MAX_FRAME_LEN];
        bytes[..frame.len()].copy_from_slice(frame);
        self.send(Msg::Frame {
            sysid,
            time_s,
            len: frame.len() as u16,
            bytes,
        })
    }

    /// Queues a truth row of vehicle `sysid` (rows of one vehicle in time
    /// order). It also feeds the summary.
    pub fn truth(&self, sysid: u8, row: TruthRow) -> bool {
        if !self.truth {
            return false;
        }
        self.send(Msg::Truth { sysid, row })
    }

    /// Queues an event of vehicle `sysid` at simulated time `t_s`.
    pub fn event(&self, sysid: u8, t_s: f64, event: EventRecord) -> bool {
        self.send(Msg::Event(EventLine { t_s, sysid, event }))
    }

    /// Waits until everything queued before this call is written and
    /// flushed to the files (always waits, whatever [`WhenFull`] says).
    /// False once recording has stopped.
    pub fn sync(&self) -> bool {
        let (tx, rx) = mpsc::sync_channel(1);
        self.tx.send(Msg::Sync(tx)).is_ok() && rx.recv().is_ok()
    }

    /// Records dropped so far because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// True once a write failed and recording stopped.
    pub fn failed(&self) -> bool {
        self.shared.failed.load(Ordering::Relaxed)
    }
}

/// How a recording ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordReport {
    /// The summary as written to `summary.json`.
    pub summary: RunSummary,
    /// Records dropped because the queue was full.
    pub dropped: u64,
    /// The first write error, if recording stopped early.
    pub error: Option<String>,
}

/// Owns a recording: its directory, files and writer thread.
///
/// ```
/// use mavswarm::record::{EventRecord, RecordConfig, Recorder};
/// # let dir = std::env::temp_dir().join(format!("mavswarm-doc-{}", std::process::id()));
/// let rec = Recorder::create(RecordConfig::new(&dir, 1_767_225_600_000_000)).unwrap();
/// rec.sink().event(1, 0.0, EventRecord::Arm);
/// let report = rec.finish().unwrap();
/// assert_eq!(report.dropped, 0);
/// assert!(dir.join("events.jsonl").exists());
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
#[derive(Debug)]
pub struct Recorder {
    sink: RecordSink,
    thread: Option<JoinHandle<RecordReport>>,
    dir: PathBuf,
}

impl Recorder {
    /// Creates the directory (and its parents), checks that it is writable
    /// by creating `events.jsonl` in it, and starts the writer thread.
    ///
    /// # Errors
    /// [`RecordError::CreateDir`] or [`RecordError::Create`] naming the
    /// path; [`RecordError::Thread`] if the thread cannot start.
    pub fn create(config: RecordConfig) -> Result<Self, RecordError> {
        std::fs::create_dir_all(&config.dir).map_err(|source| RecordError::CreateDir {
            path: config.dir.clone(),
            source,
        })?;
        refuse_special_files(&config.dir)?;
        let events_path = config.dir.join(EVENTS_FILE);
        let events = create(&events_path)?;
        let (tx, rx) = mpsc::sync_channel(config.queue_len.max(1));
        let shared = Arc::new(Shared::default());
        let sink = RecordSink {
            tx,
            shared: shared.clone(),
            when_full: config.when_full,
            tlog: config.tlog,
            truth: config.truth,
        };
        let mut writer = Writer::new(
            config.dir.clone(),
            config.epoch_unix_us,
            Out::new(events_path, events),
            shared,
        );
        // A first summary now: the folder takes it, and after a write
        // error on a full disk the last one is rewritten over its blocks.
        writer
            .write_summary()
            .map_err(|(path, source)| RecordError::Create { path, source })?;
        let flush_every = config.flush_every.min(Duration::from_secs(1));
        let thread = std::thread::Builder::new()
            .name("mavswarm-record".into())
            .spawn(move || writer.run(&rx, flush_every))
            .map_err(|e| RecordError::Thread(e.to_string()))?;
        Ok(Self {
            sink,
            thread: Some(thread),
            dir: config.dir,
        })
    }

    /// A handle to queue records from (clone it per producer).
    pub fn sink(&self) -> RecordSink {
        self.sink.clone()
    }

    /// The recording directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Records dropped so far because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.sink.dropped()
    }

    /// Writes what is queued, the summary, and closes every file.
    ///
    /// # Errors
    /// [`RecordError::Thread`] if the writer thread panicked. A write error
    /// is not an error here: recording had stopped and the report says why.
    pub fn finish(mut self) -> Result<RecordReport, RecordError> {
        self.close()
    }

    fn close(&mut self) -> Result<RecordReport, RecordError> {
        let Some(thread) = self.thread.take() else {
            return Err(RecordError::Thread("already closed".into()));
        };
        // Always waits for room, so Close is never dropped.
        let _ = self.sink.tx.send(Msg::Close);
        thread
            .join()
            .map_err(|_| RecordError::Thread("the writer panicked".into()))
    }
}

impl Drop for Recorder {
    /// Closes the files properly if [`Recorder::finish`] was not called.
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.close();
        }
    }
}
