//! The ground: flat at one altitude, or a height map placed in the local
//! frame.
//!
//! A [`HeightGrid`] is a geographic grid of heights above mean sea level,
//! sampled at regular steps of latitude and longitude, rows north to south.
//! It is built from plain samples ([`HeightGrid::from_samples`]); the
//! file formats (ESRI ASCII grids, SRTM `.hgt` tiles) are read and parsed
//! at the edge (`crate::scenario::heightmap`).
//!
//! [`Terrain::placed`] places a grid in a [`LocalFrame`]: it precomputes a
//! coarse lattice that maps local north/east metres to fractional grid
//! coordinates (exact through the frame at its nodes, interpolated between
//! them, a few millimetres off at most), so that a query is two bilinear
//! interpolations and no trigonometry (about 70 ns). The mapping is taken
//! at the frame origin's altitude; grids are meant to lie within the world
//! bound around home ([`crate::env::bounds::HORIZONTAL_M`]) and not across
//! the antimeridian. Outside the grid a query gets the height at the
//! grid's edge (its coordinates are clamped).
//!
//! Sizes are bounded: at most [`MAX_GRID_SIDE`] × [`MAX_GRID_SIDE`] samples
//! (a 1" SRTM tile, 3601 × 3601, fits) and at least 2 × 2. Void samples
//! (ESRI `NODATA_value`, SRTM −32768) take the height of the nearest valid
//! sample (breadth-first over the grid) when the grid is built.

use crate::env::geodesy::{GeoPoint, LocalFrame};
use crate::math::{Real, Vector3};
use std::collections::VecDeque;

/// Largest number of samples along either side of a grid.
pub const MAX_GRID_SIDE: usize = 4000;
/// Lowest height a sample may hold, metres MSL (deeper than any ocean).
pub const MIN_HEIGHT_M: Real = -12_000.0;
/// Highest height a sample may hold, metres MSL (higher than any mountain).
pub const MAX_HEIGHT_M: Real = 10_000.0;
/// Nodes of the local → grid lattice along its longer side.
const LATTICE_NODES: Real = 256.0;

/// Why a height grid was refused: what is wrong and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TerrainError {
    /// The grid has too many or too few samples per side.
    #[error("grid of {ncols} × {nrows} samples: each side must be 2 … {max}")]
    Size {
        /// Columns (west to east).
        ncols: usize,
        /// Rows (north to south).
        nrows: usize,
        /// [`MAX_GRID_SIDE`].
        max: usize,
    },
    /// A sample is not a number within [`MIN_HEIGHT_M`] … [`MAX_HEIGHT_M`].
    #[error("line {line}: sample {token:?} is not a height of {MIN_HEIGHT_M} … {MAX_HEIGHT_M} m")]
    BadSample {
        /// 1-based line number.
        line: usize,
        /// The token as written.
        token: String,
    },
    /// The data ends before `nrows × ncols` samples.
    #[error("truncated grid: {found} of {expected} samples")]
    Truncated {
        /// `nrows × ncols`.
        expected: usize,
        /// Samples present.
        found: usize,
    },
    /// The grid's corners are not on the Earth (x/y must be degrees).
    #[error(
        "grid spans latitude {south_deg}° … {north_deg}°, longitude {west_deg}° … {east_deg}°: \
         outside −90 … 90° / −180 … 180° (x and y must be longitude and latitude in degrees)"
    )]
    OutsideEarth {
        /// Southernmost sample latitude, degrees.
        south_deg: Real,
        /// Northernmost sample latitude, degrees.
        north_deg: Real,
        /// Westernmost sample longitude, degrees.
        west_deg: Real,
        /// Easternmost sample longitude, degrees.
        east_deg: Real,
    },
    /// Every sample is void.
    #[error("the grid holds no valid sample (all NODATA)")]
    NoData,
}

