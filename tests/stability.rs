//! Numerical stability stress suite (issue 7). `docs/stability.md` says what
//! each test shows and with which tolerance. Run with
//!
//! ```text
//! cargo test --test stability
//! ```
//!
//! Sections: watertight meshes (1,000,000+ rays through the polyhedron BVH),
//! scale and translation invariance of a rendered image (no acne), edge
//! cases (grazing, tangent, badly scaled, degenerate, coplanar, starting on
//! a surface), and property tests of every intersection routine.

use glam::{DMat4, DVec3};
use proptest::prelude::*;
use scenetool::render::geometry::{Geom, Mesh, cuboid, plane, quadric, rect, sphere, triangle};
use scenetool::render::ray::Ray;
use scenetool::render::world::{Scratch, Surface, World};
use scenetool::render::{Image, RenderSettings, render};
use scenetool::scene::{Csg, CsgOp, Effects, Light, Material, Object, Polyhedron, Scene, Shape, Viewport};

// ---------------------------------------------------------------------------
// Helpers

/// Random cases from the renderer's own counter-based generator, seeded
/// per test (the suite must not depend on a seed that changes between runs).
struct Cases(scenetool::render::sampling::Rng);

impl Cases {
    fn new(seed: u64) -> Cases {
        Cases(scenetool::render::sampling::Rng::new(seed, 0, 0))
    }
    /// Uniform in [0, 1).
    fn f(&mut self) -> f64 {
        self.0.next_f64()
    }
    /// Uniform on the unit sphere.
    fn dir(&mut self) -> DVec3 {
        let z = 2.0 * self.f() - 1.0;
        let phi = std::f64::consts::TAU * self.f();
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

fn effects() -> Effects {
    Effects { adaptive_threshold: 0.0, ..Effects::default() }
}

/// A camera at `eye` looking along `-z` (up +y) at a `size x size` window
/// centred `dist` in front of it.
fn viewport(eye: DVec3, size: f64, dist: f64) -> Viewport {
    Viewport {
        height: size,
        width: size,
        up: DVec3::Y,
        vpn: DVec3::Z,
        eye_vcs: DVec3::new(0.0, 0.0, dist),
        origin: eye - DVec3::new(0.0, 0.0, dist),
    }
}

fn scene(viewport: Viewport, lights: Vec<Light>, objects: Vec<Object>) -> Scene {
    Scene {
        viewport,
        effects: effects(),
        background: DVec3::new(0.0, 0.0, 0.25),
        ambient: DVec3::splat(0.5),
        lights,
        objects,
    }
}

fn light(intensity: f64, position: DVec3) -> Light {
    Light { intensity: DVec3::splat(intensity), position, radius: None }
}

fn diffuse(color: DVec3) -> Material {
    Material {
        reflective: false,
        transparent: false,
        specular_exponent: 10.0,
        refractive_index: 1.0,
        ka: 0.2,
        kd: 0.6,
        ks: 0.3,
        kt: 0.0,
        texture_mapped: false,
        bump_mapped: false,
        color,
    }
}

fn glass() -> Material {
    Material {
        transparent: true,
        refractive_index: 1.5,
        ka: 0.05,
        kd: 0.1,
        ks: 0.2,
        kt: 0.8,
        ..diffuse(DVec3::ONE)
    }
}

fn mirror() -> Material {
    Material { reflective: true, ka: 0.05, kd: 0.1, ks: 0.8, ..diffuse(DVec3::new(0.9, 0.9, 1.0)) }
}

fn obj(material: Material, shape: Shape) -> Object {
    Object::new(material, shape)
}

fn xformed(material: Material, m: DMat4, shape: Shape) -> Object {
    Object { transform: Some(m), ..Object::new(material, shape) }
}

fn sphere_shape(c: DVec3, r: f64) -> Shape {
    Shape::Sphere { center: c, radius: r }
}

fn cuboid_shape(min: DVec3, size: DVec3) -> Shape {
    Shape::Cuboid { min, size }
}

/// Renders `scene` at `n x n` on one thread; asserts the NaN/Inf counter is
/// 0 and every pixel is finite.
fn render_checked(scene: &Scene, n: u32) -> Image {
    let (mut settings, _) = RenderSettings::for_scene(scene, Some(n), Some(n)).unwrap();
    settings.threads = Some(1);
    let r = render(scene, &settings, &|_| {}).unwrap();
    assert_eq!(r.stats.nonfinite_samples, 0, "NaN/Inf samples");
    assert!(r.image.pixels.iter().all(|p| p.iter().all(|c| c.is_finite())));
    r.image
}

/// The nearest hit of a world ray and its shading data.
fn hit(world: &World, o: DVec3, d: DVec3) -> Option<(f64, Surface)> {
    let ray = Ray::new(o, d);
    let mut scratch = Scratch::default();
    let h = world.intersect(&ray, 0.0, f64::INFINITY, &mut scratch)?;
    Some((h.t, world.surface(&ray, &h)))
}

fn world_of(objects: Vec<Object>) -> World {
    World::build(
        &scene(viewport(DVec3::new(0.0, 0.0, 10.0), 4.0, 2.0), vec![], objects),
        std::path::Path::new("."),
    )
    .unwrap()
}

fn assert_close(got: f64, want: f64, tol: f64, what: &str) {
    assert!((got - want).abs() <= tol, "{what}: got {got:e}, want {want:e} (tolerance {tol:e})");
}

fn assert_vec_close(got: DVec3, want: DVec3, tol: f64, what: &str) {
    assert!((got - want).abs().max_element() <= tol, "{what}: got {got}, want {want} (tolerance {tol:e})");
}

fn assert_unit(n: DVec3) {
    assert!((n.length() - 1.0).abs() < 1e-12, "normal {n} is not unit length");
}

// ---------------------------------------------------------------------------
// 1. Watertight triangles through the polyhedron BVH

/// An icosphere (icosahedron subdivided `levels` times), radius `r` around
/// `c`, counter-clockwise faces seen from outside.
fn icosphere(levels: u32, c: DVec3, r: f64) -> Polyhedron {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut m = |a: u32, b: u32, v: &mut Vec<DVec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) / 2.0).normalize());
                v.len() as u32 - 1
            })
        };
        let mut g = Vec::new();
        for [a, b, cc] in f {
            let ab = m(a, b, &mut v);
            let bc = m(b, cc, &mut v);
            let ca = m(cc, a, &mut v);
            g.extend([[a, ab, ca], [b, bc, ab], [cc, ca, bc], [ab, bc, ca]]);
        }
        f = g;
    }
    Polyhedron { vertices: v.iter().map(|p| c + r * *p).collect(), faces: f }
}

/// The mesh's vertices as the renderer stores them (rounded to `f32`), so
/// the aimed-at points lie exactly on the stored edges' lines.
fn f32_vertex(p: DVec3) -> DVec3 {
    DVec3::new(p.x as f32 as f64, p.y as f32 as f64, p.z as f32 as f64)
}

/// Outward unit normals of the faces of `p` (f32-rounded vertices) around
/// every vertex and every edge.
fn face_normals(p: &Polyhedron) -> Vec<DVec3> {
    p.faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| f32_vertex(p.vertices[i as usize]));
            (b - a).cross(c - a).normalize()
        })
        .collect()
}

