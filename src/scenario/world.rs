//! The world a scenario starts from: an agent per vehicle spec, given
//! what the environment holds for it, with its mission and fence lists.

use super::Scenario;
use crate::vehicle::{Agent, MissionType};
use crate::world::World;

impl Scenario {
    /// Gives a new agent what the scenario's environment holds for it (the
    /// water current for a boat): for the fleet at start and for vehicles
    /// spawned while running alike.
    pub fn prepare(&self, agent: &mut Agent) {
        if let Some(b) = agent.boat_mut() {
            b.water.current_ned_mps = self.water_current_ned_mps;
        }
        if self.fence_max_alt_m.is_some() {
            agent.config_mut().fence.max_alt_m = self.fence_max_alt_m;
        }
        agent.config_mut().local_origin = self.local_origin;
    }

    /// The world this scenario starts from.
    ///
    /// # Panics
    /// Never for a scenario from [`Scenario::load`]: its missions were
    /// validated when it was loaded.
    pub fn build_world(&self) -> World {
        let agents = self
            .vehicles
            .iter()
            .map(|v| {
                let mut a = Agent::new(&v.params, v.agent.clone());
                self.prepare(&mut a);
                a
            })
            .collect();
        let mut world = World::new(self.home, self.physics_rate_hz, agents)
            .with_environment(self.seed, self.wind.clone())
            .with_atmosphere(self.atmosphere)
            .with_geometry(self.environment.clone());
        let frame = *world.frame();
        for (i, (v, a)) in self
            .vehicles
            .iter()
            .zip(world.agents.iter_mut())
            .enumerate()
        {
            let mut fence = Vec::new();
            if let Some(plan) = &v.mission {
                let lists = plan
                    .vehicle_lists(v.agent.mission.home_item)
                    .expect("missions are validated when the scenario loads");
                for (kind, items) in lists {
                    if kind == MissionType::Fence {
                        fence = items;
                        continue;
                    }
                    a.set_mission_items(kind, items, &frame)
                        .expect("missions are validated when the scenario loads");
                }
            }
            for f in self.fences.iter().filter(|f| f.applies_to(i)) {
                fence.extend(f.items(&frame));
            }
            if !fence.is_empty() {
                a.set_mission_items(MissionType::Fence, fence, &frame)
                    .expect("fences are validated when the scenario loads");
            }
        }
        world
    }
}
