//! The multirotor autopilot of section 3: cascaded SISO loops
//! position → velocity → attitude → body rate → wrench, then the mixer.

use serde::Deserialize;

use crate::control::AttitudeTarget;
use crate::control::mixer::{Mixer, Wrench};
use crate::control::pid::{Pid, PidGains};
use multiversion::multiversion;

use crate::control::quat;
use crate::math::{Matrix3, Quaternion, Real, UnitQuaternion, Vector3, wrap_pi};
use crate::model::RigidBodyState;
use crate::model::lanes::F;
use crate::model::multirotor::{MAX_ROTORS, MultirotorModel, RotorCommand};

/// Gains and limits of the multirotor autopilot (the `[control]` table of a
/// multirotor params file). Every field has a default tuned for the x500.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct McGains {
    /// Controller rate of the attitude and rate loops and the mixer, Hz
    /// (typical 250; at most the physics rate).
    pub rate_hz: Real,
    /// Rate of the position and velocity loops, Hz (typical 50; at most
    /// `rate_hz`, rounded to a whole divisor of it).
    pub pos_rate_hz: Real,
    /// Position error → velocity, 1/s (typical 0.95).
    pub pos_p: Real,
    /// Horizontal velocity P, (m/s²)/(m/s) (typical 4.0).
    pub vel_xy_p: Real,
    /// Horizontal velocity I, (m/s²)/m (typical 0.4).
    pub vel_xy_i: Real,
    /// Horizontal velocity D, s·(m/s²)/(m/s) (typical 0.2).
    pub vel_xy_d: Real,
    /// Vertical velocity P (typical 4.0).
    pub vel_z_p: Real,
    /// Vertical velocity I (typical 2.0).
    pub vel_z_i: Real,
    /// Vertical velocity D (typical 0.0).
    pub vel_z_d: Real,
    /// Roll and pitch attitude P, (rad/s)/rad (typical 6.5).
    pub att_rp_p: Real,
    /// Yaw attitude P, (rad/s)/rad (typical 2.8).
    pub att_yaw_p: Real,
    /// Roll and pitch rate P, (rad/s²)/(rad/s) (typical 20).
    pub rate_rp_p: Real,
    /// Roll and pitch rate I, (rad/s²)/rad (typical 10).
    pub rate_rp_i: Real,
    /// Roll and pitch rate D, (rad/s²)/(rad/s²) (typical 0.3).
    pub rate_rp_d: Real,
    /// Yaw rate P (typical 8).
    pub rate_yaw_p: Real,
    /// Yaw rate I (typical 2).
    pub rate_yaw_i: Real,
    /// Largest tilt from level, degrees (typical 35).
    pub tilt_max_deg: Real,
    /// Largest horizontal speed, m/s (typical 5).
    pub speed_xy_max_mps: Real,
    /// Largest climb rate, m/s (typical 3).
    pub speed_up_max_mps: Real,
    /// Largest descent rate, m/s (typical 1.5).
    pub speed_down_max_mps: Real,
    /// Largest horizontal acceleration command, m/s² (typical 5).
    pub accel_xy_max_mps2: Real,
    /// Largest roll and pitch rate command, deg/s (typical 220).
    pub rate_rp_max_degps: Real,
    /// Largest yaw rate command, deg/s (typical 200).
    pub rate_yaw_max_degps: Real,
    /// Descent speed when landing, m/s (typical 0.7).
    pub land_speed_mps: Real,
    /// Climb speed in takeoff, m/s (typical 1.5).
    pub takeoff_speed_mps: Real,
}

impl Default for McGains {
    fn default() -> Self {
        Self {
            rate_hz: 250.0,
            pos_rate_hz: 50.0,
            pos_p: 0.95,
            vel_xy_p: 4.0,
            vel_xy_i: 0.4,
            vel_xy_d: 0.2,
            vel_z_p: 4.0,
            vel_z_i: 2.0,
            vel_z_d: 0.0,
            att_rp_p: 6.5,
            att_yaw_p: 2.8,
            rate_rp_p: 20.0,
            rate_rp_i: 10.0,
            rate_rp_d: 0.3,
            rate_yaw_p: 8.0,
            rate_yaw_i: 2.0,
            tilt_max_deg: 35.0,
            speed_xy_max_mps: 5.0,
            speed_up_max_mps: 3.0,
            speed_down_max_mps: 1.5,
            accel_xy_max_mps2: 5.0,
            rate_rp_max_degps: 220.0,
            rate_yaw_max_degps: 200.0,
            land_speed_mps: 0.7,
            takeoff_speed_mps: 1.5,
        }
    }
}

