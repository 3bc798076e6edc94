//! Renderer tests: closed-form checks (silhouette area, Lambert value, mirror,
//! Snell offset, shadow position), one small fixture per object type and CSG
//! operation compared to a stored reference *and* probed at pixels whose
//! colour follows from the geometry, determinism across thread counts, and
//! the `render` command's exit statuses.
//!
//! References live in `tests/references/*.png` (64x48, 8-bit). After a
//! deliberate change to the renderer, regenerate them with
//!
//! ```text
//! UPDATE_REFERENCES=1 cargo test --test render
//! ```
//!
//! and look at the images before committing: a reference only records what
//! the renderer did; the probes and closed-form checks say it was right.

use assert_cmd::Command;
use glam::DVec3;
use scenetool::Scene;
use scenetool::render::{Image, RenderSettings, render};
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn parse(text: &str) -> Scene {
    let parsed = scenetool::lint::check_source(text);
    assert!(
        !parsed.diagnostics.has_errors(),
        "{}",
        scenetool::diag::render_report(&parsed.diagnostics, "test", text, false, 100)
    );
    parsed.scene.expect("scene")
}

fn fixture(name: &str) -> (PathBuf, Scene) {
    let path = root().join("fixtures/valid/render").join(format!("{name}.scene"));
    let text = std::fs::read_to_string(&path).unwrap();
    (path, parse(&text))
}

fn render_with(scene: &Scene, width: u32, height: Option<u32>, threads: Option<usize>) -> Image {
    let (mut settings, _) = RenderSettings::for_scene(scene, Some(width), height).unwrap();
    settings.threads = threads;
    let r = render(scene, &settings, &|_| {}).unwrap();
    assert_eq!(r.stats.nonfinite_samples, 0);
    r.image
}

/// A scene text: the given viewport line, no effects, black background, and
/// the given ambient and lights, then the objects.
fn scene_text(viewport: &str, ambient: f64, lights: &[(f64, DVec3)], objects: &str) -> String {
    let mut s = format!(
        "{viewport}\n0   0 0   0 0 0 0 0   0 1   0 0   0 0   0 0\n0 0 0   {ambient} {ambient} {ambient}\n"
    );
    s += &format!("{}\n", lights.len());
    for (i, p) in lights {
        s += &format!("{i} {i} {i}   {} {} {}\n", p.x, p.y, p.z);
    }
    s + objects
}

// ---------------------------------------------------------------------------
// Closed-form checks

/// A sphere straight ahead covers the pixels of its projected disk: the
/// tangent cone of half-angle asin(r / D) meets the window (at distance f
/// from the eye) in a circle of radius f tan(asin(r / D)).
#[test]
fn sphere_silhouette_covers_its_projected_disk() {
    let (d, r, f) = (10.0f64, 1.5f64, 2.0f64);
    // Window 2 x 2 at the origin, eye at distance f, sphere D beyond the eye.
    let vp = format!("2 2   0 1 0   0 0 1   0 0 {f}   0 0 0");
    let objects = format!("1   0 0 1 1   1 0 0 0   0 0 0   1 1 1   0 0 {} {r}\n", f - d);
    let scene = parse(&scene_text(&vp, 1.0, &[], &objects));
    let n = 301u32;
    let image = render_with(&scene, n, Some(n), None);
    let covered = image.pixels.iter().filter(|p| p[0] > 0.5).count() as f64;
    let radius_px = f * (r / d).asin().tan() * (n as f64 / 2.0);
    let expected = std::f64::consts::PI * radius_px * radius_px;
    assert!((covered - expected).abs() / expected < 0.01, "covered {covered}, disk {expected:.1}");
}

/// A diffuse plane lit at a known angle gives ka Ia C + Il kd C cos within
/// 1/255 in the 8-bit output.
#[test]
fn lambert_value_of_a_lit_plane() {
    // Looking straight down at the floor point (0, 0, 0) from above; the
    // light at (3, 4, 0): cos = 4/5 there.
    let vp = "2 2   0 0 -1   0 1 0   0 0 5   0 1 0";
    let (ka, kd, ia, il) = (0.2, 0.6, 0.3, 0.9);
    let c = DVec3::new(0.9, 0.6, 0.3);
    let objects = format!("6   0 0 1 1   {ka} {kd} 0 0   0 0 0   {} {} {}   0 0 0   0 1 0\n", c.x, c.y, c.z);
    let scene = parse(&scene_text(vp, ia, &[(il, DVec3::new(3.0, 4.0, 0.0))], &objects));
    let image = render_with(&scene, 65, Some(65), None);
    let expected = ka * ia * c + il * kd * c * 0.8;
    let got = image.get(32, 32);
    for k in 0..3 {
        let (g, e) =
            (scenetool::render::film::to_u8(got[k]), scenetool::render::film::to_u8(expected[k] as f32));
        assert!((g as i32 - e as i32).abs() <= 1, "channel {k}: {g} vs {e}");
        assert!((got[k] as f64 - expected[k]).abs() < 1.0 / 255.0);
    }
}

/// A mirror returns the colour of what it reflects times ks: a mirror plane
/// facing the eye reflects an ambient-lit wall behind the eye.
#[test]
fn mirror_returns_the_reflected_colour_times_ks() {
    let vp = "2 2   0 1 0   0 0 1   0 0 5   0 0 0";
    let ks = 0.6;
    let wall = DVec3::new(0.2, 0.5, 0.8);
    let mirror = |reflective: u8| {
        format!(
            "6   {reflective} 0 10 1   0 0 {ks} 0   0 0 0   1 1 1   0 0 -1   0 0 1\n\
             6   0 0 10 1   1 0 0 0   0 0 0   {} {} {}   0 0 20   0 0 -1\n",
            wall.x, wall.y, wall.z
        )
    };
    let scene = parse(&scene_text(vp, 1.0, &[], &mirror(1)));
    let image = render_with(&scene, 33, Some(33), None);
    for (x, y) in [(16, 16), (3, 5), (30, 29)] {
        let p = image.get(x, y);
        for k in 0..3 {
            assert!((p[k] as f64 - ks * wall[k]).abs() < 1e-6, "pixel ({x}, {y}) channel {k}: {}", p[k]);
        }
    }
    // Without the reflective flag the same surface is black: the colour
    // above came from the reflection.
    let scene = parse(&scene_text(vp, 1.0, &[], &mirror(0)));
    assert_eq!(render_with(&scene, 33, Some(33), None).get(16, 16), [0.0; 3]);
}

