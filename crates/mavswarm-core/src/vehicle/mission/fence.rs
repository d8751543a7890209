//! The stored fence list as a [`Fence`]: consecutive polygon vertices of
//! one kind make a polygon (each vertex carries the polygon's vertex
//! count), circles are zones of their own, the return point is kept apart.
//! Positions convert to local NED through the world's frame; other items
//! in a fence list are stored and passed.

use crate::env::fence::{Fence, Zone};
use crate::env::geodesy::{GeoPoint, LocalFrame};
use crate::env::water::Polygon;
use crate::math::{Real, Vector3};
use crate::vehicle::mission::{ItemError, MissionCommand, MissionItem, MissionTarget};

/// The zones of a fence list (no altitude limit: that is a parameter) and
/// its return point, NED m.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FenceList {
    /// The zones.
    pub fence: Fence,
    /// The return point (MAV_CMD_NAV_FENCE_RETURN_POINT), NED m, if given.
    pub return_point_ned_m: Option<Vector3>,
}

/// The north/east of a target, m (None for "where the vehicle is").
fn ne_of(target: &MissionTarget, frame: &LocalFrame) -> Option<[Real; 2]> {
    match *target {
        MissionTarget::Global { lat_lon_deg, .. } => {
            let (lat_deg, lon_deg) = lat_lon_deg?;
            let p = frame.to_ned(&GeoPoint {
                lat_deg,
                lon_deg,
                alt_msl_m: frame.origin().alt_msl_m,
            });
            Some([p.x, p.y])
        }
        MissionTarget::Local { pos_ned_m } => Some([pos_ned_m.x, pos_ned_m.y]),
    }
}

/// The fence of a stored fence list.
///
/// # Errors
/// The index of the first item that does not make a zone and
/// [`ItemError::FenceGeometry`].
pub fn fence_of(
    items: &[MissionItem],
    frame: &LocalFrame,
) -> Result<FenceList, (usize, ItemError)> {
    let bad = |i: usize| (i, ItemError::FenceGeometry);
    let mut out = FenceList::default();
    let mut i = 0;
    while i < items.len() {
        match items[i].command {
            MissionCommand::FenceVertex {
                inclusion,
                vertex_count,
                ..
            } => {
                if !(vertex_count.is_finite()
                    && vertex_count.fract() == 0.0
                    && vertex_count >= 3.0
                    && vertex_count <= (items.len() - i) as Real)
                {
                    return Err(bad(i));
                }
                let n = vertex_count as usize;
                let mut vertices = Vec::with_capacity(n);
                for (k, it) in items[i..i + n].iter().enumerate() {
                    match &it.command {
                        MissionCommand::FenceVertex {
                            target,
                            inclusion: inc,
                            vertex_count: c,
                        } if *inc == inclusion && *c == vertex_count => {
                            vertices.push(ne_of(target, frame).ok_or(bad(i + k))?);
                        }
                        _ => return Err(bad(i + k)),
                    }
                }
                let zone = Zone::Polygon(Polygon::new(vertices).map_err(|_| bad(i))?);
                if inclusion {
                    out.fence.inclusions.push(zone);
                } else {
                    out.fence.exclusions.push(zone);
                }
                i += n;
                continue;
            }
            MissionCommand::FenceCircle {
                target,
                inclusion,
                radius_m,
            } => {
                let c = ne_of(&target, frame).ok_or(bad(i))?;
                let zone = if radius_m == 0.0 && c.iter().all(|v| v.is_finite()) {
                    // PX4 stores a circle of radius 0 (MAVSDK's geofence
                    // example sends one as a placeholder): a zone holding
                    // no point but its centre.
                    Zone::Circle {
                        center_ne_m: c,
                        radius_m: 0.0,
                    }
                } else {
                    Zone::circle(c, radius_m).map_err(|_| bad(i))?
                };
                if inclusion {
                    out.fence.inclusions.push(zone);
                } else {
                    out.fence.exclusions.push(zone);
                }
            }
            MissionCommand::FenceReturnPoint { target } => {
                let [n, e] = ne_of(&target, frame).ok_or(bad(i))?;
                out.return_point_ned_m = Some(Vector3::new(n, e, 0.0));
            }
            _ => {}
        }
        i += 1;
    }
    out.fence.check_size().map_err(|_| bad(items.len() - 1))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::mission::AltitudeRef;

    fn local(n: Real, e: Real) -> MissionTarget {
        MissionTarget::Local {
            pos_ned_m: Vector3::new(n, e, 0.0),
        }
    }

    fn vertex(n: Real, e: Real, count: Real, inclusion: bool) -> MissionItem {
        MissionItem::new(
            0,
            MissionCommand::FenceVertex {
                target: local(n, e),
                inclusion,
                vertex_count: count,
            },
        )
    }

    fn frame() -> LocalFrame {
        LocalFrame::new(GeoPoint {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_msl_m: 488.0,
        })
    }

    #[test]
    fn vertices_make_polygons_and_circles_zones() {
        let mut items = vec![
            vertex(0.0, 0.0, 3.0, true),
            vertex(10.0, 0.0, 3.0, true),
            vertex(0.0, 10.0, 3.0, true),
        ];
        let f = frame();
        let g = f.to_geo(&Vector3::new(50.0, 0.0, 0.0));
        items.push(MissionItem::new(
            3,
            MissionCommand::FenceCircle {
                target: MissionTarget::Global {
                    lat_lon_deg: Some((g.lat_deg, g.lon_deg)),
                    alt_m: Some(0.0),
                    alt_ref: AltitudeRef::Home,
                },
                inclusion: false,
                radius_m: 5.0,
            },
        ));
        let l = fence_of(&items, &f).expect("fence");
        assert_eq!(l.fence.inclusions.len(), 1);
        assert_eq!(l.fence.exclusions.len(), 1);
        assert!(l.fence.exclusions[0].contains(52.0, 0.0));
        assert!(l.fence.inclusions[0].contains(2.0, 2.0));
    }

    #[test]
    fn counts_that_disagree_are_refused() {
        let items = vec![vertex(0.0, 0.0, 3.0, true), vertex(10.0, 0.0, 3.0, true)];
        assert_eq!(
            fence_of(&items, &frame()),
            Err((0, ItemError::FenceGeometry))
        );
        let items = vec![
            vertex(0.0, 0.0, 3.0, true),
            vertex(10.0, 0.0, 3.0, false),
            vertex(0.0, 10.0, 3.0, true),
        ];
        assert_eq!(
            fence_of(&items, &frame()),
            Err((1, ItemError::FenceGeometry))
        );
    }
}
