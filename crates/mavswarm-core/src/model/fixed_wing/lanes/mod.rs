//! Fixed-wing physics for several planes at once.
//!
//! [`FixedWingLanes`] holds up to `N` planes' states in structure-of-arrays
//! form (one entry per plane, a "lane") and advances them together by one
//! RK4 step. Each lane goes through exactly the computation of
//! [`rk4_staged`](super::stages::rk4_staged): the same operations in the
//! same order, so a plane's result does not depend on the block it is
//! stepped in or its neighbours (a test checks this bit for bit).
//!
//! Everything runs lane-wise (the forces and moments, the propeller, the
//! rigid body's equations, the actuator lags, the RK4 combinations and the
//! projection; branches as selections), the angles of attack and sideslip
//! and the stall blend with the lane-wise atan, asin and exp of
//! `model::lanes::elementary` that the scalar path takes too. The block of
//! [`LANES`] is compiled for AVX2 and AVX as the multirotors' is.

use std::sync::atomic::{AtomicU64, Ordering};

use multiversion::multiversion;

mod forces;
use forces::AeroRows;

use super::{Consts, FixedWingModel, FixedWingState, Prepared, Surfaces};
use crate::math::Real;
use crate::model::lanes::{
    F, LANES, add_scaled, body_to_ned, cross, normalise_quat, rigid_body_of, rigid_body_rows,
};

