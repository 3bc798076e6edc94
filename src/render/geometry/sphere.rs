//! Type 1: sphere.

use glam::DVec3;

/// The entry and exit parameters of the line `o + t d` through the sphere,
/// `None` when it misses. Numerically stable: the discriminant comes from
/// the line's distance to the centre, `a r² - |oc x d|²` (the cross product
/// gives that distance without the cancellation of `b² - a c` far from the
/// sphere; Haines et al., "Precision Improvements for Ray/Sphere
/// Intersection", Ray Tracing Gems ch. 7), and the roots from
/// `q = -(b + sign(b) sqrt(disc))`. No division or square root comes before
/// the discriminant's, so a miss costs neither, and the two roots' divisions
/// are independent.
#[inline]
pub fn line(c: DVec3, r: f64, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
    let oc = o - c;
    let a = d.length_squared();
    let b = oc.dot(d);
    let disc = a * r * r - oc.cross(d).length_squared();
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let cc = oc.length_squared() - r * r;
    let q = -(b + disc.sqrt().copysign(b));
    if q == 0.0 {
        return Some((0.0, 0.0));
    }
    let (t0, t1) = (q / a, cc / q);
    Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
}

/// The first crossing of the sphere in `(t_min, t_max)` (the closest-hit
/// test, for [`super::Geom::first`] and the scene structures' own sphere
/// records).
#[inline(always)]
pub fn first(c: DVec3, r: f64, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<f64> {
    let (t0, t1) = line(c, r, o, d)?;
    super::first_within([t0, t1], |t| t, t_min, t_max)
}

/// Moves a point computed from `t` onto the sphere (removes the error of `t`).
#[inline]
pub fn refine(c: DVec3, r: f64, p: DVec3) -> DVec3 {
    let v = p - c;
    let len = v.length();
    if len > 0.0 { c + v * (r / len) } else { p }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_are_accurate_far_away_and_close_up() {
        let c = DVec3::new(0.0, 0.0, 0.0);
        // From 1e6 away, a unit sphere: entry at 1e6 - 1 exactly.
        let (t0, t1) = line(c, 1.0, DVec3::new(0.0, 0.0, -1e6), DVec3::Z).unwrap();
        assert_eq!(t0, 1e6 - 1.0);
        assert_eq!(t1, 1e6 + 1.0);
        // From the centre: symmetric.
        let (t0, t1) = line(c, 2.0, c, DVec3::new(0.0, 3.0, 4.0)).unwrap();
        assert!((t0 + 0.4).abs() < 1e-15 && (t1 - 0.4).abs() < 1e-15);
        // Miss.
        assert!(line(c, 1.0, DVec3::new(0.0, 1.0001, -5.0), DVec3::Z).is_none());
        // A tiny sphere far from the origin of coordinates.
        let c = DVec3::new(1e5, 1e5, 1e5);
        let (t0, _) = line(c, 1e-4, c - DVec3::new(0.0, 0.0, 1.0), DVec3::Z).unwrap();
        assert!((t0 - (1.0 - 1e-4)).abs() < 1e-10);
    }
}
