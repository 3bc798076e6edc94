//! Export tests: POV-Ray SDL parses and renders in POV-Ray with the predicted
//! pixels, glTF passes the Khronos validator, and every export is
//! deterministic.

mod common;

use common::*;
use glam::{DMat4, DVec3};
use scenetool::export::pov::{self, PovOptions};
use scenetool::scene::{Csg, CsgOp, Light, Material, Object, Scene, Shape};

fn sdl(scene: &Scene) -> String {
    pov::write_string(scene, &PovOptions::default()).expect("export").0
}

fn pixel(img: &image::RgbImage, x: u32, y: u32) -> [u8; 3] {
    img.get_pixel(x, y).0
}

fn mean_abs_diff(a: &image::RgbImage, b: &image::RgbImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let sum: f64 = a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| (*x as f64 - *y as f64).abs()).sum();
    sum / a.as_raw().len() as f64
}

/// Linear output: a flat, ambient-and-diffuse-lit plane must come out at
/// round(255 * (ka C Ia + kd C Il N.L)), not at its sRGB encoding.
#[test]
fn pov_flat_diffuse_plane_has_predicted_8bit_value() {
    let dir = tempfile::tempdir().unwrap();
    let color = DVec3::new(1.0, 0.5, 0.2);
    let material = Material { ka: 0.3, kd: 0.4, ks: 0.0, color, ..Material::default() };
    let mut scene =
        scene(vec![Object::new(material.clone(), Shape::Plane { point: DVec3::ZERO, normal: DVec3::Z })]);
    scene.viewport.origin = DVec3::new(0.0, 0.0, 1.0);
    scene.ambient = DVec3::splat(0.5);
    // A light far away on the normal: N.L = 1 to 1e-9 over the whole view.
    scene.lights =
        vec![Light { intensity: DVec3::splat(0.9), position: DVec3::new(0.0, 0.0, 1e5), radius: None }];
    let img = render_pov(dir.path(), "flat", &sdl(&scene), &scene, 32, 24);
    let predicted = (material.ka * color * scene.ambient + material.kd * color * 0.9) * 255.0;
    for (x, y) in [(0, 0), (16, 12), (31, 23)] {
        let got = pixel(&img, x, y);
        for c in 0..3 {
            assert!(
                (got[c] as f64 - predicted[c].round()).abs() <= 1.0,
                "pixel ({x},{y}) channel {c}: POV-Ray gave {}, predicted {:.2}",
                got[c],
                predicted[c]
            );
        }
    }
}

/// The camera is not mirrored: a sphere at negative x shows on the left, one
/// at positive y at the top (POV-Ray is left-handed; explicit vectors avoid
/// any flip).
#[test]
fn pov_camera_keeps_handedness() {
    let dir = tempfile::tempdir().unwrap();
    let red = matte(DVec3::new(1.0, 0.0, 0.0));
    let green = matte(DVec3::new(0.0, 1.0, 0.0));
    let scene = scene(vec![
        sphere(DVec3::new(-1.2, 0.0, 0.0), 0.4, red),
        sphere(DVec3::new(0.0, 1.0, 0.0), 0.4, green),
    ]);
    let img = render_pov(dir.path(), "hand", &sdl(&scene), &scene, 64, 48);
    // x = -1.2 of a 4-wide window is at 0.2 of the width; y = 1 of 3 high
    // is 1/6 from the top.
    let left = pixel(&img, (0.2 * 64.0) as u32, 24);
    let top = pixel(&img, 32, (48.0 / 6.0) as u32);
    assert!(left[0] > 60 && left[1] < 10, "left pixel {left:?}");
    assert!(top[1] > 60 && top[0] < 10, "top pixel {top:?}");
}

/// An off-centre eye gives an oblique frustum: the window still maps onto
/// the image, so a sphere at the window centre stays at the image centre.
#[test]
fn pov_oblique_eye_keeps_window() {
    let dir = tempfile::tempdir().unwrap();
    let mut scene = scene(vec![sphere(DVec3::ZERO, 0.3, matte(DVec3::ONE))]);
    scene.viewport.eye_vcs = DVec3::new(1.5, -1.0, 5.0);
    let img = render_pov(dir.path(), "oblique", &sdl(&scene), &scene, 64, 48);
    let centre = pixel(&img, 32, 24);
    let bg = pixel(&img, 2, 2);
    assert!(centre[0] > 50, "centre {centre:?} should be the sphere");
    assert!(bg[2] > bg[0], "corner {bg:?} should be background");
}

