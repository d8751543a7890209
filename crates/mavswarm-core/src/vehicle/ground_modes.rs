//! The mode logic that ground and surface vehicles (rover, boat) share:
//! how the flavor-neutral mode becomes a guidance target.

use crate::control::ground::{GroundGains, GroundTarget, Route};
use crate::math::Vector3;
use crate::vehicle::FlightMode;
use crate::vehicle::agent::Core;

/// Where a ground or surface vehicle is going: the goal of the current
/// position target and where its leg started.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegMemory {
    /// The current goal, NED m (None: no position goal).
    pub goal: Option<Vector3>,
    /// Where the leg to the goal started, NED m.
    pub origin: Vector3,
    /// The goal was reached (then the vehicle stops or keeps station).
    pub arrived: bool,
}

/// The guidance target of a ground or surface vehicle in the current mode.
/// `station` says what holding means: keep station (boat) or stop (rover).
pub(crate) fn mode_target(
    core: &Core,
    pos: Vector3,
    leg: &mut LegMemory,
    route: &mut Option<Route>,
    gains: &GroundGains,
    station: bool,
) -> GroundTarget {
    if !core.armed {
        leg.goal = None;
        return GroundTarget::Stop;
    }
    let nav = core.nav;
    let speed = nav.cruise_speed_mps.unwrap_or(gains.cruise_speed_mps);
    let goal = match core.mode {
        FlightMode::Guided => {
            let sp = nav.setpoint;
            if sp.vel_ned_mps[0].is_some() || sp.vel_ned_mps[1].is_some() {
                leg.goal = None;
                return GroundTarget::Velocity {
                    vel_ned_mps: Vector3::new(
                        sp.vel_ned_mps[0].unwrap_or(0.0),
                        sp.vel_ned_mps[1].unwrap_or(0.0),
                        0.0,
                    ),
                };
            }
            match (sp.pos_ned_m[0], sp.pos_ned_m[1]) {
                (Some(n), Some(e)) => Some(Vector3::new(n, e, pos.z)),
                _ => None,
            }
        }
        // MANUAL and ACRO: speed from the pitch stick (up to the cruise
        // speed), steering from the yaw stick (a course up to 45° off the
        // heading held at mode entry: a simplification); centred, stop.
        FlightMode::Manual | FlightMode::Stabilized => {
            leg.goal = None;
            let st = core.sticks();
            let fwd = crate::vehicle::Sticks::shaped(st.pitch);
            if fwd == 0.0 {
                return GroundTarget::Stop;
            }
            let steer = crate::vehicle::Sticks::shaped(st.yaw) * std::f64::consts::FRAC_PI_4;
            let dir = nav.hold_yaw_rad + steer;
            let v = fwd * speed;
            return GroundTarget::Velocity {
                vel_ned_mps: Vector3::new(v * dir.cos(), v * dir.sin(), 0.0),
            };
        }
        FlightMode::ReturnToLaunch => Some(Vector3::new(nav.home_ned_m.x, nav.home_ned_m.y, pos.z)),
        // A route set in code wins; otherwise the mission executor steers
        // through the hold position, as in Hold.
        FlightMode::Mission if route.is_some() => {
            let r = route.as_mut().expect("checked");
            leg.goal = None;
            return match r.target(&pos, speed, gains.accept_radius_m) {
                // The route is done: a rover stops, a boat keeps station.
                GroundTarget::Station { .. } if !station => GroundTarget::Stop,
                t => t,
            };
        }
        _ => Some(Vector3::new(
            nav.hold_pos_ned_m.x,
            nav.hold_pos_ned_m.y,
            pos.z,
        )),
    };
    let Some(goal) = goal else {
        leg.goal = None;
        return GroundTarget::Stop;
    };
    if leg.goal.is_none_or(|g| (g - goal).xy().norm() > 1e-6) {
        leg.goal = Some(goal);
        leg.origin = pos;
        leg.arrived = (goal - pos).xy().norm() < gains.accept_radius_m;
    }
    if !leg.arrived && (goal - pos).xy().norm() < gains.accept_radius_m {
        leg.arrived = true;
    }
    if leg.arrived {
        if station {
            GroundTarget::Station { pos_ned_m: goal }
        } else {
            GroundTarget::Stop
        }
    } else {
        GroundTarget::Leg {
            from: leg.origin,
            to: goal,
            next: None,
            speed_mps: speed,
        }
    }
}
