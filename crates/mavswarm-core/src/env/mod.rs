//! The environment the vehicles live in: geodesy, the world bound, the
//! atmosphere, wind and turbulence, geofences,
//! and the geometry of the ground, the water and the obstacles (pure: the
//! parsers take text or bytes, the scenario edge reads the files).

pub mod atmosphere;
pub mod bounds;
pub mod broadphase;
pub mod fence;
pub mod geodesy;
pub mod obstacles;
pub mod terrain;
pub mod turbulence;
pub mod water;
pub mod wind;

/// Unix time of simulated t = 0 unless the scenario's `[sim] epoch_unix_s` says otherwise:
/// 2026-01-01T00:00:00Z. SYSTEM_TIME carries this epoch plus simulated time.
pub const DEFAULT_EPOCH_UNIX_S: u64 = 1_767_225_600;

use serde::Deserialize;

use crate::math::Real;

/// What a collision with another vehicle or an obstacle does
/// (`[collisions] response`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollisionResponse {
    /// The vehicle stops where it hit, disarms, reports MAV_STATE_EMERGENCY
    /// and stays down until it is reset or teleported.
    Crash,
    /// The collision is an event and a STATUSTEXT; the vehicle flies on.
    #[default]
    Report,
}

/// The collision settings of a scenario (`[collisions]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionConfig {
    /// Vehicle–vehicle and vehicle–obstacle checks at all (false: only
    /// terrain and water contact apply).
    pub enabled: bool,
    /// What a collision with a vehicle or an obstacle does.
    pub response: CollisionResponse,
    /// An aircraft meeting the ground or the water faster than this
    /// (the speed into the surface), m/s, crashes (0.5 … 100).
    pub impact_speed_mps: Real,
    /// Vehicle pairs are checked at this rate, Hz (1 … 1000; at most the
    /// physics rate): the broad phase is the costly part with thousands
    /// of vehicles.
    pub check_rate_hz: Real,
}

impl Default for CollisionConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            response: CollisionResponse::Report,
            impact_speed_mps: 3.0,
            check_rate_hz: 50.0,
        }
    }
}

/// Range of [`CollisionConfig::impact_speed_mps`], m/s.
pub const IMPACT_SPEED_RANGE_MPS: (Real, Real) = (0.5, 100.0);
/// Range of [`CollisionConfig::check_rate_hz`], Hz.
pub const CHECK_RATE_RANGE_HZ: (Real, Real) = (1.0, 1000.0);

/// The static world around the fleet: the ground, the water and the
/// obstacles, and how contact with them and between vehicles is handled.
/// Shared read-only by the world's clones.
#[derive(Debug, Clone, Default)]
pub struct Environment {
    /// The ground: `None` keeps each vehicle's home height as flat ground
    /// (the default); a height map or a flat level otherwise.
    pub terrain: Option<terrain::Terrain>,
    /// Water areas (boats stay on them, rovers off them).
    pub water: water::Water,
    /// Obstacles.
    pub obstacles: obstacles::Obstacles,
    /// Collision settings.
    pub collisions: CollisionConfig,
}

impl Environment {
    /// The ground under local `north_m`, `east_m` as NED down, m, and its
    /// slope (d down / d north, d down / d east), when a terrain is set.
    pub fn ground_at(
        &self,
        frame: &geodesy::LocalFrame,
        north_m: Real,
        east_m: Real,
    ) -> Option<(Real, (Real, Real))> {
        let t = self.terrain.as_ref()?;
        let down = frame.origin().alt_msl_m - t.height_msl_m(north_m, east_m);
        let n = t.normal_ned(north_m, east_m);
        // The normal points up (negative down): the slope of down is
        // −n_h / |n_z| … with n = (−∂h/∂n, −∂h/∂e, −1)/|·| for height h,
        // d(down)/d(north) = −∂h/∂n = n.x / (−n.z).
        let nz = (-n.z).max(1e-6);
        Some((down, (n.x / nz, n.y / nz)))
    }
}
