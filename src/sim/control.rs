//! Commands to a running [`crate::sim::Runner`] for what MAVLink has no
//! message for: list, spawn, remove and teleport vehicles; pause, resume,
//! step and speed; reset. The runner owns the world: these go to it over an
//! `mpsc` channel, each with a `oneshot` for its answer.

use serde::{Deserialize, Serialize};
use tokio::sync::{mpsc, oneshot};

use crate::math::Real;
use crate::vehicle::faults::FaultEntry;

/// The answer to one command.
pub type Reply<T> = oneshot::Sender<Result<T, ControlError>>;

/// Why a command failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ControlError {
    /// The request is malformed or out of range (HTTP 400).
    #[error("{0}")]
    BadRequest(String),
    /// Not allowed: a params path outside the folders a spawn may read
    /// (HTTP 403).
    #[error("{0}")]
    Forbidden(String),
    /// No such vehicle (HTTP 404).
    #[error("{0}")]
    NotFound(String),
    /// Not possible in the current state (HTTP 409).
    #[error("{0}")]
    Conflict(String),
    /// The runner has stopped (HTTP 503).
    #[error("the simulation is not running")]
    Stopped,
}

/// Which vehicle: its system ID within a MAVLink network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VehicleRef {
    /// MAVLink network (0 unless the fleet has more than 254 vehicles).
    pub network: usize,
    /// MAVLink system ID.
    pub sysid: u8,
}

/// A vehicle to add while running.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpawnRequest {
    /// A built-in airframe name (`quad`, `hexa`) or a params TOML path.
    pub params: String,
    /// Start position, NED from home, m (default: on the ground at home).
    #[serde(default)]
    pub position_ned_m: Option<[Real; 3]>,
    /// Heading, degrees (default 0, north).
    #[serde(default)]
    pub yaw_deg: Option<Real>,
    /// `px4` (default) or `ardupilot`.
    #[serde(default)]
    pub flavor: crate::link::Flavor,
    /// `params` loaded already (the HTTP endpoint reads and checks the file
    /// before queueing the spawn, so the runner's tick never waits on it).
    #[serde(skip)]
    pub loaded: Option<std::sync::Arc<crate::params::VehicleParams>>,
}

/// Spawns applied at most per tick (the rest wait in the runner's queue,
/// in order): a storm of spawn requests slows the fleet's growth, never
/// the clock.
pub const SPAWNS_PER_TICK: usize = 2;

/// Spawns waiting at most; one more is answered 409 (retry later).
pub const SPAWN_QUEUE_MAX: usize = 1024;

/// Control commands answered at most between two ticks (or two idle
/// passes while paused): the others wait in the channel, so requests
/// cannot keep the runner from ticking.
pub const CONTROLS_PER_PASS: usize = 8;

/// Largest |yaw_deg| of a spawn or teleport, degrees.
pub const YAW_MAX_DEG: Real = 360.0;

/// Checks a spawn or teleport pose: the position inside the world bound
/// ([`crate::env::bounds::check_ned`]) and not below the flat ground (down ≤ 0),
/// the yaw finite within ±[`YAW_MAX_DEG`].
///
/// # Errors
/// [`ControlError::BadRequest`] naming the field (`position_ned_m`,
/// `yaw_deg`) and its range.
pub fn check_pose(position_ned_m: &[Real; 3], yaw_deg: Option<Real>) -> Result<(), ControlError> {
    let [n, e, d] = *position_ned_m;
    crate::env::bounds::check_ned(&crate::math::Vector3::new(n, e, d))
        .map_err(|why| ControlError::BadRequest(format!("position_ned_m: {why}")))?;
    if d > 0.0 {
        return Err(ControlError::BadRequest(format!(
            "position_ned_m: down = {d} m is below the ground (z = 0 at home; negative is up)"
        )));
    }
    if let Some(y) = yaw_deg
        && !(y.is_finite() && y.abs() <= YAW_MAX_DEG)
    {
        return Err(ControlError::BadRequest(format!(
            "yaw_deg: expected a number of degrees in [-{YAW_MAX_DEG}, {YAW_MAX_DEG}], got {y}"
        )));
    }
    Ok(())
}