/// A transformed cuboid renders as the same box with the matrix applied to
/// its corners (a polyhedron), which fails for a transposed matrix.
#[test]
fn pov_matrix_matches_pretransformed_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let m = skew_matrix();
    let material = matte(DVec3::new(0.9, 0.6, 0.3));
    let (min, max) = (DVec3::splat(-0.6), DVec3::splat(0.6));
    let mut cuboid = Object::new(material.clone(), Shape::Cuboid { min, size: max - min });
    cuboid.transform = Some(m);
    let mut mesh = box_mesh(min, max);
    for v in &mut mesh.vertices {
        *v = m.transform_point3(*v);
    }
    let a = scene(vec![cuboid]);
    let b = scene(vec![Object::new(material, Shape::Polyhedron(mesh))]);
    let img_a = render_pov(dir.path(), "matrix_a", &sdl(&a), &a, 64, 48);
    let img_b = render_pov(dir.path(), "matrix_b", &sdl(&b), &b, 64, 48);
    let diff = mean_abs_diff(&img_a, &img_b);
    assert!(diff < 1.0, "mean difference {diff}");
    // And the object is actually in view.
    let bg = scene(vec![]);
    let img_bg = render_pov(dir.path(), "matrix_bg", &sdl(&bg), &bg, 64, 48);
    assert!(mean_abs_diff(&img_a, &img_bg) > 5.0);
}

/// The quadric of a sphere seen through an affine map M is
/// Q' = M^-T Q M^-1; written in the format's coefficient order it must
/// render like the transformed sphere.
#[test]
fn pov_quadric_coefficient_order() {
    let dir = tempfile::tempdir().unwrap();
    let m = skew_matrix();
    let material = matte(DVec3::new(0.3, 0.8, 0.9));
    let inv = m.inverse();
    let q = DMat4::from_diagonal(glam::DVec4::new(1.0, 1.0, 1.0, -0.49));
    let qp = inv.transpose() * q * inv;
    let e = |r: usize, c: usize| qp.col(c)[r];
    let coefficients = [
        e(0, 0),
        e(1, 1),
        e(2, 2),
        2.0 * e(0, 1),
        2.0 * e(0, 2),
        2.0 * e(1, 2),
        2.0 * e(0, 3),
        2.0 * e(1, 3),
        2.0 * e(2, 3),
        e(3, 3),
    ];
    let quadric = scene(vec![Object::new(material.clone(), Shape::Quadric { coefficients })]);
    let mut s = sphere(DVec3::ZERO, 0.7, material);
    s.transform = Some(m);
    let sphere_scene = scene(vec![s]);
    let img_q = render_pov(dir.path(), "quadric", &sdl(&quadric), &quadric, 64, 48);
    let img_s = render_pov(dir.path(), "quadric_ref", &sdl(&sphere_scene), &sphere_scene, 64, 48);
    let diff = mean_abs_diff(&img_q, &img_s);
    assert!(diff < 1.0, "mean difference {diff}");
}

/// A difference shows the subtracted operand's material on the cavity.
#[test]
fn pov_csg_difference_uses_operand_material() {
    let dir = tempfile::tempdir().unwrap();
    let red = matte(DVec3::new(1.0, 0.0, 0.0));
    let green = matte(DVec3::new(0.0, 1.0, 0.0));
    let cube = Object::new(red.clone(), Shape::Cuboid { min: DVec3::splat(-1.0), size: DVec3::splat(2.0) });
    let hole = sphere(DVec3::new(0.0, 0.0, 1.0), 0.8, green);
    let inner = Object::new(
        red.clone(),
        Shape::Csg(Box::new(Csg { op: CsgOp::Difference, left: cube, right: hole })),
    );
    // Nested: union with a small sphere off to the side.
    let side = sphere(DVec3::new(1.6, 0.0, 0.0), 0.3, red.clone());
    let top = Object::new(red, Shape::Csg(Box::new(Csg { op: CsgOp::Union, left: inner, right: side })));
    let scene = scene(vec![top]);
    let text = sdl(&scene);
    assert!(text.contains("merge {") && text.contains("difference {"));
    let img = render_pov(dir.path(), "csg", &text, &scene, 64, 48);
    let centre = pixel(&img, 32, 24);
    assert!(centre[1] > 20 && centre[0] < 5, "cavity pixel {centre:?}");
    let rim = pixel(&img, 32, 4);
    assert!(rim[0] > 20 && rim[1] < 5, "box face pixel {rim:?}");
}

