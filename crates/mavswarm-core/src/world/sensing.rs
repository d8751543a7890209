//! What the vehicles sense, computed after a tick at each vehicle's sensor
//! rate: rays of the rangefinders and the proximity ring against the
//! obstacles, the ground and the other vehicles, and the fleet traffic
//! within range. Serial and computed from the state after the tick, so the
//! result does not depend on threads.

use crate::env::Environment;
use crate::env::geodesy::LocalFrame;
use crate::math::{Real, Vector3};
use crate::vehicle::every::ticks_per_run;
use crate::vehicle::{Agent, Proximity, SENSOR_MIN_RANGE_M, SensorConfig, Traffic};

/// Horizontal speed above which traffic reports its course over ground
/// rather than its heading, m/s.
const COURSE_MIN_SPEED_MPS: Real = 0.5;

/// Bisection steps refining a terrain crossing (2⁻²⁰ of a march step).
const BISECT_STEPS: usize = 20;

/// The distance along the ray `o + t d` (`d` a unit vector) to the ground,
/// within `max_m`: the terrain's when the environment has one (marched,
/// then bisected), else the flat ground at `flat_down_m`.
fn ground_ray(
    env: &Environment,
    frame: &LocalFrame,
    flat_down_m: Real,
    o: &Vector3,
    d: &Vector3,
    max_m: Real,
) -> Option<Real> {
    let Some(t) = env.terrain.as_ref() else {
        // Flat ground: the plane down = flat_down_m.
        if o.z >= flat_down_m {
            return Some(0.0);
        }
        if d.z <= 0.0 {
            return None;
        }
        let s = (flat_down_m - o.z) / d.z;
        return (s <= max_m).then_some(s);
    };
    let home = frame.origin().alt_msl_m;
    // Positive below the ground.
    let below = |s: Real| {
        let p = o + d * s;
        p.z - (home - t.height_msl_m(p.x, p.y))
    };
    if below(0.0) >= 0.0 {
        return Some(0.0);
    }
    let step = (max_m / 100.0).clamp(0.25, 5.0);
    let mut a = 0.0;
    while a < max_m {
        let b = (a + step).min(max_m);
        if below(b) >= 0.0 {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..BISECT_STEPS {
                let mid = 0.5 * (lo + hi);
                if below(mid) >= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(hi);
        }
        a = b;
    }
    None
}

/// The distance along the ray `o + t d` (`d` a unit vector) to a sphere of
/// radius `r` at `c`, within `max_m` (0 when `o` is inside).
fn sphere_ray(o: &Vector3, d: &Vector3, c: &Vector3, r: Real, max_m: Real) -> Option<Real> {
    let m = o - c;
    let b = m.dot(d);
    let cc = m.norm_squared() - r * r;
    if cc <= 0.0 {
        return Some(0.0);
    }
    if b > 0.0 {
        return None;
    }
    let disc = b * b - cc;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t <= max_m).then_some(t.max(0.0))
}

/// Where the rays of one agent look: the world, the agent and the others
/// its rays may meet.
struct Scene<'a> {
    env: &'a Environment,
    frame: &'a LocalFrame,
    agents: &'a [Agent],
    i: usize,
    near: Vec<usize>,
}

/// The distance along the ray `o + t d` (`d` a unit vector) to the nearest
/// obstacle, ground or other vehicle, within `max_m` (at least
/// [`SENSOR_MIN_RANGE_M`]).
fn cast(s: &Scene<'_>, o: &Vector3, d: &Vector3, max_m: Real, cost: &mut u64) -> Option<Real> {
    let (env, frame, agents, near) = (s.env, s.frame, s.agents, &s.near);
    let a = &agents[s.i];
    let mut best = env.obstacles.ray_cast_counted(o, d, max_m, cost);
    let mut reach = best.unwrap_or(max_m);
    if let Some(g) = ground_ray(env, frame, a.ground_down_m(), o, d, reach) {
        best = Some(g);
        reach = g;
    }
    for &j in near.iter() {
        let b = &agents[j];
        if let Some(t) = sphere_ray(o, d, &b.pos_ned_m(), b.collision_radius_m(), reach) {
            best = Some(t);
            reach = t;
        }
    }
    best.map(|t| t.max(SENSOR_MIN_RANGE_M))
}

