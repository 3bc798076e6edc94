//! Type 6: infinite plane; its interior (for CSG) is the half-space opposite
//! the normal.

use glam::DVec3;

/// The parameter where the line crosses the plane; `None` when parallel.
#[inline]
pub fn line(p: DVec3, n: DVec3, o: DVec3, d: DVec3) -> Option<f64> {
    let denom = d.dot(n);
    if denom == 0.0 {
        return None;
    }
    Some((p - o).dot(n) / denom)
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
        assert_eq!(line(p, n, DVec3::new(3.0, 5.0, 1.0), DVec3::new(0.0, -2.0, 0.0)), Some(2.0));
        assert_eq!(line(p, n, DVec3::ZERO, DVec3::X), None);
        assert!(inside(p, n, DVec3::ZERO));
        assert!(!inside(p, n, DVec3::new(0.0, 2.0, 0.0)));
        assert_eq!(refine(p, n, DVec3::new(4.0, 7.0, -1.0)), DVec3::new(4.0, 1.0, -1.0));
    }
}
