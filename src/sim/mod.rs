//! The clock and the runner: simulated time in fixed physics steps, mapped
//! to wall time (real time, or accelerated with a speed factor). The only
//! place that reads the wall clock.

pub mod batch;
pub mod runner;
pub mod script;

pub use runner::{RunOptions, RunReport, Runner};
