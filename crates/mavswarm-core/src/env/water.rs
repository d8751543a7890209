//! Water: areas where boats float and aircraft ditch, each with a surface
//! level and a current.
//!
//! An area is a polygon or a circle in local north/east metres, or
//! "everywhere the ground is below the surface level" (a sea or a
//! reservoir over a height map). Polygons and circles are water whatever
//! the ground under them. When areas overlap, the first one listed wins.
//! Point queries test precomputed bounding boxes before any polygon.
//!
//! [`Polygon`] (even-odd point-in-polygon, distance to its edges) is the
//! planar shape that [`crate::env::obstacles`] extrudes into prisms too.

use crate::env::geodesy::{GeoPoint, LocalFrame};
use crate::env::terrain::Terrain;
use crate::math::{Real, Vector3};

/// Most vertices a polygon may have.
pub const MAX_POLYGON_VERTICES: usize = 100_000;
/// Most water areas.
pub const MAX_WATER_AREAS: usize = 100_000;

/// Why a shape was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A polygon with fewer than three distinct vertices.
    #[error("polygon of {found} vertices: at least 3 are needed")]
    TooFewVertices {
        /// Vertices given (after dropping a closing repeat of the first).
        found: usize,
    },
    /// A polygon or a collection beyond its cap.
    #[error("{what}: {found} exceeds the limit of {max}")]
    TooMany {
        /// What was counted.
        what: &'static str,
        /// How many were given.
        found: usize,
        /// The cap.
        max: usize,
    },
    /// A coordinate, size or level that is not finite or out of range.
    #[error("{what} is {value}, expected {expected}")]
    BadValue {
        /// The quantity (`circle radius`, `surface level`, …).
        what: &'static str,
        /// The value given.
        value: Real,
        /// The range expected.
        expected: &'static str,
    },
}

/// A simple or self-intersecting polygon in local north/east metres
/// (even-odd rule), its bounding box precomputed.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    vertices_ne_m: Vec<[Real; 2]>,
    min_ne_m: [Real; 2],
    max_ne_m: [Real; 2],
}

impl Polygon {
    /// A polygon from its vertices `[north, east]` (metres), in either
    /// winding; a last vertex equal to the first (a closed ring) is dropped.
    ///
    /// # Errors
    /// [`GeometryError::TooFewVertices`], [`GeometryError::TooMany`]
    /// (beyond [`MAX_POLYGON_VERTICES`]), [`GeometryError::BadValue`] (a
    /// coordinate not finite).
    pub fn new(mut vertices_ne_m: Vec<[Real; 2]>) -> Result<Self, GeometryError> {
        if vertices_ne_m.len() > 1 && vertices_ne_m.first() == vertices_ne_m.last() {
            vertices_ne_m.pop();
        }
        if vertices_ne_m.len() < 3 {
            return Err(GeometryError::TooFewVertices {
                found: vertices_ne_m.len(),
            });
        }
        if vertices_ne_m.len() > MAX_POLYGON_VERTICES {
            return Err(GeometryError::TooMany {
                what: "polygon vertices",
                found: vertices_ne_m.len(),
                max: MAX_POLYGON_VERTICES,
            });
        }
        let mut min = [Real::INFINITY; 2];
        let mut max = [Real::NEG_INFINITY; 2];
        for v in &vertices_ne_m {
            for k in 0..2 {
                if !v[k].is_finite() {
                    return Err(GeometryError::BadValue {
                        what: "polygon vertex coordinate",
                        value: v[k],
                        expected: "a finite number of metres",
                    });
                }
                min[k] = min[k].min(v[k]);
                max[k] = max[k].max(v[k]);
            }
        }
        Ok(Self {
            vertices_ne_m,
            min_ne_m: min,
            max_ne_m: max,
        })
    }

