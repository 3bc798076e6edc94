//! Run time against error, side by side with POV-Ray 3.7 (issue 7).
//!
//! ```text
//! cargo bench --bench error             # every scene; rewrites the docs
//! cargo bench --bench error -- whitted  # only scenes whose name contains "whitted"
//! ```
//!
//! For each scene (the files of `benches/scenes/`, the showcase, and two
//! generated ones: the 1,000,000-triangle torus of
//! `../shared/bench/embree/gen_mesh.py` imported with `scenetool convert`,
//! and 10,000 spheres under the octree), each renderer renders a converged
//! reference of its own and then the scene at growing sample budgets. Every
//! render is a real process (`scenetool render`, `povray`) timed from spawn
//! to exit; trace time alone comes from our `--stats` and from POV-Ray's
//! statistics. Errors are measured in linear float (both write OpenEXR)
//! against the renderer's own reference. The whole run rewrites the part of
//! `docs/performance.md` between the markers below and `docs/error-vs-time.png`;
//! the raw points go to `CARGO_TARGET_TMPDIR/error-bench/points.csv`.
//!
//! Without `--bench` (as `cargo test --all-targets` runs it) it is a smoke
//! run of seconds: the Whitted scene at 40 x 30, two budgets per renderer
//! (POV-Ray's only when `povray` is installed), checking that the error
//! falls as the budget grows. It writes nothing into `docs/`.

#[path = "common/spheres.rs"]
mod spheres;
use plotters::prelude::*;
use scenetool::Scene;
use scenetool::crosscheck::metrics::{self, RgbImage};
use scenetool::export::pov::{self, PovOptions};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

const SECTION_BEGIN: &str = "<!-- error-bench:begin (written by `cargo bench --bench error`) -->";
const SECTION_END: &str = "<!-- error-bench:end -->";
const SECTION_HEADING: &str = "## Run time against error";
/// How each budget is set, for the generated section.
const SETTINGS: &str = "\
Budgets. *AA n x n*: ours `--aa-samples n --aa-threshold t`, POV-Ray `+AM1 +At +Rn` (method 1), jitter as \
the scene says; n = 1 is AA off on both. t = 0 refines every pixel whose first samples differ at all; on the Whitted scene, the showcase and the 10,000 spheres n is 1, 2, 3, 4, 6 and 8 (elsewhere 1, 2, 4 and 8), and each n > 1 also runs at \
t = 0.03, 0.1 and 0.3 (POV-Ray's default) on both, the same numbers for both (ours compares the largest \
channel difference of a pixel's two first samples and its eight neighbours' in linear units, POV-Ray the summed channel difference of neighbouring pixels' first samples), and each renderer's curve is the Pareto front of all its points (its lower convex hull in log-log, so that no \
measured point can raise a curve). *Lens samples*: ours `--lens-samples`, POV-Ray `blur_samples` (at least 2). *Shadow samples*: \
ours `--shadow-samples`, POV-Ray a circular `n x n` area light, n = ceil(sqrt(samples)) >= 2. *Gloss \
samples*: ours `--gloss-samples`; POV-Ray has no glossy reflection, so the export is sharp and rendered once. \
Effect scenes keep one pixel sample on both. Each renderer's reference is its own render at a far higher \
count (table below). Both write OpenEXR: ours 32-bit float, POV-Ray 16-bit half float (Debian's 3.7 has \
no other float output; half floats carry about 3 significant digits, below every error measured here). \
Wall time: process start to exit (parse, BVH build, trace, image write); trace time: our `--stats` \
`trace`, POV-Ray's `Trace Time`. Our binary is the `bench` profile build of this commit.\n";
/// Where the DejaVu font of Debian's `fonts-dejavu-core` lives; the plot's
/// text needs one TrueType font and nothing is bundled.
const FONT_PATHS: &[&str] =
    &["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/TTF/DejaVuSans.ttf"];
/// The goal of issue 7: ours needs at most this share of POV-Ray's time.
const GOAL_RATIO: f64 = 1.0 / 3.0;

/// The sampled dimension of a scene: which sample count a budget sets.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Knob {
    /// n x n pixel samples (ours `--aa-samples n`, POV-Ray `+AM1 +A0.0 +Rn`).
    Antialias,
    /// Lens samples (ours `--lens-samples`, POV-Ray `blur_samples`).
    Lens,
    /// Shadow samples per light (ours `--shadow-samples`, POV-Ray an
    /// `n x n` area light with `n = ceil(sqrt(samples))`).
    Shadow,
    /// Glossy samples (ours `--gloss-samples`); POV-Ray has no glossy
    /// reflection, so its side renders the sharp export once.
    Gloss,
}

impl Knob {
    fn name(self) -> &'static str {
        match self {
            Knob::Antialias => "AA n x n",
            Knob::Lens => "lens samples",
            Knob::Shadow => "shadow samples",
            Knob::Gloss => "gloss samples",
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Source {
    /// A file, relative to the crate root.
    File(&'static str),
    /// gen_mesh.py's 1M-triangle torus, imported by `scenetool convert`.
    Torus1m,
    /// 10,000 spheres on a plane, octree on.
    Spheres10k,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Renderer {
    Ours,
    PovRay,
}

impl Renderer {
    fn name(self) -> &'static str {
        match self {
            Renderer::Ours => "scenetool",
            Renderer::PovRay => "POV-Ray",
        }
    }
}

/// One setting of a renderer's quality: the knob's sample count and, for
/// pixel anti-aliasing, the contrast threshold below which a pixel is not
/// refined (0 refines every pixel whose samples differ at all).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Budget {
    n: u32,
    threshold: f64,
}

impl std::fmt::Display for Budget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.n)?;
        if self.threshold > 0.0 { write!(f, ", threshold {}", self.threshold) } else { Ok(()) }
    }
}

/// One renderer's sweep over a scene: the sample counts of the budgets and
/// of the reference, which is rendered at `reference_scale` times the
/// resolution and box-filtered down (POV-Ray's AA stops at 9 x 9, so its
/// AA reference needs the extra pixels).
#[derive(Clone, Debug)]
struct Sweep {
    budgets: Vec<Budget>,
    reference: u32,
    reference_scale: u32,
}

