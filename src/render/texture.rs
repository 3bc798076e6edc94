//! Texture and bump mapping, exactly as `docs/format.md` (sections 5.1 and
//! 5.2) defines them, so the POV-Ray exporter can reproduce them.
//!
//! - (u, v) is each type's natural parameterisation in object coordinates
//!   ([`crate::render::geometry::Geom::uv`]); only the fractional parts are
//!   used (textures repeat).
//! - An image texture (`texture="file.png"`, PNG or JPEG, relative to the
//!   scene file's folder, loaded once per distinct file) is sampled
//!   bilinearly between the four nearest texel centres at
//!   `(u W - 0.5, (1 - v) H - 0.5)`, wrapping around; 8-bit texels are linear
//!   values `texel / 255`.
//! - Without a file: a checker of 8 x 8 squares per repeat, the square
//!   `floor(8u) + floor(8v)` even has the object colour C, odd `0.25 C`.
//! - Bump mapping: `h(p) = A sin(2 pi x / s) sin(2 pi y / s) sin(2 pi z / s)`
//!   in object coordinates; the shading normal becomes
//!   `normalize(N - (g - (g.N) N))` with g the analytic gradient of h taken to
//!   world space by the inverse transpose. Hit points, silhouettes and
//!   shadows do not change.

use glam::DVec3;
use std::f64::consts::PI;
use std::path::Path;

/// A decoded image texture (linear values).
#[derive(Clone, Debug, PartialEq)]
pub struct ImageTexture {
    pub width: usize,
    pub height: usize,
    /// Row-major, row 0 at the top.
    pub texels: Vec<DVec3>,
}

impl ImageTexture {
    /// Loads a PNG or JPEG.
    pub fn load(path: &Path) -> Result<ImageTexture, String> {
        let image = image::open(path).map_err(|e| e.to_string())?.to_rgb8();
        let (width, height) = (image.width() as usize, image.height() as usize);
        if width == 0 || height == 0 {
            return Err("the image is empty".into());
        }
        let texels =
            image.pixels().map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) / 255.0).collect();
        Ok(ImageTexture { width, height, texels })
    }

    /// The bilinear colour at (u, v), wrapping around.
    pub fn sample(&self, u: f64, v: f64) -> DVec3 {
        let (u, v) = (fract(u), fract(v));
        let x = u * self.width as f64 - 0.5;
        let y = (1.0 - v) * self.height as f64 - 0.5;
        let (x0, y0) = (floor(x), floor(y));
        let (fx, fy) = (x - x0, y - y0);
        let wrap = |i: f64, n: usize| (i as i64).rem_euclid(n as i64) as usize;
        let at = |i: f64, j: f64| self.texels[wrap(j, self.height) * self.width + wrap(i, self.width)];
        let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1.0, y0) * fx;
        let bottom = at(x0, y0 + 1.0) * (1.0 - fx) + at(x0 + 1.0, y0 + 1.0) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// The fractional part in `[0, 1)`.
#[inline]
pub fn fract(x: f64) -> f64 {
    let f = x - floor(x);
    if f >= 1.0 { 0.0 } else { f }
}

/// `x.floor()`, without the call into libm that the x86_64 baseline (no
/// SSE4.1 `roundsd`) makes of it: through a conversion to an integer where
/// `|x| < 2^52`, where that is exact; beyond, every `f64` is an integer
/// already (and NaN stays NaN). Three of the checker's four floors were a
/// tenth of a textured hit's shading.
#[inline]
pub fn floor(x: f64) -> f64 {
    const EXACT: f64 = 4_503_599_627_370_496.0; // 2^52
    if x.abs() < EXACT {
        let t = x as i64 as f64;
        if t > x { t - 1.0 } else { t }
    } else {
        x
    }
}

/// What replaces the object colour of a texture-mapped surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Texture {
    /// The procedural 8 x 8 checker.
    Checker,
    /// Index into the world's loaded images.
    Image(u32),
}

/// The procedural default at (u, v) for object colour `c`.
#[inline]
pub fn checker(c: DVec3, u: f64, v: f64) -> DVec3 {
    // `8 fract` lies in [0, 8): truncation is its floor.
    let square = (8.0 * fract(u)) as i64 + (8.0 * fract(v)) as i64;
    if square % 2 == 0 { c } else { 0.25 * c }
}

/// The bump function's parameters: amplitude A and period s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bump {
    pub amplitude: f64,
    pub period: f64,
}

