//! Affine object-to-world transforms with everything a ray needs cached.

use glam::{DMat3, DMat4, DVec3};

/// `p_world = m p_object`, with the inverse and the normal matrix cached.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub m: DMat4,
    pub inv: DMat4,
    /// The inverse transpose of the linear part: normals map by it.
    pub normal: DMat3,
    /// The Frobenius norm of the linear part, an upper bound of how much a
    /// length grows from object to world space (used to carry
    /// self-intersection offsets across).
    pub scale: f64,
}

impl Transform {
    /// `None` when `m` is singular or not finite.
    pub fn new(m: DMat4) -> Option<Transform> {
        let det = m.determinant();
        if !det.is_finite() || det == 0.0 {
            return None;
        }
        let inv = m.inverse();
        let lin = DMat3::from_mat4(m);
        let normal = DMat3::from_mat4(inv).transpose();
        let scale =
            (lin.x_axis.length_squared() + lin.y_axis.length_squared() + lin.z_axis.length_squared()).sqrt();
        Some(Transform { m, inv, normal, scale })
    }

    /// The composition `self * inner` (apply `inner` first).
    pub fn then_outer(inner: &Transform, outer: &Transform) -> Option<Transform> {
        Transform::new(outer.m * inner.m)
    }

    #[inline]
    pub fn point_to_object(&self, p: DVec3) -> DVec3 {
        self.inv.transform_point3(p)
    }

    #[inline]
    pub fn vector_to_object(&self, v: DVec3) -> DVec3 {
        self.inv.transform_vector3(v)
    }

    #[inline]
    pub fn point_to_world(&self, p: DVec3) -> DVec3 {
        self.m.transform_point3(p)
    }

    /// An object-space normal in world space (not normalised).
    #[inline]
    pub fn normal_to_world(&self, n: DVec3) -> DVec3 {
        self.normal * n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_stay_perpendicular_under_shear() {
        let m = DMat4::from_cols_array(&[
            1.0, 0.0, 0.0, 0.0, 0.7, 2.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 3.0, 4.0, 5.0, 1.0,
        ]);
        let t = Transform::new(m).unwrap();
        // A plane with normal n contains the tangent a; after the map the
        // mapped tangent stays perpendicular to the mapped normal.
        let n = DVec3::new(1.0, 1.0, 0.0);
        let a = DVec3::new(1.0, -1.0, 0.3);
        let nw = t.normal_to_world(n);
        let aw = t.m.transform_vector3(a);
        assert!(nw.dot(aw).abs() < 1e-12);
        assert!(
            t.point_to_object(t.point_to_world(DVec3::new(0.3, -2.0, 7.0)))
                .distance(DVec3::new(0.3, -2.0, 7.0))
                < 1e-12
        );
        assert!(Transform::new(DMat4::ZERO).is_none());
    }
}
