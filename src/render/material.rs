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
    /// The exponent when it is a whole number that `powi` takes (most
    /// scenes' are): repeated squaring costs a few multiplications where
    /// `powf` costs a logarithm and an exponential.
    pub whole_exponent: Option<i32>,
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
            whole_exponent: whole(m.specular_exponent),
            ior: m.refractive_index,
            reflective: m.reflective,
            transparent: m.transparent,
        }
    }

    /// `x^exponent` for the highlight (`x` in [0, 1]).
    #[inline]
    pub fn phong(&self, x: f64) -> f64 {
        match self.whole_exponent {
            Some(n) => x.powi(n),
            None => x.powf(self.exponent),
        }
    }

    /// The fraction of light a shadow ray keeps when it crosses this surface:
    /// `kt` for a transparent surface, 0 for an opaque one.
    #[inline]
    pub fn shadow_transmission(&self) -> f64 {
        if self.transparent { self.kt.clamp(0.0, 1.0) } else { 0.0 }
    }
}

/// `e` as an `i32` when it is a whole number of at most 1024. Repeated
/// squaring's relative error grows about linearly with the exponent (each
/// squaring doubles the error so far and adds half an ulp), so up to 1024
/// the highlight stays within about 1e-13 of `powf`'s, far below what an
/// image shows; larger exponents keep `powf`.
fn whole(e: f64) -> Option<i32> {
    (e.fract() == 0.0 && (0.0..=1024.0).contains(&e)).then_some(e as i32)
}

#[cfg(test)]
mod tests {
    #[test]
    fn whole_exponents_take_powi_within_rounding_of_powf() {
        assert_eq!(super::whole(120.0), Some(120));
        assert_eq!((super::whole(0.5), super::whole(-2.0), super::whole(1025.0)), (None, None, None));
        for e in [0.0, 1.0, 7.0, 40.0, 120.0, 200.0, 1000.0, 1024.0] {
            for k in 0..=1000 {
                let x = k as f64 / 1000.0;
                let (a, b) = (x.powi(e as i32), x.powf(e));
                assert!((a - b).abs() <= 2e-13 * b.max(f64::MIN_POSITIVE), "{x}^{e}: {a} against {b}");
            }
        }
    }
}
