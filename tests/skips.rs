//! Every skip of the render plan, on the scene of `benches/scenes/skips/`
//! where it applies: the plan marks it skipped, `no_skip` (`render
//! --no-skip`) really does the work (it shows in the ray counts or the plan),
//! and the two images are
//! - bit-identical for the exact skips;
//! - within the documented bound for the two approximations (depth of field
//!   with a circle of confusion under 0.1 px, blurred reflection or
//!   refraction with a lobe narrower than a pixel): the skipped image differs
//!   from the sampled one only where it has contrast within a few pixels, and
//!   there by at most that contrast (`docs/renderer.md`, the render plan).
//!
//! The bound checks are shown to fail on a scene whose blur is real, so they
//! would catch a plan that skipped too much.

use scenetool::Scene;
use scenetool::render::{Image, RenderSettings, Rendered, render};
use std::path::{Path, PathBuf};

fn scene_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/scenes/skips").join(format!("{name}.scene"))
}

fn load(name: &str) -> Scene {
    let text = std::fs::read_to_string(scene_path(name)).unwrap();
    let parsed = scenetool::lint::check_source(&text);
    assert!(!parsed.diagnostics.has_errors(), "{name}: lint errors");
    parsed.scene.unwrap()
}

fn go(scene: &Scene, width: u32, no_skip: bool) -> Rendered {
    let (mut settings, _) = RenderSettings::for_scene(scene, Some(width), None).unwrap();
    settings.no_skip = no_skip;
    let r = render(scene, &settings, &|_| {}).unwrap();
    assert_eq!(r.stats.nonfinite_samples, 0);
    r
}

fn item<'r>(r: &'r Rendered, what: &str) -> &'r scenetool::render::plan::PlanItem {
    r.plan.items.iter().find(|i| i.what == what).unwrap_or_else(|| panic!("no plan item {what}"))
}

/// Renders with and without the skips; asserts bit-identical images.
fn exact(scene: &Scene, width: u32) -> (Rendered, Rendered) {
    let (skipping, unskipped) = (go(scene, width, false), go(scene, width, true));
    let bits = |p: &[f32; 3]| p.map(f32::to_bits);
    let differing =
        skipping.image.pixels.iter().zip(&unskipped.image.pixels).filter(|(a, b)| bits(a) != bits(b)).count();
    assert_eq!(differing, 0, "{differing} pixel(s) differ with --no-skip");
    (skipping, unskipped)
}

/// The approximations' bound: in every channel of every pixel, the sampled
/// image differs from the skipped one by at most the skipped image's
/// contrast (max - min) over the `(2r + 1)²` pixels around it, plus one
/// 8-bit step. Returns the largest difference, or the first violation.
fn within_local_contrast(skipped: &Image, sampled: &Image, r: i64) -> Result<f32, String> {
    let (w, h) = (skipped.width as i64, skipped.height as i64);
    let mut largest = 0.0f32;
    for y in 0..h {
        for x in 0..w {
            let (a, b) = (skipped.get(x as u32, y as u32), sampled.get(x as u32, y as u32));
            for c in 0..3 {
                let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
                for v in (y - r).max(0)..=(y + r).min(h - 1) {
                    for u in (x - r).max(0)..=(x + r).min(w - 1) {
                        let p = skipped.get(u as u32, v as u32)[c];
                        lo = lo.min(p);
                        hi = hi.max(p);
                    }
                }
                let d = (a[c] - b[c]).abs();
                largest = largest.max(d);
                if d > hi - lo + 1.0 / 255.0 {
                    return Err(format!(
                        "pixel ({x}, {y}) channel {c}: differs by {d}, local contrast {}",
                        hi - lo
                    ));
                }
            }
        }
    }
    Ok(largest)
}

// ---------------------------------------------------------------------------
// Exact skips

#[test]
fn reflection_rays_from_non_mirrors() {
    let scene = load("reflection");
    let (skipping, unskipped) = exact(&scene, 80);
    assert!(!item(&skipping, "reflection rays").runs);
    assert!(item(&skipping, "reflection rays").why.contains("skipped on the other 4"));
    assert!(item(&unskipped, "reflection rays").runs);
    assert_eq!(skipping.stats.rays.reflected, 0);
    assert!(unskipped.stats.rays.reflected > 1000, "{:?}", unskipped.stats.rays);
}

#[test]
fn reflection_rays_of_a_mirror_with_ks_0_at_threshold_0() {
    // At threshold 0, adaptive depth control no longer cuts a weight of 0:
    // only the skip keeps the ray from being traced.
    let mut scene = load("reflection");
    scene.effects.adaptive_threshold = 0.0;
    scene.effects.samples.max_depth = Some(3);
    for object in &mut scene.objects {
        object.material.reflective = true;
        object.material.ks = 0.0;
    }
    let (skipping, unskipped) = exact(&scene, 40);
    assert!(!item(&skipping, "reflection rays").runs);
    assert_eq!(skipping.stats.rays.reflected, 0);
    assert!(unskipped.stats.rays.reflected > 1000, "{:?}", unskipped.stats.rays);
}

