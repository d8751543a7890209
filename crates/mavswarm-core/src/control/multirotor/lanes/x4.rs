//! Four `f64` lanes in one AVX register, and their masks: the arithmetic
//! of the inner loops' lane kernel ([`super::lanes`]).
//!
//! Every operation is the IEEE operation the scalar code performs (add,
//! subtract, multiply, divide, square root, sign flip, ordered or
//! unordered comparisons as Rust's operators), lane by lane, so a lane's
//! result is the scalar result bit for bit. The operations are only valid
//! inside a function compiled with AVX (`#[target_feature(enable =
//! "avx")]`) that runs after the CPU was found to have it; they are
//! inlined there. This module's items are private to the kernel, which
//! keeps to that.

use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use crate::math::Real;

/// Four values, one per lane.
#[derive(Clone, Copy)]
pub(super) struct X4(__m256d);

/// Four lane conditions (all bits set: true).
#[derive(Clone, Copy)]
pub(super) struct M4(__m256d);

// SAFETY (every `unsafe` block below): the intrinsics need AVX. They run
// only inlined into the kernel, which is compiled with AVX and called only
// when `is_x86_feature_detected!("avx")` holds (see `super::lanes`); the
// loads and stores go through arrays of four `f64` of their own.

impl X4 {
    /// Every lane `x`.
    #[inline(always)]
    pub(super) fn splat(x: Real) -> Self {
        unsafe { Self(_mm256_set1_pd(x)) }
    }

    /// Lane `l` holds `a[l]`.
    #[inline(always)]
    pub(super) fn new(a: [Real; 4]) -> Self {
        unsafe { Self(_mm256_loadu_pd(a.as_ptr())) }
    }

    /// The lanes as an array.
    #[inline(always)]
    pub(super) fn to_array(self) -> [Real; 4] {
        let mut a = [0.0; 4];
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) };
        a
    }

    /// `Real::sqrt` per lane.
    #[inline(always)]
    pub(super) fn sqrt(self) -> Self {
        unsafe { Self(_mm256_sqrt_pd(self.0)) }
    }

    /// `mask ? a : b` per lane.
    #[inline(always)]
    pub(super) fn select(mask: M4, a: Self, b: Self) -> Self {
        unsafe { Self(_mm256_blendv_pd(b.0, a.0, mask.0)) }
    }

    /// `let mut r = self; if r < lo { r = lo } if r > hi { r = hi }`, the
    /// multirotor controller's `clamp`, per lane.
    #[inline(always)]
    pub(super) fn clamp(self, lo: Self, hi: Self) -> Self {
        let r = Self::select(self.lt(lo), lo, self);
        Self::select(r.gt(hi), hi, r)
    }

    /// `Real::max` per lane (on the scalar code, as the scalar path).
    #[inline(always)]
    pub(super) fn max(self, o: Self) -> Self {
        let (a, b) = (self.to_array(), o.to_array());
        Self::new([
            a[0].max(b[0]),
            a[1].max(b[1]),
            a[2].max(b[2]),
            a[3].max(b[3]),
        ])
    }

    #[inline(always)]
    fn cmp<const C: i32>(self, o: Self) -> M4 {
        unsafe { M4(_mm256_cmp_pd::<C>(self.0, o.0)) }
    }

    /// `<` per lane (false with a NaN).
    #[inline(always)]
    pub(super) fn lt(self, o: Self) -> M4 {
        self.cmp::<_CMP_LT_OQ>(o)
    }

    /// `<=` per lane.
    #[inline(always)]
    pub(super) fn le(self, o: Self) -> M4 {
        self.cmp::<_CMP_LE_OQ>(o)
    }

    /// `>` per lane.
    #[inline(always)]
    pub(super) fn gt(self, o: Self) -> M4 {
        self.cmp::<_CMP_GT_OQ>(o)
    }

    /// `>=` per lane.
    #[inline(always)]
    pub(super) fn ge(self, o: Self) -> M4 {
        self.cmp::<_CMP_GE_OQ>(o)
    }

    /// `==` per lane.
    #[inline(always)]
    pub(super) fn eq(self, o: Self) -> M4 {
        self.cmp::<_CMP_EQ_OQ>(o)
    }

    /// `!=` per lane (true with a NaN).
    #[inline(always)]
    pub(super) fn ne(self, o: Self) -> M4 {
        self.cmp::<_CMP_NEQ_UQ>(o)
    }
}

impl M4 {
    /// Lane `l` holds `b[l]`.
    #[inline(always)]
    pub(super) fn new(b: [bool; 4]) -> Self {
        let m = |b: bool| if b { Real::from_bits(u64::MAX) } else { 0.0 };
        Self(X4::new([m(b[0]), m(b[1]), m(b[2]), m(b[3])]).0)
    }

    /// The lanes as an array.
    #[inline(always)]
    pub(super) fn to_array(self) -> [bool; 4] {
        let bits = unsafe { _mm256_movemask_pd(self.0) };
        [bits & 1 != 0, bits & 2 != 0, bits & 4 != 0, bits & 8 != 0]
    }

    /// True when every lane is.
    #[inline(always)]
    pub(super) fn all(self) -> bool {
        unsafe { _mm256_movemask_pd(self.0) == 0b1111 }
    }

    /// True when no lane is.
    #[inline(always)]
    pub(super) fn none(self) -> bool {
        unsafe { _mm256_movemask_pd(self.0) == 0 }
    }
}

macro_rules! x4_op {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for X4 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                unsafe { Self($intr(self.0, o.0)) }
            }
        }
    };
}
x4_op!(Add, add, _mm256_add_pd);
x4_op!(Sub, sub, _mm256_sub_pd);
x4_op!(Mul, mul, _mm256_mul_pd);
x4_op!(Div, div, _mm256_div_pd);

impl Neg for X4 {
    type Output = Self;
    /// The sign bit flipped, as `-x`.
    #[inline(always)]
    fn neg(self) -> Self {
        unsafe { Self(_mm256_xor_pd(self.0, _mm256_set1_pd(-0.0))) }
    }
}

impl BitAnd for M4 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        unsafe { Self(_mm256_and_pd(self.0, o.0)) }
    }
}

impl BitOr for M4 {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        unsafe { Self(_mm256_or_pd(self.0, o.0)) }
    }
}

impl Not for M4 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        unsafe {
            let ones = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
            Self(_mm256_xor_pd(self.0, ones))
        }
    }
}
