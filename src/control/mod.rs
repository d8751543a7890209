//! Autopilots, pure: discrete controllers that map a reference and the
//! current state to actuator commands. They run at their own rate; the
//! command a controller computes at one tick acts from the next physics tick.

pub mod fixed_wing;
/// Ground and surface vehicles: guidance, speed and yaw-rate loops.
pub mod ground;
pub mod guidance;
pub mod mixer;
pub mod multirotor;
pub mod pid;
