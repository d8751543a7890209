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
//! layout = "line"      # or "grid"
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
//! Every number has a range; a value outside it (or not finite) is refused
//! naming the file and the key, and `mavswarm` exits with code 2.
//!
//! | key | range |
//! | --- | --- |
//! | `sim.physics_rate_hz` | 50 … 10 000 Hz |
//! | `sim.duration_s` | > 0 … [`MAX_DURATION_S`] (10⁶ s) |
//! | `sim.collision_radius_m` | 0 … 100 m |
//! | `sim.epoch_unix_s` | 0 … [`MAX_EPOCH_UNIX_S`] (2100-01-01) |
//! | `sim.seed` | any `u64` |
//! | `home.lat_deg`, `home.lon_deg` | ±90°, ±180° ([`crate::env::bounds`]) |
//! | `home.alt_msl_m` | −500 … 10 000 m |
//! | `env.wind_ned_mps[k]` | ±100 m/s |
//! | `env.gust_std_mps` | 0 … 50 m/s |
//! | `env.gust_tau_s` | > 0 … [`MAX_TIME_CONSTANT_S`] (3600 s) |
//! | `water.current_ned_mps[k]` | ±10 m/s |
//! | `spawn.spacing_m` | > 0 … [`MAX_SPACING_M`] (10 km); every resulting position inside the world bound |
//! | `spawn.start_alt_m`, `fleet[i].start_alt_m` | 0 … 10 000 m |
//! | `fleet[i].count` | 1 … [`MAX_VEHICLES`], and at most [`MAX_VEHICLES`] vehicles in all (with `--fleet`) |
//! | `fleet[i].positions_ned_m[k]` | north, east within ±1000 km ([`crate::env::bounds::HORIZONTAL_M`]) |
//! | `fleet[i].heading_deg` | −360 … 360° |
//! | `fleet[i].datalink_loss_timeout_s` | > 0 … [`MAX_TIME_CONSTANT_S`] (3600 s) |
//! | `script[i].t_s` | 0 … [`MAX_DURATION_S`] |
//! | `script[i].alt_m` | > 0 … 100 km ([`crate::env::bounds::ALT_MAX_M`]) |
//! | `script[i].speed_mps` | > 0 … 1000 m/s ([`crate::env::bounds::SPEED_MAX_MPS`]) |
//! | `script[i].pos_ned_m` | inside the world bound ([`crate::env::bounds::check_ned`]) |
//! | `link.first_sysid` | 1 … 255 (the fleet must fit) |
//! | `link.*_port` | 1 … 65 535 |
//!
//! Files (scenario, params, missions) are read only when they are regular
//! files of at most 16 MiB ([`crate::config::MAX_FILE_BYTES`]).

pub mod overrides;
pub mod ports;

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::config::{Checker, ConfigError, parse_toml, read_file};
use crate::env::bounds;
use crate::env::geodesy::GeoPoint;
use crate::env::wind::WindConfig;
use crate::link::Flavor;
use crate::link::signing::{KEY_LEN, SigningKey, SigningPolicy};
use crate::math::{Real, Vector3};
use crate::mission_file::{self, MissionPlan};
use crate::params::{self, VehicleParams};
use crate::sim::script::ScriptItem;
use crate::vehicle::{Agent, AgentConfig, FailsafeAction, MissionConfig, VehicleKind};
use crate::world::World;

/// Unix time of simulated t = 0 unless `[sim] epoch_unix_s` says otherwise:
/// 2026-01-01T00:00:00Z. SYSTEM_TIME carries this epoch plus simulated time.
pub const DEFAULT_EPOCH_UNIX_S: u64 = 1_767_225_600;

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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    #[serde(default)]
    sim: SimSection,
    home: Option<HomeSection>,
    #[serde(default)]
    spawn: SpawnSection,
    #[serde(default)]
    link: LinkSection,
    #[serde(default)]
    env: WindConfig,
    #[serde(default)]
    script: Vec<ScriptItem>,
    #[serde(default)]
    water: WaterSection,
    fleet: Vec<FleetEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct SimSection {
    physics_rate_hz: Real,
    duration_s: Option<Real>,
    seed: u64,
    collision_radius_m: Real,
    epoch_unix_s: u64,
}

