//! The agent: one vehicle's params, model, autopilot and flavor-neutral mode
//! logic. Commands come in as plain [`Command`] values (the link turns
//! MAVLink into them) and are answered with an [`Outcome`].

pub mod agent;
pub mod boat;
pub mod command;
pub mod fixed_wing;
pub mod mission;
pub mod multirotor;
pub mod rover;

pub use agent::{
    Agent, AgentConfig, BaseView, DEFAULT_DATALINK_LOSS_TIMEOUT_S, Event, FailsafeAction,
    LandedState,
};
pub use command::{AttitudeTarget, Command, FlightMode, Outcome, Setpoint, Severity};
pub use mission::{MissionConfig, MissionEvent, MissionItem, MissionState, MissionType};

/// The kinds of vehicle the fleet may hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VehicleKind {
    /// A multirotor (RUAV).
    Multirotor,
    /// A ground rover (UGV).
    Rover,
    /// A surface boat (USV).
    Boat,
    /// A fixed-wing aircraft (UAV).
    FixedWing,
}

impl VehicleKind {
    /// True for vehicles that fly (ground contact means landed).
    pub fn is_aircraft(self) -> bool {
        match self {
            Self::Multirotor | Self::FixedWing => true,
            Self::Rover | Self::Boat => false,
        }
    }

    /// A lower-case name (`multirotor`, `fixed_wing`, `rover`, `boat`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Multirotor => "multirotor",
            Self::FixedWing => "fixed_wing",
            Self::Rover => "rover",
            Self::Boat => "boat",
        }
    }
}
