//! Loading a scenario: reading the file (or the `--fleet` groups, or the
//! default fleet), checking its sections, expanding the fleet, placing the
//! vehicles and planning their links, into a [`Scenario`].

use std::path::Path;

use super::sections::{LinkSection, ScenarioFile};
use super::{LinkSettings, Scenario, VehicleSpec, faults, geometry, impairment, parse};
use crate::config::{ConfigError, parse_toml, read_file};
use crate::env::Environment;
use crate::env::geodesy::GeoPoint;
use crate::math::{Real, Vector3};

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
    /// (`run --port-base`; see [`ports::PortBases::port_base`](super::ports::PortBases::port_base)).
    ///
    /// # Errors
    /// As [`Scenario::load`], and a `port_base` outside
    /// [`ports::PORT_BASE_RANGE`](super::ports::PORT_BASE_RANGE) or given with `[link]` ports.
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
        check_sections(file, &raw)?;
        let home = parse::parse_home(file, raw.home.as_ref())?;
        parse::check_water_spawn(file, &raw.water, &raw.spawn)?;
        let environment = build_environment(file, base, home, &raw)?;
        let expanded = expand_fleet(file, base, &raw, fleet_args)?;
        let link_impairment =
            impairment::plan(file, raw.link_impairment.as_ref(), &raw.fleet, &expanded)?;
        let link = &raw.link;
        let mut layout = parse::plan_links(file, base, link, expanded.len(), port_base)?;
        let vehicles = place(file, &raw, expanded, &mut layout, &environment, home)?;
        parse::check_script_vehicles(file, &raw.script, vehicles.len())?;
        let faults = faults::schedule(file, &raw.fault, &vehicles)?;
        let fences = parse::parse_fences(file, &raw.fence, &home, vehicles.len())?;
        let fence_max_alt_m = parse::check_fence_limits(file, &raw.fence_limits)?;
        let link = link_settings(link, layout, &vehicles);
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
            link,
        })
    }
}

/// Checks the sections that stand alone (`[sim]`, `[env]`,
/// `[atmosphere]`, `[record]`, `[[script]]`), in that order.
fn check_sections(file: &Path, raw: &ScenarioFile) -> Result<(), ConfigError> {
    parse::check_sim(file, &raw.sim)?;
    parse::check_env(file, &raw.env)?;
    parse::check_atmosphere(file, &raw.atmosphere)?;
    parse::check_record(file, &raw.record, raw.sim.physics_rate_hz)?;
    parse::check_script(file, &raw.script)
}

/// The terrain, water, obstacles and collision settings of the scenario,
/// placed from `home`.
fn build_environment(
    file: &Path,
    base: &Path,
    home: GeoPoint,
    raw: &ScenarioFile,
) -> Result<Environment, ConfigError> {
    geometry::build(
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
    )
}

/// The fleet's `[[fleet]]` groups and `--fleet` arguments expanded to one
/// entry per vehicle, with `[battery] soc` where a vehicle sets none, and
/// the `base` indices checked.
fn expand_fleet(
    file: &Path,
    base: &Path,
    raw: &ScenarioFile,
    fleet_args: &[String],
) -> Result<Vec<parse::Expanded>, ConfigError> {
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
    Ok(expanded)
}

/// The vehicles of the expanded fleet at their spawn points with their
/// links, and `[battery] drain` where it is set.
fn place(
    file: &Path,
    raw: &ScenarioFile,
    expanded: Vec<parse::Expanded>,
    layout: &mut parse::LinkLayout,
    environment: &Environment,
    home: GeoPoint,
) -> Result<Vec<VehicleSpec>, ConfigError> {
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
        &raw.link,
        expanded,
        (
            std::mem::take(&mut layout.plan),
            layout.gcs_ip,
            layout.first_sysid,
        ),
        &on_water,
    )?;
    if let Some(drain) = raw.battery.drain {
        for v in &mut vehicles {
            v.agent.battery_drain = Some(drain);
        }
    }
    Ok(vehicles)
}

/// The fleet's link addresses, port map and signing, with vehicle 0's
/// ports for the vehicles spawned while running.
fn link_settings(
    link: &LinkSection,
    layout: parse::LinkLayout,
    vehicles: &[VehicleSpec],
) -> LinkSettings {
    LinkSettings {
        bind: link.bind,
        gcs_ip: layout.gcs_ip,
        api_remote_ip: link.api_remote_ip,
        ports: layout.port_map,
        first_ports: [
            vehicles[0].gcs.local.port(),
            vehicles[0].api.local.port(),
            vehicles[0].api.remote.port(),
        ],
        network_gcs_ports: layout.network_gcs_ports,
        signing: layout.signing,
        vehicle_signing: layout.vehicle_signing,
    }
}

/// The `--fleet` groups of the built-in default fleet.
fn default_fleet_args() -> Vec<String> {
    ["quad:3", "plane:1", "rover:1", "boat:1"]
        .iter()
        .map(|s| (*s).to_string())
        .collect()
}
