//! Obstacles: boxes, vertical cylinders, spheres and prisms (building
//! footprints extruded between two heights), in the local NED frame.
//!
//! [`Obstacles`] holds them with their axis-aligned bounding boxes and a
//! uniform 2-D grid over north/east, so that a contact test
//! ([`Obstacles::hit_sphere`]) or a rangefinder ray ([`Obstacles::ray_cast`])
//! only looks at the obstacles near it: thousands of buildings cost a few
//! cells per query. Every test is exact for its shape (no tessellation).
//!
//! [`from_geojson`] reads building footprints (a GeoJSON FeatureCollection
//! of Polygon and MultiPolygon features with a `height`) into prisms.

use crate::env::geodesy::LocalFrame;
use crate::env::water::{GeometryError, Polygon};
use crate::math::{Real, Vector3};

/// Most obstacles in one [`Obstacles`].
pub const MAX_OBSTACLES: usize = 200_000;
/// Most features in a GeoJSON text.
pub const MAX_GEOJSON_FEATURES: usize = 100_000;
/// Most vertices over all features of a GeoJSON text.
pub const MAX_GEOJSON_VERTICES: usize = 2_000_000;
/// Tallest building height a GeoJSON feature may give, metres.
pub const MAX_BUILDING_HEIGHT_M: Real = 2000.0;
/// Height of one storey when a feature gives `building:levels` only, metres.
pub const LEVEL_HEIGHT_M: Real = 3.0;
/// Most grid cells one obstacle is registered in; larger ones are tested
/// by every query.
const MAX_CELLS_PER_OBSTACLE: i64 = 1024;
/// Largest grid side, cells.
const MAX_GRID_SIDE: Real = 2048.0;

/// Why obstacles were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObstacleError {
    /// The text is not JSON.
    #[error("GeoJSON: {0}")]
    Json(String),
    /// The JSON is not a GeoJSON FeatureCollection.
    #[error("GeoJSON: expected a FeatureCollection with a `features` array")]
    NotFeatureCollection,
    /// One feature is malformed.
    #[error("GeoJSON feature {index}: {reason}")]
    Feature {
        /// 0-based position in `features`.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// Beyond a cap.
    #[error("{what}: {found} exceeds the limit of {max}")]
    TooMany {
        /// What was counted.
        what: &'static str,
        /// How many were given.
        found: usize,
        /// The cap.
        max: usize,
    },
    /// An obstacle's shape is invalid.
    #[error("obstacle {index}: {source}")]
    Shape {
        /// 0-based position in the list.
        index: usize,
        /// What is wrong.
        source: GeometryError,
    },
}

/// One obstacle. Heights are down-coordinates of the local NED frame
/// (metres): the top is the smaller (more negative) one.
#[derive(Debug, Clone, PartialEq)]
pub enum Obstacle {
    /// A box turned about the vertical.
    Box {
        /// Centre, NED metres.
        center_ned_m: Vector3,
        /// Half sizes along the box's own forward (heading `yaw_rad`),
        /// right and down axes, metres.
        half_size_m: Vector3,
        /// Heading of the box's forward axis, radians from north towards east.
        yaw_rad: Real,
    },
    /// A vertical cylinder.
    Cylinder {
        /// Axis position `[north, east]`, metres.
        center_ne_m: [Real; 2],
        /// Radius, metres.
        radius_m: Real,
        /// Down-coordinate of the top face, metres.
        top_down_m: Real,
        /// Down-coordinate of the bottom face, metres.
        bottom_down_m: Real,
    },
    /// A sphere.
    Sphere {
        /// Centre, NED metres.
        center_ned_m: Vector3,
        /// Radius, metres.
        radius_m: Real,
    },
    /// A polygon footprint (local north/east metres) extruded vertically.
    Prism {
        /// The footprint.
        footprint: Polygon,
        /// Down-coordinate of the roof, metres.
        top_down_m: Real,
        /// Down-coordinate of the floor, metres.
        bottom_down_m: Real,
    },
}

/// An axis-aligned box in NED metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest north, east, down.
    pub min_ned_m: Vector3,
    /// Largest north, east, down.
    pub max_ned_m: Vector3,
}

impl Aabb {
    /// Distance (metres) from `p_ned_m` to the box, 0 inside.
    pub fn distance_m(&self, p_ned_m: &Vector3) -> Real {
        let d = (self.min_ned_m - p_ned_m)
            .sup(&(p_ned_m - self.max_ned_m))
            .sup(&Vector3::zeros());
        norm3(&d)
    }

    /// Entry distance of a ray into the box within `[0, max_m]`.
    fn ray_entry(&self, o: &Vector3, d: &Vector3, max_m: Real) -> Option<Real> {
        let (mut t0, mut t1) = (0.0, max_m);
        for k in 0..3 {
            if !slab(
                o[k],
                d[k],
                self.min_ned_m[k],
                self.max_ned_m[k],
                &mut t0,
                &mut t1,
            ) {
                return None;
            }
        }
        Some(t0)
    }
}

/// Narrows `[t0, t1]` to where `o + t d` lies in `[lo, hi]`; false when
/// empty.
fn slab(o: Real, d: Real, lo: Real, hi: Real, t0: &mut Real, t1: &mut Real) -> bool {
    if d == 0.0 {
        return o >= lo && o <= hi && *t0 <= *t1;
    }
    let (a, b) = ((lo - o) / d, (hi - o) / d);
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    *t0 = t0.max(a);
    *t1 = t1.min(b);
    *t0 <= *t1
}

/// Narrows `[t0, t1]` to where `o + t d` (2-D) is within `r` of `c`.
fn disc(o: [Real; 2], d: [Real; 2], c: [Real; 2], r: Real, t0: &mut Real, t1: &mut Real) -> bool {
    let (px, py) = (o[0] - c[0], o[1] - c[1]);
    let a = d[0] * d[0] + d[1] * d[1];
    let cc = px * px + py * py - r * r;
    if a == 0.0 {
        return cc <= 0.0 && *t0 <= *t1;
    }
    let b = px * d[0] + py * d[1];
    let disc = b * b - a * cc;
    if disc < 0.0 {
        return false;
    }
    let s = disc.sqrt();
    // Stable roots of a t² + 2 b t + cc = 0.
    let q = -(b + b.signum() * s);
    let (mut ta, mut tb) = if q == 0.0 {
        (0.0, 0.0)
    } else {
        (q / a, cc / q)
    };
    if ta > tb {
        std::mem::swap(&mut ta, &mut tb);
    }
    *t0 = t0.max(ta);
    *t1 = t1.min(tb);
    *t0 <= *t1
}

fn cross(a: [Real; 2], b: [Real; 2]) -> Real {
    a[0] * b[1] - a[1] * b[0]
}

impl Obstacle {
    /// The axis-aligned bounding box.
    pub fn aabb(&self) -> Aabb {
        match self {
            Self::Box {
                center_ned_m: c,
                half_size_m: h,
                yaw_rad,
            } => {
                let (s, co) = yaw_rad.sin_cos();
                let ext = Vector3::new(
                    co.abs() * h.x + s.abs() * h.y,
                    s.abs() * h.x + co.abs() * h.y,
                    h.z,
                );
                Aabb {
                    min_ned_m: c - ext,
                    max_ned_m: c + ext,
                }
            }
            Self::Cylinder {
                center_ne_m: c,
                radius_m: r,
                top_down_m,
                bottom_down_m,
            } => Aabb {
                min_ned_m: Vector3::new(c[0] - r, c[1] - r, *top_down_m),
                max_ned_m: Vector3::new(c[0] + r, c[1] + r, *bottom_down_m),
            },
            Self::Sphere {
                center_ned_m: c,
                radius_m: r,
            } => Aabb {
                min_ned_m: c.add_scalar(-r),
                max_ned_m: c.add_scalar(*r),
            },
            Self::Prism {
                footprint,
                top_down_m,
                bottom_down_m,
            } => {
                let (lo, hi) = footprint.bbox_ne_m();
                Aabb {
                    min_ned_m: Vector3::new(lo[0], lo[1], *top_down_m),
                    max_ned_m: Vector3::new(hi[0], hi[1], *bottom_down_m),
                }
            }
        }
    }

