//! The edge index of a large footprint: a grid over its edges, so that a
//! ray or a contact test looks at the edges near it, not at all of them.

use super::grid::{Grid, build_grid_capped, walk_cells};
use super::shapes::{Aabb, cross};
use crate::math::{Real, Vector3};

/// Footprints with more vertices than this get an edge index: a ray or
/// a contact test then looks at the edges near it, not at all of them.
pub const EDGE_INDEX_MIN_VERTICES: usize = 32;
/// Most cells one footprint edge is registered in; longer edges are tested
/// by every query of that footprint (like [`Grid::large`]).
const MAX_CELLS_PER_EDGE: i64 = 256;

/// A uniform north/east grid over one footprint's edges (edge `k` runs
/// from vertex `k` to vertex `k + 1`, the last back to vertex 0).
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct EdgeIndex {
    pub(super) cells: Grid,
}

impl EdgeIndex {
    pub(super) fn new(v: &[[Real; 2]]) -> Self {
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
    pub(super) fn worst_cell(&self) -> usize {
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
    pub(super) fn contains(
        &self,
        v: &[[Real; 2]],
        north_m: Real,
        east_m: Real,
        cost: &mut u64,
    ) -> bool {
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
    pub(super) fn distance_within(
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
    pub(super) fn entry(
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
