//! The world: the fleet, the home frame and the simulated time. One
//! [`World::step`] advances every agent by one physics tick.

mod contacts;
mod sensing;
mod step;

use std::sync::Arc;

use rayon::prelude::*;

use crate::env::Environment;
use crate::model::ground::GroundSurface;

use crate::env::atmosphere::Atmosphere;
use crate::env::geodesy::{GeoPoint, LocalFrame};
use crate::env::wind::{Gusts, WindConfig};
use crate::math::Real;
use crate::stream::LazyStream;
use crate::vehicle::Agent;
use step::{AirStep, CHUNK, ChunkLanes, Lanes, PlaneLanes, physics_in_lanes, step_chunk};

/// Fleets at least this large are stepped in parallel (results are identical
/// to serial stepping: agents do not share state within a tick).
pub const PARALLEL_THRESHOLD: usize = 64;

/// The stream agent `i`'s sensors draw from is `i | SENSOR_STREAM` of the
/// world seed (the wind uses `i` and `i | 1 << 63`).
const SENSOR_STREAM: u64 = 1 << 62;

/// The sensors' random stream of agent `index` in a world seeded with
/// `seed`.
fn sensor_rng(seed: u64, index: usize) -> LazyStream {
    LazyStream::new(seed, index as u64 | SENSOR_STREAM)
}

/// The fleet and its environment.
#[derive(Debug, Clone)]
pub struct World {
    frame: LocalFrame,
    /// The agents, in system-ID order.
    pub agents: Vec<Agent>,
    dt_s: Real,
    tick: u64,
    parallel: bool,
    seed: u64,
    wind: WindConfig,
    atmosphere: Atmosphere,
    /// One random stream per agent, owned here (the only randomness).
    gusts: Vec<Gusts>,
    /// The sensors' random stream of each agent (apart from the wind's, so
    /// sensor noise leaves the gusts unchanged).
    sensor_rngs: Vec<LazyStream>,
    /// Scratch space of serial lane stepping (what it keeps between ticks
    /// changes no result).
    lanes: Box<Lanes>,
    /// The planes' lanes of each chunk of the fleet, kept between ticks
    /// (scratch space too).
    plane_lanes: Vec<PlaneLanes>,
    /// The ground, water and obstacles (shared by the world's clones).
    env: Arc<Environment>,
    /// Contact state between ticks.
    contacts: contacts::Contacts,
    /// The range sensors' per-tick ray budget, between ticks.
    ray_budget: sensing::RayBudget,
}

impl World {
    /// A world at `home` stepping at `physics_rate_hz`.
    pub fn new(home: GeoPoint, physics_rate_hz: Real, agents: Vec<Agent>) -> Self {
        let gusts = (0..agents.len()).map(|i| Gusts::new(0, i)).collect();
        let sensor_rngs = (0..agents.len()).map(|i| sensor_rng(0, i)).collect();
        Self {
            sensor_rngs,
            frame: LocalFrame::new(home),
            agents,
            dt_s: 1.0 / physics_rate_hz,
            tick: 0,
            parallel: true,
            seed: 0,
            wind: WindConfig::default(),
            atmosphere: Atmosphere::default(),
            gusts,
            lanes: Box::default(),
            plane_lanes: Vec::new(),
            env: Arc::default(),
            contacts: contacts::Contacts::default(),
            ray_budget: sensing::RayBudget::default(),
        }
        .with_contacts_sized()
    }

    /// One [`PlaneLanes`] per chunk of the fleet (one at least).
    fn size_plane_lanes(&mut self) {
        let chunks = self.agents.len().div_ceil(CHUNK).max(1);
        self.plane_lanes.resize_with(chunks, PlaneLanes::default);
    }

    fn with_contacts_sized(mut self) -> Self {
        self.contacts.resize(self.agents.len());
        self
    }

    /// Sets the ground, the water and the obstacles, and how collisions
    /// are handled.
    pub fn with_geometry(mut self, env: Environment) -> Self {
        self.env = Arc::new(env);
        self
    }

    /// The ground, water and obstacles.
    pub fn environment(&self) -> &Environment {
        &self.env
    }

    /// The ground, water and obstacles, shared (for the link's terrain
    /// answers).
    pub fn environment_arc(&self) -> Arc<Environment> {
        Arc::clone(&self.env)
    }

    /// Range-sensor rays not cast since the start because their tick's
    /// budget of obstacle shape tests was spent
    /// ([`crate::env::obstacles::RAY_BUDGET_PER_TICK`]): each kept its
    /// previous reading.
    pub fn rays_skipped(&self) -> u64 {
        self.ray_budget.skipped
    }

