//! Surface parameters of the Whitted model, as the renderer reads them.

use crate::scene;
use glam::DVec3;

/// The shading parameters of one primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    pub color: DVec3,
    pub ka: f64,
    pub kd: f64,
    pub ks: f64,
    pub kt: f64,
    /// Phong exponent.
    pub exponent: f64,
    pub ior: f64,
    pub reflective: bool,
    pub transparent: bool,
}

impl Material {
    pub fn from_scene(m: &scene::Material) -> Material {
        Material {
            color: m.color,
            ka: m.ka,
            kd: m.kd,
            ks: m.ks,
            kt: m.kt,
            exponent: m.specular_exponent,
            ior: m.refractive_index,
            reflective: m.reflective,
            transparent: m.transparent,
        }
    }

    /// The fraction of light a shadow ray keeps when it crosses this surface:
    /// `kt` for a transparent surface, 0 for an opaque one.
    #[inline]
    pub fn shadow_transmission(&self) -> f64 {
        if self.transparent { self.kt.clamp(0.0, 1.0) } else { 0.0 }
    }
}