/// What the autopilot should track. Each NED axis takes a position (with
/// the velocity as feed-forward if given), else a velocity, else it brakes
/// to zero velocity. Yaw takes an angle, else a rate, else holds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct McTarget {
    /// Position per NED axis, m.
    pub pos_ned_m: [Option<Real>; 3],
    /// Velocity per NED axis, m/s.
    pub vel_ned_mps: [Option<Real>; 3],
    /// Yaw angle, rad.
    pub yaw_rad: Option<Real>,
    /// Yaw rate, rad/s (used when no yaw angle is given).
    pub yaw_rate_radps: Option<Real>,
    /// Tighter climb limit than the gains', m/s (for takeoff).
    pub speed_up_max_mps: Option<Real>,
    /// Tighter descent limit than the gains', m/s (for landing).
    pub speed_down_max_mps: Option<Real>,
    /// Tighter horizontal speed limit than the gains', m/s.
    pub speed_xy_max_mps: Option<Real>,
    /// No horizontal control at all (no position or velocity known): the
    /// vehicle stays level and drifts with the wind (PX4's Descend without
    /// a position, ArduCopter LAND without GPS).
    pub level_xy: bool,
}

/// The cascaded multirotor controller of one vehicle.
///
/// The fields the attitude and rate loops read every tick come first, in
/// declaration order (`repr(C)`), so that they share few cache lines.
#[derive(Debug, Clone)]
#[repr(C)]
pub struct MultirotorController {
    n: usize,
    /// Inner-loop ticks until the outer loops run again (0: at the next).
    outer_countdown: u32,
    /// Inner-loop ticks per run of the outer loops (from the gains).
    outer_every: u32,
    /// The thrust vector the outer loops ask for, NED, N.
    thrust_ned_n: Vector3,
    /// Yaw-rate feed-forward of the current target, rad/s.
    yaw_ff_radps: Real,
    /// The last attitude setpoint ([`MultirotorController::att_sp`]).
    att_sp: UnitQuaternion,
    /// The direction of the setpoint's thrust axis (body down) in NED,
    /// `att_sp * ẑ` as [`quat::direction`] takes it: kept with the
    /// setpoint, which changes at the position loops' rate, not the
    /// attitude loop's.
    att_sp_down_dir: Option<Vector3>,
    /// The last collective thrust, as a fraction of the maximum.
    pub throttle: Real,
    /// Attitude P gains (roll and pitch, yaw), copied from the gains.
    att_p: (Real, Real),
    /// The heading's weight after the tilt, `att_yaw_p / att_rp_p` within
    /// 0..1 (1 without a roll and pitch gain), from the gains.
    yaw_w: Real,
    /// The yaw error's gain: the larger of the two attitude gains.
    yaw_gain: Real,
    /// The rate limits in rad/s (from the gains).
    rate_rp_max_radps: Real,
    rate_yaw_max_radps: Real,
    k_t_inv: Real,
    /// 1 / (n · t_max): throttle per newton of collective thrust.
    throttle_per_n: Real,
    t_min: Real,
    t_max: Real,
    speed_min: Real,
    speed_max: Real,
    /// The inertia's diagonal when the tensor is diagonal.
    principal_inertia: Option<Vector3>,
    rate_pids: RatePids,
    mixer: Mixer,
    /// Gains in force (changing them changes the flight at once).
    pub gains: McGains,
    vel_pid: [Pid; 3],
    mass_kg: Real,
    gravity: Real,
    inertia: Matrix3,
    yaw_hold_rad: Option<Real>,
    /// The last yaw setpoint with its cosine and sine (a held yaw needs no
    /// new trigonometry).
    yaw_sp_cos_sin: (Real, Real, Real),
    /// `tan(tilt_max)`.
    tan_tilt_max: Real,
}