/// A geographic grid of heights (metres MSL), not yet placed in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightGrid {
    ncols: usize,
    nrows: usize,
    /// Longitude of column 0's samples, degrees.
    west_lon_deg: Real,
    /// Latitude of row 0's samples (the northernmost), degrees.
    north_lat_deg: Real,
    /// Longitude step between columns, degrees.
    dlon_deg: Real,
    /// Latitude step between rows, degrees.
    dlat_deg: Real,
    /// Row-major, north to south, metres MSL.
    heights_m: Vec<f32>,
}

impl HeightGrid {
    /// A grid from its samples: `heights_m` row-major, rows north to south,
    /// `ncols` per row; NaN marks a void. `west_lon_deg` and
    /// `north_lat_deg` are the position of the first (north-west) sample,
    /// `dlon_deg`, `dlat_deg` the positive steps between samples.
    ///
    /// # Errors
    /// [`TerrainError::Size`], [`TerrainError::Truncated`] (wrong length),
    /// [`TerrainError::OutsideEarth`], [`TerrainError::BadSample`] (a height
    /// out of range; line 0), [`TerrainError::NoData`].
    pub fn from_samples(
        ncols: usize,
        nrows: usize,
        west_lon_deg: Real,
        north_lat_deg: Real,
        dlon_deg: Real,
        dlat_deg: Real,
        mut heights_m: Vec<f32>,
    ) -> Result<Self, TerrainError> {
        check_size(ncols, nrows)?;
        if heights_m.len() != ncols * nrows {
            return Err(TerrainError::Truncated {
                expected: ncols * nrows,
                found: heights_m.len(),
            });
        }
        let east = west_lon_deg + dlon_deg * (ncols - 1) as Real;
        let south = north_lat_deg - dlat_deg * (nrows - 1) as Real;
        let ok = |v: Real, lim: Real| v.is_finite() && v.abs() <= lim;
        if !(ok(west_lon_deg, 180.0)
            && ok(east, 180.0)
            && ok(north_lat_deg, 90.0)
            && ok(south, 90.0)
            && dlon_deg > 0.0
            && dlat_deg > 0.0)
        {
            return Err(TerrainError::OutsideEarth {
                south_deg: south,
                north_deg: north_lat_deg,
                west_deg: west_lon_deg,
                east_deg: east,
            });
        }
        if let Some(h) = heights_m
            .iter()
            .find(|h| !h.is_nan() && !(MIN_HEIGHT_M..=MAX_HEIGHT_M).contains(&Real::from(**h)))
        {
            return Err(TerrainError::BadSample {
                line: 0,
                token: h.to_string(),
            });
        }
        fill_voids(&mut heights_m, ncols)?;
        Ok(Self {
            ncols,
            nrows,
            west_lon_deg,
            north_lat_deg,
            dlon_deg,
            dlat_deg,
            heights_m,
        })
    }

    /// `(ncols, nrows)`: samples west to east and north to south.
    pub fn size(&self) -> (usize, usize) {
        (self.ncols, self.nrows)
    }

    /// Bilinear height (metres MSL) at a latitude and longitude (degrees);
    /// outside the grid, the height at the nearest point of its edge.
    pub fn height_at_geo_m(&self, lat_deg: Real, lon_deg: Real) -> Real {
        self.sample(
            (lon_deg - self.west_lon_deg) / self.dlon_deg,
            (self.north_lat_deg - lat_deg) / self.dlat_deg,
        )
    }

    /// Bilinear height at fractional column `fx` and row `fy`, clamped
    /// into the grid.
    fn sample(&self, fx: Real, fy: Real) -> Real {
        let fx = fx.clamp(0.0, (self.ncols - 1) as Real);
        let fy = fy.clamp(0.0, (self.nrows - 1) as Real);
        let i = (fx as usize).min(self.ncols - 2);
        let j = (fy as usize).min(self.nrows - 2);
        let (u, v) = (fx - i as Real, fy - j as Real);
        let at = |r: usize, c: usize| Real::from(self.heights_m[r * self.ncols + c]);
        let top = at(j, i) + u * (at(j, i + 1) - at(j, i));
        let bottom = at(j + 1, i) + u * (at(j + 1, i + 1) - at(j + 1, i));
        top + v * (bottom - top)
    }

