//! What the vehicle is steering to in its current mode, for the recorder
//! and other observers: computed on request from the navigation state (the
//! step never calls it).

use super::Agent;
use crate::math::{Real, Vector3};
use crate::vehicle::FlightMode;

/// The reference an agent tracks now: a point, possibly the end of a leg
/// or the centre of a circle, with how the tracking error is measured
/// ([`ActiveTarget::error_m`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveTarget {
    /// The point: the active mission item, the guided setpoint, the hold
    /// point, the takeoff point, the return point, the touchdown point, an
    /// orbit's or a loiter's centre, the follow point. NED m.
    pub pos_ned_m: Vector3,
    /// Where the leg to the point began, while one is flown (a mission
    /// item's approach, the return leg of RTL), NED m.
    pub leg_from_ned_m: Option<Vector3>,
    /// The mission item (sequence number) the point belongs to, in
    /// mission mode.
    pub mission_seq: Option<u16>,
    /// The radius of the circle flown round the point (an orbit, a
    /// plane's loiter), m: the error is the distance from the circle.
    pub radius_m: Option<Real>,
    /// Only the horizontal distance counts: landing (the descent is the
    /// manoeuvre, not an error) and ground and surface vehicles.
    pub horizontal_only: bool,
    /// Only the vertical distance counts (altitude hold).
    pub vertical_only: bool,
}

impl ActiveTarget {
    fn point(pos_ned_m: Vector3) -> Self {
        Self {
            pos_ned_m,
            leg_from_ned_m: None,
            mission_seq: None,
            radius_m: None,
            horizontal_only: false,
            vertical_only: false,
        }
    }

    fn delta(&self, pos: Vector3) -> Vector3 {
        let mut d = pos - self.pos_ned_m;
        if self.horizontal_only {
            d.z = 0.0;
        }
        if self.vertical_only {
            d.x = 0.0;
            d.y = 0.0;
        }
        d
    }

    /// Distance from `pos` to the point, m (horizontal or vertical only
    /// when so marked).
    pub fn distance_m(&self, pos: Vector3) -> Real {
        self.delta(pos).norm()
    }

    /// Cross-track and along-track distances of `pos` to the leg, m: the
    /// distance from the leg's line, and how far along the leg from its
    /// start the foot of that perpendicular is (negative before the
    /// start, beyond the leg's length past the point). None without a leg
    /// or for a leg shorter than 1 cm.
    pub fn leg_track_m(&self, pos: Vector3) -> Option<(Real, Real)> {
        let from = self.leg_from_ned_m?;
        let mut leg = self.pos_ned_m - from;
        let mut rel = pos - from;
        if self.horizontal_only {
            leg.z = 0.0;
            rel.z = 0.0;
        }
        let len = leg.norm();
        if len < 0.01 {
            return None;
        }
        let u = leg / len;
        let along = rel.dot(&u);
        let cross = (rel - u * along).norm();
        Some((cross, along))
    }

    /// The tracking error of `pos`, m: on a leg, the distance to the leg
    /// (to its nearer end outside it); on a circle, the distance from the
    /// circle; otherwise the distance to the point.
    pub fn error_m(&self, pos: Vector3) -> Real {
        if let Some(r) = self.radius_m {
            let d = self.delta(pos);
            let radial = d.xy().norm() - r;
            return (radial * radial + d.z * d.z).sqrt();
        }
        if let (Some(from), Some((cross, along))) = (self.leg_from_ned_m, self.leg_track_m(pos)) {
            let len = {
                let mut l = self.pos_ned_m - from;
                if self.horizontal_only {
                    l.z = 0.0;
                }
                l.norm()
            };
            return if along < 0.0 {
                let mut d = pos - from;
                if self.horizontal_only {
                    d.z = 0.0;
                }
                d.norm()
            } else if along > len {
                self.distance_m(pos)
            } else {
                cross
            };
        }
        self.distance_m(pos)
    }
}