impl MultirotorController {
    /// A controller for `model` with `gains`.
    pub fn new(model: &MultirotorModel, gains: McGains) -> Self {
        let mut c = Self {
            gains,
            mixer: Mixer::new(&model.rotors, model.thrust_coeff, model.torque_coeff),
            n: model.rotor_count(),
            mass_kg: model.body.mass_kg,
            gravity: model.body.gravity_mps2,
            inertia: *model.body.inertia_kg_m2(),
            principal_inertia: model.body.principal_inertia_kg_m2(),
            k_t_inv: 1.0 / model.thrust_coeff,
            throttle_per_n: 1.0
                / (model.rotor_count() as Real
                    * model.thrust_coeff
                    * model.speed_max_radps.powi(2)),
            t_min: model.thrust_coeff * model.speed_min_radps.powi(2),
            t_max: model.thrust_coeff * model.speed_max_radps.powi(2),
            speed_min: model.speed_min_radps,
            speed_max: model.speed_max_radps,
            vel_pid: [Pid::new(zero_gains()); 3],
            rate_pids: RatePids::default(),
            yaw_hold_rad: None,
            outer_countdown: 0,
            outer_every: 1,
            thrust_ned_n: Vector3::zeros(),
            yaw_ff_radps: 0.0,
            yaw_sp_cos_sin: (0.0, 1.0, 0.0),
            tan_tilt_max: 0.0,
            rate_rp_max_radps: 0.0,
            rate_yaw_max_radps: 0.0,
            att_p: (0.0, 0.0),
            yaw_w: 1.0,
            yaw_gain: 0.0,
            att_sp: UnitQuaternion::identity(),
            att_sp_down_dir: quat::direction(&Vector3::z()),
            throttle: 0.0,
        };
        c.set_gains(gains);
        c
    }

    /// Leaves the rotors of `failed` (bit `i`: rotor `i`) out of the
    /// allocation from now on (0: all rotors in again).
    pub fn set_failed_rotors(&mut self, model: &MultirotorModel, failed: u32) {
        if self.mixer.failed() != failed {
            self.mixer = Mixer::without(
                &model.rotors,
                model.thrust_coeff,
                model.torque_coeff,
                failed,
            );
        }
    }

    /// Replaces the gains, keeping the controller state.
    pub fn set_gains(&mut self, g: McGains) {
        self.gains = g;
        self.tan_tilt_max = g.tilt_max_deg.to_radians().tan();
        self.rate_rp_max_radps = g.rate_rp_max_degps.to_radians();
        self.rate_yaw_max_radps = g.rate_yaw_max_degps.to_radians();
        self.att_p = (g.att_rp_p, g.att_yaw_p);
        let (rp_p, yaw_p) = self.att_p;
        self.yaw_w = if rp_p > 0.0 {
            (yaw_p / rp_p).clamp(0.0, 1.0)
        } else {
            1.0
        };
        self.yaw_gain = if yaw_p < rp_p { rp_p } else { yaw_p };
        self.outer_every = (g.rate_hz / g.pos_rate_hz).round().max(1.0) as u32;
        let big = 1e9;
        let xy = PidGains {
            kp: g.vel_xy_p,
            ki: g.vel_xy_i,
            kd: g.vel_xy_d,
            i_limit: g.accel_xy_max_mps2,
            out_limit: big,
        };
        let z = PidGains {
            kp: g.vel_z_p,
            ki: g.vel_z_i,
            kd: g.vel_z_d,
            i_limit: 0.5 * self.gravity,
            out_limit: big,
        };
        let rp = PidGains {
            kp: g.rate_rp_p,
            ki: g.rate_rp_i,
            kd: g.rate_rp_d,
            i_limit: 20.0,
            out_limit: big,
        };
        let yaw = PidGains {
            kp: g.rate_yaw_p,
            ki: g.rate_yaw_i,
            kd: 0.0,
            i_limit: 5.0,
            out_limit: big,
        };
        for (pid, gains) in self.vel_pid.iter_mut().zip([xy, xy, z]) {
            pid.gains = gains;
        }
        self.rate_pids.set_gains([rp, rp, yaw]);
    }

    /// Takes the integrators and held yaw of `other` (after a rebuild with
    /// new params).
    pub fn copy_state_from(&mut self, other: &Self) {
        for i in 0..3 {
            let g = self.vel_pid[i].gains;
            self.vel_pid[i] = other.vel_pid[i];
            self.vel_pid[i].gains = g;
        }
        self.rate_pids.copy_state_from(&other.rate_pids);
        self.yaw_hold_rad = other.yaw_hold_rad;
    }

    /// Clears integrators and held yaw (call while landed or disarmed).
    pub fn reset(&mut self) {
        self.vel_pid.iter_mut().for_each(Pid::reset);
        self.rate_pids.reset();
        self.yaw_hold_rad = None;
        self.outer_countdown = 0;
    }

    /// The rotors left out of the allocation (bit `i`: rotor `i`).
    pub fn failed_rotors(&self) -> u32 {
        self.mixer.failed()
    }

