//! The MAVLink face of one vehicle: target filtering, commands and their
//! ACKs, setpoints, and telemetry streams scheduled in simulated time. No
//! sockets here: messages in, messages out. Split by concern: `inbound`
//! handling, `telemetry` streams and `units` helpers.

// PING, GET_HOME_POSITION, REQUEST_AUTOPILOT_CAPABILITIES and the BODY_NED
// frames are deprecated in common.xml but still sent by MAVSDK, MAVProxy
// and pymavlink, so the vehicle must answer them.
#![allow(deprecated)]

mod inbound;
mod telemetry;
mod units;

pub use inbound::{
    COMMAND_RETRANSMIT_WINDOW_S, FORCE_DISARM_MAGIC, clears_mavlink_failure, decode_failure,
};
pub use telemetry::{
    ARDUPILOT_CAPABILITIES, ARDUPILOT_VERSION, GEOFENCE_SENSOR, HEALTHY_SENSORS, PX4_CAPABILITIES,
    PX4_VERSION, RC_OVERRIDE_TIME_S, enabled_bits, health_bits, sensor_bits, sensor_messages,
};
pub use units::statustext;

use crate::env::DEFAULT_EPOCH_UNIX_S;
use crate::env::geodesy::LocalFrame;
use crate::link::AUTOPILOT_COMPID;
use crate::link::dialect::*;
use crate::link::flavor::Flavor;
use crate::link::ids::{LinkIndex, SystemId};
use crate::link::mission::MissionProtocol;
use crate::link::params::ParamServer;
use crate::math::Real;
use crate::vehicle::{Agent, Command, FlightMode, Outcome};
use telemetry::{
    SENSOR_MODEL_STREAMS, StreamGrid, Streams, default_rate_hz, flavor_sends, interval_for,
};

/// Which of a vehicle's links a message goes out on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkSel {
    /// Both links (telemetry, announcements).
    Both,
    /// Only the GCS or the API link: replies go where the request came
    /// from.
    Only(LinkIndex),
}

impl LinkSel {
    /// The link a reply goes back on: the one named, the GCS link for
    /// both.
    pub fn link(self) -> LinkIndex {
        match self {
            Self::Only(l) => l,
            Self::Both => LinkIndex::GCS,
        }
    }
}

/// Counters of what an endpoint received.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EndpointStats {
    /// Messages addressed to this vehicle (or broadcast) and handled.
    pub handled: u64,
    /// Messages addressed to another system or component, ignored.
    pub not_for_us: u64,
    /// Setpoints rejected for a non-finite field or an unsupported frame.
    pub rejected_setpoints: u64,
    /// Commands answered UNSUPPORTED.
    pub unsupported_commands: u64,
}

/// The latest command run, to tell a retransmission from a new one.
#[derive(Debug, Clone, Copy)]
struct LastCommand {
    id: u32,
    params: [u32; 7],
    time_s: Real,
    result: MavResult,
}

/// The MAVLink endpoint of one vehicle.
#[derive(Debug, Clone)]
pub struct Endpoint {
    /// MAVLink system ID.
    pub sysid: SystemId,
    /// Autopilot flavor.
    pub flavor: Flavor,
    frame: LocalFrame,
    streams: Streams,
    /// When each link's streams next go out.
    grids: [StreamGrid; 2],
    last_command: Option<LastCommand>,
    /// Receive counters.
    pub stats: EndpointStats,
    /// Unix time of simulated t = 0, µs (SYSTEM_TIME).
    pub epoch_unix_us: u64,
    /// The mission protocol (upload, download, progress).
    pub mission: MissionProtocol,
    /// The parameter table and protocol.
    pub params: ParamServer,
    /// The system ID of fleet vehicle 0 (to turn a system ID in a command,
    /// such as DO_FOLLOW's base, into an agent index).
    pub fleet_first_sysid: SystemId,
    /// The custom-mode number the HEARTBEAT shows while the vehicle stays
    /// in this mode, when it was entered by a number flown as another mode
    /// (ArduCopter POSHOLD, ArduPlane FBWA; [`Flavor::shown_as`]).
    mode_shown_as: Option<(FlightMode, u32)>,
    /// When the next DISTANCE_SENSOR / OBSTACLE_DISTANCE set is due, s.
    sensors_next_due_s: Real,
    /// When the next ADSB_VEHICLE round is due, s.
    adsb_next_due_s: Real,
    /// The world's ground, for TERRAIN_CHECK (flat at home without one).
    environment: std::sync::Arc<crate::env::Environment>,
    /// The local origin last announced in GPS_GLOBAL_ORIGIN (world NED m).
    origin_announced: Option<crate::math::Vector3>,
    /// The RC_CHANNELS_OVERRIDE in force.
    rc_override: RcOverride,
}

/// The latest RC_CHANNELS_OVERRIDE: the channels it overrides (µs) and
/// when it came (simulated s).
#[derive(Debug, Clone, Copy, Default)]
struct RcOverride {
    values: [Option<u16>; 18],
    time_s: Option<Real>,
}

