//! Rays and hit records.
//!
//! World-space rays are `f64` with a unit direction. Object-space rays are
//! the world ray mapped by the inverse transform *without* renormalising the
//! direction, so the parameter `t` of a hit is the same in both spaces and
//! hits of differently transformed objects compare directly.

use glam::DVec3;

/// A ray `o + t d`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub o: DVec3,
    pub d: DVec3,
}

impl Ray {
    pub fn new(o: DVec3, d: DVec3) -> Ray {
        Ray { o, d }
    }

    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.o + t * self.d
    }
}

/// No leaf: the end of an interval at infinity.
pub const NO_LEAF: u32 = u32::MAX;

/// A ray-surface intersection, before shading data is computed (the
/// normal, point and material are derived only for the hit that is kept).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f64,
    /// The primitive ([`super::world::World::leaves`] index).
    pub leaf: u32,
    /// Which part of the primitive: the face of a cuboid, the triangle (in
    /// leaf order) of a polyhedron; 0 otherwise.
    pub sub: u32,
    /// The outward normal is reversed (a surface of a subtracted CSG
    /// operand).
    pub flip: bool,
}
