//! The fixed-step integrator, kept apart from the equations of motion.
//!
//! A model implements [`Dynamics`] (state, input → derivative); [`rk4_step`]
//! advances any such model by one classic fourth-order Runge–Kutta step. The
//! input is held constant over the step (zero-order hold).

use crate::math::Real;

/// A state that can be advanced along a derivative of the same shape.
pub trait OdeState: Clone {
    /// `self + h · deriv`.
    fn add_scaled(&self, deriv: &Self, h: Real) -> Self;
    /// Projects the state back onto its manifold after a step (for example,
    /// renormalises a quaternion). The default does nothing.
    fn project(&mut self) {}
}

/// Equations of motion: the derivative of a state under a held input.
pub trait Dynamics {
    /// The integrated state.
    type State: OdeState;
    /// The input, held over a step.
    type Input;
    /// d(state)/dt at `state` under `input`.
    fn derivative(&self, state: &Self::State, input: &Self::Input) -> Self::State;
}

/// One RK4 step of length `dt_s`, followed by [`OdeState::project`].
///
/// # Example
/// ```
/// use mavswarm::model::{Dynamics, OdeState, rk4_step};
/// #[derive(Clone)]
/// struct X(f64);
/// impl OdeState for X {
///     fn add_scaled(&self, d: &Self, h: f64) -> Self { X(self.0 + h * d.0) }
/// }
/// struct Decay;
/// impl Dynamics for Decay {
///     type State = X;
///     type Input = ();
///     fn derivative(&self, s: &X, _: &()) -> X { X(-s.0) }
/// }
/// let x1 = rk4_step(&Decay, &X(1.0), &(), 0.1);
/// assert!((x1.0 - (-0.1f64).exp()).abs() < 1e-6);
/// ```
pub fn rk4_step<D: Dynamics>(
    model: &D,
    state: &D::State,
    input: &D::Input,
    dt_s: Real,
) -> D::State {
    let k1 = model.derivative(state, input);
    let k2 = model.derivative(&state.add_scaled(&k1, 0.5 * dt_s), input);
    let k3 = model.derivative(&state.add_scaled(&k2, 0.5 * dt_s), input);
    let k4 = model.derivative(&state.add_scaled(&k3, dt_s), input);
    let mut next = state
        .add_scaled(&k1, dt_s / 6.0)
        .add_scaled(&k2, dt_s / 3.0)
        .add_scaled(&k3, dt_s / 3.0)
        .add_scaled(&k4, dt_s / 6.0);
    next.project();
    next
}