    /// The controller period, s.
    pub fn period_s(&self) -> Real {
        1.0 / self.gains.rate_hz
    }

    /// Rotors at their armed idle speed.
    pub fn idle(&self) -> RotorCommand {
        let mut c = [0.0; MAX_ROTORS];
        c[..self.n].iter_mut().for_each(|w| *w = self.speed_min);
        RotorCommand(c)
    }

    /// One controller tick over `dt_s` (the period of `rate_hz`): the
    /// attitude and rate loops and the mixer run every tick, the position
    /// and velocity loops every `rate_hz / pos_rate_hz` ticks (and at the
    /// first tick after [`MultirotorController::reset`]).
    pub fn update(&mut self, s: &RigidBodyState, target: &McTarget, dt_s: Real) -> RotorCommand {
        if self.outer_due() {
            let att = UnitQuaternion::new_unchecked(s.quat);
            let every = self.outer_every;
            self.outer(s, &att, target, Real::from(every) * dt_s);
            self.outer_countdown = every;
        }
        self.update_inner(s, dt_s)
    }

    /// True when the next [`MultirotorController::update`] runs the
    /// position and velocity loops (so the caller must have a target).
    pub fn outer_due(&self) -> bool {
        self.outer_countdown == 0
    }

    /// One controller tick of the attitude and rate loops only, towards the
    /// thrust vector and attitude the position loops last asked for: what
    /// [`MultirotorController::update`] does between runs of the position
    /// loops, for callers that compute the target only when
    /// [`MultirotorController::outer_due`] says it is needed.
    #[inline(always)]
    pub fn update_inner(&mut self, s: &RigidBodyState, dt_s: Real) -> RotorCommand {
        // The integrator keeps the quaternion unit.
        let att = UnitQuaternion::new_unchecked(s.quat);
        self.outer_countdown = self.outer_countdown.saturating_sub(1);
        // The body's down axis in NED: the third column of R(q).
        let q = &s.quat;
        let z_now = Vector3::new(
            2.0 * (q.i * q.k + q.w * q.j),
            2.0 * (q.j * q.k - q.w * q.i),
            1.0 - 2.0 * (q.i * q.i + q.j * q.j),
        );
        let f = self.thrust_ned_n;
        let thrust = clamp(-f.dot(&z_now), 0.0, self.n as Real * self.t_max);
        self.throttle = thrust * self.throttle_per_n;
        let rate_sp = self.rates_for(&att, self.yaw_ff_radps);
        self.rates_and_mix(s, rate_sp, thrust, dt_s)
    }