/// A key no plane's model had before (1, 2, 3, …; 0 is none), to name a
/// model and its constants in [`FixedWingLanes::push`]. Which key a plane
/// gets changes no result.
pub(crate) fn lanes_key() -> u64 {
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// The rows of a state: NED position (m), FRD velocity (m/s), attitude
/// quaternion (w, i, j, k), FRD rates (rad/s), then the elevator, aileron,
/// rudder and throttle.
const ROWS: usize = 17;
type Rows<const N: usize> = [F<N>; ROWS];
const POS: usize = 0;
const VEL: usize = 3;
const QUAT: usize = 6;
const RATES: usize = 10;
const SURF: usize = 13;

/// Up to `N` planes stepped together: their states, what their step holds
/// constant (actuator targets and limits, wind, mass properties), and
/// their force models' constants.
#[derive(Debug, Clone)]
pub(crate) struct FixedWingLanes<const N: usize> {
    len: usize,
    /// The key of the constants each lane holds (0: none; see `push`).
    keys: [u64; N],
    x: Rows<N>,
    /// The step length, s.
    dt_s: F<N>,
    /// Each lane's wind, NED, m/s (as the scalar step passes it on), and
    /// whether it is calm (`is_calm`: the air vector is the velocity).
    wind: [F<N>; 3],
    calm: [bool; N],
    /// Each lane's stall blend: its sharpness M, stall angle α₀ (rad) and
    /// e^(2 M α₀) ([`Consts`]).
    stall_m: F<N>,
    stall_a0: F<N>,
    stall_e: F<N>,
    /// 1/m and g.
    mass_inv: F<N>,
    gravity: F<N>,
    /// The inertia tensor and its inverse, row by row.
    inertia: [[F<N>; 3]; 3],
    inertia_inv: [[F<N>; 3]; 3],
    /// The diagonals of both, for the lanes whose tensor is diagonal
    /// (`principal`).
    inertia_diag: [F<N>; 3],
    inertia_inv_diag: [F<N>; 3],
    principal: [bool; N],
    /// Per actuator channel (elevator, aileron, rudder, throttle): its
    /// target over the step, whether that target is NaN (hold), and its
    /// limits, lag and rate limit.
    target: [F<N>; 4],
    hold: [[bool; N]; 4],
    min: [F<N>; 4],
    max: [F<N>; 4],
    tau: [F<N>; 4],
    rate_max: [F<N>; 4],
    rate_min: [F<N>; 4],
    /// The force model's coefficients and geometry.
    aero: AeroRows<N>,
}

impl<const N: usize> Default for FixedWingLanes<N> {
    fn default() -> Self {
        let z = F::ZERO;
        Self {
            len: 0,
            keys: [0; N],
            x: [z; ROWS],
            dt_s: z,
            wind: [z; 3],
            calm: [true; N],
            stall_m: z,
            stall_a0: z,
            stall_e: z,
            mass_inv: z,
            gravity: z,
            inertia: [[z; 3]; 3],
            inertia_inv: [[z; 3]; 3],
            inertia_diag: [z; 3],
            inertia_inv_diag: [z; 3],
            principal: [false; N],
            target: [z; 4],
            hold: [[false; N]; 4],
            min: [z; 4],
            max: [z; 4],
            tau: [z; 4],
            rate_max: [z; 4],
            rate_min: [z; 4],
            aero: AeroRows::default(),
        }
    }
}

impl<const N: usize> FixedWingLanes<N> {
    /// The lanes in use.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Empties the block (the rows keep stale values that no result reads,
    /// and the lanes their constants for the same keys).
    pub(crate) fn clear(&mut self) {
        self.len = 0;
    }

    /// Loads a plane into the next lane: its model (with its constants `k`
    /// of [`FixedWingModel::consts`]), state, prepared input and step
    /// length. Returns its lane, or None when the block is full.
    ///
    /// `key` names the model and its constants (a new key whenever either
    /// changes; never 0): when the lane last held the same key, its
    /// constant rows are kept, not loaded again.
    pub(crate) fn push(
        &mut self,
        key: u64,
        model: &FixedWingModel,
        k: &Consts,
        state: &FixedWingState,
        prepared: &Prepared,
        dt_s: Real,
    ) -> Option<usize> {
        let l = self.len;
        if l == N {
            return None;
        }
        self.len += 1;
        let s = &state.surfaces;
        let body = rigid_body_rows(&state.body);
        let surfaces = [s.elevator_rad, s.aileron_rad, s.rudder_rad, s.throttle];
        let values = body.iter().chain(&surfaces);
        for (row, v) in self.x.iter_mut().zip(values) {
            row.0[l] = *v;
        }
        self.dt_s.0[l] = dt_s;
        let wind = &prepared.wind_ned_mps;
        for (row, w) in self.wind.iter_mut().zip(wind.iter()) {
            row.0[l] = *w;
        }
        self.calm[l] = super::is_calm(wind);
        for (c, t) in prepared.targets.iter().enumerate() {
            self.hold[c][l] = t.is_nan();
            self.target[c].0[l] = *t;
        }
        if self.keys[l] != key {
            self.load_constants(l, model, k);
            self.keys[l] = key;
        }
        Some(l)
    }

    /// Loads lane `l`'s constant rows: `model`'s and its constants `k`'s.
    fn load_constants(&mut self, l: usize, model: &FixedWingModel, k: &Consts) {
        self.stall_m.0[l] = model.aero.stall_sharpness;
        self.stall_a0.0[l] = model.aero.stall_alpha_rad;
        self.stall_e.0[l] = k.stall_e;
        let body = &model.body;
        self.mass_inv.0[l] = 1.0 / body.mass_kg;
        self.gravity.0[l] = body.gravity_mps2;
        let (i, i_inv) = (body.inertia_kg_m2(), body.inertia_inv());
        for r in 0..3 {
            for c in 0..3 {
                self.inertia[r][c].0[l] = i[(r, c)];
                self.inertia_inv[r][c].0[l] = i_inv[(r, c)];
            }
        }
        match (body.principal_inertia_kg_m2(), body.principal_inertia_inv()) {
            (Some(d), Some(d_inv)) => {
                self.principal[l] = true;
                for a in 0..3 {
                    self.inertia_diag[a].0[l] = d[a];
                    self.inertia_inv_diag[a].0[l] = d_inv[a];
                }
            }
            _ => self.principal[l] = false,
        }
        for (c, a) in model.actuators.iter().enumerate() {
            self.min[c].0[l] = a.min;
            self.max[c].0[l] = a.max;
            self.tau[c].0[l] = a.tau_s;
            self.rate_max[c].0[l] = a.rate_max;
            self.rate_min[c].0[l] = -a.rate_max;
        }
        self.aero.load(l, model, k);
    }

    /// Lane `lane`'s state as it stands (stepped, after [`FixedWingLanes::step`]).
    pub(crate) fn state(&self, lane: usize) -> FixedWingState {
        state_of(&self.x, lane)
    }

    /// Advances every lane in use by one RK4 step.
    #[inline(always)]
    fn step_lanes(&mut self) {
        let x = self.x;
        let h = self.dt_s;
        let half = F::splat(0.5) * h;
        let k1 = self.derivative(&x);
        let k2 = self.derivative(&add_scaled(&x, &k1, half));
        let k3 = self.derivative(&add_scaled(&x, &k2, half));
        let k4 = self.derivative(&add_scaled(&x, &k3, h));
        // `OdeState::rk4_combine`'s default, as the plane's state takes it.
        let (a, b) = (h / F::splat(6.0), h / F::splat(3.0));
        let next = add_scaled(&x, &k1, a);
        let next = add_scaled(&next, &k2, b);
        let next = add_scaled(&next, &k3, b);
        let mut next = add_scaled(&next, &k4, a);
        normalise_quat(&mut next);
        self.x = next;
    }

    /// The derivative of every lane's state: the forces, the rigid body's
    /// equations and the actuator lags lane-wise (the operations of
    /// `Staged`'s `Dynamics::derivative`).
    #[inline(always)]
    fn derivative(&self, s: &Rows<N>) -> Rows<N> {
        let (force, moment) = self.forces_moments(s);
        let half = F::<N>::splat(0.5);
        let [w, x, y, z] = [s[QUAT], s[QUAT + 1], s[QUAT + 2], s[QUAT + 3]];
        let r = body_to_ned(s);
        let v = [s[VEL], s[VEL + 1], s[VEL + 2]];
        let om = [s[RATES], s[RATES + 1], s[RATES + 2]];
        let mut d = [F::ZERO; ROWS];
        // (1), translational, with gravity rotated into FRD (6).
        let om_x_v = cross(&om, &v);
        for i in 0..3 {
            d[VEL + i] = force[i] * self.mass_inv + r[2][i] * self.gravity - om_x_v[i];
        }
        // (1), rotational: the full tensor, or its diagonal per lane.
        let i_om = mat_vec(&self.inertia, &om);
        let gyro = cross(&om, &i_om);
        let net = [
            moment[0] - gyro[0],
            moment[1] - gyro[1],
            moment[2] - gyro[2],
        ];
        let full = mat_vec(&self.inertia_inv, &net);
        let di = &self.inertia_diag;
        let i_om_p = [di[0] * om[0], di[1] * om[1], di[2] * om[2]];
        let gyro_p = cross(&om, &i_om_p);
        for i in 0..3 {
            let p = (moment[i] - gyro_p[i]) * self.inertia_inv_diag[i];
            d[RATES + i] = F::select(self.principal, p, full[i]);
        }
        // (2).
        let pos = mat_vec(&r, &v);
        d[POS..POS + 3].copy_from_slice(&pos);
        // q̇ = ½ q ⊗ (0, ω).
        let (hx, hy, hz) = (half * om[0], half * om[1], half * om[2]);
        d[QUAT] = -x * hx - y * hy - z * hz;
        d[QUAT + 1] = w * hx + y * hz - z * hy;
        d[QUAT + 2] = w * hy + z * hx - x * hz;
        d[QUAT + 3] = w * hz + x * hy - y * hx;
        // The actuator lags (`Actuator::rate_to`).
        for c in 0..4 {
            let pos = s[SURF + c];
            let target = F::select(self.hold[c], pos, self.target[c]);
            let err = target - pos.clamp(self.min[c], self.max[c]);
            d[SURF + c] = (err / self.tau[c]).clamp(self.rate_min[c], self.rate_max[c]);
        }
        d
    }
}

impl FixedWingLanes<LANES> {
    /// Advances every lane in use by one step.
    pub(crate) fn step(&mut self) {
        step_block(self);
    }
}

/// [`FixedWingLanes::step`] of a [`LANES`]-wide block, compiled for the
/// SIMD extensions the CPU may have.
#[multiversion(targets("x86_64+avx2+avx", "x86_64+avx"))]
fn step_block(lanes: &mut FixedWingLanes<LANES>) {
    lanes.step_lanes();
}

/// Lane `l` of the rows `x` as a plane's state.
#[inline(always)]
fn state_of<const N: usize>(x: &Rows<N>, l: usize) -> FixedWingState {
    let v = |i: usize| x[i].0[l];
    FixedWingState {
        body: rigid_body_of(x, l),
        surfaces: Surfaces {
            elevator_rad: v(SURF),
            aileron_rad: v(SURF + 1),
            rudder_rad: v(SURF + 2),
            throttle: v(SURF + 3),
        },
    }
}

/// `m · v`, as nalgebra orders a 3 × 3 matrix times a vector.
#[inline(always)]
fn mat_vec<const N: usize>(m: &[[F<N>; 3]; 3], v: &[F<N>; 3]) -> [F<N>; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

#[cfg(test)]
mod tests;
