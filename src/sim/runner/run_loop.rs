//! The run loop: pacing ticks by the wall clock, answering MAVLink and
//! control commands between them.

use std::future::Future;
use std::time::{Duration, Instant};

use super::{
    CATCH_UP_SLICE, PAUSED_HEARTBEAT, PAUSED_POLL, RunOptions, RunReport, Runner, STEP_CHUNK,
};
use crate::link::LinkSel;
use crate::link::dialect::MavMessage;
use crate::math::Real;
use crate::sim::clock::Pacer;
use crate::sim::control::{CONTROLS_PER_PASS, ClockState, ControlError, Reply};
use crate::world::World;

/// The state of one run, besides the world: the pacer, parked step
/// replies and the wall-time bookkeeping.
struct RunState {
    pacer: Pacer,
    steps: Vec<Reply<ClockState>>,
    /// Outbound messages of inbound handling (reused).
    out: Vec<(LinkSel, MavMessage)>,
    start: Instant,
    last_expire: Instant,
    last_heartbeat: Instant,
    last_tick: Instant,
    paused_s: Real,
    busy_s: Real,
    paused_since: Option<Instant>,
    duration_s: Option<Real>,
    /// Control commands answered since the last tick or idle pass.
    controls: usize,
}

impl RunState {
    /// The state of a run with `opts` starting at `start` (wall) and
    /// `sim_t_s` (simulated).
    fn new(opts: &RunOptions, sim_t_s: Real, start: Instant) -> Self {
        Self {
            pacer: Pacer::new(opts.speed, sim_t_s, start),
            steps: Vec::new(),
            out: Vec::with_capacity(64),
            start,
            last_expire: start,
            last_heartbeat: start,
            last_tick: start,
            paused_s: 0.0,
            busy_s: 0.0,
            paused_since: None,
            duration_s: opts.duration_s,
            controls: 0,
        }
    }

    /// Accounts the wall time spent paused, as of `now`.
    fn note_pause(&mut self, now: Instant) {
        match (self.pacer.paused(), self.paused_since) {
            (true, None) => self.paused_since = Some(now),
            (false, Some(t)) => {
                self.paused_s += now.duration_since(t).as_secs_f64();
                self.paused_since = None;
            }
            _ => {}
        }
    }

    /// True once the requested duration is reached.
    fn reached(&self, w: &World) -> bool {
        self.duration_s
            .is_some_and(|d| w.time_s() + 0.5 * w.dt_s() >= d)
    }
}

/// How a stretch of ticks ended.
enum Flow {
    /// Go on; yield to the reactor first when `true`.
    Continue(bool),
    /// The duration is reached.
    Stop,
}

impl Runner {
    /// Runs until `shutdown` resolves or the duration is reached. When the
    /// machine cannot keep up with the requested speed, the simulation slows
    /// down: physics steps are never skipped or stretched.
    pub async fn run(mut self, opts: RunOptions, shutdown: impl Future<Output = ()>) -> RunReport {
        tokio::pin!(shutdown);
        let start = self.wall.now();
        let mut st = RunState::new(&opts, self.world.time_s(), start);
        self.apply_speed(opts.speed);
        self.status.send_replace(self.clock_state(&st.pacer));
        let mut control = self.control_rx.take();
        loop {
            let now = self.wall.now();
            let due = self.next_wake(&st, now);
            // At most CONTROLS_PER_PASS commands, then the ticks (or the
            // idle pass) due get their turn: requests cannot stop the clock.
            let take_control = st.controls < CONTROLS_PER_PASS;
            tokio::select! {
                biased;
                () = &mut shutdown => break,
                c = async {
                    match control.as_mut() {
                        Some(rx) => rx.recv().await,
                        None => std::future::pending().await,
                    }
                }, if take_control => {
                    match c {
                        Some(c) => self.on_control(c, &mut st),
                        None => control = None,
                    }
                    continue;
                }
                () = tokio::time::sleep(due.saturating_duration_since(now)) => {}
            }
            st.controls = 0;
            let now = self.wall.now();
            st.note_pause(now);
            if st.pacer.pending_steps() > 0 {
                if let Flow::Stop = self.run_steps(&mut st) {
                    break;
                }
                tokio::task::yield_now().await;
                continue;
            }
            if self.is_idle(&st, now) {
                self.idle(&mut st, now);
                continue;
            }
            match self.catch_up(&mut st, now) {
                Flow::Stop => break,
                Flow::Continue(yield_now) => {
                    if yield_now {
                        tokio::task::yield_now().await;
                    }
                }
            }
            self.expire_peers(&mut st, now);
        }
        self.finish(st)
    }

    /// When the loop wakes next at the latest: the next tick, or
    /// [`PAUSED_POLL`] from `now` (a clock slowed to a crawl still answers
    /// MAVLink between its ticks, as a paused one does; the wait is
    /// relative, so that an injected clock need not follow the reactor's).
    #[inline]
    fn next_wake(&self, st: &RunState, now: Instant) -> Instant {
        let due = st
            .pacer
            .due(self.world.time_s() + self.world.dt_s(), now)
            .unwrap_or(now + PAUSED_POLL);
        due.min(now + PAUSED_POLL)
    }

