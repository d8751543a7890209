//! The fixed-wing autopilot of section 3 (Figure 3), by successive loop
//! closure:
//!
//! - **SAS**: roll, pitch and yaw dampers (body-rate feedback; the yaw
//!   damper acts through a washout so it does not fight a steady turn, and
//!   the pitch damper leaves the steady pitch rate of a turn alone).
//! - **CAS**: roll and pitch attitude hold (PI plus the dampers, with a
//!   model-based trim elevator as feed-forward) following a reference
//!   attitude.
//! - **Outer loops**: course by roll with the coordinated-turn bank as
//!   feed-forward; altitude → climb rate → pitch; airspeed by thrust (the
//!   drag and climb power as feed-forward, the propeller model inverted to a
//!   throttle); sideslip held near zero by rudder.
//!
//! Bank, pitch, climb rate and airspeed are limited from params, and the
//! airspeed command never goes below the stall margin.

use serde::Deserialize;

use crate::control::pid::{Pid, PidGains};
use crate::math::{Real, UnitQuaternion, Vector3, wrap_pi};
use crate::model::fixed_wing::{Consts, FixedWingModel, FixedWingState, Surfaces};
use crate::model::lanes::elementary as lanes_fn;

/// Gains and limits of the fixed-wing autopilot (the `[control]` table of a
/// fixed-wing params file). Every field has a default tuned for the
/// Aerosonde.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct FwGains {
    /// Controller rate, Hz (typical 125; at most the physics rate).
    pub rate_hz: Real,
    /// Roll attitude P, rad aileron per rad (typical 1.5).
    pub roll_p: Real,
    /// Roll attitude I, rad aileron per rad·s (typical 0.5).
    pub roll_i: Real,
    /// Roll damper, rad aileron per rad/s (typical 0.05).
    pub roll_damper: Real,
    /// Pitch attitude P, rad elevator per rad (typical 3.5).
    pub pitch_p: Real,
    /// Pitch attitude I, rad elevator per rad·s (typical 2.0).
    pub pitch_i: Real,
    /// Pitch damper, rad elevator per rad/s (typical 0.45).
    pub pitch_damper: Real,
    /// Yaw damper, rad rudder per rad/s of washed-out yaw rate (typical 0.2).
    pub yaw_damper: Real,
    /// Yaw damper washout time constant, s (typical 1.0).
    pub yaw_washout_s: Real,
    /// Sideslip P, rad rudder per rad (typical 0.5).
    pub beta_p: Real,
    /// Sideslip I, rad rudder per rad·s (typical 0.2).
    pub beta_i: Real,
    /// Course P, rad bank per rad (typical 1.5).
    pub course_p: Real,
    /// Course I, rad bank per rad·s (typical 0.2).
    pub course_i: Real,
    /// Altitude error → climb rate, 1/s (typical 0.3).
    pub alt_p: Real,
    /// Climb-rate P, rad pitch per m/s (typical 0.05).
    pub climb_p: Real,
    /// Climb-rate I, rad pitch per m (typical 0.03).
    pub climb_i: Real,
    /// Airspeed P, m/s² per m/s (typical 0.6).
    pub speed_p: Real,
    /// Airspeed I, m/s² per m (typical 0.1).
    pub speed_i: Real,
    /// Largest bank, degrees (typical 45).
    pub bank_max_deg: Real,
    /// Largest nose-up pitch command, degrees (typical 25).
    pub pitch_max_deg: Real,
    /// Largest nose-down pitch command, degrees (negative, typical −20).
    pub pitch_min_deg: Real,
    /// Largest climb rate, m/s (typical 3).
    pub climb_rate_max_mps: Real,
    /// Largest sink rate, m/s (typical 3).
    pub sink_rate_max_mps: Real,
    /// Cruise airspeed, m/s (typical 25).
    pub airspeed_cruise_mps: Real,
    /// Lowest airspeed command, m/s (typical 16).
    pub airspeed_min_mps: Real,
    /// Highest airspeed command, m/s (typical 35).
    pub airspeed_max_mps: Real,
    /// The airspeed command never goes below this multiple of the
    /// level-flight stall speed (typical 1.3).
    pub stall_margin: Real,
    /// Loiter (orbit) radius, m (typical 100).
    pub loiter_radius_m: Real,
    /// Orbit clockwise seen from above (PX4 and ArduPilot default).
    pub loiter_clockwise: bool,
    /// Line-following vector-field gain, 1/m (typical 0.02).
    pub line_gain_per_m: Real,
    /// Largest approach angle to a line, degrees (typical 60).
    pub line_approach_max_deg: Real,
    /// Orbit vector-field gain (typical 2).
    pub orbit_gain: Real,
}

