//! The scenario file's TOML sections as read (serde), before checking.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::Path;

use serde::Deserialize;

use super::DEFAULT_EPOCH_UNIX_S;
use crate::config::ConfigError;
use crate::env::atmosphere::Atmosphere;
use crate::env::wind::WindConfig;
use crate::link::Flavor;
use crate::link::signing::{KEY_LEN, SigningKey, SigningPolicy};
use crate::math::Real;
use crate::scenario::script::ScriptItem;
use crate::vehicle::FailsafeAction;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ScenarioFile {
    #[serde(default)]
    pub(super) sim: SimSection,
    pub(super) home: Option<HomeSection>,
    #[serde(default)]
    pub(super) spawn: SpawnSection,
    #[serde(default)]
    pub(super) link: LinkSection,
    #[serde(default)]
    pub(super) env: WindConfig,
    #[serde(default)]
    pub(super) atmosphere: Atmosphere,
    pub(super) terrain: Option<super::geometry::TerrainSection>,
    #[serde(default)]
    pub(super) obstacle: Vec<super::geometry::ObstacleSection>,
    #[serde(default)]
    pub(super) collisions: crate::env::CollisionConfig,
    #[serde(default)]
    pub(super) script: Vec<ScriptItem>,
    #[serde(default)]
    pub(super) fault: Vec<crate::scenario::faults::FaultSection>,
    #[serde(default)]
    pub(super) water: WaterSection,
    #[serde(default)]
    pub(super) record: RecordSection,
    #[serde(default)]
    pub(super) fence: Vec<FenceSection>,
    #[serde(default)]
    pub(super) fence_limits: FenceLimitsSection,
    #[serde(default)]
    pub(super) battery: BatterySection,
    /// `[link_impairment]` (with its `outage` list), checked by
    /// `impairment::plan`.
    pub(super) link_impairment: Option<toml::Value>,
    pub(super) fleet: Vec<FleetEntry>,
}

/// `[battery]`: every vehicle's battery at the start (a fleet entry's
/// `battery_soc` wins over `soc`).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct BatterySection {
    /// State of charge at the start, 0..1 (default 1).
    pub(super) soc: Option<Real>,
    /// Overrides every pack's `drain` (false: always full, no sag).
    pub(super) drain: Option<bool>,
}

/// Whether a `[[fence]]` zone keeps the vehicle in or out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum FenceKind {
    Inclusion,
    Exclusion,
}

/// `[[fence]]`: one zone of the geofence, for every vehicle or those
/// listed.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FenceSection {
    #[serde(rename = "type")]
    pub(super) kind: FenceKind,
    pub(super) polygon_ned_m: Option<Vec<[Real; 2]>>,
    pub(super) polygon_lat_lon: Option<Vec<[Real; 2]>>,
    pub(super) circle: Option<FenceCircleSection>,
    pub(super) vehicles: Option<Vec<usize>>,
}

/// `circle = { center_ned_m = [n, e], radius_m = r }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FenceCircleSection {
    /// The circle's centre, `[north, east]` m from home.
    pub(super) center_ned_m: [Real; 2],
    /// Its radius, m (> 0, within the world's horizontal bound).
    pub(super) radius_m: Real,
}

/// `[fence_limits]`: the fence's altitude limit for every vehicle.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct FenceLimitsSection {
    pub(super) max_alt_m: Option<Real>,
}

/// `[record]`: what `--record DIR` records.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RecordSection {
    /// Rows per second of the truth CSV, Hz (default 50; at most the
    /// physics rate).
    pub(super) truth_rate_hz: Real,
}

