//! Math aliases and small frame helpers shared by the whole core.
//!
//! Conventions: the world frame is NED (north, east, down) with its origin at
//! home on the ground; the body frame is FRD (forward, right, down). An
//! attitude quaternion rotates body vectors into NED (`v_ned = q * v_frd`).
//! Euler angles follow the aerospace Z-Y-X order of equation (4): yaw ψ about
//! down, then pitch θ about the new right axis, then roll φ about forward.

/// The scalar type of the core.
pub type Real = f64;
/// A 3-vector of [`Real`].
pub type Vector3 = nalgebra::Vector3<Real>;
/// A 3×3 matrix of [`Real`].
pub type Matrix3 = nalgebra::Matrix3<Real>;
/// A unit quaternion of [`Real`] (rotation body → NED).
pub type UnitQuaternion = nalgebra::UnitQuaternion<Real>;
/// A (not necessarily unit) quaternion of [`Real`], used inside the integrator.
pub type Quaternion = nalgebra::Quaternion<Real>;

/// Standard gravity, m/s².
pub const GRAVITY_MPS2: Real = 9.80665;

/// Standard sea-level air density (ISA), kg/m³.
pub const SEA_LEVEL_DENSITY_KG_M3: Real = 1.225;

/// Wraps an angle to (−π, π].
pub fn wrap_pi(angle_rad: Real) -> Real {
    use std::f64::consts::PI;
    if angle_rad > -PI && angle_rad <= PI {
        // Already in range: as it is (no rounding, no division).
        return angle_rad;
    }
    let two_pi = std::f64::consts::TAU;
    let mut a = (angle_rad + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    if a <= -std::f64::consts::PI {
        a += two_pi;
    }
    a
}

/// Euler angles (roll, pitch, yaw) in radians of a body → NED attitude.
pub fn euler_rpy(q: &UnitQuaternion) -> (Real, Real, Real) {
    q.euler_angles()
}

/// The attitude with the given roll, pitch and yaw (radians).
pub fn from_euler_rpy(roll_rad: Real, pitch_rad: Real, yaw_rad: Real) -> UnitQuaternion {
    UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, yaw_rad)
}

/// True when every component is finite.
pub fn all_finite(v: &Vector3) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn wrap_pi_stays_in_range() {
        for k in -20..20 {
            let a = f64::from(k) * 0.7;
            let w = wrap_pi(a);
            assert!(w > -std::f64::consts::PI - 1e-12 && w <= std::f64::consts::PI);
            assert_relative_eq!(w.sin(), a.sin(), epsilon = 1e-9);
        }
    }

    #[test]
    fn euler_round_trip_matches_equation_4() {
        let (r, p, y) = (0.3, -0.2, 1.1);
        let q = from_euler_rpy(r, p, y);
        let (r2, p2, y2) = euler_rpy(&q);
        assert_relative_eq!(r, r2, epsilon = 1e-12);
        assert_relative_eq!(p, p2, epsilon = 1e-12);
        assert_relative_eq!(y, y2, epsilon = 1e-12);
        // Equation (4) is R_EB (NED → body); its first row is
        // [cθcψ, cθsψ, −sθ].
        let r_eb = q.to_rotation_matrix().matrix().transpose();
        assert_relative_eq!(r_eb[(0, 0)], p.cos() * y.cos(), epsilon = 1e-12);
        assert_relative_eq!(r_eb[(0, 1)], p.cos() * y.sin(), epsilon = 1e-12);
        assert_relative_eq!(r_eb[(0, 2)], -p.sin(), epsilon = 1e-12);
        assert_relative_eq!(r_eb[(1, 2)], r.sin() * p.cos(), epsilon = 1e-12);
    }
}
