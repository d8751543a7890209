//! What `mavswarm run` prints while it runs and when it stops: the clock
//! lines or the live status line, and the closing report.

use mavswarm::sim::{ClockState, LiveStats, RunReport};
use mavswarm::text::count_of;

use super::out::Out;

/// How often the achieved real-time factor is printed while running.
const STATUS_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

/// How the run reports its progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatusMode {
    /// `--quiet`: nothing.
    Off,
    /// Standard output is not a terminal: a clock line every
    /// [`STATUS_EVERY`].
    Lines,
    /// A terminal: one line rewritten every second.
    Live,
}

/// The clock line printed every [`STATUS_EVERY`] off a terminal.
fn status_line(c: &ClockState) -> String {
    let behind = if !c.paused && c.real_time_factor < 0.9 * c.speed {
        " (falling behind: the machine cannot keep up with this speed)"
    } else {
        ""
    };
    format!(
        "clock: sim {:.2} s, speed {}, {}real-time factor {:.2}, {}{behind}",
        c.sim_time_s,
        c.speed,
        if c.paused { "paused, " } else { "" },
        c.real_time_factor,
        count_of(c.vehicles, "vehicle")
    )
}

/// The live status line: vehicles, simulated time, achieved real-time
/// factor, datagrams in and out, events in the last second.
fn live_line(c: &ClockState, rx: u64, tx: u64, events_1s: u64) -> String {
    format!(
        "{} | sim {:.1} s | {}RTF {:.2} | datagrams in {rx} out {tx} | {events_1s} events/s",
        count_of(c.vehicles, "vehicle"),
        c.sim_time_s,
        if c.paused { "paused | " } else { "" },
        c.real_time_factor,
    )
}

/// Prints the status (see [`StatusMode`]) until nobody reads.
pub fn spawn_status(
    status_out: Out,
    mut clock: tokio::sync::watch::Receiver<ClockState>,
    live: std::sync::Arc<LiveStats>,
    mode: StatusMode,
) -> tokio::task::JoinHandle<()> {
    use std::sync::atomic::Ordering;
    tokio::spawn(async move {
        let period = match mode {
            StatusMode::Off => return,
            StatusMode::Lines => STATUS_EVERY,
            StatusMode::Live => std::time::Duration::from_secs(1),
        };
        let mut every = tokio::time::interval(period);
        every.tick().await;
        let mut last_events = live.events.load(Ordering::Relaxed);
        loop {
            every.tick().await;
            let c = *clock.borrow_and_update();
            let ok = match mode {
                StatusMode::Live => {
                    let ev = live.events.load(Ordering::Relaxed);
                    let line = live_line(
                        &c,
                        live.datagrams_in.load(Ordering::Relaxed),
                        live.datagrams_out.load(Ordering::Relaxed),
                        ev - last_events,
                    );
                    last_events = ev;
                    status_out.write(&format!("\r\x1b[2K{line}"), true)
                }
                _ => status_out.line(&status_line(&c)),
            };
            if !ok {
                break;
            }
        }
    })
}

/// The two closing lines: what the run did and what it dropped.
pub fn report_lines(out: &Out, report: &RunReport) {
    out.line(&format!(
        "stopped: {:.2} s simulated in {:.2} s wall ({:.2} s paused; real-time factor {:.2}), {} datagrams in ({} malformed), {} out carrying {} frames",
        report.sim_time_s,
        report.wall_time_s,
        report.paused_s,
        report.real_time_factor(),
        report.rx_datagrams,
        report.rx_malformed,
        report.tx_datagrams,
        report.tx_frames
    ));
    out.line(&format!(
        "dropped inbound: {} unsigned frames, {} bad signatures, {} datagrams over budget, {} messages on a full queue",
        report.rx_unsigned, report.rx_bad_signature, report.rx_over_budget, report.rx_dropped
    ));
    if report.rays_skipped > 0 {
        out.line(&format!(
            "range sensors: {} rays skipped over the per-tick budget of {} obstacle shape tests (they kept their previous readings)",
            report.rays_skipped,
            mavswarm::env::obstacles::RAY_BUDGET_PER_TICK
        ));
    }
}
