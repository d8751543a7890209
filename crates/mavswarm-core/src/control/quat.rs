//! Quaternion products and rotations of the attitude loop, inlined.
//!
//! Each is the computation nalgebra does for the same call (the same IEEE
//! operations in the same order, never fused), so results are equal bit
//! for bit (tests below check it); written out here so that the attitude
//! loop's products are inlined and the constant operands (the unit axis
//! `ẑ`, a yaw-only quaternion) fold where IEEE arithmetic allows, instead
//! of nalgebra's out-of-line calls by reference.
//!
//! One exception: [`rotation_onto`], the tilt rotation, is PX4's half-way
//! quaternion (no `acos`, no `sin_cos`), equal to nalgebra's
//! `rotation_between` to rounding, not bit for bit.

use crate::math::{Quaternion, Real, Vector3};

/// `a · b`, as nalgebra's `Quaternion * Quaternion`.
#[inline(always)]
pub(crate) fn mul(a: &Quaternion, b: &Quaternion) -> Quaternion {
    let (a0, a1, a2, a3) = (a.i, a.j, a.k, a.w);
    let (b0, b1, b2, b3) = (b.i, b.j, b.k, b.w);
    Quaternion::new(
        a3 * b3 - a0 * b0 - a1 * b1 - a2 * b2,
        a3 * b0 + a0 * b3 + a1 * b2 - a2 * b1,
        a3 * b1 - a0 * b2 + a1 * b3 + a2 * b0,
        a3 * b2 + a0 * b1 - a1 * b0 + a2 * b3,
    )
}

/// The conjugate (the inverse of a unit quaternion), as nalgebra's.
#[inline(always)]
pub(crate) fn conj(q: &Quaternion) -> Quaternion {
    Quaternion::new(q.w, -q.i, -q.j, -q.k)
}

/// `a × b`, as nalgebra's `Vector3::cross`.
#[inline(always)]
fn cross(a: &Vector3, b: &Vector3) -> Vector3 {
    Vector3::new(
        a.y * b.z - a.z * b.y,
        a.z * b.x - a.x * b.z,
        a.x * b.y - a.y * b.x,
    )
}

/// `a · b`, as nalgebra's `Vector3::dot` (left to right).
#[inline(always)]
fn dot(a: &Vector3, b: &Vector3) -> Real {
    a.x * b.x + a.y * b.y + a.z * b.z
}

/// `v` rotated by the unit quaternion `q`, as nalgebra's
/// `UnitQuaternion * Vector3`.
#[inline(always)]
pub(crate) fn rotate(q: &Quaternion, v: &Vector3) -> Vector3 {
    let u = Vector3::new(q.i, q.j, q.k);
    let c = cross(&u, v);
    let t = Vector3::new(c.x * 2.0, c.y * 2.0, c.z * 2.0);
    let c = cross(&u, &t);
    let w = q.w;
    Vector3::new(
        t.x * w + c.x + v.x,
        t.y * w + c.y + v.y,
        t.z * w + c.z + v.z,
    )
}

/// `v` scaled to unit length, as nalgebra's `Unit::try_new(v, min_norm)`:
/// `None` when its squared norm is not above `min_norm²`.
#[inline(always)]
fn try_unit(v: &Vector3, min_norm: Real) -> Option<Vector3> {
    let sq = dot(v, v);
    if sq > min_norm * min_norm {
        let n = sq.sqrt();
        Some(Vector3::new(v.x / n, v.y / n, v.z / n))
    } else {
        None
    }
}

/// The identity quaternion, as nalgebra's `UnitQuaternion::identity`.
pub(crate) const IDENTITY: Quaternion = Quaternion::new(1.0, 0.0, 0.0, 0.0);

/// A rotation from [`rotation_onto`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Between {
    /// nalgebra's identity (either vector zero, or the two agree).
    Identity,
    /// The shortest rotation (unit, from the half-way construction).
    Rotation(Quaternion),
    /// The vectors are opposite: no unique rotation.
    Opposite,
}