impl Agent {
    /// What the agent steers to in its current mode, or None when it has
    /// no position reference (disarmed, manual and stabilized modes, a
    /// velocity or attitude setpoint, a mission with nothing to fly).
    /// Computed on request (for the recorder and the live view), never in
    /// the step.
    pub fn active_target(&self) -> Option<ActiveTarget> {
        if !self.core.armed {
            return None;
        }
        let kind = self.kind();
        let nav = &self.core.nav;
        let sh = Shapes {
            ground: !kind.is_aircraft(),
            plane: kind.circles_to_hold(),
            loiter_r: self.fixed_wing().map(|f| f.ctrl.gains.loiter_radius_m),
            ground_down_m: self.core.ground_down_m(),
        };
        let taking_off = self.core.mode == FlightMode::Takeoff
            || (self.core.mode == FlightMode::Mission && nav.mission_takeoff);
        if taking_off {
            return self.takeoff_target(&sh);
        }
        // An aircraft on the ground, not taking off, tracks nothing.
        if self.core.landed && kind.is_aircraft() {
            return None;
        }
        let t = match self.core.mode {
            FlightMode::Manual | FlightMode::Stabilized => return None,
            FlightMode::AltHold if !sh.plane => {
                let pos = self.pos_ned_m();
                ActiveTarget {
                    vertical_only: true,
                    ..ActiveTarget::point(Vector3::new(pos.x, pos.y, nav.hold_pos_ned_m.z))
                }
            }
            FlightMode::AltHold => return None,
            FlightMode::Takeoff => return None,
            FlightMode::Guided => return self.guided_target(&sh),
            FlightMode::Mission => self.mission_target(&sh),
            FlightMode::Land if sh.plane => sh.touchdown(nav.home_ned_m.x, nav.home_ned_m.y),
            FlightMode::Land => sh.touchdown(nav.hold_pos_ned_m.x, nav.hold_pos_ned_m.y),
            FlightMode::ReturnToLaunch => self.rtl_target(&sh),
            FlightMode::Orbit => self.orbit_target(&sh),
            FlightMode::Hold | FlightMode::PosHold | FlightMode::Follow => {
                sh.hold(nav.hold_pos_ned_m)
            }
        };
        Some(t)
    }

    /// Taking off: a plane's runway centre line, another aircraft's climb
    /// to the takeoff point; in a mission, with the item's number.
    fn takeoff_target(&self, sh: &Shapes) -> Option<ActiveTarget> {
        let nav = &self.core.nav;
        let mut t = if sh.plane {
            // A plane's takeoff: the runway's centre line (1 km of it) at
            // the takeoff altitude, counted horizontally.
            let f = self.fixed_wing()?;
            let from = f.runway_start_ned_m();
            let (s, c) = f.runway_yaw_rad.sin_cos();
            let z = nav.takeoff_target_ned_m.z;
            ActiveTarget {
                leg_from_ned_m: Some(Vector3::new(from.x, from.y, z)),
                horizontal_only: true,
                ..ActiveTarget::point(Vector3::new(from.x + 1000.0 * c, from.y + 1000.0 * s, z))
            }
        } else {
            sh.climb(nav.takeoff_target_ned_m)
        };
        if self.core.mode == FlightMode::Mission {
            t.mission_seq = Some(self.mission.current());
        }
        Some(t)
    }

    /// Guided: the position setpoint (held horizontally by a plane or a
    /// ground vehicle), nothing for a velocity or an aircraft's attitude
    /// setpoint, else the hold point.
    fn guided_target(&self, sh: &Shapes) -> Option<ActiveTarget> {
        let nav = &self.core.nav;
        if nav.attitude_target.is_some() && self.kind().is_aircraft() {
            return None;
        }
        let sp = nav.setpoint;
        let velocity = sp.vel_ned_mps.iter().any(Option::is_some);
        Some(match sp.pos_ned_m {
            [Some(x), Some(y), z] if sh.ground || sh.plane => {
                sh.hold(Vector3::new(x, y, z.unwrap_or(nav.hold_pos_ned_m.z)))
            }
            [Some(x), Some(y), Some(z)] => ActiveTarget::point(Vector3::new(x, y, z)),
            _ if velocity => return None,
            _ => sh.hold(nav.hold_pos_ned_m),
        })
    }