/// A tilted glass slab shifts a background edge sideways by the Snell offset
/// `t sin(i - r) / cos r`. The expected edge column is computed here in
/// closed form, independently of the renderer.
#[test]
fn glass_slab_displaces_an_edge_by_the_snell_offset() {
    let (eta, thickness, tilt) = (1.5f64, 1.0f64, 35f64.to_radians());
    // Eye at (0, 0, 4) looking along -z; window 2 x 2 at z = 0; a white card
    // at z = -10 covering x > 0 (ambient only); the slab between z = -1 and
    // z = -2 (before the turn), turned by `tilt` about y around (0, 0, -1.5).
    let vp = "2 2   0 1 0   0 0 1   0 0 4   0 0 0";
    // The card: a rectangle (object x, z at y = 0) stood up by the matrix
    // (x, y, z) -> (x, z, y - 10).
    let card = "3   0 0 1 1   1 0 0 0   0 0 1\n  1 0 0 0\n  0 0 1 0\n  0 1 0 -10\n  0 0 0 1\n  1 1 1   0 40 -20 20 0\n";
    let (c, s) = (tilt.cos(), tilt.sin());
    let slab = format!(
        "2   0 1 10 {eta}   0 0 0 1   0 0 1\n  {c} 0 {s} 0\n  0 1 0 0\n  {} 0 {c} -1.5\n  0 0 0 1\n  1 1 1   -5 -5 -0.5   10 10 {thickness}\n",
        -s
    );
    let width = 401u32;
    let edge_column = |image: &Image| (0..width).find(|&x| image.get(x, 200)[0] > 0.5).unwrap();
    let plain = render_with(&parse(&scene_text(vp, 1.0, &[], card)), width, Some(width), None);
    let through =
        render_with(&parse(&scene_text(vp, 1.0, &[], &format!("{card}{slab}"))), width, Some(width), None);

    // Closed form: for the pixel-centre ray of column i, its x at the card.
    let eye = DVec3::new(0.0, 0.0, 4.0);
    let n = DVec3::new(s, 0.0, c); // slab normal after the turn
    let centre = DVec3::new(0.0, 0.0, -1.5);
    let x_at_card = |i: u32| {
        let d = (DVec3::new(-1.0 + 2.0 * (i as f64 + 0.5) / width as f64, 0.0, 0.0) - eye).normalize();
        // Enter the front face (n . (p - centre) = thickness / 2).
        let t_in = (thickness / 2.0 - n.dot(eye - centre)) / n.dot(d);
        let p_in = eye + t_in * d;
        let cos_i = -d.dot(n);
        let k = 1.0 - (1.0 - cos_i * cos_i) / (eta * eta);
        let inside = (d / eta + (cos_i / eta - k.sqrt()) * n).normalize();
        let t_out = (-thickness / 2.0 - n.dot(p_in - centre)) / n.dot(inside);
        let p_out = p_in + t_out * inside;
        // Leaving, the direction is the original one again.
        let t_card = (-10.0 - p_out.z) / d.z;
        (p_out + t_card * d).x
    };
    let expected = (0..width).find(|&i| x_at_card(i) > 0.0).unwrap();
    let got = edge_column(&through);
    assert!((got as i64 - expected as i64).abs() <= 1, "edge at column {got}, Snell says {expected}");
    // And the slab does move it, by far more than a pixel.
    assert!((got as i64 - edge_column(&plain) as i64).abs() > 8, "{got} vs {}", edge_column(&plain));
}

/// A sphere's shadow on the floor lies exactly between the floor points
/// whose rays to the light are tangent to the sphere.
#[test]
fn shadow_lands_where_the_geometry_says() {
    // Camera straight above (3.5, *, 0) with an 8 x 8 window in the floor
    // plane y = 0, so pixel centres are floor points; light at (-10, 4, 0),
    // sphere (0, 1, 0) radius 0.5: its shadow along z = 0 is long and clear
    // of the sphere's own image.
    let vp = "8 8   0 0 -1   0 1 0   0 0 10   3.5 0 0";
    let objects = "6   0 0 1 1   0.1 0.9 0 0   0 0 0   1 1 1   0 0 0   0 1 0\n\
                   1   0 0 1 1   0.1 0.9 0 0   0 0 0   1 1 1   0 1 0 0.5\n";
    let light = DVec3::new(-10.0, 4.0, 0.0);
    let scene = parse(&scene_text(vp, 0.0, &[(1.0, light)], objects));
    let width = 401u32;
    let image = render_with(&scene, width, Some(width), None);
    let px = 8.0 / width as f64;
    let x_of = |i: u32| 3.5 - 4.0 + (i as f64 + 0.5) * px;
    let row = width / 2; // z = 0
    let dark: Vec<u32> = (0..width).filter(|&i| x_of(i) > 1.0 && image.get(i, row)[0] < 0.02).collect();
    let (first, last) = (x_of(dark[0]), x_of(*dark.last().unwrap()));
    // Closed form in the plane z = 0: the two tangents from the light to the
    // circle, continued to the floor.
    let c = DVec3::new(0.0, 1.0, 0.0);
    let to_c = c - light;
    let alpha = (0.5 / to_c.length()).asin();
    let base = to_c.y.atan2(to_c.x);
    let floor_x = |angle: f64| light.x - light.y / angle.tan();
    let (a, b) = (floor_x(base - alpha), floor_x(base + alpha));
    let (lo, hi) = (a.min(b), a.max(b));
    assert!(lo > 1.0 && hi < 7.5, "the shadow must be in view: [{lo}, {hi}]");
    assert!(
        (first - lo).abs() <= px && (last - hi).abs() <= px,
        "shadow [{first}, {last}], geometry [{lo}, {hi}]"
    );
    assert_eq!(dark.len() as u32, dark.last().unwrap() - dark[0] + 1, "one unbroken shadow");
}

