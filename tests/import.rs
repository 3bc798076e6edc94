//! Mesh import: every real asset in `$SCENETOOL_ASSETS` against counts made
//! here independently of the importer (our own reading of the OBJ text and
//! of the glTF JSON), and the small fixtures of `fixtures/obj` and
//! `fixtures/gltf`, one per feature, including malformed files.

use glam::{DMat4, DVec3};
use scenetool::import::{self, Import, ImportError, ImportOptions, MeshMode, UpAxis};
use scenetool::scene::{Object, Scene, Shape};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

/// The shared assets, or `None` (with a notice) when the variable is unset.
/// Set but missing is a failure: CI must not silently skip.
fn assets() -> Option<PathBuf> {
    let Some(dir) = std::env::var_os("SCENETOOL_ASSETS") else {
        eprintln!("SCENETOOL_ASSETS is not set: skipping the tests over real assets");
        return None;
    };
    let dir = PathBuf::from(dir);
    assert!(dir.is_dir(), "SCENETOOL_ASSETS={} is not a folder", dir.display());
    Some(dir)
}

fn files_with(dir: &Path, extensions: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| extensions.contains(&e.to_ascii_lowercase().as_str()))
            {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn import_with(path: &Path, options: &ImportOptions) -> Result<Import, ImportError> {
    import::import_path(path, options)
}

fn import_default(path: &Path) -> Result<Import, ImportError> {
    import_with(path, &ImportOptions::default())
}

fn polyhedra(scene: &Scene) -> Vec<&Object> {
    scene.objects.iter().filter(|o| matches!(o.shape, Shape::Polyhedron(_))).collect()
}

fn poly(object: &Object) -> &scenetool::scene::Polyhedron {
    match &object.shape {
        Shape::Polyhedron(p) => p,
        other => panic!("expected a polyhedron, got {}", other.type_name()),
    }
}

/// Every number of the scene is finite, the written text parses back to the
/// same scene, and lint reports nothing at all.
fn assert_clean(scene: &Scene, what: &str) {
    let mut numbers: Vec<f64> = Vec::new();
    let v = &scene.viewport;
    numbers.extend([v.height, v.width]);
    for x in [v.up, v.vpn, v.eye_vcs, v.origin, scene.background, scene.ambient] {
        numbers.extend(x.to_array());
    }
    for l in &scene.lights {
        numbers.extend(l.intensity.to_array());
        numbers.extend(l.position.to_array());
    }
    scene.walk_objects(|o, _| {
        numbers.extend(o.material.color.to_array());
        if let Some(m) = o.transform {
            numbers.extend(m.to_cols_array());
        }
        match &o.shape {
            Shape::Polyhedron(p) => p.vertices.iter().for_each(|v| numbers.extend(v.to_array())),
            Shape::Triangle { vertices } => vertices.iter().for_each(|v| numbers.extend(v.to_array())),
            _ => {}
        }
    });
    assert!(numbers.iter().all(|x| x.is_finite()), "{what}: non-finite number in the scene");
    let text = scenetool::export::scene::write_string(scene);
    let checked = scenetool::lint::check_source(&text);
    let found: Vec<String> =
        checked.diagnostics.iter().map(|d| format!("{}: {}", d.code, d.message)).take(5).collect();
    assert!(found.is_empty(), "{what}: the written scene is not lint clean: {found:?}");
    assert_eq!(checked.scene.as_ref(), Some(scene), "{what}: the scene does not read back identically");
}

fn bbox(points: impl IntoIterator<Item = DVec3>) -> (DVec3, DVec3) {
    points.into_iter().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| (lo.min(p), hi.max(p)))
}

fn assert_box_close(got: (DVec3, DVec3), want: (DVec3, DVec3), what: &str) {
    let size = (want.1 - want.0).length().max(1e-9);
    let tol = 1e-6 * size.max(want.0.abs().max_element()).max(want.1.abs().max_element());
    assert!(
        (got.0 - want.0).abs().max_element() <= tol && (got.1 - want.1).abs().max_element() <= tol,
        "{what}: bounding box {got:?}, source says {want:?}"
    );
}

// ---------------------------------------------------------------- OBJ ----

/// What a plain reading of an OBJ file gives: the positions referenced by
/// faces of three or more corners (read as Rust reads numbers, `w` divided
/// out), and the triangle count of those faces.
struct ObjCount {
    referenced: HashSet<[u64; 3]>,
    /// Distinct position indices referenced.
    indices: usize,
    triangles: usize,
    bbox: (DVec3, DVec3),
}

fn count_obj(text: &str) -> ObjCount {
    let mut positions: Vec<DVec3> = Vec::new();
    let mut referenced = HashSet::new();
    let mut indices = HashSet::new();
    let mut points = Vec::new();
    let mut triangles = 0;
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let f: Vec<f64> = words.map(|w| w.parse().unwrap()).collect();
                let w = if f.len() == 4 { f[3] } else { 1.0 };
                positions.push(DVec3::new(f[0] / w, f[1] / w, f[2] / w));
            }
            Some("f") => {
                let corners: Vec<&str> = words.collect();
                if corners.len() < 3 {
                    continue;
                }
                triangles += corners.len() - 2;
                for c in corners {
                    let i: i64 = c.split('/').next().unwrap().parse().unwrap();
                    let i = if i < 0 { positions.len() as i64 + i } else { i - 1 } as usize;
                    indices.insert(i);
                    let p = positions[i];
                    referenced.insert(p.to_array().map(f64::to_bits));
                    points.push(p);
                }
            }
            _ => {}
        }
    }
    ObjCount { referenced, indices: indices.len(), triangles, bbox: bbox(points) }
}