impl SpawnRequest {
    /// Checks the pose fields ([`check_pose`]).
    ///
    /// # Errors
    /// [`ControlError::BadRequest`] naming the field.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_pose(&self.position_ned_m.unwrap_or([0.0; 3]), self.yaw_deg)
    }

    /// Confines `params` to what a spawn may load: a built-in airframe name,
    /// or a file under `root` (the scenario's folder; relative paths are
    /// taken from it). The path is canonicalised (symbolic links and `..`
    /// resolved) and must stay under the canonical `root` unless `anywhere`;
    /// on success `params` holds the canonical path, so the file checked is
    /// the file loaded. A name that is neither a file nor a built-in is left
    /// for the loader, whose error lists the built-ins.
    ///
    /// # Errors
    /// [`ControlError::Forbidden`] for a file outside `root`;
    /// [`ControlError::BadRequest`] with the I/O error when the path cannot
    /// be resolved.
    pub fn confine_params(
        &mut self,
        root: &std::path::Path,
        anywhere: bool,
    ) -> Result<(), ControlError> {
        let path = root.join(&self.params);
        let root_c = || {
            root.canonicalize().map_err(|e| {
                ControlError::BadRequest(format!(
                    "params: the scenario folder {}: {e}",
                    root.display()
                ))
            })
        };
        let outside = |root_c: &std::path::Path| {
            ControlError::Forbidden(format!(
                "params: {} is outside the scenario folder {}; spawn accepts built-in \
                 airframes and params files under that folder (start mavswarm with \
                 --allow-params-anywhere to lift this)",
                self.params,
                root_c.display()
            ))
        };
        if std::fs::symlink_metadata(&path).is_err() {
            // Not a file: a built-in name, or a missing file the loader
            // reports (with the OS's reason and the built-in names). A
            // missing path that leaves the folder on its face (absolute, or
            // `..` climbing out) is refused all the same, so the answer
            // does not tell an outsider which files exist.
            if !anywhere {
                let root_c = root_c()?;
                if !lexically_under(&root_c.join(&self.params), &root_c) {
                    return Err(outside(&root_c));
                }
            }
            return Ok(());
        }
        let canonical = path.canonicalize().map_err(|e| {
            ControlError::BadRequest(format!("params: {}: cannot read: {e}", path.display()))
        })?;
        if !anywhere {
            let root_c = root_c()?;
            if !canonical.starts_with(&root_c) {
                return Err(outside(&root_c));
            }
        }
        self.params = canonical.to_string_lossy().into_owned();
        Ok(())
    }
}

/// Whether `path`, with `.` and `..` resolved by their names alone (no file
/// system access), stays under `root`.
fn lexically_under(path: &std::path::Path, root: &std::path::Path) -> bool {
    use std::path::Component;
    let mut parts: Vec<Component<'_>> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if matches!(parts.last(), Some(Component::Normal(_))) {
                    parts.pop();
                } else {
                    return false;
                }
            }
            other => parts.push(other),
        }
    }
    parts
        .iter()
        .collect::<std::path::PathBuf>()
        .starts_with(root)
}

impl TeleportRequest {
    /// Checks the pose fields ([`check_pose`]).
    ///
    /// # Errors
    /// [`ControlError::BadRequest`] naming the field.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_pose(&self.position_ned_m, self.yaw_deg)
    }
}

/// Where to move a vehicle.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeleportRequest {
    /// New position, NED from home, m.
    pub position_ned_m: [Real; 3],
    /// New heading, degrees (default: keep the current one).
    #[serde(default)]
    pub yaw_deg: Option<Real>,
}

/// A fault to inject or clear (`POST /vehicles/{sysid}/faults`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultRequest {
    /// The unit (`motor`, `gps`, …).
    pub unit: String,
    /// The type (`off` when absent; `ok` clears).
    #[serde(rename = "type", default)]
    pub ty: Option<String>,
    /// The instance, 1-based (0 or absent: every instance).
    #[serde(default)]
    pub instance: u32,
    /// The value that goes with it (a `wrong` battery: the charge it reads).
    #[serde(default)]
    pub value: Real,
}

