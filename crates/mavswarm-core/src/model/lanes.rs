//! Multirotor physics for several vehicles at once.
//!
//! [`MultirotorLanes`] holds up to `N` multirotors with principal-axis
//! inertia in structure-of-arrays form (one array entry per vehicle, a
//! "lane") and advances them together by one step. Each lane goes through
//! exactly the computation of [`MultirotorModel::step_with_lag`]: the same
//! operations in the same order, so a vehicle's result does not depend on
//! the block it is stepped in, its neighbours or the lane width (a test
//! checks this bit for bit). The compiler turns the lane-wise operations
//! into SIMD instructions; [`MultirotorLanes::step`] on a block of
//! [`LANES`] is compiled for AVX2 and AVX too and picks the best the CPU
//! has at run time (the results are the same on each: IEEE operations,
//! never fused).

use std::ops::{Add, Div, Mul, Neg, Sub};

use multiversion::multiversion;

use crate::math::{Real, Vector3};
use crate::model::multirotor::{
    MAX_ROTORS, MotorLag, MultirotorEnv, MultirotorModel, MultirotorState, RotorCommand,
};

/// Vehicles per block in the world's stepping (four `f64` fill an AVX
/// register).
pub const LANES: usize = 4;

/// One value per lane (also the form of the multirotor controller's rate
/// loop and mixer: one lane per axis or rotor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct F<const N: usize>(pub(crate) [Real; N]);

impl<const N: usize> F<N> {
    pub(crate) const ZERO: Self = Self([0.0; N]);

    #[inline(always)]
    pub(crate) fn splat(x: Real) -> Self {
        Self([x; N])
    }

    /// `Real::clamp` lane by lane (the same comparisons in the same order;
    /// the caller's limits are ordered).
    #[inline(always)]
    pub(crate) fn clamp(self, lo: Self, hi: Self) -> Self {
        let mut r = self;
        for l in 0..N {
            if r.0[l] < lo.0[l] {
                r.0[l] = lo.0[l];
            }
            if r.0[l] > hi.0[l] {
                r.0[l] = hi.0[l];
            }
        }
        r
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(Real, Real) -> Real) -> Self {
        let mut r = self;
        for l in 0..N {
            r.0[l] = f(self.0[l], o.0[l]);
        }
        r
    }

    #[inline(always)]
    pub(crate) fn max(self, o: Self) -> Self {
        self.zip(o, Real::max)
    }

    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, Real::min)
    }

    #[inline(always)]
    pub(crate) fn sqrt(self) -> Self {
        let mut r = self;
        for x in &mut r.0 {
            *x = x.sqrt();
        }
        r
    }

    /// `if self > o { a } else { b }`, lane by lane.
    #[inline(always)]
    pub(crate) fn gt_select(self, o: Self, a: Self, b: Self) -> Self {
        let mut r = b;
        for l in 0..N {
            if self.0[l] > o.0[l] {
                r.0[l] = a.0[l];
            }
        }
        r
    }

    /// `if mask { a } else { b }`, lane by lane.
    #[inline(always)]
    pub(crate) fn select(mask: [bool; N], a: Self, b: Self) -> Self {
        let mut r = b;
        for ((r, a), m) in r.0.iter_mut().zip(a.0).zip(mask) {
            if m {
                *r = a;
            }
        }
        r
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for F<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const N: usize> Neg for F<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut r = self;
        for x in &mut r.0 {
            *x = -*x;
        }
        r
    }
}

/// The rigid-body state of every lane, or its derivative: NED position
/// (m), FRD velocity (m/s), attitude quaternion (w, i, j, k), FRD rates
/// (rad/s).
type Bodies<const N: usize> = [F<N>; 13];
const POS: usize = 0;
const VEL: usize = 3;
const QUAT: usize = 6;
const RATES: usize = 10;

/// The per-lane constants of a block, one row each.
const MASS_INV: usize = 0;
const GRAVITY: usize = 1;
const DRAG: usize = 2;
const INERTIA: usize = 5;
const INERTIA_INV: usize = 8;
const THRUST_COEFF: usize = 11;
const SPEED_MAX: usize = 12;
/// Motor-lag factors: up half, up full, down half, down full.
const LAG: usize = 13;
const DT: usize = 17;
const CONSTS: usize = 18;

/// What a block needs of one airframe at one step length, flattened for
/// loading into a lane (built once, kept by the vehicle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneAirframe {
    consts: [Real; CONSTS],
    /// Per rotor: x, y (FRD, m) and `spin · k_Q`.
    rotors: [[Real; 3]; MAX_ROTORS],
    rotor_count: usize,
    /// The same number for airframes equal bit for bit, and for no other
    /// ([`intern_airframe`]); 0 when not interned. A lane that holds the airframe of
    /// an id already is not loaded again.
    id: u32,
}

