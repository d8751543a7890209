//! The scenario's world geometry: `[terrain]`, `[water]` areas,
//! `[[obstacle]]` and `[collisions]`, checked and turned into an
//! [`Environment`]. Files (height maps, GeoJSON) are read here, at the
//! edge, and parsed here too ([`super::geojson`], [`super::heightmap`]):
//! the core gets plain prisms and height samples.

use std::path::Path;

use serde::Deserialize;

use super::geojson::from_geojson;
use super::heightmap;
use crate::config::{Checker, ConfigError, MAX_TERRAIN_FILE_BYTES, read_bytes, read_file};
use crate::env::geodesy::LocalFrame;
use crate::env::obstacles::{Obstacle, Obstacles};
use crate::env::terrain::Terrain;
use crate::env::water::{Polygon, Water, WaterArea, WaterShape};
use crate::env::{
    CHECK_RATE_RANGE_HZ, CollisionConfig, Environment, IMPACT_SPEED_RANGE_MPS, bounds,
};
use crate::math::{Real, Vector3};

/// Most `[[water.area]]` and `[[obstacle]]` entries of one scenario.
pub const MAX_ENTRIES: usize = 10_000;

/// `[terrain]`: a height map file, or a flat level.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TerrainSection {
    /// An ESRI ASCII grid (`.asc`, x/y in degrees of longitude/latitude)
    /// or an SRTM tile (`.hgt`, named for its south-west corner),
    /// relative to the scenario.
    pub(super) file: Option<String>,
    /// Flat ground at this height, m MSL (instead of a file).
    pub(super) alt_msl_m: Option<Real>,
}

/// One `[[water.area]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct WaterAreaSection {
    /// Polygon vertices `[north, east]`, m.
    pub(super) polygon_ned_m: Option<Vec<[Real; 2]>>,
    /// Polygon vertices `[lat, lon]`, degrees.
    pub(super) polygon_lat_lon: Option<Vec<[Real; 2]>>,
    /// Circle centre `[north, east]`, m (with `radius_m`).
    pub(super) circle_ned_m: Option<[Real; 2]>,
    /// Circle radius, m.
    pub(super) radius_m: Option<Real>,
    /// Surface level, m MSL (default: home's altitude).
    pub(super) surface_msl_m: Option<Real>,
    /// Current `[north, east]`, m/s (default: `[water] current_ned_mps`).
    pub(super) current_ned_mps: Option<[Real; 2]>,
}

/// One `[[obstacle]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, tag = "type", rename_all = "snake_case")]
pub(super) enum ObstacleSection {
    /// A box: centre (NED m), size (length north-ish along its heading,
    /// width, height, m), heading (degrees).
    Box {
        /// The box's centre, NED m from home.
        center_ned_m: [Real; 3],
        /// Length (along its heading), width and height, m (each > 0).
        size_m: [Real; 3],
        /// The heading of its length, degrees from north (default 0).
        #[serde(default)]
        heading_deg: Real,
    },
    /// A vertical cylinder standing on home's ground: centre `[north,
    /// east]` m, radius and height m.
    Cylinder {
        /// The axis, `[north, east]` m from home.
        center_ned_m: [Real; 2],
        /// Radius, m (> 0).
        radius_m: Real,
        /// Height above home's ground, m (> 0).
        height_m: Real,
    },
    /// A sphere: centre (NED m) and radius.
    Sphere {
        /// The centre, NED m from home.
        center_ned_m: [Real; 3],
        /// Radius, m (> 0).
        radius_m: Real,
    },
    /// Building footprints with heights from a GeoJSON file (relative to
    /// the scenario), standing on home's ground.
    Geojson { file: String },
}

/// The checked geometry sections of a scenario, as parsed.
pub(super) struct GeometrySections<'a> {
    pub(super) terrain: Option<&'a TerrainSection>,
    pub(super) water_areas: &'a [WaterAreaSection],
    pub(super) water_below_msl_m: Option<Real>,
    pub(super) water_current_ne_mps: [Real; 2],
    pub(super) obstacles: &'a [ObstacleSection],
    pub(super) collisions: &'a CollisionConfig,
}