    /// True when no tick is due at `now` (or the clock is paused).
    #[inline]
    fn is_idle(&self, st: &RunState, now: Instant) -> bool {
        st.pacer.paused()
            || st
                .pacer
                .due(self.world.time_s() + self.world.dt_s(), now)
                .is_some_and(|d| d > now)
    }

    /// Applies control command `c`, after updating the achieved factor
    /// (as it is, even when no tick ran).
    fn on_control(&mut self, c: crate::sim::control::Control, st: &mut RunState) {
        st.controls += 1;
        if st.pacer.measure(self.wall.now(), self.world.time_s()) {
            self.status.send_replace(self.clock_state(&st.pacer));
        }
        self.control_cmd(c, &mut st.pacer, &mut st.steps);
    }

    /// Runs a chunk of the pending steps (a step while paused), answering
    /// the parked step requests once all are done.
    fn run_steps(&mut self, st: &mut RunState) -> Flow {
        for _ in 0..st.pacer.pending_steps().min(STEP_CHUNK) {
            self.tick(&mut st.out);
            st.pacer.step_done();
            if st.reached(&self.world) {
                return Flow::Stop;
            }
        }
        if st.pacer.pending_steps() == 0 {
            let c = self.clock_state(&st.pacer);
            for r in st.steps.drain(..) {
                Self::reply(r, Ok(c));
            }
            self.status.send_replace(c);
        }
        Flow::Continue(true)
    }

    /// Between ticks (or paused): answers MAVLink, and keeps the 1 Hz
    /// HEARTBEAT going when no tick has sent one.
    fn idle(&mut self, st: &mut RunState, now: Instant) {
        // Paused or slowed to a crawl, spawns still apply (bounded per
        // pass, as per tick).
        self.apply_queued_spawns();
        self.drain_inbound(&mut st.out);
        if now.duration_since(st.last_heartbeat) >= PAUSED_HEARTBEAT
            && now.duration_since(st.last_tick) >= PAUSED_HEARTBEAT
        {
            st.last_heartbeat = now;
            self.paused_heartbeats();
        }
        self.flush_all();
    }

    /// Runs the ticks due by `now` (looked at from the top of the loop),
    /// within a lag and a wall-time slice, then updates the achieved
    /// real-time factor.
    fn catch_up(&mut self, st: &mut RunState, now: Instant) -> Flow {
        let dt = self.world.dt_s();
        let target = st.pacer.target(now);
        // At most this much simulated time is caught up at once before
        // the clock is re-based (the run slows down instead of skipping).
        let max_lag_s = 0.1 * st.pacer.speed().max(1.0);
        let mut yield_now = false;
        while self.world.time_s() + 0.5 * dt <= target {
            let t = self.wall.now();
            self.tick(&mut st.out);
            let after = self.wall.now();
            st.last_tick = after;
            st.busy_s += after.duration_since(t).as_secs_f64();
            if st.reached(&self.world) {
                return Flow::Stop;
            }
            if target - self.world.time_s() > max_lag_s {
                st.pacer.rebase(after, self.world.time_s());
                break;
            }
            // Catching up never holds the reactor for long: signals,
            // control requests and the sockets get their turn.
            if after.duration_since(now) >= CATCH_UP_SLICE {
                yield_now = true;
                break;
            }
        }
        if st.pacer.measure(self.wall.now(), self.world.time_s()) {
            self.update_live();
            self.status.send_replace(self.clock_state(&st.pacer));
        }
        Flow::Continue(yield_now)
    }

    /// About once a second, drops the peers gone silent.
    fn expire_peers(&mut self, st: &mut RunState, now: Instant) {
        if now.duration_since(st.last_expire) > Duration::from_secs(1) {
            st.last_expire = now;
            self.slots
                .iter_mut()
                .flat_map(|s| s.links.iter_mut())
                .for_each(|l| l.expire_peers(now));
        }
    }

    /// Answers the parked steps, closes every task and sums the report.
    fn finish(mut self, mut st: RunState) -> RunReport {
        let end = self.wall.now();
        if let Some(t) = st.paused_since {
            st.paused_s += end.duration_since(t).as_secs_f64();
        }
        for r in st.steps.drain(..) {
            Self::reply(r, Err(ControlError::Stopped));
        }
        let mut r = std::mem::take(&mut self.closed);
        for s in &self.slots {
            for t in &s.tasks {
                t.abort();
            }
            for l in &s.links {
                r.add_link(l);
            }
        }
        r.sim_time_s += self.world.time_s();
        r.wall_time_s = self.wall.now().duration_since(st.start).as_secs_f64();
        r.paused_s = st.paused_s;
        r.ticks += self.world.tick();
        r.rays_skipped += self.world.rays_skipped();
        r.busy_s = st.busy_s;
        r
    }
}
