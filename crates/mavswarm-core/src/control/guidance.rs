//! Path following in the horizontal plane by vector fields (Beard & McLain,
//! ch. 10): a straight line and a circular orbit each give a commanded
//! course from the position, plus a feed-forward turn rate for the orbit.
//! Nothing here is aircraft-specific: a rover can steer to the same course.

use crate::math::{Real, wrap_pi};
use crate::model::lanes::elementary as lanes_fn;

/// A course command from a path follower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CourseCommand {
    /// Commanded course over ground, rad (from north, clockwise).
    pub course_rad: Real,
    /// Feed-forward turn rate of the path at the vehicle's groundspeed,
    /// rad/s (positive clockwise seen from above; zero on a line).
    pub turn_rate_ff_radps: Real,
    /// Signed cross-track error, m (positive right of the path, or outside
    /// the orbit).
    pub cross_track_m: Real,
}

/// Follows the straight line through `origin_ne_m` with course `dir_rad`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFollower {
    /// Largest approach angle to the line, rad (typical 1.2, below π/2).
    pub approach_max_rad: Real,
    /// Gain of the field, 1/m (typical 0.01 for 25 m/s).
    pub gain_per_m: Real,
}

impl LineFollower {
    /// The course to fly from `pos_ne_m` to converge on the line.
    pub fn command(
        &self,
        origin_ne_m: [Real; 2],
        dir_rad: Real,
        pos_ne_m: [Real; 2],
    ) -> CourseCommand {
        let (s, c) = dir_rad.sin_cos();
        let dn = pos_ne_m[0] - origin_ne_m[0];
        let de = pos_ne_m[1] - origin_ne_m[1];
        // Cross-track error, positive right of the path direction.
        let e = -s * dn + c * de;
        let course = dir_rad
            - self.approach_max_rad * 2.0 / std::f64::consts::PI
                * lanes_fn::atan(self.gain_per_m * e);
        CourseCommand {
            course_rad: wrap_pi(course),
            turn_rate_ff_radps: 0.0,
            cross_track_m: e,
        }
    }

    /// The line from `from_ne_m` to `to_ne_m`, with the distance left along
    /// it (m, negative past the end). Falls back to a direct course when the
    /// points coincide.
    pub fn segment(
        &self,
        from_ne_m: [Real; 2],
        to_ne_m: [Real; 2],
        pos_ne_m: [Real; 2],
    ) -> (CourseCommand, Real) {
        let dn = to_ne_m[0] - from_ne_m[0];
        let de = to_ne_m[1] - from_ne_m[1];
        let len = dn.hypot(de);
        if len < 1e-6 {
            let course = (to_ne_m[1] - pos_ne_m[1]).atan2(to_ne_m[0] - pos_ne_m[0]);
            return (
                CourseCommand {
                    course_rad: course,
                    turn_rate_ff_radps: 0.0,
                    cross_track_m: 0.0,
                },
                (to_ne_m[0] - pos_ne_m[0]).hypot(to_ne_m[1] - pos_ne_m[1]),
            );
        }
        let dir = de.atan2(dn);
        let along = ((pos_ne_m[0] - from_ne_m[0]) * dn + (pos_ne_m[1] - from_ne_m[1]) * de) / len;
        (self.command(from_ne_m, dir, pos_ne_m), len - along)
    }
}

/// Follows a circle around `centre_ne_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitFollower {
    /// Gain of the field (dimensionless, typical 2–4).
    pub gain: Real,
}

