//! Renderer benchmarks (criterion):
//!
//! - `render/showcase_640x480`: the built-in showcase, whole render;
//! - `render/spheres_10k_640x480`: 10,000 spheres on a plane, whole render;
//! - `render/torus_1m_640x480`: the 1,000,000-triangle bumpy torus of
//!   `../shared/bench/embree/gen_mesh.py` (same formula, generated here and
//!   rounded to f32 as the script does: the triangles of its `.bin` and
//!   `.obj`; the hit count printed before the `primary` group is rtbench's
//!   checksum),
//!   whole render (primary + shadow rays), BVH prebuilt;
//! - `bvh/build_1m`: building the polyhedron BVH over those triangles;
//! - `primary/torus_1m_{1,2}_threads`: primary rays only, through pixel
//!   centres, with rtbench's camera, in rtbench's order (16 x 16 tiles
//!   handed out one at a time): the same rays as Embree's
//!   `rtcIntersect1` mode, so the Mrays/s compare directly with
//!   `/tmp/rtbench /tmp/m/mesh_1m.bin --threads 1,2`;
//! - `prim_shadow/torus_1m_{1,2}_threads`: rtbench's `prim+shadow` mode:
//!   the primary rays, and for every hit whose geometric normal (turned
//!   towards the eye) faces rtbench's point light, one any-hit shadow ray
//!   to the light; the rate counts both kinds of ray, as rtbench does.
//!   A hit's point, geometric normal and offset come from
//!   `World::hit_frame` (the same bits as `World::surface`'s, without the
//!   shading normal, colour and material, which rtbench does not compute
//!   either: `rtcIntersect1` hands it `Ng` and `t`, and it takes
//!   `o + t d`). Until the seventh session the bench called
//!   `World::surface` here (369 instructions per hit against 235, see
//!   "Shadow rays (trav6)" in docs/performance.md).
//!
//! Run: `cargo bench --bench render` (one group: `cargo bench --bench render -- primary`).
//!
//! `<bench binary> --cpu-time FRAMES` runs no criterion group: it traces
//! FRAMES frames of `primary`, then of `prim_shadow`, on the calling thread
//! (the same rays and tiles in the same order, one `Scratch`, no rayon) and
//! times each frame by the thread's own CPU time
//! (`CLOCK_THREAD_CPUTIME_ID`, on Linux), so other processes' time slices on
//! a shared machine do not count; it prints the best frame and the median in
//! Mrays/s. Run two builds' binaries alternately and compare those figures.
//! The figures and the commands are recorded in `docs/performance.md`.

#[path = "common/spheres.rs"]
mod spheres;
use criterion::{Criterion, Throughput, criterion_group};
use glam::DVec3;
use rayon::prelude::*;
use scenetool::render::geometry::Mesh;
use scenetool::render::integrator::offset;
use scenetool::render::ray::Ray;
use scenetool::render::world::{Scratch, World};
use scenetool::render::{RenderSettings, render, trace_image};
use scenetool::scene::{Effects, Light, Material, Object, Polyhedron, Scene, Shape, Viewport};
use std::time::Duration;

/// gen_mesh.py's torus: ring in the x/y plane, R = 1, r = 0.35 modulated by
/// 1 + 0.12 sin(7u) sin(5v); vertices rounded to f32 as the script does.
fn torus(nu: usize, nv: usize) -> Polyhedron {
    let (big, small) = (1.0f64, 0.35f64);
    let mut vertices = Vec::with_capacity(nu * nv);
    for i in 0..nu {
        let u = 2.0 * std::f64::consts::PI * i as f64 / nu as f64;
        for j in 0..nv {
            let v = 2.0 * std::f64::consts::PI * j as f64 / nv as f64;
            let rr = small * (1.0 + 0.12 * (7.0 * u).sin() * (5.0 * v).sin());
            let p = DVec3::new((big + rr * v.cos()) * u.cos(), (big + rr * v.cos()) * u.sin(), rr * v.sin());
            vertices.push(p.as_vec3().as_dvec3());
        }
    }
    let mut faces = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        let i1 = (i + 1) % nu;
        for j in 0..nv {
            let j1 = (j + 1) % nv;
            let (a, b, c, d) = (i * nv + j, i1 * nv + j, i1 * nv + j1, i * nv + j1);
            faces.push([a as u32, b as u32, c as u32]);
            faces.push([a as u32, c as u32, d as u32]);
        }
    }
    Polyhedron { vertices, faces }
}

