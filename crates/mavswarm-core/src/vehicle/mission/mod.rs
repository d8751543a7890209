//! Missions, flavor-neutral: the stored item lists (mission, fence, rally)
//! and the executor that flies a mission by writing the neutral navigation
//! targets every body understands (`nav.hold_pos_ned_m`, `hold_yaw_rad`,
//! the takeoff target, `cruise_speed_mps`) or by asking the agent for Land,
//! Return-to-launch or Hold.
//!
//! Items are typed ([`MissionCommand`]) in SI units; the protocol numbering
//! and its fixed-point degrees are decoded at the edge (the link), which
//! keeps what it needs to give a list back unchanged in each item's
//! [`Attachment`]. Conversion to NED metres happens when an item starts,
//! through the world's [`LocalFrame`](crate::env::geodesy::LocalFrame).
//!
//! Approximations, stated: terrain altitudes are flown as relative to home
//! (the ground is flat); loiter turns move the hold point around the circle
//! at the cruise speed for a vehicle that hovers and hold the centre for
//! the same time otherwise (a fixed wing circles its hold point by itself);
//! set-home moves home horizontally only (home altitude is the ground the
//! body stands on).

mod command;
mod executor;
pub mod fence;

pub use command::{
    AltitudeRef, Attachment, ItemError, JumpRepeat, MissionCommand, MissionItem, MissionTarget,
};
pub use executor::MissionExecutor;
pub use fence::{FenceList, fence_of};

use crate::math::Vector3;

/// Which list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MissionType {
    /// The mission proper.
    Mission,
    /// The geofence.
    Fence,
    /// The rally points.
    Rally,
}

impl MissionType {
    /// All three types.
    pub const ALL: [Self; 3] = [Self::Mission, Self::Fence, Self::Rally];
}

/// Progress of the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionState {
    /// No mission stored.
    NoMission,
    /// Stored, not started.
    NotStarted,
    /// Being flown.
    Active,
    /// Started, then left for another mode.
    Paused,
    /// The last item is done.
    Complete,
}

/// Progress reported by the executor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionEvent {
    /// The current item is now `seq`.
    CurrentChanged(u16),
    /// Item `seq` is done.
    ItemReached(u16),
    /// The last item is done.
    Complete,
}

/// What the mission asks of the agent after an update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum MissionRequest {
    /// Land at the current hold position.
    Land,
    /// Return to launch.
    ReturnToLaunch,
    /// Switch to Hold at this position (end of mission, PX4).
    Hold(Vector3),
}

/// Mission behaviour that differs between autopilots, chosen by the
/// scenario from the flavor (the vehicle itself stays flavor-neutral).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MissionConfig {
    /// Item 0 is home and is not flown (ArduPilot).
    pub home_item: bool,
    /// At the end of the mission switch to Hold (PX4); otherwise stay in
    /// mission mode holding at the last position (ArduPilot copter).
    pub hold_at_end: bool,
    /// Every item continues to the next one whatever its `autocontinue`
    /// (ArduPilot: AP_Mission has no such flag and always moves on;
    /// DroneKit's examples upload items with autocontinue 0). PX4 waits at
    /// an item without it.
    pub ignore_autocontinue: bool,
}

impl Default for MissionConfig {
    fn default() -> Self {
        Self {
            home_item: false,
            hold_at_end: true,
            ignore_autocontinue: false,
        }
    }
}
