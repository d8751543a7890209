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
pub mod geojson;
mod geometry;
pub mod heightmap;
mod impairment;
mod layout;
pub mod overrides;
mod parse;
pub mod ports;
pub mod script;
mod sections;

pub use sections::SpawnLayout;

use std::net::{IpAddr, SocketAddr};
use std::path::{Path, PathBuf};

use crate::config::{ConfigError, parse_toml, read_file};
use crate::env::atmosphere::Atmosphere;
use crate::env::geodesy::GeoPoint;
use crate::env::wind::WindConfig;
use crate::link::Flavor;
use crate::link::signing::SigningPolicy;
use crate::math::{Real, Vector3};
use crate::mission_file::MissionPlan;
use crate::params::VehicleParams;
use crate::scenario::script::ScriptItem;
use crate::vehicle::{Agent, AgentConfig, DescentProfile, FlightMode, MissionConfig, MissionType};
use crate::world::World;
use sections::ScenarioFile;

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
    pub sysid: u8,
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

/// One `[[fence]]` zone of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioFence {
    /// True for an inclusion zone, false for an exclusion zone.
    pub inclusion: bool,
    /// The zone, local north/east m.
    pub zone: crate::env::fence::Zone,
    /// The fleet indices it applies to (None: every scenario vehicle).
    pub vehicles: Option<Vec<usize>>,
}

impl ScenarioFence {
    /// True when the zone applies to fleet vehicle `index`.
    pub fn applies_to(&self, index: usize) -> bool {
        self.vehicles.as_ref().is_none_or(|v| v.contains(&index))
    }

    /// The zone as FENCE list items (global positions through `frame`;
    /// `seq` is renumbered when the list is stored).
    pub fn items(
        &self,
        frame: &crate::env::geodesy::LocalFrame,
    ) -> Vec<crate::vehicle::MissionItem> {
        use crate::env::fence::Zone;
        use crate::vehicle::mission::{AltitudeRef, MissionCommand, MissionTarget};
        let target = |n: Real, e: Real| {
            let g = frame.to_geo(&Vector3::new(n, e, 0.0));
            MissionTarget::Global {
                lat_lon_deg: Some((g.lat_deg, g.lon_deg)),
                alt_m: Some(0.0),
                alt_ref: AltitudeRef::Home,
            }
        };
        let inclusion = self.inclusion;
        match &self.zone {
            Zone::Polygon(p) => {
                let n = p.vertices_ne_m().len() as Real;
                p.vertices_ne_m()
                    .iter()
                    .map(|v| {
                        crate::vehicle::MissionItem::new(
                            0,
                            MissionCommand::FenceVertex {
                                target: target(v[0], v[1]),
                                inclusion,
                                vertex_count: n,
                            },
                        )
                    })
                    .collect()
            }
            Zone::Circle {
                center_ne_m,
                radius_m,
            } => vec![crate::vehicle::MissionItem::new(
                0,
                MissionCommand::FenceCircle {
                    target: target(center_ne_m[0], center_ne_m[1]),
                    inclusion,
                    radius_m: *radius_m,
                },
            )],
        }
    }
}

/// `[record] truth_rate_hz` unless set, Hz.
pub const DEFAULT_TRUTH_RATE_HZ: Real = 50.0;
/// The lowest `[record] truth_rate_hz`, Hz.
pub const MIN_TRUTH_RATE_HZ: Real = 0.1;
/// The highest `[record] truth_rate_hz`, Hz (and never above the physics
/// rate).
pub const MAX_TRUTH_RATE_HZ: Real = 1000.0;

/// The water of the default fleet: a pond 300 m by 177.5 m whose west
/// shore runs 7.5 m west of the boat (east 30 m in the by-kind layout),
/// so that the quadrotors (east 0 … 10 m), the rover (20 m south of home)
/// and the plane (30 m west) stand on dry ground.
pub const DEFAULT_POND: &str = "fleet = []\n\n[[water.area]]\n\
    polygon_ned_m = [[-150.0, 22.5], [-150.0, 200.0], [150.0, 200.0], [150.0, 22.5]]\n";

