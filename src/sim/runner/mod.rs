//! The real-time runner: binds every vehicle's links, then steps the world
//! in fixed physics steps paced by the wall clock (see [`Pacer`]), handling
//! inbound MAVLink and control commands between steps and streaming
//! telemetry after each.
//!
//! The runner owns the world. Control commands (see [`Control`]) arrive on
//! an `mpsc` channel and are answered on their `oneshot`; nothing else can
//! touch the world, so no lock is ever held across an `.await`.

use crate::link::ids::SystemId;
use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use tokio::sync::{mpsc, watch};

use crate::link::dialect::MavMessage;
use crate::link::udp::{Inbound, UdpLink};
use crate::link::{LinkError, LinkSel};
use crate::math::{Real, Vector3};
use crate::record::RecordSink;
use crate::scenario::script::ScriptRunner;
use crate::scenario::{LinkSettings, Scenario};
use crate::sim::clock::{Pacer, SystemClock, WallClock};
use crate::sim::control::{ClockState, Control, ControlHandle};
use crate::sim::tap::{self, Tap};
use crate::vehicle::Event;
use crate::world::World;

std::thread_local! {
    /// The messages of one vehicle's tick (reused, one per stepping thread).
    static TICK_OUT: std::cell::RefCell<Vec<(LinkSel, MavMessage)>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// How to run.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// Simulated seconds per wall second (1 = real time).
    pub speed: Real,
    /// Stop after this much simulated time, s.
    pub duration_s: Option<Real>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            speed: 1.0,
            duration_s: None,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunReport {
    /// Simulated time run, s (summed over resets).
    pub sim_time_s: Real,
    /// Wall time taken, s.
    pub wall_time_s: Real,
    /// Wall time spent paused, s.
    pub paused_s: Real,
    /// Physics ticks run (summed over resets).
    pub ticks: u64,
    /// Datagrams received, over all links.
    pub rx_datagrams: u64,
    /// Malformed datagrams and frames dropped.
    pub rx_malformed: u64,
    /// Unsigned frames dropped (signing required).
    pub rx_unsigned: u64,
    /// Frames with a wrong, replayed or stale signature dropped.
    pub rx_bad_signature: u64,
    /// Datagrams dropped undecoded over a link's inbound budget.
    pub rx_over_budget: u64,
    /// Messages dropped on a full inbound queue.
    pub rx_dropped: u64,
    /// Datagrams sent.
    pub tx_datagrams: u64,
    /// Frames sent (several share a datagram).
    pub tx_frames: u64,
    /// Wall time spent running ticks (physics, inbound, telemetry), s: the
    /// runner is saturated when this approaches the wall time not paused.
    pub busy_s: Real,
    /// Range-sensor rays not cast because their tick's budget of obstacle
    /// shape tests was spent (summed over resets;
    /// [`crate::env::obstacles::RAY_BUDGET_PER_TICK`]).
    pub rays_skipped: u64,
}

impl RunReport {
    /// Adds a link's counters.
    pub(super) fn add_link(&mut self, l: &UdpLink) {
        let c = l.counters.snapshot();
        self.rx_datagrams += c.rx_datagrams;
        self.rx_malformed += c.rx_malformed;
        self.rx_unsigned += c.rx_unsigned;
        self.rx_bad_signature += c.rx_bad_signature;
        self.rx_over_budget += c.rx_over_budget;
        self.rx_dropped += c.rx_dropped;
        self.tx_datagrams += c.tx_datagrams;
        self.tx_frames += c.tx_frames;
    }

    /// The achieved real-time factor over the time not paused.
    pub fn real_time_factor(&self) -> Real {
        let running = self.wall_time_s - self.paused_s;
        if running > 0.0 {
            self.sim_time_s / running
        } else {
            0.0
        }
    }
}

/// A world with its MAVLink endpoints and bound sockets.
pub struct Runner {
    world: World,
    slots: Vec<Slot>,
    index_of: HashMap<u32, usize>,
    scenario: Scenario,
    link: LinkSettings,
    next_id: u32,
    rx: mpsc::Receiver<Inbound>,
    tx: mpsc::Sender<Inbound>,
    control_rx: Option<mpsc::Receiver<Control>>,
    control_tx: mpsc::Sender<Control>,
    status: watch::Sender<ClockState>,
    speed: Real,
    /// Counters of links already closed, and simulated time and ticks run
    /// before the latest reset.
    closed: RunReport,
    /// The scenario's scripted commands.
    script: ScriptRunner,
    /// The scenario's scheduled faults.
    faults: crate::scenario::faults::FaultRunner,
    /// Where lines about vehicles added or removed while running go.
    announce: Option<Announcer>,
    /// The warning that the range sensors' ray budget was spent has been
    /// given (once a run).
    rays_warned: bool,
    /// Where the wall time comes from ([`SystemClock`] unless set).
    wall: Arc<dyn WallClock>,
    /// The recording being fed, if any ([`Runner::set_recording`]).
    tap: Option<Tap>,
    /// Live counters for a status line.
    live: Arc<LiveStats>,
    /// The last world events, for `GET /events`.
    event_log: EventLog,
    /// Spawns waiting for their tick ([`crate::sim::control::SPAWNS_PER_TICK`]).
    spawn_queue: std::collections::VecDeque<(
        crate::sim::control::SpawnRequest,
        crate::sim::control::Reply<crate::sim::control::VehicleInfo>,
    )>,
    /// The fleet as the live view last saw it (vehicle IDs) and its
    /// generation.
    view_fleet: (Vec<u32>, u64),
}

/// The world events kept for `GET /events`.
#[derive(Debug, Default)]
pub(super) struct EventLog {
    events: std::collections::VecDeque<crate::sim::control::WorldEvent>,
    next_seq: u64,
    dropped: u64,
}

impl EventLog {
    fn push(&mut self, mut e: crate::sim::control::WorldEvent) {
        self.next_seq += 1;
        e.seq = self.next_seq;
        if self.events.len() == crate::sim::control::EVENT_LOG_CAP {
            self.events.pop_front();
            self.dropped += 1;
        }
        self.events.push_back(e);
    }

    /// The events after `since`.
    pub(super) fn page(&self, since: u64) -> crate::sim::control::EventsPage {
        let events: Vec<_> = self
            .events
            .iter()
            .filter(|e| e.seq > since)
            .take(crate::sim::control::EVENTS_PER_PAGE)
            .cloned()
            .collect();
        let next = events.last().map_or(since, |e| e.seq);
        crate::sim::control::EventsPage {
            events,
            next,
            dropped: self.dropped,
        }
    }
}

/// The world event of an agent event, if it is one.
fn world_event(
    t_s: Real,
    e: &Event,
    pos: Vector3,
    sysid: SystemId,
    network: usize,
) -> Option<crate::sim::control::WorldEvent> {
    use crate::vehicle::CollisionWith;
    let mut w = crate::sim::control::WorldEvent {
        seq: 0,
        t_s,
        sysid,
        network,
        kind: "",
        other_sysid: None,
        obstacle: None,
        pos_ned_m: pos.into(),
        rel_speed_mps: None,
        reason: None,
    };
    match e {
        Event::Collision(c) => {
            w.kind = "collision";
            w.pos_ned_m = c.pos_ned_m.into();
            w.rel_speed_mps = Some(c.rel_speed_mps);
            match c.with {
                CollisionWith::Vehicle(id) => w.other_sysid = Some(id),
                CollisionWith::Obstacle(k) => w.obstacle = Some(k),
            }
        }
        Event::Crashed { reason } => {
            w.kind = "crash";
            w.reason = Some(reason.clone());
        }
        Event::Stopped { reason } => {
            w.kind = "stopped";
            w.reason = Some(reason.clone());
        }
        Event::FenceBreach { breach, .. } => {
            w.kind = "fence_breach";
            w.reason = Some(breach.describe());
        }
        Event::Fault(f) => {
            w.kind = "fault";
            w.reason = Some(if f.instance == 0 {
                format!("{} {}", f.unit.name(), f.ty.name())
            } else {
                format!("{} {} {}", f.unit.name(), f.instance, f.ty.name())
            });
        }
        _ => return None,
    }
    Some(w)
}

/// Counters for a live status line, updated about once a second (events as
/// they happen).
#[derive(Debug, Default)]
pub struct LiveStats {
    /// Datagrams received so far, over all links.
    pub datagrams_in: AtomicU64,
    /// Datagrams sent so far.
    pub datagrams_out: AtomicU64,
    /// Vehicle events so far (arm, modes, mission progress, texts, command
    /// answers).
    pub events: AtomicU64,
}

/// Receives one line per vehicle added or removed while running (the same
/// `vehicle …` line [`Runner::describe`] gives at start, or `removed vehicle
/// N sysid S`), before the request that caused it is answered.
pub type Announcer = Box<dyn FnMut(&str) + Send>;

/// Inbound messages queued at most (the receive tasks wait when it is full).
pub(super) const INBOUND_QUEUE: usize = 16_384;

/// Ticks of a step run between two looks at the sockets and commands.
pub(super) const STEP_CHUNK: u64 = 50;

/// The longest step one request may ask for, in ticks (11 h at 250 Hz).
pub(super) const MAX_STEP_TICKS: Real = 1e7;

/// The longest stretch of catching up between two looks at signals,
/// control requests and sockets.
pub(super) const CATCH_UP_SLICE: Duration = Duration::from_millis(20);

/// How often a paused runner wakes to answer MAVLink.
pub(super) const PAUSED_POLL: Duration = Duration::from_millis(10);

/// A paused runner still sends a HEARTBEAT this often (wall time), so
/// ground stations keep the link.
pub(super) const PAUSED_HEARTBEAT: Duration = Duration::from_secs(1);

mod commands;
mod describe;
mod fleet_edit;
mod impair;
mod lockstep;
mod run_loop;
mod slots;
mod view;

pub use lockstep::{LinkPorts, Lockstep};
use slots::Slot;

impl Runner {
    /// Builds the world of `scenario` and binds all its sockets. Must run
    /// inside a tokio runtime.
    ///
    /// # Errors
    /// [`LinkError::Bind`] naming the first address that could not be bound.
    pub fn bind(scenario: &Scenario) -> Result<Self, LinkError> {
        Self::bind_owned(scenario.clone())
    }

    /// [`Runner::bind`], keeping `scenario` itself instead of a copy (a
    /// fleet of thousands holds one copy of its vehicles' specs, not two).
    ///
    /// # Errors
    /// [`LinkError::Bind`] naming the first address that could not be bound.
    pub fn bind_owned(scenario: Scenario) -> Result<Self, LinkError> {
        let world = scenario.build_world();
        let (tx, rx) = mpsc::channel(INBOUND_QUEUE);
        let (control_tx, control_rx) = mpsc::channel(64);
        let mut slots = Vec::with_capacity(scenario.vehicles.len());
        for i in 0..scenario.vehicles.len() {
            slots.push(Slot::bind(i as u32, i, &scenario, &world, &tx)?);
        }
        let index_of = slots.iter().enumerate().map(|(i, s)| (s.id, i)).collect();
        let (status, _) = watch::channel(ClockState {
            sim_time_s: 0.0,
            ticks: 0,
            physics_rate_hz: scenario.physics_rate_hz,
            speed: 1.0,
            paused: false,
            real_time_factor: 0.0,
            vehicles: slots.len(),
        });
        Ok(Self {
            world,
            next_id: slots.len() as u32,
            slots,
            index_of,
            link: scenario.link.clone(),
            rx,
            tx,
            control_rx: Some(control_rx),
            control_tx,
            status,
            speed: 1.0,
            closed: RunReport::default(),
            script: ScriptRunner::new(&scenario.script),
            faults: crate::scenario::faults::FaultRunner::new(&scenario.faults),
            announce: None,
            rays_warned: false,
            wall: Arc::new(SystemClock),
            tap: None,
            live: Arc::default(),
            event_log: EventLog::default(),
            view_fleet: (Vec::new(), 0),
            spawn_queue: std::collections::VecDeque::new(),
            scenario,
        })
    }

    /// The scenario the runner was bound with.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Sends a line for every vehicle spawned, removed, or brought back or
    /// dropped by a reset while running to `announce` (the binary prints
    /// them on stdout).
    pub fn set_announcer(&mut self, announce: Announcer) {
        self.announce = Some(announce);
    }

    /// Reads the wall time from `clock` instead of the system clock (a
    /// test advances a [`crate::sim::clock::ManualClock`] instead of
    /// sleeping). Set it before [`Runner::run`].
    pub fn set_clock(&mut self, clock: Arc<dyn WallClock>) {
        self.wall = clock;
    }

    /// Records the run into `sink`: every link's frames, truth rows at the
    /// scenario's `[record] truth_rate_hz`, events, commands and their
    /// answers, spawns and removals. Set it before [`Runner::run`]; the
    /// owner of the [`crate::record::Recorder`] finishes it after the run.
    pub fn set_recording(&mut self, sink: RecordSink) {
        let tap = Tap::new(sink, self.world.dt_s(), self.scenario.truth_rate_hz);
        let frame = *self.world.frame();
        for (agent, slot) in self.world.agents.iter().zip(self.slots.iter_mut()) {
            slot.links.iter_mut().for_each(|l| l.set_tap(true));
            let sysid = slot.endpoint.sysid.get();
            for e in tap::spawn_records(agent, &frame) {
                tap.sink.event(sysid, agent.time_s(), e);
            }
            if tap.truth_due(agent.time_s()) {
                tap.sink.truth(sysid, tap::truth_row(agent, &frame));
            }
        }
        self.tap = Some(tap);
    }

    /// Live counters (datagrams in and out, events) for a status line.
    pub fn live_stats(&self) -> Arc<LiveStats> {
        Arc::clone(&self.live)
    }

    /// Updates the datagram counters of [`Runner::live_stats`].
    pub(super) fn update_live(&self) {
        let (mut rx, mut tx) = (self.closed.rx_datagrams, self.closed.tx_datagrams);
        for l in self.slots.iter().flat_map(|s| s.links.iter()) {
            rx += l.counters.rx_datagrams.load(Ordering::Relaxed);
            tx += l.counters.tx_datagrams.load(Ordering::Relaxed);
        }
        self.live.datagrams_in.store(rx, Ordering::Relaxed);
        self.live.datagrams_out.store(tx, Ordering::Relaxed);
    }

    pub(super) fn announce(&mut self, line: &str) {
        if let Some(a) = self.announce.as_mut() {
            a(line);
        }
    }

    /// The world (read only: while running, the runner owns it).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// A handle that sends [`Control`] commands to this runner.
    pub fn control(&self) -> ControlHandle {
        ControlHandle::new(self.control_tx.clone())
    }

    /// The clock, updated about once a second while running and after every
    /// control command.
    pub fn clock_watch(&self) -> watch::Receiver<ClockState> {
        self.status.subscribe()
    }

    /// One physics tick with its I/O: inbound, step, telemetry. The frames
    /// of one tick and one link leave in as few datagrams as fit.
    /// Runs `ticks` ticks of the fleet back to back on this thread, in
    /// fleet order: each as a running fleet's tick (inbound drained, the
    /// world stepped, every vehicle's telemetry built, encoded and sent),
    /// without the pacing, the clock or the control endpoint. For the
    /// bench's telemetry workload, whose instructions the guard counts.
    /// Returns the links' counters (datagrams and frames sent).
    pub fn step_ticks(&mut self, ticks: u64) -> RunReport {
        self.world.set_parallel(false);
        let mut out = Vec::new();
        for _ in 0..ticks {
            self.tick(&mut out);
        }
        let mut report = RunReport::default();
        for l in self.slots.iter().flat_map(|s| s.links.iter()) {
            report.add_link(l);
        }
        report
    }

    pub(super) fn tick(&mut self, out: &mut Vec<(LinkSel, MavMessage)>) {
        self.apply_queued_spawns();
        self.drain_inbound(out);
        self.script.apply_due(&mut self.world);
        self.faults.apply_due(&mut self.world);
        let frame = *self.world.frame();
        let (tap, live) = (self.tap.as_ref(), &self.live);
        // The links' clock once the step is done.
        let link_t = self.world.time_s() + self.world.dt_s();
        self.world.step_then(&mut self.slots, |agent, slot| {
            let n = agent.pending_events().len();
            if n > 0 {
                live.events.fetch_add(n as u64, Ordering::Relaxed);
                let (t, p) = (agent.time_s(), agent.pos_ned_m());
                slot.world_events.extend(
                    agent
                        .pending_events()
                        .iter()
                        .filter(|e| {
                            matches!(
                                e,
                                Event::Collision(_)
                                    | Event::Crashed { .. }
                                    | Event::Stopped { .. }
                                    | Event::FenceBreach { .. }
                            )
                        })
                        .map(|e| (t, e.clone(), p)),
                );
            }
            if let Some(tap) = tap {
                tap.after_step(slot.endpoint.sysid.get(), agent, &frame, &mut slot.rec);
            }
            slot.telemetry(agent, tap, link_t);
        });
        if let Some(tap) = &self.tap {
            // Events in fleet order, whatever thread stepped each vehicle.
            for slot in &mut self.slots {
                tap.flush_events(slot.endpoint.sysid.get(), &mut slot.rec);
            }
        }
        if !self.rays_warned && self.world.rays_skipped() > 0 {
            self.rays_warned = true;
            eprintln!(
                "mavswarm: warning: the range sensors' rays spent the budget of {} obstacle shape \
                 tests in one tick at {:.2} s; the rays beyond it keep their previous readings \
                 (counted at the end of the run; docs/limits.md)",
                crate::env::obstacles::RAY_BUDGET_PER_TICK,
                self.world.time_s()
            );
        }
        for slot in &mut self.slots {
            for (t, e, p) in slot.world_events.drain(..) {
                if let Some(w) = world_event(t, &e, p, slot.endpoint.sysid, slot.network) {
                    self.event_log.push(w);
                }
            }
        }
    }

    /// Scales the timeouts that watch input arriving in wall time (offboard
    /// setpoint streams, GCS heartbeats) by the speed factor, as PX4 does,
    /// so that an accelerated run does not trip them by itself. The
    /// parameters (COM_OF_LOSS_T, COM_DL_LOSS_T…) keep their values.
    pub(super) fn apply_speed(&mut self, speed: Real) {
        self.speed = speed;
        for a in &mut self.world.agents {
            a.set_input_time_scale(speed);
        }
    }

    pub(super) fn clock_state(&self, pacer: &Pacer) -> ClockState {
        ClockState {
            sim_time_s: self.world.time_s(),
            ticks: self.world.tick(),
            physics_rate_hz: 1.0 / self.world.dt_s(),
            speed: pacer.speed(),
            paused: pacer.paused(),
            real_time_factor: pacer.achieved(),
            vehicles: self.slots.len(),
        }
    }
}
