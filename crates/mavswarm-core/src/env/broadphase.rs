//! Broad phase of vehicle–vehicle contact: a uniform-grid spatial hash that
//! finds every pair of overlapping spheres in near O(N).
//!
//! The cell edge is twice the largest radius, so two spheres that overlap
//! (`|pᵢ − pⱼ| < rᵢ + rⱼ ≤ 2 r_max`) lie in the same or in adjacent cells.
//! Spheres are bucketed by column (north, east cell) in a hash map, no
//! dense array over the world, so vehicles 1000 km apart cost nothing more
//! than vehicles 1 m apart; within a column they are sorted by down cell,
//! and each column is compared with itself and four neighbour columns
//! over a sliding window of ±1 down cell. Coordinates saturate on
//! conversion to integers, so huge or infinite positions merge into edge
//! cells instead of panicking; the exact test ([`spheres_overlap`]) still
//! decides every pair.
//!
//! The grid is not built every call. A build finds the candidate pairs of
//! spheres grown by a margin each (at least [`HALF_MARGIN_M`]); while no
//! sphere has moved more than that margin from where it was at the build,
//! and the radii are the same, every overlapping pair is among those candidates
//! (`|a₀ − b₀| ≤ |a − b| + 2h < rₐ + r_b + 2h`), so a call only applies the
//! exact test to them. The result is the same pairs as a fresh build, in
//! the same order; vehicles that hover or drive slowly rebuild the grid
//! every few dozen ticks instead of every tick.
//!
//! The margin adapts to how fast the spheres move: each build sets it from
//! how many calls the last grid lasted, aiming at [`CALLS_PER_BUILD`]
//! (within [`HALF_MARGIN_M`] and [`MAX_HALF_MARGIN_M`]), so that a fleet of
//! planes at 20 m/s does not rebuild every other call. The margin decides
//! only which pairs are candidates, never the result: every candidate
//! still takes the exact test.

use crate::math::{Real, Vector3};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Integer cell coordinates (north, east, down).
type Cell = (i64, i64, i64);

/// True when two spheres (centres NED, metres; radii, metres) overlap:
/// `|a − b| < ra + rb`. Touching spheres do not overlap. This is the exact
/// test [`BroadPhase::pairs`] applies to every candidate pair.
pub fn spheres_overlap(a_ned_m: &Vector3, ra_m: Real, b_ned_m: &Vector3, rb_m: Real) -> bool {
    let sum = ra_m + rb_m;
    sum > 0.0 && (a_ned_m - b_ned_m).norm_squared() < sum * sum
}

/// The reusable buffers of the sphere-pair search. Keep one and call
/// [`BroadPhase::pairs`] every tick: after the first calls it allocates
/// nothing.
#[derive(Debug, Default, Clone)]
pub struct BroadPhase {
    /// The cell of every sphere, by index.
    cells: Vec<Cell>,
    /// (down cell, index) of every sphere, grouped by column, each
    /// column's run sorted.
    entries: Vec<(i64, u32)>,
    /// Column (north, east cell) → (start, length) of its run in `entries`.
    columns: HashMap<(i64, i64), (u32, u32), BuildHasherDefault<CellHasher>>,
    /// The sphere centres at the last build of the grid.
    anchor_ned_m: Vec<Vector3>,
    /// The radii at the last build.
    anchor_radii_m: Vec<Real>,
    /// The pairs of the last build whose grown spheres overlap, ascending.
    candidates: Vec<(usize, usize)>,
    /// The margin of the last build, m (0 before the first: then
    /// [`HALF_MARGIN_M`]).
    half_margin_m: Real,
    /// Calls that kept the last build's grid.
    kept: u32,
}

/// How far a sphere may move from where it was when the grid was built
/// before the grid is built again, m (the spheres are grown by this much
/// for the candidate pairs).
pub const HALF_MARGIN_M: Real = 0.5;

/// The largest margin a fast fleet grows the spheres by, m (the cells grow
/// with it, and so do the candidates of a dense fleet).
pub const MAX_HALF_MARGIN_M: Real = 2.0;

/// How many calls a grid should last: the margin of a build is the last
/// one scaled by this over the calls the last grid lasted.
pub const CALLS_PER_BUILD: u32 = 8;