    /// Distance (metres) from `p_ned_m` to the obstacle, 0 inside.
    pub fn distance_m(&self, p_ned_m: &Vector3) -> Real {
        let vertical = |top: Real, bottom: Real| (top - p_ned_m.z).max(p_ned_m.z - bottom).max(0.0);
        match self {
            Self::Box {
                center_ned_m: c,
                half_size_m: h,
                yaw_rad,
            } => {
                let q = box_local(p_ned_m - c, *yaw_rad);
                norm3(&(q.abs() - h).sup(&Vector3::zeros()))
            }
            Self::Cylinder {
                center_ne_m: c,
                radius_m: r,
                top_down_m,
                bottom_down_m,
            } => {
                let dh = ((p_ned_m.x - c[0]).hypot(p_ned_m.y - c[1]) - r).max(0.0);
                dh.hypot(vertical(*top_down_m, *bottom_down_m))
            }
            Self::Sphere {
                center_ned_m: c,
                radius_m: r,
            } => (norm3(&(p_ned_m - c)) - r).max(0.0),
            Self::Prism {
                footprint,
                top_down_m,
                bottom_down_m,
            } => footprint
                .distance_m(p_ned_m.x, p_ned_m.y)
                .hypot(vertical(*top_down_m, *bottom_down_m)),
        }
    }

    /// True when the sphere at `center_ned_m` of radius `radius_m`
    /// (metres) overlaps the obstacle: its centre is closer than the
    /// radius, or inside.
    pub fn overlaps_sphere(&self, center_ned_m: &Vector3, radius_m: Real) -> bool {
        let d = self.distance_m(center_ned_m);
        d < radius_m || d <= 0.0
    }

    /// Distance (metres) along the ray `origin_ned_m + t · dir_ned_unit`
    /// (`dir_ned_unit` a unit vector) to the obstacle's surface, if within
    /// `max_range_m`: the smallest `t ≥ 0` on the closed solid, so 0 when
    /// the origin is inside.
    pub fn ray_cast(
        &self,
        origin_ned_m: &Vector3,
        dir_ned_unit: &Vector3,
        max_range_m: Real,
    ) -> Option<Real> {
        let (o, d) = (origin_ned_m, dir_ned_unit);
        let (mut t0, mut t1) = (0.0, max_range_m);
        if t1.is_nan() || t1 < 0.0 {
            return None;
        }
        let hit = match self {
            Self::Box {
                center_ned_m: c,
                half_size_m: h,
                yaw_rad,
            } => {
                let (lo, ld) = (box_local(o - c, *yaw_rad), box_local(*d, *yaw_rad));
                (0..3).all(|k| slab(lo[k], ld[k], -h[k], h[k], &mut t0, &mut t1))
            }
            Self::Cylinder {
                center_ne_m: c,
                radius_m: r,
                top_down_m,
                bottom_down_m,
            } => {
                slab(o.z, d.z, *top_down_m, *bottom_down_m, &mut t0, &mut t1)
                    && disc([o.x, o.y], [d.x, d.y], *c, *r, &mut t0, &mut t1)
            }
            Self::Sphere {
                center_ned_m: c,
                radius_m: r,
            } => {
                let p = o - c;
                let a = d.norm_squared();
                let b = p.dot(d);
                let cc = p.norm_squared() - r * r;
                let disc = b * b - a * cc;
                if a == 0.0 || disc < 0.0 {
                    cc <= 0.0
                } else {
                    let s = disc.sqrt();
                    t0 = t0.max((-b - s) / a);
                    t1 = t1.min((-b + s) / a);
                    t0 <= t1
                }
            }
            Self::Prism {
                footprint,
                top_down_m,
                bottom_down_m,
            } => {
                if !slab(o.z, d.z, *top_down_m, *bottom_down_m, &mut t0, &mut t1) {
                    return None;
                }
                return prism_entry(footprint, o, d, t0, t1);
            }
        };
        hit.then_some(t0)
    }

    fn validate(&self) -> Result<(), GeometryError> {
        let finite = |what: &'static str, v: Real| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(GeometryError::BadValue {
                    what,
                    value: v,
                    expected: "a finite number",
                })
            }
        };
        let size = |what: &'static str, v: Real| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(GeometryError::BadValue {
                    what,
                    value: v,
                    expected: "a finite number ≥ 0",
                })
            }
        };
        let heights = |top: Real, bottom: Real| {
            finite("top (down, m)", top)?;
            finite("bottom (down, m)", bottom)?;
            if top <= bottom {
                Ok(())
            } else {
                Err(GeometryError::BadValue {
                    what: "top (down, m)",
                    value: top,
                    expected: "at most the bottom's down-coordinate (the top is higher)",
                })
            }
        };
        match self {
            Self::Box {
                center_ned_m: c,
                half_size_m: h,
                yaw_rad,
            } => {
                for k in 0..3 {
                    finite("box centre (m)", c[k])?;
                    size("box half size (m)", h[k])?;
                }
                finite("box yaw (rad)", *yaw_rad)
            }
            Self::Cylinder {
                center_ne_m: c,
                radius_m,
                top_down_m,
                bottom_down_m,
            } => {
                finite("cylinder centre north (m)", c[0])?;
                finite("cylinder centre east (m)", c[1])?;
                size("cylinder radius (m)", *radius_m)?;
                heights(*top_down_m, *bottom_down_m)
            }
            Self::Sphere {
                center_ned_m: c,
                radius_m,
            } => {
                for k in 0..3 {
                    finite("sphere centre (m)", c[k])?;
                }
                size("sphere radius (m)", *radius_m)
            }
            Self::Prism {
                top_down_m,
                bottom_down_m,
                ..
            } => heights(*top_down_m, *bottom_down_m),
        }
    }
}

/// The length of `v`, without overflow for huge components.
fn norm3(v: &Vector3) -> Real {
    v.x.hypot(v.y).hypot(v.z)
}

/// A NED vector in a box's own axes (forward, right, down).
fn box_local(v: Vector3, yaw_rad: Real) -> Vector3 {
    let (s, c) = yaw_rad.sin_cos();
    Vector3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
}

/// The first `t` in `[t0, t1]` where the ray's north/east lies in the
/// closed footprint.
fn prism_entry(footprint: &Polygon, o: &Vector3, d: &Vector3, t0: Real, t1: Real) -> Option<Real> {
    if footprint.contains(o.x + t0 * d.x, o.y + t0 * d.y) {
        return Some(t0);
    }
    let (o2, d2) = ([o.x, o.y], [d.x, d.y]);
    let v = footprint.vertices_ne_m();
    let mut best: Option<Real> = None;
    let mut j = v.len() - 1;
    for i in 0..v.len() {
        let (a, b) = (v[j], v[i]);
        j = i;
        let e = [b[0] - a[0], b[1] - a[1]];
        let den = cross(d2, e);
        if den == 0.0 {
            continue;
        }
        let ao = [a[0] - o2[0], a[1] - o2[1]];
        let t = cross(ao, e) / den;
        let s = cross(ao, d2) / den;
        if (0.0..=1.0).contains(&s) && t >= t0 && t <= t1 && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    }
    best
}

/// Most shape tests (bounding boxes, footprint edges, cells) the range
/// sensors of a whole fleet may cost in one tick, worst case: beyond it a
/// run warns at start with its cost ([`tick_cost_warning`];
/// docs/limits.md).
pub const TICK_COST_BOUND: u64 = 1_000_000;

/// The warning for a fleet whose range sensors may cost more than
/// [`TICK_COST_BOUND`] shape tests in one tick against `obstacles`:
/// `sensors` gives each vehicle's rays per update and their range. Every
/// vehicle's rays are counted in the same tick (updates at one rate fall
/// on the same ticks).
pub fn tick_cost_warning(
    obstacles: &Obstacles,
    sensors: impl IntoIterator<Item = (u32, Real)>,
) -> Option<String> {
    if obstacles.is_empty() {
        return None;
    }
    let mut rays = 0u64;
    let mut cost = 0u64;
    let mut memo: Vec<(u64, u64)> = Vec::new();
    for (n, range) in sensors {
        if n == 0 {
            continue;
        }
        let key = range.to_bits();
        let per = match memo.iter().find(|(k, _)| *k == key) {
            Some((_, c)) => *c,
            None => {
                let c = obstacles.worst_ray_cost(range);
                memo.push((key, c));
                c
            }
        };
        rays += u64::from(n);
        cost = cost.saturating_add(u64::from(n).saturating_mul(per));
    }
    (cost > TICK_COST_BOUND).then(|| {
        format!(
            "the range sensors may cost up to {cost} shape tests in one tick ({rays} rays against \
             {} obstacles), over the bound of {TICK_COST_BOUND} (docs/limits.md): a tick casts rays \
             until {RAY_BUDGET_PER_TICK} are spent and the rest keep their previous readings; fewer \
             ring sectors, a shorter range or simpler footprints help",
            obstacles.items().len()
        )
    })
}

