//! Acceleration structures: one flat SAH BVH, generic over the scalar type,
//! and its wide forms.
//!
//! The same builder serves two users:
//! - every polyhedron gets a `Bvh<f32>` over its triangles, collapsed into
//!   an 8-wide [`wide::Bvh8`] (SIMD box tests, [`simd::Lanes`]); its triangles are
//!   stored in leaf order, four to a pack, so a leaf reads contiguous memory;
//! - the scene gets a `Bvh<f64>` with one object per leaf over the world
//!   bounds of its bounded objects, collapsed into a 4-wide
//!   [`wide::SceneBvh`] with `f64` lanes (unbounded planes and quadrics are
//!   kept in a plain list beside it, see [`super::world`]). The scene level
//!   stays in `f64` because its rays come straight from the integrator in
//!   `f64`: a far-away camera and a tiny object must not lose the object to
//!   the rounding of the ray origin to `f32`.

pub mod beam;
pub mod bvh;
pub mod light_buffer;
pub mod octree;
pub mod simd;
pub mod wide;

use std::fmt::Debug;
use std::mem::MaybeUninit;
use std::ops::{Add, Div, Mul, Sub};

pub use bvh::{Aabb, BoxRay, Bvh, Node};
pub use octree::Octree;

/// The scalar a BVH is built and traversed in (`f32` or `f64`).
pub trait Real:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Debug
    + Send
    + Sync
    + 'static
{
    const ZERO: Self;
    const ONE: Self;
    const HALF: Self;
    const INFINITY: Self;
    const NEG_INFINITY: Self;
    /// 2 * gamma(3) of Pharr et al.: the relative slack that makes the slab
    /// test conservative (Ize 2013, "Robust BVH Ray Traversal").
    const SLAB_SLACK: Self;
    /// Rounds to the nearest value of this type.
    fn from_f64(x: f64) -> Self;
    /// The largest value of this type that is <= x.
    fn from_f64_down(x: f64) -> Self;
    /// The smallest value of this type that is >= x.
    fn from_f64_up(x: f64) -> Self;
    fn to_f64(self) -> f64;
    fn abs(self) -> Self;
    /// Truncation towards zero, saturating at the ends of `usize`.
    fn to_usize(self) -> usize;
}

/// `min` that compiles to one instruction; with a NaN in `a` it returns `b`.
#[inline(always)]
pub fn fmin<R: Real>(a: R, b: R) -> R {
    if a < b { a } else { b }
}

/// `max` that compiles to one instruction; with a NaN in `a` it returns `b`.
#[inline(always)]
pub fn fmax<R: Real>(a: R, b: R) -> R {
    if a > b { a } else { b }
}

impl Real for f32 {
    const ZERO: f32 = 0.0;
    const ONE: f32 = 1.0;
    const HALF: f32 = 0.5;
    const INFINITY: f32 = f32::INFINITY;
    const NEG_INFINITY: f32 = f32::NEG_INFINITY;
    const SLAB_SLACK: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);
    #[inline(always)]
    fn from_f64(x: f64) -> f32 {
        x as f32
    }
    fn from_f64_down(x: f64) -> f32 {
        let r = x as f32;
        if (r as f64) > x { next_toward_neg_inf(r) } else { r }
    }
    fn from_f64_up(x: f64) -> f32 {
        let r = x as f32;
        if (r as f64) < x { -next_toward_neg_inf(-r) } else { r }
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn abs(self) -> f32 {
        f32::abs(self)
    }
    #[inline(always)]
    fn to_usize(self) -> usize {
        self as usize
    }
}

/// The next `f32` below `x` (for finite, non-NaN `x`).
fn next_toward_neg_inf(x: f32) -> f32 {
    if x.is_nan() || x == f32::NEG_INFINITY {
        return x;
    }
    if x == 0.0 {
        return -f32::from_bits(1);
    }
    let bits = x.to_bits();
    f32::from_bits(if x > 0.0 { bits - 1 } else { bits + 1 })
}