#[derive(Clone, Debug)]
struct SceneSpec {
    name: &'static str,
    source: Source,
    knob: Knob,
    /// Extra arguments of every `scenetool render` of the scene.
    ours_args: &'static [&'static str],
    ours: Sweep,
    /// `None`: POV-Ray cannot sample this effect; it renders once.
    povray: Option<Sweep>,
}

fn sweep(budgets: &[u32], reference: u32, reference_scale: u32) -> Sweep {
    let budgets = budgets.iter().map(|&n| Budget { n, threshold: 0.0 }).collect();
    Sweep { budgets, reference, reference_scale }
}

impl Sweep {
    fn reference_budget(&self) -> Budget {
        Budget { n: self.reference, threshold: 0.0 }
    }
}

/// Adds, for every anti-aliased budget (n > 1), the same sample count at
/// each of `thresholds`: adaptive refinement is a quality setting of both
/// renderers, and each curve's Pareto front then shows each at its best.
fn with_thresholds(mut sweep: Sweep, thresholds: &[f64]) -> Sweep {
    let adaptive: Vec<Budget> = sweep
        .budgets
        .iter()
        .filter(|b| b.n > 1)
        .flat_map(|b| thresholds.iter().map(move |&threshold| Budget { threshold, ..*b }))
        .collect();
    sweep.budgets.extend(adaptive);
    sweep
}

fn full_suite() -> Vec<SceneSpec> {
    // AA: 1, 4, 16, 64 samples per pixel; both references have 1024
    // (ours 32 x 32; POV-Ray 8 x 8 at 4 x 4 the pixels).
    let aa_ours = sweep(&[1, 2, 4, 8], 32, 1);
    let aa_pov = sweep(&[1, 2, 4, 8], 8, 4);
    // The same thresholds for both, from fine to POV-Ray's default (0.3),
    // on the scenes whose only sampled dimension is the pixel (not on the
    // torus, where each POV-Ray run parses a 60 MB mesh2 for 4 s and the
    // goal is met at t = 0).
    // Those scenes also take n = 3 and 6 (9 and 36 samples per pixel) on
    // both: each curve is interpolated between its measured points, and
    // with only 1, 4, 16 and 64 the straight lines between them decided
    // the worst ratios (on the 10,000 spheres, at the errors between one
    // and 16 samples).
    let thresholds = [0.03, 0.1, 0.3];
    let dense = |s: &Sweep| sweep(&[1, 2, 3, 4, 6, 8], s.reference, s.reference_scale);
    let adaptive_scene = |name, source| SceneSpec {
        name,
        source,
        knob: Knob::Antialias,
        ours_args: &[],
        ours: with_thresholds(dense(&aa_ours), &thresholds),
        povray: Some(with_thresholds(dense(&aa_pov), &thresholds)),
    };
    let effect = sweep(&[1, 4, 16, 64, 256], 4096, 1);
    // POV-Ray's focal blur takes at least 2 samples, its circular area
    // light at least 2 x 2.
    let lens_pov = sweep(&[2, 4, 16, 64, 256], 4096, 1);
    let shadow_pov = sweep(&[4, 16, 64, 256], 4096, 1);
    let aa_scene = |name, source| SceneSpec {
        name,
        source,
        knob: Knob::Antialias,
        ours_args: &[],
        ours: aa_ours.clone(),
        povray: Some(aa_pov.clone()),
    };
    vec![
        adaptive_scene("whitted", Source::File("benches/scenes/whitted.scene")),
        adaptive_scene("showcase", Source::File("fixtures/showcase.scene")),
        SceneSpec {
            name: "depth-of-field",
            source: Source::File("benches/scenes/depth-of-field.scene"),
            knob: Knob::Lens,
            ours_args: &[],
            ours: effect.clone(),
            povray: Some(lens_pov),
        },
        SceneSpec {
            name: "soft-shadows",
            source: Source::File("benches/scenes/soft-shadows.scene"),
            knob: Knob::Shadow,
            ours_args: &[],
            ours: effect.clone(),
            povray: Some(shadow_pov),
        },
        SceneSpec {
            name: "glossy",
            source: Source::File("benches/scenes/glossy.scene"),
            knob: Knob::Gloss,
            ours_args: &[],
            ours: effect,
            povray: None,
        },
        aa_scene("torus-1m", Source::Torus1m),
        adaptive_scene("spheres-10k", Source::Spheres10k),
        // The same scene with our BVH instead of the octree the scene asks
        // for (same image): what the scene-level accelerator costs.
        SceneSpec {
            name: "spheres-10k-bvh",
            ours_args: &["--accel", "bvh"],
            ..adaptive_scene("", Source::Spheres10k)
        },
    ]
}

fn smoke_suite() -> Vec<SceneSpec> {
    vec![SceneSpec {
        name: "whitted",
        source: Source::File("benches/scenes/whitted.scene"),
        knob: Knob::Antialias,
        ours_args: &[],
        ours: with_thresholds(sweep(&[1, 3], 6, 1), &[0.1]),
        povray: Some(with_thresholds(sweep(&[1, 3], 6, 1), &[0.1])),
    }]
}

/// How a run is set up.
struct Config {
    width: u32,
    height: u32,
    threads: usize,
    repeats: usize,
    work: PathBuf,
    root: PathBuf,
    scenetool: PathBuf,
    povray: Option<PathBuf>,
}

/// One timed render.
#[derive(Clone, Debug)]
struct Measured {
    budget: Budget,
    /// Nominal samples per pixel of the budget's knob.
    samples: u32,
    wall: f64,
    trace: f64,
    rmse: f64,
    p99: f64,
}

#[derive(Clone, Debug)]
struct Curve {
    renderer: Renderer,
    points: Vec<Measured>,
    /// Wall time of the reference render.
    reference_wall: f64,
}