impl Scenario {
    /// Loads and validates a scenario file.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file (the scenario or a params file it
    /// names) and the key.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        let text = read_file(file)?;
        Self::parse(file, &text, &[])
    }

    /// Loads a scenario and appends `--fleet PARAMS:COUNT` groups to it.
    ///
    /// # Errors
    /// As [`Scenario::load`], plus a bad `--fleet` argument.
    pub fn load_with_fleet(file: &Path, fleet_args: &[String]) -> Result<Self, ConfigError> {
        let text = read_file(file)?;
        Self::parse(file, &text, fleet_args)
    }

    /// The scenario of `mavswarm run`: `file` with the `--fleet` groups
    /// appended, or without a file the command-line fleet (params resolve
    /// from the current folder), or without either the default fleet; the
    /// ports moved to `port_base` when given (`--port-base`).
    ///
    /// # Errors
    /// As [`Scenario::parse_with`].
    pub fn load_run(
        file: Option<&Path>,
        fleet_args: &[String],
        port_base: Option<u16>,
    ) -> Result<Self, ConfigError> {
        match file {
            Some(f) => Self::parse_with(f, &read_file(f)?, fleet_args, port_base),
            None if !fleet_args.is_empty() => Self::parse_with(
                &Path::new(".").join("<command line>"),
                "fleet = []\n",
                fleet_args,
                port_base,
            ),
            None => Self::parse_with(
                &Path::new(".").join("<default fleet>"),
                DEFAULT_POND,
                &default_fleet_args(),
                port_base,
            ),
        }
    }

    /// A scenario of the default home with the given `PARAMS:COUNT` groups
    /// (params names resolve against built-ins and `base_dir`).
    ///
    /// # Errors
    /// A bad argument or params file.
    pub fn from_fleet_args(fleet_args: &[String], base_dir: &Path) -> Result<Self, ConfigError> {
        let file = base_dir.join("<command line>");
        Self::parse(&file, "fleet = []\n", fleet_args)
    }

    /// Parses scenario TOML text; `file` names it in errors and anchors
    /// relative params paths.
    ///
    /// # Errors
    /// As [`Scenario::load`].
    pub fn from_text(file: &Path, text: &str) -> Result<Self, ConfigError> {
        Self::parse(file, text, &[])
    }

    /// The built-in default fleet of `cargo run`: three quadrotors, a
    /// plane, a rover and a boat (system IDs 1–6) in the by-kind layout:
    /// the quadrotors at home in a line towards east 5 m apart, the plane
    /// 30 m west of home facing north, the rover 20 m south of home, the
    /// boat 30 m east on a pond ([`DEFAULT_POND`]).
    pub fn default_fleet() -> Self {
        Self::parse(
            &Path::new(".").join("<default fleet>"),
            DEFAULT_POND,
            &default_fleet_args(),
        )
        .expect("built-in default fleet is valid")
    }

    /// Parses scenario `text` as if read from `file` (relative paths resolve
    /// from its folder), then appends `--fleet` groups.
    ///
    /// # Errors
    /// As [`Scenario::load`].
    pub fn parse(file: &Path, text: &str, fleet_args: &[String]) -> Result<Self, ConfigError> {
        Self::parse_with(file, text, fleet_args, None)
    }

    /// [`Scenario::parse`] with the fleet's ports moved to `port_base`
    /// (`run --port-base`; see [`ports::PortBases::port_base`]).
    ///
    /// # Errors
    /// As [`Scenario::load`], and a `port_base` outside
    /// [`ports::PORT_BASE_RANGE`] or given with `[link]` ports.
    pub fn parse_with(
        file: &Path,
        text: &str,
        fleet_args: &[String],
        port_base: Option<u16>,
    ) -> Result<Self, ConfigError> {
        Self::parse_text(file, text, fleet_args, port_base).map_err(|e| e.with_line(file, text))
    }

    fn parse_text(
        file: &Path,
        text: &str,
        fleet_args: &[String],
        port_base: Option<u16>,
    ) -> Result<Self, ConfigError> {
        let raw: ScenarioFile = parse_toml(file, text)?;
        let base = file.parent().unwrap_or(Path::new("."));
        parse::check_sim(file, &raw.sim)?;
        parse::check_env(file, &raw.env)?;
        parse::check_atmosphere(file, &raw.atmosphere)?;
        parse::check_record(file, &raw.record, raw.sim.physics_rate_hz)?;
        parse::check_script(file, &raw.script)?;
        let home = parse::parse_home(file, raw.home.as_ref())?;
        parse::check_water_spawn(file, &raw.water, &raw.spawn)?;
        let environment = geometry::build(
            file,
            base,
            &crate::env::geodesy::LocalFrame::new(home),
            &geometry::GeometrySections {
                terrain: raw.terrain.as_ref(),
                water_areas: &raw.water.area,
                water_below_msl_m: raw.water.below_msl_m,
                water_current_ne_mps: raw.water.current_ned_mps,
                obstacles: &raw.obstacle,
                collisions: &raw.collisions,
            },
        )?;
        let mut expanded = Vec::new();
        for entry in raw.fleet.iter().enumerate() {
            parse::expand_entry(file, base, entry, raw.spawn.start_alt_m, &mut expanded)?;
        }
        parse::expand_fleet_args(fleet_args, raw.spawn.start_alt_m, &mut expanded)?;
        if let Some(soc) = raw.battery.soc {
            crate::config::Checker::new(file, "battery").within("soc", soc, 0.0, 1.0)?;
            for e in &mut expanded {
                e.battery_soc.get_or_insert(soc);
            }
        }
        parse::check_bases(file, &expanded)?;
        let link_impairment =
            impairment::plan(file, raw.link_impairment.as_ref(), &raw.fleet, &expanded)?;
        let link = &raw.link;
        let layout = parse::plan_links(file, base, link, expanded.len(), port_base)?;
        // Where a boat of the default layout floats: anywhere without
        // water areas, else on them.
        let on_water = |n: Real, e: Real| {
            let w = &environment.water;
            let ground = environment
                .terrain
                .as_ref()
                .map_or(home.alt_msl_m, |t| t.height_msl_m(n, e));
            w.is_empty() || w.at(n, e, ground).is_some()
        };
        let mut vehicles = parse::place_vehicles(
            file,
            &raw.spawn,
            link,
            expanded,
            (layout.plan, layout.gcs_ip, layout.first_sysid),
            &on_water,
        )?;
        if let Some(drain) = raw.battery.drain {
            for v in &mut vehicles {
                v.agent.battery_drain = Some(drain);
            }
        }
        parse::check_script_vehicles(file, &raw.script, vehicles.len())?;
        let faults = faults::schedule(file, &raw.fault, &vehicles)?;
        let fences = parse::parse_fences(file, &raw.fence, &home, vehicles.len())?;
        let fence_max_alt_m = parse::check_fence_limits(file, &raw.fence_limits)?;
        let first_ports = [
            vehicles[0].gcs.local.port(),
            vehicles[0].api.local.port(),
            vehicles[0].api.remote.port(),
        ];
        Ok(Self {
            file: file.to_path_buf(),
            home,
            physics_rate_hz: raw.sim.physics_rate_hz,
            duration_s: raw.sim.duration_s,
            water_current_ned_mps: Vector3::new(
                raw.water.current_ned_mps[0],
                raw.water.current_ned_mps[1],
                0.0,
            ),
            vehicles,
            seed: raw.sim.seed,
            wind: raw.env,
            atmosphere: raw.atmosphere,
            environment,
            collision_radius_m: raw.sim.collision_radius_m,
            script: raw.script,
            faults,
            epoch_unix_s: raw.sim.epoch_unix_s,
            truth_rate_hz: raw.record.truth_rate_hz,
            fences,
            fence_max_alt_m,
            link_impairment,
            local_origin: raw.spawn.local_origin,
            link: LinkSettings {
                bind: link.bind,
                gcs_ip: layout.gcs_ip,
                api_remote_ip: link.api_remote_ip,
                ports: layout.port_map,
                first_ports,
                network_gcs_ports: layout.network_gcs_ports,
                signing: layout.signing,
                vehicle_signing: layout.vehicle_signing,
            },
        })
    }

    /// Gives a new agent what the scenario's environment holds for it (the
    /// water current for a boat): for the fleet at start and for vehicles
    /// spawned while running alike.
    pub fn prepare(&self, agent: &mut Agent) {
        if let Some(b) = agent.boat_mut() {
            b.water.current_ned_mps = self.water_current_ned_mps;
        }
        if self.fence_max_alt_m.is_some() {
            agent.config_mut().fence.max_alt_m = self.fence_max_alt_m;
        }
        agent.config_mut().local_origin = self.local_origin;
    }

    /// The world this scenario starts from.
    ///
    /// # Panics
    /// Never for a scenario from [`Scenario::load`]: its missions were
    /// validated when it was loaded.
    pub fn build_world(&self) -> World {
        let agents = self
            .vehicles
            .iter()
            .map(|v| {
                let mut a = Agent::new(&v.params, v.agent.clone());
                self.prepare(&mut a);
                a
            })
            .collect();
        let mut world = World::new(self.home, self.physics_rate_hz, agents)
            .with_environment(self.seed, self.wind.clone())
            .with_atmosphere(self.atmosphere)
            .with_geometry(self.environment.clone());
        let frame = *world.frame();
        for (i, (v, a)) in self
            .vehicles
            .iter()
            .zip(world.agents.iter_mut())
            .enumerate()
        {
            let mut fence = Vec::new();
            if let Some(plan) = &v.mission {
                let lists = plan
                    .vehicle_lists(v.agent.mission.home_item)
                    .expect("missions are validated when the scenario loads");
                for (kind, items) in lists {
                    if kind == MissionType::Fence {
                        fence = items;
                        continue;
                    }
                    a.set_mission_items(kind, items, &frame)
                        .expect("missions are validated when the scenario loads");
                }
            }
            for f in self.fences.iter().filter(|f| f.applies_to(i)) {
                fence.extend(f.items(&frame));
            }
            if !fence.is_empty() {
                a.set_mission_items(MissionType::Fence, fence, &frame)
                    .expect("fences are validated when the scenario loads");
            }
        }
        world
    }
}