/// Every primitive and effect in one scene parses and renders in POV-Ray,
/// and the text is the same twice.
#[test]
fn pov_everything_renders_and_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let scene = kitchen_sink();
    let (text, warnings) = pov::write_string(&scene, &PovOptions::default()).unwrap();
    assert!(text.starts_with("#version 3.7;"));
    assert_eq!(text, pov::write_string(&scene, &PovOptions::default()).unwrap().0);
    assert!(warnings.iter().any(|w| w.code == "pov::blurred-reflection"));
    assert!(!text.contains("NaN") && !text.contains("inf"));
    write_texture(&dir.path().join("tex.png"));
    render_pov(dir.path(), "sink", &text, &scene, 32, 24);
}

#[test]
fn pov_refuses_non_finite_numbers() {
    let scene = scene(vec![sphere(DVec3::new(f64::NAN, 0.0, 0.0), 1.0, matte(DVec3::ONE))]);
    assert!(pov::write_string(&scene, &PovOptions::default()).is_err());
}

mod gltf_export {
    use super::*;
    use scenetool::export::gltf::{self, GltfOptions};
    use std::path::Path;
    use std::process::Command;

    /// Runs the Khronos validator through tests/node/validate.js on every
    /// file in one node process; returns each file's issues object.
    pub(crate) fn validate(files: &[&Path]) -> Vec<serde_json::Value> {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/node/validate.js");
        let modules = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/node/node_modules/gltf-validator");
        assert!(
            modules.exists(),
            "the glTF validator is not installed: run scripts/setup.d/gltf-validator.sh"
        );
        let out = Command::new("node").arg(&script).args(files).output().expect("node is not installed");
        let stdout = String::from_utf8_lossy(&out.stdout);
        let reports: Vec<serde_json::Value> = stdout
            .lines()
            .map(|line| {
                serde_json::from_str(line).unwrap_or_else(|_| {
                    panic!("validator output: {stdout}\n{}", String::from_utf8_lossy(&out.stderr))
                })
            })
            .collect();
        assert_eq!(
            reports.len(),
            files.len(),
            "validator output: {stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        reports.into_iter().map(|r| r["issues"].clone()).collect()
    }

    fn write_both(dir: &Path, name: &str, scene: &Scene) -> (std::path::PathBuf, std::path::PathBuf) {
        let export =
            gltf::export(scene, &GltfOptions { tessellation: 16, ..GltfOptions::default() }).unwrap();
        let gltf_path = dir.join(format!("{name}.gltf"));
        let bin = format!("{name}.bin");
        std::fs::write(&gltf_path, export.to_gltf_json(&bin).unwrap()).unwrap();
        std::fs::write(dir.join(&bin), &export.buffer).unwrap();
        let glb_path = dir.join(format!("{name}.glb"));
        std::fs::write(&glb_path, export.to_glb().unwrap()).unwrap();
        (gltf_path, glb_path)
    }

    fn scenes() -> Vec<(&'static str, Scene)> {
        let mut oblique = scene(vec![sphere(DVec3::ZERO, 1.0, matte(DVec3::ONE))]);
        oblique.viewport.eye_vcs = DVec3::new(1.0, 0.5, 4.0);
        let mut hyperboloid = scene(vec![Object::new(
            matte(DVec3::ONE),
            Shape::Quadric { coefficients: [1.0, -1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.25] },
        )]);
        hyperboloid.lights.clear();
        vec![
            ("sink", kitchen_sink()),
            ("oblique", oblique),
            ("hyperboloid", hyperboloid),
            ("empty", scene(vec![])),
        ]
    }

    #[test]
    fn gltf_and_glb_pass_the_validator_without_errors_or_warnings() {
        let dir = tempfile::tempdir().unwrap();
        let mut paths = Vec::new();
        for (name, scene) in scenes() {
            let (gltf_path, glb_path) = write_both(dir.path(), name, &scene);
            paths.extend([gltf_path, glb_path]);
        }
        let files: Vec<&Path> = paths.iter().map(|p| p.as_path()).collect();
        for (path, issues) in paths.iter().zip(validate(&files)) {
            assert_eq!(issues["numErrors"], 0, "{}: {issues}", path.display());
            assert_eq!(issues["numWarnings"], 0, "{}: {issues}", path.display());
        }
    }

    /// The camera is the window's frustum for a centred eye, and the
    /// smallest symmetric one containing the window for an off-centre eye.
    #[test]
    fn gltf_camera_is_fitted_to_the_window() {
        let mut s = scene(vec![]);
        let camera = |s: &Scene| {
            let export = gltf::export(s, &GltfOptions::default()).unwrap();
            let p = export.root.cameras[0].perspective.clone().unwrap();
            (p.yfov as f64, p.aspect_ratio.unwrap() as f64, export.warnings)
        };
        let (yfov, aspect, warnings) = camera(&s);
        assert!((yfov - 2.0 * (1.5f64 / 5.0).atan()).abs() < 1e-6);
        assert!((aspect - 4.0 / 3.0).abs() < 1e-6);
        assert!(!warnings.iter().any(|w| w.code == "gltf::oblique-camera"));
        s.viewport.eye_vcs = DVec3::new(1.0, -0.5, 5.0);
        let (yfov, aspect, warnings) = camera(&s);
        assert!((yfov - 2.0 * (2.0f64 / 5.0).atan()).abs() < 1e-6);
        assert!((aspect - 3.0 / 2.0).abs() < 1e-6);
        assert!(warnings.iter().any(|w| w.code == "gltf::oblique-camera"));
    }

    #[test]
    fn gltf_export_is_deterministic() {
        for (name, scene) in scenes() {
            let options = GltfOptions::default();
            let a = gltf::export(&scene, &options).unwrap();
            let b = gltf::export(&scene, &options).unwrap();
            assert_eq!(a.to_glb().unwrap(), b.to_glb().unwrap(), "{name}");
            assert_eq!(a.to_gltf_json("x.bin").unwrap(), b.to_gltf_json("x.bin").unwrap(), "{name}");
        }
    }

    /// Reading the .glb back with the gltf crate gives the exported
    /// geometry: a polyhedron's faces and bounds exactly, a sphere's
    /// vertices on the sphere.
    #[test]
    fn glb_reimports_with_the_same_geometry() {
        let mesh = box_mesh(DVec3::new(-1.0, -2.0, -3.0), DVec3::new(1.0, 2.0, 3.0));
        let mut moved = sphere(DVec3::new(0.5, 0.0, 0.0), 0.5, matte(DVec3::ONE));
        moved.transform = Some(DMat4::from_translation(DVec3::new(0.0, 3.0, 0.0)));
        let scene = scene(vec![Object::new(matte(DVec3::ONE), Shape::Polyhedron(mesh.clone())), moved]);
        let export = gltf::export(&scene, &GltfOptions::default()).unwrap();
        let glb = export.to_glb().unwrap();
        let (doc, buffers, _) = ::gltf::import_slice(&glb).unwrap();
        let meshes: Vec<_> = doc.meshes().collect();
        assert_eq!(meshes.len(), 2);
        let prim = meshes[0].primitives().next().unwrap();
        let reader = prim.reader(|b| Some(&buffers[b.index()]));
        let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
        assert_eq!(indices.len(), mesh.faces.len() * 3);
        for (f, face) in mesh.faces.iter().enumerate() {
            for k in 0..3 {
                let got = DVec3::from(positions[indices[3 * f + k] as usize].map(f64::from));
                assert!((got - mesh.vertices[face[k] as usize]).length() < 1e-6);
            }
        }
        let prim = meshes[1].primitives().next().unwrap();
        let reader = prim.reader(|b| Some(&buffers[b.index()]));
        for p in reader.read_positions().unwrap() {
            let p = DVec3::from(p.map(f64::from));
            assert!(((p - DVec3::new(0.5, 3.0, 0.0)).length() - 0.5).abs() < 1e-5);
        }
    }
}

/// The procedural checker: 8 x 8 squares per repeat, even squares C, odd
/// 0.25 C, on a rectangle's (u, v); and an image texture with v bottom to
/// top and linear texels.
#[test]
fn pov_textures_follow_the_format_mapping() {
    let dir = tempfile::tempdir().unwrap();
    // Unlit (ambient only) so pixels are exactly ka Ia C.
    let material = Material {
        ka: 1.0,
        kd: 0.0,
        ks: 0.0,
        texture_mapped: true,
        color: DVec3::splat(0.8),
        ..Material::default()
    };
    // The rectangle fills the window seen from above: u along x, v along z.
    let rect = Object::new(
        material.clone(),
        Shape::RectXz { x_min: -2.0, x_max: 2.0, z_min: -2.0, z_max: 2.0, y: 0.0 },
    );
    let mut s = scene(vec![rect]);
    s.ambient = DVec3::ONE;
    s.lights.clear();
    s.viewport = scenetool::scene::Viewport {
        height: 4.0,
        width: 4.0,
        up: DVec3::NEG_Z,
        vpn: DVec3::Y,
        eye_vcs: DVec3::new(0.0, 0.0, 3.0),
        origin: DVec3::new(0.0, 0.5, 0.0),
    };
    // The window at y = 0.5 seen from y = 3 covers 4 * 3/2.5 = 4.8 units at
    // y = 0; pixel x maps to world x, pixel row to world z (UP is -z).
    let (w, h) = (96, 96);
    let img = render_pov(dir.path(), "checker", &sdl(&s), &s, w, h);
    let world_to_pixel = |x: f64, z: f64| {
        let px = ((x / 4.8 + 0.5) * w as f64) as u32;
        let py = ((z / 4.8 + 0.5) * h as f64) as u32;
        pixel(&img, px, py)
    };
    // u = (x + 2) / 4: square i spans x in [-2 + i/2, -1.5 + i/2].
    let even = world_to_pixel(-1.75, -1.75);
    let odd = world_to_pixel(-1.25, -1.75);
    assert!((even[0] as f64 - 204.0).abs() <= 1.0, "even square {even:?}");
    assert!((odd[0] as f64 - 51.0).abs() <= 1.0, "odd square {odd:?}");

    write_texture(&dir.path().join("tex.png"));
    s.objects[0].attributes.texture = Some("tex.png".to_string());
    s.objects[0].material.color = DVec3::ONE;
    let img = render_pov(dir.path(), "image", &sdl(&s), &s, w, h);
    let world_to_pixel = |x: f64, z: f64| {
        let px = ((x / 4.8 + 0.5) * w as f64) as u32;
        let py = ((z / 4.8 + 0.5) * h as f64) as u32;
        pixel(&img, px, py)
    };
    // Texel centres: u = 0.25 / 0.75 at x = -1 / 1; v = 0.75 (top row of
    // the image) at z = 1.
    let near = |got: [u8; 3], want: [u8; 3]| (0..3).all(|c| (got[c] as i32 - want[c] as i32).abs() <= 2);
    for (x, z, want) in
        [(-1.0, 1.0, [255, 0, 0]), (1.0, 1.0, [0, 255, 0]), (-1.0, -1.0, [0, 0, 255]), (1.0, -1.0, [255; 3])]
    {
        let got = world_to_pixel(x, z);
        assert!(near(got, want), "texel at x {x}, z {z}: {got:?}, expected {want:?}");
    }
}

/// `scenetool convert SCENE -o OUT` over every valid fixture.
mod cli {
    use super::*;
    use assert_cmd::Command;
    use std::path::{Path, PathBuf};