/// The most distinct airframes [`intern`] numbers; later ones get id 0
/// (loaded into their lane at every step, as before ids).
const MAX_INTERNED: usize = 1024;

/// The number of `bits` among those `seen` so far in the process (from 1,
/// equal bit for bit: the same number), or 0 once [`MAX_INTERNED`] are
/// known. Called only when a block's constants are built (an airframe at a
/// vehicle's first step or a change of its params or step length, a
/// controller's gains), never per tick; the numbers only let a lane skip
/// loading what it holds, so their order changes no result.
pub(crate) fn intern(seen: &std::sync::Mutex<Vec<Vec<u64>>>, bits: Vec<u64>) -> u32 {
    let Ok(mut seen) = seen.lock() else {
        return 0;
    };
    if let Some(i) = seen.iter().position(|b| *b == bits) {
        return i as u32 + 1;
    }
    if seen.len() >= MAX_INTERNED {
        return 0;
    }
    seen.push(bits);
    seen.len() as u32
}

/// [`intern`] of an airframe's lane form.
fn intern_airframe(
    consts: &[Real; CONSTS],
    rotors: &[[Real; 3]; MAX_ROTORS],
    rotor_count: usize,
) -> u32 {
    static SEEN: std::sync::Mutex<Vec<Vec<u64>>> = std::sync::Mutex::new(Vec::new());
    let bits = consts
        .iter()
        .chain(rotors.iter().flatten())
        .map(|v| v.to_bits())
        .chain([rotor_count as u64])
        .collect();
    intern(&SEEN, bits)
}

impl LaneAirframe {
    /// The lane form of `model` at the step length of `lag`, or `None` when
    /// the model's inertia tensor is not diagonal (such airframes take the
    /// generic integrator).
    pub fn new(model: &MultirotorModel, lag: &MotorLag) -> Option<Self> {
        let inertia = model.body.principal_inertia_kg_m2()?;
        let inertia_inv = model.body.principal_inertia_inv()?;
        let mut consts = [0.0; CONSTS];
        consts[MASS_INV] = 1.0 / model.body.mass_kg;
        consts[GRAVITY] = model.body.gravity_mps2;
        for i in 0..3 {
            consts[DRAG + i] = model.drag_frd_n_per_mps[i];
            consts[INERTIA + i] = inertia[i];
            consts[INERTIA_INV + i] = inertia_inv[i];
        }
        consts[THRUST_COEFF] = model.thrust_coeff;
        consts[SPEED_MAX] = model.speed_max_radps;
        consts[LAG..LAG + 4].copy_from_slice(&[
            lag.up_half,
            lag.up_full,
            lag.down_half,
            lag.down_full,
        ]);
        consts[DT] = lag.dt_s;
        let mut rotors = [[0.0; 3]; MAX_ROTORS];
        for (out, r) in rotors.iter_mut().zip(&model.rotors) {
            *out = [r.pos_frd_m.x, r.pos_frd_m.y, r.spin * model.torque_coeff];
        }
        let rotor_count = model.rotor_count();
        Some(Self {
            id: intern_airframe(&consts, &rotors, rotor_count),
            consts,
            rotors,
            rotor_count,
        })
    }
}

/// A block of up to `N` multirotors stepped together (see the module
/// documentation). Fill it with [`MultirotorLanes::push`], step it, and
/// read each lane back with [`MultirotorLanes::store`].
#[derive(Debug, Clone)]
pub struct MultirotorLanes<const N: usize> {
    /// Lanes in use. The others hold zeros or a vehicle stepped earlier:
    /// they compute something finite and are not read.
    len: usize,
    /// The most rotors of any lane in use (the others' extra rotors are
    /// still and add exactly nothing).
    rotors: usize,
    consts: [F<N>; CONSTS],
    /// The id of the airframe each lane holds in `consts` and the rotor
    /// geometry (0: none known, load at the next push).
    loaded: [u32; N],
    /// Air density over the standard sea-level density, per lane (the
    /// rotor coefficients of `consts` and `rotor` are at sea level).
    density_ratio: F<N>,
    /// Per rotor: x, y, `spin · k_Q`, speed (rad/s), command (rad/s).
    rotor: [[F<N>; 5]; MAX_ROTORS],
    wind_ned: [F<N>; 3],
    /// Lanes whose wind is zero (their drag acts on the body velocity as is).
    calm: [bool; N],
    body: Bodies<N>,
}

impl<const N: usize> Default for MultirotorLanes<N> {
    fn default() -> Self {
        Self {
            len: 0,
            rotors: 0,
            consts: [F::ZERO; CONSTS],
            loaded: [0; N],
            density_ratio: F::splat(1.0),
            rotor: [[F::ZERO; 5]; MAX_ROTORS],
            wind_ned: [F::ZERO; 3],
            calm: [true; N],
            body: [F::ZERO; 13],
        }
    }
}