/// A random unit direction `u` with `u . n > margin` for every `n` (by
/// rejection around their mean).
fn direction_facing(normals: &[DVec3], margin: f64, rng: &mut Cases) -> DVec3 {
    let mean = normals.iter().copied().sum::<DVec3>().normalize();
    loop {
        let u = (mean + 0.8 * rng.dir()).normalize();
        if normals.iter().all(|n| u.dot(*n) > margin) {
            return u;
        }
    }
}

/// 1,000,000+ rays aimed exactly at the shared edges and vertices of a
/// closed icosphere (320 faces), half from outside and half from inside,
/// through `Mesh::first` (the polyhedron's own BVH and the f32 watertight
/// test). From outside, each ray comes from the side that sees every face
/// at its target (at least 3 degrees off each face's plane; a ray through
/// a convex edge from other directions only grazes the ridge, and after
/// rounding to f32 may rightly miss); from inside, from anywhere within 0.8
/// of the radius. Every ray must hit at its target (relative 1e-5): 0
/// misses, 0 hits elsewhere.
#[test]
fn closed_mesh_edges_and_vertices_never_leak() {
    let c = DVec3::new(0.3125, -0.2, 0.1);
    let r = 1.7;
    let poly = icosphere(2, c, r);
    assert_eq!(poly.faces.len(), 320);
    let mesh = Mesh::new(&poly);
    let normals = face_normals(&poly);
    // Faces around each vertex and each edge.
    let mut around_vertex = vec![Vec::new(); poly.vertices.len()];
    let mut around_edge: std::collections::BTreeMap<(u32, u32), Vec<DVec3>> = Default::default();
    for (i, f) in poly.faces.iter().enumerate() {
        for k in 0..3 {
            around_vertex[f[k] as usize].push(normals[i]);
            let (a, b) = (f[k], f[(k + 1) % 3]);
            around_edge.entry((a.min(b), a.max(b))).or_default().push(normals[i]);
        }
    }
    assert_eq!(around_edge.len(), 480);
    assert!(around_edge.values().all(|n| n.len() == 2), "closed: every edge has two faces");
    let margin = 3f64.to_radians().sin();
    let mut rng = Cases::new(7);
    let (mut rays, mut misses, mut off_target) = (0u64, 0u64, 0u64);
    let mut shoot = |target: DVec3, facing: &[DVec3], rng: &mut Cases| {
        let o = target + rng.f().mul_add(5.0, 1.0) * direction_facing(facing, margin, rng);
        let o_in = c + 0.8 * r * rng.f().cbrt() * rng.dir();
        for o in [o, o_in] {
            let dist = (target - o).length();
            match mesh.first(o, (target - o) / dist, 0.0, f64::INFINITY) {
                None => misses += 1,
                Some((t, _)) if (t - dist).abs() > dist * 1e-5 => off_target += 1,
                _ => {}
            }
            rays += 1;
        }
    };
    for (&(a, b), facing) in &around_edge {
        let (a, b) = (f32_vertex(poly.vertices[a as usize]), f32_vertex(poly.vertices[b as usize]));
        for k in 0..700 {
            // Exactly on the edge's segment: the end points, and points along it.
            let s = if k < 2 { k as f64 } else { rng.f() };
            shoot(a + s * (b - a), facing, &mut rng);
        }
    }
    for (v, facing) in poly.vertices.iter().zip(&around_vertex) {
        for _ in 0..1140 {
            shoot(f32_vertex(*v), facing, &mut rng);
        }
    }
    println!("{rays} rays, {misses} misses, {off_target} off-target hits");
    assert!(rays >= 1_000_000, "{rays} rays");
    assert_eq!((misses, off_target), (0, 0), "misses and off-target hits of {rays} rays");
}

/// A fan of 96 triangles around one vertex (a shallow cone, apex up), hit
/// from above at the apex and along the shared spokes: 0 misses of 200,000
/// rays, each at its target.
#[test]
fn triangle_fan_around_one_vertex_never_leaks() {
    let apex = DVec3::new(0.1, 0.35, -0.2);
    let n = 96u32;
    let mut vertices = vec![apex];
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        vertices.push(DVec3::new(0.1 + 1.3 * a.cos(), -0.1 + 0.05 * (3.0 * a).sin(), -0.2 + 1.3 * a.sin()));
    }
    let faces: Vec<[u32; 3]> = (0..n).map(|k| [0, 1 + (k + 1) % n, 1 + k]).collect();
    let poly = Polyhedron { vertices, faces };
    let mesh = Mesh::new(&poly);
    let apex32 = f32_vertex(apex);
    let mut rng = Cases::new(11);
    let (mut rays, mut misses, mut off) = (0u64, 0u64, 0u64);
    for i in 0..200_000u32 {
        let target = if i % 2 == 0 {
            apex32
        } else {
            let k = (i / 2) % n;
            let rim = f32_vertex(poly.vertices[1 + k as usize]);
            apex32 + rng.f() * 0.999 * (rim - apex32)
        };
        // From above, within 60 degrees of vertical.
        let mut dir = rng.dir();
        dir.y = dir.y.abs().max(0.5);
        let o = target + 3.0 * dir.normalize();
        let dist = (target - o).length();
        rays += 1;
        match mesh.first(o, (target - o) / dist, 0.0, f64::INFINITY) {
            None => misses += 1,
            Some((t, _)) if (t - dist).abs() > 1e-5 * dist => off += 1,
            _ => {}
        }
    }
    assert_eq!((misses, off), (0, 0), "misses and off-target hits of {rays} rays");
}

// ---------------------------------------------------------------------------
// 2. The same scene at every scale and far from the origin: no acne