/// The scene of agent `i`'s rays: the vehicles a ray could reach (a cheap
/// distance check).
fn scene<'a>(
    env: &'a Environment,
    frame: &'a LocalFrame,
    agents: &'a [Agent],
    i: usize,
) -> Scene<'a> {
    let a = &agents[i];
    let max_m = a.config().sensors.max_range_m;
    let o = a.pos_ned_m();
    let near: Vec<usize> = (0..agents.len())
        .filter(|&j| {
            j != i && {
                let b = &agents[j];
                (b.pos_ned_m() - o).norm() <= max_m + b.collision_radius_m()
            }
        })
        .collect();
    Scene {
        env,
        frame,
        agents,
        i,
        near,
    }
}

/// Which reading a ray gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RaySlot {
    Down,
    Forward,
    Ring(u8),
}

/// The rays of agent `a`'s range sensors, in order: down, forward, the
/// ring's sectors.
fn rays(a: &Agent) -> impl Iterator<Item = (RaySlot, Vector3)> + '_ {
    let cfg: SensorConfig = a.config().sensors;
    let yaw = a.attitude().euler_angles().2;
    let inc = cfg.ring_increment_rad();
    let down = cfg
        .rangefinder_down
        .then(|| (RaySlot::Down, Vector3::new(0.0, 0.0, 1.0)));
    let forward = cfg
        .rangefinder_forward
        .then(|| (RaySlot::Forward, a.attitude() * Vector3::x()));
    down.into_iter()
        .chain(forward)
        .chain((0..cfg.ring_sectors).map(move |k| {
            let psi = yaw + Real::from(k) * inc;
            (RaySlot::Ring(k), Vector3::new(psi.cos(), psi.sin(), 0.0))
        }))
}

/// The number of rays of agent `a`'s range sensors.
fn ray_count(a: &Agent) -> usize {
    let c = a.config().sensors;
    usize::from(c.rangefinder_down)
        + usize::from(c.rangefinder_forward)
        + usize::from(c.ring_sectors)
}

/// Stores reading `r` of `slot` in `p`.
fn store(p: &mut Proximity, slot: RaySlot, r: Option<Real>) {
    match slot {
        RaySlot::Down => p.down_m = r,
        RaySlot::Forward => p.forward_m = r,
        RaySlot::Ring(k) => p.ring_m[usize::from(k)] = r,
    }
}

/// The range readings of agent `i` at `time_s`, every ray cast (no
/// budget).
pub(super) fn proximity(
    env: &Environment,
    frame: &LocalFrame,
    agents: &[Agent],
    i: usize,
    time_s: Real,
) -> Proximity {
    let a = &agents[i];
    let max_m = a.config().sensors.max_range_m;
    let o = a.pos_ned_m();
    let scene = scene(env, frame, agents, i);
    let mut p = Proximity {
        time_s,
        down_m: None,
        forward_m: None,
        ring_m: vec![None; usize::from(a.config().sensors.ring_sectors)],
    };
    for (slot, d) in rays(a) {
        store(&mut p, slot, cast(&scene, &o, &d, max_m, &mut 0));
    }
    p
}

/// The per-tick budget of the range sensors' obstacle queries, kept between
/// ticks ([`crate::env::obstacles::RAY_BUDGET_PER_TICK`]).
#[derive(Debug, Clone, Default)]
pub(super) struct RayBudget {
    /// The ray (counted over the due vehicles' rays in fleet order) the
    /// next tick with rays due starts with.
    cursor: usize,
    /// Rays not cast since the start: the budget was spent.
    pub(super) skipped: u64,
}