#[test]
fn blurred_reflection_that_no_object_uses() {
    // --no-skip keeps the glossy fan on, and the reflection rays it traces
    // from the non-mirrors fan out (jittered) and are weighted by 0.
    let mut scene = load("reflection");
    scene.effects.blurred_reflection = true;
    scene.effects.blurred_reflection_jitter = true;
    let (skipping, unskipped) = exact(&scene, 48);
    assert!(item(&skipping, "blurred reflection").why.contains("skipped: no object uses it"));
    assert!(item(&unskipped, "blurred reflection").runs);
    let plain = go(&load("reflection"), 48, true);
    assert!(unskipped.stats.rays.reflected > 4 * plain.stats.rays.reflected, "the fan was not sampled");
}

#[test]
fn refraction_rays_through_opaque_surfaces() {
    let scene = load("refraction");
    let (skipping, unskipped) = exact(&scene, 80);
    assert!(!item(&skipping, "refraction rays").runs);
    assert!(item(&unskipped, "refraction rays").runs);
    assert_eq!(skipping.stats.rays.refracted, 0);
    assert!(unskipped.stats.rays.refracted > 100, "{:?}", unskipped.stats.rays);
}

#[test]
fn refraction_rays_of_glass_with_kt_0_at_threshold_0() {
    let mut scene = load("refraction");
    scene.effects.adaptive_threshold = 0.0;
    scene.effects.samples.max_depth = Some(3);
    for object in &mut scene.objects {
        object.material.transparent = true;
        object.material.kt = 0.0;
    }
    let (skipping, unskipped) = exact(&scene, 40);
    assert!(!item(&skipping, "refraction rays").runs);
    assert_eq!(skipping.stats.rays.refracted, 0);
    assert!(unskipped.stats.rays.refracted > 1000, "{:?}", unskipped.stats.rays);
}

#[test]
fn soft_shadows_for_lights_of_radius_0() {
    let scene = load("soft-shadows");
    let (skipping, unskipped) = exact(&scene, 80);
    assert!(!item(&skipping, "soft shadows").runs);
    assert!(item(&unskipped, "soft shadows").runs);
    // 16 rays where the skip casts one.
    assert_eq!(unskipped.stats.rays.shadow, 16 * skipping.stats.rays.shadow);
}

#[test]
fn soft_shadows_keep_the_random_stream_of_sized_lights() {
    // One sized, jittered light beside one of radius 0: --no-skip samples
    // the point light too, on a copy of the stream, so the sized light's
    // jittered samples (and so the image) do not change.
    let mut scene = load("soft-shadows");
    scene.effects.soft_shadows_jitter = true;
    scene.lights[0].radius = Some(0.5);
    let (skipping, unskipped) = exact(&scene, 80);
    assert!(item(&skipping, "soft shadows").why.contains("hard shadows for the 1 of radius 0"));
    assert!(unskipped.stats.rays.shadow > skipping.stats.rays.shadow);
}

#[test]
fn discarded_rays_keep_the_random_stream() {
    // Glass with highlights (ks 0.5, IsReflective 0), jittered soft shadows
    // and a jittered blurred refraction: the reflection ray --no-skip traces
    // and discards draws random numbers (soft shadows where it lands) before
    // the refraction's lobe draws its own; on a copy of the stream, so the
    // lobe's samples and the image stay the same.
    let mut scene = load("refraction");
    scene.effects.soft_shadows = true;
    scene.effects.soft_shadows_jitter = true;
    scene.effects.blurred_refraction = true;
    scene.effects.blurred_refraction_jitter = true;
    scene.lights[0].radius = Some(0.3);
    let glass = &mut scene.objects[1];
    glass.material.transparent = true;
    glass.material.ks = 0.5;
    glass.attributes.gloss = Some(50.0);
    let (skipping, unskipped) = exact(&scene, 48);
    assert!(item(&skipping, "blurred refraction").runs);
    assert_eq!(skipping.stats.rays.reflected, 0);
    assert!(unskipped.stats.rays.reflected > 100, "{:?}", unskipped.stats.rays);
}

#[test]
fn octree_for_fewer_objects_than_a_leaf_holds() {
    let scene = load("octree");
    let (skipping, unskipped) = exact(&scene, 80);
    assert!(!item(&skipping, "octree").runs);
    assert!(item(&skipping, "octree").why.contains("skipped"));
    assert!(item(&unskipped, "octree").runs);
    // One more object than a leaf holds: the octree is built.
    let mut bigger = scene.clone();
    bigger.effects.octree_max_per_leaf = 5;
    assert!(item(&go(&bigger, 8, false), "octree").runs);
}

