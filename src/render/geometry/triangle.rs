//! Type 5: triangle (two-sided, without interior), and the watertight
//! ray/triangle test shared with polyhedra.
//!
//! Woop, Benthin and Wald 2013, "Watertight Ray/Triangle Intersection"
//! (JCGT 2(1)); pbrt-v4 `IntersectTriangle`. The ray is mapped by a
//! permutation and a shear so it runs along +z from the origin; the edge
//! functions of the mapped triangle then decide inside/outside with the same
//! rounding for both triangles sharing an edge, so no ray slips between
//! them. An edge function of exactly 0 is recomputed in `f64` (for `f32`
//! meshes), as the paper prescribes.

use crate::render::accel::Real;
use crate::render::accel::simd::F4;

/// The per-ray part of the test, computed once per ray.
#[derive(Clone, Copy, Debug)]
pub struct WoopRay<R> {
    pub o: [R; 3],
    /// The permutation: z is the dominant axis of the direction.
    pub k: [usize; 3],
    /// Shear constants `Sx, Sy, Sz`.
    pub s: [R; 3],
}

impl<R: Real> WoopRay<R> {
    pub fn new(o: [R; 3], d: [R; 3]) -> WoopRay<R> {
        WoopRay::with_inverse_of(o, d, |kz| R::ONE / d[kz])
    }

    /// [`WoopRay::new`] for a ray whose inverse direction `inv_d` is at
    /// hand (the box test's): `Sz` is `1 / d[kz]`, that same division, so
    /// it is read instead of done again.
    #[inline(always)]
    pub fn with_inverse(o: [R; 3], d: [R; 3], inv_d: [R; 3]) -> WoopRay<R> {
        WoopRay::with_inverse_of(o, d, |kz| inv_d[kz])
    }

    #[inline(always)]
    fn with_inverse_of(o: [R; 3], d: [R; 3], inverse: impl FnOnce(usize) -> R) -> WoopRay<R> {
        let ad = [d[0].abs(), d[1].abs(), d[2].abs()];
        let kz = if ad[0] > ad[1] {
            if ad[0] > ad[2] { 0 } else { 2 }
        } else if ad[1] > ad[2] {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        // Keep the winding: swap x and y when the dominant component is negative.
        if d[kz] < R::ZERO {
            std::mem::swap(&mut kx, &mut ky);
        }
        let s = [d[kx] / d[kz], d[ky] / d[kz], inverse(kz)];
        WoopRay { o, k: [kx, ky, kz], s }
    }
}

/// The hit parameter and barycentric weights of vertices 0, 1, 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriHit<R> {
    pub t: R,
    pub b: [R; 3],
}

/// Intersects the ray with triangle `v` for `t_min < t < t_max`.
#[inline(always)]
pub fn intersect<R: Real>(r: &WoopRay<R>, v: &[[R; 3]; 3], t_min: R, t_max: R) -> Option<TriHit<R>> {
    let [kx, ky, kz] = r.k;
    let sub = |p: &[R; 3]| [p[kx] - r.o[kx], p[ky] - r.o[ky], p[kz] - r.o[kz]];
    let a = sub(&v[0]);
    let b = sub(&v[1]);
    let c = sub(&v[2]);
    let (sx, sy, sz) = (r.s[0], r.s[1], r.s[2]);
    let ax = a[0] - sx * a[2];
    let ay = a[1] - sy * a[2];
    let bx = b[0] - sx * b[2];
    let by = b[1] - sy * b[2];
    let cx = c[0] - sx * c[2];
    let cy = c[1] - sy * c[2];
    let mut u = cx * by - cy * bx;
    let mut vv = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == R::ZERO || vv == R::ZERO || w == R::ZERO {
        let f = |x: R| x.to_f64();
        u = R::from_f64(f(cx) * f(by) - f(cy) * f(bx));
        vv = R::from_f64(f(ax) * f(cy) - f(ay) * f(cx));
        w = R::from_f64(f(bx) * f(ay) - f(by) * f(ax));
    }
    if (u < R::ZERO || vv < R::ZERO || w < R::ZERO) && (u > R::ZERO || vv > R::ZERO || w > R::ZERO) {
        return None;
    }
    let det = u + vv + w;
    if det == R::ZERO {
        return None;
    }
    let az = sz * a[2];
    let bz = sz * b[2];
    let cz = sz * c[2];
    let tt = u * az + vv * bz + w * cz;
    let inv = R::ONE / det;
    let t = tt * inv;
    if !(t > t_min && t < t_max) {
        return None;
    }
    Some(TriHit { t, b: [u * inv, vv * inv, w * inv] })
}

