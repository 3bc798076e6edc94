//! glTF 2.0 (`.gltf` with external or data-URI buffers, `.glb`) through the
//! gltf crate.
//!
//! The document is opened from its JSON ourselves (so that required
//! extensions get one clear message, and KHR_mesh_quantization, which the
//! crate refuses, can be read: it is removed from `extensionsRequired` and
//! its integer accessors are dequantized here), then validated by the crate;
//! buffers are loaded with `gltf::import_buffers`. Images are never decoded:
//! a texture is only a path in the scene.

use super::paths::{self, Refusal};
use super::{Extras, Import, ImportError, ImportOptions, MeshPart, build_scene, push_face, warning};
use crate::diag::Diagnostics;
use crate::scene::{Light, Material, Viewport};
use glam::{DMat4, DQuat, DVec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;
use std::borrow::Cow;
use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

/// Extensions that change how geometry is stored and that we cannot decode.
const COMPRESSION_HELP: &str = "decompress the model first, e.g. `gltf-transform copy in.glb out.glb` \
     (Draco, meshopt) or re-export it without compression";

/// Imports a `.gltf` or `.glb` file.
pub fn import(path: &Path, options: &ImportOptions) -> Result<Import, ImportError> {
    let bytes =
        std::fs::read(path).map_err(|source| ImportError::Read { path: path.to_path_buf(), source })?;
    import_slice(path, &bytes, options)
}

fn gltf_error(path: &Path, message: impl Into<String>, help: Option<&str>) -> ImportError {
    ImportError::Gltf { path: path.to_path_buf(), message: message.into(), help: help.map(str::to_string) }
}

/// Every accessor a mesh primitive names must exist: gltf-json 1.4.1's
/// validation indexes `accessors` with a primitive's POSITION index without
/// a bounds check and panics (found by `fuzz/fuzz_targets/gltf_import.rs`).
fn check_accessor_references(path: &Path, root: &gltf::json::Root) -> Result<(), ImportError> {
    let count = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let attributes = primitive.attributes.values().map(|a| a.value());
            let indices = primitive.indices.iter().map(|a| a.value());
            let targets = primitive.targets.iter().flatten().flat_map(|t| {
                [&t.positions, &t.normals, &t.tangents].into_iter().flatten().map(|a| a.value())
            });
            if let Some(bad) = attributes.chain(indices).chain(targets).find(|&i| i >= count) {
                return Err(gltf_error(
                    path,
                    format!(
                        "invalid glTF: meshes[{m}].primitives[{p}] refers to accessor {bad}, but there are {count}"
                    ),
                    Some("check the file with the Khronos glTF-Validator"),
                ));
            }
        }
    }
    Ok(())
}

/// Every image must name its data: a `uri`, or a `bufferView` that exists
/// with a `mimeType`. gltf 1.4.1's `Image::source` unwraps both (found by
/// fuzzing), and its validation does not require them.
fn check_image_sources(path: &Path, root: &gltf::json::Root) -> Result<(), ImportError> {
    for (i, image) in root.images.iter().enumerate() {
        let ok = match &image.buffer_view {
            Some(view) => view.value() < root.buffer_views.len() && image.mime_type.is_some(),
            None => image.uri.is_some(),
        };
        if !ok {
            return Err(gltf_error(
                path,
                format!("invalid glTF: images[{i}] needs a uri, or an existing bufferView with a mimeType"),
                Some("check the file with the Khronos glTF-Validator"),
            ));
        }
    }
    Ok(())
}

