//! atan, asin and exp lane by lane, for the planes' lanes and their scalar
//! path alike (a lone plane and the autopilot take lane 0 of one).
//!
//! Each lane goes through a fixed sequence of IEEE operations (Cephes'
//! rational and polynomial approximations; their range reductions are
//! selections, atan2's quadrants a fix-up per lane), so a lane's value does
//! not depend on its neighbours, the lane width or the SIMD extension the
//! block was compiled for (Rust never fuses a multiply and an add), and the
//! compiler vectorises the block, where libm would be a call per lane.
//! Within two ulps of libm on the ranges the planes use; a test checks it.
//!
//! `wide`'s f64x4 has the same approximations, but in this build it runs as
//! pairs of SSE2 registers with scalar 64-bit compares, for about twice these
//! instructions in the AVX2 block.

use super::F;
use crate::math::Real;

/// tan(3π/8) and the bits π/4 and π/2 lose in a double (Cephes' atan).
const TAN_3PI_8: Real = 2.414_213_562_373_095;
const MORE_BITS: Real = 6.123_233_995_736_766e-17;

/// Cephes' atan: P(z²)/Q(z²) on the reduced argument.
const ATAN_P: [Real; 5] = [
    -8.750_608_600_031_904e-1,
    -1.615_753_718_733_365e1,
    -7.500_855_792_314_705e1,
    -1.228_866_684_490_136e2,
    -6.485_021_904_942_025e1,
];
const ATAN_Q: [Real; 5] = [
    2.485_846_490_142_306e1,
    1.650_270_098_316_988e2,
    4.328_810_604_912_903e2,
    4.853_903_996_359_137e2,
    1.945_506_571_482_614e2,
];

/// Cephes' asin: R/S near ±1 (|x| > 0.625), P/Q elsewhere.
const ASIN_R: [Real; 5] = [
    2.967_721_961_301_243e-3,
    -5.634_242_780_008_964e-1,
    6.968_710_824_104_713,
    -2.556_901_049_652_824e1,
    2.853_665_548_261_061e1,
];
const ASIN_S: [Real; 4] = [
    -2.194_779_531_642_920_6e1,
    1.470_656_354_026_815e2,
    -3.838_770_957_603_691e2,
    3.424_398_657_913_078e2,
];
const ASIN_P: [Real; 6] = [
    4.253_011_369_004_428e-3,
    -6.019_598_008_014_124e-1,
    5.444_622_390_564_711,
    -1.626_247_967_210_700_2e1,
    1.956_261_983_317_594_7e1,
    -8.198_089_802_484_824,
];
const ASIN_Q: [Real; 5] = [
    -1.474_091_372_988_853_8e1,
    7.049_610_280_856_842e1,
    -1.471_791_292_232_726e2,
    1.395_105_614_657_485_7e2,
    -4.918_853_881_490_881e1,
];

/// Cephes' exp: e^r = 1 + 2 r P(r²) / (Q(r²) − r P(r²)) for
/// |r| ≤ ln 2 / 2, and ln 2 in two parts.
const EXP_P: [Real; 3] = [
    1.261_771_930_748_105_9e-4,
    3.029_944_077_074_419_6e-2,
    9.999_999_999_999_999e-1,
];
const EXP_Q: [Real; 4] = [
    3.001_985_051_386_644_5e-6,
    2.524_483_403_496_841e-3,
    2.272_655_482_081_550_3e-1,
    2.0,
];
const LN2_HI: Real = 6.931_457_519_531_25e-1;
const LN2_LO: Real = 1.428_606_820_309_417_2e-6;
/// 1.5 · 2⁵²: adding and subtracting it rounds to an integer (|x| < 2⁵¹).
const ROUNDER: Real = 6_755_399_441_055_744.0;

/// c₀ zⁿ + c₁ zⁿ⁻¹ + … + cₙ by Horner's rule.
#[inline(always)]
fn poly<const N: usize, const K: usize>(z: F<N>, c: &[Real; K]) -> F<N> {
    let mut acc = F::splat(c[0]);
    for k in &c[1..] {
        acc = acc * z + F::splat(*k);
    }
    acc
}

/// zⁿ + c₀ zⁿ⁻¹ + … + cₙ₋₁ (a leading coefficient of 1).
#[inline(always)]
fn poly1<const N: usize, const K: usize>(z: F<N>, c: &[Real; K]) -> F<N> {
    let mut acc = z + F::splat(c[0]);
    for k in &c[1..] {
        acc = acc * z + F::splat(*k);
    }
    acc
}

impl<const N: usize> F<N> {
    /// |x| lane by lane.
    #[inline(always)]
    fn abs(self) -> Self {
        let mut r = self;
        for x in &mut r.0 {
            *x = x.abs();
        }
        r
    }

