//! The mapping from simulated time to wall time: a speed factor, pause,
//! pending single steps, and the achieved real-time factor. The wall clock
//! is passed in (`now`), so the pacing logic is testable without sleeping.

use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use crate::math::Real;

/// A source of wall time. The runner reads the wall clock only through
/// one of these, so a test can run it on a [`ManualClock`] and advance
/// time without sleeping (copper-rs's `RobotClock::mock()`).
pub trait WallClock: Send + Sync {
    /// The current wall time.
    fn now(&self) -> Instant;
}

/// The real wall clock ([`Instant::now`]), the runner's default.
#[derive(Debug, Clone, Copy, Default)]
pub struct SystemClock;

impl WallClock for SystemClock {
    fn now(&self) -> Instant {
        Instant::now()
    }
}

/// A wall clock that stands still until advanced. Clones share one time,
/// so a test keeps a clone and advances the clock a runner reads.
///
/// # Example
/// ```
/// use std::time::Duration;
/// use mavswarm::sim::clock::{ManualClock, WallClock};
///
/// let clock = ManualClock::new();
/// let t0 = clock.now();
/// clock.advance(Duration::from_millis(1500));
/// assert_eq!(clock.now() - t0, Duration::from_millis(1500));
/// ```
#[derive(Debug, Clone)]
pub struct ManualClock {
    base: Instant,
    offset: Arc<Mutex<Duration>>,
}

impl ManualClock {
    /// A clock standing at the real time of its creation.
    pub fn new() -> Self {
        Self {
            base: Instant::now(),
            offset: Arc::new(Mutex::new(Duration::ZERO)),
        }
    }

    /// Moves the clock (and every clone of it) forward by `by`.
    pub fn advance(&self, by: Duration) {
        *self.offset.lock().unwrap_or_else(PoisonError::into_inner) += by;
    }
}

impl Default for ManualClock {
    fn default() -> Self {
        Self::new()
    }
}

