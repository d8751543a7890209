//! Fleet edits while running: spawn, remove, teleport and reset.

use std::collections::HashMap;
use std::net::SocketAddr;

use tokio::task::JoinHandle;

use super::Runner;
use super::slots::{Slot, bind_links, bind_scenario_links, endpoint};
use crate::link::ids::SystemId;
use crate::link::udp::UdpLink;
use crate::math::{Real, Vector3};
use crate::scenario::ports::Role;
use crate::scenario::script::ScriptRunner;
use crate::sim::control::{
    ControlError, Reply, SPAWN_QUEUE_MAX, SPAWNS_PER_TICK, SpawnRequest, TeleportRequest,
    VehicleInfo, VehicleRef, VehicleState,
};
use crate::vehicle::{Agent, AgentConfig};
use crate::world::World;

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

impl Runner {
    /// Queues a spawn, applied by [`Runner::apply_queued_spawns`] at most
    /// [`SPAWNS_PER_TICK`] per tick and answered then.
    pub(super) fn queue_spawn(&mut self, req: SpawnRequest, reply: Reply<VehicleInfo>) {
        if self.spawn_queue.len() >= SPAWN_QUEUE_MAX {
            Self::reply(
                reply,
                Err(ControlError::Conflict(format!(
                    "{SPAWN_QUEUE_MAX} spawns are waiting already; try again shortly"
                ))),
            );
            return;
        }
        self.spawn_queue.push_back((req, reply));
    }

    /// Applies at most [`SPAWNS_PER_TICK`] queued spawns, in order, and
    /// answers them.
    pub(super) fn apply_queued_spawns(&mut self) {
        for _ in 0..SPAWNS_PER_TICK {
            let Some((req, reply)) = self.spawn_queue.pop_front() else {
                return;
            };
            if reply.is_closed() {
                // The asker gave up (its connection closed): nothing spawns.
                continue;
            }
            let res = self.spawn(req);
            Self::reply(reply, res);
        }
    }

