//! Type 2: axis-aligned cuboid.
//!
//! Faces are numbered `2 * axis + side` (side 0 at the minimum, whose
//! outward normal is `-axis`; side 1 at the maximum).

use glam::DVec3;

/// Entry `(t, face)` and exit `(t, face)` of the line `o + t d`, or `None`.
/// A direction component of exactly 0 is handled without dividing by it.
#[inline]
pub fn line(min: DVec3, max: DVec3, o: DVec3, d: DVec3) -> Option<((f64, u32), (f64, u32))> {
    let mut t0 = f64::NEG_INFINITY;
    let mut t1 = f64::INFINITY;
    let (mut f0, mut f1) = (0u32, 0u32);
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < min[a] || o[a] > max[a] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[a];
        let (mut ta, mut fa) = ((min[a] - o[a]) * inv, 2 * a as u32);
        let (mut tb, mut fb) = ((max[a] - o[a]) * inv, 2 * a as u32 + 1);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
            std::mem::swap(&mut fa, &mut fb);
        }
        if ta > t0 {
            t0 = ta;
            f0 = fa;
        }
        if tb < t1 {
            t1 = tb;
            f1 = fb;
        }
    }
    if t0 <= t1 { Some(((t0, f0), (t1, f1))) } else { None }
}

/// The outward normal of a face.
#[inline]
pub fn normal(face: u32) -> DVec3 {
    let mut n = DVec3::ZERO;
    n[(face / 2) as usize] = if face % 2 == 0 { -1.0 } else { 1.0 };
    n
}

/// Puts the point exactly on the plane of its face.
#[inline]
pub fn refine(min: DVec3, max: DVec3, p: DVec3, face: u32) -> DVec3 {
    let mut p = p;
    let a = (face / 2) as usize;
    p[a] = if face % 2 == 0 { min[a] } else { max[a] };
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_and_parallel_rays() {
        let (min, max) = (DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0));
        let ((t0, f0), (t1, f1)) = line(min, max, DVec3::new(0.5, 1.0, -1.0), DVec3::Z).unwrap();
        assert_eq!((t0, f0, t1, f1), (1.0, 4, 4.0, 5));
        assert_eq!(normal(f0), -DVec3::Z);
        // Parallel to two axes, outside in x: miss; on the face plane: hit.
        assert!(line(min, max, DVec3::new(1.5, 1.0, -1.0), DVec3::Z).is_none());
        assert!(line(min, max, DVec3::new(1.0, 1.0, -1.0), DVec3::Z).is_some());
        // Diagonal through a corner region.
        let ((t0, f0), _) = line(min, max, DVec3::new(-1.0, -1.0, 1.0), DVec3::new(1.0, 1.0, 0.0)).unwrap();
        assert_eq!(t0, 1.0);
        assert!(f0 == 0 || f0 == 2);
    }
}
