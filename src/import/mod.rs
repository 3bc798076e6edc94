//! Front ends for mesh formats: OBJ (tobj) and glTF (gltf) into a [`crate::Scene`].
//!
//! Every importer produces a list of [`MeshPart`]s (one material, one
//! optional object-to-world matrix, triangles counter-clockwise seen from
//! outside); [`build_scene`] turns them into objects and frames them with a
//! viewport, lights and an effects block that satisfy the format's rules.
//!
//! Warnings are returned as data: [`Diagnostic`]s with codes `import::*` and
//! no labels (the source is not scene text), each message naming the file
//! (and the line for OBJ where one is known). Failures are [`ImportError`]s.
//! Nothing here prints.
//!
//! Mapping conventions are documented in `docs/convert.md`, "Import".

pub mod gltf;
pub mod obj;
mod paths;
mod triangulate;

use crate::diag::{Diagnostic, Diagnostics};
use crate::scene::{Effects, Light, Material, Object, ObjectAttributes, Polyhedron, Scene, Shape, Viewport};
use glam::{DMat4, DVec3};
use std::fmt;
use std::path::{Path, PathBuf};

pub use triangulate::triangulate_polygon;

/// How imported meshes become objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MeshMode {
    /// One type-8 polyhedron per mesh part (OBJ group/material, glTF
    /// primitive instance).
    #[default]
    Polyhedron,
    /// One type-5 triangle per face, in world coordinates.
    Triangles,
}

/// Which source axis points up; the scene is always Y-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UpAxis {
    #[default]
    Y,
    /// Z-up sources (many CAD and 3ds Max exports): rotated -90 degrees about X.
    Z,
}

/// What an import does beyond reading the file.
#[derive(Debug, Clone, Default)]
pub struct ImportOptions {
    pub mode: MeshMode,
    /// glTF: apply node transforms to the vertices instead of keeping them as
    /// each object's matrix.
    pub bake_transforms: bool,
    /// Accept buffer, image, MTL and texture references that leave the
    /// model's folder.
    pub allow_outside_paths: bool,
    pub up_axis: UpAxis,
    /// Reverse every face (for sources written clockwise).
    pub flip_winding: bool,
    /// The folder the scene will be written to: `texture=` paths are made
    /// relative to it. `None`: relative to the model's folder.
    pub scene_dir: Option<PathBuf>,
}

/// A failure that stops an import. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not a mesh format scenetool imports (expected .obj, .gltf or .glb)", path.display())]
    UnknownFormat { path: PathBuf },
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Obj { path: PathBuf, line: Option<usize>, message: String, help: Option<String> },
    #[error("{}: {message}", path.display())]
    Gltf { path: PathBuf, message: String, help: Option<String> },
    #[error("{}: requires the glTF extension {extension}, which scenetool cannot read", path.display())]
    UnsupportedExtension { path: PathBuf, extension: String, help: String },
    #[error("{}: refers to {uri:?}, which is outside the model's folder", path.display())]
    OutsidePath { path: PathBuf, uri: String },
    #[error("{}: no geometry to import ({reason})", path.display())]
    NoGeometry { path: PathBuf, reason: String },
}

impl ImportError {
    /// What the user can do about it, when there is something to say.
    pub fn help(&self) -> Option<String> {
        match self {
            ImportError::Obj { help, .. } | ImportError::Gltf { help, .. } => help.clone(),
            ImportError::UnsupportedExtension { help, .. } => Some(help.clone()),
            ImportError::OutsidePath { .. } => Some(
                "copy the file next to the model, or pass --allow-outside-paths if you trust this model"
                    .into(),
            ),
            _ => None,
        }
    }
}

/// One object's worth of imported geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshPart {
    pub name: Option<String>,
    pub material: Material,
    /// Path for the `texture=` attribute, already relative to the scene.
    pub texture: Option<String>,
    pub vertices: Vec<DVec3>,
    /// Non-degenerate triangles, counter-clockwise in world space (after
    /// `transform`).
    pub faces: Vec<[u32; 3]>,
    /// Object-to-world matrix; `None` when the vertices are world coordinates.
    pub transform: Option<DMat4>,
}

