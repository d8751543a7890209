//! What an agent reports: its landed state, its events and its collisions.

use crate::math::{Real, Vector3};
use crate::vehicle::battery::BatteryLevel;
use crate::vehicle::mission::MissionEvent;
use crate::vehicle::{FlightMode, Severity};

use super::FenceAction;

/// Whether the vehicle is on the ground or flying (MAV_LANDED_STATE).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LandedState {
    /// Resting on the ground.
    OnGround,
    /// Flying.
    InAir,
    /// Climbing out in a takeoff.
    Takeoff,
    /// Descending to land.
    Landing,
}

/// Something that happened in a step, for the link to announce.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The mode changed.
    ModeChanged(FlightMode),
    /// Armed or disarmed.
    ArmedChanged(bool),
    /// A message for the operator (STATUSTEXT).
    Text {
        /// How urgent it is.
        severity: Severity,
        /// The text (at most 50 characters travel in one STATUSTEXT).
        text: String,
    },
    /// Mission progress (MISSION_CURRENT, MISSION_ITEM_REACHED).
    Mission(MissionEvent),
    /// The GCS data link was declared lost: no GCS HEARTBEAT for the
    /// data-link loss timeout (only while the failsafe is enabled).
    DatalinkLost,
    /// The data-link loss failsafe switched to this mode.
    DatalinkFailsafe(FlightMode),
    /// The battery reached a lower level (once per level; again after a
    /// recharge through the control endpoint).
    BatteryLevel {
        /// The level reached.
        level: BatteryLevel,
        /// The reported terminal voltage, V.
        voltage_v: Real,
        /// The reported charge consumed, mAh.
        consumed_mah: Real,
    },
    /// The battery failsafe switched to this mode.
    BatteryFailsafe(FlightMode),
    /// A GCS HEARTBEAT arrived after the link had been declared lost.
    DatalinkRegained,
    /// The vehicle left its geofence (once per breach: the next one
    /// counts after it came back inside).
    FenceBreach {
        /// The limit broken.
        breach: crate::env::fence::Breach,
        /// What the vehicle does about it.
        action: FenceAction,
    },
    /// The vehicle touched something (one event per contact: it is not
    /// repeated while the contact lasts).
    Collision(Collision),
    /// The vehicle crashed and stopped (a collision with the crash
    /// response, an impact on the ground or the water, or a state that
    /// went bad).
    Crashed {
        /// Why, for the operator (`ground impact at 7.2 m/s`).
        reason: String,
    },
    /// A fault was injected or cleared (type `ok`).
    Fault(crate::vehicle::faults::FaultEntry),
    /// A boat ran aground on the shore, or a rover stopped at the water's
    /// edge: it stays on its side.
    Stopped {
        /// Why (`aground on the shore`, `at the water's edge`).
        reason: String,
    },
}

/// What a vehicle collided with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CollisionWith {
    /// Another fleet vehicle, by its fleet ID ([`AgentConfig::fleet_id`](super::AgentConfig::fleet_id)).
    Vehicle(u32),
    /// An obstacle of the environment, by its index.
    Obstacle(usize),
}

/// A collision: with what, where and how fast.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// The other party.
    pub with: CollisionWith,
    /// Where the vehicle was, local NED m.
    pub pos_ned_m: Vector3,
    /// The relative speed at contact, m/s.
    pub rel_speed_mps: Real,
}
