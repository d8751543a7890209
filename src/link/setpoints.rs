//! Decoders of the setpoint messages and commands every vehicle kind
//! understands: SET_ATTITUDE_TARGET, SET_POSITION_TARGET_LOCAL_NED and
//! _GLOBAL_INT,
//! MAV_CMD_DO_REPOSITION and MAV_CMD_DO_CHANGE_SPEED. They turn MAVLink
//! scaling (degE7, frames, type masks) into neutral [`Command`] values and
//! reject non-finite fields, so NaN never reaches a vehicle.

// The non-INT global frames are deprecated in common.xml but still sent.
#![allow(deprecated)]

use crate::env::geodesy::{GeoPoint, LocalFrame};
use crate::link::dialect::*;
use crate::math::{Quaternion, Real, UnitQuaternion, Vector3, wrap_pi};
use crate::vehicle::{Agent, AttitudeTarget, Command, FollowTarget, Orbit, OrbitYaw, Setpoint};

/// SET_POSITION_TARGET_LOCAL_NED and _GLOBAL_INT type-mask bits (set =
/// ignore the field).
pub mod pos_mask {
    use crate::link::dialect::PositionTargetTypemask as M;

    /// Ignore x (north, or latitude).
    pub const X_IGNORE: u16 = M::POSITION_TARGET_TYPEMASK_X_IGNORE.bits();
    /// Ignore y (east, or longitude).
    pub const Y_IGNORE: u16 = M::POSITION_TARGET_TYPEMASK_Y_IGNORE.bits();
    /// Ignore z (down, or altitude).
    pub const Z_IGNORE: u16 = M::POSITION_TARGET_TYPEMASK_Z_IGNORE.bits();
    /// Ignore vx.
    pub const VX_IGNORE: u16 = M::POSITION_TARGET_TYPEMASK_VX_IGNORE.bits();
    /// Ignore vy.
    pub const VY_IGNORE: u16 = M::POSITION_TARGET_TYPEMASK_VY_IGNORE.bits();
    /// Ignore vz.
    pub const VZ_IGNORE: u16 = M::POSITION_TARGET_TYPEMASK_VZ_IGNORE.bits();
    /// Ignore the yaw.
    pub const YAW_IGNORE: u16 = M::POSITION_TARGET_TYPEMASK_YAW_IGNORE.bits();
    /// Ignore the yaw rate.
    pub const YAW_RATE_IGNORE: u16 = M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE.bits();
}