/// A multiply-rotate hasher for integer cell keys (the keys come from our
/// own arithmetic, not from a peer, so no keyed hash is needed).
#[derive(Debug, Default, Clone, Copy)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
}

/// Up to this many spheres, [`BroadPhase::pairs`] tests every pair (at
/// most 120 tests) instead of building its grid: the same pairs, cheaper
/// for the small fleets of batch runs.
const BRUTE_FORCE_MAX: usize = 16;

/// The 4 neighbour columns (north, east) of a column in one half-plane:
/// each unordered pair of adjacent columns is visited once.
const HALF_NEIGHBOURS: [(i64, i64); 4] = [(1, 0), (-1, 1), (0, 1), (1, 1)];

fn cell_of(p: &Vector3, inv_cell_m: Real) -> Cell {
    // `as` saturates (and maps NaN to 0): never a panic.
    (
        (p.x * inv_cell_m).floor() as i64,
        (p.y * inv_cell_m).floor() as i64,
        (p.z * inv_cell_m).floor() as i64,
    )
}

impl BroadPhase {
    /// An empty broad phase (no buffers allocated yet).
    pub fn new() -> Self {
        Self::default()
    }

    /// Every pair `(i, j)`, `i < j`, whose spheres overlap
    /// ([`spheres_overlap`]), written to `out` (cleared first) in ascending
    /// order. `positions_ned_m` are sphere centres (NED, metres), `radii_m`
    /// their radii (metres); when the slices differ in length the extra
    /// entries of the longer one are ignored. Spheres whose radii sum to
    /// zero or less never overlap. Deterministic: the result depends only
    /// on the input.
    pub fn pairs(
        &mut self,
        positions_ned_m: &[Vector3],
        radii_m: &[Real],
        out: &mut Vec<(usize, usize)>,
    ) {
        out.clear();
        let n = positions_ned_m
            .len()
            .min(radii_m.len())
            .min(u32::MAX as usize);
        if n < 2 {
            return;
        }
        if n <= BRUTE_FORCE_MAX {
            // A few spheres: every pair, in ascending order already (the
            // grid's buffers would cost more than the tests).
            for i in 0..n {
                for j in i + 1..n {
                    if spheres_overlap(
                        &positions_ned_m[i],
                        radii_m[i],
                        &positions_ned_m[j],
                        radii_m[j],
                    ) {
                        out.push((i, j));
                    }
                }
            }
            return;
        }
        let same_spheres = self.built_for_spheres(radii_m, n);
        if same_spheres && self.moved_within_margin(positions_ned_m, n) {
            self.kept = self.kept.saturating_add(1);
        } else {
            // The margin adapts to how far the spheres moved; a build for
            // a changed fleet (a vehicle added or removed, a radius
            // changed) keeps the margin it had.
            if same_spheres || self.half_margin_m <= 0.0 {
                self.half_margin_m = self.next_margin_m();
            }
            self.kept = 0;
            self.anchor_ned_m.clear();
            self.anchor_ned_m.extend_from_slice(&positions_ned_m[..n]);
            self.anchor_radii_m.clear();
            self.anchor_radii_m.extend_from_slice(&radii_m[..n]);
            let mut candidates = std::mem::take(&mut self.candidates);
            let margin = self.half_margin_m;
            self.grid_pairs(positions_ned_m, radii_m, n, margin, &mut candidates);
            self.candidates = candidates;
        }
        out.extend(self.candidates.iter().copied().filter(|&(a, b)| {
            spheres_overlap(
                &positions_ned_m[a],
                radii_m[a],
                &positions_ned_m[b],
                radii_m[b],
            )
        }));
    }

    /// The margin of the next build, m: the last one scaled so that a
    /// grid lasts about [`CALLS_PER_BUILD`] calls at the speed the last
    /// grid saw (it lasted `kept` calls), within [`HALF_MARGIN_M`] and
    /// [`MAX_HALF_MARGIN_M`]. A function of the calls before, so the same
    /// inputs give the same margins.
    fn next_margin_m(&self) -> Real {
        if self.half_margin_m <= 0.0 {
            return HALF_MARGIN_M;
        }
        let scale = Real::from(CALLS_PER_BUILD) / Real::from(self.kept.max(1));
        (self.half_margin_m * scale).clamp(HALF_MARGIN_M, MAX_HALF_MARGIN_M)
    }