/// The range readings of the agents `ranged` at `time_s` against the
/// obstacles, within the tick's budget: the rays are cast in fleet order
/// from where the last budgeted tick stopped, round to it again, until the
/// budget is spent; the rest keep their previous readings and are counted.
fn budgeted(
    env: &Environment,
    frame: &LocalFrame,
    agents: &[Agent],
    ranged: &[usize],
    time_s: Real,
    budget: &mut RayBudget,
    limit: u64,
) -> Vec<Proximity> {
    let mut out: Vec<Proximity> = ranged
        .iter()
        .map(|&i| {
            let a = &agents[i];
            let mut p = a.proximity().clone();
            p.time_s = time_s;
            p.ring_m
                .resize(usize::from(a.config().sensors.ring_sectors), None);
            p
        })
        .collect();
    let counts: Vec<usize> = ranged.iter().map(|&i| ray_count(&agents[i])).collect();
    let total: usize = counts.iter().sum();
    if total == 0 {
        return out;
    }
    let start = budget.cursor % total;
    // The vehicle and its first ray's number at the start.
    let (mut v, mut first) = (0, 0);
    while first + counts[v] <= start {
        first += counts[v];
        v += 1;
    }
    let mut spent = 0u64;
    let mut done = 0;
    while done < total {
        let i = ranged[v];
        let a = &agents[i];
        let max_m = a.config().sensors.max_range_m;
        let o = a.pos_ned_m();
        let sc = scene(env, frame, agents, i);
        let skip = if done == 0 { start - first } else { 0 };
        for (slot, d) in rays(a).skip(skip) {
            if spent >= limit {
                budget.skipped += (total - done) as u64;
                budget.cursor = (start + done) % total;
                return out;
            }
            store(&mut out[v], slot, cast(&sc, &o, &d, max_m, &mut spent));
            done += 1;
            if done == total {
                break;
            }
        }
        v = (v + 1) % ranged.len();
    }
    out
}
/// The other agents within `range_m` of agent `i`, in fleet order.
pub(super) fn traffic(agents: &[Agent], i: usize, range_m: Real) -> Vec<Traffic> {
    let o = agents[i].pos_ned_m();
    agents
        .iter()
        .enumerate()
        .filter(|&(j, b)| j != i && (b.pos_ned_m() - o).norm() <= range_m)
        .map(|(_, b)| {
            let v = b.vel_ned_mps();
            let heading_rad = if v.xy().norm() > COURSE_MIN_SPEED_MPS {
                v.y.atan2(v.x)
            } else {
                b.attitude().euler_angles().2
            };
            Traffic {
                fleet_id: b.fleet_id(),
                pos_ned_m: b.pos_ned_m(),
                vel_ned_mps: v,
                heading_rad,
            }
        })
        .collect()
}