struct SceneResult {
    spec: SceneSpec,
    ours: Curve,
    povray: Option<Curve>,
    /// POV-Ray's single render where it cannot sample the effect.
    povray_single: Option<(f64, f64)>,
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error bench: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let full = args.iter().any(|a| a == "--bench");
    // Scene-name filters apply to the full run only: `cargo test NAME`
    // hands its test-name filter to this binary too, and the smoke run
    // must not fail over it.
    let filters: Vec<&String> =
        if full { args.iter().filter(|a| !a.starts_with('-')).collect() } else { Vec::new() };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let work =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(if full { "error-bench" } else { "error-smoke" });
    std::fs::create_dir_all(&work).map_err(|e| format!("cannot create {}: {e}", work.display()))?;
    let povray = match scenetool::crosscheck::povray::find(None) {
        Ok(path) => Some(path),
        Err(e) if !full => {
            println!("error bench: {e}; POV-Ray's side skipped");
            None
        }
        Err(e) => {
            return Err(format!("{e}; install it with `{}`", scenetool::crosscheck::povray::INSTALL_COMMAND));
        }
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let config = Config {
        width: if full { 160 } else { 40 },
        height: if full { 120 } else { 30 },
        threads,
        repeats: if full { 5 } else { 1 },
        work,
        root,
        scenetool: PathBuf::from(env!("CARGO_BIN_EXE_scenetool")),
        povray,
    };
    let suite: Vec<SceneSpec> = if full { full_suite() } else { smoke_suite() }
        .into_iter()
        .filter(|s| filters.is_empty() || filters.iter().any(|f| s.name.contains(f.as_str())))
        .collect();
    if suite.is_empty() {
        return Err(format!("no scene matches {filters:?}"));
    }
    let load_before = load_average();
    let started = Instant::now();
    let mut results = Vec::new();
    for spec in suite {
        let result = run_scene(&config, spec)?;
        print_scene(&result);
        results.push(result);
    }
    let load_after = load_average();
    write_csv(&config.work.join("points.csv"), &results)?;
    if !full {
        return smoke_checks(&results);
    }
    let everything = filters.is_empty();
    let report = Report {
        date: command_line_output("date", &["-u", "+%Y-%m-%d %H:%M UTC"]),
        cpu: cpu_model(),
        threads: config.threads,
        load_before,
        load_after,
        minutes: started.elapsed().as_secs_f64() / 60.0,
        povray_version: povray_version(config.povray.as_deref()),
        width: config.width,
        height: config.height,
        repeats: config.repeats,
    };
    let section = section_text(&report, &results);
    println!("{section}");
    if everything {
        let docs = config.root.join("docs");
        plot(&docs.join("error-vs-time.png"), &results)?;
        update_performance_md(&docs.join("performance.md"), &section)?;
        println!("wrote docs/error-vs-time.png and the section of docs/performance.md");
    } else {
        println!("a filtered run: docs/ left as they are");
    }
    Ok(())
}

/// The smoke run's checks: the error must fall as the budget grows, on
/// each renderer that ran.
fn smoke_checks(results: &[SceneResult]) -> Result<(), String> {
    // The comparison on a closed form: t = e^-2 is a line in log-log, so
    // interpolation between its points is exact, and a curve 4x slower at
    // every error compares at 4.
    let fast: Vec<(f64, f64)> = [0.1f64, 0.03, 0.01].iter().map(|&e| (e.powi(-2), e)).collect();
    let slow: Vec<(f64, f64)> = fast.iter().map(|&(t, e)| (4.0 * t, e)).collect();
    let t = time_to_reach(&fast, 0.02).ok_or("time_to_reach gave nothing at 0.02")?;
    let c = compare_curves(&fast, &slow).ok_or("compare_curves gave nothing")?;
    if (t / 2500.0 - 1.0).abs() > 1e-9
        || (c.worst_ratio - 0.25).abs() > 1e-9
        || time_to_reach(&fast, 0.005).is_some()
    {
        return Err(format!("log-log interpolation is off: {t} (want 2500), ratio {c:?} (want 0.25)"));
    }
    // A setting slower and worse than another is not on the front.
    let front = pareto_front(&[(2.0, 0.2), (1.0, 0.1), (3.0, 0.05), (4.0, 0.05)]);
    if front != [(1.0, 0.1), (3.0, 0.05)] {
        return Err(format!("Pareto front is off: {front:?}"));
    }
    // On t = e^-2, a point barely better than a 4x cheaper one and one
    // above the line, both on the Pareto front, leave the curve as it was.
    let bent = [(100.0, 0.1), (400.0, 0.0999), (3000.0, 0.03), (10000.0, 0.01)];
    let hull = convex_front(&bent);
    let t = time_to_reach(&bent, 0.02).unwrap_or(f64::NAN);
    if hull != [(100.0, 0.1), (10000.0, 0.01)] || (t / 2500.0 - 1.0).abs() > 1e-9 {
        return Err(format!("convex front is off: {hull:?}, {t} at 0.02 (want 2500)"));
    }
    for result in results {
        for curve in std::iter::once(&result.ours).chain(&result.povray) {
            let (first, last) = (&curve.points[0], &curve.points[curve.points.len() - 1]);
            if !(last.rmse < first.rmse && first.rmse > 0.0) {
                return Err(format!(
                    "{} on {}: RMSE {} at {} samples is not below {} at {}",
                    curve.renderer.name(),
                    result.spec.name,
                    last.rmse,
                    last.samples,
                    first.rmse,
                    first.samples
                ));
            }
        }
    }
    println!("error bench smoke run: the error falls with the budget on every renderer that ran");
    Ok(())
}

fn run_scene(config: &Config, spec: SceneSpec) -> Result<SceneResult, String> {
    let dir = config.work.join(spec.name);
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let scene_path = scene_file(config, &spec)?;
    eprintln!("{}: {}", spec.name, scene_path.display());
    // Ours: its reference, then its sweep's renders.
    let sweep = &spec.ours;
    let (reference, reference_wall, _) = render_ours(
        config,
        &scene_path,
        &dir.join("ours-reference.exr"),
        spec.knob,
        sweep.reference_budget(),
        sweep.reference_scale,
        spec.ours_args,
    )?;
    let mut render_ours_at = |budget: Budget, k: usize| {
        render_ours(
            config,
            &scene_path,
            &dir.join(format!("ours-{k}.exr")),
            spec.knob,
            budget,
            1,
            spec.ours_args,
        )
    };
    let mut ours_series =
        Series { budgets: &sweep.budgets, reference: &reference, render: &mut render_ours_at };
    let Some(exe) = &config.povray else {
        let points = measure_side_by_side(config, spec.knob, &mut [&mut ours_series])?.remove(0);
        let ours = Curve { renderer: Renderer::Ours, points, reference_wall };
        return Ok(SceneResult { spec, ours, povray: None, povray_single: None });
    };
    let text = std::fs::read_to_string(&scene_path)
        .map_err(|e| format!("cannot read {}: {e}", scene_path.display()))?;
    let scene = scenetool::syntax::parse_str(&text)
        .scene
        .ok_or_else(|| format!("{} does not parse", scene_path.display()))?;
    let scene_dir = scene_path.parent().unwrap_or(Path::new("."));
    let job = PovJob { scene: &scene, exe, scene_dir, dir: &dir };
    let Some(pov_sweep) = &spec.povray else {
        // POV-Ray cannot sample the effect: its single render, alternating
        // with ours all the same.
        let single = [Budget { n: 1, threshold: 0.0 }];
        let mut render_single =
            |budget: Budget, _: usize| run_povray(config, &job, spec.knob, budget, 1, "single");
        let mut single_series =
            Series { budgets: &single, reference: &reference, render: &mut render_single };
        let mut measured =
            measure_side_by_side(config, spec.knob, &mut [&mut ours_series, &mut single_series])?;
        let single = measured.pop().and_then(|points| points.first().map(|p| (p.wall, p.trace)));
        let ours = Curve { renderer: Renderer::Ours, points: measured.remove(0), reference_wall };
        return Ok(SceneResult { spec, ours, povray: None, povray_single: single });
    };
    let (pov_reference, pov_reference_wall, _) = run_povray(
        config,
        &job,
        spec.knob,
        pov_sweep.reference_budget(),
        pov_sweep.reference_scale,
        "povray-reference",
    )?;
    let mut render_pov_at =
        |budget: Budget, k: usize| run_povray(config, &job, spec.knob, budget, 1, &format!("povray-{k}"));
    let mut pov_series =
        Series { budgets: &pov_sweep.budgets, reference: &pov_reference, render: &mut render_pov_at };
    let mut measured = measure_side_by_side(config, spec.knob, &mut [&mut ours_series, &mut pov_series])?;
    let povray = Curve {
        renderer: Renderer::PovRay,
        points: measured.pop().unwrap_or_default(),
        reference_wall: pov_reference_wall,
    };
    let ours = Curve { renderer: Renderer::Ours, points: measured.remove(0), reference_wall };
    Ok(SceneResult { spec, ours, povray: Some(povray), povray_single: None })
}

/// The scene file: committed ones as they are, generated ones written into
/// the work folder once (their generation is not measured).
fn scene_file(config: &Config, spec: &SceneSpec) -> Result<PathBuf, String> {
    match spec.source {
        Source::File(relative) => Ok(config.root.join(relative)),
        Source::Spheres10k => {
            let path = config.work.join("spheres-10k.scene");
            if !path.is_file() {
                let text = scenetool::export::scene::write_string(&spheres::spheres_scene(
                    scenetool::scene::Effects { octree: true, octree_max_per_leaf: 8, ..Default::default() },
                ));
                scenetool::util::write_atomic(&path, text.as_bytes())
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            }
            Ok(path)
        }
        Source::Torus1m => {
            let path = config.work.join("torus-1m.scene");
            if path.is_file() {
                return Ok(path);
            }
            let mesh_dir = config.work.join("mesh");
            let generator = config.root.join("../shared/bench/embree/gen_mesh.py");
            run_checked(Command::new("python3").arg(&generator).args(["1000", "500", "1m"]).arg(&mesh_dir))?;
            run_checked(
                Command::new(&config.scenetool)
                    .arg("convert")
                    .arg(mesh_dir.join("mesh_1m.obj"))
                    .arg("-o")
                    .arg(&path)
                    .arg("--force"),
            )?;
            Ok(path)
        }
    }
}

fn run_checked(command: &mut Command) -> Result<std::process::Output, String> {
    let output = command.output().map_err(|e| format!("cannot run {command:?}: {e}"))?;
    checked(command, output)
}

/// `output`, or an error with its status and the end of its output.
fn checked(command: &Command, output: std::process::Output) -> Result<std::process::Output, String> {
    if !output.status.success() {
        return Err(format!(
            "{command:?} failed ({}):\n{}{}",
            output.status,
            String::from_utf8_lossy(&output.stdout),
            tail(&String::from_utf8_lossy(&output.stderr), 15)
        ));
    }
    Ok(output)
}

fn tail(text: &str, lines: usize) -> String {
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) }
}

