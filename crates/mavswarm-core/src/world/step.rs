//! One tick of a world's agents: the air each meets, their autopilots,
//! their multirotors' inner loops and physics in lanes, the rest of their
//! steps.

use std::cell::RefCell;

use crate::control::multirotor::{InnerBlock, InnerLanes};
use crate::env::atmosphere::Atmosphere;
use crate::env::geodesy::LocalFrame;
use crate::env::wind::{Gusts, WindConfig};
use crate::math::Real;
use crate::model::fixed_wing::FixedWingLanes;
use crate::model::lanes::{LANES, MultirotorLanes};
use crate::vehicle::Agent;
use crate::vehicle::body::LaneBody;
use crate::vehicle::fixed_wing::FixedWingBody;
use crate::vehicle::multirotor::MultirotorBody;

/// The climb or descent after which a vehicle's air is recomputed, m.
const AIR_ALT_STEP_M: Real = 0.5;

/// Agents stepped together: their autopilots, then their multirotors'
/// inner loops and physics in lanes of [`LANES`], then the rest of their
/// steps. The chunks
/// are the same with any number of threads (and a lane's result does not
/// depend on its block), so parallel stepping equals serial stepping.
pub(super) const CHUNK: usize = 16;

/// The lanes a run of chunks steps in, kept between chunks (and, stepping
/// serially, between ticks) as scratch space that changes no result: the
/// physics' and the inner loops' of the multirotor autopilot, and the
/// planes' physics.
#[derive(Debug, Clone, Default)]
pub(super) struct Lanes {
    physics: MultirotorLanes<LANES>,
    inner: InnerLanes,
}

/// The planes' lanes of one chunk of the fleet, a block per [`LANES`]
/// planes, kept with the chunk between ticks (whatever thread steps it) so
/// that a plane in the same lane as last tick keeps its constant rows
/// there ([`FixedWingLanes::push`]). Scratch space: no result depends on
/// it.
#[derive(Debug, Clone, Default)]
pub(super) struct PlaneLanes(Vec<FixedWingLanes<LANES>>);

/// The lanes a chunk steps in: its thread's (or the world's) and its
/// planes' own.
pub(super) struct ChunkLanes<'a> {
    pub(super) shared: &'a mut Lanes,
    pub(super) planes: &'a mut PlaneLanes,
}

impl PlaneLanes {
    /// Block `b` (blocks added up to it). A block is empty between ticks:
    /// `step_plane_lanes` empties it.
    fn block(&mut self, b: usize) -> &mut FixedWingLanes<LANES> {
        if self.0.len() <= b {
            self.0.resize_with(b + 1, Default::default);
        }
        &mut self.0[b]
    }
}

thread_local! {
    /// Each thread's lanes for the chunks it steps in parallel, kept
    /// between chunks and ticks as the serial path keeps the world's: a
    /// parallel tick neither zeroes new lanes nor loads their constants
    /// again (scratch space, so no result depends on it).
    static WORKER_LANES: RefCell<Lanes> = RefCell::new(Lanes::default());
}

/// Runs `f` with this thread's lanes (see `WORKER_LANES`).
pub(super) fn with_worker_lanes<R>(f: impl FnOnce(&mut Lanes) -> R) -> R {
    WORKER_LANES.with_borrow_mut(f)
}

/// What a tick sets before an agent moves: the wind of its own random
/// stream and, once it climbed or sank by [`AIR_ALT_STEP_M`], its air.
/// Depends on the agent alone, so it runs in the agent's chunk, on any
/// thread, with the same result as before the fleet moves.
#[derive(Clone, Copy)]
pub(super) struct AirStep<'a> {
    wind: &'a WindConfig,
    /// [`WindConfig::is_calm`], once per tick.
    calm: bool,
    /// [`WindConfig::active_turbulence`] is some: the one part of the wind
    /// that needs the vehicle's airspeed (its length scales), so the
    /// airspeed is worked out only then. Once per tick.
    turbulent: bool,
    atmosphere: &'a Atmosphere,
    time_s: Real,
    dt_s: Real,
    home_alt_m: Real,
}

impl<'a> AirStep<'a> {
    /// The air step of tick `tick` of a world with this wind, atmosphere
    /// and home frame.
    pub(super) fn new(
        wind: &'a WindConfig,
        atmosphere: &'a Atmosphere,
        frame: &LocalFrame,
        tick: u64,
        dt_s: Real,
    ) -> Self {
        Self {
            wind,
            calm: wind.is_calm(),
            turbulent: wind.active_turbulence().is_some(),
            atmosphere,
            time_s: tick as Real * dt_s,
            dt_s,
            home_alt_m: frame.origin().alt_msl_m,
        }
    }

    pub(super) fn apply(&self, a: &mut Agent, g: &mut Gusts) {
        if a.parked() {
            // Held by the ground where it was: neither its air nor the
            // wind change anything (its gusts resume when it unparks).
            return;
        }
        // The air is recomputed when the vehicle has climbed or sunk by
        // more than AIR_ALT_STEP_M (0.006 % of density per half metre).
        let alt_m = self.home_alt_m - a.pos_ned_m().z;
        let stale =
            (alt_m - a.air_alt_msl_m()).abs() > AIR_ALT_STEP_M || a.air_alt_msl_m().is_nan();
        match (self.calm, stale) {
            (true, false) => {}
            (true, true) => {
                let air = self.atmosphere.at_geometric(alt_m);
                a.set_air(a.wind_ned_mps(), air, alt_m);
            }
            (false, stale) => {
                // Height above the ground for the turbulence's scales.
                let agl_m = -a.pos_ned_m().z;
                // Without turbulence the airspeed is not read: 0 stands in.
                let airspeed_mps = if self.turbulent {
                    a.airspeed_mps()
                } else {
                    0.0
                };
                let w = g.step_at(self.wind, self.time_s, self.dt_s, agl_m, airspeed_mps);
                if stale {
                    let air = self.atmosphere.at_geometric(alt_m);
                    a.set_air(w, air, alt_m);
                } else {
                    a.set_wind_ned(w);
                }
            }
        }
    }
}

