//! Ear clipping for OBJ polygons. tobj only fans, which overlaps on concave
//! polygons; ear clipping keeps the polygon's own winding and covers exactly
//! its area for any simple polygon, convex or not.

use glam::{DVec2, DVec3};

/// Triangulates the polygon `ring` (indices into `positions`, in order).
/// Triangles keep the polygon's winding. Appends to `out`; returns whether
/// the polygon is planar within 0.1 % of its size.
///
/// A polygon that is not simple (no ear can be found) is finished as a fan
/// from its first remaining vertex, which is the best that can be done
/// without inventing vertices.
pub fn triangulate_polygon(positions: &[DVec3], ring: &[u32], out: &mut Vec<[u32; 3]>) -> bool {
    let n = ring.len();
    if n < 3 {
        return true;
    }
    if n == 3 {
        out.push([ring[0], ring[1], ring[2]]);
        return true;
    }
    let p = |i: u32| positions[i as usize];
    // Newell's normal: robust for concave and slightly non-planar polygons.
    let mut normal = DVec3::ZERO;
    for k in 0..n {
        let a = p(ring[k]);
        let b = p(ring[(k + 1) % n]);
        normal += DVec3::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
    }
    let centroid = ring.iter().map(|&i| p(i)).sum::<DVec3>() / n as f64;
    let size = ring.iter().map(|&i| (p(i) - centroid).length()).fold(0.0, f64::max);
    let planar = match normal.try_normalize() {
        Some(unit) => ring.iter().all(|&i| (p(i) - centroid).dot(unit).abs() <= 1e-3 * size),
        None => true,
    };
    // Project onto the plane most perpendicular to the normal, oriented so
    // that the polygon is counter-clockwise in 2D.
    let axis = normal.abs();
    let (ui, vi) = if axis.x >= axis.y && axis.x >= axis.z {
        (1, 2)
    } else if axis.y >= axis.z {
        (2, 0)
    } else {
        (0, 1)
    };
    let sign = if normal[3 - ui - vi] < 0.0 { -1.0 } else { 1.0 };
    let flat: Vec<DVec2> = ring
        .iter()
        .map(|&i| {
            let q = p(i);
            DVec2::new(q[ui], q[vi] * sign)
        })
        .collect();

    let mut live: Vec<usize> = (0..n).collect();
    let cross = |a: DVec2, b: DVec2, c: DVec2| (b - a).perp_dot(c - a);
    let mut guard = 0;
    while live.len() > 3 && guard < n * n {
        guard += 1;
        let m = live.len();
        let mut clipped = false;
        for k in 0..m {
            let (ia, ib, ic) = (live[(k + m - 1) % m], live[k], live[(k + 1) % m]);
            let (a, b, c) = (flat[ia], flat[ib], flat[ic]);
            if cross(a, b, c) <= 0.0 {
                continue; // reflex or flat corner: not an ear
            }
            let blocked = live.iter().any(|&j| {
                if j == ia || j == ib || j == ic {
                    return false;
                }
                let q = flat[j];
                // Points on the ear's border block it too, so that a vertex
                // touching the diagonal is never cut off.
                cross(a, b, q) >= 0.0 && cross(b, c, q) >= 0.0 && cross(c, a, q) >= 0.0
            });
            if blocked {
                continue;
            }
            out.push([ring[ia], ring[ib], ring[ic]]);
            live.remove(k);
            clipped = true;
            break;
        }
        if !clipped {
            break;
        }
    }
    for k in 1..live.len() - 1 {
        out.push([ring[live[0]], ring[live[k]], ring[live[k + 1]]]);
    }
    planar
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(positions: &[DVec3], tris: &[[u32; 3]]) -> DVec3 {
        tris.iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                (b - a).cross(c - a) * 0.5
            })
            .sum()
    }

    #[test]
    fn concave_polygon_covers_its_area_with_its_winding() {
        // An L shape (area 3) counter-clockwise about +Z; a fan from vertex 0
        // would cover area outside it.
        let pts: Vec<DVec3> = [(0., 0.), (2., 0.), (2., 1.), (1., 1.), (1., 2.), (0., 2.)]
            .iter()
            .map(|&(x, y)| DVec3::new(x, y, 0.0))
            .collect();
        // Start at the reflex corner so that a naive fan fails.
        let ring = [3u32, 4, 5, 0, 1, 2];
        let mut tris = Vec::new();
        assert!(triangulate_polygon(&pts, &ring, &mut tris));
        assert_eq!(tris.len(), 4);
        let a = area(&pts, &tris);
        assert!((a.z - 3.0).abs() < 1e-12 && a.x.abs() < 1e-12 && a.y.abs() < 1e-12, "{a}");
        // Every triangle has positive orientation: none folds over.
        for t in &tris {
            let [a, b, c] = t.map(|i| pts[i as usize]);
            assert!((b - a).cross(c - a).z > 0.0, "{t:?}");
        }
    }

    #[test]
    fn clockwise_polygon_in_another_plane_keeps_its_winding() {
        let pts: Vec<DVec3> = [(0., 0.), (0., 2.), (1., 1.), (2., 2.), (2., 0.)]
            .iter()
            .map(|&(x, z)| DVec3::new(x, 5.0, z))
            .collect();
        let ring = [0u32, 1, 2, 3, 4];
        let mut tris = Vec::new();
        triangulate_polygon(&pts, &ring, &mut tris);
        assert_eq!(tris.len(), 3);
        let a = area(&pts, &tris);
        // (0,0)->(0,2)->(1,1)->(2,2)->(2,0) in (x, z) is clockwise seen from
        // +Y, i.e. its normal is -Y... check by the shoelace area directly.
        let mut shoelace = DVec3::ZERO;
        for k in 0..ring.len() {
            shoelace += pts[ring[k] as usize].cross(pts[ring[(k + 1) % ring.len()] as usize]) * 0.5;
        }
        assert!((a - shoelace).length() < 1e-12, "{a} vs {shoelace}");
    }

    #[test]
    fn non_planar_quad_is_reported() {
        let pts = vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.5), DVec3::Y];
        let mut tris = Vec::new();
        assert!(!triangulate_polygon(&pts, &[0, 1, 2, 3], &mut tris));
        assert_eq!(tris.len(), 2);
    }
}