impl<const N: usize> MultirotorLanes<N> {
    /// Lanes in use.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no lane is in use.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// True when every lane is in use.
    pub fn is_full(&self) -> bool {
        self.len == N
    }

    /// Empties the block.
    pub fn clear(&mut self) {
        self.len = 0;
        self.rotors = 0;
    }

    /// Puts a vehicle into the next lane and returns the lane's index: its
    /// airframe (at this step's length), state, held rotor command and
    /// environment.
    ///
    /// # Panics
    /// When the block is full.
    pub fn push(
        &mut self,
        airframe: &LaneAirframe,
        state: &MultirotorState,
        cmd: &RotorCommand,
        env: &MultirotorEnv,
    ) -> usize {
        assert!(self.len < N, "lane block is full");
        let l = self.len;
        self.len += 1;
        let n = airframe.rotor_count;
        self.rotors = self.rotors.max(n);
        if airframe.id == 0 || self.loaded[l] != airframe.id {
            // A lane keeps its airframe between pushes: loaded only when it
            // held another (or one without an id).
            for (row, c) in self.consts.iter_mut().zip(airframe.consts) {
                row.0[l] = c;
            }
            for (r, rotor) in self.rotor[..n].iter_mut().enumerate() {
                for (row, v) in rotor.iter_mut().zip(airframe.rotors[r]) {
                    row.0[l] = v;
                }
            }
            // Rotors past this airframe's stand still: whatever geometry
            // the lane held for them, they add exactly nothing (and a step
            // keeps them still, so they need no zeroing while the lane
            // keeps this airframe).
            for rotor in &mut self.rotor[n..] {
                rotor[3].0[l] = 0.0;
                rotor[4].0[l] = 0.0;
            }
            self.loaded[l] = airframe.id;
        }
        // Rotor thrust and torque scale with the density (the step scales
        // k_T and k_Q as the scalar step does: a sign flip and a product,
        // exact alike).
        self.density_ratio.0[l] = env.density_ratio;
        for (r, rotor) in self.rotor[..n].iter_mut().enumerate() {
            rotor[3].0[l] = state.rotor_speed_radps[r];
            rotor[4].0[l] = cmd.0[r];
        }
        let calm = env.wind_ned_mps == Vector3::zeros();
        self.calm[l] = calm;
        if !calm {
            // A calm lane's wind is not read (its drag takes the body
            // velocity as is): it keeps a finite earlier one.
            for i in 0..3 {
                self.wind_ned[i].0[l] = env.wind_ned_mps[i];
            }
        }
        let values = rigid_body_rows(&state.body);
        for (row, v) in self.body.iter_mut().zip(values) {
            row.0[l] = v;
        }
        l
    }

    /// Writes lane `lane`'s stepped state into `state`: the rigid body and
    /// the rotor speeds (those past the lane's airframe stay zero). Ground
    /// contact is the caller's: [`MultirotorModel::ground_contact`].
    pub fn store(&self, lane: usize, state: &mut MultirotorState) {
        state.body = rigid_body_of(&self.body, lane);
        for (w, rotor) in state.rotor_speed_radps.iter_mut().zip(&self.rotor) {
            *w = rotor[3].0[lane];
        }
    }

    /// The rotor speeds over the step (exact first-order lag towards the
    /// held command) and the rotor wrench (thrust up, FRD moments) at its
    /// start, middle and end.
    #[inline(always)]
    fn rotor_wrenches(&mut self) -> [[F<N>; 4]; 3] {
        let mut out = [[F::ZERO; 4]; 3];
        let c = &self.consts;
        let ratio = self.density_ratio;
        let (zero, speed_max, kt) = (F::ZERO, c[SPEED_MAX], c[THRUST_COEFF] * ratio);
        for rotor in &mut self.rotor[..self.rotors] {
            let [x, y, spin_kq, speed, cmd] = *rotor;
            let spin_kq = spin_kq * ratio;
            // Saturation block: the motor cannot exceed its limits (as
            // `clamp`, for the finite speeds the state holds).
            let w0 = speed.max(zero).min(speed_max);
            let cmd = cmd.max(zero).min(speed_max);
            let half = cmd.gt_select(w0, c[LAG], c[LAG + 2]);
            let full = cmd.gt_select(w0, c[LAG + 1], c[LAG + 3]);
            let wh = cmd + (w0 - cmd) * half;
            let wf = cmd + (w0 - cmd) * full;
            rotor[3] = wf;
            for (acc, w) in out.iter_mut().zip([w0, wh, wf]) {
                let w2 = w * w;
                let t = kt * w2;
                acc[0] = acc[0] + t;
                acc[1] = acc[1] - y * t;
                acc[2] = acc[2] + x * t;
                acc[3] = acc[3] + spin_kq * w2;
            }
        }
        out
    }