    fn scenetool() -> Command {
        let mut cmd = Command::cargo_bin("scenetool").unwrap();
        cmd.env("NO_COLOR", "1").env_remove("CLICOLOR_FORCE");
        cmd
    }

    /// fixtures/valid and the cross-check scenes of fixtures/export.
    fn valid_fixtures() -> Vec<PathBuf> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
        let mut files: Vec<PathBuf> = common::scene_files(&root.join("valid"));
        files.extend(common::scene_files(&root.join("export")));
        files.sort();
        assert!(!files.is_empty());
        files
    }

    #[test]
    fn every_valid_fixture_exports_renders_validates_and_is_deterministic() {
        let dir = tempfile::tempdir().unwrap();
        let mut gltf_files = Vec::new();
        for fixture in valid_fixtures() {
            let stem = fixture.file_stem().unwrap().to_string_lossy().to_string();
            for ext in ["pov", "gltf", "glb"] {
                let mut outputs = Vec::new();
                for round in 0..2 {
                    let out = dir.path().join(format!("{stem}-{round}.{ext}"));
                    scenetool()
                        .args(["convert", "--tessellation", "12"])
                        .arg(&fixture)
                        .arg("-o")
                        .arg(&out)
                        .assert()
                        .code(0);
                    let mut bytes = std::fs::read(&out).unwrap();
                    if ext == "gltf" {
                        // The buffer file name differs between rounds.
                        let bin = std::fs::read(dir.path().join(format!("{stem}-{round}.bin"))).unwrap();
                        bytes = String::from_utf8(bytes)
                            .unwrap()
                            .replace(&format!("{stem}-{round}.bin"), "X")
                            .into_bytes();
                        bytes.extend(bin);
                    }
                    outputs.push((out, bytes));
                }
                assert_eq!(outputs[0].1, outputs[1].1, "{stem}.{ext} differs between two exports");
                let path = &outputs[0].0;
                if ext == "pov" {
                    let povray = povray().expect("povray missing");
                    let png = dir.path().join(format!("{stem}.png"));
                    let text = std::fs::read_to_string(path).unwrap();
                    assert!(text.starts_with("#version 3.7;"));
                    let result = std::process::Command::new(povray)
                        .arg(format!("+I{}", path.display()))
                        .arg(format!("+O{}", png.display()))
                        .args(["+W32", "+H24", "-D", "-A", "File_Gamma=1.0"])
                        .arg(format!("+L{}", fixture.parent().unwrap().display()))
                        .current_dir(dir.path())
                        .output()
                        .unwrap();
                    assert!(result.status.success(), "{stem}: {}", String::from_utf8_lossy(&result.stderr));
                } else {
                    gltf_files.push(path.clone());
                    // Re-import: every exported mesh comes back as one
                    // polyhedron with all of its triangles.
                    let (doc, _, _) = ::gltf::import(path).unwrap();
                    let exported: usize = doc
                        .meshes()
                        .flat_map(|m| m.primitives())
                        .map(|p| p.indices().unwrap().count() / 3)
                        .sum();
                    let back = scenetool::import::import_path(path, &Default::default()).unwrap().scene;
                    let faces: usize = back
                        .objects
                        .iter()
                        .map(|o| match &o.shape {
                            Shape::Polyhedron(p) => p.faces.len(),
                            _ => 0,
                        })
                        .sum();
                    assert_eq!(back.objects.len(), doc.meshes().count(), "{stem}.{ext}");
                    assert_eq!(faces, exported, "{stem}.{ext}");
                }
            }
        }
        let files: Vec<&Path> = gltf_files.iter().map(|p| p.as_path()).collect();
        for (path, issues) in gltf_files.iter().zip(gltf_export::validate(&files)) {
            assert_eq!(issues["numErrors"], 0, "{}: {issues}", path.display());
            assert_eq!(issues["numWarnings"], 0, "{}: {issues}", path.display());
        }
    }