#[test]
fn textures_only_where_mapped() {
    let scene = load("textures");
    let (skipping, unskipped) = exact(&scene, 80);
    assert!(item(&skipping, "textures").why.contains("1 of 4 primitive(s); skipped on the other 3"));
    assert!(item(&unskipped, "textures").why.contains("identity one evaluated on the other 3"));
}

#[test]
fn bump_maps_only_where_mapped() {
    let scene = load("bump");
    let (skipping, unskipped) = exact(&scene, 80);
    assert!(item(&skipping, "bump maps").why.contains("1 of 4 primitive(s); skipped on the other 3"));
    assert!(item(&unskipped, "bump maps").why.contains("identity one evaluated on the other 3"));
}

#[test]
fn no_shadow_rays_without_lights_is_structural() {
    let scene = load("no-lights");
    let (skipping, unskipped) = exact(&scene, 80);
    for r in [&skipping, &unskipped] {
        assert!(!item(r, "shadow rays").runs);
        assert_eq!(r.stats.rays.shadow, 0);
    }
}

// ---------------------------------------------------------------------------
// Approximations

/// The skip applies at `width`; `no_skip` samples it; the two images obey the
/// bound. Returns the largest difference.
fn approximation(scene: &Scene, what: &str, width: u32, r: i64) -> f32 {
    let (skipping, unskipped) = (go(scene, width, false), go(scene, width, true));
    assert!(!item(&skipping, what).runs, "{:?}", item(&skipping, what));
    assert!(item(&skipping, what).why.contains("approximation"));
    assert!(item(&unskipped, what).runs);
    assert_ne!(skipping.image, unskipped.image, "{what}: --no-skip sampled nothing");
    within_local_contrast(&skipping.image, &unskipped.image, r).unwrap_or_else(|e| panic!("{what}: {e}"))
}

#[test]
fn depth_of_field_under_a_tenth_of_a_pixel() {
    // Every lens ray lands within half the circle of confusion (0.023 px at
    // 160 wide) of the pinhole ray's point: the 3 x 3 neighbourhood bounds it.
    let scene = load("depth-of-field");
    let largest = approximation(&scene, "depth of field", 160, 1);
    assert!(largest > 0.0);
    // A real lens (circle of confusion of several pixels): the plan keeps
    // it, and the bound check rejects the pinhole image in its place.
    let mut wide = scene.clone();
    wide.effects.focal_length = 1.0;
    let blurred = go(&wide, 160, false);
    assert!(item(&blurred, "depth of field").runs);
    let mut pinhole = wide.clone();
    pinhole.effects.depth_of_field = false;
    assert!(within_local_contrast(&go(&pinhole, 160, false).image, &blurred.image, 1).is_err());
}

#[test]
fn blurred_reflection_narrower_than_a_pixel() {
    // The 16 regular samples reach sqrt(log2(32)) = 2.24 half-widths off
    // the axis: off this convex mirror, within ceil(2.24) = 3 px
    // (docs/renderer.md).
    let scene = load("blurred-reflection");
    approximation(&scene, "blurred reflection", 160, 3);
    // A lobe wide enough to blur beyond that radius: kept by the plan, and
    // the bound check rejects the sharp image in its place.
    let mut wide = scene.clone();
    wide.objects[1].attributes.gloss = Some(30.0);
    let blurred = go(&wide, 160, false);
    assert!(item(&blurred, "blurred reflection").runs);
    wide.effects.blurred_reflection = false;
    assert!(within_local_contrast(&go(&wide, 160, false).image, &blurred.image, 3).is_err());
}

#[test]
fn blurred_refraction_narrower_than_a_pixel() {
    // Through glass of index 1.5: ceil(2.24 * 1.5) = 4 px.
    let scene = load("blurred-refraction");
    approximation(&scene, "blurred refraction", 160, 4);
    let mut wide = scene.clone();
    wide.objects[1].attributes.gloss = Some(300.0);
    let blurred = go(&wide, 160, false);
    assert!(item(&blurred, "blurred refraction").runs);
    wide.effects.blurred_refraction = false;
    assert!(within_local_contrast(&go(&wide, 160, false).image, &blurred.image, 4).is_err());
}

// ---------------------------------------------------------------------------
// The command-line flag

#[test]
fn no_skip_flag_is_hidden_and_turns_the_skips_off() {
    let out =
        assert_cmd::Command::cargo_bin("scenetool").unwrap().args(["render", "--help"]).output().unwrap();
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stdout).contains("no-skip"));
    let dir = tempfile::tempdir().unwrap();
    let image = dir.path().join("out.png");
    let out = assert_cmd::Command::cargo_bin("scenetool")
        .unwrap()
        .arg("render")
        .arg(scene_path("soft-shadows"))
        .args(["--width", "16", "--quiet", "--plan", "--no-skip", "-o"])
        .arg(&image)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("--no-skip: also sampled at the 2 of radius 0"), "{stdout}");
}