    /// |self| with the sign of `sign`, lane by lane.
    #[inline(always)]
    fn with_sign_of(self, sign: Self) -> Self {
        let mut r = self;
        for (x, s) in r.0.iter_mut().zip(sign.0) {
            *x = x.copysign(s);
        }
        r
    }

    /// atan of each lane, rad (±π/2 at ±∞, NaN at NaN).
    #[inline(always)]
    pub(crate) fn atan(self) -> Self {
        let (zero, one) = (Self::ZERO, Self::splat(1.0));
        let t = self.abs();
        let big = Self::splat(TAN_3PI_8);
        let mid = Self::splat(0.66);
        // The reduced argument: t, (t − 1)/(t + 1) past 0.66, −1/t past
        // tan(3π/8); and the angle it is reduced by.
        let num = t.gt_select(big, -one, t.gt_select(mid, t - one, t));
        let den = t.gt_select(big, t, t.gt_select(mid, t + one, one));
        let z = num / den;
        let base = t.gt_select(
            big,
            Self::splat(std::f64::consts::FRAC_PI_2),
            t.gt_select(mid, Self::splat(std::f64::consts::FRAC_PI_4), zero),
        );
        let more = t.gt_select(
            big,
            Self::splat(MORE_BITS),
            t.gt_select(mid, Self::splat(0.5 * MORE_BITS), zero),
        );
        let zz = z * z;
        let p = zz * poly(zz, &ATAN_P) / poly1(zz, &ATAN_Q);
        let y = base + (z * p + z + more);
        y.with_sign_of(self)
    }

    /// atan2(self, x) of each lane, rad in [−π, π], for finite `self`
    /// and `x` or one of them infinite: atan(y / x), by π towards y's
    /// side where x < 0, ±π/2 where x = ±0, and libm's signed zeros and
    /// ±π where both are zero.
    #[inline(always)]
    pub(crate) fn atan2(self, x: Self) -> Self {
        let y = self;
        let pi = Self::splat(std::f64::consts::PI);
        let half_pi = Self::splat(std::f64::consts::FRAC_PI_2);
        let a = (y / x).atan();
        let mut r = a;
        for l in 0..N {
            let (yl, xl) = (y.0[l], x.0[l]);
            if xl < 0.0 {
                r.0[l] = a.0[l] + pi.0[l].copysign(yl);
            } else if xl == 0.0 {
                r.0[l] = if yl != 0.0 {
                    half_pi.0[l].copysign(yl)
                } else if xl.is_sign_negative() {
                    pi.0[l].copysign(yl)
                } else {
                    yl
                };
            }
        }
        r
    }

    /// asin of each lane in [−1, 1], rad (NaN outside).
    #[inline(always)]
    pub(crate) fn asin(self) -> Self {
        let a = self.abs();
        let edge = Self::splat(0.625);
        // |x| ≤ 0.625: a + a · a² P(a²)/Q(a²).
        let zz = a * a;
        let inner = a * (zz * poly(zz, &ASIN_P) / poly1(zz, &ASIN_Q)) + a;
        let mut y = inner;
        if a.0.iter().any(|x| *x > 0.625) {
            // Near ±1: π/2 − asin's complement from √(2(1 − |x|)).
            let quarter = Self::splat(std::f64::consts::FRAC_PI_4);
            let w = Self::splat(1.0) - a;
            let p = w * poly(w, &ASIN_R) / poly1(w, &ASIN_S);
            let s = (w + w).sqrt();
            let outer = quarter - s - (s * p - Self::splat(MORE_BITS)) + quarter;
            y = a.gt_select(edge, outer, inner);
        }
        let nan = Self::splat(Real::NAN);
        a.gt_select(Self::splat(1.0), nan, y).with_sign_of(self)
    }

    /// e^x of each lane, for |x| ≤ 700 (the planes' exponents stay within
    /// ±50; NaN at NaN).
    #[inline(always)]
    pub(crate) fn exp(self) -> Self {
        let rounder = Self::splat(ROUNDER);
        let n = (self * Self::splat(std::f64::consts::LOG2_E) + rounder) - rounder;
        let r = self - n * Self::splat(LN2_HI) - n * Self::splat(LN2_LO);
        let rr = r * r;
        let rp = r * poly(rr, &EXP_P);
        let e_r = Self::splat(1.0) + Self::splat(2.0) * (rp / (poly(rr, &EXP_Q) - rp));
        // 2ⁿ from its bits: n + 1023 in the low bits of n + 1023 + 2⁵²,
        // shifted into the exponent field.
        let biased = n + Self::splat(1023.0 + 4_503_599_627_370_496.0);
        let mut two_n = Self::ZERO;
        for (p, b) in two_n.0.iter_mut().zip(biased.0) {
            *p = Real::from_bits(b.to_bits() << 52);
        }
        e_r * two_n
    }
}

