//! `[[fence]]` zones and `[fence_limits]` checked and turned into the
//! scenario's fences.

use std::path::Path;

use crate::config::{Checker, ConfigError};
use crate::env::bounds;
use crate::env::fence::Zone;
use crate::env::geodesy::GeoPoint;
use crate::env::water::Polygon;
use crate::math::Real;
use crate::scenario::sections::{FenceKind, FenceLimitsSection, FenceSection};

/// Largest `[[fence]]` circle radius, m (the world's horizontal bound).
pub(in crate::scenario) const MAX_FENCE_RADIUS_M: Real = bounds::HORIZONTAL_M;

/// `[[fence]]`: each zone has exactly one shape (a polygon of at least 3
/// vertices in NED metres or in latitude/longitude degrees, placed from
/// `home`, or a circle), inside the world bound, and lists only vehicles
/// of the fleet.
pub(in crate::scenario) fn parse_fences(
    file: &Path,
    fences: &[FenceSection],
    home: &GeoPoint,
    vehicle_count: usize,
) -> Result<Vec<crate::scenario::ScenarioFence>, ConfigError> {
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
        let zone = fence_zone(&chk, f, &frame)?;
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
        out.push(crate::scenario::ScenarioFence {
            inclusion: f.kind == FenceKind::Inclusion,
            zone,
            vehicles: f.vehicles.clone(),
        });
    }
    Ok(out)
}

/// The one shape of `[[fence]]` zone `f`, checked: a polygon in NED
/// metres or in latitude/longitude degrees (placed through `frame`), or a
/// circle, inside the world bound.
fn fence_zone(
    chk: &Checker<'_>,
    f: &FenceSection,
    frame: &crate::env::geodesy::LocalFrame,
) -> Result<Zone, ConfigError> {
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
        let p = Polygon::from_lat_lon(v, frame)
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
    Ok(zone)
}

/// `[fence_limits]`: the altitude limit, 0 < `max_alt_m` ≤ 10 000 m (the
/// range of GF_MAX_VER_DIST / FENCE_ALT_MAX).
pub(in crate::scenario) fn check_fence_limits(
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