    /// The position and velocity loops over `dt_s`: the thrust vector and
    /// the attitude setpoint.
    fn outer(&mut self, s: &RigidBodyState, att: &UnitQuaternion, target: &McTarget, dt_s: Real) {
        let g = self.gains;
        let vel = att * s.vel_frd_mps;
        let pos = s.pos_ned_m;

        // Position → velocity.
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

        // Velocity → acceleration → thrust vector.
        let mut acc_sp = Vector3::zeros();
        for i in 0..3 {
            acc_sp[i] = self.vel_pid[i].update(vel_sp[i], vel[i], 0.0, dt_s);
        }
        if target.level_xy {
            acc_sp.x = 0.0;
            acc_sp.y = 0.0;
            self.vel_pid[0].reset();
            self.vel_pid[1].reset();
        }
        let axy = norm2(acc_sp.x, acc_sp.y).max(1e-12);
        if axy > g.accel_xy_max_mps2 {
            acc_sp.x *= g.accel_xy_max_mps2 / axy;
            acc_sp.y *= g.accel_xy_max_mps2 / axy;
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
        self.thrust_ned_n = f;

        // Desired attitude from the thrust direction and yaw.
        let yaw_sp = match (target.yaw_rad, target.yaw_rate_radps) {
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
        };
        let z_b = -f.normalize();
        if self.yaw_sp_cos_sin.0 != yaw_sp {
            self.yaw_sp_cos_sin = (yaw_sp, yaw_sp.cos(), yaw_sp.sin());
        }
        let x_c = Vector3::new(self.yaw_sp_cos_sin.1, self.yaw_sp_cos_sin.2, 0.0);
        let y_b = z_b.cross(&x_c).normalize();
        let x_b = y_b.cross(&z_b);
        let r_des = Matrix3::from_columns(&[x_b, y_b, z_b]);
        // The columns are orthonormal by construction: Shepperd's method is exact.
        self.set_att_sp(UnitQuaternion::from_rotation_matrix(
            &nalgebra::Rotation3::from_matrix_unchecked(r_des),
        ));
        self.yaw_ff_radps = if target.yaw_rad.is_none() {
            target.yaw_rate_radps.unwrap_or(0.0)
        } else {
            0.0
        };
    }

    /// The last attitude setpoint, for telemetry.
    pub fn att_sp(&self) -> UnitQuaternion {
        self.att_sp
    }

    fn set_att_sp(&mut self, q: UnitQuaternion) {
        self.att_sp = q;
        self.att_sp_down_dir = quat::direction(&(q * Vector3::z()));
    }

    /// Attitude → body-rate setpoint towards [`MultirotorController::att_sp`],
    /// as PX4's attitude controller: the tilt (the thrust direction) first,
    /// the heading after it with the weight `att_yaw_p / att_rp_p`, so that
    /// a large heading change never tilts the thrust beyond the setpoint's;
    /// then P per axis and limits.
    #[inline(always)]
    fn rates_for(&self, att: &UnitQuaternion, yaw_ff: Real) -> Vector3 {
        let rp_p = self.att_p.0;
        let q_des = self.tilt_first(att);
        let q_err = quat::mul(&quat::conj(att), &q_des);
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

    /// The attitude setpoint with its heading part weighted after the tilt
    /// (PX4 `AttitudeControl::update`): the shortest rotation that brings
    /// the body's thrust axis onto the setpoint's, then only the fraction
    /// `att_yaw_p / att_rp_p` of the remaining rotation about that axis.
    #[inline(always)]
    fn tilt_first(&self, att: &UnitQuaternion) -> Quaternion {
        let q_des = self.att_sp.quaternion();
        let yaw_w = self.yaw_w;
        if yaw_w >= 1.0 {
            return *q_des;
        }
        let att = att.quaternion();
        let e_z = quat::rotate(att, &Vector3::z());
        let q_red = match quat::rotation_onto(&e_z, self.att_sp_down_dir) {
            // Thrust axes aligned (holding still): no product to compute.
            quat::Between::Identity => quat::identity_times(att),
            quat::Between::Rotation(q_tilt) => quat::mul(&q_tilt, att),
            // Thrust axes opposite: no unique tilt rotation.
            quat::Between::Opposite => return *q_des,
        };
        let mut q_mix = quat::mul(&quat::conj(&q_red), q_des);
        if q_mix.w < 0.0 {
            q_mix = -q_mix;
        }
        let w = clamp(q_mix.w, -1.0, 1.0);
        let z = clamp(q_mix.k, -1.0, 1.0);
        // cos(yaw_w·acos w) and sin(yaw_w·asin z), without the four libm
        // calls where their results are exact: acos 1 = 0 and cos 0 = 1;
        // below 2⁻²⁶ asin x and sin x round to x itself (the cubic term is
        // under half an ulp), so sin(yaw_w·asin z) = yaw_w·z, bit for bit.
        const TINY: Real = 1.0 / 67_108_864.0;
        let c = if w == 1.0 {
            1.0
        } else {
            (yaw_w * w.acos()).cos()
        };
        let s = if z.abs() < TINY {
            yaw_w * z
        } else {
            (yaw_w * z.asin()).sin()
        };
        quat::mul(&q_red, &Quaternion::new(c, 0.0, 0.0, s))
    }

    /// Rates → moments → mixer → rotor speeds.
    #[inline(always)]
    fn rates_and_mix(
        &mut self,
        s: &RigidBodyState,
        rate_sp: Vector3,
        thrust_n: Real,
        dt_s: Real,
    ) -> RotorCommand {
        let w = s.rates_frd_radps;
        let limits = MixLimits {
            t_min: self.t_min,
            t_max: self.t_max,
            k_t_inv: self.k_t_inv,
            speed_min: self.speed_min,
            speed_max: self.speed_max,
        };
        match &self.principal_inertia {
            // The common airframe, every rotor working: in vector form.
            Some(i) if self.mixer.failed() == 0 => {
                let i = *i;
                if self.n <= 4 {
                    rate_mix_4(
                        &mut self.rate_pids,
                        &self.mixer,
                        (&i, &w, &rate_sp),
                        thrust_n,
                        dt_s,
                        &limits,
                    )
                } else {
                    rate_mix_8(
                        &mut self.rate_pids,
                        &self.mixer,
                        (&i, &w, &rate_sp),
                        thrust_n,
                        dt_s,
                        &limits,
                    )
                }
            }
            principal => {
                let a = self.rate_pids.update(&rate_sp, &w, dt_s);
                let ang_acc = Vector3::new(a.0[0], a.0[1], a.0[2]);
                let moment = match principal {
                    Some(i) => i.component_mul(&ang_acc) + w.cross(&i.component_mul(&w)),
                    None => self.inertia * ang_acc + w.cross(&(self.inertia * w)),
                };
                let thrusts = self.mixer.mix(
                    &Wrench {
                        thrust_n,
                        moment_frd_nm: [moment.x, moment.y, moment.z],
                    },
                    self.t_min,
                    self.t_max,
                );
                let mut cmd = [0.0; MAX_ROTORS];
                for i in 0..self.n {
                    let w = (thrusts[i].max(0.0) * self.k_t_inv).sqrt();
                    cmd[i] = w.clamp(self.speed_min, self.speed_max);
                }
                RotorCommand(cmd)
            }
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
                self.rates_for(&att, ff)
            }
            (None, Some(r)) => {
                self.yaw_hold_rad = None;
                Vector3::new(
                    r.x.clamp(-rp_max, rp_max),
                    r.y.clamp(-rp_max, rp_max),
                    r.z.clamp(-yaw_max, yaw_max),
                )
            }
            (None, None) => self.rates_for(&att, 0.0),
        };
        self.rates_and_mix(s, rate_sp, thrust, dt_s)
    }
}

/// `x.clamp(lo, hi)` for limits known to be ordered, without the check
/// that they are (the same comparisons in the same order, so the same
/// result bit for bit; the hot loops' limits come from validated gains).
#[inline(always)]
fn clamp(x: Real, lo: Real, hi: Real) -> Real {
    let mut r = x;
    if r < lo {
        r = lo;
    }
    if r > hi {
        r = hi;
    }
    r
}

/// √(x² + y²) without `hypot`'s overflow care (the values here are small),
/// which costs several times more.
fn norm2(x: Real, y: Real) -> Real {
    (x * x + y * y).sqrt()
}

/// The three body-rate PIDs (roll, pitch, yaw) side by side, one lane
/// each (the fourth has zero gains and state), so that they run as vector
/// operations: each lane computes exactly what [`Pid::update`] computes
/// (the same operations in the same order), with no feed-forward. The
/// three always start, run and reset together, so one flag says whether
/// they hold a last measurement.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct RatePids {
    kp: [Real; 4],
    ki: [Real; 4],
    kd: [Real; 4],
    i_limit: [Real; 4],
    out_limit: [Real; 4],
    integral: [Real; 4],
    last_meas: [Real; 4],
    has_last: bool,
}