    pub(super) fn spawn(&mut self, req: SpawnRequest) -> Result<VehicleInfo, ControlError> {
        // Fields first (nothing is read for a request that is refused), then
        // params relative to the scenario's folder, as its [[fleet]] does
        // (the HTTP endpoint has confined the path to it already).
        req.validate()?;
        let base = match self.scenario.file.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => std::path::Path::new("."),
        };
        let params = match &req.loaded {
            Some(p) => (**p).clone(),
            None => crate::airframe::load_with(
                &req.params,
                base,
                crate::scenario::flavor_param_defaults(req.flavor),
            )
            .map_err(|e| ControlError::BadRequest(format!("params: {e}")))?,
        };
        let pos = req.position_ned_m.unwrap_or([0.0; 3]);
        let yaw = req.yaw_deg.unwrap_or(0.0);
        check_pose(&pos, yaw)?;
        let (network, sysid) = self.free_sysid()?;
        let id = self.next_id;
        let (links, tasks) = self.bind_spawned(id, network, sysid)?;
        let config = AgentConfig {
            spawn_ned_m: Vector3::new(pos[0], pos[1], pos[2]),
            spawn_yaw_rad: yaw.to_radians(),
            fleet_id: u32::from(sysid.get()),
            ..crate::scenario::flavor_config(req.flavor)
        };
        let mut agent = Agent::new(&params, config);
        self.scenario.prepare(&mut agent);
        agent.set_input_time_scale(self.speed);
        let endpoint = endpoint(&agent, sysid, req.flavor, &self.world, &self.scenario);
        self.world.add_agent(agent);
        let mut links = links;
        super::impair::apply_plan(
            &self.scenario.link_impairment,
            self.scenario.seed,
            None,
            id,
            &mut links,
        );
        links
            .iter_mut()
            .for_each(|l| l.set_time(self.world.time_s()));
        self.slots.push(Slot {
            id,
            network,
            endpoint,
            links,
            tasks,
            rec: Default::default(),
            world_events: Vec::new(),
        });
        self.next_id += 1;
        // Appended last: one index entry, not a rebuilt index (a storm of
        // spawns stays linear).
        self.index_of.insert(id, self.slots.len() - 1);
        if let Some(tap) = &self.tap {
            let (agent, slot) = (
                self.world.agents.last().expect("just added"),
                self.slots.last_mut().expect("just added"),
            );
            slot.links.iter_mut().for_each(|l| l.set_tap(true));
            for e in crate::sim::tap::spawn_records(agent, self.world.frame()) {
                tap.sink.event(sysid.get(), agent.time_s(), e);
            }
        }
        let info = self.info(self.slots.len() - 1);
        let line = self.describe_one(self.slots.len() - 1);
        tracing::info!("spawned {line}");
        self.announce(&line);
        Ok(info)
    }

    /// Takes free ports near the first ones for vehicle `id` and binds its
    /// links; the ports go back when binding fails.
    fn bind_spawned(
        &mut self,
        id: u32,
        network: usize,
        sysid: SystemId,
    ) -> Result<([UdpLink; 2], [JoinHandle<()>; 2]), ControlError> {
        let i = id as usize;
        let [g0, a0, r0] = self.link.first_ports.map(u32::from);
        let ports = &mut self.link.ports;
        let conflict = |e: crate::scenario::ports::PortError| ControlError::Conflict(e.to_string());
        // A first port 0 (the OS picks, or no fixed remote) stays 0.
        let gcs_local = ports
            .take_near(g0 + id, Role::GcsLocal(i), g0 == 0)
            .map_err(conflict)?;
        let api_local = ports
            .take_near(a0 + id, Role::ApiLocal(i), a0 == 0)
            .map_err(conflict)?;
        let api_remote = ports
            .take_near(r0 + id, Role::ApiRemote(i), r0 == 0)
            .map_err(conflict)?;
        let gcs = (
            SocketAddr::new(self.link.bind, gcs_local),
            SocketAddr::new(self.link.gcs_ip, self.link.network_gcs_ports[network]),
        );
        let api = (
            SocketAddr::new(self.link.bind, api_local),
            SocketAddr::new(self.link.api_remote_ip, api_remote),
        );
        match bind_links(id, sysid, gcs, api, self.link.signing, &self.tx) {
            Ok(x) => Ok(x),
            Err(e) => {
                for p in [gcs_local, api_local, api_remote] {
                    if p != 0 {
                        self.link.ports.release(p);
                    }
                }
                // With the OS's reason (`Address already in use`).
                let mut why = e.to_string();
                let mut source = std::error::Error::source(&e);
                while let Some(s) = source {
                    why.push_str(&format!(": {s}"));
                    source = s.source();
                }
                Err(ControlError::Conflict(why))
            }
        }
    }

    pub(super) fn remove(&mut self, r: VehicleRef) -> Result<VehicleInfo, ControlError> {
        let i = self.find(r)?;
        let info = self.info(i);
        if let Some(tap) = &self.tap {
            tap.sink.event(
                info.sysid.get(),
                self.world.time_s(),
                crate::record::EventRecord::Removal {
                    reason: "removed".into(),
                },
            );
        }
        self.world.remove_agent(i);
        let slot = self.slots.remove(i);
        self.close_slot(slot);
        self.rebuild_index();
        self.announce(&Self::removed_line(info.id, info.network, info.sysid));
        Ok(info)
    }

    pub(super) fn teleport(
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

    /// Sets a vehicle's battery state of charge.
    pub(super) fn set_battery(
        &mut self,
        r: VehicleRef,
        b: crate::sim::control::BatteryRequest,
    ) -> Result<VehicleState, ControlError> {
        b.validate()?;
        let i = self.find(r)?;
        self.world.agents[i]
            .set_battery_soc(b.soc)
            .map_err(|v| ControlError::BadRequest(format!("soc: expected [0, 1], got {v}")))?;
        Ok(self.state(i))
    }

    /// Back to the scenario's fleet at time 0. Sockets of vehicles that
    /// stay are kept (clients stay connected); spawned vehicles go, removed
    /// ones come back.
    pub(super) fn reset(&mut self) -> Result<(), ControlError> {
        let initial = self.scenario.vehicles.len() as u32;
        self.closed.sim_time_s += self.world.time_s();
        self.closed.ticks += self.world.tick();
        self.closed.rays_skipped += self.world.rays_skipped();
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
        let (slots, failed) = self.initial_slots(&world, &mut kept, &mut rebound);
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
        for s in &mut self.slots {
            // Back to the scenario's impairment, generators restarted; the
            // clock going back releases what the links held.
            super::impair::apply_plan(
                &self.scenario.link_impairment,
                self.scenario.seed,
                Some(s.id as usize),
                s.id,
                &mut s.links,
            );
            s.links.iter_mut().for_each(|l| l.set_time(0.0));
        }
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

    /// The scenario's vehicles' slots over `world`: sockets of those in
    /// `kept` are reused, the others bound again (their IDs pushed on
    /// `rebound`); the first binding failure is returned with them.
    fn initial_slots(
        &mut self,
        world: &World,
        kept: &mut HashMap<u32, Slot>,
        rebound: &mut Vec<u32>,
    ) -> (Vec<Slot>, Option<String>) {
        let mut slots = Vec::with_capacity(self.scenario.vehicles.len());
        let mut failed = None;
        for (i, v) in self.scenario.vehicles.iter().enumerate() {
            let id = i as u32;
            let links = match kept.remove(&id) {
                Some(s) => (s.links, s.tasks),
                None => {
                    rebound.push(id);
                    for (p, role) in [
                        (v.gcs.local.port(), Role::GcsLocal(i)),
                        (v.api.local.port(), Role::ApiLocal(i)),
                        (v.api.remote.port(), Role::ApiRemote(i)),
                    ] {
                        if p != 0 {
                            let _ = self.link.ports.take(p, role);
                        }
                    }
                    match bind_scenario_links(id, i, &self.scenario, &self.tx) {
                        Ok(x) => x,
                        Err(e) => {
                            failed.get_or_insert(e.to_string());
                            continue;
                        }
                    }
                }
            };
            slots.push(Slot::from_links(id, i, &self.scenario, world, links));
        }
        (slots, failed)
    }
}