/// Files of the shared assets that must fail, with a word of the error.
const OBJ_FAILURES: &[(&str, &str)] = &[
    // No `v` at all: once the bad texture index is ignored, the vertex index fails.
    ("invalid-relative-texture-index.obj", "vertex index"),
    ("invalid-relative-vertex-index.obj", "vertex index"),
    ("issue-140-zero-face-idx.obj", "vertex index"),
    ("test-nan.obj", "position"),
    // One `v` for eight referenced vertices.
    ("box-incomplete-positions.obj", "vertex index"),
    ("invalid_index.obj", "vertex index"),
];

#[test]
fn every_obj_asset_imports_with_independent_counts() {
    let Some(assets) = assets() else { return };
    let files = files_with(&assets.join("obj"), &["obj"]);
    assert!(files.len() > 30, "expected the shared OBJ assets, found {}", files.len());
    for file in files {
        let name = file.file_name().unwrap().to_str().unwrap();
        let what = file.display().to_string();
        let result = import_default(&file);
        if let Some((_, word)) = OBJ_FAILURES.iter().find(|(n, _)| *n == name) {
            let e = result.err().unwrap_or_else(|| panic!("{what}: should fail"));
            let message = e.to_string();
            assert!(message.contains(word), "{what}: error {message:?} should mention {word:?}");
            assert!(message.contains(name), "{what}: error {message:?} should name the file");
            continue;
        }
        let text = String::from_utf8_lossy(&std::fs::read(&file).unwrap()).into_owned();
        let count = count_obj(&text);
        let imported = match result {
            Ok(i) => i,
            Err(ImportError::NoGeometry { .. }) if count.triangles == 0 => continue,
            Err(e) => panic!("{what}: {e}"),
        };
        let scene = &imported.scene;
        let faces: usize = polyhedra(scene).iter().map(|o| poly(o).faces.len()).sum();
        assert_eq!(faces, imported.summary.faces, "{what}");
        assert_eq!(faces + imported.summary.dropped_faces, count.triangles, "{what}: triangle count");
        let got: HashSet<[u64; 3]> = polyhedra(scene)
            .iter()
            .flat_map(|o| poly(o).vertices.iter().map(|v| v.to_array().map(f64::to_bits)))
            .collect();
        assert_eq!(got, count.referenced, "{what}: vertex positions differ from the file's");
        let all = polyhedra(scene).into_iter().flat_map(|o| poly(o).vertices.iter().copied());
        assert_eq!(bbox(all), count.bbox, "{what}: bounding box");
        assert_clean(scene, &what);
    }
}

#[test]
fn bunny_and_teapot_counts() {
    let Some(assets) = assets() else { return };
    for name in ["stanford-bunny.obj", "teapot.obj"] {
        let file = assets.join("obj/common-3d-test-models").join(name);
        let text = std::fs::read_to_string(&file).unwrap();
        let count = count_obj(&text);
        let imported = import_default(&file).unwrap();
        assert_eq!(imported.summary.faces + imported.summary.dropped_faces, count.triangles, "{name}");
        assert_eq!(
            imported.summary.vertices, count.indices,
            "{name}: one object, every referenced vertex once"
        );
    }
}

#[test]
fn obj_cube_of_quads_faces_outward() {
    let imported = import_default(&fixtures().join("obj/cube_quads.obj")).unwrap();
    let objects = polyhedra(&imported.scene);
    assert_eq!(objects.len(), 1);
    assert_eq!(objects[0].attributes.name.as_deref(), Some("cube"));
    let p = poly(objects[0]);
    assert_eq!((p.vertices.len(), p.faces.len()), (8, 12));
    let centre = DVec3::splat(0.5);
    for f in &p.faces {
        let [a, b, c] = f.map(|i| p.vertices[i as usize]);
        let normal = (b - a).cross(c - a);
        assert!(normal.dot((a + b + c) / 3.0 - centre) > 0.0, "face {f:?} points inward");
    }
    assert_clean(&imported.scene, "cube");
}

fn area_vector(p: &scenetool::scene::Polyhedron) -> DVec3 {
    p.faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| p.vertices[i as usize]);
            (b - a).cross(c - a) * 0.5
        })
        .sum()
}

#[test]
fn obj_concave_polygon_is_ear_clipped() {
    let imported = import_default(&fixtures().join("obj/concave.obj")).unwrap();
    let p = poly(polyhedra(&imported.scene)[0]);
    assert_eq!(p.faces.len(), 4);
    // The L covers area 3; overlapping fan triangles would not add up to it
    // with every triangle facing +Z.
    let mut total = 0.0;
    for f in &p.faces {
        let [a, b, c] = f.map(|i| p.vertices[i as usize]);
        let z = (b - a).cross(c - a).z * 0.5;
        assert!(z > 0.0, "triangle {f:?} is folded over");
        total += z;
    }
    assert!((total - 3.0).abs() < 1e-12, "area {total}");
    // Both of the cut corner's neighbours stay outside every triangle: the
    // point (1.5, 1.5) lies outside the L.
    let q = DVec3::new(1.5, 1.5, 0.0);
    for f in &p.faces {
        let [a, b, c] = f.map(|i| p.vertices[i as usize]);
        let inside = [(a, b), (b, c), (c, a)].iter().all(|(u, v)| (*v - *u).cross(q - *u).z > 0.0);
        assert!(!inside, "triangle {f:?} covers a point outside the polygon");
    }
}

