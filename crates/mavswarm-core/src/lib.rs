//! mavswarm's pure, deterministic core: the vehicle models and their
//! equations of motion, the autopilots, the parameters, the environment
//! and the world that steps a fleet. It reads no clock, opens no socket or
//! file and knows no MAVLink number: its `Cargo.toml` lists no crate that
//! could (the layer rule, kept by the compiler). The `mavswarm` crate
//! re-exports these modules under the same paths and adds the edges:
//! MAVLink links, scenarios, the runner and the command line.

pub mod control;
pub mod env;
pub mod math;
pub mod model;
pub mod params;
pub mod stream;
pub mod vehicle;
pub mod world;
