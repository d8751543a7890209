//! The real-time runner: binds every vehicle's links, then steps the world
//! in fixed physics steps paced by the wall clock (see [`Pacer`]), handling
//! inbound MAVLink and control commands between steps and streaming
//! telemetry after each.
//!
//! The runner owns the world. Control commands (see [`Control`]) arrive on
//! an `mpsc` channel and are answered on their `oneshot`; nothing else can
//! touch the world, so no lock is ever held across an `.await`.

use std::collections::HashMap;
use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;

use crate::link::codec::Frame;
use crate::link::dialect::{MavMessage, MavResult};
use crate::link::signing::{SigningPolicy, VehicleSigning};
use crate::link::udp::{Inbound, UdpLink};
use crate::link::{AUTOPILOT_COMPID, Endpoint, Flavor, LinkError, LinkSel};
use crate::math::{Real, Vector3};
use crate::scenario::ports::{NETWORK_GCS_STRIDE, NETWORK_SIZE, Role};
use crate::scenario::script::ScriptRunner;
use crate::scenario::{LinkSettings, Scenario};
use crate::sim::clock::{Pacer, SPEED_MAX};
use crate::sim::control::{
    ClockState, Control, ControlError, ControlHandle, Reply, SpawnRequest, TeleportRequest,
    VehicleInfo, VehicleRef, VehicleState,
};
use crate::vehicle::{Agent, AgentConfig, LandedState};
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
}