/// A scene with shadows, a mirror, glass, a cuboid, a triangle, a quadric
/// (a capped cylinder by CSG) and a polyhedron, every position and size
/// multiplied by `s` and then moved by `shift`.
fn test_scene(s: f64, shift: DVec3) -> Scene {
    let p = |x: f64, y: f64, z: f64| s * DVec3::new(x, y, z) + shift;
    let mut oct = Polyhedron {
        vertices: vec![DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z],
        faces: vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]],
    };
    for v in &mut oct.vertices {
        *v = p(-1.6 + 0.6 * v.x, 2.6 + 0.6 * v.y, -1.2 + 0.6 * v.z);
    }
    // x² + z² - r² around the vertical axis through (cx, cz), in world units.
    let (cx, cz, cr) = (shift.x + s * 2.6, shift.z + s * 0.6, s * 0.5);
    let cylinder = [1.0, 0.0, 1.0, 0.0, 0.0, 0.0, -2.0 * cx, 0.0, -2.0 * cz, cx * cx + cz * cz - cr * cr];
    let capped = obj(
        diffuse(DVec3::new(0.3, 0.8, 0.4)),
        Shape::Csg(Box::new(Csg {
            op: CsgOp::Intersection,
            left: obj(diffuse(DVec3::new(0.3, 0.8, 0.4)), Shape::Quadric { coefficients: cylinder }),
            right: obj(
                diffuse(DVec3::new(0.3, 0.8, 0.4)),
                cuboid_shape(p(1.5, 0.0, -0.5), s * DVec3::new(2.2, 1.2, 2.2)),
            ),
        })),
    );
    let vp = Viewport {
        height: 6.0 * s,
        width: 6.0 * s,
        up: DVec3::Y,
        vpn: DVec3::new(0.0, 0.25, 1.0),
        eye_vcs: DVec3::new(0.0, 0.0, 6.0 * s),
        origin: p(0.0, 1.6, 2.0),
    };
    scene(
        vp,
        vec![light(0.6, p(-4.0, 7.0, 5.0)), light(0.5, p(5.0, 4.0, 3.0))],
        vec![
            obj(
                diffuse(DVec3::new(0.8, 0.7, 0.6)),
                Shape::Plane { point: p(0.0, 0.0, 0.0), normal: DVec3::Y },
            ),
            obj(diffuse(DVec3::new(0.9, 0.2, 0.2)), sphere_shape(p(-0.6, 1.0, 0.0), s)),
            obj(mirror(), sphere_shape(p(1.3, 0.7, 1.2), 0.7 * s)),
            obj(glass(), sphere_shape(p(-0.9, 0.6, 2.2), 0.6 * s)),
            obj(
                diffuse(DVec3::new(0.2, 0.3, 0.9)),
                cuboid_shape(p(-3.4, 0.0, -1.0), s * DVec3::new(1.2, 1.6, 1.2)),
            ),
            obj(
                diffuse(DVec3::new(0.9, 0.9, 0.2)),
                Shape::Triangle { vertices: [p(0.4, 0.0, -2.5), p(2.8, 0.0, -2.5), p(1.6, 2.4, -2.5)] },
            ),
            obj(diffuse(DVec3::new(0.7, 0.4, 0.9)), Shape::Polyhedron(oct)),
            capped,
        ],
    )
}

fn u8s(image: &Image) -> Vec<[i32; 3]> {
    image.pixels.iter().map(|p| p.map(|c| scenetool::render::film::to_u8(c) as i32)).collect()
}

/// Pixels of `reference` next to a discontinuity (an object, shadow or
/// reflection edge): some 8-neighbour differs by more than 16/255.
fn edge_mask(reference: &[[i32; 3]], w: usize, h: usize) -> Vec<bool> {
    let mut mask = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let p = reference[y * w + x];
            for (dx, dy) in [(-1i64, -1i64), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    continue;
                }
                let q = reference[ny as usize * w + nx as usize];
                if (0..3).any(|k| (p[k] - q[k]).abs() > 16) {
                    mask[y * w + x] = true;
                }
            }
        }
    }
    mask
}

/// The scene at scale 1e-4, 1 and 1e5, and moved 1e5 from the origin in
/// every axis, gives the same 8-bit image within 1/255 on every pixel that
/// is not next to an edge; on edge pixels (at most 25% of the image) the
/// change stays under 2% of the pixels. A lit floor pixel equals its closed
/// form (no acne at scale 1).
#[test]
fn scaled_and_translated_scenes_render_the_same() {
    let n = 96u32;
    let (w, h) = (n as usize, n as usize);
    let reference = u8s(&render_checked(&test_scene(1.0, DVec3::ZERO), n));
    let mask = edge_mask(&reference, w, h);
    let edge_pixels = mask.iter().filter(|&&m| m).count();
    assert!(edge_pixels * 4 < w * h, "{edge_pixels} edge pixels: the scene is too busy for this test");

    // No acne at scale 1: the bottom-left floor pixel sees the floor lit by
    // both lights (nothing stands between), so its value is ka Ia C plus
    // the two Lambert and Phong terms, computed here from the geometry.
    let sc = test_scene(1.0, DVec3::ZERO);
    let cam = World::build(&sc, std::path::Path::new(".")).unwrap().camera;
    let ray = cam.pixel_ray(2, n - 3, n, n);
    let t = -ray.o.y / ray.d.y;
    let q = ray.o + t * ray.d;
    let m = diffuse(DVec3::new(0.8, 0.7, 0.6));
    let mut want = m.ka * 0.5 * m.color;
    for l in &sc.lights {
        let to = (l.position - q).normalize();
        let ndl = to.y;
        let r = 2.0 * ndl * DVec3::Y - to;
        want += l.intensity * (m.kd * ndl * m.color + DVec3::splat(m.ks * r.dot(-ray.d).max(0.0).powf(10.0)));
    }
    let got = reference[(n as usize - 3) * w + 2];
    for k in 0..3 {
        let e = scenetool::render::film::to_u8(want[k] as f32) as i32;
        assert!((got[k] - e).abs() <= 1, "floor pixel channel {k}: {} vs closed form {e}", got[k]);
    }

    for (s, shift) in [(1e-4, DVec3::ZERO), (1e5, DVec3::ZERO), (1.0, DVec3::splat(1e5))] {
        let image = u8s(&render_checked(&test_scene(s, shift), n));
        let mut bad = 0;
        let mut bad_edge = 0;
        for i in 0..w * h {
            let diff = (0..3).map(|k| (image[i][k] - reference[i][k]).abs()).max().unwrap();
            if diff > 1 {
                if mask[i] {
                    bad_edge += 1;
                } else {
                    bad += 1;
                }
            }
        }
        println!(
            "scale {s:e}, shift {shift}: {bad_edge} of {edge_pixels} edge pixels differ by more than 1/255"
        );
        assert_eq!(bad, 0, "scale {s:e}, shift {shift}: {bad} non-edge pixels differ by more than 1/255");
        assert!(bad_edge * 50 < w * h, "scale {s:e}, shift {shift}: {bad_edge} edge pixels differ");
    }
}

// ---------------------------------------------------------------------------
// 3. Edge cases: each one a closed-form answer, no NaN, no panic

/// A small render of `objects` seen from `eye` (looking along -z), with a
/// light at the eye.
fn render_around(objects: Vec<Object>, eye: DVec3, size: f64) -> Image {
    let sc = scene(viewport(eye, size, size), vec![light(0.8, eye)], objects);
    render_checked(&sc, 33)
}

/// Rays tangent to a sphere touch it at the tangent point; rays 1e-9 inside
/// the tangent hit twice, 2 sqrt(2e-9) apart; 1e-9 outside miss.
#[test]
fn grazing_and_nearly_tangent_rays_at_a_sphere() {
    let (c, r) = (DVec3::ZERO, 1.0);
    assert_eq!(sphere::line(c, r, DVec3::new(-5.0, 1.0, 0.0), DVec3::X), Some((5.0, 5.0)));
    for eps in [1e-9, 1e-12] {
        let y: f64 = 1.0 - eps;
        let half = (1.0 - y * y).sqrt();
        let (t0, t1) = sphere::line(c, r, DVec3::new(-5.0, y, 0.0), DVec3::X).unwrap();
        assert_close(t0, 5.0 - half, 1e-13, "near root");
        assert_close(t1, 5.0 + half, 1e-13, "far root");
        assert!(sphere::line(c, r, DVec3::new(-5.0, 1.0 + eps, 0.0), DVec3::X).is_none());
    }
    // Through the world: the tangent point and its normal.
    let world = world_of(vec![obj(diffuse(DVec3::ONE), sphere_shape(DVec3::new(0.5, -0.25, 2.0), 1.5))]);
    let (t, s) = hit(&world, DVec3::new(-4.5, 1.25, 2.0), DVec3::X).unwrap();
    assert_close(t, 5.0, 1e-9, "tangent t");
    assert_vec_close(s.p, DVec3::new(0.5, 1.25, 2.0), 1e-9, "tangent point");
    assert_vec_close(s.n, DVec3::Y, 1e-6, "tangent normal");
    assert_unit(s.n);
    // A render whose silhouette pixels are all grazing.
    let img = render_around(
        vec![obj(diffuse(DVec3::ONE), sphere_shape(DVec3::ZERO, 1.0))],
        DVec3::new(0.0, 0.0, 5.0),
        2.0,
    );
    assert_ne!(img.get(16, 16), [0.0, 0.0, 0.25], "the centre pixel sees the sphere");
}