    /// True when the last build was for `n` spheres of these radii.
    fn built_for_spheres(&self, radii_m: &[Real], n: usize) -> bool {
        self.anchor_ned_m.len() == n && self.anchor_radii_m[..] == radii_m[..n]
    }

    /// True when no centre is further than the build's margin from where
    /// it was at the build (a NaN never is); the build was for `n` spheres.
    fn moved_within_margin(&self, positions_ned_m: &[Vector3], n: usize) -> bool {
        let h2 = self.half_margin_m * self.half_margin_m;
        positions_ned_m[..n]
            .iter()
            .zip(&self.anchor_ned_m)
            .all(|(p, a)| (p - a).norm_squared() <= h2)
    }

    /// The grid search: every pair `(i, j)`, `i < j`, of the first `n`
    /// spheres whose spheres grown by `grow_m` overlap, into `out`
    /// (cleared first), ascending.
    fn grid_pairs(
        &mut self,
        positions_ned_m: &[Vector3],
        radii_m: &[Real],
        n: usize,
        grow_m: Real,
        out: &mut Vec<(usize, usize)>,
    ) {
        out.clear();
        self.cells.clear();
        self.entries.clear();
        self.columns.clear();
        let Some(inv_cell_m) = inv_cell_size(&radii_m[..n], grow_m) else {
            return;
        };
        self.cells
            .extend(positions_ned_m[..n].iter().map(|p| cell_of(p, inv_cell_m)));
        self.sort_into_columns(n);
        let test = |a: u32, b: u32, out: &mut Vec<(usize, usize)>| {
            let (a, b) = (a as usize, b as usize);
            if spheres_overlap(
                &positions_ned_m[a],
                radii_m[a] + grow_m,
                &positions_ned_m[b],
                radii_m[b] + grow_m,
            ) {
                out.push((a.min(b), a.max(b)));
            }
        };
        self.search_columns(&test, out);
        out.sort_unstable();
    }

    /// Sorts the `n` spheres' cells into columns, by a counting sort
    /// (count, place the runs, fill), each column's run sorted by down
    /// cell.
    #[inline]
    fn sort_into_columns(&mut self, n: usize) {
        for c in &self.cells {
            self.columns.entry((c.0, c.1)).or_insert((0, 0)).1 += 1;
        }
        let mut offset = 0u32;
        for v in self.columns.values_mut() {
            let len = v.1;
            *v = (offset, 0);
            offset += len;
        }
        self.entries.resize(n, (0, 0));
        for (i, c) in self.cells.iter().enumerate() {
            if let Some(v) = self.columns.get_mut(&(c.0, c.1)) {
                self.entries[(v.0 + v.1) as usize] = (c.2, i as u32);
                v.1 += 1;
            }
        }
        for &(s, len) in self.columns.values() {
            if len > 1 {
                self.entries[s as usize..(s + len) as usize].sort_unstable();
            }
        }
    }

    /// Every pair of spheres in the same or neighbouring cells (each pair
    /// of columns once), through `test`, into `out`.
    #[inline]
    fn search_columns(
        &self,
        test: &impl Fn(u32, u32, &mut Vec<(usize, usize)>),
        out: &mut Vec<(usize, usize)>,
    ) {
        for (&(x, y), &(s, len)) in &self.columns {
            let here = &self.entries[s as usize..(s + len) as usize];
            // Within the column: the same or the next down cell.
            for (k, &(za, a)) in here.iter().enumerate() {
                for &(zb, b) in &here[k + 1..] {
                    if zb > za.saturating_add(1) {
                        break;
                    }
                    test(a, b, out);
                }
            }
            for (dx, dy) in HALF_NEIGHBOURS {
                let (Some(nx), Some(ny)) = (x.checked_add(dx), y.checked_add(dy)) else {
                    continue;
                };
                let Some(&(s, len)) = self.columns.get(&(nx, ny)) else {
                    continue;
                };
                let there = &self.entries[s as usize..(s + len) as usize];
                // Both runs are sorted by down cell: a sliding window.
                let mut lo = 0;
                for &(za, a) in here {
                    while lo < there.len() && there[lo].0 < za.saturating_sub(1) {
                        lo += 1;
                    }
                    for &(zb, b) in &there[lo..] {
                        if zb > za.saturating_add(1) {
                            break;
                        }
                        test(a, b, out);
                    }
                }
            }
        }
    }
}

