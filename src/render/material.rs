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
            Some(n) => powi(x, n),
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

/// `x.powi(n)`, bit for bit: the repeated squaring of `__powidf2`, the
/// routine `powi` compiles to (its disassembly in our binary is this loop),
/// with the products in the same order, but inlined. The call was 1.5% of a
/// Whitted render (44 instructions per highlight, the loop included), and
/// it clobbered every vector register of the integrator's light loop.
#[inline(always)]
fn powi(mut x: f64, n: i32) -> f64 {
    let mut bits = n.unsigned_abs();
    let mut product = 1.0;
    loop {
        if bits & 1 != 0 {
            product *= x;
        }
        bits >>= 1;
        if bits == 0 {
            break;
        }
        x *= x;
    }
    if n < 0 { 1.0 / product } else { product }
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
    fn inlined_powi_has_the_bits_of_the_library_call() {
        let mut rng = crate::render::sampling::Rng::new(7, 0, 0);
        let xs =
            (0..2000).map(|_| rng.next_f64()).chain([0.0, 1.0, 0.5, 1.0 - f64::EPSILON, 1e-300, 1.7, -0.9]);
        for x in xs {
            for n in (-3..=1024).chain([i32::MAX, i32::MIN + 1]) {
                let n = std::hint::black_box(n);
                assert_eq!(super::powi(x, n).to_bits(), x.powi(n).to_bits(), "{x}^{n}");
            }
        }
    }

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