/// Imports glTF or GLB bytes; `path` names them in messages and is the base
/// for relative URIs.
pub fn import_slice(path: &Path, bytes: &[u8], options: &ImportOptions) -> Result<Import, ImportError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let (json, blob): (Cow<[u8]>, Option<Vec<u8>>) = if bytes.starts_with(b"glTF") {
        // gltf 1.4.1 subtracts the header size from the declared length
        // unchecked (found by fuzzing); refuse such headers first, and catch
        // whatever else its chunk splitting may trip over.
        if let Some(declared) = bytes.get(8..12).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])) {
            if declared < 12 {
                return Err(gltf_error(
                    path,
                    format!("not a valid GLB file: its header declares a total length of {declared} bytes"),
                    None,
                ));
            }
        }
        let glb = catch_unwind(|| gltf::binary::Glb::from_slice(bytes))
            .map_err(|_| {
                gltf_error(path, "not a valid GLB file: inconsistent chunk lengths".to_string(), None)
            })?
            .map_err(|e| gltf_error(path, format!("not a valid GLB file: {e}"), None))?;
        (glb.json, glb.bin.map(Cow::into_owned))
    } else {
        (Cow::Borrowed(bytes), None)
    };
    let mut value: serde_json::Value = serde_json::from_slice(&json).map_err(|e| {
        gltf_error(path, format!("not valid glTF JSON (line {}, column {}): {e}", e.line(), e.column()), None)
    })?;
    strip_supported_required(path, &mut value)?;
    let root: gltf::json::Root = serde_json::from_value(value)
        .map_err(|e| gltf_error(path, format!("not a glTF 2.0 document: {e}"), None))?;
    check_accessor_references(path, &root)?;
    check_image_sources(path, &root)?;
    // gltf-json's validation itself indexes arrays unchecked in places; the
    // check above covers the case fuzzing found, this catches the rest.
    let validated = catch_unwind(AssertUnwindSafe(|| gltf::Document::from_json(root))).map_err(|_| {
        gltf_error(path, "invalid glTF: the document's references are inconsistent".to_string(), None)
    })?;
    let document = validated.map_err(|e| match e {
        gltf::Error::Validation(errors) => {
            let list: Vec<String> = errors.iter().take(5).map(|(p, e)| format!("{p}: {e}")).collect();
            let more =
                if errors.len() > 5 { format!(" (and {} more)", errors.len() - 5) } else { String::new() };
            gltf_error(
                path,
                format!("invalid glTF: {}{more}", list.join("; ")),
                Some("check the file with the Khronos glTF-Validator"),
            )
        }
        other => gltf_error(path, format!("invalid glTF: {other}"), None),
    })?;
    check_uris(path, &dir, &document, options)?;
    let buffers = gltf::import_buffers(&document, Some(&dir), blob)
        .map_err(|e| gltf_error(path, format!("cannot load buffers: {e}"), None))?;

    // The gltf crate indexes buffer data without checks in places (strides,
    // empty sparse sections); a malformed file must give an error, not a panic.
    let walked = catch_unwind(AssertUnwindSafe(|| walk(path, &dir, &document, &buffers, options)));
    let (parts, extras, warnings) = match walked {
        Ok(result) => result?,
        Err(_) => {
            return Err(gltf_error(
                path,
                "the glTF reader failed on malformed accessor data",
                Some("check the file with the Khronos glTF-Validator"),
            ));
        }
    };
    build_scene(path, parts, extras, options, warnings)
}

/// Refuses required extensions we cannot honour, with one clear message;
/// removes KHR_mesh_quantization, which we decode ourselves.
fn strip_supported_required(path: &Path, value: &mut serde_json::Value) -> Result<(), ImportError> {
    let Some(required) = value.get_mut("extensionsRequired").and_then(|v| v.as_array_mut()) else {
        return Ok(());
    };
    for ext in required.iter().filter_map(|e| e.as_str()) {
        let help = match ext {
            "KHR_mesh_quantization" => continue,
            _ if gltf::json::extensions::ENABLED_EXTENSIONS.contains(&ext) => continue,
            "KHR_draco_mesh_compression" | "EXT_meshopt_compression" => COMPRESSION_HELP.to_string(),
            _ => format!(
                "scenetool reads core glTF 2.0 plus KHR_mesh_quantization, KHR_lights_punctual, \
                 KHR_materials_transmission and KHR_materials_ior; convert the model without {ext} \
                 (e.g. with gltf-transform)"
            ),
        };
        return Err(ImportError::UnsupportedExtension {
            path: path.to_path_buf(),
            extension: ext.to_string(),
            help,
        });
    }
    required.retain(|e| e.as_str() != Some("KHR_mesh_quantization"));
    Ok(())
}

