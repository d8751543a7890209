//! Socket slots: each vehicle's two bound links and its endpoint, and the
//! MAVLink traffic through them.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use super::{INBOUND_QUEUE, Runner};
use crate::env::geodesy::LocalFrame;
use crate::link::codec::Frame;
use crate::link::dialect::{MavMessage, MavResult};
use crate::link::ids::{ComponentId, LinkIndex, SystemId, reply_target};
use crate::link::signing::{SigningPolicy, VehicleSigning};
use crate::link::udp::{Inbound, UdpLink};
use crate::link::{Endpoint, Flavor, LinkError, LinkSel};
use crate::math::{Real, Vector3};
use crate::scenario::Scenario;
use crate::scenario::ports::{NETWORK_GCS_STRIDE, NETWORK_SIZE, Role};
use crate::sim::control::ControlError;
use crate::sim::tap::{self, Tap, VehicleTapState};
use crate::vehicle::Agent;
use crate::vehicle::Event;
use crate::world::World;

/// One vehicle's link side.
pub(super) struct Slot {
    pub(super) id: u32,
    pub(super) network: usize,
    pub(super) endpoint: Endpoint,
    pub(super) links: [UdpLink; 2],
    pub(super) tasks: [JoinHandle<()>; 2],
    /// Its events of the current tick, for the recording.
    pub(super) rec: VehicleTapState,
    /// Its world events of the current tick, for `GET /events`.
    pub(super) world_events: Vec<(Real, Event, Vector3)>,
}

impl Slot {
    /// The slot `id` of the scenario's vehicle `index` (agent `index` of
    /// `world`): its two links bound as the port plan says, with the
    /// scenario's signing and link impairment (drawn from the vehicle's
    /// own stream), their receive tasks started, and its endpoint.
    pub(super) fn bind(
        id: u32,
        index: usize,
        scenario: &Scenario,
        world: &World,
        tx: &mpsc::Sender<Inbound>,
    ) -> Result<Self, LinkError> {
        let (mut links, tasks) = bind_scenario_links(id, index, scenario, tx)?;
        super::impair::apply_plan(
            &scenario.link_impairment,
            scenario.seed,
            Some(index),
            index as u32,
            &mut links,
        );
        Ok(Self::from_links(id, index, scenario, world, (links, tasks)))
    }

    /// The slot `id` of the scenario's vehicle `index` (agent `index` of
    /// `world`) over `links` (bound already, their receive tasks started):
    /// a new endpoint, no events yet.
    pub(super) fn from_links(
        id: u32,
        index: usize,
        scenario: &Scenario,
        world: &World,
        (links, tasks): ([UdpLink; 2], [JoinHandle<()>; 2]),
    ) -> Self {
        let v = &scenario.vehicles[index];
        let sysid = v.sysid;
        Self {
            id,
            network: v.network,
            endpoint: endpoint(&world.agents[index], sysid, v.flavor, world, scenario),
            links,
            tasks,
            rec: Default::default(),
            world_events: Vec::new(),
        }
    }
}

/// Binds the two links of the scenario's vehicle `index` (stable ID `id`)
/// as the port plan says, with the scenario's signing, and starts their
/// receive tasks.
pub(super) fn bind_scenario_links(
    id: u32,
    index: usize,
    scenario: &Scenario,
    tx: &mpsc::Sender<Inbound>,
) -> Result<([UdpLink; 2], [JoinHandle<()>; 2]), LinkError> {
    let v = &scenario.vehicles[index];
    bind_links(
        id,
        v.sysid,
        (v.gcs.local, v.gcs.remote),
        (v.api.local, v.api.remote),
        scenario.link.signing_for(index),
        tx,
    )
}

/// Binds a vehicle's two links (sharing one signing state under `signing`)
/// and starts their receive tasks.
pub(super) fn bind_links(
    id: u32,
    sysid: SystemId,
    gcs: (SocketAddr, SocketAddr),
    api: (SocketAddr, SocketAddr),
    signing: SigningPolicy,
    tx: &mpsc::Sender<Inbound>,
) -> Result<([UdpLink; 2], [JoinHandle<()>; 2]), LinkError> {
    let keys = VehicleSigning::new(sysid, signing);
    let gcs = UdpLink::bind(gcs.0, gcs.1)?.with_signing(LinkIndex::GCS, Arc::clone(&keys));
    let api = UdpLink::bind(api.0, api.1)?.with_signing(LinkIndex::API, keys);
    let tasks = [
        gcs.spawn_receiver(id, LinkIndex::GCS, tx.clone()),
        api.spawn_receiver(id, LinkIndex::API, tx.clone()),
    ];
    Ok(([gcs, api], tasks))
}