    /// The state derivative of every lane under the rotor wrench `u`: the
    /// lane-wise form of the multirotor's `Dynamics::derivative`.
    #[inline(always)]
    fn derivative<const WIND: bool>(&self, s: &Bodies<N>, u: &[F<N>; 4]) -> Bodies<N> {
        let c = &self.consts;
        let half = F::<N>::splat(0.5);
        let [w, x, y, z] = [s[QUAT], s[QUAT + 1], s[QUAT + 2], s[QUAT + 3]];
        let r = body_to_ned(s);
        let v = [s[VEL], s[VEL + 1], s[VEL + 2]];
        // Linear drag on the air-relative velocity.
        let air = if WIND {
            let wn = &self.wind_ned;
            let mut a = v;
            for i in 0..3 {
                let rel = v[i] - (r[0][i] * wn[0] + r[1][i] * wn[1] + r[2][i] * wn[2]);
                a[i] = F::select(self.calm, v[i], rel);
            }
            a
        } else {
            v
        };
        let force = [
            F::ZERO - c[DRAG] * air[0],
            F::ZERO - c[DRAG + 1] * air[1],
            -u[0] - c[DRAG + 2] * air[2],
        ];
        let om = [s[RATES], s[RATES + 1], s[RATES + 2]];
        let mut d = [F::ZERO; 13];
        // (1), translational, with gravity rotated into FRD (6).
        let om_x_v = cross(&om, &v);
        for i in 0..3 {
            d[VEL + i] = force[i] * c[MASS_INV] + r[2][i] * c[GRAVITY] - om_x_v[i];
        }
        // (1), rotational, principal axes.
        let i_om = [
            c[INERTIA] * om[0],
            c[INERTIA + 1] * om[1],
            c[INERTIA + 2] * om[2],
        ];
        let gyro = cross(&om, &i_om);
        for i in 0..3 {
            d[RATES + i] = (u[1 + i] - gyro[i]) * c[INERTIA_INV + i];
        }
        // (2).
        for i in 0..3 {
            d[POS + i] = r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2];
        }
        // q̇ = ½ q ⊗ (0, ω).
        let (hx, hy, hz) = (half * om[0], half * om[1], half * om[2]);
        d[QUAT] = -x * hx - y * hy - z * hz;
        d[QUAT + 1] = w * hx + y * hz - z * hy;
        d[QUAT + 2] = w * hy + z * hx - x * hz;
        d[QUAT + 3] = w * hz + x * hy - y * hx;
        d
    }

    /// One RK4 step of every lane's rigid body (with the wrench of the
    /// start, middle and end of the step), then the quaternion renormalised.
    #[inline(always)]
    fn integrate<const WIND: bool>(&mut self, u: &[[F<N>; 4]; 3]) {
        let x = self.body;
        let h = self.consts[DT];
        let half = F::splat(0.5) * h;
        let k1 = self.derivative::<WIND>(&x, &u[0]);
        let k2 = self.derivative::<WIND>(&add_scaled(&x, &k1, half), &u[1]);
        let k3 = self.derivative::<WIND>(&add_scaled(&x, &k2, half), &u[1]);
        let k4 = self.derivative::<WIND>(&add_scaled(&x, &k3, h), &u[2]);
        // The RK4 combination, as `OdeState::rk4_combine`.
        let (a, b) = (h / F::splat(6.0), h / F::splat(3.0));
        let mut next = x;
        for i in 0..13 {
            next[i] = x[i] + a * (k1[i] + k4[i]) + b * (k2[i] + k3[i]);
        }
        normalise_quat(&mut next);
        self.body = next;
    }

    /// Advances every lane in use by one step (the lanes' own step lengths).
    #[inline(always)]
    fn step_lanes(&mut self) {
        if self.len == 0 {
            return;
        }
        let u = self.rotor_wrenches();
        if self.calm[..self.len].iter().all(|&c| c) {
            self.integrate::<false>(&u);
        } else {
            self.integrate::<true>(&u);
        }
    }
}

impl MultirotorLanes<LANES> {
    /// Advances every lane in use by one step.
    pub fn step(&mut self) {
        step_block(self);
    }
}

/// [`MultirotorLanes::step`] of a [`LANES`]-wide block, compiled for the
/// SIMD extensions the CPU may have.
#[multiversion(targets("x86_64+avx2+avx", "x86_64+avx"))]
fn step_block(lanes: &mut MultirotorLanes<LANES>) {
    lanes.step_lanes();
}

pub(crate) mod elementary;
mod rows;
pub(crate) use rows::{
    add_scaled, body_to_ned, cross, normalise_quat, rigid_body_of, rigid_body_rows,
};

#[cfg(test)]
mod tests;