/// The shape tests (bounding boxes, footprint edges and cells visited,
/// counted as by [`Obstacles::ray_cast_counted`]) that the range-sensor rays
/// of the whole fleet may spend in one tick. Once a tick has spent it, the
/// rays still due that tick are not cast: each keeps its previous reading
/// (as a scanning sensor whose sweep takes longer), they are counted as
/// skipped, and the next tick's rays start where this tick's stopped, so
/// every sector is refreshed in turn. Serial and in fleet order: the same
/// scenario and seed skip the same rays (docs/limits.md).
pub const RAY_BUDGET_PER_TICK: u64 = 200_000;

/// Footprints with more vertices than this get an edge index: a ray or
/// a contact test then looks at the edges near it, not at all of them.
pub const EDGE_INDEX_MIN_VERTICES: usize = 32;
/// Most cells one footprint edge is registered in; longer edges are tested
/// by every query of that footprint (like [`Grid::large`]).
const MAX_CELLS_PER_EDGE: i64 = 256;

/// A uniform north/east grid over one footprint's edges (edge `k` runs
/// from vertex `k` to vertex `k + 1`, the last back to vertex 0).
#[derive(Debug, Clone, Default, PartialEq)]
struct EdgeIndex {
    cells: Grid,
}

impl EdgeIndex {
    fn new(v: &[[Real; 2]]) -> Self {
        let n = v.len();
        let boxes: Vec<Aabb> = (0..n)
            .map(|k| {
                let (a, b) = (v[k], v[(k + 1) % n]);
                Aabb {
                    min_ned_m: Vector3::new(a[0].min(b[0]), a[1].min(b[1]), 0.0),
                    max_ned_m: Vector3::new(a[0].max(b[0]), a[1].max(b[1]), 0.0),
                }
            })
            .collect();
        Self {
            cells: build_grid_capped(&boxes, MAX_CELLS_PER_EDGE),
        }
    }

    /// The edges a visited cell holds, on average over the cells that
    /// hold any, plus the long edges every query tests: the price of one
    /// cell visit.
    fn worst_cell(&self) -> usize {
        let g = &self.cells;
        let (sum, nonempty) = g
            .offsets
            .windows(2)
            .map(|w| (w[1] - w[0]) as usize)
            .filter(|n| *n > 0)
            .fold((0, 0), |(s, c), n| (s + n, c + 1));
        sum.div_ceil(nonempty.max(1)) + g.large.len()
    }