    /// A polygon from `[latitude, longitude]` vertices (degrees), placed in
    /// `frame` (north/east of each vertex at the frame origin's altitude).
    ///
    /// # Errors
    /// As [`Polygon::new`]; a latitude or longitude out of range is a
    /// [`GeometryError::BadValue`].
    pub fn from_lat_lon(
        points_deg: &[[Real; 2]],
        frame: &LocalFrame,
    ) -> Result<Self, GeometryError> {
        if points_deg.len() > MAX_POLYGON_VERTICES + 1 {
            return Err(GeometryError::TooMany {
                what: "polygon vertices",
                found: points_deg.len(),
                max: MAX_POLYGON_VERTICES,
            });
        }
        let alt = frame.origin().alt_msl_m;
        let mut v = Vec::with_capacity(points_deg.len());
        for &[lat_deg, lon_deg] in points_deg {
            for (what, value, lim) in [("latitude", lat_deg, 90.0), ("longitude", lon_deg, 180.0)] {
                if !(value.is_finite() && value.abs() <= lim) {
                    return Err(GeometryError::BadValue {
                        what,
                        value,
                        expected: "degrees within ±90 (latitude) or ±180 (longitude)",
                    });
                }
            }
            let p = frame.to_ned(&GeoPoint {
                lat_deg,
                lon_deg,
                alt_msl_m: alt,
            });
            v.push([p.x, p.y]);
        }
        Self::new(v)
    }

    /// The vertices `[north, east]`, metres (the ring is not closed).
    pub fn vertices_ne_m(&self) -> &[[Real; 2]] {
        &self.vertices_ne_m
    }

    /// The bounding box: `(min, max)` of `[north, east]`, metres.
    pub fn bbox_ne_m(&self) -> ([Real; 2], [Real; 2]) {
        (self.min_ne_m, self.max_ne_m)
    }

    /// True when `(north_m, east_m)` is inside (even-odd rule). Points
    /// exactly on an edge may fall either side.
    pub fn contains(&self, north_m: Real, east_m: Real) -> bool {
        if !(north_m >= self.min_ne_m[0]
            && north_m <= self.max_ne_m[0]
            && east_m >= self.min_ne_m[1]
            && east_m <= self.max_ne_m[1])
        {
            return false;
        }
        let v = &self.vertices_ne_m;
        let mut inside = false;
        let mut j = v.len() - 1;
        for i in 0..v.len() {
            let (a, b) = (v[i], v[j]);
            if (a[1] > east_m) != (b[1] > east_m) {
                let n_cross = a[0] + (east_m - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if north_m < n_cross {
                    inside = !inside;
                }
            }
            j = i;
        }
        inside
    }

    /// Distance (metres) from `(north_m, east_m)` to the nearest edge,
    /// inside or out.
    pub fn distance_to_edge_m(&self, north_m: Real, east_m: Real) -> Real {
        let v = &self.vertices_ne_m;
        let mut best = Real::INFINITY;
        let mut j = v.len() - 1;
        for i in 0..v.len() {
            best = best.min(segment_distance_sq([north_m, east_m], v[j], v[i]));
            j = i;
        }
        best.sqrt()
    }

    /// Distance (metres) from `(north_m, east_m)` to the polygon: 0 inside.
    pub fn distance_m(&self, north_m: Real, east_m: Real) -> Real {
        if self.contains(north_m, east_m) {
            0.0
        } else {
            self.distance_to_edge_m(north_m, east_m)
        }
    }
}

/// Squared distance from `p` to the segment `a`–`b` (2-D).
fn segment_distance_sq(p: [Real; 2], a: [Real; 2], b: [Real; 2]) -> Real {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (a[0] + t * dx - p[0], a[1] + t * dy - p[1]);
    ex * ex + ey * ey
}

/// Where an area is.
#[derive(Debug, Clone, PartialEq)]
pub enum WaterShape {
    /// Inside a polygon (local north/east metres).
    Polygon(Polygon),
    /// Inside a circle.
    Circle {
        /// Centre `[north, east]`, metres.
        center_ne_m: [Real; 2],
        /// Radius, metres.
        radius_m: Real,
    },
    /// Everywhere the ground is below the area's surface level.
    BelowSurface,
}

/// One body of water.
#[derive(Debug, Clone, PartialEq)]
pub struct WaterArea {
    /// Where it is.
    pub shape: WaterShape,
    /// Level of its surface, metres MSL.
    pub surface_msl_m: Real,
    /// Its current `[north, east]`, m/s.
    pub current_ne_mps: [Real; 2],
}

/// The water at a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaterHit {
    /// Level of the surface, metres MSL.
    pub surface_msl_m: Real,
    /// The current, NED m/s (down is 0).
    pub current_ned_mps: Vector3,
}

