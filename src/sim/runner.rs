//! The real-time runner: binds every vehicle's links, then steps the world
//! in fixed physics steps paced by the wall clock, handling inbound MAVLink
//! between steps and streaming telemetry after each.

use std::future::Future;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use tokio::sync::mpsc;

use crate::link::codec::Frame;
use crate::link::dialect::{MavMessage, MavResult};
use crate::link::udp::{Inbound, UdpLink};
use crate::link::{AUTOPILOT_COMPID, Endpoint, LinkError, LinkSel};
use crate::math::Real;
use crate::scenario::Scenario;
use crate::sim::script::ScriptRunner;
use crate::world::World;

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
    /// Simulated time reached, s.
    pub sim_time_s: Real,
    /// Wall time taken, s.
    pub wall_time_s: Real,
    /// Physics ticks run.
    pub ticks: u64,
    /// Datagrams received, over all links.
    pub rx_datagrams: u64,
    /// Malformed datagrams and frames dropped.
    pub rx_malformed: u64,
    /// Datagrams sent.
    pub tx_datagrams: u64,
}

impl RunReport {
    /// The achieved real-time factor.
    pub fn real_time_factor(&self) -> Real {
        if self.wall_time_s > 0.0 {
            self.sim_time_s / self.wall_time_s
        } else {
            0.0
        }
    }
}

/// A world with its MAVLink endpoints and bound sockets.
pub struct Runner {
    /// The world.
    pub world: World,
    /// One endpoint per agent.
    pub endpoints: Vec<Endpoint>,
    links: Vec<[UdpLink; 2]>,
    rx: mpsc::Receiver<Inbound>,
    tasks: Vec<tokio::task::JoinHandle<()>>,
    script: ScriptRunner,
}

/// Inbound messages queued at most (the receive tasks wait when it is full).
const INBOUND_QUEUE: usize = 16_384;

impl Runner {
    /// Builds the world of `scenario` and binds all its sockets. Must run
    /// inside a tokio runtime.
    ///
    /// # Errors
    /// [`LinkError::Bind`] naming the first address that could not be bound.
    pub fn bind(scenario: &Scenario) -> Result<Self, LinkError> {
        let world = scenario.build_world();
        let (tx, rx) = mpsc::channel(INBOUND_QUEUE);
        let mut links = Vec::with_capacity(scenario.vehicles.len());
        let mut endpoints = Vec::with_capacity(scenario.vehicles.len());
        let mut tasks = Vec::new();
        for (i, v) in scenario.vehicles.iter().enumerate() {
            let gcs = UdpLink::bind(v.gcs.local, v.gcs.remote)?;
            let api = UdpLink::bind(v.api.local, v.api.remote)?;
            tasks.push(gcs.spawn_receiver(i, 0, tx.clone()));
            tasks.push(api.spawn_receiver(i, 1, tx.clone()));
            links.push([gcs, api]);
            let mut ep = Endpoint::new(&world.agents[i], v.sysid, v.flavor, *world.frame());
            ep.fleet_first_sysid = scenario.vehicles[0].sysid;
            endpoints.push(ep);
        }
        Ok(Self {
            world,
            endpoints,
            links,
            rx,
            tasks,
            script: ScriptRunner::new(&scenario.script),
        })
    }

    /// One line per vehicle: index, system ID, type, airframe, flavor, local
    /// ports and targets.
    pub fn describe(&self) -> Vec<String> {
        self.world
            .agents
            .iter()
            .zip(&self.endpoints)
            .zip(&self.links)
            .enumerate()
            .map(|(i, ((a, e), l))| {
                let t = format!("{:?}", Endpoint::mav_type(a));
                let t = t.trim_start_matches("MAV_TYPE_").to_lowercase();
                format!(
                    "vehicle {i} sysid {} type {t} airframe {} flavor {:?} gcs {} -> {} api {} -> {}",
                    e.sysid,
                    a.name(),
                    e.flavor,
                    l[0].local,
                    l[0].remote,
                    l[1].local,
                    l[1].remote
                )
                .replace("flavor Px4", "flavor px4")
                .replace("flavor Ardupilot", "flavor ardupilot")
            })
            .collect()
    }

    fn send(links: &mut [UdpLink; 2], sysid: u8, sel: LinkSel, msg: &MavMessage) {
        match sel {
            LinkSel::Both => links
                .iter_mut()
                .for_each(|l| l.send(sysid, AUTOPILOT_COMPID, msg)),
            LinkSel::Only(i) => links[i].send(sysid, AUTOPILOT_COMPID, msg),
        }
    }