impl Endpoint {
    /// An endpoint for system `sysid` of `flavor`, with positions converted
    /// through `frame` (the home tangent plane).
    pub fn new(agent: &Agent, sysid: SystemId, flavor: Flavor, frame: LocalFrame) -> Self {
        let off = |msg_id| {
            (SENSOR_MODEL_STREAMS.contains(&msg_id) && !agent.sensors_modelled())
                || !flavor_sends(flavor, msg_id)
        };
        let streams = Streams::new(|link, msg_id| {
            if off(msg_id) {
                -1.0
            } else {
                interval_for(default_rate_hz(flavor, link, msg_id))
            }
        });
        let grids = LinkIndex::ALL.map(|link| StreamGrid {
            period_s: streams.grid_period_s(link),
            next_due_s: 0.0,
        });
        Self {
            sysid,
            flavor,
            frame,
            streams,
            grids,
            last_command: None,
            stats: EndpointStats::default(),
            epoch_unix_us: DEFAULT_EPOCH_UNIX_S * 1_000_000,
            mission: MissionProtocol::for_flavor(flavor),
            params: ParamServer::new(agent, flavor, sysid),
            fleet_first_sysid: SystemId::MIN,
            mode_shown_as: None,
            sensors_next_due_s: 0.0,
            adsb_next_due_s: 0.0,
            environment: std::sync::Arc::default(),
            origin_announced: None,
            rc_override: RcOverride::default(),
        }
    }

    /// Gives the endpoint the world's environment (TERRAIN_CHECK answers
    /// from its terrain).
    pub fn set_environment(&mut self, env: std::sync::Arc<crate::env::Environment>) {
        self.environment = env;
    }

    /// The TERRAIN_REPORT answering a TERRAIN_CHECK at `lat_e7`, `lon_e7`:
    /// the terrain's height there (m MSL; home's height without a
    /// terrain) and the vehicle's height above the terrain under it.
    fn terrain_report(&self, agent: &Agent, lat_e7: i32, lon_e7: i32) -> MavMessage {
        let home = self.frame.origin();
        let ground_msl = |n: Real, e: Real| {
            self.environment
                .terrain
                .as_ref()
                .map_or(home.alt_msl_m, |t| t.height_msl_m(n, e))
        };
        let at = self.frame.to_ned(&crate::env::geodesy::GeoPoint {
            lat_deg: f64::from(lat_e7) / 1e7,
            lon_deg: f64::from(lon_e7) / 1e7,
            alt_msl_m: home.alt_msl_m,
        });
        let p = agent.pos_ned_m();
        let above = home.alt_msl_m - p.z - ground_msl(p.x, p.y);
        MavMessage::TERRAIN_REPORT(TERRAIN_REPORT_DATA {
            lat: lat_e7,
            lon: lon_e7,
            terrain_height: ground_msl(at.x, at.y) as f32,
            current_height: above as f32,
            // ArduPilot's TERRAIN_SPACING default; the whole map is loaded.
            spacing: 100,
            pending: 0,
            loaded: 1,
        })
    }

    /// Asks `agent` for the mode a SET_MODE or DO_SET_MODE named by
    /// `number` decodes to, and remembers the number to show when it is
    /// an alias.
    fn set_mode(&mut self, agent: &mut Agent, mode: FlightMode, number: u32) -> Outcome {
        let outcome = agent.command(Command::SetMode(mode));
        if outcome == Outcome::Accepted {
            self.mode_shown_as = self
                .flavor
                .shown_as(agent.kind(), mode, number)
                .map(|n| (mode, n));
        }
        outcome
    }

    /// The HEARTBEAT custom mode of `agent`'s mode: its alias number while
    /// it lasts, else the flavor's number.
    fn custom_mode(&self, agent: &Agent) -> u32 {
        match self.mode_shown_as {
            Some((mode, number)) if agent.mode() == mode => number,
            _ => self.flavor.custom_mode(agent.kind(), agent.mode()),
        }
    }

    /// True when a message with these targets is for this vehicle.
    pub fn is_for_us(&self, msg: &MavMessage) -> bool {
        use mavlink::Message;
        let sys_ok = msg
            .target_system_id()
            .is_none_or(|t| t == 0 || t == self.sysid.get());
        let comp_ok = msg
            .target_component_id()
            .is_none_or(|c| c == 0 || c == AUTOPILOT_COMPID);
        sys_ok && comp_ok
    }

    /// Counts a command the dialect does not know; true when it is addressed
    /// to this vehicle and deserves an UNSUPPORTED answer.
    pub fn unknown_command(&mut self, u: &crate::link::codec::UnknownCommand) -> bool {
        let ours = (u.target_system == 0 || u.target_system == self.sysid.get())
            && (u.target_component == 0 || u.target_component == AUTOPILOT_COMPID);
        if ours {
            self.stats.handled += 1;
            self.stats.unsupported_commands += 1;
        } else {
            self.stats.not_for_us += 1;
        }
        ours
    }
}
