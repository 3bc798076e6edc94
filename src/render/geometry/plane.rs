//! Type 6: infinite plane; its interior (for CSG) is the half-space opposite
//! the normal.

use glam::DVec3;

/// The parameter where the line crosses the plane, when it lies in
/// `(t_min, t_max)`. A crossing behind the origin (with `t_min >= 0`) is
/// told from the signs alone, exactly the sign of the quotient, so the
/// division, whose latency is a measured share of shadow rays' time, is
/// only done for a crossing ahead.
#[inline]
pub fn crossing(p: DVec3, n: DVec3, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<f64> {
    let denom = d.dot(n);
    let num = (p - o).dot(n);
    if denom == 0.0 || (t_min >= 0.0 && (num == 0.0 || (num > 0.0) != (denom > 0.0))) {
        return None;
    }
    let t = num / denom;
    (t > t_min && t < t_max).then_some(t)
}

/// Whether a point is strictly inside (behind the plane).
#[inline]
pub fn inside(p: DVec3, n: DVec3, x: DVec3) -> bool {
    (x - p).dot(n) < 0.0
}

/// Projects a point onto the plane.
#[inline]
pub fn refine(p: DVec3, n: DVec3, x: DVec3) -> DVec3 {
    x - n * ((x - p).dot(n) / n.length_squared())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_and_side() {
        let (p, n) = (DVec3::new(0.0, 1.0, 0.0), DVec3::Y);
        let inf = f64::INFINITY;
        let (above, down) = (DVec3::new(3.0, 5.0, 1.0), DVec3::new(0.0, -2.0, 0.0));
        assert_eq!(crossing(p, n, above, down, 0.0, inf), Some(2.0));
        assert_eq!(crossing(p, n, above, down, 0.0, 2.0), None, "not before t_max");
        assert_eq!(crossing(p, n, above, down, 2.0, inf), None, "not after t_min");
        // Parallel; behind the origin (both sides of the plane); on it.
        assert_eq!(crossing(p, n, DVec3::ZERO, DVec3::X, 0.0, inf), None);
        assert_eq!(crossing(p, n, above, -down, 0.0, inf), None);
        assert_eq!(crossing(p, n, DVec3::ZERO, down, 0.0, inf), None);
        assert_eq!(crossing(p, n, DVec3::ZERO, -down, 0.0, inf), Some(0.5));
        assert_eq!(crossing(p, n, p, down, 0.0, inf), None);
        // With t_min < 0 (a whole line) a crossing behind counts.
        assert_eq!(crossing(p, n, above, -down, -inf, inf), Some(-2.0));
        assert!(inside(p, n, DVec3::ZERO));
        assert!(!inside(p, n, DVec3::new(0.0, 2.0, 0.0)));
        assert_eq!(refine(p, n, DVec3::new(4.0, 7.0, -1.0)), DVec3::new(4.0, 1.0, -1.0));
    }
}
