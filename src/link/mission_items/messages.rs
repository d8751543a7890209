//! Wire items to and from MISSION_ITEM_INT and the legacy MISSION_ITEM
//! (float degrees), and the MAV_MISSION_TYPE numbering.

// MISSION_ITEM is deprecated in common.xml but pymavlink, MAVProxy and
// MAVSDK still send it.
#![allow(deprecated)]

use mavlink::MavHeader;
use num_traits::FromPrimitive;

use super::{DecodeError, WireItem};
use crate::link::dialect::*;
use crate::vehicle::mission::MissionType;

/// The list type of a MAV_MISSION_TYPE (None for ALL and others).
pub fn mission_type_of(t: MavMissionType) -> Option<MissionType> {
    match t {
        MavMissionType::MAV_MISSION_TYPE_MISSION => Some(MissionType::Mission),
        MavMissionType::MAV_MISSION_TYPE_FENCE => Some(MissionType::Fence),
        MavMissionType::MAV_MISSION_TYPE_RALLY => Some(MissionType::Rally),
        _ => None,
    }
}

/// The MAV_MISSION_TYPE of a list type.
pub fn mav_type_of(t: MissionType) -> MavMissionType {
    match t {
        MissionType::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
        MissionType::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
        MissionType::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
    }
}

/// A MISSION_ITEM_INT as a wire item.
pub fn item_from_int(m: &MISSION_ITEM_INT_DATA) -> WireItem {
    WireItem {
        seq: m.seq,
        frame: m.frame as u8,
        command: m.command as u16,
        current: m.current != 0,
        autocontinue: m.autocontinue != 0,
        params: [m.param1, m.param2, m.param3, m.param4],
        x: m.x,
        y: m.y,
        z: m.z,
    }
}

/// A legacy MISSION_ITEM (float degrees) as a wire item.
///
/// # Errors
/// [`DecodeError::InvalidParam`] 5 or 6 when a latitude or longitude of a
/// global frame is not finite or out of range.
pub fn item_from_float(m: &MISSION_ITEM_DATA) -> Result<WireItem, DecodeError> {
    let mut it = WireItem {
        seq: m.seq,
        frame: m.frame as u8,
        command: m.command as u16,
        current: m.current != 0,
        autocontinue: m.autocontinue != 0,
        params: [m.param1, m.param2, m.param3, m.param4],
        x: 0,
        y: 0,
        z: m.z,
    };
    let conv = |v: f32, limit: f64, n: u8| -> Result<i32, DecodeError> {
        let v = f64::from(v);
        if !v.is_finite() || v.abs() > limit {
            return Err(DecodeError::InvalidParam(n));
        }
        Ok((v * 1e7).round() as i32)
    };
    if it.is_global_frame() {
        it.x = conv(m.x, 90.0, 5)?;
        it.y = conv(m.y, 180.0, 6)?;
    } else {
        let raw = |v: f32, n: u8| -> Result<i32, DecodeError> {
            if !v.is_finite() || f64::from(v).abs() > f64::from(i32::MAX) {
                Err(DecodeError::InvalidParam(n))
            } else {
                Ok(v.round() as i32)
            }
        };
        it.x = raw(m.x, 5)?;
        it.y = raw(m.y, 6)?;
    }
    Ok(it)
}

/// A wire item as MISSION_ITEM_INT (None when its command or frame has no
/// number in this dialect).
pub fn item_to_int(
    it: &WireItem,
    kind: MissionType,
    current: bool,
    to: &MavHeader,
) -> Option<MISSION_ITEM_INT_DATA> {
    Some(MISSION_ITEM_INT_DATA {
        param1: it.params[0],
        param2: it.params[1],
        param3: it.params[2],
        param4: it.params[3],
        x: it.x,
        y: it.y,
        z: it.z,
        seq: it.seq,
        command: MavCmd::from_u16(it.command)?,
        target_system: to.system_id as u8,
        target_component: to.component_id,
        frame: MavFrame::from_u8(it.frame)?,
        current: u8::from(current),
        autocontinue: u8::from(it.autocontinue),
        mission_type: mav_type_of(kind),
    })
}

/// A wire item as legacy MISSION_ITEM, latitude and longitude in degrees
/// (None as for [`item_to_int`]).
pub fn item_to_float(
    it: &WireItem,
    kind: MissionType,
    current: bool,
    to: &MavHeader,
) -> Option<MISSION_ITEM_DATA> {
    let i = item_to_int(it, kind, current, to)?;
    let (x, y) = if it.is_global_frame() {
        (
            (f64::from(it.x) * 1e-7) as f32,
            (f64::from(it.y) * 1e-7) as f32,
        )
    } else {
        (it.x as f32, it.y as f32)
    };
    Some(MISSION_ITEM_DATA {
        param1: i.param1,
        param2: i.param2,
        param3: i.param3,
        param4: i.param4,
        x,
        y,
        z: i.z,
        seq: i.seq,
        command: i.command,
        target_system: i.target_system,
        target_component: i.target_component,
        frame: i.frame,
        current: i.current,
        autocontinue: i.autocontinue,
        mission_type: i.mission_type,
    })
}