impl WallClock for ManualClock {
    fn now(&self) -> Instant {
        self.base + *self.offset.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// How the wall clock paces the simulated clock.
#[derive(Debug, Clone)]
pub struct Pacer {
    speed: Real,
    paused: bool,
    wall_base: Instant,
    sim_base: Real,
    /// Ticks still to run as fast as possible (a step while paused).
    pending_steps: u64,
    window_wall: Instant,
    window_sim: Real,
    achieved: Real,
}

/// The achieved real-time factor is measured over windows this long.
pub const RTF_WINDOW: Duration = Duration::from_secs(1);

/// The slowest and fastest speeds a clock runs at: any number in
/// (0, [`SPEED_MAX`]] is taken (a speed of 1e-30 waits, it does not panic).
pub const SPEED_MAX: Real = 1000.0;

/// The furthest ahead a tick is ever scheduled (a very slow clock is woken
/// at least this often to look again).
const MAX_LEAD: Duration = Duration::from_secs(3600);

/// True for a speed the clock runs at: finite, above 0, at most
/// [`SPEED_MAX`].
pub fn valid_speed(speed: Real) -> bool {
    speed.is_finite() && speed > 0.0 && speed <= SPEED_MAX
}

impl Pacer {
    /// A running clock at `speed` from simulated time `sim_s` (a speed
    /// outside (0, [`SPEED_MAX`]] is taken as 1).
    pub fn new(speed: Real, sim_s: Real, now: Instant) -> Self {
        Self {
            speed: if valid_speed(speed) { speed } else { 1.0 },
            paused: false,
            wall_base: now,
            sim_base: sim_s,
            pending_steps: 0,
            window_wall: now,
            window_sim: sim_s,
            achieved: 0.0,
        }
    }

    /// Simulated seconds per wall second requested.
    pub fn speed(&self) -> Real {
        self.speed
    }

    /// True while paused.
    pub fn paused(&self) -> bool {
        self.paused
    }

    /// Ticks of a step still to run.
    pub fn pending_steps(&self) -> u64 {
        self.pending_steps
    }

    /// The real-time factor achieved over the latest window (0 while
    /// paused).
    pub fn achieved(&self) -> Real {
        if self.paused { 0.0 } else { self.achieved }
    }

    /// Re-anchors the wall ↔ simulated mapping at (`now`, `sim_s`). The
    /// real-time factor's window goes on: a run that falls behind and is
    /// re-based reports how fast it really went.
    pub fn rebase(&mut self, now: Instant, sim_s: Real) {
        self.wall_base = now;
        self.sim_base = sim_s;
    }

    /// Re-anchors the mapping and starts a new measuring window (after a
    /// change of speed, a resume or a reset).
    pub fn restart(&mut self, now: Instant, sim_s: Real) {
        self.rebase(now, sim_s);
        self.window_wall = now;
        self.window_sim = sim_s;
    }

    /// Changes the speed (the mapping is re-anchored, so time does not
    /// jump). A speed outside (0, [`SPEED_MAX`]] is ignored; false then.
    pub fn set_speed(&mut self, speed: Real, now: Instant, sim_s: Real) -> bool {
        if !valid_speed(speed) {
            return false;
        }
        self.speed = speed;
        self.restart(now, sim_s);
        true
    }

    /// Pauses (pending steps still run).
    pub fn pause(&mut self) {
        self.paused = true;
    }

    /// Resumes from simulated time `sim_s`.
    pub fn resume(&mut self, now: Instant, sim_s: Real) {
        self.paused = false;
        self.restart(now, sim_s);
    }

    /// Adds `ticks` ticks to run as fast as possible.
    pub fn add_steps(&mut self, ticks: u64) {
        self.pending_steps += ticks;
    }

    /// One pending step was run.
    pub fn step_done(&mut self) {
        self.pending_steps = self.pending_steps.saturating_sub(1);
    }

    /// When the tick ending at `next_sim_s` is due, looking from `now`:
    /// `None` while paused with nothing to step. A tick further away than
    /// an hour (a clock slowed to nearly nothing) is looked at again in an
    /// hour.
    pub fn due(&self, next_sim_s: Real, now: Instant) -> Option<Instant> {
        if self.pending_steps > 0 {
            return Some(self.wall_base);
        }
        if self.paused {
            return None;
        }
        let horizon = now + MAX_LEAD;
        let lead = ((next_sim_s - self.sim_base) / self.speed).max(0.0);
        Some(
            Duration::try_from_secs_f64(lead)
                .ok()
                .and_then(|d| self.wall_base.checked_add(d))
                .map_or(horizon, |t| t.min(horizon)),
        )
    }

    /// The simulated time the clock should have reached at `now`.
    pub fn target(&self, now: Instant) -> Real {
        self.sim_base + now.saturating_duration_since(self.wall_base).as_secs_f64() * self.speed
    }

    /// Updates the achieved real-time factor (simulated seconds run over
    /// the wall seconds of the window, whatever re-basing happened in
    /// between); true when a window closed.
    pub fn measure(&mut self, now: Instant, sim_s: Real) -> bool {
        let wall = now.saturating_duration_since(self.window_wall);
        if wall < RTF_WINDOW {
            return false;
        }
        self.achieved = (sim_s - self.window_sim) / wall.as_secs_f64();
        self.window_wall = now;
        self.window_sim = sim_s;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn due_follows_speed_and_pause() {
        let t0 = Instant::now();
        let mut p = Pacer::new(10.0, 0.0, t0);
        assert_eq!(p.due(1.0, t0), Some(t0 + Duration::from_millis(100)));
        p.pause();
        assert_eq!(p.due(1.0, t0), None);
        p.add_steps(2);
        assert!(p.due(1.0, t0).is_some());
        p.step_done();
        p.step_done();
        assert_eq!(p.due(1.0, t0), None);
        let t1 = t0 + Duration::from_secs(5);
        p.resume(t1, 0.5);
        assert_eq!(p.target(t1 + Duration::from_secs(1)), 10.5);
        assert!(p.set_speed(0.5, t1, 0.5));
        assert_eq!(p.due(1.0, t0), Some(t1 + Duration::from_secs(1)));
    }

    #[test]
    fn extreme_speeds_neither_panic_nor_stick() {
        let t0 = Instant::now();
        let mut p = Pacer::new(1e-30, 0.0, t0);
        assert_eq!(p.due(1.0, t0), Some(t0 + MAX_LEAD));
        let later = t0 + 2 * MAX_LEAD;
        assert_eq!(p.due(1.0, later), Some(later + MAX_LEAD));
        assert!(!p.set_speed(1e9, t0, 0.0));
        assert!(!p.set_speed(Real::NAN, t0, 0.0));
        assert!(!p.set_speed(0.0, t0, 0.0));
        assert_eq!(p.speed(), 1e-30);
        assert_eq!(Pacer::new(1e9, 0.0, t0).speed(), 1.0);
    }

    #[test]
    fn the_real_time_factor_survives_rebasing() {
        // A run asked for 1× that manages 0.25×: re-based while behind,
        // it still reports 0.25 over the window.
        let t0 = Instant::now();
        let mut p = Pacer::new(1.0, 0.0, t0);
        for k in 1..=4 {
            p.rebase(t0 + Duration::from_millis(250 * k), 0.0625 * k as Real);
        }
        assert!(p.measure(t0 + Duration::from_secs(1), 0.25));
        assert!((p.achieved() - 0.25).abs() < 1e-9);
    }
}
