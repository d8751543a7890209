//! Geofences: inclusion and exclusion zones (polygons or circles in local
//! north/east metres) and a maximum altitude above home.
//!
//! The rule is PX4's (`Geofence::checkPolygons`): a position is inside the
//! fence when it is inside at least one inclusion zone (or there is none),
//! outside every exclusion zone, and not above the maximum altitude.
//! ArduPilot differs in one point, stated here and not emulated: with
//! several inclusion zones it requires the vehicle to be inside all of
//! them (their intersection).
//!
//! Pure geometry: the protocol items and the scenario keys that describe a
//! fence are turned into a [`Fence`] by the vehicle's mission module and the
//! scenario edge. A check costs one bounding-box test per zone, and the
//! point-in-polygon test only for the zones whose box holds the point.

use crate::env::water::{GeometryError, Polygon};
use crate::math::{Real, Vector3};

/// Most zones a fence may have (inclusions and exclusions together).
pub const MAX_FENCE_ZONES: usize = 10_000;

/// One zone of a fence, in local north/east metres (all altitudes).
#[derive(Debug, Clone, PartialEq)]
pub enum Zone {
    /// A polygon (even-odd rule).
    Polygon(Polygon),
    /// A circle.
    Circle {
        /// The centre `[north, east]`, m.
        center_ne_m: [Real; 2],
        /// The radius, m (> 0).
        radius_m: Real,
    },
}

impl Zone {
    /// A circle zone.
    ///
    /// # Errors
    /// [`GeometryError::BadValue`] for a centre that is not finite or a
    /// radius that is not finite and positive.
    pub fn circle(center_ne_m: [Real; 2], radius_m: Real) -> Result<Self, GeometryError> {
        if !(center_ne_m[0].is_finite() && center_ne_m[1].is_finite()) {
            return Err(GeometryError::BadValue {
                what: "fence circle centre",
                value: if center_ne_m[0].is_finite() {
                    center_ne_m[1]
                } else {
                    center_ne_m[0]
                },
                expected: "a finite number of metres",
            });
        }
        if !(radius_m.is_finite() && radius_m > 0.0) {
            return Err(GeometryError::BadValue {
                what: "fence circle radius",
                value: radius_m,
                expected: "a finite radius > 0 m",
            });
        }
        Ok(Self::Circle {
            center_ne_m,
            radius_m,
        })
    }

    /// True when `(north_m, east_m)` is inside the zone.
    pub fn contains(&self, north_m: Real, east_m: Real) -> bool {
        match self {
            Self::Polygon(p) => p.contains(north_m, east_m),
            Self::Circle {
                center_ne_m: c,
                radius_m,
            } => {
                let (dn, de) = (north_m - c[0], east_m - c[1]);
                dn * dn + de * de <= radius_m * radius_m
            }
        }
    }

    /// Distance (m) from `(north_m, east_m)` to the zone's boundary, inside
    /// or out.
    pub fn distance_to_edge_m(&self, north_m: Real, east_m: Real) -> Real {
        match self {
            Self::Polygon(p) => p.distance_to_edge_m(north_m, east_m),
            Self::Circle {
                center_ne_m: c,
                radius_m,
            } => ((north_m - c[0]).hypot(east_m - c[1]) - radius_m).abs(),
        }
    }
}

/// Which limit a position breaks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Breach {
    /// Outside every inclusion zone.
    OutsideInclusion,
    /// Inside an exclusion zone.
    InsideExclusion {
        /// Its index in [`Fence::exclusions`].
        index: usize,
    },
    /// Above the maximum altitude.
    AboveMaxAltitude {
        /// The altitude above home, m.
        alt_m: Real,
        /// The limit, m.
        max_alt_m: Real,
    },
}

impl Breach {
    /// A few words for the operator (`outside inclusion`, `above 30 m`…;
    /// at most 24 characters for altitudes below 10¹⁸ m).
    pub fn describe(&self) -> String {
        match self {
            Self::OutsideInclusion => "outside inclusion".into(),
            Self::InsideExclusion { index } => format!("inside exclusion {index}"),
            Self::AboveMaxAltitude { max_alt_m, .. } => format!("above {max_alt_m:.0} m"),
        }
    }
}

/// A geofence: where the vehicle may fly.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Fence {
    /// Zones the vehicle must be inside (at least one of them; none: no
    /// horizontal limit of this kind).
    pub inclusions: Vec<Zone>,
    /// Zones the vehicle must stay out of.
    pub exclusions: Vec<Zone>,
    /// The highest the vehicle may be above home, m (None: no limit).
    pub max_alt_m: Option<Real>,
}

