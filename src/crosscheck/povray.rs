//! Running the POV-Ray executable on an exported scene.

use super::metrics::RgbImage;
use crate::Scene;
use crate::export::pov::{self, PovError, PovOptions};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The command that installs POV-Ray 3.7 on Debian and Ubuntu.
pub const INSTALL_COMMAND: &str = "apt-get install -y povray";

#[derive(Debug, thiserror::Error)]
pub enum PovRayError {
    #[error("POV-Ray was not found ({0})")]
    NotFound(String),
    #[error(transparent)]
    Export(#[from] PovError),
    #[error("cannot run {path}: {source}")]
    Spawn { path: PathBuf, source: std::io::Error },
    #[error("POV-Ray failed ({status}):\n{stderr}")]
    Failed { status: String, stderr: String },
    #[error("cannot read POV-Ray's output {path}: {message}")]
    Output { path: PathBuf, message: String },
    #[error("cannot use the work folder: {0}")]
    Io(#[from] std::io::Error),
}

/// `explicit` when given (it must exist), else `povray` on `PATH`.
pub fn find(explicit: Option<&Path>) -> Result<PathBuf, PovRayError> {
    if let Some(path) = explicit {
        return if path.is_file() {
            Ok(path.to_path_buf())
        } else {
            Err(PovRayError::NotFound(format!("{} does not exist", path.display())))
        };
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .map(|dir| dir.join("povray"))
        .find(|p| p.is_file())
        .ok_or_else(|| PovRayError::NotFound("`povray` is not on PATH".to_string()))
}

/// What to render and how.
#[derive(Debug, Clone)]
pub struct PovRender<'a> {
    pub executable: &'a Path,
    pub width: u32,
    pub height: u32,
    /// Anti-alias as the scene's effects say; off gives one ray per pixel
    /// centre, like the built-in tracer without AA.
    pub antialias: bool,
    /// Where relative `texture=` files are (the scene's folder); POV-Ray
    /// searches it as a library path.
    pub scene_dir: &'a Path,
    /// Where the `.pov` and the image are written.
    pub work_dir: &'a Path,
    /// File stem for the `.pov` and `.png`.
    pub name: &'a str,
}

/// Exports `scene`, renders it with POV-Ray into a 16-bit linear PNG and
/// reads it back. Returns the image and the SDL text.
pub fn render(
    scene: &Scene,
    options: &PovOptions,
    job: &PovRender,
) -> Result<(RgbImage, String), PovRayError> {
    let (sdl, _warnings) = pov::write_string(scene, options)?;
    // Absolute paths: POV-Ray runs in the work folder.
    let work_dir = job.work_dir.canonicalize()?;
    let scene_dir = job.scene_dir.canonicalize()?;
    let input = work_dir.join(format!("{}.pov", job.name));
    let output = work_dir.join(format!("{}.png", job.name));
    std::fs::write(&input, &sdl)?;
    let mut command = Command::new(job.executable);
    command
        .arg(format!("+I{}", input.display()))
        .arg(format!("+O{}", output.display()))
        .args(pov::command_line(scene, job.width, job.height, job.antialias))
        // 16 bits per channel: the comparison is not limited by POV-Ray's
        // quantisation.
        .arg("+FN16")
        .arg(format!("+L{}", scene_dir.display()))
        .current_dir(&work_dir);
    let result = command
        .output()
        .map_err(|source| PovRayError::Spawn { path: job.executable.to_path_buf(), source })?;
    if !result.status.success() {
        let stderr = String::from_utf8_lossy(&result.stderr);
        // POV-Ray prints its whole banner; the end holds the error.
        let tail: Vec<&str> = stderr.lines().rev().take(15).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        return Err(PovRayError::Failed { status: result.status.to_string(), stderr: tail.join("\n") });
    }
    let image = image::open(&output)
        .map_err(|e| PovRayError::Output { path: output.clone(), message: e.to_string() })?;
    Ok((RgbImage::from_dynamic(&image), sdl))
}
