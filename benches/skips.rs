//! What each skip of the render plan saves, and what it changes: every
//! scene of `benches/scenes/skips/` (one per skip, where it applies) is
//! rendered with the skips and with `no_skip` (`render --no-skip`),
//! alternating the order from run to run, and the table gives the median
//! times, their ratio and the image difference (bit-identical or not, the
//! largest difference and the RMSE over all pixel channels, linear values).
//!
//! Run: `cargo bench --bench skips` (defaults: `-- --runs 15 --width 320
//! --threads 1`; the approximations' scenes skip at up to 320 pixels wide).
//! The figures and the command are recorded in `docs/performance.md`.
//!
//! Timing is of [`render`] as a whole (world build and trace), on one thread
//! by default, so that the other cores' load disturbs it least. Without
//! `--bench` (as `cargo test --all-targets` runs it) every scene is rendered
//! once at 16 pixels wide, to check that the harness works.

use scenetool::render::{Image, RenderSettings, render};
use std::path::Path;
use std::time::{Duration, Instant};

fn median<T: PartialOrd + Copy>(mut v: Vec<T>) -> T {
    v.sort_by(|a, b| a.partial_cmp(b).expect("no NaN"));
    v[v.len() / 2]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Largest difference and RMSE over every channel of every pixel.
fn difference(a: &Image, b: &Image) -> (f32, f64) {
    let mut largest = 0.0f32;
    let mut squares = 0.0f64;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let d = (p[c] - q[c]).abs();
            largest = largest.max(d);
            squares += (d as f64) * (d as f64);
        }
    }
    (largest, (squares / (3 * a.pixels.len()) as f64).sqrt())
}

fn bits(image: &Image) -> Vec<[u32; 3]> {
    image.pixels.iter().map(|p| p.map(f32::to_bits)).collect()
}

fn option(args: &[String], name: &str, default: u32) -> u32 {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse().unwrap_or_else(|_| panic!("{name} takes a number")))
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bench = args.iter().any(|a| a == "--bench");
    let runs = if bench { option(&args, "--runs", 15) } else { 1 };
    let width = if bench { option(&args, "--width", 320) } else { 16 };
    let threads = option(&args, "--threads", 1) as usize;

    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/scenes/skips");
    let mut scenes: Vec<_> = std::fs::read_dir(&folder)
        .expect("benches/scenes/skips")
        .map(|e| e.expect("folder entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "scene"))
        .collect();
    scenes.sort();

    println!("{width} px wide, {threads} thread(s), median of {runs} run(s) each, alternating\n");
    // "pair ratio": the median over runs of each run's --no-skip / skips
    // ratio, the two measured back to back (steadier on a loaded machine).
    println!("| scene | with skips | --no-skip | ratio | pair ratio | image | max diff | RMSE |");
    println!("|---|---:|---:|---:|---:|---|---:|---:|");
    for path in scenes {
        let text = std::fs::read_to_string(&path).expect("scene file");
        let parsed = scenetool::lint::check_source(&text);
        let scene = parsed.scene.unwrap_or_else(|| panic!("{}: lint errors", path.display()));
        let (mut settings, _) = RenderSettings::for_scene(&scene, Some(width), None).expect("settings");
        settings.threads = Some(threads);
        settings.base_dir = folder.clone();
        let unskipped = RenderSettings { no_skip: true, ..settings.clone() };

        let (mut with, mut without) = (Vec::new(), Vec::new());
        let mut images = (None, None);
        for run in 0..runs {
            let order = if run % 2 == 0 { [&settings, &unskipped] } else { [&unskipped, &settings] };
            for s in order {
                let start = Instant::now();
                let r = render(&scene, s, &|_| {}).expect("render");
                let elapsed = start.elapsed();
                if s.no_skip {
                    without.push(elapsed);
                    images.1 = Some(r.image);
                } else {
                    with.push(elapsed);
                    images.0 = Some(r.image);
                }
            }
        }
        let (a, b) = (images.0.expect("a render"), images.1.expect("a render"));
        let (largest, rmse) = difference(&a, &b);
        let pair_ratio = median(with.iter().zip(&without).map(|(a, b)| ms(*b) / ms(*a)).collect());
        let (with, without) = (median(with), median(without));
        println!(
            "| {} | {:.1} ms | {:.1} ms | {:.2} | {pair_ratio:.2} | {} | {largest:.2e} | {rmse:.2e} |",
            path.file_name().expect("file name").to_string_lossy(),
            ms(with),
            ms(without),
            ms(without) / ms(with),
            if bits(&a) == bits(&b) { "bit-identical" } else { "differs" },
        );
    }
}
