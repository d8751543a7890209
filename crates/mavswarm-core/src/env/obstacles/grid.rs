//! The uniform north/east grid over bounding boxes (compressed rows), its
//! construction and the walk of a ray through its cells.

use super::shapes::{Aabb, slab};
use crate::math::{Real, Vector3};

/// Most grid cells one obstacle is registered in; larger ones are tested
/// by every query.
const MAX_CELLS_PER_OBSTACLE: i64 = 1024;
/// Largest grid side, cells.
const MAX_GRID_SIDE: Real = 2048.0;

/// The north/east grid over the obstacles (compressed rows).
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct Grid {
    pub(super) origin_ne_m: [Real; 2],
    pub(super) cell_m: Real,
    pub(super) nx: usize,
    pub(super) ny: usize,
    /// `offsets[c] .. offsets[c + 1]` index `members` for cell `c = ix · ny + iy`.
    pub(super) offsets: Vec<u32>,
    pub(super) members: Vec<u32>,
    /// Obstacles too large for the grid, tested by every query.
    pub(super) large: Vec<u32>,
}

impl Grid {
    /// The clamped cell range `[lo, hi]` covering `[a, b]` along axis
    /// `k`, None when outside the grid.
    pub(super) fn range(&self, a: Real, b: Real, k: usize) -> Option<(usize, usize)> {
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

    /// The obstacles (or edges) cell `(ix, iy)` holds.
    pub(super) fn cell(&self, ix: usize, iy: usize) -> &[u32] {
        let c = ix * self.ny + iy;
        &self.members[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }
}

/// Inclusive cell ranges along north and east.
type CellRange = ((usize, usize), (usize, usize));

/// The grid over `boxes`, at most [`MAX_CELLS_PER_OBSTACLE`] cells per box.
pub(super) fn build_grid(boxes: &[Aabb]) -> Grid {
    build_grid_capped(boxes, MAX_CELLS_PER_OBSTACLE)
}

/// [`build_grid`] with at most `max_cells` cells per box (larger boxes go
/// to [`Grid::large`]).
pub(super) fn build_grid_capped(boxes: &[Aabb], max_cells: i64) -> Grid {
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

/// Visits the cells of `g` along the ray `o + t d` for `t` in `[t0, t1]`,
/// in order, with the `t` at which the ray leaves each, until `visit`
/// returns true (a hit nearer than that).
pub(super) fn walk_cells(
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
