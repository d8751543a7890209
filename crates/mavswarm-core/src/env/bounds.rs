//! The world bound: where positions, homes and targets may be. Every value
//! that comes in from a peer, a request or a file is checked against it
//! before it reaches the state, so that no vehicle can be sent to infinity
//! (or to a latitude of 214°).
//!
//! | quantity | range |
//! | --- | --- |
//! | north, east from home | ±[`HORIZONTAL_M`] (1000 km) |
//! | down from home | −[`ALT_MAX_M`] … −[`ALT_MIN_M`] (up to 100 km up, 1 km below) |
//! | altitude (MSL or relative) | [`ALT_MIN_M`] … [`ALT_MAX_M`] |
//! | latitude | −90° … 90° |
//! | longitude | −180° … 180° |

use crate::math::{Real, Vector3};

/// Largest north or east distance from home, metres.
pub const HORIZONTAL_M: Real = 1.0e6;
/// Lowest altitude, metres (MSL, or relative to home: the same bound).
pub const ALT_MIN_M: Real = -1.0e3;
/// Highest altitude, metres.
pub const ALT_MAX_M: Real = 1.0e5;
/// Largest speed any setpoint or state may carry, m/s.
pub const SPEED_MAX_MPS: Real = 1.0e3;

/// Why a value is outside the world bound: a sentence naming the range.
pub type BoundError = String;

/// Checks a NED position from home (metres).
///
/// # Errors
/// A sentence naming the component and the range.
pub fn check_ned(pos_ned_m: &Vector3) -> Result<(), BoundError> {
    for (name, v) in [("north", pos_ned_m.x), ("east", pos_ned_m.y)] {
        if !(v.is_finite() && v.abs() <= HORIZONTAL_M) {
            return Err(format!(
                "{name} {v} m is outside the world (±{HORIZONTAL_M} m from home)"
            ));
        }
    }
    check_alt(-pos_ned_m.z).map_err(|_| {
        format!(
            "down {} m is outside the world ({} to {} m)",
            pos_ned_m.z, -ALT_MAX_M, -ALT_MIN_M
        )
    })
}

/// Checks an altitude (MSL or relative), metres.
///
/// # Errors
/// A sentence naming the range.
pub fn check_alt(alt_m: Real) -> Result<(), BoundError> {
    if alt_m.is_finite() && (ALT_MIN_M..=ALT_MAX_M).contains(&alt_m) {
        Ok(())
    } else {
        Err(format!(
            "altitude {alt_m} m is outside the world ({ALT_MIN_M} to {ALT_MAX_M} m)"
        ))
    }
}

/// Checks a latitude and longitude, degrees.
///
/// # Errors
/// A sentence naming the coordinate and the range.
pub fn check_lat_lon(lat_deg: Real, lon_deg: Real) -> Result<(), BoundError> {
    if !(lat_deg.is_finite() && lat_deg.abs() <= 90.0) {
        return Err(format!("latitude {lat_deg}° is outside −90° … 90°"));
    }
    if !(lon_deg.is_finite() && lon_deg.abs() <= 180.0) {
        return Err(format!("longitude {lon_deg}° is outside −180° … 180°"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_refuse_the_far_and_the_non_finite() {
        assert!(check_ned(&Vector3::new(10.0, -20.0, -30.0)).is_ok());
        assert!(check_ned(&Vector3::new(1e39, 0.0, 0.0)).is_err());
        assert!(check_ned(&Vector3::new(0.0, Real::INFINITY, 0.0)).is_err());
        assert!(check_ned(&Vector3::new(0.0, 0.0, -3.4e38)).is_err());
        assert!(check_alt(Real::NAN).is_err());
        assert!(check_lat_lon(47.4, 8.5).is_ok());
        assert!(check_lat_lon(91.0, 0.0).is_err());
        assert!(check_lat_lon(0.0, 1000.0).is_err());
    }
}