    fn center_lon_deg(&self) -> Real {
        self.west_lon_deg + 0.5 * self.dlon_deg * (self.ncols - 1) as Real
    }

    /// Fractional (column, row) of a geodetic point.
    fn grid_coords(&self, g: &GeoPoint) -> [Real; 2] {
        // Longitude relative to the grid's centre, wrapped to ±180°.
        let dl = (g.lon_deg - self.center_lon_deg() + 180.0).rem_euclid(360.0) - 180.0;
        [
            (dl + self.center_lon_deg() - self.west_lon_deg) / self.dlon_deg,
            (self.north_lat_deg - g.lat_deg) / self.dlat_deg,
        ]
    }
}

/// Checks a grid's size: 2 … [`MAX_GRID_SIDE`] samples along each side.
///
/// # Errors
/// [`TerrainError::Size`].
pub fn check_size(ncols: usize, nrows: usize) -> Result<(), TerrainError> {
    if (2..=MAX_GRID_SIDE).contains(&ncols) && (2..=MAX_GRID_SIDE).contains(&nrows) {
        Ok(())
    } else {
        Err(TerrainError::Size {
            ncols,
            nrows,
            max: MAX_GRID_SIDE,
        })
    }
}

/// Gives every NaN sample the value of the nearest valid one
/// (breadth-first over the 4-neighbourhood).
fn fill_voids(h: &mut [f32], ncols: usize) -> Result<(), TerrainError> {
    if !h.iter().any(|v| v.is_nan()) {
        return Ok(());
    }
    let mut queue: VecDeque<usize> = (0..h.len()).filter(|&i| !h[i].is_nan()).collect();
    if queue.is_empty() {
        return Err(TerrainError::NoData);
    }
    let nrows = h.len() / ncols;
    while let Some(i) = queue.pop_front() {
        let (r, c) = (i / ncols, i % ncols);
        let mut visit = |k: usize, h: &mut [f32]| {
            if h[k].is_nan() {
                h[k] = h[i];
                queue.push_back(k);
            }
        };
        if r > 0 {
            visit(i - ncols, h);
        }
        if r + 1 < nrows {
            visit(i + ncols, h);
        }
        if c > 0 {
            visit(i - 1, h);
        }
        if c + 1 < ncols {
            visit(i + 1, h);
        }
    }
    Ok(())
}

/// A [`HeightGrid`] placed in a local frame.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightMap {
    grid: HeightGrid,
    /// North, east (metres) of lattice node (0, 0).
    lattice_origin_ne_m: [Real; 2],
    /// Lattice step, metres.
    lattice_step_m: Real,
    /// Lattice nodes along north and east.
    lattice_n: usize,
    lattice_e: usize,
    /// Fractional (column, row) of each node, row-major along north.
    lattice: Vec<[Real; 2]>,
    /// Finite-difference half step for the normal, metres.
    fd_step_m: Real,
}

