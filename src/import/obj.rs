//! Wavefront OBJ through tobj.
//!
//! tobj is called with `triangulate: false` (it only fans, which is wrong for
//! concave polygons; we ear-clip, see [`super::triangulate`]), separate index
//! arrays (normals and UVs are not used: the format has neither, so files
//! that mix face formats cannot misalign anything), and a material loader of
//! our own (MTL problems are warnings; `\` separators, several libraries on
//! one line and texture options are handled). tobj reports no positions, so
//! when it fails the offending line is found by a scan of our own.

use super::paths::{self, Refusal};
use super::{Extras, Import, ImportError, ImportOptions, MeshPart, build_scene, push_face, warning};
use crate::diag::Diagnostics;
use crate::scene::Material;
use glam::DVec3;
use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

/// Imports an OBJ file.
pub fn import(path: &Path, options: &ImportOptions) -> Result<Import, ImportError> {
    let bytes =
        std::fs::read(path).map_err(|source| ImportError::Read { path: path.to_path_buf(), source })?;
    let text = String::from_utf8_lossy(&bytes);
    import_str(path, &text, options)
}

/// Imports OBJ text; `path` names it in messages and is the base for
/// `mtllib` and texture references.
pub fn import_str(path: &Path, text: &str, options: &ImportOptions) -> Result<Import, ImportError> {
    let (parts, extras, warnings) = load_parts(path, text, options)?;
    build_scene(path, parts, extras, options, warnings)
}

/// What a scan of the text finds before tobj sees it.
struct Prescan<'a> {
    /// The text with `p` and `l` lines blanked (tobj reads `l` as a face).
    filtered: Option<String>,
    skipped_elements: usize,
    usemtl: Vec<&'a str>,
}

fn prescan(text: &str) -> Prescan<'_> {
    let mut skipped_lines: Vec<std::ops::Range<usize>> = Vec::new();
    let mut usemtl = Vec::new();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let start = offset;
        offset += line.len();
        let trimmed = line.trim_start();
        let Some(&first) = trimmed.as_bytes().first() else { continue };
        // Only three keywords matter; checking the first byte keeps the scan cheap.
        if first != b'p' && first != b'l' && first != b'u' {
            continue;
        }
        let keyword = trimmed.split_whitespace().next().unwrap_or("");
        match keyword {
            "p" | "l" => skipped_lines.push(start..start + line.trim_end_matches(['\n', '\r']).len()),
            "usemtl" => usemtl.push(trimmed.split_once(char::is_whitespace).map_or("", |(_, n)| n.trim())),
            _ => {}
        }
    }
    let filtered = (!skipped_lines.is_empty()).then(|| {
        let mut bytes = text.as_bytes().to_vec();
        for range in &skipped_lines {
            // Blank the line but keep it, so that line numbers stay right.
            bytes[range.clone()].fill(b' ');
        }
        String::from_utf8(bytes).unwrap_or_default()
    });
    Prescan { filtered, skipped_elements: skipped_lines.len(), usemtl }
}

fn obj_error(
    path: &Path,
    line: Option<usize>,
    message: impl Into<String>,
    help: Option<&str>,
) -> ImportError {
    ImportError::Obj {
        path: path.to_path_buf(),
        line,
        message: message.into(),
        help: help.map(str::to_string),
    }
}