// ---------------------------------------------------------------- ours

fn ours_args(knob: Knob, budget: Budget) -> Vec<String> {
    let Budget { n, threshold } = budget;
    let mut args = Vec::new();
    match knob {
        // Threshold 0 refines every pixel whose corners differ at all, as
        // POV-Ray's `+A0.0` does.
        Knob::Antialias => args.extend([
            "--aa-samples".into(),
            n.to_string(),
            "--aa-threshold".into(),
            threshold.to_string(),
        ]),
        Knob::Lens => {
            args.extend(["--aa-samples".into(), "1".into(), "--lens-samples".into(), n.to_string()])
        }
        Knob::Shadow => {
            args.extend(["--aa-samples".into(), "1".into(), "--shadow-samples".into(), n.to_string()])
        }
        Knob::Gloss => {
            args.extend(["--aa-samples".into(), "1".into(), "--gloss-samples".into(), n.to_string()])
        }
    }
    args
}

fn samples_per_pixel(knob: Knob, n: u32) -> u32 {
    match knob {
        Knob::Antialias => n * n,
        Knob::Shadow => {
            let side = (n as f64).sqrt().ceil() as u32;
            side * side
        }
        Knob::Lens | Knob::Gloss => n,
    }
}

/// One render by `scenetool render`: the image, wall and trace seconds.
fn render_ours(
    config: &Config,
    scene: &Path,
    out: &Path,
    knob: Knob,
    budget: Budget,
    scale: u32,
    extra: &[&str],
) -> Result<(RgbImage, f64, f64), String> {
    let mut command = Command::new(&config.scenetool);
    command
        .arg("render")
        .arg(scene)
        .arg("-o")
        .arg(out)
        .args([
            "--width",
            &(config.width * scale).to_string(),
            "--height",
            &(config.height * scale).to_string(),
        ])
        .args(["--threads", &config.threads.to_string(), "--quiet", "--stats"])
        .args(ours_args(knob, budget))
        .args(extra);
    let start = Instant::now();
    let output = run_checked(&mut command)?;
    let wall = start.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let trace = ours_trace_seconds(&stdout).ok_or_else(|| format!("no trace time in:\n{stdout}"))?;
    Ok((read_image(out, scale)?, wall, trace))
}

