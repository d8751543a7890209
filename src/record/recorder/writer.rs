//! The writer thread: it owns every recording file, takes the records
//! from the queue, formats each into a reused buffer and hands it to its
//! file in one write, flushes at least once per wall second, and keeps
//! the summary; a write error stops it and is reported.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use super::files::{open_new, replace};
use super::{Msg, RecordReport, Shared};
use crate::record::events;
use crate::record::summary::{RunSummary, SummaryBuilder};
use crate::record::tlog::TlogWriter;
use crate::record::truth;
use crate::record::{SUMMARY_FILE, VEHICLES_FILE, tlog_path, truth_path};

/// One open file and its name (for the error message).
pub(super) struct Out {
    path: PathBuf,
    w: BufWriter<File>,
}

impl Out {
    pub(super) fn new(path: PathBuf, file: File) -> Self {
        Self {
            path,
            w: BufWriter::with_capacity(64 * 1024, file),
        }
    }
}

/// The writer thread's state: every file, the summary, reused buffers.
pub(super) struct Writer {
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

pub(super) type Failure = (PathBuf, std::io::Error);

impl Writer {
    /// The writer of the recording in `dir` (times from `epoch_unix_us`),
    /// its `events.jsonl` already open.
    pub(super) fn new(dir: PathBuf, epoch_unix_us: u64, events: Out, shared: Arc<Shared>) -> Self {
        Self {
            dir,
            epoch_unix_us,
            events,
            tlogs: HashMap::new(),
            truths: HashMap::new(),
            summary: SummaryBuilder::new(),
            shared,
            error: None,
            text: String::with_capacity(512),
            bytes: Vec::with_capacity(512),
        }
    }

    pub(super) fn run(mut self, rx: &Receiver<Msg>, flush_every: Duration) -> RecordReport {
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
    pub(super) fn write_summary(&mut self) -> Result<(), Failure> {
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
