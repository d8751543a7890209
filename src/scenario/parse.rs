//! `Scenario::parse` section by section: each `[section]` checked (or
//! turned into its part of the scenario) by one function, in the order the
//! file's errors are reported.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::Path;

use super::sections::{
    FenceKind, FenceLimitsSection, FenceSection, FleetEntry, HomeSection, LinkSection,
    RecordSection, SimSection, SpawnLayout, SpawnSection, WaterSection,
};
use super::{
    DEFAULT_HOME, LinkPlan, MAX_DURATION_S, MAX_EPOCH_UNIX_S, MAX_SPACING_M, MAX_TIME_CONSTANT_S,
    MAX_VEHICLES, VehicleSpec, flavor_config, ports,
};
use crate::airframe;
use crate::config::{Checker, ConfigError};
use crate::env::atmosphere::Atmosphere;
use crate::env::bounds;
use crate::env::geodesy::GeoPoint;
use crate::env::wind::WindConfig;
use crate::link::Flavor;
use crate::link::signing::SigningPolicy;
use crate::math::{Real, Vector3};
use crate::mission_file::{self, MissionPlan};
use crate::params::VehicleParams;
use crate::scenario::script::ScriptItem;
use crate::vehicle::{AgentConfig, FailsafeAction, SensorConfig};

/// `[sim]`: the physics rate, duration, collision radius and epoch.
pub(super) fn check_sim(file: &Path, sim: &SimSection) -> Result<(), ConfigError> {
    let chk = Checker::new(file, "sim");
    chk.within("physics_rate_hz", sim.physics_rate_hz, 50.0, 10_000.0)?;
    if let Some(d) = sim.duration_s {
        chk.positive("duration_s", d)?;
        chk.within("duration_s", d, 0.0, MAX_DURATION_S)?;
    }
    chk.within("collision_radius_m", sim.collision_radius_m, 0.0, 100.0)?;
    if sim.epoch_unix_s > MAX_EPOCH_UNIX_S {
        return Err(chk.fail(
            "epoch_unix_s",
            format!(
                "expected a Unix time in [0, {MAX_EPOCH_UNIX_S}] (up to 2100-01-01), got {}",
                sim.epoch_unix_s
            ),
        ));
    }
    Ok(())
}

/// `[record]`: the truth rate, within [`super::MIN_TRUTH_RATE_HZ`] and
/// [`super::MAX_TRUTH_RATE_HZ`] and not above the physics rate.
pub(super) fn check_record(
    file: &Path,
    rec: &RecordSection,
    physics_rate_hz: Real,
) -> Result<(), ConfigError> {
    let chk = Checker::new(file, "record");
    let max = super::MAX_TRUTH_RATE_HZ.min(physics_rate_hz);
    chk.within(
        "truth_rate_hz",
        rec.truth_rate_hz,
        super::MIN_TRUTH_RATE_HZ,
        max,
    )
}

/// `[env]`: the steady wind, its schedule, turbulence and gusts (ranges in
/// [`WindConfig::check`]).
pub(super) fn check_env(file: &Path, env: &WindConfig) -> Result<(), ConfigError> {
    env.check(&crate::params::check::Checker::new("env"))
        .map_err(|e| ConfigError::from_param(file, e))
}

/// `[atmosphere]`: the sea-level offsets of the ISA.
pub(super) fn check_atmosphere(file: &Path, a: &Atmosphere) -> Result<(), ConfigError> {
    use crate::env::atmosphere::{
        SEA_LEVEL_PRESSURE_RANGE_PA as P, TEMPERATURE_OFFSET_RANGE_K as T,
    };
    let c = Checker::new(file, "atmosphere");
    c.within("temperature_offset_k", a.temperature_offset_k, T.0, T.1)?;
    c.within("sea_level_pressure_pa", a.sea_level_pressure_pa, P.0, P.1)?;
    Ok(())
}

/// `[[script]]`: times, altitudes, speeds and positions.
pub(super) fn check_script(file: &Path, script: &[ScriptItem]) -> Result<(), ConfigError> {
    for (i, item) in script.iter().enumerate() {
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
        if let Some(soc) = item.soc {
            c.within("soc", soc, 0.0, 1.0)?;
        }
        if item.action == crate::scenario::script::Action::Battery && item.soc.is_none() {
            return Err(c.fail(
                "soc",
                "missing key: `battery` needs soc = a state of charge in [0, 1]",
            ));
        }
        if item.action == crate::scenario::script::Action::Goto && item.pos_ned_m.is_none() {
            return Err(c.fail(
                "pos_ned_m",
                "missing key: `goto` needs pos_ned_m = [north, east, down]",
            ));
        }
    }
    Ok(())
}

