//! Mission items on the wire: the MAVLink numbering (MAV_CMD, MAV_FRAME,
//! degE7) and its one decoder into the vehicle's typed
//! [`MissionItem`].
//!
//! A [`WireItem`] holds the fields MISSION_ITEM_INT carries. Uploads and
//! mission files ([`crate::mission_file`]) both decode through
//! [`WireItem::decode`], which validates the item the way the vehicle
//! relies on and keeps the wire item in the decoded item's
//! [`Attachment`], so that a download gives back exactly what was uploaded
//! ([`wire_of`]). An item that came from elsewhere is encoded from its
//! typed command ([`encode`]).
//!
//! Latitude and longitude stay in degE7 exactly as given; the decoder
//! converts them to degrees (`degE7 × 1e-7`).

mod encode;
mod messages;

pub use encode::{encode, wire_list, wire_of};
pub use messages::{
    item_from_float, item_from_int, item_to_float, item_to_int, mav_type_of, mission_type_of,
};

use crate::link::dialect::MavMissionResult;
use crate::math::Real;
use crate::vehicle::mission::{
    AltitudeRef, Attachment, ItemError, JumpRepeat, MissionCommand, MissionItem, MissionTarget,
};

/// MAV_FRAME values a mission item may use.
pub mod frame {
    /// MAV_FRAME_GLOBAL: altitude above mean sea level.
    pub const GLOBAL: u8 = 0;
    /// MAV_FRAME_LOCAL_NED (refused in missions).
    pub const LOCAL_NED: u8 = 1;
    /// MAV_FRAME_MISSION: not a position (DO_* items).
    pub const MISSION: u8 = 2;
    /// MAV_FRAME_GLOBAL_RELATIVE_ALT: altitude above home.
    pub const GLOBAL_RELATIVE_ALT: u8 = 3;
    /// MAV_FRAME_GLOBAL_INT (≡ 0).
    pub const GLOBAL_INT: u8 = 5;
    /// MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (≡ 3).
    pub const GLOBAL_RELATIVE_ALT_INT: u8 = 6;
    /// MAV_FRAME_GLOBAL_TERRAIN_ALT: altitude above terrain.
    pub const GLOBAL_TERRAIN_ALT: u8 = 10;
    /// MAV_FRAME_GLOBAL_TERRAIN_ALT_INT (≡ 10).
    pub const GLOBAL_TERRAIN_ALT_INT: u8 = 11;
}

/// MAV_CMD values the vehicle flies or stores with a meaning (others are
/// stored and passed).
pub mod cmd {
    /// NAV_WAYPOINT: p1 hold s, p2 acceptance radius m, p4 yaw deg.
    pub const NAV_WAYPOINT: u16 = 16;
    /// NAV_LOITER_UNLIM: hold at the position until the current item changes.
    pub const NAV_LOITER_UNLIM: u16 = 17;
    /// NAV_LOITER_TURNS: p1 turns, p3 radius m (< 0 counter-clockwise).
    pub const NAV_LOITER_TURNS: u16 = 18;
    /// NAV_LOITER_TIME: p1 time s.
    pub const NAV_LOITER_TIME: u16 = 19;
    /// NAV_RETURN_TO_LAUNCH.
    pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
    /// NAV_LAND at the position (lat = lon = 0: here).
    pub const NAV_LAND: u16 = 21;
    /// NAV_TAKEOFF to z.
    pub const NAV_TAKEOFF: u16 = 22;
    /// NAV_DELAY: p1 delay s.
    pub const NAV_DELAY: u16 = 93;
    /// MAV_CMD_NAV_LAST: commands below it are navigation items.
    pub const NAV_LAST: u16 = 95;
    /// DO_JUMP: p1 target seq, p2 repeat count (−1 forever).
    pub const DO_JUMP: u16 = 177;
    /// DO_CHANGE_SPEED: p2 speed m/s (−1 no change).
    pub const DO_CHANGE_SPEED: u16 = 178;
    /// DO_SET_HOME: p1 = 1 current position, else the item's position.
    pub const DO_SET_HOME: u16 = 179;
    /// Fence: the return point.
    pub const NAV_FENCE_RETURN_POINT: u16 = 5000;
    /// Fence: polygon vertex, inclusion (p1 vertex count).
    pub const NAV_FENCE_POLYGON_VERTEX_INCLUSION: u16 = 5001;
    /// Fence: polygon vertex, exclusion (p1 vertex count).
    pub const NAV_FENCE_POLYGON_VERTEX_EXCLUSION: u16 = 5002;
    /// Fence: circle, inclusion (p1 radius m).
    pub const NAV_FENCE_CIRCLE_INCLUSION: u16 = 5003;
    /// Fence: circle, exclusion (p1 radius m).
    pub const NAV_FENCE_CIRCLE_EXCLUSION: u16 = 5004;
    /// Rally point.
    pub const NAV_RALLY_POINT: u16 = 5100;
}

