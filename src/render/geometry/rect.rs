//! Type 3: rectangle parallel to XZ, two-sided, without interior.

use glam::DVec3;

/// The parameter where the line `o + t d` crosses the rectangle, if it does
/// (edges included).
#[inline]
pub fn line(x: [f64; 2], z: [f64; 2], y: f64, o: DVec3, d: DVec3) -> Option<f64> {
    if d.y == 0.0 {
        return None;
    }
    let t = (y - o.y) / d.y;
    let px = o.x + t * d.x;
    let pz = o.z + t * d.z;
    (px >= x[0] && px <= x[1] && pz >= z[0] && pz <= z[1]).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_inside_and_misses_outside() {
        let o = DVec3::new(0.5, 2.0, 0.5);
        assert_eq!(line([0.0, 1.0], [0.0, 1.0], 1.0, o, -DVec3::Y), Some(1.0));
        assert_eq!(line([0.0, 1.0], [0.0, 1.0], 1.0, o, DVec3::X), None);
        assert_eq!(line([0.0, 1.0], [0.0, 1.0], 1.0, DVec3::new(2.0, 2.0, 0.5), -DVec3::Y), None);
    }
}