/// SET_ATTITUDE_TARGET type-mask bits.
mod att_mask {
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

/// How an altitude in a global frame is measured.
fn altitude_down_m(
    frame_id: MavFrame,
    lat_deg: Real,
    lon_deg: Real,
    alt_m: Real,
    frame: &LocalFrame,
    home_down_m: Real,
) -> Option<Real> {
    use MavFrame::*;
    match frame_id {
        MAV_FRAME_GLOBAL | MAV_FRAME_GLOBAL_INT => Some(
            frame
                .to_ned(&GeoPoint {
                    lat_deg,
                    lon_deg,
                    alt_msl_m: alt_m,
                })
                .z,
        ),
        // Terrain is flat at home height here, so terrain-relative equals
        // home-relative.
        MAV_FRAME_GLOBAL_RELATIVE_ALT
        | MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        | MAV_FRAME_GLOBAL_TERRAIN_ALT
        | MAV_FRAME_GLOBAL_TERRAIN_ALT_INT => Some(home_down_m - alt_m),
        _ => None,
    }
}

/// The NED north/east of a latitude/longitude, m.
fn ne_of(lat_deg: Real, lon_deg: Real, frame: &LocalFrame) -> (Real, Real) {
    let p = frame.to_ned(&GeoPoint {
        lat_deg,
        lon_deg,
        alt_msl_m: frame.origin().alt_msl_m,
    });
    (p.x, p.y)
}

/// A SET_POSITION_TARGET_GLOBAL_INT as a setpoint (positions converted
/// through `frame`; relative and terrain altitudes measured from
/// `home_down_m`), or None for a non-finite used field or another frame.
pub fn global_setpoint(
    m: &SET_POSITION_TARGET_GLOBAL_INT_DATA,
    frame: &LocalFrame,
    home_down_m: Real,
) -> Option<Setpoint> {
    let bits = m.type_mask.bits();
    let ignore = |bit: u16| bits & bit != 0;
    let pick = |bit: u16, v: f32| {
        if ignore(bit) {
            None
        } else {
            Some(f64::from(v))
        }
    };
    let lat = f64::from(m.lat_int) * 1e-7;
    let lon = f64::from(m.lon_int) * 1e-7;
    let alt = f64::from(m.alt);
    let uses_latlon = !(ignore(pos_mask::X_IGNORE) && ignore(pos_mask::Y_IGNORE));
    if uses_latlon && crate::env::bounds::check_lat_lon(lat, lon).is_err() {
        return None;
    }
    let (n, e) = ne_of(lat, lon, frame);
    let z = if ignore(pos_mask::Z_IGNORE) {
        None
    } else {
        if !alt.is_finite() {
            return None;
        }
        Some(altitude_down_m(
            m.coordinate_frame,
            lat,
            lon,
            alt,
            frame,
            home_down_m,
        )?)
    };
    // Reject unsupported frames even when the altitude is masked.
    altitude_down_m(m.coordinate_frame, lat, lon, 0.0, frame, home_down_m)?;
    let sp = Setpoint {
        pos_ned_m: [
            if ignore(pos_mask::X_IGNORE) {
                None
            } else {
                Some(n)
            },
            if ignore(pos_mask::Y_IGNORE) {
                None
            } else {
                Some(e)
            },
            z,
        ],
        vel_ned_mps: [
            pick(pos_mask::VX_IGNORE, m.vx),
            pick(pos_mask::VY_IGNORE, m.vy),
            pick(pos_mask::VZ_IGNORE, m.vz),
        ],
        yaw_rad: pick(pos_mask::YAW_IGNORE, m.yaw),
        yaw_rate_radps: pick(pos_mask::YAW_RATE_IGNORE, m.yaw_rate),
    };
    sp.is_finite().then_some(sp)
}

/// A guided go-to (a MISSION_ITEM_INT or MISSION_ITEM with current = 2, as
/// MAVProxy's `guided` and Mission Planner's "fly to here" send it) as a
/// position setpoint: latitude and longitude in degE7, the altitude in the
/// meaning of `frame_id`. None for a position out of range, a non-finite
/// altitude or a frame that is not global.
pub fn guided_goto(
    frame_id: MavFrame,
    lat_e7: i32,
    lon_e7: i32,
    alt_m: f32,
    frame: &LocalFrame,
    home_down_m: Real,
) -> Option<Setpoint> {
    let (lat, lon, alt) = (
        f64::from(lat_e7) * 1e-7,
        f64::from(lon_e7) * 1e-7,
        f64::from(alt_m),
    );
    if crate::env::bounds::check_lat_lon(lat, lon).is_err() || !alt.is_finite() {
        return None;
    }
    let (n, e) = ne_of(lat, lon, frame);
    let z = altitude_down_m(frame_id, lat, lon, alt, frame, home_down_m)?;
    crate::env::bounds::check_ned(&crate::math::Vector3::new(n, e, z)).ok()?;
    Some(Setpoint {
        pos_ned_m: [Some(n), Some(e), Some(z)],
        ..Setpoint::default()
    })
}

/// A SET_POSITION_TARGET_LOCAL_NED as a setpoint, or None when a used field
/// is not finite or the frame is not supported.
pub fn local_setpoint(sp: &SET_POSITION_TARGET_LOCAL_NED_DATA, agent: &Agent) -> Option<Setpoint> {
    let m = sp.type_mask.bits();
    let ignore = |bit: u16| m & bit != 0;
    let pick = |bit: u16, v: f32| {
        if ignore(bit) {
            None
        } else {
            Some(f64::from(v))
        }
    };
    let mut out = Setpoint {
        pos_ned_m: [
            pick(pos_mask::X_IGNORE, sp.x),
            pick(pos_mask::Y_IGNORE, sp.y),
            pick(pos_mask::Z_IGNORE, sp.z),
        ],
        vel_ned_mps: [
            pick(pos_mask::VX_IGNORE, sp.vx),
            pick(pos_mask::VY_IGNORE, sp.vy),
            pick(pos_mask::VZ_IGNORE, sp.vz),
        ],
        yaw_rad: pick(pos_mask::YAW_IGNORE, sp.yaw),
        yaw_rate_radps: pick(pos_mask::YAW_RATE_IGNORE, sp.yaw_rate),
    };
    if !out.is_finite() {
        return None;
    }
    let yaw = agent.attitude().euler_angles().2;
    let rot = |v: [Option<Real>; 3]| -> [Option<Real>; 3] {
        // Body-NED: x forward, y right in the heading frame, z down.
        let x = v[0].unwrap_or(0.0);
        let y = v[1].unwrap_or(0.0);
        let r = Vector3::new(
            x * yaw.cos() - y * yaw.sin(),
            x * yaw.sin() + y * yaw.cos(),
            0.0,
        );
        [v[0].or(v[1]).map(|_| r.x), v[0].or(v[1]).map(|_| r.y), v[2]]
    };
    match sp.coordinate_frame {
        MavFrame::MAV_FRAME_LOCAL_NED => {
            // The vehicle's own frame: positions from its local origin.
            let o = agent.local_origin_ned_m();
            for i in 0..3 {
                out.pos_ned_m[i] = out.pos_ned_m[i].map(|v| o[i] + v);
            }
        }
        MavFrame::MAV_FRAME_LOCAL_OFFSET_NED => {
            let p = agent.pos_ned_m();
            for i in 0..3 {
                out.pos_ned_m[i] = out.pos_ned_m[i].map(|d| p[i] + d);
            }
        }
        MavFrame::MAV_FRAME_BODY_NED | MavFrame::MAV_FRAME_BODY_OFFSET_NED => {
            let p = agent.pos_ned_m();
            let d = rot(out.pos_ned_m);
            for i in 0..3 {
                out.pos_ned_m[i] = d[i].map(|d| p[i] + d);
            }
            out.vel_ned_mps = rot(out.vel_ned_mps);
            if sp.coordinate_frame == MavFrame::MAV_FRAME_BODY_OFFSET_NED {
                out.yaw_rad = out.yaw_rad.map(|y| wrap_pi(yaw + y));
            }
        }
        _ => return None,
    }
    Some(out)
}

/// A MAV_CMD_DO_REPOSITION (params `p`; `int_frame` holds the COMMAND_INT
/// frame and its degE7 x, y and z) as a reposition, or None when it cannot
/// be understood. Latitude/longitude NaN (COMMAND_LONG) or 0/0 (COMMAND_INT)
/// keep the current position, altitude NaN keeps the current altitude; a
/// COMMAND_LONG altitude is AMSL; p4 is the yaw (rad, NaN keeps it).
pub fn reposition(
    p: [f32; 7],
    int_frame: Option<(MavFrame, i32, i32, f32)>,
    frame: &LocalFrame,
    home_down_m: Real,
    current_ned_m: Vector3,
) -> Option<Command> {
    let (frame_id, lat, alt) = match int_frame {
        Some((f, x, y, z)) => {
            let ll = if x == 0 && y == 0 {
                None
            } else {
                Some((f64::from(x) * 1e-7, f64::from(y) * 1e-7))
            };
            (f, ll, f64::from(z))
        }
        None => {
            let ll = if p[4].is_nan() || p[5].is_nan() {
                None
            } else {
                Some((f64::from(p[4]), f64::from(p[5])))
            };
            (MavFrame::MAV_FRAME_GLOBAL, ll, f64::from(p[6]))
        }
    };
    let (n, e) = match lat {
        Some((la, lo))
            if la.is_finite() && lo.is_finite() && la.abs() <= 90.0 && lo.abs() <= 180.0 =>
        {
            ne_of(la, lo, frame)
        }
        Some(_) => return None,
        None => (current_ned_m.x, current_ned_m.y),
    };
    let (la, lo) = lat.unwrap_or_else(|| {
        let g = frame.to_geo(&current_ned_m);
        (g.lat_deg, g.lon_deg)
    });
    let z = if alt.is_nan() {
        current_ned_m.z
    } else if alt.is_finite() {
        altitude_down_m(frame_id, la, lo, alt, frame, home_down_m)?
    } else {
        return None;
    };
    let yaw = f64::from(p[3]);
    let yaw_rad = if yaw.is_nan() {
        None
    } else if yaw.is_finite() {
        Some(yaw)
    } else {
        return None;
    };
    Some(Command::Reposition {
        pos_ned_m: Vector3::new(n, e, z),
        yaw_rad,
    })
}

/// A COMMAND_INT's frame and position as PX4 reads them: its receiver
/// copies z into param7 whatever the frame (`mavlink_receiver.cpp`,
/// `handle_message_command_int`), and the navigator takes param7 of
/// DO_ORBIT as an altitude above mean sea level, so a relative frame's z
/// is AMSL too. A relative or terrain z below home's AMSL altitude can
/// only be meant as relative (MAVProxy and hand-written scripts) and is
/// read that way.
pub fn px4_command_int_frame(
    int_frame: Option<(MavFrame, i32, i32, f32)>,
    frame: &LocalFrame,
) -> Option<(MavFrame, i32, i32, f32)> {
    use MavFrame::*;
    int_frame.map(|(f, x, y, z)| match f {
        MAV_FRAME_GLOBAL_RELATIVE_ALT
        | MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        | MAV_FRAME_GLOBAL_TERRAIN_ALT
        | MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
            if f64::from(z) >= frame.origin().alt_msl_m =>
        {
            (MAV_FRAME_GLOBAL_INT, x, y, z)
        }
        _ => (f, x, y, z),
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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn frame() -> LocalFrame {
        LocalFrame::new(GeoPoint {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_msl_m: 488.0,
        })
    }

    #[test]
    fn masked_zero_quaternion_is_not_normalised() {
        let m = SET_ATTITUDE_TARGET_DATA {
            q: [0.0; 4],
            body_roll_rate: 0.3,
            thrust: 0.6,
            type_mask: AttitudeTargetTypemask::from_bits_truncate(128 | 2 | 4),
            ..SET_ATTITUDE_TARGET_DATA::default()
        };
        let t = attitude_target(&m).expect("rates-only target");
        assert!(t.attitude.is_none());
        let r = t.rates_frd_radps.expect("rates");
        assert_relative_eq!(r.x, 0.3, epsilon = 1e-6);
        assert_eq!(r.y, 0.0);
        assert_relative_eq!(t.thrust, 0.6, epsilon = 1e-6);
    }

    #[test]
    fn attitude_target_rejects_zero_quaternion_and_nan() {
        let m = SET_ATTITUDE_TARGET_DATA {
            q: [0.0; 4],
            type_mask: AttitudeTargetTypemask::from_bits_truncate(7),
            ..SET_ATTITUDE_TARGET_DATA::default()
        };
        assert!(attitude_target(&m).is_none());
        let q = UnitQuaternion::from_euler_angles(0.5, 0.1, 1.0);
        let m = SET_ATTITUDE_TARGET_DATA {
            q: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
            thrust: f32::NAN,
            type_mask: AttitudeTargetTypemask::from_bits_truncate(7),
            ..SET_ATTITUDE_TARGET_DATA::default()
        };
        assert!(attitude_target(&m).is_none());
        let ok = SET_ATTITUDE_TARGET_DATA { thrust: 0.5, ..m };
        let t = attitude_target(&ok).expect("attitude");
        let (r, p, y) = t.attitude.expect("attitude").euler_angles();
        assert_relative_eq!(r, 0.5, epsilon = 1e-6);
        assert_relative_eq!(p, 0.1, epsilon = 1e-6);
        assert_relative_eq!(y, 1.0, epsilon = 1e-6);
        assert!(t.rates_frd_radps.is_none());
    }

    #[test]
    fn global_setpoint_frames() {
        let f = frame();
        let target = f.to_geo(&Vector3::new(300.0, -400.0, 0.0));
        let base = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: (target.lat_deg * 1e7).round() as i32,
            lon_int: (target.lon_deg * 1e7).round() as i32,
            alt: 50.0,
            type_mask: PositionTargetTypemask::from_bits_truncate(0b1111_1111_1000),
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            ..SET_POSITION_TARGET_GLOBAL_INT_DATA::default()
        };
        let sp = global_setpoint(&base, &f, 0.0).expect("relative");
        assert!((sp.pos_ned_m[0].unwrap() - 300.0).abs() < 0.05);
        assert!((sp.pos_ned_m[1].unwrap() + 400.0).abs() < 0.05);
        assert_relative_eq!(sp.pos_ned_m[2].unwrap(), -50.0, epsilon = 1e-9);
        assert!(sp.vel_ned_mps.iter().all(Option::is_none));
        let amsl = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            alt: 538.0,
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_INT,
            ..base
        };
        let z = global_setpoint(&amsl, &f, 0.0).unwrap().pos_ned_m[2].unwrap();
        // 50 m above home, less the curvature drop at 500 m (2 cm).
        assert!((z + 50.0).abs() < 0.05, "{z}");
        let terrain = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
            ..base
        };
        assert_relative_eq!(
            global_setpoint(&terrain, &f, 0.0).unwrap().pos_ned_m[2].unwrap(),
            -50.0
        );
        let bad = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            ..base
        };
        assert!(global_setpoint(&bad, &f, 0.0).is_none());
        let nan = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            alt: f32::NAN,
            ..base
        };
        assert!(global_setpoint(&nan, &f, 0.0).is_none());
    }

    #[test]
    fn reposition_and_change_speed() {
        let f = frame();
        let here = Vector3::new(10.0, 20.0, -30.0);
        let g = f.to_geo(&Vector3::new(100.0, 0.0, 0.0));
        let c = reposition(
            [-1.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, 40.0],
            Some((
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                (g.lat_deg * 1e7).round() as i32,
                (g.lon_deg * 1e7).round() as i32,
                40.0,
            )),
            &f,
            0.0,
            here,
        )
        .expect("reposition");
        let Command::Reposition { pos_ned_m, yaw_rad } = c else {
            panic!("{c:?}")
        };
        assert!((pos_ned_m.x - 100.0).abs() < 0.05 && pos_ned_m.y.abs() < 0.05);
        assert_relative_eq!(pos_ned_m.z, -40.0);
        assert!(yaw_rad.is_none());
        // COMMAND_LONG, NaN position and altitude: stay here, new yaw.
        let c = reposition(
            [-1.0, 0.0, 0.0, 1.5, f32::NAN, f32::NAN, f32::NAN],
            None,
            &f,
            0.0,
            here,
        )
        .unwrap();
        assert_eq!(
            c,
            Command::Reposition {
                pos_ned_m: here,
                yaw_rad: Some(1.5)
            }
        );
        assert_eq!(
            change_speed([1.0, 18.0, -1.0, 0.0, 0.0, 0.0, 0.0]),
            SpeedRequest::Change(Command::ChangeSpeed {
                speed_mps: Some(18.0)
            })
        );
        assert_eq!(
            change_speed([1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            SpeedRequest::NoChange
        );
        assert_eq!(
            change_speed([1.0, f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]),
            SpeedRequest::Invalid
        );
    }

    #[test]
    fn px4_reads_a_command_int_z_as_amsl_whatever_the_frame() {
        let f = frame();
        let rel = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
        // MAVSDK's do_orbit: AMSL in the relative frame.
        assert_eq!(
            px4_command_int_frame(Some((rel, 1, 2, 498.0)), &f),
            Some((MavFrame::MAV_FRAME_GLOBAL_INT, 1, 2, 498.0))
        );
        // Below home's AMSL altitude it can only be relative.
        assert_eq!(
            px4_command_int_frame(Some((rel, 1, 2, 10.0)), &f),
            Some((rel, 1, 2, 10.0))
        );
        assert_eq!(px4_command_int_frame(None, &f), None);
        let here = Vector3::new(0.0, 0.0, -5.0);
        let Some(Command::Orbit(o)) = orbit(
            [10.0, 2.0, 0.0, f32::NAN, 0.0, 0.0, 498.0],
            px4_command_int_frame(Some((rel, 0, 0, 498.0)), &f),
            &f,
            0.0,
            here,
        ) else {
            panic!("orbit")
        };
        assert!((o.centre_ned_m.z + 10.0).abs() < 0.01, "{o:?}");
    }

    #[test]
    fn condition_yaw_absolute_relative_and_refused() {
        let abs = |p: [f32; 7], now: f64| match condition_yaw(p, now) {
            Some(Command::Heading { yaw_rad }) => Some(yaw_rad),
            _ => None,
        };
        assert_relative_eq!(
            abs([90.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], 0.3).unwrap(),
            std::f64::consts::FRAC_PI_2,
            epsilon = 1e-9
        );
        assert_relative_eq!(
            abs([30.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0], 0.0).unwrap(),
            -30f64.to_radians(),
            epsilon = 1e-6
        );
        assert!(abs([400.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], 0.0).is_none());
        assert!(abs([10.0, 0.0, 1.0, 0.5, 0.0, 0.0, 0.0], 0.0).is_none());
        assert_eq!(
            change_speed([2.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0]),
            SpeedRequest::NoChange,
            "a climb speed leaves the cruise speed"
        );
    }

    #[test]
    fn manual_control_ranges() {
        let m = |x: i16, y: i16, z: i16, r: i16| MANUAL_CONTROL_DATA {
            x,
            y,
            z,
            r,
            ..MANUAL_CONTROL_DATA::DEFAULT
        };
        assert_eq!(
            manual_control(&m(1000, -500, 500, 250)),
            Some(Command::Sticks {
                roll: -0.5,
                pitch: 1.0,
                throttle: 0.5,
                yaw: 0.25
            })
        );
        // Unused axes are centred.
        assert_eq!(
            manual_control(&m(i16::MAX, i16::MAX, i16::MAX, i16::MAX)),
            Some(Command::Sticks {
                roll: 0.0,
                pitch: 0.0,
                throttle: 0.5,
                yaw: 0.0
            })
        );
        for bad in [
            m(1001, 0, 500, 0),
            m(0, -1001, 500, 0),
            m(0, 0, -1, 0),
            m(0, 0, 1001, 0),
            m(0, 0, 500, i16::MIN),
        ] {
            assert_eq!(manual_control(&bad), None);
        }
    }
}
