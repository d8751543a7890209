//! Airframe params: one set per airframe, units in the key names, each
//! value range-checked ([`ranges`], [`check`]). The files they come from
//! are read at the edge, by [`crate::airframe`].

pub mod boat;
pub mod check;
pub mod fixed_wing;
pub mod multirotor;
pub mod ranges;
pub mod rover;
pub mod table;

pub use boat::BoatParams;
pub use fixed_wing::FixedWingParams;
pub use multirotor::MultirotorParams;
pub use rover::RoverParams;

/// The params of one airframe of any kind.
#[derive(Debug, Clone, PartialEq)]
pub enum VehicleParams {
    /// A multirotor.
    Multirotor(Box<MultirotorParams>),
    /// A ground rover.
    Rover(Box<RoverParams>),
    /// A surface boat.
    Boat(Box<BoatParams>),
    /// A fixed-wing aircraft.
    FixedWing(Box<FixedWingParams>),
}

impl VehicleParams {
    /// The airframe's name (from its `name` key).
    pub fn name(&self) -> &str {
        match self {
            Self::Multirotor(p) => &p.name,
            Self::Rover(p) => &p.name,
            Self::Boat(p) => &p.name,
            Self::FixedWing(p) => &p.name,
        }
    }
}