impl Default for FwGains {
    fn default() -> Self {
        Self {
            rate_hz: 125.0,
            roll_p: 1.5,
            roll_i: 0.5,
            roll_damper: 0.05,
            pitch_p: 3.5,
            pitch_i: 2.0,
            pitch_damper: 0.45,
            yaw_damper: 0.2,
            yaw_washout_s: 1.0,
            beta_p: 0.5,
            beta_i: 0.2,
            course_p: 1.5,
            course_i: 0.2,
            alt_p: 0.3,
            climb_p: 0.05,
            climb_i: 0.03,
            speed_p: 0.6,
            speed_i: 0.1,
            bank_max_deg: 45.0,
            pitch_max_deg: 25.0,
            pitch_min_deg: -20.0,
            climb_rate_max_mps: 3.0,
            sink_rate_max_mps: 3.0,
            airspeed_cruise_mps: 25.0,
            airspeed_min_mps: 16.0,
            airspeed_max_mps: 35.0,
            stall_margin: 1.3,
            loiter_radius_m: 100.0,
            loiter_clockwise: true,
            line_gain_per_m: 0.02,
            line_approach_max_deg: 60.0,
            orbit_gain: 2.0,
        }
    }
}

/// The lateral reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lateral {
    /// Course over ground, rad, with a feed-forward turn rate, rad/s
    /// (positive clockwise).
    Course {
        /// Course, rad.
        course_rad: Real,
        /// Feed-forward turn rate, rad/s.
        turn_rate_ff_radps: Real,
    },
    /// Bank angle, rad (CAS).
    Roll(Real),
}

/// The longitudinal reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Longitudinal {
    /// Altitude as NED down, m.
    AltitudeDown(Real),
    /// Climb rate, m/s (positive up).
    ClimbRate(Real),
    /// Pitch attitude, rad (CAS).
    Pitch(Real),
}

/// The speed reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// Airspeed, m/s (raised to the stall margin if below).
    Airspeed(Real),
    /// Direct throttle, 0..1.
    Throttle(Real),
}

/// What the autopilot should track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FwTarget {
    /// Lateral reference.
    pub lateral: Lateral,
    /// Longitudinal reference.
    pub longitudinal: Longitudinal,
    /// Speed reference.
    pub speed: Speed,
}

/// The fixed-wing autopilot of one vehicle.
#[derive(Debug, Clone)]
pub struct FixedWingController {
    /// Gains and limits.
    pub gains: FwGains,
    roll: Pid,
    pitch: Pid,
    beta: Pid,
    course: Pid,
    climb: Pid,
    speed: Pid,
    yaw_lowpass_radps: Real,
    v_stall_mps: Real,
    /// The last attitude commands (roll, pitch), rad, for telemetry and
    /// rate-only attitude targets.
    pub attitude_cmd_rad: (Real, Real),
}

fn pid(kp: Real, ki: Real, i_limit: Real, out_limit: Real) -> Pid {
    Pid::new(PidGains {
        kp,
        ki,
        kd: 0.0,
        i_limit,
        out_limit,
    })
}

impl FixedWingController {
    /// A controller for `model` with `gains`.
    pub fn new(model: &FixedWingModel, gains: FwGains) -> Self {
        let g = gains;
        let bank = g.bank_max_deg.to_radians();
        Self {
            gains,
            roll: pid(g.roll_p, g.roll_i, 0.2, 1.0),
            pitch: pid(g.pitch_p, g.pitch_i, 0.2, 1.0),
            beta: pid(g.beta_p, g.beta_i, 0.1, 0.5),
            course: pid(g.course_p, g.course_i, 0.3, bank),
            climb: pid(g.climb_p, g.climb_i, 0.15, 0.6),
            speed: pid(g.speed_p, g.speed_i, 2.0, 10.0),
            yaw_lowpass_radps: 0.0,
            v_stall_mps: model.stall_speed_mps(),
            attitude_cmd_rad: (0.0, 0.0),
        }
    }

