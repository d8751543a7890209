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