/// `[home]`, or the default home.
pub(super) fn parse_home(file: &Path, home: Option<&HomeSection>) -> Result<GeoPoint, ConfigError> {
    let home = match home {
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
    Ok(home)
}

/// `[water]` and `[spawn]`.
pub(super) fn check_water_spawn(
    file: &Path,
    water: &WaterSection,
    spawn: &SpawnSection,
) -> Result<(), ConfigError> {
    let wc = Checker::new(file, "water");
    for (k, v) in water.current_ned_mps.iter().enumerate() {
        wc.within(&format!("current_ned_mps[{k}]"), *v, -10.0, 10.0)?;
    }
    let sp = Checker::new(file, "spawn");
    sp.positive("spacing_m", spawn.spacing_m)?;
    sp.within("spacing_m", spawn.spacing_m, 0.0, MAX_SPACING_M)?;
    sp.within("start_alt_m", spawn.start_alt_m, 0.0, 10_000.0)?;
    Ok(())
}

/// `--fleet PARAMS:COUNT` groups, appended to `expanded`.
pub(super) fn expand_fleet_args(
    fleet_args: &[String],
    start_alt_m: Real,
    expanded: &mut Vec<Expanded>,
) -> Result<(), ConfigError> {
    for arg in fleet_args {
        let bad = |m: &str| ConfigError::invalid(Path::new("--fleet"), arg.clone(), m.to_string());
        if arg.contains(',')
            && !Path::new(arg.rsplit_once(':').map_or(arg.as_str(), |p| p.0)).is_file()
        {
            return Err(bad(&format!(
                "expected one PARAMS:COUNT group per --fleet: repeat the flag, as in {}",
                repeat_hint(arg)
            )));
        }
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
        let params = airframe::load(name, Path::new(".")).map_err(|e| match e {
            ConfigError::Read { .. } => bad(&e.to_string()),
            other => other,
        })?;
        for _ in 0..count {
            expanded.push(Expanded {
                params: params.clone(),
                flavor: Flavor::Px4,
                start_alt_m,
                position: None,
                heading_rad: 0.0,
                mission: None,
                base: None,
                entry: None,
                datalink_loss_action: FailsafeAction::Disabled,
                datalink_loss_timeout_s: Flavor::Px4.default_datalink_loss_timeout_s(),
                collision_radius_m: None,
                sensors: SensorConfig::default(),
                battery_soc: None,
            });
        }
    }
    Ok(())
}

/// `quad:20,plane:10` as `--fleet quad:20 --fleet plane:10`.
fn repeat_hint(arg: &str) -> String {
    arg.split(',')
        .filter(|g| !g.trim().is_empty())
        .map(|g| format!("--fleet {}", g.trim()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// A fleet at all, and every mobile base a rover or boat of it.
pub(super) fn check_bases(file: &Path, expanded: &[Expanded]) -> Result<(), ConfigError> {
    if expanded.is_empty() {
        return Err(ConfigError::invalid(
            file,
            "fleet",
            "expected at least one vehicle",
        ));
    }
    let n = expanded.len();
    for e in expanded {
        let (Some(b), Some(i)) = (e.base, e.entry) else {
            continue;
        };
        let c = Checker::new(file, format!("fleet[{i}]"));
        if !e.params.kind().lands_on_base() {
            return Err(c.fail("base", "only a multirotor can have a mobile base"));
        }
        if !expanded
            .get(b)
            .is_some_and(|x| x.params.kind().carries_deck())
        {
            return Err(c.fail(
                "base",
                format!("expected the index (0..{n}) of a rover or boat in the fleet, got {b}"),
            ));
        }
    }
    Ok(())
}

/// The expanded fleet: one entry per vehicle, with its group's settings.
pub(super) struct Expanded {
    pub(super) params: VehicleParams,
    pub(super) flavor: Flavor,
    pub(super) start_alt_m: Real,
    pub(super) position: Option<(Real, Real)>,
    pub(super) heading_rad: Real,
    pub(super) mission: Option<MissionPlan>,
    pub(super) base: Option<usize>,
    pub(super) entry: Option<usize>,
    pub(super) datalink_loss_action: FailsafeAction,
    pub(super) datalink_loss_timeout_s: Real,
    pub(super) collision_radius_m: Option<Real>,
    pub(super) sensors: SensorConfig,
    /// The battery's state of charge at the start (None: the scenario's
    /// `[battery] soc`, else full).
    pub(super) battery_soc: Option<Real>,
}

/// `[[fleet]]` entry `i`, checked and appended to `expanded` once per
/// vehicle; params and missions resolve from `base`.
pub(super) fn expand_entry(
    file: &Path,
    base: &Path,
    (i, entry): (usize, &FleetEntry),
    spawn_start_alt_m: Real,
    expanded: &mut Vec<Expanded>,
) -> Result<(), ConfigError> {
    let key = format!("fleet[{i}]");
    let c = Checker::new(file, key.clone());
    let params = entry_params(file, base, &key, entry)?;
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
    let start_alt = entry.start_alt_m.unwrap_or(spawn_start_alt_m);
    c.within("start_alt_m", start_alt, 0.0, 10_000.0)?;
    let heading = entry.heading_deg.unwrap_or(0.0);
    c.within("heading_deg", heading, -360.0, 360.0)?;
    let (dl_action, dl_timeout) = entry_failsafe(&c, entry, &params)?;
    let sensors = entry_sensors(&c, entry)?;
    check_positions(&c, entry)?;
    let mission = entry_mission(file, base, &key, entry)?;
    if let Some(soc) = entry.battery_soc {
        c.within("battery_soc", soc, 0.0, 1.0)?;
    }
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
            collision_radius_m: entry.collision_radius_m,
            sensors,
            battery_soc: entry.battery_soc,
        });
    }
    Ok(())
}

/// An entry's sensors: rangefinders, ring, their range and rate, and the
/// traffic range, each checked against its range.
fn entry_sensors(c: &Checker<'_>, entry: &FleetEntry) -> Result<SensorConfig, ConfigError> {
    use crate::vehicle::{
        ADSB_RANGE_RANGE_M, MAX_RING_SECTORS, SENSOR_RANGE_RANGE_M, SENSOR_RATE_RANGE_HZ,
    };
    let mut s = SensorConfig::default();
    match entry.rangefinder.as_deref() {
        None | Some("none") => {}
        Some("down") => s.rangefinder_down = true,
        Some("forward") => s.rangefinder_forward = true,
        Some("both") => (s.rangefinder_down, s.rangefinder_forward) = (true, true),
        Some(other) => {
            return Err(c.fail(
                "rangefinder",
                format!("expected \"none\", \"down\", \"forward\" or \"both\", got {other:?}"),
            ));
        }
    }
    if let Some(n) = entry.proximity_ring_sectors {
        if !(0..=i64::from(MAX_RING_SECTORS)).contains(&n) {
            return Err(c.fail(
                "proximity_ring_sectors",
                format!("expected 0 (no ring) … {MAX_RING_SECTORS}, got {n}"),
            ));
        }
        s.ring_sectors = n as u8;
    }
    if let Some(r) = entry.proximity_range_m {
        let (lo, hi) = SENSOR_RANGE_RANGE_M;
        c.within("proximity_range_m", r, lo, hi)?;
        s.max_range_m = r;
    }
    if let Some(r) = entry.proximity_rate_hz {
        let (lo, hi) = SENSOR_RATE_RANGE_HZ;
        c.within("proximity_rate_hz", r, lo, hi)?;
        s.rate_hz = r;
    }
    if let Some(r) = entry.adsb_range_m {
        let (lo, hi) = ADSB_RANGE_RANGE_M;
        c.within("adsb_range_m", r, lo, hi)?;
        s.adsb_range_m = Some(r);
    }
    Ok(s)
}

/// An entry's params: a name or file, or an inline table.
fn entry_params(
    file: &Path,
    base: &Path,
    key: &str,
    entry: &FleetEntry,
) -> Result<VehicleParams, ConfigError> {
    let c = Checker::new(file, key.to_string());
    let defaults = super::flavor_param_defaults(entry.flavor);
    match (&entry.params, &entry.inline) {
        // A missing file is named with the scenario key that named it.
        (Some(name), None) => airframe::load_with(name, base, defaults).map_err(|e| match e {
            ConfigError::Read { .. } => {
                ConfigError::invalid(file, format!("{key}.params"), e.to_string())
            }
            other => other,
        }),
        (None, Some(v)) => Ok(airframe::from_toml_value_with(
            &airframe::Source {
                file: file.to_path_buf(),
                prefix: format!("{key}.inline"),
            },
            v.clone(),
            defaults,
        )?),
        _ => Err(c.fail(
            "params",
            "expected exactly one of `params` (a name or file) or `inline` (a table)",
        )),
    }
}

/// An entry's data-link loss failsafe: its action (possible for the
/// vehicle kind) and timeout.
fn entry_failsafe(
    c: &Checker<'_>,
    entry: &FleetEntry,
    params: &VehicleParams,
) -> Result<(FailsafeAction, Real), ConfigError> {
    let dl_timeout = entry
        .datalink_loss_timeout_s
        .unwrap_or(entry.flavor.default_datalink_loss_timeout_s());
    c.positive("datalink_loss_timeout_s", dl_timeout)?;
    if let Some(r) = entry.collision_radius_m {
        c.positive("collision_radius_m", r)?;
        c.within("collision_radius_m", r, 0.0, 100.0)?;
    }
    c.within(
        "datalink_loss_timeout_s",
        dl_timeout,
        0.0,
        MAX_TIME_CONSTANT_S,
    )?;
    let dl_action = entry.datalink_loss_action.unwrap_or_default();
    let kind = params.kind();
    if !dl_action.possible_for(kind) {
        return Err(c.fail(
            "datalink_loss_action",
            format!(
                "a {} cannot land: expected \"disabled\", \"hold\" or \"return\"",
                kind.name()
            ),
        ));
    }
    Ok((dl_action, dl_timeout))
}

/// An entry's `positions_ned_m`: one [north, east] per vehicle, inside
/// the world.
fn check_positions(c: &Checker<'_>, entry: &FleetEntry) -> Result<(), ConfigError> {
    let Some(pos) = &entry.positions_ned_m else {
        return Ok(());
    };
    if pos.len() != entry.count as usize {
        return Err(c.fail(
            "positions_ned_m",
            format!(
                "expected {} (one per vehicle), got {}",
                crate::text::count(entry.count, "position"),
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
    Ok(())
}

/// An entry's mission file, loaded and every item validated.
fn entry_mission(
    file: &Path,
    base: &Path,
    key: &str,
    entry: &FleetEntry,
) -> Result<Option<MissionPlan>, ConfigError> {
    let Some(m) = &entry.mission else {
        return Ok(None);
    };
    let path = base.join(m);
    let plan = mission_file::load(&path)
        .map_err(|e| ConfigError::invalid(file, format!("{key}.mission"), e.to_string()))?;
    plan.vehicle_lists(entry.flavor == Flavor::Ardupilot)
        .map_err(|e| {
            ConfigError::invalid(
                file,
                format!("{key}.mission"),
                format!("{}: {e}", path.display()),
            )
        })?;
    Ok(Some(plan))
}

/// The links of `n` vehicles planned from `[link]`: system IDs, ports,
/// networks and signing.
pub(super) struct LinkLayout {
    pub(super) first_sysid: u8,
    pub(super) plan: Vec<ports::VehiclePorts>,
    pub(super) port_map: ports::PortMap,
    pub(super) signing: SigningPolicy,
    pub(super) vehicle_signing: Vec<SigningPolicy>,
    pub(super) gcs_ip: IpAddr,
    pub(super) network_gcs_ports: Vec<u16>,
}

/// `[link]`: the first system ID (the fleet must fit), the port plan and
/// the signing policies of `n` vehicles.
pub(super) fn plan_links(
    file: &Path,
    base: &Path,
    link: &LinkSection,
    n: usize,
    port_base: Option<u16>,
) -> Result<LinkLayout, ConfigError> {
    let lc = Checker::new(file, "link");
    if let Some(b) = port_base {
        let (lo, hi) = ports::PORT_BASE_RANGE;
        if !(lo..=hi).contains(&b) {
            return Err(ConfigError::invalid(
                Path::new("--port-base"),
                b.to_string(),
                format!("expected a port in {lo}..={hi} (default 14540, PX4's)"),
            ));
        }
        let set = [
            ("gcs_local_port", link.gcs_local_port.is_some()),
            ("gcs_remote", link.gcs_remote.is_some()),
            ("api_local_port", link.api_local_port.is_some()),
            ("api_remote_port", link.api_remote_port.is_some()),
        ];
        if let Some((key, _)) = set.iter().find(|(_, s)| *s) {
            return Err(lc.fail(
                key,
                "the scenario sets its own ports, so --port-base cannot move them: \
                 drop --port-base or the [link] ports",
            ));
        }
    }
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
    // 0: the OS picks the local ports (a remote 0: no fixed remote).
    let port16 = |v: Option<u32>, key: &str| -> Result<Option<u16>, ConfigError> {
        v.map(|p| {
            u16::try_from(p).map_err(|_| {
                lc.fail(
                    key,
                    format!("port {p} is outside 0..=65535 (0: the OS picks)"),
                )
            })
        })
        .transpose()
    };
    let bases = ports::PortBases {
        gcs_remote: link.gcs_remote.map(|a| a.port()),
        gcs_local: port16(link.gcs_local_port, "gcs_local_port")?,
        api_local: port16(link.api_local_port, "api_local_port")?,
        api_remote: port16(link.api_remote_port, "api_remote_port")?,
        port_base,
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
    Ok(LinkLayout {
        first_sysid,
        plan,
        port_map,
        signing,
        vehicle_signing,
        gcs_ip,
        network_gcs_ports,
    })
}

/// Places the expanded fleet (by its positions, or in the spawn layout;
/// `on_water` says where the by-kind layout's boats float) on its planned
/// ports.
pub(super) fn place_vehicles(
    file: &Path,
    spawn: &SpawnSection,
    link: &LinkSection,
    expanded: Vec<Expanded>,
    (plan, gcs_ip, first_sysid): (Vec<ports::VehiclePorts>, IpAddr, u8),
    on_water: &dyn Fn(Real, Real) -> bool,
) -> Result<Vec<VehicleSpec>, ConfigError> {
    let n = expanded.len();
    let sp = Checker::new(file, "spawn");
    let cols = (n as Real).sqrt().ceil() as usize;
    let mut vehicles = Vec::with_capacity(n);
    let mut slot = 0usize;
    let by_kind = match spawn.layout {
        SpawnLayout::ByKind => {
            let kinds: Vec<_> = expanded
                .iter()
                .filter(|e| e.position.is_none())
                .map(|e| e.params.kind())
                .collect();
            super::layout::by_kind(&kinds, spawn.spacing_m, on_water)
        }
        SpawnLayout::Line | SpawnLayout::Grid => Vec::new(),
    };
    for (i, (e, ports)) in expanded.into_iter().zip(plan).enumerate() {
        let (north, east) = e.position.unwrap_or_else(|| {
            let s = spawn.spacing_m;
            let p = match spawn.layout {
                SpawnLayout::ByKind => by_kind[slot],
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
                        spawn.layout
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
            collision_radius_m: e.collision_radius_m,
            sensors: e.sensors,
            battery_soc: e.battery_soc.unwrap_or(1.0),
            ..flavor_config(e.flavor)
        };
        let (network, sysid) = ports::network_of(i, n, first_sysid).unwrap_or((0, 1));
        let agent = AgentConfig {
            fleet_id: u32::from(sysid),
            ..agent
        };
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
    Ok(vehicles)
}

/// `[[script]]` vehicle indices: inside the fleet of `n`.
pub(super) fn check_script_vehicles(
    file: &Path,
    script: &[ScriptItem],
    n: usize,
) -> Result<(), ConfigError> {
    for (i, item) in script.iter().enumerate() {
        if let Some(v) = item.vehicle
            && v >= n
        {
            return Err(ConfigError::invalid(
                file,
                format!("script[{i}].vehicle"),
                format!("expected a fleet index below {n}, got {v}"),
            ));
        }
    }
    Ok(())
}

/// Largest `[[fence]]` circle radius, m (the world's horizontal bound).
pub(super) const MAX_FENCE_RADIUS_M: Real = bounds::HORIZONTAL_M;

/// `[[fence]]`: each zone has exactly one shape (a polygon of at least 3
/// vertices in NED metres or in latitude/longitude degrees, placed from
/// `home`, or a circle), inside the world bound, and lists only vehicles
/// of the fleet.
pub(super) fn parse_fences(
    file: &Path,
    fences: &[FenceSection],
    home: &GeoPoint,
    vehicle_count: usize,
) -> Result<Vec<super::ScenarioFence>, ConfigError> {
    use crate::env::fence::Zone;
    use crate::env::water::Polygon;
    let frame = crate::env::geodesy::LocalFrame::new(*home);
    let mut out = Vec::with_capacity(fences.len());
    if fences.len() > crate::env::fence::MAX_FENCE_ZONES {
        return Err(ConfigError::invalid(
            file,
            "fence",
            format!(
                "{} zones exceed the limit of {}",
                fences.len(),
                crate::env::fence::MAX_FENCE_ZONES
            ),
        ));
    }
    for (i, f) in fences.iter().enumerate() {
        let chk = Checker::new(file, format!("fence[{i}]"));
        let shapes = usize::from(f.polygon_ned_m.is_some())
            + usize::from(f.polygon_lat_lon.is_some())
            + usize::from(f.circle.is_some());
        if shapes != 1 {
            return Err(chk.fail(
                "polygon_ned_m",
                format!(
                    "expected exactly one of polygon_ned_m, polygon_lat_lon, circle; got {shapes}"
                ),
            ));
        }
        let zone = if let Some(v) = &f.polygon_ned_m {
            for (k, p) in v.iter().enumerate() {
                for (j, x) in p.iter().enumerate() {
                    chk.within(
                        &format!("polygon_ned_m[{k}][{j}]"),
                        *x,
                        -bounds::HORIZONTAL_M,
                        bounds::HORIZONTAL_M,
                    )?;
                }
            }
            Zone::Polygon(
                Polygon::new(v.clone()).map_err(|e| chk.fail("polygon_ned_m", e.to_string()))?,
            )
        } else if let Some(v) = &f.polygon_lat_lon {
            let p = Polygon::from_lat_lon(v, &frame)
                .map_err(|e| chk.fail("polygon_lat_lon", e.to_string()))?;
            for (k, q) in p.vertices_ne_m().iter().enumerate() {
                if q.iter().any(|x| x.abs() > bounds::HORIZONTAL_M) {
                    return Err(chk.fail(
                        &format!("polygon_lat_lon[{k}]"),
                        "the vertex is outside the world bound (±1000 km of home)",
                    ));
                }
            }
            Zone::Polygon(p)
        } else {
            let c = f.circle.as_ref().expect("one shape");
            for (j, x) in c.center_ned_m.iter().enumerate() {
                chk.within(
                    &format!("circle.center_ned_m[{j}]"),
                    *x,
                    -bounds::HORIZONTAL_M,
                    bounds::HORIZONTAL_M,
                )?;
            }
            chk.positive("circle.radius_m", c.radius_m)?;
            chk.within("circle.radius_m", c.radius_m, 0.0, MAX_FENCE_RADIUS_M)?;
            Zone::circle(c.center_ned_m, c.radius_m)
                .map_err(|e| chk.fail("circle.radius_m", e.to_string()))?
        };
        if let Some((k, v)) = f
            .vehicles
            .iter()
            .flatten()
            .enumerate()
            .find(|(_, v)| **v >= vehicle_count)
        {
            return Err(chk.fail(
                &format!("vehicles[{k}]"),
                format!("no vehicle {v}: the fleet has {vehicle_count} (0-based indices)"),
            ));
        }
        out.push(super::ScenarioFence {
            inclusion: f.kind == FenceKind::Inclusion,
            zone,
            vehicles: f.vehicles.clone(),
        });
    }
    Ok(out)
}

/// `[fence_limits]`: the altitude limit, 0 < `max_alt_m` ≤ 10 000 m (the
/// range of GF_MAX_VER_DIST / FENCE_ALT_MAX).
pub(super) fn check_fence_limits(
    file: &Path,
    limits: &FenceLimitsSection,
) -> Result<Option<Real>, ConfigError> {
    let chk = Checker::new(file, "fence_limits");
    if let Some(m) = limits.max_alt_m {
        chk.positive("max_alt_m", m)?;
        chk.within("max_alt_m", m, 0.0, 10_000.0)?;
    }
    Ok(limits.max_alt_m)
}