/// A vehicle's endpoint with the scenario's SYSTEM_TIME epoch.
pub(super) fn endpoint(
    agent: &Agent,
    sysid: SystemId,
    flavor: Flavor,
    world: &World,
    s: &Scenario,
) -> Endpoint {
    let mut e = Endpoint::new(agent, sysid, flavor, *world.frame());
    e.set_environment(world.environment_arc());
    e.epoch_unix_us = s.epoch_unix_s.saturating_mul(1_000_000);
    e.fleet_first_sysid = s.vehicles.first().map_or(SystemId::MIN, |v| v.sysid);
    e.params.first_sysid = e.fleet_first_sysid;
    e
}

/// Hands the frames `links` sent since the last call to the recording,
/// stamped `t_s`.
pub(super) fn drain_taps(tap: &Tap, sysid: SystemId, t_s: f64, links: &mut [UdpLink; 2]) {
    for l in links.iter_mut() {
        l.drain_tap(|f| {
            tap.sink.frame(sysid.get(), t_s, f);
        });
    }
}

/// True for a COMMAND_LONG or COMMAND_INT that clears a MAVLink signal
/// failure.
fn clears_cut(frame: &Frame) -> bool {
    use crate::link::endpoint::clears_mavlink_failure;
    match frame {
        Frame::Message(MavMessage::COMMAND_LONG(c)) => clears_mavlink_failure(
            c.command as u32,
            &[
                c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
            ],
        ),
        _ => false,
    }
}

/// What handling inbound messages needs besides the slot and its vehicle:
/// the world's frame, the recording (with the count of its records) and
/// the wall time the messages are handled at.
pub(super) struct InboundCtx<'a> {
    pub(super) frame: LocalFrame,
    pub(super) tap: Option<&'a Tap>,
    pub(super) events: &'a AtomicU64,
    pub(super) now: std::time::Instant,
}

/// Handles the inbound messages of a tick: at most one queue's worth from
/// `rx` (senders faster than the stepping wait for the next tick instead
/// of holding this one), each through its link's impairment, then every
/// link's delayed messages now due. `slot_of` maps an inbound vehicle id to
/// its slot (None: removed since), `agent_of` a slot to its agent.
#[allow(clippy::too_many_arguments)]
pub(super) fn drain_inbound(
    rx: &mut mpsc::Receiver<Inbound>,
    slots: &mut [Slot],
    agents: &mut [Agent],
    slot_of: impl Fn(u32) -> Option<usize>,
    agent_of: impl Fn(usize) -> usize,
    ctx: &InboundCtx<'_>,
    out: &mut Vec<(LinkSel, MavMessage)>,
) {
    for _ in 0..INBOUND_QUEUE {
        let Ok(m) = rx.try_recv() else {
            break;
        };
        let Some(k) = slot_of(m.vehicle).filter(|&k| k < slots.len()) else {
            continue;
        };
        let link = m.link.get();
        if let Some(m) = slots[k].links[link].impair_inbound(m) {
            handle_inbound(&mut slots[k], &mut agents[agent_of(k)], ctx, m, out);
        }
    }
    for (k, slot) in slots.iter_mut().enumerate() {
        let agent = &mut agents[agent_of(k)];
        for l in 0..2 {
            while let Some(m) = slot.links[l].next_due_inbound() {
                handle_inbound(slot, agent, ctx, m, out);
            }
        }
    }
}

/// Handles one inbound message of `slot`, whose vehicle is `agent`: the
/// replies are queued on its links, and with a `tap` the frame, the
/// command records and the replies go into the recording (`events`
/// counts the records).
pub(super) fn handle_inbound(
    slot: &mut Slot,
    agent: &mut Agent,
    ctx: &InboundCtx<'_>,
    m: Inbound,
    out: &mut Vec<(LinkSel, MavMessage)>,
) {
    let InboundCtx {
        frame,
        tap,
        events,
        now,
    } = *ctx;
    let frame = &frame;
    let links = &mut slot.links;
    links[m.link.get()].note_peer(m.from, now);
    let ep = &mut slot.endpoint;
    // A cut link (an injected MAVLink signal failure) hears only the
    // command that clears it, and answers nothing else.
    if agent.faults().mavlink_lost && !clears_cut(&m.frame) {
        links[m.link.get()]
            .counters
            .rx_cut
            .fetch_add(1, Ordering::Relaxed);
        return;
    }
    let t = agent.time_s();
    if let (Some(tap), Some(raw)) = (tap, &m.raw) {
        tap.sink.frame(ep.sysid.get(), t, raw);
    }
    out.clear();
    match &m.frame {
        Frame::Message(msg) => ep.handle(agent, &m.header, msg, m.link, out),
        Frame::UnknownCommand(u) => {
            if ep.unknown_command(u) {
                if let Some(tap) = tap {
                    tap.sink
                        .event(ep.sysid.get(), t, tap::unknown_command_record(u.command));
                }
                let to = reply_target(&m.header);
                let result = MavResult::MAV_RESULT_UNSUPPORTED as u8;
                links[m.link.get()].send_raw_ack(
                    ep.sysid,
                    ComponentId::AUTOPILOT1,
                    u.command,
                    result,
                    to,
                );
            }
        }
    }
    for (sel, msg) in out.iter() {
        Runner::send(links, ep.sysid, *sel, msg);
    }
    if let Some(tap) = tap {
        let recs = out.iter().filter_map(|(_, m)| {
            tap::command_record(m).or_else(|| tap::mission_uploaded_record(m, agent, frame))
        });
        for msg in recs {
            tap.sink.event(ep.sysid.get(), t, msg);
            events.fetch_add(1, Ordering::Relaxed);
        }
        drain_taps(tap, ep.sysid, t, links);
    }
}