/// Steps a chunk of agents by one tick (see [`CHUNK`]), calling `after` on
/// each agent and its partner at the end, then stepping its exact sensors.
/// True when an agent of the chunk has modelled sensors, whose step waits
/// for the tick's contacts.
pub(super) fn step_chunk<T>(
    agents: &mut [Agent],
    others: &mut [T],
    gusts: &mut [Gusts],
    air: AirStep<'_>,
    tick: u64,
    lanes: ChunkLanes<'_>,
    after: &impl Fn(&mut Agent, &mut T),
) -> bool {
    let dt_s = air.dt_s;
    for (a, g) in agents.iter_mut().zip(gusts.iter_mut()) {
        air.apply(a, g);
        a.step_begin(dt_s, tick);
    }
    physics_in_lanes(agents.iter_mut(), lanes);
    let mut modelled = false;
    for (a, o) in agents.iter_mut().zip(others.iter_mut()) {
        a.step_end();
        after(a, o);
        // After `after`: the runner's telemetry of this tick reads the
        // sensors as the last tick left them.
        modelled |= !a.step_exact_sensors();
    }
    modelled
}

/// The physics of every moving multirotor and plane among `agents`, and
/// the inner loops of the multirotors' autopilots' tick, [`LANES`] at a
/// time in `lanes` (in the order given; a lane's result does not depend on
/// its block or its neighbours), the rest on the scalar path.
pub(super) fn physics_in_lanes<'a>(
    agents: impl Iterator<Item = &'a mut Agent>,
    lanes: ChunkLanes<'_>,
) {
    let ChunkLanes {
        shared: lanes,
        planes: plane_lanes,
    } = lanes;
    lanes.physics.clear();
    let mut block: [Option<&mut MultirotorBody>; LANES] = Default::default();
    let mut planes: [Option<&mut FixedWingBody>; LANES] = Default::default();
    let mut plane_block = 0;
    let mut filled = 0;
    for a in agents {
        let b = match a.lane_body() {
            LaneBody::Multirotor(b) => b,
            LaneBody::FixedWing(p) => {
                if p.has_physics() {
                    let into = plane_lanes.block(plane_block);
                    let lane = into.len();
                    if p.push_physics(into).is_some() {
                        planes[lane] = Some(p);
                        if lane + 1 == LANES {
                            step_plane_lanes(into, &mut planes);
                            plane_block += 1;
                        }
                    }
                }
                continue;
            }
            LaneBody::Neither => continue,
        };
        if b.parked() {
            continue;
        }
        if b.push_physics(&mut lanes.physics).is_some() {
            block[filled] = Some(b);
            filled += 1;
            if filled == LANES {
                step_lanes(lanes, &mut block);
                filled = 0;
            }
        } else {
            b.step_physics();
        }
    }
    step_lanes(lanes, &mut block[..filled]);
    if let Some(into) = plane_lanes.0.get_mut(plane_block) {
        let used = into.len();
        step_plane_lanes(into, &mut planes[..used]);
    }
}

/// Steps the planes' lanes in use (lane `i` holds the physics of
/// `bodies[i]`) and hands each its result back, then empties them. A lone
/// plane steps on the scalar path (the same result).
fn step_plane_lanes(lanes: &mut FixedWingLanes<LANES>, bodies: &mut [Option<&mut FixedWingBody>]) {
    if let [b] = bodies {
        if let Some(b) = b.take() {
            b.step_physics();
        }
    } else if !bodies.is_empty() {
        lanes.step();
        for (lane, b) in bodies.iter_mut().enumerate() {
            if let Some(b) = b.take() {
                b.take_physics(lanes, lane);
            }
        }
    }
    lanes.clear();
}

/// The inner-loop ticks due among `bodies` (before their physics), in
/// lanes by kind of airframe, the rest on the scalar path.
fn inner_in_lanes(bodies: &mut [Option<&mut MultirotorBody>], lanes: &mut InnerLanes) {
    let mut small = InnerBlock::new(true);
    let mut large = InnerBlock::new(false);
    for b in bodies.iter_mut().flatten() {
        match b.take_inner() {
            Some((true, job)) => small.push(job),
            Some((false, job)) => large.push(job),
            None => {}
        }
    }
    small.run(lanes);
    large.run(lanes);
}

/// Steps the lanes in use (lane `i` holds the physics of `bodies[i]`) and
/// hands each its result back, then empties them.
fn step_lanes(lanes: &mut Lanes, bodies: &mut [Option<&mut MultirotorBody>]) {
    match bodies {
        [] => return,
        [b] => {
            // A lone vehicle is cheaper on the scalar path (same result).
            if let Some(b) = b.take() {
                b.step_physics();
            }
            lanes.physics.clear();
            return;
        }
        _ => {
            inner_in_lanes(bodies, &mut lanes.inner);
            lanes.physics.step();
        }
    }
    for (lane, b) in bodies.iter_mut().enumerate() {
        if let Some(b) = b.take() {
            b.take_physics(&lanes.physics, lane);
        }
    }
    lanes.physics.clear();
}