impl RatePids {
    fn set_gains(&mut self, g: [PidGains; 3]) {
        for (l, g) in g.iter().enumerate() {
            self.kp[l] = g.kp;
            self.ki[l] = g.ki;
            self.kd[l] = g.kd;
            self.i_limit[l] = g.i_limit;
            self.out_limit[l] = g.out_limit;
        }
    }

    fn reset(&mut self) {
        self.integral = [0.0; 4];
        self.last_meas = [0.0; 4];
        self.has_last = false;
    }

    fn copy_state_from(&mut self, other: &Self) {
        self.integral = other.integral;
        self.last_meas = other.last_meas;
        self.has_last = other.has_last;
    }

    /// One update of the three towards `sp` from `meas` over `dt_s`: the
    /// angular accelerations (lane 3 is zero).
    #[inline(always)]
    fn update(&mut self, sp: &Vector3, meas: &Vector3, dt_s: Real) -> F<4> {
        let sp = F([sp.x, sp.y, sp.z, 0.0]);
        let m = F([meas.x, meas.y, meas.z, 0.0]);
        let (kp, ki, kd) = (F(self.kp), F(self.ki), F(self.kd));
        let integral = F(self.integral);
        let err = sp - m;
        let mut d = F::ZERO;
        if self.has_last && dt_s > 0.0 {
            let slope = -(m - F(self.last_meas)) / F::splat(dt_s);
            for l in 0..4 {
                if self.kd[l] != 0.0 {
                    d.0[l] = slope.0[l];
                }
            }
        }
        self.last_meas = m.0;
        self.has_last = true;
        let unsat = kp * err + integral + kd * d + F::ZERO;
        let out_limit = F(self.out_limit);
        let out = unsat.clamp(-out_limit, out_limit);
        let i_limit = F(self.i_limit);
        let next = (integral + ki * err * F::splat(dt_s)).clamp(-i_limit, i_limit);
        for l in 0..4 {
            let saturated_same_way = (unsat.0[l] != out.0[l]) && (err.0[l] * unsat.0[l] > 0.0);
            if !saturated_same_way {
                self.integral[l] = next.0[l];
            }
        }
        out
    }
}

