//! `scenetool render [SCENE] [-o OUT] [--width N] [--height N] ...`
//!
//! Parse and lint first (a scene with lint errors is not rendered and the
//! command exits 1 with the same diagnostics `lint` shows), then render with
//! the library's tracer and write the image atomically. Missing files,
//! unwritable outputs, unknown extensions and empty images exit 2 with one
//! message.

use super::{Failure, Outcome, RenderArgs, read_source, use_color};
use scenetool::diag::render_report;
use scenetool::render::{FileKind, RenderSettings, Rendered, render, write_image};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The built-in showcase: every object type, rendered when no scene is given.
pub const SHOWCASE: &str = include_str!("../../fixtures/showcase.scene");
const SHOWCASE_NAME: &str = "showcase.scene (built in)";
const SHOWCASE_OUTPUT: &str = "showcase.png";

pub fn run(args: RenderArgs) -> Result<Outcome, Failure> {
    let parse_start = Instant::now();
    let (name, text, base_dir) = match &args.scene {
        Some(path) => {
            let source = read_source(path)?;
            let base = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
            (source.name, source.text, base.to_path_buf())
        }
        None => (SHOWCASE_NAME.to_string(), SHOWCASE.to_string(), PathBuf::from(".")),
    };
    let parsed = scenetool::lint::check_source(&text);
    let parse_time = parse_start.elapsed();
    let diagnostics = &parsed.diagnostics;
    let color = use_color(std::io::stderr().is_terminal());
    if diagnostics.has_errors() {
        eprint!("{}", render_report(diagnostics, &name, &text, color, 100));
        eprintln!("{name}: {} error(s); not rendered", diagnostics.error_count());
        return Ok(Outcome::Findings);
    }
    if !args.quiet && !diagnostics.is_empty() {
        eprint!("{}", render_report(diagnostics, &name, &text, color, 100));
    }
    let Some(scene) = parsed.scene else {
        // The parser gives a scene whenever it reports no error.
        return Err(miette::miette!(code = "render::no_scene", "{name}: no scene to render"));
    };

    let output = output_path(&args);
    if FileKind::from_path(&output).is_none() {
        return Err(miette::miette!(
            code = "render::output",
            help = "use .png (8-bit) or .exr / .pfm (linear float)",
            "cannot tell the image format of `{}` from its extension",
            output.display()
        ));
    }
    if let Some(dir) = output.parent().filter(|p| !p.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(miette::miette!(
                code = "render::output",
                "cannot write `{}`: the folder `{}` does not exist",
                output.display(),
                dir.display()
            ));
        }
    }

    let settings_error =
        |e: scenetool::render::RenderError| miette::miette!(code = "render::settings", "{e}");
    let (mut settings, warnings) =
        RenderSettings::for_scene(&scene, args.width, args.height).map_err(settings_error)?;
    settings.threads = args.threads;
    if let Some(depth) = args.max_depth {
        settings.max_depth = depth;
    }
    settings.base_dir = base_dir;
    settings.allow_outside_paths = args.allow_outside_paths;
    if let Some(n) = args.aa_samples {
        settings.aa.samples = n;
    }
    settings.aa.threshold = args.aa_threshold;
    settings.aa.mode = match args.aa_mode {
        super::AaModeArg::Adaptive => scenetool::render::AaMode::Adaptive,
        super::AaModeArg::Full => scenetool::render::AaMode::Full,
    };
    settings.seed = args.seed;
    settings.no_skip = args.no_skip;
    settings.light_buffers = !args.no_light_buffer;
    settings.accel = match args.accel {
        super::AccelArg::Scene => scenetool::render::Accel::Scene,
        super::AccelArg::Octree => scenetool::render::Accel::Octree,
        super::AccelArg::Bvh => scenetool::render::Accel::Bvh,
        super::AccelArg::None => scenetool::render::Accel::None,
    };
    if let (Some(n), Some(soft)) = (args.shadow_samples, settings.soft_shadows.as_mut()) {
        soft.samples = n;
    }
    if let (Some(n), Some(dof)) = (args.lens_samples, settings.depth_of_field.as_mut()) {
        dof.samples = n;
    }
    if let Some(n) = args.gloss_samples {
        settings.gloss_samples = n;
    }
    settings.validate().map_err(settings_error)?;
    if !args.quiet {
        for warning in &warnings {
            eprintln!("warning: {warning}");
        }
    }

    let pixels = settings.width as u64 * settings.height as u64;
    let bar = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new(pixels);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "rendering {bar:40.cyan/blue} {percent:>3}%  {elapsed} (eta {eta})",
        ) {
            bar.set_style(style);
        }
        bar
    });
    let progress = |n: u64| {
        if let Some(bar) = &bar {
            bar.inc(n);
        }
    };
    let rendered =
        render(&scene, &settings, &progress).map_err(|e| miette::miette!(code = "render::failed", "{e}"))?;
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }

    let write_start = Instant::now();
    write_image(&output, &rendered.image).map_err(|e| miette::miette!(code = "render::write", "{e}"))?;
    let write_time = write_start.elapsed();

    println!("wrote {} ({}x{})", output.display(), settings.width, settings.height);
    if args.plan || args.stats {
        print!("plan:\n{}", rendered.plan);
    }
    if args.stats {
        print_stats(&rendered, &settings, scene.effects.adaptive_threshold, parse_time, write_time);
    }
    if rendered.stats.nonfinite_samples > 0 {
        eprintln!(
            "warning: {} pixel(s) had NaN or infinite values and were written black",
            rendered.stats.nonfinite_samples
        );
    }
    Ok(Outcome::Clean)
}