/// The ArduPilot flavour's multirotor tuning, by `[control]` key of the
/// params file: position P 0.8 1/s (ArduCopter's PSC_POSXY_P is 1.0),
/// horizontal velocity P 3.0, I 1.0, D 0.5 (PSC_VELXY_P/I/D 2.0/1.0/0.5 in
/// ArduCopter's own units), at most 6 m/s (WPNAV_SPEED 600 cm/s) and
/// 3.5 m/s² (WPNAV_ACCEL 350 cm/s²) horizontally. Found by a sweep against
/// the measured ArduCopter SITL flight (`docs/references.md` F1) to meet
/// every limit of `mavswarm validate`'s comparison; the descent (LAND_SPEED
/// 0.5 m/s below 10 m) is the flavour's [`DescentProfile::ARDUPILOT`].
pub const ARDUPILOT_MULTIROTOR_TUNING: crate::airframe::ParamDefaults =
    crate::airframe::ParamDefaults {
        kind: crate::params::VehicleKind::Multirotor,
        table: "control",
        values: &[
            ("pos_p", 0.8),
            ("vel_xy_p", 3.0),
            ("vel_xy_i", 1.0),
            ("vel_xy_d", 0.5),
            ("speed_xy_max_mps", 6.0),
            ("accel_xy_max_mps2", 3.5),
        ],
    };