    /// Mission: the leg to the active item, with its number until the
    /// mission is complete; the hold point without a valid mission or a
    /// leg.
    fn mission_target(&self, sh: &Shapes) -> ActiveTarget {
        let nav = &self.core.nav;
        if !self.mission.is_valid() {
            return sh.hold(nav.hold_pos_ned_m);
        }
        let mut t = match self.mission.leg() {
            Some((from, to)) => ActiveTarget {
                leg_from_ned_m: Some(from),
                horizontal_only: sh.ground,
                ..ActiveTarget::point(to)
            },
            None => sh.hold(nav.hold_pos_ned_m),
        };
        if !self.mission.is_complete() {
            t.mission_seq = Some(self.mission.current());
        }
        t
    }

    /// Return to launch: home on the surface (ground vehicles), at the RTL
    /// altitude (planes), the mobile base's deck, or a multirotor's climb,
    /// return leg and touchdown by phase.
    fn rtl_target(&self, sh: &Shapes) -> ActiveTarget {
        let nav = &self.core.nav;
        let home = nav.home_ned_m;
        let rtl_z = (home.z - self.core.config.rtl_alt_m).min(nav.hold_pos_ned_m.z);
        if sh.ground {
            sh.hold(Vector3::new(home.x, home.y, self.pos_ned_m().z))
        } else if sh.plane {
            sh.hold(Vector3::new(home.x, home.y, rtl_z))
        } else if let (Some(_), Some(base)) = (nav.base_index, self.core.base) {
            ActiveTarget::point(base.deck_ned_m)
        } else {
            let above = Vector3::new(nav.hold_pos_ned_m.x, nav.hold_pos_ned_m.y, rtl_z);
            match nav.rtl_phase {
                0 => sh.climb(above),
                1 => ActiveTarget {
                    leg_from_ned_m: Some(above),
                    ..ActiveTarget::point(Vector3::new(home.x, home.y, rtl_z))
                },
                _ => sh.touchdown(home.x, home.y),
            }
        }
    }

    /// Orbit: an aircraft's circle (a plane's no tighter than half its
    /// loiter radius), else the hold point.
    fn orbit_target(&self, sh: &Shapes) -> ActiveTarget {
        let nav = &self.core.nav;
        match nav.orbit {
            Some(o) if self.kind().is_aircraft() => {
                let r = match sh.loiter_r {
                    Some(l) => o.radius_m.abs().max(l * 0.5),
                    None => o.radius_m.abs(),
                };
                ActiveTarget {
                    radius_m: Some(r),
                    ..ActiveTarget::point(o.centre_ned_m)
                }
            }
            _ => sh.hold(nav.hold_pos_ned_m),
        }
    }
}

/// How the agent's kind tracks a point, for [`Agent::active_target`].
struct Shapes {
    /// A ground or surface vehicle: tracks on the surface.
    ground: bool,
    /// A plane: circles to hold.
    plane: bool,
    /// The plane's loiter radius, m.
    loiter_r: Option<Real>,
    /// The ground below the vehicle, NED down, m.
    ground_down_m: Real,
}

impl Shapes {
    /// Holding a point: a plane circles it, a ground vehicle drives to it
    /// on the surface, a multirotor hovers at it.
    fn hold(&self, p: Vector3) -> ActiveTarget {
        let mut t = ActiveTarget::point(p);
        t.horizontal_only = self.ground;
        if self.plane {
            t.radius_m = self.loiter_r;
        }
        t
    }

    /// A touchdown at `(x, y)` on the ground, counted horizontally.
    fn touchdown(&self, x: Real, y: Real) -> ActiveTarget {
        ActiveTarget {
            horizontal_only: true,
            ..ActiveTarget::point(Vector3::new(x, y, self.ground_down_m))
        }
    }

    /// A climb to `p` straight up from the ground below it: the error is
    /// the horizontal drift (and any overshoot above `p`).
    fn climb(&self, p: Vector3) -> ActiveTarget {
        ActiveTarget {
            leg_from_ned_m: Some(Vector3::new(p.x, p.y, self.ground_down_m)),
            ..ActiveTarget::point(p)
        }
    }
}