/// Why a wire item was refused; [`DecodeError::result`] is its
/// MAV_MISSION_RESULT.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The frame is not a global frame.
    #[error("unsupported frame")]
    UnsupportedFrame,
    /// Param `n` (1–7; 5 is x, 6 y, 7 z) is not finite or out of range.
    #[error("invalid param {0}")]
    InvalidParam(u8),
}

impl DecodeError {
    /// The MAV_MISSION_RESULT that refuses the item.
    pub fn result(self) -> MavMissionResult {
        match self {
            Self::UnsupportedFrame => MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
            Self::InvalidParam(1) => MavMissionResult::MAV_MISSION_INVALID_PARAM1,
            Self::InvalidParam(2) => MavMissionResult::MAV_MISSION_INVALID_PARAM2,
            Self::InvalidParam(3) => MavMissionResult::MAV_MISSION_INVALID_PARAM3,
            Self::InvalidParam(4) => MavMissionResult::MAV_MISSION_INVALID_PARAM4,
            Self::InvalidParam(5) => MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            Self::InvalidParam(6) => MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y,
            Self::InvalidParam(7) => MavMissionResult::MAV_MISSION_INVALID_PARAM7,
            Self::InvalidParam(_) => MavMissionResult::MAV_MISSION_INVALID,
        }
    }
}

impl From<ItemError> for DecodeError {
    /// The wire field a vehicle-side refusal points at.
    fn from(e: ItemError) -> Self {
        match e {
            ItemError::Latitude | ItemError::Position => Self::InvalidParam(5),
            ItemError::Longitude => Self::InvalidParam(6),
            ItemError::Altitude => Self::InvalidParam(7),
            ItemError::NoSuchItem(_) | ItemError::FenceGeometry => Self::InvalidParam(1),
        }
    }
}

/// One mission item as MISSION_ITEM_INT and the files carry it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WireItem {
    /// Index in its list, from 0.
    pub seq: u16,
    /// MAV_FRAME (0/5 AMSL, 3/6 relative to home, 10/11 terrain, 2 none).
    pub frame: u8,
    /// MAV_CMD.
    pub command: u16,
    /// True on the current item (files and downloads; the executor keeps
    /// its own current index).
    pub current: bool,
    /// Go on to the next item when this one is done.
    pub autocontinue: bool,
    /// Params 1–4, as given (NaN allowed: "unset").
    pub params: [f32; 4],
    /// Latitude, degE7 (x of a local frame otherwise).
    pub x: i32,
    /// Longitude, degE7.
    pub y: i32,
    /// Altitude, m, in the meaning of `frame` (param 7).
    pub z: f32,
}

impl WireItem {
    /// An item with the given command, frame and position (degE7, m), all
    /// params 0, autocontinue set.
    pub fn new(seq: u16, command: u16, frame: u8, x: i32, y: i32, z: f32) -> Self {
        Self {
            seq,
            frame,
            command,
            current: false,
            autocontinue: true,
            params: [0.0; 4],
            x,
            y,
            z,
        }
    }

    /// True when the frame is one of the global frames (0, 3, 5, 6, 10, 11).
    pub fn is_global_frame(&self) -> bool {
        is_global_frame(self.frame)
    }

    /// True for commands whose x, y, z are a position the vehicle flies to
    /// or that marks a fence or rally point.
    pub fn has_position(&self) -> bool {
        has_position(self.command)
    }

    /// Checks what the vehicle relies on: a position item needs a global
    /// frame, a finite altitude and a latitude/longitude in range.
    ///
    /// # Errors
    /// The [`DecodeError`] naming the offending field.
    pub fn validate(&self) -> Result<(), DecodeError> {
        if self.command == cmd::DO_SET_HOME {
            // Its position is used only when p1 ≠ 1, but must be sane.
            return self.check_latlon().and_then(|()| self.check_alt());
        }
        if !self.has_position() {
            return Ok(());
        }
        if !self.is_global_frame() {
            return Err(DecodeError::UnsupportedFrame);
        }
        self.check_latlon()?;
        // Land and takeoff altitudes may be unset (NaN): land goes to the
        // ground, takeoff uses the default altitude.
        let z_optional = matches!(self.command, cmd::NAV_LAND | cmd::NAV_TAKEOFF);
        if !self.z.is_finite() && !z_optional {
            return Err(DecodeError::InvalidParam(7));
        }
        self.check_alt()
    }

    fn check_latlon(&self) -> Result<(), DecodeError> {
        if !(-900_000_000..=900_000_000).contains(&self.x) {
            return Err(DecodeError::InvalidParam(5));
        }
        if !(-1_800_000_000..=1_800_000_000).contains(&self.y) {
            return Err(DecodeError::InvalidParam(6));
        }
        Ok(())
    }

