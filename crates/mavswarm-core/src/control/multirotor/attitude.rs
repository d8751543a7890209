//! The attitude loop of the multirotor autopilot: attitude → body-rate
//! setpoint, PX4's tilt first and heading after, and attitude targets
//! (SET_ATTITUDE_TARGET).

use super::*;

impl MultirotorController {
    /// The last attitude setpoint, for telemetry.
    pub fn att_sp(&self) -> UnitQuaternion {
        self.att_sp
    }

    pub(super) fn set_att_sp(&mut self, q: UnitQuaternion) {
        self.att_sp = q;
        self.att_sp_down_dir = quat::direction(&(q * Vector3::z()));
    }

    /// Attitude → body-rate setpoint towards [`MultirotorController::att_sp`],
    /// as PX4's attitude controller: the tilt (the thrust direction) first,
    /// the heading after it with the weight `att_yaw_p / att_rp_p`, so that
    /// a large heading change never tilts the thrust beyond the setpoint's;
    /// then P per axis and limits. `down_ned` is the body's down axis
    /// ([`down_axis_ned`] of `att`).
    #[inline(always)]
    pub(super) fn rates_for(
        &self,
        att: &UnitQuaternion,
        down_ned: &Vector3,
        yaw_ff: Real,
    ) -> Vector3 {
        let rp_p = self.att_p.0;
        let q_err = self.attitude_error(att, down_ned);
        let sgn = if q_err.w < 0.0 { -1.0 } else { 1.0 };
        let e = q_err.imag() * 2.0 * sgn;
        let (rp_max, yaw_max) = (self.rate_rp_max_radps, self.rate_yaw_max_radps);
        // The yaw-rate feed-forward is about the world's down axis (none
        // while holding a heading: no rotation to compute).
        let ff = if yaw_ff == 0.0 {
            Vector3::zeros()
        } else {
            quat::rotate(&quat::conj(att), &Vector3::z()) * yaw_ff
        };
        let yaw_gain = self.yaw_gain;
        Vector3::new(
            clamp(rp_p * e.x + ff.x, -rp_max, rp_max),
            clamp(rp_p * e.y + ff.y, -rp_max, rp_max),
            clamp(yaw_gain * e.z + ff.z, -yaw_max, yaw_max),
        )
    }

    /// The rotation from the attitude `att` to the setpoint with its
    /// heading part weighted after the tilt (PX4 `AttitudeControl::update`:
    /// the shortest rotation that brings the body's thrust axis onto the
    /// setpoint's, then only the fraction `att_yaw_p / att_rp_p` of the
    /// remaining rotation about that axis), in the body frame: `att⁻¹ · q_d`.
    /// `down_ned` is the body's down axis ([`down_axis_ned`] of `att`).
    #[inline(always)]
    pub(super) fn attitude_error(&self, att: &UnitQuaternion, down_ned: &Vector3) -> Quaternion {
        let q_des = self.att_sp.quaternion();
        let att = att.quaternion();
        let yaw_w = self.yaw_w;
        if yaw_w >= 1.0 {
            return quat::mul(&quat::conj(att), q_des);
        }
        let q_tilt = match quat::rotation_onto(down_ned, self.att_sp_down_dir) {
            // Thrust axes aligned (holding still): the reduced setpoint is
            // the attitude itself.
            quat::Between::Identity => None,
            quat::Between::Rotation(q_tilt) => Some(q_tilt),
            // Thrust axes opposite: no unique tilt rotation.
            quat::Between::Opposite => return quat::mul(&quat::conj(att), q_des),
        };
        let q_red = match &q_tilt {
            None => quat::identity_times(att),
            Some(q_tilt) => quat::mul(q_tilt, att),
        };
        let mut q_mix = quat::mul(&quat::conj(&q_red), q_des);
        if q_mix.w < 0.0 {
            q_mix = -q_mix;
        }
        let z = clamp(q_mix.k, -1.0, 1.0);
        // PX4 takes cos(yaw_w·acos w) and sin(yaw_w·asin z) of the yaw
        // rotation (w, 0, 0, z), w ≥ 0: the cosine and sine of one angle
        // within ±yaw_w·π/2, so the cosine is √(1 − sin²) (and acos w,
        // which near w = 1 rounds the angle to steps of 1.5e-8 rad, is not
        // needed). Below 2⁻²⁶ asin x and sin x round to x itself (the
        // cubic term is under half an ulp), so sin(yaw_w·asin z) = yaw_w·z,
        // bit for bit, without the libm calls.
        const TINY: Real = 1.0 / 67_108_864.0;
        let s = if z.abs() < TINY {
            yaw_w * z
        } else {
            (yaw_w * z.asin()).sin()
        };
        let c = (1.0 - s * s).sqrt();
        let yaw = Quaternion::new(c, 0.0, 0.0, s);
        match q_tilt {
            // q_d = att · yaw, so att⁻¹ · q_d is the yaw rotation itself
            // (exactly, where the two products would round it).
            None => yaw,
            Some(_) => quat::mul(&quat::conj(att), &quat::mul(&q_red, &yaw)),
        }
    }

    /// The collective thrust that `fraction` (0..1) of the maximum gives, N.
    pub fn thrust_of_fraction(&self, fraction: Real) -> Real {
        fraction.clamp(0.0, 1.0) * self.n as Real * self.t_max
    }

    /// Follows an attitude target (SET_ATTITUDE_TARGET): the attitude, or
    /// the body rates when the attitude is masked, with a collective thrust
    /// as a fraction of the maximum. The position and velocity loops rest.
    pub fn update_attitude(
        &mut self,
        s: &RigidBodyState,
        target: &AttitudeTarget,
        dt_s: Real,
    ) -> RotorCommand {
        let att = s.attitude();
        let thrust = self.thrust_of_fraction(target.thrust);
        self.throttle = target.thrust.clamp(0.0, 1.0);
        self.vel_pid.iter_mut().for_each(Pid::reset);
        let (rp_max, yaw_max) = (self.rate_rp_max_radps, self.rate_yaw_max_radps);
        self.outer_countdown = 0;
        let rate_sp = match (target.attitude, target.rates_frd_radps) {
            (Some(q), rates) => {
                self.set_att_sp(q);
                self.yaw_hold_rad = Some(q.euler_angles().2);
                let ff = rates.map_or(0.0, |r| r.z);
                self.rates_for(&att, &down_axis_ned(att.quaternion()), ff)
            }
            (None, Some(r)) => {
                self.yaw_hold_rad = None;
                Vector3::new(
                    r.x.clamp(-rp_max, rp_max),
                    r.y.clamp(-rp_max, rp_max),
                    r.z.clamp(-yaw_max, yaw_max),
                )
            }
            (None, None) => self.rates_for(&att, &down_axis_ned(att.quaternion()), 0.0),
        };
        super::rate_mix::rates_and_mix_simd(self, s, rate_sp, thrust, dt_s)
    }
}
