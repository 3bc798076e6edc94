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
}