/// `IDENTITY · b` (as [`mul`] computes it): `b` itself when every component
/// is finite and nonzero, since then each of the product's sums adds only
/// signed zeros (`0 · x`) to `1 · b_i = b_i`, which leaves a nonzero `b_i`
/// as it is; otherwise the product (signed zeros and non-finite values
/// come out as the product makes them).
#[inline(always)]
pub(crate) fn identity_times(b: &Quaternion) -> Quaternion {
    // Nonzero and finite, all four at once (no branch per component): the
    // magnitude's bits, less one, below those of the largest finite value
    // (zero wraps around to the top; infinities and NaNs are above).
    const LARGEST_FINITE_BITS: u64 = Real::MAX.to_bits();
    let plain = b.coords.iter().fold(true, |ok, c| {
        ok & ((c.to_bits() & !(1 << 63)).wrapping_sub(1) < LARGEST_FINITE_BITS)
    });
    if plain { *b } else { mul(&IDENTITY, b) }
}

/// The shortest rotation that takes the direction of `a` onto that of `b`
/// (identity when either is zero or they agree, `None` when they are
/// opposite), as PX4's `Quaternion(src, dst)` builds it: the half-way
/// quaternion `(1 + cos θ, a × b)` of the unit vectors, normalised, with
/// no trigonometry. Equal to nalgebra's `UnitQuaternion::rotation_between`
/// to rounding (its axis-angle construction takes an `acos` and a
/// `sin_cos`; tests below compare the two).
#[cfg(test)]
pub(crate) fn rotation_between(a: &Vector3, b: &Vector3) -> Between {
    rotation_onto(a, direction(b))
}

/// The direction of `b` as [`rotation_between`] takes it (`None` when `b`
/// is zero): what [`rotation_onto`] needs of a `b` that changes seldom.
#[inline(always)]
pub(crate) fn direction(b: &Vector3) -> Option<Vector3> {
    try_unit(b, 0.0)
}

