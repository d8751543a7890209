//! The attitude fields of `World.state()` (`src/attitude.rs`, compiled
//! here on its own: the extension module itself needs a Python to load)
//! against nalgebra: the unit quaternion and the rotated velocity bit for
//! bit, and the Euler angles against `UnitQuaternion::euler_angles` over
//! many random attitudes, attitudes near and at ±90° of pitch, and the
//! axes' own.

#[path = "../src/attitude.rs"]
mod attitude;

use mavswarm::math::{Quaternion, UnitQuaternion, Vector3};
use wide::f64x4;

/// Angles agree with nalgebra's within this, rad (modulo 2π), away from
/// gimbal lock.
const ANGLE_TOL_RAD: f64 = 1e-12;
/// Rotations agree within this everywhere (largest difference of the two
/// rotation matrices' entries).
const ROTATION_TOL: f64 = 1e-12;
/// "Away from gimbal lock": the pitch at least this far from ±90°, where
/// both methods' rounding (about 1e-16 / cos(pitch)) stays well inside
/// [`ANGLE_TOL_RAD`].
const AWAY_FROM_LOCK_RAD: f64 = 1e-3;

/// A small deterministic generator (splitmix64), uniform in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }

    /// A uniformly random attitude (Shoemake's method).
    fn attitude(&mut self) -> UnitQuaternion {
        let (u1, u2, u3) = (self.next(), self.next(), self.next());
        let tau = std::f64::consts::TAU;
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        UnitQuaternion::new_normalize(Quaternion::new(
            a * (tau * u2).sin(),
            a * (tau * u2).cos(),
            b * (tau * u3).sin(),
            b * (tau * u3).cos(),
        ))
    }
}

/// Roll, pitch and yaw of one quaternion `[w, x, y, z]` (in all four
/// lanes).
fn euler(q: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = q.map(f64x4::splat);
    attitude::euler_x4(w, x, y, z).map(|v| v.to_array()[0])
}

fn ours(q: &UnitQuaternion) -> [f64; 3] {
    euler([q.w, q.i, q.j, q.k])
}

/// The difference of two angles, modulo 2π, in [0, π].
fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

/// The largest entry of the difference of the rotation that the angles
/// describe and `q`'s.
fn rotation_error(q: &UnitQuaternion, [r, p, y]: [f64; 3]) -> f64 {
    let from_angles = UnitQuaternion::from_euler_angles(r, p, y).to_rotation_matrix();
    (from_angles.matrix() - q.to_rotation_matrix().matrix()).amax()
}

/// Checks the ranges, the rotation and (away from gimbal lock) the
/// angles of `q`; returns the largest angle difference (0 near the lock).
fn check(q: &UnitQuaternion) -> f64 {
    let got = ours(q);
    let pi = std::f64::consts::PI;
    assert!(got.iter().all(|a| a.is_finite()), "{q:?}: {got:?}");
    assert!(
        got[0] > -pi && got[0] <= pi,
        "roll {} out of (-pi, pi]",
        got[0]
    );
    assert!(
        got[2] > -pi && got[2] <= pi,
        "yaw {} out of (-pi, pi]",
        got[2]
    );
    assert!(
        got[1].abs() <= std::f64::consts::FRAC_PI_2,
        "pitch {}",
        got[1]
    );
    let rot = rotation_error(q, got);
    assert!(
        rot < ROTATION_TOL,
        "{q:?}: rotation off by {rot:e} ({got:?})"
    );
    // The negated quaternion: the same rotation.
    let neg = UnitQuaternion::new_unchecked(-q.into_inner());
    let rot_neg = rotation_error(q, ours(&neg));
    assert!(
        rot_neg < ROTATION_TOL,
        "{q:?} negated: rotation off by {rot_neg:e}"
    );
    let (r, p, y) = q.euler_angles();
    if std::f64::consts::FRAC_PI_2 - p.abs() < AWAY_FROM_LOCK_RAD {
        return 0.0;
    }
    let worst = [r, p, y]
        .iter()
        .zip(&got)
        .map(|(n, o)| angle_diff(*n, *o))
        .fold(0.0, f64::max);
    assert!(
        worst < ANGLE_TOL_RAD,
        "{q:?}: ours {got:?}, nalgebra {:?}",
        (r, p, y)
    );
    worst
}

#[test]
fn random_attitudes_agree_with_nalgebra() {
    let mut rng = Rng(29);
    let mut worst: f64 = 0.0;
    for _ in 0..200_000 {
        worst = worst.max(check(&rng.attitude()));
    }
    eprintln!("largest angle difference against nalgebra: {worst:e} rad");
}

#[test]
fn euler_angles_round_trip_with_small_tilts() {
    // The quads' usual attitudes: a few degrees of roll and pitch, any yaw.
    let mut rng = Rng(7);
    for _ in 0..100_000 {
        let (r, p, y) = (
            rng.range(-0.3, 0.3),
            rng.range(-0.3, 0.3),
            rng.range(-std::f64::consts::PI, std::f64::consts::PI),
        );
        let q = UnitQuaternion::from_euler_angles(r, p, y);
        check(&q);
        let got = ours(&q);
        for (a, b) in got.iter().zip([r, p, y]) {
            assert!(
                angle_diff(*a, b) < ANGLE_TOL_RAD,
                "{got:?} vs {:?}",
                (r, p, y)
            );
        }
    }
}