impl Default for RecordSection {
    fn default() -> Self {
        Self {
            truth_rate_hz: super::DEFAULT_TRUTH_RATE_HZ,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct SimSection {
    pub(super) physics_rate_hz: Real,
    pub(super) duration_s: Option<Real>,
    pub(super) seed: u64,
    pub(super) collision_radius_m: Real,
    pub(super) epoch_unix_s: u64,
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
pub(super) struct HomeSection {
    pub(super) lat_deg: Real,
    pub(super) lon_deg: Real,
    pub(super) alt_msl_m: Real,
}

/// `[water]`: the water the boats float on (flat, at home level).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct WaterSection {
    /// Current velocity [north, east], m/s.
    pub(super) current_ned_mps: [Real; 2],
    /// Water areas (`[[water.area]]`); without any, boats float anywhere
    /// at home's level.
    pub(super) area: Vec<super::geometry::WaterAreaSection>,
    /// Everywhere the terrain is below this level is water, m MSL.
    pub(super) below_msl_m: Option<Real>,
}

/// How vehicles without explicit positions are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpawnLayout {
    /// The default: each kind in its own compact block, `spacing_m` apart
    /// inside it, the blocks placed so that the kinds' first moves do not
    /// cross (multirotors at home, rovers south of them, boats east on
    /// the water, planes west on runways of their own; see
    /// `scenario::layout`).
    ByKind,
    /// In a line towards east, `spacing_m` apart.
    Line,
    /// In a square grid, `spacing_m` apart, rows towards north.
    Grid,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct SpawnSection {
    /// Where vehicles without positions start: `"by_kind"` (default:
    /// each kind in its own block), `"line"` (east of home, `spacing_m`
    /// apart) or `"grid"`.
    pub(super) layout: SpawnLayout,
    pub(super) spacing_m: Real,
    pub(super) start_alt_m: Real,
    /// Where each vehicle's local NED frame (LOCAL_POSITION_NED,
    /// SET_POSITION_TARGET_LOCAL_NED, HOME_POSITION x/y/z,
    /// GPS_GLOBAL_ORIGIN) has its origin: `"vehicle"` (default: its own
    /// spawn point, as PX4 and ArduPilot set the EKF origin where the
    /// vehicle first had a position) or `"fleet"` (home, one frame for the
    /// whole fleet).
    pub(super) local_origin: crate::vehicle::LocalOrigin,
}

impl Default for SpawnSection {
    fn default() -> Self {
        Self {
            layout: SpawnLayout::ByKind,
            spacing_m: 5.0,
            start_alt_m: 0.0,
            local_origin: crate::vehicle::LocalOrigin::Vehicle,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct LinkSection {
    /// The address every vehicle socket binds (default `127.0.0.1`).
    pub(super) bind: IpAddr,
    pub(super) first_sysid: u32,
    /// Vehicle 0's GCS local port, 1 … 65535 (vehicle i: + i; default:
    /// the port plan's 18570); 0: every vehicle's port is picked by the OS
    /// (printed at start, listed by `GET /vehicles`).
    pub(super) gcs_local_port: Option<u32>,
    /// Where the GCS link streams, `"ip:port"` (default
    /// `127.0.0.1:14550`, shared by the fleet as PX4 SITL does); port 0:
    /// no fixed remote, the link answers only whoever sends to it.
    pub(super) gcs_remote: Option<SocketAddr>,
    /// Vehicle 0's API local port, 1 … 65535 (vehicle i: + i; default:
    /// the port plan's 14580); 0: picked by the OS, as `gcs_local_port`.
    pub(super) api_local_port: Option<u32>,
    /// Where the API links stream: the address (default `127.0.0.1`).
    pub(super) api_remote_ip: IpAddr,
    /// Vehicle 0's API remote port, 1 … 65535 (vehicle i: + i; default
    /// 14540, PX4's offboard port); 0: no fixed remote, the API link
    /// answers only whoever sends to it.
    pub(super) api_remote_port: Option<u32>,
    /// `[link.signing]`: MAVLink 2 signing for the fleet or per vehicle
    /// (docs/signing.md).
    pub(super) signing: Option<SigningSection>,
}

/// `[link.signing]`: MAVLink 2 signing for every vehicle's links (see
/// `docs/signing.md`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SigningSection {
    /// The fleet's 32-byte key as 64 hexadecimal digits.
    pub(super) key: Option<String>,
    /// A file holding the key (64 hexadecimal digits, or 32 raw bytes),
    /// relative to the scenario's folder.
    pub(super) key_file: Option<String>,
    /// Drop unsigned and MAVLink 1 frames (default true).
    pub(super) require: Option<bool>,
    /// `[[link.signing.vehicle]]`: per-vehicle keys or `require`.
    #[serde(default)]
    pub(super) vehicle: Vec<VehicleSigningSection>,
}

/// `[[link.signing.vehicle]]`: one vehicle's own signing settings.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct VehicleSigningSection {
    /// 0-based index in the expanded fleet.
    pub(super) index: usize,
    /// Its key (default: the fleet's).
    pub(super) key: Option<String>,
    /// Its key file (default: the fleet's key).
    pub(super) key_file: Option<String>,
    /// Its `require` (default: the fleet's).
    pub(super) require: Option<bool>,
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
    pub(super) fn policies(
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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FleetEntry {
    /// The airframe: a built-in name (`quad`, `hexa`, `plane`, `rover`,
    /// `rover_skid`, `boat`) or a params file relative to the scenario
    /// (this or `inline`).
    pub(super) params: Option<String>,
    /// `[fleet.inline]`: the params file's tables written in the scenario
    /// (this or `params`).
    pub(super) inline: Option<toml::Value>,
    #[serde(default = "one")]
    pub(super) count: u32,
    /// The autopilot personality: `"px4"` (default) or `"ardupilot"`.
    #[serde(default)]
    pub(super) flavor: Flavor,
    pub(super) start_alt_m: Option<Real>,
    pub(super) positions_ned_m: Option<Vec<Vec<Real>>>,
    pub(super) heading_deg: Option<Real>,
    /// A mission file loaded at start (QGC `.plan` or `.waypoints`,
    /// relative to the scenario).
    pub(super) mission: Option<String>,
    /// Mobile base: the 0-based index (in the expanded fleet) of a rover or
    /// boat these multirotors return to and land on.
    pub(super) base: Option<usize>,
    /// The data-link loss failsafe's action (PX4 NAV_DLL_ACT, ArduPilot
    /// FS_GCS_ENABLE): "disabled" (default), "hold", "return" or "land".
    pub(super) datalink_loss_action: Option<FailsafeAction>,
    /// The data-link loss timeout, s (PX4 COM_DL_LOSS_T, default 10;
    /// ArduPilot FS_GCS_TIMEOUT, default 5).
    pub(super) datalink_loss_timeout_s: Option<Real>,
    /// The radius of the sphere standing for each of these vehicles in
    /// collision checks, m (default: the kind's).
    pub(super) collision_radius_m: Option<Real>,
    /// Rangefinders: "none" (default), "down", "forward" or "both".
    pub(super) rangefinder: Option<String>,
    /// Sectors of a horizontal proximity ring (0: none, default; ≤ 72).
    pub(super) proximity_ring_sectors: Option<i64>,
    /// The range of the rangefinders and the ring, m (default 40).
    pub(super) proximity_range_m: Option<Real>,
    /// The update and message rate of the range sensors, Hz (default 10).
    pub(super) proximity_rate_hz: Option<Real>,
    /// Fleet vehicles within this distance are streamed as ADSB_VEHICLE,
    /// m (default: none).
    pub(super) adsb_range_m: Option<Real>,
    /// The battery's state of charge at the start, 0..1 (default: the
    /// scenario's `[battery] soc`, else 1).
    pub(super) battery_soc: Option<Real>,
    /// This group's link impairment, instead of `[link_impairment]`'s.
    pub(super) link_impairment: Option<crate::link::impair::ImpairmentSpec>,
}

pub(super) fn one() -> u32 {
    1
}