// ---------------------------------------------------------------------------
// One fixture per object type and CSG operation

/// What a pixel shows: "bg", or its dominant channels ("R", "G", "RB", ...).
fn class(p: [f32; 3]) -> String {
    let max = p[0].max(p[1]).max(p[2]);
    if max < 0.02 {
        return "bg".into();
    }
    ["R", "G", "B"].iter().zip(p).filter(|(_, v)| *v > 0.5 * max).map(|(c, _)| *c).collect()
}

/// Renders a fixture at 64x48, compares it to its reference, and checks the
/// probes `(x, y, class)`, which follow from the geometry by hand (see the
/// fixture's comment) and fail if the primitive is missing or wrong.
fn check_fixture(name: &str, probes: &[(u32, u32, &str)]) {
    let (_, scene) = fixture(name);
    let image = render_with(&scene, 64, Some(48), None);
    for &(x, y, want) in probes {
        assert_eq!(class(image.get(x, y)), want, "{name}: pixel ({x}, {y}) is {:?}", image.get(x, y));
    }
    let reference = root().join("tests/references").join(format!("{name}.png"));
    if std::env::var_os("UPDATE_REFERENCES").is_some() {
        std::fs::create_dir_all(reference.parent().unwrap()).unwrap();
        scenetool::render::write_image(&reference, &image).unwrap();
        return;
    }
    let stored = image::open(&reference)
        .unwrap_or_else(|e| {
            panic!("{}: {e}; run UPDATE_REFERENCES=1 cargo test --test render", reference.display())
        })
        .to_rgb8();
    assert_eq!((stored.width(), stored.height()), (64, 48), "{name}");
    let ours = image.to_rgb8();
    let mut off = 0;
    for (a, b) in ours.iter().zip(stored.as_raw()) {
        let diff = (*a as i32 - *b as i32).abs();
        assert!(diff <= 8, "{name}: a channel differs from the reference by {diff}");
        if diff > 1 {
            off += 1;
        }
    }
    assert!(off <= ours.len() / 100, "{name}: {off} channels differ from the reference by more than 1");
}

#[test]
fn fixture_sphere() {
    check_fixture("sphere", &[(32, 24, "R"), (44, 24, "R"), (32, 12, "R"), (60, 24, "bg"), (2, 2, "bg")]);
}

#[test]
fn fixture_cuboid() {
    check_fixture("cuboid", &[(32, 24, "G"), (24, 20, "G"), (60, 24, "bg"), (4, 44, "bg"), (2, 2, "bg")]);
}

#[test]
fn fixture_rect() {
    check_fixture("rect", &[(32, 24, "B"), (12, 24, "B"), (1, 24, "bg"), (32, 1, "bg"), (32, 46, "bg")]);
}

#[test]
fn fixture_triangle() {
    check_fixture(
        "triangle",
        &[(32, 24, "RG"), (32, 11, "RG"), (10, 8, "bg"), (32, 40, "bg"), (54, 8, "bg")],
    );
}

#[test]
fn fixture_plane() {
    check_fixture("plane", &[(2, 2, "RGB"), (61, 45, "RGB"), (32, 24, "RGB"), (61, 2, "RGB")]);
}

#[test]
fn fixture_quadric() {
    // The cylinder is unbounded: it reaches the top and bottom rows.
    check_fixture(
        "quadric",
        &[(15, 1, "RB"), (15, 46, "RB"), (15, 24, "RB"), (49, 24, "GB"), (49, 12, "bg"), (32, 24, "bg")],
    );
}

#[test]
fn fixture_polyhedron() {
    check_fixture("polyhedron", &[(32, 24, "RB"), (32, 12, "RB"), (5, 5, "bg"), (58, 42, "bg")]);
}

// The three CSG operations on the same two spheres: red A at (-0.4, 0, 0) and
// blue B at (0.4, 0, 0.5), both radius 0.8. Probed at x = -0.8 (A only),
// x = +0.2 (both; B's front is nearer the eye) and x = +1 (B only).
#[test]
fn fixture_csg_union() {
    check_fixture("csg-union", &[(19, 24, "R"), (35, 24, "B"), (49, 24, "B"), (2, 2, "bg")]);
}

#[test]
fn fixture_csg_intersection() {
    // Only the lens: A's surface at x = +0.2 (it is the later entry).
    check_fixture("csg-intersection", &[(19, 24, "bg"), (35, 24, "R"), (49, 24, "bg")]);
}

#[test]
fn fixture_csg_difference() {
    // A with B carved out: at x = +0.2 the cavity shows B's material.
    check_fixture("csg-difference", &[(19, 24, "R"), (35, 24, "B"), (49, 24, "bg")]);
}

#[test]
fn fixture_csg_nested_with_transforms() {
    // The hole is at (0.3, -0.3) only if both the outer and the cylinder's
    // own transforms apply: (36, 29) sees through it, (32, 27) and (36, 22)
    // see the box, (37, 8) the sphere of the inner union.
    check_fixture(
        "csg-nested",
        &[(36, 29, "bg"), (32, 27, "G"), (36, 22, "G"), (37, 8, "G"), (22, 24, "G"), (2, 2, "bg")],
    );
}

// ---------------------------------------------------------------------------
// Determinism, settings, the showcase

#[test]
fn one_and_many_threads_give_bit_identical_images() {
    let text = std::fs::read_to_string(root().join("fixtures/showcase.scene")).unwrap();
    let scene = parse(&text);
    let one = render_with(&scene, 160, None, Some(1));
    for threads in [2, 3, 5] {
        let many = render_with(&scene, 160, None, Some(threads));
        let same =
            one.pixels.iter().zip(&many.pixels).all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits));
        assert!(same, "{threads} threads differ from 1");
    }
}