/// Buffer and image URIs must be relative and stay in the model's folder.
fn check_uris(
    path: &Path,
    dir: &Path,
    document: &gltf::Document,
    options: &ImportOptions,
) -> Result<(), ImportError> {
    let mut uris: Vec<(&str, &str)> = Vec::new();
    for buffer in document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source() {
            uris.push(("buffer", uri));
        }
    }
    for image in document.images() {
        if let gltf::image::Source::Uri { uri, .. } = image.source() {
            uris.push(("image", uri));
        }
    }
    for (what, uri) in uris {
        if uri.starts_with("data:") {
            continue;
        }
        match paths::resolve(dir, &paths::percent_decode(uri), options.allow_outside_paths) {
            Ok(file) => {
                if what == "buffer" && !file.is_file() {
                    return Err(gltf_error(
                        path,
                        format!("buffer {uri:?} not found (looked for {})", file.display()),
                        Some("keep the .bin files next to the .gltf they came with"),
                    ));
                }
            }
            Err(Refusal::Outside) => {
                return Err(ImportError::OutsidePath { path: path.to_path_buf(), uri: uri.to_string() });
            }
            Err(Refusal::Scheme) => {
                return Err(gltf_error(
                    path,
                    format!("{what} URI {uri:?} is not a relative file path or a data: URI"),
                    Some("download the referenced file and refer to it by a relative path"),
                ));
            }
        }
    }
    Ok(())
}

type Walked = (Vec<MeshPart>, Extras, Diagnostics);

fn node_matrix(node: &gltf::Node) -> DMat4 {
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            DMat4::from_cols_array_2d(&matrix.map(|col| col.map(f64::from)))
        }
        gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
            let q = DQuat::from_xyzw(
                rotation[0] as f64,
                rotation[1] as f64,
                rotation[2] as f64,
                rotation[3] as f64,
            );
            // Exporters write slightly non-unit quaternions; normalise them.
            let q = if q.length() > 0.0 && q.is_finite() { q.normalize() } else { DQuat::IDENTITY };
            DMat4::from_scale_rotation_translation(
                DVec3::from_array(scale.map(f64::from)),
                q,
                DVec3::from_array(translation.map(f64::from)),
            )
        }
    }
}

