//! The live view's copies of the world, made between ticks: cheap (a few
//! numbers per vehicle, no strings but on a fleet change), so that a
//! viewer costs the run loop next to nothing; the encoding is done by the
//! HTTP task that asked.

use super::Runner;
use crate::sim::control::ClockState;
use crate::sim::view::{
    LINK_CUT, LINK_IMPAIRED, ViewFrame, ViewMeta, ViewPlan, ViewRows, ViewWorld, rows_of,
};
use crate::vehicle::mission::MissionType;

impl Runner {
    /// A frame for a viewer that knows fleet generation `known`.
    pub(super) fn view_frame(&mut self, known: Option<u64>, clock: ClockState) -> ViewFrame {
        let (ids, generation) = &mut self.view_fleet;
        if ids.len() != self.slots.len() || ids.iter().zip(&self.slots).any(|(a, s)| *a != s.id) {
            ids.clear();
            ids.extend(self.slots.iter().map(|s| s.id));
            *generation += 1;
        }
        let fleet_gen = *generation;
        let meta = (known != Some(fleet_gen)).then(|| {
            (0..self.slots.len())
                .map(|i| {
                    let info = self.info(i);
                    ViewMeta {
                        id: info.id,
                        network: info.network,
                        sysid: info.sysid,
                        kind: self.world.agents[i].kind().view_name(),
                        airframe: info.airframe,
                        flavor: info.flavor,
                        gcs: info.gcs_local,
                        api: info.api_local,
                    }
                })
                .collect()
        });
        let ViewRows {
            mut rows,
            targets,
            faults,
        } = rows_of(&self.world);
        // The links' impairments live with the sockets, not the world.
        for (row, slot) in rows.iter_mut().zip(&self.slots) {
            for l in &slot.links {
                if let Some(i) = l.impairment() {
                    row.link |= LINK_IMPAIRED;
                    if i.cut() {
                        row.link |= LINK_CUT;
                    }
                }
            }
        }
        ViewFrame {
            clock,
            fleet_gen,
            meta,
            rows,
            targets,
            faults,
        }
    }

    /// The world's static geometry (shared, not copied).
    pub(super) fn view_world(&self) -> ViewWorld {
        ViewWorld {
            origin: self.world.frame().origin(),
            local_origin: self.scenario.local_origin,
            env: self.world.environment_arc(),
        }
    }

    /// The plans of the vehicles that have a mission or a fence zone.
    pub(super) fn view_plans(&self) -> Vec<ViewPlan> {
        let frame = *self.world.frame();
        let origin_alt = frame.origin().alt_msl_m;
        self.world
            .agents
            .iter()
            .zip(&self.slots)
            .filter_map(|(a, s)| {
                let items = a.mission().items(MissionType::Mission);
                let fence = a.fence();
                if items.is_empty() && fence.inclusions.is_empty() && fence.exclusions.is_empty() {
                    return None;
                }
                let waypoints_ned_m = items
                    .iter()
                    .filter(|it| it.command.is_navigation())
                    .filter_map(|it| it.command.target())
                    .filter_map(|t| target_ned(t, &frame, origin_alt))
                    .collect();
                Some(ViewPlan {
                    id: s.id,
                    waypoints_ned_m,
                    current: a.mission().current(),
                    fence,
                })
            })
            .collect()
    }
}

/// A mission target's position, NED m (its altitude taken as given above
/// home; unset: on the ground).
fn target_ned(
    t: &crate::vehicle::mission::MissionTarget,
    frame: &crate::env::geodesy::LocalFrame,
    origin_alt: crate::math::Real,
) -> Option<[f32; 3]> {
    use crate::vehicle::mission::MissionTarget;
    match *t {
        MissionTarget::Global {
            lat_lon_deg, alt_m, ..
        } => {
            let (lat_deg, lon_deg) = lat_lon_deg?;
            let p = frame.to_ned(&crate::env::geodesy::GeoPoint {
                lat_deg,
                lon_deg,
                alt_msl_m: origin_alt,
            });
            Some([p.x as f32, p.y as f32, -alt_m.unwrap_or(0.0) as f32])
        }
        MissionTarget::Local { pos_ned_m } => {
            Some([pos_ned_m.x as f32, pos_ned_m.y as f32, pos_ned_m.z as f32])
        }
    }
}