    /// A finite altitude must be inside the world bound (MSL or relative:
    /// the same range).
    fn check_alt(&self) -> Result<(), DecodeError> {
        if self.z.is_finite() && crate::env::bounds::check_alt(Real::from(self.z)).is_err() {
            return Err(DecodeError::InvalidParam(7));
        }
        Ok(())
    }

    /// Param `i` (1-based) when finite.
    fn param(&self, i: usize) -> Option<Real> {
        let v = self.params[i - 1];
        v.is_finite().then_some(Real::from(v))
    }

    /// The position of a global-frame item (lat = lon = 0 means "where the
    /// vehicle is", a non-finite altitude is unset).
    fn target(&self) -> MissionTarget {
        let alt_ref = match self.frame {
            frame::GLOBAL | frame::GLOBAL_INT => AltitudeRef::Msl,
            frame::GLOBAL_TERRAIN_ALT | frame::GLOBAL_TERRAIN_ALT_INT => AltitudeRef::Terrain,
            _ => AltitudeRef::Home,
        };
        MissionTarget::Global {
            lat_lon_deg: (self.x != 0 || self.y != 0)
                .then(|| (Real::from(self.x) * 1e-7, Real::from(self.y) * 1e-7)),
            alt_m: self.z.is_finite().then_some(Real::from(self.z)),
            alt_ref,
        }
    }

    /// The typed command of a validated item.
    fn command_of(&self) -> MissionCommand {
        let positive = |i: usize| self.param(i).filter(|v| *v > 0.0);
        let target = self.target();
        // A fence point is where it says, 0°/0° included (PX4 stores the
        // coordinates as given: mavlink_mission.cpp; MAVSDK's geofence
        // example sends a placeholder circle at 0°, 0°).
        let literal = MissionTarget::Global {
            lat_lon_deg: Some((Real::from(self.x) * 1e-7, Real::from(self.y) * 1e-7)),
            alt_m: self.z.is_finite().then_some(Real::from(self.z)),
            alt_ref: match target {
                MissionTarget::Global { alt_ref, .. } => alt_ref,
                MissionTarget::Local { .. } => AltitudeRef::Home,
            },
        };
        match self.command {
            cmd::NAV_WAYPOINT => MissionCommand::Waypoint {
                target,
                hold_s: positive(1).unwrap_or(0.0),
                acceptance_m: positive(2),
                yaw_deg: self.param(4),
            },
            cmd::NAV_LOITER_UNLIM => MissionCommand::LoiterUnlimited { target },
            cmd::NAV_LOITER_TURNS => MissionCommand::LoiterTurns {
                target,
                turns: positive(1).unwrap_or(1.0),
                radius_m: self.param(3).map(Real::abs).unwrap_or(0.0),
                clockwise: self.params[2].partial_cmp(&0.0) != Some(std::cmp::Ordering::Less),
            },
            cmd::NAV_LOITER_TIME => MissionCommand::LoiterTime {
                target,
                time_s: positive(1).unwrap_or(0.0),
            },
            cmd::NAV_RETURN_TO_LAUNCH => MissionCommand::ReturnToLaunch,
            cmd::NAV_LAND => MissionCommand::Land { target },
            cmd::NAV_TAKEOFF => MissionCommand::Takeoff { target },
            cmd::NAV_DELAY => MissionCommand::Delay {
                delay_s: positive(1).unwrap_or(0.0),
            },
            cmd::DO_JUMP => self.jump(),
            cmd::DO_CHANGE_SPEED => MissionCommand::DoChangeSpeed {
                speed_mps: positive(2),
            },
            cmd::DO_SET_HOME => MissionCommand::DoSetHome {
                use_current: self.param(1).is_some_and(|p| p >= 0.5),
                target: (self.is_global_frame() && (self.x != 0 || self.y != 0)).then_some(target),
            },
            c @ (cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
            | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION) => MissionCommand::FenceVertex {
                target: literal,
                inclusion: c == cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                vertex_count: Real::from(self.params[0]),
            },
            c @ (cmd::NAV_FENCE_CIRCLE_INCLUSION | cmd::NAV_FENCE_CIRCLE_EXCLUSION) => {
                MissionCommand::FenceCircle {
                    target: literal,
                    inclusion: c == cmd::NAV_FENCE_CIRCLE_INCLUSION,
                    radius_m: Real::from(self.params[0]),
                }
            }
            cmd::NAV_FENCE_RETURN_POINT => MissionCommand::FenceReturnPoint { target },
            cmd::NAV_RALLY_POINT => MissionCommand::RallyPoint { target },
            c => MissionCommand::Unsupported {
                navigation: c < cmd::NAV_LAST,
            },
        }
    }

