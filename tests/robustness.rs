//! Data safety: an interrupted or failed command never leaves a partial or
//! empty file where a good one was.

use assert_cmd::cargo::cargo_bin;
use std::process::{Command, Stdio};
use std::time::Duration;

/// A scene slow enough to interrupt: many mirror spheres at a large size.
fn slow_scene() -> String {
    let mut s = String::from(
        "4 4  0 1 0  0 0 1  0 0 10  0 0 0\n0  0 0  0 0  2.8 1 10  0 8  0 0  0 0  0 0\nmax_depth=50\n\
         0 0 0  0.2 0.2 0.2\n2\n1 1 1  5 5 5\n1 1 1  -5 5 5\n",
    );
    for i in 0..400 {
        let (x, y) = ((i % 20) as f64 * 0.2 - 2.0, (i / 20) as f64 * 0.2 - 2.0);
        s.push_str(&format!("1  1 0 20 1  0.1 0.5 0.9 0  0 0 0  1 1 1  {x} {y} 0 0.15\n"));
    }
    s
}

#[test]
fn killing_a_render_leaves_the_previous_image_intact() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("slow.scene");
    std::fs::write(&scene, slow_scene()).unwrap();
    let image = dir.path().join("out.png");
    std::fs::write(&image, b"previous good image").unwrap();

    let mut child = Command::new(cargo_bin("scenetool"))
        .args(["render", "--quiet", "--width", "4000", "--threads", "1", "-o"])
        .arg(&image)
        .arg(&scene)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    let still_running = child.try_wait().unwrap().is_none();
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(still_running, "the render finished before it could be interrupted; make the scene slower");
    assert_eq!(std::fs::read(&image).unwrap(), b"previous good image");

    // A temporary file may remain after SIGKILL, but never under the
    // output's name, and it is hidden and marked as temporary.
    for entry in std::fs::read_dir(dir.path()).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(
            ["slow.scene", "out.png"].contains(&name.as_str())
                || (name.starts_with(".scenetool-") && name.ends_with(".tmp")),
            "unexpected file {name}"
        );
    }
}

#[test]
fn a_failed_render_does_not_create_or_touch_the_output() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("broken.scene");
    std::fs::write(&scene, "4 4  0 1 0  0 0 1  0 0 10  0 0 0\n0.01 0 0 0 0 2.8 1 10 0 8 0 0 0 0 0 0\n0 0 0 .2 .2 .2 0\n1 0 0 20 1 .1 .7 .2 0 0 0 0 1 0 0 0 0 0 -1\n").unwrap();
    let image = dir.path().join("out.png");
    let status = Command::new(cargo_bin("scenetool"))
        .args(["render", "--quiet", "-o"])
        .arg(&image)
        .arg(&scene)
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert_eq!(status.code(), Some(1), "lint errors are findings");
    assert!(!image.exists());
}

#[test]
fn textures_outside_the_scene_folder_are_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = dir.path().join("scenes");
    std::fs::create_dir(&scenes).unwrap();
    image::RgbImage::from_pixel(2, 2, image::Rgb([200, 40, 40]))
        .save(dir.path().join("outside.png"))
        .unwrap();
    let scene = scenes.join("textured.scene");
    std::fs::write(
        &scene,
        "4 4  0 1 0  0 0 1  0 0 10  0 0 0\n0.01  0 0  0 0  2.8 1 10  0 8  0 0  0 0  0 0\n0 0 0  0.2 0.2 0.2  1\n\
         1 1 1  5 5 5\n1  0 0 20 1  0.1 0.7 0.2 0  1 0 0  1 1 1  0 0 0 1  texture=\"../outside.png\"\n",
    )
    .unwrap();
    let image = dir.path().join("out.png");
    let run = |extra: &[&str]| {
        Command::new(cargo_bin("scenetool"))
            .args(["render", "--quiet", "--width", "16", "-o"])
            .arg(&image)
            .arg(&scene)
            .args(extra)
            .output()
            .unwrap()
    };
    let refused = run(&[]);
    assert_eq!(refused.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("../outside.png") && stderr.contains("outside the scene's folder"), "{stderr}");
    assert!(!image.exists());

    let allowed = run(&["--allow-outside-paths"]);
    assert_eq!(allowed.status.code(), Some(0), "{}", String::from_utf8_lossy(&allowed.stderr));
    assert!(image.exists());
}

#[test]
fn an_anti_aliasing_threshold_that_is_not_a_number_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let image = dir.path().join("out.png");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/showcase.scene");
    for bad in ["NaN", "inf", "-0.5"] {
        let bad = &format!("--aa-threshold={bad}");
        let out = Command::new(cargo_bin("scenetool"))
            .args(["render", "--quiet", "--width", "16", "--aa-samples", "2", bad, "-o"])
            .arg(&image)
            .arg(scene)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("anti-aliasing threshold") && stderr.contains("not a finite number"),
            "{stderr}"
        );
        assert!(!image.exists());
    }
}
