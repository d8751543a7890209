//! Describing vehicles: the start-up lines, the announcements and the
//! vehicle list of the control API.

use super::Runner;
use crate::link::Endpoint;
use crate::scenario::ports::NETWORK_SIZE;
use crate::sim::control::{ControlError, VehicleInfo, VehicleRef, VehicleState};
use crate::vehicle::LandedState;

/// A `Debug` name in lower case (`MAV_TYPE_QUADROTOR` → `mav_type_quadrotor`).
fn lower(debug: impl std::fmt::Debug) -> String {
    format!("{debug:?}").to_lowercase()
}

impl Runner {
    pub(super) fn removed_line(id: u32, network: usize, sysid: impl std::fmt::Display) -> String {
        if network == 0 {
            format!("removed vehicle {id} sysid {sysid}")
        } else {
            format!("removed vehicle {id} sysid {sysid} network {network}")
        }
    }

    /// One line per vehicle: index, system ID, type, airframe, flavor, local
    /// ports and targets.
    pub fn describe(&self) -> Vec<String> {
        (0..self.slots.len())
            .map(|i| self.describe_one(i))
            .collect()
    }

    /// One line per MAVLink network, when there is more than one: its GCS
    /// port and its vehicles.
    pub fn describe_networks(&self) -> Vec<String> {
        let nets = self.link.network_gcs_ports.len();
        if nets < 2 {
            return Vec::new();
        }
        (0..nets)
            .map(|k| {
                let ids: Vec<u32> = self
                    .slots
                    .iter()
                    .filter(|s| s.network == k)
                    .map(|s| s.id)
                    .collect();
                format!(
                    "network {k} gcs port {} vehicles {}..={} ({} vehicles, system IDs 1..={})",
                    self.link.network_gcs_ports[k],
                    ids.first().copied().unwrap_or(0),
                    ids.last().copied().unwrap_or(0),
                    ids.len(),
                    ids.len().min(NETWORK_SIZE)
                )
            })
            .collect()
    }

    pub(super) fn info(&self, i: usize) -> VehicleInfo {
        let (a, s) = (&self.world.agents[i], &self.slots[i]);
        let t = lower(Endpoint::mav_type(a));
        VehicleInfo {
            id: s.id,
            network: s.network,
            sysid: s.endpoint.sysid,
            mav_type: t.trim_start_matches("mav_type_").to_string(),
            kind: a.kind().policy().name,
            airframe: a.name().to_string(),
            flavor: lower(s.endpoint.flavor),
            gcs_local: s.links[0].local.to_string(),
            gcs_remote: s.links[0].remote.to_string(),
            api_local: s.links[1].local.to_string(),
            api_remote: s.links[1].remote.to_string(),
        }
    }

    pub(super) fn describe_one(&self, i: usize) -> String {
        let v = self.info(i);
        format!(
            "vehicle {} sysid {} type {} airframe {} flavor {} gcs {} -> {} api {} -> {} kind {}",
            v.id,
            v.sysid,
            v.mav_type,
            v.airframe,
            v.flavor,
            v.gcs_local,
            v.gcs_remote,
            v.api_local,
            v.api_remote,
            v.kind
        )
    }

    pub(super) fn state(&self, i: usize) -> VehicleState {
        let a = &self.world.agents[i];
        let (p, v) = (a.pos_ned_m(), a.vel_ned_mps());
        let (r, pi, y) = a.attitude().euler_angles();
        let g = self.world.frame().to_geo(&p);
        VehicleState {
            info: self.info(i),
            position_ned_m: [p.x, p.y, p.z],
            velocity_ned_mps: [v.x, v.y, v.z],
            attitude_deg: [r.to_degrees(), pi.to_degrees(), y.to_degrees()],
            lat_lon_alt: [g.lat_deg, g.lon_deg, g.alt_msl_m],
            armed: a.armed(),
            mode: lower(a.mode()),
            landed_state: match a.landed_state() {
                LandedState::OnGround => "on_ground",
                LandedState::InAir => "in_air",
                LandedState::Takeoff => "takeoff",
                LandedState::Landing => "landing",
            }
            .to_string(),
            gcs_link: self.slots[i].links[0].snapshot(),
            api_link: self.slots[i].links[1].snapshot(),
            faults: crate::sim::control::FaultInfo::list(a.faults()),
            battery: {
                let b = a.battery();
                let r = a.battery_reading();
                crate::sim::control::BatteryState {
                    soc: b.soc(),
                    voltage_v: b.voltage_v(),
                    current_a: b.current_a(),
                    consumed_mah: r.consumed_mah,
                    energy_j: r.energy_j,
                    reported_remaining: r.remaining,
                    level: a.battery_level().name(),
                    drain: b.pack.drain,
                }
            },
        }
    }

    pub(super) fn find(&self, r: VehicleRef) -> Result<usize, ControlError> {
        self.slots
            .iter()
            .position(|s| s.network == r.network && s.endpoint.sysid == r.sysid)
            .ok_or_else(|| {
                ControlError::NotFound(format!(
                    "no vehicle with system ID {} in network {}",
                    r.sysid, r.network
                ))
            })
    }
}
