//! The cross-check against POV-Ray: the POV-Ray side of `crosscheck`
//! (export, render, read back) and the comparison suite over the fixtures.

mod common;

use scenetool::crosscheck::povray::{self, PovRayError, PovRender};
use scenetool::crosscheck::{RgbImage, compare};
use scenetool::export::pov::PovOptions;
use std::path::Path;

fn fixture_scene(path: &Path) -> scenetool::Scene {
    let source = std::fs::read_to_string(path).unwrap();
    let parsed = scenetool::syntax::parse_str(&source);
    assert!(!parsed.diagnostics.has_errors(), "{}: {:?}", path.display(), parsed.diagnostics);
    parsed.scene.unwrap()
}

fn pov_render(scene: &scenetool::Scene, scene_dir: &Path, work: &Path, w: u32, h: u32) -> RgbImage {
    let exe = povray::find(None).expect("povray is not installed: run scripts/setup.d/povray.sh");
    let job = PovRender {
        executable: &exe,
        width: w,
        height: h,
        antialias: false,
        scene_dir,
        work_dir: work,
        name: "pov",
    };
    povray::render(scene, &PovOptions::default(), &job).unwrap().0
}

#[test]
fn a_missing_povray_is_a_not_found_error() {
    let err = povray::find(Some(Path::new("/no/such/povray"))).unwrap_err();
    assert!(matches!(err, PovRayError::NotFound(_)));
}

/// The POV-Ray side reads back a 16-bit linear image of the requested
/// size, finds textures through the scene's folder, and is deterministic.
#[test]
fn povray_side_renders_fixtures_at_the_requested_size() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/export");
    let scene = fixture_scene(&dir.join("textures.scene"));
    let work = tempfile::tempdir().unwrap();
    let a = pov_render(&scene, &dir, work.path(), 40, 30);
    assert_eq!((a.width, a.height), (40, 30));
    let b = pov_render(&scene, &dir, work.path(), 40, 30);
    let m = compare(&a, &b).unwrap();
    assert_eq!(m.rmse, 0.0);
    // Not a blank image: the texture made it.
    let distinct: std::collections::BTreeSet<[u16; 3]> =
        a.pixels.iter().map(|p| p.map(|c| (c * 65535.0) as u16)).collect();
    assert!(distinct.len() > 50);
}