/// [`rotation_between`]`(a, b)` with the direction of `b` given
/// ([`direction`]): the same result bit for bit.
#[inline(always)]
pub(crate) fn rotation_onto(a: &Vector3, b_direction: Option<Vector3>) -> Between {
    let (Some(na), Some(nb)) = (try_unit(a, 0.0), b_direction) else {
        return Between::Identity;
    };
    let c = cross(&na, &nb);
    let cos = dot(&na, &nb);
    // The axis is undefined (the cross product within rounding of zero,
    // the threshold nalgebra's construction uses), or cos θ rounds to ±1
    // (θ within about 2e-8 rad of 0 or π): the vectors agree or are
    // opposite, as nalgebra has it. Holding still, the thrust axes agree
    // this closely on most ticks, and the identity costs no product.
    let sin2 = dot(&c, &c);
    let parallel = sin2 <= Real::EPSILON * Real::EPSILON;
    if parallel || cos <= -1.0 || cos >= 1.0 {
        return if cos < 0.0 {
            Between::Opposite
        } else {
            Between::Identity
        };
    }
    // |(1 + cos θ, sin θ · axis)| = 2 cos(θ/2), so the normalised
    // quaternion is (cos(θ/2), sin(θ/2) · axis).
    let w = 1.0 + cos;
    let n = (w * w + sin2).sqrt();
    Between::Rotation(Quaternion::new(w / n, c.x / n, c.y / n, c.z / n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::UnitQuaternion;

    /// Values with signed zeros, tiny and large magnitudes among them.
    fn values(seed: u64) -> impl FnMut() -> Real {
        let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            match x % 11 {
                0 => 0.0,
                1 => -0.0,
                2 => 1.0,
                3 => (x >> 11) as Real * 1e-30,
                _ => ((x >> 11) as Real / (1u64 << 53) as Real - 0.5) * 4.0,
            }
        }
    }

    fn same_q(a: &Quaternion, b: &Quaternion) -> bool {
        a.coords
            .iter()
            .zip(b.coords.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    }

    fn same_v(a: &Vector3, b: &Vector3) -> bool {
        a.iter()
            .zip(b.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    }

    #[test]
    fn the_inlined_products_equal_nalgebra_bit_for_bit() {
        let mut r = values(7);
        for _ in 0..20_000 {
            let a = Quaternion::new(r(), r(), r(), r());
            let b = Quaternion::new(r(), r(), r(), r());
            let v = Vector3::new(r(), r(), r());
            assert!(same_q(&mul(&a, &b), &(a * b)), "{a:?} * {b:?}");
            let ua = UnitQuaternion::new_unchecked(a);
            let ub = UnitQuaternion::new_unchecked(b);
            assert!(same_q(&mul(&a, &b), (ua * ub).quaternion()));
            assert!(same_q(&conj(&a), ua.inverse().quaternion()));
            assert!(same_v(&rotate(&a, &v), &(ua * v)), "{a:?} * {v:?}");
            assert!(same_v(&rotate(&a, &Vector3::z()), &(ua * Vector3::z())));
            assert!(same_v(
                &rotate(&conj(&a), &Vector3::z()),
                &ua.inverse_transform_vector(&Vector3::z())
            ));
        }
    }

    #[test]
    fn identity_times_equals_the_product_bit_for_bit() {
        let mut r = values(5);
        let specials = [
            Real::INFINITY,
            Real::NEG_INFINITY,
            Real::NAN,
            1e-310,
            -1e-310,
        ];
        for k in 0..50_000 {
            let mut b = Quaternion::new(r(), r(), r(), r());
            if k % 10 == 0 {
                b.coords[k / 10 % 4] = specials[k / 40 % specials.len()];
            }
            let (x, y) = (identity_times(&b), mul(&IDENTITY, &b));
            let same = x
                .coords
                .iter()
                .zip(y.coords.iter())
                .all(|(p, q)| p.to_bits() == q.to_bits() || (p.is_nan() && q.is_nan()));
            assert!(same, "{b:?}: {x:?} {y:?}");
            assert!(
                same_q(&mul(&IDENTITY, &b), &(IDENTITY * b)) || b.coords.iter().any(|c| c.is_nan())
            );
        }
    }

    #[test]
    fn the_half_way_rotation_equals_nalgebra_to_rounding() {
        let mut r = values(11);
        let mut cases = vec![
            (Vector3::z(), Vector3::z()),
            (Vector3::z(), -Vector3::z()),
            (Vector3::zeros(), Vector3::z()),
            (Vector3::z(), Vector3::new(1e-17, 0.0, 1.0)),
            (Vector3::new(0.0, 0.0, 2.0), Vector3::new(1e-9, -1e-9, 1.0)),
            (Vector3::x(), Vector3::new(-1.0, 1e-3, 0.0)),
        ];
        for _ in 0..20_000 {
            let a = Vector3::new(r(), r(), r());
            let b = Vector3::new(r(), r(), r());
            // Nearly parallel pairs, as the attitude loop sees them.
            let c = a + Vector3::new(r(), r(), r()) * 1e-9;
            cases.push((a, b));
            cases.push((a, c));
        }
        let mut rotations = 0;
        for (a, b) in cases {
            let ours = match rotation_between(&a, &b) {
                Between::Identity => Some(IDENTITY),
                Between::Rotation(q) => {
                    rotations += 1;
                    Some(q)
                }
                Between::Opposite => None,
            };
            let theirs = UnitQuaternion::rotation_between(&a, &b).map(|q| q.into_inner());
            match (ours, theirs) {
                (Some(x), Some(y)) => {
                    assert!((x.norm() - 1.0).abs() < 4.0 * Real::EPSILON, "{x:?}");
                    if a.norm() == 0.0 || b.norm() == 0.0 {
                        assert!(same_q(&x, &y), "{a:?} {b:?}: {x:?} {y:?}");
                        continue;
                    }
                    let (ua, ub) = (a.normalize(), b.normalize());
                    let cos = ua.dot(&ub);
                    // It takes a's direction onto b's: to rounding, or to
                    // what rounding in cos θ leaves of the rotation near
                    // θ = π, where the construction is ill-conditioned;
                    // the identity where cos θ rounds to 1 (θ < √(2ε)).
                    let moved = UnitQuaternion::new_unchecked(x) * ua;
                    let tol = 16.0 * Real::EPSILON / (1.0 + cos).max(1e-300).sqrt();
                    let tol = if cos >= 1.0 { 2.2e-8 } else { tol.max(1e-15) };
                    assert!((moved - ub).norm() < tol, "{a:?} {b:?}: {moved:?}");
                    // The same rotation as nalgebra's where its acos is
                    // well-conditioned (below 1e-6 rad acos quantises the
                    // angle to steps of √(2ε) ≈ 1.5e-8 rad; the half-way
                    // quaternion does not).
                    if cos < 1.0 - 1e-12 && cos > -1.0 + 1e-6 {
                        let d = (x - y).norm();
                        assert!(d < 1e-10, "{a:?} {b:?}: {x:?} {y:?} ({d:e})");
                    }
                }
                (None, None) => {}
                other => panic!("{a:?} {b:?}: {other:?}"),
            }
        }
        assert!(rotations > 20_000, "{rotations} rotations");
    }
}
