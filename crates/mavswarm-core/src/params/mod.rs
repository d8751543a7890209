//! Airframe params: one set per airframe, units in the key names, each
//! value range-checked ([`ranges`], [`check`]). The files they come from
//! are read at the edge, by `mavswarm::airframe`.

pub mod battery;
pub mod boat;
pub mod check;
pub mod common;
pub mod fixed_wing;
pub mod ground;
pub mod multirotor;
pub mod ranges;
pub mod rover;
pub mod sensors;
pub mod table;

pub use boat::BoatParams;
pub use fixed_wing::FixedWingParams;
pub use multirotor::MultirotorParams;
pub use rover::RoverParams;
pub use sensors::{SensorNoise, SensorNoiseParams, SensorPreset};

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

impl VehicleKind {
    /// Every kind, in the order error messages list them.
    pub const ALL: [Self; 4] = [Self::Multirotor, Self::FixedWing, Self::Rover, Self::Boat];
}

impl VehicleParams {
    /// Range checks, naming the key (under `prefix`) of the first failure.
    ///
    /// # Errors
    /// [`check::ParamError`] naming the key.
    pub fn validate(&self, prefix: &str) -> Result<(), check::ParamError> {
        self.sensors().validate(prefix)?;
        match self {
            Self::Multirotor(p) => p.validate(prefix),
            Self::Rover(p) => p.validate(prefix),
            Self::Boat(p) => p.validate(prefix),
            Self::FixedWing(p) => p.validate(prefix),
        }
    }

    /// The kind of vehicle these params describe.
    pub fn kind(&self) -> VehicleKind {
        match self {
            Self::Multirotor(_) => VehicleKind::Multirotor,
            Self::Rover(_) => VehicleKind::Rover,
            Self::Boat(_) => VehicleKind::Boat,
            Self::FixedWing(_) => VehicleKind::FixedWing,
        }
    }

    /// Name, battery and sensors: what every kind's params hold.
    pub fn common(&self) -> &common::CommonParams {
        match self {
            Self::Multirotor(p) => &p.common,
            Self::Rover(p) => &p.common,
            Self::Boat(p) => &p.common,
            Self::FixedWing(p) => &p.common,
        }
    }

    /// Name, battery and sensors, to change them.
    pub fn common_mut(&mut self) -> &mut common::CommonParams {
        match self {
            Self::Multirotor(p) => &mut p.common,
            Self::Rover(p) => &mut p.common,
            Self::Boat(p) => &mut p.common,
            Self::FixedWing(p) => &mut p.common,
        }
    }

    /// The battery pack (`[battery]`).
    pub fn battery(&self) -> &battery::BatteryParams {
        &self.common().battery
    }

    /// The `[sensors]` table of the airframe.
    pub fn sensors(&self) -> &SensorNoiseParams {
        &self.common().sensors
    }

    /// The airframe's name (from its `name` key).
    pub fn name(&self) -> &str {
        &self.common().name
    }
}

/// The shipped multirotor airframes (`params/NAME.toml` at the repository's
/// root), for the core's own tests: the edge's loader (`airframe`) is not
/// in this crate.
#[cfg(test)]
pub(crate) fn test_multirotor(name: &str) -> VehicleParams {
    let text = match name {
        "quad" => include_str!("../../../../params/quad.toml"),
        "hexa" => include_str!("../../../../params/hexa.toml"),
        other => panic!("no shipped multirotor {other}"),
    };
    let p: MultirotorParams = toml::from_str(text).expect("a shipped multirotor");
    let params = VehicleParams::Multirotor(Box::new(p));
    params.validate("").expect("a shipped airframe is valid");
    params
}
