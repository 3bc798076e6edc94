//! Importing a generated 1,000,000-triangle OBJ end to end (read, parse with
//! tobj, convert, write the scene file) against tobj's own parse of the same
//! file with the same options, side by side in one run.
//!
//! Run: `cargo bench --bench import` (figures in docs/performance.md, "Import").

use criterion::{Criterion, criterion_group, criterion_main};
use scenetool::import::{self, ImportOptions};
use std::fmt::Write as _;
use std::path::Path;

/// A 500 x 1000 grid of quads, each split into two triangles, on a gently
/// curved surface so that coordinates have the digits of real scans.
fn write_grid_obj(path: &Path) -> usize {
    let (nx, nz) = (500usize, 1000usize);
    let mut text = String::with_capacity(48 * 1024 * 1024);
    for j in 0..=nz {
        for i in 0..=nx {
            let (x, z) = (i as f64 * 0.01, j as f64 * 0.01);
            let y = 0.05 * (x * 3.0).sin() * (z * 2.0).cos();
            let _ = writeln!(text, "v {x:.6} {y:.6} {z:.6}");
        }
    }
    let mut triangles = 0;
    for j in 0..nz {
        for i in 0..nx {
            let a = j * (nx + 1) + i + 1;
            let b = a + 1;
            let c = a + nx + 1;
            let d = c + 1;
            let _ = writeln!(text, "f {a} {c} {b}\nf {b} {c} {d}");
            triangles += 2;
        }
    }
    std::fs::write(path, text).unwrap();
    triangles
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("grid.obj");
    let triangles = write_grid_obj(&obj);
    assert_eq!(triangles, 1_000_000);
    let out = dir.path().join("grid.scene");
    let options = ImportOptions { scene_dir: Some(dir.path().to_path_buf()), ..ImportOptions::default() };
    // The same options the importer gives tobj.
    let tobj_options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
    };

    let mut group = c.benchmark_group("import_obj_1m_triangles");
    group.sample_size(10);
    group.measurement_time(std::time::Duration::from_secs(30));
    group.bench_function("tobj_load_obj", |b| {
        b.iter(|| {
            let (models, _) = tobj::load_obj(&obj, &tobj_options).unwrap();
            assert_eq!(models[0].mesh.indices.len(), 3_000_000);
            models
        })
    });
    group.bench_function("scenetool_import_and_write", |b| {
        b.iter(|| {
            let imported = import::import_path(&obj, &options).unwrap();
            assert_eq!(imported.summary.faces, 1_000_000);
            let text = scenetool::export::scene::write_string(&imported.scene);
            scenetool::util::write_atomic(&out, text.as_bytes()).unwrap();
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
