//! `scenetool crosscheck SCENE`: the built-in tracer against POV-Ray on the
//! same scene, at the same resolution, AA off on both unless asked, linear
//! output on both; prints RMSE, PSNR and the share of visibly different
//! pixels, and writes both renders, the difference and a side-by-side image.

use super::{CrosscheckArgs, Failure, Outcome};
use miette::{IntoDiagnostic, WrapErr, miette};
use scenetool::crosscheck::povray::{self, PovRayError, PovRender};
use scenetool::crosscheck::{self as cc, RgbImage};
use scenetool::export::pov::PovOptions;
use scenetool::render::{self, RenderSettings};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub fn run(args: CrosscheckArgs) -> Result<Outcome, Failure> {
    let source = std::fs::read_to_string(&args.scene)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {}", args.scene.display()))?;
    let name = args.scene.display().to_string();
    let parsed = scenetool::syntax::parse_str(&source);
    let mut scene = match parsed.scene {
        Some(scene) if !parsed.diagnostics.has_errors() => scene,
        _ => {
            let color = std::io::stderr().is_terminal();
            eprint!("{}", scenetool::diag::render_report(&parsed.diagnostics, &name, &source, color, 100));
            // Exit 1 means "the renders differ"; a scene that cannot be
            // rendered is a failure to run (exit 2).
            return Err(miette!("{name} has errors; nothing was compared"));
        }
    };
    // Find POV-Ray before spending time on the built-in render.
    let executable = povray::find(args.povray.as_deref()).map_err(|e| {
        miette!(
            help = format!("install it with `{}` (as root), or pass --povray PATH", povray::INSTALL_COMMAND),
            "{e}"
        )
    })?;
    if !args.antialias {
        scene.effects.antialias = false;
    }

    let (mut settings, size_warnings) =
        RenderSettings::for_scene(&scene, args.width, args.height).map_err(|e| miette!("{e}"))?;
    for warning in size_warnings {
        eprintln!("warning: {warning}");
    }
    let scene_dir = match args.scene.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    settings.base_dir = scene_dir.clone();
    settings.threads = args.threads;

    let out_dir = args.out.clone().unwrap_or_else(|| {
        let stem = args.scene.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        PathBuf::from(format!("{stem}.crosscheck"))
    });
    std::fs::create_dir_all(&out_dir)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create {}", out_dir.display()))?;

    let start = Instant::now();
    let rendered =
        render::render(&scene, &settings, &|_| {}).map_err(|e| miette!("built-in render failed: {e}"))?;
    let builtin_time = start.elapsed();
    let builtin = RgbImage::new(rendered.image.width, rendered.image.height, rendered.image.pixels);

    let start = Instant::now();
    let options = PovOptions { default_max_depth: settings.max_depth, ..PovOptions::default() };
    let job = PovRender {
        executable: &executable,
        width: settings.width,
        height: settings.height,
        antialias: args.antialias,
        scene_dir: &scene_dir,
        work_dir: &out_dir,
        name: "povray",
    };
    let (pov_image, _sdl) = povray::render(&scene, &options, &job).map_err(|e| match e {
        PovRayError::NotFound(_) => {
            miette!(help = format!("install it with `{}`", povray::INSTALL_COMMAND), "{e}")
        }
        e => miette!("{e}"),
    })?;
    let pov_time = start.elapsed();

    let metrics = cc::compare(&builtin, &pov_image).map_err(|e| miette!("{e}"))?;
    let diff = cc::difference_image(&builtin, &pov_image).map_err(|e| miette!("{e}"))?;
    let side = cc::side_by_side(&[&builtin, &pov_image, &diff]);
    save(&out_dir.join("builtin.png"), &builtin)?;
    save(&out_dir.join("povray.png"), &pov_image)?;
    save(&out_dir.join("difference.png"), &diff)?;
    save(&out_dir.join("side-by-side.png"), &side)?;

    let within = metrics.rmse <= args.max_rmse && metrics.bad_pixels * 100.0 <= args.max_bad_pixels;
    println!(
        "{name}: {}x{} pixels, AA {}",
        settings.width,
        settings.height,
        if args.antialias { "as the scene says" } else { "off" }
    );
    println!("  built-in {:.2} s, POV-Ray {:.2} s", builtin_time.as_secs_f64(), pov_time.as_secs_f64());
    println!(
        "  RMSE {:.5}  PSNR {:.2} dB  bad pixels (> 8/255) {:.3}%  max difference {:.4}",
        metrics.rmse,
        metrics.psnr,
        metrics.bad_pixels * 100.0,
        metrics.max_difference
    );
    println!(
        "  images in {} (builtin.png, povray.png, difference.png, side-by-side.png, povray.pov)",
        out_dir.display()
    );
    if within {
        println!("  within tolerance (RMSE <= {}, bad pixels <= {}%)", args.max_rmse, args.max_bad_pixels);
        Ok(Outcome::Clean)
    } else {
        println!("  BEYOND tolerance (RMSE <= {}, bad pixels <= {}%)", args.max_rmse, args.max_bad_pixels);
        Ok(Outcome::Findings)
    }
}

fn save(path: &Path, image: &RgbImage) -> Result<(), Failure> {
    let rgb = image.to_rgb8();
    scenetool::util::write_atomic_with(path, |file| {
        rgb.write_to(file, image::ImageFormat::Png).map_err(std::io::Error::other)
    })
    .into_diagnostic()
    .wrap_err_with(|| format!("cannot write {}", path.display()))
}