/// Four `f32` triangles side by side (SoA): `v[vertex][axis]` holds that
/// coordinate of all four. Unused lanes hold NaN vertices, which no ray
/// hits (their `t` is NaN and fails the range test).
#[derive(Clone, Copy, Debug)]
pub struct Tri4 {
    v: [[F4; 3]; 3],
}

impl Tri4 {
    /// Packs up to four triangles.
    pub fn new(tris: &[[[f32; 3]; 3]]) -> Tri4 {
        Tri4::from_fn(|k| tris.get(k).copied())
    }

    /// Packs `tri(0) .. tri(3)`; `None` leaves a lane unused.
    #[inline]
    pub fn from_fn(tri: impl Fn(usize) -> Option<[[f32; 3]; 3]>) -> Tri4 {
        let tris: [Option<[[f32; 3]; 3]>; 4] = std::array::from_fn(tri);
        let lane = |k: usize, vertex: usize, axis: usize| tris[k].map_or(f32::NAN, |t| t[vertex][axis]);
        Tri4 {
            v: std::array::from_fn(|vertex| {
                std::array::from_fn(|axis| F4::new(std::array::from_fn(|k| lane(k, vertex, axis))))
            }),
        }
    }

    /// The triangle in one lane.
    #[inline]
    pub fn get(&self, lane: usize) -> [[f32; 3]; 3] {
        assert!(lane < 4);
        // Read in place: through `to_array` every coordinate went through
        // a store of its whole register and a load of one lane (a shading
        // point reads a triangle twice, for its plane and its normal).
        let coords = (&self.v as *const [[F4; 3]; 3]).cast::<f32>();
        // SAFETY: `F4` is 16 bytes of four `f32` lanes (`repr(transparent)`
        // over `__m128`, or `[f32; 4]`), so `self.v` is 36 consecutive
        // `f32`, and `4 * (3 * vertex + axis) + lane < 36`.
        std::array::from_fn(|vertex| {
            std::array::from_fn(|axis| unsafe { *coords.add(4 * (3 * vertex + axis) + lane) })
        })
    }
}

/// The per-ray part of [`intersect4`]: [`WoopRay`] in four lanes.
#[derive(Clone, Copy, Debug)]
pub struct WoopRay4 {
    /// The origin in the permuted order: `o[k[0]], o[k[1]], o[k[2]]` (read
    /// at fixed places by every pack test, where `o[k[i]]` needed its
    /// address worked out).
    o: [F4; 3],
    k: [usize; 3],
    s: [F4; 3],
}

impl WoopRay4 {
    pub fn new(r: &WoopRay<f32>) -> WoopRay4 {
        WoopRay4 { o: r.k.map(|k| F4::splat(r.o[k])), k: r.k, s: r.s.map(F4::splat) }
    }
}