#[test]
fn near_and_at_gimbal_lock_the_rotation_is_the_same() {
    let mut rng = Rng(90);
    let half_pi = std::f64::consts::FRAC_PI_2;
    for k in 0..100_000 {
        // Pitch within 1e-2 … 1e-17 rad of ±90° (and exactly there), any
        // roll and yaw.
        let off = if k % 10 == 0 {
            0.0
        } else {
            10f64.powf(rng.range(-17.0, -2.0))
        };
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        let (r, y) = (rng.range(-3.2, 3.2), rng.range(-3.2, 3.2));
        let q = UnitQuaternion::from_euler_angles(r, sign * (half_pi - off), y);
        check(&q);
        let got = ours(&q);
        assert!(
            (got[1] - sign * (half_pi - off)).abs() < 1e-8,
            "pitch {got:?}"
        );
    }
}

#[test]
fn at_gimbal_lock_yaw_is_zero_as_nalgebra_has_it() {
    for (roll, sign) in [(0.3, 1.0), (-2.0, 1.0), (1.0, -1.0), (3.0, -1.0)] {
        let pitch = sign * std::f64::consts::FRAC_PI_2;
        let q = UnitQuaternion::from_euler_angles(roll, pitch, 0.0);
        let got = ours(&q);
        let (nr, np, ny) = q.euler_angles();
        assert_eq!(got[1], pitch, "{got:?}");
        assert_eq!(got[2], 0.0, "{got:?}");
        assert!(angle_diff(got[0], roll) < ANGLE_TOL_RAD, "{got:?}");
        // nalgebra sees the lock only when its matrix entry is exactly ±1:
        // a rounding short of it (roll 0.3 or 1.0 here), its `asin` and
        // `atan2`s of near-zero entries give angles that describe another
        // rotation (0.04 and 0.1 away here, up to a whole rotation
        // elsewhere); ours describe this one.
        assert!(rotation_error(&q, got) < ROTATION_TOL);
        if np.abs() == std::f64::consts::FRAC_PI_2 {
            assert_eq!(ny, 0.0);
            assert!(
                angle_diff(nr, got[0]) < ANGLE_TOL_RAD,
                "{got:?} vs {:?}",
                (nr, np, ny)
            );
        }
    }
}

#[test]
fn the_axes_and_the_identity() {
    let pi = std::f64::consts::PI;
    let cases = [
        ([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ([0.0, 1.0, 0.0, 0.0], [pi, 0.0, 0.0]),
        ([0.0, 0.0, 0.0, 1.0], [0.0, 0.0, pi]),
        ([0.0, 0.0, 0.0, -1.0], [0.0, 0.0, pi]),
    ];
    for (q, want) in cases {
        let got = euler(q);
        for (a, b) in got.iter().zip(want) {
            assert!(angle_diff(*a, b) < ANGLE_TOL_RAD, "{q:?}: {got:?}");
        }
        // nalgebra agrees.
        let u = UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3]));
        check(&u);
    }
}

#[test]
fn four_lanes_equal_one_by_one() {
    let mut rng = Rng(4);
    for _ in 0..10_000 {
        let qs: Vec<UnitQuaternion> = (0..4).map(|_| rng.attitude()).collect();
        let lane = |f: fn(&UnitQuaternion) -> f64| {
            f64x4::new([f(&qs[0]), f(&qs[1]), f(&qs[2]), f(&qs[3])])
        };
        let all = attitude::euler_x4(lane(|q| q.w), lane(|q| q.i), lane(|q| q.j), lane(|q| q.k));
        for (j, q) in qs.iter().enumerate() {
            let one = ours(q);
            for c in 0..3 {
                assert_eq!(all[c].to_array()[j].to_bits(), one[c].to_bits());
            }
        }
    }
}

#[test]
fn normalised_and_rotated_with_nalgebras_bits() {
    let mut rng = Rng(278);
    for _ in 0..50_000 {
        // Quaternions as a body stores them: unit to a few parts in 1e-12,
        // and some far from it.
        let raw: Vec<Quaternion> = (0..4)
            .map(|k| {
                let s = if k == 3 {
                    rng.range(0.5, 2.0)
                } else {
                    1.0 + rng.range(-1e-12, 1e-12)
                };
                rng.attitude().into_inner() * s
            })
            .collect();
        let vel: Vec<Vector3> = (0..4)
            .map(|_| {
                Vector3::new(
                    rng.range(-30.0, 30.0),
                    rng.range(-30.0, 30.0),
                    rng.range(-5.0, 5.0),
                )
            })
            .collect();
        let lane = |f: &dyn Fn(usize) -> f64| f64x4::new([f(0), f(1), f(2), f(3)]);
        let q = attitude::normalize_x4([
            lane(&|j| raw[j].w),
            lane(&|j| raw[j].i),
            lane(&|j| raw[j].j),
            lane(&|j| raw[j].k),
        ]);
        let v = attitude::rotate_x4(
            q,
            [
                lane(&|j| vel[j].x),
                lane(&|j| vel[j].y),
                lane(&|j| vel[j].z),
            ],
        );
        for j in 0..4 {
            let want = UnitQuaternion::new_normalize(raw[j]);
            let got = [0, 1, 2, 3].map(|c| q[c].to_array()[j]);
            assert_eq!(
                got.map(f64::to_bits),
                [want.w, want.i, want.j, want.k].map(f64::to_bits)
            );
            let want_v = want * vel[j];
            let got_v = [0, 1, 2].map(|c| v[c].to_array()[j]);
            assert_eq!(
                got_v.map(f64::to_bits),
                [want_v.x, want_v.y, want_v.z].map(f64::to_bits)
            );
        }
    }
}