fn model_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn load_parts(
    path: &Path,
    text: &str,
    options: &ImportOptions,
) -> Result<(Vec<MeshPart>, Extras, Diagnostics), ImportError> {
    let dir = model_dir(path);
    let scan = prescan(text);
    let source = scan.filtered.as_deref().unwrap_or(text);
    let warnings = RefCell::new(Diagnostics::default());
    let load_options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let loaded = catch_unwind(AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut Cursor::new(source.as_bytes()), &load_options, |lib| {
            load_mtl(path, &dir, lib, options, &warnings)
        })
    }));
    let mut warnings = warnings.into_inner();
    // The format keeps neither normals nor UVs, so a bad reference to one
    // must not cost the geometry: read again with positions only (the
    // reading, with its own diagnostics, and the text it read).
    let positions_only = || {
        let text = strip_attribute_indices(source);
        let again = RefCell::new(Diagnostics::default());
        let retried = catch_unwind(AssertUnwindSafe(|| {
            tobj::load_obj_buf(&mut Cursor::new(text.as_bytes()), &load_options, |lib| {
                load_mtl(path, &dir, lib, options, &again)
            })
        }));
        (retried, again.into_inner(), text)
    };
    let ignored = |line: Option<usize>, what: &str| {
        warning(
            "import::attribute_index",
            format!(
                "{}{}: {what}; normal and texture indices are ignored (the scene format uses neither)",
                path.display(),
                line.map(|l| format!(":{l}")).unwrap_or_default()
            ),
        )
    };
    let (models, materials) = match loaded {
        Ok(Ok((models, materials))) => (models, materials.unwrap_or_default()),
        Ok(Err(e @ (tobj::LoadError::FaceNormalOutOfBounds | tobj::LoadError::FaceTexCoordOutOfBounds))) => {
            let problem = if e == tobj::LoadError::FaceNormalOutOfBounds {
                Problem::NormalIndex
            } else {
                Problem::TexcoordIndex
            };
            warnings.push(ignored(locate(source, problem), &e.to_string()));
            let (retried, again, text) = positions_only();
            warnings.extend(again);
            match retried {
                Ok(Ok((models, materials))) => (models, materials.unwrap_or_default()),
                Ok(Err(e)) => return Err(tobj_error(path, &text, e)),
                Err(_) => return Err(obj_error(path, None, "the OBJ reader failed on this file", None)),
            }
        }
        Ok(Err(e)) => return Err(tobj_error(path, source, e)),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            // tobj's index arithmetic overflows (a panic in debug builds, a
            // wrapped index and `FaceTexCoordOutOfBounds` in release ones)
            // on a relative index before the elements it counts back over.
            // Where positions alone read, it was a normal or texture index:
            // the warning and the geometry of the release build, in both.
            match positions_only() {
                (Ok(Ok((models, materials))), again, _) => {
                    let what =
                        format!("a normal or texture index is out of bounds (the OBJ reader failed: {what})");
                    warnings.push(ignored(locate(source, Problem::AnyIndex), &what));
                    warnings.extend(again);
                    (models, materials.unwrap_or_default())
                }
                _ => {
                    return Err(obj_error(
                        path,
                        locate(source, Problem::AnyIndex),
                        format!("the OBJ reader failed on this file ({what})"),
                        Some("this usually means a face index is out of range; check the `f` lines"),
                    ));
                }
            }
        }
    };
    if scan.skipped_elements > 0 {
        warnings.push(warning(
            "import::points_lines",
            format!(
                "{}: {} point/line element(s) (`p`, `l`) skipped: the scene format has no points or lines",
                path.display(),
                scan.skipped_elements
            ),
        ));
    }
    let known: HashSet<&str> = materials.iter().map(|m| m.name.as_str()).collect();
    let mut reported = HashSet::new();
    for name in &scan.usemtl {
        if !name.is_empty() && !known.contains(name) && reported.insert(*name) {
            warnings.push(warning(
                "import::unknown_material",
                format!(
                    "{}: `usemtl {name}` names no loaded material; the default material is used",
                    path.display()
                ),
            ));
        }
    }

    let mapped: Vec<(Material, Option<String>)> =
        materials.iter().map(|m| map_material(path, &dir, m, options, &mut warnings)).collect();

    // tobj starts a new model at every `o`, `g` and material change; objects
    // are rebuilt per (name, material), since a polyhedron has one material.
    let mut parts: Vec<MeshPart> = Vec::new();
    let mut index_of: HashMap<(String, Option<usize>), usize> = HashMap::new();
    let mut dropped = 0usize;
    let mut short_faces = 0usize;
    let mut non_planar = 0usize;
    let mut ring: Vec<u32> = Vec::new();
    let mut scratch: Vec<[u32; 3]> = Vec::new();
    for model in &models {
        let mesh = &model.mesh;
        if let Some(bad) = mesh.positions.iter().position(|x| !x.is_finite()) {
            let value = mesh.positions[bad];
            return Err(obj_error(
                path,
                locate(source, Problem::NonFinite),
                format!("vertex coordinate {value} is not a finite number"),
                Some("fix or remove the vertex; NaN and infinite coordinates cannot be rendered"),
            ));
        }
        let material_id = mesh.material_id.filter(|&i| i < mapped.len());
        let key = (model.name.clone(), material_id);
        let slot = *index_of.entry(key).or_insert_with(|| {
            let (material, texture) =
                material_id.map(|i| mapped[i].clone()).unwrap_or_else(|| (Material::default(), None));
            let name = match material_id {
                Some(i)
                    if models
                        .iter()
                        .any(|m| m.name == model.name && m.mesh.material_id != mesh.material_id) =>
                {
                    format!("{}/{}", model.name, materials[i].name)
                }
                _ => model.name.clone(),
            };
            parts.push(MeshPart {
                name: Some(name),
                material,
                texture,
                vertices: Vec::new(),
                faces: Vec::new(),
                transform: None,
            });
            parts.len() - 1
        });
        let part = &mut parts[slot];
        let base = part.vertices.len() as u32;
        part.vertices.extend(mesh.positions.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])));
        part.faces.reserve(mesh.indices.len() / 3);
        if mesh.face_arities.is_empty() {
            for tri in mesh.indices.chunks_exact(3) {
                let t = [base + tri[0], base + tri[1], base + tri[2]];
                if !push_face(&part.vertices, &mut part.faces, t) {
                    dropped += 1;
                }
            }
        } else {
            let mut offset = 0usize;
            for &arity in &mesh.face_arities {
                let arity = arity as usize;
                let face = &mesh.indices[offset..offset + arity];
                offset += arity;
                if arity < 3 {
                    short_faces += 1;
                    continue;
                }
                ring.clear();
                ring.extend(face.iter().map(|&i| base + i));
                scratch.clear();
                if !super::triangulate_polygon(&part.vertices, &ring, &mut scratch) {
                    non_planar += 1;
                }
                for &t in &scratch {
                    if !push_face(&part.vertices, &mut part.faces, t) {
                        dropped += 1;
                    }
                }
            }
        }
    }
    if short_faces > 0 {
        warnings.push(warning(
            "import::short_faces",
            format!("{}: {short_faces} face(s) with fewer than 3 vertices skipped", path.display()),
        ));
    }
    if non_planar > 0 {
        warnings.push(warning(
            "import::non_planar",
            format!(
                "{}: {non_planar} polygon(s) are not planar (off their plane by more than 0.1 % of their size); \
                 triangulated as they are",
                path.display()
            ),
        ));
    }
    let used: HashSet<Option<usize>> = index_of.keys().map(|(_, m)| *m).collect();
    let extras = Extras { materials: used.len(), dropped_faces: dropped, ..Extras::default() };
    Ok((parts, extras, warnings))
}

