//! Height-map files, parsed at the edge: an ESRI ASCII grid
//! ([`from_esri_ascii`]) whose x and y are **longitude and latitude in
//! degrees** (WGS-84), not projected metres, or an SRTM `.hgt` tile
//! ([`from_hgt`]). The core gets plain samples
//! ([`HeightGrid::from_samples`]); the files themselves are read by
//! the scenario loader.

use crate::env::terrain::{HeightGrid, MAX_HEIGHT_M, MIN_HEIGHT_M, TerrainError, check_size};
use crate::math::Real;

/// The SRTM void marker.
const HGT_VOID: i16 = i16::MIN;

/// Why a height-map file was refused: what is wrong and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HeightMapError {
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
    /// More samples follow the last one the header announced.
    #[error("line {line}: data after the {expected} samples the header announced")]
    TrailingData {
        /// 1-based line number of the first extra token.
        line: usize,
        /// `nrows × ncols`.
        expected: usize,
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
    /// The grid itself is refused (its size, a sample, its place, voids).
    #[error(transparent)]
    Grid(#[from] TerrainError),
}

/// The ESRI header's keys, as read so far.
#[derive(Default)]
struct Header {
    ncols: Option<usize>,
    nrows: Option<usize>,
    x: Option<(Real, bool)>,
    y: Option<(Real, bool)>,
    cellsize: Option<Real>,
    nodata: Option<Real>,
}

impl Header {
    /// Reads one header line `key value` (line `i`, 0-based) into the
    /// header.
    fn read(&mut self, i: usize, line: &str, key: &str, value: &str) -> Result<(), HeightMapError> {
        let bad = |expected: &'static str| HeightMapError::BadHeader {
            line: i + 1,
            key: key.to_string(),
            found: line.trim().to_string(),
            expected,
        };
        let count = |slot: &mut Option<usize>| -> Result<(), HeightMapError> {
            let n: usize = value
                .parse()
                .map_err(|_| bad("a whole number of samples"))?;
            if slot.replace(n).is_some() {
                return Err(bad("the key once"));
            }
            Ok(())
        };
        let real = |expected: &'static str| -> Result<Real, HeightMapError> {
            value
                .parse::<Real>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(expected))
        };
        match key.to_ascii_lowercase().as_str() {
            "ncols" => count(&mut self.ncols)?,
            "nrows" => count(&mut self.nrows)?,
            k @ ("xllcorner" | "xllcenter") => {
                let v = real("a longitude in degrees")?;
                if self.x.replace((v, k == "xllcenter")).is_some() {
                    return Err(bad("one of xllcorner / xllcenter"));
                }
            }
            k @ ("yllcorner" | "yllcenter") => {
                let v = real("a latitude in degrees")?;
                if self.y.replace((v, k == "yllcenter")).is_some() {
                    return Err(bad("one of yllcorner / yllcenter"));
                }
            }
            "cellsize" => {
                let v = real("a positive step in degrees")?;
                if !(v > 0.0 && v <= 1.0) {
                    return Err(bad("a positive step in degrees (at most 1)"));
                }
                if self.cellsize.replace(v).is_some() {
                    return Err(bad("the key once"));
                }
            }
            "nodata_value" => {
                if self.nodata.replace(real("a number")?).is_some() {
                    return Err(bad("the key once"));
                }
            }
            _ => {
                return Err(bad(
                    "ncols, nrows, xllcorner/xllcenter, yllcorner/yllcenter, cellsize or NODATA_value",
                ));
            }
        }
        Ok(())
    }
}

