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
//! ([`open_new`]), so a FIFO, a device or a symbolic link in the folder is
//! refused instead of blocking the open or a write; [`Recorder::create`]
//! looks for such entries among the recording's file names before the run
//! starts. A write error stops the recording (not the run), says so on
//! standard error at once, and `summary.json` says `"write_failed": true`.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::record::events::{self, EventLine, EventRecord};
use crate::record::summary::{RunSummary, SummaryBuilder};
use crate::record::tlog::{MAX_FRAME_LEN, TlogWriter};
use crate::record::truth::{self, TruthRow};
use crate::record::{EVENTS_FILE, RecordError, SUMMARY_FILE, VEHICLES_FILE, tlog_path, truth_path};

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
        let mut writer = Writer {
            dir: config.dir.clone(),
            epoch_unix_us: config.epoch_unix_us,
            events: Out::new(events_path, events),
            tlogs: HashMap::new(),
            truths: HashMap::new(),
            summary: SummaryBuilder::new(),
            shared,
            error: None,
            text: String::with_capacity(512),
            bytes: Vec::with_capacity(512),
        };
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

fn create(path: &Path) -> Result<File, RecordError> {
    open_new(path).map_err(|source| RecordError::Create {
        path: path.to_path_buf(),
        source,
    })
}

/// True for a name the recording writes: `events.jsonl`, `summary.json`,
/// `vehicles.csv`, `vehicle-N.tlog`, `truth-N.csv`, and their `.tmp`
/// files.
fn is_recording_name(name: &str) -> bool {
    let name = name.strip_suffix(".tmp").unwrap_or(name);
    let numbered = |prefix: &str, suffix: &str| {
        name.strip_prefix(prefix)
            .and_then(|r| r.strip_suffix(suffix))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    };
    name == EVENTS_FILE
        || name == SUMMARY_FILE
        || name == VEHICLES_FILE
        || numbered("vehicle-", ".tlog")
        || numbered("truth-", ".csv")
}