fn walk(
    path: &Path,
    dir: &Path,
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    options: &ImportOptions,
) -> Result<Walked, ImportError> {
    let mut warnings = Diagnostics::default();
    let roots: Vec<gltf::Node> = match document.default_scene().or_else(|| document.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            let mut is_child = vec![false; document.nodes().len()];
            for node in document.nodes() {
                for child in node.children() {
                    is_child[child.index()] = true;
                }
            }
            document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    let mut parts = Vec::new();
    let mut extras = Extras::default();
    let mut materials: HashMap<Option<usize>, (Material, Option<String>)> = HashMap::new();
    let mut skipped_modes: HashMap<&'static str, usize> = HashMap::new();
    let mut orthographic = false;
    let mut visited = vec![false; document.nodes().len()];
    let mut stack: Vec<(gltf::Node, DMat4)> = roots.into_iter().rev().map(|n| (n, DMat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut visited[node.index()], true) {
            return Err(gltf_error(
                path,
                format!(
                    "node {} is reached twice: the node hierarchy has a cycle or a shared child, which glTF forbids",
                    node.index()
                ),
                Some("each node may have at most one parent; re-export the model"),
            ));
        }
        let world = parent * node_matrix(&node);
        for child in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((child, world));
        }
        if let Some(camera) = node.camera() {
            match camera.projection() {
                gltf::camera::Projection::Perspective(p) if extras.viewport.is_none() => {
                    extras.viewport = camera_viewport(&world, p.yfov(), p.aspect_ratio(), p.znear());
                }
                gltf::camera::Projection::Orthographic(_) => orthographic = true,
                _ => {}
            }
        }
        if let Some(light) = node.light() {
            let color = DVec3::from_array(light.color().map(f64::from)).clamp(DVec3::ZERO, DVec3::ONE);
            let scale = (light.intensity() as f64).clamp(0.0, 1.0);
            let position = world.transform_point3(DVec3::ZERO);
            let name = light.name().map(|n| format!(" {n:?}")).unwrap_or_default();
            match light.kind() {
                gltf::khr_lights_punctual::Kind::Point => {
                    extras.lights.push(Light { intensity: color * scale, position, radius: None });
                }
                gltf::khr_lights_punctual::Kind::Spot { .. } => {
                    extras.lights.push(Light { intensity: color * scale, position, radius: None });
                    warnings.push(warning(
                        "import::light",
                        format!(
                            "{}: spot light{name} imported as a point light (its cone is dropped)",
                            path.display()
                        ),
                    ));
                }
                gltf::khr_lights_punctual::Kind::Directional => warnings.push(warning(
                    "import::light",
                    format!(
                        "{}: directional light{name} skipped: the format has only point lights",
                        path.display()
                    ),
                )),
            }
        }
        let Some(mesh) = node.mesh() else { continue };
        let det = world.determinant();
        let scale = world.x_axis.truncate().length()
            * world.y_axis.truncate().length()
            * world.z_axis.truncate().length();
        // The format's matrices must be affine and invertible.
        let affine = world.row(3) == glam::DVec4::W;
        if !affine || !world.is_finite() || det.is_nan() || det.abs() <= 1e-12 * scale {
            warnings.push(warning(
                "import::singular_transform",
                format!(
                    "{}: node {} has a singular, projective or non-finite transform (zero scale?); \
                     its mesh is skipped",
                    path.display(),
                    node.index()
                ),
            ));
            continue;
        }
        let primitive_count = mesh.primitives().len();
        for primitive in mesh.primitives() {
            let mode = primitive.mode();
            let mode_name = match mode {
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => None,
                Mode::Points => Some("points"),
                Mode::Lines => Some("lines"),
                Mode::LineLoop => Some("line loops"),
                Mode::LineStrip => Some("line strips"),
            };
            if let Some(name) = mode_name {
                *skipped_modes.entry(name).or_default() += 1;
                continue;
            }
            let label = format!("mesh {} primitive {}", mesh.index(), primitive.index());
            let Some(accessor) = primitive.get(&gltf::Semantic::Positions) else {
                warnings.push(warning(
                    "import::no_positions",
                    format!("{}: {label} has no POSITION attribute; skipped", path.display()),
                ));
                continue;
            };
            let mut vertices = read_vec3(&accessor, buffers)
                .map_err(|m| gltf_error(path, format!("{label}: POSITION {m}"), None))?;
            if let Some(v) = vertices.iter().find(|v| !v.is_finite()) {
                return Err(gltf_error(path, format!("{label}: vertex position {v} is not finite"), None));
            }
            let n = vertices.len();
            let indices: Vec<u32> = match primitive.indices() {
                Some(acc) => read_indices(&acc, buffers)
                    .map_err(|m| gltf_error(path, format!("{label}: indices {m}"), None))?,
                None => (0..n as u32).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
                return Err(gltf_error(
                    path,
                    format!("{label}: index {bad} is out of range (POSITION has {n} vertices)"),
                    Some("the file is corrupt; re-export it"),
                ));
            }
            let triangles = assemble(mode, &indices);
            let flip = det < 0.0;
            let transform = if options.bake_transforms {
                vertices.iter_mut().for_each(|v| *v = world.transform_point3(*v));
                None
            } else if world.abs_diff_eq(DMat4::IDENTITY, 1e-15) {
                None
            } else {
                Some(world)
            };
            let mut faces = Vec::with_capacity(triangles.len());
            for t in triangles {
                // A mirroring transform turns counter-clockwise into clockwise.
                let t = if flip { [t[0], t[2], t[1]] } else { t };
                if !push_face(&vertices, &mut faces, t) {
                    extras.dropped_faces += 1;
                }
            }
            let material_key = primitive.material().index();
            let (material, texture) = materials
                .entry(material_key)
                .or_insert_with(|| map_material(path, dir, &primitive.material(), options, &mut warnings))
                .clone();
            let base_name = node
                .name()
                .or(mesh.name())
                .map(str::to_string)
                .unwrap_or_else(|| format!("node{}", node.index()));
            let name =
                if primitive_count > 1 { format!("{base_name}/{}", primitive.index()) } else { base_name };
            parts.push(MeshPart { name: Some(name), material, texture, vertices, faces, transform });
        }
    }
    if orthographic {
        warnings.push(warning(
            "import::camera",
            format!(
                "{}: orthographic camera(s) skipped: the format's eye is a point (perspective only)",
                path.display()
            ),
        ));
    }
    let mut modes: Vec<_> = skipped_modes.into_iter().collect();
    modes.sort();
    for (name, count) in modes {
        warnings.push(warning(
            "import::primitive_mode",
            format!(
                "{}: {count} primitive(s) of {name} skipped: the format has only surfaces",
                path.display()
            ),
        ));
    }
    extras.materials = materials.len();
    Ok((parts, extras, warnings))
}