#[test]
fn obj_negative_indices_are_relative_to_their_line() {
    let imported = import_default(&fixtures().join("obj/negative.obj")).unwrap();
    let p = poly(polyhedra(&imported.scene)[0]);
    let tris: Vec<[DVec3; 3]> = p.faces.iter().map(|f| f.map(|i| p.vertices[i as usize])).collect();
    let v = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    assert_eq!(
        tris,
        vec![
            [v(0., 0., 0.), v(1., 0., 0.), v(0., 1., 0.)],
            [v(5., 5., 5.), v(6., 5., 5.), v(5., 6., 5.)],
            [v(0., 0., 0.), v(1., 0., 0.), v(5., 6., 5.)],
        ]
    );
}

#[test]
fn obj_groups_and_mtl_materials() {
    let dir = fixtures().join("obj");
    let options = ImportOptions { scene_dir: Some(dir.clone()), ..ImportOptions::default() };
    let imported = import_with(&dir.join("groups.obj"), &options).unwrap();
    let objects = polyhedra(&imported.scene);
    let names: Vec<&str> = objects.iter().map(|o| o.attributes.name.as_deref().unwrap()).collect();
    // `first` comes back after `second`: still one object; `second` has two
    // materials, so two objects.
    assert_eq!(names, ["first", "second/matte", "second/shiny"]);
    assert_eq!(poly(objects[0]).faces.len(), 2);
    let shiny = &objects[0].material;
    assert_eq!(shiny.color, DVec3::new(0.9, 0.5, 0.1));
    assert_eq!((shiny.kd, shiny.ka, shiny.ks), (1.0, 0.3, 0.6));
    assert_eq!((shiny.specular_exponent, shiny.refractive_index), (250.0, 1.45));
    assert_eq!(shiny.kt, 0.25);
    assert!(shiny.transparent && shiny.reflective && shiny.texture_mapped);
    assert_eq!(objects[0].attributes.texture.as_deref(), Some("sub/tex.png"));
    let matte = &objects[1].material;
    assert_eq!((matte.kt, matte.ks), (0.25, 0.0), "Tr is transparency; illum 1 has no highlight");
    assert!(matte.transparent && !matte.reflective && !matte.texture_mapped);
    assert_eq!(imported.summary.materials, 2);
    assert!(imported.warnings.is_empty(), "{:?}", imported.warnings);
    assert_clean(&imported.scene, "groups");
}

#[test]
fn obj_missing_mtl_is_a_warning_and_default_material() {
    let imported = import_default(&fixtures().join("obj/missing_mtl.obj")).unwrap();
    let codes: Vec<&str> = imported.warnings.iter().map(|d| d.code).collect();
    assert!(codes.contains(&"import::missing_mtl"), "{codes:?}");
    assert!(codes.contains(&"import::unknown_material"), "{codes:?}");
    assert_eq!(polyhedra(&imported.scene)[0].material, scenetool::scene::Material::default());
    assert_eq!(imported.summary.warnings, imported.warnings.len());
}

#[test]
fn obj_references_outside_the_folder_are_refused_with_a_warning() {
    let imported = import_default(&fixtures().join("obj/outside_mtl.obj")).unwrap();
    let w: Vec<&str> = imported.warnings.iter().map(|d| d.message.as_str()).collect();
    assert!(imported.warnings.iter().any(|d| d.code == "import::outside_path"), "{w:?}");
    assert!(w.iter().any(|m| m.contains("--allow-outside-paths")), "{w:?}");
    assert_eq!(imported.summary.faces, 1);
}

fn obj_error(name: &str) -> (Option<usize>, String) {
    match import_default(&fixtures().join("obj").join(name)) {
        Err(e @ ImportError::Obj { .. }) => {
            let ImportError::Obj { line, .. } = &e else { unreachable!() };
            (*line, e.to_string())
        }
        Err(e) => panic!("{name}: unexpected error {e}"),
        Ok(_) => panic!("{name}: should fail"),
    }
}

#[test]
fn obj_malformed_files_give_errors_with_lines() {
    let (line, message) = obj_error("nan.obj");
    assert_eq!(line, Some(3), "{message}");
    assert!(message.contains("nan.obj:3") && message.contains("not a finite number"), "{message}");
    let (line, message) = obj_error("zero_index.obj");
    assert_eq!(line, Some(5), "{message}");
    let (line, message) = obj_error("out_of_range.obj");
    assert_eq!(line, Some(5), "{message}");
    // A texture index before the first `vt`: tobj panics here in debug
    // builds and reports the index out of bounds in release builds; either
    // way the geometry is read without it, with a warning naming the file.
    let imported = import_default(&fixtures().join("obj/panic.obj")).unwrap();
    assert_eq!(imported.summary.faces, 1);
    let warning = imported.warnings.iter().find(|d| d.code == "import::attribute_index").expect("a warning");
    assert!(warning.message.contains("panic.obj:8"), "{}", warning.message);
}

