//! Four `f32` lanes: SSE on x86_64 (part of its baseline, so the binary
//! runs on any x86_64 CPU), plain arrays elsewhere.
//!
//! Every operation has exactly the semantics of the scalar code it
//! replaces, lane by lane: `min`/`max` are `a < b ? a : b` and
//! `a > b ? a : b` (what `minps`/`maxps` compute, NaN handling included),
//! so a box test on four lanes decides as four scalar tests would.

#[cfg(target_arch = "x86_64")]
mod imp {
    use std::arch::x86_64::*;

    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub struct F4(__m128);

    // SAFETY (every `unsafe` below): SSE and SSE2 are part of the x86_64
    // baseline, so the intrinsics are always available; none of them reads
    // or writes memory through a pointer. (On toolchains from 1.87 they are
    // safe functions, hence `unused_unsafe`.)
    #[allow(unused_unsafe)]
    impl F4 {
        #[inline(always)]
        pub fn new(a: [f32; 4]) -> F4 {
            unsafe { F4(_mm_set_ps(a[3], a[2], a[1], a[0])) }
        }
        #[inline(always)]
        pub fn splat(x: f32) -> F4 {
            unsafe { F4(_mm_set1_ps(x)) }
        }
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            // SAFETY: `__m128` and `[f32; 4]` have the same size and every
            // bit pattern is valid for both.
            unsafe { std::mem::transmute::<__m128, [f32; 4]>(self.0) }
        }
        /// `self < o ? self : o`, lane by lane.
        #[inline(always)]
        pub fn min(self, o: F4) -> F4 {
            unsafe { F4(_mm_min_ps(self.0, o.0)) }
        }
        /// `self > o ? self : o`, lane by lane.
        #[inline(always)]
        pub fn max(self, o: F4) -> F4 {
            unsafe { F4(_mm_max_ps(self.0, o.0)) }
        }
        /// `self >= 0 ? a : b`, lane by lane.
        #[inline(always)]
        pub fn select_non_negative(self, a: F4, b: F4) -> F4 {
            unsafe {
                let m = _mm_cmpge_ps(self.0, _mm_setzero_ps());
                F4(_mm_or_ps(_mm_and_ps(m, a.0), _mm_andnot_ps(m, b.0)))
            }
        }
        /// All-ones lanes where `self < o` (a mask for `and`/`or`/`bits`).
        #[inline(always)]
        pub fn lt(self, o: F4) -> F4 {
            unsafe { F4(_mm_cmplt_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn gt(self, o: F4) -> F4 {
            unsafe { F4(_mm_cmpgt_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn eq(self, o: F4) -> F4 {
            unsafe { F4(_mm_cmpeq_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn and(self, o: F4) -> F4 {
            unsafe { F4(_mm_and_ps(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn or(self, o: F4) -> F4 {
            unsafe { F4(_mm_or_ps(self.0, o.0)) }
        }
        /// `!self & o`, bitwise.
        #[inline(always)]
        pub fn andnot(self, o: F4) -> F4 {
            unsafe { F4(_mm_andnot_ps(self.0, o.0)) }
        }
        /// Bit `i` set where lane `i` has its sign bit set (a mask lane).
        #[inline(always)]
        pub fn bits(self) -> u32 {
            unsafe { _mm_movemask_ps(self.0) as u32 }
        }
        /// Bit `i` set where lane `i` of `self <= o`.
        #[inline(always)]
        pub fn le_mask(self, o: F4) -> u32 {
            unsafe { _mm_movemask_ps(_mm_cmple_ps(self.0, o.0)) as u32 }
        }
    }

    macro_rules! arithmetic {
        ($($trait:ident $method:ident $intrinsic:ident),*) => {$(
            impl std::ops::$trait for F4 {
                type Output = F4;
                #[inline(always)]
                #[allow(unused_unsafe)]
                fn $method(self, o: F4) -> F4 {
                    unsafe { F4($intrinsic(self.0, o.0)) }
                }
            }
        )*};
    }
    arithmetic!(Add add _mm_add_ps, Sub sub _mm_sub_ps, Mul mul _mm_mul_ps, Div div _mm_div_ps);
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub struct F4([f32; 4]);

    impl F4 {
        #[inline(always)]
        fn map(self, o: F4, f: impl Fn(f32, f32) -> f32) -> F4 {
            F4([f(self.0[0], o.0[0]), f(self.0[1], o.0[1]), f(self.0[2], o.0[2]), f(self.0[3], o.0[3])])
        }
        #[inline(always)]
        pub fn new(a: [f32; 4]) -> F4 {
            F4(a)
        }
        #[inline(always)]
        pub fn splat(x: f32) -> F4 {
            F4([x; 4])
        }
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            self.0
        }
        #[inline(always)]
        pub fn min(self, o: F4) -> F4 {
            self.map(o, |a, b| if a < b { a } else { b })
        }
        #[inline(always)]
        pub fn max(self, o: F4) -> F4 {
            self.map(o, |a, b| if a > b { a } else { b })
        }
        #[inline(always)]
        pub fn select_non_negative(self, a: F4, b: F4) -> F4 {
            F4(std::array::from_fn(|i| if self.0[i] >= 0.0 { a.0[i] } else { b.0[i] }))
        }
        #[inline(always)]
        fn test(self, o: F4, f: impl Fn(f32, f32) -> bool) -> F4 {
            self.map(o, |a, b| f32::from_bits(if f(a, b) { u32::MAX } else { 0 }))
        }
        #[inline(always)]
        fn bitwise(self, o: F4, f: impl Fn(u32, u32) -> u32) -> F4 {
            self.map(o, |a, b| f32::from_bits(f(a.to_bits(), b.to_bits())))
        }
        #[inline(always)]
        pub fn lt(self, o: F4) -> F4 {
            self.test(o, |a, b| a < b)
        }
        #[inline(always)]
        pub fn gt(self, o: F4) -> F4 {
            self.test(o, |a, b| a > b)
        }
        #[inline(always)]
        pub fn eq(self, o: F4) -> F4 {
            self.test(o, |a, b| a == b)
        }
        #[inline(always)]
        pub fn and(self, o: F4) -> F4 {
            self.bitwise(o, |a, b| a & b)
        }
        #[inline(always)]
        pub fn or(self, o: F4) -> F4 {
            self.bitwise(o, |a, b| a | b)
        }
        #[inline(always)]
        pub fn andnot(self, o: F4) -> F4 {
            self.bitwise(o, |a, b| !a & b)
        }
        #[inline(always)]
        pub fn bits(self) -> u32 {
            (0..4).fold(0, |m, i| m | ((self.0[i].to_bits() >> 31) << i))
        }
        #[inline(always)]
        pub fn le_mask(self, o: F4) -> u32 {
            (0..4).fold(0, |m, i| m | (((self.0[i] <= o.0[i]) as u32) << i))
        }
    }

    macro_rules! arithmetic {
        ($($trait:ident $method:ident $op:tt),*) => {$(
            impl std::ops::$trait for F4 {
                type Output = F4;
                #[inline(always)]
                fn $method(self, o: F4) -> F4 {
                    self.map(o, |a, b| a $op b)
                }
            }
        )*};
    }
    arithmetic!(Add add +, Sub sub -, Mul mul *, Div div /);
}

pub use imp::F4;

/// `N` lanes of `R` as the wide BVH's slab test uses them: the operations
/// of [`F4`] with the same per-lane semantics, on `N` lanes.
///
/// Implemented for `f32` by [`F4`] (4 lanes), [`F4x2`] (8 lanes as two
/// halves, any CPU) and, on x86_64, [`F8`] (8 lanes in one AVX register,
/// only for code compiled with AVX enabled); for `f64` by [`F64x2x2`]
/// (4 lanes as two halves, any CPU) and, on x86_64, [`F64x4`] (4 lanes in
/// one AVX register, the same restriction as `F8`).
pub trait Lanes<const N: usize, R = f32>: Copy + Sub<Output = Self> + Mul<Output = Self> {
    fn load(a: &[R; N]) -> Self;
    /// `f32` values, converted exactly (for `R = f64`, widened).
    fn load_f32(a: &[f32; N]) -> Self;
    fn splat(x: R) -> Self;
    fn to_array(self) -> [R; N];
    /// `self < o ? self : o`, lane by lane.
    fn min(self, o: Self) -> Self;
    /// `self > o ? self : o`, lane by lane.
    fn max(self, o: Self) -> Self;
    /// `self >= 0 ? a : b`, lane by lane.
    fn select_non_negative(self, a: Self, b: Self) -> Self;
    /// Bit `i` set where lane `i` of `self <= o`.
    fn le_mask(self, o: Self) -> u32;
}

use std::ops::{Mul, Sub};

impl Lanes<4> for F4 {
    #[inline(always)]
    fn load_f32(a: &[f32; 4]) -> F4 {
        F4::load(a)
    }
    #[inline(always)]
    fn load(a: &[f32; 4]) -> F4 {
        F4::new(*a)
    }
    #[inline(always)]
    fn splat(x: f32) -> F4 {
        F4::splat(x)
    }
    #[inline(always)]
    fn to_array(self) -> [f32; 4] {
        F4::to_array(self)
    }
    #[inline(always)]
    fn min(self, o: F4) -> F4 {
        F4::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: F4) -> F4 {
        F4::max(self, o)
    }
    #[inline(always)]
    fn select_non_negative(self, a: F4, b: F4) -> F4 {
        F4::select_non_negative(self, a, b)
    }
    #[inline(always)]
    fn le_mask(self, o: F4) -> u32 {
        F4::le_mask(self, o)
    }
}

/// Eight lanes as two [`F4`] halves (lanes 0-3, then 4-7): the 8-wide BVH
/// on CPUs without AVX, with the same results as [`F8`].
#[derive(Clone, Copy, Debug)]
pub struct F4x2(F4, F4);

impl Sub for F4x2 {
    type Output = F4x2;
    #[inline(always)]
    fn sub(self, o: F4x2) -> F4x2 {
        F4x2(self.0 - o.0, self.1 - o.1)
    }
}

impl Mul for F4x2 {
    type Output = F4x2;
    #[inline(always)]
    fn mul(self, o: F4x2) -> F4x2 {
        F4x2(self.0 * o.0, self.1 * o.1)
    }
}

impl Lanes<8> for F4x2 {
    #[inline(always)]
    fn load_f32(a: &[f32; 8]) -> F4x2 {
        F4x2::load(a)
    }
    #[inline(always)]
    fn load(a: &[f32; 8]) -> F4x2 {
        F4x2(F4::new([a[0], a[1], a[2], a[3]]), F4::new([a[4], a[5], a[6], a[7]]))
    }
    #[inline(always)]
    fn splat(x: f32) -> F4x2 {
        F4x2(F4::splat(x), F4::splat(x))
    }
    #[inline(always)]
    fn to_array(self) -> [f32; 8] {
        let (a, b) = (self.0.to_array(), self.1.to_array());
        [a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]]
    }
    #[inline(always)]
    fn min(self, o: F4x2) -> F4x2 {
        F4x2(self.0.min(o.0), self.1.min(o.1))
    }
    #[inline(always)]
    fn max(self, o: F4x2) -> F4x2 {
        F4x2(self.0.max(o.0), self.1.max(o.1))
    }
    #[inline(always)]
    fn select_non_negative(self, a: F4x2, b: F4x2) -> F4x2 {
        F4x2(self.0.select_non_negative(a.0, b.0), self.1.select_non_negative(a.1, b.1))
    }
    #[inline(always)]
    fn le_mask(self, o: F4x2) -> u32 {
        self.0.le_mask(o.0) | (self.1.le_mask(o.1) << 4)
    }
}

/// Eight lanes in one AVX register.
///
/// Only for code compiled with AVX enabled (a function with
/// `#[target_feature(enable = "avx2")]` that these `#[inline(always)]`
/// methods are inlined into, entered only after
/// `is_x86_feature_detected!("avx2")`): the methods use AVX instructions
/// without checking for them. `polyhedron::Isa::Avx2` is that guarantee.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct F8(std::arch::x86_64::__m256);

// SAFETY (every `unsafe` in the impls of `F8`): the intrinsics need AVX,
// which every user of `F8` has checked for (see the type); none of them
// touches memory except the unaligned load from a valid `&[f32; 8]`.
#[cfg(target_arch = "x86_64")]
mod avx {
    use super::{F8, Lanes};
    use std::arch::x86_64::*;

    impl std::ops::Sub for F8 {
        type Output = F8;
        #[inline(always)]
        fn sub(self, o: F8) -> F8 {
            unsafe { F8(_mm256_sub_ps(self.0, o.0)) }
        }
    }

    impl std::ops::Mul for F8 {
        type Output = F8;
        #[inline(always)]
        fn mul(self, o: F8) -> F8 {
            unsafe { F8(_mm256_mul_ps(self.0, o.0)) }
        }
    }

    impl Lanes<8> for F8 {
        #[inline(always)]
        fn load_f32(a: &[f32; 8]) -> F8 {
            F8::load(a)
        }
        #[inline(always)]
        fn load(a: &[f32; 8]) -> F8 {
            unsafe { F8(_mm256_loadu_ps(a.as_ptr())) }
        }
        #[inline(always)]
        fn splat(x: f32) -> F8 {
            unsafe { F8(_mm256_set1_ps(x)) }
        }
        #[inline(always)]
        fn to_array(self) -> [f32; 8] {
            // SAFETY: same size, and every bit pattern is valid for both.
            unsafe { std::mem::transmute::<__m256, [f32; 8]>(self.0) }
        }
        #[inline(always)]
        fn min(self, o: F8) -> F8 {
            unsafe { F8(_mm256_min_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn max(self, o: F8) -> F8 {
            unsafe { F8(_mm256_max_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn select_non_negative(self, a: F8, b: F8) -> F8 {
            unsafe {
                let m = _mm256_cmp_ps::<_CMP_GE_OQ>(self.0, _mm256_setzero_ps());
                F8(_mm256_blendv_ps(b.0, a.0, m))
            }
        }
        #[inline(always)]
        fn le_mask(self, o: F8) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0)) as u32 }
        }
    }
}

/// Two `f64` lanes: SSE2 on x86_64 (part of its baseline), a plain array
/// elsewhere; the halves of [`F64x2x2`]. The same per-lane rules as [`F4`]:
/// `min`/`max` are `a < b ? a : b` and `a > b ? a : b` (`minpd`/`maxpd`).
#[cfg(target_arch = "x86_64")]
mod imp64 {
    use std::arch::x86_64::*;

    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub struct F64x2(__m128d);

    // SAFETY (every `unsafe` below): SSE2 is part of the x86_64 baseline;
    // none of the intrinsics touches memory through a pointer.
    #[allow(unused_unsafe)]
    impl F64x2 {
        #[inline(always)]
        pub fn new(a: [f64; 2]) -> F64x2 {
            unsafe { F64x2(_mm_set_pd(a[1], a[0])) }
        }
        #[inline(always)]
        pub fn splat(x: f64) -> F64x2 {
            unsafe { F64x2(_mm_set1_pd(x)) }
        }
        #[inline(always)]
        pub fn to_array(self) -> [f64; 2] {
            // SAFETY: same size, and every bit pattern is valid for both.
            unsafe { std::mem::transmute::<__m128d, [f64; 2]>(self.0) }
        }
        #[inline(always)]
        pub fn min(self, o: F64x2) -> F64x2 {
            unsafe { F64x2(_mm_min_pd(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn max(self, o: F64x2) -> F64x2 {
            unsafe { F64x2(_mm_max_pd(self.0, o.0)) }
        }
        #[inline(always)]
        pub fn select_non_negative(self, a: F64x2, b: F64x2) -> F64x2 {
            unsafe {
                let m = _mm_cmpge_pd(self.0, _mm_setzero_pd());
                F64x2(_mm_or_pd(_mm_and_pd(m, a.0), _mm_andnot_pd(m, b.0)))
            }
        }
        #[inline(always)]
        pub fn le_mask(self, o: F64x2) -> u32 {
            unsafe { _mm_movemask_pd(_mm_cmple_pd(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        pub fn not_gt_mask(self, o: F64x2) -> u32 {
            unsafe { _mm_movemask_pd(_mm_cmpngt_pd(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        pub fn eq_mask(self, o: F64x2) -> u32 {
            unsafe { _mm_movemask_pd(_mm_cmpeq_pd(self.0, o.0)) as u32 }
        }
    }

    impl std::ops::Sub for F64x2 {
        type Output = F64x2;
        #[inline(always)]
        #[allow(unused_unsafe)]
        fn sub(self, o: F64x2) -> F64x2 {
            unsafe { F64x2(_mm_sub_pd(self.0, o.0)) }
        }
    }

    impl std::ops::Add for F64x2 {
        type Output = F64x2;
        #[inline(always)]
        #[allow(unused_unsafe)]
        fn add(self, o: F64x2) -> F64x2 {
            unsafe { F64x2(_mm_add_pd(self.0, o.0)) }
        }
    }

    impl std::ops::Mul for F64x2 {
        type Output = F64x2;
        #[inline(always)]
        #[allow(unused_unsafe)]
        fn mul(self, o: F64x2) -> F64x2 {
            unsafe { F64x2(_mm_mul_pd(self.0, o.0)) }
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp64 {
    #[derive(Clone, Copy, Debug)]
    pub struct F64x2([f64; 2]);

    impl F64x2 {
        #[inline(always)]
        fn map(self, o: F64x2, f: impl Fn(f64, f64) -> f64) -> F64x2 {
            F64x2([f(self.0[0], o.0[0]), f(self.0[1], o.0[1])])
        }
        #[inline(always)]
        pub fn new(a: [f64; 2]) -> F64x2 {
            F64x2(a)
        }
        #[inline(always)]
        pub fn splat(x: f64) -> F64x2 {
            F64x2([x; 2])
        }
        #[inline(always)]
        pub fn to_array(self) -> [f64; 2] {
            self.0
        }
        #[inline(always)]
        pub fn min(self, o: F64x2) -> F64x2 {
            self.map(o, |a, b| if a < b { a } else { b })
        }
        #[inline(always)]
        pub fn max(self, o: F64x2) -> F64x2 {
            self.map(o, |a, b| if a > b { a } else { b })
        }
        #[inline(always)]
        pub fn select_non_negative(self, a: F64x2, b: F64x2) -> F64x2 {
            F64x2(std::array::from_fn(|i| if self.0[i] >= 0.0 { a.0[i] } else { b.0[i] }))
        }
        #[inline(always)]
        pub fn le_mask(self, o: F64x2) -> u32 {
            (self.0[0] <= o.0[0]) as u32 | (((self.0[1] <= o.0[1]) as u32) << 1)
        }
        #[inline(always)]
        pub fn not_gt_mask(self, o: F64x2) -> u32 {
            !(self.0[0] > o.0[0]) as u32 | ((!(self.0[1] > o.0[1]) as u32) << 1)
        }
        #[inline(always)]
        pub fn eq_mask(self, o: F64x2) -> u32 {
            (self.0[0] == o.0[0]) as u32 | (((self.0[1] == o.0[1]) as u32) << 1)
        }
    }

    impl std::ops::Sub for F64x2 {
        type Output = F64x2;
        #[inline(always)]
        fn sub(self, o: F64x2) -> F64x2 {
            self.map(o, |a, b| a - b)
        }
    }

    impl std::ops::Add for F64x2 {
        type Output = F64x2;
        #[inline(always)]
        fn add(self, o: F64x2) -> F64x2 {
            self.map(o, |a, b| a + b)
        }
    }

    impl std::ops::Mul for F64x2 {
        type Output = F64x2;
        #[inline(always)]
        fn mul(self, o: F64x2) -> F64x2 {
            self.map(o, |a, b| a * b)
        }
    }
}

pub use imp64::F64x2;

/// Four `f64` lanes as two [`F64x2`] halves (lanes 0-1, then 2-3): the
/// scene-level wide BVH on any CPU, with the same results as [`F64x4`].
#[derive(Clone, Copy, Debug)]
pub struct F64x2x2(F64x2, F64x2);

impl Sub for F64x2x2 {
    type Output = F64x2x2;
    #[inline(always)]
    fn sub(self, o: F64x2x2) -> F64x2x2 {
        F64x2x2(self.0 - o.0, self.1 - o.1)
    }
}

impl std::ops::Add for F64x2x2 {
    type Output = F64x2x2;
    #[inline(always)]
    fn add(self, o: F64x2x2) -> F64x2x2 {
        F64x2x2(self.0 + o.0, self.1 + o.1)
    }
}

impl Mul for F64x2x2 {
    type Output = F64x2x2;
    #[inline(always)]
    fn mul(self, o: F64x2x2) -> F64x2x2 {
        F64x2x2(self.0 * o.0, self.1 * o.1)
    }
}

impl Lanes<4, f64> for F64x2x2 {
    #[inline(always)]
    fn load_f32(a: &[f32; 4]) -> F64x2x2 {
        F64x2x2(F64x2::new([a[0] as f64, a[1] as f64]), F64x2::new([a[2] as f64, a[3] as f64]))
    }
    #[inline(always)]
    fn load(a: &[f64; 4]) -> F64x2x2 {
        F64x2x2(F64x2::new([a[0], a[1]]), F64x2::new([a[2], a[3]]))
    }
    #[inline(always)]
    fn splat(x: f64) -> F64x2x2 {
        F64x2x2(F64x2::splat(x), F64x2::splat(x))
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        let (a, b) = (self.0.to_array(), self.1.to_array());
        [a[0], a[1], b[0], b[1]]
    }
    #[inline(always)]
    fn min(self, o: F64x2x2) -> F64x2x2 {
        F64x2x2(self.0.min(o.0), self.1.min(o.1))
    }
    #[inline(always)]
    fn max(self, o: F64x2x2) -> F64x2x2 {
        F64x2x2(self.0.max(o.0), self.1.max(o.1))
    }
    #[inline(always)]
    fn select_non_negative(self, a: F64x2x2, b: F64x2x2) -> F64x2x2 {
        F64x2x2(self.0.select_non_negative(a.0, b.0), self.1.select_non_negative(a.1, b.1))
    }
    #[inline(always)]
    fn le_mask(self, o: F64x2x2) -> u32 {
        self.0.le_mask(o.0) | (self.1.le_mask(o.1) << 2)
    }
}

/// Four `f64` lanes in one AVX register.
///
/// Only for code compiled with AVX enabled, as [`F8`]: `World::isa`
/// (a `polyhedron::Isa`) is that guarantee for the scene level.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct F64x4(std::arch::x86_64::__m256d);

// SAFETY (every `unsafe` in the impls of `F64x4`): the intrinsics need AVX,
// which every user of `F64x4` has checked for (see the type); none of them
// touches memory except the unaligned loads from a valid `&[f64; 4]` or `&[f32; 4]`.
#[cfg(target_arch = "x86_64")]
mod avx64 {
    use super::{F64x4, Lanes};
    use std::arch::x86_64::*;

    impl std::ops::Sub for F64x4 {
        type Output = F64x4;
        #[inline(always)]
        fn sub(self, o: F64x4) -> F64x4 {
            unsafe { F64x4(_mm256_sub_pd(self.0, o.0)) }
        }
    }

    impl std::ops::Mul for F64x4 {
        type Output = F64x4;
        #[inline(always)]
        fn mul(self, o: F64x4) -> F64x4 {
            unsafe { F64x4(_mm256_mul_pd(self.0, o.0)) }
        }
    }

    impl std::ops::Add for F64x4 {
        type Output = F64x4;
        #[inline(always)]
        fn add(self, o: F64x4) -> F64x4 {
            unsafe { F64x4(_mm256_add_pd(self.0, o.0)) }
        }
    }

    impl Lanes<4, f64> for F64x4 {
        #[inline(always)]
        fn load_f32(a: &[f32; 4]) -> F64x4 {
            unsafe { F64x4(_mm256_cvtps_pd(_mm_loadu_ps(a.as_ptr()))) }
        }
        #[inline(always)]
        fn load(a: &[f64; 4]) -> F64x4 {
            unsafe { F64x4(_mm256_loadu_pd(a.as_ptr())) }
        }
        #[inline(always)]
        fn splat(x: f64) -> F64x4 {
            unsafe { F64x4(_mm256_set1_pd(x)) }
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            // SAFETY: same size, and every bit pattern is valid for both.
            unsafe { std::mem::transmute::<__m256d, [f64; 4]>(self.0) }
        }
        #[inline(always)]
        fn min(self, o: F64x4) -> F64x4 {
            unsafe { F64x4(_mm256_min_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn max(self, o: F64x4) -> F64x4 {
            unsafe { F64x4(_mm256_max_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn select_non_negative(self, a: F64x4, b: F64x4) -> F64x4 {
            unsafe {
                let m = _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, _mm256_setzero_pd());
                F64x4(_mm256_blendv_pd(b.0, a.0, m))
            }
        }
        #[inline(always)]
        fn le_mask(self, o: F64x4) -> u32 {
            unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0)) as u32 }
        }
    }
}

#[cfg(test)]
mod f64_tests {
    use super::*;

    /// Every operation of [`Lanes`] on `L`, as bit patterns of lanes.
    fn lane_results<L: Lanes<4, f64>>(a: [f64; 4], b: [f64; 4]) -> Vec<u64> {
        // black_box: folded at compile time (an optimised build inlines
        // the baseline lanes, not the AVX function), `inf - inf` gives
        // LLVM's positive NaN instead of the processor's negative one.
        let (a, b) = std::hint::black_box((a, b));
        let (a, b) = (L::load(&a), L::load(&b));
        let mut out = Vec::new();
        for v in [a - b, a * b, a.min(b), a.max(b), a.select_non_negative(b, a), L::splat(-0.0)] {
            out.extend(v.to_array().map(f64::to_bits));
        }
        out.push(a.le_mask(b) as u64);
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn lane_results_avx(a: [f64; 4], b: [f64; 4]) -> Vec<u64> {
        lane_results::<F64x4>(a, b)
    }

    /// The scalar rules (`Node::hit`'s `fmin`/`fmax`, `>= 0`, `<=`) lane by
    /// lane, NaN and signed zeros included.
    fn scalar_results(a: [f64; 4], b: [f64; 4]) -> Vec<u64> {
        use super::super::{fmax, fmin};
        let lanes =
            |f: &dyn Fn(f64, f64) -> f64| -> Vec<u64> { (0..4).map(|i| f(a[i], b[i]).to_bits()).collect() };
        let mut out = Vec::new();
        out.extend(lanes(&|x, y| x - y));
        out.extend(lanes(&|x, y| x * y));
        out.extend(lanes(&fmin));
        out.extend(lanes(&fmax));
        out.extend(lanes(&|x, y| if x >= 0.0 { y } else { x }));
        out.extend([(-0.0f64).to_bits(); 4]);
        out.push((0..4).fold(0, |m, i| m | (((a[i] <= b[i]) as u64) << i)));
        out
    }

    #[test]
    fn f64_lanes_follow_the_scalar_rules_nan_included() {
        let nan = f64::NAN;
        let inf = f64::INFINITY;
        for (a, b) in [
            ([1.0, nan, 3.0, -0.0], [2.0, 5.0, nan, 0.0]),
            ([inf, -2.5, 0.0, 7.0], [-inf, -2.5, -1.0, nan]),
            ([1e300, -1e-300, 0.1, -inf], [1e10, 1e-300, 0.1 + 1e-17, -inf]),
        ] {
            let halves = lane_results::<F64x2x2>(a, b);
            assert_eq!(halves, scalar_results(a, b), "{a:?} {b:?}");
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                assert_eq!(unsafe { lane_results_avx(a, b) }, halves);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_follow_the_scalar_rules_nan_included() {
        let nan = f32::NAN;
        let a = F4::new([1.0, nan, 3.0, -0.0]);
        let b = F4::new([2.0, 5.0, nan, 0.0]);
        let bits = |v: F4| v.to_array().map(f32::to_bits);
        let scalar_min = [1.0f32, 5.0, nan, 0.0];
        let scalar_max = [2.0f32, 5.0, nan, 0.0];
        assert_eq!(bits(a.min(b)), scalar_min.map(f32::to_bits));
        assert_eq!(bits(a.max(b)), scalar_max.map(f32::to_bits));
        assert_eq!(a.le_mask(b), 0b0001 | 0b1000);
        let s = F4::new([-1.0, 0.0, 2.0, nan]).select_non_negative(F4::splat(1.0), F4::splat(-1.0));
        assert_eq!(s.to_array(), [-1.0, 1.0, 1.0, -1.0]);
        assert_eq!(a.lt(b).bits(), 0b0001);
        assert_eq!(a.gt(b).bits(), 0);
        assert_eq!(a.eq(b).bits(), 0b1000);
        assert_eq!(a.lt(b).or(a.eq(b)).bits(), 0b1001);
        assert_eq!(a.lt(b).andnot(a.eq(b)).and(a.eq(b)).bits(), 0b1000);
        assert_eq!(((F4::splat(3.0) + F4::splat(1.0)) / F4::splat(2.0)).to_array(), [2.0; 4]);
        assert_eq!(((F4::splat(3.0) - F4::splat(1.0)) * F4::splat(2.0)).to_array(), [4.0; 4]);
    }

    /// Every operation of [`Lanes`] on `L`, as bit patterns of lanes.
    fn lane_results<L: Lanes<8>>(a: [f32; 8], b: [f32; 8]) -> Vec<u32> {
        // black_box: as for the `f64` lanes (NaN signs of folded constants).
        let (a, b) = std::hint::black_box((a, b));
        let (a, b) = (L::load(&a), L::load(&b));
        let mut out = Vec::new();
        for v in [a - b, a * b, a.min(b), a.max(b), a.select_non_negative(b, a), L::splat(-0.0)] {
            out.extend(v.to_array().map(f32::to_bits));
        }
        out.push(a.le_mask(b));
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn lane_results_avx(a: [f32; 8], b: [f32; 8]) -> Vec<u32> {
        lane_results::<F8>(a, b)
    }

    #[test]
    fn eight_lanes_agree_with_four_lanes_and_the_scalar_rules() {
        let nan = f32::NAN;
        let inf = f32::INFINITY;
        let a = [1.0, nan, 3.0, -0.0, inf, -2.5, 0.0, 7.0];
        let b = [2.0, 5.0, nan, 0.0, -inf, -2.5, -1.0, nan];
        let halves = lane_results::<F4x2>(a, b);
        // The halves are F4, whose scalar rules the test above checks; the
        // mask here is spelled out: lanes 0, 3 and 5 hold `a <= b`...
        assert_eq!(*halves.last().unwrap(), 0b0010_1001);
        // ...and lane 6 of `min` is -1.0 (`0 < -1` is false).
        assert_eq!(halves[16 + 6], (-1.0f32).to_bits());
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            assert_eq!(unsafe { lane_results_avx(a, b) }, halves);
        }
    }
}

/// A comparison the wide slab test needs beside [`Lanes`]: with it, the
/// test's `near <= min(far, t_max)` (where a NaN `far` gives `t_max`)
/// becomes `!(near > far) && near <= t_max`, two independent comparisons
/// instead of a `min` followed by a comparison on the far distance's chain
/// of dependent operations.
pub trait NotGreater<const N: usize, R = f32>: Lanes<N, R> {
    /// Bit `i` set where lane `i` of `self > o` is false (so also where
    /// either is NaN).
    fn not_gt_mask(self, o: Self) -> u32;
    /// Bit `i` set where lane `i` of `self == o` (so never where either is
    /// NaN).
    fn eq_mask(self, o: Self) -> u32;
}

impl NotGreater<4> for F4 {
    #[inline(always)]
    fn not_gt_mask(self, o: F4) -> u32 {
        self.gt(o).bits() ^ 0b1111
    }
    #[inline(always)]
    fn eq_mask(self, o: F4) -> u32 {
        self.eq(o).bits()
    }
}

impl NotGreater<8> for F4x2 {
    #[inline(always)]
    fn not_gt_mask(self, o: F4x2) -> u32 {
        self.0.not_gt_mask(o.0) | (self.1.not_gt_mask(o.1) << 4)
    }
    #[inline(always)]
    fn eq_mask(self, o: F4x2) -> u32 {
        self.0.eq_mask(o.0) | (self.1.eq_mask(o.1) << 4)
    }
}

// SAFETY: as for the other impls of `F8` (AVX is checked by every user).
#[cfg(target_arch = "x86_64")]
impl NotGreater<8> for F8 {
    #[inline(always)]
    fn not_gt_mask(self, o: F8) -> u32 {
        use std::arch::x86_64::*;
        unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_NGT_UQ>(self.0, o.0)) as u32 }
    }
    #[inline(always)]
    fn eq_mask(self, o: F8) -> u32 {
        use std::arch::x86_64::*;
        unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(self.0, o.0)) as u32 }
    }
}

impl NotGreater<4, f64> for F64x2x2 {
    #[inline(always)]
    fn not_gt_mask(self, o: F64x2x2) -> u32 {
        self.0.not_gt_mask(o.0) | (self.1.not_gt_mask(o.1) << 2)
    }
    #[inline(always)]
    fn eq_mask(self, o: F64x2x2) -> u32 {
        self.0.eq_mask(o.0) | (self.1.eq_mask(o.1) << 2)
    }
}

// SAFETY: as for the other impls of `F64x4` (AVX is checked by every user).
#[cfg(target_arch = "x86_64")]
impl NotGreater<4, f64> for F64x4 {
    #[inline(always)]
    fn not_gt_mask(self, o: F64x4) -> u32 {
        use std::arch::x86_64::*;
        unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NGT_UQ>(self.0, o.0)) as u32 }
    }
    #[inline(always)]
    fn eq_mask(self, o: F64x4) -> u32 {
        use std::arch::x86_64::*;
        unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_EQ_OQ>(self.0, o.0)) as u32 }
    }
}

#[cfg(test)]
mod not_greater_tests {
    use super::*;

    fn not_gt<L: NotGreater<8>>(a: [f32; 8], b: [f32; 8]) -> u32 {
        L::load(&a).not_gt_mask(L::load(&b))
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn not_gt_avx(a: [f32; 8], b: [f32; 8]) -> u32 {
        not_gt::<F8>(a, b)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn not_gt_avx64(a: [f64; 4], b: [f64; 4]) -> u32 {
        F64x4::load(&a).not_gt_mask(F64x4::load(&b))
    }

    #[test]
    fn not_greater_is_true_where_greater_is_false_nan_included() {
        let nan = f32::NAN;
        let a = [1.0, nan, 3.0, -0.0, f32::INFINITY, -2.5, 0.0, 7.0];
        let b = [2.0, 5.0, nan, 0.0, -f32::INFINITY, -2.5, -1.0, 7.0];
        let not_greater = |i: usize| a[i].partial_cmp(&b[i]) != Some(std::cmp::Ordering::Greater);
        let want = (0..8).fold(0, |m, i| m | (u32::from(not_greater(i)) << i));
        assert_eq!(want, 0b1010_1111);
        assert_eq!(not_gt::<F4x2>(a, b), want);
        // The f64 lanes, four at a time, on the same values.
        let wide = |v: [f32; 8], h: usize| -> [f64; 4] { std::array::from_fn(|i| v[4 * h + i] as f64) };
        for h in 0..2 {
            let (a, b) = (wide(a, h), wide(b, h));
            let got = F64x2x2::load(&a).not_gt_mask(F64x2x2::load(&b));
            assert_eq!(got, (want >> (4 * h)) & 0b1111);
            assert_eq!(
                F64x2x2::load(&a).eq_mask(F64x2x2::load(&b)),
                (0..4).fold(0, |m, i| m | (u32::from(a[i] == b[i]) << i))
            );
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                assert_eq!(unsafe { not_gt_avx64(a, b) }, got);
            }
        }
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            assert_eq!(unsafe { not_gt_avx(a, b) }, want);
        }
    }
}
