//! A scenario's `[[fence]]` zones: which vehicles each applies to and
//! the FENCE list items it becomes.

use crate::math::{Real, Vector3};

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