#[test]
fn obj_degenerate_faces_are_dropped_and_counted() {
    let imported = import_default(&fixtures().join("obj/degenerate.obj")).unwrap();
    assert_eq!(imported.summary.faces, 1);
    assert_eq!(imported.summary.dropped_faces, 2);
    assert!(imported.summary.to_string().contains("2 degenerate faces dropped"), "{}", imported.summary);
}

#[test]
fn obj_points_and_lines_are_skipped_with_warnings() {
    let imported = import_default(&fixtures().join("obj/lines_points.obj")).unwrap();
    assert_eq!(imported.summary.faces, 1);
    let codes: Vec<&str> = imported.warnings.iter().map(|d| d.code).collect();
    assert!(codes.contains(&"import::points_lines"), "{codes:?}");
}

#[test]
fn up_axis_and_winding_options() {
    let file = fixtures().join("obj/zup.obj");
    let options = ImportOptions { up_axis: UpAxis::Z, flip_winding: true, ..ImportOptions::default() };
    let imported = import_with(&file, &options).unwrap();
    let p = poly(polyhedra(&imported.scene)[0]);
    let apex = p.vertices[2];
    assert!((apex - DVec3::new(0.0, 2.0, 0.0)).length() < 1e-12, "{apex}");
    let plain = import_default(&file).unwrap();
    let n0 = area_vector(poly(polyhedra(&plain.scene)[0]));
    let n1 = area_vector(p);
    // (x, y, z) -> (x, z, -y) takes the plain triangle's normal -Y to +Z;
    // the flip then negates it.
    assert!((n0 - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-12, "{n0}");
    assert!((n1 - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12, "{n1}");
}

#[test]
fn triangles_mode_writes_one_triangle_per_face() {
    let file = fixtures().join("obj/cube_quads.obj");
    let options = ImportOptions { mode: MeshMode::Triangles, ..ImportOptions::default() };
    let imported = import_with(&file, &options).unwrap();
    let triangles =
        imported.scene.objects.iter().filter(|o| matches!(o.shape, Shape::Triangle { .. })).count();
    assert_eq!((triangles, imported.scene.objects.len()), (12, 12));
    assert_clean(&imported.scene, "cube as triangles");
}

// --------------------------------------------------------------- glTF ----

/// The JSON of a .gltf or .glb, read without the gltf crate.
fn gltf_json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap();
    let json = if bytes.starts_with(b"glTF") {
        let length = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        bytes[20..20 + length].to_vec()
    } else {
        bytes
    };
    serde_json::from_slice(&json).unwrap()
}

/// For each mesh primitive instance of the scene (default, else first, else
/// every root), depth first, in order: POSITION count, expected triangle
/// count and the accessor's min/max.
fn count_gltf(json: &serde_json::Value) -> Vec<(usize, usize, (DVec3, DVec3))> {
    let nodes = json["nodes"].as_array().cloned().unwrap_or_default();
    let roots: Vec<usize> = match json["scene"].as_u64().or(json["scenes"].get(0).map(|_| 0)) {
        Some(s) => json["scenes"][s as usize]["nodes"]
            .as_array()
            .map(|a| a.iter().map(|n| n.as_u64().unwrap() as usize).collect())
            .unwrap_or_default(),
        None => {
            let children: HashSet<u64> = nodes
                .iter()
                .flat_map(|n| n["children"].as_array().cloned().unwrap_or_default())
                .map(|c| c.as_u64().unwrap())
                .collect();
            (0..nodes.len()).filter(|i| !children.contains(&(*i as u64))).collect()
        }
    };
    let vec3 = |v: &serde_json::Value| {
        DVec3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
    };
    let mut out = Vec::new();
    let mut stack: Vec<usize> = roots.into_iter().rev().collect();
    while let Some(n) = stack.pop() {
        let node = &nodes[n];
        if let Some(children) = node["children"].as_array() {
            stack.extend(children.iter().rev().map(|c| c.as_u64().unwrap() as usize));
        }
        let Some(mesh) = node["mesh"].as_u64() else { continue };
        for prim in json["meshes"][mesh as usize]["primitives"].as_array().unwrap() {
            let mode = prim["mode"].as_u64().unwrap_or(4);
            if !(4..=6).contains(&mode) {
                continue;
            }
            let pos = &json["accessors"][prim["attributes"]["POSITION"].as_u64().unwrap() as usize];
            let count = pos["count"].as_u64().unwrap() as usize;
            let n = match prim["indices"].as_u64() {
                Some(i) => json["accessors"][i as usize]["count"].as_u64().unwrap() as usize,
                None => count,
            };
            let triangles = if mode == 4 { n / 3 } else { n.saturating_sub(2) };
            out.push((count, triangles, (vec3(&pos["min"]), vec3(&pos["max"]))));
        }
    }
    out
}

const GLTF_FAILURES: &[(&str, &str)] = &[
    ("2CylinderEngine.gltf", "KHR_draco_mesh_compression"),
    ("BoxWithInfinites.glb", "POSITION"),
    ("IndexOutOfRange.gltf", "out of range"),
    ("AllIndicesOutOfRange.gltf", "out of range"),
    ("RecursiveNodes.gltf", "cycle"),
    ("minimal_accessor_invalid.gltf", "invalid glTF"),
    ("non_sparse_accessor_without_buffer_view.gltf", "bufferView: Missing data"),
];

#[test]
fn every_gltf_asset_imports_with_accessor_counts() {
    let Some(assets) = assets() else { return };
    let files = files_with(&assets.join("gltf"), &["gltf", "glb"]);
    assert!(files.len() > 20, "expected the shared glTF assets, found {}", files.len());
    for file in files {
        let name = file.file_name().unwrap().to_str().unwrap();
        let what = file.display().to_string();
        let result = import_default(&file);
        if let Some((_, word)) = GLTF_FAILURES.iter().find(|(n, _)| *n == name) {
            let e = result.err().unwrap_or_else(|| panic!("{what}: should fail"));
            let message = e.to_string();
            assert!(message.contains(word) && message.contains(name), "{what}: error {message:?}");
            continue;
        }
        let expected = count_gltf(&gltf_json(&file));
        let imported = match result {
            Ok(i) => i,
            Err(ImportError::NoGeometry { .. }) if expected.iter().all(|e| e.1 == 0) => continue,
            Err(e) => panic!("{what}: {e}"),
        };
        let objects = polyhedra(&imported.scene);
        assert_eq!(objects.len(), expected.len(), "{what}: one polyhedron per primitive instance");
        let mut faces = 0;
        for (object, (count, _, minmax)) in objects.iter().zip(&expected) {
            let p = poly(object);
            assert_eq!(p.vertices.len(), *count, "{what}: vertices");
            assert_box_close(bbox(p.vertices.iter().copied()), *minmax, &what);
            faces += p.faces.len();
        }
        let triangles: usize = expected.iter().map(|e| e.1).sum();
        assert_eq!(faces + imported.summary.dropped_faces, triangles, "{what}: faces");
        assert_clean(&imported.scene, &what);
    }
}

#[test]
fn gltf_assets_bake_and_triangles_stay_clean() {
    let Some(assets) = assets() else { return };
    for rel in ["gltf/Box/glTF-Binary/Box.glb", "gltf/SimpleMeshes/glTF-Embedded/SimpleMeshes.gltf"] {
        let file = assets.join(rel);
        let options =
            ImportOptions { mode: MeshMode::Triangles, bake_transforms: true, ..ImportOptions::default() };
        let imported = import_with(&file, &options).unwrap();
        assert!(imported.scene.objects.iter().all(|o| o.transform.is_none()));
        assert_eq!(imported.scene.objects.len(), imported.summary.faces);
        assert_clean(&imported.scene, rel);
    }
}

fn gltf_fixture(name: &str) -> Result<Import, ImportError> {
    import_default(&fixtures().join("gltf").join(name))
}

fn world_normals(object: &Object) -> Vec<DVec3> {
    let p = poly(object);
    let m = object.transform.unwrap_or(DMat4::IDENTITY);
    p.faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| m.transform_point3(p.vertices[i as usize]));
            (b - a).cross(c - a)
        })
        .collect()
}

