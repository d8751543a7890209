//! What the vehicles sense, computed after a tick at each vehicle's sensor
//! rate: rays of the rangefinders and the proximity ring against the
//! obstacles, the ground and the other vehicles, and the fleet traffic
//! within range. Serial and computed from the state after the tick, so the
//! result does not depend on threads.

use crate::env::Environment;
use crate::env::geodesy::LocalFrame;
use crate::math::{Real, Vector3};
use crate::vehicle::{Agent, Proximity, SENSOR_MIN_RANGE_M, SensorConfig, Traffic};

/// Horizontal speed above which traffic reports its course over ground
/// rather than its heading, m/s.
const COURSE_MIN_SPEED_MPS: Real = 0.5;

/// Bisection steps refining a terrain crossing (2⁻²⁰ of a march step).
const BISECT_STEPS: usize = 20;

/// The ticks between sensor updates at `rate_hz` with a step of `dt_s`
/// (at least 1).
pub(super) fn every_ticks(dt_s: Real, rate_hz: Real) -> u64 {
    ((1.0 / (dt_s * rate_hz)).round() as u64).max(1)
}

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
fn cast(s: &Scene<'_>, o: &Vector3, d: &Vector3, max_m: Real) -> Option<Real> {
    let (env, frame, agents, near) = (s.env, s.frame, s.agents, &s.near);
    let a = &agents[s.i];
    let mut best = env.obstacles.ray_cast(o, d, max_m);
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

/// The range readings of agent `i` at `time_s`.
pub(super) fn proximity(
    env: &Environment,
    frame: &LocalFrame,
    agents: &[Agent],
    i: usize,
    time_s: Real,
) -> Proximity {
    let a = &agents[i];
    let cfg: SensorConfig = a.config().sensors;
    let max_m = cfg.max_range_m;
    let o = a.pos_ned_m();
    // Only vehicles a ray could reach: a cheap distance check.
    let near: Vec<usize> = (0..agents.len())
        .filter(|&j| {
            j != i && {
                let b = &agents[j];
                (b.pos_ned_m() - o).norm() <= max_m + b.collision_radius_m()
            }
        })
        .collect();
    let scene = Scene {
        env,
        frame,
        agents,
        i,
        near,
    };
    let ray = |d: &Vector3| cast(&scene, &o, d, max_m);
    let down_m = cfg
        .rangefinder_down
        .then(|| ray(&Vector3::new(0.0, 0.0, 1.0)))
        .flatten();
    let forward_m = cfg
        .rangefinder_forward
        .then(|| ray(&(a.attitude() * Vector3::x())))
        .flatten();
    let yaw = a.attitude().euler_angles().2;
    let inc = cfg.ring_increment_rad();
    let ring_m = (0..cfg.ring_sectors)
        .map(|k| {
            let psi = yaw + Real::from(k) * inc;
            ray(&Vector3::new(psi.cos(), psi.sin(), 0.0))
        })
        .collect();
    Proximity {
        time_s,
        down_m,
        forward_m,
        ring_m,
    }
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
pub(super) fn update(
    env: &Environment,
    frame: &LocalFrame,
    agents: &mut [Agent],
    dt_s: Real,
    tick: u64,
) {
    let time_s = tick as Real * dt_s;
    let due: Vec<usize> = (0..agents.len())
        .filter(|&i| {
            let s = &agents[i].config().sensors;
            s.any() && tick.is_multiple_of(every_ticks(dt_s, s.rate_hz))
        })
        .collect();
    if due.is_empty() {
        return;
    }
    let sensed: Vec<(Proximity, Vec<Traffic>)> = due
        .iter()
        .map(|&i| {
            let s = agents[i].config().sensors;
            let p = if s.has_range_sensors() {
                proximity(env, frame, agents, i, time_s)
            } else {
                Proximity {
                    time_s,
                    ..Proximity::default()
                }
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
