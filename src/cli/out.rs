//! Standard output for the subcommands, a line at a time, and the signal
//! that stops a run.

use std::io::Write;

/// Standard output, a line at a time. A write that fails (the reader went
/// away: `mavswarm run | head -1` gives EPIPE, since Rust ignores SIGPIPE)
/// marks the output closed: later lines are dropped and [`Out::closed`]
/// resolves, which stops the run cleanly with exit code 0, as `yes | head`
/// stops `yes`.
#[derive(Clone)]
pub struct Out {
    broken: std::sync::Arc<std::sync::atomic::AtomicBool>,
    closed: std::sync::Arc<tokio::sync::Notify>,
}

impl Out {
    /// A new handle on standard output, open.
    pub fn new() -> Self {
        Self {
            broken: std::sync::Arc::default(),
            closed: std::sync::Arc::default(),
        }
    }

    /// Writes `text` (a newline is added unless `raw`) and flushes; false
    /// once standard output is closed.
    pub fn write(&self, text: &str, raw: bool) -> bool {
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
    pub fn line(&self, text: &str) -> bool {
        self.write(text, false)
    }

    /// Resolves once a write has failed.
    pub async fn closed(&self) {
        self.closed.notified().await;
    }
}

/// Resolves on Ctrl-C or (on Unix) SIGTERM.
pub async fn shutdown_signal() {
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
