//! Autopilot of ground and surface vehicles: waypoint guidance by pure
//! pursuit (a look-ahead point on the current leg) with an acceptance radius
//! and corner slow-down, station keeping, then speed and yaw-rate loops
//! (the kind-specific inner loops live in `vehicle::rover` / `vehicle::boat`).

use serde::Deserialize;

use crate::math::{Real, Vector3, wrap_pi};

/// Guidance and loop gains (the `[control]` table of a rover or boat params
/// file). Every field has a default.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundGains {
    /// Controller rate, Hz (typical 50).
    pub rate_hz: Real,
    /// Cruise speed, m/s (typical 2–5; DO_CHANGE_SPEED overrides).
    pub cruise_speed_mps: Real,
    /// Largest speed command, m/s.
    pub speed_max_mps: Real,
    /// Deceleration used to plan stops and corners, m/s².
    pub decel_plan_mps2: Real,
    /// Speed loop P, (m/s²)/(m/s) (typical 20 rover, 1 boat).
    pub speed_p: Real,
    /// Speed loop I, (m/s²)/m.
    pub speed_i: Real,
    /// Heading error → yaw rate, (rad/s)/rad, at low speed (typical 2).
    pub heading_p: Real,
    /// Largest yaw-rate command, deg/s.
    pub yaw_rate_max_degps: Real,
    /// Yaw-rate loop P, (rad/s²)/(rad/s).
    pub yaw_rate_p: Real,
    /// Yaw-rate loop I, (rad/s²)/rad.
    pub yaw_rate_i: Real,
    /// Pure-pursuit look-ahead distance, minimum, m.
    pub lookahead_m: Real,
    /// Pure-pursuit look-ahead time (distance = max(lookahead_m, time·speed)), s.
    pub lookahead_time_s: Real,
    /// A waypoint counts as reached within this distance, m.
    pub accept_radius_m: Real,
    /// Allowed deviation from a corner when turning onto the next leg, m
    /// (sets the corner speed).
    pub corner_error_m: Real,
    /// Station keeping: position error → water-relative speed, 1/s.
    pub station_p: Real,
    /// Station keeping: integral of position error → speed, 1/s² (learns the
    /// current).
    pub station_i: Real,
}

impl Default for GroundGains {
    fn default() -> Self {
        Self {
            rate_hz: 50.0,
            cruise_speed_mps: 3.0,
            speed_max_mps: 10.0,
            decel_plan_mps2: 2.0,
            speed_p: 10.0,
            speed_i: 1.0,
            heading_p: 2.0,
            yaw_rate_max_degps: 90.0,
            yaw_rate_p: 5.0,
            yaw_rate_i: 1.0,
            lookahead_m: 2.0,
            lookahead_time_s: 1.0,
            accept_radius_m: 1.0,
            corner_error_m: 0.5,
            station_p: 0.3,
            station_i: 0.02,
        }
    }
}

/// What the vehicle should do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GroundTarget {
    /// Stop (rover brakes; boat cuts thrust).
    Stop,
    /// Keep station at a point against the current (boat), or stop there
    /// (rover).
    Station {
        /// Point, NED m.
        pos_ned_m: Vector3,
    },
    /// Follow the leg `from` → `to`.
    Leg {
        /// Start of the leg, NED m.
        from: Vector3,
        /// End of the leg, NED m.
        to: Vector3,
        /// The next waypoint after `to` (None: stop at `to`).
        next: Option<Vector3>,
        /// Cruise speed, m/s.
        speed_mps: Real,
    },
    /// Track a velocity over ground, NED m/s.
    Velocity {
        /// Velocity, NED m/s.
        vel_ned_mps: Vector3,
    },
}

/// Speed and yaw-rate demand of the guidance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Demand {
    /// Forward speed, m/s.
    pub speed_mps: Real,
    /// Yaw rate, rad/s.
    pub yaw_rate_radps: Real,
}

/// What the guidance measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarMeas {
    /// Position, NED m.
    pub pos_ned_m: Vector3,
    /// Velocity over ground, NED m/s.
    pub vel_ned_mps: Vector3,
    /// Heading, rad.
    pub yaw_rad: Real,
}

