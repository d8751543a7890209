//! Flight, physics, environment, missions, validation and batch
//! determinism: the core and the scenario layer, in-process (and the
//! binary's `batch` for the goldens and the layout).
//!
//! One test binary (`cargo test --release --test flight`; one module per
//! area, `cargo test --release --test flight MODULE::` for one of them), so
//! that the build links a few binaries instead of one per file.

#[path = "../common/mod.rs"]
mod common;

mod battery;
mod determinism;
mod environment;
mod failsafe;
mod faults;
mod fence;
mod fixed_wing;
mod golden;
mod ground;
mod layout;
mod mission;
mod personality;
mod physics;
mod scenario;
mod sensing;
mod sensors;
mod validation;