    /// Collisions reported since the start (with vehicles, counted once a
    /// pair, and with obstacles).
    pub fn collisions(&self) -> u64 {
        self.contacts.collisions
    }

    /// Sets the wind and the seed of the world's random streams.
    pub fn with_environment(mut self, seed: u64, wind: WindConfig) -> Self {
        self.seed = seed;
        self.wind = wind;
        self.gusts = (0..self.agents.len())
            .map(|i| Gusts::new(seed, i))
            .collect();
        self.sensor_rngs = (0..self.agents.len())
            .map(|i| sensor_rng(seed, i))
            .collect();
        self
    }

    /// Sets the atmosphere (ISA with offsets, or standard sea level
    /// everywhere when disabled).
    pub fn with_atmosphere(mut self, atmosphere: Atmosphere) -> Self {
        self.atmosphere = atmosphere;
        for a in &mut self.agents {
            a.core.air_alt_msl_m = Real::NAN;
        }
        self
    }

    /// The atmosphere.
    pub fn atmosphere(&self) -> &Atmosphere {
        &self.atmosphere
    }

    /// The seed of the world's random streams.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Enables or disables parallel stepping of large fleets.
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel = parallel;
    }

    /// The physics step, s.
    pub fn dt_s(&self) -> Real {
        self.dt_s
    }

    /// Physics ticks since the start.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulated time since the start, s (exact multiple of the step).
    pub fn time_s(&self) -> Real {
        self.tick as Real * self.dt_s
    }

    /// The local NED frame at home.
    pub fn frame(&self) -> &LocalFrame {
        &self.frame
    }

    /// Adds an agent at the end of the fleet, starting at the world's
    /// current time; returns its index.
    pub fn add_agent(&mut self, mut agent: Agent) -> usize {
        agent.core.time_s = self.time_s();
        self.agents.push(agent);
        self.gusts.push(Gusts::new(self.seed, self.gusts.len()));
        self.sensor_rngs
            .push(sensor_rng(self.seed, self.sensor_rngs.len()));
        self.contacts.push();
        self.agents.len() - 1
    }

    /// Removes and returns the agent at `index` (later agents move down by
    /// one), or `None` when there is no such agent.
    pub fn remove_agent(&mut self, index: usize) -> Option<Agent> {
        (index < self.agents.len()).then(|| {
            self.gusts.remove(index);
            self.sensor_rngs.remove(index);
            self.contacts.remove(index);
            self.agents.remove(index)
        })
    }

    /// What every tick does before the agents move: the terrain and water
    /// under them, and each mobile base's state copied into the agents based
    /// on it (so serial and parallel stepping agree). The wind and air are
    /// set in each agent's chunk ([`AirStep`]).
    fn pre_step(&mut self) {
        self.terrain_and_water();
        // Mobile bases: copy each base's state into the agents based on it,
        // before anyone moves, so serial and parallel stepping agree.
        for i in 0..self.agents.len() {
            if let Some(b) = self.agents[i].base_index() {
                let view = (b != i)
                    .then(|| self.agents.get(b).and_then(Agent::base_view))
                    .flatten();
                self.agents[i].set_base_view(view);
            }
            if let Some(f) = self.agents[i].follow_index() {
                let view = (f != i)
                    .then(|| {
                        self.agents.get(f).map(|a| crate::vehicle::FollowTarget {
                            pos_ned_m: a.pos_ned_m(),
                            vel_ned_mps: a.vel_ned_mps(),
                        })
                    })
                    .flatten();
                self.agents[i].set_follow_view(view);
            }
        }
    }

    /// The terrain under every agent and the water under every boat, when
    /// the environment has them; the state the contact checks start from.
    fn terrain_and_water(&mut self) {
        let env = &self.env;
        if env.terrain.is_some() {
            let frame = &self.frame;
            let ground = |a: &mut Agent, end: &Option<contacts::GroundAt>| {
                let p = a.pos_ned_m();
                // Where the last tick's checks left it: their ground (the
                // same function of the same place).
                let g = match *end {
                    Some((n, e, down_m, gradient)) if n == p.x && e == p.y => {
                        Some(GroundSurface { down_m, gradient })
                    }
                    _ => env
                        .ground_at(frame, p.x, p.y)
                        .map(|(down_m, gradient)| GroundSurface { down_m, gradient }),
                };
                a.set_terrain(g);
            };
            let ends = &self.contacts.ground_end;
            if self.parallel && self.agents.len() >= PARALLEL_THRESHOLD {
                self.agents
                    .par_chunks_mut(CHUNK)
                    .zip(ends.par_chunks(CHUNK))
                    .for_each(|(c, e)| c.iter_mut().zip(e).for_each(|(a, e)| ground(a, e)));
            } else {
                self.agents
                    .iter_mut()
                    .zip(ends)
                    .for_each(|(a, e)| ground(a, e));
            }
        }
        if !env.water.is_empty() {
            let home_alt_m = self.frame.origin().alt_msl_m;
            for a in &mut self.agents {
                let p = a.pos_ned_m();
                let ground_msl = home_alt_m - a.ground_down_m();
                let hit = env.water.at(p.x, p.y, ground_msl);
                if let (Some(w), Some(b)) = (hit, a.boat_mut()) {
                    b.water.current_ned_mps = w.current_ned_mps;
                    b.water.surface_down_m = home_alt_m - w.surface_msl_m;
                }
            }
        }
        if contacts::Contacts::needs_before(env) {
            self.contacts.record_before(&self.agents);
        }
    }

    /// The contact checks after a tick (vehicle pairs at the environment's
    /// check rate), the range sensors, and the sensors' step of every agent
    /// when some agent's sensors are modelled (`modelled`) or the checks
    /// moved a vehicle (the exact sensors' step, taken in its chunk, is
    /// then taken again: at the same time it replaces the sample).
    fn post_step(&mut self, modelled: bool) {
        let c = &self.env.collisions;
        let every = crate::vehicle::every::ticks_per_run(c.check_rate_hz, self.dt_s);
        let due = self.tick.is_multiple_of(every);
        let env = Arc::clone(&self.env);
        let moved = self
            .contacts
            .check(&env, &self.frame, &mut self.agents, due);
        sensing::update(
            &env,
            &self.frame,
            &mut self.agents,
            (self.dt_s, self.tick),
            &mut self.ray_budget,
        );
        if !modelled && !moved {
            return;
        }
        let dt = self.dt_s;
        if self.stepped_in_parallel() {
            // Each agent's sensors draw from its own stream: any order
            // gives the same readings.
            self.agents
                .par_chunks_mut(CHUNK)
                .zip(self.sensor_rngs.par_chunks_mut(CHUNK))
                .for_each(|(a, r)| {
                    a.iter_mut()
                        .zip(r)
                        .for_each(|(a, rng)| a.step_sensors(rng, dt));
                });
        } else {
            for (a, rng) in self.agents.iter_mut().zip(self.sensor_rngs.iter_mut()) {
                a.step_sensors(rng, dt);
            }
        }
    }

    /// True when a tick steps the fleet on the rayon pool.
    fn stepped_in_parallel(&self) -> bool {
        self.parallel && self.agents.len() >= PARALLEL_THRESHOLD
    }

    /// Advances every agent by one physics tick.
    pub fn step(&mut self) {
        let mut none = vec![(); self.agents.len()];
        self.step_then(&mut none, |_, ()| {});
    }

    /// Advances every agent by one physics tick, then calls `after` with it
    /// and its partner in `others` (same index), in the same pass: the
    /// runner encodes each vehicle's telemetry while its state is still in
    /// cache, and large fleets run both on the rayon pool. Agents do not
    /// share state within a tick, so the result equals [`World::step`].
    ///
    /// # Panics
    /// When `others` is not as long as the fleet.
    pub fn step_then<T: Send>(
        &mut self,
        others: &mut [T],
        after: impl Fn(&mut Agent, &mut T) + Sync + Send,
    ) {
        assert_eq!(others.len(), self.agents.len(), "one partner per agent");
        self.pre_step();
        self.size_plane_lanes();
        let tick = self.tick;
        let air = AirStep::new(&self.wind, &self.atmosphere, &self.frame, tick, self.dt_s);
        let modelled = if self.parallel && self.agents.len() >= PARALLEL_THRESHOLD {
            self.agents
                .par_chunks_mut(CHUNK)
                .zip(others.par_chunks_mut(CHUNK))
                .zip(self.gusts.par_chunks_mut(CHUNK))
                .zip(self.plane_lanes.par_iter_mut())
                .map(|(((a, o), g), p)| {
                    step::with_worker_lanes(|shared| {
                        let lanes = ChunkLanes { shared, planes: p };
                        step_chunk(a, o, g, air, tick, lanes, &after)
                    })
                })
                .reduce(|| false, |x, y| x || y)
        } else {
            let mut modelled = false;
            for (((a, o), g), p) in self
                .agents
                .chunks_mut(CHUNK)
                .zip(others.chunks_mut(CHUNK))
                .zip(self.gusts.chunks_mut(CHUNK))
                .zip(self.plane_lanes.iter_mut())
            {
                let lanes = ChunkLanes {
                    shared: &mut self.lanes,
                    planes: p,
                };
                modelled |= step_chunk(a, o, g, air, tick, lanes, &after);
            }
            modelled
        };
        self.tick += 1;
        self.post_step(modelled);
    }

    /// Advances every world of `worlds` by one tick, with the physics of
    /// all their multirotors in shared lanes: each world ends as
    /// [`World::step`] leaves it, bit for bit (agents share nothing within
    /// a tick, and a lane's result does not depend on its block), but
    /// worlds of a few vehicles fill the lanes that alone they would leave
    /// part empty. What a batch steps its small runs with, a few at a time.
    /// The worlds may differ in anything, their tick and step included.
    pub fn step_together<W: AsMut<Self>>(worlds: &mut [W]) {
        let Some((first, rest)) = worlds.split_first_mut() else {
            return;
        };
        if rest.is_empty() {
            first.as_mut().step();
            return;
        }
        for w in worlds.iter_mut() {
            let w = w.as_mut();
            w.pre_step();
            let air = AirStep::new(&w.wind, &w.atmosphere, &w.frame, w.tick, w.dt_s);
            for (a, g) in w.agents.iter_mut().zip(w.gusts.iter_mut()) {
                air.apply(a, g);
                a.step_begin(w.dt_s, w.tick);
            }
        }
        let (first, rest) = worlds.split_first_mut().expect("two worlds or more");
        let w0 = first.as_mut();
        w0.size_plane_lanes();
        let agents = w0
            .agents
            .iter_mut()
            .chain(rest.iter_mut().flat_map(|w| w.as_mut().agents.iter_mut()));
        let lanes = ChunkLanes {
            shared: &mut w0.lanes,
            planes: w0.plane_lanes.first_mut().expect("sized for its chunks"),
        };
        physics_in_lanes(agents, lanes);
        for w in worlds.iter_mut() {
            let w = w.as_mut();
            let mut modelled = false;
            for a in &mut w.agents {
                a.step_end();
                modelled |= !a.step_exact_sensors();
            }
            w.tick += 1;
            w.post_step(modelled);
        }
    }

    /// A hash of every agent's state, for determinism checks and golden
    /// files: the tick, and per agent its time, pose, velocity, rates,
    /// attitude, arming, mode, landed state, battery (state of charge,
    /// charge and energy drawn), the estimate (its position and whether it
    /// is valid, when the sensor models are on), mission progress (current
    /// item and state) and the body's actuator commands. FNV-1a over little-endian bytes:
    /// the same on every platform and toolchain (unlike the standard
    /// library's hasher, which may change between releases).
    pub fn state_hash(&self) -> u64 {
        use std::hash::Hasher;
        let mut h = fnv::FnvHasher::default();
        h.write(&self.tick.to_le_bytes());
        for a in &self.agents {
            h.write(&a.time_s().to_bits().to_le_bytes());
            for v in a
                .pos_ned_m()
                .iter()
                .chain(a.vel_ned_mps().iter())
                .chain(a.rates_frd_radps().iter())
                .chain(a.attitude().coords.iter())
            {
                h.write(&v.to_bits().to_le_bytes());
            }
            h.write(&[u8::from(a.armed())]);
            h.write(format!("{:?}/{:?}", a.mode(), a.landed_state()).as_bytes());
            let b = a.battery();
            for v in [b.soc(), b.consumed_mah(), b.energy_j()] {
                h.write(&v.to_bits().to_le_bytes());
            }
            if a.sensors_modelled() {
                // What the vehicle believes, apart from the truth once its
                // sensor models are on (nothing is written otherwise, so
                // the hash of a world without them is as it was).
                for v in a.estimate_pos_ned_m().iter() {
                    h.write(&v.to_bits().to_le_bytes());
                }
                h.write(&[u8::from(a.position_valid())]);
            }
            let m = a.mission();
            h.write(&m.current().to_le_bytes());
            h.write(format!("{:?}", m.state()).as_bytes());
            for u in a.actuators() {
                // A tag byte: an unused channel hashes apart from every value.
                match u {
                    Some(v) => {
                        h.write(&[1]);
                        h.write(&v.to_bits().to_le_bytes());
                    }
                    None => h.write(&[0]),
                }
            }
        }
        h.finish()
    }
}

impl AsMut<Self> for World {
    fn as_mut(&mut self) -> &mut Self {
        self
    }
}
