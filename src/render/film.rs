//! The image buffer and its files.
//!
//! Pixels are linear RGB `f32`, row 0 at the top. Files:
//! - `.png`: 8-bit RGB, each value clamped to `[0, 1]` and rounded to the
//!   nearest of 0..=255, **no gamma** (the format writes values as computed);
//! - `.exr`: 32-bit float RGB, unclamped;
//! - `.pfm`: Portable Float Map (`PF`, little-endian, rows bottom to top as
//!   the format requires), unclamped.
//!
//! Every file is written atomically: encoded in memory, then a temporary
//! file in the target's folder is renamed over the target, so a failed or
//! interrupted write never leaves a truncated image.

use std::io::Cursor;
use std::path::{Path, PathBuf};

/// A rendered image.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// Row-major, row 0 at the top.
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    pub fn new(width: u32, height: u32) -> Image {
        Image { width, height, pixels: vec![[0.0; 3]; width as usize * height as usize] }
    }

    #[inline]
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// 8-bit RGB as written to PNG: clamp to `[0, 1]`, scale, round.
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| p.map(to_u8)).collect()
    }
}

/// The 8-bit value of a linear value (NaN becomes 0).
#[inline]
pub fn to_u8(v: f32) -> u8 {
    if v > 0.0 { (v.min(1.0) * 255.0 + 0.5) as u8 } else { 0 }
}

/// The output file kinds, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    Png,
    Exr,
    Pfm,
}

impl FileKind {
    /// By the (case-insensitive) extension.
    pub fn from_path(path: &Path) -> Option<FileKind> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "png" => Some(FileKind::Png),
            "exr" => Some(FileKind::Exr),
            "pfm" => Some(FileKind::Pfm),
            _ => None,
        }
    }
}

/// Why an image could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("cannot tell the image format of `{}`: use a .png, .exr or .pfm extension", .0.display())]
    UnknownExtension(PathBuf),
    #[error("could not encode {}: {message}", path.display())]
    Encode { path: PathBuf, message: String },
    #[error("could not write `{}`: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
}

/// Encodes an image in the format its extension names.
pub fn encode(kind: FileKind, image: &Image) -> Result<Vec<u8>, String> {
    use image::ImageEncoder;
    let (w, h) = (image.width, image.height);
    match kind {
        FileKind::Png => {
            let mut out = Vec::new();
            image::codecs::png::PngEncoder::new(&mut out)
                .write_image(&image.to_rgb8(), w, h, image::ExtendedColorType::Rgb8)
                .map_err(|e| e.to_string())?;
            Ok(out)
        }
        FileKind::Exr => {
            let bytes: Vec<u8> =
                image.pixels.iter().flat_map(|p| p.iter().flat_map(|v| v.to_ne_bytes())).collect();
            let mut out = Cursor::new(Vec::new());
            image::codecs::openexr::OpenExrEncoder::new(&mut out)
                .write_image(&bytes, w, h, image::ExtendedColorType::Rgb32F)
                .map_err(|e| e.to_string())?;
            Ok(out.into_inner())
        }
        FileKind::Pfm => {
            let mut out = format!("PF\n{w} {h}\n-1.0\n").into_bytes();
            for y in (0..h).rev() {
                for x in 0..w {
                    for v in image.get(x, y) {
                        out.extend_from_slice(&v.to_le_bytes());
                    }
                }
            }
            Ok(out)
        }
    }
}

/// Writes `image` to `path` (PNG, EXR or PFM by extension), atomically.
pub fn write_image(path: &Path, image: &Image) -> Result<(), WriteError> {
    let kind = FileKind::from_path(path).ok_or_else(|| WriteError::UnknownExtension(path.to_path_buf()))?;
    let bytes =
        encode(kind, image).map_err(|message| WriteError::Encode { path: path.to_path_buf(), message })?;
    crate::util::write_atomic(path, &bytes)
        .map_err(|source| WriteError::Io { path: path.to_path_buf(), source })
}

/// Reads a PFM file written by [`write_image`] (for tests and tools).
pub fn read_pfm(bytes: &[u8]) -> Option<Image> {
    let mut parts = Vec::new();
    let mut pos = 0;
    while parts.len() < 4 {
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        parts.push(std::str::from_utf8(&bytes[start..pos]).ok()?.to_string());
        pos += 1;
    }
    if parts[0] != "PF" {
        return None;
    }
    let (w, h): (u32, u32) = (parts[1].parse().ok()?, parts[2].parse().ok()?);
    let little = parts[3].parse::<f32>().ok()? < 0.0;
    let data = &bytes[pos..];
    let mut image = Image::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let row = h - 1 - y;
            for c in 0..3 {
                let i = ((row as usize * w as usize + x as usize) * 3 + c) * 4;
                let b: [u8; 4] = data.get(i..i + 4)?.try_into().ok()?;
                image.pixels[(y * w + x) as usize][c] =
                    if little { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) };
            }
        }
    }
    Some(image)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eight_bit_is_clamped_and_rounded_without_gamma() {
        assert_eq!(to_u8(0.5), 128);
        assert_eq!(to_u8(-1.0), 0);
        assert_eq!(to_u8(f32::NAN), 0);
        assert_eq!(to_u8(7.0), 255);
        assert_eq!(to_u8(1.0 / 255.0), 1);
    }

    #[test]
    fn pfm_round_trips_and_files_are_written_atomically() {
        let mut image = Image::new(3, 2);
        image.pixels[1] = [0.25, 2.0, -1.0];
        image.pixels[5] = [1.0, 0.0, 0.5];
        let back = read_pfm(&encode(FileKind::Pfm, &image).unwrap()).unwrap();
        assert_eq!(back, image);
        let dir = tempfile::tempdir().unwrap();
        for name in ["a.png", "a.EXR", "a.pfm"] {
            write_image(&dir.path().join(name), &image).unwrap();
            assert!(dir.path().join(name).metadata().unwrap().len() > 0);
        }
        assert!(matches!(
            write_image(&dir.path().join("a.jpg"), &image),
            Err(WriteError::UnknownExtension(_))
        ));
        assert!(write_image(&dir.path().join("missing/a.png"), &image).is_err());
        // Only the three images remain: no temporary files left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
    }
}