    #[test]
    fn convert_refuses_scenes_with_errors_and_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let bad = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/invalid/radius.scene");
        let out = dir.path().join("bad.pov");
        let result = scenetool().arg("convert").arg(&bad).arg("-o").arg(&out).assert().code(1);
        let stderr = String::from_utf8_lossy(&result.get_output().stderr).to_string();
        assert!(stderr.contains("scene::radius"), "{stderr}");
        assert!(!out.exists());
    }

    #[test]
    fn convert_never_overwrites_its_input_and_asks_before_overwriting() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("a.scene");
        std::fs::copy(&valid_fixtures()[0], &input).unwrap();
        let before = std::fs::read(&input).unwrap();
        scenetool()
            .arg("convert")
            .arg(&input)
            .arg("-o")
            .arg(&input)
            .args(["--to", "pov", "--force"])
            .assert()
            .code(2);
        assert_eq!(std::fs::read(&input).unwrap(), before);
        // --to overrides the extension.
        let out = dir.path().join("a.txt");
        scenetool().arg("convert").arg(&input).arg("-o").arg(&out).args(["--to", "glb"]).assert().code(0);
        assert_eq!(&std::fs::read(&out).unwrap()[..4], b"glTF");
        scenetool().arg("convert").arg(&input).arg("-o").arg(&out).args(["--to", "pov"]).assert().code(2);
        scenetool()
            .arg("convert")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .args(["--to", "pov", "--force"])
            .assert()
            .code(0);
        assert!(std::fs::read_to_string(&out).unwrap().starts_with("#version 3.7;"));
        // A .gltf's buffer file is never overwritten silently either.
        std::fs::write(dir.path().join("b.bin"), b"keep").unwrap();
        scenetool().arg("convert").arg(&input).arg("-o").arg(dir.path().join("b.gltf")).assert().code(2);
        assert_eq!(std::fs::read(dir.path().join("b.bin")).unwrap(), b"keep");
        // No extension to go by.
        scenetool().arg("convert").arg(&input).arg("-o").arg(dir.path().join("a.xyz")).assert().code(2);
    }
}

