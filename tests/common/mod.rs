//! Scenes built in code for the export and cross-check tests, and a POV-Ray
//! runner. Shared by `tests/export.rs` and `tests/crosscheck.rs`.
#![allow(dead_code)]

use glam::{DMat4, DVec3};
use scenetool::scene::{Effects, Light, Material, Object, Scene, Shape, Viewport};
use std::path::{Path, PathBuf};
use std::process::Command;

pub fn effects() -> Effects {
    Effects { adaptive_threshold: 0.0, ..Effects::default() }
}

/// Looking down -z from (0, 0, 5) through a 4 x 3 window at the origin.
pub fn viewport() -> Viewport {
    Viewport {
        height: 3.0,
        width: 4.0,
        up: DVec3::Y,
        vpn: DVec3::Z,
        eye_vcs: DVec3::new(0.0, 0.0, 5.0),
        origin: DVec3::ZERO,
    }
}

pub fn matte(color: DVec3) -> Material {
    Material { ka: 0.2, kd: 0.7, ks: 0.0, kt: 0.0, specular_exponent: 10.0, color, ..Material::default() }
}

pub fn scene(objects: Vec<Object>) -> Scene {
    Scene {
        viewport: viewport(),
        effects: effects(),
        background: DVec3::new(0.1, 0.1, 0.3),
        ambient: DVec3::splat(0.5),
        lights: vec![Light {
            intensity: DVec3::splat(0.8),
            position: DVec3::new(3.0, 4.0, 6.0),
            radius: None,
        }],
        objects,
    }
}

pub fn sphere(center: DVec3, radius: f64, material: Material) -> Object {
    Object::new(material, Shape::Sphere { center, radius })
}

/// A box as a closed polyhedron (12 triangles, counter-clockwise outside).
pub fn box_mesh(min: DVec3, max: DVec3) -> scenetool::scene::Polyhedron {
    let v = |i: u32| {
        DVec3::new(
            if i & 1 == 0 { min.x } else { max.x },
            if i & 2 == 0 { min.y } else { max.y },
            if i & 4 == 0 { min.z } else { max.z },
        )
    };
    let vertices = (0..8).map(v).collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mut faces = Vec::new();
    for q in quads {
        faces.push([q[0], q[1], q[2]]);
        faces.push([q[0], q[2], q[3]]);
    }
    scenetool::scene::Polyhedron { vertices, faces }
}

/// An affine matrix with rotation, non-uniform scale, shear and translation,
/// so that a transposed or mis-ordered export is visibly wrong.
pub fn skew_matrix() -> DMat4 {
    DMat4::from_translation(DVec3::new(0.4, -0.2, -0.5))
        * DMat4::from_rotation_y(0.6)
        * DMat4::from_rotation_x(0.3)
        * DMat4::from_cols(
            glam::DVec4::new(1.2, 0.0, 0.0, 0.0),
            glam::DVec4::new(0.3, 0.8, 0.0, 0.0),
            glam::DVec4::new(0.0, 0.0, 1.0, 0.0),
            glam::DVec4::W,
        )
}

/// The POV-Ray executable: `SCENETOOL_POVRAY`, else `povray` on PATH.
pub fn povray() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("SCENETOOL_POVRAY") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join("povray")).find(|p| p.is_file())
}

/// Renders SDL text with POV-Ray at `w` x `h` using the exporter's
/// comparable options; returns 8-bit RGB pixels.
pub fn render_pov(dir: &Path, name: &str, sdl: &str, scene: &Scene, w: u32, h: u32) -> image::RgbImage {
    let povray = povray().expect("povray is not installed: run scripts/setup.d/povray.sh");
    let input = dir.join(format!("{name}.pov"));
    let output = dir.join(format!("{name}.png"));
    std::fs::write(&input, sdl).unwrap();
    let result = Command::new(povray)
        .arg(format!("+I{}", input.display()))
        .arg(format!("+O{}", output.display()))
        .args(scenetool::export::pov::command_line(scene, w, h, false))
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        result.status.success(),
        "povray failed on {name}: {}\n{}",
        String::from_utf8_lossy(&result.stderr),
        sdl
    );
    image::open(&output).unwrap().to_rgb8()
}