impl FaultRequest {
    /// The fault asked for, with its names and ranges checked (whether
    /// the vehicle has the unit is checked when it is injected).
    ///
    /// # Errors
    /// [`ControlError::BadRequest`] naming the field.
    pub fn entry(&self) -> Result<FaultEntry, ControlError> {
        use crate::vehicle::faults::{FaultType, FaultUnit, MAX_FAULT_INSTANCE};
        let bad = ControlError::BadRequest;
        let unit = FaultUnit::from_name(&self.unit).ok_or_else(|| {
            let names: Vec<&str> = FaultUnit::ALL.iter().map(|u| u.name()).collect();
            bad(format!("unit: expected one of {}", names.join(", ")))
        })?;
        let ty = match &self.ty {
            None => FaultType::Off,
            Some(t) => FaultType::from_name(t).ok_or_else(|| {
                let names: Vec<&str> = FaultType::ALL.iter().map(|t| t.name()).collect();
                bad(format!("type: expected one of {}", names.join(", ")))
            })?,
        };
        if self.instance > MAX_FAULT_INSTANCE {
            return Err(bad(format!(
                "instance: expected 0 (all) … {MAX_FAULT_INSTANCE}, got {}",
                self.instance
            )));
        }
        let max = crate::scenario::faults::MAX_FAULT_VALUE;
        if !(self.value.is_finite() && self.value.abs() <= max) {
            return Err(bad(format!(
                "value: expected a number within ±{max:e}, got {}",
                self.value
            )));
        }
        Ok(FaultEntry {
            unit,
            ty,
            instance: self.instance,
            value: self.value,
        })
    }
}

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

/// A battery's new state of charge (`PUT /vehicles/{sysid}/battery`).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryRequest {
    /// State of charge, 0..1.
    pub soc: Real,
}

