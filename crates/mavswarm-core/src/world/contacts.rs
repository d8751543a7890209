//! Contact with the environment and between vehicles, checked after every
//! tick: the ground and the water (impacts, shores, water's edges), the
//! obstacles, and vehicle pairs through the broad phase. Serial and in
//! fleet order, so the outcome does not depend on threads.

use crate::env::broadphase::BroadPhase;
use crate::env::geodesy::LocalFrame;
use crate::env::{CollisionResponse, Environment};
use crate::math::{Real, Vector3};
use crate::vehicle::{Agent, Collision, CollisionWith, WaterRule};

/// A vehicle touching the ground closer than this counts as on it, m.
const TOUCH_M: Real = 0.02;
/// A stop at a shore counts again once the vehicle is this far from
/// where it stopped, m.
const STOP_CLEAR_M: Real = 2.0;
/// A rover facing a terrain slope steeper than this (rise over run,
/// 45°) has driven into a wall of it.
const WALL_SLOPE: Real = 1.0;

/// The ground at a place: north and east, m, and the ground there (NED
/// down, m, and its gradient).
pub(crate) type GroundAt = (Real, Real, Real, (Real, Real));

/// What the checks remember between ticks, one entry per agent (in fleet
/// order) plus the vehicle pairs in contact.
#[derive(Debug, Clone, Default)]
pub(crate) struct Contacts {
    /// Position and velocity at the start of the tick (kept only when the
    /// environment has terrain or water).
    before: Vec<(Vector3, Vector3)>,
    /// The obstacle each agent touches.
    obstacle: Vec<Option<usize>>,
    /// Where each agent was stopped at a shore or water's edge (cleared
    /// once it is 2 m away from there).
    stopped: Vec<Option<Vector3>>,
    /// The ground under each agent where the last tick's checks left it.
    pub(crate) ground_end: Vec<Option<GroundAt>>,
    /// Vehicle pairs in contact at the last check, sorted, `i < j`.
    pairs: Vec<(usize, usize)>,
    scratch: Vec<(usize, usize)>,
    positions: Vec<Vector3>,
    radii: Vec<Real>,
    broad: BroadPhase,
    /// Collisions reported since the start (vehicle pairs count once).
    pub(crate) collisions: u64,
    /// The last check stopped or crashed a vehicle (moved its state).
    moved: bool,
}

impl Contacts {
    /// Makes room for a new agent at the end.
    pub(crate) fn push(&mut self) {
        self.before.push((Vector3::zeros(), Vector3::zeros()));
        self.obstacle.push(None);
        self.stopped.push(None);
        self.ground_end.push(None);
    }

    /// Forgets agent `index` (later ones move down by one).
    pub(crate) fn remove(&mut self, index: usize) {
        if index < self.obstacle.len() {
            self.before.remove(index);
            self.obstacle.remove(index);
            self.stopped.remove(index);
            self.ground_end.remove(index);
        }
        self.pairs.retain(|&(i, j)| i != index && j != index);
        for (i, j) in &mut self.pairs {
            *i -= usize::from(*i > index);
            *j -= usize::from(*j > index);
        }
    }

    /// Resizes to `n` agents (a world built with its fleet).
    pub(crate) fn resize(&mut self, n: usize) {
        self.before.resize(n, (Vector3::zeros(), Vector3::zeros()));
        self.obstacle.resize(n, None);
        self.stopped.resize(n, None);
        self.ground_end.resize(n, None);
    }

    /// True when the tick's start state must be kept for the checks.
    pub(crate) fn needs_before(env: &Environment) -> bool {
        env.terrain.is_some() || !env.water.is_empty()
    }

    /// Keeps every agent's position and velocity at the start of a tick.
    pub(crate) fn record_before(&mut self, agents: &[Agent]) {
        for (b, a) in self.before.iter_mut().zip(agents) {
            *b = (a.pos_ned_m(), a.vel_ned_mps());
        }
    }

    /// The checks after a tick. `check_pairs` says whether vehicle pairs
    /// are due this tick. True when they stopped or crashed a vehicle
    /// (moved its state after its step).
    pub(crate) fn check(
        &mut self,
        env: &Environment,
        frame: &LocalFrame,
        agents: &mut [Agent],
        check_pairs: bool,
    ) -> bool {
        self.moved = false;
        if Self::needs_before(env) {
            for i in 0..agents.len() {
                self.ground_and_water(env, frame, agents, i);
            }
        }
        if env.collisions.enabled && !env.obstacles.is_empty() {
            for (i, a) in agents.iter_mut().enumerate() {
                let hit = env
                    .obstacles
                    .hit_sphere(&a.pos_ned_m(), a.collision_radius_m());
                if let Some(k) = hit
                    && self.obstacle[i] != Some(k)
                {
                    self.collisions += 1;
                    a.report_collision(Collision {
                        with: CollisionWith::Obstacle(k),
                        pos_ned_m: a.pos_ned_m(),
                        rel_speed_mps: a.vel_ned_mps().norm(),
                    });
                    if env.collisions.response == CollisionResponse::Crash {
                        a.crash(&format!("hit obstacle {k}"));
                        self.moved = true;
                    }
                }
                self.obstacle[i] = hit;
            }
        }
        if env.collisions.enabled && check_pairs && agents.len() >= 2 {
            self.vehicle_pairs(env, agents);
        }
        self.moved
    }