/// A ray along a cuboid's edge, through its corner, in the plane of a face,
/// and 1e-12 beside the edge.
#[test]
fn grazing_rays_at_cuboid_edges() {
    let (min, max) = (DVec3::ZERO, DVec3::ONE);
    // Along the edge y = 1, z = 1: enters at the x = 0 face.
    let ((t0, f0), (t1, f1)) = cuboid::line(min, max, DVec3::new(-2.0, 1.0, 1.0), DVec3::X).unwrap();
    assert_eq!((t0, f0, t1, f1), (2.0, 0, 3.0, 1));
    // In the plane of the top face.
    let ((t0, f0), _) = cuboid::line(min, max, DVec3::new(-1.0, 1.0, 0.5), DVec3::X).unwrap();
    assert_eq!((t0, f0), (1.0, 0));
    // 1e-12 above the edge: a miss.
    assert!(cuboid::line(min, max, DVec3::new(-2.0, 1.0 + 1e-12, 1.0), DVec3::X).is_none());
    // Exactly through the corner (0, 0, 0) along the diagonal.
    let d = DVec3::ONE.normalize();
    let ((t0, _), (t1, _)) = cuboid::line(min, max, -DVec3::ONE, d).unwrap();
    assert_close(t0, 3f64.sqrt(), 1e-15, "corner entry");
    assert_close(t1, 2.0 * 3f64.sqrt(), 1e-15, "corner exit");
    // Through the world, at a corner: the point is the corner, the normal
    // one of the three face normals, unit.
    let world = world_of(vec![obj(diffuse(DVec3::ONE), cuboid_shape(min, DVec3::ONE))]);
    let (t, s) = hit(&world, -DVec3::ONE, d).unwrap();
    assert_close(t, 3f64.sqrt(), 1e-15, "corner t");
    assert_vec_close(s.p, DVec3::ZERO, 1e-15, "corner point");
    assert!([-DVec3::X, -DVec3::Y, -DVec3::Z].contains(&s.n), "corner normal {}", s.n);
    // Looking straight at an edge: half the image column sees each face.
    let img = render_around(
        vec![xformed(
            diffuse(DVec3::ONE),
            DMat4::from_rotation_y(std::f64::consts::FRAC_PI_4),
            cuboid_shape(-DVec3::splat(0.5), DVec3::ONE),
        )],
        DVec3::new(0.0, 0.0, 5.0),
        2.0,
    );
    let (left, right) = (img.get(15, 16), img.get(17, 16));
    assert_ne!(left, [0.0, 0.0, 0.25], "the box is in view");
    for k in 0..3 {
        assert!((left[k] - right[k]).abs() < 1e-6, "the two faces at 45 degrees shade alike");
    }
}

