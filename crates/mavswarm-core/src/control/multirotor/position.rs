//! The outer loops of the multirotor autopilot: position → velocity →
//! thrust vector, and the attitude setpoint from the thrust direction and
//! the yaw.

use super::*;

impl MultirotorController {
    /// The position and velocity loops over `dt_s`: the thrust vector and
    /// the attitude setpoint.
    pub(super) fn outer(
        &mut self,
        s: &RigidBodyState,
        att: &UnitQuaternion,
        target: &McTarget,
        dt_s: Real,
    ) {
        let vel = att * s.vel_frd_mps;
        let vel_sp = self.velocity_setpoint(&s.pos_ned_m, target);
        let f = self.thrust_vector(&vel_sp, &vel, target.level_xy, dt_s);
        self.thrust_ned_n = f;
        let yaw_sp = self.yaw_setpoint(att, target, dt_s);
        let att_sp = self.attitude_of(&f, yaw_sp);
        self.set_att_sp(att_sp);
        self.yaw_ff_radps = if target.yaw_rad.is_none() {
            target.yaw_rate_radps.unwrap_or(0.0)
        } else {
            0.0
        };
    }

    /// Position → velocity setpoint, NED, m/s: P on the position error
    /// plus the target's feed-forward per axis, then the target's and the
    /// gains' horizontal and vertical speed limits.
    #[inline(always)]
    fn velocity_setpoint(&self, pos: &Vector3, target: &McTarget) -> Vector3 {
        let g = &self.gains;
        let mut vel_sp = Vector3::zeros();
        for i in 0..3 {
            let ff = target.vel_ned_mps[i].unwrap_or(0.0);
            vel_sp[i] = match target.pos_ned_m[i] {
                Some(p) => g.pos_p * (p - pos[i]) + ff,
                None => ff,
            };
        }
        let xy_max = target
            .speed_xy_max_mps
            .map_or(g.speed_xy_max_mps, |v| v.min(g.speed_xy_max_mps));
        let xy = norm2(vel_sp.x, vel_sp.y).max(1e-12);
        if xy > xy_max {
            vel_sp.x *= xy_max / xy;
            vel_sp.y *= xy_max / xy;
        }
        let up_max = target
            .speed_up_max_mps
            .map_or(g.speed_up_max_mps, |v| v.min(g.speed_up_max_mps));
        let down_max = target
            .speed_down_max_mps
            .map_or(g.speed_down_max_mps, |v| v.min(g.speed_down_max_mps));
        vel_sp.z = vel_sp.z.clamp(-up_max, down_max);
        vel_sp
    }

    /// Velocity → acceleration → thrust vector, NED, N: the velocity PIDs
    /// (horizontal ones at rest under `level_xy`), the horizontal
    /// acceleration limit, at least 10 % of hover upwards and the tilt
    /// limit.
    #[inline(always)]
    fn thrust_vector(
        &mut self,
        vel_sp: &Vector3,
        vel: &Vector3,
        level_xy: bool,
        dt_s: Real,
    ) -> Vector3 {
        let accel_xy_max = self.gains.accel_xy_max_mps2;
        let mut acc_sp = Vector3::zeros();
        for i in 0..3 {
            acc_sp[i] = self.vel_pid[i].update(vel_sp[i], vel[i], 0.0, dt_s);
        }
        if level_xy {
            acc_sp.x = 0.0;
            acc_sp.y = 0.0;
            self.vel_pid[0].reset();
            self.vel_pid[1].reset();
        }
        let axy = norm2(acc_sp.x, acc_sp.y).max(1e-12);
        if axy > accel_xy_max {
            acc_sp.x *= accel_xy_max / axy;
            acc_sp.y *= accel_xy_max / axy;
        }
        // Thrust in NED: m (a − g ẑ); keep at least 10 % of hover upwards.
        let mut f = (acc_sp - Vector3::new(0.0, 0.0, self.gravity)) * self.mass_kg;
        f.z = f.z.min(-0.1 * self.mass_kg * self.gravity);
        let fxy = norm2(f.x, f.y);
        let fxy_max = -f.z * self.tan_tilt_max;
        if fxy > fxy_max {
            f.x *= fxy_max / fxy;
            f.y *= fxy_max / fxy;
        }
        f
    }

    /// The yaw setpoint, rad: the target's yaw, or the held yaw advanced
    /// by the target's yaw rate, or the held yaw (the current heading when
    /// none is held yet).
    #[inline(always)]
    fn yaw_setpoint(&mut self, att: &UnitQuaternion, target: &McTarget, dt_s: Real) -> Real {
        match (target.yaw_rad, target.yaw_rate_radps) {
            (Some(y), _) => {
                self.yaw_hold_rad = Some(y);
                y
            }
            (None, Some(r)) => {
                let base = self.yaw_hold_rad.unwrap_or_else(|| att.euler_angles().2);
                let y = wrap_pi(base + r * dt_s);
                self.yaw_hold_rad = Some(y);
                y
            }
            (None, None) => *self
                .yaw_hold_rad
                .get_or_insert_with(|| att.euler_angles().2),
        }
    }

    /// The attitude whose body down axis is opposite the thrust vector `f`
    /// (NED) and whose heading is `yaw_sp` (rad).
    #[inline(always)]
    fn attitude_of(&mut self, f: &Vector3, yaw_sp: Real) -> UnitQuaternion {
        let z_b = -f.normalize();
        if self.yaw_sp_cos_sin.0 != yaw_sp {
            self.yaw_sp_cos_sin = (yaw_sp, yaw_sp.cos(), yaw_sp.sin());
        }
        let x_c = Vector3::new(self.yaw_sp_cos_sin.1, self.yaw_sp_cos_sin.2, 0.0);
        let y_b = z_b.cross(&x_c).normalize();
        let x_b = y_b.cross(&z_b);
        let r_des = Matrix3::from_columns(&[x_b, y_b, z_b]);
        // The columns are orthonormal by construction: Shepperd's method is exact.
        UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r_des))
    }
}