/// The format's viewport for a glTF perspective camera: the camera looks
/// along its local -Z with +Y up; the window is put at the near plane.
fn camera_viewport(world: &DMat4, yfov: f32, aspect: Option<f32>, znear: f32) -> Option<Viewport> {
    let eye = world.transform_point3(DVec3::ZERO);
    let back = world.transform_vector3(DVec3::Z).try_normalize()?;
    let up = world.transform_vector3(DVec3::Y).try_normalize()?;
    let yfov = yfov as f64;
    let aspect = aspect.map(f64::from).filter(|a| a.is_finite() && *a > 0.0).unwrap_or(4.0 / 3.0);
    let near = (znear as f64).max(1e-9);
    if !(yfov > 0.0 && yfov < std::f64::consts::PI) || up.cross(back).length() < 1e-9 {
        return None;
    }
    let height = 2.0 * near * (yfov * 0.5).tan();
    Some(Viewport {
        height,
        width: height * aspect,
        up,
        vpn: back,
        eye_vcs: DVec3::new(0.0, 0.0, near),
        origin: eye - back * near,
    })
}

/// An f32 as the f64 of its shortest decimal form, so that `0.1f32` is
/// written as `0.1` and not `0.10000000149011612`.
fn widen(x: f32) -> f64 {
    let mut buffer = String::with_capacity(16);
    use std::fmt::Write;
    let _ = write!(buffer, "{x}");
    buffer.parse().unwrap_or(x as f64)
}

/// Reads a VEC3 accessor of any component type; integer types are
/// dequantized as KHR_mesh_quantization specifies (normalized: to [0, 1] or
/// [-1, 1]; otherwise as plain numbers).
fn read_vec3(accessor: &gltf::Accessor, buffers: &[gltf::buffer::Data]) -> Result<Vec<DVec3>, String> {
    if accessor.dimensions() != Dimensions::Vec3 {
        return Err(format!("accessor {} is {:?}, expected VEC3", accessor.index(), accessor.dimensions()));
    }
    let count = accessor.count();
    if count == 0 {
        return Ok(Vec::new());
    }
    if accessor.view().is_none() && accessor.sparse().is_none() {
        // No data at all means zeros (glTF 2.0, "Accessors").
        return Ok(vec![DVec3::ZERO; count]);
    }
    check_stride(accessor)?;
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.0.as_slice());
    let normalized = accessor.normalized();
    macro_rules! read {
        ($t:ty, $convert:expr) => {{
            let convert = $convert;
            gltf::accessor::Iter::<[$t; 3]>::new(accessor.clone(), get)
                .ok_or_else(|| format!("accessor {} lies outside its buffer", accessor.index()))?
                .map(|v| DVec3::new(convert(v[0]), convert(v[1]), convert(v[2])))
                .collect::<Vec<DVec3>>()
        }};
    }
    let out = match accessor.data_type() {
        DataType::F32 => read!(f32, widen),
        DataType::I8 => read!(i8, |x: i8| if normalized { (x as f64 / 127.0).max(-1.0) } else { x as f64 }),
        DataType::U8 => read!(u8, |x: u8| if normalized { x as f64 / 255.0 } else { x as f64 }),
        DataType::I16 => {
            read!(i16, |x: i16| if normalized { (x as f64 / 32767.0).max(-1.0) } else { x as f64 })
        }
        DataType::U16 => read!(u16, |x: u16| if normalized { x as f64 / 65535.0 } else { x as f64 }),
        DataType::U32 => read!(u32, |x: u32| x as f64),
    };
    if out.len() != count {
        return Err(format!("accessor {} holds {} elements, not {count}", accessor.index(), out.len()));
    }
    Ok(out)
}

/// A byte stride shorter than one element would make the crate read
/// overlapping or out-of-range data.
fn check_stride(accessor: &gltf::Accessor) -> Result<(), String> {
    if let Some(view) = accessor.view()
        && let Some(stride) = view.stride()
        && stride < accessor.size()
    {
        return Err(format!(
            "accessor {}: byteStride {stride} is smaller than one element ({} bytes)",
            accessor.index(),
            accessor.size()
        ));
    }
    if let Some(sparse) = accessor.sparse()
        && sparse.count() == 0
    {
        return Err(format!("accessor {}: sparse section with count 0", accessor.index()));
    }
    Ok(())
}

