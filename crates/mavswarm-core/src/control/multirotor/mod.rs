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

mod attitude;
mod lanes;
mod position;
mod rate_mix;
#[cfg(test)]
mod tests;

pub(crate) use lanes::{InnerBlock, InnerJob, InnerLanes};
use rate_mix::RatePids;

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
    /// The number of the inner loops' constants (`refresh_lane_id`), by
    /// which the lanes see that they hold them already.
    lane_id: u32,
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
            lane_id: 0,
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
            self.refresh_lane_id();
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
        self.refresh_lane_id();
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
        self.update_outer(s, target, dt_s);
        self.update_inner(s, dt_s)
    }

    /// The first part of [`MultirotorController::update`]: the position and
    /// velocity loops when they are due. [`MultirotorController::update_inner`]
    /// (or the lanes of several controllers) completes the tick.
    pub fn update_outer(&mut self, s: &RigidBodyState, target: &McTarget, dt_s: Real) {
        if self.outer_due() {
            let att = UnitQuaternion::new_unchecked(s.quat);
            let every = self.outer_every;
            self.outer(s, &att, target, Real::from(every) * dt_s);
            self.outer_countdown = every;
        }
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
        inner_tick(self, s, dt_s)
    }
}

/// [`MultirotorController::update_inner`], compiled for the SIMD extensions
/// the CPU may have (the same IEEE operations on any of them: Rust never
/// fuses a multiply and an add by itself).
#[multiversion(targets("x86_64+avx2+avx", "x86_64+avx"))]
fn inner_tick(c: &mut MultirotorController, s: &RigidBodyState, dt_s: Real) -> RotorCommand {
    // The integrator keeps the quaternion unit.
    let att = UnitQuaternion::new_unchecked(s.quat);
    c.outer_countdown = c.outer_countdown.saturating_sub(1);
    let z_now = down_axis_ned(&s.quat);
    let f = c.thrust_ned_n;
    let thrust = clamp(-f.dot(&z_now), 0.0, c.n as Real * c.t_max);
    c.throttle = thrust * c.throttle_per_n;
    let rate_sp = c.rates_for(&att, &z_now, c.yaw_ff_radps);
    c.rates_and_mix(s, rate_sp, thrust, dt_s)
}

/// The body's down (thrust) axis in NED of the unit attitude `q`: the
/// third column of R(q), what the thrust along it and the attitude loop's
/// tilt both start from.
#[inline(always)]
fn down_axis_ned(q: &Quaternion) -> Vector3 {
    Vector3::new(
        2.0 * (q.i * q.k + q.w * q.j),
        2.0 * (q.j * q.k - q.w * q.i),
        1.0 - 2.0 * (q.i * q.i + q.j * q.j),
    )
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

fn zero_gains() -> PidGains {
    PidGains {
        kp: 0.0,
        ki: 0.0,
        kd: 0.0,
        i_limit: 0.0,
        out_limit: 0.0,
    }
}