    /// Handles every queued inbound message.
    fn drain_inbound(&mut self, out: &mut Vec<(LinkSel, MavMessage)>) {
        let now = Instant::now();
        while let Ok(m) = self.rx.try_recv() {
            let Some(links) = self.links.get_mut(m.vehicle) else {
                continue;
            };
            links[m.link].note_peer(m.from, now);
            let (agent, ep) = (
                &mut self.world.agents[m.vehicle],
                &mut self.endpoints[m.vehicle],
            );
            out.clear();
            match &m.frame {
                Frame::Message(msg) => ep.handle(agent, &m.header, msg, m.link, out),
                Frame::UnknownCommand(u) => {
                    if ep.unknown_command(u) {
                        let to = (m.header.system_id as u8, m.header.component_id);
                        let result = MavResult::MAV_RESULT_UNSUPPORTED as u8;
                        links[m.link].send_raw_ack(
                            ep.sysid,
                            AUTOPILOT_COMPID,
                            u.command,
                            result,
                            to,
                        );
                    }
                }
            }
            for (sel, msg) in out.iter() {
                Self::send(links, ep.sysid, *sel, msg);
            }
        }
    }

    /// One physics tick with its I/O: inbound, step, telemetry.
    fn tick(&mut self, out: &mut Vec<(LinkSel, MavMessage)>) {
        self.drain_inbound(out);
        self.script.apply_due(&mut self.world);
        self.world.step();
        for ((agent, ep), links) in self
            .world
            .agents
            .iter_mut()
            .zip(self.endpoints.iter_mut())
            .zip(self.links.iter_mut())
        {
            out.clear();
            ep.tick(agent, out);
            for (sel, msg) in out.iter() {
                Self::send(links, ep.sysid, *sel, msg);
            }
        }
    }

    /// Runs until `shutdown` resolves or the duration is reached. When the
    /// machine cannot keep up with the requested speed, the simulation slows
    /// down: physics steps are never skipped or stretched.
    pub async fn run(mut self, opts: RunOptions, shutdown: impl Future<Output = ()>) -> RunReport {
        tokio::pin!(shutdown);
        let dt = self.world.dt_s();
        let start = Instant::now();
        let mut wall_base = start;
        let mut sim_base = self.world.time_s();
        let mut out = Vec::with_capacity(64);
        let mut last_expire = start;
        // At most this much simulated time is caught up at once before the
        // clock is re-based (the run slows down instead of skipping).
        let max_lag_s = 0.1 * opts.speed.max(1.0);
        loop {
            let next_sim = self.world.time_s() + dt;
            let due =
                wall_base + Duration::from_secs_f64(((next_sim - sim_base) / opts.speed).max(0.0));
            tokio::select! {
                () = &mut shutdown => break,
                () = tokio::time::sleep_until(due.into()) => {}
            }
            let now = Instant::now();
            let target = sim_base + now.duration_since(wall_base).as_secs_f64() * opts.speed;
            while self.world.time_s() + 0.5 * dt <= target {
                self.tick(&mut out);
                if let Some(d) = opts.duration_s
                    && self.world.time_s() + 0.5 * dt >= d
                {
                    return self.finish(start);
                }
                if target - self.world.time_s() > max_lag_s {
                    sim_base = self.world.time_s();
                    wall_base = Instant::now();
                    break;
                }
            }
            if now.duration_since(last_expire) > Duration::from_secs(1) {
                last_expire = now;
                self.links
                    .iter_mut()
                    .flatten()
                    .for_each(|l| l.expire_peers(now));
            }
        }
        self.finish(start)
    }

    fn finish(self, start: Instant) -> RunReport {
        for t in &self.tasks {
            t.abort();
        }
        let mut r = RunReport {
            sim_time_s: self.world.time_s(),
            wall_time_s: start.elapsed().as_secs_f64(),
            ticks: self.world.tick(),
            ..RunReport::default()
        };
        for l in self.links.iter().flatten() {
            r.rx_datagrams += l.counters.rx_datagrams.load(Ordering::Relaxed);
            r.rx_malformed += l.counters.rx_malformed.load(Ordering::Relaxed);
            r.tx_datagrams += l.counters.tx_datagrams.load(Ordering::Relaxed);
        }
        r
    }
}
