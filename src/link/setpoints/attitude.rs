//! Direct control: SET_ATTITUDE_TARGET as an attitude target and
//! MANUAL_CONTROL as stick positions, non-finite or out-of-range fields
//! refused.

use crate::link::dialect::*;
use crate::math::{Quaternion, UnitQuaternion, Vector3};
use crate::vehicle::{AttitudeTarget, Command};

/// SET_ATTITUDE_TARGET type-mask bits.
pub(super) mod att_mask {
    pub const ROLL_RATE_IGNORE: u8 = 1;
    pub const PITCH_RATE_IGNORE: u8 = 2;
    pub const YAW_RATE_IGNORE: u8 = 4;
    pub const ATTITUDE_IGNORE: u8 = 128;
}

/// A SET_ATTITUDE_TARGET as an attitude target, or None when a used field
/// is not finite, the quaternion is degenerate, or everything is masked.
/// When the attitude is masked (bit 7) the quaternion is not looked at
/// (clients send all zeros there, which must not be normalised).
pub fn attitude_target(m: &SET_ATTITUDE_TARGET_DATA) -> Option<AttitudeTarget> {
    let bits = m.type_mask.bits();
    let attitude = if bits & att_mask::ATTITUDE_IGNORE != 0 {
        None
    } else {
        let q = Quaternion::new(
            f64::from(m.q[0]),
            f64::from(m.q[1]),
            f64::from(m.q[2]),
            f64::from(m.q[3]),
        );
        let n = q.norm();
        if !n.is_finite() || n < 0.5 {
            return None;
        }
        Some(UnitQuaternion::new_normalize(q))
    };
    let rate_bits =
        att_mask::ROLL_RATE_IGNORE | att_mask::PITCH_RATE_IGNORE | att_mask::YAW_RATE_IGNORE;
    let rates = if bits & rate_bits == rate_bits {
        None
    } else {
        let pick = |bit: u8, v: f32| {
            if bits & bit != 0 { 0.0 } else { f64::from(v) }
        };
        let r = Vector3::new(
            pick(att_mask::ROLL_RATE_IGNORE, m.body_roll_rate),
            pick(att_mask::PITCH_RATE_IGNORE, m.body_pitch_rate),
            pick(att_mask::YAW_RATE_IGNORE, m.body_yaw_rate),
        );
        if !r.iter().all(|x| x.is_finite()) {
            return None;
        }
        Some(r)
    };
    if attitude.is_none() && rates.is_none() {
        return None;
    }
    let thrust = f64::from(m.thrust);
    if !thrust.is_finite() {
        return None;
    }
    Some(AttitudeTarget {
        attitude,
        rates_frd_radps: rates,
        thrust: thrust.clamp(0.0, 1.0),
    })
}

/// Full deflection of a MANUAL_CONTROL axis.
const STICK_FULL: f64 = 1000.0;

/// A MANUAL_CONTROL axis with this value is not in use (centred).
const STICK_UNUSED: i16 = i16::MAX;

/// A MANUAL_CONTROL as normalised sticks: x (pitch, forward positive), y
/// (roll, right positive) and r (yaw, clockwise positive) −1000..1000,
/// z (throttle) 0..1000 as PX4 and MAVSDK send it (500 centred); an axis
/// at INT16_MAX is unused (centred). None for a value out of range.
pub fn manual_control(m: &MANUAL_CONTROL_DATA) -> Option<Command> {
    let axis = |v: i16, centre: f64, lo: f64| -> Option<f64> {
        if v == STICK_UNUSED {
            return Some(centre);
        }
        let v = f64::from(v);
        (lo..=STICK_FULL).contains(&v).then_some(v / STICK_FULL)
    };
    let c = Command::Sticks {
        roll: axis(m.y, 0.0, -STICK_FULL)?,
        pitch: axis(m.x, 0.0, -STICK_FULL)?,
        throttle: axis(m.z, 0.5, 0.0)?,
        yaw: axis(m.r, 0.0, -STICK_FULL)?,
    };
    c.within_bounds().then_some(c)
}