impl RunReport {
    /// Adds a link's counters.
    fn add_link(&mut self, l: &UdpLink) {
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

/// One vehicle's link side.
struct Slot {
    id: u32,
    network: usize,
    endpoint: Endpoint,
    links: [UdpLink; 2],
    tasks: [JoinHandle<()>; 2],
    /// Outbound messages of one tick (reused).
    out: Vec<(LinkSel, MavMessage)>,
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
    /// Where lines about vehicles added or removed while running go.
    announce: Option<Announcer>,
}

/// Receives one line per vehicle added or removed while running (the same
/// `vehicle …` line [`Runner::describe`] gives at start, or `removed vehicle
/// N sysid S`), before the request that caused it is answered.
pub type Announcer = Box<dyn FnMut(&str) + Send>;

/// Inbound messages queued at most (the receive tasks wait when it is full).
const INBOUND_QUEUE: usize = 16_384;

/// Ticks of a step run between two looks at the sockets and commands.
const STEP_CHUNK: u64 = 50;

/// The longest step one request may ask for, in ticks (11 h at 250 Hz).
const MAX_STEP_TICKS: Real = 1e7;

/// The longest stretch of catching up between two looks at signals,
/// control requests and sockets.
const CATCH_UP_SLICE: Duration = Duration::from_millis(20);

/// How often a paused runner wakes to answer MAVLink.
const PAUSED_POLL: Duration = Duration::from_millis(10);

/// A paused runner still sends a HEARTBEAT this often (wall time), so
/// ground stations keep the link.
const PAUSED_HEARTBEAT: Duration = Duration::from_secs(1);

/// Binds a vehicle's two links (sharing one signing state under `signing`)
/// and starts their receive tasks.
fn bind_links(
    id: u32,
    sysid: u8,
    gcs: (SocketAddr, SocketAddr),
    api: (SocketAddr, SocketAddr),
    signing: SigningPolicy,
    tx: &mpsc::Sender<Inbound>,
) -> Result<([UdpLink; 2], [JoinHandle<()>; 2]), LinkError> {
    let keys = VehicleSigning::new(sysid, signing);
    let gcs = UdpLink::bind(gcs.0, gcs.1)?.with_signing(0, Arc::clone(&keys));
    let api = UdpLink::bind(api.0, api.1)?.with_signing(1, keys);
    let tasks = [
        gcs.spawn_receiver(id, 0, tx.clone()),
        api.spawn_receiver(id, 1, tx.clone()),
    ];
    Ok(([gcs, api], tasks))
}

/// A spawn or teleport pose must be finite and not below the (flat) ground.
fn check_pose(p: &[Real; 3], yaw: Real) -> Result<(), ControlError> {
    if !p.iter().chain(std::iter::once(&yaw)).all(|x| x.is_finite()) {
        return Err(ControlError::BadRequest(
            "position_ned_m and yaw_deg must be finite numbers".into(),
        ));
    }
    if p[2] > 0.0 {
        return Err(ControlError::BadRequest(format!(
            "position_ned_m: down = {} m is below the ground (z = 0 at home; negative is up)",
            p[2]
        )));
    }
    Ok(())
}

/// A vehicle's endpoint with the scenario's SYSTEM_TIME epoch.
fn endpoint(agent: &Agent, sysid: u8, flavor: Flavor, world: &World, s: &Scenario) -> Endpoint {
    let mut e = Endpoint::new(agent, sysid, flavor, *world.frame());
    e.epoch_unix_us = s.epoch_unix_s.saturating_mul(1_000_000);
    e.fleet_first_sysid = s.vehicles.first().map_or(1, |v| v.sysid);
    e
}

fn lower(debug: impl std::fmt::Debug) -> String {
    format!("{debug:?}").to_lowercase()
}

impl Runner {
    /// Builds the world of `scenario` and binds all its sockets. Must run
    /// inside a tokio runtime.
    ///
    /// # Errors
    /// [`LinkError::Bind`] naming the first address that could not be bound.
    pub fn bind(scenario: &Scenario) -> Result<Self, LinkError> {
        let world = scenario.build_world();
        let (tx, rx) = mpsc::channel(INBOUND_QUEUE);
        let (control_tx, control_rx) = mpsc::channel(64);
        let mut slots = Vec::with_capacity(scenario.vehicles.len());
        for (i, v) in scenario.vehicles.iter().enumerate() {
            let id = i as u32;
            let (links, tasks) = bind_links(
                id,
                v.sysid,
                (v.gcs.local, v.gcs.remote),
                (v.api.local, v.api.remote),
                scenario.link.signing_for(i),
                &tx,
            )?;
            slots.push(Slot {
                id,
                network: v.network,
                endpoint: endpoint(&world.agents[i], v.sysid, v.flavor, &world, scenario),
                links,
                tasks,
                out: Vec::new(),
            });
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
            scenario: scenario.clone(),
            link: scenario.link.clone(),
            rx,
            tx,
            control_rx: Some(control_rx),
            control_tx,
            status,
            speed: 1.0,
            closed: RunReport::default(),
            script: ScriptRunner::new(&scenario.script),
            announce: None,
        })
    }

    /// Sends a line for every vehicle spawned, removed, or brought back or
    /// dropped by a reset while running to `announce` (the binary prints
    /// them on stdout).
    pub fn set_announcer(&mut self, announce: Announcer) {
        self.announce = Some(announce);
    }

    fn announce(&mut self, line: &str) {
        if let Some(a) = self.announce.as_mut() {
            a(line);
        }
    }

    fn removed_line(id: u32, network: usize, sysid: u8) -> String {
        if network == 0 {
            format!("removed vehicle {id} sysid {sysid}")
        } else {
            format!("removed vehicle {id} sysid {sysid} network {network}")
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

    /// One line per vehicle: index, system ID, type, airframe, flavor, local
    /// ports and targets.
    pub fn describe(&self) -> Vec<String> {
        (0..self.slots.len())
            .map(|i| self.describe_one(i))
            .collect()
    }

    /// One line per MAVLink network, when there is more than one: its GCS
    /// port and its vehicles.
    pub fn describe_networks(&self) -> Vec<String> {
        let nets = self.link.network_gcs_ports.len();
        if nets < 2 {
            return Vec::new();
        }
        (0..nets)
            .map(|k| {
                let ids: Vec<u32> = self
                    .slots
                    .iter()
                    .filter(|s| s.network == k)
                    .map(|s| s.id)
                    .collect();
                format!(
                    "network {k} gcs port {} vehicles {}..={} ({} vehicles, system IDs 1..={})",
                    self.link.network_gcs_ports[k],
                    ids.first().copied().unwrap_or(0),
                    ids.last().copied().unwrap_or(0),
                    ids.len(),
                    ids.len().min(NETWORK_SIZE)
                )
            })
            .collect()
    }

    fn info(&self, i: usize) -> VehicleInfo {
        let (a, s) = (&self.world.agents[i], &self.slots[i]);
        let t = lower(Endpoint::mav_type(a));
        VehicleInfo {
            id: s.id,
            network: s.network,
            sysid: s.endpoint.sysid,
            mav_type: t.trim_start_matches("mav_type_").to_string(),
            airframe: a.name().to_string(),
            flavor: lower(s.endpoint.flavor),
            gcs_local: s.links[0].local.to_string(),
            gcs_remote: s.links[0].remote.to_string(),
            api_local: s.links[1].local.to_string(),
            api_remote: s.links[1].remote.to_string(),
        }
    }

    fn describe_one(&self, i: usize) -> String {
        let v = self.info(i);
        format!(
            "vehicle {} sysid {} type {} airframe {} flavor {} gcs {} -> {} api {} -> {}",
            v.id,
            v.sysid,
            v.mav_type,
            v.airframe,
            v.flavor,
            v.gcs_local,
            v.gcs_remote,
            v.api_local,
            v.api_remote
        )
    }

    fn state(&self, i: usize) -> VehicleState {
        let a = &self.world.agents[i];
        let (p, v) = (a.pos_ned_m(), a.vel_ned_mps());
        let (r, pi, y) = a.attitude().euler_angles();
        let g = self.world.frame().to_geo(&p);
        VehicleState {
            info: self.info(i),
            position_ned_m: [p.x, p.y, p.z],
            velocity_ned_mps: [v.x, v.y, v.z],
            attitude_deg: [r.to_degrees(), pi.to_degrees(), y.to_degrees()],
            lat_lon_alt: [g.lat_deg, g.lon_deg, g.alt_msl_m],
            armed: a.armed(),
            mode: lower(a.mode()),
            landed_state: match a.landed_state() {
                LandedState::OnGround => "on_ground",
                LandedState::InAir => "in_air",
                LandedState::Takeoff => "takeoff",
                LandedState::Landing => "landing",
            }
            .to_string(),
            gcs_link: self.slots[i].links[0].snapshot(),
            api_link: self.slots[i].links[1].snapshot(),
        }
    }

    fn send(links: &mut [UdpLink; 2], sysid: u8, sel: LinkSel, msg: &MavMessage) {
        match sel {
            LinkSel::Both => links
                .iter_mut()
                .for_each(|l| l.send(sysid, AUTOPILOT_COMPID, msg)),
            LinkSel::Only(i) => links[i].send(sysid, AUTOPILOT_COMPID, msg),
        }
    }

    fn flush_all(&mut self) {
        self.slots
            .iter_mut()
            .flat_map(|s| s.links.iter_mut())
            .for_each(UdpLink::flush);
    }

    /// Handles every queued inbound message; replies are queued on their
    /// links.
    fn drain_inbound(&mut self, out: &mut Vec<(LinkSel, MavMessage)>) {
        let now = Instant::now();
        // At most one queue's worth per tick: senders faster than the
        // runner wait for the next tick instead of holding this one.
        for _ in 0..INBOUND_QUEUE {
            let Ok(m) = self.rx.try_recv() else {
                break;
            };
            let Some(&i) = self.index_of.get(&m.vehicle) else {
                continue; // removed since
            };
            let slot = &mut self.slots[i];
            let links = &mut slot.links;
            links[m.link].note_peer(m.from, now);
            let (agent, ep) = (&mut self.world.agents[i], &mut slot.endpoint);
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

    /// One physics tick with its I/O: inbound, step, telemetry. The frames
    /// of one tick and one link leave in as few datagrams as fit.
    fn tick(&mut self, out: &mut Vec<(LinkSel, MavMessage)>) {
        self.drain_inbound(out);
        self.script.apply_due(&mut self.world);
        self.world.step_then(&mut self.slots, |agent, slot| {
            let out = &mut slot.out;
            out.clear();
            slot.endpoint.tick(agent, out);
            for (sel, msg) in out.iter() {
                Self::send(&mut slot.links, slot.endpoint.sysid, *sel, msg);
            }
            slot.links.iter_mut().for_each(UdpLink::flush);
        });
    }

    /// Scales the timeouts that watch input arriving in wall time (offboard
    /// setpoint streams, GCS heartbeats) by the speed factor, as PX4 does,
    /// so that an accelerated run does not trip them by itself. The
    /// parameters (COM_OF_LOSS_T, COM_DL_LOSS_T…) keep their values.
    fn apply_speed(&mut self, speed: Real) {
        self.speed = speed;
        for a in &mut self.world.agents {
            a.set_input_time_scale(speed);
        }
    }

    fn clock(&self, pacer: &Pacer) -> ClockState {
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

    fn find(&self, r: VehicleRef) -> Result<usize, ControlError> {
        self.slots
            .iter()
            .position(|s| s.network == r.network && s.endpoint.sysid == r.sysid)
            .ok_or_else(|| {
                ControlError::NotFound(format!(
                    "no vehicle with system ID {} in network {}",
                    r.sysid, r.network
                ))
            })
    }

    fn rebuild_index(&mut self) {
        self.index_of = self
            .slots
            .iter()
            .enumerate()
            .map(|(i, s)| (s.id, i))
            .collect();
    }

    fn close_slot(&mut self, slot: Slot) {
        for t in &slot.tasks {
            t.abort();
        }
        for l in &slot.links {
            self.closed.add_link(l);
            self.link.ports.release(l.requested_local.port());
        }
        self.link.ports.release(slot.links[1].remote.port());
    }

    /// A free (network, system ID) for a new vehicle.
    fn free_sysid(&mut self) -> Result<(usize, u8), ControlError> {
        for k in 0..=self.link.network_gcs_ports.len() {
            let used: std::collections::HashSet<u8> = self
                .slots
                .iter()
                .filter(|s| s.network == k)
                .map(|s| s.endpoint.sysid)
                .collect();
            if let Some(id) = (1..=NETWORK_SIZE as u8).find(|id| !used.contains(id)) {
                if k == self.link.network_gcs_ports.len() {
                    let base = u32::from(self.link.network_gcs_ports[0]);
                    let p = self
                        .link
                        .ports
                        .take_near(base + NETWORK_GCS_STRIDE * k as u32, Role::GcsRemote(k))
                        .map_err(|e| ControlError::Conflict(e.to_string()))?;
                    self.link.network_gcs_ports.push(p);
                }
                return Ok((k, id));
            }
        }
        Err(ControlError::Conflict("no free system ID".into()))
    }

    fn spawn(&mut self, req: SpawnRequest) -> Result<VehicleInfo, ControlError> {
        // Fields first (nothing is read for a request that is refused), then
        // params relative to the scenario's folder, as its [[fleet]] does
        // (the HTTP endpoint has confined the path to it already).
        req.validate()?;
        let base = match self.scenario.file.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => std::path::Path::new("."),
        };
        let params = crate::airframe::load(&req.params, base)
            .map_err(|e| ControlError::BadRequest(format!("params: {e}")))?;
        let pos = req.position_ned_m.unwrap_or([0.0; 3]);
        let yaw = req.yaw_deg.unwrap_or(0.0);
        check_pose(&pos, yaw)?;
        let (network, sysid) = self.free_sysid()?;
        let id = self.next_id;
        let i = id as usize;
        let [g0, a0, r0] = self.link.first_ports.map(u32::from);
        let ports = &mut self.link.ports;
        let conflict = |e: crate::scenario::ports::PortError| ControlError::Conflict(e.to_string());
        let gcs_local = ports
            .take_near(g0 + id, Role::GcsLocal(i))
            .map_err(conflict)?;
        let api_local = ports
            .take_near(a0 + id, Role::ApiLocal(i))
            .map_err(conflict)?;
        let api_remote = ports
            .take_near(r0 + id, Role::ApiRemote(i))
            .map_err(conflict)?;
        let gcs = (
            SocketAddr::new(self.link.bind, gcs_local),
            SocketAddr::new(self.link.gcs_ip, self.link.network_gcs_ports[network]),
        );
        let api = (
            SocketAddr::new(self.link.bind, api_local),
            SocketAddr::new(self.link.api_remote_ip, api_remote),
        );
        let (links, tasks) = match bind_links(id, sysid, gcs, api, self.link.signing, &self.tx) {
            Ok(x) => x,
            Err(e) => {
                for p in [gcs_local, api_local, api_remote] {
                    self.link.ports.release(p);
                }
                // With the OS's reason (`Address already in use`).
                let mut why = e.to_string();
                let mut source = std::error::Error::source(&e);
                while let Some(s) = source {
                    why.push_str(&format!(": {s}"));
                    source = s.source();
                }
                return Err(ControlError::Conflict(why));
            }
        };
        let config = AgentConfig {
            spawn_ned_m: Vector3::new(pos[0], pos[1], pos[2]),
            spawn_yaw_rad: yaw.to_radians(),
            ..crate::scenario::flavor_config(req.flavor)
        };
        let mut agent = Agent::new(&params, config);
        self.scenario.prepare(&mut agent);
        agent.set_input_time_scale(self.speed);
        let endpoint = endpoint(&agent, sysid, req.flavor, &self.world, &self.scenario);
        self.world.add_agent(agent);
        self.slots.push(Slot {
            id,
            network,
            endpoint,
            links,
            tasks,
            out: Vec::new(),
        });
        self.next_id += 1;
        self.rebuild_index();
        let info = self.info(self.slots.len() - 1);
        let line = self.describe_one(self.slots.len() - 1);
        tracing::info!("spawned {line}");
        self.announce(&line);
        Ok(info)
    }

    fn remove(&mut self, r: VehicleRef) -> Result<VehicleInfo, ControlError> {
        let i = self.find(r)?;
        let info = self.info(i);
        self.world.remove_agent(i);
        let slot = self.slots.remove(i);
        self.close_slot(slot);
        self.rebuild_index();
        self.announce(&Self::removed_line(info.id, info.network, info.sysid));
        Ok(info)
    }

    fn teleport(
        &mut self,
        r: VehicleRef,
        t: TeleportRequest,
    ) -> Result<VehicleState, ControlError> {
        t.validate()?;
        let i = self.find(r)?;
        let p = t.position_ned_m;
        let agent = &mut self.world.agents[i];
        let yaw = match t.yaw_deg {
            Some(y) => y.to_radians(),
            None => agent.attitude().euler_angles().2,
        };
        check_pose(&p, yaw)?;
        agent.teleport(Vector3::new(p[0], p[1], p[2]), yaw);
        Ok(self.state(i))
    }

    /// Back to the scenario's fleet at time 0. Sockets of vehicles that
    /// stay are kept (clients stay connected); spawned vehicles go, removed
    /// ones come back.
    fn reset(&mut self) -> Result<(), ControlError> {
        let initial = self.scenario.vehicles.len() as u32;
        self.closed.sim_time_s += self.world.time_s();
        self.closed.ticks += self.world.tick();
        let mut kept: HashMap<u32, Slot> = HashMap::new();
        let mut lines = Vec::new();
        for slot in std::mem::take(&mut self.slots) {
            if slot.id < initial {
                kept.insert(slot.id, slot);
            } else {
                lines.push(Self::removed_line(
                    slot.id,
                    slot.network,
                    slot.endpoint.sysid,
                ));
                self.close_slot(slot);
            }
        }
        let mut rebound = Vec::new();
        self.link.network_gcs_ports = self.scenario.link.network_gcs_ports.clone();
        let world = self.scenario.build_world();
        self.script = ScriptRunner::new(&self.scenario.script);
        let mut slots = Vec::with_capacity(initial as usize);
        let mut failed = None;
        for (i, v) in self.scenario.vehicles.iter().enumerate() {
            let id = i as u32;
            let endpoint = endpoint(&world.agents[i], v.sysid, v.flavor, &world, &self.scenario);
            let (links, tasks) = match kept.remove(&id) {
                Some(s) => (s.links, s.tasks),
                None => {
                    rebound.push(id);
                    for (p, role) in [
                        (v.gcs.local.port(), Role::GcsLocal(i)),
                        (v.api.local.port(), Role::ApiLocal(i)),
                        (v.api.remote.port(), Role::ApiRemote(i)),
                    ] {
                        let _ = self.link.ports.take(p, role);
                    }
                    match bind_links(
                        id,
                        v.sysid,
                        (v.gcs.local, v.gcs.remote),
                        (v.api.local, v.api.remote),
                        self.scenario.link.signing_for(i),
                        &self.tx,
                    ) {
                        Ok(x) => x,
                        Err(e) => {
                            failed.get_or_insert(e.to_string());
                            continue;
                        }
                    }
                }
            };
            slots.push(Slot {
                id,
                network: v.network,
                endpoint,
                links,
                tasks,
                out: Vec::new(),
            });
        }
        let mut world = world;
        if slots.len() < world.agents.len() {
            let ids: std::collections::HashSet<u32> = slots.iter().map(|s| s.id).collect();
            let mut k = 0u32;
            world.agents.retain(|_| {
                k += 1;
                ids.contains(&(k - 1))
            });
        }
        self.world = world;
        self.slots = slots;
        self.next_id = initial;
        self.rebuild_index();
        self.apply_speed(self.speed);
        for id in rebound {
            if let Some(&i) = self.index_of.get(&id) {
                lines.push(self.describe_one(i));
            }
        }
        for line in lines {
            self.announce(&line);
        }
        match failed {
            Some(e) => Err(ControlError::Conflict(format!(
                "reset, but a removed vehicle could not bind its port again: {e}"
            ))),
            None => Ok(()),
        }
    }

    fn reply<T>(reply: Reply<T>, r: Result<T, ControlError>) {
        // The asker may have gone (HTTP client closed): nothing to do.
        let _ = reply.send(r);
    }

    /// Applies one control command. Steps are answered once they are done,
    /// so their replies are parked in `steps`.
    fn control_cmd(&mut self, c: Control, pacer: &mut Pacer, steps: &mut Vec<Reply<ClockState>>) {
        let now = Instant::now();
        match c {
            Control::Vehicles(r) => {
                let v = (0..self.slots.len()).map(|i| self.state(i)).collect();
                Self::reply(r, Ok(v));
            }
            Control::Spawn(req, r) => {
                let res = self.spawn(req);
                Self::reply(r, res);
            }
            Control::Remove(v, r) => {
                let res = self.remove(v);
                Self::reply(r, res);
            }
            Control::Teleport(v, t, r) => {
                let res = self.teleport(v, t);
                Self::reply(r, res);
            }
            Control::Pause(r) => {
                pacer.pause();
                Self::reply(r, Ok(self.clock(pacer)));
            }
            Control::Resume(r) => {
                if pacer.paused() {
                    pacer.resume(now, self.world.time_s());
                }
                Self::reply(r, Ok(self.clock(pacer)));
            }
            Control::Speed(s, r) => {
                if !pacer.set_speed(s, now, self.world.time_s()) {
                    Self::reply(
                        r,
                        Err(ControlError::BadRequest(format!(
                            "speed: expected a number in (0, {SPEED_MAX}], got {s}"
                        ))),
                    );
                    return;
                }
                self.apply_speed(s);
                Self::reply(r, Ok(self.clock(pacer)));
            }
            Control::Step(seconds, r) => {
                let dt = self.world.dt_s();
                let ticks = (seconds / dt).round();
                if !pacer.paused() {
                    Self::reply(
                        r,
                        Err(ControlError::Conflict(
                            "step needs a paused clock: POST /pause first".into(),
                        )),
                    );
                } else if !(seconds.is_finite() && (1.0..=MAX_STEP_TICKS).contains(&ticks)) {
                    Self::reply(
                        r,
                        Err(ControlError::BadRequest(format!(
                            "seconds: expected from one physics step ({dt} s) to {} s, got {seconds}",
                            MAX_STEP_TICKS * dt
                        ))),
                    );
                } else {
                    pacer.add_steps(ticks as u64);
                    steps.push(r);
                }
            }
            Control::Reset(r) => {
                let res = self.reset();
                pacer.restart(now, self.world.time_s());
                Self::reply(r, res.map(|()| self.clock(pacer)));
            }
            Control::Clock(r) => Self::reply(r, Ok(self.clock(pacer))),
        }
        self.status.send_replace(self.clock(pacer));
    }

    fn paused_heartbeats(&mut self) {
        for (agent, slot) in self.world.agents.iter().zip(self.slots.iter_mut()) {
            let hb = slot.endpoint.heartbeat(agent);
            Self::send(&mut slot.links, slot.endpoint.sysid, LinkSel::Both, &hb);
        }
    }

    /// Runs until `shutdown` resolves or the duration is reached. When the
    /// machine cannot keep up with the requested speed, the simulation slows
    /// down: physics steps are never skipped or stretched.
    pub async fn run(mut self, opts: RunOptions, shutdown: impl Future<Output = ()>) -> RunReport {
        tokio::pin!(shutdown);
        let dt = self.world.dt_s();
        let start = Instant::now();
        let mut pacer = Pacer::new(opts.speed, self.world.time_s(), start);
        self.apply_speed(opts.speed);
        self.status.send_replace(self.clock(&pacer));
        let mut control = self.control_rx.take();
        let mut steps: Vec<Reply<ClockState>> = Vec::new();
        let mut out = Vec::with_capacity(64);
        let mut last_expire = start;
        let mut last_heartbeat = start;
        let mut last_tick = start;
        let mut paused_s = 0.0;
        let mut busy_s = 0.0;
        let mut paused_since: Option<Instant> = None;
        let reached = |w: &World| opts.duration_s.is_some_and(|d| w.time_s() + 0.5 * dt >= d);
        'run: loop {
            let now = Instant::now();
            let due = pacer
                .due(self.world.time_s() + dt, now)
                .unwrap_or(now + PAUSED_POLL);
            // A clock slowed to a crawl still answers MAVLink between its
            // ticks, as a paused one does.
            let due = due.min(now + PAUSED_POLL);
            tokio::select! {
                biased;
                () = &mut shutdown => break,
                c = async {
                    match control.as_mut() {
                        Some(rx) => rx.recv().await,
                        None => std::future::pending().await,
                    }
                } => {
                    match c {
                        Some(c) => self.control_cmd(c, &mut pacer, &mut steps),
                        None => control = None,
                    }
                    continue;
                }
                () = tokio::time::sleep_until(due.into()) => {}
            }
            let now = Instant::now();
            match (pacer.paused(), paused_since) {
                (true, None) => paused_since = Some(now),
                (false, Some(t)) => {
                    paused_s += now.duration_since(t).as_secs_f64();
                    paused_since = None;
                }
                _ => {}
            }
            if pacer.pending_steps() > 0 {
                for _ in 0..pacer.pending_steps().min(STEP_CHUNK) {
                    self.tick(&mut out);
                    pacer.step_done();
                    if reached(&self.world) {
                        break 'run;
                    }
                }
                if pacer.pending_steps() == 0 {
                    let c = self.clock(&pacer);
                    for r in steps.drain(..) {
                        Self::reply(r, Ok(c));
                    }
                    self.status.send_replace(c);
                }
                tokio::task::yield_now().await;
                continue;
            }
            let idle = pacer.paused()
                || pacer
                    .due(self.world.time_s() + dt, now)
                    .is_some_and(|d| d > now);
            if idle {
                self.drain_inbound(&mut out);
                if now.duration_since(last_heartbeat) >= PAUSED_HEARTBEAT
                    && now.duration_since(last_tick) >= PAUSED_HEARTBEAT
                {
                    last_heartbeat = now;
                    self.paused_heartbeats();
                }
                self.flush_all();
                continue;
            }
            let target = pacer.target(now);
            // At most this much simulated time is caught up at once before
            // the clock is re-based (the run slows down instead of skipping).
            let max_lag_s = 0.1 * pacer.speed().max(1.0);
            let mut yield_now = false;
            while self.world.time_s() + 0.5 * dt <= target {
                let t = Instant::now();
                self.tick(&mut out);
                let after = Instant::now();
                last_tick = after;
                busy_s += after.duration_since(t).as_secs_f64();
                if reached(&self.world) {
                    break 'run;
                }
                if target - self.world.time_s() > max_lag_s {
                    pacer.rebase(after, self.world.time_s());
                    break;
                }
                // Catching up never holds the reactor for long: signals,
                // control requests and the sockets get their turn.
                if after.duration_since(now) >= CATCH_UP_SLICE {
                    yield_now = true;
                    break;
                }
            }
            if pacer.measure(Instant::now(), self.world.time_s()) {
                self.status.send_replace(self.clock(&pacer));
            }
            if yield_now {
                tokio::task::yield_now().await;
            }
            if now.duration_since(last_expire) > Duration::from_secs(1) {
                last_expire = now;
                self.slots
                    .iter_mut()
                    .flat_map(|s| s.links.iter_mut())
                    .for_each(|l| l.expire_peers(now));
            }
        }
        if let Some(t) = paused_since {
            paused_s += t.elapsed().as_secs_f64();
        }
        for r in steps.drain(..) {
            Self::reply(r, Err(ControlError::Stopped));
        }
        let mut report = self.finish(start, paused_s);
        report.busy_s = busy_s;
        report
    }

    fn finish(mut self, start: Instant, paused_s: Real) -> RunReport {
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
        r.wall_time_s = start.elapsed().as_secs_f64();
        r.paused_s = paused_s;
        r.ticks += self.world.tick();
        r
    }
}
