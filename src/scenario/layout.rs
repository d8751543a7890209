//! The default spawn layout, `[spawn] layout = "by_kind"`: each kind in its
//! own compact block, placed so that the first moves of the kinds do not
//! cross.
//!
//! ```text
//!        north ↑        runways north
//!   planes (lanes west,    multirotors (home,      boats (east,
//!   60 m deep, 15 m        east, rows south)       on the water)
//!   apart; NE corner at
//!   30 m west of home)     rovers (south of the
//!                          multirotors)
//! ```
//!
//! - **Multirotors** start at home: columns towards east `spacing_m`
//!   apart, rows towards south. Up to 10 make one line east (the layout
//!   of PX4 SITL's multi-vehicle scripts); more make a square grid.
//! - **Rovers** stand in the same kind of block south of the multirotors,
//!   a gap of `max(20 m, 4 · spacing_m)` away.
//! - **Boats** float in a block east of both, the same gap away; when the
//!   scenario has water areas, on the water (the nearest place where the
//!   whole block, 2 m round each boat, is water and clear of the other
//!   blocks).
//! - **Fixed wings** stand west of all of them, a gap of 10 m more away,
//!   in lanes 15 m apart (at least `spacing_m`) and rows 60 m apart (at
//!   least 4 · `spacing_m`), the block about as deep as it is wide. Each
//!   plane's runway (its heading, north by default) runs along its own
//!   lane, clear of every other kind and every other lane; the planes
//!   behind it in its lane are its only traffic.
//!
//! A kind that is absent takes no room: a fleet of one kind starts at home.
//! Vehicles with `positions_ned_m` keep them and are not counted.

use crate::math::Real;
use crate::params::VehicleKind;

/// Gap between blocks at the default spacing, m.
const MIN_GAP_M: Real = 20.0;
/// Extra gap west of the home blocks for the planes' wings and climb-out, m.
const PLANE_EXTRA_GAP_M: Real = 10.0;
/// Lateral spacing of the plane lanes, m (at least `spacing_m`).
const PLANE_LANE_M: Real = 15.0;
/// Spacing of the planes one behind another in a lane, m (at least
/// 4 · `spacing_m`).
const PLANE_ROW_M: Real = 60.0;
/// Water kept round each boat of a block placed on water, m.
const WATER_MARGIN_M: Real = 2.0;
/// A line of up to this many vehicles before a block becomes a grid.
const MAX_LINE: usize = 10;
/// The grid the boats' block is looked for on water, m (at least
/// `spacing_m`).
const WATER_STEP_M: Real = 10.0;
/// How far from home the boats' block is looked for on water, m.
const WATER_SEARCH_M: Real = 2000.0;

/// One kind's block: `n` cells in `cols` columns, the first at `origin`,
/// columns `col_step` east (negative: west), rows `row_step` south.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Block {
    n: usize,
    cols: usize,
    origin: (Real, Real),
    col_step_m: Real,
    row_step_m: Real,
}

impl Block {
    fn new(n: usize, cols: usize, col_step_m: Real, row_step_m: Real) -> Self {
        Self {
            n,
            cols: cols.max(1),
            origin: (0.0, 0.0),
            col_step_m,
            row_step_m,
        }
    }

    /// A block of `n` with square cells: a line up to [`MAX_LINE`], then
    /// about as many rows as columns.
    fn square(n: usize, spacing_m: Real) -> Self {
        let cols = ((n as Real).sqrt().ceil() as usize).max(n.min(MAX_LINE));
        Self::new(n, cols, spacing_m, spacing_m)
    }

    fn rows(&self) -> usize {
        self.n.div_ceil(self.cols)
    }

    /// Cell `k`: (north, east), m.
    fn cell(&self, k: usize) -> (Real, Real) {
        let (r, c) = ((k / self.cols) as Real, (k % self.cols) as Real);
        (
            self.origin.0 - r * self.row_step_m,
            self.origin.1 + c * self.col_step_m,
        )
    }

    /// Extent across the columns and down the rows, m (0 for one cell).
    fn width_m(&self) -> Real {
        (self.cols.min(self.n).max(1) - 1) as Real * self.col_step_m.abs()
    }

    fn depth_m(&self) -> Real {
        (self.rows().max(1) - 1) as Real * self.row_step_m
    }

    /// `[n_min, e_min, n_max, e_max]`, m.
    fn bbox(&self) -> [Real; 4] {
        let (n0, e0) = self.origin;
        let e1 = e0 + self.width_m() * self.col_step_m.signum();
        [n0 - self.depth_m(), e0.min(e1), n0, e0.max(e1)]
    }
}

fn overlaps(a: [Real; 4], b: [Real; 4], gap_m: Real) -> bool {
    a[0] - gap_m < b[2] && b[0] - gap_m < a[2] && a[1] - gap_m < b[3] && b[1] - gap_m < a[3]
}

