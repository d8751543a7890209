//! The agent: one vehicle's params, model, autopilot and flavor-neutral mode
//! logic. Commands come in as plain [`Command`] values (the link turns
//! MAVLink into them) and are answered with an [`Outcome`].

pub mod agent;
pub mod battery;
pub mod boat;
pub mod body;
pub mod command;
pub mod every;
pub mod faults;
pub mod fixed_wing;
pub mod ground_modes;
pub mod kind;
pub mod mission;
pub mod multirotor;
pub mod rover;
pub mod sensors;

pub use agent::{
    ADSB_RANGE_RANGE_M, ActiveTarget, Agent, AgentConfig, BaseView, BatteryFailsafe, Collision,
    CollisionWith, DEFAULT_DATALINK_LOSS_TIMEOUT_S, DEFAULT_POSITION_LOSS_TIMEOUT_S,
    DescentProfile, Event, FailsafeAction, FenceAction, FenceConfig, FollowConfig, LandedState,
    LocalOrigin, MAX_RING_SECTORS, Proximity, SENSOR_MIN_RANGE_M, SENSOR_RANGE_RANGE_M,
    SENSOR_RATE_RANGE_HZ, SensorConfig, Traffic,
};
pub use battery::{Battery, BatteryFault, BatteryLevel, BatteryReading};
pub use command::{
    AttitudeTarget, Command, FlightMode, FollowTarget, Orbit, OrbitYaw, Outcome, Setpoint,
    Severity, Sticks,
};
pub use mission::{MissionConfig, MissionEvent, MissionItem, MissionState, MissionType};

pub use crate::params::VehicleKind;
pub use kind::WaterRule;