/// Reads the `nrows × ncols` samples after the header (metres MSL, NaN
/// for `nodata`).
fn esri_samples<'a>(
    lines: impl Iterator<Item = (usize, &'a str)>,
    expected: usize,
    nodata: Option<Real>,
) -> Result<Vec<f32>, HeightMapError> {
    let mut heights = Vec::with_capacity(expected);
    for (i, line) in lines {
        for token in line.split_whitespace() {
            if heights.len() == expected {
                return Err(HeightMapError::TrailingData {
                    line: i + 1,
                    expected,
                });
            }
            let bad_sample = || TerrainError::BadSample {
                line: i + 1,
                token: token.to_string(),
            };
            let v: Real = token
                .parse()
                .ok()
                .filter(|v: &Real| v.is_finite())
                .ok_or_else(bad_sample)?;
            if nodata == Some(v) {
                heights.push(f32::NAN);
            } else if (MIN_HEIGHT_M..=MAX_HEIGHT_M).contains(&v) {
                heights.push(v as f32);
            } else {
                return Err(bad_sample().into());
            }
        }
    }
    if heights.len() < expected {
        return Err(TerrainError::Truncated {
            expected,
            found: heights.len(),
        }
        .into());
    }
    Ok(heights)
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
/// A [`HeightMapError`] naming the line, the key and what was expected.
pub fn from_esri_ascii(text: &str) -> Result<HeightGrid, HeightMapError> {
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
        if tokens.next().is_some() {
            return Err(HeightMapError::BadHeader {
                line: i + 1,
                key: key.to_string(),
                found: line.trim().to_string(),
                expected: "one value after the key",
            });
        }
        h.read(i, line, key, value)?;
        lines.next();
    }
    let missing = |key| HeightMapError::MissingKey { key };
    let ncols = h.ncols.ok_or(missing("ncols"))?;
    let nrows = h.nrows.ok_or(missing("nrows"))?;
    let (x, x_center) = h.x.ok_or(missing("xllcorner or xllcenter"))?;
    let (y, y_center) = h.y.ok_or(missing("yllcorner or yllcenter"))?;
    let cs = h.cellsize.ok_or(missing("cellsize"))?;
    check_size(ncols, nrows)?;
    let heights = esri_samples(lines, ncols * nrows, h.nodata)?;
    let west = if x_center { x } else { x + 0.5 * cs };
    let south = if y_center { y } else { y + 0.5 * cs };
    let north = south + cs * (nrows - 1) as Real;
    Ok(HeightGrid::from_samples(
        ncols, nrows, west, north, cs, cs, heights,
    )?)
}

