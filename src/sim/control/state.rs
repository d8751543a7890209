//! The answers of the control API: a vehicle's identity and state, its
//! faults and battery, the clock, a link's impairment, and the world
//! events.

use crate::link::ids::SystemId;
use serde::Serialize;

use crate::math::Real;

/// One active fault, as the control endpoint shows it.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FaultInfo {
    /// The unit.
    pub unit: &'static str,
    /// The type.
    #[serde(rename = "type")]
    pub ty: &'static str,
    /// The instance (0: the whole unit).
    pub instance: u32,
    /// The value that goes with it.
    pub value: Real,
}

impl FaultInfo {
    /// The active faults of `faults`.
    pub fn list(faults: &crate::vehicle::faults::Faults) -> Vec<Self> {
        faults
            .entries()
            .into_iter()
            .map(|f| Self {
                unit: f.unit.name(),
                ty: f.ty.name(),
                instance: f.instance,
                value: f.value,
            })
            .collect()
    }
}

/// A vehicle's battery as `GET /vehicles` shows it: the truth and the
/// monitor's reading.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct BatteryState {
    /// State of charge, 0..1 (the truth).
    pub soc: Real,
    /// Terminal voltage, V (the truth).
    pub voltage_v: Real,
    /// Current, A.
    pub current_a: Real,
    /// Charge consumed, mAh.
    pub consumed_mah: Real,
    /// Energy consumed, J.
    pub energy_j: Real,
    /// The remaining fraction the autopilot reads (differs from `soc`
    /// under a fault), 0..1.
    pub reported_remaining: Real,
    /// `ok`, `low`, `critical` or `emergency`.
    pub level: &'static str,
    /// False when the pack does not drain (`drain = false`).
    pub drain: bool,
}

/// A vehicle's identity and ports.
#[derive(Debug, Clone, Serialize, PartialEq, Eq)]
pub struct VehicleInfo {
    /// Stable ID (the `vehicle N` index printed at start; spawned vehicles
    /// get the next unused one).
    pub id: u32,
    /// MAVLink network.
    pub network: usize,
    /// MAVLink system ID.
    pub sysid: SystemId,
    /// MAV_TYPE, lower case without the prefix (`quadrotor`).
    #[serde(rename = "type")]
    pub mav_type: String,
    /// The vehicle kind, as params files spell it (`multirotor`,
    /// `fixed_wing`, `rover`, `boat`).
    pub kind: &'static str,
    /// Airframe name.
    pub airframe: String,
    /// `px4` or `ardupilot`.
    pub flavor: String,
    /// GCS link: local address.
    pub gcs_local: String,
    /// GCS link: remote address.
    pub gcs_remote: String,
    /// API link: local address.
    pub api_local: String,
    /// API link: remote address.
    pub api_remote: String,
}

/// A vehicle's ground-truth state.
#[derive(Debug, Clone, Serialize)]
pub struct VehicleState {
    /// Identity and ports.
    #[serde(flatten)]
    pub info: VehicleInfo,
    /// Position, NED from home, m.
    pub position_ned_m: [Real; 3],
    /// Velocity, NED, m/s.
    pub velocity_ned_mps: [Real; 3],
    /// Roll, pitch, yaw, degrees.
    pub attitude_deg: [Real; 3],
    /// Latitude, longitude (degrees) and altitude AMSL (m).
    pub lat_lon_alt: [Real; 3],
    /// Armed.
    pub armed: bool,
    /// Flight mode.
    pub mode: String,
    /// Landed state.
    pub landed_state: String,
    /// The GCS link's counters (dropped frames by cause), peers and
    /// signing mode.
    pub gcs_link: crate::link::udp::LinkSnapshot,
    /// The API link's counters, peers and signing mode.
    pub api_link: crate::link::udp::LinkSnapshot,
    /// The faults injected and not cleared.
    pub faults: Vec<FaultInfo>,
    /// The battery.
    pub battery: BatteryState,
}

/// The simulated clock.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct ClockState {
    /// Simulated time since start (or the last reset), s.
    pub sim_time_s: Real,
    /// Physics ticks run.
    pub ticks: u64,
    /// Physics rate, Hz.
    pub physics_rate_hz: Real,
    /// Requested simulated seconds per wall second.
    pub speed: Real,
    /// True while paused.
    pub paused: bool,
    /// Achieved real-time factor over the latest second (0 while paused).
    pub real_time_factor: Real,
    /// Vehicles in the fleet.
    pub vehicles: usize,
}

/// One link's two directions (`GET /vehicles/{sysid}/link`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkChannelsState {
    /// To the vehicle.
    pub up: crate::link::impair::ChannelConfig,
    /// From the vehicle.
    pub down: crate::link::impair::ChannelConfig,
}

impl From<[crate::link::impair::ChannelConfig; 2]> for LinkChannelsState {
    fn from([up, down]: [crate::link::impair::ChannelConfig; 2]) -> Self {
        Self { up, down }
    }
}

/// A vehicle's scheduled outages, per link.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LinkOutages {
    /// On the GCS link.
    pub gcs: Vec<crate::link::impair::Outage>,
    /// On the API link.
    pub api: Vec<crate::link::impair::Outage>,
}

impl From<[Vec<crate::link::impair::Outage>; 2]> for LinkOutages {
    fn from([gcs, api]: [Vec<crate::link::impair::Outage>; 2]) -> Self {
        Self { gcs, api }
    }
}

/// A vehicle's link impairment (`GET`/`PUT /vehicles/{sysid}/link`); the
/// counters are in `GET /vehicles` (`gcs_link`, `api_link`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkImpairmentState {
    /// The vehicle's system ID.
    pub sysid: SystemId,
    /// The GCS link (0).
    pub gcs: LinkChannelsState,
    /// The API link (1).
    pub api: LinkChannelsState,
    /// True while the links are cut (every datagram dropped).
    pub cut: bool,
    /// The scenario's outages of this vehicle, simulated time.
    pub outages: LinkOutages,
}

/// Most world events kept for `GET /events` (older ones are dropped).
pub const EVENT_LOG_CAP: usize = 10_000;

/// Most world events one `GET /events` answer carries.
pub const EVENTS_PER_PAGE: usize = 1_000;

/// One world event (`GET /events`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorldEvent {
    /// Sequence number, from 1, increasing.
    pub seq: u64,
    /// Simulated time, s.
    pub t_s: Real,
    /// The vehicle's system ID.
    pub sysid: SystemId,
    /// Its MAVLink network (0 unless the fleet spans several).
    pub network: usize,
    /// `collision`, `crash`, `stopped` or `fence_breach`.
    pub kind: &'static str,
    /// The other vehicle of a collision, by system ID.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub other_sysid: Option<u32>,
    /// The obstacle of a collision, by index in the scenario.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacle: Option<usize>,
    /// Where the vehicle was, local NED m.
    pub pos_ned_m: [Real; 3],
    /// Relative speed of a collision, m/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rel_speed_mps: Option<Real>,
    /// Why (crashes and stops), or the limit broken (fence breaches).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// A page of world events (`GET /events?since=N`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventsPage {
    /// The events after `since`, oldest first (at most [`EVENTS_PER_PAGE`]).
    pub events: Vec<WorldEvent>,
    /// The `since` of the next request.
    pub next: u64,
    /// Events dropped from the log before they were read (the log keeps
    /// the last [`EVENT_LOG_CAP`]).
    pub dropped: u64,
}
