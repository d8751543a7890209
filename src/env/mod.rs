//! The environment the vehicles live in: geodesy and the world bound now;
//! atmosphere, wind and terrain as they are built.

pub mod atmosphere;
pub mod bounds;
pub mod geodesy;
pub mod turbulence;
pub mod wind;

/// Unix time of simulated t = 0 unless the scenario's `[sim] epoch_unix_s` says otherwise:
/// 2026-01-01T00:00:00Z. SYSTEM_TIME carries this epoch plus simulated time.
pub const DEFAULT_EPOCH_UNIX_S: u64 = 1_767_225_600;