/// The params defaults a flavour gives its vehicles, applied where the
/// flavour is chosen (a scenario's fleet, a spawn) before the user's
/// params file or inline table, whose values win: the ArduPilot tuning of
/// multirotors ([`ARDUPILOT_MULTIROTOR_TUNING`]); PX4 keeps the airframe's
/// own values.
pub fn flavor_param_defaults(flavor: Flavor) -> Option<&'static crate::airframe::ParamDefaults> {
    match flavor {
        Flavor::Px4 => None,
        Flavor::Ardupilot => Some(&ARDUPILOT_MULTIROTOR_TUNING),
    }
}

/// The `--fleet` groups of the built-in default fleet.
fn default_fleet_args() -> Vec<String> {
    ["quad:3", "plane:1", "rover:1", "boat:1"]
        .iter()
        .map(|s| (*s).to_string())
        .collect()
}

/// The agent configuration a flavor implies, for the fleet of a scenario
/// and for vehicles spawned while running alike: PX4's OFFBOARD needs a
/// setpoint stream and PX4 holds at the end of a mission; ArduPilot's
/// mission item 0 is home and it stays in AUTO at the end; each has its own
/// default GCS-loss timeout.
pub fn flavor_config(flavor: Flavor) -> AgentConfig {
    AgentConfig {
        guided_needs_stream: flavor == Flavor::Px4,
        follow: match flavor {
            Flavor::Px4 => crate::vehicle::FollowConfig::default(),
            // FOLL_ENABLE 0 and zero offsets (the offset at mode entry).
            Flavor::Ardupilot => crate::vehicle::FollowConfig {
                enabled: false,
                offset_ned_m: Some(crate::math::Vector3::zeros()),
                ..crate::vehicle::FollowConfig::default()
            },
        },
        mission: MissionConfig {
            home_item: flavor == Flavor::Ardupilot,
            hold_at_end: flavor == Flavor::Px4,
            ignore_autocontinue: flavor == Flavor::Ardupilot,
        },
        datalink_loss_timeout_s: flavor.default_datalink_loss_timeout_s(),
        start_mode: match flavor {
            Flavor::Px4 => FlightMode::Hold,
            Flavor::Ardupilot => FlightMode::Manual,
        },
        after_takeoff: match flavor {
            Flavor::Px4 => FlightMode::Hold,
            Flavor::Ardupilot => FlightMode::Guided,
        },
        reposition_in_guided: flavor == Flavor::Ardupilot,
        guided_takeoff_required: flavor == Flavor::Ardupilot,
        ardupilot_mode_rules: flavor == Flavor::Ardupilot,
        guided_like_auto: flavor == Flavor::Ardupilot,
        rtl_to_rally: flavor == Flavor::Ardupilot,
        keep_mode_after_disarm: flavor == Flavor::Ardupilot,
        takeoff_only_on_ground: flavor == Flavor::Ardupilot,
        land_detector_all_modes: flavor == Flavor::Px4,
        descent: match flavor {
            Flavor::Px4 => DescentProfile::PX4,
            Flavor::Ardupilot => DescentProfile::ARDUPILOT,
        },
        // PX4 GF_ACTION 2 Hold, ArduPilot FENCE_ACTION 1 RTL.
        fence: crate::vehicle::FenceConfig {
            action: match flavor {
                Flavor::Px4 => crate::vehicle::FenceAction::Hold,
                Flavor::Ardupilot => crate::vehicle::FenceAction::ReturnToLaunch,
            },
            ..crate::vehicle::FenceConfig::default()
        },
        ..AgentConfig::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn control_of(text: &str, file: &Path) -> crate::control::multirotor::McGains {
        let w = Scenario::parse(file, text, &[])
            .expect("scenario")
            .build_world();
        w.agents[0]
            .multirotor()
            .expect("a multirotor")
            .params
            .control
    }

    /// Issue 23: an ArduPilot-flavoured quad from a scenario flies the
    /// flavour's tuning, a PX4 one the airframe's own gains, and a params
    /// file's own values win over the tuning (the keys it leaves out get
    /// the tuning).
    #[test]
    fn ardupilot_quads_get_the_tuning_and_a_params_file_still_wins() {
        let here = Path::new("<test>");
        let px4 = control_of("[[fleet]]\nparams = \"quad\"\n", here);
        let ap = control_of(
            "[[fleet]]\nparams = \"quad\"\nflavor = \"ardupilot\"\n",
            here,
        );
        let tuned = |c: &crate::control::multirotor::McGains| {
            [
                c.pos_p,
                c.vel_xy_p,
                c.vel_xy_i,
                c.vel_xy_d,
                c.speed_xy_max_mps,
                c.accel_xy_max_mps2,
            ]
        };
        let want: Vec<Real> = ARDUPILOT_MULTIROTOR_TUNING
            .values
            .iter()
            .map(|(_, v)| *v)
            .collect();
        assert_eq!(tuned(&ap).to_vec(), want);
        assert_eq!(tuned(&ap), [0.8, 3.0, 1.0, 0.5, 6.0, 3.5]);
        // PX4 keeps the built-in quad's values (params/quad.toml).
        assert_eq!(tuned(&px4), [0.95, 4.0, 0.4, 0.2, 5.0, 5.0]);
        // Everything else is the airframe's under either flavour.
        assert_eq!(ap.att_rp_p, px4.att_rp_p);
        assert_eq!(ap.vel_z_p, px4.vel_z_p);

        // A params file that sets pos_p and vel_xy_i and leaves the other
        // tuned keys out.
        let dir = std::env::temp_dir().join(format!("mavswarm-ap-tuning-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let tuned_keys: Vec<&str> = ARDUPILOT_MULTIROTOR_TUNING
            .values
            .iter()
            .map(|(k, _)| *k)
            .collect();
        let mut params: String = crate::airframe::BUILTIN
            .iter()
            .find(|(n, _)| *n == "quad")
            .unwrap()
            .1
            .lines()
            .filter(|l| !tuned_keys.iter().any(|k| l.starts_with(&format!("{k} "))))
            .map(|l| format!("{l}\n"))
            .collect();
        params = params.replace("[control]\n", "[control]\npos_p = 0.9\nvel_xy_i = 0.3\n");
        std::fs::write(dir.join("mine.toml"), params).unwrap();
        let file = dir.join("scen.toml");
        let mine = control_of(
            "[[fleet]]\nparams = \"mine.toml\"\nflavor = \"ardupilot\"\n",
            &file,
        );
        assert_eq!(tuned(&mine), [0.9, 3.0, 0.3, 0.5, 6.0, 3.5]);
        // The same file under PX4 has the quad's defaults where it is silent.
        let mine_px4 = control_of("[[fleet]]\nparams = \"mine.toml\"\n", &file);
        assert_eq!(
            tuned(&mine_px4)[..3],
            [
                0.9,
                crate::control::multirotor::McGains::default().vel_xy_p,
                0.3
            ]
        );
        // An inline table: its own values win as well.
        let inline = control_of(
            &format!(
                "[[fleet]]\nflavor = \"ardupilot\"\n[fleet.inline]\n{}",
                std::fs::read_to_string(dir.join("mine.toml"))
                    .unwrap()
                    .replace("\n[", "\n[fleet.inline.")
            ),
            here,
        );
        assert_eq!(tuned(&inline), [0.9, 3.0, 0.3, 0.5, 6.0, 3.5]);
        std::fs::remove_dir_all(&dir).ok();
    }
}