#[test]
fn gltf_strips_and_fans_keep_the_winding() {
    for (name, faces) in [("strip.gltf", 4), ("fan.gltf", 5)] {
        let imported = gltf_fixture(name).unwrap();
        let objects = polyhedra(&imported.scene);
        let normals = world_normals(objects[0]);
        assert_eq!(normals.len(), faces, "{name}");
        assert!(normals.iter().all(|n| n.z > 0.0 && n.x.abs() < 1e-9), "{name}: {normals:?}");
        assert_clean(&imported.scene, name);
    }
}

#[test]
fn gltf_points_and_lines_are_skipped_with_warnings() {
    let imported = gltf_fixture("modes.gltf").unwrap();
    assert_eq!(polyhedra(&imported.scene).len(), 1);
    let messages: Vec<&str> = imported
        .warnings
        .iter()
        .filter(|d| d.code == "import::primitive_mode")
        .map(|d| d.message.as_str())
        .collect();
    assert_eq!(messages.len(), 3, "{messages:?}");
}

#[test]
fn gltf_mirroring_transform_reverses_winding() {
    let imported = gltf_fixture("mirror.gltf").unwrap();
    let object = polyhedra(&imported.scene)[0];
    assert!(object.transform.unwrap().determinant() < 0.0);
    // The source triangle faces +Z in its own space; mirrored in x it must
    // still face +Z in the world.
    let n = world_normals(object)[0];
    assert!(n.z > 0.0, "{n}");
    assert_clean(&imported.scene, "mirror");
}

#[test]
fn gltf_instances_keep_transforms_or_bake_them() {
    let imported = gltf_fixture("instances.gltf").unwrap();
    let objects = polyhedra(&imported.scene);
    assert_eq!(objects.len(), 3);
    assert!(objects.iter().all(|o| poly(o) == poly(objects[0])), "instances share the mesh");
    let origin = |o: &Object| o.transform.unwrap().transform_point3(DVec3::ZERO);
    assert_eq!(origin(objects[0]), DVec3::new(2.0, 0.0, 0.0));
    assert_eq!(origin(objects[1]), DVec3::new(-2.0, 0.0, 0.0));
    let child = objects[2].transform.unwrap();
    assert_eq!(child.transform_point3(DVec3::X), DVec3::new(2.0, 3.0, 0.0), "parent x child");
    assert_eq!(objects[2].attributes.name.as_deref(), Some("child"));
    assert_clean(&imported.scene, "instances");

    let options = ImportOptions { bake_transforms: true, ..ImportOptions::default() };
    let baked = import_with(&fixtures().join("gltf/instances.gltf"), &options).unwrap();
    let objects = polyhedra(&baked.scene);
    assert!(objects.iter().all(|o| o.transform.is_none()));
    assert_eq!(poly(objects[2]).vertices[1], DVec3::new(2.0, 3.0, 0.0));
}