impl Default for SimSection {
    fn default() -> Self {
        Self {
            physics_rate_hz: 250.0,
            duration_s: None,
            seed: 0,
            collision_radius_m: 0.5,
            epoch_unix_s: DEFAULT_EPOCH_UNIX_S,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct HomeSection {
    lat_deg: Real,
    lon_deg: Real,
    alt_msl_m: Real,
}

/// `[water]`: the water the boats float on (flat, at home level).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct WaterSection {
    /// Current velocity [north, east], m/s.
    current_ned_mps: [Real; 2],
}

/// How vehicles without explicit positions are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpawnLayout {
    /// In a line towards east, `spacing_m` apart.
    Line,
    /// In a square grid, `spacing_m` apart, rows towards north.
    Grid,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct SpawnSection {
    layout: SpawnLayout,
    spacing_m: Real,
    start_alt_m: Real,
}

impl Default for SpawnSection {
    fn default() -> Self {
        Self {
            layout: SpawnLayout::Line,
            spacing_m: 5.0,
            start_alt_m: 0.0,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct LinkSection {
    bind: IpAddr,
    first_sysid: u32,
    gcs_local_port: Option<u32>,
    gcs_remote: Option<SocketAddr>,
    api_local_port: Option<u32>,
    api_remote_ip: IpAddr,
    api_remote_port: Option<u32>,
    signing: Option<SigningSection>,
}

/// `[link.signing]`: MAVLink 2 signing for every vehicle's links (see
/// `docs/signing.md`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SigningSection {
    /// The fleet's 32-byte key as 64 hexadecimal digits.
    key: Option<String>,
    /// A file holding the key (64 hexadecimal digits, or 32 raw bytes),
    /// relative to the scenario's folder.
    key_file: Option<String>,
    /// Drop unsigned and MAVLink 1 frames (default true).
    require: Option<bool>,
    /// `[[link.signing.vehicle]]`: per-vehicle keys or `require`.
    #[serde(default)]
    vehicle: Vec<VehicleSigningSection>,
}

/// `[[link.signing.vehicle]]`: one vehicle's own signing settings.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VehicleSigningSection {
    /// 0-based index in the expanded fleet.
    index: usize,
    /// Its key (default: the fleet's).
    key: Option<String>,
    /// Its key file (default: the fleet's key).
    key_file: Option<String>,
    /// Its `require` (default: the fleet's).
    require: Option<bool>,
}

/// Reads one key given as `key` or `key_file` (relative to `base`);
/// `None` when neither is given. `prefix` is the table's key path.
fn signing_key(
    file: &Path,
    base: &Path,
    prefix: &str,
    key: Option<&str>,
    key_file: Option<&str>,
) -> Result<Option<SigningKey>, ConfigError> {
    let key_err = |k: &str, m: String| ConfigError::invalid(file, format!("{prefix}.{k}"), m);
    let parsed = match (key, key_file) {
        (None, None) => return Ok(None),
        (Some(hex), None) => SigningKey::from_hex(hex).map_err(|m| key_err("key", m))?,
        (None, Some(name)) => {
            let path = base.join(name);
            let bytes = std::fs::read(&path).map_err(|e| {
                key_err("key_file", format!("{}: cannot read: {e}", path.display()))
            })?;
            match <[u8; KEY_LEN]>::try_from(bytes.as_slice()) {
                Ok(raw) if !bytes.iter().all(|b| b.is_ascii_hexdigit()) => SigningKey::new(raw),
                _ => SigningKey::from_hex(&String::from_utf8_lossy(&bytes)).map_err(|m| {
                    key_err(
                        "key_file",
                        format!("{}: {m} (or exactly 32 raw bytes)", path.display()),
                    )
                })?,
            }
        }
        (Some(_), Some(_)) => {
            return Err(key_err(
                "key",
                "expected one of `key` or `key_file`, not both".into(),
            ));
        }
    };
    if parsed.is_zero() {
        let k = if key.is_some() { "key" } else { "key_file" };
        return Err(key_err(
            k,
            "the all-zero key means \"no signing\" in MAVLink: choose another".into(),
        ));
    }
    Ok(Some(parsed))
}

impl SigningSection {
    /// The fleet's policy and one policy per vehicle of a fleet of `n`,
    /// reading key files relative to `base`.
    fn policies(
        &self,
        file: &Path,
        base: &Path,
        n: usize,
    ) -> Result<(SigningPolicy, Vec<SigningPolicy>), ConfigError> {
        let p = "link.signing";
        let key = signing_key(file, base, p, self.key.as_deref(), self.key_file.as_deref())?;
        if key.is_none() && self.vehicle.is_empty() {
            return Err(ConfigError::invalid(
                file,
                format!("{p}.key"),
                "expected exactly one of `key` (64 hexadecimal digits) or `key_file` (a path), \
                 or per-vehicle keys in [[link.signing.vehicle]]",
            ));
        }
        let require = self.require.unwrap_or(true);
        let fleet = SigningPolicy { key, require };
        let mut each = vec![fleet; n];
        let mut seen = vec![false; n];
        for (k, v) in self.vehicle.iter().enumerate() {
            let vp = format!("{p}.vehicle[{k}]");
            let bad = |key: &str, m: String| ConfigError::invalid(file, format!("{vp}.{key}"), m);
            if v.index >= n {
                return Err(bad(
                    "index",
                    format!("expected a fleet index below {n}, got {}", v.index),
                ));
            }
            if std::mem::replace(&mut seen[v.index], true) {
                return Err(bad(
                    "index",
                    format!("vehicle {} has settings already", v.index),
                ));
            }
            let own = signing_key(file, base, &vp, v.key.as_deref(), v.key_file.as_deref())?;
            let key = own.or(key);
            if key.is_none() {
                return Err(bad(
                    "key",
                    "expected `key` or `key_file` (the fleet has no key)".into(),
                ));
            }
            each[v.index] = SigningPolicy {
                key,
                require: v.require.unwrap_or(require),
            };
        }
        Ok((fleet, each))
    }
}

impl Default for LinkSection {
    fn default() -> Self {
        Self {
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            first_sysid: 1,
            gcs_local_port: None,
            gcs_remote: None,
            api_local_port: None,
            api_remote_ip: IpAddr::V4(Ipv4Addr::LOCALHOST),
            api_remote_port: None,
            signing: None,
        }
    }
}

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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FleetEntry {
    params: Option<String>,
    inline: Option<toml::Value>,
    #[serde(default = "one")]
    count: u32,
    #[serde(default)]
    flavor: Flavor,
    start_alt_m: Option<Real>,
    positions_ned_m: Option<Vec<Vec<Real>>>,
    heading_deg: Option<Real>,
    mission: Option<String>,
    /// Mobile base: the 0-based index (in the expanded fleet) of a rover or
    /// boat these multirotors return to and land on.
    base: Option<usize>,
    /// The data-link loss failsafe's action (PX4 NAV_DLL_ACT, ArduPilot
    /// FS_GCS_ENABLE): "disabled" (default), "hold", "return" or "land".
    datalink_loss_action: Option<FailsafeAction>,
    /// The data-link loss timeout, s (PX4 COM_DL_LOSS_T, default 10;
    /// ArduPilot FS_GCS_TIMEOUT, default 5).
    datalink_loss_timeout_s: Option<Real>,
}

fn one() -> u32 {
    1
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
    /// Two vehicles closer than this collide, m (`[sim] collision_radius_m`).
    pub collision_radius_m: Real,
    /// Scripted commands (`[[script]]`).
    pub script: Vec<ScriptItem>,
    /// Water current for the boats, NED m/s (`[water] current_ned_mps`).
    pub water_current_ned_mps: Vector3,
    /// The link addresses and the port map.
    pub link: LinkSettings,
}

struct Expanded {
    params: VehicleParams,
    flavor: Flavor,
    start_alt_m: Real,
    position: Option<(Real, Real)>,
    heading_rad: Real,
    mission: Option<MissionPlan>,
    base: Option<usize>,
    entry: Option<usize>,
    datalink_loss_action: FailsafeAction,
    datalink_loss_timeout_s: Real,
}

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

    /// The built-in default fleet of `cargo run`: three quadrotors, a rover
    /// and a boat, in a line towards east 5 m apart (system IDs 1–5). The
    /// flat world has no water yet, so the boat floats on the home plane.
    pub fn default_fleet() -> Self {
        // Three multirotors, a plane, a rover and a boat, 5 m apart in a line
        // towards east, all on the ground at home (the flat world has no
        // water yet: the boat rests on the same plane).
        let fleet = ["quad:3", "plane:1", "rover:1", "boat:1"];
        let args: Vec<String> = fleet.iter().map(|s| (*s).to_string()).collect();
        Self::from_fleet_args(&args, Path::new(".")).expect("built-in default fleet is valid")
    }

    /// Parses scenario `text` as if read from `file` (relative paths resolve
    /// from its folder), then appends `--fleet` groups.
    ///
    /// # Errors
    /// As [`Scenario::load`].
    pub fn parse(file: &Path, text: &str, fleet_args: &[String]) -> Result<Self, ConfigError> {
        let raw: ScenarioFile = parse_toml(file, text)?;
        let base = file.parent().unwrap_or(Path::new("."));
        let chk = Checker::new(file, "sim");
        chk.within("physics_rate_hz", raw.sim.physics_rate_hz, 50.0, 10_000.0)?;
        if let Some(d) = raw.sim.duration_s {
            chk.positive("duration_s", d)?;
            chk.within("duration_s", d, 0.0, MAX_DURATION_S)?;
        }
        chk.within("collision_radius_m", raw.sim.collision_radius_m, 0.0, 100.0)?;
        if raw.sim.epoch_unix_s > MAX_EPOCH_UNIX_S {
            return Err(chk.fail(
                "epoch_unix_s",
                format!(
                    "expected a Unix time in [0, {MAX_EPOCH_UNIX_S}] (up to 2100-01-01), got {}",
                    raw.sim.epoch_unix_s
                ),
            ));
        }
        let ec = Checker::new(file, "env");
        for (i, w) in raw.env.wind_ned_mps.iter().enumerate() {
            ec.within(&format!("wind_ned_mps[{i}]"), *w, -100.0, 100.0)?;
        }
        ec.within("gust_std_mps", raw.env.gust_std_mps, 0.0, 50.0)?;
        ec.positive("gust_tau_s", raw.env.gust_tau_s)?;
        ec.within("gust_tau_s", raw.env.gust_tau_s, 0.0, MAX_TIME_CONSTANT_S)?;
        for (i, item) in raw.script.iter().enumerate() {
            let c = Checker::new(file, format!("script[{i}]"));
            c.within("t_s", item.t_s, 0.0, MAX_DURATION_S)?;
            if let Some(a) = item.alt_m {
                c.positive("alt_m", a)?;
                c.within("alt_m", a, 0.0, bounds::ALT_MAX_M)?;
            }
            if let Some(v) = item.speed_mps {
                c.positive("speed_mps", v)?;
                c.within("speed_mps", v, 0.0, bounds::SPEED_MAX_MPS)?;
            }
            if let Some(p) = item.pos_ned_m {
                bounds::check_ned(&Vector3::new(p[0], p[1], p[2]))
                    .map_err(|e| c.fail("pos_ned_m", e))?;
            }
            if item.action == crate::sim::script::Action::Goto && item.pos_ned_m.is_none() {
                return Err(c.fail(
                    "pos_ned_m",
                    "missing key: `goto` needs pos_ned_m = [north, east, down]",
                ));
            }
        }
        let home = match &raw.home {
            Some(h) => {
                let c = Checker::new(file, "home");
                bounds::check_lat_lon(h.lat_deg, h.lon_deg).map_err(|e| {
                    let key = if h.lat_deg.is_finite() && h.lat_deg.abs() <= 90.0 {
                        "lon_deg"
                    } else {
                        "lat_deg"
                    };
                    c.fail(key, e)
                })?;
                c.within("alt_msl_m", h.alt_msl_m, -500.0, 10_000.0)?;
                GeoPoint {
                    lat_deg: h.lat_deg,
                    lon_deg: h.lon_deg,
                    alt_msl_m: h.alt_msl_m,
                }
            }
            None => DEFAULT_HOME,
        };
        let wc = Checker::new(file, "water");
        for (k, v) in raw.water.current_ned_mps.iter().enumerate() {
            wc.within(&format!("current_ned_mps[{k}]"), *v, -10.0, 10.0)?;
        }
        let sp = Checker::new(file, "spawn");
        sp.positive("spacing_m", raw.spawn.spacing_m)?;
        sp.within("spacing_m", raw.spawn.spacing_m, 0.0, MAX_SPACING_M)?;
        sp.within("start_alt_m", raw.spawn.start_alt_m, 0.0, 10_000.0)?;

        let mut expanded = Vec::new();
        for (i, entry) in raw.fleet.iter().enumerate() {
            let key = format!("fleet[{i}]");
            let c = Checker::new(file, key.clone());
            let params =
                match (&entry.params, &entry.inline) {
                    (Some(name), None) => params::load(name, base)?,
                    (None, Some(v)) => params::from_toml_value(
                        &params::Source {
                            file: file.to_path_buf(),
                            prefix: format!("{key}.inline"),
                        },
                        v.clone(),
                    )?,
                    _ => return Err(c.fail(
                        "params",
                        "expected exactly one of `params` (a name or file) or `inline` (a table)",
                    )),
                };
            if entry.count == 0 {
                return Err(c.fail("count", "expected at least 1"));
            }
            if expanded.len() + entry.count as usize > MAX_VEHICLES {
                return Err(c.fail(
                    "count",
                    format!(
                        "{} vehicles with the groups before: expected at most {MAX_VEHICLES} in all",
                        expanded.len() + entry.count as usize
                    ),
                ));
            }
            let start_alt = entry.start_alt_m.unwrap_or(raw.spawn.start_alt_m);
            c.within("start_alt_m", start_alt, 0.0, 10_000.0)?;
            let heading = entry.heading_deg.unwrap_or(0.0);
            c.within("heading_deg", heading, -360.0, 360.0)?;
            let dl_timeout = entry
                .datalink_loss_timeout_s
                .unwrap_or(entry.flavor.default_datalink_loss_timeout_s());
            c.positive("datalink_loss_timeout_s", dl_timeout)?;
            c.within(
                "datalink_loss_timeout_s",
                dl_timeout,
                0.0,
                MAX_TIME_CONSTANT_S,
            )?;
            let dl_action = entry.datalink_loss_action.unwrap_or_default();
            let kind = match &params {
                VehicleParams::Multirotor(_) => VehicleKind::Multirotor,
                VehicleParams::FixedWing(_) => VehicleKind::FixedWing,
                VehicleParams::Rover(_) => VehicleKind::Rover,
                VehicleParams::Boat(_) => VehicleKind::Boat,
            };
            if !dl_action.possible_for(kind) {
                return Err(c.fail(
                    "datalink_loss_action",
                    format!(
                        "a {} cannot land: expected \"disabled\", \"hold\" or \"return\"",
                        kind.name()
                    ),
                ));
            }
            if let Some(pos) = &entry.positions_ned_m {
                if pos.len() != entry.count as usize {
                    return Err(c.fail(
                        "positions_ned_m",
                        format!(
                            "expected {} positions (one per vehicle), got {}",
                            entry.count,
                            pos.len()
                        ),
                    ));
                }
                for (k, p) in pos.iter().enumerate() {
                    if p.len() != 2
                        || !p
                            .iter()
                            .all(|x| x.is_finite() && x.abs() <= bounds::HORIZONTAL_M)
                    {
                        return Err(c.fail(
                            &format!("positions_ned_m[{k}]"),
                            format!(
                                "expected [north_m, east_m], each within ±{} m of home",
                                bounds::HORIZONTAL_M
                            ),
                        ));
                    }
                }
            }
            let mission = match &entry.mission {
                Some(m) => {
                    let path = base.join(m);
                    let plan = mission_file::load(&path).map_err(|e| {
                        ConfigError::invalid(file, format!("{key}.mission"), e.to_string())
                    })?;
                    plan.vehicle_lists(entry.flavor == Flavor::Ardupilot)
                        .map_err(|e| {
                            ConfigError::invalid(
                                file,
                                format!("{key}.mission"),
                                format!("{}: {e}", path.display()),
                            )
                        })?;
                    Some(plan)
                }
                None => None,
            };
            for k in 0..entry.count as usize {
                expanded.push(Expanded {
                    mission: mission.clone(),
                    params: params.clone(),
                    flavor: entry.flavor,
                    start_alt_m: start_alt,
                    position: entry.positions_ned_m.as_ref().map(|p| (p[k][0], p[k][1])),
                    heading_rad: heading.to_radians(),
                    base: entry.base,
                    entry: Some(i),
                    datalink_loss_action: dl_action,
                    datalink_loss_timeout_s: dl_timeout,
                });
            }
        }
        for arg in fleet_args {
            let bad =
                |m: &str| ConfigError::invalid(Path::new("--fleet"), arg.clone(), m.to_string());
            let (name, count) = arg
                .rsplit_once(':')
                .ok_or_else(|| bad("expected PARAMS:COUNT, for example quad:3"))?;
            let count: u32 = count
                .parse()
                .map_err(|_| bad("expected a whole number after the colon"))?;
            if count == 0 {
                return Err(bad("expected a count of at least 1"));
            }
            if expanded.len() + count as usize > MAX_VEHICLES {
                return Err(bad(&format!(
                    "{} vehicles in all: expected at most {MAX_VEHICLES}",
                    expanded.len() + count as usize
                )));
            }
            let params = params::load(name, Path::new("."))?;
            for _ in 0..count {
                expanded.push(Expanded {
                    params: params.clone(),
                    flavor: Flavor::Px4,
                    start_alt_m: raw.spawn.start_alt_m,
                    position: None,
                    heading_rad: 0.0,
                    mission: None,
                    base: None,
                    entry: None,
                    datalink_loss_action: FailsafeAction::Disabled,
                    datalink_loss_timeout_s: Flavor::Px4.default_datalink_loss_timeout_s(),
                });
            }
        }
        if expanded.is_empty() {
            return Err(ConfigError::invalid(
                file,
                "fleet",
                "expected at least one vehicle",
            ));
        }
        let n = expanded.len();
        for e in &expanded {
            let (Some(b), Some(i)) = (e.base, e.entry) else {
                continue;
            };
            let c = Checker::new(file, format!("fleet[{i}]"));
            if !matches!(e.params, VehicleParams::Multirotor(_)) {
                return Err(c.fail("base", "only a multirotor can have a mobile base"));
            }
            match expanded.get(b).map(|x| &x.params) {
                Some(VehicleParams::Rover(_) | VehicleParams::Boat(_)) => {}
                _ => {
                    return Err(c.fail(
                        "base",
                        format!(
                            "expected the index (0..{n}) of a rover or boat in the fleet, got {b}"
                        ),
                    ));
                }
            }
        }
        let link = &raw.link;
        let lc = Checker::new(file, "link");
        let first_sysid = u8::try_from(link.first_sysid)
            .ok()
            .filter(|s| *s > 0)
            .ok_or_else(|| lc.fail("first_sysid", "expected a system ID in 1..=255"))?;
        if ports::network_of(n - 1, n, first_sysid).is_none() {
            return Err(lc.fail(
                "first_sysid",
                format!(
                    "{n} vehicles from system ID {first_sysid} do not fit in 1..=255; \
                     leave first_sysid at 1 to split the fleet into MAVLink networks of {} vehicles",
                    ports::NETWORK_SIZE
                ),
            ));
        }
        let port16 = |v: Option<u32>, key: &str| -> Result<Option<u16>, ConfigError> {
            v.map(|p| {
                u16::try_from(p)
                    .ok()
                    .filter(|p| *p > 0)
                    .ok_or_else(|| lc.fail(key, format!("port {p} is outside 1..=65535")))
            })
            .transpose()
        };
        let bases = ports::PortBases {
            gcs_remote: link.gcs_remote.map(|a| a.port()),
            gcs_local: port16(link.gcs_local_port, "gcs_local_port")?,
            api_local: port16(link.api_local_port, "api_local_port")?,
            api_remote: port16(link.api_remote_port, "api_remote_port")?,
        };
        let networks = ports::network_count(n, first_sysid);
        let net = |i: usize| ports::network_of(i, n, first_sysid).map_or(0, |x| x.0);
        let (plan, port_map) = ports::plan(n, networks, net, bases).map_err(|e| {
            let key = match &e {
                ports::PortError::Overlap { second, .. }
                | ports::PortError::OutOfRange { role: second, .. }
                | ports::PortError::NoBlock { role: second, .. } => match second {
                    ports::Role::GcsRemote(_) => "gcs_remote",
                    ports::Role::GcsLocal(_) => "gcs_local_port",
                    ports::Role::ApiLocal(_) => "api_local_port",
                    ports::Role::ApiRemote(_) => "api_remote_port",
                },
            };
            lc.fail(key, e.to_string())
        })?;
        let (signing, vehicle_signing) = match &link.signing {
            Some(sec) => sec.policies(file, base, n)?,
            None => (SigningPolicy::default(), vec![SigningPolicy::default(); n]),
        };
        let gcs_ip = link
            .gcs_remote
            .map_or(IpAddr::V4(Ipv4Addr::LOCALHOST), |a| a.ip());
        let mut network_gcs_ports = vec![0u16; networks];
        for p in &plan {
            network_gcs_ports[p.network] = p.gcs_remote;
        }
        let cols = (n as Real).sqrt().ceil() as usize;
        let mut vehicles = Vec::with_capacity(n);
        let mut slot = 0usize;
        for (i, (e, ports)) in expanded.into_iter().zip(plan).enumerate() {
            let (north, east) = e.position.unwrap_or_else(|| {
                let s = raw.spawn.spacing_m;
                let p = match raw.spawn.layout {
                    SpawnLayout::Line => (0.0, slot as Real * s),
                    SpawnLayout::Grid => ((slot / cols) as Real * s, (slot % cols) as Real * s),
                };
                slot += 1;
                p
            });
            if e.position.is_none() {
                bounds::check_ned(&Vector3::new(north, east, -e.start_alt_m)).map_err(|why| {
                    sp.fail(
                        "spacing_m",
                        format!(
                            "vehicle {i} of the {:?} layout would spawn outside the world: {why}; \
                             lower the spacing or the fleet size",
                            raw.spawn.layout
                        ),
                    )
                })?;
            }
            let agent = AgentConfig {
                spawn_ned_m: Vector3::new(north, east, -e.start_alt_m),
                spawn_yaw_rad: e.heading_rad,
                base_index: e.base,
                datalink_loss_action: e.datalink_loss_action,
                datalink_loss_timeout_s: e.datalink_loss_timeout_s,
                ..flavor_config(e.flavor)
            };
            let (network, sysid) = ports::network_of(i, n, first_sysid).unwrap_or((0, 1));
            vehicles.push(VehicleSpec {
                params: e.params,
                flavor: e.flavor,
                sysid,
                agent,
                gcs: LinkPlan {
                    local: SocketAddr::new(link.bind, ports.gcs_local),
                    remote: SocketAddr::new(gcs_ip, ports.gcs_remote),
                },
                api: LinkPlan {
                    local: SocketAddr::new(link.bind, ports.api_local),
                    remote: SocketAddr::new(link.api_remote_ip, ports.api_remote),
                },
                mission: e.mission,
                network,
            });
        }
        for (i, item) in raw.script.iter().enumerate() {
            if let Some(v) = item.vehicle
                && v >= vehicles.len()
            {
                return Err(ConfigError::invalid(
                    file,
                    format!("script[{i}].vehicle"),
                    format!("expected a fleet index below {}, got {v}", vehicles.len()),
                ));
            }
        }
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
            collision_radius_m: raw.sim.collision_radius_m,
            script: raw.script,
            epoch_unix_s: raw.sim.epoch_unix_s,
            link: LinkSettings {
                bind: link.bind,
                gcs_ip,
                api_remote_ip: link.api_remote_ip,
                ports: port_map,
                first_ports,
                network_gcs_ports,
                signing,
                vehicle_signing,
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
            .with_environment(self.seed, self.wind);
        let frame = *world.frame();
        for (v, a) in self.vehicles.iter().zip(world.agents.iter_mut()) {
            if let Some(plan) = &v.mission {
                let lists = plan
                    .vehicle_lists(v.agent.mission.home_item)
                    .expect("missions are validated when the scenario loads");
                for (kind, items) in lists {
                    a.set_mission_items(kind, items, &frame)
                        .expect("missions are validated when the scenario loads");
                }
            }
        }
        world
    }
}

/// The agent configuration a flavor implies, for the fleet of a scenario
/// and for vehicles spawned while running alike: PX4's OFFBOARD needs a
/// setpoint stream and PX4 holds at the end of a mission; ArduPilot's
/// mission item 0 is home and it stays in AUTO at the end; each has its own
/// default GCS-loss timeout.
pub fn flavor_config(flavor: Flavor) -> AgentConfig {
    AgentConfig {
        guided_needs_stream: flavor == Flavor::Px4,
        mission: MissionConfig {
            home_item: flavor == Flavor::Ardupilot,
            hold_at_end: flavor == Flavor::Px4,
        },
        datalink_loss_timeout_s: flavor.default_datalink_loss_timeout_s(),
        ..AgentConfig::default()
    }
}
