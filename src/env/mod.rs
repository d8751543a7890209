//! The environment the vehicles live in: geodesy now; atmosphere, wind and
//! terrain as they are built.

pub mod geodesy;
pub mod wind;