/// One of everything: every primitive, nested CSG, a transform, a mirror, a
/// glass sphere, soft shadows, depth of field and the blurred effects.
pub fn kitchen_sink() -> Scene {
    use scenetool::scene::{Csg, CsgOp};
    let matte_grey = matte(DVec3::splat(0.7));
    let mirror = Material { reflective: true, ks: 0.6, kd: 0.2, ..matte(DVec3::splat(0.9)) };
    let glass = Material {
        transparent: true,
        kt: 0.8,
        ks: 0.3,
        kd: 0.1,
        ka: 0.05,
        refractive_index: 1.5,
        specular_exponent: 50.0,
        ..matte(DVec3::ONE)
    };
    let mut transformed = Object::new(
        matte(DVec3::new(0.2, 0.7, 0.3)),
        Shape::Cuboid { min: DVec3::splat(-0.3), size: DVec3::splat(0.6) },
    );
    transformed.transform = Some(skew_matrix());
    let csg = Object::new(
        matte_grey.clone(),
        Shape::Csg(Box::new(Csg {
            op: CsgOp::Intersection,
            left: Object::new(
                matte_grey.clone(),
                Shape::Csg(Box::new(Csg {
                    op: CsgOp::Difference,
                    left: Object::new(
                        matte(DVec3::new(0.8, 0.2, 0.2)),
                        Shape::Cuboid { min: DVec3::new(1.0, -0.5, -0.5), size: DVec3::splat(1.0) },
                    ),
                    right: sphere(DVec3::new(1.5, 0.0, 0.5), 0.4, matte(DVec3::new(0.2, 0.2, 0.8))),
                })),
            ),
            right: Object::new(
                matte_grey.clone(),
                Shape::Polyhedron(box_mesh(DVec3::new(0.9, -0.4, -0.6), DVec3::new(2.1, 0.4, 0.6))),
            ),
        })),
    );
    let mut s = scene(vec![
        Object::new(matte_grey.clone(), Shape::Plane { point: DVec3::new(0.0, -1.0, 0.0), normal: DVec3::Y }),
        Object::new(
            matte(DVec3::new(0.9, 0.9, 0.2)),
            Shape::RectXz { x_min: -2.0, x_max: -1.0, z_min: -1.0, z_max: 0.0, y: -0.9 },
        ),
        Object::new(
            matte(DVec3::new(0.9, 0.4, 0.9)),
            Shape::Triangle {
                vertices: [
                    DVec3::new(-1.8, 0.5, -1.0),
                    DVec3::new(-1.0, 0.5, -1.0),
                    DVec3::new(-1.4, 1.3, -1.0),
                ],
            },
        ),
        Object::new(
            matte(DVec3::new(0.6, 0.6, 0.9)),
            // An ellipsoid x^2/0.25 + y^2/0.09 + z^2/0.25 = 1 around (0, 1, -1).
            Shape::Quadric {
                coefficients: [
                    4.0,
                    1.0 / 0.09,
                    4.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    -2.0 / 0.09,
                    8.0,
                    1.0 / 0.09 + 4.0 - 1.0,
                ],
            },
        ),
        sphere(DVec3::new(-0.8, -0.4, 0.3), 0.5, mirror),
        sphere(DVec3::new(0.3, -0.5, 1.0), 0.4, glass),
        transformed,
        csg,
    ]);
    // Textures and bumps on every kind of primitive: checker by default,
    // an image (`tex.png`, written by `write_texture`) on the sphere.
    for object in s.objects.iter_mut() {
        object.material.texture_mapped = true;
    }
    s.objects[4].attributes.texture = Some("tex.png".to_string());
    s.objects[6].material.bump_mapped = true;
    s.objects[0].attributes.texture_scale = Some(2.0);
    s.objects[0].material.bump_mapped = true;
    s.effects.soft_shadows = true;
    s.effects.depth_of_field = true;
    s.effects.aperture = 8.0;
    s.effects.focal_length = 0.5;
    s.effects.focus_distance = 1.0;
    s.effects.blurred_reflection = true;
    s.effects.samples.lens = Some(4);
    s.effects.samples.shadow = Some(4);
    s.lights.push(Light {
        intensity: DVec3::new(0.3, 0.3, 0.4),
        position: DVec3::new(-4.0, 3.0, 2.0),
        radius: Some(0.3),
    });
    // A zero radius keeps a point light even with soft shadows on.
    s.lights.push(Light {
        intensity: DVec3::splat(0.1),
        position: DVec3::new(0.0, 5.0, 0.0),
        radius: Some(0.0),
    });
    s
}

/// A 2 x 2 texture: red, green / blue, white (top row first).
pub fn write_texture(path: &Path) {
    let mut img = image::RgbImage::new(2, 2);
    img.put_pixel(0, 0, image::Rgb([255, 0, 0]));
    img.put_pixel(1, 0, image::Rgb([0, 255, 0]));
    img.put_pixel(0, 1, image::Rgb([0, 0, 255]));
    img.put_pixel(1, 1, image::Rgb([255, 255, 255]));
    img.save(path).unwrap();
}

/// Every `.scene` file under `dir`, recursively, sorted.
pub fn scene_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(d) = pending.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "scene") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}