    /// Terrain impacts and walls, shores and water's edges for agent `i`.
    fn ground_and_water(
        &mut self,
        env: &Environment,
        frame: &LocalFrame,
        agents: &mut [Agent],
        i: usize,
    ) {
        let a = &mut agents[i];
        if a.crashed() {
            return;
        }
        let (p0, v0) = self.before[i];
        let p = a.pos_ned_m();
        let kind = a.kind();
        let home_alt_m = frame.origin().alt_msl_m;
        if !env.water.is_empty() {
            let ground_msl = home_alt_m - a.ground_down_m();
            let wet = env.water.at(p.x, p.y, ground_msl);
            match kind.water_rule() {
                rule @ (WaterRule::StaysOnWater | WaterRule::StaysOnLand) => {
                    let on_water = rule == WaterRule::StaysOnWater;
                    let blocked = on_water == wet.is_none();
                    if blocked {
                        let why = if on_water {
                            "aground on the shore"
                        } else {
                            "at the water's edge"
                        };
                        let at = Vector3::new(p0.x, p0.y, p.z);
                        a.stop_at(at, why, self.stopped[i].is_none());
                        self.moved = true;
                        self.stopped[i].get_or_insert(at);
                    } else if self.stopped[i].is_some_and(|s| (p - s).xy().norm() > STOP_CLEAR_M) {
                        self.stopped[i] = None;
                    }
                }
                WaterRule::CrashesIntoWater => {
                    if let Some(w) = wet
                        && p.z >= home_alt_m - w.surface_msl_m - TOUCH_M
                    {
                        let speed = v0.norm();
                        a.crash(&format!("water impact at {speed:.1} m/s"));
                        self.moved = true;
                        return;
                    }
                }
            }
        }
        let Some((ground, (gn, ge))) = env.ground_at(frame, p.x, p.y) else {
            return;
        };
        // Kept for the next tick's start, where the vehicle still is unless
        // something moved it between the ticks.
        self.ground_end[i] = Some((p.x, p.y, ground, (gn, ge)));
        if kind.is_aircraft() {
            let touching = p.z >= ground - TOUCH_M;
            // The ground under the start of the tick is the one the tick
            // began with (set from the same position before it).
            let was_touching = a.core.terrain.is_some_and(|g0| p0.z >= g0.down_m - TOUCH_M);
            // The speed into the surface: sinking, plus flying into a rise.
            let closing = v0.z - (gn * v0.x + ge * v0.y);
            if touching && !was_touching && closing > env.collisions.impact_speed_mps {
                a.crash(&format!("ground impact at {closing:.1} m/s"));
                self.moved = true;
            }
        } else if kind.crashes_into_walls() {
            let v = a.vel_ned_mps();
            let speed = v.xy().norm();
            if speed > 0.1 {
                // Down falling ahead means the ground rises.
                let rise = -(gn * v.x + ge * v.y) / speed;
                if rise > WALL_SLOPE {
                    a.crash(&format!(
                        "drove into a slope of {:.0}°",
                        rise.atan().to_degrees()
                    ));
                    self.moved = true;
                }
            }
        }
    }

    /// New contacts between vehicle pairs: one event for each vehicle of
    /// a pair when they first touch.
    fn vehicle_pairs(&mut self, env: &Environment, agents: &mut [Agent]) {
        self.positions.clear();
        self.radii.clear();
        for a in agents.iter() {
            self.positions.push(a.pos_ned_m());
            self.radii.push(a.collision_radius_m());
        }
        self.broad
            .pairs(&self.positions, &self.radii, &mut self.scratch);
        // A vehicle on its base's deck is carried, not colliding.
        self.scratch.retain(|&(i, j)| {
            agents[i].base_index() != Some(j) && agents[j].base_index() != Some(i)
        });
        for &(i, j) in &self.scratch {
            if self.pairs.binary_search(&(i, j)).is_ok() {
                continue;
            }
            self.collisions += 1;
            let rel = (agents[i].vel_ned_mps() - agents[j].vel_ned_mps()).norm();
            let (id_i, id_j) = (agents[i].fleet_id(), agents[j].fleet_id());
            for (k, other) in [(i, id_j), (j, id_i)] {
                let a = &mut agents[k];
                a.report_collision(Collision {
                    with: CollisionWith::Vehicle(other),
                    pos_ned_m: a.pos_ned_m(),
                    rel_speed_mps: rel,
                });
                if env.collisions.response == CollisionResponse::Crash {
                    a.crash(&format!("collided with vehicle {other}"));
                    self.moved = true;
                }
            }
        }
        std::mem::swap(&mut self.pairs, &mut self.scratch);
    }
}