impl OrbitFollower {
    /// The course to fly from `pos_ne_m` at ground velocity `vel_ne_mps`
    /// to converge on the orbit of `radius_m` (`clockwise` seen from above).
    ///
    /// The field's course at distance `d` from the centre, at bearing `ψ`
    /// from it, is `χ = ψ + λ (π/2 + atan(k (d − R) / R))` (λ = ±1 for the
    /// direction). The feed-forward turn rate is the rate at which that
    /// course changes along the current velocity, its exact derivative:
    /// `ψ̇ = (d_n v_e − d_e v_n) / d²` and `ḋ = (d_n v_n + d_e v_e) / d`,
    /// so V/R on the circle, and the turn that the capture needs on the way
    /// in. At the centre itself (no bearing) it is 0.
    pub fn command(
        &self,
        centre_ne_m: [Real; 2],
        radius_m: Real,
        clockwise: bool,
        pos_ne_m: [Real; 2],
        vel_ne_mps: [Real; 2],
    ) -> CourseCommand {
        let lambda = if clockwise { 1.0 } else { -1.0 };
        let radius = radius_m.max(1.0);
        let dn = pos_ne_m[0] - centre_ne_m[0];
        let de = pos_ne_m[1] - centre_ne_m[1];
        let d2 = dn * dn + de * de;
        let d = d2.sqrt();
        let bearing = lanes_fn::atan2(de, dn);
        let e = d - radius;
        let x = self.gain * e / radius;
        let course = bearing + lambda * (std::f64::consts::FRAC_PI_2 + lanes_fn::atan(x));
        let [vn, ve] = vel_ne_mps;
        let turn_rate = if d > 1e-6 {
            let bearing_rate = (dn * ve - de * vn) / d2;
            let e_rate = (dn * vn + de * ve) / d;
            bearing_rate + lambda * self.gain / radius * e_rate / (1.0 + x * x)
        } else {
            0.0
        };
        CourseCommand {
            course_rad: wrap_pi(course),
            turn_rate_ff_radps: turn_rate,
            cross_track_m: e,
        }
    }
}

/// Where a vehicle flying a circle should be and how fast it should move
/// there: the point of the circle nearest to it and the tangential velocity
/// there (NED m and m/s, horizontal only), with the centripetal
/// acceleration feed-forward folded into the velocity as the lead a
/// velocity loop of time constant `lag_s` needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitPoint {
    /// The nearest point on the circle, [north, east], m.
    pub pos_ne_m: [Real; 2],
    /// The velocity to fly, [north, east], m/s.
    pub vel_ne_mps: [Real; 2],
    /// The bearing from the vehicle to the centre, rad.
    pub bearing_to_centre_rad: Real,
    /// The direction of travel, rad.
    pub course_rad: Real,
}

