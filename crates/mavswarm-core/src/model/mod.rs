//! Vehicle dynamics, pure: equations of motion as functions from state and
//! input to the state derivative, and the fixed-step integrator that advances
//! them. Nothing here knows about autopilots, modes or MAVLink.

pub mod fixed_wing;
pub mod ground;
pub mod integrator;
pub mod lanes;
pub mod multirotor;
pub mod rigid_body;
pub mod surface;

pub use integrator::{Dynamics, OdeState, rk4_step, rk4_step_varying};
pub use rigid_body::{RigidBody, RigidBodyState};
