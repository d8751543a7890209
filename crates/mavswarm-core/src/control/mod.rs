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
mod quat;

/// An attitude target: attitude and/or body rates
/// with a collective thrust.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeTarget {
    /// Attitude, body → NED (None: rates only).
    pub attitude: Option<crate::math::UnitQuaternion>,
    /// Body rates, FRD, rad/s (None: attitude only).
    pub rates_frd_radps: Option<crate::math::Vector3>,
    /// Collective thrust or throttle, 0..1.
    pub thrust: crate::math::Real,
}