/// The trace time of `--stats`' `time: parse .. ms, build .. ms, trace X ms, ...` line.
fn ours_trace_seconds(stats: &str) -> Option<f64> {
    let line = stats.lines().find(|l| l.starts_with("time:"))?;
    let field = line.split(", ").find_map(|f| f.trim_start_matches("time: ").strip_prefix("trace "))?;
    Some(field.strip_suffix(" ms")?.parse::<f64>().ok()? / 1e3)
}

/// A point whose first trace takes less than this is run
/// [`SHORT_TRACE_REPEATS`] times `config.repeats`: traces of a few
/// milliseconds on two threads moved by 20-40% between runs of one binary
/// (other virtual machines on the host), more than a median of 5 holds
/// still. The same rule for both renderers.
const SHORT_TRACE_SECONDS: f64 = 0.02;
const SHORT_TRACE_REPEATS: usize = 3;

/// One renderer's sweep: its budgets, its reference, and `render(budget,
/// index)` (the image, wall and trace seconds).
struct Series<'a> {
    budgets: &'a [Budget],
    reference: &'a RgbImage,
    render: &'a mut dyn FnMut(Budget, usize) -> Result<(RgbImage, f64, f64), String>,
}

/// Renders every budget of every series `config.repeats` times (three
/// times as often when its first trace is short, [`SHORT_TRACE_SECONDS`]):
/// median times, and the error of the first image against the series'
/// reference. The renders go in rounds, each series' budgets once per
/// round, one series after the other: so both renderers' repeats spread
/// over the same minutes, and a drift of the machine's speed (other virtual
/// machines on the host) moves both curves alike, where one renderer's runs
/// all before the other's could put a whole curve in a slow minute.
fn measure_side_by_side(
    config: &Config,
    knob: Knob,
    series: &mut [&mut Series],
) -> Result<Vec<Vec<Measured>>, String> {
    let mut runs: Vec<Vec<Vec<(RgbImage, f64, f64)>>> =
        series.iter().map(|s| s.budgets.iter().map(|_| Vec::new()).collect()).collect();
    let wanted = |first: &(RgbImage, f64, f64)| {
        if first.2 < SHORT_TRACE_SECONDS { config.repeats * SHORT_TRACE_REPEATS } else { config.repeats }
    };
    loop {
        let mut rendered = false;
        for (s, runs) in series.iter_mut().zip(&mut runs) {
            for (k, (&budget, runs)) in s.budgets.iter().zip(runs.iter_mut()).enumerate() {
                if runs.first().is_none_or(|first| runs.len() < wanted(first)) {
                    runs.push((s.render)(budget, k)?);
                    rendered = true;
                }
            }
        }
        if !rendered {
            break;
        }
    }
    series
        .iter()
        .zip(runs)
        .map(|(s, runs)| {
            s.budgets
                .iter()
                .zip(runs)
                .map(|(&budget, runs)| {
                    let (rmse, p99) = errors(&runs[0].0, s.reference)?;
                    Ok(Measured {
                        budget,
                        samples: samples_per_pixel(knob, budget.n),
                        wall: median(runs.iter().map(|r| r.1).collect()),
                        trace: median(runs.iter().map(|r| r.2).collect()),
                        rmse,
                        p99,
                    })
                })
                .collect()
        })
        .collect()
}

// ---------------------------------------------------------------- POV-Ray

struct PovJob<'a> {
    scene: &'a Scene,
    exe: &'a Path,
    scene_dir: &'a Path,
    dir: &'a Path,
}

/// The scene with the knob's sample count, as the exporter reads it.
fn with_samples(scene: &Scene, knob: Knob, n: u32) -> Scene {
    let mut scene = scene.clone();
    let samples = &mut scene.effects.samples;
    match knob {
        Knob::Antialias => {
            scene.effects.antialias = n > 1;
            samples.antialias = Some(n);
        }
        Knob::Lens => samples.lens = Some(n),
        Knob::Shadow => samples.shadow = Some(n),
        Knob::Gloss => {}
    }
    if knob != Knob::Antialias {
        scene.effects.antialias = false;
    }
    scene
}

/// Exports the scene with `n` samples and runs POV-Ray on it: the image,
/// wall and trace seconds.
fn run_povray(
    config: &Config,
    job: &PovJob,
    knob: Knob,
    budget: Budget,
    scale: u32,
    stem: &str,
) -> Result<(RgbImage, f64, f64), String> {
    let scene = with_samples(job.scene, knob, budget.n);
    let (sdl, _warnings) = pov::write_string(&scene, &PovOptions::default()).map_err(|e| e.to_string())?;
    let input = job.dir.join(format!("{stem}.pov"));
    let output = job.dir.join(format!("{stem}.exr"));
    std::fs::write(&input, sdl).map_err(|e| format!("cannot write {}: {e}", input.display()))?;
    let scene_dir = job.scene_dir.canonicalize().map_err(|e| e.to_string())?;
    let mut command = Command::new(job.exe);
    command
        .arg(format!("+I{}", input.display()))
        .arg(format!("+O{}", output.display()))
        .args(pov::command_line(&scene, config.width * scale, config.height * scale, true))
        // After the exporter's options, which these override: OpenEXR
        // (linear float) output, statistics on (they hold the trace time),
        // the same thread count as ours.
        .args(["+FE", "+GS", &format!("+WT{}", config.threads)])
        .args((knob == Knob::Antialias && budget.n > 1).then(|| format!("+A{:.4}", budget.threshold)))
        .arg(format!("+L{}", scene_dir.display()))
        .current_dir(job.dir);
    let (result, wall) = scenetool::crosscheck::povray::run(&mut command)
        .map_err(|e| format!("cannot run {command:?}: {e}"))?;
    let result = checked(&command, result)?;
    let wall = wall.as_secs_f64();
    let stderr = String::from_utf8_lossy(&result.stderr);
    let trace = povray_trace_seconds(&stderr)
        .ok_or_else(|| format!("no trace time in POV-Ray's output:\n{}", tail(&stderr, 30)))?;
    Ok((read_image(&output, scale)?, wall, trace))
}

/// POV-Ray's `Trace Time:   0 hours  0 minutes  1 seconds (1.234 seconds)`.
fn povray_trace_seconds(stats: &str) -> Option<f64> {
    let line = stats.lines().find(|l| l.trim_start().starts_with("Trace Time:"))?;
    let inner = line.rsplit_once('(')?.1.strip_suffix(" seconds)")?;
    inner.trim().parse().ok()
}

