//! The environment the vehicles live in: geodesy and the world bound now;
//! atmosphere, wind and terrain as they are built.

pub mod bounds;
pub mod geodesy;
pub mod wind;
