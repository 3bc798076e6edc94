//! Triangle meshes for the analytic shapes, for exporters whose targets only
//! know triangles (glTF).
//!
//! Resolution is one number `n` (`--tessellation`, default 48):
//! - sphere: `n` segments around, `n / 2` rings from pole to pole, smooth
//!   normals (the exact sphere normal at every vertex);
//! - cuboid: 12 triangles, flat normals; rectangle, triangle: exact;
//! - plane: one quad of half-size `extent` centred on the point of the plane
//!   nearest to `focus`, so the visible part is covered;
//! - quadric: marching tetrahedra over a box, normals from the gradient. The
//!   box is the quadric's exact bounding box (1% margin) with an `n`³ grid
//!   when it is an ellipsoid; otherwise (cylinders, cones, hyperboloids,
//!   paraboloids) the exporter chooses a cube around what the camera looks
//!   at and a finer grid (see `export::gltf`).

use crate::scene::Polyhedron;
use glam::{DMat3, DVec3};

/// An indexed triangle list with one normal per vertex; triangles are
/// counter-clockwise seen from the side the normals point to.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<DVec3>,
    pub normals: Vec<DVec3>,
    pub indices: Vec<u32>,
}

impl TriMesh {
    fn vertex(&mut self, p: DVec3, n: DVec3) -> u32 {
        self.positions.push(p);
        self.normals.push(n);
        (self.positions.len() - 1) as u32
    }

    fn flat_triangle(&mut self, a: DVec3, b: DVec3, c: DVec3) -> bool {
        let Some(n) = (b - a).cross(c - a).try_normalize() else {
            return false;
        };
        for p in [a, b, c] {
            let i = self.vertex(p, n);
            self.indices.push(i);
        }
        true
    }

    /// The number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Applies an affine object-to-world matrix: points by `m`, normals by
    /// its inverse transpose, winding reversed when `m` mirrors.
    pub fn transform(&mut self, m: &glam::DMat4) {
        let normal_matrix = DMat3::from_mat4(*m).inverse().transpose();
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        for n in &mut self.normals {
            *n = (normal_matrix * *n).try_normalize().unwrap_or(*n);
        }
        if DMat3::from_mat4(*m).determinant() < 0.0 {
            for t in self.indices.chunks_exact_mut(3) {
                t.swap(1, 2);
            }
        }
    }
}

pub fn sphere(center: DVec3, radius: f64, segments: u32) -> TriMesh {
    let segments = segments.max(3);
    let rings = (segments / 2).max(2);
    let mut mesh = TriMesh::default();
    // Rings of vertices between the poles; each pole is one vertex per
    // segment so that its triangles are not degenerate and keep a proper
    // normal.
    let point = |ring: u32, seg: u32| {
        let theta = std::f64::consts::PI * ring as f64 / rings as f64;
        let phi = std::f64::consts::TAU * seg as f64 / segments as f64;
        DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin())
    };
    let mut grid = Vec::new();
    for ring in 0..=rings {
        for seg in 0..=segments {
            let d = point(ring, seg);
            grid.push(mesh.vertex(center + radius * d, d));
        }
    }
    let at = |ring: u32, seg: u32| grid[(ring * (segments + 1) + seg) as usize];
    for ring in 0..rings {
        for seg in 0..segments {
            let (a, b, c, d) = (at(ring, seg), at(ring + 1, seg), at(ring + 1, seg + 1), at(ring, seg + 1));
            if ring != 0 {
                mesh.indices.extend([a, b, d]);
            }
            if ring != rings - 1 {
                mesh.indices.extend([b, c, d]);
            }
        }
    }
    mesh
}

pub fn cuboid(min: DVec3, size: DVec3) -> TriMesh {
    let max = min + size;
    let corner = |i: u32| {
        DVec3::new(
            if i & 1 == 0 { min.x } else { max.x },
            if i & 2 == 0 { min.y } else { max.y },
            if i & 4 == 0 { min.z } else { max.z },
        )
    };
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mut mesh = TriMesh::default();
    for q in quads {
        let [a, b, c, d] = q.map(corner);
        mesh.flat_triangle(a, b, c);
        mesh.flat_triangle(a, c, d);
    }
    mesh
}

/// Facing +y; the exporter marks it double-sided.
pub fn rect_xz(x_min: f64, x_max: f64, z_min: f64, z_max: f64, y: f64) -> TriMesh {
    let mut mesh = TriMesh::default();
    let p = |x, z| DVec3::new(x, y, z);
    mesh.flat_triangle(p(x_min, z_min), p(x_min, z_max), p(x_max, z_max));
    mesh.flat_triangle(p(x_min, z_min), p(x_max, z_max), p(x_max, z_min));
    mesh
}