/// Export throughput on a 1,000,000-triangle polyhedron (a subdivided
/// sphere grid). Not part of the default run; the figures in
/// docs/performance.md come from
/// `cargo test --test export -- --ignored --nocapture export_throughput`
/// (the test profile: opt-level 1).
#[test]
#[ignore]
fn export_throughput() {
    use scenetool::export::gltf::{self, GltfOptions};
    use std::time::Instant;
    let n = 500u32; // (n x n quads x 2) x 2 hemispheres-ish = 1,000,000 triangles
    let mut mesh = scenetool::scene::Polyhedron::default();
    for j in 0..=n {
        for i in 0..=(2 * n) {
            let (theta, phi) = (
                std::f64::consts::PI * j as f64 / n as f64,
                std::f64::consts::TAU * i as f64 / (2 * n) as f64,
            );
            mesh.vertices.push(DVec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin()));
        }
    }
    let row = 2 * n + 1;
    for j in 0..n {
        for i in 0..(2 * n) {
            let (a, b, c, d) = (j * row + i, (j + 1) * row + i, (j + 1) * row + i + 1, j * row + i + 1);
            mesh.faces.push([a, d, b]);
            mesh.faces.push([b, d, c]);
        }
    }
    let triangles = mesh.faces.len();
    let scene = scene(vec![Object::new(matte(DVec3::ONE), Shape::Polyhedron(mesh))]);
    let t = Instant::now();
    let (text, _) = pov::write_string(&scene, &PovOptions::default()).unwrap();
    let pov_time = t.elapsed();
    let t = Instant::now();
    let export = gltf::export(&scene, &GltfOptions::default()).unwrap();
    let glb = export.to_glb().unwrap();
    let glb_time = t.elapsed();
    println!(
        "{triangles} triangles: POV-Ray SDL {:.2} s ({:.1} MB), glb {:.2} s ({:.1} MB)",
        pov_time.as_secs_f64(),
        text.len() as f64 / 1e6,
        glb_time.as_secs_f64(),
        glb.len() as f64 / 1e6
    );
}