/// The material loader handed to tobj: never fails (a problem becomes a
/// warning and an empty library), so that the geometry always loads.
fn load_mtl(
    obj: &Path,
    dir: &Path,
    requested: &Path,
    options: &ImportOptions,
    warnings: &RefCell<Diagnostics>,
) -> tobj::MTLLoadResult {
    let raw = requested.to_string_lossy().replace('\\', "/");
    let mut text = String::new();
    for name in split_mtllib(dir, &raw) {
        let file = match paths::resolve(dir, &name, options.allow_outside_paths) {
            Ok(file) => file,
            Err(refusal) => {
                warnings.borrow_mut().push(refused(obj, "material library", &name, &refusal));
                continue;
            }
        };
        match std::fs::read(&file) {
            Ok(bytes) => {
                let rel_dir = Path::new(&name).parent().map(|p| p.to_string_lossy().into_owned());
                text.push_str(&preprocess_mtl(&String::from_utf8_lossy(&bytes), rel_dir.as_deref()));
                text.push('\n');
            }
            Err(e) => warnings.borrow_mut().push(warning(
                "import::missing_mtl",
                format!(
                    "{}: material library {name:?} cannot be read ({e}); its materials are replaced by the default",
                    obj.display()
                ),
            )),
        }
    }
    match tobj::load_mtl_buf(&mut Cursor::new(text.as_bytes())) {
        Ok(result) => Ok(result),
        Err(e) => {
            warnings.borrow_mut().push(warning(
                "import::mtl",
                format!(
                    "{}: material library {raw:?} is malformed ({e}); its materials are ignored",
                    obj.display()
                ),
            ));
            Ok((Vec::new(), Default::default()))
        }
    }
}

