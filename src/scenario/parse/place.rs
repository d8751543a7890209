//! The expanded fleet placed: spawn positions (its own or the spawn
//! layout's), agent settings and the links of each vehicle.

use crate::link::ids::SystemId;
use std::net::{IpAddr, SocketAddr};
use std::path::Path;

use super::Expanded;
use crate::config::{Checker, ConfigError};
use crate::env::bounds;
use crate::math::{Real, Vector3};
use crate::scenario::sections::{LinkSection, SpawnLayout, SpawnSection};
use crate::scenario::{LinkPlan, VehicleSpec, flavor_config, ports};
use crate::vehicle::AgentConfig;

/// Places the expanded fleet (by its positions, or in the spawn layout;
/// `on_water` says where the by-kind layout's boats float) on its planned
/// ports.
pub(in crate::scenario) fn place_vehicles(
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
            crate::scenario::layout::by_kind(&kinds, spawn.spacing_m, on_water)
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
        let (network, sysid) = ports::network_of(i, n, first_sysid).unwrap_or((0, SystemId::MIN));
        let agent = AgentConfig {
            fleet_id: u32::from(sysid.get()),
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