/// `-o`, else the showcase's default name, else the scene's path with the
/// `.png` extension (`render.png` for standard input).
fn output_path(args: &RenderArgs) -> PathBuf {
    if let Some(out) = &args.output {
        return out.clone();
    }
    match &args.scene {
        None => PathBuf::from(SHOWCASE_OUTPUT),
        Some(p) if p.as_os_str() == "-" => PathBuf::from("render.png"),
        Some(p) => p.with_extension("png"),
    }
}

fn ms(d: Duration) -> String {
    format!("{:.1} ms", d.as_secs_f64() * 1e3)
}

fn print_stats(r: &Rendered, s: &RenderSettings, threshold: f64, parse: Duration, write: Duration) {
    let st = &r.stats;
    let rays = &st.rays;
    let trace_s = st.trace_time.as_secs_f64();
    let rate = if trace_s > 0.0 { rays.total() as f64 / trace_s / 1e6 } else { 0.0 };
    println!(
        "scene: {} object(s), {} primitive(s), {} triangle(s); {} thread(s)",
        st.objects, st.primitives, st.triangles, st.threads
    );
    println!(
        "rays: {} primary, {} shadow, {} reflected, {} refracted (of which {} total internal reflection); \
         {} in all, {rate:.2} Mrays/s",
        rays.primary,
        rays.shadow,
        rays.reflected,
        rays.refracted,
        rays.total_internal,
        rays.total()
    );
    println!(
        "cut by adaptive depth control (weight < {threshold}): {}; cut by the depth bound ({}): {}",
        st.cut_by_threshold, s.max_depth, st.cut_by_max_depth
    );
    println!(
        "time: parse {}, build {}, trace {}, write {}",
        ms(parse),
        ms(st.build_time),
        ms(st.trace_time),
        ms(write)
    );
    if s.aa.samples > 1 {
        let pixels = s.width as u64 * s.height as u64;
        println!(
            "anti-aliasing: {n}x{n} {}{}, {} of {pixels} pixels refined ({:.1}%)",
            if s.aa.jitter { "jittered" } else { "regular" },
            if s.aa.mode == scenetool::render::AaMode::Adaptive { ", adaptive" } else { ", full" },
            st.refined_pixels,
            100.0 * st.refined_pixels as f64 / pixels as f64,
            n = s.aa.samples
        );
    }
    println!("non-finite samples: {}", st.nonfinite_samples);
}
