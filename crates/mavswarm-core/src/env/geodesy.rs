//! WGS-84 geodesy: conversions between geodetic coordinates and the local
//! NED tangent plane at home, exact through ECEF (no flat-earth shortcut).

use crate::math::{Matrix3, Real, Vector3};

const WGS84_A_M: Real = 6_378_137.0;
const WGS84_F: Real = 1.0 / 298.257_223_563;

/// A geodetic position: latitude and longitude in degrees, altitude above
/// mean sea level in metres (the WGS-84 ellipsoid height is used for it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoPoint {
    /// Latitude, degrees north (typical 47.397742).
    pub lat_deg: Real,
    /// Longitude, degrees east (typical 8.545594).
    pub lon_deg: Real,
    /// Altitude above mean sea level, metres (typical 488.0).
    pub alt_msl_m: Real,
}

fn e2() -> Real {
    WGS84_F * (2.0 - WGS84_F)
}

fn to_ecef(p: &GeoPoint) -> Vector3 {
    let (lat, lon) = (p.lat_deg.to_radians(), p.lon_deg.to_radians());
    let n = WGS84_A_M / (1.0 - e2() * lat.sin().powi(2)).sqrt();
    Vector3::new(
        (n + p.alt_msl_m) * lat.cos() * lon.cos(),
        (n + p.alt_msl_m) * lat.cos() * lon.sin(),
        (n * (1.0 - e2()) + p.alt_msl_m) * lat.sin(),
    )
}

fn from_ecef(x: &Vector3) -> GeoPoint {
    // Iterative solution; converges to sub-millimetre in a few iterations.
    let lon = x.y.atan2(x.x);
    let p = (x.x * x.x + x.y * x.y).sqrt();
    let mut lat = x.z.atan2(p * (1.0 - e2()));
    let mut h = 0.0;
    for _ in 0..6 {
        let n = WGS84_A_M / (1.0 - e2() * lat.sin().powi(2)).sqrt();
        h = p / lat.cos() - n;
        lat = x.z.atan2(p * (1.0 - e2() * n / (n + h)));
    }
    GeoPoint {
        lat_deg: lat.to_degrees(),
        lon_deg: lon.to_degrees(),
        alt_msl_m: h,
    }
}

/// A local tangent plane (NED) anchored at a reference point.
#[derive(Debug, Clone, Copy)]
pub struct LocalFrame {
    origin: GeoPoint,
    origin_ecef: Vector3,
    /// Rotation ECEF → NED.
    r_ned_ecef: Matrix3,
}

impl LocalFrame {
    /// The NED frame whose origin is `origin`.
    pub fn new(origin: GeoPoint) -> Self {
        let (lat, lon) = (origin.lat_deg.to_radians(), origin.lon_deg.to_radians());
        let (sl, cl, so, co) = (lat.sin(), lat.cos(), lon.sin(), lon.cos());
        let r_ned_ecef = Matrix3::new(
            -sl * co,
            -sl * so,
            cl, //
            -so,
            co,
            0.0, //
            -cl * co,
            -cl * so,
            -sl,
        );
        Self {
            origin,
            origin_ecef: to_ecef(&origin),
            r_ned_ecef,
        }
    }

    /// The origin of this frame.
    pub fn origin(&self) -> GeoPoint {
        self.origin
    }

    /// The geodetic position of a NED point (metres).
    pub fn to_geo(&self, pos_ned_m: &Vector3) -> GeoPoint {
        from_ecef(&(self.origin_ecef + self.r_ned_ecef.transpose() * pos_ned_m))
    }

    /// The NED position (metres) of a geodetic point.
    pub fn to_ned(&self, p: &GeoPoint) -> Vector3 {
        self.r_ned_ecef * (to_ecef(p) - self.origin_ecef)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_sub_millimetre() {
        let home = GeoPoint {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_msl_m: 488.0,
        };
        let f = LocalFrame::new(home);
        for ned in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(100.0, -50.0, -20.0),
            Vector3::new(-2500.0, 4000.0, -300.0),
        ] {
            let back = f.to_ned(&f.to_geo(&ned));
            assert!((back - ned).norm() < 1e-3, "{ned} -> {back}");
        }
    }

    #[test]
    fn one_degree_of_latitude_is_about_111_km() {
        let f = LocalFrame::new(GeoPoint {
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_msl_m: 0.0,
        });
        let n = f.to_ned(&GeoPoint {
            lat_deg: 1.0,
            lon_deg: 0.0,
            alt_msl_m: 0.0,
        });
        // The tangent-plane north is the chord, a few metres short of the
        // 110 574 m meridian arc.
        assert!((n.x - 110_574.0).abs() < 10.0, "{n}");
        // Down grows as the surface curves away.
        assert!(n.z > 900.0 && n.z < 1000.0, "{n}");
    }

    #[test]
    fn up_is_minus_down() {
        let home = GeoPoint {
            lat_deg: -33.0,
            lon_deg: 151.0,
            alt_msl_m: 10.0,
        };
        let f = LocalFrame::new(home);
        let g = f.to_geo(&Vector3::new(0.0, 0.0, -25.0));
        assert!((g.alt_msl_m - 35.0).abs() < 1e-6);
        assert!((g.lat_deg - home.lat_deg).abs() < 1e-9);
    }
}