fn refused(obj: &Path, what: &str, name: &str, refusal: &Refusal) -> crate::diag::Diagnostic {
    let why = match refusal {
        Refusal::Outside => "is outside the model's folder (pass --allow-outside-paths to accept it)",
        Refusal::Scheme => "is a URL, not a file",
    };
    warning("import::outside_path", format!("{}: {what} {name:?} {why}; ignored", obj.display()))
}

/// The text with every face corner cut to its position index (`1/2/3` ->
/// `1`), line for line.
fn strip_attribute_indices(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.split_inclusive('\n') {
        let trimmed = line.trim_start();
        if trimmed.starts_with("f ") || trimmed.starts_with("f\t") {
            out.push('f');
            for corner in trimmed[1..].split_whitespace() {
                out.push(' ');
                out.push_str(corner.split('/').next().unwrap_or(""));
            }
            out.push('\n');
        } else {
            out.push_str(line);
        }
    }
    out
}

/// The files named on one `mtllib` line: the whole rest of the line when
/// such a file exists (names with spaces), else every name ending in `.mtl`
/// (several libraries on one line), else each word.
fn split_mtllib(dir: &Path, raw: &str) -> Vec<String> {
    let raw = raw.trim();
    if dir.join(raw).is_file() {
        return vec![raw.to_string()];
    }
    let lower = raw.to_ascii_lowercase();
    let mut names = Vec::new();
    let mut start = 0;
    let mut search = 0;
    while let Some(found) = lower[search..].find(".mtl") {
        let end = search + found + 4;
        if end == raw.len() || raw[end..].starts_with(char::is_whitespace) {
            names.push(raw[start..end].trim().to_string());
            start = end;
        }
        search = end;
    }
    if names.len() > 1 && names.iter().all(|n| dir.join(n).is_file()) {
        return names;
    }
    let words: Vec<String> = raw.split_whitespace().map(str::to_string).collect();
    if words.len() > 1 && words.iter().any(|w| dir.join(w).is_file()) {
        return words;
    }
    vec![raw.to_string()]
}

/// How many arguments each texture-map option takes (`-o`, `-s`, `-t` take
/// one to three numbers).
fn option_arity(option: &str) -> Option<(usize, usize)> {
    match option {
        "-blendu" | "-blendv" | "-cc" | "-clamp" | "-bm" | "-boost" | "-texres" | "-imfchan" | "-type" => {
            Some((1, 1))
        }
        "-mm" => Some((2, 2)),
        "-o" | "-s" | "-t" => Some((1, 3)),
        _ => None,
    }
}

