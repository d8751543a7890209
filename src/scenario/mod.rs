//! Scenario files: home, physics rate, links and the fleet, in any of the
//! paper's three import modes (section 4.2): params written inline, one
//! params file per vehicle, or a list of params files with a count each.
//!
//! ```toml
//! [sim]
//! physics_rate_hz = 250.0
//!
//! [home]
//! lat_deg = 47.397742
//! lon_deg = 8.545594
//! alt_msl_m = 488.0
//!
//! [spawn]
//! layout = "by_kind"   # the default; or "line", "grid"
//! spacing_m = 5.0
//! start_alt_m = 5.0
//!
//! [[fleet]]
//! params = "quad"      # a built-in name or a params file (relative to this file)
//! count = 3
//! mission = "missions/quad_square.plan"   # optional, relative to this file
//!
//! [[fleet]]
//! params = "rover"
//!
//! [water]             # boats drift with this current
//! current_ned_mps = [0.2, 0.0]
//!
//! [[fleet]]            # a quad whose RTL returns to and lands on vehicle 3
//! params = "quad"
//! base = 3             # 0-based index of a rover or boat in the expanded fleet
//!
//! [link.signing]       # optional: MAVLink 2 signing (docs/signing.md)
//! key_file = "fleet.key"   # or key = "<64 hex digits>"; relative to this file
//! require = true       # default: drop unsigned frames
//!
//! [[link.signing.vehicle]] # optional: one vehicle's own key or require
//! index = 2            # 0-based index in the expanded fleet
//! key_file = "vehicle2.key"
//! ```
//!
//! ```toml
//! [[fence]]            # a geofence zone, stored in every vehicle's FENCE list
//! type = "inclusion"   # or "exclusion"
//! circle = { center_ned_m = [0.0, 0.0], radius_m = 100.0 }
//!
//! [[fence]]
//! type = "exclusion"
//! polygon_ned_m = [[20.0, 20.0], [40.0, 20.0], [40.0, 40.0]]
//! vehicles = [0, 2]    # optional: only these (0-based) vehicles
//!
//! [fence_limits]
//! max_alt_m = 60.0     # the fence's ceiling above home
//! ```
//!
//! The zones follow the zones of a vehicle's mission plan in its FENCE
//! list (a GCS downloads them; an upload or clear replaces them). The
//! breach actions are the flavor's parameters (GF_ACTION, FENCE_ACTION:
//! `docs/parameters.md`). Vehicles spawned while running get the altitude
//! limit but no zones.
//!
//! Every number has a range; a value outside it (or not finite) is refused
//! naming the file and the key, and `mavswarm` exits with code 2.
//!
//! | key | range |
//! | --- | --- |
//! | `sim.physics_rate_hz` | 50 … 10 000 Hz |
//! | `sim.duration_s` | > 0 … [`MAX_DURATION_S`] (10⁶ s) |
//! | `sim.collision_radius_m` | 0 … 100 m (ignored: kept so that older scenarios load; collisions use each vehicle's radius, `fleet[i].collision_radius_m`) |
//! | `sim.epoch_unix_s` | 0 … [`MAX_EPOCH_UNIX_S`] (2100-01-01) |
//! | `sim.seed` | any `u64` |
//! | `home.lat_deg`, `home.lon_deg` | ±90°, ±180° ([`crate::env::bounds`]) |
//! | `home.alt_msl_m` | −500 … 10 000 m |
//! | `env.wind_ned_mps[k]` | ±100 m/s |
//! | `env.gust_std_mps` | 0 … 50 m/s |
//! | `env.gust_tau_s` | > 0 … [`MAX_TIME_CONSTANT_S`] (3600 s) |
//! | `atmosphere.temperature_offset_k` | −50 … 50 K (ISA sea-level temperature offset) |
//! | `atmosphere.sea_level_pressure_pa` | 80 000 … 110 000 Pa (default 101 325) |
//! | `atmosphere.enabled` | `true` (default: ISA) or `false` (1.225 kg/m³ everywhere) |
//! | `water.current_ned_mps[k]` | ±10 m/s |
//! | `spawn.layout` | `"by_kind"` (default: each kind in its own compact block, the blocks apart so that the kinds' first moves do not cross; boats on the water areas, when there are any; planes on runways of their own; see `scenario::layout`), `"line"` (towards east) or `"grid"` (square, rows towards north) |
//! | `spawn.spacing_m` | > 0 … [`MAX_SPACING_M`] (10 km); every resulting position inside the world bound |
//! | `spawn.start_alt_m`, `fleet[i].start_alt_m` | 0 … 10 000 m |
//! | `spawn.local_origin` | `"vehicle"` (default: each vehicle's local frame from its spawn point) or `"fleet"` (from home, shared) |
//! | `fleet[i].count` | 1 … [`MAX_VEHICLES`], and at most [`MAX_VEHICLES`] vehicles in all (with `--fleet`) |
//! | `fleet[i].positions_ned_m[k]` | north, east within ±1000 km ([`crate::env::bounds::HORIZONTAL_M`]) |
//! | `fleet[i].heading_deg` | −360 … 360° |
//! | `fleet[i].datalink_loss_timeout_s` | > 0 … [`MAX_TIME_CONSTANT_S`] (3600 s) |
//! | `fleet[i].rangefinder` | `"none"` (default), `"down"` (DISTANCE_SENSOR id 0, PITCH_270), `"forward"` (id 1, NONE) or `"both"` |
//! | `fleet[i].proximity_ring_sectors` | 0 (default: no ring) … 72 ([`crate::vehicle::MAX_RING_SECTORS`]; OBSTACLE_DISTANCE) |
//! | `fleet[i].proximity_range_m` | 1 … 500 m (default 40; [`crate::vehicle::SENSOR_RANGE_RANGE_M`]) |
//! | `fleet[i].proximity_rate_hz` | 1 … 50 Hz (default 10; [`crate::vehicle::SENSOR_RATE_RANGE_HZ`]) |
//! | `fleet[i].adsb_range_m` | 1 … 100 000 m (default: no ADSB_VEHICLE; [`crate::vehicle::ADSB_RANGE_RANGE_M`]) |
//! | `fault[i].t_s` | 0 … [`MAX_DURATION_S`] |
//! | `fault[i].vehicle` | a fleet index (all vehicles when absent) |
//! | `fault[i].unit` | `gyro`, `accel`, `mag`, `baro`, `gps`, `airspeed`, `battery`, `motor`, `servo`, `rc_signal`, `mavlink_signal` (and the unsupported `optical_flow`, `vio`, `distance_sensor`, `avoidance`), one the vehicle has |
//! | `fault[i].type` | `ok`, `off` (default), `stuck`, `garbage`, `wrong`, `slow`, `delayed`, `intermittent`, one the unit takes |
//! | `fault[i].instance` | 0 (all, default) … 16 ([`crate::vehicle::faults::MAX_FAULT_INSTANCE`]), one the vehicle has |
//! | `fault[i].value` | ±10⁶ ([`faults::MAX_FAULT_VALUE`]) |
//! | `fault[i].duration_s` | > 0 … [`MAX_DURATION_S`] (kept when absent) |
//! | `fleet[i].battery_soc` | 0 … 1 (the battery's state of charge at the start; default `battery.soc`, else 1) |
//! | `battery.soc` | 0 … 1 (every vehicle's state of charge at the start; default 1) |
//! | `battery.drain` | `true` or `false` (overrides every pack's `[battery] drain`; false: always full at 4.05 V per cell) |
//! | `script[i].soc` | 0 … 1 (`action = "battery"`: sets the state of charge) |
//! | `script[i].t_s` | 0 … [`MAX_DURATION_S`] |
//! | `script[i].alt_m` | > 0 … 100 km ([`crate::env::bounds::ALT_MAX_M`]) |
//! | `script[i].speed_mps` | > 0 … 1000 m/s ([`crate::env::bounds::SPEED_MAX_MPS`]) |
//! | `script[i].pos_ned_m` | inside the world bound ([`crate::env::bounds::check_ned`]) |
//! | `fence[i].type` | `"inclusion"` (stay inside; inside at least one inclusion zone) or `"exclusion"` (stay out) |
//! | `fence[i].polygon_ned_m[k]` | `[north, east]` within ±1000 km; at least 3 vertices (a closing repeat of the first is dropped), at most 100 000 |
//! | `fence[i].polygon_lat_lon[k]` | `[lat, lon]` degrees (±90°, ±180°), placed from home, within ±1000 km of it |
//! | `fence[i].circle` | `{ center_ned_m = [n, e], radius_m = r }`: centre within ±1000 km, 0 < r ≤ 1000 km |
//! | `fence[i]` | exactly one of `polygon_ned_m`, `polygon_lat_lon`, `circle`; at most 10 000 zones |
//! | `fence[i].vehicles[k]` | 0-based indices of the expanded fleet (default: every scenario vehicle) |
//! | `fence_limits.max_alt_m` | > 0 … 10 000 m above home (GF_MAX_VER_DIST / FENCE_ALT_MAX; default none) |
//! | `link.first_sysid` | 1 … 255 (the fleet must fit) |
//! | `link_impairment.preset`, `fleet[i].link_impairment.preset` | `"none"` (default), `"sik"`, `"wifi"`, `"lte"` ([`crate::link::impair::Preset`]) |
//! | `link_impairment.links` | `"both"` (default), `"gcs"`, `"api"` |
//! | `link_impairment.loss`, `.burst.p_good_bad`, `.burst.p_bad_good`, `.burst.loss_good`, `.burst.loss_bad` | 0 … 1 (`loss` and `burst` not both in one table) |
//! | `link_impairment.latency_ms` | 0 … 60 000 ms |
//! | `link_impairment.jitter_ms` | 0 … 10 000 ms (σ of the Gaussian jitter) |
//! | `link_impairment.bandwidth_bytes_per_s` | 0 (unlimited) or 10 … 10⁹ bytes/s |
//! | `link_impairment.queue_bytes` | 0 … 10⁸ bytes (default 16 384) |
//! | `link_impairment.up.*`, `link_impairment.down.*` | the same keys, for one direction (up: to the vehicle) |
//! | `fleet[i].link_impairment` | the same keys (no `outage`), replacing `[link_impairment]` for the group |
//! | `link_impairment.outage[k].at_s` | 0 … [`MAX_DURATION_S`] |
//! | `link_impairment.outage[k].duration_s` | > 0 … [`MAX_DURATION_S`] |
//! | `link_impairment.outage[k].vehicles[j]` | 0-based indices of the expanded fleet (default: every vehicle) |
//! | `link_impairment.outage[k].links` | `"both"` (default), `"gcs"`, `"api"` |
//! | `link.*_port` | 1 … 65 535 |
//!
//! Files (scenario, params, missions) are read only when they are regular
//! files of at most 16 MiB ([`crate::config::MAX_FILE_BYTES`]).