/// atan(x), rad: [`F::atan`] of one lane.
#[inline]
pub(crate) fn atan(x: Real) -> Real {
    F([x]).atan().0[0]
}

/// atan2(y, x), rad: [`F::atan2`] of one lane.
#[inline]
pub(crate) fn atan2(y: Real, x: Real) -> Real {
    F([y]).atan2(F([x])).0[0]
}

/// asin(x), rad: [`F::asin`] of one lane.
#[cfg(test)]
fn asin(x: Real) -> Real {
    F([x]).asin().0[0]
}

/// e^x: [`F::exp`] of one lane.
#[cfg(test)]
fn exp(x: Real) -> Real {
    F([x]).exp().0[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in ulps between two finite doubles of the same sign.
    fn ulps(a: Real, b: Real) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} {b}");
        a.to_bits().abs_diff(b.to_bits())
    }

    /// Values spread over `[lo, hi]`, the ends included.
    fn spread(lo: Real, hi: Real, n: u32) -> impl Iterator<Item = Real> {
        (0..=n).map(move |i| lo + (hi - lo) * Real::from(i) / Real::from(n))
    }

    #[test]
    fn atan_asin_exp_are_libms_within_two_ulps() {
        let mut worst = [0u64; 3];
        let wide = spread(-40.0, 40.0, 40_000).chain(spread(-1e-3, 1e-3, 2000));
        for x in wide.chain([1e300, -1e-300, 0.66, 2.414_213_562_373_095]) {
            worst[0] = worst[0].max(ulps(atan(x), x.atan()));
        }
        for x in spread(-1.0, 1.0, 40_000).chain(spread(-1e-4, 1e-4, 2000)) {
            worst[1] = worst[1].max(ulps(asin(x), x.asin()));
        }
        for x in spread(-50.0, 50.0, 40_000).chain(spread(-1e-3, 1e-3, 2000)) {
            worst[2] = worst[2].max(ulps(exp(x), x.exp()));
        }
        assert!(
            worst.iter().all(|w| *w <= 2),
            "atan, asin, exp: {worst:?} ulps"
        );
        assert_eq!(atan(0.0), 0.0);
        assert!(atan(-0.0).is_sign_negative());
        assert_eq!(asin(0.0), 0.0);
        assert_eq!(asin(1.0), std::f64::consts::FRAC_PI_2);
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(atan(Real::INFINITY), std::f64::consts::FRAC_PI_2);
        assert_eq!(atan(Real::NEG_INFINITY), -std::f64::consts::FRAC_PI_2);
        assert!(atan(Real::NAN).is_nan() && asin(Real::NAN).is_nan() && exp(Real::NAN).is_nan());
        assert!(asin(1.0 + 1e-15).is_nan());
    }

    #[test]
    fn atan2_is_libms_within_two_ulps_in_every_quadrant() {
        let mut worst = 0;
        for i in 0..=20_000 {
            let angle = -std::f64::consts::PI + std::f64::consts::TAU * Real::from(i) / 20_000.0;
            for r in [1e-9, 0.7, 3.0, 2e4] {
                let (y, x) = (r * angle.sin(), r * angle.cos());
                worst = worst.max(ulps(atan2(y, x), y.atan2(x)));
            }
        }
        assert!(worst <= 2, "atan2: {worst} ulps");
        for (y, x) in [
            (0.0, 0.0),
            (-0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (2.0, 0.0),
            (-2.0, -0.0),
            (1.0, Real::NEG_INFINITY),
            (Real::INFINITY, -1.0),
            (-3.0, Real::INFINITY),
        ] {
            let (ours, libm) = (atan2(y, x), Real::atan2(y, x));
            assert_eq!(ours.to_bits(), libm.to_bits(), "atan2({y}, {x})");
        }
    }

    #[test]
    fn a_lane_does_not_depend_on_its_neighbours() {
        let xs = F([0.37, -0.91, 1e-7, 0.625]);
        type Pair = (fn(F<4>) -> F<4>, fn(F<1>) -> F<1>);
        let fs: [Pair; 3] = [(F::atan, F::atan), (F::asin, F::asin), (F::exp, F::exp)];
        for (f4, f1) in fs {
            let four = f4(xs);
            for (l, x) in xs.0.iter().enumerate() {
                let mut others = F([0.5, -0.25, 1.0, 0.0]);
                others.0[l] = *x;
                assert_eq!(f4(others).0[l].to_bits(), four.0[l].to_bits());
                assert_eq!(f1(F([*x])).0[0].to_bits(), four.0[l].to_bits());
            }
        }
    }
}