/// All the water of a world.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Water {
    areas: Vec<WaterArea>,
    /// Bounding box `[n_min, e_min, n_max, e_max]` per area (infinite for
    /// [`WaterShape::BelowSurface`]).
    boxes: Vec<[Real; 4]>,
}

impl Water {
    /// The water of `areas` (the first listed wins where they overlap).
    ///
    /// # Errors
    /// [`GeometryError::TooMany`] beyond [`MAX_WATER_AREAS`];
    /// [`GeometryError::BadValue`] for a level, current, centre or radius
    /// that is not finite (or a negative radius).
    pub fn new(areas: Vec<WaterArea>) -> Result<Self, GeometryError> {
        if areas.len() > MAX_WATER_AREAS {
            return Err(GeometryError::TooMany {
                what: "water areas",
                found: areas.len(),
                max: MAX_WATER_AREAS,
            });
        }
        let finite = |what: &'static str, value: Real| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(GeometryError::BadValue {
                    what,
                    value,
                    expected: "a finite number",
                })
            }
        };
        let mut boxes = Vec::with_capacity(areas.len());
        for a in &areas {
            finite("water surface level (m MSL)", a.surface_msl_m)?;
            finite("water current north (m/s)", a.current_ne_mps[0])?;
            finite("water current east (m/s)", a.current_ne_mps[1])?;
            boxes.push(match &a.shape {
                WaterShape::Polygon(p) => {
                    let (lo, hi) = p.bbox_ne_m();
                    [lo[0], lo[1], hi[0], hi[1]]
                }
                WaterShape::Circle {
                    center_ne_m: c,
                    radius_m: r,
                } => {
                    finite("water circle centre north (m)", c[0])?;
                    finite("water circle centre east (m)", c[1])?;
                    if !(r.is_finite() && *r >= 0.0) {
                        return Err(GeometryError::BadValue {
                            what: "water circle radius (m)",
                            value: *r,
                            expected: "a finite number ≥ 0",
                        });
                    }
                    [c[0] - r, c[1] - r, c[0] + r, c[1] + r]
                }
                WaterShape::BelowSurface => [
                    Real::NEG_INFINITY,
                    Real::NEG_INFINITY,
                    Real::INFINITY,
                    Real::INFINITY,
                ],
            });
        }
        Ok(Self { areas, boxes })
    }

    /// True when there is no water at all.
    pub fn is_empty(&self) -> bool {
        self.areas.is_empty()
    }

    /// The areas, in the order given.
    pub fn areas(&self) -> &[WaterArea] {
        &self.areas
    }

    /// The water at local `(north_m, east_m)` where the ground is at
    /// `terrain_msl_m` (metres MSL), if any: the first area that holds the
    /// point.
    pub fn at(&self, north_m: Real, east_m: Real, terrain_msl_m: Real) -> Option<WaterHit> {
        self.area_at(north_m, east_m, terrain_msl_m)
            .map(|a| WaterHit {
                surface_msl_m: a.surface_msl_m,
                current_ned_mps: Vector3::new(a.current_ne_mps[0], a.current_ne_mps[1], 0.0),
            })
    }

    fn area_at(&self, north_m: Real, east_m: Real, terrain_msl_m: Real) -> Option<&WaterArea> {
        self.areas.iter().zip(&self.boxes).find_map(|(a, b)| {
            if !(north_m >= b[0] && east_m >= b[1] && north_m <= b[2] && east_m <= b[3]) {
                return None;
            }
            let inside = match &a.shape {
                WaterShape::Polygon(p) => p.contains(north_m, east_m),
                WaterShape::Circle {
                    center_ne_m: c,
                    radius_m: r,
                } => (north_m - c[0]).powi(2) + (east_m - c[1]).powi(2) < r * r,
                WaterShape::BelowSurface => terrain_msl_m < a.surface_msl_m,
            };
            inside.then_some(a)
        })
    }

    /// For a move from `from_ne_m` to `to_ne_m` (local `[north, east]`,
    /// metres) over `terrain`: None when `from_ne_m` is not on water;
    /// `to_ne_m` when every point checked along the way is; else the last
    /// point on water before the first shore crossing (within 1 mm). The
    /// segment is checked every metre (at most 4096 checks), so a strip of
    /// land narrower than the step may be missed.
    pub fn last_point_inside(
        &self,
        from_ne_m: [Real; 2],
        to_ne_m: [Real; 2],
        terrain: &Terrain,
    ) -> Option<[Real; 2]> {
        let wet = |t: Real| {
            let p = [
                from_ne_m[0] + t * (to_ne_m[0] - from_ne_m[0]),
                from_ne_m[1] + t * (to_ne_m[1] - from_ne_m[1]),
            ];
            (
                self.area_at(p[0], p[1], terrain.height_msl_m(p[0], p[1]))
                    .is_some(),
                p,
            )
        };
        let (start_wet, start) = wet(0.0);
        if !start_wet {
            return None;
        }
        let len = (to_ne_m[0] - from_ne_m[0]).hypot(to_ne_m[1] - from_ne_m[1]);
        if !len.is_finite() {
            return Some(start);
        }
        let steps = (len.ceil() as usize).clamp(1, 4096);
        let mut prev = 0.0;
        for k in 1..=steps {
            let t = k as Real / steps as Real;
            if !wet(t).0 {
                let (mut lo, mut hi) = (prev, t);
                while (hi - lo) * len > 1e-3 {
                    let mid = 0.5 * (lo + hi);
                    if wet(mid).0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                return Some(wet(lo).1);
            }
            prev = t;
        }
        Some(to_ne_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A U open to the north: the notch (north 5…10, east 3…7) is dry.
    fn u_shape() -> Polygon {
        Polygon::new(vec![
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 3.0],
            [5.0, 3.0],
            [5.0, 7.0],
            [10.0, 7.0],
            [10.0, 10.0],
            [0.0, 10.0],
            [0.0, 0.0],
        ])
        .expect("polygon")
    }

    fn lake(shape: WaterShape, level: Real, current: [Real; 2]) -> WaterArea {
        WaterArea {
            shape,
            surface_msl_m: level,
            current_ne_mps: current,
        }
    }

    #[test]
    fn water_concave_polygon() {
        let p = u_shape();
        assert_eq!(p.vertices_ne_m().len(), 8);
        assert!(p.contains(2.0, 5.0));
        assert!(p.contains(8.0, 1.0));
        assert!(p.contains(8.0, 9.0));
        assert!(!p.contains(8.0, 5.0), "the notch is dry");
        assert!(!p.contains(-1.0, 5.0));
        assert!(!p.contains(5.0, 11.0));
        assert!((p.distance_to_edge_m(8.0, 5.0) - 2.0).abs() < 1e-12);
        assert!((p.distance_m(2.0, 5.0)).abs() < 1e-12);
        assert!((p.distance_m(-3.0, -4.0) - 5.0).abs() < 1e-12);
        let w = Water::new(vec![lake(WaterShape::Polygon(p), 100.0, [0.0, 0.0])]).expect("water");
        assert!(!w.is_empty());
        assert!(w.at(2.0, 5.0, 0.0).is_some());
        assert!(w.at(8.0, 5.0, 0.0).is_none());
        assert!(Water::default().is_empty());
        assert_eq!(
            Polygon::new(vec![[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]]),
            Err(GeometryError::TooFewVertices { found: 2 })
        );
    }

    #[test]
    fn water_circle_below_level_and_currents() {
        let w = Water::new(vec![
            lake(
                WaterShape::Circle {
                    center_ne_m: [100.0, -50.0],
                    radius_m: 20.0,
                },
                480.0,
                [0.5, 0.0],
            ),
            lake(WaterShape::Polygon(u_shape()), 490.0, [0.0, -1.0]),
            lake(WaterShape::BelowSurface, 400.0, [0.1, 0.2]),
        ])
        .expect("water");
        let hit = w.at(110.0, -40.0, 500.0).expect("in the circle");
        assert_eq!(hit.surface_msl_m, 480.0);
        assert_eq!(hit.current_ned_mps, Vector3::new(0.5, 0.0, 0.0));
        assert!(w.at(115.0, -35.0, 500.0).is_none(), "outside the circle");
        let hit = w.at(2.0, 2.0, 500.0).expect("in the polygon");
        assert_eq!(hit.current_ned_mps, Vector3::new(0.0, -1.0, 0.0));
        // The sea: wherever the ground is below 400 m.
        assert!(w.at(1.0e5, 1.0e5, 401.0).is_none());
        let hit = w.at(1.0e5, 1.0e5, 399.0).expect("below the level");
        assert_eq!(hit.surface_msl_m, 400.0);
        assert_eq!(hit.current_ned_mps, Vector3::new(0.1, 0.2, 0.0));
        assert!(matches!(
            Water::new(vec![lake(
                WaterShape::Circle {
                    center_ne_m: [0.0, 0.0],
                    radius_m: -1.0
                },
                0.0,
                [0.0; 2]
            )]),
            Err(GeometryError::BadValue { .. })
        ));
    }

    #[test]
    fn water_polygon_from_lat_lon() {
        let f = LocalFrame::new(GeoPoint {
            lat_deg: 47.0,
            lon_deg: 8.0,
            alt_msl_m: 400.0,
        });
        let p = Polygon::from_lat_lon(
            &[[46.99, 7.99], [46.99, 8.01], [47.01, 8.01], [47.01, 7.99]],
            &f,
        )
        .expect("polygon");
        assert!(p.contains(0.0, 0.0));
        assert!(p.contains(1000.0, 700.0));
        assert!(!p.contains(1200.0, 0.0), "0.01° is about 1112 m");
        assert!(!p.contains(0.0, 800.0), "0.01° of longitude is about 760 m");
        assert!(Polygon::from_lat_lon(&[[95.0, 0.0], [0.0, 1.0], [1.0, 1.0]], &f).is_err());
    }

    #[test]
    fn water_last_point_inside_stops_at_the_shore() {
        let w = Water::new(vec![lake(
            WaterShape::Circle {
                center_ne_m: [0.0, 0.0],
                radius_m: 50.0,
            },
            0.0,
            [0.0; 2],
        )])
        .expect("water");
        let t = Terrain::default();
        let p = w
            .last_point_inside([0.0, 0.0], [100.0, 0.0], &t)
            .expect("starts on water");
        assert!((p[0] - 50.0).abs() < 2e-3 && p[0] <= 50.0, "{p:?}");
        assert_eq!(
            w.last_point_inside([0.0, 0.0], [10.0, 10.0], &t),
            Some([10.0, 10.0])
        );
        assert_eq!(w.last_point_inside([60.0, 0.0], [0.0, 0.0], &t), None);
    }
}