/// What a directory entry is, when it is not a regular file.
fn special_kind(t: std::fs::FileType) -> Option<&'static str> {
    #[cfg(unix)]
    use std::os::unix::fs::FileTypeExt;
    if t.is_file() {
        return None;
    }
    if t.is_symlink() {
        return Some("a symbolic link");
    }
    if t.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        if t.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if t.is_char_device() || t.is_block_device() {
            return Some("a device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// Refuses, before the run starts, a recording folder where a file the
/// recording would write is already something other than a regular file
/// (a FIFO would block the open or the writes for ever, a device or a
/// symbolic link would send the recording elsewhere).
fn refuse_special_files(dir: &Path) -> Result<(), RecordError> {
    let entries = std::fs::read_dir(dir).map_err(|source| RecordError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        if !is_recording_name(name) {
            continue;
        }
        if let Ok(t) = entry.file_type()
            && let Some(kind) = special_kind(t)
        {
            return Err(RecordError::Create {
                path: entry.path(),
                source: std::io::Error::other(format!(
                    "it is {kind}, not a regular file: remove it or record into another folder"
                )),
            });
        }
    }
    Ok(())
}

/// Opens `path` for writing, created or truncated, without following a
/// symbolic link and without blocking (`O_NOFOLLOW | O_NONBLOCK`: a FIFO
/// without a reader fails at once instead of waiting for one), and
/// refuses it unless it is a regular file.
///
/// # Errors
/// The open error, or one saying what the path is instead.
pub fn open_new(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(|e| {
        if e.raw_os_error() == Some(libc_eloop()) {
            std::io::Error::other("it is a symbolic link, not a regular file")
        } else if e.raw_os_error() == Some(libc_enxio()) {
            std::io::Error::other("it is a FIFO (named pipe), not a regular file")
        } else {
            e
        }
    })?;
    let meta = file.metadata()?;
    if let Some(kind) = special_kind(meta.file_type()) {
        return Err(std::io::Error::other(format!(
            "it is {kind}, not a regular file"
        )));
    }
    // Only now, with a regular file: truncate (a FIFO or device is never
    // truncated or written).
    file.set_len(0)?;
    Ok(file)
}

#[cfg(unix)]
fn libc_eloop() -> i32 {
    libc::ELOOP
}
#[cfg(unix)]
fn libc_enxio() -> i32 {
    libc::ENXIO
}
#[cfg(not(unix))]
fn libc_eloop() -> i32 {
    -1
}
#[cfg(not(unix))]
fn libc_enxio() -> i32 {
    -1
}

/// One open file and its name (for the error message).
struct Out {
    path: PathBuf,
    w: BufWriter<File>,
}

impl Out {
    fn new(path: PathBuf, file: File) -> Self {
        Self {
            path,
            w: BufWriter::with_capacity(64 * 1024, file),
        }
    }
}

/// The writer thread's state: every file, the summary, reused buffers.
struct Writer {
    dir: PathBuf,
    epoch_unix_us: u64,
    events: Out,
    tlogs: HashMap<u8, (PathBuf, TlogWriter<BufWriter<File>>)>,
    truths: HashMap<u8, Out>,
    summary: SummaryBuilder,
    shared: Arc<Shared>,
    error: Option<String>,
    text: String,
    bytes: Vec<u8>,
}

type Failure = (PathBuf, std::io::Error);

impl Writer {
    fn run(mut self, rx: &Receiver<Msg>, flush_every: Duration) -> RecordReport {
        let mut next_flush = Instant::now() + flush_every;
        loop {
            let wait = next_flush.saturating_duration_since(Instant::now());
            match rx.recv_timeout(wait) {
                Ok(Msg::Close) | Err(RecvTimeoutError::Disconnected) => break,
                Ok(Msg::Sync(done)) => {
                    self.guard(Self::flush_all);
                    let _ = done.send(());
                }
                Ok(msg) => self.guard(|w| w.handle(msg)),
                Err(RecvTimeoutError::Timeout) => {}
            }
            if Instant::now() >= next_flush {
                self.guard(Self::flush_all);
                self.guard(Self::write_summary);
                next_flush = Instant::now() + flush_every;
            }
        }
        self.guard(Self::flush_all);
        self.guard(Self::write_summary);
        RecordReport {
            summary: self.summary(),
            dropped: self.shared.dropped.load(Ordering::Relaxed),
            error: self.error,
        }
    }

    fn summary(&self) -> RunSummary {
        self.summary.summary(
            self.shared.dropped.load(Ordering::Relaxed),
            self.error.is_some(),
        )
    }

    /// Runs `f` unless recording has stopped; its first error stops
    /// recording with one message, and the run goes on.
    fn guard(&mut self, f: impl FnOnce(&mut Self) -> Result<(), Failure>) {
        if self.error.is_some() {
            return;
        }
        if let Err((path, e)) = f(self) {
            let msg = format!("cannot write recording file {}: {e}", path.display());
            eprintln!("mavswarm: {msg}; recording stops, the run goes on");
            self.error = Some(msg);
            self.shared.failed.store(true, Ordering::Relaxed);
            // The summary says so, even on a full disk (in place over the
            // old one when there is no room for a new file).
            self.write_failed_summary();
        }
    }

    fn handle(&mut self, msg: Msg) -> Result<(), Failure> {
        match msg {
            Msg::Frame {
                sysid,
                time_s,
                len,
                bytes,
            } => {
                if !self.tlogs.contains_key(&sysid) {
                    let path = tlog_path(&self.dir, sysid);
                    let file = open_new(&path).map_err(|e| (path.clone(), e))?;
                    let w = TlogWriter::new(
                        BufWriter::with_capacity(64 * 1024, file),
                        self.epoch_unix_us,
                    );
                    self.tlogs.insert(sysid, (path, w));
                }
                let (path, w) = self.tlogs.get_mut(&sysid).expect("just opened");
                w.write_frame(time_s, &bytes[..usize::from(len)])
                    .map_err(|e| (path.clone(), e))
            }
            Msg::Truth { sysid, row } => {
                self.summary.truth(sysid, &row);
                if !self.truths.contains_key(&sysid) {
                    let path = truth_path(&self.dir, sysid);
                    let file = open_new(&path).map_err(|e| (path.clone(), e))?;
                    let mut out = Out::new(path, file);
                    out.w
                        .write_all(truth::header().as_bytes())
                        .map_err(|e| (out.path.clone(), e))?;
                    self.truths.insert(sysid, out);
                }
                let out = self.truths.get_mut(&sysid).expect("just opened");
                self.text.clear();
                truth::format_row(&row, &mut self.text);
                out.w
                    .write_all(self.text.as_bytes())
                    .map_err(|e| (out.path.clone(), e))
            }
            Msg::Event(line) => {
                self.summary.event(&line);
                self.bytes.clear();
                events::format_line(&line, &mut self.bytes);
                self.events
                    .w
                    .write_all(&self.bytes)
                    .map_err(|e| (self.events.path.clone(), e))
            }
            Msg::Sync(_) | Msg::Close => Ok(()),
        }
    }

    /// Writes the summary after a failure (`write_failed: true`): through a
    /// new file when it can, else over the old summary's own blocks, which
    /// needs no free space when the new text is no longer than them.
    fn write_failed_summary(&mut self) {
        let summary = self.summary();
        let mut json = serde_json::to_string_pretty(&summary).expect("serialise the summary");
        json.push('\n');
        let path = self.dir.join(SUMMARY_FILE);
        if replace(&path, json.as_bytes()).is_ok() {
            let _ = replace(
                &self.dir.join(VEHICLES_FILE),
                summary.vehicles_csv().as_bytes(),
            );
            return;
        }
        let in_place = || -> std::io::Result<()> {
            let mut options = std::fs::OpenOptions::new();
            options.write(true);
            #[cfg(unix)]
            {
                use std::os::unix::fs::OpenOptionsExt;
                options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
            }
            let mut f = options.open(&path)?;
            if !f.metadata()?.is_file() {
                return Err(std::io::Error::other("not a regular file"));
            }
            f.write_all(json.as_bytes())?;
            f.set_len(json.len() as u64)?;
            f.sync_data()
        };
        if let Err(e) = in_place() {
            eprintln!("mavswarm: cannot write {} either: {e}", path.display());
        }
    }

    fn flush_all(&mut self) -> Result<(), Failure> {
        let events = &mut self.events;
        events.w.flush().map_err(|e| (events.path.clone(), e))?;
        for (path, w) in self.tlogs.values_mut() {
            w.get_mut().flush().map_err(|e| (path.clone(), e))?;
        }
        for out in self.truths.values_mut() {
            out.w.flush().map_err(|e| (out.path.clone(), e))?;
        }
        Ok(())
    }

    /// Writes `summary.json` and `vehicles.csv`, each to a temporary file
    /// renamed over the old one, so a kill never leaves half a summary.
    fn write_summary(&mut self) -> Result<(), Failure> {
        let summary = self.summary();
        let mut json = serde_json::to_string_pretty(&summary).expect("serialise the summary");
        json.push('\n');
        replace(&self.dir.join(SUMMARY_FILE), json.as_bytes())?;
        replace(
            &self.dir.join(VEHICLES_FILE),
            summary.vehicles_csv().as_bytes(),
        )
    }
}

/// Writes `bytes` to `path` through `path.tmp` and a rename.
fn replace(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    open_new(&tmp)
        .and_then(|mut f| f.write_all(bytes))
        .map_err(|e| (tmp.clone(), e))?;
    std::fs::rename(&tmp, path).map_err(|e| (path.to_path_buf(), e))
}