pub mod faults;
mod fence;
mod flavor;
pub mod geojson;
mod geometry;
pub mod heightmap;
mod impairment;
mod layout;
mod load;
pub mod overrides;
mod parse;
pub mod ports;
pub mod script;
mod sections;
mod world;

pub use fence::ScenarioFence;
pub use flavor::{ARDUPILOT_MULTIROTOR_TUNING, flavor_config, flavor_param_defaults};
pub use load::DEFAULT_POND;
pub use sections::SpawnLayout;

use crate::link::ids::SystemId;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;

use crate::env::atmosphere::Atmosphere;
use crate::env::geodesy::GeoPoint;
use crate::env::wind::WindConfig;
use crate::link::Flavor;
use crate::link::signing::SigningPolicy;
use crate::math::{Real, Vector3};
use crate::mission_file::MissionPlan;
use crate::params::VehicleParams;
use crate::scenario::script::ScriptItem;
use crate::vehicle::AgentConfig;

pub use crate::env::DEFAULT_EPOCH_UNIX_S;

/// The built-in default home: PX4 SITL's Zurich Irchel park.
pub const DEFAULT_HOME: GeoPoint = GeoPoint {
    lat_deg: 47.397742,
    lon_deg: 8.545594,
    alt_msl_m: 488.0,
};