impl PlanarMeas {
    /// Course over ground (the velocity's direction) above 0.5 m/s, the
    /// heading below, rad. Steering the course rather than the heading makes
    /// pure pursuit compensate a current or a side slip, as L1 does.
    pub fn course_rad(&self) -> Real {
        let v = self.vel_ned_mps.xy();
        if v.norm() > 0.5 {
            v.y.atan2(v.x)
        } else {
            self.yaw_rad
        }
    }
}

/// The guidance: pure pursuit along legs, station keeping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guidance {
    /// Gains.
    pub gains: GroundGains,
    /// Yaw rate reachable at cruise (for corner speeds), rad/s.
    pub yaw_rate_cap_radps: Real,
    /// Smallest turn radius of the vehicle, m.
    pub min_turn_radius_m: Real,
    /// Whether the vehicle can turn on the spot (skid-steer, boat).
    pub turns_in_place: bool,
    station_integral: Vector3,
}

/// Signed cross-track distance of `p` from the line `a` → `b` (positive to
/// the right), m, and the along-track position, m.
pub fn cross_track(a: &Vector3, b: &Vector3, p: &Vector3) -> (Real, Real) {
    let d = (b - a).xy();
    let len = d.norm();
    if len < 1e-9 {
        return ((p - a).xy().norm(), 0.0);
    }
    let t = d / len;
    let r = (p - a).xy();
    (t.x * r.y - t.y * r.x, t.dot(&r))
}

