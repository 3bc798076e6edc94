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
    let (result, _) = run(&mut command)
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

/// How many times a POV-Ray run killed by a signal is started again.
pub const CRASH_RETRIES: u32 = 2;

/// Runs POV-Ray and waits for it: the output and the time of the run that
/// counted. Debian's 3.7 now and then aborts on an assertion in boost's
/// mutex while it starts (seen under load: `pthread_mutex_scoped_lock ...
/// Assertion '!posix::pthread_mutex_lock(m)' failed`, SIGABRT before the
/// scene is parsed), so a run killed by a signal is started again, up to
/// [`CRASH_RETRIES`] times; a run that exits with an error code is an
/// answer about the scene and is returned as it is.
pub fn run(command: &mut Command) -> std::io::Result<(std::process::Output, std::time::Duration)> {
    let mut attempt = 0;
    loop {
        let start = std::time::Instant::now();
        let output = command.output()?;
        let elapsed = start.elapsed();
        let killed = output.status.code().is_none();
        if !killed || attempt == CRASH_RETRIES {
            return Ok((output, elapsed));
        }
        attempt += 1;
    }
}

#[cfg(all(test, unix))]
mod run_tests {
    use super::*;

    /// A shell that appends a line to `log` on every start, then runs `body`.
    fn counted(log: &Path, body: &str) -> Command {
        let mut c = Command::new("sh");
        c.arg("-c").arg(format!("echo run >> '{}'; {body}", log.display()));
        c
    }

    fn runs(log: &Path) -> usize {
        std::fs::read_to_string(log).map_or(0, |s| s.lines().count())
    }

    #[test]
    fn a_run_killed_by_a_signal_is_started_again_an_error_exit_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let (log, flag) = (dir.path().join("log"), dir.path().join("flag"));
        // Crashes on the first start only.
        let body =
            format!("if [ -e '{0}' ]; then echo ok; else touch '{0}'; kill -ABRT $$; fi", flag.display());
        let (out, _) = run(&mut counted(&log, &body)).unwrap();
        assert!(out.status.success());
        assert_eq!((String::from_utf8_lossy(&out.stdout).trim(), runs(&log)), ("ok", 2));
        // Always crashes: given up after the retries.
        let log2 = dir.path().join("log2");
        let (out, _) = run(&mut counted(&log2, "kill -ABRT $$")).unwrap();
        assert!(out.status.code().is_none());
        assert_eq!(runs(&log2), 1 + CRASH_RETRIES as usize);
        // An error exit is an answer: run once.
        let log3 = dir.path().join("log3");
        let (out, _) = run(&mut counted(&log3, "exit 3")).unwrap();
        assert_eq!((out.status.code(), runs(&log3)), (Some(3), 1));
    }
}