// rtbench's camera (POV-Ray convention).
const LOC: DVec3 = DVec3::new(0.0, -2.6, -3.9);
const DIR: DVec3 = DVec3::new(0.0, 0.887520, 1.331280);
const RIGHT: DVec3 = DVec3::new(1.333333, 0.0, 0.0);
const UP: DVec3 = DVec3::new(0.0, 0.832050, -0.554700);
const LIGHT: DVec3 = DVec3::new(3.0, -5.0, -4.0);
const W: u32 = 640;
const H: u32 = 480;

fn rtbench_ray(x: u32, y: u32) -> Ray {
    let u = (x as f64 + 0.5) / W as f64 - 0.5;
    let v = 0.5 - (y as f64 + 0.5) / H as f64;
    Ray::new(LOC, (DIR + u * RIGHT + v * UP).normalize())
}

/// The same view as a scene viewport (VCS is right-handed, so the image is
/// the mirror of rtbench's: the same work, not the same pixels).
fn torus_scene(mesh: Polyhedron) -> Scene {
    let viewport = Viewport {
        height: UP.length(),
        width: RIGHT.length(),
        up: UP,
        vpn: -DIR,
        eye_vcs: DVec3::new(0.0, 0.0, DIR.length()),
        origin: LOC + DIR,
    };
    let material = Material { ks: 0.3, ..Material::default() };
    scene_with(
        viewport,
        vec![Light { intensity: DVec3::ONE, position: LIGHT, radius: None }],
        vec![Object::new(material, Shape::Polyhedron(mesh))],
    )
}

fn scene_with(viewport: Viewport, lights: Vec<Light>, objects: Vec<Object>) -> Scene {
    let effects = Effects { octree_max_per_leaf: 1, ..Effects::default() };
    Scene { viewport, effects, background: DVec3::splat(0.1), ambient: DVec3::splat(0.2), lights, objects }
}

fn showcase() -> Scene {
    let text = include_str!("../fixtures/showcase.scene");
    scenetool::syntax::parse_str(text).scene.expect("the showcase parses")
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

/// rtbench's work order: 16 x 16 pixel tiles, row by row, handed out to the
/// threads one at a time; `pixel` runs for every pixel of a tile.
const TILE: u32 = 16;

fn by_tiles<const SEQUENTIAL: bool>(pixel: impl Fn(u32, u32, &mut Scratch) -> u64 + Sync) -> u64 {
    let across = W.div_ceil(TILE);
    let tile_sum = |tile: u32, scratch: &mut Scratch| {
        let (x0, y0) = ((tile % across) * TILE, (tile / across) * TILE);
        let mut sum = 0;
        for y in y0..(y0 + TILE).min(H) {
            for x in x0..(x0 + TILE).min(W) {
                sum += pixel(x, y, scratch);
            }
        }
        sum
    };
    let tiles = 0..across * H.div_ceil(TILE);
    if SEQUENTIAL {
        let mut scratch = Scratch::default();
        return tiles.map(|tile| tile_sum(tile, &mut scratch)).sum();
    }
    tiles
        .into_par_iter()
        .with_max_len(1)
        .map_init(Scratch::default, |scratch, tile| tile_sum(tile, scratch))
        .sum()
}

/// One frame of rtbench's primary rays; returns the hit count (checksum).
fn primary_frame<const SEQUENTIAL: bool>(world: &World) -> u64 {
    by_tiles::<SEQUENTIAL>(|x, y, scratch| {
        world.intersect(&rtbench_ray(x, y), 0.0, f64::INFINITY, scratch).is_some() as u64
    })
}

/// One frame of rtbench's `prim+shadow` mode; returns the number of rays
/// traced (primary + shadow), which is what the rate counts.
fn prim_shadow_frame<const SEQUENTIAL: bool>(world: &World) -> u64 {
    by_tiles::<SEQUENTIAL>(|x, y, scratch| {
        let ray = rtbench_ray(x, y);
        let Some(hit) = world.intersect(&ray, 0.0, f64::INFINITY, scratch) else { return 1 };
        let s = world.hit_frame(&ray, &hit);
        let n = if s.n.dot(ray.d) < 0.0 { s.n } else { -s.n };
        let to = LIGHT - s.p;
        if n.dot(to) <= 0.0 {
            return 1;
        }
        let dist = to.length();
        let shadow = Ray::new(offset(s.p, n, s.eps), to / dist);
        std::hint::black_box(world.transmission(&shadow, dist, scratch));
        2
    })
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("render");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(8));
    g.throughput(Throughput::Elements((W * H) as u64));
    let scene = showcase();
    let (settings, _) = RenderSettings::for_scene(&scene, Some(W), Some(H)).unwrap();
    g.bench_function("showcase_640x480", |b| b.iter(|| render(&scene, &settings, &|_| {}).unwrap()));
    let scene = spheres::spheres_scene(Effects { octree_max_per_leaf: 1, ..Effects::default() });
    let (settings, _) = RenderSettings::for_scene(&scene, Some(W), Some(H)).unwrap();
    g.bench_function("spheres_10k_640x480", |b| b.iter(|| render(&scene, &settings, &|_| {}).unwrap()));
    let scene = torus_scene(torus(1000, 500));
    let (settings, _) = RenderSettings::for_scene(&scene, Some(W), Some(H)).unwrap();
    let world = World::build(&scene, std::path::Path::new(".")).unwrap();
    g.bench_function("torus_1m_640x480", |b| b.iter(|| trace_image(&world, &settings, &|_| {})));
    g.finish();

    let mesh = torus(1000, 500);
    let mut g = c.benchmark_group("bvh");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(8));
    g.throughput(Throughput::Elements(mesh.faces.len() as u64));
    for threads in [1, 2] {
        let p = pool(threads);
        g.bench_function(format!("build_1m_{threads}_threads"), |b| {
            b.iter(|| p.install(|| Mesh::new(&mesh)))
        });
    }
    g.finish();

    // The checksum rtbench prints as "hits" per frame: the same rays on the
    // same triangles hit the same number of times (up to silhouette pixels
    // where rtbench's f32 camera rays and ours in f64 differ).
    eprintln!("primary rays per frame: {}, hits: {}", W * H, primary_frame::<false>(&world));
    let mut g = c.benchmark_group("primary");
    g.sample_size(20).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(6));
    g.throughput(Throughput::Elements((W * H) as u64));
    for threads in [1, 2] {
        let p = pool(threads);
        g.bench_function(format!("torus_1m_{threads}_threads"), |b| {
            b.iter(|| p.install(|| primary_frame::<false>(&world)))
        });
    }
    g.finish();

    // The throughput is counted per frame from the rays traced (the shadow
    // rays depend on what the primary rays hit); the count is the same on
    // every run, so it is measured once.
    let rays = prim_shadow_frame::<false>(&world);
    let mut g = c.benchmark_group("prim_shadow");
    g.sample_size(20).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(6));
    g.throughput(Throughput::Elements(rays));
    for threads in [1, 2] {
        let p = pool(threads);
        g.bench_function(format!("torus_1m_{threads}_threads"), |b| {
            b.iter(|| p.install(|| prim_shadow_frame::<false>(&world)))
        });
    }
    g.finish();
}

