//! The clock and the runner: simulated time in fixed physics steps, mapped
//! to wall time (real time, accelerated or slowed with a speed factor,
//! paused, stepped), and the control commands that steer a running world.
//! The only place that reads the wall clock (through a [`WallClock`], so
//! that tests can inject one).

pub mod batch;
pub mod clock;
pub mod control;
pub mod runner;
pub mod scripted;
pub mod tap;
pub mod view;

pub use clock::{ManualClock, Pacer, SystemClock, WallClock};
pub use control::{ClockState, Control, ControlError, ControlHandle};
pub use runner::{Announcer, LiveStats, RunOptions, RunReport, Runner};
