//! The fixed-wing model as the RK4 integrator sees it: the step's
//! constants and prepared input ([`Staged`], [`Prepared`]), their
//! derivative, and the step compiled for the SIMD extensions the CPU may
//! have ([`rk4_staged`]).

use super::*;
use crate::model::rigid_body::body_to_ned;
use crate::model::{Dynamics, rk4_step};

/// [`rk4_step`] of a [`Staged`] model, compiled for the SIMD extensions
/// the CPU may have: the VEX encodings of the same IEEE operations (never
/// fused), so the same bits on each, with fewer register moves.
#[multiversion::multiversion(targets("x86_64+avx2+avx", "x86_64+avx"))]
pub(super) fn rk4_staged(
    staged: &Staged<'_>,
    state: &FixedWingState,
    prepared: &Prepared,
    dt_s: Real,
) -> FixedWingState {
    rk4_step(staged, state, prepared, dt_s)
}

/// The model of one step with its constants ([`FixedWingModel::consts`]),
/// the integrator's view of it: the same derivative as
/// [`FixedWingModel`]'s, bit for bit, with the per-step work done once.
pub(super) struct Staged<'a> {
    /// The model.
    pub(super) model: &'a FixedWingModel,
    /// Its constants at this step's density.
    pub(super) k: Consts,
    /// The wind is (+0, +0, +0) ([`is_calm`]).
    pub(super) calm: bool,
}

/// The input of a step as [`Staged`] holds it: the actuators' targets
/// ([`Actuator::target`]) and the wind.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Prepared {
    /// The actuators' targets.
    pub(super) targets: [Real; 4],
    /// The wind, NED, m/s.
    pub(super) wind_ned_mps: Vector3,
}

impl Dynamics for Staged<'_> {
    type State = FixedWingState;
    type Input = Prepared;

    #[inline(always)]
    fn derivative(&self, s: &FixedWingState, input: &Prepared) -> FixedWingState {
        let m = self.model;
        let wind = if self.calm {
            Vector3::zeros()
        } else {
            input.wind_ned_mps
        };
        let (force, moment) = m.forces_moments_with(&self.k, &s.body, &s.surfaces, &wind);
        let a = &m.actuators;
        let t = &input.targets;
        let p = &s.surfaces;
        FixedWingState {
            // The body's derivative inlined into the stage (the same
            // operations as `RigidBody::derivative`).
            body: m
                .body
                .derivative_rotated(&s.body, &body_to_ned(&s.body.quat), &force, &moment),
            surfaces: Surfaces {
                elevator_rad: a[0].rate_to(p.elevator_rad, t[0]),
                aileron_rad: a[1].rate_to(p.aileron_rad, t[1]),
                rudder_rad: a[2].rate_to(p.rudder_rad, t[2]),
                throttle: a[3].rate_to(p.throttle, t[3]),
            },
        }
    }
}

impl Dynamics for FixedWingModel {
    type State = FixedWingState;
    type Input = FixedWingInput;

    fn derivative(&self, s: &FixedWingState, input: &FixedWingInput) -> FixedWingState {
        let (force, moment) = self.forces_moments(&s.body, &s.surfaces, &input.env.wind_ned_mps);
        let a = &self.actuators;
        let c = &input.cmd;
        let p = &s.surfaces;
        FixedWingState {
            body: self.body.derivative(&s.body, &force, &moment),
            surfaces: Surfaces {
                elevator_rad: a[0].rate(p.elevator_rad, c.elevator_rad),
                aileron_rad: a[1].rate(p.aileron_rad, c.aileron_rad),
                rudder_rad: a[2].rate(p.rudder_rad, c.rudder_rad),
                throttle: a[3].rate(p.throttle, c.throttle),
            },
        }
    }
}