impl Real for f64 {
    const ZERO: f64 = 0.0;
    const ONE: f64 = 1.0;
    const HALF: f64 = 0.5;
    const INFINITY: f64 = f64::INFINITY;
    const NEG_INFINITY: f64 = f64::NEG_INFINITY;
    const SLAB_SLACK: f64 = 2.0 * (3.0 * f64::EPSILON * 0.5) / (1.0 - 3.0 * f64::EPSILON * 0.5);
    #[inline(always)]
    fn from_f64(x: f64) -> f64 {
        x
    }
    fn from_f64_down(x: f64) -> f64 {
        x
    }
    fn from_f64_up(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn to_usize(self) -> usize {
        self as usize
    }
}

/// The lane of a `mask` with exactly one bit set, found by a chain of
/// branches rather than by `trailing_zeros`. The branches are predicted, so
/// the load of the child's index, and then of the child node, can start
/// while the slab test that produced `mask` is still running; with
/// `trailing_zeros` the address waits for the test, and the walk runs one
/// node test after another with nothing to overlap (the binary tree's
/// traversal never had this wait: its next node is `index + 1` or `offset`
/// behind a predicted branch). Compared with the powers of two rather than
/// testing bits: LLVM turned the last bit test into a branch-free `adc`,
/// which brought part of the wait back (spheres-10k trace 332 -> 375 ms).
/// Eight lanes keep `trailing_zeros`: there LLVM compiles the chain to
/// `tzcnt` and a `cmov` anyway, which only adds instructions to the mesh
/// walk.
#[inline(always)]
pub(super) fn only_lane<const N: usize>(mask: u32) -> usize {
    if !branch_picked::<N>() {
        // `% N` changes nothing for a mask below `1 << N` and lets the
        // caller's lane index go unchecked.
        return mask.trailing_zeros() as usize % N;
    }
    let mut k = 0;
    while k + 1 < N && mask != 1 << k {
        k += 1;
    }
    k
}

/// Whether an `N`-wide walk picks a node's single hit child by predicted
/// branches ([`only_lane`]), which hides the slab test's latency; that
/// decides the form of `wide::WideNode::hit` too.
pub(super) const fn branch_picked<const N: usize>() -> bool {
    N <= 4
}

/// Starts loading the cache line at `p` (a hint: it never faults).
#[inline(always)]
pub(super) fn prefetch_line<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults and reads nothing the program sees.
    #[allow(unused_unsafe)]
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p as *const i8)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// The next child from a nearest-first walk's stack of waiting children
/// (entry distance, node index, count): entries are popped until one that
/// starts no later than `t_max`; `None` once the stack is empty. A child
/// entered beyond `t_max` cannot hold a nearer hit, and `t_max` only
/// shrinks, so it is dropped for good.
///
/// # Safety
/// Every slot of `stack` below `*sp` must be initialised.
#[inline(always)]
unsafe fn next_waiting<R: Real>(
    stack: &[MaybeUninit<(R, u32, u32)>],
    sp: &mut usize,
    t_max: R,
) -> Option<(u32, u32)> {
    while *sp > 0 {
        *sp -= 1;
        // SAFETY: below the old `*sp`, so initialised (the caller's promise).
        let (entry, index, count) = unsafe { stack[*sp].assume_init() };
        if entry <= t_max {
            return Some((index, count));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conservative_rounding_brackets_the_value() {
        for &x in &[0.1f64, -0.1, 1e-30, -1e-30, 12345.678, 0.0, 1.0, -3.0e7 + 0.3] {
            let lo = f32::from_f64_down(x);
            let hi = f32::from_f64_up(x);
            assert!((lo as f64) <= x && x <= (hi as f64), "{x}: {lo} {hi}");
            assert!(hi as f64 - lo as f64 <= 2.0 * (x.abs() * 1.2e-7).max(1e-45));
        }
    }
}