/// Most vehicles in one scenario: every `[[fleet]]` group and `--fleet`
/// argument together (a count beyond it would only exhaust memory).
pub const MAX_VEHICLES: usize = 10_000;

/// Longest simulated duration, s (`[sim] duration_s`, `--duration`,
/// `script[i].t_s`): 10⁶ s, about 11.6 days.
pub const MAX_DURATION_S: Real = 1.0e6;

/// Largest spacing of the spawn layout, m (`[spawn] spacing_m`).
pub const MAX_SPACING_M: Real = 1.0e4;

/// Largest time constant or timeout, s (`env.gust_tau_s`,
/// `fleet[i].datalink_loss_timeout_s`).
pub const MAX_TIME_CONSTANT_S: Real = 3600.0;

/// Latest simulated epoch, Unix s (`[sim] epoch_unix_s`): 2100-01-01T00:00:00Z.
pub const MAX_EPOCH_UNIX_S: u64 = 4_102_444_800;

/// The addresses of a fleet's links, kept to place vehicles spawned while
/// running.
#[derive(Debug, Clone)]
pub struct LinkSettings {
    /// The address sockets bind (loopback unless told otherwise).
    pub bind: IpAddr,
    /// The GCS's address (its port is network 0's GCS port).
    pub gcs_ip: IpAddr,
    /// The address API links stream to.
    pub api_remote_ip: IpAddr,
    /// The ports in use and what uses them.
    pub ports: ports::PortMap,
    /// The GCS port of each MAVLink network.
    pub network_gcs_ports: Vec<u16>,
    /// Vehicle 0's GCS local, API local and API remote ports: a vehicle
    /// spawned while running with ID `id` prefers these plus `id`.
    pub first_ports: [u16; 3],
    /// MAVLink 2 signing of the fleet's links (`[link.signing]`), also for
    /// vehicles spawned while running.
    pub signing: SigningPolicy,
    /// Each scenario vehicle's signing, by fleet index: the fleet's unless
    /// `[[link.signing.vehicle]]` says otherwise.
    pub vehicle_signing: Vec<SigningPolicy>,
}

