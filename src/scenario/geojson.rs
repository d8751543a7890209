//! Building footprints from GeoJSON, read at the edge: the text is parsed
//! here and the core gets plain prisms ([`Obstacle::Prism`] over a
//! [`Polygon`] in the local frame).

use serde_json::Value;

use crate::env::geodesy::LocalFrame;
use crate::env::obstacles::{Obstacle, ObstacleError};
use crate::env::water::{GeometryError, Polygon};
use crate::math::Real;

/// Most features in a GeoJSON text.
pub const MAX_GEOJSON_FEATURES: usize = 100_000;
/// Most vertices over all features of a GeoJSON text.
pub const MAX_GEOJSON_VERTICES: usize = 2_000_000;
/// Tallest building height a GeoJSON feature may give, metres.
pub const MAX_BUILDING_HEIGHT_M: Real = 2000.0;
/// Height of one storey when a feature gives `building:levels` only, metres.
pub const LEVEL_HEIGHT_M: Real = 3.0;

/// Why a GeoJSON text was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeoJsonError {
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
    /// Beyond a cap, or a ground that is not finite.
    #[error(transparent)]
    Obstacle(#[from] ObstacleError),
}

/// A height property: a number, or a string holding one (an optional
/// trailing `m` is allowed).
fn number_property(v: &Value) -> Option<Real> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => {
            let s = s.trim();
            s.strip_suffix('m').unwrap_or(s).trim().parse().ok()
        }
        _ => None,
    }
}

/// A feature's `(height, min_height)`, metres, checked; the reason it is
/// refused otherwise.
fn feature_heights(props: &Value) -> Result<(Real, Real), String> {
    let height = match props.get("height") {
        Some(v) => {
            number_property(v).ok_or_else(|| format!("`height` {v} is not a number of metres"))?
        }
        None => match props.get("building:levels") {
            Some(v) => {
                number_property(v)
                    .ok_or_else(|| format!("`building:levels` {v} is not a number"))?
                    * LEVEL_HEIGHT_M
            }
            None => return Err("no `height` (or `building:levels`) property".to_string()),
        },
    };
    let min_height = match props.get("min_height") {
        Some(v) => number_property(v)
            .ok_or_else(|| format!("`min_height` {v} is not a number of metres"))?,
        None => 0.0,
    };
    if !(height.is_finite()
        && height <= MAX_BUILDING_HEIGHT_M
        && min_height >= 0.0
        && height > min_height)
    {
        return Err(format!(
            "height {height} m over min_height {min_height} m: expected 0 ≤ min_height < height ≤ {MAX_BUILDING_HEIGHT_M}"
        ));
    }
    Ok((height, min_height))
}

/// A feature's polygons (each a list of rings); the reason it is refused
/// when its geometry is not a Polygon or MultiPolygon.
fn feature_polygons(f: &Value) -> Result<Vec<&Value>, String> {
    let geometry = f.get("geometry").unwrap_or(&Value::Null);
    let coords = geometry.get("coordinates");
    match (geometry.get("type").and_then(Value::as_str), coords) {
        (Some("Polygon"), Some(c)) => Ok(vec![c]),
        (Some("MultiPolygon"), Some(Value::Array(ps))) => Ok(ps.iter().collect()),
        (t, _) => Err(format!(
            "geometry {} is not a Polygon or MultiPolygon with coordinates",
            t.unwrap_or("(none)")
        )),
    }
}

/// A ring's positions as `[latitude, longitude]` degrees.
fn ring_lat_lon(ring: &[Value]) -> Result<Vec<[Real; 2]>, String> {
    ring.iter()
        .map(|pos| match pos.as_array().map(Vec::as_slice) {
            Some([lon, lat, ..]) => match (lon.as_f64(), lat.as_f64()) {
                (Some(lon), Some(lat)) => Ok([lat, lon]),
                _ => Err(format!("position {pos} is not [longitude, latitude]")),
            },
            _ => Err(format!("position {pos} is not [longitude, latitude]")),
        })
        .collect()
}

/// The root's `features`, within [`MAX_GEOJSON_FEATURES`].
fn features_of(root: &Value) -> Result<&[Value], GeoJsonError> {
    if root.get("type").and_then(Value::as_str) != Some("FeatureCollection") {
        return Err(GeoJsonError::NotFeatureCollection);
    }
    let Some(Value::Array(features)) = root.get("features") else {
        return Err(GeoJsonError::NotFeatureCollection);
    };
    if features.len() > MAX_GEOJSON_FEATURES {
        return Err(ObstacleError::TooMany {
            what: "GeoJSON features",
            found: features.len(),
            max: MAX_GEOJSON_FEATURES,
        }
        .into());
    }
    Ok(features)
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
/// [`GeoJsonError::Json`], [`GeoJsonError::NotFeatureCollection`],
/// [`GeoJsonError::Feature`] (naming the feature and what is wrong),
/// [`ObstacleError::TooMany`] beyond [`MAX_GEOJSON_FEATURES`] features or
/// [`MAX_GEOJSON_VERTICES`] vertices.
pub fn from_geojson(
    text: &str,
    frame: &LocalFrame,
    ground_down_m: Real,
) -> Result<Vec<Obstacle>, GeoJsonError> {
    let root: Value = serde_json::from_str(text).map_err(|e| GeoJsonError::Json(e.to_string()))?;
    let features = features_of(&root)?;
    if !ground_down_m.is_finite() {
        return Err(ObstacleError::Shape {
            index: 0,
            source: GeometryError::BadValue {
                what: "ground (down, m)",
                value: ground_down_m,
                expected: "a finite number",
            },
        }
        .into());
    }
    let mut out = Vec::new();
    let mut vertices = 0usize;
    for (index, f) in features.iter().enumerate() {
        let bad = |reason: String| GeoJsonError::Feature { index, reason };
        let props = f.get("properties").unwrap_or(&Value::Null);
        let (height, min_height) = feature_heights(props).map_err(bad)?;
        for p in feature_polygons(f).map_err(bad)? {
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
                }
                .into());
            }
            let lat_lon = ring_lat_lon(ring).map_err(bad)?;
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
    use crate::env::obstacles::Obstacles;
    use crate::math::Vector3;

    #[test]
    fn obstacles_from_geojson_buildings() {
        let f = frame();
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
        bad_geojson_is_refused_with_its_error(&f);
    }

    /// Home of the tests: 47° N, 8° E, 400 m.
    fn frame() -> LocalFrame {
        LocalFrame::new(GeoPoint {
            lat_deg: 47.0,
            lon_deg: 8.0,
            alt_msl_m: 400.0,
        })
    }

    /// Malformed GeoJSON, a collection without features, features without
    /// a height, of points, of two vertices or with a floor above the roof
    /// are refused, each with its error.
    fn bad_geojson_is_refused_with_its_error(f: &LocalFrame) {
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
            let e = from_geojson(bad, f, 0.0).expect_err(what);
            let ok = match what {
                "json" => matches!(e, GeoJsonError::Json(_)),
                "collection" => e == GeoJsonError::NotFeatureCollection,
                _ => matches!(e, GeoJsonError::Feature { index: 0, .. }),
            };
            assert!(ok, "{what}: {e}");
        }
    }
}
