//! The commands that start a behaviour or change a setting: orbit
//! (MAV_CMD_DO_ORBIT), FOLLOW_TARGET, MAV_CMD_CONDITION_YAW and
//! MAV_CMD_DO_CHANGE_SPEED.

use super::reposition;
use crate::env::geodesy::{GeoPoint, LocalFrame};
use crate::link::dialect::*;
use crate::math::{Real, Vector3, wrap_pi};
use crate::vehicle::{Command, FollowTarget, Orbit, OrbitYaw};

/// The orbit speed when DO_ORBIT leaves it unset, m/s (PX4 MC_ORBIT_V
/// default... 1 m/s is PX4's minimum; 3 m/s its typical).
pub const ORBIT_DEFAULT_SPEED_MPS: Real = 3.0;

/// The orbit radius when DO_ORBIT leaves it unset, m (PX4 MC_ORBIT_RAD_MAX
/// is the bound; 10 m is PX4's default radius).
pub const ORBIT_DEFAULT_RADIUS_M: Real = 10.0;

/// MAV_CMD_DO_ORBIT (p1 radius, positive clockwise; p2 tangential
/// velocity; p3 ORBIT_YAW_BEHAVIOUR; p5/p6 or x/y the centre, NaN or 0/0
/// the current position; p7 or z the altitude, NaN the current one) as an
/// orbit, or None when it cannot be understood.
pub fn orbit(
    p: [f32; 7],
    int_frame: Option<(MavFrame, i32, i32, f32)>,
    frame: &LocalFrame,
    home_down_m: Real,
    current_ned_m: Vector3,
) -> Option<Command> {
    // The centre and altitude as DO_REPOSITION reads them.
    let Command::Reposition { pos_ned_m, .. } = reposition(
        [0.0, 0.0, 0.0, f32::NAN, p[4], p[5], p[6]],
        int_frame,
        frame,
        home_down_m,
        current_ned_m,
    )?
    else {
        return None;
    };
    let radius = if p[0].is_nan() {
        ORBIT_DEFAULT_RADIUS_M
    } else {
        f64::from(p[0])
    };
    let mut speed = if p[1].is_nan() {
        ORBIT_DEFAULT_SPEED_MPS
    } else {
        f64::from(p[1])
    };
    // A negative velocity flies the other way (as PX4).
    let radius = if speed < 0.0 { -radius } else { radius };
    speed = speed.abs();
    let yaw = match p[2] {
        v if v.is_nan() => OrbitYaw::TowardsCentre,
        0.0 => OrbitYaw::TowardsCentre,
        1.0 => OrbitYaw::Initial,
        2.0 => OrbitYaw::Uncontrolled,
        3.0 => OrbitYaw::Tangent,
        4.0 => OrbitYaw::Sticks,
        _ => return None,
    };
    let c = Command::Orbit(Orbit {
        centre_ned_m: pos_ned_m,
        radius_m: radius,
        speed_mps: speed,
        yaw,
    });
    c.within_bounds().then_some(c)
}

/// A FOLLOW_TARGET (degE7 position, AMSL altitude, NED velocity) as a
/// follow target, or None when it cannot be understood.
pub fn follow_target(m: &FOLLOW_TARGET_DATA, frame: &LocalFrame) -> Option<Command> {
    let (la, lo) = (f64::from(m.lat) * 1e-7, f64::from(m.lon) * 1e-7);
    if la.abs() > 90.0 || lo.abs() > 180.0 || !m.alt.is_finite() {
        return None;
    }
    let pos = frame.to_ned(&GeoPoint {
        lat_deg: la,
        lon_deg: lo,
        alt_msl_m: f64::from(m.alt),
    });
    let vel = if m.vel.iter().all(|v| v.is_finite()) {
        Vector3::new(
            f64::from(m.vel[0]),
            f64::from(m.vel[1]),
            f64::from(m.vel[2]),
        )
    } else {
        Vector3::zeros()
    };
    let c = Command::FollowTarget(FollowTarget {
        pos_ned_m: pos,
        vel_ned_mps: vel,
    });
    c.within_bounds().then_some(c)
}

/// A MAV_CMD_CONDITION_YAW (p1 the angle, 0…360°; p3 the direction of a
/// relative turn, −1 counter-clockwise, else clockwise; p4 1 relative, 0
/// absolute) as the heading to hold, from the heading `yaw_now_rad`; None
/// outside those ranges (ArduCopter answers FAILED: GCS_Mavlink.cpp).
pub fn condition_yaw(p: [f32; 7], yaw_now_rad: Real) -> Option<Command> {
    let (angle, dir, rel) = (f64::from(p[0]), f64::from(p[2]), f64::from(p[3]));
    if !(angle.is_finite() && (0.0..=360.0).contains(&angle)) || !(rel == 0.0 || rel == 1.0) {
        return None;
    }
    let yaw = if rel == 1.0 {
        let sign = if dir < 0.0 { -1.0 } else { 1.0 };
        yaw_now_rad + sign * angle.to_radians()
    } else {
        angle.to_radians()
    };
    Some(Command::Heading {
        yaw_rad: wrap_pi(yaw),
    })
}

/// What a DO_CHANGE_SPEED asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpeedRequest {
    /// Change the cruise speed (None: back to the airframe default).
    Change(Command),
    /// p2 = −1: no change.
    NoChange,
    /// Not a usable speed.
    Invalid,
}

/// A MAV_CMD_DO_CHANGE_SPEED: p2 is the speed in m/s, −1 means no change
/// and −2 the airframe default; p1 2 or 3 (climb, descent speed) leaves
/// the cruise speed as it is.
pub fn change_speed(p: [f32; 7]) -> SpeedRequest {
    let v = f64::from(p[1]);
    // Speed types 2 and 3 (SPEED_TYPE_CLIMB_SPEED, _DESCENT_SPEED) set
    // vertical speeds, not the cruise speed.
    let vertical = p[0] == 2.0 || p[0] == 3.0;
    if vertical && v.is_finite() {
        SpeedRequest::NoChange
    } else if !v.is_finite() {
        SpeedRequest::Invalid
    } else if (v + 1.0).abs() < 1e-6 {
        SpeedRequest::NoChange
    } else if (v + 2.0).abs() < 1e-6 {
        SpeedRequest::Change(Command::ChangeSpeed { speed_mps: None })
    } else if v > 0.0 {
        SpeedRequest::Change(Command::ChangeSpeed { speed_mps: Some(v) })
    } else {
        SpeedRequest::Invalid
    }
}