/// Rewrites texture lines so that tobj sees only the file name: options
/// removed, `\` turned into `/`, and the name made relative to the OBJ's
/// folder (MTL texture names are relative to the MTL file).
fn preprocess_mtl(text: &str, rel_dir: Option<&str>) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let mut words = line.split_whitespace();
        let keyword = words.next().unwrap_or("");
        let is_map = keyword.starts_with("map_")
            || matches!(keyword, "bump" | "disp" | "decal" | "refl" | "norm" | "map_bump" | "map_Bump");
        if !is_map {
            out.push_str(line);
            out.push('\n');
            continue;
        }
        let rest: Vec<&str> = words.collect();
        let mut name: Vec<&str> = Vec::new();
        let mut i = 0;
        while i < rest.len() {
            if let Some((min, max)) = option_arity(rest[i]) {
                i += 1 + min;
                let mut extra = min;
                while extra < max && i < rest.len() && rest[i].parse::<f64>().is_ok() {
                    i += 1;
                    extra += 1;
                }
                continue;
            }
            name.push(rest[i]);
            i += 1;
        }
        if name.is_empty() {
            continue; // nothing but options: drop the line rather than fail the library
        }
        let file = name.join(" ").replace('\\', "/");
        let file = match rel_dir {
            Some(d) if !d.is_empty() => format!("{d}/{file}"),
            _ => file,
        };
        out.push_str(keyword);
        out.push(' ');
        out.push_str(&file);
        out.push('\n');
    }
    out
}

/// Maps an MTL material to the format's fields (see docs/convert.md).
fn map_material(
    obj: &Path,
    dir: &Path,
    m: &tobj::Material,
    options: &ImportOptions,
    warnings: &mut Diagnostics,
) -> (Material, Option<String>) {
    let mut out = Material::default();
    if let Some(kd) = m.diffuse {
        out.color = DVec3::from_array(kd);
        out.kd = 1.0;
    }
    if let Some(ka) = m.ambient {
        out.ka = ka.iter().copied().fold(0.0, f64::max);
    }
    if let Some(ks) = m.specular {
        out.ks = ks.iter().copied().fold(0.0, f64::max);
    }
    if let Some(ns) = m.shininess {
        out.specular_exponent = ns;
    }
    if let Some(ni) = m.optical_density {
        out.refractive_index = ni;
    }
    let tr = m.unknown_param.get("Tr").and_then(|s| s.trim().parse::<f64>().ok());
    out.kt = match (m.dissolve, tr) {
        (Some(d), _) => 1.0 - d,
        (None, Some(tr)) => tr,
        (None, None) => 0.0,
    };
    match m.illumination_model {
        // Colour only / no highlight.
        Some(0 | 1) => out.ks = 0.0,
        // Every model with "reflection on" (ray traced or not, Fresnel or not).
        Some(3..=9) => out.reflective = true,
        _ => {}
    }
    let texture =
        m.diffuse_texture.as_deref().and_then(|name| texture_path(obj, dir, name, options, warnings));
    (super::sanitize_material(out), texture)
}

/// Resolves a texture reference; a refused or missing file is a warning and
/// no texture.
fn texture_path(
    obj: &Path,
    dir: &Path,
    name: &str,
    options: &ImportOptions,
    warnings: &mut Diagnostics,
) -> Option<String> {
    let file = match paths::resolve(dir, name, options.allow_outside_paths) {
        Ok(f) => f,
        Err(refusal) => {
            warnings.push(refused(obj, "texture", name, &refusal));
            return None;
        }
    };
    if !file.is_file() {
        warnings.push(warning(
            "import::missing_texture",
            format!("{}: texture {name:?} not found (looked for {}); ignored", obj.display(), file.display()),
        ));
        return None;
    }
    let base = options.scene_dir.clone().unwrap_or_else(|| dir.to_path_buf());
    let rel = paths::relative_to(&file, &base);
    if rel.contains('"') {
        warnings.push(warning(
            "import::texture_name",
            format!(
                "{}: texture path {rel:?} contains a double quote, which the format cannot hold",
                obj.display()
            ),
        ));
        return None;
    }
    Some(rel)
}

/// Classes of problems [`locate`] looks for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Problem {
    NonFinite,
    BadNumber(&'static str),
    VertexIndex,
    TexcoordIndex,
    NormalIndex,
    AnyIndex,
    FaceSyntax,
}