/// The rotor limits of the mixer and the thrust-to-speed conversion.
struct MixLimits {
    t_min: Real,
    t_max: Real,
    k_t_inv: Real,
    speed_min: Real,
    speed_max: Real,
}

/// Rates → moments → mixer → rotor speeds of a principal-axis airframe
/// with every rotor working (`R` lanes, at least its rotor count), as
/// vector operations over the axes and the rotors: the mixer's common case
/// (every rotor within its limits as allocated) in lanes, the rest on
/// [`Mixer::mix`]. The same operations per lane as the scalar path, so the
/// same results bit for bit.
#[inline(always)]
fn rate_mix<const R: usize>(
    pids: &mut RatePids,
    mixer: &Mixer,
    (inertia, w, rate_sp): (&Vector3, &Vector3, &Vector3),
    thrust_n: Real,
    dt_s: Real,
    k: &MixLimits,
) -> RotorCommand {
    let a = pids.update(rate_sp, w, dt_s);
    let ang_acc = Vector3::new(a.0[0], a.0[1], a.0[2]);
    let m = inertia.component_mul(&ang_acc) + w.cross(&inertia.component_mul(w));
    let n = mixer.rotor_count();
    let cols = mixer.pinv_columns();
    let col = |j: usize| F::<R>(cols[j][..R].try_into().expect("R <= MAX_ROTORS"));
    let t = col(0) * F::splat(thrust_n)
        + col(1) * F::splat(m.x)
        + col(2) * F::splat(m.y)
        + col(3) * F::splat(m.z);
    let mut within = true;
    for l in 0..n {
        within &= (k.t_min..=k.t_max).contains(&t.0[l]);
    }
    let t = if within {
        t
    } else {
        F(saturated_mix(mixer, thrust_n, &m, k)[..R]
            .try_into()
            .expect("R <= MAX_ROTORS"))
    };
    let speed = (t.max(F::ZERO) * F::splat(k.k_t_inv))
        .sqrt()
        .clamp(F::splat(k.speed_min), F::splat(k.speed_max));
    let mut cmd = [0.0; MAX_ROTORS];
    cmd[..n].copy_from_slice(&speed.0[..n]);
    RotorCommand(cmd)
}

/// [`Mixer::mix`] out of line (the rare case of [`rate_mix`]).
#[cold]
#[inline(never)]
fn saturated_mix(mixer: &Mixer, thrust_n: Real, m: &Vector3, k: &MixLimits) -> [Real; MAX_ROTORS] {
    mixer.mix(
        &Wrench {
            thrust_n,
            moment_frd_nm: [m.x, m.y, m.z],
        },
        k.t_min,
        k.t_max,
    )
}

/// [`rate_mix`] for up to four rotors, compiled for the SIMD extensions
/// the CPU may have.
#[multiversion(targets("x86_64+avx2+avx", "x86_64+avx"))]
fn rate_mix_4(
    pids: &mut RatePids,
    mixer: &Mixer,
    vectors: (&Vector3, &Vector3, &Vector3),
    thrust_n: Real,
    dt_s: Real,
    k: &MixLimits,
) -> RotorCommand {
    rate_mix::<4>(pids, mixer, vectors, thrust_n, dt_s, k)
}

/// [`rate_mix`] for up to eight rotors (see [`rate_mix_4`]).
#[multiversion(targets("x86_64+avx2+avx", "x86_64+avx"))]
fn rate_mix_8(
    pids: &mut RatePids,
    mixer: &Mixer,
    vectors: (&Vector3, &Vector3, &Vector3),
    thrust_n: Real,
    dt_s: Real,
    k: &MixLimits,
) -> RotorCommand {
    rate_mix::<MAX_ROTORS>(pids, mixer, vectors, thrust_n, dt_s, k)
}

