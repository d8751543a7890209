//! MAVLink links for chosen vehicles of a world stepped by its owner (the
//! Python `World`, `crates/mavswarm-py`): lockstep, the vehicles answer
//! between steps.
//!
//! Each linked vehicle gets what the real-time runner gives every vehicle
//! — its two bound links (GCS and API, on the scenario's port plan), its
//! endpoint (parameters, missions, commands, telemetry) and the receive
//! tasks — through the same code ([`Slot`], [`handle_inbound`],
//! [`Slot::telemetry`]). What differs is who steps: before each tick the
//! messages received since the last one are handled, after it the
//! telemetry due goes out. No wall clock paces anything: the vehicles see
//! simulated time only, so a client that streams setpoints or heartbeats
//! in wall time sees them time out when the owner steps much faster than
//! real time.

use crate::link::ids::SystemId;
use std::net::SocketAddr;
use std::sync::atomic::AtomicU64;
use std::time::{Duration, Instant};

use tokio::sync::mpsc;

use super::INBOUND_QUEUE;
use super::slots::{InboundCtx, Slot, drain_inbound, endpoint};
use crate::link::dialect::MavMessage;
use crate::link::udp::Inbound;
use crate::link::{LinkError, LinkSel};
use crate::scenario::Scenario;
use crate::sim::tap::Tap;
use crate::world::World;

/// The bound ports of one linked vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkPorts {
    /// Its MAVLink system ID.
    pub sysid: SystemId,
    /// The GCS link's bound socket.
    pub gcs_local: SocketAddr,
    /// Where the GCS link streams (port 0: only to the peers that send).
    pub gcs_remote: SocketAddr,
    /// The API link's bound socket.
    pub api_local: SocketAddr,
    /// Where the API link streams (port 0: only to the peers that send).
    pub api_remote: SocketAddr,
}

/// The links of the chosen vehicles of one world, and the runtime that
/// receives on them.
pub struct Lockstep {
    /// One slot per linked vehicle, in the world's order.
    slots: Vec<Slot>,
    /// The world's agent index of each slot.
    agent_of: Vec<usize>,
    /// Whether each of the world's agents has a slot.
    linked: Vec<bool>,
    rx: mpsc::Receiver<Inbound>,
    /// Replies of inbound handling (reused).
    out: Vec<(LinkSel, MavMessage)>,
    events: AtomicU64,
    last_expire: Instant,
    /// Runs the receive tasks (one worker: they only decode and queue);
    /// held, and dropped last, after the sockets.
    _rt: tokio::runtime::Runtime,
}

impl std::fmt::Debug for Lockstep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lockstep")
            .field("vehicles", &self.agent_of)
            .finish_non_exhaustive()
    }
}

impl Lockstep {
    /// Binds both links of the vehicles at `indices` (the world's agent
    /// indices, each once) of `scenario`'s `world`, on the scenario's port
    /// plan, with its signing and link impairment.
    ///
    /// # Errors
    /// [`LinkError::Bind`] naming the first address that could not be
    /// bound, or an I/O error when the runtime cannot start.
    pub fn bind(scenario: &Scenario, world: &World, indices: &[usize]) -> Result<Self, LinkError> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("mavswarm-links")
            .enable_io()
            .enable_time()
            .build()
            .map_err(LinkError::Runtime)?;
        let _in_rt = rt.enter();
        let (tx, rx) = mpsc::channel(INBOUND_QUEUE);
        let mut linked = vec![false; world.agents.len()];
        let mut slots = Vec::with_capacity(indices.len());
        let mut agent_of = Vec::with_capacity(indices.len());
        let mut sorted = indices.to_vec();
        sorted.sort_unstable();
        sorted.dedup();
        for i in sorted {
            // The slot's id is its index here: inbound messages name it.
            slots.push(Slot::bind(slots.len() as u32, i, scenario, world, &tx)?);
            agent_of.push(i);
            linked[i] = true;
        }
        drop(_in_rt);
        Ok(Self {
            _rt: rt,
            slots,
            agent_of,
            linked,
            rx,
            out: Vec::with_capacity(64),
            events: AtomicU64::new(0),
            last_expire: Instant::now(),
        })
    }

    /// The bound ports of every linked vehicle, in the world's order.
    pub fn ports(&self) -> Vec<LinkPorts> {
        self.slots
            .iter()
            .map(|s| LinkPorts {
                sysid: s.endpoint.sysid,
                gcs_local: s.links[0].local,
                gcs_remote: s.links[0].remote,
                api_local: s.links[1].local,
                api_remote: s.links[1].remote,
            })
            .collect()
    }

    /// True when the world's agent `i` is linked.
    #[inline]
    pub fn has(&self, i: usize) -> bool {
        self.linked.get(i).copied().unwrap_or(false)
    }

    /// Records the links' frames from now on (or no longer).
    pub fn set_tap(&mut self, on: bool) {
        for l in self.slots.iter_mut().flat_map(|s| s.links.iter_mut()) {
            l.set_tap(on);
        }
    }

    /// After the owner built `world` again from `scenario` (a reset): new
    /// endpoints for the new vehicles, the same sockets and peers.
    pub fn rebuild(&mut self, scenario: &Scenario, world: &World) {
        for (slot, &i) in self.slots.iter_mut().zip(&self.agent_of) {
            let v = &scenario.vehicles[i];
            slot.endpoint = endpoint(&world.agents[i], v.sysid, v.flavor, world, scenario);
        }
    }

    /// Before a tick: handles the messages received since the last one (at
    /// most one queue's worth), and those an impaired link held back that
    /// are now due; replies are queued on their links.
    pub fn before_tick(&mut self, world: &mut World, tap: Option<&Tap>) {
        let now = Instant::now();
        let t = world.time_s();
        for l in self.slots.iter_mut().flat_map(|s| s.links.iter_mut()) {
            l.set_time(t);
        }
        let ctx = InboundCtx {
            frame: *world.frame(),
            tap,
            events: &self.events,
            now,
        };
        let agent_of = &self.agent_of;
        drain_inbound(
            &mut self.rx,
            &mut self.slots,
            &mut world.agents,
            |id| Some(id as usize),
            |k| agent_of[k],
            &ctx,
            &mut self.out,
        );
        if now.duration_since(self.last_expire) > Duration::from_secs(1) {
            self.last_expire = now;
            self.slots
                .iter_mut()
                .flat_map(|s| s.links.iter_mut())
                .for_each(|l| l.expire_peers(now));
        }
    }

    /// After a tick: each linked vehicle's telemetry due, sent. It takes
    /// the vehicles' events (STATUSTEXT and the like): the owner copies
    /// them first if it wants them.
    pub fn after_tick(&mut self, world: &mut World, tap: Option<&Tap>) {
        let link_t = world.time_s();
        for (slot, &i) in self.slots.iter_mut().zip(&self.agent_of) {
            slot.telemetry(&mut world.agents[i], tap, link_t);
        }
    }
}

impl Drop for Lockstep {
    fn drop(&mut self) {
        for t in self.slots.iter().flat_map(|s| s.tasks.iter()) {
            t.abort();
        }
    }
}