#[test]
fn gltf_sparse_accessor_is_applied() {
    let imported = gltf_fixture("sparse.gltf").unwrap();
    let p = poly(polyhedra(&imported.scene)[0]);
    assert_eq!(p.vertices, vec![DVec3::ZERO, DVec3::X, DVec3::new(0.0, 2.0, 0.0)]);
}

#[test]
fn gltf_quantized_positions_are_dequantized() {
    let imported = gltf_fixture("quantized.gltf").unwrap();
    let object = polyhedra(&imported.scene)[0];
    let p = poly(object);
    let want = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(-1.0, -1.0, 0.0)];
    for (got, want) in p.vertices.iter().zip(want) {
        assert!((*got - want).length() < 1e-12, "{got} vs {want}");
    }
    assert_eq!(object.transform.unwrap().transform_point3(DVec3::X), DVec3::new(2.0, 0.0, 0.0));
    assert_eq!(p.faces.len(), 2);
}

fn gltf_error_message(name: &str) -> String {
    match gltf_fixture(name) {
        Ok(_) => panic!("{name} should fail"),
        Err(e) => format!("{e} | help: {}", e.help().unwrap_or_default()),
    }
}

#[test]
fn gltf_malformed_and_unsupported_files_give_clear_errors() {
    let m = gltf_error_message("index_out_of_range.gltf");
    assert!(m.contains("index 7 is out of range") && m.contains("3 vertices"), "{m}");
    let m = gltf_error_message("cycle.gltf");
    assert!(m.contains("cycle"), "{m}");
    let m = gltf_error_message("draco_required.gltf");
    assert!(m.contains("KHR_draco_mesh_compression") && m.contains("decompress"), "{m}");
    let m = gltf_error_message("unknown_required.gltf");
    assert!(m.contains("EXT_made_up"), "{m}");
    let m = gltf_error_message("outside.gltf");
    assert!(m.contains("../../outside.bin") && m.contains("outside the model's folder"), "{m}");
    assert!(m.contains("--allow-outside-paths"), "{m}");
    // Allowed, the reference is followed (and the file is not there).
    let options = ImportOptions { allow_outside_paths: true, ..ImportOptions::default() };
    let e = import_with(&fixtures().join("gltf/outside.gltf"), &options).unwrap_err();
    assert!(e.to_string().contains("not found"), "{e}");
}

#[test]
fn gltf_bad_stride_is_an_error_and_projective_nodes_are_skipped() {
    let m = gltf_error_message("short_stride.gltf");
    assert!(m.contains("byteStride 4 is smaller than one element"), "{m}");
    let imported = gltf_fixture("projective.gltf").unwrap();
    assert_eq!(polyhedra(&imported.scene).len(), 1);
    assert!(imported.warnings.iter().any(|d| d.code == "import::singular_transform"));
    assert_clean(&imported.scene, "projective");
}

#[test]
fn gltf_external_buffers_and_glb() {
    for name in ["external.gltf", "triangle.glb"] {
        let imported = gltf_fixture(name).unwrap();
        let p = poly(polyhedra(&imported.scene)[0]);
        assert_eq!(p.vertices, vec![DVec3::ZERO, DVec3::X, DVec3::Y], "{name}");
    }
}

#[test]
fn gltf_camera_becomes_the_viewport() {
    let imported = gltf_fixture("camera.gltf").unwrap();
    let v = &imported.scene.viewport;
    assert!((v.eye_world().unwrap() - DVec3::new(0.0, 0.0, 5.0)).length() < 1e-12);
    assert!((v.vpn - DVec3::Z).length() < 1e-12);
    let half_fov = (v.height * 0.5 / v.eye_vcs.z).atan();
    assert!((half_fov - 0.4).abs() < 1e-6, "{half_fov}");
    assert!((v.width / v.height - 1.5).abs() < 1e-6);
    assert_clean(&imported.scene, "camera");
}

#[test]
fn default_viewport_sees_the_whole_box_from_three_quarters() {
    let imported = import_default(&fixtures().join("obj/cube_quads.obj")).unwrap();
    let v = &imported.scene.viewport;
    let b = v.basis().unwrap();
    let eye = v.eye_world().unwrap();
    // Every corner projects inside the window and lies beyond the view plane.
    for i in 0..8 {
        let corner = DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64);
        let depth = (corner - v.origin).dot(b.n);
        assert!(depth < 0.0, "corner {corner} is in front of the view plane");
        let d = corner - eye;
        let t = -(eye - v.origin).dot(b.n) / d.dot(b.n);
        let hit = eye + d * t - v.origin;
        assert!(hit.dot(b.u).abs() < v.width / 2.0 && hit.dot(b.v).abs() < v.height / 2.0, "{corner}");
    }
    // Three-quarter: the eye is off every axis, above the box.
    let dir = (eye - DVec3::splat(0.5)).normalize();
    assert!(dir.x > 0.3 && dir.y > 0.3 && dir.z > 0.3, "{dir}");
    assert!(!imported.scene.lights.is_empty() && imported.scene.lights.len() <= 2);
    let e = &imported.scene.effects;
    assert!(!(e.antialias || e.depth_of_field || e.soft_shadows || e.blurred_reflection || e.octree));
}