    /// DO_JUMP: p1 rounded is the target seq (negative or too large: none),
    /// p2 rounded the repeat count (negative: forever, unset: 0).
    fn jump(&self) -> MissionCommand {
        let target_seq = self
            .param(1)
            .map(Real::round)
            .filter(|t| *t >= 0.0 && *t <= Real::from(u16::MAX))
            .map(|t| t as u16);
        let r = self.param(2).map(Real::round).unwrap_or(0.0);
        let repeat = if r < 0.0 {
            JumpRepeat::Forever
        } else {
            JumpRepeat::Times(r.min(Real::from(u32::MAX)) as u32)
        };
        MissionCommand::DoJump { target_seq, repeat }
    }

    /// The vehicle's item: validated, typed, with this wire item attached
    /// so it downloads unchanged.
    ///
    /// # Errors
    /// The [`DecodeError`] naming the offending field.
    pub fn decode(&self) -> Result<MissionItem, DecodeError> {
        self.validate()?;
        let item = MissionItem {
            seq: self.seq,
            command: self.command_of(),
            autocontinue: self.autocontinue,
            attachment: Attachment::new(*self),
        };
        item.validate()?;
        Ok(item)
    }
}

/// True for the global frames (0, 3, 5, 6, 10, 11).
pub fn is_global_frame(f: u8) -> bool {
    matches!(
        f,
        frame::GLOBAL
            | frame::GLOBAL_RELATIVE_ALT
            | frame::GLOBAL_INT
            | frame::GLOBAL_RELATIVE_ALT_INT
            | frame::GLOBAL_TERRAIN_ALT
            | frame::GLOBAL_TERRAIN_ALT_INT
    )
}

/// True for commands whose x, y, z are a position.
pub fn has_position(c: u16) -> bool {
    matches!(
        c,
        cmd::NAV_WAYPOINT
            | cmd::NAV_LOITER_UNLIM
            | cmd::NAV_LOITER_TURNS
            | cmd::NAV_LOITER_TIME
            | cmd::NAV_LAND
            | cmd::NAV_TAKEOFF
            | cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
            | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
            | cmd::NAV_FENCE_CIRCLE_INCLUSION
            | cmd::NAV_FENCE_CIRCLE_EXCLUSION
            | cmd::NAV_FENCE_RETURN_POINT
            | cmd::NAV_RALLY_POINT
    )
}

/// Decodes a list.
///
/// # Errors
/// The index and the [`DecodeError`] of the first invalid item.
pub fn decode_list(items: &[WireItem]) -> Result<Vec<MissionItem>, (usize, DecodeError)> {
    items
        .iter()
        .enumerate()
        .map(|(i, w)| w.decode().map_err(|e| (i, e)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_rejects_nan_altitude_and_local_frames() {
        let mut it = WireItem::new(0, cmd::NAV_WAYPOINT, 3, 473_977_420, 85_455_940, 10.0);
        assert_eq!(it.validate(), Ok(()));
        it.z = f32::NAN;
        assert_eq!(it.validate(), Err(DecodeError::InvalidParam(7)));
        it.z = 10.0;
        it.frame = 1;
        assert_eq!(it.validate(), Err(DecodeError::UnsupportedFrame));
        it.frame = 0;
        it.x = 950_000_000;
        assert_eq!(it.validate(), Err(DecodeError::InvalidParam(5)));
        let speed = WireItem {
            z: f32::NAN,
            ..WireItem::new(1, cmd::DO_CHANGE_SPEED, 2, 0, 0, 0.0)
        };
        assert_eq!(speed.validate(), Ok(()));
    }

    #[test]
    fn the_extreme_latitudes_and_longitudes_decode_in_range() {
        for (x, y) in [(900_000_000, 1_800_000_000), (-900_000_000, -1_800_000_000)] {
            let it = WireItem::new(0, cmd::NAV_WAYPOINT, 0, x, y, 10.0);
            assert!(it.decode().is_ok(), "{x} {y}");
        }
    }

    #[test]
    fn a_decoded_item_gives_back_its_wire_form_and_encodes_to_the_same_command() {
        let mut it = WireItem::new(4, cmd::NAV_LOITER_TURNS, 6, 473_977_420, 85_455_940, 12.5);
        it.params = [2.0, 0.0, -8.0, f32::NAN];
        let d = it.decode().expect("valid");
        let back = wire_of(&d);
        assert_eq!(
            (back.command, back.frame, back.x, back.y),
            (18, 6, it.x, it.y)
        );
        assert!(back.params[3].is_nan());
        let bare = MissionItem::new(d.seq, d.command);
        let again = encode(&bare).decode().expect("encoding decodes");
        assert_eq!(again.command, d.command);
    }
}