#[test]
fn showcase_uses_every_object_type_and_renders_cleanly() {
    let text = std::fs::read_to_string(root().join("fixtures/showcase.scene")).unwrap();
    let scene = parse(&text);
    let mut types = std::collections::BTreeSet::new();
    scene.walk_objects(|o, _| {
        types.insert(o.shape.type_code());
    });
    assert_eq!(types.into_iter().collect::<Vec<_>>(), (1..=8).collect::<Vec<_>>());
    let (settings, warnings) = RenderSettings::for_scene(&scene, Some(80), None).unwrap();
    assert!(warnings.is_empty());
    assert_eq!(settings.height, 60);
    let r = render(&scene, &settings, &|_| {}).unwrap();
    assert_eq!(r.stats.nonfinite_samples, 0);
    assert_eq!(r.stats.rays.primary, 80 * 60);
    assert!(r.stats.rays.shadow > 0 && r.stats.rays.reflected > 0 && r.stats.rays.refracted > 0);
}

#[test]
fn default_size_follows_the_window_aspect() {
    let (_, scene) = fixture("sphere"); // window 4 wide, 3 high
    let (s, w) = RenderSettings::for_scene(&scene, None, None).unwrap();
    assert_eq!((s.width, s.height, w.len()), (640, 480, 0));
    let (s, _) = RenderSettings::for_scene(&scene, None, Some(30)).unwrap();
    assert_eq!((s.width, s.height), (40, 30));
    let (s, w) = RenderSettings::for_scene(&scene, Some(100), Some(100)).unwrap();
    assert_eq!((s.width, s.height, w.len()), (100, 100, 1));
    assert!(RenderSettings::for_scene(&scene, Some(0), None).is_err());
}

#[test]
fn adaptive_depth_control_cuts_low_weight_rays() {
    // Two facing mirrors (ks 0.5): weights 0.5, 0.25, ... With threshold 0.1
    // a path stops after three bounces (0.125 >= 0.1, 0.0625 < 0.1).
    let vp = "2 2   0 1 0   0 0 1   0 0 1   0 0 0";
    let objects = "6   1 0 10 1   0.1 0 0.5 0   0 0 0   1 1 1   0 0 -1   0 0 1\n\
                   6   1 0 10 1   0.1 0 0.5 0   0 0 0   1 1 1   0 0 2   0 0 -1\n";
    let text = scene_text(vp, 1.0, &[], objects).replacen("\n0   0 0", "\n0.1   0 0", 1);
    let scene = parse(&text);
    let (settings, _) = RenderSettings::for_scene(&scene, Some(4), Some(4)).unwrap();
    let r = render(&scene, &settings, &|_| {}).unwrap();
    assert_eq!(r.stats.rays.reflected, 16 * 3);
    assert_eq!(r.stats.cut_by_threshold, 16);
    // Threshold 0: the depth bound stops it instead.
    let scene = parse(&scene_text(vp, 1.0, &[], objects));
    let (mut settings, _) = RenderSettings::for_scene(&scene, Some(4), Some(4)).unwrap();
    settings.max_depth = 5;
    let r = render(&scene, &settings, &|_| {}).unwrap();
    assert_eq!((r.stats.rays.reflected, r.stats.cut_by_max_depth), (16 * 5, 16));
}

#[test]
fn a_ray_starting_inside_glass_leaves_it() {
    // The eye inside a glass sphere (index 1.5) looking at a red wall: the
    // ray leaves through the sphere (bending away from the normal) and
    // reaches the wall, attenuated once by kt.
    let vp = "2 2   0 1 0   0 0 1   0 0 1   0 0 0";
    let objects = "1   0 1 10 1.5   0 0 0 0.5   0 0 0   1 1 1   0 0 0.5 3\n\
                   6   0 0 10 1   1 0 0 0   0 0 0   1 0 0   0 0 -10   0 0 1\n";
    let scene = parse(&scene_text(vp, 1.0, &[], objects));
    let image = render_with(&scene, 9, Some(9), None);
    let p = image.get(4, 4);
    assert!((p[0] - 0.5).abs() < 1e-6 && p[1] == 0.0, "{p:?}");
}

// ---------------------------------------------------------------------------
// The command

fn scenetool() -> Command {
    let mut cmd = Command::cargo_bin("scenetool").unwrap();
    cmd.env("NO_COLOR", "1").env_remove("CLICOLOR_FORCE");
    cmd
}

#[test]
fn command_renders_the_showcase_and_says_where() {
    let dir = tempfile::tempdir().unwrap();
    let out = scenetool()
        .current_dir(dir.path())
        .args(["render", "--width", "32", "--stats", "--quiet"])
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(stdout.contains("wrote showcase.png (32x24)"), "{stdout}");
    for word in
        ["primary", "shadow", "reflected", "refracted", "adaptive depth", "parse", "build", "trace", "write"]
    {
        assert!(stdout.contains(word), "{word} missing from {stdout}");
    }
    assert!(stdout.contains("non-finite samples: 0"));
    let png = image::open(dir.path().join("showcase.png")).unwrap();
    assert_eq!((png.width(), png.height()), (32, 24));
}

#[test]
fn command_writes_exr_and_pfm() {
    let dir = tempfile::tempdir().unwrap();
    let scene = root().join("fixtures/valid/render/sphere.scene");
    for name in ["a.exr", "a.pfm"] {
        let out = dir.path().join(name);
        scenetool()
            .arg("render")
            .arg(&scene)
            .arg("-o")
            .arg(&out)
            .args(["--width", "16", "--quiet"])
            .assert()
            .success();
        assert!(out.metadata().unwrap().len() > 16 * 12 * 3 * 2);
    }
    let pfm = scenetool::render::film::read_pfm(&std::fs::read(dir.path().join("a.pfm")).unwrap()).unwrap();
    assert_eq!((pfm.width, pfm.height), (16, 12));
    assert_eq!(class(pfm.get(8, 6)), "R");
}