impl HeightMap {
    /// Places `grid` in `frame`: north/east of the frame's tangent plane
    /// (at the frame origin's altitude) map to the grid's latitude and
    /// longitude.
    pub fn new(grid: HeightGrid, frame: &LocalFrame) -> Self {
        let alt = frame.origin().alt_msl_m;
        let (mut n_min, mut n_max, mut e_min, mut e_max) = (
            Real::INFINITY,
            Real::NEG_INFINITY,
            Real::INFINITY,
            Real::NEG_INFINITY,
        );
        let south = grid.north_lat_deg - grid.dlat_deg * (grid.nrows - 1) as Real;
        let east = grid.west_lon_deg + grid.dlon_deg * (grid.ncols - 1) as Real;
        let k = 32;
        for s in 0..=k {
            let f = s as Real / k as Real;
            let lat = south + f * (grid.north_lat_deg - south);
            let lon = grid.west_lon_deg + f * (east - grid.west_lon_deg);
            for (lat_deg, lon_deg) in [
                (lat, grid.west_lon_deg),
                (lat, east),
                (south, lon),
                (grid.north_lat_deg, lon),
            ] {
                let p = frame.to_ned(&GeoPoint {
                    lat_deg,
                    lon_deg,
                    alt_msl_m: alt,
                });
                n_min = n_min.min(p.x);
                n_max = n_max.max(p.x);
                e_min = e_min.min(p.y);
                e_max = e_max.max(p.y);
            }
        }
        let step = ((n_max - n_min).max(e_max - e_min) / LATTICE_NODES).max(1.0);
        let (n0, e0) = (n_min - step, e_min - step);
        let lattice_n = ((n_max + step - n0) / step).ceil() as usize + 1;
        let lattice_e = ((e_max + step - e0) / step).ceil() as usize + 1;
        let mut lattice = Vec::with_capacity(lattice_n * lattice_e);
        for i in 0..lattice_n {
            for j in 0..lattice_e {
                let g = frame.to_geo(&Vector3::new(
                    n0 + i as Real * step,
                    e0 + j as Real * step,
                    0.0,
                ));
                lattice.push(grid.grid_coords(&g));
            }
        }
        let metres_per_deg = 6_371_000.0_f64.to_radians();
        let mid_lat = 0.5 * (south + grid.north_lat_deg);
        let fd_step_m = (0.5
            * metres_per_deg
            * grid
                .dlat_deg
                .min(grid.dlon_deg * mid_lat.to_radians().cos().abs()))
        .max(0.01);
        Self {
            grid,
            lattice_origin_ne_m: [n0, e0],
            lattice_step_m: step,
            lattice_n,
            lattice_e,
            lattice,
            fd_step_m,
        }
    }

    /// The grid this map was placed from.
    pub fn grid(&self) -> &HeightGrid {
        &self.grid
    }

    /// Bilinear height, metres MSL, at local north/east metres; outside
    /// the grid, the height at its edge.
    pub fn height_msl_m(&self, north_m: Real, east_m: Real) -> Real {
        let u = ((north_m - self.lattice_origin_ne_m[0]) / self.lattice_step_m)
            .clamp(0.0, (self.lattice_n - 1) as Real);
        let v = ((east_m - self.lattice_origin_ne_m[1]) / self.lattice_step_m)
            .clamp(0.0, (self.lattice_e - 1) as Real);
        let i = (u as usize).min(self.lattice_n - 2);
        let j = (v as usize).min(self.lattice_e - 2);
        let (fu, fv) = (u - i as Real, v - j as Real);
        let at = |i: usize, j: usize| self.lattice[i * self.lattice_e + j];
        let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1));
        let lerp = |k: usize| {
            let lo = a[k] + fv * (b[k] - a[k]);
            let hi = c[k] + fv * (d[k] - c[k]);
            lo + fu * (hi - lo)
        };
        self.grid.sample(lerp(0), lerp(1))
    }
}

/// The ground under the vehicles.
#[derive(Debug, Clone, PartialEq)]
pub enum Terrain {
    /// Level ground at one altitude, metres MSL.
    Flat {
        /// Ground altitude, metres MSL.
        alt_msl_m: Real,
    },
    /// A height map placed in the local frame.
    Map(Box<HeightMap>),
}

impl Default for Terrain {
    /// Flat ground at 0 m MSL.
    fn default() -> Self {
        Self::Flat { alt_msl_m: 0.0 }
    }
}

impl Terrain {
    /// Flat ground at `alt_msl_m` (metres MSL).
    pub fn flat(alt_msl_m: Real) -> Self {
        Self::Flat { alt_msl_m }
    }

    /// A height map: `grid` placed in `frame` (see [`HeightMap::new`]).
    pub fn placed(grid: HeightGrid, frame: &LocalFrame) -> Self {
        Self::Map(Box::new(HeightMap::new(grid, frame)))
    }

    /// Ground height, metres MSL, at local north/east metres (bilinear;
    /// outside the grid, the height at its edge).
    pub fn height_msl_m(&self, north_m: Real, east_m: Real) -> Real {
        match self {
            Self::Flat { alt_msl_m } => *alt_msl_m,
            Self::Map(m) => m.height_msl_m(north_m, east_m),
        }
    }