/// Builds the environment of a scenario in `file` (relative files from
/// `base`) around `frame`.
///
/// # Errors
/// The file and key of the first value out of range, or the file that
/// cannot be read or parsed.
pub(super) fn build(
    file: &Path,
    base: &Path,
    frame: &LocalFrame,
    g: &GeometrySections<'_>,
) -> Result<Environment, ConfigError> {
    let cc = Checker::new(file, "collisions");
    let c = g.collisions;
    cc.within(
        "impact_speed_mps",
        c.impact_speed_mps,
        IMPACT_SPEED_RANGE_MPS.0,
        IMPACT_SPEED_RANGE_MPS.1,
    )?;
    cc.within(
        "check_rate_hz",
        c.check_rate_hz,
        CHECK_RATE_RANGE_HZ.0,
        CHECK_RATE_RANGE_HZ.1,
    )?;
    let terrain = match g.terrain {
        None => None,
        Some(t) => Some(terrain(file, base, frame, t)?),
    };
    let mut areas = Vec::new();
    if g.water_areas.len() > MAX_ENTRIES {
        return Err(ConfigError::invalid(
            file,
            "water.area",
            format!("at most {MAX_ENTRIES} areas"),
        ));
    }
    for (i, a) in g.water_areas.iter().enumerate() {
        areas.push(water_area(file, frame, i, a, g.water_current_ne_mps)?);
    }
    if let Some(level) = g.water_below_msl_m {
        Checker::new(file, "water").within("below_msl_m", level, -500.0, 10_000.0)?;
        areas.push(WaterArea {
            shape: WaterShape::BelowSurface,
            surface_msl_m: level,
            current_ne_mps: g.water_current_ne_mps,
        });
    }
    let water =
        Water::new(areas).map_err(|e| ConfigError::invalid(file, "water", e.to_string()))?;
    if g.obstacles.len() > MAX_ENTRIES {
        return Err(ConfigError::invalid(
            file,
            "obstacle",
            format!("at most {MAX_ENTRIES} entries"),
        ));
    }
    let mut items = Vec::new();
    for (i, o) in g.obstacles.iter().enumerate() {
        obstacle(file, base, frame, i, o, &mut items)?;
    }
    let obstacles =
        Obstacles::new(items).map_err(|e| ConfigError::invalid(file, "obstacle", e.to_string()))?;
    Ok(Environment {
        terrain,
        water,
        obstacles,
        collisions: *c,
    })
}

fn terrain(
    file: &Path,
    base: &Path,
    frame: &LocalFrame,
    t: &TerrainSection,
) -> Result<Terrain, ConfigError> {
    let c = Checker::new(file, "terrain");
    match (&t.file, t.alt_msl_m) {
        (Some(_), Some(_)) | (None, None) => Err(ConfigError::invalid(
            file,
            "terrain",
            "expected either `file` (a .asc or .hgt height map) or `alt_msl_m` (flat ground)",
        )),
        (None, Some(alt)) => {
            c.within("alt_msl_m", alt, -500.0, 10_000.0)?;
            Ok(Terrain::flat(alt))
        }
        (Some(name), None) => {
            let path = base.join(name);
            let key_err = |e: String| {
                ConfigError::invalid(file, "terrain.file", format!("{}: {e}", path.display()))
            };
            let lower = name.to_ascii_lowercase();
            let grid = if lower.ends_with(".hgt") {
                let bytes = read_bytes(&path, MAX_TERRAIN_FILE_BYTES)?;
                let stem = path.file_name().and_then(|s| s.to_str()).unwrap_or("");
                heightmap::from_hgt(stem, &bytes).map_err(|e| key_err(e.to_string()))?
            } else if lower.ends_with(".asc") {
                let text = read_file(&path)?;
                heightmap::from_esri_ascii(&text).map_err(|e| key_err(e.to_string()))?
            } else {
                return Err(key_err(
                    "expected an ESRI ASCII grid (.asc) or an SRTM tile (.hgt)".into(),
                ));
            };
            Ok(Terrain::placed(grid, frame))
        }
    }
}

fn water_area(
    file: &Path,
    frame: &LocalFrame,
    i: usize,
    a: &WaterAreaSection,
    default_current: [Real; 2],
) -> Result<WaterArea, ConfigError> {
    let key = format!("water.area[{i}]");
    let c = Checker::new(file, key.clone());
    let current = a.current_ned_mps.unwrap_or(default_current);
    for (k, v) in current.iter().enumerate() {
        c.within(&format!("current_ned_mps[{k}]"), *v, -10.0, 10.0)?;
    }
    let surface = a.surface_msl_m.unwrap_or(frame.origin().alt_msl_m);
    c.within("surface_msl_m", surface, -500.0, 10_000.0)?;
    let geo = |e: crate::env::water::GeometryError| {
        ConfigError::invalid(file, key.clone(), e.to_string())
    };
    let shape = match (&a.polygon_ned_m, &a.polygon_lat_lon, a.circle_ned_m) {
        (Some(p), None, None) => {
            for (k, v) in p.iter().enumerate() {
                check_ne(&c, &format!("polygon_ned_m[{k}]"), *v)?;
            }
            WaterShape::Polygon(Polygon::new(p.clone()).map_err(geo)?)
        }
        (None, Some(p), None) => {
            for (k, [lat, lon]) in p.iter().enumerate() {
                c.within(&format!("polygon_lat_lon[{k}][0]"), *lat, -90.0, 90.0)?;
                c.within(&format!("polygon_lat_lon[{k}][1]"), *lon, -180.0, 180.0)?;
            }
            WaterShape::Polygon(Polygon::from_lat_lon(p, frame).map_err(geo)?)
        }
        (None, None, Some(center)) => {
            check_ne(&c, "circle_ned_m", center)?;
            let r = a.radius_m.ok_or_else(|| {
                ConfigError::invalid(
                    file,
                    format!("{key}.radius_m"),
                    "expected the circle's radius, m",
                )
            })?;
            c.positive("radius_m", r)?;
            c.within("radius_m", r, 0.0, bounds::HORIZONTAL_M)?;
            WaterShape::Circle {
                center_ne_m: center,
                radius_m: r,
            }
        }
        _ => {
            return Err(ConfigError::invalid(
                file,
                key,
                "expected exactly one of polygon_ned_m, polygon_lat_lon or circle_ned_m (with radius_m)",
            ));
        }
    };
    Ok(WaterArea {
        shape,
        surface_msl_m: surface,
        current_ne_mps: current,
    })
}

