//! The messages that say what a vehicle is: HEARTBEAT (its type and
//! mode), AUTOPILOT_VERSION (capabilities and version), and where its
//! frame and home are (GPS_GLOBAL_ORIGIN, HOME_POSITION).

use crate::link::dialect::*;
use crate::link::endpoint::Endpoint;
use crate::link::endpoint::units::deg_e7;
use crate::link::flavor::Flavor;
use crate::vehicle::{Agent, FlightMode, VehicleKind};

impl Endpoint {
    /// The MAV_TYPE of the agent.
    pub fn mav_type(agent: &Agent) -> MavType {
        match agent.kind() {
            VehicleKind::Multirotor => match agent.rotor_count() {
                6 => MavType::MAV_TYPE_HEXAROTOR,
                8 => MavType::MAV_TYPE_OCTOROTOR,
                _ => MavType::MAV_TYPE_QUADROTOR,
            },
            VehicleKind::Rover => MavType::MAV_TYPE_GROUND_ROVER,
            VehicleKind::Boat => MavType::MAV_TYPE_SURFACE_BOAT,
            VehicleKind::FixedWing => MavType::MAV_TYPE_FIXED_WING,
        }
    }

    /// HEARTBEAT of the agent.
    pub fn heartbeat(&self, agent: &Agent) -> MavMessage {
        let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if agent.armed() {
            base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        base |= match agent.mode() {
            FlightMode::Manual => MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
            FlightMode::Stabilized | FlightMode::AltHold | FlightMode::PosHold => {
                MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
            }
            FlightMode::Guided => {
                MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
            }
            _ => {
                MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
            }
        };
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.custom_mode(agent),
            mavtype: Self::mav_type(agent),
            autopilot: self.flavor.autopilot(),
            base_mode: base,
            system_status: if agent.crashed() {
                MavState::MAV_STATE_EMERGENCY
            } else if agent.armed() {
                MavState::MAV_STATE_ACTIVE
            } else {
                MavState::MAV_STATE_STANDBY
            },
            mavlink_version: 3,
        })
    }

    pub(in crate::link::endpoint) fn autopilot_version(&self) -> MavMessage {
        let caps = match self.flavor {
            Flavor::Px4 => PX4_CAPABILITIES,
            Flavor::Ardupilot => ARDUPILOT_CAPABILITIES,
        };
        MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
            capabilities: caps,
            uid: 0x4d41_5653_0000_0000 | u64::from(self.sysid.get()),
            flight_sw_version: match self.flavor {
                Flavor::Px4 => PX4_VERSION,
                Flavor::Ardupilot => ARDUPILOT_VERSION,
            },
            ..AUTOPILOT_VERSION_DATA::default()
        })
    }

    /// GPS_GLOBAL_ORIGIN: where the vehicle's local frame has its origin
    /// (PX4 `GPS_GLOBAL_ORIGIN.hpp`: the EKF's reference; ArduPilot
    /// `send_gps_global_origin`: the EKF origin).
    pub(in crate::link::endpoint) fn gps_global_origin(&self, agent: &Agent) -> MavMessage {
        let g = self.frame.to_geo(&agent.local_origin_ned_m());
        MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
            latitude: deg_e7(g.lat_deg),
            longitude: deg_e7(g.lon_deg),
            altitude: (g.alt_msl_m * 1000.0).round() as i32,
            time_usec: 0,
        })
    }

    /// HOME_POSITION: home's latitude, longitude and altitude, and its
    /// position in the vehicle's local frame (as PX4's HOME_POSITION.hpp
    /// and ArduPilot's `send_home_position`, which measures it from the
    /// EKF origin).
    pub(in crate::link::endpoint) fn home_position(&self, agent: &Agent) -> MavMessage {
        let home = agent.home_ned_m();
        let g = self.frame.to_geo(&home);
        let local = home - agent.local_origin_ned_m();
        MavMessage::HOME_POSITION(HOME_POSITION_DATA {
            latitude: deg_e7(g.lat_deg),
            longitude: deg_e7(g.lon_deg),
            altitude: (g.alt_msl_m * 1000.0).round() as i32,
            x: local.x as f32,
            y: local.y as f32,
            z: local.z as f32,
            q: [1.0, 0.0, 0.0, 0.0],
            time_usec: (agent.time_s() * 1e6) as u64,
            ..HOME_POSITION_DATA::default()
        })
    }
}

/// The AUTOPILOT_VERSION capabilities a PX4 vehicle reports: mission
/// float and int, param float, COMMAND_INT, bytewise param encoding, the
/// attitude and local/global position setpoints, MAVLink 2, fence and
/// rally (57 823).
pub const PX4_CAPABILITIES: MavProtocolCapability =
    COMMON_CAPABILITIES.union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE);

/// The AUTOPILOT_VERSION capabilities an ArduPilot vehicle reports: as
/// PX4, but C-cast param encoding instead of bytewise (188 879).
pub const ARDUPILOT_CAPABILITIES: MavProtocolCapability =
    COMMON_CAPABILITIES.union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST);

/// The capabilities both flavors report.
const COMMON_CAPABILITIES: MavProtocolCapability =
    MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE)
        .union(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY);

/// The flight software version PX4 flavors report: 1.15.0, official
/// (`(major << 24) | (minor << 16) | (patch << 8) | FIRMWARE_VERSION_TYPE`).
pub const PX4_VERSION: u32 = 0x010F_00FF;

/// The flight software version ArduPilot flavors report: 4.5.7, official
/// (ArduCopter, ArduPlane and Rover share the number; ArduPilot builds it
/// from `FW_MAJOR`, `FW_MINOR`, `FW_PATCH` and `FW_TYPE` the same way).
pub const ARDUPILOT_VERSION: u32 = 0x0405_07FF;