/// The inverse cell size of a grid for spheres of these radii grown by
/// `grow_m` (cells twice the largest, NaNs aside); `None` when no sphere
/// has a size. An infinite radius puts everything in one cell (0: exact,
/// O(N²)).
#[inline]
fn inv_cell_size(radii_m: &[Real], grow_m: Real) -> Option<Real> {
    let r_max = radii_m
        .iter()
        .copied()
        .filter(|r| !r.is_nan())
        .fold(0.0, Real::max)
        + grow_m;
    if r_max <= 0.0 {
        return None;
    }
    let cell_m = 2.0 * r_max;
    Some(if cell_m.is_finite() {
        1.0 / cell_m
    } else {
        0.0
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(p: &[Vector3], r: &[Real]) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                if spheres_overlap(&p[i], r[i], &p[j], r[j]) {
                    out.push((i, j));
                }
            }
        }
        out
    }

    #[test]
    fn broadphase_matches_brute_force_for_4000_vehicles() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut bp = BroadPhase::new();
        let mut out = Vec::new();
        for (field_m, r_max) in [(2000.0, 3.0), (300.0, 2.0), (50.0, 0.5)] {
            let p: Vec<Vector3> = (0..4000)
                .map(|_| {
                    Vector3::new(
                        rng.random_range(-field_m..field_m),
                        rng.random_range(-field_m..field_m),
                        rng.random_range(-50.0..0.0),
                    )
                })
                .collect();
            let r: Vec<Real> = (0..4000).map(|_| rng.random_range(0.1..r_max)).collect();
            bp.pairs(&p, &r, &mut out);
            let want = brute(&p, &r);
            assert!(!want.is_empty(), "the field should have contacts");
            assert_eq!(out, want, "field {field_m} m");
            // Reused buffers give the same answer.
            bp.pairs(&p, &r, &mut out);
            assert_eq!(out, want);
        }
    }

    #[test]
    fn few_and_many_spheres_give_the_brute_force_pairs() {
        // Both sides of BRUTE_FORCE_MAX: every pair, or the grid.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut bp = BroadPhase::new();
        let mut out = Vec::new();
        for n in 2..=3 * BRUTE_FORCE_MAX {
            let p: Vec<Vector3> = (0..n)
                .map(|_| {
                    Vector3::new(
                        rng.random_range(-6.0..6.0),
                        rng.random_range(-6.0..6.0),
                        rng.random_range(-3.0..0.0),
                    )
                })
                .collect();
            let r: Vec<Real> = (0..n).map(|_| rng.random_range(0.2..1.5)).collect();
            bp.pairs(&p, &r, &mut out);
            assert_eq!(out, brute(&p, &r), "{n} spheres");
        }
    }

    #[test]
    fn a_kept_grid_gives_the_brute_force_pairs_as_spheres_move() {
        // 200 spheres wander (steps of 0 to 0.3 m, now and then a jump of
        // 40 m, a radius change, a NaN), packed so that pairs come and go:
        // every call, the pairs of a fresh search.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut bp = BroadPhase::new();
        let mut out = Vec::new();
        let n = 200;
        let mut p: Vec<Vector3> = (0..n)
            .map(|_| {
                Vector3::new(
                    rng.random_range(0.0..40.0),
                    rng.random_range(0.0..40.0),
                    rng.random_range(-3.0..0.0),
                )
            })
            .collect();
        let mut r: Vec<Real> = (0..n).map(|_| rng.random_range(0.2..1.0)).collect();
        let mut reused = 0;
        for call in 0..400 {
            let before = bp.anchor_ned_m.clone();
            bp.pairs(&p, &r, &mut out);
            reused += usize::from(bp.anchor_ned_m == before);
            assert_eq!(out, brute(&p, &r), "call {call}");
            for q in &mut p {
                let step = rng.random_range(0.0..0.3);
                *q += Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    0.0,
                ) * step;
            }
            match call % 97 {
                13 => p[5].x += 40.0,
                41 => r[7] = 1.5,
                71 => p[9].y = Real::NAN,
                72 => p[9].y = 10.0,
                _ => {}
            }
        }
        assert!(reused > 100, "the grid was kept on {reused} calls of 400");
    }

    #[test]
    fn fast_spheres_grow_the_margin_and_keep_their_grid() {
        // 300 spheres 6 m apart, all moving 0.4 m a call (a plane at 20 m/s
        // checked at 50 Hz) in their own directions: with the fixed 0.5 m
        // margin every other call would rebuild; the margin grows so that a
        // grid lasts several calls, and every call gives the brute-force
        // pairs.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut bp = BroadPhase::new();
        let mut out = Vec::new();
        let n = 300;
        let mut p: Vec<Vector3> = (0..n)
            .map(|k| Vector3::new(6.0 * (k % 20) as Real, 6.0 * (k / 20) as Real, -10.0))
            .collect();
        let v: Vec<Vector3> = (0..n)
            .map(|_| {
                let a: Real = rng.random_range(0.0..std::f64::consts::TAU);
                Vector3::new(a.cos(), a.sin(), 0.0) * 0.4
            })
            .collect();
        let r = vec![2.5; n];
        let mut builds = 0;
        for call in 0..200 {
            let before = bp.anchor_ned_m.clone();
            bp.pairs(&p, &r, &mut out);
            builds += usize::from(bp.anchor_ned_m != before);
            assert_eq!(out, brute(&p, &r), "call {call}");
            for (q, v) in p.iter_mut().zip(&v) {
                *q += v;
            }
        }
        assert!(
            builds < 50,
            "{builds} builds in 200 calls (about 100 with a fixed 0.5 m margin)"
        );
        assert!(bp.half_margin_m > HALF_MARGIN_M && bp.half_margin_m <= MAX_HALF_MARGIN_M);
        // A vehicle added rebuilds the grid at once but keeps the margin
        // (it says nothing about the speed), and the pairs stay exact.
        let grown = bp.half_margin_m;
        p.push(Vector3::new(0.0, 0.0, -10.0));
        let r = vec![2.5; n + 1];
        bp.pairs(&p, &r, &mut out);
        assert_eq!(bp.anchor_ned_m.len(), n + 1);
        assert_eq!(bp.half_margin_m, grown);
        assert_eq!(out, brute(&p, &r));
    }

    #[test]
    fn broadphase_empty_and_single() {
        let mut bp = BroadPhase::new();
        let mut out = vec![(9, 9)];
        bp.pairs(&[], &[], &mut out);
        assert!(out.is_empty());
        bp.pairs(&[Vector3::zeros()], &[1.0], &mut out);
        assert!(out.is_empty());
        bp.pairs(&[Vector3::zeros(), Vector3::zeros()], &[0.0, 0.0], &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn broadphase_survives_far_and_huge_positions() {
        let mut bp = BroadPhase::new();
        let mut out = Vec::new();
        let p = [
            Vector3::new(1.0e6, -1.0e6, 0.0),
            Vector3::new(1.0e6 + 0.5, -1.0e6, 0.0),
            Vector3::new(-1.0e6, 1.0e6, 0.0),
            Vector3::new(1.0e300, -1.0e300, 1.0e300),
            Vector3::new(Real::MAX, Real::MAX, Real::MAX),
            Vector3::new(Real::INFINITY, 0.0, 0.0),
            Vector3::new(-1.0e6, 1.0e6, 0.9),
        ];
        let r = [0.5; 7];
        bp.pairs(&p, &r, &mut out);
        assert_eq!(out, brute(&p, &r));
        assert_eq!(out, [(0, 1), (2, 6)]);
        // The same spheres among more than BRUTE_FORCE_MAX: through the grid.
        let mut many = p.to_vec();
        many.extend((0..BRUTE_FORCE_MAX).map(|k| Vector3::new(100.0 * k as Real, 0.0, 0.0)));
        let r_many = vec![0.5; many.len()];
        bp.pairs(&many, &r_many, &mut out);
        assert_eq!(out, [(0, 1), (2, 6)]);
        // An infinite radius overlaps every finite neighbour.
        let r = [Real::INFINITY, 0.5, 0.5];
        bp.pairs(&p[..3], &r, &mut out);
        assert_eq!(out, brute(&p[..3], &r));
    }
}