/// What the suite demands of a fixture. Deterministic features must reach
/// PSNR >= 35 dB with at most 1% of pixels beyond 8/255; every other entry
/// has its reason in docs/convert.md ("Cross-check against POV-Ray").
enum Expect {
    Within {
        min_psnr: f64,
        max_bad: f64,
    },
    /// A fixture for one effect: held to the tolerance once the built-in
    /// tracer implements the effect, which the suite probes by rendering
    /// the scene again with the effect switched off (an identical image
    /// means the tracer ignores it, and the fixture is reported, not
    /// asserted).
    Effect {
        effect: &'static str,
        disable: fn(&mut scenetool::Scene),
        min_psnr: f64,
        max_bad: f64,
    },
    /// Rendered and reported, not asserted.
    Excluded(&'static str),
}

const DETERMINISTIC: Expect = Expect::Within { min_psnr: 35.0, max_bad: 0.01 };

fn expectation(name: &str) -> Expect {
    fn untextured(s: &mut scenetool::Scene) {
        for_each_object(s, |o| o.material.texture_mapped = false);
    }
    fn unbumped(s: &mut scenetool::Scene) {
        for_each_object(s, |o| o.material.bump_mapped = false);
    }
    match name {
        "export/textures.scene" => {
            Expect::Effect { effect: "texture mapping", disable: untextured, min_psnr: 35.0, max_bad: 0.01 }
        }
        // The bump mapping is approximate in POV-Ray (docs/convert.md), yet
        // it stays within the deterministic tolerance on this fixture.
        "export/bump.scene" => {
            Expect::Effect { effect: "bump mapping", disable: unbumped, min_psnr: 35.0, max_bad: 0.01 }
        }
        // Stochastic: both sides sample the light (64 samples) and the lens
        // (64) on different patterns. Tolerances from the measurement in
        // docs/convert.md (53.6 dB / 0% and 42.0 dB / 1.35%), with margin.
        "export/soft-shadows.scene" => Expect::Effect {
            effect: "soft shadows",
            disable: |s| s.effects.soft_shadows = false,
            min_psnr: 40.0,
            max_bad: 0.01,
        },
        "export/depth-of-field.scene" => Expect::Effect {
            effect: "depth of field",
            disable: |s| s.effects.depth_of_field = false,
            min_psnr: 36.0,
            max_bad: 0.03,
        },
        "valid/every-object.scene" => Expect::Excluded(
            "uses every effect, including blurred reflection and refraction, which POV-Ray cannot express",
        ),
        _ => DETERMINISTIC,
    }
}

/// Every object, CSG operands included.
fn for_each_object(scene: &mut scenetool::Scene, mut f: impl FnMut(&mut scenetool::scene::Object)) {
    let mut stack: Vec<&mut scenetool::scene::Object> = scene.objects.iter_mut().collect();
    while let Some(object) = stack.pop() {
        f(object);
        if let scenetool::scene::Shape::Csg(csg) = &mut object.shape {
            stack.push(&mut csg.left);
            stack.push(&mut csg.right);
        }
    }
}

fn builtin_render(scene: &scenetool::Scene, scene_dir: &Path, width: u32) -> RgbImage {
    let (mut settings, _) = scenetool::render::RenderSettings::for_scene(scene, Some(width), None).unwrap();
    settings.base_dir = scene_dir.to_path_buf();
    let rendered = scenetool::render::render(scene, &settings, &|_| {}).unwrap();
    RgbImage::new(rendered.image.width, rendered.image.height, rendered.image.pixels)
}

/// Every fixture of fixtures/valid and fixtures/export, rendered by both
/// tracers at 96 pixels wide with AA off, compared against its tolerance.
/// All fixtures are measured before any assertion, so one run reports them
/// all.
#[test]
fn crosscheck_suite_over_the_fixtures() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let mut files = common::scene_files(&root.join("valid"));
    files.extend(common::scene_files(&root.join("export")));
    files.sort();
    let work = tempfile::tempdir().unwrap();
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for path in &files {
        let name = path.strip_prefix(&root).unwrap().to_string_lossy().replace('\\', "/");
        let mut scene = fixture_scene(path);
        scene.effects.antialias = false;
        let scene_dir = path.parent().unwrap();
        let builtin = builtin_render(&scene, scene_dir, 96);
        let exe = povray::find(None).expect("povray is not installed: run scripts/setup.d/povray.sh");
        let job = PovRender {
            executable: &exe,
            width: builtin.width,
            height: builtin.height,
            antialias: false,
            scene_dir,
            work_dir: work.path(),
            name: "suite",
        };
        let pov = povray::render(&scene, &PovOptions::default(), &job).unwrap().0;
        let m = compare(&builtin, &pov).unwrap();
        if let Some(out) = std::env::var_os("SCENETOOL_CROSSCHECK_OUT") {
            let diff = scenetool::crosscheck::difference_image(&builtin, &pov).unwrap();
            let side = scenetool::crosscheck::side_by_side(&[&builtin, &pov, &diff]);
            side.to_rgb8()
                .save(Path::new(&out).join(name.replace(".scene", ".png").replace('/', "_")))
                .unwrap();
        }
        let line = format!(
            "{name:36} PSNR {:6.2} dB  bad {:6.3}%  RMSE {:.5}",
            m.psnr,
            m.bad_pixels * 100.0,
            m.rmse
        );
        let tolerance = match expectation(&name) {
            Expect::Within { min_psnr, max_bad } => Ok((min_psnr, max_bad)),
            Expect::Effect { effect, disable, min_psnr, max_bad } => {
                let mut without = scene.clone();
                disable(&mut without);
                if compare(&builtin, &builtin_render(&without, scene_dir, 96)).unwrap().rmse == 0.0 {
                    Err(format!(
                        "the built-in tracer does not implement {effect} yet: its image is the same without it"
                    ))
                } else {
                    Ok((min_psnr, max_bad))
                }
            }
            Expect::Excluded(reason) => Err(reason.to_string()),
        };
        match tolerance {
            Ok((min_psnr, max_bad)) => {
                if m.psnr < min_psnr || m.bad_pixels > max_bad {
                    failures.push(format!("{line}  (needs >= {min_psnr} dB, <= {}%)", max_bad * 100.0));
                }
                report.push(line);
            }
            Err(reason) => report.push(format!("{line}  (excluded: {reason})")),
        }
    }
    println!("{}", report.join("\n"));
    assert!(failures.is_empty(), "beyond tolerance:\n{}", failures.join("\n"));
}

/// `scenetool crosscheck`: exit 0 within tolerance, 1 beyond it, 2 without
/// POV-Ray (with the install command in the message); all four images
/// written.
#[test]
fn crosscheck_command_exit_statuses_and_outputs() {
    use assert_cmd::Command;
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/export/primitives.scene");
    let out = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        let mut cmd = Command::cargo_bin("scenetool").unwrap();
        cmd.env("NO_COLOR", "1")
            .arg("crosscheck")
            .arg(&scene)
            .args(["--width", "48", "--out"])
            .arg(out.path());
        cmd.args(extra);
        cmd.assert()
    };
    let ok = run(&[]).code(0);
    let stdout = String::from_utf8_lossy(&ok.get_output().stdout).to_string();
    assert!(stdout.contains("PSNR") && stdout.contains("RMSE") && stdout.contains("bad pixels"), "{stdout}");
    for file in ["builtin.png", "povray.png", "difference.png", "side-by-side.png", "povray.pov"] {
        assert!(out.path().join(file).exists(), "{file} missing");
    }
    let side = image::open(out.path().join("side-by-side.png")).unwrap();
    assert_eq!((side.width(), side.height()), (3 * 48 + 4, 36));
    run(&["--max-rmse=-1"]).code(1);
    let bad = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/invalid/radius.scene");
    let mut cmd = Command::cargo_bin("scenetool").unwrap();
    let refused =
        cmd.env("NO_COLOR", "1").arg("crosscheck").arg(&bad).arg("--out").arg(out.path()).assert().code(2);
    assert!(String::from_utf8_lossy(&refused.get_output().stderr).contains("scene::radius"));
    let missing = run(&["--povray", "/no/such/povray"]).code(2);
    let stderr = String::from_utf8_lossy(&missing.get_output().stderr).to_string();
    assert!(stderr.contains("apt-get install -y povray"), "{stderr}");
}