/// Translates a tobj error, with the line found by [`locate`].
fn tobj_error(path: &Path, text: &str, e: tobj::LoadError) -> ImportError {
    use tobj::LoadError as E;
    let (problem, help) = match e {
        E::PositionParseError | E::ScalingByZeroError | E::ColorParseError => (
            Problem::BadNumber("v"),
            "a `v` line needs three numbers, optionally followed by w (non-zero) or r g b",
        ),
        E::NormalParseError => (Problem::BadNumber("vn"), "a `vn` line needs three numbers"),
        E::TexcoordParseError => (Problem::BadNumber("vt"), "a `vt` line needs at least two numbers"),
        E::FaceVertexOutOfBounds => (
            Problem::VertexIndex,
            "OBJ vertex indices start at 1 (negative ones count back from the last `v`); 0 is invalid",
        ),
        E::FaceTexCoordOutOfBounds => {
            (Problem::TexcoordIndex, "the texture-coordinate index refers to a `vt` that does not exist")
        }
        E::FaceNormalOutOfBounds => {
            (Problem::NormalIndex, "the normal index refers to a `vn` that does not exist")
        }
        E::FaceParseError | E::InvalidPolygon => {
            (Problem::FaceSyntax, "a face is `f v1[/vt1][/vn1] v2... ` with at least one vertex")
        }
        _ => (Problem::AnyIndex, "check the file with a mesh viewer or re-export it"),
    };
    obj_error(path, locate(text, problem), format!("cannot read OBJ: {e}"), Some(help))
}

/// The 1-based line of the first occurrence of `problem`, by a simple scan
/// that tracks the counts of `v`, `vt` and `vn` as a reader does.
fn locate(text: &str, problem: Problem) -> Option<usize> {
    let (mut nv, mut nvt, mut nvn) = (0i64, 0i64, 0i64);
    for (number, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let keyword = words.next().unwrap_or("");
        let values: Vec<&str> = words.collect();
        let floats = || values.iter().map(|w| w.parse::<f64>()).collect::<Result<Vec<f64>, _>>();
        match keyword {
            "v" | "vt" | "vn" => {
                match problem {
                    Problem::NonFinite
                        if keyword == "v"
                            && values
                                .iter()
                                .take(3)
                                .any(|w| w.parse::<f64>().is_ok_and(|x| !x.is_finite())) =>
                    {
                        return Some(number + 1);
                    }
                    Problem::BadNumber(k) if k == keyword => {
                        let bad = match floats() {
                            Err(_) => true,
                            Ok(f) if k == "v" => {
                                !(f.len() == 3 || f.len() == 6 || (f.len() == 4 && f[3] != 0.0))
                            }
                            Ok(f) if k == "vn" => f.len() != 3,
                            Ok(f) => f.len() < 2,
                        };
                        if bad {
                            return Some(number + 1);
                        }
                    }
                    _ => {}
                }
                match keyword {
                    "v" => nv += 1,
                    "vt" => nvt += 1,
                    _ => nvn += 1,
                }
            }
            "f" => {
                if values.is_empty() && problem == Problem::FaceSyntax {
                    return Some(number + 1);
                }
                for corner in &values {
                    let mut fields = corner.split('/');
                    let counts = [nv, nvt, nvn];
                    for (slot, count) in counts.iter().enumerate() {
                        let Some(field) = fields.next() else { break };
                        if field.is_empty() && slot > 0 {
                            continue;
                        }
                        let Ok(index) = field.parse::<i64>() else {
                            if problem == Problem::FaceSyntax || problem == Problem::AnyIndex {
                                return Some(number + 1);
                            }
                            continue;
                        };
                        let resolved = if index < 0 { count + index + 1 } else { index };
                        let wanted = match problem {
                            Problem::VertexIndex => slot == 0,
                            Problem::TexcoordIndex => slot == 1,
                            Problem::NormalIndex => slot == 2,
                            Problem::AnyIndex => true,
                            _ => false,
                        };
                        if wanted && (resolved < 1 || resolved > *count) {
                            return Some(number + 1);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}