// ---------------------------------------------------------------- errors

/// An OpenEXR file as linear RGB, box-filtered down by `scale`.
fn read_image(path: &Path, scale: u32) -> Result<RgbImage, String> {
    let image = image::open(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    Ok(downsample(&RgbImage::from_dynamic(&image), scale))
}

/// The mean of each `scale x scale` block: the pixel's box filter.
fn downsample(image: &RgbImage, scale: u32) -> RgbImage {
    if scale == 1 {
        return image.clone();
    }
    let (w, h) = (image.width / scale, image.height / scale);
    let mut pixels = vec![[0.0f32; 3]; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let mut sum = [0.0f64; 3];
            for dy in 0..scale {
                for dx in 0..scale {
                    let p = image.pixels[((y * scale + dy) * image.width + x * scale + dx) as usize];
                    for c in 0..3 {
                        sum[c] += p[c] as f64;
                    }
                }
            }
            pixels[(y * w + x) as usize] = sum.map(|s| (s / (scale * scale) as f64) as f32);
        }
    }
    RgbImage::new(w, h, pixels)
}

/// RMSE over pixels and channels (the crosscheck metric: values clamped to
/// [0, 1] as displayed), and the 99th percentile of the per-pixel error,
/// a pixel's error being the RMS of its three channel differences.
fn errors(image: &RgbImage, reference: &RgbImage) -> Result<(f64, f64), String> {
    let rmse = metrics::compare(image, reference).map_err(|e| e.to_string())?.rmse;
    let mut per_pixel: Vec<f64> = image
        .pixels
        .iter()
        .zip(&reference.pixels)
        .map(|(a, b)| {
            let sum: f64 =
                (0..3).map(|c| (a[c].clamp(0.0, 1.0) as f64 - b[c].clamp(0.0, 1.0) as f64).powi(2)).sum();
            (sum / 3.0).sqrt()
        })
        .collect();
    per_pixel.sort_by(f64::total_cmp);
    let index = ((0.99 * per_pixel.len() as f64).ceil() as usize).clamp(1, per_pixel.len().max(1)) - 1;
    Ok((rmse, per_pixel.get(index).copied().unwrap_or(0.0)))
}

// ---------------------------------------------------------------- comparison

/// The (time, error) points no other point beats on both: sorted by time,
/// each with a lower error than every faster one.
fn pareto_front(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut sorted: Vec<(f64, f64)> = points.iter().copied().filter(|p| p.0 > 0.0 && p.1 > 0.0).collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for p in sorted {
        if front.last().is_none_or(|last| p.1 < last.1) {
            front.push(p);
        }
    }
    front
}