/// glTF export then scenetool's own importer: the polyhedra and triangles
/// come back with the same faces (corner positions, world space, to f32
/// precision), and the camera with the same eye and view direction.
#[test]
fn gltf_round_trip_through_the_importer_keeps_geometry_and_camera() {
    use scenetool::export::gltf::{self, GltfOptions};
    use scenetool::import::{ImportOptions, import_path};
    let mut moved = Object::new(
        matte(DVec3::ONE),
        Shape::Polyhedron(box_mesh(DVec3::new(-1.0, -0.5, -0.2), DVec3::new(0.5, 0.6, 0.7))),
    );
    moved.transform = Some(skew_matrix());
    let tri = Object::new(
        matte(DVec3::ONE),
        Shape::Triangle {
            vertices: [DVec3::new(1.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0), DVec3::new(1.5, 1.0, 0.0)],
        },
    );
    let original = scene(vec![moved, tri]);
    let corners = |s: &Scene| -> Vec<[i64; 9]> {
        let mut out = Vec::new();
        for o in &s.objects {
            let m = o.transform.unwrap_or(DMat4::IDENTITY);
            let faces: Vec<[DVec3; 3]> = match &o.shape {
                Shape::Polyhedron(p) => {
                    p.faces.iter().map(|f| f.map(|i| m.transform_point3(p.vertices[i as usize]))).collect()
                }
                Shape::Triangle { vertices } => vec![vertices.map(|v| m.transform_point3(v))],
                other => panic!("unexpected {}", other.type_name()),
            };
            for f in faces {
                // Rotate each face to start at its smallest corner, so the
                // comparison does not depend on where a face starts.
                let key = |v: DVec3| {
                    [(v.x * 1e4).round() as i64, (v.y * 1e4).round() as i64, (v.z * 1e4).round() as i64]
                };
                let k = [key(f[0]), key(f[1]), key(f[2])];
                let start = (0..3).min_by_key(|&i| k[i]).unwrap();
                let r: Vec<i64> = (0..3).flat_map(|j| k[(start + j) % 3]).collect();
                out.push(r.try_into().unwrap());
            }
        }
        out.sort();
        out
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("round.glb");
    std::fs::write(&path, gltf::export(&original, &GltfOptions::default()).unwrap().to_glb().unwrap())
        .unwrap();
    let imported = import_path(&path, &ImportOptions::default()).unwrap().scene;
    assert_eq!(corners(&imported), corners(&original));
    let eye = original.viewport.eye_world().unwrap();
    let back = imported.viewport.eye_world().unwrap();
    assert!((eye - back).length() < 1e-4, "eye {eye} came back as {back}");
    let view = |s: &Scene| (s.viewport.origin - s.viewport.eye_world().unwrap()).normalize();
    assert!(view(&original).dot(view(&imported)) > 0.9999);
}

/// Focal blur keeps the format's plane in focus: a checkered wall differs
/// least from its pinhole render when it lies on the focus plane (focus
/// distance beyond the view plane), also with an oblique eye.
#[test]
fn pov_focal_plane_is_the_formats() {
    let dir = tempfile::tempdir().unwrap();
    let wall = |z: f64| {
        let material = Material {
            ka: 1.0,
            kd: 0.0,
            ks: 0.0,
            texture_mapped: true,
            color: DVec3::ONE,
            ..Material::default()
        };
        let mut o = Object::new(material, Shape::Plane { point: DVec3::new(0.0, 0.0, z), normal: DVec3::Z });
        o.attributes.texture_scale = Some(16.0);
        o
    };
    for eye in [DVec3::new(0.0, 0.0, 5.0), DVec3::new(1.0, -0.5, 4.0)] {
        let mut diffs = Vec::new();
        for (i, wall_z) in [-1.5, -2.0, -2.5].into_iter().enumerate() {
            let mut s = scene(vec![wall(wall_z)]);
            s.ambient = DVec3::ONE;
            s.lights.clear();
            s.viewport.eye_vcs = eye;
            let pinhole = render_pov(dir.path(), &format!("pin-{i}"), &sdl(&s), &s, 64, 48);
            s.effects.depth_of_field = true;
            // f-number 0.5, focal length 1: a lens 2 units wide, focused 2
            // units beyond the view plane (z = -2).
            s.effects.aperture = 0.5;
            s.effects.focal_length = 1.0;
            s.effects.focus_distance = 2.0;
            s.effects.samples.lens = Some(19);
            let blurred = render_pov(dir.path(), &format!("dof-{i}"), &sdl(&s), &s, 64, 48);
            diffs.push(mean_abs_diff(&pinhole, &blurred));
        }
        println!("eye {eye}: mean differences at z = -1.5, -2, -2.5: {diffs:.2?}");
        assert!(
            diffs[1] < diffs[0] && diffs[1] < diffs[2],
            "eye {eye}: sharpest off the focus plane: {diffs:?}"
        );
        // In focus, only POV-Ray's sub-pixel jitter at square edges differs.
        assert!(diffs[1] < 6.0, "eye {eye}: wall on the focus plane differs by {}", diffs[1]);
    }
}

/// The lens is as wide as the format says (diameter f / N): the blur disc
/// of a small sphere far behind the focus plane has the RMS radius thin-lens
/// geometry predicts. POV-Ray's `aperture` is twice the lens diameter.
#[test]
fn pov_lens_diameter_is_the_formats() {
    use scenetool::crosscheck::povray::{self, PovRender};
    let dir = tempfile::tempdir().unwrap();
    let (ez, fd, depth, r) = (5.0, 2.0, 20.0, 0.6);
    let unlit = Material { ka: 1.0, kd: 0.0, ks: 0.0, color: DVec3::ONE, ..Material::default() };
    let mut s = scene(vec![sphere(DVec3::new(0.0, 0.0, -depth), r, unlit)]);
    s.background = DVec3::ZERO;
    s.ambient = DVec3::ONE;
    s.lights.clear();
    s.effects.depth_of_field = true;
    s.effects.aperture = 0.5;
    s.effects.focal_length = 1.0;
    s.effects.focus_distance = fd;
    s.effects.samples.lens = Some(400);
    let (w, h) = (128u32, 96u32);
    let exe = povray::find(None).expect("povray missing");
    let job = PovRender {
        executable: &exe,
        width: w,
        height: h,
        antialias: false,
        scene_dir: dir.path(),
        work_dir: dir.path(),
        name: "lens",
    };
    let img = povray::render(&s, &PovOptions::default(), &job).unwrap().0;
    let (mut total, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for (i, p) in img.pixels.iter().enumerate() {
        let v = p[0] as f64;
        total += v;
        sx += v * (i as u32 % w) as f64;
        sy += v * (i as u32 / w) as f64;
    }
    let (cx, cy) = (sx / total, sy / total);
    let mut m2 = 0.0;
    for (i, p) in img.pixels.iter().enumerate() {
        let (x, y) = ((i as u32 % w) as f64, (i as u32 / w) as f64);
        m2 += p[0] as f64 * ((x - cx).powi(2) + (y - cy).powi(2));
    }
    let rms = (m2 / total).sqrt();
    // Thin lens at the eye, focused at F = ez + fd: a point at distance P
    // spreads over D ez (1/F - 1/P) window units; the sphere itself covers
    // r ez / P. Both are discs; the RMS radius of a disc of radius R is
    // R / sqrt 2, and of the (convolved) pair sqrt((Rb^2 + Rs^2) / 2).
    let px_per_unit = w as f64 / s.viewport.width;
    let lens = s.effects.focal_length / s.effects.aperture;
    let blur = lens * ez * (1.0 / (ez + fd) - 1.0 / (ez + depth)) / 2.0 * px_per_unit;
    let own = r * ez / (ez + depth) * px_per_unit;
    let predicted = ((blur * blur + own * own) / 2.0).sqrt();
    println!("RMS blur radius {rms:.2} px, predicted {predicted:.2} px");
    assert!(
        (rms - predicted).abs() < 0.05 * predicted,
        "RMS blur radius {rms:.2} px, predicted {predicted:.2} px"
    );
}