impl Slot {
    /// After its vehicle's step: the telemetry due this tick, queued on the
    /// links (nothing while the link is cut), handed to the recording, and
    /// flushed with the links' clock at `link_t`.
    pub(super) fn telemetry(&mut self, agent: &mut Agent, tap: Option<&Tap>, link_t: f64) {
        // One scratch list per thread, not per vehicle: the messages of a
        // tick are sent before the next vehicle's are made.
        super::TICK_OUT.with_borrow_mut(|out| {
            out.clear();
            self.endpoint.tick(agent, out);
            if agent.faults().mavlink_lost {
                // The link is cut (an injected MAVLink signal failure):
                // nothing leaves the vehicle.
                out.clear();
            }
            for (sel, msg) in out.iter() {
                Runner::send(&mut self.links, self.endpoint.sysid, *sel, msg);
            }
        });
        if let Some(tap) = tap {
            drain_taps(tap, self.endpoint.sysid, agent.time_s(), &mut self.links);
        }
        for l in &mut self.links {
            l.set_time(link_t);
            l.flush();
        }
    }
}

impl Runner {
    pub(super) fn send(links: &mut [UdpLink; 2], sysid: SystemId, sel: LinkSel, msg: &MavMessage) {
        match sel {
            // The copy on the second link is not tapped: a recording holds
            // each message once.
            LinkSel::Both => UdpLink::send_both(links, sysid, ComponentId::AUTOPILOT1, msg),
            LinkSel::Only(i) => {
                links[i.get()].send(sysid, ComponentId::AUTOPILOT1, msg);
            }
        }
    }

    pub(super) fn flush_all(&mut self) {
        let t = self.world.time_s();
        for l in self.slots.iter_mut().flat_map(|s| s.links.iter_mut()) {
            l.set_time(t);
            l.flush();
        }
    }

    /// Handles every queued inbound message; replies are queued on their
    /// links. Impaired links drop or hold back messages first
    /// ([`UdpLink::impair_inbound`]); those held back are handled once due
    /// (simulated time).
    pub(super) fn drain_inbound(&mut self, out: &mut Vec<(LinkSel, MavMessage)>) {
        let now = self.wall.now();
        self.set_link_time(self.world.time_s());
        let ctx = InboundCtx {
            frame: *self.world.frame(),
            tap: self.tap.as_ref(),
            events: &self.live.events,
            now,
        };
        let index_of = &self.index_of;
        drain_inbound(
            &mut self.rx,
            &mut self.slots,
            &mut self.world.agents,
            |id| index_of.get(&id).copied(),
            |i| i,
            &ctx,
            out,
        );
    }

    pub(super) fn rebuild_index(&mut self) {
        self.index_of = self
            .slots
            .iter()
            .enumerate()
            .map(|(i, s)| (s.id, i))
            .collect();
    }

    pub(super) fn close_slot(&mut self, slot: Slot) {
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
    pub(super) fn free_sysid(&mut self) -> Result<(usize, SystemId), ControlError> {
        for k in 0..=self.link.network_gcs_ports.len() {
            let used: std::collections::HashSet<SystemId> = self
                .slots
                .iter()
                .filter(|s| s.network == k)
                .map(|s| s.endpoint.sysid)
                .collect();
            let free = (1..=NETWORK_SIZE)
                .filter_map(SystemId::from_wide)
                .find(|id| !used.contains(id));
            if let Some(id) = free {
                if k == self.link.network_gcs_ports.len() {
                    let base = u32::from(self.link.network_gcs_ports[0]);
                    let p = self
                        .link
                        .ports
                        .take_near(
                            base + NETWORK_GCS_STRIDE * k as u32,
                            Role::GcsRemote(k),
                            base == 0,
                        )
                        .map_err(|e| ControlError::Conflict(e.to_string()))?;
                    self.link.network_gcs_ports.push(p);
                }
                return Ok((k, id));
            }
        }
        Err(ControlError::Conflict("no free system ID".into()))
    }

    pub(super) fn paused_heartbeats(&mut self) {
        for (agent, slot) in self.world.agents.iter().zip(self.slots.iter_mut()) {
            if agent.faults().mavlink_lost {
                continue;
            }
            let hb = slot.endpoint.heartbeat(agent);
            Self::send(&mut slot.links, slot.endpoint.sysid, LinkSel::Both, &hb);
            if let Some(tap) = &self.tap {
                drain_taps(tap, slot.endpoint.sysid, agent.time_s(), &mut slot.links);
            }
        }
    }
}