    /// Clears the integrators and filters.
    pub fn reset(&mut self) {
        for p in [
            &mut self.roll,
            &mut self.pitch,
            &mut self.beta,
            &mut self.course,
            &mut self.climb,
            &mut self.speed,
        ] {
            p.reset();
        }
        self.yaw_lowpass_radps = 0.0;
    }

    /// The lowest airspeed the autopilot will command, m/s.
    pub fn airspeed_floor_mps(&self) -> Real {
        self.gains
            .airspeed_min_mps
            .max(self.gains.stall_margin * self.v_stall_mps)
    }

    /// An airspeed command limited to [floor, max], m/s.
    pub fn limit_airspeed(&self, v_mps: Real) -> Real {
        let v = if v_mps.is_finite() {
            v_mps
        } else {
            self.gains.airspeed_cruise_mps
        };
        v.clamp(
            self.airspeed_floor_mps(),
            self.gains.airspeed_max_mps.max(self.airspeed_floor_mps()),
        )
    }

    /// Level-flight angle of attack at airspeed `va` and a bank whose
    /// cosine is `cos_phi` (attached-flow lift slope), rad, kept below the
    /// stall angle.
    fn alpha_level(model: &FixedWingModel, va: Real, cos_phi: Real) -> Real {
        let a = &model.aero;
        let qs = 0.5 * model.air_density_kg_m3 * va.max(5.0).powi(2) * model.wing_area_m2;
        let cl = model.body.mass_kg * model.body.gravity_mps2 / (qs * cos_phi.max(0.3));
        ((cl - a.c_l0) / a.c_l_alpha).clamp(-0.2, 0.8 * a.stall_alpha_rad)
    }

    /// One update over `dt_s`: actuator commands for `target`.
    pub fn update(
        &mut self,
        model: &FixedWingModel,
        s: &FixedWingState,
        wind_ned_mps: &Vector3,
        target: &FwTarget,
        dt_s: Real,
    ) -> Surfaces {
        self.update_with(model, &model.consts(), s, wind_ned_mps, target, dt_s)
    }

    /// [`FixedWingController::update`] with the model's constants `k`
    /// already worked out ([`FixedWingModel::consts`], or a cache of
    /// them): the same commands.
    pub(crate) fn update_with(
        &mut self,
        model: &FixedWingModel,
        k: &Consts,
        s: &FixedWingState,
        wind_ned_mps: &Vector3,
        target: &FwTarget,
        dt_s: Real,
    ) -> Surfaces {
        // α is not needed here: no atan2.
        let air = FixedWingModel::air_frd_mps(&s.body, wind_ned_mps);
        let va = air.norm();
        let att = s.body.attitude();
        // Roll and pitch as `euler_angles` gives them; the yaw (one more
        // atan2) only where it is used.
        let (phi, theta, yaw) = roll_pitch_lazy_yaw(&att);
        // `vel_ned_mps`, with the attitude already normalised.
        let vel = att * s.body.vel_frd_mps;
        let grav = model.body.gravity_mps2;
        let phi_c = self.bank_cmd(target.lateral, &vel, va, grav, yaw, dt_s);
        // sin φ and cos φ in one call (the same values as sin and cos).
        let (sin_phi, cos_phi) = phi.sin_cos();
        let alpha_ff = Self::alpha_level(model, va, cos_phi);
        let (theta_c, climb_cmd) =
            self.pitch_cmd(target.longitudinal, s, -vel.z, va, alpha_ff, dt_s);
        self.attitude_cmd_rad = (phi_c, theta_c);
        let flight = Attitude {
            phi,
            theta,
            sin_phi,
            cos_phi,
            alpha_ff,
            va,
        };
        let (da, de, dr) = self.surface_cmds(model, s, &air, &flight, (phi_c, theta_c), dt_s);
        let dt_cmd = self.throttle_cmd(model, k, target.speed, va, alpha_ff, climb_cmd, dt_s);
        model.clamp_surfaces(&Surfaces {
            elevator_rad: de,
            aileron_rad: da,
            rudder_rad: dr,
            throttle: dt_cmd,
        })
    }

