//! The ground: flat at one altitude, or a height map placed in the local
//! frame.
//!
//! A [`HeightGrid`] is a geographic grid of heights above mean sea level,
//! sampled at regular steps of latitude and longitude, rows north to south.
//! It is parsed from text or bytes (no file I/O here: the scenario edge
//! reads the files):
//!
//! * an ESRI ASCII grid ([`HeightGrid::from_esri_ascii`]) whose x and y are
//!   **longitude and latitude in degrees** (WGS-84), not projected metres;
//! * an SRTM `.hgt` tile ([`HeightGrid::from_hgt`]).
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
/// The SRTM void marker.
const HGT_VOID: i16 = i16::MIN;
/// Nodes of the local → grid lattice along its longer side.
const LATTICE_NODES: Real = 256.0;

/// Why a height grid was refused: what is wrong and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TerrainError {
    /// A required ESRI header key is absent.
    #[error("ESRI grid: missing header key `{key}`")]
    MissingKey {
        /// The key (`ncols`, `nrows`, `xllcorner` or `xllcenter`, …).
        key: &'static str,
    },
    /// An ESRI header line is malformed, unknown, repeated or out of range.
    #[error("line {line}: header `{key}` is {found:?}, expected {expected}")]
    BadHeader {
        /// 1-based line number.
        line: usize,
        /// The key as written.
        key: String,
        /// What the line holds.
        found: String,
        /// What was expected there.
        expected: &'static str,
    },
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
    /// More samples follow the last one the header announced.
    #[error("line {line}: data after the {expected} samples the header announced")]
    TrailingData {
        /// 1-based line number of the first extra token.
        line: usize,
        /// `nrows × ncols`.
        expected: usize,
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
    /// The SRTM file name does not give the tile's south-west corner.
    #[error("`{name}` is not an SRTM tile name like N45E007.hgt or S12W077.hgt")]
    HgtName {
        /// The name as given.
        name: String,
    },
    /// The SRTM file is neither 1201² nor 3601² big-endian 16-bit samples.
    #[error("SRTM tile of {found} bytes: expected 2884802 (1201², 3\") or 25934402 (3601², 1\")")]
    HgtLength {
        /// Bytes given.
        found: usize,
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

    /// Parses an ESRI ASCII grid. Header lines `key value` (keys in any
    /// case): `ncols`, `nrows`, `xllcorner` or `xllcenter`, `yllcorner` or
    /// `yllcenter`, `cellsize`, optional `NODATA_value`; then `nrows × ncols`
    /// heights in metres MSL, whitespace separated, rows north to south.
    /// x is longitude and y latitude, both in degrees; `cellsize` is the
    /// step of both, degrees. A `…corner` gives the outer corner of the
    /// south-west cell (its sample sits half a cell inside), a `…center`
    /// the south-west sample itself.
    ///
    /// # Errors
    /// A [`TerrainError`] naming the line, the key and what was expected.
    pub fn from_esri_ascii(text: &str) -> Result<Self, TerrainError> {
        #[derive(Default)]
        struct Header {
            ncols: Option<usize>,
            nrows: Option<usize>,
            x: Option<(Real, bool)>,
            y: Option<(Real, bool)>,
            cellsize: Option<Real>,
            nodata: Option<Real>,
        }
        let mut h = Header::default();
        let mut lines = text.lines().enumerate().peekable();
        while let Some(&(i, line)) = lines.peek() {
            let mut tokens = line.split_whitespace();
            let Some(key) = tokens.next() else {
                lines.next();
                continue;
            };
            if key.parse::<Real>().is_ok() {
                break;
            }
            let value = tokens.next().unwrap_or("");
            let bad = |expected: &'static str| TerrainError::BadHeader {
                line: i + 1,
                key: key.to_string(),
                found: line.trim().to_string(),
                expected,
            };
            if tokens.next().is_some() {
                return Err(bad("one value after the key"));
            }
            let count = |slot: &mut Option<usize>| -> Result<(), TerrainError> {
                let n: usize = value
                    .parse()
                    .map_err(|_| bad("a whole number of samples"))?;
                if slot.replace(n).is_some() {
                    return Err(bad("the key once"));
                }
                Ok(())
            };
            let real = |expected: &'static str| -> Result<Real, TerrainError> {
                value
                    .parse::<Real>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(expected))
            };
            match key.to_ascii_lowercase().as_str() {
                "ncols" => count(&mut h.ncols)?,
                "nrows" => count(&mut h.nrows)?,
                k @ ("xllcorner" | "xllcenter") => {
                    let v = real("a longitude in degrees")?;
                    if h.x.replace((v, k == "xllcenter")).is_some() {
                        return Err(bad("one of xllcorner / xllcenter"));
                    }
                }
                k @ ("yllcorner" | "yllcenter") => {
                    let v = real("a latitude in degrees")?;
                    if h.y.replace((v, k == "yllcenter")).is_some() {
                        return Err(bad("one of yllcorner / yllcenter"));
                    }
                }
                "cellsize" => {
                    let v = real("a positive step in degrees")?;
                    if !(v > 0.0 && v <= 1.0) {
                        return Err(bad("a positive step in degrees (at most 1)"));
                    }
                    if h.cellsize.replace(v).is_some() {
                        return Err(bad("the key once"));
                    }
                }
                "nodata_value" => {
                    if h.nodata.replace(real("a number")?).is_some() {
                        return Err(bad("the key once"));
                    }
                }
                _ => {
                    return Err(bad(
                        "ncols, nrows, xllcorner/xllcenter, yllcorner/yllcenter, cellsize or NODATA_value",
                    ));
                }
            }
            lines.next();
        }
        let ncols = h.ncols.ok_or(TerrainError::MissingKey { key: "ncols" })?;
        let nrows = h.nrows.ok_or(TerrainError::MissingKey { key: "nrows" })?;
        let (x, x_center) = h.x.ok_or(TerrainError::MissingKey {
            key: "xllcorner or xllcenter",
        })?;
        let (y, y_center) = h.y.ok_or(TerrainError::MissingKey {
            key: "yllcorner or yllcenter",
        })?;
        let cs = h
            .cellsize
            .ok_or(TerrainError::MissingKey { key: "cellsize" })?;
        check_size(ncols, nrows)?;
        let expected = ncols * nrows;
        let mut heights = Vec::with_capacity(expected);
        for (i, line) in lines {
            for token in line.split_whitespace() {
                if heights.len() == expected {
                    return Err(TerrainError::TrailingData {
                        line: i + 1,
                        expected,
                    });
                }
                let v: Real = token
                    .parse()
                    .ok()
                    .filter(|v: &Real| v.is_finite())
                    .ok_or_else(|| TerrainError::BadSample {
                        line: i + 1,
                        token: token.to_string(),
                    })?;
                if h.nodata == Some(v) {
                    heights.push(f32::NAN);
                } else if (MIN_HEIGHT_M..=MAX_HEIGHT_M).contains(&v) {
                    heights.push(v as f32);
                } else {
                    return Err(TerrainError::BadSample {
                        line: i + 1,
                        token: token.to_string(),
                    });
                }
            }
        }
        if heights.len() < expected {
            return Err(TerrainError::Truncated {
                expected,
                found: heights.len(),
            });
        }
        let west = if x_center { x } else { x + 0.5 * cs };
        let south = if y_center { y } else { y + 0.5 * cs };
        let north = south + cs * (nrows - 1) as Real;
        Self::from_samples(ncols, nrows, west, north, cs, cs, heights)
    }

    /// Parses an SRTM `.hgt` tile: a square of 1201 (3") or 3601 (1")
    /// big-endian signed 16-bit heights (metres MSL), rows north to south,
    /// −32768 a void. `file_name` gives the south-west corner, the centre
    /// of the south-west sample, like `N45E007.hgt` or `S12W077.hgt` (any
    /// directory before it and the `.hgt` extension are optional, letters
    /// in any case).
    ///
    /// # Errors
    /// [`TerrainError::HgtName`], [`TerrainError::HgtLength`],
    /// [`TerrainError::NoData`].
    pub fn from_hgt(file_name: &str, bytes: &[u8]) -> Result<Self, TerrainError> {
        let (lat, lon) = hgt_corner(file_name).ok_or_else(|| TerrainError::HgtName {
            name: file_name.to_string(),
        })?;
        let side = match bytes.len() {
            2_884_802 => 1201,
            25_934_402 => 3601,
            found => return Err(TerrainError::HgtLength { found }),
        };
        let heights = bytes
            .chunks_exact(2)
            .map(|b| match i16::from_be_bytes([b[0], b[1]]) {
                HGT_VOID => f32::NAN,
                v => f32::from(v),
            })
            .collect();
        let step = 1.0 / (side - 1) as Real;
        Self::from_samples(side, side, lon, lat + 1.0, step, step, heights)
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

fn check_size(ncols: usize, nrows: usize) -> Result<(), TerrainError> {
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

/// `N45E007.hgt` → (45, 7); `S12W077` → (−12, −77).
fn hgt_corner(file_name: &str) -> Option<(Real, Real)> {
    let base = file_name.rsplit(['/', '\\']).next()?;
    let stem = match base.len().checked_sub(4) {
        Some(i) if base.is_char_boundary(i) && base[i..].eq_ignore_ascii_case(".hgt") => &base[..i],
        _ => base,
    };
    let b = stem.as_bytes();
    if b.len() != 7 || !b[1..3].iter().chain(&b[4..7]).all(u8::is_ascii_digit) {
        return None;
    }
    let lat: Real = stem[1..3].parse().ok()?;
    let lon: Real = stem[4..7].parse().ok()?;
    let lat = match b[0].to_ascii_uppercase() {
        b'N' => lat,
        b'S' => -lat,
        _ => return None,
    };
    let lon = match b[3].to_ascii_uppercase() {
        b'E' => lon,
        b'W' => -lon,
        _ => return None,
    };
    ((-90.0..=89.0).contains(&lat) && (-180.0..=179.0).contains(&lon)).then_some((lat, lon))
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

    /// A cone 1000 m high, 4 km in radius, at home; the plain at 500 m.
    fn cone(f: &LocalFrame, lat_deg: Real, lon_deg: Real) -> Real {
        let p = f.to_ned(&GeoPoint {
            lat_deg,
            lon_deg,
            alt_msl_m: 500.0,
        });
        500.0 + (1000.0 - 0.25 * p.x.hypot(p.y)).max(0.0)
    }

    fn hgt_bytes(f: &LocalFrame, side: usize, lat0: Real, lon0: Real) -> Vec<u8> {
        let step = 1.0 / (side - 1) as Real;
        let mut out = Vec::with_capacity(side * side * 2);
        for r in 0..side {
            for c in 0..side {
                let h = cone(f, lat0 + 1.0 - r as Real * step, lon0 + c as Real * step);
                out.extend_from_slice(&(h.round() as i16).to_be_bytes());
            }
        }
        out
    }

    /// An ESRI grid of the cone: 3" steps, 0.2° square around home.
    fn esri_text(f: &LocalFrame, corner: bool) -> String {
        let cs = 1.0 / 1200.0;
        let (n, west, south) = (241, 7.4, 45.4);
        let mut s = format!("ncols {n}\nNROWS {n}\n");
        if corner {
            s += &format!(
                "xllcorner {}\nyllcorner {}\n",
                west - cs / 2.0,
                south - cs / 2.0
            );
        } else {
            s += &format!("xllcenter {west}\nyllcenter {south}\n");
        }
        s += &format!("cellsize {cs}\nNODATA_value -9999\n");
        for r in 0..n {
            let row: Vec<String> = (0..n)
                .map(|c| {
                    let lat = south + (n - 1 - r) as Real * cs;
                    format!("{:.3}", cone(f, lat, west + c as Real * cs))
                })
                .collect();
            s += &row.join(" ");
            s.push('\n');
        }
        s
    }

    #[test]
    fn terrain_cone_agrees_between_esri_and_hgt() {
        let f = frame();
        let hgt = HeightGrid::from_hgt("tiles/N45E007.hgt", &hgt_bytes(&f, 1201, 45.0, 7.0))
            .expect("hgt");
        assert_eq!(hgt.size(), (1201, 1201));
        let hgt = Terrain::placed(hgt, &f);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for corner in [false, true] {
            let esri = Terrain::placed(
                HeightGrid::from_esri_ascii(&esri_text(&f, corner)).expect("esri"),
                &f,
            );
            for _ in 0..2000 {
                let (n, e) = (
                    rng.random_range(-5000.0..5000.0),
                    rng.random_range(-5000.0..5000.0),
                );
                let (a, b) = (hgt.height_msl_m(n, e), esri.height_msl_m(n, e));
                assert!((a - b).abs() <= 0.5 + 1e-3, "{n} {e}: hgt {a} esri {b}");
            }
            // Near the apex, the map follows the cone within a sample step.
            assert!((esri.height_msl_m(0.0, 0.0) - 1500.0).abs() < 20.0);
            assert!((esri.height_msl_m(3000.0, 0.0) - 750.0).abs() < 1.0);
            assert!((esri.height_msl_m(0.0, -6000.0) - 500.0).abs() < 1e-3);
        }
        // South and west tile names.
        let g = HeightGrid::from_hgt("s12w077.HGT", &hgt_bytes(&f, 1201, -12.0, -77.0))
            .expect("southern tile");
        assert!((g.height_at_geo_m(-11.5, -76.5) - 500.0).abs() < 1e-9);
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

    #[test]
    fn terrain_flat_default_and_voids() {
        let t = Terrain::default();
        assert_eq!(t.height_msl_m(1e6, -1e6), 0.0);
        assert_eq!(t.normal_ned(0.0, 0.0), Vector3::new(0.0, 0.0, -1.0));
        let t = Terrain::flat(488.0);
        // Home (the frame origin) at 500 m MSL, 10 m up: 22 m above 488 m.
        assert_eq!(
            t.height_above_m(&Vector3::new(0.0, 0.0, -10.0), &frame()),
            22.0
        );
        let text = "ncols 3\nnrows 2\nxllcenter 7\nyllcenter 45\ncellsize 0.01\n\
                    nodata_value -9999\n1 -9999 3\n-9999 -9999 6\n";
        let g = HeightGrid::from_esri_ascii(text).expect("grid");
        assert!((g.height_at_geo_m(45.01, 7.01) - 1.0).abs() < 1e-9);
        assert!((g.height_at_geo_m(45.0, 7.0) - 1.0).abs() < 1e-9);
        assert!((g.height_at_geo_m(45.0, 7.01) - 6.0).abs() < 1e-9);
        let all_void = "ncols 2\nnrows 2\nxllcenter 7\nyllcenter 45\ncellsize 0.01\n\
                        NODATA_value 0\n0 0\n0 0\n";
        assert_eq!(
            HeightGrid::from_esri_ascii(all_void),
            Err(TerrainError::NoData)
        );
    }

    #[test]
    fn terrain_errors_name_what_is_wrong() {
        let head = "ncols 2\nnrows 2\nxllcorner 7\nyllcorner 45\ncellsize 0.5\n";
        assert_eq!(
            HeightGrid::from_esri_ascii(&format!("{head}1 2\n3\n")),
            Err(TerrainError::Truncated {
                expected: 4,
                found: 3
            })
        );
        assert_eq!(
            HeightGrid::from_esri_ascii(&format!("{head}1 2\n3 4 5\n")),
            Err(TerrainError::TrailingData {
                line: 7,
                expected: 4
            })
        );
        assert!(matches!(
            HeightGrid::from_esri_ascii(&format!("{head}1 2\n3 x\n")),
            Err(TerrainError::BadSample { line: 7, .. })
        ));
        match HeightGrid::from_esri_ascii("ncols two\n") {
            Err(TerrainError::BadHeader { line: 1, key, .. }) => assert_eq!(key, "ncols"),
            other => panic!("{other:?}"),
        }
        match HeightGrid::from_esri_ascii("ncols 2\nnrows 2\nfoo 3\n") {
            Err(TerrainError::BadHeader { line: 3, key, .. }) => assert_eq!(key, "foo"),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            HeightGrid::from_esri_ascii("ncols 2\nnrows 2\nxllcorner 7\ncellsize 1\n1 2 3 4"),
            Err(TerrainError::MissingKey {
                key: "yllcorner or yllcenter"
            })
        );
        assert!(matches!(
            HeightGrid::from_esri_ascii(
                "ncols 5000\nnrows 2\nxllcorner 7\nyllcorner 45\ncellsize 0.0001\n"
            ),
            Err(TerrainError::Size { ncols: 5000, .. })
        ));
        // Projected metres are not degrees.
        assert!(matches!(
            HeightGrid::from_esri_ascii(
                "ncols 2\nnrows 2\nxllcorner 480000\nyllcorner 5100000\ncellsize 0.5\n1 2 3 4\n"
            ),
            Err(TerrainError::OutsideEarth { .. })
        ));
        assert_eq!(
            HeightGrid::from_hgt("N45E007.hgt", &[0; 1000]),
            Err(TerrainError::HgtLength { found: 1000 })
        );
        assert_eq!(
            HeightGrid::from_hgt("N45E007.hgt", &vec![0; 2_884_801]),
            Err(TerrainError::HgtLength { found: 2_884_801 })
        );
        for name in ["X45E007.hgt", "N45E07.hgt", "N95E007.hgt", "dem.hgt", ""] {
            assert!(
                matches!(
                    HeightGrid::from_hgt(name, &[0; 2_884_802]),
                    Err(TerrainError::HgtName { .. })
                ),
                "{name}"
            );
        }
    }
}