    /// [`Polygon::contains`] through the index: the crossings of the ray
    /// from the point towards +north, counted in the cell holding each.
    fn contains(&self, v: &[[Real; 2]], north_m: Real, east_m: Real, cost: &mut u64) -> bool {
        let g = &self.cells;
        let n = v.len();
        let mut inside = false;
        *cost += g.large.len() as u64;
        let cross = |k: u32| -> Option<Real> {
            let k = k as usize;
            let (a, b) = (v[(k + 1) % n], v[k]);
            ((a[1] > east_m) != (b[1] > east_m))
                .then(|| a[0] + (east_m - a[1]) * (b[0] - a[0]) / (b[1] - a[1]))
                .filter(|c| north_m < *c)
        };
        for &k in &g.large {
            if cross(k).is_some() {
                inside = !inside;
            }
        }
        let Some((iy, _)) = g.range(east_m, east_m, 1) else {
            return inside;
        };
        let from = g.range(north_m, north_m, 0).map_or(0, |r| r.0);
        for ix in from..g.nx {
            let cell = g.cell(ix, iy);
            *cost += 1 + cell.len() as u64;
            for &k in cell {
                if let Some(c) = cross(k)
                    && g.range(c, c, 0).map(|r| r.0) == Some(ix)
                {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// The horizontal distance from the point to the footprint, 0 inside,
    /// or `None` when it is at least `r` (only the cells within `r` are
    /// looked at).
    fn distance_within(
        &self,
        v: &[[Real; 2]],
        north_m: Real,
        east_m: Real,
        r: Real,
    ) -> Option<Real> {
        if self.contains(v, north_m, east_m, &mut 0) {
            return Some(0.0);
        }
        let g = &self.cells;
        let n = v.len();
        let p = [north_m, east_m];
        let mut best = Real::INFINITY;
        let mut test = |k: u32| {
            let k = k as usize;
            best = best.min(segment_distance(p, v[k], v[(k + 1) % n]));
        };
        for &k in &g.large {
            test(k);
        }
        if let (Some((x0, x1)), Some((y0, y1))) = (
            g.range(north_m - r, north_m + r, 0),
            g.range(east_m - r, east_m + r, 1),
        ) {
            for ix in x0..=x1 {
                for iy in y0..=y1 {
                    for &k in g.cell(ix, iy) {
                        test(k);
                    }
                }
            }
        }
        (best < r).then_some(best)
    }

    /// [`prism_entry`] through the index: the edges of the cells along the
    /// ray, nearest first, until a hit nearer than the cell's far side.
    fn entry(
        &self,
        v: &[[Real; 2]],
        o: &Vector3,
        d: &Vector3,
        (t0, t1): (Real, Real),
        cost: &mut u64,
    ) -> Option<Real> {
        if self.contains(v, o.x + t0 * d.x, o.y + t0 * d.y, cost) {
            return Some(t0);
        }
        let n = v.len();
        let (o2, d2) = ([o.x, o.y], [d.x, d.y]);
        let mut best: Option<Real> = None;
        let test = |k: u32, best: &mut Option<Real>| {
            let k = k as usize;
            let (a, b) = (v[k], v[(k + 1) % n]);
            let e = [b[0] - a[0], b[1] - a[1]];
            let den = cross(d2, e);
            if den == 0.0 {
                return;
            }
            let ao = [a[0] - o2[0], a[1] - o2[1]];
            let t = cross(ao, e) / den;
            let s = cross(ao, d2) / den;
            if (0.0..=1.0).contains(&s) && t >= t0 && t <= t1 && best.is_none_or(|b| t < b) {
                *best = Some(t);
            }
        };
        *cost += self.cells.large.len() as u64;
        for &k in &self.cells.large {
            test(k, &mut best);
        }
        walk_cells(&self.cells, o, d, t0, t1, |cell, exit| {
            *cost += 1 + cell.len() as u64;
            for &k in cell {
                test(k, &mut best);
            }
            best.is_some_and(|b| b <= exit)
        });
        best
    }
}

/// The distance from `p` to the segment `a`–`b`.
fn segment_distance(p: [Real; 2], a: [Real; 2], b: [Real; 2]) -> Real {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (ap[0] - t * ab[0]).hypot(ap[1] - t * ab[1])
}

/// Visits the cells of `g` along the ray `o + t d` for `t` in `[t0, t1]`,
/// in order, with the `t` at which the ray leaves each, until `visit`
/// returns true (a hit nearer than that).
fn walk_cells(
    g: &Grid,
    o: &Vector3,
    d: &Vector3,
    t0: Real,
    t1: Real,
    mut visit: impl FnMut(&[u32], Real) -> bool,
) {
    if g.nx == 0 {
        return;
    }
    let (mut t0, mut t1) = (t0, t1);
    let ends = |k: usize, n: usize| (g.origin_ne_m[k], g.origin_ne_m[k] + g.cell_m * n as Real);
    let (n_lo, n_hi) = ends(0, g.nx);
    let (e_lo, e_hi) = ends(1, g.ny);
    if !(slab(o.x, d.x, n_lo, n_hi, &mut t0, &mut t1)
        && slab(o.y, d.y, e_lo, e_hi, &mut t0, &mut t1))
    {
        return;
    }
    let start = |k: usize, n: usize| {
        let p = o[k] + t0 * d[k];
        (((p - g.origin_ne_m[k]) / g.cell_m).floor() as i64).clamp(0, n as i64 - 1)
    };
    let (mut ix, mut iy) = (start(0, g.nx), start(1, g.ny));
    let axis = |k: usize, i: i64| {
        let dk = d[k];
        if dk > 0.0 {
            let edge = g.origin_ne_m[k] + (i + 1) as Real * g.cell_m;
            ((edge - o[k]) / dk, g.cell_m / dk, 1)
        } else if dk < 0.0 {
            let edge = g.origin_ne_m[k] + i as Real * g.cell_m;
            ((edge - o[k]) / dk, -g.cell_m / dk, -1)
        } else {
            (Real::INFINITY, Real::INFINITY, 0)
        }
    };
    let (mut tx, dtx, sx) = axis(0, ix);
    let (mut ty, dty, sy) = axis(1, iy);
    for _ in 0..g.nx + g.ny + 2 {
        let exit = tx.min(ty);
        if visit(g.cell(ix as usize, iy as usize), exit) || exit > t1 {
            return;
        }
        if tx < ty {
            ix += sx;
            tx += dtx;
        } else {
            iy += sy;
            ty += dty;
        }
        if ix < 0 || iy < 0 || ix >= g.nx as i64 || iy >= g.ny as i64 {
            return;
        }
    }
}

/// The north/east grid over the obstacles (compressed rows).
#[derive(Debug, Clone, Default, PartialEq)]
struct Grid {
    origin_ne_m: [Real; 2],
    cell_m: Real,
    nx: usize,
    ny: usize,
    /// `offsets[c] .. offsets[c + 1]` index `members` for cell `c = ix · ny + iy`.
    offsets: Vec<u32>,
    members: Vec<u32>,
    /// Obstacles too large for the grid, tested by every query.
    large: Vec<u32>,
}

impl Grid {
    /// The clamped cell range `[lo, hi]` covering `[a, b]` along axis
    /// `k`, None when outside the grid.
    fn range(&self, a: Real, b: Real, k: usize) -> Option<(usize, usize)> {
        let n = if k == 0 { self.nx } else { self.ny } as i64;
        if n == 0 {
            return None;
        }
        let lo = ((a - self.origin_ne_m[k]) / self.cell_m).floor() as i64;
        let hi = ((b - self.origin_ne_m[k]) / self.cell_m).floor() as i64;
        if hi < 0 || lo >= n || lo > hi {
            return None;
        }
        Some((lo.max(0) as usize, hi.min(n - 1) as usize))
    }

    fn cell(&self, ix: usize, iy: usize) -> &[u32] {
        let c = ix * self.ny + iy;
        &self.members[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }
}

/// A set of obstacles with their bounding boxes and a grid over them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Obstacles {
    items: Vec<Obstacle>,
    boxes: Vec<Aabb>,
    grid: Grid,
    /// Per obstacle, the edge index of a prism with a large footprint.
    edges: Vec<Option<EdgeIndex>>,
}

impl Obstacles {
    /// Indexes `items` (their order is kept: indices in answers refer to it).
    ///
    /// # Errors
    /// [`ObstacleError::TooMany`] beyond [`MAX_OBSTACLES`];
    /// [`ObstacleError::Shape`] for a size or position that is not finite,
    /// a negative size, or a top below the bottom.
    pub fn new(items: Vec<Obstacle>) -> Result<Self, ObstacleError> {
        if items.len() > MAX_OBSTACLES {
            return Err(ObstacleError::TooMany {
                what: "obstacles",
                found: items.len(),
                max: MAX_OBSTACLES,
            });
        }
        for (index, o) in items.iter().enumerate() {
            o.validate()
                .map_err(|source| ObstacleError::Shape { index, source })?;
        }
        let boxes: Vec<Aabb> = items.iter().map(Obstacle::aabb).collect();
        let grid = build_grid(&boxes);
        let edges = items
            .iter()
            .map(|o| match o {
                Obstacle::Prism { footprint, .. }
                    if footprint.vertices_ne_m().len() > EDGE_INDEX_MIN_VERTICES =>
                {
                    Some(EdgeIndex::new(footprint.vertices_ne_m()))
                }
                _ => None,
            })
            .collect();
        Ok(Self {
            items,
            boxes,
            grid,
            edges,
        })
    }

    /// The obstacles, in the order given.
    pub fn items(&self) -> &[Obstacle] {
        &self.items
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The lowest index of an obstacle the sphere (`center_ned_m`,
    /// `radius_m`, metres) overlaps ([`Obstacle::overlaps_sphere`]).
    pub fn hit_sphere(&self, center_ned_m: &Vector3, radius_m: Real) -> Option<usize> {
        let r = radius_m.max(0.0);
        let mut best: Option<u32> = None;
        let mut test = |i: u32| {
            if best.is_some_and(|b| i >= b) {
                return;
            }
            let b = &self.boxes[i as usize];
            let d = b.distance_m(center_ned_m);
            if (d < r || d <= 0.0) && self.overlaps_sphere(i as usize, center_ned_m, radius_m) {
                best = Some(i);
            }
        };
        for &i in &self.grid.large {
            test(i);
        }
        let g = &self.grid;
        if let (Some((x0, x1)), Some((y0, y1))) = (
            g.range(center_ned_m.x - r, center_ned_m.x + r, 0),
            g.range(center_ned_m.y - r, center_ned_m.y + r, 1),
        ) {
            for ix in x0..=x1 {
                for iy in y0..=y1 {
                    for &i in g.cell(ix, iy) {
                        test(i);
                    }
                }
            }
        }
        best.map(|i| i as usize)
    }

    /// [`Obstacle::overlaps_sphere`] for obstacle `i`, through its edge
    /// index when it has one.
    fn overlaps_sphere(&self, i: usize, c: &Vector3, r: Real) -> bool {
        match (&self.items[i], &self.edges[i]) {
            (
                Obstacle::Prism {
                    footprint,
                    top_down_m,
                    bottom_down_m,
                },
                Some(ix),
            ) => {
                let vertical = (top_down_m - c.z).max(c.z - bottom_down_m).max(0.0);
                if vertical >= r && vertical > 0.0 {
                    return false;
                }
                match ix.distance_within(footprint.vertices_ne_m(), c.x, c.y, r) {
                    Some(h) => {
                        let d = h.hypot(vertical);
                        d < r || d <= 0.0
                    }
                    None => false,
                }
            }
            (o, _) => o.overlaps_sphere(c, r),
        }
    }

    /// [`Obstacle::ray_cast`] for obstacle `i`, through its edge index
    /// when it has one.
    fn ray_cast_one(
        &self,
        i: usize,
        o: &Vector3,
        d: &Vector3,
        max_m: Real,
        cost: &mut u64,
    ) -> Option<Real> {
        match (&self.items[i], &self.edges[i]) {
            (
                Obstacle::Prism {
                    footprint,
                    top_down_m,
                    bottom_down_m,
                },
                Some(ix),
            ) => {
                let (mut t0, mut t1) = (0.0, max_m);
                if max_m.is_nan() || max_m < 0.0 {
                    return None;
                }
                if !slab(o.z, d.z, *top_down_m, *bottom_down_m, &mut t0, &mut t1) {
                    return None;
                }
                ix.entry(footprint.vertices_ne_m(), o, d, (t0, t1), cost)
            }
            (obstacle, _) => {
                *cost += match obstacle {
                    // The containment test and the edge test, each over
                    // every vertex.
                    Obstacle::Prism { footprint, .. } => 2 * footprint.vertices_ne_m().len() as u64,
                    _ => 1,
                };
                obstacle.ray_cast(o, d, max_m)
            }
        }
    }

    /// The most shape tests one ray of `max_range_m` can cost (bounding
    /// boxes, footprint edges and cells visited, counted alike): the cells
    /// it crosses times the obstacles a cell holds, each at the price of
    /// its own worst cell walk. A bound, not an average.
    pub fn worst_ray_cost(&self, max_range_m: Real) -> u64 {
        let per_obstacle = |i: usize| -> u64 {
            match &self.edges[i] {
                Some(ix) => {
                    let g = &ix.cells;
                    let cells = (max_range_m / g.cell_m).ceil().max(0.0) as u64 * 2 + 2;
                    let cells = cells.min((g.nx + g.ny + 2) as u64);
                    let edges =
                        g.offsets.last().copied().unwrap_or(0) as u64 + g.large.len() as u64;
                    // The containment test walks one column; the edge walk
                    // visits the cells along the ray. Never more than
                    // every registered edge twice.
                    let walk = (cells + g.nx as u64) * ix.worst_cell() as u64 + cells;
                    walk.min(2 * edges + cells)
                }
                None => match &self.items[i] {
                    Obstacle::Prism { footprint, .. } => footprint.vertices_ne_m().len() as u64,
                    _ => 1,
                },
            }
        };
        let large: u64 = self
            .grid
            .large
            .iter()
            .map(|&i| per_obstacle(i as usize))
            .sum();
        let g = &self.grid;
        if g.nx == 0 {
            return large;
        }
        let cells =
            ((max_range_m / g.cell_m).ceil().max(0.0) as u64 * 2 + 2).min((g.nx + g.ny + 2) as u64);
        let worst_cell = (0..g.nx * g.ny)
            .map(|c| {
                g.members[g.offsets[c] as usize..g.offsets[c + 1] as usize]
                    .iter()
                    .map(|&i| per_obstacle(i as usize))
                    .sum::<u64>()
            })
            .max()
            .unwrap_or(0);
        large + cells * (worst_cell + 1)
    }

    /// Distance (metres) along the ray `origin_ned_m + t · dir_ned_unit`
    /// (`dir_ned_unit` a unit vector) to the first obstacle surface within
    /// `max_range_m`; 0 when the origin is inside an obstacle. Exact for
    /// every shape. The grid cells along the ray are visited in order and
    /// the walk stops at the first cell that holds a hit nearer than its
    /// far side.
    pub fn ray_cast(
        &self,
        origin_ned_m: &Vector3,
        dir_ned_unit: &Vector3,
        max_range_m: Real,
    ) -> Option<Real> {
        self.ray_cast_counted(origin_ned_m, dir_ned_unit, max_range_m, &mut 0)
    }

    /// [`Obstacles::ray_cast`], adding the shape tests it made (bounding
    /// boxes, footprint edges and cells visited, counted alike) to `cost`:
    /// what a tick's [`RAY_BUDGET_PER_TICK`] is spent on.
    pub fn ray_cast_counted(
        &self,
        origin_ned_m: &Vector3,
        dir_ned_unit: &Vector3,
        max_range_m: Real,
        cost: &mut u64,
    ) -> Option<Real> {
        if max_range_m.is_nan() || max_range_m < 0.0 || self.items.is_empty() {
            return None;
        }
        let (o, d) = (origin_ned_m, dir_ned_unit);
        let mut best = max_range_m;
        let mut found = false;
        let mut spent = 0u64;
        let mut test = |i: u32, best: &mut Real, spent: &mut u64| {
            let i = i as usize;
            *spent += 1;
            // The box test is a filter: a hair of slack keeps ties exact.
            if self.boxes[i]
                .ray_entry(o, d, *best * (1.0 + 1e-9) + 1e-9)
                .is_some()
                && let Some(t) = self.ray_cast_one(i, o, d, *best, spent)
            {
                *best = t;
                found = true;
            }
        };
        for &i in &self.grid.large {
            test(i, &mut best, &mut spent);
        }
        let g = &self.grid;
        if g.nx > 0 {
            let (mut t0, mut t1) = (0.0, best);
            let ends =
                |k: usize, n: usize| (g.origin_ne_m[k], g.origin_ne_m[k] + g.cell_m * n as Real);
            let (n_lo, n_hi) = ends(0, g.nx);
            let (e_lo, e_hi) = ends(1, g.ny);
            if slab(o.x, d.x, n_lo, n_hi, &mut t0, &mut t1)
                && slab(o.y, d.y, e_lo, e_hi, &mut t0, &mut t1)
            {
                let start = |k: usize, n: usize| {
                    let p = o[k] + t0 * d[k];
                    (((p - g.origin_ne_m[k]) / g.cell_m).floor() as i64).clamp(0, n as i64 - 1)
                };
                let (mut ix, mut iy) = (start(0, g.nx), start(1, g.ny));
                let axis = |k: usize, i: i64| {
                    let dk = d[k];
                    if dk > 0.0 {
                        let edge = g.origin_ne_m[k] + (i + 1) as Real * g.cell_m;
                        ((edge - o[k]) / dk, g.cell_m / dk, 1)
                    } else if dk < 0.0 {
                        let edge = g.origin_ne_m[k] + i as Real * g.cell_m;
                        ((edge - o[k]) / dk, -g.cell_m / dk, -1)
                    } else {
                        (Real::INFINITY, Real::INFINITY, 0)
                    }
                };
                let (mut tx, dtx, sx) = axis(0, ix);
                let (mut ty, dty, sy) = axis(1, iy);
                for _ in 0..g.nx + g.ny + 2 {
                    for &i in g.cell(ix as usize, iy as usize) {
                        test(i, &mut best, &mut spent);
                    }
                    spent += 1;
                    let exit = tx.min(ty);
                    if best <= exit || exit > t1 {
                        break;
                    }
                    if tx < ty {
                        ix += sx;
                        tx += dtx;
                    } else {
                        iy += sy;
                        ty += dty;
                    }
                    if ix < 0 || iy < 0 || ix >= g.nx as i64 || iy >= g.ny as i64 {
                        break;
                    }
                }
            }
        }
        *cost += spent;
        found.then_some(best)
    }

    /// Distance (metres) from `p_ned_m` to the nearest obstacle, 0 inside
    /// one, infinite when there are none. Linear in the number of
    /// obstacles (bounding boxes prune the exact tests).
    pub fn distance(&self, p_ned_m: &Vector3) -> Real {
        let mut best = Real::INFINITY;
        for (o, b) in self.items.iter().zip(&self.boxes) {
            if b.distance_m(p_ned_m) < best {
                best = best.min(o.distance_m(p_ned_m));
            }
        }
        best
    }
}

/// Inclusive cell ranges along north and east.
type CellRange = ((usize, usize), (usize, usize));

fn build_grid(boxes: &[Aabb]) -> Grid {
    build_grid_capped(boxes, MAX_CELLS_PER_OBSTACLE)
}

/// [`build_grid`] with at most `max_cells` cells per box (larger boxes go
/// to [`Grid::large`]).
fn build_grid_capped(boxes: &[Aabb], max_cells: i64) -> Grid {
    if boxes.is_empty() {
        return Grid::default();
    }
    let mut lo = [Real::INFINITY; 2];
    let mut hi = [Real::NEG_INFINITY; 2];
    for b in boxes {
        for k in 0..2 {
            lo[k] = lo[k].min(b.min_ned_m[k]);
            hi[k] = hi[k].max(b.max_ned_m[k]);
        }
    }
    let (w, h) = ((hi[0] - lo[0]).max(1.0), (hi[1] - lo[1]).max(1.0));
    let cell_m = (w * h / boxes.len() as Real)
        .sqrt()
        .max(1.0)
        .max(w / MAX_GRID_SIDE)
        .max(h / MAX_GRID_SIDE);
    // A margin of a cell on each side keeps rounding at the edges inside.
    let origin_ne_m = [lo[0] - cell_m, lo[1] - cell_m];
    let nx = (w / cell_m).ceil() as usize + 3;
    let ny = (h / cell_m).ceil() as usize + 3;
    let mut grid = Grid {
        origin_ne_m,
        cell_m,
        nx,
        ny,
        offsets: vec![0; nx * ny + 1],
        members: Vec::new(),
        large: Vec::new(),
    };
    // Cells of each box, widened by a hair so that a surface point on a
    // cell border is found from both sides.
    let eps = 1e-9 * cell_m;
    let ranges: Vec<Option<CellRange>> = boxes
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let rx = grid.range(b.min_ned_m.x - eps, b.max_ned_m.x + eps, 0)?;
            let ry = grid.range(b.min_ned_m.y - eps, b.max_ned_m.y + eps, 1)?;
            let cells = (rx.1 - rx.0 + 1) as i64 * (ry.1 - ry.0 + 1) as i64;
            if cells > max_cells {
                grid.large.push(i as u32);
                None
            } else {
                Some((rx, ry))
            }
        })
        .collect();
    for ((x0, x1), (y0, y1)) in ranges.iter().flatten() {
        for ix in *x0..=*x1 {
            for iy in *y0..=*y1 {
                grid.offsets[ix * ny + iy + 1] += 1;
            }
        }
    }
    for c in 0..nx * ny {
        grid.offsets[c + 1] += grid.offsets[c];
    }
    grid.members = vec![0; grid.offsets[nx * ny] as usize];
    let mut fill = grid.offsets.clone();
    for (i, r) in ranges.iter().enumerate() {
        if let Some(((x0, x1), (y0, y1))) = r {
            for ix in *x0..=*x1 {
                for iy in *y0..=*y1 {
                    let c = ix * ny + iy;
                    grid.members[fill[c] as usize] = i as u32;
                    fill[c] += 1;
                }
            }
        }
    }
    grid
}

/// A height property: a number, or a string holding one (an optional
/// trailing `m` is allowed).
fn number_property(v: &serde_json::Value) -> Option<Real> {
    match v {
        serde_json::Value::Number(n) => n.as_f64(),
        serde_json::Value::String(s) => {
            let s = s.trim();
            s.strip_suffix('m').unwrap_or(s).trim().parse().ok()
        }
        _ => None,
    }
}

/// Building prisms from a GeoJSON FeatureCollection of Polygon and
/// MultiPolygon features (coordinates longitude, latitude in degrees;
/// only each polygon's outer ring is used, holes are filled). Each feature
/// needs a `height` property (metres above its base; a number or a numeric
/// string), or else `building:levels` (× [`LEVEL_HEIGHT_M`]); an optional
/// `min_height` (metres, default 0) raises its floor. `ground_down_m` is
/// the down-coordinate of the ground the buildings stand on (0 for flat
/// ground at home). Footprints are placed in `frame`.
///
/// # Errors
/// [`ObstacleError::Json`], [`ObstacleError::NotFeatureCollection`],
/// [`ObstacleError::Feature`] (naming the feature and what is wrong),
/// [`ObstacleError::TooMany`] beyond [`MAX_GEOJSON_FEATURES`] features or
/// [`MAX_GEOJSON_VERTICES`] vertices.
pub fn from_geojson(
    text: &str,
    frame: &LocalFrame,
    ground_down_m: Real,
) -> Result<Vec<Obstacle>, ObstacleError> {
    use serde_json::Value;
    let root: Value = serde_json::from_str(text).map_err(|e| ObstacleError::Json(e.to_string()))?;
    if root.get("type").and_then(Value::as_str) != Some("FeatureCollection") {
        return Err(ObstacleError::NotFeatureCollection);
    }
    let features = root
        .get("features")
        .and_then(Value::as_array)
        .ok_or(ObstacleError::NotFeatureCollection)?;
    if features.len() > MAX_GEOJSON_FEATURES {
        return Err(ObstacleError::TooMany {
            what: "GeoJSON features",
            found: features.len(),
            max: MAX_GEOJSON_FEATURES,
        });
    }
    if !ground_down_m.is_finite() {
        return Err(ObstacleError::Shape {
            index: 0,
            source: GeometryError::BadValue {
                what: "ground (down, m)",
                value: ground_down_m,
                expected: "a finite number",
            },
        });
    }
    let mut out = Vec::new();
    let mut vertices = 0usize;
    for (index, f) in features.iter().enumerate() {
        let bad = |reason: String| ObstacleError::Feature { index, reason };
        let props = f.get("properties").unwrap_or(&Value::Null);
        let height = match props.get("height") {
            Some(v) => number_property(v)
                .ok_or_else(|| bad(format!("`height` {v} is not a number of metres")))?,
            None => match props.get("building:levels") {
                Some(v) => {
                    number_property(v)
                        .ok_or_else(|| bad(format!("`building:levels` {v} is not a number")))?
                        * LEVEL_HEIGHT_M
                }
                None => {
                    return Err(bad(
                        "no `height` (or `building:levels`) property".to_string()
                    ));
                }
            },
        };
        let min_height = match props.get("min_height") {
            Some(v) => number_property(v)
                .ok_or_else(|| bad(format!("`min_height` {v} is not a number of metres")))?,
            None => 0.0,
        };
        if !(height.is_finite()
            && height <= MAX_BUILDING_HEIGHT_M
            && min_height >= 0.0
            && height > min_height)
        {
            return Err(bad(format!(
                "height {height} m over min_height {min_height} m: expected 0 ≤ min_height < height ≤ {MAX_BUILDING_HEIGHT_M}"
            )));
        }
        let geometry = f.get("geometry").unwrap_or(&Value::Null);
        let coords = geometry.get("coordinates");
        let polygons: Vec<&Value> = match (geometry.get("type").and_then(Value::as_str), coords) {
            (Some("Polygon"), Some(c)) => vec![c],
            (Some("MultiPolygon"), Some(Value::Array(ps))) => ps.iter().collect(),
            (t, _) => {
                return Err(bad(format!(
                    "geometry {} is not a Polygon or MultiPolygon with coordinates",
                    t.unwrap_or("(none)")
                )));
            }
        };
        for p in polygons {
            let ring = p
                .as_array()
                .and_then(|rings| rings.first())
                .and_then(Value::as_array)
                .ok_or_else(|| bad("a polygon without an outer ring".to_string()))?;
            vertices += ring.len();
            if vertices > MAX_GEOJSON_VERTICES {
                return Err(ObstacleError::TooMany {
                    what: "GeoJSON vertices",
                    found: vertices,
                    max: MAX_GEOJSON_VERTICES,
                });
            }
            let lat_lon = ring
                .iter()
                .map(|pos| match pos.as_array().map(Vec::as_slice) {
                    Some([lon, lat, ..]) => match (lon.as_f64(), lat.as_f64()) {
                        (Some(lon), Some(lat)) => Ok([lat, lon]),
                        _ => Err(bad(format!("position {pos} is not [longitude, latitude]"))),
                    },
                    _ => Err(bad(format!("position {pos} is not [longitude, latitude]"))),
                })
                .collect::<Result<Vec<_>, _>>()?;
            let footprint =
                Polygon::from_lat_lon(&lat_lon, frame).map_err(|e| bad(e.to_string()))?;
            out.push(Obstacle::Prism {
                footprint,
                top_down_m: ground_down_m - height,
                bottom_down_m: ground_down_m - min_height,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::geodesy::GeoPoint;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn one(o: Obstacle) -> Obstacles {
        Obstacles::new(vec![o]).expect("obstacle")
    }

    fn unit_box(yaw_rad: Real) -> Obstacle {
        Obstacle::Box {
            center_ned_m: Vector3::zeros(),
            half_size_m: Vector3::new(1.0, 1.0, 1.0),
            yaw_rad,
        }
    }

    #[test]
    fn obstacles_ray_to_a_box_face_is_exact() {
        let o = one(Obstacle::Box {
            center_ned_m: Vector3::new(10.0, 0.0, -5.0),
            half_size_m: Vector3::new(1.0, 2.0, 3.0),
            yaw_rad: 0.0,
        });
        let north = Vector3::new(1.0, 0.0, 0.0);
        let t = o
            .ray_cast(&Vector3::new(0.0, 0.0, -5.0), &north, 100.0)
            .expect("hit");
        assert!((t - 9.0).abs() < 1e-9, "{t}");
        // Slanted onto the same face: the 1 % rangefinder bound, and better.
        let d = Vector3::new(1.0, 0.1, -0.05).normalize();
        let t = o
            .ray_cast(&Vector3::new(0.0, 0.0, -5.0), &d, 100.0)
            .expect("hit");
        assert!((t - 9.0 / d.x).abs() < 1e-9);
        assert!(
            o.ray_cast(&Vector3::new(0.0, 0.0, -5.0), &north, 8.9)
                .is_none()
        );
        assert!(
            o.ray_cast(&Vector3::new(0.0, 0.0, -9.0), &north, 100.0)
                .is_none()
        );
        assert_eq!(
            o.ray_cast(&Vector3::new(10.0, 0.0, -5.0), &north, 100.0),
            Some(0.0)
        );
        assert!(
            o.ray_cast(&Vector3::new(20.0, 0.0, -5.0), &north, 100.0)
                .is_none()
        );
    }

    #[test]
    fn obstacles_ray_to_a_yawed_box() {
        let yaw = 30.0_f64.to_radians();
        let c = Vector3::new(40.0, -20.0, -3.0);
        let o = one(Obstacle::Box {
            center_ned_m: c,
            half_size_m: Vector3::new(4.0, 1.0, 3.0),
            yaw_rad: yaw,
        });
        let fwd = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
        let right = Vector3::new(-yaw.sin(), yaw.cos(), 0.0);
        let t = o
            .ray_cast(&(c - 20.0 * fwd), &fwd, 100.0)
            .expect("front face");
        assert!((t - 16.0).abs() < 1e-9, "{t}");
        let t = o
            .ray_cast(&(c + 10.0 * right + 3.5 * fwd), &-right, 100.0)
            .expect("side face");
        assert!((t - 9.0).abs() < 1e-9, "{t}");
        // The unit box turned 45°: its corner points north, at √2.
        let o = one(unit_box(std::f64::consts::FRAC_PI_4));
        let t = o
            .ray_cast(
                &Vector3::new(-10.0, 0.0, 0.0),
                &Vector3::new(1.0, 0.0, 0.0),
                100.0,
            )
            .expect("corner");
        assert!((t - (10.0 - 2.0_f64.sqrt())).abs() < 1e-9, "{t}");
    }

    #[test]
    fn obstacles_ray_to_cylinder_sphere_and_prism() {
        let cyl = one(Obstacle::Cylinder {
            center_ne_m: [0.0, 20.0],
            radius_m: 2.0,
            top_down_m: -10.0,
            bottom_down_m: 0.0,
        });
        let east = Vector3::new(0.0, 1.0, 0.0);
        let down = Vector3::new(0.0, 0.0, 1.0);
        let t = cyl
            .ray_cast(&Vector3::new(0.0, 0.0, -5.0), &east, 100.0)
            .expect("side");
        assert!((t - 18.0).abs() < 1e-9, "{t}");
        let t = cyl
            .ray_cast(&Vector3::new(1.0, 0.0, -5.0), &east, 100.0)
            .expect("off axis");
        assert!((t - (20.0 - 3.0_f64.sqrt())).abs() < 1e-9, "{t}");
        let t = cyl
            .ray_cast(&Vector3::new(0.0, 20.0, -30.0), &down, 100.0)
            .expect("top");
        assert!((t - 20.0).abs() < 1e-9);
        assert!(
            cyl.ray_cast(&Vector3::new(0.0, 0.0, -11.0), &east, 100.0)
                .is_none()
        );
        let d = Vector3::new(0.0, 1.0, 1.0).normalize();
        let t = cyl
            .ray_cast(&Vector3::new(0.0, 0.0, -30.0), &d, 100.0)
            .expect("top, slanted");
        assert!((t - 20.0 * 2.0_f64.sqrt()).abs() < 1e-9, "{t}");

        let sph = one(Obstacle::Sphere {
            center_ned_m: Vector3::new(0.0, 0.0, -50.0),
            radius_m: 5.0,
        });
        let t = sph
            .ray_cast(&Vector3::zeros(), &-down, 100.0)
            .expect("sphere");
        assert!((t - 45.0).abs() < 1e-9);
        let d = Vector3::new(3.0, 0.0, -50.0).normalize();
        let t = sph.ray_cast(&Vector3::zeros(), &d, 100.0).expect("slanted");
        let p = d * t;
        assert!(((p - Vector3::new(0.0, 0.0, -50.0)).norm() - 5.0).abs() < 1e-9);
        assert!(
            sph.ray_cast(&Vector3::new(6.0, 0.0, 0.0), &-down, 100.0)
                .is_none()
        );

        // The U footprint (notch north 5…10, east 3…7), 20 m tall.
        let u = Polygon::new(vec![
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 3.0],
            [5.0, 3.0],
            [5.0, 7.0],
            [10.0, 7.0],
            [10.0, 10.0],
            [0.0, 10.0],
        ])
        .expect("u");
        let prism = one(Obstacle::Prism {
            footprint: u,
            top_down_m: -20.0,
            bottom_down_m: 0.0,
        });
        let south = Vector3::new(-1.0, 0.0, 0.0);
        let t = prism
            .ray_cast(&Vector3::new(20.0, 5.0, -5.0), &south, 100.0)
            .expect("notch");
        assert!((t - 15.0).abs() < 1e-9, "{t}");
        let t = prism
            .ray_cast(&Vector3::new(20.0, 1.0, -5.0), &south, 100.0)
            .expect("arm");
        assert!((t - 10.0).abs() < 1e-9, "{t}");
        let t = prism
            .ray_cast(&Vector3::new(2.0, 5.0, -50.0), &down, 100.0)
            .expect("roof");
        assert!((t - 30.0).abs() < 1e-9);
        assert!(
            prism
                .ray_cast(&Vector3::new(8.0, 5.0, -50.0), &down, 100.0)
                .is_none()
        );
        assert!(
            prism
                .ray_cast(&Vector3::new(20.0, 5.0, -25.0), &south, 100.0)
                .is_none()
        );
        assert_eq!(
            prism.ray_cast(&Vector3::new(2.0, 2.0, -1.0), &east, 100.0),
            Some(0.0)
        );
    }

    #[test]
    fn obstacles_sphere_overlaps_at_the_corners() {
        for yaw in [0.0, 0.7] {
            let o = one(unit_box(yaw));
            let (s, c) = Real::sin_cos(yaw);
            // The corner (1, 1, 1) in the box's axes.
            let corner = Vector3::new(c - s, s + c, 1.0);
            let out = corner + 0.5 * corner.normalize();
            assert_eq!(o.hit_sphere(&out, 0.51), Some(0), "yaw {yaw}");
            assert_eq!(o.hit_sphere(&out, 0.49), None, "yaw {yaw}");
            assert!((o.distance(&out) - 0.5).abs() < 1e-9);
        }
        let cyl = one(Obstacle::Cylinder {
            center_ne_m: [0.0, 0.0],
            radius_m: 2.0,
            top_down_m: -10.0,
            bottom_down_m: 0.0,
        });
        // Off the top rim, diagonally: 0.3 out and 0.4 up is 0.5 away.
        let p = Vector3::new(2.3, 0.0, -10.4);
        assert_eq!(cyl.hit_sphere(&p, 0.51), Some(0));
        assert_eq!(cyl.hit_sphere(&p, 0.49), None);
        let u = Obstacle::Prism {
            footprint: Polygon::new(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
                .expect("square"),
            top_down_m: -20.0,
            bottom_down_m: 0.0,
        };
        let prism = one(u);
        let p = Vector3::new(-0.3, -0.4, -20.0);
        assert_eq!(prism.hit_sphere(&p, 0.51), Some(0));
        assert_eq!(prism.hit_sphere(&p, 0.49), None);
        assert_eq!(
            prism.hit_sphere(&Vector3::new(5.0, 5.0, -5.0), 0.0),
            Some(0)
        );
        // The first obstacle listed is the one reported.
        let two = Obstacles::new(vec![unit_box(0.0), unit_box(0.3)]).expect("two");
        assert_eq!(two.hit_sphere(&Vector3::zeros(), 0.1), Some(0));
        assert_eq!(
            Obstacles::default().hit_sphere(&Vector3::zeros(), 1.0),
            None
        );
        assert_eq!(
            Obstacles::default().distance(&Vector3::zeros()),
            Real::INFINITY
        );
    }

    #[test]
    fn obstacles_grid_matches_brute_force_over_thousands() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut items = Vec::new();
        for i in 0..3000 {
            let n = rng.random_range(-2000.0..2000.0);
            let e = rng.random_range(-2000.0..2000.0);
            let s = rng.random_range(2.0..30.0);
            items.push(match i % 4 {
                0 => Obstacle::Box {
                    center_ned_m: Vector3::new(n, e, -s),
                    half_size_m: Vector3::new(s, 0.5 * s, s),
                    yaw_rad: rng.random_range(-3.0..3.0),
                },
                1 => Obstacle::Cylinder {
                    center_ne_m: [n, e],
                    radius_m: 0.5 * s,
                    top_down_m: -3.0 * s,
                    bottom_down_m: 0.0,
                },
                2 => Obstacle::Sphere {
                    center_ned_m: Vector3::new(n, e, -2.0 * s),
                    radius_m: s,
                },
                _ => Obstacle::Prism {
                    footprint: Polygon::new(vec![[n, e], [n + s, e], [n + 0.5 * s, e + s]])
                        .expect("triangle"),
                    top_down_m: -2.0 * s,
                    bottom_down_m: 0.0,
                },
            });
        }
        // One huge obstacle goes on the always-tested list.
        items.push(Obstacle::Sphere {
            center_ned_m: Vector3::new(0.0, 0.0, -5000.0),
            radius_m: 2500.0,
        });
        let obs = Obstacles::new(items.clone()).expect("obstacles");
        assert_eq!(obs.grid.large.len(), 1);
        let mut hits = 0;
        for _ in 0..3000 {
            let o = Vector3::new(
                rng.random_range(-2500.0..2500.0),
                rng.random_range(-2500.0..2500.0),
                rng.random_range(-80.0..0.0),
            );
            let d = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-0.3..0.3),
            )
            .normalize();
            let range = rng.random_range(10.0..3000.0);
            let want = items
                .iter()
                .filter_map(|it| it.ray_cast(&o, &d, range))
                .fold(None, |a: Option<Real>, t| Some(a.map_or(t, |a| a.min(t))));
            assert_eq!(obs.ray_cast(&o, &d, range), want, "{o} {d} {range}");
            hits += usize::from(want.is_some());
            let r = rng.random_range(0.0..40.0);
            let want = items.iter().position(|it| it.overlaps_sphere(&o, r));
            assert_eq!(obs.hit_sphere(&o, r), want);
        }
        assert!(hits > 300, "{hits} rays hit");
        // Vertical rays and a far-away origin.
        let down = Vector3::new(0.0, 0.0, 1.0);
        let o = Vector3::new(items_first_north(&items), 0.0, -100.0);
        let want = items
            .iter()
            .filter_map(|it| it.ray_cast(&o, &down, 1e9))
            .reduce(Real::min);
        assert_eq!(obs.ray_cast(&o, &down, Real::INFINITY), want);
        // Huge values: no panic, the same answer as the plain scan.
        for (c, r) in [
            (Vector3::new(1e300, -1e300, 0.0), 1e300),
            (Vector3::new(0.0, 0.0, 0.0), 1e300),
            (Vector3::new(Real::MAX, 0.0, 0.0), Real::INFINITY),
        ] {
            let want = items.iter().position(|it| it.overlaps_sphere(&c, r));
            assert_eq!(obs.hit_sphere(&c, r), want);
        }
        assert!(
            obs.ray_cast(
                &Vector3::new(1e7, 0.0, -10.0),
                &Vector3::new(1.0, 0.0, 0.0),
                1e9
            )
            .is_none()
        );
    }

    fn items_first_north(items: &[Obstacle]) -> Real {
        match &items[0] {
            Obstacle::Box { center_ned_m, .. } => center_ned_m.x,
            _ => 0.0,
        }
    }

    #[test]
    fn obstacles_refuse_bad_shapes() {
        assert!(matches!(
            Obstacles::new(vec![Obstacle::Sphere {
                center_ned_m: Vector3::zeros(),
                radius_m: -1.0
            }]),
            Err(ObstacleError::Shape { index: 0, .. })
        ));
        assert!(matches!(
            Obstacles::new(vec![
                unit_box(0.0),
                Obstacle::Cylinder {
                    center_ne_m: [0.0, 0.0],
                    radius_m: 1.0,
                    top_down_m: 0.0,
                    bottom_down_m: -10.0
                }
            ]),
            Err(ObstacleError::Shape { index: 1, .. })
        ));
    }

    #[test]
    fn obstacles_from_geojson_buildings() {
        let f = LocalFrame::new(GeoPoint {
            lat_deg: 47.0,
            lon_deg: 8.0,
            alt_msl_m: 400.0,
        });
        // About 7.6 m of east and 11.1 m of north per 0.0001°.
        let text = r#"{"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {"height": 12.5},
             "geometry": {"type": "Polygon", "coordinates":
               [[[8.0010, 47.0010], [8.0012, 47.0010], [8.0012, 47.0012], [8.0010, 47.0012], [8.0010, 47.0010]]]}},
            {"type": "Feature", "properties": {"height": "30 m", "min_height": 10},
             "geometry": {"type": "MultiPolygon", "coordinates": [
               [[[7.9990, 46.9990], [7.9992, 46.9990], [7.9992, 46.9992]]],
               [[[7.9980, 46.9980], [7.9982, 46.9980], [7.9982, 46.9982], [7.9980, 46.9982]]]]}},
            {"type": "Feature", "properties": {"building:levels": 4},
             "geometry": {"type": "Polygon", "coordinates":
               [[[8.002, 47.0], [8.0021, 47.0], [8.0021, 47.0001]]]}}
        ]}"#;
        let b = from_geojson(text, &f, 2.0).expect("buildings");
        assert_eq!(b.len(), 4);
        let Obstacle::Prism {
            footprint,
            top_down_m,
            bottom_down_m,
        } = &b[0]
        else {
            panic!("a prism");
        };
        assert_eq!((*top_down_m, *bottom_down_m), (2.0 - 12.5, 2.0));
        let (lo, hi) = footprint.bbox_ne_m();
        assert!(
            (lo[0] - 111.2).abs() < 1.0 && (hi[0] - 133.4).abs() < 1.0,
            "{lo:?} {hi:?}"
        );
        assert!(
            (lo[1] - 76.0).abs() < 1.0 && (hi[1] - 91.2).abs() < 1.0,
            "{lo:?} {hi:?}"
        );
        assert!(matches!(
            b[1],
            Obstacle::Prism {
                top_down_m: -28.0,
                bottom_down_m: -8.0,
                ..
            }
        ));
        assert!(matches!(
            b[3],
            Obstacle::Prism {
                top_down_m: -10.0,
                ..
            }
        ));
        let obs = Obstacles::new(b).expect("obstacles");
        let t = obs
            .ray_cast(
                &Vector3::new(0.0, 80.0, -5.0),
                &Vector3::new(1.0, 0.0, 0.0),
                500.0,
            )
            .expect("the first building's south wall");
        assert!((t - lo[0]).abs() < 0.2, "{t}");

        for (bad, what) in [
            ("[1, 2", "json"),
            (r#"{"type": "Feature"}"#, "collection"),
            (
                r#"{"type": "FeatureCollection", "features": [{"properties": {},
                   "geometry": {"type": "Polygon", "coordinates": [[[8,47],[8.1,47],[8.1,47.1]]]}}]}"#,
                "no height",
            ),
            (
                r#"{"type": "FeatureCollection", "features": [{"properties": {"height": 5},
                   "geometry": {"type": "Point", "coordinates": [8, 47]}}]}"#,
                "point",
            ),
            (
                r#"{"type": "FeatureCollection", "features": [{"properties": {"height": 5},
                   "geometry": {"type": "Polygon", "coordinates": [[[8,47],[8.1,47]]]}}]}"#,
                "two vertices",
            ),
            (
                r#"{"type": "FeatureCollection", "features": [{"properties": {"height": 5, "min_height": 6},
                   "geometry": {"type": "Polygon", "coordinates": [[[8,47],[8.1,47],[8.1,47.1]]]}}]}"#,
                "floor above roof",
            ),
        ] {
            let e = from_geojson(bad, &f, 0.0).expect_err(what);
            let ok = match what {
                "json" => matches!(e, ObstacleError::Json(_)),
                "collection" => e == ObstacleError::NotFeatureCollection,
                _ => matches!(e, ObstacleError::Feature { index: 0, .. }),
            };
            assert!(ok, "{what}: {e}");
        }
    }

    #[test]
    fn obstacles_edge_index_matches_every_edge_on_big_footprints() {
        let mut rng = ChaCha8Rng::seed_from_u64(28);
        // Star-shaped footprints of 500 to 5000 vertices (concave, with
        // long and short edges), plus one long thin one.
        let mut items = Vec::new();
        for b in 0..4 {
            let n = [500usize, 1200, 5000, 800][b];
            let c = [b as Real * 300.0 - 450.0, 40.0 * b as Real];
            let v: Vec<[Real; 2]> = (0..n)
                .map(|k| {
                    let a = k as Real / n as Real * std::f64::consts::TAU;
                    let r = if k % 2 == 0 {
                        100.0
                    } else {
                        rng.random_range(30.0..95.0)
                    };
                    [c[0] + r * a.cos(), c[1] + r * a.sin()]
                })
                .collect();
            items.push(Obstacle::Prism {
                footprint: Polygon::new(v).expect("star"),
                top_down_m: -30.0,
                bottom_down_m: 0.0,
            });
        }
        let obs = Obstacles::new(items.clone()).expect("obstacles");
        assert!(obs.edges.iter().all(Option::is_some));
        for _ in 0..4000 {
            let o = Vector3::new(
                rng.random_range(-700.0..500.0),
                rng.random_range(-200.0..300.0),
                rng.random_range(-40.0..1.0),
            );
            let a: Real = rng.random_range(0.0..std::f64::consts::TAU);
            let el: Real = rng.random_range(-0.3..0.3);
            let d = Vector3::new(a.cos() * el.cos(), a.sin() * el.cos(), el.sin());
            let max = rng.random_range(1.0..400.0);
            for (i, item) in items.iter().enumerate() {
                let brute = item.ray_cast(&o, &d, max);
                let fast = obs.ray_cast_one(i, &o, &d, max, &mut 0);
                match (brute, fast) {
                    (None, None) => {}
                    (Some(x), Some(y)) => assert!((x - y).abs() < 1e-6, "{x} vs {y}"),
                    other => panic!("obstacle {i} from {o:?} along {d:?}: {other:?}"),
                }
                let r = rng.random_range(0.1..5.0);
                assert_eq!(
                    item.overlaps_sphere(&o, r),
                    obs.overlaps_sphere(i, &o, r),
                    "sphere {o:?} r {r} on obstacle {i}"
                );
            }
        }
        // The bound for one ray of 40 m is finite and no worse than every
        // registered edge of every footprint a few times over.
        let worst = obs.worst_ray_cost(40.0);
        assert!(worst > 0 && worst < 200_000, "{worst}");
    }
}
