//! Obstacles: boxes, vertical cylinders, spheres and prisms (building
//! footprints extruded between two heights), in the local NED frame.
//!
//! [`Obstacles`] holds them with their axis-aligned bounding boxes and a
//! uniform 2-D grid over north/east, so that a contact test
//! ([`Obstacles::hit_sphere`]) or a rangefinder ray ([`Obstacles::ray_cast`])
//! only looks at the obstacles near it: thousands of buildings cost a few
//! cells per query. Every test is exact for its shape (no tessellation).
//!
//! The shapes and their tests are in `shapes.rs`, the grid and the walk
//! of a ray through it in `grid.rs`, the edge index of large footprints
//! in `edges.rs`. Building footprints from files (GeoJSON) are read at the
//! edge (`crate::scenario::geojson`), which hands over plain prisms.

mod edges;
mod grid;
mod shapes;
#[cfg(test)]
mod tests;

pub use edges::EDGE_INDEX_MIN_VERTICES;
pub use shapes::{Aabb, Obstacle};

use crate::env::water::GeometryError;
use crate::math::{Real, Vector3};
use edges::EdgeIndex;
use grid::{Grid, build_grid};
use shapes::slab;

/// Most obstacles in one [`Obstacles`].
pub const MAX_OBSTACLES: usize = 200_000;

/// Why obstacles were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObstacleError {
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
        // The cells along the ray, nearest first, until a hit nearer than
        // the cell's far side (each visited cell counts one).
        grid::walk_cells(&self.grid, o, d, 0.0, best, |cell, exit| {
            for &i in cell {
                test(i, &mut best, &mut spent);
            }
            spent += 1;
            best <= exit
        });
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