/// The Pareto front's lower convex hull in log-log: the points that no
/// log-log interpolation between two other points beats. Interpolating on
/// the front itself would let a measured point raise the curve (a setting
/// barely more accurate than a much cheaper one bends the line between its
/// neighbours upwards); on the hull another point can only lower it.
fn convex_front(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for p in pareto_front(points) {
        while let [.., a, b] = hull[..] {
            // Drop b when it lies on or above the segment a-p (log-log).
            let (ax, ay, bx, by, px, py) = (a.0.ln(), a.1.ln(), b.0.ln(), b.1.ln(), p.0.ln(), p.1.ln());
            if (bx - ax) * (py - ay) - (by - ay) * (px - ax) <= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(p);
    }
    hull
}

/// The least time at which a curve reaches `error` or less: the curve's
/// front ([`convex_front`]), interpolated linearly in log-log. `None` below
/// the lowest error it reached.
fn time_to_reach(points: &[(f64, f64)], error: f64) -> Option<f64> {
    let front = convex_front(points);
    let first = front.first()?;
    if error >= first.1 {
        return Some(first.0);
    }
    front.windows(2).find(|w| w[0].1 > error && error >= w[1].1).map(|w| {
        let f = (error.ln() - w[0].1.ln()) / (w[1].1.ln() - w[0].1.ln());
        (w[0].0.ln() + f * (w[1].0.ln() - w[0].0.ln())).exp()
    })
}

/// Ours against POV-Ray at the error levels both reach: the ratio of times
/// at 25 log-spaced levels from the lowest common error up to the highest
/// error either curve starts at.
#[derive(Clone, Copy, Debug)]
struct Comparison {
    lowest_common: f64,
    worst_ratio: f64,
    ratio_at_lowest: f64,
}

fn compare_curves(ours: &[(f64, f64)], povray: &[(f64, f64)]) -> Option<Comparison> {
    let min = |c: &[(f64, f64)]| c.iter().map(|p| p.1).filter(|&e| e > 0.0).fold(f64::INFINITY, f64::min);
    let max = |c: &[(f64, f64)]| c.iter().map(|p| p.1).fold(0.0, f64::max);
    let lo = min(ours).max(min(povray));
    let hi = max(ours).max(max(povray));
    if !lo.is_finite() || hi <= 0.0 {
        return None;
    }
    let levels = 25;
    let mut worst = 0.0f64;
    let mut at_lowest = f64::NAN;
    for k in 0..levels {
        // Clamped: exp(ln(lo)) can land a rounding step below lo, which
        // one of the curves never reaches.
        let e = (lo.ln() + (hi.ln() - lo.ln()) * k as f64 / (levels - 1) as f64).exp().clamp(lo, hi.max(lo));
        let ratio = time_to_reach(ours, e)? / time_to_reach(povray, e)?;
        worst = worst.max(ratio);
        if k == 0 {
            at_lowest = ratio;
        }
    }
    Some(Comparison { lowest_common: lo, worst_ratio: worst, ratio_at_lowest: at_lowest })
}

fn curve_points(curve: &Curve, trace: bool) -> Vec<(f64, f64)> {
    curve.points.iter().map(|p| (if trace { p.trace } else { p.wall }, p.rmse)).collect()
}

// ---------------------------------------------------------------- output

fn print_scene(result: &SceneResult) {
    for curve in std::iter::once(&result.ours).chain(&result.povray) {
        for p in &curve.points {
            println!(
                "{:<15} {:<9} {:>4} spp  t {:<5} wall {:>8.3} s  trace {:>8.3} s  RMSE {:.5}  p99 {:.5}",
                result.spec.name,
                curve.renderer.name(),
                p.samples,
                p.budget.threshold,
                p.wall,
                p.trace,
                p.rmse,
                p.p99
            );
        }
    }
    if let Some((wall, trace)) = result.povray_single {
        println!(
            "{:<15} POV-Ray   one render (no glossy): wall {wall:.3} s, trace {trace:.3} s",
            result.spec.name
        );
    }
}

fn write_csv(path: &Path, results: &[SceneResult]) -> Result<(), String> {
    let mut text =
        String::from("scene,renderer,knob,budget,threshold,samples_per_pixel,wall_s,trace_s,rmse,p99\n");
    for result in results {
        for curve in std::iter::once(&result.ours).chain(&result.povray) {
            for p in &curve.points {
                let _ = writeln!(
                    text,
                    "{},{},{},{},{},{},{:.4},{:.4},{:.6},{:.6}",
                    result.spec.name,
                    curve.renderer.name(),
                    result.spec.knob.name(),
                    p.budget.n,
                    p.budget.threshold,
                    p.samples,
                    p.wall,
                    p.trace,
                    p.rmse,
                    p.p99
                );
            }
        }
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

struct Report {
    date: String,
    cpu: String,
    threads: usize,
    load_before: String,
    load_after: String,
    minutes: f64,
    povray_version: String,
    width: u32,
    height: u32,
    repeats: usize,
}

fn section_text(report: &Report, results: &[SceneResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{SECTION_BEGIN}\n");
    let _ = writeln!(
        s,
        "Run on {}: {}, {} cores, both renderers on {} threads; load average {} at the start and {} at the end \
         (`/proc/loadavg`: 1, 5, 15 minutes); {} x {} pixels; the median of {} runs per point ({} where the first trace took under {} ms, on both renderers; the two renderers' runs alternate, a round of each one's budgets after the other's, so both spread over the same minutes); {:.1} minutes in all. \
         POV-Ray: {}.\n",
        report.date,
        report.cpu,
        report.threads,
        report.threads,
        report.load_before,
        report.load_after,
        report.width,
        report.height,
        report.repeats,
        report.repeats * SHORT_TRACE_REPEATS,
        SHORT_TRACE_SECONDS * 1e3,
        report.minutes,
        report.povray_version
    );
    let _ = writeln!(s, "{SETTINGS}");
    let _ = writeln!(s, "![RMSE against time, log-log, one panel per scene](error-vs-time.png)\n");
    let _ = writeln!(
        s,
        "Ours against POV-Ray at the error levels both reach (25 log-spaced RMSE levels from the lowest error \
         both curves reach up to the highest either starts at; each curve's time interpolated log-log on its \
         Pareto front). Goal: ratio <= 0.33.\n"
    );
    let _ = writeln!(
        s,
        "| scene | budget | lowest common RMSE | wall ratio, worst | wall ratio at lowest | trace ratio, worst | trace ratio at lowest | goal (wall / trace) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for r in results {
        let knob = r.spec.knob.name();
        match &r.povray {
            Some(pov) => {
                let wall = compare_curves(&curve_points(&r.ours, false), &curve_points(pov, false));
                let trace = compare_curves(&curve_points(&r.ours, true), &curve_points(pov, true));
                match (wall, trace) {
                    (Some(w), Some(t)) => {
                        let verdict =
                            |c: &Comparison| if c.worst_ratio <= GOAL_RATIO { "met" } else { "missed" };
                        let _ = writeln!(
                            s,
                            "| {} | {knob} | {:.4} | {:.3} | {:.3} | {:.3} | {:.3} | {} / {} |",
                            r.spec.name,
                            w.lowest_common,
                            w.worst_ratio,
                            w.ratio_at_lowest,
                            t.worst_ratio,
                            t.ratio_at_lowest,
                            verdict(&w),
                            verdict(&t)
                        );
                    }
                    _ => {
                        let _ = writeln!(s, "| {} | {knob} | no common error level | | | | | |", r.spec.name);
                    }
                }
            }
            None => {
                let pov = r
                    .povray_single
                    .map(|(wall, trace)| {
                        format!("POV-Ray cannot blur reflections: its sharp export, once, took {wall:.3} s wall, {trace:.3} s trace")
                    })
                    .unwrap_or_else(|| "POV-Ray not run".into());
                let _ = writeln!(s, "| {} | {knob} | {pov} | | | | | not comparable |", r.spec.name);
            }
        }
    }
    let _ = writeln!(
        s,
        "\nEvery point (RMSE and p99: the 99th percentile of the per-pixel RMS error, both in linear [0, 1] units against the renderer's own reference):\n"
    );
    let _ = writeln!(s, "| scene | renderer | budget | samples/pixel | wall (s) | trace (s) | RMSE | p99 |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for r in results {
        for curve in std::iter::once(&r.ours).chain(&r.povray) {
            for p in &curve.points {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} {} | {} | {:.3} | {:.3} | {:.5} | {:.5} |",
                    r.spec.name,
                    curve.renderer.name(),
                    r.spec.knob.name(),
                    p.budget,
                    p.samples,
                    p.wall,
                    p.trace,
                    p.rmse,
                    p.p99
                );
            }
        }
    }
    let _ = writeln!(s, "\nReferences (wall time, one run):\n");
    let _ = writeln!(s, "| scene | renderer | reference | wall (s) |");
    let _ = writeln!(s, "|---|---|---|---|");
    for r in results {
        let sweeps = [(&r.ours, &r.spec.ours)].into_iter().chain(r.povray.iter().zip(r.spec.povray.iter()));
        for (curve, sweep) in sweeps {
            let scale = if sweep.reference_scale > 1 {
                format!(", at {0} x {0} the pixels, box-filtered down", sweep.reference_scale)
            } else {
                String::new()
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} {}{} | {:.2} |",
                r.spec.name,
                curve.renderer.name(),
                r.spec.knob.name(),
                sweep.reference,
                scale,
                curve.reference_wall
            );
        }
    }
    let _ = writeln!(s, "\n{SECTION_END}");
    s
}

/// Replaces the text between the markers (or appends the section, with its
/// heading, at the end of the file the first time).
fn update_performance_md(path: &Path, section: &str) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let new = match (text.find(SECTION_BEGIN), text.find(SECTION_END)) {
        (Some(begin), Some(end)) if end > begin => {
            format!("{}{}{}", &text[..begin], section.trim_end(), &text[end + SECTION_END.len()..])
        }
        _ => format!("{}\n\n{SECTION_HEADING}\n\n{section}", text.trim_end()),
    };
    scenetool::util::write_atomic(path, new.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

// ---------------------------------------------------------------- plot

fn plot(path: &Path, results: &[SceneResult]) -> Result<(), String> {
    let Some(font) = FONT_PATHS.iter().find_map(|p| std::fs::read(p).ok()) else {
        println!(
            "no DejaVu font found ({FONT_PATHS:?}; Debian: apt-get install fonts-dejavu-core): plot not written"
        );
        return Ok(());
    };
    // ab_glyph keeps the font for the life of the process.
    let font: &'static [u8] = Box::leak(font.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, font).map_err(|_| "unreadable font")?;
    let (w, h) = (1500u32, 1200u32);
    let mut buffer = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (title, body) = root.split_vertically(40);
        title
            .titled(
                "RMSE against time (log-log): scenetool (blue) and POV-Ray 3.7 (red); solid: wall time, dashed: trace time",
                ("sans-serif", 22),
            )
            .map_err(|e| e.to_string())?;
        let panels = body.split_evenly((3, 3));
        for (panel, result) in panels.iter().zip(results) {
            plot_panel(panel, result).map_err(|e| e.to_string())?;
        }
        if let Some(legend) = panels.get(results.len()) {
            draw_legend(legend).map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    let image = image::RgbImage::from_raw(w, h, buffer).ok_or("plot buffer size")?;
    let mut png = std::io::Cursor::new(Vec::new());
    image.write_to(&mut png, image::ImageFormat::Png).map_err(|e| e.to_string())?;
    scenetool::util::write_atomic(path, png.get_ref())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The key, in the panel left over after the scenes.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let style = ("sans-serif", 15).into_font();
    let rows: [(RGBColor, bool, &str); 4] = [
        (BLUE, true, "scenetool, wall time (process start to exit)"),
        (BLUE, false, "scenetool, trace time (--stats)"),
        (RED, true, "POV-Ray 3.7, wall time (process start to exit)"),
        (RED, false, "POV-Ray 3.7, trace time (its statistics)"),
    ];
    for (i, (color, wall, label)) in rows.iter().enumerate() {
        let y = 40 + 30 * i as i32;
        let line = if *wall { color.stroke_width(2) } else { color.mix(0.6).stroke_width(1) };
        area.draw(&PathElement::new(vec![(20, y), (70, y)], line))?;
        area.draw(&Text::new(*label, (80, y - 8), style.clone()))?;
    }
    let notes = [
        "Points: growing sample budgets (table in docs/performance.md).",
        "Error: RMSE against the renderer's own converged render.",
        "160 x 120 pixels, both renderers on all cores.",
    ];
    for (i, note) in notes.iter().enumerate() {
        area.draw(&Text::new(*note, (20, 180 + 24 * i as i32), ("sans-serif", 14).into_font()))?;
    }
    Ok(())
}

fn plot_panel<DB: DrawingBackend>(
    panel: &DrawingArea<DB, plotters::coord::Shift>,
    result: &SceneResult,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let curves: Vec<&Curve> = std::iter::once(&result.ours).chain(&result.povray).collect();
    let all = || curves.iter().flat_map(|c| c.points.iter());
    let t_min = all().map(|p| p.trace.min(p.wall)).fold(f64::INFINITY, f64::min).max(1e-4);
    let t_max = all().map(|p| p.wall).fold(0.0, f64::max).max(result.povray_single.map_or(0.0, |s| s.0));
    let e_min = all().map(|p| p.rmse).filter(|&e| e > 0.0).fold(f64::INFINITY, f64::min);
    let e_max = all().map(|p| p.rmse).fold(0.0, f64::max);
    let mut chart = ChartBuilder::on(panel)
        .caption(format!("{} ({})", result.spec.name, result.spec.knob.name()), ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(56)
        .build_cartesian_2d((t_min / 1.5..t_max * 1.5).log_scale(), (e_min / 1.5..e_max * 1.5).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("seconds")
        .y_desc("RMSE")
        .x_label_formatter(&|v| format!("{v:.2}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 13))
        .light_line_style(BLACK.mix(0.04))
        .draw()?;
    for curve in curves {
        let color = match curve.renderer {
            Renderer::Ours => BLUE,
            Renderer::PovRay => RED,
        };
        let wall: Vec<(f64, f64)> = curve.points.iter().map(|p| (p.wall, p.rmse)).collect();
        let trace: Vec<(f64, f64)> = curve.points.iter().map(|p| (p.trace.max(t_min), p.rmse)).collect();
        // Lines follow each curve's convex front (the points the
        // comparison interpolates); the dots are every setting measured.
        chart.draw_series(LineSeries::new(convex_front(&wall), color.stroke_width(2)))?;
        chart.draw_series(wall.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
        chart.draw_series(DashedLineSeries::new(
            convex_front(&trace),
            6,
            4,
            color.mix(0.6).stroke_width(1),
        ))?;
        chart.draw_series(trace.iter().map(|&p| Circle::new(p, 3, color.mix(0.6).stroke_width(1))))?;
    }
    if let Some((wall, _)) = result.povray_single {
        let y = e_max;
        chart.draw_series(std::iter::once(Cross::new((wall, y), 6, RED.stroke_width(2))))?;
        chart.draw_series(std::iter::once(Text::new(
            "POV-Ray: no glossy (x: its one render's wall time)",
            (t_min, y * 1.3),
            ("sans-serif", 12),
        )))?;
    }
    Ok(())
}

// ---------------------------------------------------------------- machine

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn cpu_model() -> String {
    let lscpu = command_line_output("lscpu", &[]);
    lscpu
        .lines()
        .find_map(|l| l.strip_prefix("Model name:"))
        .map(|m| m.trim().to_string())
        .unwrap_or_else(|| "unknown CPU".into())
}

fn povray_version(exe: Option<&Path>) -> String {
    let Some(exe) = exe else { return "not installed".into() };
    let output = Command::new(exe).arg("--version").output();
    output
        .ok()
        .and_then(|o| {
            let text =
                format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
            text.lines().find(|l| l.starts_with("POV-Ray")).map(|l| l.trim().to_string())
        })
        .unwrap_or_else(|| "unknown version".into())
}

fn command_line_output(program: &str, args: &[&str]) -> String {
    Command::new(program)
        .args(args)
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}
