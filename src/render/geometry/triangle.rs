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
        let s = [d[kx] / d[kz], d[ky] / d[kz], R::ONE / d[kz]];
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
