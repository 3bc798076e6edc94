//! Image comparison: RMSE, PSNR, the share of visibly different pixels, and
//! the difference and side-by-side pictures.

/// A linear RGB image, row-major from the top-left, values nominally in
/// `[0, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
}

impl RgbImage {
    pub fn new(width: u32, height: u32, pixels: Vec<[f32; 3]>) -> RgbImage {
        assert_eq!(pixels.len(), width as usize * height as usize, "pixel count");
        RgbImage { width, height, pixels }
    }

    /// 8- or 16-bit pixels as linear values (no gamma: both renderers are
    /// asked for linear output).
    pub fn from_dynamic(image: &image::DynamicImage) -> RgbImage {
        let rgb = image.to_rgb32f();
        let pixels = rgb.pixels().map(|p| p.0).collect();
        RgbImage::new(rgb.width(), rgb.height(), pixels)
    }

    /// 8-bit, clamped and rounded.
    pub fn to_rgb8(&self) -> image::RgbImage {
        let mut out = image::RgbImage::new(self.width, self.height);
        for (dst, src) in out.pixels_mut().zip(&self.pixels) {
            dst.0 = src.map(to_u8);
        }
        out
    }
}

fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// How far apart two images are. Values are clamped to `[0, 1]` first, as
/// an 8-bit file would hold them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Root mean square difference over every channel, in `[0, 1]` units.
    pub rmse: f64,
    /// `20 log10(1 / rmse)` dB; infinite for identical images.
    pub psnr: f64,
    /// Share (0..=1) of pixels where some channel differs by more than
    /// [`BAD_PIXEL_THRESHOLD`].
    pub bad_pixels: f64,
    /// The largest channel difference.
    pub max_difference: f64,
}

/// 8/255: a difference that is visible in an 8-bit image.
pub const BAD_PIXEL_THRESHOLD: f64 = 8.0 / 255.0;

#[derive(Debug, thiserror::Error, PartialEq)]
#[error("images differ in size: {0}x{1} against {2}x{3}")]
pub struct SizeMismatch(pub u32, pub u32, pub u32, pub u32);

pub fn compare(a: &RgbImage, b: &RgbImage) -> Result<Metrics, SizeMismatch> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(SizeMismatch(a.width, a.height, b.width, b.height));
    }
    let mut sum = 0.0f64;
    let mut bad = 0usize;
    let mut max_difference = 0.0f64;
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        let mut is_bad = false;
        for c in 0..3 {
            let d = (pa[c].clamp(0.0, 1.0) as f64 - pb[c].clamp(0.0, 1.0) as f64).abs();
            sum += d * d;
            max_difference = max_difference.max(d);
            // Half a quantisation step of slack so that two 8-bit images 8
            // steps apart are not counted as bad through rounding.
            is_bad |= d > BAD_PIXEL_THRESHOLD + 0.5 / 255.0;
        }
        bad += is_bad as usize;
    }
    let n = a.pixels.len().max(1);
    let rmse = (sum / (3 * n) as f64).sqrt();
    let psnr = if rmse == 0.0 { f64::INFINITY } else { 20.0 * (1.0 / rmse).log10() };
    Ok(Metrics { rmse, psnr, bad_pixels: bad as f64 / n as f64, max_difference })
}

/// `|a - b|` per channel, amplified 4x so that small differences show;
/// pixels counted as bad are marked magenta.
pub fn difference_image(a: &RgbImage, b: &RgbImage) -> Result<RgbImage, SizeMismatch> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(SizeMismatch(a.width, a.height, b.width, b.height));
    }
    let pixels = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(pa, pb)| {
            let d = [0, 1, 2].map(|c| (pa[c].clamp(0.0, 1.0) - pb[c].clamp(0.0, 1.0)).abs());
            if d.iter().any(|&x| x as f64 > BAD_PIXEL_THRESHOLD + 0.5 / 255.0) {
                [1.0, 0.0, 1.0]
            } else {
                d.map(|x| (4.0 * x).min(1.0))
            }
        })
        .collect();
    Ok(RgbImage::new(a.width, a.height, pixels))
}

/// The images next to each other, left to right, with a 2-pixel grey gap.
pub fn side_by_side(images: &[&RgbImage]) -> RgbImage {
    const GAP: u32 = 2;
    let height = images.iter().map(|i| i.height).max().unwrap_or(0);
    let width = images.iter().map(|i| i.width).sum::<u32>() + GAP * (images.len().saturating_sub(1)) as u32;
    let mut pixels = vec![[0.5f32; 3]; width as usize * height as usize];
    let mut x0 = 0u32;
    for image in images {
        for y in 0..image.height {
            for x in 0..image.width {
                pixels[(y * width + x0 + x) as usize] = image.pixels[(y * image.width + x) as usize];
            }
        }
        x0 += image.width + GAP;
    }
    RgbImage::new(width, height, pixels)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(w: u32, h: u32, v: [f32; 3]) -> RgbImage {
        RgbImage::new(w, h, vec![v; (w * h) as usize])
    }

    #[test]
    fn identical_images_have_zero_error_and_infinite_psnr() {
        let a = flat(4, 3, [0.2, 0.4, 0.6]);
        let m = compare(&a, &a).unwrap();
        assert_eq!(m.rmse, 0.0);
        assert!(m.psnr.is_infinite());
        assert_eq!(m.bad_pixels, 0.0);
    }

    #[test]
    fn metrics_of_a_known_difference() {
        // One pixel of four is off by 0.1 in one channel: mse = 0.01 / 12.
        let a = flat(2, 2, [0.5; 3]);
        let mut b = a.clone();
        b.pixels[3][1] = 0.6;
        let m = compare(&a, &b).unwrap();
        assert!((m.rmse - (0.01f64 / 12.0).sqrt()).abs() < 1e-6);
        assert!((m.psnr - 20.0 * (1.0 / m.rmse).log10()).abs() < 1e-9);
        assert_eq!(m.bad_pixels, 0.25);
        // 8/255 exactly is not bad, 9/255 is.
        let mut c = a.clone();
        c.pixels[0][0] = 0.5 + 8.0 / 255.0;
        assert_eq!(compare(&a, &c).unwrap().bad_pixels, 0.0);
        c.pixels[0][0] = 0.5 + 9.0 / 255.0;
        assert_eq!(compare(&a, &c).unwrap().bad_pixels, 0.25);
        assert_eq!(difference_image(&a, &c).unwrap().pixels[0], [1.0, 0.0, 1.0]);
        assert!(compare(&a, &flat(3, 2, [0.0; 3])).is_err());
    }

    #[test]
    fn side_by_side_places_images_with_a_gap() {
        let a = flat(2, 2, [1.0; 3]);
        let b = flat(3, 1, [0.0; 3]);
        let s = side_by_side(&[&a, &b]);
        assert_eq!((s.width, s.height), (7, 2));
        assert_eq!(s.pixels[0], [1.0; 3]);
        assert_eq!(s.pixels[2], [0.5; 3]);
        assert_eq!(s.pixels[4], [0.0; 3]);
        assert_eq!(s.pixels[7 + 4], [0.5; 3]);
    }
}