#[test]
fn gltf_point_lights_are_imported() {
    let imported = gltf_fixture("lights.gltf").unwrap();
    let lights = &imported.scene.lights;
    assert_eq!(lights.len(), 1);
    assert_eq!(lights[0].position, DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(lights[0].intensity, DVec3::new(1.0, 0.5, 0.25));
    assert!(imported.warnings.iter().any(|d| d.code == "import::light"));
    assert_clean(&imported.scene, "lights");
}

#[test]
fn gltf_materials_are_mapped() {
    let dir = fixtures().join("gltf");
    let options = ImportOptions { scene_dir: Some(dir.clone()), ..ImportOptions::default() };
    let imported = import_with(&dir.join("materials.gltf"), &options).unwrap();
    let objects = polyhedra(&imported.scene);
    let metal = &objects[0].material;
    assert!((metal.color - DVec3::new(0.2, 0.4, 0.6)).length() < 1e-6);
    assert!(metal.reflective && metal.ks == 1.0);
    // roughness 0.2: alpha = 0.04, n = 2 / alpha^2 - 2 = 1248, clamped to 1000.
    assert_eq!(metal.specular_exponent, 1000.0);
    let glass = &objects[1].material;
    assert!(
        glass.transparent && (glass.kt - 0.8).abs() < 1e-6 && (glass.refractive_index - 1.33).abs() < 1e-6
    );
    assert!(!glass.reflective);
    assert_eq!(objects[2].attributes.texture.as_deref(), Some("tex.png"));
    assert!(objects[2].material.texture_mapped);
    assert_eq!(objects[3].attributes.texture, None);
    assert!(imported.warnings.iter().any(|d| d.code == "import::embedded_texture"));
    assert_eq!(imported.summary.materials, 4);
    assert_clean(&imported.scene, "materials");
}

#[test]
fn gltf_without_scene_imports_every_root() {
    let imported = gltf_fixture("no_scene.gltf").unwrap();
    assert_eq!(polyhedra(&imported.scene).len(), 2);
}

#[test]
fn gltf_degenerate_faces_are_dropped_and_counted() {
    let imported = gltf_fixture("degenerate.gltf").unwrap();
    assert_eq!((imported.summary.faces, imported.summary.dropped_faces), (1, 2));
}

// ---------------------------------------------------------------- CLI ----

fn scenetool() -> assert_cmd::Command {
    let mut cmd = assert_cmd::Command::cargo_bin("scenetool").unwrap();
    cmd.env("NO_COLOR", "1");
    cmd
}

#[test]
fn cli_output_rules_into_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("cube.obj");
    std::fs::copy(fixtures().join("obj/cube_quads.obj"), &obj).unwrap();
    let out = scenetool().arg("convert").arg(&obj).assert().success();
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("1 mesh, 1 object, 8 vertices, 12 faces"), "{stderr}");
    let scene_path = dir.path().join("cube.scene");
    let first = std::fs::read_to_string(&scene_path).unwrap();
    // Never over an existing file without --force, never over the input.
    scenetool().arg("convert").arg(&obj).assert().code(2);
    scenetool().arg("convert").arg(&obj).arg("-o").arg(&obj).arg("--force").assert().code(2);
    assert_eq!(
        std::fs::read_to_string(&obj).unwrap(),
        std::fs::read_to_string(fixtures().join("obj/cube_quads.obj")).unwrap()
    );
    scenetool().arg("convert").arg(&obj).arg("--force").arg("--as").arg("triangles").assert().success();
    let triangles =
        scenetool::syntax::parse_str(&std::fs::read_to_string(&scene_path).unwrap()).scene.unwrap();
    assert_eq!(triangles.objects.len(), 12);

    // --into keeps the existing header and appends.
    let mut base = scenetool::syntax::parse_str(&first).scene.unwrap();
    base.background = DVec3::new(0.5, 0.25, 0.125);
    let room = dir.path().join("room.scene");
    std::fs::write(&room, scenetool::export::scene::write_string(&base)).unwrap();
    let merged_path = dir.path().join("merged.scene");
    scenetool()
        .arg("convert")
        .arg(&obj)
        .arg("--into")
        .arg(&room)
        .arg("-o")
        .arg(&merged_path)
        .assert()
        .success();
    let merged_text = std::fs::read_to_string(&merged_path).unwrap();
    let merged = scenetool::lint::check_source(&merged_text);
    assert!(merged.diagnostics.is_empty(), "{:?}", merged.diagnostics);
    let merged = merged.scene.unwrap();
    assert_eq!(merged.background, base.background);
    assert_eq!(merged.viewport, base.viewport);
    assert_eq!(merged.objects.len(), base.objects.len() + 1);

    // A scene with errors is not appended to.
    let broken = dir.path().join("broken.scene");
    std::fs::write(&broken, "1 1 0 1 0").unwrap();
    let out = scenetool()
        .arg("convert")
        .arg(&obj)
        .arg("--into")
        .arg(&broken)
        .arg("-o")
        .arg(dir.path().join("never.scene"))
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("broken.scene has errors"), "{stderr}");
    assert!(!dir.path().join("never.scene").exists());
}

