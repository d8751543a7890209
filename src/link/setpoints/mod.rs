//! Decoders of the setpoint messages and commands every vehicle kind
//! understands: SET_ATTITUDE_TARGET, SET_POSITION_TARGET_LOCAL_NED and
//! _GLOBAL_INT,
//! MAV_CMD_DO_REPOSITION and MAV_CMD_DO_CHANGE_SPEED. They turn MAVLink
//! scaling (degE7, frames, type masks) into neutral [`Command`] values and
//! reject non-finite fields, so NaN never reaches a vehicle.
//!
//! Split by kind: position setpoints here, attitude targets and sticks in
//! `attitude`, the commands that start a behaviour (orbit, follow, yaw,
//! speed) in `commands`.

// The non-INT global frames are deprecated in common.xml but still sent.
#![allow(deprecated)]

mod attitude;
mod commands;
#[cfg(test)]
mod tests;

pub use attitude::{attitude_target, manual_control};
pub use commands::{
    ORBIT_DEFAULT_RADIUS_M, ORBIT_DEFAULT_SPEED_MPS, SpeedRequest, change_speed, condition_yaw,
    follow_target, orbit,
};

use crate::env::geodesy::{GeoPoint, LocalFrame};
use crate::link::dialect::*;
use crate::math::{Real, Vector3, wrap_pi};
use crate::vehicle::{Agent, Command, Setpoint};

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