    /// Lateral: course → bank (coordinated-turn feed-forward), or the roll
    /// given, within the bank limit.
    #[inline]
    fn bank_cmd(
        &mut self,
        lateral: Lateral,
        vel: &Vector3,
        va: Real,
        grav: Real,
        yaw: impl Fn() -> Real,
        dt_s: Real,
    ) -> Real {
        let bank_max = self.gains.bank_max_deg.to_radians();
        match lateral {
            Lateral::Course {
                course_rad,
                turn_rate_ff_radps,
            } => {
                let gs = vel.xy().norm();
                let chi = if gs > 2.0 {
                    lanes_fn::atan2(vel.y, vel.x)
                } else {
                    yaw()
                };
                let err = wrap_pi(course_rad - chi);
                let ff = lanes_fn::atan(gs.max(va) * turn_rate_ff_radps / grav);
                // The PID sees the wrapped error as setpoint − 0.
                self.course.update(err, 0.0, ff, dt_s)
            }
            Lateral::Roll(r) => {
                self.course.reset();
                r
            }
        }
        .clamp(-bank_max, bank_max)
    }

    /// Longitudinal: altitude → climb rate → pitch, or the pitch given,
    /// within the pitch limits; with the climb rate commanded (0 for a
    /// pitch target).
    #[inline]
    fn pitch_cmd(
        &mut self,
        longitudinal: Longitudinal,
        s: &FixedWingState,
        climb_now: Real,
        va: Real,
        alpha_ff: Real,
        dt_s: Real,
    ) -> (Real, Real) {
        let g = &self.gains;
        let theta_lim = (g.pitch_min_deg.to_radians(), g.pitch_max_deg.to_radians());
        let mut climb_cmd = 0.0;
        let theta_c = match longitudinal {
            Longitudinal::Pitch(t) => {
                self.climb.reset();
                t
            }
            lon => {
                let hdot_c = match lon {
                    Longitudinal::AltitudeDown(z) => g.alt_p * (s.body.pos_ned_m.z - z),
                    Longitudinal::ClimbRate(c) => c,
                    Longitudinal::Pitch(_) => 0.0,
                }
                .clamp(-g.sink_rate_max_mps, g.climb_rate_max_mps);
                climb_cmd = hdot_c;
                let gamma_c = (hdot_c / va.max(5.0)).clamp(-0.5, 0.5).asin();
                self.climb
                    .update(hdot_c, climb_now, gamma_c + alpha_ff, dt_s)
            }
        }
        .clamp(theta_lim.0, theta_lim.1);
        (theta_c, climb_cmd)
    }

    /// The CAS and SAS loops: aileron, elevator and rudder for the
    /// commanded bank and pitch `(phi_c, theta_c)`.
    #[inline]
    fn surface_cmds(
        &mut self,
        model: &FixedWingModel,
        s: &FixedWingState,
        air: &Vector3,
        f: &Attitude,
        (phi_c, theta_c): (Real, Real),
        dt_s: Real,
    ) -> (Real, Real, Real) {
        let g = self.gains;
        let w = s.body.rates_frd_radps;
        let grav = model.body.gravity_mps2;
        // CAS + SAS, roll: PI on attitude, damper on p.
        let da = self.roll.update(phi_c, f.phi, 0.0, dt_s) - g.roll_damper * w.x;
        // CAS + SAS, pitch: trim elevator feed-forward, PI on attitude,
        // damper on q minus the steady pitch rate of a coordinated turn.
        let a = &model.aero;
        let de_ff = -(a.c_m0 + a.c_m_alpha * f.alpha_ff) / a.c_m_de;
        // tan φ as sin φ / cos φ: the two are at hand.
        let q_turn = grav / f.va.max(5.0) * f.sin_phi * (f.sin_phi / f.cos_phi);
        let u_theta = self.pitch.update(theta_c, f.theta, 0.0, dt_s);
        let de = de_ff - u_theta + g.pitch_damper * (w.y - q_turn);
        // SAS, yaw: washed-out yaw-rate damper; sideslip to zero by rudder.
        let tau = g.yaw_washout_s.max(1e-3);
        self.yaw_lowpass_radps += (w.z - self.yaw_lowpass_radps) * (dt_s / tau).min(1.0);
        let r_wo = w.z - self.yaw_lowpass_radps;
        let dr = g.yaw_damper * r_wo
            + self
                .beta
                .update(0.0, FixedWingModel::sideslip_rad(air, f.va), 0.0, dt_s);
        (da, de, dr)
    }