/// Counts reported after a conversion.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Summary {
    /// Source meshes read (OBJ group/material parts, glTF primitive instances).
    pub meshes: usize,
    /// Objects written to the scene.
    pub objects: usize,
    pub vertices: usize,
    pub faces: usize,
    /// Degenerate faces (repeated or collinear vertices) dropped.
    pub dropped_faces: usize,
    /// Distinct source materials used.
    pub materials: usize,
    pub warnings: usize,
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = |n: usize| if n == 1 { "" } else { "s" };
        write!(
            f,
            "{} mesh{}, {} object{}, {} vertices, {} faces, {} degenerate face{} dropped, {} material{}, {} warning{}",
            self.meshes,
            if self.meshes == 1 { "" } else { "es" },
            self.objects,
            s(self.objects),
            self.vertices,
            self.faces,
            self.dropped_faces,
            s(self.dropped_faces),
            self.materials,
            s(self.materials),
            self.warnings,
            s(self.warnings)
        )
    }
}

/// What an importer found besides the meshes.
#[derive(Debug, Clone, Default)]
pub struct Extras {
    /// A viewport from the source (glTF's first perspective camera).
    pub viewport: Option<Viewport>,
    /// Lights from the source (glTF KHR_lights_punctual).
    pub lights: Vec<Light>,
    pub materials: usize,
    pub dropped_faces: usize,
}

/// A finished import.
#[derive(Debug, Clone)]
pub struct Import {
    pub scene: Scene,
    pub summary: Summary,
    /// Warnings (codes `import::*`), in the order they were found.
    pub warnings: Diagnostics,
}

/// The mesh formats scenetool reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Obj,
    Gltf,
}

impl Format {
    /// By extension (case-insensitive): `.obj`, or `.gltf`/`.glb`.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "obj" => Some(Format::Obj),
            "gltf" | "glb" => Some(Format::Gltf),
            _ => None,
        }
    }
}

/// Imports a mesh file as a complete, ready-to-render scene.
pub fn import_path(path: &Path, options: &ImportOptions) -> Result<Import, ImportError> {
    match Format::from_path(path) {
        Some(Format::Obj) => obj::import(path, options),
        Some(Format::Gltf) => gltf::import(path, options),
        None => Err(ImportError::UnknownFormat { path: path.to_path_buf() }),
    }
}

/// Appends an import's objects to an existing scene, keeping its viewport,
/// effects, background, ambient light and lights.
pub fn append_into(mut existing: Scene, imported: Scene) -> Scene {
    existing.objects.extend(imported.objects);
    existing
}

/// Relative tolerance below which a triangle counts as collinear: twice its
/// area against its longest edge squared. The same test as the parser's
/// `scene::degenerate_triangle`, so that nothing written is warned about.
const DEGENERATE_RATIO: f64 = 1e-12;

/// Whether a triangle has a repeated or collinear vertex (zero area).
pub fn is_degenerate(a: DVec3, b: DVec3, c: DVec3) -> bool {
    let longest = (b - a).length_squared().max((c - a).length_squared()).max((c - b).length_squared());
    let doubled_area = (b - a).cross(c - a).length();
    doubled_area.is_nan() || doubled_area <= DEGENERATE_RATIO * longest
}

/// The rotation that takes the source's up axis to +Y.
fn up_axis_matrix(axis: UpAxis) -> Option<DMat4> {
    match axis {
        UpAxis::Y => None,
        // (x, y, z) -> (x, z, -y): Z-up becomes Y-up, right-handed.
        UpAxis::Z => Some(DMat4::from_rotation_x(-std::f64::consts::FRAC_PI_2)),
    }
}

