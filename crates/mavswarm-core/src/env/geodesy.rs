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

/// The geodetic point of an ECEF position. Latitude is the fixed point of
/// φ = atan2(z, p − e²·N(φ)·cos φ) (p the distance from the axis), iterated
/// on D = p − e²·N·cos φ itself: with cos φ = D / r and sin φ = z / r
/// (r = √(D² + z²)), e²·N·cos φ = e²·a·D / √(D² + (1 − e²)·z²), so each
/// step is a square root and a division, without trigonometry. Each step
/// gains a factor of about e² (0.0067), so six steps from D = p·(1 − e²)
/// leave under 1e-15 of relative error; then one `atan2` for the latitude
/// and the height from p·cos φ + z·sin φ − a·√(1 − e²·sin² φ), which holds
/// at the poles too.
fn from_ecef(x: &Vector3) -> GeoPoint {
    let e2 = e2();
    let lon = x.y.atan2(x.x);
    let p = (x.x * x.x + x.y * x.y).sqrt();
    let z = x.z;
    let z2_b = (1.0 - e2) * z * z;
    let mut d = p * (1.0 - e2);
    for _ in 0..6 {
        let q = (d * d + z2_b).sqrt();
        if q > 0.0 {
            d = p - e2 * WGS84_A_M * d / q;
        }
    }
    let r = (d * d + z * z).sqrt();
    let (sin_lat, cos_lat) = if r > 0.0 { (z / r, d / r) } else { (0.0, 1.0) };
    GeoPoint {
        lat_deg: z.atan2(d).to_degrees(),
        lon_deg: lon.to_degrees(),
        alt_msl_m: p * cos_lat + z * sin_lat - WGS84_A_M * (1.0 - e2 * sin_lat * sin_lat).sqrt(),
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

    /// The iteration of the textbook form (φ from atan2, h from p / cos φ
    /// − N, sines and cosines each step), the reference of
    /// [`from_ecef`].
    fn from_ecef_textbook(x: &Vector3) -> GeoPoint {
        let lon = x.y.atan2(x.x);
        let p = (x.x * x.x + x.y * x.y).sqrt();
        let mut lat = x.z.atan2(p * (1.0 - e2()));
        let mut h = 0.0;
        for _ in 0..10 {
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

    /// Over the globe (every latitude to ±89.9°, heights from −500 m to
    /// 30 km), the trigonometry-free iteration gives the textbook's point to
    /// 1e-13 degrees (about 10 nm) and 1e-8 m, and at the poles
    /// themselves ±90° and the right height.
    #[test]
    fn from_ecef_equals_the_textbook_iteration() {
        for i in 0..=360 {
            for &h in &[-500.0, 0.0, 488.0, 3000.0, 30_000.0] {
                let lat = -89.9 + 179.8 * Real::from(i) / 360.0;
                let lon = -180.0 + Real::from(i) * 0.997;
                let g = GeoPoint {
                    lat_deg: lat,
                    lon_deg: lon,
                    alt_msl_m: h,
                };
                let x = to_ecef(&g);
                let (a, b) = (from_ecef(&x), from_ecef_textbook(&x));
                assert!((a.lat_deg - b.lat_deg).abs() < 1e-13, "{g:?}: {a:?} {b:?}");
                assert!((a.lon_deg - b.lon_deg).abs() < 1e-13, "{g:?}: {a:?} {b:?}");
                assert!(
                    (a.alt_msl_m - b.alt_msl_m).abs() < 1e-8,
                    "{g:?}: {a:?} {b:?}"
                );
                assert!((a.lat_deg - lat).abs() < 1e-10 && (a.alt_msl_m - h).abs() < 1e-6);
            }
        }
        for sign in [1.0, -1.0] {
            let pole = to_ecef(&GeoPoint {
                lat_deg: 90.0 * sign,
                lon_deg: 0.0,
                alt_msl_m: 100.0,
            });
            let g = from_ecef(&Vector3::new(0.0, 0.0, pole.z));
            assert_eq!(g.lat_deg, 90.0 * sign);
            assert!((g.alt_msl_m - 100.0).abs() < 1e-6, "{g:?}");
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