    /// Speed: the throttle given, or thrust for drag + climb +
    /// acceleration through the propeller model.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn throttle_cmd(
        &mut self,
        model: &FixedWingModel,
        k: &Consts,
        speed: Speed,
        va: Real,
        alpha_ff: Real,
        climb_cmd: Real,
        dt_s: Real,
    ) -> Real {
        match speed {
            Speed::Throttle(t) => {
                self.speed.reset();
                t
            }
            Speed::Airspeed(v) => {
                let v_c = self.limit_airspeed(v);
                let cd = model.drag_coeff_with(k, alpha_ff);
                let qs = 0.5 * model.air_density_kg_m3 * va * va * model.wing_area_m2;
                let m = model.body.mass_kg;
                let grav = model.body.gravity_mps2;
                let ff = (qs * cd + m * grav * (climb_cmd / va.max(5.0)).clamp(-0.5, 0.5)) / m;
                let acc = self.speed.update(v_c, va, ff, dt_s);
                model.throttle_for_thrust_with(k, va, m * acc)
            }
        }
    }
}

/// The attitude and air of one update, as the inner loops read them.
struct Attitude {
    /// Roll, rad.
    phi: Real,
    /// Pitch, rad.
    theta: Real,
    /// sin of the roll.
    sin_phi: Real,
    /// cos of the roll.
    cos_phi: Real,
    /// The angle of attack of level flight at this bank, rad.
    alpha_ff: Real,
    /// The airspeed, m/s.
    va: Real,
}

/// Roll and pitch of `att` as [`UnitQuaternion::euler_angles`] gives them
/// (the same rotation matrix, the same branches), and its yaw as a closure,
/// for a caller that needs it only sometimes. Away from ±90° of pitch the
/// roll and yaw are the atan2 of the matrix entries themselves: nalgebra
/// divides both by cos θ > 0 first, which changes no angle (only its last
/// bit, sometimes) and costs a cosine and four divisions; and there the
/// atan2 is the planes' lanes' (within two ulps of libm's, for half its
/// instructions).
fn roll_pitch_lazy_yaw(att: &UnitQuaternion) -> (Real, Real, impl Fn() -> Real) {
    let r = att.to_rotation_matrix().into_inner();
    let (roll, pitch, yaw) = if r[(2, 0)].abs() < 1.0 {
        let pitch = -r[(2, 0)].asin();
        let roll = lanes_fn::atan2(r[(2, 1)], r[(2, 2)]);
        (roll, pitch, Some((r[(1, 0)], r[(0, 0)])))
    } else if r[(2, 0)] <= -1.0 {
        (
            r[(0, 1)].atan2(r[(0, 2)]),
            std::f64::consts::FRAC_PI_2,
            None,
        )
    } else {
        (
            -r[(0, 1)].atan2(-r[(0, 2)]),
            -std::f64::consts::FRAC_PI_2,
            None,
        )
    };
    (roll, pitch, move || {
        yaw.map_or(0.0, |(y, x)| lanes_fn::atan2(y, x))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Roll, pitch and yaw agree with nalgebra's `euler_angles` to a few
    /// ulp over attitudes all round the sphere (pitch up to 89.9°), and at
    /// ±90° (the pitch exactly, the roll within two ulps: its atan2 is the
    /// lanes').
    #[test]
    fn roll_pitch_yaw_are_the_euler_angles() {
        let mut worst: Real = 0.0;
        for i in 0..40 {
            for j in 0..=40 {
                for k in 0..8 {
                    let roll = -3.1 + Real::from(i) * 0.155;
                    let pitch = (-1.0 + Real::from(j) / 20.0) * 89.9_f64.to_radians();
                    let yaw = -3.0 + Real::from(k) * 0.8;
                    let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
                    let (r0, p0, y0) = q.euler_angles();
                    let (r1, p1, y1) = roll_pitch_lazy_yaw(&q);
                    assert_eq!(p1.to_bits(), p0.to_bits(), "pitch is the same asin");
                    for (a, b) in [(r1, r0), (y1(), y0)] {
                        worst = worst.max(wrap_pi(a - b).abs());
                    }
                }
            }
        }
        assert!(worst < 2e-15, "worst difference {worst:e} rad");
        for pitch in [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2] {
            let q = UnitQuaternion::from_euler_angles(0.3, pitch, -0.2);
            let (r0, p0, _) = q.euler_angles();
            let (r1, p1, _) = roll_pitch_lazy_yaw(&q);
            assert_eq!(p1.to_bits(), p0.to_bits());
            assert!(r1.to_bits().abs_diff(r0.to_bits()) <= 2, "{r1} {r0}");
        }
    }
}
