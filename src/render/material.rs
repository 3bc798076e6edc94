//! Surface parameters of the Whitted model, as the renderer reads them.

use super::texture::{Bump, Texture};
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
    /// Replaces `color` when IsTextureMapped is 1.
    pub texture: Option<Texture>,
    /// `texture_scale=` (planar mappings).
    pub texture_scale: f64,
    /// Perturbs the shading normal when IsBumpMapped is 1.
    pub bump: Option<Bump>,
    /// Phong exponent of blurred reflection and refraction: `gloss=`, else
    /// the specular exponent.
    pub gloss: f64,
}

impl Material {
    /// The material of an object; `texture` is what its texture resolved to
    /// (the caller loads image files).
    pub fn from_scene(
        m: &scene::Material,
        a: &scene::ObjectAttributes,
        texture: Option<Texture>,
    ) -> Material {
        Material {
            texture: if m.texture_mapped { texture } else { None },
            texture_scale: a.texture_scale.unwrap_or(1.0),
            gloss: a.gloss.unwrap_or(m.specular_exponent),
            bump: m.bump_mapped.then(|| Bump {
                amplitude: a.bump_amplitude.unwrap_or(Bump::DEFAULT_AMPLITUDE),
                period: a.bump_scale.unwrap_or(Bump::DEFAULT_PERIOD),
            }),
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