#[test]
fn command_refuses_bad_input_with_status_2_and_lint_errors_with_1() {
    let dir = tempfile::tempdir().unwrap();
    let scene = root().join("fixtures/valid/render/sphere.scene");
    let stderr =
        |a: &assert_cmd::assert::Assert| String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    let a = scenetool().args(["render", "no/such.scene"]).assert().code(2);
    assert!(stderr(&a).contains("no/such.scene"));
    let a = scenetool()
        .arg("render")
        .arg(&scene)
        .args(["--width", "0"])
        .arg("-o")
        .arg(dir.path().join("x.png"))
        .assert()
        .code(2);
    assert!(stderr(&a).contains("empty"), "{}", stderr(&a));
    let a = scenetool().arg("render").arg(&scene).arg("-o").arg(dir.path().join("x.jpg")).assert().code(2);
    assert!(stderr(&a).contains("extension"));
    let a = scenetool()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(dir.path().join("missing/x.png"))
        .assert()
        .code(2);
    assert!(stderr(&a).contains("does not exist"));
    // A radius of -1 is a lint error: not rendered, the diagnostic shown.
    let bad = dir.path().join("bad.scene");
    let text = std::fs::read_to_string(&scene).unwrap().replace("0 0 0 1\n", "0 0 0 -1\n");
    std::fs::write(&bad, text).unwrap();
    let a = scenetool().arg("render").arg(&bad).arg("-o").arg(dir.path().join("bad.png")).assert().code(1);
    assert!(stderr(&a).contains("scene::radius"), "{}", stderr(&a));
    assert!(!dir.path().join("bad.png").exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing but bad.scene was written");
}

// ---------------------------------------------------------------------------
// Textures and bump maps (docs/format.md 5.1, 5.2)

/// A unit rectangle seen from straight above with the window in its plane,
/// so pixel (i, j) of an n x n image is the floor point ((i + .5)/n, (j + .5)/n)
/// = its (u, v). Ambient-only (ka 1, Ia 1): a pixel is exactly the colour C.
fn textured_rect(attributes: &str) -> String {
    let vp = "1 1   0 0 -1   0 1 0   0 0 5   0.5 0 0.5";
    scene_text(
        vp,
        1.0,
        &[],
        &format!("3   0 0 1 1   1 0 0 0   1 0 0   0.8 0.6 0.4   0 1 0 1 0 {attributes}\n"),
    )
}

#[test]
fn checker_texture_lands_on_its_uv_squares() {
    let scene = parse(&textured_rect(""));
    let image = render_with(&scene, 64, Some(64), None);
    let c = [0.8f32, 0.6, 0.4];
    for j in 0..64 {
        for i in 0..64 {
            let odd = (i / 8 + j / 8) % 2 == 1;
            let want = if odd { c.map(|x| x * 0.25) } else { c };
            let got = image.get(i, j);
            assert!((0..3).all(|k| (got[k] - want[k]).abs() < 1e-6), "({i}, {j}): {got:?} vs {want:?}");
        }
    }
}

#[test]
fn image_texture_is_sampled_at_texel_centres() {
    let dir = tempfile::tempdir().unwrap();
    // 2 x 2: top row red, green; bottom row blue, white.
    let png = image::RgbImage::from_raw(2, 2, vec![255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255]).unwrap();
    png.save(dir.path().join("tex.png")).unwrap();
    let scene = parse(&textured_rect("texture=\"tex.png\""));
    let (mut settings, _) = RenderSettings::for_scene(&scene, Some(2), Some(2)).unwrap();
    settings.base_dir = dir.path().to_path_buf();
    let image = render(&scene, &settings, &|_| {}).unwrap().image;
    // Pixel rows run along +z = +v; v = 0.25 is the texture's bottom row.
    assert_eq!(image.get(0, 0), [0.0, 0.0, 1.0]);
    assert_eq!(image.get(1, 0), [1.0, 1.0, 1.0]);
    assert_eq!(image.get(0, 1), [1.0, 0.0, 0.0]);
    assert_eq!(image.get(1, 1), [0.0, 1.0, 0.0]);
    // A missing file is an error naming it, not a black object.
    let scene = parse(&textured_rect("texture=\"missing.png\""));
    let err = render(&scene, &settings, &|_| {}).unwrap_err().to_string();
    assert!(err.contains("missing.png"), "{err}");
}

#[test]
fn bump_map_changes_shading_but_not_the_silhouette() {
    let body = |bump: u8| {
        format!(
            "1   0 0 20 1   0.1 0.8 0.3 0   0 {bump} 0   0.9 0.9 0.9   0 0 0 1   bump_amplitude=0.05 bump_scale=0.3\n"
        )
    };
    let vp = "3 3   0 1 0   0 0 1   0 0 6   0 0 0";
    let lights = [(1.0, DVec3::new(-3.0, 3.0, 6.0))];
    let flat = render_with(&parse(&scene_text(vp, 0.2, &lights, &body(0))), 96, Some(96), None);
    let bumpy = render_with(&parse(&scene_text(vp, 0.2, &lights, &body(1))), 96, Some(96), None);
    let mask = |im: &Image| im.pixels.iter().map(|p| p.iter().any(|&v| v > 0.0)).collect::<Vec<_>>();
    assert_eq!(mask(&flat), mask(&bumpy), "the silhouette moved");
    let changed = flat.pixels.iter().zip(&bumpy.pixels).filter(|(a, b)| (a[0] - b[0]).abs() > 0.02).count();
    let covered = mask(&flat).iter().filter(|&&m| m).count();
    assert!(changed > covered / 4, "only {changed} of {covered} pixels changed");
}

// ---------------------------------------------------------------------------
// Anti-aliasing

/// A white half-plane x >= 10.3 / 16 seen from above (window in its plane,
/// 16 x 16 pixels over the unit square): the edge crosses pixel column 10
/// at 0.3 of its width.
fn edge_scene() -> Scene {
    let vp = "1 1   0 0 -1   0 1 0   0 0 5   0.5 0 0.5";
    let edge = 10.3 / 16.0;
    parse(&scene_text(vp, 1.0, &[], &format!("3   0 0 1 1   1 0 0 0   0 0 0   1 1 1   {edge} 10 -10 10 0\n")))
}

fn render_aa(
    scene: &Scene,
    n: u32,
    jitter: bool,
    mode: scenetool::render::AaMode,
    threads: Option<usize>,
) -> scenetool::render::Rendered {
    let (mut s, _) = RenderSettings::for_scene(scene, Some(16), Some(16)).unwrap();
    s.aa =
        scenetool::render::AntiAliasing { samples: n, jitter, mode, ..scenetool::render::AntiAliasing::OFF };
    s.threads = threads;
    render(scene, &s, &|_| {}).unwrap()
}

#[test]
fn anti_aliasing_ramps_an_edge_over_one_pixel() {
    use scenetool::render::AaMode;
    let scene = edge_scene();
    let off = render_aa(&scene, 1, false, AaMode::Full, None).image;
    assert_eq!((off.get(9, 5)[0], off.get(10, 5)[0]), (0.0, 1.0), "without AA the edge is a step");
    // The 16 points of the 4 x 4 pattern (docs/renderer.md) lie in columns
    // of their own, at x = 10 + (k + 1/2) / 16 in column 10: 11
    // of them right of 10.3, so the pixel is 11/16 = 0.6875 (it is 0.7
    // covered; a 4 x 4 grid of strata would give 0.75).
    let full = render_aa(&scene, 4, false, AaMode::Full, None);
    for y in 0..16 {
        assert_eq!(
            [full.image.get(9, y)[0], full.image.get(10, y)[0], full.image.get(11, y)[0]],
            [0.0, 0.6875, 1.0]
        );
    }
    assert_eq!(full.stats.rays.primary, 16 * 16 * 16);
    // Adaptive: the same image. The probes (points 4 and 14, at x = 10.281
    // and 10.906 in column 10) lie on both sides of the edge, so column 10
    // is refined, and columns 9 and 11, whose probes differ from one of
    // column 10's: two probes per pixel, then the other 14 points for each
    // of 48 pixels.
    let adaptive = render_aa(&scene, 4, false, AaMode::Adaptive, None);
    assert_eq!(adaptive.image, full.image);
    assert_eq!(adaptive.stats.refined_pixels, 48);
    assert_eq!(adaptive.stats.rays.primary, 16 * 16 * 2 + 48 * 14);
}

/// A white strip `x in [x0, x1] / 16` (inside pixel column 10) on black.
fn strip_scene(x0: f64, x1: f64) -> Scene {
    let vp = "1 1   0 0 -1   0 1 0   0 0 5   0.5 0 0.5";
    let (x0, x1) = (x0 / 16.0, x1 / 16.0);
    parse(&scene_text(vp, 1.0, &[], &format!("3   0 0 1 1   1 0 0 0   0 0 0   1 1 1   {x0} {x1} -10 10 0\n")))
}

/// A strip narrower than a quarter of its pixel, off the pixel's centre,
/// is found: one probe (x = 10.906 with 4 x 4 samples) lies on it and the
/// other (x = 10.281) does not.
#[test]
fn adaptive_anti_aliasing_refines_a_feature_between_a_pixels_corners() {
    use scenetool::render::AaMode;
    let scene = strip_scene(10.85, 10.97);
    let full = render_aa(&scene, 4, false, AaMode::Full, None);
    // Two of the 16 points (x = 10 + 14.5/16, 15.5/16) are white.
    assert!((0..16).all(|y| full.image.get(10, y)[0] == 0.125));
    let adaptive = render_aa(&scene, 4, false, AaMode::Adaptive, None);
    assert_eq!(adaptive.image, full.image);
    // Column 10's probes differ from each other and from its neighbours'.
    assert_eq!(adaptive.stats.refined_pixels, 3 * 16);
    // Odd n: the probes are points 8 and 17 of the 25 (x = 10.34 on the
    // strip [10.2, 10.6], x = 10.7 off it), reused when refining; 10 of the
    // 25 points lie on the strip.
    let scene = strip_scene(10.2, 10.6);
    let odd_full = render_aa(&scene, 5, false, AaMode::Full, None);
    let odd = render_aa(&scene, 5, false, AaMode::Adaptive, None);
    assert!((0..16).all(|y| odd_full.image.get(10, y)[0] == 0.4));
    assert_eq!(odd.image, odd_full.image);
    assert_eq!(odd.stats.rays.primary, 16 * 16 * 2 + 3 * 16 * 23);
    assert_eq!(odd_full.stats.rays.primary, 16 * 16 * 25);
}

#[test]
fn jittered_adaptive_anti_aliasing_reuses_its_probe_and_matches_full_where_refined() {
    use scenetool::render::AaMode;
    let scene = edge_scene();
    let full = render_aa(&scene, 4, true, AaMode::Full, None);
    let adaptive = render_aa(&scene, 4, true, AaMode::Adaptive, None);
    let refined = adaptive.stats.refined_pixels;
    // Every pixel's two probes are two of its 16 strata: a refined pixel
    // costs 14 more rays, and is the full-mode pixel exactly.
    assert_eq!(adaptive.stats.rays.primary, 16 * 16 * 2 + refined * 14);
    assert_eq!(full.stats.rays.primary, 16 * 16 * 16);
    // Column 10 holds the edge, so its probes differ from each other or
    // from column 9's or column 11's: it is refined, and so is the neighbour on the other side
    // of the edge, in its row or the next (eight neighbours).
    assert!((32..=48).contains(&refined), "{refined} pixels refined");
    // The pixels left alone are flat, so their probes' mean is their mean.
    assert_eq!(adaptive.image, full.image);
}

#[test]
fn jittered_anti_aliasing_has_the_right_mean_and_is_seeded() {
    use scenetool::render::AaMode;
    let scene = edge_scene();
    let a = render_aa(&scene, 8, true, AaMode::Full, Some(1)).image;
    let b = render_aa(&scene, 8, true, AaMode::Full, Some(3)).image;
    assert_eq!(a, b, "jitter must not depend on the thread count");
    let column: Vec<f32> = (0..16).map(|y| a.get(10, y)[0]).collect();
    let mean = column.iter().sum::<f32>() / 16.0;
    assert!((mean - 0.7).abs() < 0.03, "mean coverage {mean}, true 0.7");
    // Jitter gives per-pixel variation (noise), regular strata do not.
    assert!(column.iter().any(|&v| v != column[0]));
    let regular = render_aa(&scene, 8, false, AaMode::Full, None).image;
    assert!((0..16).all(|y| regular.get(10, y)[0] == regular.get(10, 0)[0]));
}

// ---------------------------------------------------------------------------
// Soft shadows and depth of field

/// Where a row of values rises from `lo` to `hi` (fractions of the plateau
/// `top`): the width in pixels between the first pixel above lo and the last
/// one below hi.
fn ramp_width(values: &[f32], top: f32, lo: f32, hi: f32) -> usize {
    let first = values.iter().position(|&v| v > lo * top).unwrap();
    let last = values.iter().rposition(|&v| v < hi * top).unwrap();
    last + 1 - first
}

#[test]
fn soft_shadow_penumbra_matches_similar_triangles() {
    // Light of radius R = 1 at height H = 10 above (0, 0, 0); an opaque
    // sheet at height h = 5 covering x < 0; the floor seen from above with
    // the window in its plane (8 units over 160 pixels). The penumbra on the
    // floor spans 2 R h / (H - h) = 2 units = 40 pixels.
    // The eye is at height 3, below the sheet, so the sheet is not in view.
    let vp = "8 8   0 0 -1   0 1 0   0 0 3   0 0 0";
    let floor = "6   0 0 1 1   0 1 0 0   0 0 0   1 1 1   0 0 0   0 1 0\n";
    let sheet = "3   0 0 1 1   0 1 0 0   0 0 0   1 1 1   -20 0 -20 20 5\n";
    let mut text = scene_text(vp, 0.0, &[(1.0, DVec3::new(0.0, 10.0, 0.0))], &format!("{floor}{sheet}"));
    // Soft shadows on (flag 11), with the light's radius.
    text = text.replacen("0 1   0 0   0 0   0 0", "0 1   1 0   0 0   0 0 shadow_samples=400", 1);
    text = text.replacen("0 10 0\n", "0 10 0 radius=1\n", 1);
    let scene = parse(&text);
    let image = render_with(&scene, 160, Some(160), None);
    // Visibility S: divided by the same floor without the sheet (which
    // removes the N.L falloff).
    let open = render_with(&parse(&text.replace(sheet, "")), 160, Some(160), None);
    let row: Vec<f32> = (0..160).map(|x| image.get(x, 80)[0] / open.get(x, 80)[0]).collect();
    let top = 1.0;
    let width = ramp_width(&row, top, 0.01, 0.99) as f64;
    assert!((width - 40.0).abs() <= 0.2 * 40.0, "penumbra {width} px, similar triangles 40 px");
    // Hard shadows (the flag off): a step.
    let hard = render_with(&parse(&text.replacen("0 1   1 0", "0 1   0 0", 1)), 160, Some(160), None);
    let hard_row: Vec<f32> = (0..160).map(|x| hard.get(x, 80)[0] / open.get(x, 80)[0]).collect();
    assert!(ramp_width(&hard_row, top, 0.01, 0.99) <= 2);
}

#[test]
fn depth_of_field_blurs_by_the_circle_of_confusion() {
    // Eye 2 in front of a 2 x 2 window (200 px); lens f = 1, N = 2: D = 0.5;
    // focus 3 beyond the window, i.e. 5 from the eye. Card A (white, x >= 0,
    // y >= 0) at 5 from the eye is in focus; card B (x >= 0, y <= 0) at 10
    // blurs to D e |zf - zo| / (zf zo) = 0.5 * 2 * 5 / 50 = 0.1 window units
    // = 10 pixels.
    let vp = "2 2   0 1 0   0 0 1   0 0 2   0 0 0";
    let card = |z: f64, y0: f64, y1: f64| {
        format!(
            "3   0 0 1 1   1 0 0 0   0 0 1\n  1 0 0 0\n  0 0 1 0\n  0 1 0 {z}\n  0 0 0 1\n  1 1 1   0 40 {y0} {y1} 0\n"
        )
    };
    let objects = format!("{}{}", card(-3.0, 0.0, 20.0), card(-8.0, -40.0, 0.0));
    let text = scene_text(vp, 1.0, &[], &objects).replacen("0   0 0   0 0 0 0 0", "0   0 0   1 0 2 1 3", 1);
    let text = text.replacen("0 0   0 0\n", "0 0   0 0 lens_samples=400\n", 1);
    let scene = parse(&text);
    let image = render_with(&scene, 200, Some(200), None);
    let row = |y: u32| (0..200).map(|x| image.get(x, y)[0]).collect::<Vec<f32>>();
    let sharp = ramp_width(&row(50), 1.0, 0.005, 0.995);
    let blurred = ramp_width(&row(150), 1.0, 0.005, 0.995) as f64;
    assert!(sharp <= 1, "the card in focus has a {sharp}-pixel edge");
    assert!((blurred - 10.0).abs() <= 2.0, "blur {blurred} px, circle of confusion 10 px");
}

#[test]
fn blurred_mirror_widens_a_reflected_edge_as_the_exponent_falls() {
    // A mirror plane facing the eye reflects a wall behind the eye whose
    // right half (x >= 0) is white: the reflected edge runs down the middle.
    let vp = "2 2   0 1 0   0 0 1   0 0 5   0 0 0";
    let objects = |gloss: f64| {
        format!(
            "6   1 0 10 1   0 0 1 0   0 0 0   1 1 1   0 0 -1   0 0 1 gloss={gloss}\n\
             3   0 0 1 1   1 0 0 0   0 0 1\n  1 0 0 0\n  0 0 1 0\n  0 1 0 20\n  0 0 0 1\n  1 1 1   0 100 -100 100 0\n"
        )
    };
    let width_for = |gloss: f64, blurred: bool| {
        let mut text = scene_text(vp, 1.0, &[], &objects(gloss));
        if blurred {
            text = text.replacen("0 1   0 0   0 0   0 0", "0 1   0 0   1 0   0 0 gloss_samples=400", 1);
        }
        let image = render_with(&parse(&text), 100, Some(100), None);
        let row: Vec<f32> = (0..100).map(|x| image.get(x, 50)[0]).collect();
        ramp_width(&row, 1.0, 0.01, 0.99)
    };
    let sharp = width_for(100.0, false);
    let (narrow, wide) = (width_for(2000.0, true), width_for(200.0, true));
    assert!(sharp <= 1, "a plain mirror keeps the edge sharp ({sharp} px)");
    assert!(
        narrow > sharp && wide > narrow + 3,
        "ramp widths: mirror {sharp}, gloss 2000 {narrow}, gloss 200 {wide}"
    );
}

// ---------------------------------------------------------------------------
// The render plan

#[test]
fn plan_skips_what_cannot_change_the_image() {
    let (_, base) = fixture("sphere");
    let go = |scene: &Scene| {
        let (settings, _) = RenderSettings::for_scene(scene, Some(64), Some(48)).unwrap();
        render(scene, &settings, &|_| {}).unwrap()
    };
    let hard = go(&base);
    let on = |what: &str, r: &scenetool::render::Rendered| {
        r.plan.items.iter().find(|i| i.what == what).unwrap().runs
    };

    // Soft shadows with a light of radius 0: skipped, the same image.
    let mut scene = base.clone();
    scene.effects.soft_shadows = true;
    scene.lights[0].radius = Some(0.0);
    let r = go(&scene);
    assert!(!on("soft shadows", &r));
    assert!(r.image == hard.image && r.stats.rays.shadow == hard.stats.rays.shadow);

    // A lens so small its largest circle of confusion is far under 0.1 px.
    let mut scene = base.clone();
    scene.effects.depth_of_field = true;
    scene.effects.focal_length = 1e-6;
    scene.effects.aperture = 8.0;
    scene.effects.focus_distance = 1.0;
    let r = go(&scene);
    assert!(!on("depth of field", &r));
    assert!(r.image == hard.image);
    // A real lens runs.
    scene.effects.focal_length = 1.0;
    let r = go(&scene);
    assert!(on("depth of field", &r));
    assert!(r.image != hard.image);

    // Blurred reflection with no reflective object: skipped.
    let mut scene = base.clone();
    scene.effects.blurred_reflection = true;
    let r = go(&scene);
    assert!(!on("blurred reflection", &r) && r.image == hard.image);
    // No lights: no shadow rays at all.
    let mut scene = base.clone();
    scene.lights.clear();
    let r = go(&scene);
    assert!(!on("shadow rays", &r));
    assert_eq!(r.stats.rays.shadow, 0);
}

/// The plan's light-buffer line: built for the scene's light, not built
/// (with the reason) for more lights than the cell budget holds, off when
/// asked; the image is the same in all three.
#[test]
fn plan_says_whether_the_lights_have_buffers() {
    let (_, base) = fixture("sphere");
    let go = |scene: &Scene, buffers: bool| {
        let (mut settings, _) = RenderSettings::for_scene(scene, Some(32), Some(24)).unwrap();
        settings.light_buffers = buffers;
        render(scene, &settings, &|_| {}).unwrap()
    };
    let line = |r: &scenetool::render::Rendered| {
        let item = r.plan.items.iter().find(|i| i.what == "light buffers").unwrap();
        (item.runs, item.why.clone())
    };
    let with = go(&base, true);
    let (runs, why) = line(&with);
    assert!(runs && why.starts_with("1 of 1 light(s)"), "{why}");
    let without = go(&base, false);
    assert_eq!(line(&without), (false, "off on the command line".to_string()));
    assert!(with.image == without.image);
    // 3000 dim copies of the light: too few cells for each.
    let mut many = base.clone();
    let mut light = many.lights[0].clone();
    light.intensity /= 3000.0;
    many.lights = vec![light; 3000];
    let (runs, why) = line(&go(&many, true));
    assert!(!runs && why == "not built: 3000 lights leave too few cells for each", "{why}");
}

#[test]
fn every_accelerator_gives_the_image_of_none() {
    use scenetool::render::Accel;
    let mut scenes: Vec<(String, Scene)> = std::fs::read_dir(root().join("fixtures/valid/render"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| (p.display().to_string(), parse(&std::fs::read_to_string(&p).unwrap())))
        .collect();
    for name in ["fixtures/showcase.scene", "fixtures/valid/every-object.scene"] {
        scenes.push((name.into(), parse(&std::fs::read_to_string(root().join(name)).unwrap())));
    }
    for (name, mut scene) in scenes {
        scene.effects.octree_max_per_leaf = 1;
        let (mut s, _) = RenderSettings::for_scene(&scene, Some(48), Some(36)).unwrap();
        s.base_dir = root().join("fixtures/valid");
        let mut images = Vec::new();
        for accel in [Accel::None, Accel::Bvh, Accel::Octree, Accel::Scene] {
            s.accel = accel;
            images.push(render(&scene, &s, &|_| {}).unwrap());
        }
        for (k, r) in images.iter().enumerate().skip(1) {
            assert!(r.image == images[0].image, "{name}: accelerator {k} differs from none");
            assert_eq!(r.stats.rays, images[0].stats.rays, "{name}");
        }
    }
}