impl LinkSettings {
    /// The signing of scenario vehicle `index` (the fleet's for any other
    /// index, as for vehicles spawned while running).
    pub fn signing_for(&self, index: usize) -> SigningPolicy {
        self.vehicle_signing
            .get(index)
            .copied()
            .unwrap_or(self.signing)
    }

    /// Warnings about the link setup to print at start: a `bind` address
    /// other than loopback without required signing lets anyone on the
    /// network command the vehicles.
    pub fn security_warnings(&self) -> Vec<String> {
        // Spawned vehicles get the fleet's policy, so it must enforce too.
        let mut w = Vec::new();
        let enforced = |p: &SigningPolicy| p.key.is_some() && p.require;
        let all = enforced(&self.signing) && self.vehicle_signing.iter().all(enforced);
        if !self.bind.is_loopback() && !all {
            w.push(format!(
                "[link] bind = {} is reachable from other hosts and MAVLink signing is not required: \
                 anyone who can reach these ports can command the vehicles (set [link.signing] key and require = true)",
                self.bind
            ));
        }
        w
    }
}

/// One link of a vehicle: where it listens and where it sends unasked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkPlan {
    /// The local address the socket binds.
    pub local: SocketAddr,
    /// The fixed remote it streams to (peers that send to it are added).
    pub remote: SocketAddr,
}

