//! Rows of lanes shared by the multirotors' and the planes' lanes: the
//! integrator's `x + d · h`, a rigid body's state as rows and back, and
//! nalgebra's cross product.

use super::{F, POS, QUAT, RATES, VEL};
use crate::math::{Quaternion, Real, Vector3};
use crate::model::RigidBodyState;

/// `x + d · h` row by row, as [`crate::model::OdeState::add_scaled`]
/// (the rigid body's, and a plane's with its surfaces).
#[inline(always)]
pub(crate) fn add_scaled<const N: usize, const R: usize>(
    x: &[F<N>; R],
    d: &[F<N>; R],
    h: F<N>,
) -> [F<N>; R] {
    let mut out = *x;
    for (o, dx) in out.iter_mut().zip(d) {
        *o = *o + *dx * h;
    }
    out
}

/// A rigid body's state as the 13 rows of a lane: NED position, FRD
/// velocity, attitude quaternion (w, i, j, k), FRD rates.
#[inline(always)]
pub(crate) fn rigid_body_rows(b: &RigidBodyState) -> [Real; 13] {
    let q = &b.quat;
    [
        b.pos_ned_m.x,
        b.pos_ned_m.y,
        b.pos_ned_m.z,
        b.vel_frd_mps.x,
        b.vel_frd_mps.y,
        b.vel_frd_mps.z,
        q.w,
        q.i,
        q.j,
        q.k,
        b.rates_frd_radps.x,
        b.rates_frd_radps.y,
        b.rates_frd_radps.z,
    ]
}

/// Lane `lane` of the first 13 rows of `x` ([`rigid_body_rows`]) as a
/// rigid body's state.
#[inline(always)]
pub(crate) fn rigid_body_of<const N: usize>(x: &[F<N>], lane: usize) -> RigidBodyState {
    let v = |i: usize| x[i].0[lane];
    RigidBodyState {
        pos_ned_m: Vector3::new(v(POS), v(POS + 1), v(POS + 2)),
        vel_frd_mps: Vector3::new(v(VEL), v(VEL + 1), v(VEL + 2)),
        quat: Quaternion::new(v(QUAT), v(QUAT + 1), v(QUAT + 2), v(QUAT + 3)),
        rates_frd_radps: Vector3::new(v(RATES), v(RATES + 1), v(RATES + 2)),
    }
}

/// `a × b`, as nalgebra orders it.
#[inline(always)]
pub(crate) fn cross<const N: usize>(a: &[F<N>; 3], b: &[F<N>; 3]) -> [F<N>; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `RigidBodyState::project` lane-wise on the quaternion rows of `x`: |q|
/// summed as nalgebra sums a 4-vector (storage order i, j, k, w), then
/// q · (1 / |q|) where |q| > 0.
#[inline(always)]
pub(crate) fn normalise_quat<const N: usize>(x: &mut [F<N>]) {
    let [w, i, j, k] = [x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]];
    let n = ((i * i + k * k) + (j * j + w * w)).sqrt();
    let scale = n.gt_select(F::ZERO, F::splat(1.0) / n, F::splat(1.0));
    for q in &mut x[QUAT..QUAT + 4] {
        *q = *q * scale;
    }
}

/// `body_to_ned` of the quaternion rows of `x`, lane-wise: the rotation
/// matrix, row by row.
#[inline(always)]
pub(crate) fn body_to_ned<const N: usize>(x: &[F<N>]) -> [[F<N>; 3]; 3] {
    let (one, two) = (F::splat(1.0), F::splat(2.0));
    let [w, x, y, z] = [x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]];
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let (xy, xz, yz) = (x * y, x * z, y * z);
    let (wx, wy, wz) = (w * x, w * y, w * z);
    [
        [one - two * (yy + zz), two * (xy - wz), two * (xz + wy)],
        [two * (xy + wz), one - two * (xx + zz), two * (yz - wx)],
        [two * (xz - wy), two * (yz + wx), one - two * (xx + yy)],
    ]
}