fn read_indices(accessor: &gltf::Accessor, buffers: &[gltf::buffer::Data]) -> Result<Vec<u32>, String> {
    if accessor.dimensions() != Dimensions::Scalar {
        return Err(format!("accessor {} is not SCALAR", accessor.index()));
    }
    let count = accessor.count();
    if count == 0 {
        return Ok(Vec::new());
    }
    if accessor.view().is_none() && accessor.sparse().is_none() {
        return Ok(vec![0; count]);
    }
    check_stride(accessor)?;
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.0.as_slice());
    let missing = || format!("accessor {} lies outside its buffer", accessor.index());
    let out: Vec<u32> = match accessor.data_type() {
        DataType::U8 => gltf::accessor::Iter::<u8>::new(accessor.clone(), get)
            .ok_or_else(missing)?
            .map(u32::from)
            .collect(),
        DataType::U16 => gltf::accessor::Iter::<u16>::new(accessor.clone(), get)
            .ok_or_else(missing)?
            .map(u32::from)
            .collect(),
        DataType::U32 => {
            gltf::accessor::Iter::<u32>::new(accessor.clone(), get).ok_or_else(missing)?.collect()
        }
        other => return Err(format!("accessor {} has component type {other:?}", accessor.index())),
    };
    Ok(out)
}

/// Triangles of a TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN primitive, all
/// with the winding of the first (glTF 2.0, "Primitive topology").
fn assemble(mode: Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    let n = indices.len();
    match mode {
        Mode::TriangleStrip if n >= 3 => (0..n - 2)
            .map(|i| {
                if i % 2 == 0 {
                    [indices[i], indices[i + 1], indices[i + 2]]
                } else {
                    [indices[i + 1], indices[i], indices[i + 2]]
                }
            })
            .collect(),
        Mode::TriangleFan if n >= 3 => (1..n - 1).map(|i| [indices[0], indices[i], indices[i + 1]]).collect(),
        Mode::Triangles => indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        _ => Vec::new(),
    }
}

/// Maps a glTF material to the format's fields (see docs/convert.md).
fn map_material(
    path: &Path,
    dir: &Path,
    m: &gltf::Material,
    options: &ImportOptions,
    warnings: &mut Diagnostics,
) -> (Material, Option<String>) {
    let pbr = m.pbr_metallic_roughness();
    let [r, g, b, alpha] = pbr.base_color_factor().map(f64::from);
    let metallic = (pbr.metallic_factor() as f64).clamp(0.0, 1.0);
    let roughness = (pbr.roughness_factor() as f64).clamp(0.0, 1.0);
    let alpha_ggx = (roughness * roughness).max(1e-3);
    let mut out = Material {
        color: DVec3::new(r, g, b),
        ka: 0.2,
        kd: 1.0 - 0.8 * metallic,
        // 4 % is the reflectance of a typical dielectric at normal incidence.
        ks: 0.04 + 0.96 * metallic,
        reflective: metallic > 0.0 && roughness < 0.6,
        // The usual Beckmann/Phong correspondence n = 2 / alpha^2 - 2.
        specular_exponent: (2.0 / (alpha_ggx * alpha_ggx) - 2.0).clamp(1.0, 1000.0),
        ..Material::default()
    };
    if let Some(t) = m.transmission() {
        out.kt = t.transmission_factor() as f64;
    } else if m.alpha_mode() == gltf::material::AlphaMode::Blend {
        out.kt = 1.0 - alpha;
    }
    if out.kt > 0.0 {
        out.refractive_index = m.ior().map(f64::from).unwrap_or(1.5);
    }
    let texture = pbr.base_color_texture().and_then(|info| {
        let image = info.texture().source();
        match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
                // check_uris has already refused references that leave the folder.
                let file =
                    paths::resolve(dir, &paths::percent_decode(uri), options.allow_outside_paths).ok()?;
                if !file.is_file() {
                    warnings.push(warning(
                        "import::missing_texture",
                        format!("{}: texture image {uri:?} not found; ignored", path.display()),
                    ));
                    return None;
                }
                let base = options.scene_dir.clone().unwrap_or_else(|| dir.to_path_buf());
                let rel = paths::relative_to(&file, &base);
                (!rel.contains('"')).then_some(rel)
            }
            _ => {
                warnings.push(warning(
                    "import::embedded_texture",
                    format!(
                        "{}: base colour texture of material {} is embedded in the file; the scene can only \
                         refer to image files, so it is dropped (extract it, e.g. with gltf-transform)",
                        path.display(),
                        m.index().map_or("default".to_string(), |i| i.to_string())
                    ),
                ));
                None
            }
        }
    });
    (super::sanitize_material(out), texture)
}