/// Parses an SRTM `.hgt` tile: a square of 1201 (3") or 3601 (1")
/// big-endian signed 16-bit heights (metres MSL), rows north to south,
/// −32768 a void. `file_name` gives the south-west corner, the centre
/// of the south-west sample, like `N45E007.hgt` or `S12W077.hgt` (any
/// directory before it and the `.hgt` extension are optional, letters
/// in any case).
///
/// # Errors
/// [`HeightMapError::HgtName`], [`HeightMapError::HgtLength`],
/// [`TerrainError::NoData`].
pub fn from_hgt(file_name: &str, bytes: &[u8]) -> Result<HeightGrid, HeightMapError> {
    let (lat, lon) = hgt_corner(file_name).ok_or_else(|| HeightMapError::HgtName {
        name: file_name.to_string(),
    })?;
    let side = match bytes.len() {
        2_884_802 => 1201,
        25_934_402 => 3601,
        found => return Err(HeightMapError::HgtLength { found }),
    };
    let heights = bytes
        .chunks_exact(2)
        .map(|b| match i16::from_be_bytes([b[0], b[1]]) {
            HGT_VOID => f32::NAN,
            v => f32::from(v),
        })
        .collect();
    let step = 1.0 / (side - 1) as Real;
    Ok(HeightGrid::from_samples(
        side,
        side,
        lon,
        lat + 1.0,
        step,
        step,
        heights,
    )?)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::geodesy::{GeoPoint, LocalFrame};
    use crate::env::terrain::Terrain;
    use crate::math::Vector3;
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
        let hgt = from_hgt("tiles/N45E007.hgt", &hgt_bytes(&f, 1201, 45.0, 7.0)).expect("hgt");
        assert_eq!(hgt.size(), (1201, 1201));
        let hgt = Terrain::placed(hgt, &f);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for corner in [false, true] {
            let esri = Terrain::placed(from_esri_ascii(&esri_text(&f, corner)).expect("esri"), &f);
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
        let g = from_hgt("s12w077.HGT", &hgt_bytes(&f, 1201, -12.0, -77.0)).expect("southern tile");
        assert!((g.height_at_geo_m(-11.5, -76.5) - 500.0).abs() < 1e-9);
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
        let g = from_esri_ascii(text).expect("grid");
        assert!((g.height_at_geo_m(45.01, 7.01) - 1.0).abs() < 1e-9);
        assert!((g.height_at_geo_m(45.0, 7.0) - 1.0).abs() < 1e-9);
        assert!((g.height_at_geo_m(45.0, 7.01) - 6.0).abs() < 1e-9);
        let all_void = "ncols 2\nnrows 2\nxllcenter 7\nyllcenter 45\ncellsize 0.01\n\
                        NODATA_value 0\n0 0\n0 0\n";
        assert_eq!(
            from_esri_ascii(all_void),
            Err(HeightMapError::Grid(TerrainError::NoData))
        );
    }

    #[test]
    fn terrain_errors_name_what_is_wrong() {
        let head = "ncols 2\nnrows 2\nxllcorner 7\nyllcorner 45\ncellsize 0.5\n";
        assert_eq!(
            from_esri_ascii(&format!("{head}1 2\n3\n")),
            Err(HeightMapError::Grid(TerrainError::Truncated {
                expected: 4,
                found: 3
            }))
        );
        assert_eq!(
            from_esri_ascii(&format!("{head}1 2\n3 4 5\n")),
            Err(HeightMapError::TrailingData {
                line: 7,
                expected: 4
            })
        );
        assert!(matches!(
            from_esri_ascii(&format!("{head}1 2\n3 x\n")),
            Err(HeightMapError::Grid(TerrainError::BadSample {
                line: 7,
                ..
            }))
        ));
        match from_esri_ascii("ncols two\n") {
            Err(HeightMapError::BadHeader { line: 1, key, .. }) => assert_eq!(key, "ncols"),
            other => panic!("{other:?}"),
        }
        match from_esri_ascii("ncols 2\nnrows 2\nfoo 3\n") {
            Err(HeightMapError::BadHeader { line: 3, key, .. }) => assert_eq!(key, "foo"),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            from_esri_ascii("ncols 2\nnrows 2\nxllcorner 7\ncellsize 1\n1 2 3 4"),
            Err(HeightMapError::MissingKey {
                key: "yllcorner or yllcenter"
            })
        );
        assert!(matches!(
            from_esri_ascii("ncols 5000\nnrows 2\nxllcorner 7\nyllcorner 45\ncellsize 0.0001\n"),
            Err(HeightMapError::Grid(TerrainError::Size { ncols: 5000, .. }))
        ));
        // Projected metres are not degrees.
        assert!(matches!(
            from_esri_ascii(
                "ncols 2\nnrows 2\nxllcorner 480000\nyllcorner 5100000\ncellsize 0.5\n1 2 3 4\n"
            ),
            Err(HeightMapError::Grid(TerrainError::OutsideEarth { .. }))
        ));
        assert_eq!(
            from_hgt("N45E007.hgt", &[0; 1000]),
            Err(HeightMapError::HgtLength { found: 1000 })
        );
        assert_eq!(
            from_hgt("N45E007.hgt", &vec![0; 2_884_801]),
            Err(HeightMapError::HgtLength { found: 2_884_801 })
        );
        for name in ["X45E007.hgt", "N45E07.hgt", "N95E007.hgt", "dem.hgt", ""] {
            assert!(
                matches!(
                    from_hgt(name, &[0; 2_884_802]),
                    Err(HeightMapError::HgtName { .. })
                ),
                "{name}"
            );
        }
    }
}