/// The [`OrbitPoint`] for a vehicle at `pos_ne_m` on the circle of
/// `centre_ne_m` and signed radius `radius_m` (positive clockwise seen from
/// above) flown at `speed_mps`.
pub fn orbit_point(
    centre_ne_m: [Real; 2],
    radius_m: Real,
    speed_mps: Real,
    pos_ne_m: [Real; 2],
    lag_s: Real,
) -> OrbitPoint {
    let (dn, de) = (pos_ne_m[0] - centre_ne_m[0], pos_ne_m[1] - centre_ne_m[1]);
    let r = radius_m.abs();
    // The bearing of the vehicle from the centre (north when on it).
    let theta = if dn.hypot(de) < 1e-6 {
        0.0
    } else {
        de.atan2(dn)
    };
    let dir = if radius_m >= 0.0 { 1.0 } else { -1.0 };
    let (s, c) = theta.sin_cos();
    let pos = [centre_ne_m[0] + r * c, centre_ne_m[1] + r * s];
    // Clockwise in NED: the bearing grows, the tangent is (-sin, cos).
    let t = [-s * dir, c * dir];
    let a = speed_mps * speed_mps / r.max(1e-6) * lag_s;
    let vel = [t[0] * speed_mps - c * a, t[1] * speed_mps - s * a];
    OrbitPoint {
        pos_ne_m: pos,
        vel_ne_mps: vel,
        bearing_to_centre_rad: wrap_pi(theta + std::f64::consts::PI),
        course_rad: t[1].atan2(t[0]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_field_points_back_to_the_line() {
        let f = LineFollower {
            approach_max_rad: 1.2,
            gain_per_m: 0.01,
        };
        // Path north; vehicle 100 m east (right): steer west of north.
        let c = f.command([0.0, 0.0], 0.0, [0.0, 100.0]);
        assert!(
            c.course_rad < -0.3 && c.course_rad > -1.2,
            "{}",
            c.course_rad
        );
        assert!((c.cross_track_m - 100.0).abs() < 1e-9);
        let on = f.command([0.0, 0.0], 0.0, [50.0, 0.0]);
        assert!(on.course_rad.abs() < 1e-12);
    }

    #[test]
    fn orbit_field_is_tangent_on_the_circle() {
        let f = OrbitFollower { gain: 3.0 };
        // North of the centre, clockwise: fly east.
        let c = f.command([0.0, 0.0], 100.0, true, [100.0, 0.0], [0.0, 25.0]);
        assert!((c.course_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        // On the circle the field turns at V/R.
        assert!(
            (c.turn_rate_ff_radps - 0.25).abs() < 0.01,
            "{}",
            c.turn_rate_ff_radps
        );
        // Far outside: head nearly towards the centre.
        let far = f.command([0.0, 0.0], 100.0, true, [1000.0, 0.0], [-25.0, 0.0]);
        assert!((wrap_pi(far.course_rad - std::f64::consts::PI)).abs() < 0.4);
    }

    /// The feed-forward turn rate is the derivative of the field's course
    /// along the velocity: a central difference of 0.1 ms agrees to a
    /// millionth everywhere off the centre, inside and outside the circle,
    /// either way round.
    #[test]
    fn orbit_turn_rate_is_the_fields_course_rate() {
        let f = OrbitFollower { gain: 3.0 };
        let (c, r) = ([40.0, -25.0], 120.0);
        for k in 0..200 {
            let a = Real::from(k) * 0.37;
            let dist = 5.0 + Real::from(k % 17) * 20.0;
            let p = [c[0] + dist * a.cos(), c[1] + dist * a.sin()];
            let v = [25.0 * (1.3 * a).cos(), 25.0 * (1.3 * a).sin()];
            for cw in [true, false] {
                let h = 1e-4;
                let at = |t: Real| f.command(c, r, cw, [p[0] + v[0] * t, p[1] + v[1] * t], v);
                let fd = wrap_pi(at(h).course_rad - at(-h).course_rad) / (2.0 * h);
                let ff = at(0.0).turn_rate_ff_radps;
                assert!(
                    (ff - fd).abs() < 1e-6 * (1.0 + ff.abs()),
                    "{k} {cw}: {ff} vs {fd}"
                );
            }
        }
        // At the centre: no bearing, no feed-forward.
        assert_eq!(f.command(c, r, true, c, [5.0, 0.0]).turn_rate_ff_radps, 0.0);
    }

    #[test]
    fn orbit_point_is_on_the_circle_and_tangent() {
        use std::f64::consts::FRAC_PI_2;
        // South of the centre, clockwise: travel west, face north.
        let o = orbit_point([10.0, 0.0], 10.0, 2.0, [0.0, 0.0], 0.0);
        assert!((o.pos_ne_m[0] - 0.0).abs() < 1e-9 && o.pos_ne_m[1].abs() < 1e-9);
        assert!((o.vel_ne_mps[0]).abs() < 1e-9 && (o.vel_ne_mps[1] + 2.0).abs() < 1e-9);
        assert!(o.bearing_to_centre_rad.abs() < 1e-9);
        assert!((o.course_rad + FRAC_PI_2).abs() < 1e-9, "west");
        // Counter-clockwise: travel east.
        let o = orbit_point([10.0, 0.0], -10.0, 2.0, [0.0, 0.0], 0.0);
        assert!((o.vel_ne_mps[1] - 2.0).abs() < 1e-9);
        assert!((o.course_rad - FRAC_PI_2).abs() < 1e-9);
        // Off the circle: the nearest point, at the radius.
        let o = orbit_point([0.0, 0.0], 5.0, 1.0, [0.0, 20.0], 0.0);
        assert!((o.pos_ne_m[1] - 5.0).abs() < 1e-9 && o.pos_ne_m[0].abs() < 1e-9);
        // The lead points inwards with v^2 / r per second of lag.
        let o = orbit_point([0.0, 0.0], 4.0, 2.0, [4.0, 0.0], 0.5);
        assert!((o.vel_ne_mps[0] + 0.5).abs() < 1e-9);
        assert!((o.vel_ne_mps[1] - 2.0).abs() < 1e-9);
        for k in 0..16 {
            let a = Real::from(k) * 0.4;
            let p = [3.0 + 7.0 * a.cos(), -2.0 + 7.0 * a.sin()];
            let o = orbit_point([3.0, -2.0], 7.0, 3.0, p, 0.0);
            let r = (o.pos_ne_m[0] - 3.0).hypot(o.pos_ne_m[1] + 2.0);
            assert!((r - 7.0).abs() < 1e-9);
            let radial = [p[0] - 3.0, p[1] + 2.0];
            let dot = radial[0] * o.vel_ne_mps[0] + radial[1] * o.vel_ne_mps[1];
            assert!(dot.abs() < 1e-9, "tangent");
            assert!((o.vel_ne_mps[0].hypot(o.vel_ne_mps[1]) - 3.0).abs() < 1e-9);
        }
    }
}