/// Quadrics: a tangent ray at a cylinder, a nearly tangent one, a ray lying
/// in the cylinder's surface, and a ray through a cone's apex (zero
/// gradient: the normal falls back to facing the ray).
#[test]
fn grazing_rays_at_quadrics() {
    let cyl = [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];
    assert_eq!(quadric::first(&cyl, DVec3::new(-5.0, 1.0, 3.0), DVec3::X, 0.0, f64::INFINITY), Some(5.0));
    let y: f64 = 1.0 - 1e-9;
    let t = quadric::first(&cyl, DVec3::new(-5.0, y, 0.0), DVec3::X, 0.0, f64::INFINITY).unwrap();
    // b² - 4ac cancels here (digits lost ~ 1e-6 relative of the root gap).
    assert_close(t, 5.0 - (1.0 - y * y).sqrt(), 1e-10, "nearly tangent cylinder");
    assert_eq!(quadric::first(&cyl, DVec3::new(-5.0, 1.0 + 1e-9, 0.0), DVec3::X, 0.0, f64::INFINITY), None);
    // Lying in the surface, parallel to the axis: no crossing.
    assert_eq!(quadric::line(&cyl, DVec3::new(1.0, 0.0, -5.0), DVec3::Z), quadric::Inside::None);
    // Through the apex of x² + y² - z² = 0 along its axis: a double root.
    let cone = [1.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let world = world_of(vec![obj(diffuse(DVec3::ONE), Shape::Quadric { coefficients: cone })]);
    let (t, s) = hit(&world, DVec3::new(0.0, 0.0, 5.0), -DVec3::Z).unwrap();
    assert_eq!(t, 5.0);
    assert_eq!(s.n, DVec3::Z, "zero gradient at the apex: the normal faces the ray");
    // Head-on render of the cone: the centre pixel's ray passes the apex.
    let img = render_around(
        vec![obj(diffuse(DVec3::ONE), Shape::Quadric { coefficients: cone })],
        DVec3::new(0.0, 0.0, 5.0),
        2.0,
    );
    assert_ne!(img.get(16, 16), [0.0, 0.0, 0.25]);
}

/// The ellipsoid 1e-6 x² + y² + 1e6 z² = 1 (coefficients over 12 orders of
/// magnitude; semi-axes 1e3, 1, 1e-3): exact hits along each axis, and the
/// centre pixel of a head-on render equals ka Ia C + Il (kd C + ks).
#[test]
fn quadric_with_coefficients_over_twelve_orders() {
    let q = [1e-6, 1.0, 1e6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];
    let inf = f64::INFINITY;
    assert_close(quadric::first(&q, DVec3::new(-2e3, 0.0, 0.0), DVec3::X, 0.0, inf).unwrap(), 1e3, 1e-9, "x");
    assert_close(
        quadric::first(&q, DVec3::new(0.0, -3.0, 0.0), DVec3::Y, 0.0, inf).unwrap(),
        2.0,
        1e-12,
        "y",
    );
    assert_close(
        quadric::first(&q, DVec3::new(0.0, 0.0, -1.0), DVec3::Z, 0.0, inf).unwrap(),
        1.0 - 1e-3,
        1e-15,
        "z",
    );
    let m = diffuse(DVec3::new(0.6, 0.5, 0.4));
    let world = world_of(vec![obj(m.clone(), Shape::Quadric { coefficients: q })]);
    let (t, s) = hit(&world, DVec3::new(0.3, 0.2, 5.0), -DVec3::Z).unwrap();
    // z at (0.3, 0.2): sqrt((1 - 0.09e-6 - 0.04) / 1e6).
    let z = ((1.0 - 0.09e-6 - 0.04) / 1e6f64).sqrt();
    assert_close(t, 5.0 - z, 1e-12, "off-axis t");
    assert_unit(s.n);
    let img = render_around(
        vec![obj(m.clone(), Shape::Quadric { coefficients: q })],
        DVec3::new(0.0, 0.0, 5.0),
        2.0,
    );
    let want = m.ka * 0.5 * m.color + 0.8 * (m.kd * m.color + DVec3::splat(m.ks));
    let got = img.get(16, 16);
    for k in 0..3 {
        assert_close(got[k] as f64, want[k], 1e-5, "centre pixel");
    }
}

/// Triangles of area 1e-12 (a tiny one and a long sliver) are hit where
/// they are and missed beside; a zero-area triangle is never hit. Both the
/// f64 triangle and the f32 polyhedron path.
#[test]
fn nearly_degenerate_triangles() {
    let tiny = [DVec3::ZERO, DVec3::new(1e-6, 0.0, 0.0), DVec3::new(0.0, 2e-6, 0.0)];
    let sliver = [DVec3::ZERO, DVec3::X, DVec3::new(0.5, 2e-12, 0.0)];
    let flat = [DVec3::ZERO, DVec3::X, DVec3::new(0.5, 0.0, 0.0)];
    for (v, area) in [(tiny, 1e-12), (sliver, 1e-12)] {
        assert_close((v[1] - v[0]).cross(v[2] - v[0]).length() / 2.0, area, 1e-24, "area");
    }
    let inside = [DVec3::new(2e-7, 4e-7, 1.0), DVec3::new(0.5, 1e-12, 1.0)];
    let outside = [DVec3::new(1e-6, 1e-6, 1.0), DVec3::new(0.5, 3e-12, 1.0)];
    for (k, v) in [tiny, sliver].iter().enumerate() {
        let g = Geom::Triangle { v: *v };
        assert_eq!(g.first(&[], inside[k], -DVec3::Z, 0.0, f64::INFINITY).map(|h| h.0), Some(1.0));
        assert_eq!(g.first(&[], outside[k], -DVec3::Z, 0.0, f64::INFINITY), None);
        // The polyhedron path (f32): the same answers.
        let mesh = Mesh::new(&Polyhedron { vertices: v.to_vec(), faces: vec![[0, 1, 2]] });
        assert_eq!(mesh.first(inside[k], -DVec3::Z, 0.0, f64::INFINITY).map(|h| h.0), Some(1.0));
        assert_eq!(mesh.first(outside[k], -DVec3::Z, 0.0, f64::INFINITY), None);
        let world = world_of(vec![obj(diffuse(DVec3::ONE), Shape::Triangle { vertices: *v })]);
        let (_, s) = hit(&world, inside[k], -DVec3::Z).unwrap();
        assert_vec_close(s.n.abs(), DVec3::Z, 1e-12, "sliver normal");
    }
    let g = Geom::Triangle { v: flat };
    for o in [DVec3::new(0.25, 0.0, 1.0), DVec3::new(0.5, 0.0, 0.0)] {
        for d in [-DVec3::Z, DVec3::X, DVec3::new(1.0, 0.0, -1.0).normalize()] {
            assert_eq!(g.first(&[], o, d, 0.0, f64::INFINITY), None);
        }
    }
    // Render: slivers and a flat triangle in front of a wall; the flat one
    // is invisible, nothing is NaN.
    let img = render_around(
        vec![
            obj(diffuse(DVec3::ONE), Shape::Triangle { vertices: sliver }),
            obj(diffuse(DVec3::ONE), Shape::Triangle { vertices: tiny }),
            obj(
                diffuse(DVec3::ONE),
                Shape::Triangle { vertices: [DVec3::ZERO, DVec3::X, DVec3::new(2.0, 0.0, 0.0)] },
            ),
            obj(
                diffuse(DVec3::ONE),
                Shape::Polyhedron(Polyhedron { vertices: sliver.to_vec(), faces: vec![[0, 1, 2]] }),
            ),
        ],
        DVec3::new(0.5, 0.0123, 5.0),
        2.0,
    );
    assert!(img.pixels.iter().all(|p| *p == [0.0, 0.0, 0.25]), "sub-pixel slivers cover no pixel centre");
}

/// Transforms with scale 1e-6 and 1e6 and a strong shear: exact world t,
/// points on the world surface, normals by the inverse transpose.
#[test]
fn extreme_scales_and_shear() {
    let m = diffuse(DVec3::ONE);
    let unit = sphere_shape(DVec3::ZERO, 1.0);
    // Scale 1e-6, moved to (3, 0, 0).
    let small = DMat4::from_translation(DVec3::new(3.0, 0.0, 0.0)) * DMat4::from_scale(DVec3::splat(1e-6));
    let world = world_of(vec![xformed(m.clone(), small, unit.clone())]);
    let (t, s) = hit(&world, DVec3::new(3.0, 0.0, -1.0), DVec3::Z).unwrap();
    assert_close(t, 1.0 - 1e-6, 1e-15, "scale 1e-6 t");
    assert_vec_close(s.n, -DVec3::Z, 1e-12, "scale 1e-6 normal");
    assert!(s.eps > 0.0 && s.eps < 1e-9, "the offset ({:e}) is below the object's size", s.eps);
    // Scale 1e6.
    let big = DMat4::from_scale(DVec3::splat(1e6));
    let world = world_of(vec![xformed(m.clone(), big, unit.clone())]);
    let (t, s) = hit(&world, DVec3::new(0.0, 0.0, -3e6), DVec3::Z).unwrap();
    assert_close(t, 2e6, 1e-9, "scale 1e6 t");
    assert_vec_close(s.p, DVec3::new(0.0, 0.0, -1e6), 1e-9, "scale 1e6 point");
    // Shear x += 100 y: the vertical line x = 0 meets the sphere where the
    // object point (-100 y, y, 0) has length 1: y = ±1/sqrt(10001).
    let shear = DMat4::from_cols_array(&[
        1.0, 0.0, 0.0, 0.0, 100.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ]);
    let world = world_of(vec![xformed(m.clone(), shear, unit.clone())]);
    let (t, s) = hit(&world, DVec3::new(0.0, -5.0, 0.0), DVec3::Y).unwrap();
    let y = -1.0 / 10001f64.sqrt();
    assert_close(t, 5.0 + y, 1e-14, "shear t");
    // Object normal (-100 y, y, 0); inverse transpose gives (-100 y, 10001 y, 0).
    let want = DVec3::new(-100.0 * y, 10001.0 * y, 0.0).normalize();
    assert_vec_close(s.n, want, 1e-12, "shear normal");
    assert_unit(s.n);
    // Shear and 1e6 scale together, rendered: no NaN, the centre is hit.
    let both = DMat4::from_scale(DVec3::new(1e6, 1e-6, 1.0)) * shear;
    for (mat, eye, size) in [
        (small, DVec3::new(3.0, 0.0, 1e-5), 4e-6),
        (big, DVec3::new(0.0, 0.0, 5e6), 4e6),
        (shear, DVec3::new(0.0, 0.0, 5.0), 4.0),
        (both, DVec3::new(0.0, 0.0, 5.0), 4.0),
    ] {
        let img = render_around(vec![xformed(m.clone(), mat, unit.clone())], eye, size);
        assert_ne!(img.get(16, 16), [0.0, 0.0, 0.25], "the centre pixel sees the object");
    }
}

/// Two boxes sharing a face, united: one interval along a ray through the
/// shared face; a ray starting inside leaves at the far end, not at the
/// shared face; a glass union renders exactly like the one box it equals.
#[test]
fn coplanar_csg_faces() {
    let union = |m: Material| {
        obj(
            m.clone(),
            Shape::Csg(Box::new(Csg {
                op: CsgOp::Union,
                left: obj(m.clone(), cuboid_shape(DVec3::new(-1.0, -0.5, -0.5), DVec3::ONE)),
                right: obj(m.clone(), cuboid_shape(DVec3::new(0.0, -0.5, -0.5), DVec3::ONE)),
            })),
        )
    };
    let world = world_of(vec![union(glass())]);
    let ray = Ray::new(DVec3::new(-3.0, 0.1, 0.2), DVec3::X);
    let mut scratch = Scratch::default();
    let (a, b) = world.csg_intervals(0, &ray, &mut scratch);
    let got: Vec<(f64, f64)> = scratch.csg.arena[a..b].iter().map(|i| (i.t0, i.t1)).collect();
    assert_eq!(got, vec![(2.0, 4.0)]);
    let (t, _) = hit(&world, DVec3::new(-0.5, 0.1, 0.2), DVec3::X).unwrap();
    assert_eq!(t, 1.5, "from inside, the exit is the far face");
    // A ray lying in the shared face plane.
    let (t, _) = hit(&world, DVec3::new(0.0, -2.0, 0.1), DVec3::Y).unwrap();
    assert_eq!(t, 1.5);
    // Seen obliquely through glass: the union and the single box agree.
    let one_box = obj(glass(), cuboid_shape(DVec3::new(-1.0, -0.5, -0.5), DVec3::new(2.0, 1.0, 1.0)));
    let floor = obj(
        diffuse(DVec3::new(0.9, 0.5, 0.2)),
        Shape::Plane { point: DVec3::new(0.0, -0.5, 0.0), normal: DVec3::Y },
    );
    let vp = Viewport { vpn: DVec3::new(0.3, 0.4, 1.0), ..viewport(DVec3::new(1.2, 1.5, 4.0), 3.0, 3.0) };
    let lights = vec![light(0.7, DVec3::new(2.0, 4.0, 3.0))];
    let a = render_checked(&scene(vp.clone(), lights.clone(), vec![union(glass()), floor.clone()]), 48);
    let b = render_checked(&scene(vp, lights, vec![one_box, floor]), 48);
    let differ = a.pixels.iter().zip(&b.pixels).filter(|(x, y)| x != y).count();
    assert_eq!(differ, 0, "{differ} pixels differ between the union and the single box");
}

/// Rays that start exactly on a surface: the surface at t = 0 is not hit;
/// the far side is. A camera whose eye lies on a sphere, looking in, sees
/// the inside lit by a light at the centre (a self-hit at t = 0 would see
/// the outside face, unlit).
#[test]
fn rays_starting_on_a_surface() {
    let inf = f64::INFINITY;
    let o = DVec3::new(0.0, 0.0, -1.0);
    let world = world_of(vec![obj(diffuse(DVec3::ONE), sphere_shape(DVec3::ZERO, 1.0))]);
    assert_eq!(hit(&world, o, DVec3::Z).map(|h| h.0), Some(2.0));
    assert!(hit(&world, o, -DVec3::Z).is_none());
    let g = Geom::Plane { p: DVec3::ZERO, n: DVec3::Y };
    assert_eq!(
        g.first(&[], DVec3::new(3.0, 0.0, 1.0), DVec3::new(0.0, -1.0, 1.0).normalize(), 0.0, inf),
        None
    );
    let g = Geom::Cuboid { min: DVec3::ZERO, max: DVec3::ONE };
    assert_eq!(g.first(&[], DVec3::new(0.5, 1.0, 0.5), -DVec3::Y, 0.0, inf), Some((1.0, 2)));
    let cyl = [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];
    assert_eq!(quadric::first(&cyl, DVec3::new(1.0, 0.0, 0.0), -DVec3::X, 0.0, inf), Some(2.0));
    let tri = Geom::Triangle { v: [DVec3::ZERO, DVec3::X, DVec3::Y] };
    assert_eq!(tri.first(&[], DVec3::new(0.25, 0.25, 0.0), DVec3::Z, 0.0, inf), None);
    // A polyhedron (f32): from a point on a face, inwards, the hit is the
    // far side, not the face it starts on.
    let ico = icosphere(1, DVec3::ZERO, 1.0);
    let mesh = Mesh::new(&ico);
    let f = ico.faces[3];
    let centroid = (f32_vertex(ico.vertices[f[0] as usize])
        + f32_vertex(ico.vertices[f[1] as usize])
        + f32_vertex(ico.vertices[f[2] as usize]))
        / 3.0;
    let (t, _) = mesh.first(centroid, -centroid.normalize(), 0.0, inf).unwrap();
    assert!(t > 1.5, "from a face inwards: t = {t}");
    // The eye on the sphere.
    let m = diffuse(DVec3::new(0.5, 0.6, 0.7));
    let sc = scene(
        viewport(DVec3::new(0.0, 0.0, 1.0), 0.5, 0.5),
        vec![light(0.8, DVec3::ZERO)],
        vec![obj(m.clone(), sphere_shape(DVec3::ZERO, 1.0))],
    );
    let img = render_checked(&sc, 33);
    let want = m.ka * 0.5 * m.color + 0.8 * (m.kd * m.color + DVec3::splat(m.ks));
    let got = img.get(16, 16);
    for k in 0..3 {
        assert_close(got[k] as f64, want[k], 1e-6, "inside of the sphere, opposite the eye");
    }
}

// ---------------------------------------------------------------------------
// 4. Property tests: every intersection routine

/// The first sign change of `f` over `(lo, hi)` found by sampling `n` points,
/// refined by bisection; `None` when the samples show none. Samples where
/// `|f|` is below `tiny` count as no sign (grazing touches are not
/// brute-force crossings).
fn first_crossing(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize, tiny: f64) -> Option<f64> {
    let mut prev_t = lo;
    let mut prev = f(lo);
    for k in 1..=n {
        let t = lo + (hi - lo) * k as f64 / n as f64;
        let v = f(t);
        if prev.abs() > tiny && v.abs() > tiny && (prev < 0.0) != (v < 0.0) {
            let (mut a, mut b) = (prev_t, t);
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if (f(m) < 0.0) == (prev < 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Some(0.5 * (a + b));
        }
        prev_t = t;
        prev = v;
    }
    None
}

fn vec3(r: std::ops::Range<f64>) -> impl Strategy<Value = DVec3> {
    (r.clone(), r.clone(), r).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn unit_dir() -> impl Strategy<Value = DVec3> {
    vec3(-1.0..1.0).prop_filter("non-zero", |v| v.length() > 0.1).prop_map(|v| v.normalize())
}

/// The checks shared by the solid primitives: `t` (if any) has the implicit
/// function ~0 at the point, and no brute-force crossing comes before it;
/// when brute force finds a crossing, the routine found one no later.
fn check_solid(f: impl Fn(DVec3) -> f64 + Copy, o: DVec3, d: DVec3, t: Option<f64>, scale: f64, grad: f64) {
    let along = |s: f64| f(o + s * d);
    let bf = first_crossing(along, 0.0, 40.0, 4000, 1e-9 * grad * scale);
    if let Some(t) = t {
        let dist = f(o + t * d).abs() / grad;
        assert!(dist <= 1e-9 * scale, "hit {t} is {dist:e} off the surface");
        if let Some(b) = bf {
            assert!(b >= t - 1e-7 * scale, "brute force crossing {b} before the hit {t}");
        }
    }
    if let Some(b) = bf {
        let t = t.unwrap_or_else(|| panic!("missed a crossing at {b}"));
        assert!(t <= b + 1e-7 * scale, "hit {t} after the brute force crossing {b}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn prop_sphere(c in vec3(-3.0..3.0), r in 0.05f64..3.0, o in vec3(-10.0..10.0), d in unit_dir(), aim in any::<bool>()) {
        // Half of the rays are aimed at the sphere (so hits are common).
        let d = if aim { (c + 0.7 * r * d - o).normalize() } else { d };
        let t = sphere::line(c, r, o, d).and_then(|(t0, t1)| [t0, t1].into_iter().find(|&t| t > 0.0));
        check_solid(|p| (p - c).length() - r, o, d, t, 10.0, 1.0);
    }

    #[test]
    fn prop_cuboid(min in vec3(-3.0..3.0), size in vec3(0.05..3.0), o in vec3(-10.0..10.0), d in unit_dir(), aim in any::<bool>()) {
        let max = min + size;
        let d = if aim { ((min + max) / 2.0 + 0.45 * size * d - o).normalize() } else { d };
        let t = cuboid::line(min, max, o, d).and_then(|(e0, e1)| [e0.0, e1.0].into_iter().find(|&t| t > 0.0));
        // Signed distance of a box (max-norm form, exact on the surface).
        let f = |p: DVec3| ((p - (min + max) / 2.0).abs() - size / 2.0).max_element();
        check_solid(f, o, d, t, 10.0, 1.0);
    }

    #[test]
    fn prop_quadric(
        k in prop::array::uniform10(-2.0f64..2.0), o in vec3(-6.0..6.0), d in unit_dir(),
    ) {
        let q = k;
        let t = quadric::first(&q, o, d, 0.0, f64::INFINITY);
        let g = |p: DVec3| quadric::gradient(&q, p).length().max(1e-3);
        let f = |p: DVec3| quadric::value(&q, p);
        // Distance to the surface ~ |f| / |grad f| at the hit.
        if let Some(t) = t {
            let p = o + t * d;
            let scale = 1.0 + p.length() * p.length() + o.length() * o.length();
            prop_assert!(f(p).abs() <= 1e-9 * scale * (1.0 + g(p)), "value {:e} at t {t}", f(p));
        }
        // Minimal: no brute-force crossing before t; a crossing found means a hit no later.
        let bf = first_crossing(|s| f(o + s * d), 0.0, 20.0, 4000, 1e-9);
        if let (Some(t), Some(b)) = (t, bf) {
            prop_assert!(b >= t - 1e-6 * (1.0 + t), "crossing {b} before hit {t}");
        }
        if let Some(b) = bf {
            prop_assert!(t.is_some_and(|t| t <= b + 1e-6 * (1.0 + b)), "crossing {b}, hit {t:?}");
        }
    }

    #[test]
    fn prop_plane_and_rect(p in vec3(-3.0..3.0), n in unit_dir(), o in vec3(-10.0..10.0), d in unit_dir(),
                           x in (-3.0f64..0.0, 0.1f64..3.0), z in (-3.0f64..0.0, 0.1f64..3.0)) {
        let inf = f64::INFINITY;
        if let Some(t) = plane::crossing(p, n, o, d, -inf, inf) {
            prop_assert!(t.is_finite());
            prop_assert!((o + t * d - p).dot(n).abs() <= 1e-12 * (1.0 + t.abs()) * 20.0);
            // The only candidate of a plane is the sign change of its distance.
            let side0 = (o - p).dot(n);
            prop_assert!(t > 0.0 || side0 * d.dot(n) >= 0.0);
            // Ahead of the origin, the sign shortcut agrees with the quotient.
            prop_assert_eq!(plane::crossing(p, n, o, d, 0.0, inf), (t > 0.0).then_some(t));
        } else {
            prop_assert_eq!(d.dot(n), 0.0);
        }
        let (xr, zr) = ([x.0, x.0 + x.1], [z.0, z.0 + z.1]);
        let y = p.y;
        match rect::line(xr, zr, y, o, d) {
            Some(t) => {
                let q = o + t * d;
                prop_assert!((q.y - y).abs() <= 1e-12 * 20.0 * (1.0 + t.abs()));
                prop_assert!(q.x >= xr[0] - 1e-12 && q.x <= xr[1] + 1e-12 && q.z >= zr[0] - 1e-12 && q.z <= zr[1] + 1e-12);
            }
            None => {
                // Brute force: where the line crosses the plane y, it is outside the rectangle.
                if d.y != 0.0 {
                    let q = o + ((y - o.y) / d.y) * d;
                    prop_assert!(q.x < xr[0] + 1e-9 || q.x > xr[1] - 1e-9 || q.z < zr[0] + 1e-9 || q.z > zr[1] - 1e-9);
                }
            }
        }
    }

    #[test]
    fn prop_triangle_f64_and_f32(v in prop::array::uniform3(vec3(-3.0..3.0)), o in vec3(-10.0..10.0),
                                 bary in (0.0f64..1.0, 0.0f64..1.0)) {
        // Aim at a point of the triangle given by barycentrics; the hit
        // must be that point (same t for f64 and, within f32 rounding, f32).
        let n = (v[1] - v[0]).cross(v[2] - v[0]);
        prop_assume!(n.length() > 1e-3);
        let (mut a, mut b) = bary;
        if a + b > 1.0 { a = 1.0 - a; b = 1.0 - b; }
        let target = v[0] + a * (v[1] - v[0]) + b * (v[2] - v[0]);
        let dist = (target - o).length();
        prop_assume!(dist > 1e-3 && (target - o).dot(n).abs() > 1e-3 * dist * n.length());
        let d = (target - o) / dist;
        let r = triangle::WoopRay::new(o.to_array(), d.to_array());
        let vv = [v[0].to_array(), v[1].to_array(), v[2].to_array()];
        let h = triangle::intersect(&r, &vv, 0.0, f64::INFINITY);
        let h = h.unwrap_or_else(|| panic!("missed its own interior point"));
        prop_assert!((h.t - dist).abs() <= 1e-12 * 20.0, "t {} vs {dist}", h.t);
        prop_assert!((h.b[0] + h.b[1] + h.b[2] - 1.0).abs() < 1e-12);
        let p = o + h.t * d;
        prop_assert!((p - v[0]).dot(n.normalize()).abs() <= 1e-12 * 20.0);
        // f32: the same ray through an f32 copy.
        let r32 = triangle::WoopRay::new(o.to_array().map(|x| x as f32), d.to_array().map(|x| x as f32));
        let v32 = vv.map(|p| p.map(|x| x as f32));
        if a > 1e-3 && b > 1e-3 && a + b < 1.0 - 1e-3 {
            let h32 = triangle::intersect(&r32, &v32, 0.0, f32::INFINITY).unwrap();
            prop_assert!((h32.t as f64 - dist).abs() <= 1e-4 * 20.0);
        }
    }

    #[test]
    fn prop_mesh_bvh_equals_brute_force(seed in any::<u64>(), o in vec3(-4.0..4.0), d in unit_dir()) {
        // A random triangle soup of 200 faces: the BVH's nearest hit is the
        // minimum over all triangles tested one by one.
        let mut rng = Cases::new(seed);
        let vertices: Vec<DVec3> = (0..300).map(|_| 2.0 * DVec3::new(rng.f(), rng.f(), rng.f()) - 1.0).collect();
        let faces: Vec<[u32; 3]> = (0..200).map(|i| {
            let k = i * 3 / 2;
            [k % 300, (k + 1 + i % 7) % 300, (k + 2 + i % 11) % 300]
        }).collect();
        let poly = Polyhedron { vertices, faces };
        let mesh = Mesh::new(&poly);
        let got = mesh.first(o, d, 0.0, f64::INFINITY);
        let r = triangle::WoopRay::new(o.to_array().map(|x| x as f32), d.to_array().map(|x| x as f32));
        let mut best: Option<f32> = None;
        for f in &poly.faces {
            let v = f.map(|i| poly.vertices[i as usize].to_array().map(|x| x as f32));
            if let Some(h) = triangle::intersect(&r, &v, 0.0, f32::INFINITY) {
                if best.is_none_or(|b| h.t < b) { best = Some(h.t); }
            }
        }
        prop_assert_eq!(got.map(|h| h.0), best.map(|t| t as f64));
        if let Some((t, tri)) = got {
            // The hit lies on its triangle's plane (f32 tolerance).
            let n = mesh.normal(tri).normalize();
            let p = o + t * d;
            let a = mesh.vertices(tri)[0];
            prop_assert!((p - a).dot(n).abs() <= 1e-5 * (1.0 + t));
        }
    }

    /// Through the world, with a random affine transform: the hit lies on
    /// the transformed surface, the normal is unit length and perpendicular
    /// to the surface (the object-space gradient by the inverse transpose),
    /// and no brute-force crossing precedes it.
    #[test]
    fn prop_world_transformed(kind in 0usize..4, cols in prop::array::uniform9(-1.0f64..1.0),
                              shift in vec3(-2.0..2.0), o in vec3(-8.0..8.0), aim in vec3(-0.6..0.6)) {
        let lin = glam::DMat3::from_cols_array(&cols) + glam::DMat3::IDENTITY * 1.5;
        prop_assume!(lin.determinant().abs() > 0.2);
        let m = DMat4::from_mat3_translation(lin, shift);
        let (shape, f): (Shape, fn(DVec3) -> f64) = match kind {
            0 => (sphere_shape(DVec3::ZERO, 1.0), |p| p.length() - 1.0),
            1 => (cuboid_shape(-DVec3::ONE, DVec3::splat(2.0)), |p| (p.abs() - DVec3::ONE).max_element()),
            2 => (Shape::Quadric { coefficients: [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0] }, |p| p.length_squared() - 1.0),
            _ => (Shape::Polyhedron(icosphere(1, DVec3::ZERO, 1.0)), |p| p.length() - 1.0),
        };
        let world = world_of(vec![xformed(diffuse(DVec3::ONE), m, shape)]);
        let inv = m.inverse();
        let d = (m.transform_point3(aim) - o).normalize();
        let fw = |p: DVec3| f(inv.transform_point3(p));
        let got = hit(&world, o, d);
        if let Some((t, s)) = &got {
            assert_unit(s.n);
            let po = inv.transform_point3(s.p);
            let tol = if kind == 3 { 0.03 } else { 1e-9 };
            // The icosphere's faces lie within 0.03 of the unit sphere.
            prop_assert!(f(po).abs() <= tol * 10.0, "object point {po} off the surface");
            if kind != 3 {
                // Tangents of the surface stay perpendicular to the world normal.
                let g = match kind { 1 => {
                    let a = po.abs(); let k = if a.x >= a.y && a.x >= a.z { 0 } else if a.y >= a.z { 1 } else { 2 };
                    let mut g = DVec3::ZERO; g[k] = po[k].signum(); g
                } _ => po };
                let tangent = g.any_orthonormal_vector();
                prop_assert!(m.transform_vector3(tangent).normalize().dot(s.n).abs() < 1e-9);
                check_solid(fw, o, d, Some(*t), 10.0, 0.05);
            }
        }
        if kind != 3 && got.is_none() {
            check_solid(fw, o, d, None, 10.0, 0.05);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// CSG of two spheres (union, intersection, difference) through
    /// `World::intersect`: the hit lies on the combined surface (the
    /// implicit function min / max / max(f1, -f2) is ~0 there), the normal
    /// is unit length and is the radial direction of the sphere the point
    /// lies on (reversed for the subtracted one), and no brute-force
    /// crossing of the combined function precedes the hit.
    #[test]
    fn prop_csg_of_two_spheres(op in 0u32..3, c1 in vec3(-1.5..1.5), r1 in 0.3f64..1.5, c2 in vec3(-1.5..1.5),
                               r2 in 0.3f64..1.5, o in vec3(-8.0..8.0), aim in vec3(-1.0..1.0)) {
        let op = CsgOp::from_code(op as u64).unwrap();
        let m = diffuse(DVec3::ONE);
        let csg = obj(m.clone(), Shape::Csg(Box::new(Csg {
            op,
            left: obj(m.clone(), sphere_shape(c1, r1)),
            right: obj(m.clone(), sphere_shape(c2, r2)),
        })));
        let world = world_of(vec![csg]);
        let f = move |p: DVec3| {
            let (f1, f2) = ((p - c1).length() - r1, (p - c2).length() - r2);
            match op {
                CsgOp::Union => f1.min(f2),
                CsgOp::Intersection => f1.max(f2),
                CsgOp::Difference => f1.max(-f2),
            }
        };
        let d = (aim - o).normalize();
        let got = hit(&world, o, d);
        if let Some((_, s)) = &got {
            assert_unit(s.n);
            prop_assert!(f(s.p).abs() <= 1e-9, "point {} off the surface by {:e}", s.p, f(s.p));
            let (f1, f2) = ((s.p - c1).length() - r1, (s.p - c2).length() - r2);
            let radial = if f1.abs() <= f2.abs() { (s.p - c1).normalize() } else { (s.p - c2).normalize() };
            prop_assert!(s.n.dot(radial).abs() > 1.0 - 1e-9, "normal {} not radial {}", s.n, radial);
        }
        check_solid(f, o, d, got.map(|h| h.0), 10.0, 1.0);
    }
}