/// The positions (north, east, m) of vehicles of `kinds` (in fleet order)
/// in the by-kind layout at `spacing_m`; `on_water(north, east)` says
/// where a boat floats (always true without water areas).
pub(super) fn by_kind(
    kinds: &[VehicleKind],
    spacing_m: Real,
    on_water: &dyn Fn(Real, Real) -> bool,
) -> Vec<(Real, Real)> {
    let count = |k: VehicleKind| kinds.iter().filter(|x| **x == k).count();
    let gap = MIN_GAP_M.max(4.0 * spacing_m);
    let multi = Block::square(count(VehicleKind::Multirotor), spacing_m);
    let mut rover = Block::square(count(VehicleKind::Rover), spacing_m);
    let mut boat = Block::square(count(VehicleKind::Boat), spacing_m);
    let n_planes = count(VehicleKind::FixedWing);
    let (lane, row) = (
        PLANE_LANE_M.max(spacing_m),
        PLANE_ROW_M.max(4.0 * spacing_m),
    );
    // About as deep as wide: cols · lane ≈ rows · row.
    let plane_cols =
        ((n_planes as Real * row / lane).sqrt().ceil() as usize).clamp(1, n_planes.max(1));
    let mut plane = Block::new(n_planes, plane_cols, -lane, row);

    // Multirotors at home, rovers south of them; the two make the home
    // column.
    if multi.n > 0 && rover.n > 0 {
        rover.origin = (-(multi.depth_m() + gap), 0.0);
    }
    let home_used = multi.n > 0 || rover.n > 0;
    let home_width = multi.width_m().max(rover.width_m());
    if n_planes > 0 && home_used {
        plane.origin = (0.0, -(gap + PLANE_EXTRA_GAP_M));
    }
    boat.origin = match (home_used, n_planes > 0) {
        (true, _) => (0.0, home_width + gap),
        (false, true) => (0.0, gap + PLANE_EXTRA_GAP_M),
        (false, false) => (0.0, 0.0),
    };
    if boat.n > 0 {
        boat.origin = boat_origin(&boat, &[multi, rover], &plane, gap, on_water);
    }

    let mut next = [0usize; 4];
    kinds
        .iter()
        .map(|k| {
            let (b, i) = match k {
                VehicleKind::Multirotor => (&multi, 0),
                VehicleKind::Rover => (&rover, 1),
                VehicleKind::Boat => (&boat, 2),
                VehicleKind::FixedWing => (&plane, 3),
            };
            let p = b.cell(next[i]);
            next[i] += 1;
            p
        })
        .collect()
}

/// Where the boats' block starts: its place east of the home blocks when
/// every boat there floats with [`WATER_MARGIN_M`] round it, else the
/// nearest such place within [`WATER_SEARCH_M`] of it that keeps the gap
/// to the other blocks and out of the planes' runways; else (no room on
/// the water) its place east of the home blocks.
fn boat_origin(
    boat: &Block,
    others: &[Block],
    plane: &Block,
    gap_m: Real,
    on_water: &dyn Fn(Real, Real) -> bool,
) -> (Real, Real) {
    let floats = |b: &Block| {
        (0..b.n).all(|k| {
            let (n, e) = b.cell(k);
            let m = WATER_MARGIN_M;
            [(0.0, 0.0), (m, 0.0), (-m, 0.0), (0.0, m), (0.0, -m)]
                .iter()
                .all(|(dn, de)| on_water(n + dn, e + de))
        })
    };
    let clear = |b: &Block| {
        let bb = b.bbox();
        // The planes' block and its runways: 1 km north of it.
        let mut runway = plane.bbox();
        runway[2] += 1000.0;
        others
            .iter()
            .filter(|o| o.n > 0)
            .all(|o| !overlaps(bb, o.bbox(), gap_m))
            && (plane.n == 0 || !overlaps(bb, runway, gap_m))
    };
    let first = boat.origin;
    if floats(boat) {
        return first;
    }
    // Candidates on a grid round the first place, nearest first.
    let step = WATER_STEP_M.max(boat.col_step_m.abs());
    let reach = (WATER_SEARCH_M / step) as i64;
    let mut rings = Vec::new();
    for i in -reach..=reach {
        for j in -reach..=reach {
            rings.push((i, j));
        }
    }
    rings.sort_by_key(|(i, j)| i * i + j * j);
    rings
        .into_iter()
        .map(|(i, j)| Block {
            origin: (first.0 + i as Real * step, first.1 + j as Real * step),
            ..*boat
        })
        .find(|b| on_water(b.origin.0, b.origin.1) && clear(b) && floats(b))
        .map_or(first, |b| b.origin)
}

#[cfg(test)]
mod tests {
    use super::*;
    use VehicleKind::{Boat, FixedWing, Multirotor, Rover};

    fn anywhere(_: Real, _: Real) -> bool {
        true
    }

    #[test]
    fn one_kind_starts_at_home_in_a_line_east() {
        let p = by_kind(&[Multirotor; 3], 5.0, &anywhere);
        assert_eq!(p, [(0.0, 0.0), (0.0, 5.0), (0.0, 10.0)]);
        assert_eq!(by_kind(&[Boat], 5.0, &anywhere), [(0.0, 0.0)]);
        assert_eq!(by_kind(&[FixedWing], 5.0, &anywhere), [(0.0, 0.0)]);
    }

    #[test]
    fn the_default_fleet_is_laid_out_by_kind() {
        let kinds = [Multirotor, Multirotor, Multirotor, FixedWing, Rover, Boat];
        let p = by_kind(&kinds, 5.0, &anywhere);
        assert_eq!(
            p,
            [
                (0.0, 0.0),
                (0.0, 5.0),
                (0.0, 10.0),
                (0.0, -30.0),
                (-20.0, 0.0),
                (0.0, 30.0)
            ]
        );
    }

    #[test]
    fn boats_move_onto_the_water() {
        // A lake 100 m south-east: the block east of home is dry land.
        let lake = |n: Real, e: Real| (n + 100.0).powi(2) + (e - 100.0).powi(2) < 30.0_f64.powi(2);
        let kinds = [Multirotor, Rover, Boat, Boat, Boat, Boat];
        let p = by_kind(&kinds, 5.0, &lake);
        for &(n, e) in &p[2..] {
            assert!(lake(n, e), "boat at ({n}, {e})");
        }
    }
}