/// [`intersect`] on four triangles at once, with the same operations in
/// the same order, so each lane computes the `t` the scalar test would.
/// Returns the lanes hit in `(t_min, t_max)`, their `t`, and the lanes
/// where an edge function is exactly 0: for those the scalar test (which
/// recomputes them in `f64`) decides.
#[inline(always)]
pub fn intersect4(r: &WoopRay4, tri: &Tri4, t_min: F4, t_max: F4) -> (u32, F4, u32) {
    let [kx, ky, kz] = r.k;
    let sub = |p: &[F4; 3]| [p[kx] - r.o[0], p[ky] - r.o[1], p[kz] - r.o[2]];
    let a = sub(&tri.v[0]);
    let b = sub(&tri.v[1]);
    let c = sub(&tri.v[2]);
    let (sx, sy, sz) = (r.s[0], r.s[1], r.s[2]);
    let ax = a[0] - sx * a[2];
    let ay = a[1] - sy * a[2];
    let bx = b[0] - sx * b[2];
    let by = b[1] - sy * b[2];
    let cx = c[0] - sx * c[2];
    let cy = c[1] - sy * c[2];
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    let zero = F4::splat(0.0);
    let on_edge = u.eq(zero).or(v.eq(zero)).or(w.eq(zero));
    // The scalar test's `(u < 0 || v < 0 || w < 0) && (u > 0 || v > 0 ||
    // w > 0)`, from the sign bits: signs that differ are the sign bit of
    // `(u | v | w) & !(u & v & w)`. The same answer for every lane that
    // counts: a lane off every edge and without NaN has `x < 0` exactly
    // where the sign bit of `x` is set and `x > 0` where it is clear; a lane
    // on an edge is rejected below anyway (the scalar test decides it), and
    // a NaN makes `t` NaN, which fails the range test. Only sign bits are
    // read from the result (`bits`).
    let mixed_signs = u.and(v).and(w).andnot(u.or(v).or(w));
    let det = u + v + w;
    let tt = u * (sz * a[2]) + v * (sz * b[2]) + w * (sz * c[2]);
    let t = tt * (F4::splat(1.0) / det);
    let in_range = t.gt(t_min).and(t.lt(t_max));
    let rejected = mixed_signs.or(det.eq(zero)).or(on_edge);
    (rejected.andnot(in_range).bits(), t, on_edge.bits())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hit_and_barycentrics() {
        let v = [[0.0f64, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let r = WoopRay::new([0.25, 0.25, -1.0], [0.0, 0.0, 1.0]);
        let h = intersect(&r, &v, 0.0, f64::INFINITY).unwrap();
        assert_eq!(h.t, 1.0);
        assert!((h.b[0] - 0.5).abs() < 1e-15 && (h.b[1] - 0.25).abs() < 1e-15);
        // From behind, and the other winding: still a hit (two-sided).
        let r = WoopRay::new([0.25, 0.25, 1.0], [0.0, 0.0, -1.0]);
        assert!(intersect(&r, &v, 0.0, f64::INFINITY).is_some());
        // Outside.
        let r = WoopRay::new([0.75, 0.75, -1.0], [0.0, 0.0, 1.0]);
        assert!(intersect(&r, &v, 0.0, f64::INFINITY).is_none());
        // Behind the origin: excluded by t_min, found with a full line.
        let r = WoopRay::new([0.25, 0.25, 1.0], [0.0, 0.0, 1.0]);
        assert!(intersect(&r, &v, 0.0, f64::INFINITY).is_none());
        assert_eq!(intersect(&r, &v, f64::NEG_INFINITY, f64::INFINITY).unwrap().t, -1.0);
    }

    #[test]
    fn four_lanes_give_the_scalar_t_bit_for_bit() {
        let mut rng = crate::render::sampling::Rng::new(77, 0, 0);
        let mut next = || rng.next_f32() - 0.5;
        let mut hits = 0;
        for _ in 0..2000 {
            let tris: Vec<[[f32; 3]; 3]> =
                (0..3).map(|_| std::array::from_fn(|_| [next(), next(), next() + 1.0])).collect();
            let pack = Tri4::new(&tris);
            let o = [0.3 * next(), 0.3 * next(), -1.0];
            let d = [0.2 * next(), 0.2 * next(), 1.0 + next()];
            let r = WoopRay::new(o, d);
            let (mask, t, on_edge) =
                intersect4(&WoopRay4::new(&r), &pack, F4::splat(0.0), F4::splat(f32::INFINITY));
            assert_eq!(on_edge & 0b1000, 0);
            assert_eq!(mask & 0b1000, 0, "the unused lane is never hit");
            for (k, tri) in tris.iter().enumerate() {
                assert_eq!(pack.get(k), *tri);
                let scalar = intersect(&r, tri, 0.0, f32::INFINITY);
                if on_edge & (1 << k) != 0 {
                    continue;
                }
                assert_eq!(mask & (1 << k) != 0, scalar.is_some());
                if let Some(h) = scalar {
                    assert_eq!(h.t.to_bits(), t.to_array()[k].to_bits());
                    hits += 1;
                }
            }
        }
        assert!(hits > 100, "{hits}");
    }

    #[test]
    fn watertight_on_a_shared_edge() {
        // Two f32 triangles sharing the diagonal of a square; rays along the
        // diagonal must hit at least one of them, every time.
        let a = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]];
        let b = [[0.0f32, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let mut misses = 0;
        for i in 0..10_000 {
            let s = (i as f32 + 0.5) / 10_000.0;
            let o = [s, s, -1.0 - s];
            let d = [0.1 * (s - 0.5), -0.03 * s, 1.0];
            let r = WoopRay::new(o, [d[0], d[1], d[2]]);
            // Move the origin so the ray meets z = 0 exactly on the diagonal.
            let t = -o[2] / d[2];
            let o = [s - t * d[0], s - t * d[1], o[2]];
            let r = WoopRay { o, ..r };
            if intersect(&r, &a, f32::NEG_INFINITY, f32::INFINITY).is_none()
                && intersect(&r, &b, f32::NEG_INFINITY, f32::INFINITY).is_none()
            {
                misses += 1;
            }
        }
        assert_eq!(misses, 0);
    }
}