impl Fence {
    /// True when the fence limits nothing (no zone, no altitude limit).
    pub fn is_empty(&self) -> bool {
        self.inclusions.is_empty() && self.exclusions.is_empty() && self.max_alt_m.is_none()
    }

    /// True when the fence has a zone.
    pub fn has_zones(&self) -> bool {
        !(self.inclusions.is_empty() && self.exclusions.is_empty())
    }

    /// The limit `pos_ned_m` (NED m) breaks, if any: the altitude first
    /// (above home, whose NED position is `home_ned_m`), then the
    /// exclusion zones, then the inclusion zones.
    pub fn breach(&self, pos_ned_m: &Vector3, home_ned_m: &Vector3) -> Option<Breach> {
        if let Some(max_alt_m) = self.max_alt_m {
            let alt_m = home_ned_m.z - pos_ned_m.z;
            if alt_m > max_alt_m {
                return Some(Breach::AboveMaxAltitude { alt_m, max_alt_m });
            }
        }
        let (n, e) = (pos_ned_m.x, pos_ned_m.y);
        if let Some(index) = self.exclusions.iter().position(|z| z.contains(n, e)) {
            return Some(Breach::InsideExclusion { index });
        }
        if !self.inclusions.is_empty() && !self.inclusions.iter().any(|z| z.contains(n, e)) {
            return Some(Breach::OutsideInclusion);
        }
        None
    }

    /// The zone count, checked against [`MAX_FENCE_ZONES`].
    ///
    /// # Errors
    /// [`GeometryError::TooMany`] beyond the cap.
    pub fn check_size(&self) -> Result<(), GeometryError> {
        let found = self.inclusions.len() + self.exclusions.len();
        if found > MAX_FENCE_ZONES {
            return Err(GeometryError::TooMany {
                what: "fence zones",
                found,
                max: MAX_FENCE_ZONES,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(n0: Real, e0: Real, side: Real) -> Zone {
        Zone::Polygon(
            Polygon::new(vec![
                [n0, e0],
                [n0 + side, e0],
                [n0 + side, e0 + side],
                [n0, e0 + side],
            ])
            .expect("square"),
        )
    }

    #[test]
    fn circles_contain_their_inside_and_measure_the_edge() {
        let c = Zone::circle([10.0, 0.0], 5.0).expect("circle");
        assert!(c.contains(10.0, 4.9));
        assert!(!c.contains(10.0, 5.1));
        assert!((c.distance_to_edge_m(10.0, 8.0) - 3.0).abs() < 1e-12);
        assert!(Zone::circle([0.0, 0.0], 0.0).is_err());
        assert!(Zone::circle([Real::NAN, 0.0], 1.0).is_err());
    }

    #[test]
    fn inside_any_inclusion_is_inside_px4_rule() {
        let f = Fence {
            inclusions: vec![
                Zone::circle([0.0, 0.0], 20.0).unwrap(),
                square(100.0, 100.0, 10.0),
            ],
            ..Fence::default()
        };
        let home = Vector3::zeros();
        assert_eq!(f.breach(&Vector3::new(5.0, 5.0, -10.0), &home), None);
        assert_eq!(f.breach(&Vector3::new(105.0, 105.0, -10.0), &home), None);
        assert_eq!(
            f.breach(&Vector3::new(40.0, 0.0, -10.0), &home),
            Some(Breach::OutsideInclusion)
        );
    }

    #[test]
    fn exclusions_and_the_altitude_limit_are_breaches() {
        let f = Fence {
            exclusions: vec![square(10.0, -5.0, 10.0)],
            max_alt_m: Some(30.0),
            ..Fence::default()
        };
        let home = Vector3::new(0.0, 0.0, -2.0);
        assert_eq!(f.breach(&Vector3::new(0.0, 0.0, -10.0), &home), None);
        assert_eq!(
            f.breach(&Vector3::new(15.0, 0.0, -10.0), &home),
            Some(Breach::InsideExclusion { index: 0 })
        );
        // 33 m above a home 2 m up: 31 m above home.
        match f.breach(&Vector3::new(0.0, 0.0, -33.0), &home) {
            Some(Breach::AboveMaxAltitude { alt_m, max_alt_m }) => {
                assert!((alt_m - 31.0).abs() < 1e-12 && max_alt_m == 30.0);
            }
            b => panic!("{b:?}"),
        }
        assert_eq!(f.breach(&Vector3::new(0.0, 0.0, -31.0), &home), None);
        assert!(!f.is_empty() && f.has_zones());
        assert!(Fence::default().is_empty());
    }
}