/// Turns parts into a scene: objects per `options.mode`, the source's camera
/// and lights when it has them, otherwise a three-quarter view of the
/// bounding box with two lights.
pub fn build_scene(
    path: &Path,
    mut parts: Vec<MeshPart>,
    extras: Extras,
    options: &ImportOptions,
    mut warnings: Diagnostics,
) -> Result<Import, ImportError> {
    let up = up_axis_matrix(options.up_axis);
    parts.retain(|p| !p.faces.is_empty());
    if parts.is_empty() {
        let reason = if extras.dropped_faces > 0 {
            format!("all {} faces are degenerate", extras.dropped_faces)
        } else {
            "the file has no faces".to_string()
        };
        return Err(ImportError::NoGeometry { path: path.to_path_buf(), reason });
    }
    let mut summary = Summary {
        meshes: parts.len(),
        materials: extras.materials,
        dropped_faces: extras.dropped_faces,
        ..Summary::default()
    };
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    let mut objects = Vec::new();
    for mut part in parts {
        if let Some(up) = up {
            match part.transform.as_mut() {
                Some(m) => *m = up * *m,
                None => part.vertices.iter_mut().for_each(|v| *v = up.transform_point3(*v)),
            }
        }
        if options.flip_winding {
            part.faces.iter_mut().for_each(|f| f.swap(1, 2));
        }
        let to_world = part.transform.unwrap_or(DMat4::IDENTITY);
        for v in &part.vertices {
            let w = to_world.transform_point3(*v);
            lo = lo.min(w);
            hi = hi.max(w);
        }
        summary.vertices += part.vertices.len();
        let material = Material { texture_mapped: part.texture.is_some(), ..part.material };
        let attributes = ObjectAttributes {
            name: part.name.as_deref().map(attribute_string),
            texture: part.texture.clone(),
            ..ObjectAttributes::default()
        };
        match options.mode {
            MeshMode::Polyhedron => {
                summary.faces += part.faces.len();
                objects.push(Object {
                    material,
                    transform: part.transform,
                    shape: Shape::Polyhedron(Polyhedron { vertices: part.vertices, faces: part.faces }),
                    attributes,
                })
            }
            MeshMode::Triangles => {
                objects.reserve(part.faces.len());
                for f in &part.faces {
                    let vertices = f.map(|i| to_world.transform_point3(part.vertices[i as usize]));
                    // A non-uniform transform can flatten a sliver further.
                    if is_degenerate(vertices[0], vertices[1], vertices[2]) {
                        summary.dropped_faces += 1;
                        continue;
                    }
                    objects.push(Object {
                        material: material.clone(),
                        transform: None,
                        shape: Shape::Triangle { vertices },
                        attributes: attributes.clone(),
                    });
                    summary.faces += 1;
                }
            }
        }
    }
    summary.objects = objects.len();
    let viewport = extras.viewport.unwrap_or_else(|| frame_viewport(lo, hi));
    let lights = if extras.lights.is_empty() { default_lights(&viewport, lo, hi) } else { extras.lights };
    let scene = Scene {
        effects: default_effects(&viewport, lo, hi),
        viewport,
        background: DVec3::new(0.12, 0.13, 0.16),
        ambient: DVec3::splat(0.25),
        lights,
        objects,
    };
    // The same problem met through several materials is reported once.
    let mut seen = std::collections::HashSet::new();
    warnings.0.retain(|w| seen.insert((w.code, w.message.clone())));
    summary.warnings = warnings.len();
    Ok(Import { scene, summary, warnings })
}

/// A name safe inside the format's double-quoted attribute strings.
fn attribute_string(s: &str) -> String {
    s.chars().map(|c| if c == '"' || c == '\\' || c.is_control() { '_' } else { c }).collect()
}

/// Vertical field of view of the framed view.
const FRAME_FOV_Y: f64 = 40.0 * std::f64::consts::PI / 180.0;
/// Window width / height of the framed view.
const FRAME_ASPECT: f64 = 4.0 / 3.0;

/// The bounding sphere of a box, with a radius that cannot be zero.
fn bounding_sphere(lo: DVec3, hi: DVec3) -> (DVec3, f64) {
    let centre = (lo + hi) * 0.5;
    let radius = (hi - lo).length() * 0.5;
    let floor = 1e-6 * centre.abs().max_element().max(1.0);
    (centre, radius.max(floor))
}

