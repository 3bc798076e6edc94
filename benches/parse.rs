//! Parse throughput and peak memory on a generated 1,000,000-triangle
//! polyhedron scene (a torus grid), plus the canonical writer.
//!
//! Run: `cargo bench --bench parse`. Peak memory is measured by a counting
//! global allocator around one parse and printed before the timings.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use scenetool::syntax::parse_str;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let now = CURRENT.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(now, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        CURRENT.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > layout.size() {
            let now =
                CURRENT.fetch_add(new_size - layout.size(), Ordering::Relaxed) + new_size - layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        } else {
            CURRENT.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// A torus of `rings x sides` quads, two triangles each, as scene text.
fn torus_scene(rings: usize, sides: usize) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    s.push_str("4 4  0 1 0  0 0 1  0 0 10  0 0 0\n0.01  0 0  0 0  2.8 1 10  0 8  0 0  0 0  0 0\n");
    s.push_str("0 0 0  0.2 0.2 0.2\n1\n1 1 1  5 5 5\n");
    let _ = writeln!(
        s,
        "8  0 0 20 1  0.1 0.7 0.2 0  0 0 0  0.8 0.8 0.8\n{} {}",
        rings * sides,
        rings * sides * 2
    );
    for i in 0..rings {
        let a = i as f64 / rings as f64 * std::f64::consts::TAU;
        for j in 0..sides {
            let b = j as f64 / sides as f64 * std::f64::consts::TAU;
            let r = 1.0 + 0.3 * b.cos();
            let _ = writeln!(s, "{:.6} {:.6} {:.6}", r * a.cos(), 0.3 * b.sin(), r * a.sin());
        }
    }
    for i in 0..rings {
        for j in 0..sides {
            let v = |i: usize, j: usize| (i % rings) * sides + (j % sides);
            let _ = writeln!(s, "{} {} {}", v(i, j), v(i + 1, j), v(i + 1, j + 1));
            let _ = writeln!(s, "{} {} {}", v(i, j), v(i + 1, j + 1), v(i, j + 1));
        }
    }
    s
}

fn parse_benchmarks(c: &mut Criterion) {
    let text = torus_scene(1000, 500);
    let before = CURRENT.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let parsed = parse_str(&text);
    let peak = PEAK.load(Ordering::Relaxed) - before;
    assert!(!parsed.diagnostics.has_errors());
    drop(parsed);
    println!(
        "parse: file {:.1} MB, peak extra memory {:.1} MB ({:.2}x the file; with the file itself {:.2}x)",
        text.len() as f64 / 1e6,
        peak as f64 / 1e6,
        peak as f64 / text.len() as f64,
        (peak + text.len()) as f64 / text.len() as f64
    );

    let mut group = c.benchmark_group("parse");
    group.sample_size(10);
    group.throughput(Throughput::Bytes(text.len() as u64));
    group.bench_function("polyhedron_1m_triangles", |b| b.iter(|| parse_str(&text)));
    let scene = parse_str(&text).scene.unwrap();
    group.bench_function("write_1m_triangles", |b| b.iter(|| scenetool::export::scene::write_string(&scene)));
    group.finish();

    let fixture =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/valid/every-object.scene"))
            .unwrap();
    let mut group = c.benchmark_group("lint");
    group.throughput(Throughput::Bytes(fixture.len() as u64));
    group.bench_function("every_object_fixture", |b| b.iter(|| scenetool::lint::check_source(&fixture)));
    group.finish();
}

criterion_group!(benches, parse_benchmarks);
criterion_main!(benches);