/// Updates the readings of every agent whose sensors are due at `tick`.
/// With obstacles, the rays of the range sensors share the tick's
/// `budget` ([`crate::env::obstacles::RAY_BUDGET_PER_TICK`]).
pub(super) fn update(
    env: &Environment,
    frame: &LocalFrame,
    agents: &mut [Agent],
    (dt_s, tick): (Real, u64),
    budget: &mut RayBudget,
) {
    let time_s = tick as Real * dt_s;
    let due: Vec<usize> = (0..agents.len())
        .filter(|&i| {
            let s = &agents[i].config().sensors;
            s.any() && tick.is_multiple_of(ticks_per_run(s.rate_hz, dt_s))
        })
        .collect();
    if due.is_empty() {
        return;
    }
    let ranged: Vec<usize> = due
        .iter()
        .copied()
        .filter(|&i| agents[i].config().sensors.has_range_sensors())
        .collect();
    let mut readings = if env.obstacles.is_empty() || ranged.is_empty() {
        None
    } else {
        let limit = crate::env::obstacles::RAY_BUDGET_PER_TICK;
        Some(budgeted(env, frame, agents, &ranged, time_s, budget, limit).into_iter())
    };
    let sensed: Vec<(Proximity, Vec<Traffic>)> = due
        .iter()
        .map(|&i| {
            let s = agents[i].config().sensors;
            let p = if !s.has_range_sensors() {
                Proximity {
                    time_s,
                    ..Proximity::default()
                }
            } else if let Some(r) = readings.as_mut() {
                r.next().expect("one reading per ranged vehicle")
            } else {
                proximity(env, frame, agents, i, time_s)
            };
            let t = s
                .adsb_range_m
                .map_or_else(Vec::new, |r| traffic(agents, i, r));
            (p, t)
        })
        .collect();
    for (&i, (p, t)) in due.iter().zip(sensed) {
        agents[i].set_sensed(p, t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::obstacles::{Obstacle, Obstacles, RAY_BUDGET_PER_TICK};
    use crate::env::water::Polygon;

    /// Seven star-shaped buildings of `n` vertices round the origin (the
    /// issue's city) and six quads with a 72-sector ring of 500 m at 50 Hz.
    fn city(n: usize) -> (Environment, Vec<Agent>) {
        let items = (0..7)
            .map(|b| {
                let a0 = b as Real / 7.0 * std::f64::consts::TAU;
                let c = [120.0 * a0.cos(), 120.0 * a0.sin()];
                let v: Vec<[Real; 2]> = (0..n)
                    .map(|k| {
                        let a = k as Real / n as Real * std::f64::consts::TAU;
                        let r = if k % 2 == 0 { 50.0 } else { 45.0 };
                        [c[0] + r * a.cos(), c[1] + r * a.sin()]
                    })
                    .collect();
                Obstacle::Prism {
                    footprint: Polygon::new(v).expect("star"),
                    top_down_m: -40.0,
                    bottom_down_m: 0.0,
                }
            })
            .collect();
        let env = Environment {
            obstacles: Obstacles::new(items).expect("obstacles"),
            ..Environment::default()
        };
        let params = crate::params::test_multirotor("quad");
        let agents = (0..6)
            .map(|k| {
                let mut config = crate::vehicle::AgentConfig {
                    spawn_ned_m: Vector3::new(5.0 * k as Real, 0.0, -5.0),
                    ..crate::vehicle::AgentConfig::default()
                };
                config.sensors.ring_sectors = 72;
                config.sensors.max_range_m = 500.0;
                config.sensors.rate_hz = 50.0;
                Agent::new(&params, config)
            })
            .collect();
        (env, agents)
    }

    /// Issue 28: the rays of a tick share one budget of shape tests. Under
    /// a budget smaller than the tick's rays cost, a tick casts only some
    /// (what it spends stays within the budget plus one ray), the others
    /// keep their previous readings and are counted, the next tick carries
    /// on where it stopped, and every reading cast equals the unbudgeted
    /// one; a budget above the cost casts every ray.
    #[test]
    fn the_ray_budget_cuts_a_ticks_ray_work_and_refreshes_every_ray_in_turn() {
        let (env, mut agents) = city(4000);
        let frame = LocalFrame::new(crate::env::geodesy::GeoPoint {
            lat_deg: 47.0,
            lon_deg: 8.0,
            alt_msl_m: 400.0,
        });
        let ranged: Vec<usize> = (0..agents.len()).collect();
        let full: Vec<Proximity> = ranged
            .iter()
            .map(|&i| proximity(&env, &frame, &agents, i, 0.0))
            .collect();
        assert!(full.iter().all(|p| p.ring_m.iter().any(Option::is_some)));
        // What the unbudgeted tick costs, ray by ray.
        let per_ray = ray_costs(&env, &frame, &agents, &ranged);
        let total: u64 = per_ray.iter().sum();
        let worst = *per_ray.iter().max().unwrap();
        assert_eq!(per_ray.len(), 6 * 72);
        assert!(total > 10 * worst, "{total} vs {worst}");

        // Everything fits: every ray cast, none skipped.
        let mut b = RayBudget::default();
        let got = budgeted(&env, &frame, &agents, &ranged, 0.0, &mut b, total + 1);
        assert_eq!(got, full);
        assert_eq!(b.skipped, 0);

        // A third of the cost: about a third of the rays per tick.
        let limit = total / 3;
        let mut b = RayBudget::default();
        let mut cast_so_far = 0usize;
        let mut ticks = 0;
        while cast_so_far < per_ray.len() {
            let before = b.clone();
            let got = budgeted(&env, &frame, &agents, &ranged, 0.0, &mut b, limit);
            let skipped = (b.skipped - before.skipped) as usize;
            assert!(skipped > 0, "a tick under a third of the cost skips rays");
            let n = per_ray.len() - skipped;
            // The rays cast are the n from the cursor on, round the fleet.
            let spent: u64 = (0..n)
                .map(|k| per_ray[(before.cursor + k) % per_ray.len()])
                .sum();
            assert!(
                spent >= limit && spent < limit + worst,
                "{spent} for {limit}"
            );
            assert_eq!(b.cursor, (before.cursor + n) % per_ray.len());
            // Each ray cast reads what the unbudgeted one reads; the others
            // what they read before (nothing yet: the agents' first
            // readings).
            let mut g = 0;
            for (v, p) in got.iter().enumerate() {
                let want = &full[v];
                for k in 0..72 {
                    let fresh = (g + per_ray.len() - before.cursor) % per_ray.len() < n;
                    let prev = agents[v].proximity().ring_m.get(k).copied().flatten();
                    assert_eq!(p.ring_m[k], if fresh { want.ring_m[k] } else { prev });
                    g += 1;
                }
            }
            for (v, p) in got.into_iter().enumerate() {
                agents[v].set_sensed(p, Vec::new());
            }
            cast_so_far += n;
            ticks += 1;
        }
        assert!((3..=5).contains(&ticks), "{ticks} ticks");
        // Round once: every sector holds the full reading.
        for (v, a) in agents.iter().enumerate() {
            assert_eq!(a.proximity().ring_m, full[v].ring_m);
        }
    }

    /// What each ray of the `ranged` agents costs unbudgeted, in shape
    /// tests, ring by ring.
    fn ray_costs(
        env: &Environment,
        frame: &LocalFrame,
        agents: &[Agent],
        ranged: &[usize],
    ) -> Vec<u64> {
        let mut per_ray = Vec::new();
        for &i in ranged {
            let sc = scene(env, frame, agents, i);
            let (o, max_m) = (
                agents[i].pos_ned_m(),
                agents[i].config().sensors.max_range_m,
            );
            for (_, d) in rays(&agents[i]) {
                let mut c = 0;
                cast(&sc, &o, &d, max_m, &mut c);
                per_ray.push(c);
            }
        }
        per_ray
    }

    /// Issue 28: the issue's city (20 000 vertices a building) costs more
    /// than the documented budget in one tick of all six rings, and the
    /// budget cuts that tick's rays.
    #[test]
    fn the_issues_city_costs_more_than_the_ray_budget_in_one_tick() {
        let frame = LocalFrame::new(crate::env::geodesy::GeoPoint {
            lat_deg: 47.0,
            lon_deg: 8.0,
            alt_msl_m: 400.0,
        });
        let (env, agents) = city(20_000);
        let ranged: Vec<usize> = (0..agents.len()).collect();
        let cost: u64 = ray_costs(&env, &frame, &agents, &ranged).iter().sum();
        assert!(cost > RAY_BUDGET_PER_TICK, "{cost}");
        let mut b = RayBudget::default();
        let _ = budgeted(
            &env,
            &frame,
            &agents,
            &ranged,
            0.0,
            &mut b,
            RAY_BUDGET_PER_TICK,
        );
        assert!(b.skipped > 0 && b.skipped < 6 * 72, "{}", b.skipped);
    }

    /// The budget is deterministic: two worlds of the issue's city stepped
    /// alike skip the same rays and read the same, and a world without the
    /// obstacles skips none.
    #[test]
    fn the_ray_budget_skips_the_same_rays_in_every_run() {
        let home = crate::env::geodesy::GeoPoint {
            lat_deg: 47.0,
            lon_deg: 8.0,
            alt_msl_m: 400.0,
        };
        let run = |obstacles: bool| {
            let (env, agents) = city(20_000);
            let env = if obstacles {
                env
            } else {
                Environment::default()
            };
            let mut w = crate::world::World::new(home, 250.0, agents).with_geometry(env);
            for _ in 0..50 {
                w.step();
            }
            let readings: Vec<Proximity> = w.agents.iter().map(|a| a.proximity().clone()).collect();
            (w.rays_skipped(), readings)
        };
        let (a, b) = (run(true), run(true));
        assert!(a.0 > 0, "the city spends the budget");
        assert_eq!(a, b);
        let (skipped, readings) = run(false);
        assert_eq!(skipped, 0);
        assert!(readings.iter().all(|p| p.ring_m.len() == 72));
    }

    #[test]
    fn a_ray_meets_a_sphere_in_front_only() {
        let (o, d) = (Vector3::zeros(), Vector3::x());
        let c = Vector3::new(10.0, 0.0, 0.0);
        let t = sphere_ray(&o, &d, &c, 1.0, 40.0).unwrap();
        assert!((t - 9.0).abs() < 1e-12);
        assert_eq!(sphere_ray(&o, &(-d), &c, 1.0, 40.0), None);
        assert_eq!(sphere_ray(&o, &d, &c, 1.0, 5.0), None);
        assert_eq!(sphere_ray(&c, &d, &c, 1.0, 5.0), Some(0.0));
    }
}
