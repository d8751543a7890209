//! Identity newtypes: a vehicle's MAVLink system ID, a component ID and
//! which of a vehicle's two links. They keep system and component IDs from
//! being swapped and make a truncating `as u8` unnecessary: rust-mavlink's
//! header carries a `u32` system ID, which is converted here, checked, and
//! nowhere else.

use std::fmt;

use mavlink::MavHeader;

/// A vehicle's MAVLink system ID: 1..=255 (0 is broadcast, never a
/// vehicle's).
///
/// Serialized as the plain number (`"sysid": 7` in the control API's and
/// the view's JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(transparent)]
pub struct SystemId(u8);

impl SystemId {
    /// The lowest system ID.
    pub const MIN: Self = Self(1);

    /// The system ID `id`, or `None` for 0 (broadcast).
    ///
    /// # Example
    /// ```
    /// use mavswarm::link::ids::SystemId;
    ///
    /// assert_eq!(SystemId::new(7).map(SystemId::get), Some(7));
    /// assert_eq!(SystemId::new(0), None);
    /// ```
    pub const fn new(id: u8) -> Option<Self> {
        if id == 0 { None } else { Some(Self(id)) }
    }

    /// The system ID of a wider integer (rust-mavlink's `u32` header field,
    /// an index plus an offset), or `None` outside 1..=255.
    pub fn from_wide(id: impl TryInto<u8>) -> Option<Self> {
        id.try_into().ok().and_then(Self::new)
    }

    /// The ID as the byte on the wire.
    pub const fn get(self) -> u8 {
        self.0
    }
}

impl fmt::Display for SystemId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// A MAVLink component ID (0 is broadcast).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ComponentId(pub u8);

impl ComponentId {
    /// The component ID of every simulated autopilot
    /// (MAV_COMP_ID_AUTOPILOT1).
    pub const AUTOPILOT1: Self = Self(1);
}

/// Which of a vehicle's two links: the GCS link (0) or the API link (1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct LinkIndex(usize);

impl LinkIndex {
    /// The GCS link (QGroundControl, MAVProxy).
    pub const GCS: Self = Self(0);
    /// The API link (MAVSDK, pymavlink programs).
    pub const API: Self = Self(1);
    /// Both links, in index order (GCS, API).
    pub const ALL: [Self; 2] = [Self::GCS, Self::API];

    /// Link `index`, or `None` past the API link (1).
    pub const fn new(index: usize) -> Option<Self> {
        if index < 2 { Some(Self(index)) } else { None }
    }

    /// The index into a vehicle's `[link; 2]` (0 or 1).
    pub const fn get(self) -> usize {
        self.0
    }

    /// The index as a byte (the MAVLink 2 signature's link ID).
    pub const fn byte(self) -> u8 {
        // 0 or 1: never truncated.
        self.0 as u8
    }
}

impl fmt::Display for LinkIndex {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// Where a reply to `header`'s sender goes: its system and component ID as
/// the `target_system` / `target_component` bytes. A decoded frame's
/// system ID is one byte, so it always fits; a wider one (only in a header
/// built in memory) is answered as broadcast (0) instead of being
/// truncated into another vehicle's ID.
pub fn reply_target(header: &MavHeader) -> (u8, u8) {
    let system = u8::try_from(header.system_id).unwrap_or(0);
    (system, header.component_id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wide_ids_are_checked_not_truncated() {
        assert_eq!(SystemId::from_wide(255u32), SystemId::new(255));
        assert_eq!(SystemId::from_wide(256u32), None);
        assert_eq!(SystemId::from_wide(0usize), None);
        let h = MavHeader {
            system_id: 257,
            component_id: 190,
            sequence: 0,
        };
        assert_eq!(reply_target(&h), (0, 190));
        let h = MavHeader {
            system_id: 255,
            ..h
        };
        assert_eq!(reply_target(&h), (255, 190));
    }
}