/// The calling thread's CPU time so far, in seconds
/// (`clock_gettime(CLOCK_THREAD_CPUTIME_ID)`, declared here: the C library
/// is linked anyway; `/proc/thread-self/schedstat` is only updated at the
/// scheduler's ticks, 4 ms here, a tenth of a frame).
#[cfg(target_os = "linux")]
fn thread_cpu_seconds() -> f64 {
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }
    unsafe extern "C" {
        fn clock_gettime(clock: i32, tp: *mut Timespec) -> i32;
    }
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut t = Timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid `struct timespec` (64-bit Linux layout).
    let status = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut t) };
    assert_eq!(status, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// Elsewhere the wall clock since the first call (other processes' time
/// slices count).
#[cfg(not(target_os = "linux"))]
fn thread_cpu_seconds() -> f64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed().as_secs_f64()
}

/// The `--cpu-time FRAMES` driver (see the top of the file).
fn cpu_time(frames: usize) {
    let world = World::build(&torus_scene(torus(1000, 500)), std::path::Path::new(".")).unwrap();
    let report = |name: &str, frame: &dyn Fn() -> u64| {
        let mut rates: Vec<f64> = (0..frames)
            .map(|_| {
                let start = thread_cpu_seconds();
                let rays = frame();
                rays as f64 / (thread_cpu_seconds() - start) / 1e6
            })
            .collect();
        rates.sort_by(f64::total_cmp);
        let (best, median) = (rates[frames - 1], rates[frames / 2]);
        println!("{name:<12} best {best:.3} median {median:.3} Mrays/s (CPU time, {frames} frames)");
    };
    report("primary", &|| {
        primary_frame::<true>(&world);
        (W * H) as u64
    });
    report("prim_shadow", &|| prim_shadow_frame::<true>(&world));
}

criterion_group!(render_benches, benches);

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--cpu-time") {
        let frames = args.get(i + 1).and_then(|f| f.parse().ok()).filter(|&f: &usize| f > 0);
        cpu_time(frames.expect("--cpu-time FRAMES: a positive frame count"));
        return;
    }
    render_benches();
    Criterion::default().configure_from_args().final_summary();
}