    /// The unit normal of the ground (NED, pointing up: its down component
    /// is negative) at local north/east metres, from central differences
    /// half a sample apart.
    pub fn normal_ned(&self, north_m: Real, east_m: Real) -> Vector3 {
        match self {
            Self::Flat { .. } => Vector3::new(0.0, 0.0, -1.0),
            Self::Map(m) => {
                let d = m.fd_step_m;
                let dh_dn = (m.height_msl_m(north_m + d, east_m)
                    - m.height_msl_m(north_m - d, east_m))
                    / (2.0 * d);
                let dh_de = (m.height_msl_m(north_m, east_m + d)
                    - m.height_msl_m(north_m, east_m - d))
                    / (2.0 * d);
                let n = Vector3::new(-dh_dn, -dh_de, -1.0);
                let len = n.norm();
                if len.is_finite() && len > 0.0 {
                    n / len
                } else {
                    Vector3::new(0.0, 0.0, -1.0)
                }
            }
        }
    }

    /// Height above the ground, metres, of a local NED position: its
    /// altitude (`frame` origin's altitude minus down, the simulation's
    /// flat-earth altitude) minus the ground height under it.
    pub fn height_above_m(&self, pos_ned_m: &Vector3, frame: &LocalFrame) -> Real {
        frame.origin().alt_msl_m - pos_ned_m.z - self.height_msl_m(pos_ned_m.x, pos_ned_m.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn frame() -> LocalFrame {
        LocalFrame::new(GeoPoint {
            lat_deg: 45.5,
            lon_deg: 7.5,
            alt_msl_m: 500.0,
        })
    }

    #[test]
    fn terrain_bilinear_is_exact_on_a_tilted_plane() {
        // h = 100 + 2 per column east + 3 per row south.
        let (nc, nr) = (40, 30);
        let (dlon, dlat) = (0.001, 0.0008);
        let h: Vec<f32> = (0..nr)
            .flat_map(|r| (0..nc).map(move |c| 100.0 + 2.0 * c as f32 + 3.0 * r as f32))
            .collect();
        let g = HeightGrid::from_samples(nc, nr, 7.49, 45.51, dlon, dlat, h).expect("grid");
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..1000 {
            let fx: Real = rng.random_range(0.0..(nc - 1) as Real);
            let fy: Real = rng.random_range(0.0..(nr - 1) as Real);
            let got = g.height_at_geo_m(45.51 - fy * dlat, 7.49 + fx * dlon);
            assert!((got - (100.0 + 2.0 * fx + 3.0 * fy)).abs() < 1e-9);
        }
        // Outside: the edge value.
        assert!((g.height_at_geo_m(46.0, 7.0) - 100.0).abs() < 1e-9);

        // Placed: a plane in local metres, sampled at the nodes' positions.
        let f = frame();
        let plane = |n: Real, e: Real| 600.0 + 0.1 * n - 0.05 * e;
        let h: Vec<f32> = (0..nr)
            .flat_map(|r| {
                (0..nc).map(move |c| {
                    let p = f.to_ned(&GeoPoint {
                        lat_deg: 45.51 - r as Real * dlat,
                        lon_deg: 7.49 + c as Real * dlon,
                        alt_msl_m: 500.0,
                    });
                    plane(p.x, p.y) as f32
                })
            })
            .collect();
        let t = Terrain::placed(
            HeightGrid::from_samples(nc, nr, 7.49, 45.51, dlon, dlat, h).expect("grid"),
            &f,
        );
        let want_n = Vector3::new(-0.1, 0.05, -1.0).normalize();
        for _ in 0..500 {
            let (n, e) = (
                rng.random_range(-1400.0..1000.0),
                rng.random_range(-700.0..2200.0),
            );
            assert!((t.height_msl_m(n, e) - plane(n, e)).abs() < 0.01, "{n} {e}");
            assert!((t.normal_ned(n, e) - want_n).norm() < 1e-3);
        }
        let pos = Vector3::new(100.0, 200.0, -50.0);
        let above = t.height_above_m(&pos, &f);
        assert!((above - (550.0 - plane(100.0, 200.0))).abs() < 0.01);
    }
}