fn zero_gains() -> PidGains {
    PidGains {
        kp: 0.0,
        ki: 0.0,
        kd: 0.0,
        i_limit: 0.0,
        out_limit: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::VehicleParams;

    fn model(name: &str) -> MultirotorModel {
        match crate::params::test_multirotor(name) {
            VehicleParams::Multirotor(p) => p.model(),
            other => panic!("{name} is a multirotor, got {}", other.name()),
        }
    }

    /// The rate loop and mixer as they were written before the vector
    /// form: three [`Pid`]s, the moment, [`Mixer::mix`], the rotor speeds.
    struct Scalar {
        pids: [Pid; 3],
    }

    impl Scalar {
        fn new(g: &McGains, gravity: Real) -> Self {
            let _ = gravity;
            let big = 1e9;
            let rp = PidGains {
                kp: g.rate_rp_p,
                ki: g.rate_rp_i,
                kd: g.rate_rp_d,
                i_limit: 20.0,
                out_limit: big,
            };
            let yaw = PidGains {
                kp: g.rate_yaw_p,
                ki: g.rate_yaw_i,
                kd: 0.0,
                i_limit: 5.0,
                out_limit: big,
            };
            Self {
                pids: [Pid::new(rp), Pid::new(rp), Pid::new(yaw)],
            }
        }

        fn step(
            &mut self,
            c: &MultirotorController,
            w: Vector3,
            rate_sp: Vector3,
            thrust_n: Real,
            dt_s: Real,
        ) -> RotorCommand {
            let mut ang_acc = Vector3::zeros();
            for i in 0..3 {
                ang_acc[i] = self.pids[i].update(rate_sp[i], w[i], 0.0, dt_s);
            }
            let i = c.principal_inertia.expect("principal");
            let moment = i.component_mul(&ang_acc) + w.cross(&i.component_mul(&w));
            let thrusts = c.mixer.mix(
                &Wrench {
                    thrust_n,
                    moment_frd_nm: [moment.x, moment.y, moment.z],
                },
                c.t_min,
                c.t_max,
            );
            let mut cmd = [0.0; MAX_ROTORS];
            for i in 0..c.n {
                let w = (thrusts[i].max(0.0) * c.k_t_inv).sqrt();
                cmd[i] = w.clamp(c.speed_min, c.speed_max);
            }
            RotorCommand(cmd)
        }
    }

    #[test]
    fn the_vector_rate_loop_and_mixer_equal_the_scalar_path_bit_for_bit() {
        // Quads and hexas, rates and setpoints from gentle to saturating
        // (the mixer's trade-offs) and signed zeros, with resets between
        // runs: every command and integrator as the scalar path's.
        let mut x: u64 = 0x2545_F491_4F6C_DD1D;
        let mut r = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as Real / (1u64 << 53) as Real - 0.5
        };
        let mut saturated = 0;
        for name in ["quad", "hexa"] {
            let m = model(name);
            let mut c = MultirotorController::new(&m, McGains::default());
            let mut reference = Scalar::new(&c.gains, c.gravity);
            let dt = 1.0 / 250.0;
            let hover = c.mass_kg * c.gravity;
            for run in 0..200 {
                let scale = [0.01, 0.3, 3.0, 30.0][run % 4];
                let zeros = run % 5 == 0;
                for _ in 0..50 {
                    let mut w = Vector3::new(r(), r(), r()) * scale;
                    let mut sp = Vector3::new(r(), r(), r()) * scale;
                    if zeros {
                        w = Vector3::new(0.0, -0.0, w.z);
                        sp = Vector3::new(-0.0, 0.0, 0.0);
                    }
                    let thrust = hover * (1.0 + 2.0 * r() * scale.min(1.0));
                    let s = RigidBodyState {
                        rates_frd_radps: w,
                        ..RigidBodyState::default()
                    };
                    let ours = c.rates_and_mix(&s, sp, thrust, dt);
                    let theirs = reference.step(&c, w, sp, thrust, dt);
                    let bits = |c: &RotorCommand| c.0.map(Real::to_bits);
                    assert_eq!(bits(&ours), bits(&theirs), "{name} run {run}");
                    for i in 0..3 {
                        assert_eq!(
                            c.rate_pids.integral[i].to_bits(),
                            reference.pids[i].integral().to_bits(),
                            "{name} run {run} axis {i}"
                        );
                    }
                    let u = c.mixer.mix_unlimited(&Wrench {
                        thrust_n: thrust,
                        moment_frd_nm: [0.0; 3],
                    });
                    if ours.0[..c.n]
                        .iter()
                        .any(|&v| v == c.speed_max || v == c.speed_min)
                        || u[0] > c.t_max
                    {
                        saturated += 1;
                    }
                }
                if run % 7 == 6 {
                    c.reset();
                    reference.pids.iter_mut().for_each(Pid::reset);
                }
            }
        }
        assert!(saturated > 100, "the saturated paths ran {saturated} times");
    }
}