fn check_ne(c: &Checker<'_>, key: &str, v: [Real; 2]) -> Result<(), ConfigError> {
    c.within(
        &format!("{key}[0]"),
        v[0],
        -bounds::HORIZONTAL_M,
        bounds::HORIZONTAL_M,
    )?;
    c.within(
        &format!("{key}[1]"),
        v[1],
        -bounds::HORIZONTAL_M,
        bounds::HORIZONTAL_M,
    )
}

fn check_ned(c: &Checker<'_>, key: &str, v: [Real; 3]) -> Result<(), ConfigError> {
    check_ne(c, key, [v[0], v[1]])?;
    c.within(&format!("{key}[2]"), v[2], -bounds::ALT_MAX_M, 1_000.0)
}

/// Largest obstacle dimension, m.
const MAX_OBSTACLE_SIZE_M: Real = 10_000.0;

fn obstacle(
    file: &Path,
    base: &Path,
    frame: &LocalFrame,
    i: usize,
    o: &ObstacleSection,
    out: &mut Vec<Obstacle>,
) -> Result<(), ConfigError> {
    let key = format!("obstacle[{i}]");
    let c = Checker::new(file, key.clone());
    match o {
        ObstacleSection::Box {
            center_ned_m,
            size_m,
            heading_deg,
        } => {
            check_ned(&c, "center_ned_m", *center_ned_m)?;
            for (k, s) in size_m.iter().enumerate() {
                c.positive(&format!("size_m[{k}]"), *s)?;
                c.within(&format!("size_m[{k}]"), *s, 0.0, MAX_OBSTACLE_SIZE_M)?;
            }
            c.within("heading_deg", *heading_deg, -360.0, 360.0)?;
            out.push(Obstacle::Box {
                center_ned_m: Vector3::from(*center_ned_m),
                half_size_m: Vector3::from(*size_m) / 2.0,
                yaw_rad: heading_deg.to_radians(),
            });
        }
        ObstacleSection::Cylinder {
            center_ned_m,
            radius_m,
            height_m,
        } => {
            check_ne(&c, "center_ned_m", *center_ned_m)?;
            c.positive("radius_m", *radius_m)?;
            c.within("radius_m", *radius_m, 0.0, MAX_OBSTACLE_SIZE_M)?;
            c.positive("height_m", *height_m)?;
            c.within("height_m", *height_m, 0.0, MAX_OBSTACLE_SIZE_M)?;
            out.push(Obstacle::Cylinder {
                center_ne_m: *center_ned_m,
                radius_m: *radius_m,
                top_down_m: -height_m,
                bottom_down_m: 0.0,
            });
        }
        ObstacleSection::Sphere {
            center_ned_m,
            radius_m,
        } => {
            check_ned(&c, "center_ned_m", *center_ned_m)?;
            c.positive("radius_m", *radius_m)?;
            c.within("radius_m", *radius_m, 0.0, MAX_OBSTACLE_SIZE_M)?;
            out.push(Obstacle::Sphere {
                center_ned_m: Vector3::from(*center_ned_m),
                radius_m: *radius_m,
            });
        }
        ObstacleSection::Geojson { file: name } => {
            let path = base.join(name);
            let text = read_file(&path)?;
            let buildings = from_geojson(&text, frame, 0.0).map_err(|e| {
                ConfigError::invalid(
                    file,
                    format!("{key}.file"),
                    format!("{}: {e}", path.display()),
                )
            })?;
            out.extend(buildings);
        }
    }
    Ok(())
}