/// A viewport that sees the whole box from a three-quarter view (from the
/// front right, above), with the window just in front of the bounding
/// sphere so that every object lies beyond the view plane.
pub fn frame_viewport(lo: DVec3, hi: DVec3) -> Viewport {
    let (centre, radius) = bounding_sphere(lo, hi);
    let toward_eye = DVec3::new(1.0, 0.75, 1.6).normalize();
    // The sphere fits the vertical field of view (the narrower one) with a margin.
    let half = FRAME_FOV_Y * 0.5;
    let eye_distance = radius * 1.1 / half.sin();
    let window_distance = radius * 1.05;
    let eye_to_window = eye_distance - window_distance;
    let height = 2.0 * eye_to_window * half.tan();
    Viewport {
        height,
        width: height * FRAME_ASPECT,
        up: DVec3::Y,
        vpn: toward_eye,
        eye_vcs: DVec3::new(0.0, 0.0, eye_to_window),
        origin: centre + toward_eye * window_distance,
    }
}

/// A key light above and to the left of the eye, and a dimmer fill light
/// on the other side, both outside the bounding sphere.
fn default_lights(viewport: &Viewport, lo: DVec3, hi: DVec3) -> Vec<Light> {
    let (centre, radius) = bounding_sphere(lo, hi);
    let (u, v, n) = match viewport.basis() {
        Some(b) => (b.u, b.v, b.n),
        None => (DVec3::X, DVec3::Y, DVec3::Z),
    };
    let key = centre + (n * 3.0 - u * 1.5 + v * 2.0) * radius;
    let fill = centre + (n * 2.0 + u * 2.5 + v * 0.5) * radius;
    vec![
        Light { intensity: DVec3::splat(0.8), position: key, radius: None },
        Light { intensity: DVec3::splat(0.35), position: fill, radius: None },
    ]
}

/// Every effect off; the lens values are plausible so that turning DOF on
/// gives a sharp subject.
fn default_effects(viewport: &Viewport, lo: DVec3, hi: DVec3) -> Effects {
    let (centre, _) = bounding_sphere(lo, hi);
    let focus = match viewport.basis() {
        Some(b) => (viewport.origin - centre).dot(b.n).abs(),
        None => 1.0,
    };
    // Effects stay off; the lens values are ready for a user who turns
    // depth of field on (f/8, focused on the mesh's centre).
    Effects {
        aperture: 8.0,
        focal_length: viewport.width * 0.1,
        focus_distance: focus.max(f64::MIN_POSITIVE),
        ..Effects::default()
    }
}

/// A warning without a position in scene text.
fn warning(code: &'static str, message: String) -> Diagnostic {
    Diagnostic::warning(code, message)
}

/// Adds `tri` to `faces` unless it is degenerate; returns whether it was kept.
fn push_face(vertices: &[DVec3], faces: &mut Vec<[u32; 3]>, tri: [u32; 3]) -> bool {
    let [a, b, c] = tri;
    if a == b || b == c || a == c {
        return false;
    }
    if is_degenerate(vertices[a as usize], vertices[b as usize], vertices[c as usize]) {
        return false;
    }
    faces.push(tri);
    true
}

/// Material fields clamped into the ranges lint accepts, with the flags
/// consistent with their coefficients.
fn sanitize_material(mut m: Material) -> Material {
    let unit = |x: f64| if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.0 };
    m.ka = unit(m.ka);
    m.kd = unit(m.kd);
    m.ks = unit(m.ks);
    m.kt = unit(m.kt);
    m.color = DVec3::new(unit(m.color.x), unit(m.color.y), unit(m.color.z));
    m.specular_exponent =
        if m.specular_exponent.is_finite() { m.specular_exponent.clamp(0.0, 10_000.0) } else { 20.0 };
    if !(m.refractive_index.is_finite() && m.refractive_index > 0.0) {
        m.refractive_index = 1.0;
    }
    m.transparent = m.kt > 0.0;
    m.reflective = m.reflective && m.ks > 0.0;
    m
}