impl Bump {
    /// The default amplitude and period of `docs/format.md`.
    pub const DEFAULT_AMPLITUDE: f64 = 0.05;
    pub const DEFAULT_PERIOD: f64 = 0.5;
    /// Amplitude 0: the gradient is 0 and the normal stays (`--no-skip`
    /// evaluates it on objects without a bump map).
    pub const IDENTITY: Bump = Bump { amplitude: 0.0, period: Self::DEFAULT_PERIOD };

    /// The gradient of h at an object-space point.
    pub fn gradient(&self, p: DVec3) -> DVec3 {
        let k = 2.0 * PI / self.period;
        let (sx, cx) = (k * p.x).sin_cos();
        let (sy, cy) = (k * p.y).sin_cos();
        let (sz, cz) = (k * p.z).sin_cos();
        self.amplitude * k * DVec3::new(cx * sy * sz, sx * cy * sz, sx * sy * cz)
    }
}

/// Perturbs unit normal `n` by a world-space gradient `g`.
#[inline]
pub fn bump_normal(n: DVec3, g: DVec3) -> DVec3 {
    let m = (n - (g - g.dot(n) * n)).normalize();
    if m.is_finite() { m } else { n }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_matches_libm() {
        let mut rng = crate::render::sampling::Rng::new(3, 0, 0);
        let special =
            [0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 1e-300, -1e-300, 4503599627370495.5, -4503599627370495.5];
        let big = [4503599627370496.0, -4503599627370497.0, 1e300, -1e300, f64::INFINITY, f64::NEG_INFINITY];
        let random =
            (0..100_000).map(|_| (rng.next_f64() - 0.5) * 10f64.powi((rng.next_u64() % 40) as i32 - 20));
        for x in special.into_iter().chain(big).chain(random) {
            // `==`: a zero's sign may differ (it leaves `fract` and the
            // checker unchanged).
            assert!(floor(x) == x.floor(), "{x}");
        }
        assert!(floor(f64::NAN).is_nan());
    }

    #[test]
    fn checker_squares() {
        let c = DVec3::ONE;
        assert_eq!(checker(c, 0.01, 0.01), c);
        assert_eq!(checker(c, 0.13, 0.01), 0.25 * c);
        assert_eq!(checker(c, 0.13, 0.13), c);
        assert_eq!(checker(c, -0.01, 0.01), 0.25 * c); // wraps to 0.99
        assert_eq!(checker(c, 1.01, 2.01), c);
    }

    #[test]
    fn bilinear_hits_texel_centres_and_wraps() {
        // 2 x 2: top row red, green; bottom row blue, white.
        let t = ImageTexture { width: 2, height: 2, texels: vec![DVec3::X, DVec3::Y, DVec3::Z, DVec3::ONE] };
        // Texel centres: u = 0.25 / 0.75, v = 0.75 (top) / 0.25 (bottom).
        assert_eq!(t.sample(0.25, 0.75), DVec3::X);
        assert_eq!(t.sample(0.75, 0.75), DVec3::Y);
        assert_eq!(t.sample(0.25, 0.25), DVec3::Z);
        // Halfway between the two top texels.
        assert_eq!(t.sample(0.5, 0.75), DVec3::new(0.5, 0.5, 0.0));
        // Across the wrap: u = 0 is halfway between column 1 and column 0.
        assert_eq!(t.sample(0.0, 0.75), DVec3::new(0.5, 0.5, 0.0));
    }

    #[test]
    fn bump_gradient_matches_finite_differences() {
        let b = Bump { amplitude: 0.05, period: 0.5 };
        let h = |p: DVec3| {
            let k = 2.0 * PI / b.period;
            b.amplitude * (k * p.x).sin() * (k * p.y).sin() * (k * p.z).sin()
        };
        let p = DVec3::new(0.11, 0.37, -0.23);
        let e = 1e-6;
        let fd = DVec3::new(
            h(p + DVec3::X * e) - h(p - DVec3::X * e),
            h(p + DVec3::Y * e) - h(p - DVec3::Y * e),
            h(p + DVec3::Z * e) - h(p - DVec3::Z * e),
        ) / (2.0 * e);
        assert!((fd - b.gradient(p)).length() < 1e-8);
        let n = bump_normal(DVec3::Y, b.gradient(p));
        assert!((n.length() - 1.0).abs() < 1e-12 && n != DVec3::Y);
    }
}
