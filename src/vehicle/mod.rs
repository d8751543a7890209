//! The agent: one vehicle's params, model, autopilot and flavor-neutral mode
//! logic. Commands come in as plain [`Command`] values (the link turns
//! MAVLink into them) and are answered with an [`Outcome`].

pub mod agent;
pub mod command;
pub mod fixed_wing;
pub mod multirotor;

pub use agent::{Agent, AgentConfig, Event, LandedState};
pub use command::{AttitudeTarget, Command, FlightMode, Outcome, Setpoint};

/// The kinds of vehicle the fleet may hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VehicleKind {
    /// A multirotor (RUAV).
    Multirotor,
    /// A fixed-wing aircraft (UAV).
    FixedWing,
}

impl VehicleKind {
    /// True for vehicles that fly (ground contact means landed).
    pub fn is_aircraft(self) -> bool {
        match self {
            Self::Multirotor | Self::FixedWing => true,
        }
    }

    /// A lower-case name (`multirotor`, `fixed_wing`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Multirotor => "multirotor",
            Self::FixedWing => "fixed_wing",
        }
    }
}