pub fn triangle(vertices: [DVec3; 3]) -> TriMesh {
    let mut mesh = TriMesh::default();
    mesh.flat_triangle(vertices[0], vertices[1], vertices[2]);
    mesh
}

pub fn plane(point: DVec3, normal: DVec3, focus: DVec3, extent: f64) -> TriMesh {
    let mut mesh = TriMesh::default();
    let Some(n) = normal.try_normalize() else {
        return mesh;
    };
    let centre = focus - n * n.dot(focus - point);
    let t = n.any_orthonormal_vector();
    let b = n.cross(t);
    let (t, b) = (t * extent, b * extent);
    mesh.flat_triangle(centre - t - b, centre + t - b, centre + t + b);
    mesh.flat_triangle(centre - t - b, centre + t + b, centre - t + b);
    mesh
}

/// Flat-shaded faces; zero-area faces are dropped (their count returned).
pub fn polyhedron(mesh: &Polyhedron) -> (TriMesh, usize) {
    let mut out = TriMesh::default();
    let mut dropped = 0;
    for f in &mesh.faces {
        let v = |i: u32| mesh.vertices.get(i as usize).copied();
        let (Some(a), Some(b), Some(c)) = (v(f[0]), v(f[1]), v(f[2])) else {
            dropped += 1;
            continue;
        };
        if !out.flat_triangle(a, b, c) {
            dropped += 1;
        }
    }
    (out, dropped)
}

/// The value and gradient of `A x² + B y² + C z² + D xy + E xz + F yz + G x
/// + H y + I z + J`.
fn quadric_eval(c: &[f64; 10], p: DVec3) -> (f64, DVec3) {
    let (x, y, z) = (p.x, p.y, p.z);
    let value = c[0] * x * x
        + c[1] * y * y
        + c[2] * z * z
        + c[3] * x * y
        + c[4] * x * z
        + c[5] * y * z
        + c[6] * x
        + c[7] * y
        + c[8] * z
        + c[9];
    let gradient = DVec3::new(
        2.0 * c[0] * x + c[3] * y + c[4] * z + c[6],
        2.0 * c[1] * y + c[3] * x + c[5] * z + c[7],
        2.0 * c[2] * z + c[4] * x + c[5] * y + c[8],
    );
    (value, gradient)
}

/// The bounding box of an ellipsoid quadric (the renderer's, a millionth
/// wider than exact), `None` when the quadric is not a (non-empty)
/// ellipsoid. A negated ellipsoid (negative definite) has the same surface,
/// so it is bounded too, unlike for the renderer, whose solid is then the
/// outside.
pub fn ellipsoid_bounds(c: &[f64; 10]) -> Option<(DVec3, DVec3)> {
    let sign = if c[0] < 0.0 { -1.0 } else { 1.0 };
    crate::render::geometry::quadric::bounds(&c.map(|x| x * sign))
}