/// One vehicle of the expanded fleet.
#[derive(Debug, Clone)]
pub struct VehicleSpec {
    /// Airframe params.
    pub params: VehicleParams,
    /// Autopilot flavor.
    pub flavor: Flavor,
    /// MAVLink system ID.
    pub sysid: SystemId,
    /// Agent settings (spawn position, timeouts…).
    pub agent: AgentConfig,
    /// The GCS link (QGroundControl, MAVProxy: 18570+i → 14550).
    pub gcs: LinkPlan,
    /// The API link (MAVSDK: 14580+i → 14540+i).
    pub api: LinkPlan,
    /// The mission (and fence, rally) the vehicle starts with.
    pub mission: Option<MissionPlan>,
    /// The MAVLink network (0 unless the fleet exceeds one network's 254
    /// system IDs; see [`ports`]).
    pub network: usize,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where it came from.
    pub file: PathBuf,
    /// Home: the origin of the NED frame, on the ground.
    pub home: GeoPoint,
    /// Physics rate, Hz.
    pub physics_rate_hz: Real,
    /// Stop after this much simulated time, s.
    pub duration_s: Option<Real>,
    /// Unix time of simulated t = 0, s (SYSTEM_TIME).
    pub epoch_unix_s: u64,
    /// The fleet, in system-ID order.
    pub vehicles: Vec<VehicleSpec>,
    /// Seed of the world's random streams (`[sim] seed`).
    pub seed: u64,
    /// Wind and gusts (`[env]`).
    pub wind: WindConfig,
    /// The atmosphere (`[atmosphere]`): ISA with sea-level offsets.
    pub atmosphere: Atmosphere,
    /// The terrain, water, obstacles and collision settings
    /// (`[terrain]`, `[[water.area]]`, `[[obstacle]]`, `[collisions]`).
    pub environment: crate::env::Environment,
    /// Two vehicles closer than this collide, m (`[sim] collision_radius_m`).
    pub collision_radius_m: Real,
    /// Scripted commands (`[[script]]`).
    pub script: Vec<ScriptItem>,
    /// Scheduled faults (`[[fault]]`).
    pub faults: Vec<faults::ScheduledFault>,
    /// Water current for the boats, NED m/s (`[water] current_ned_mps`).
    pub water_current_ned_mps: Vector3,
    /// The link addresses and the port map.
    pub link: LinkSettings,
    /// Truth rows per simulated second when recording (`[record]
    /// truth_rate_hz`).
    pub truth_rate_hz: Real,
    /// The geofence zones (`[[fence]]`), stored in the vehicles' FENCE
    /// lists after the zones of their mission plans.
    pub fences: Vec<ScenarioFence>,
    /// The fence altitude limit above home, m (`[fence_limits]
    /// max_alt_m`; PX4 GF_MAX_VER_DIST, ArduPilot FENCE_ALT_MAX).
    pub fence_max_alt_m: Option<Real>,
    /// The link impairment of every vehicle link (`[link_impairment]`,
    /// `[[fleet]] link_impairment`; README "Link impairment"). Batch runs
    /// have no MAVLink traffic and ignore it.
    pub link_impairment: crate::link::impair::ImpairmentPlan,
    /// Where each vehicle's local frame has its origin (`[spawn]
    /// local_origin`).
    pub local_origin: crate::vehicle::LocalOrigin,
}

/// `[record] truth_rate_hz` unless set, Hz.
pub const DEFAULT_TRUTH_RATE_HZ: Real = 50.0;
/// The lowest `[record] truth_rate_hz`, Hz.
pub const MIN_TRUTH_RATE_HZ: Real = 0.1;
/// The highest `[record] truth_rate_hz`, Hz (and never above the physics
/// rate).
pub const MAX_TRUTH_RATE_HZ: Real = 1000.0;