#[test]
fn cli_reports_import_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = scenetool()
        .arg("convert")
        .arg(fixtures().join("gltf/draco_required.gltf"))
        .arg("-o")
        .arg(dir.path().join("x.scene"))
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("KHR_draco_mesh_compression"), "{stderr}");
    assert!(!dir.path().join("x.scene").exists());
}

// --------------------------------------------------------- round trip ----

/// Every face's corners in world coordinates, in face order.
fn world_triangles(scene: &Scene) -> Vec<[DVec3; 3]> {
    let mut out = Vec::new();
    for o in &scene.objects {
        let m = o.transform.unwrap_or(DMat4::IDENTITY);
        match &o.shape {
            Shape::Polyhedron(p) => {
                out.extend(p.faces.iter().map(|f| f.map(|i| m.transform_point3(p.vertices[i as usize]))))
            }
            Shape::Triangle { vertices } => out.push(vertices.map(|v| m.transform_point3(v))),
            _ => {}
        }
    }
    out
}

fn round_trip(source: &Path) {
    let first = import_default(source).unwrap();
    let export = scenetool::export::gltf::export(&first.scene, &Default::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("round.glb");
    std::fs::write(&glb, export.to_glb().unwrap()).unwrap();
    let second = import_default(&glb).unwrap();
    let (a, b) = (world_triangles(&first.scene), world_triangles(&second.scene));
    assert_eq!(a.len(), b.len(), "{}: face count", source.display());
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs().max_element())).max(1e-30);
    for (ta, tb) in a.iter().zip(&b) {
        for (va, vb) in ta.iter().zip(tb) {
            assert!((*va - *vb).abs().max_element() <= 1e-6 * scale, "{}: {va} -> {vb}", source.display());
        }
    }
}

#[test]
fn obj_to_scene_to_gltf_to_scene_keeps_positions() {
    round_trip(&fixtures().join("obj/cube_quads.obj"));
    round_trip(&fixtures().join("obj/groups.obj"));
    let Some(assets) = assets() else { return };
    round_trip(&assets.join("obj/common-3d-test-models/stanford-bunny.obj"));
}

/// Every real asset that imports renders at once: no NaN or Inf sample, and
/// the framing puts the mesh in view (pixels other than the background; for
/// the solid models, a good share of the picture: sparse assets such as
/// `issue-319-002.obj`, two slivers far apart, cover little by nature).
#[test]
fn every_imported_asset_renders_in_view_without_nan() {
    let Some(dir) = assets() else { return };
    let mut rendered = 0;
    for path in files_with(&dir, &["obj", "gltf", "glb"]) {
        let Ok(import) = import_default(&path) else { continue };
        let scene = &import.scene;
        let (mut settings, _) = scenetool::render::RenderSettings::for_scene(scene, Some(64), None).unwrap();
        settings.threads = Some(1);
        // Texture paths are written relative to the model's folder.
        settings.base_dir = path.parent().unwrap().to_path_buf();
        let out = scenetool::render::render(scene, &settings, &|_| {})
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(out.stats.nonfinite_samples, 0, "{}", path.display());
        let background = scene.background.as_vec3().to_array();
        let covered = out.image.pixels.iter().filter(|p| **p != background).count();
        let solid = ["stanford-bunny", "teapot", "Duck", "Box"]
            .iter()
            .any(|name| path.file_stem().is_some_and(|s| s.to_string_lossy().starts_with(name)));
        let needed = if solid { out.image.pixels.len() / 40 } else { 1 };
        assert!(
            covered >= needed,
            "{}: the mesh covers only {covered} of {} pixels",
            path.display(),
            out.image.pixels.len()
        );
        rendered += 1;
    }
    assert!(rendered >= 20, "only {rendered} assets rendered");
}

/// Regression (fuzzing, gltf_import target): a primitive naming an accessor
/// that does not exist made gltf-json's validation panic.
#[test]
fn gltf_primitive_with_a_missing_accessor_is_an_error() {
    let path = fixtures().join("gltf/fuzz-missing-accessor.gltf");
    let Err(error) = import_default(&path) else { panic!("an error, not a scene") };
    let message = error.to_string();
    assert!(message.contains("fuzz-missing-accessor.gltf") && message.contains("accessor 0"), "{message}");
}

/// Regression (fuzzing, gltf_import target): a GLB header declaring a total
/// length below its own size made gltf's GLB reader overflow.
#[test]
fn glb_with_a_length_below_its_header_is_an_error() {
    let path = fixtures().join("gltf/fuzz-glb-short-length.glb");
    let Err(error) = import_default(&path) else { panic!("an error, not a scene") };
    let message = error.to_string();
    assert!(message.contains("fuzz-glb-short-length.glb") && message.contains("GLB"), "{message}");
}

/// Regression (fuzzing, gltf_import target): an image with neither a uri nor
/// a bufferView made gltf's `Image::source` unwrap `None`.
#[test]
fn gltf_image_without_a_source_is_an_error() {
    let path = fixtures().join("gltf/fuzz-image-without-source.glb");
    let Err(error) = import_default(&path) else { panic!("an error, not a scene") };
    let message = error.to_string();
    assert!(message.contains("fuzz-image-without-source.glb") && message.contains("images["), "{message}");
}