/// Marching tetrahedra over the box `[lo, hi]` on an `n`³ grid. Cells are
/// split into six tetrahedra around the main diagonal, which keeps
/// neighbouring cells' faces consistent, so the surface has no cracks. The
/// grid is evaluated one slab of cells at a time (two layers of values), so
/// memory is O(n²) whatever `n` is.
pub fn quadric(c: &[f64; 10], lo: DVec3, hi: DVec3, n: u32) -> TriMesh {
    let n = n.max(2) as usize;
    let step = (hi - lo) / n as f64;
    let at = |i: usize, j: usize, k: usize| lo + step * DVec3::new(i as f64, j as f64, k as f64);
    let stride = n + 1;
    let layer = |k: usize| -> Vec<f64> {
        let mut values = Vec::with_capacity(stride * stride);
        for j in 0..=n {
            for i in 0..=n {
                values.push(quadric_eval(c, at(i, j, k)).0);
            }
        }
        values
    };
    const CORNERS: [[usize; 3]; 8] =
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]];
    const TETS: [[usize; 4]; 6] =
        [[0, 5, 1, 6], [0, 1, 2, 6], [0, 2, 3, 6], [0, 3, 7, 6], [0, 7, 4, 6], [0, 4, 5, 6]];
    let min_area2 = 1e-24 * step.length_squared().powi(2);
    let mut mesh = TriMesh::default();
    let emit = |mesh: &mut TriMesh, tri: [DVec3; 3]| {
        let geometric = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
        if geometric.length_squared() <= min_area2 {
            return;
        }
        let centroid = (tri[0] + tri[1] + tri[2]) / 3.0;
        let outward = quadric_eval(c, centroid).1;
        let flip = geometric.dot(outward) < 0.0;
        let tri = if flip { [tri[0], tri[2], tri[1]] } else { tri };
        let fallback = if flip { -geometric } else { geometric };
        for p in tri {
            let normal =
                quadric_eval(c, p).1.try_normalize().or(fallback.try_normalize()).unwrap_or(DVec3::Y);
            let index = mesh.vertex(p, normal);
            mesh.indices.push(index);
        }
    };
    let mut below = layer(0);
    for k in 0..n {
        let above = layer(k + 1);
        for j in 0..n {
            for i in 0..n {
                let corner: [(DVec3, f64); 8] = CORNERS.map(|[a, b, d]| {
                    let (ii, jj) = (i + a, j + b);
                    let values = if d == 0 { &below } else { &above };
                    (at(ii, jj, k + d), values[jj * stride + ii])
                });
                if corner.iter().all(|v| v.1 < 0.0) || corner.iter().all(|v| v.1 >= 0.0) {
                    continue;
                }
                for tet in TETS {
                    let v = tet.map(|t| corner[t]);
                    let mut inside = [0usize; 4];
                    let mut outside = [0usize; 4];
                    let (mut ni, mut no) = (0, 0);
                    for (t, corner) in v.iter().enumerate() {
                        if corner.1 < 0.0 {
                            inside[ni] = t;
                            ni += 1;
                        } else {
                            outside[no] = t;
                            no += 1;
                        }
                    }
                    let cross = |a: usize, b: usize| {
                        let (pa, fa) = v[a];
                        let (pb, fb) = v[b];
                        pa + (pb - pa) * (fa / (fa - fb))
                    };
                    match ni {
                        1 => {
                            let l = inside[0];
                            emit(
                                &mut mesh,
                                [cross(l, outside[0]), cross(l, outside[1]), cross(l, outside[2])],
                            );
                        }
                        3 => {
                            let l = outside[0];
                            emit(&mut mesh, [cross(l, inside[0]), cross(l, inside[1]), cross(l, inside[2])]);
                        }
                        2 => {
                            let (a, b) = (inside[0], inside[1]);
                            let (c0, d) = (outside[0], outside[1]);
                            let (p0, p1, p2, p3) = (cross(a, c0), cross(a, d), cross(b, d), cross(b, c0));
                            emit(&mut mesh, [p0, p1, p2]);
                            emit(&mut mesh, [p0, p2, p3]);
                        }
                        _ => {}
                    }
                }
            }
        }
        below = above;
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_vertices_lie_on_the_sphere_with_outward_normals() {
        let c = DVec3::new(1.0, 2.0, 3.0);
        let mesh = sphere(c, 2.0, 16);
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            assert!(((*p - c).length() - 2.0).abs() < 1e-12);
            assert!((*p - c).normalize().dot(*n) > 0.999);
        }
        for t in mesh.indices.chunks_exact(3) {
            let [a, b, d] = [t[0], t[1], t[2]].map(|i| mesh.positions[i as usize]);
            let face = (b - a).cross(d - a);
            assert!(face.length() > 0.0, "degenerate triangle");
            assert!(face.dot(a - c) > 0.0, "triangle faces inwards");
        }
    }

    #[test]
    fn ellipsoid_quadric_is_bounded_and_closed_on_its_surface() {
        // (x-1)^2/4 + y^2 + z^2/9 = 1
        let c = [0.25, 1.0, 1.0 / 9.0, 0.0, 0.0, 0.0, -0.5, 0.0, 0.0, 0.25 - 1.0];
        let (lo, hi) = ellipsoid_bounds(&c).unwrap();
        // The exact box, widened by at most a millionth of the extent.
        let (exact_lo, exact_hi) = (DVec3::new(-1.0, -1.0, -3.0), DVec3::new(3.0, 1.0, 3.0));
        assert!(lo.cmple(exact_lo).all() && hi.cmpge(exact_hi).all());
        assert!((lo - exact_lo).length() < 1e-5 && (hi - exact_hi).length() < 1e-5);
        // The negated equation is the same surface, with the same box.
        assert_eq!(ellipsoid_bounds(&c.map(|x| -x)), Some((lo, hi)));
        let mesh = quadric(&c, lo - 0.01, hi + 0.01, 24);
        assert!(mesh.triangle_count() > 500);
        for p in &mesh.positions {
            assert!(quadric_eval(&c, *p).0.abs() < 0.05);
        }
        // A hyperboloid is not bounded.
        assert!(ellipsoid_bounds(&[1.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]).is_none());
    }
}
