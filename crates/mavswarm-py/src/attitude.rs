//! The attitude fields of four state rows at once (`wide`'s `f64x4`):
//! the unit quaternion and the NED velocity with nalgebra's bits, and the
//! Euler angles straight from the quaternion.
//!
//! [`normalize_x4`] and [`rotate_x4`] do lane by lane the operations, in
//! the order, of nalgebra's `UnitQuaternion::new_normalize` and
//! `UnitQuaternion * Vector3`: the same bits as `Agent::attitude` and
//! `Agent::vel_ned_mps` (`tests/attitude.rs` checks them against nalgebra),
//! four rows' latencies overlapped.
//!
//! [`euler_x4`]: the convention is nalgebra's `UnitQuaternion::euler_angles`
//! (the aerospace 3-2-1 sequence: the attitude is `Rz(yaw) · Ry(pitch) ·
//! Rx(roll)`; roll and yaw in (−π, π], pitch in [−π/2, π/2]; at ±90° of
//! pitch, yaw is 0 and roll carries the whole angle about the vertical).
//! The angles are not nalgebra's bits: `tests/attitude.rs` checks that they
//! agree with nalgebra's within 1e-12 rad (modulo 2π) wherever the pitch is
//! more than 0.06° from ±90°, and that everywhere, gimbal lock included,
//! the rotation the three angles describe is the attitude within 1e-12
//! (nalgebra's own angles can miss it there by a whole rotation: for roll
//! 2.27, pitch a rounding short of −90° and yaw 0.88 rad they are roll 0,
//! pitch −89.999999°, yaw 0).
//!
//! With half angles `a = roll/2`, `b = pitch/2`, `c = yaw/2`, the quaternion
//! of `Rz(yaw) · Ry(pitch) · Rx(roll)` has
//! `x + z = (cos b − sin b) sin(a + c)`, `w − y = (cos b − sin b) cos(a + c)`,
//! `x − z = (cos b + sin b) sin(a − c)` and `w + y = (cos b + sin b) cos(a − c)`;
//! so `a + c` and `a − c` are two `atan2`s, and the pitch `2b` is a third
//! from the two pairs' squared lengths `n∓ = (cos b ∓ sin b)² |q|²`:
//! `n₊ − n₋ = 2 |q|² sin 2b` and `2 √(n₋ n₊) = 2 |q|² cos 2b`. Each `atan2`
//! is well conditioned except the one whose pair vanishes at gimbal lock,
//! and its error then moves roll and yaw together in the direction that
//! hardly changes the rotation (unlike `asin` of a matrix entry near ±1).
//! Scale and sign of the quaternion do not matter.

use wide::{CmpGt, CmpLe, CmpLt, f64x4};

/// A pair shorter than this fraction of the other is taken as gimbal lock
/// (pitch ±90°): its `atan2` is rounding noise, and yaw is set to 0 as
/// nalgebra does there. Forcing it moves the rotation by less than about
/// this fraction (rad).
const LOCK: f64 = 1e-15;

/// Four quaternions `[w, x, y, z]` divided by their norms, as nalgebra's
/// `UnitQuaternion::new_normalize` does each (`(x² + z²) + (y² + w²)`, its
/// square root, four divisions).
#[inline]
pub(crate) fn normalize_x4([w, x, y, z]: [f64x4; 4]) -> [f64x4; 4] {
    let n = ((x * x + z * z) + (y * y + w * w)).sqrt();
    [w / n, x / n, y / n, z / n]
}

/// Three-vectors `v` rotated by unit quaternions `[w, x, y, z]`, as
/// nalgebra's `UnitQuaternion * Vector3` does each
/// (`t = 2 (q × v)`, `t w + q × t + v`).
#[inline]
pub(crate) fn rotate_x4([w, x, y, z]: [f64x4; 4], [vx, vy, vz]: [f64x4; 3]) -> [f64x4; 3] {
    let two = f64x4::splat(2.0);
    let (tx, ty, tz) = (
        (y * vz - z * vy) * two,
        (z * vx - x * vz) * two,
        (x * vy - y * vx) * two,
    );
    let (cx, cy, cz) = (y * tz - z * ty, z * tx - x * tz, x * ty - y * tx);
    [(tx * w + cx) + vx, (ty * w + cy) + vy, (tz * w + cz) + vz]
}

/// Roll, pitch and yaw (rad) of four quaternions given by their
/// components (`w`, `x`, `y`, `z`, lane by lane; any non-zero norm).
#[inline]
pub(crate) fn euler_x4(w: f64x4, x: f64x4, y: f64x4, z: f64x4) -> [f64x4; 3] {
    let (s1, c1) = (x + z, w - y);
    let (s2, c2) = (x - z, w + y);
    // The squared lengths of the two pairs, (cos b ∓ sin b)² |q|²: their
    // difference is sin(pitch) and twice their geometric mean cos(pitch),
    // both times 2 |q|².
    let n1 = s1 * s1 + c1 * c1;
    let n2 = s2 * s2 + c2 * c2;
    let mut plus = s1.atan2(c1);
    let mut minus = s2.atan2(c2);
    let root = (n1 * n2).sqrt();
    let pitch = (n2 - n1).atan2(root + root);
    // Pitch +90°: only a − c is known (yaw 0: a + c = a − c); −90°: only
    // a + c.
    let lock = f64x4::splat(LOCK * LOCK);
    let up = n1.cmp_lt(n2 * lock);
    let down = n2.cmp_lt(n1 * lock);
    plus = up.blend(minus, plus);
    minus = down.blend(plus, minus);
    let pitch = up.blend(
        f64x4::FRAC_PI_2,
        down.blend(f64x4::splat(-std::f64::consts::FRAC_PI_2), pitch),
    );
    [wrap(plus + minus), pitch, wrap(plus - minus)]
}

/// An angle of (−2π, 2π] into (−π, π].
#[inline]
fn wrap(a: f64x4) -> f64x4 {
    let tau = f64x4::TAU;
    let a = a.cmp_gt(f64x4::PI).blend(a - tau, a);
    a.cmp_le(f64x4::splat(-std::f64::consts::PI))
        .blend(a + tau, a)
}