/// Distance from `p` to the segment `a`–`b` (horizontal), m.
pub fn distance_to_segment(a: &Vector3, b: &Vector3, p: &Vector3) -> Real {
    let d = (b - a).xy();
    let l2 = d.norm_squared();
    let r = (p - a).xy();
    let t = if l2 > 0.0 {
        (r.dot(&d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (r - d * t).norm()
}

impl Guidance {
    /// Guidance with these gains for a vehicle with the given turn figures.
    pub fn new(
        gains: GroundGains,
        yaw_rate_cap_radps: Real,
        min_turn_radius_m: Real,
        turns_in_place: bool,
    ) -> Self {
        Self {
            gains,
            yaw_rate_cap_radps,
            min_turn_radius_m,
            turns_in_place,
            station_integral: Vector3::zeros(),
        }
    }

    /// Clears the station-keeping integrator.
    pub fn reset(&mut self) {
        self.station_integral = Vector3::zeros();
    }

    fn yaw_rate_max(&self) -> Real {
        self.gains
            .yaw_rate_max_degps
            .to_radians()
            .min(self.yaw_rate_cap_radps)
    }

    /// Yaw-rate demand to turn towards `heading_rad` at `speed_mps`: pure
    /// pursuit curvature 2 sin η / L_d at speed, a proportional heading loop
    /// at low speed.
    fn steer_to(&self, m: &PlanarMeas, heading_rad: Real, speed_mps: Real, ld: Real) -> Real {
        let eta = wrap_pi(heading_rad - m.course_rad());
        let k = self.gains.heading_p.max(2.0 * speed_mps.abs() / ld);
        let r = if eta.abs() < std::f64::consts::FRAC_PI_2 {
            k * eta.sin()
        } else {
            k * eta.signum()
        };
        r.clamp(-self.yaw_rate_max(), self.yaw_rate_max())
    }

    /// Slows for a heading error: the speed factor cos η, never below what an
    /// Ackermann vehicle needs to keep turning.
    fn heading_factor(&self, m: &PlanarMeas, heading_rad: Real) -> Real {
        let c = wrap_pi(heading_rad - m.yaw_rad).cos();
        if self.turns_in_place {
            c.max(0.0)
        } else {
            c.max(0.3)
        }
    }

    /// The speed allowed at a corner of turn angle θ so that the arc stays
    /// within `corner_error_m` of the corner, m/s.
    fn corner_speed(&self, from: &Vector3, to: &Vector3, next: &Vector3) -> Real {
        let a = (to - from).xy();
        let b = (next - to).xy();
        if a.norm() < 1e-6 || b.norm() < 1e-6 {
            return 0.0;
        }
        let theta = wrap_pi(b.y.atan2(b.x) - a.y.atan2(a.x)).abs();
        let excess = 1.0 / (0.5 * theta).cos().max(1e-3) - 1.0;
        if excess < 1e-6 {
            return Real::INFINITY;
        }
        let radius = self.gains.corner_error_m / excess;
        if radius < self.min_turn_radius_m {
            return 0.3;
        }
        self.yaw_rate_max() * 0.7 * radius
    }

    /// One guidance update. A target so far away that the geometry
    /// overflows gives a zero demand (stop), never a NaN.
    pub fn update(&mut self, m: &PlanarMeas, target: &GroundTarget, dt_s: Real) -> Demand {
        let d = self.update_raw(m, target, dt_s);
        if d.speed_mps.is_finite() && d.yaw_rate_radps.is_finite() {
            d
        } else {
            self.reset();
            Demand::default()
        }
    }

    fn update_raw(&mut self, m: &PlanarMeas, target: &GroundTarget, dt_s: Real) -> Demand {
        match *target {
            GroundTarget::Stop => {
                self.reset();
                Demand::default()
            }
            GroundTarget::Velocity { vel_ned_mps } => self.velocity(m, &vel_ned_mps),
            GroundTarget::Station { pos_ned_m } => self.station(m, &pos_ned_m, dt_s),
            GroundTarget::Leg {
                from,
                to,
                next,
                speed_mps,
            } => self.leg(m, &from, &to, next.as_ref(), speed_mps),
        }
    }

    /// A velocity target: its horizontal course at its speed (capped).
    #[inline]
    fn velocity(&mut self, m: &PlanarMeas, vel_ned_mps: &Vector3) -> Demand {
        let g = self.gains;
        self.reset();
        let v = vel_ned_mps.xy();
        let speed = v.norm().min(g.speed_max_mps);
        if speed < 0.05 {
            return Demand::default();
        }
        let hdg = v.y.atan2(v.x);
        let ld = g.lookahead_m.max(g.lookahead_time_s * speed);
        Demand {
            speed_mps: speed * self.heading_factor(m, hdg),
            yaw_rate_radps: self.steer_to(m, hdg, speed, ld),
        }
    }

    /// Station keeping: a PI on the horizontal position error (the integral
    /// bounded), at most the cruise speed.
    #[inline]
    fn station(&mut self, m: &PlanarMeas, pos_ned_m: &Vector3, dt_s: Real) -> Demand {
        let g = self.gains;
        let e = (pos_ned_m - m.pos_ned_m).xy();
        let e3 = Vector3::new(e.x, e.y, 0.0);
        self.station_integral += e3 * dt_s;
        let cap = 1.0 / g.station_i.max(1e-6);
        let n = self.station_integral.norm();
        if n > cap {
            self.station_integral *= cap / n;
        }
        let w = e3 * g.station_p + self.station_integral * g.station_i;
        let speed = w.norm().min(g.cruise_speed_mps);
        if speed < 0.05 {
            return Demand::default();
        }
        let hdg = w.y.atan2(w.x);
        Demand {
            speed_mps: speed * self.heading_factor(m, hdg),
            yaw_rate_radps: self.steer_to(m, hdg, speed, g.lookahead_m),
        }
    }

    /// A leg from `from` to `to`: pure pursuit of a look-ahead point on
    /// it, at the speed that can stop (or turn onto the `next` leg) at its
    /// end and stay within the yaw-rate limit.
    #[inline]
    fn leg(
        &mut self,
        m: &PlanarMeas,
        from: &Vector3,
        to: &Vector3,
        next: Option<&Vector3>,
        speed_mps: Real,
    ) -> Demand {
        let g = self.gains;
        self.reset();
        let speed_cmd = speed_mps.min(g.speed_max_mps);
        let ground_speed = m.vel_ned_mps.xy().norm();
        let ld = g.lookahead_m.max(g.lookahead_time_s * ground_speed);
        let dist = (to - m.pos_ned_m).xy().norm();
        let hdg = Self::pursuit_heading(m, from, to, dist, ld);
        let v_end = match next {
            Some(n) => self.corner_speed(from, to, n),
            None => 0.0,
        };
        let remaining = (dist
            - if next.is_some() {
                g.accept_radius_m
            } else {
                0.0
            })
        .max(0.0);
        let v_plan = (v_end * v_end + 2.0 * g.decel_plan_mps2 * remaining).sqrt();
        // Pure pursuit asks for curvature 2 sin η / L_d: at most
        // r_max L_d / (2 |sin η|) keeps it within the yaw-rate limit.
        let sin_eta = wrap_pi(hdg - m.course_rad()).sin().abs();
        let v_turn = self.yaw_rate_max() * ld / (2.0 * sin_eta).max(1e-6);
        let speed = speed_cmd.min(v_plan).min(v_turn.max(0.3)) * self.heading_factor(m, hdg);
        Demand {
            speed_mps: speed,
            yaw_rate_radps: self.steer_to(m, hdg, ground_speed.max(speed), ld),
        }
    }

    /// The heading to the look-ahead point `ld` ahead on the leg from
    /// `from` to `to` (`dist` from the vehicle), or to `to` itself when
    /// it is nearer than that.
    #[inline]
    fn pursuit_heading(m: &PlanarMeas, from: &Vector3, to: &Vector3, dist: Real, ld: Real) -> Real {
        let (xt, along) = cross_track(from, to, &m.pos_ned_m);
        let leg = (to - from).xy();
        let len = leg.norm();
        let aim = if len < 1e-6 || dist < ld {
            to.xy()
        } else {
            let t = leg / len;
            let ahead = (xt.abs().min(ld).powi(2) - ld * ld).abs().sqrt();
            let s = (along + ahead).min(len);
            from.xy() + t * s
        };
        let d = aim - m.pos_ned_m.xy();
        d.y.atan2(d.x)
    }
}

/// A closed list of waypoints followed leg by leg (switching at the
/// acceptance radius), for missions and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// The waypoints, NED m.
    pub waypoints: Vec<Vector3>,
    /// Index of the waypoint being approached.
    pub index: usize,
    /// Start over after the last waypoint.
    pub looped: bool,
    /// Where the first leg starts, NED m.
    pub start_ned_m: Vector3,
}

impl Route {
    /// A route from `start_ned_m` through `waypoints`.
    pub fn new(start_ned_m: Vector3, waypoints: Vec<Vector3>, looped: bool) -> Self {
        Self {
            waypoints,
            index: 0,
            looped,
            start_ned_m,
        }
    }

    /// True once the last waypoint was reached (never for a looped route).
    pub fn done(&self) -> bool {
        self.index >= self.waypoints.len()
    }

    /// The target at `pos`, advancing past reached waypoints.
    pub fn target(
        &mut self,
        pos: &Vector3,
        speed_mps: Real,
        accept_radius_m: Real,
    ) -> GroundTarget {
        let n = self.waypoints.len();
        if n == 0 {
            return GroundTarget::Stop;
        }
        loop {
            if self.index >= n {
                return GroundTarget::Station {
                    pos_ned_m: self.waypoints[n - 1],
                };
            }
            let to = self.waypoints[self.index];
            let is_last = self.index + 1 >= n && !self.looped;
            if (to - pos).xy().norm() < accept_radius_m {
                self.index += 1;
                if self.looped && self.index >= n {
                    self.index = 0;
                }
                continue;
            }
            let from = if self.index == 0 {
                if self.looped && self.start_ned_m == self.waypoints[n - 1] {
                    self.waypoints[n - 1]
                } else {
                    self.start_ned_m
                }
            } else {
                self.waypoints[self.index - 1]
            };
            let next = if is_last {
                None
            } else {
                Some(self.waypoints[(self.index + 1) % n])
            };
            return GroundTarget::Leg {
                from,
                to,
                next,
                speed_mps,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_track_sign_and_distance() {
        let a = Vector3::zeros();
        let b = Vector3::new(10.0, 0.0, 0.0);
        let (xt, along) = cross_track(&a, &b, &Vector3::new(3.0, 2.0, 0.0));
        assert!((xt - 2.0).abs() < 1e-12 && (along - 3.0).abs() < 1e-12);
        assert!((distance_to_segment(&a, &b, &Vector3::new(12.0, 0.0, 0.0)) - 2.0).abs() < 1e-12);
    }
}