impl BatteryRequest {
    /// Range check: `soc` finite and within 0..1.
    ///
    /// # Errors
    /// [`ControlError::BadRequest`] naming the field.
    pub fn validate(&self) -> Result<(), ControlError> {
        if self.soc.is_finite() && (0.0..=1.0).contains(&self.soc) {
            Ok(())
        } else {
            Err(ControlError::BadRequest(format!(
                "soc: expected a number in [0, 1], got {}",
                self.soc
            )))
        }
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
    pub sysid: u8,
    /// MAV_TYPE, lower case without the prefix (`quadrotor`).
    #[serde(rename = "type")]
    pub mav_type: String,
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

/// One command to the runner.
#[derive(Debug)]
pub enum Control {
    /// Every vehicle with its state.
    Vehicles(Reply<Vec<VehicleState>>),
    /// Add a vehicle.
    Spawn(SpawnRequest, Reply<VehicleInfo>),
    /// Remove a vehicle (its sockets close).
    Remove(VehicleRef, Reply<VehicleInfo>),
    /// Move a vehicle.
    Teleport(VehicleRef, TeleportRequest, Reply<VehicleState>),
    /// A vehicle's active faults.
    Faults(VehicleRef, Reply<Vec<FaultInfo>>),
    /// Inject (or clear) a fault; answered with the active faults.
    InjectFault(VehicleRef, FaultEntry, Reply<Vec<FaultInfo>>),
    /// Set a vehicle's battery state of charge.
    Battery(VehicleRef, BatteryRequest, Reply<VehicleState>),
    /// Stop the clock (MAVLink is still answered).
    Pause(Reply<ClockState>),
    /// Restart the clock.
    Resume(Reply<ClockState>),
    /// While paused, run exactly this many simulated seconds (rounded to
    /// whole physics ticks) as fast as possible; answered when done.
    Step(Real, Reply<ClockState>),
    /// Change the speed factor.
    Speed(Real, Reply<ClockState>),
    /// Back to the scenario's initial fleet and state at time 0.
    Reset(Reply<ClockState>),
    /// The clock.
    Clock(Reply<ClockState>),
    /// The world events logged after sequence number `since` (collisions,
    /// crashes, stops at a shore, fence breaches).
    Events(u64, Reply<EventsPage>),
    /// A vehicle's link impairment.
    GetLink(VehicleRef, Reply<LinkImpairmentState>),
    /// Replace a vehicle's link impairment (and set or clear its cut).
    PutLink(VehicleRef, Box<LinkRequest>, Reply<LinkImpairmentState>),
    /// A live-view frame: a few numbers per vehicle, and the fleet's
    /// identities when the asker's fleet generation (`Some(g)`) is not the
    /// current one (`crate::view` encodes it).
    ViewFrame(Option<u64>, Reply<crate::sim::view::ViewFrame>),
    /// The world's static geometry for the map.
    ViewWorld(Reply<crate::sim::view::ViewWorld>),
    /// Every vehicle's uploaded mission and fence, for those that have one.
    ViewPlans(Reply<Vec<crate::sim::view::ViewPlan>>),
}

/// `PUT /vehicles/{sysid}/link`: an impairment (the scenario's
/// `link_impairment` keys: `preset`, `links`, `loss`, `burst`,
/// `latency_ms`, `jitter_ms`, `bandwidth_bytes_per_s`, `queue_bytes`, `up`,
/// `down`) that replaces the vehicle's, and optionally `cut`.
#[derive(Debug, Clone, Default)]
pub struct LinkRequest {
    /// The impairment (`{}`: a perfect link); `None` (a body with `cut`
    /// only) keeps the vehicle's.
    pub spec: Option<crate::link::impair::ImpairmentSpec>,
    /// Cut (`true`) or restore (`false`) both links; unchanged if absent.
    pub cut: Option<bool>,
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
    pub sysid: u8,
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
    pub sysid: u8,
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

/// The sending side, for the HTTP endpoint or an embedding program.
#[derive(Debug, Clone)]
pub struct ControlHandle {
    tx: mpsc::Sender<Control>,
}

impl ControlHandle {
    /// A handle over `tx`.
    pub fn new(tx: mpsc::Sender<Control>) -> Self {
        Self { tx }
    }

    /// Sends a command built around its reply channel and waits for the
    /// answer.
    ///
    /// # Errors
    /// The command's own error, or [`ControlError::Stopped`].
    pub async fn call<T>(&self, make: impl FnOnce(Reply<T>) -> Control) -> Result<T, ControlError> {
        let (tx, rx) = oneshot::channel();
        self.tx
            .send(make(tx))
            .await
            .map_err(|_| ControlError::Stopped)?;
        rx.await.map_err(|_| ControlError::Stopped)?
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regress_hostile_poses_outside_the_world_are_refused_naming_the_field() {
        assert!(check_pose(&[10.0, -20.0, -30.0], Some(90.0)).is_ok());
        for (p, yaw, field) in [
            ([1e39, 0.0, 0.0], None, "position_ned_m"),
            ([1e308, 0.0, 0.0], None, "position_ned_m"),
            ([0.0, Real::NAN, 0.0], None, "position_ned_m"),
            ([0.0, 0.0, 5.0], None, "position_ned_m"),
            ([0.0, 0.0, -1e6], None, "position_ned_m"),
            ([0.0, 0.0, 0.0], Some(1e9), "yaw_deg"),
            ([0.0, 0.0, 0.0], Some(Real::INFINITY), "yaw_deg"),
        ] {
            let e = check_pose(&p, yaw).expect_err("out of range");
            assert!(
                matches!(&e, ControlError::BadRequest(m) if m.starts_with(field)),
                "{p:?} {yaw:?}: {e}"
            );
        }
    }

    #[test]
    fn regress_hostile_spawn_params_stay_under_the_scenario_folder() {
        let root = std::env::temp_dir().join(format!("mavswarm-confine-{}", std::process::id()));
        let inner = root.join("scenario");
        std::fs::create_dir_all(&inner).unwrap();
        std::fs::write(inner.join("mine.toml"), "").unwrap();
        std::fs::write(root.join("outside.toml"), "").unwrap();
        let req = |p: &str| SpawnRequest {
            params: p.into(),
            position_ned_m: None,
            yaw_deg: None,
            flavor: crate::link::Flavor::Px4,
            loaded: None,
        };
        let mut ok = req("mine.toml");
        ok.confine_params(&inner, false).unwrap();
        assert!(ok.params.ends_with("mine.toml"), "{}", ok.params);
        let mut builtin = req("quad");
        builtin.confine_params(&inner, false).unwrap();
        assert_eq!(builtin.params, "quad");
        for bad in [
            "../outside.toml",
            "/etc/passwd",
            "../../../../../../etc/passwd",
            // Missing files that leave the folder on their face: refused
            // the same way, whatever exists out there.
            "../no-such-file.toml",
            "/no/such/file.toml",
            "sub/../../no-such-file.toml",
        ] {
            let e = req(bad).confine_params(&inner, false).expect_err(bad);
            assert!(matches!(e, ControlError::Forbidden(_)), "{bad}: {e}");
        }
        let mut missing = req("sub/../no-such-file.toml");
        missing.confine_params(&inner, false).unwrap();
        let mut anywhere = req("../outside.toml");
        anywhere.confine_params(&inner, true).unwrap();
        assert!(!anywhere.params.contains(".."), "{}", anywhere.params);
    }
}
