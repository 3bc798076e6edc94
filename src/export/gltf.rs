//! Scene → glTF 2.0 (`.gltf` + `.bin`, or one `.glb`), built with gltf-json.
//!
//! - **Coordinates** are written unchanged: the format's world is
//!   right-handed like glTF's. Viewers expect +Y up; the camera node carries
//!   the viewport's own UP, so the view is right whichever way the scene is
//!   up.
//! - **Geometry** is baked into world space (object transforms may shear,
//!   which a glTF node's TRS cannot express): one node and one mesh per
//!   primitive object. Analytic shapes are tessellated
//!   ([`crate::export::tessellate`]); CSG nodes are exported as their
//!   operands, with a warning.
//! - **Layout** follows the validator's rules (converters.md C17): one
//!   buffer; per primitive, tightly packed bufferViews for positions,
//!   normals (`ARRAY_BUFFER`) and `u32` indices (`ELEMENT_ARRAY_BUFFER`), so
//!   every offset and element is 4-byte aligned and no view is shared (no
//!   `byteStride` needed); exact POSITION `min`/`max` of the stored `f32`
//!   values; unit normals; no degenerate triangles.
//! - **Materials**: `baseColorFactor` = colour, `metallicFactor` = ks when
//!   reflective, `roughnessFactor` from the Phong exponent
//!   (`(2 / (n + 2))^(1/4)`, the Blinn-Phong ↔ GGX correspondence),
//!   `KHR_materials_transmission` = kt and `KHR_materials_ior` when
//!   transparent.
//! - **Camera**: a symmetric perspective camera at the eye looking along
//!   -VPN, fitted to the window (`yfov` from H, `aspectRatio` W/H); an
//!   off-centre eye (oblique frustum) cannot be expressed: the frustum is
//!   widened to contain the window, with a warning. Lights: `KHR_lights_punctual` point lights.
//!
//! Output is deterministic: no timestamps, objects in file order.

use crate::export::tessellate::{self, TriMesh};
use crate::export::warning::{Warning, Warnings};
use crate::scene::{Material, Object, Scene, Shape};
use glam::{DMat3, DMat4, DQuat, DVec3};
use gltf_json as json;
use json::validation::{Checked, USize64};

/// Choices the scene file does not make.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfOptions {
    /// Segments around a sphere (rings are half as many); grid cells per
    /// axis for quadrics.
    pub tessellation: u32,
    /// The size of the region where infinite surfaces are kept, in world
    /// units; `None` = the view scale `s = |eye - VCS origin| + max(W, H)`.
    /// An infinite plane becomes a square of half-size `50 s` centred on
    /// the plane's point nearest the VCS origin; an unbounded quadric is
    /// tessellated inside the cube of half-size `2 s` around the VCS origin,
    /// on a grid of `4 * tessellation` cells per axis.
    pub view_scale: Option<f64>,
}

impl Default for GltfOptions {
    fn default() -> Self {
        GltfOptions { tessellation: 48, view_scale: None }
    }
}

/// Plane half-size, in view scales.
const PLANE_EXTENT: f64 = 50.0;
/// Half-size of the box for unbounded quadrics, in view scales.
const QUADRIC_EXTENT: f64 = 2.0;
/// Grid refinement for unbounded quadrics: their box is much larger than
/// a bounded object's.
const QUADRIC_REFINE: u32 = 4;

#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    #[error("{what} is not a finite number; glTF cannot store it")]
    NonFinite { what: &'static str },
    #[error("the viewport is degenerate (zero VPN, or UP parallel to VPN)")]
    DegenerateViewport,
    #[error("the binary buffer exceeds the 4 GiB a glTF buffer can hold")]
    TooLarge,
    #[error("cannot serialise the glTF JSON: {0}")]
    Json(#[from] json::Error),
}

/// An exported scene: the JSON document and its one binary buffer.
#[derive(Debug)]
pub struct GltfExport {
    pub root: json::Root,
    /// The binary buffer (buffer 0), unpadded.
    pub buffer: Vec<u8>,
    pub warnings: Vec<Warning>,
}

impl GltfExport {
    /// The `.gltf` text, with buffer 0 referring to `bin_uri` (a file
    /// beside it).
    pub fn to_gltf_json(&self, bin_uri: &str) -> Result<String, GltfError> {
        let mut root = self.root.clone();
        if let Some(buffer) = root.buffers.first_mut() {
            buffer.uri = Some(percent_encode(bin_uri));
        }
        Ok(root.to_string_pretty()?)
    }

    /// One `.glb`: JSON chunk padded with spaces, BIN chunk with zeros.
    pub fn to_glb(&self) -> Result<Vec<u8>, GltfError> {
        let json = self.root.to_vec()?;
        let glb = gltf::binary::Glb {
            header: gltf::binary::Header { magic: *b"glTF", version: 2, length: 0 },
            json: std::borrow::Cow::Owned(json),
            bin: if self.buffer.is_empty() { None } else { Some(std::borrow::Cow::Borrowed(&self.buffer)) },
        };
        glb.to_vec().map_err(|_| GltfError::TooLarge)
    }
}

fn percent_encode(name: &str) -> String {
    let mut out = String::new();
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// Builds the glTF document for `scene`.
pub fn export(scene: &Scene, options: &GltfOptions) -> Result<GltfExport, GltfError> {
    let mut b = Builder {
        root: json::Root::default(),
        buffer: Vec::new(),
        warnings: Warnings::default(),
        options,
        nodes: Vec::new(),
    };
    b.root.asset = json::Asset { generator: Some("scenetool".to_string()), ..json::Asset::default() };
    b.camera(scene)?;
    b.lights(scene)?;
    let vp = &scene.viewport;
    let eye = vp.eye_world().ok_or(GltfError::DegenerateViewport)?;
    let view_scale = options.view_scale.unwrap_or((eye - vp.origin).length() + vp.width.max(vp.height));
    let focus = vp.origin;
    // CSG operands are exported on their own with their accumulated
    // transform; an explicit stack keeps deep nesting off the call stack.
    let mut stack: Vec<(&Object, Option<DMat4>)> = scene.objects.iter().rev().map(|o| (o, None)).collect();
    while let Some((object, parent)) = stack.pop() {
        let transform = match (parent, object.transform) {
            (Some(p), Some(m)) => Some(p * m),
            (p, m) => p.or(m),
        };
        if let Shape::Csg(csg) = &object.shape {
            b.warnings.push(
                "gltf::csg",
                "glTF has no CSG: union, intersection and difference nodes are exported as their operands",
            );
            stack.push((&csg.right, transform));
            stack.push((&csg.left, transform));
            continue;
        }
        b.object(object, transform, focus, view_scale)?;
    }
    let nodes = std::mem::take(&mut b.nodes);
    b.root.scenes.push(json::Scene { extensions: None, extras: Default::default(), name: None, nodes });
    b.root.scene = Some(json::Index::new(0));
    if !b.buffer.is_empty() {
        let byte_length = USize64::from(b.buffer.len());
        if b.buffer.len() > u32::MAX as usize {
            return Err(GltfError::TooLarge);
        }
        b.root.buffers.push(json::Buffer {
            byte_length,
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
    }
    let mut used = Vec::new();
    if b.root.materials.iter().any(|m| m.extensions.as_ref().is_some_and(|e| e.transmission.is_some())) {
        used.push("KHR_materials_transmission".to_string());
    }
    if b.root.materials.iter().any(|m| m.extensions.as_ref().is_some_and(|e| e.ior.is_some())) {
        used.push("KHR_materials_ior".to_string());
    }
    if b.root.extensions.is_some() {
        used.push("KHR_lights_punctual".to_string());
    }
    used.sort();
    b.root.extensions_used = used;
    Ok(GltfExport { root: b.root, buffer: b.buffer, warnings: b.warnings.into_vec() })
}

struct Builder<'a> {
    root: json::Root,
    buffer: Vec<u8>,
    warnings: Warnings,
    options: &'a GltfOptions,
    nodes: Vec<json::Index<json::Node>>,
}

fn finite3(what: &'static str, v: DVec3) -> Result<[f32; 3], GltfError> {
    let a = v.as_vec3().to_array();
    if a.iter().all(|x| x.is_finite()) { Ok(a) } else { Err(GltfError::NonFinite { what }) }
}

fn unit(x: f64) -> f32 {
    x.clamp(0.0, 1.0) as f32
}

fn node() -> json::Node {
    json::Node {
        camera: None,
        children: None,
        extensions: None,
        extras: Default::default(),
        matrix: None,
        mesh: None,
        name: None,
        rotation: None,
        scale: None,
        translation: None,
        skin: None,
        weights: None,
    }
}

impl Builder<'_> {
    fn camera(&mut self, scene: &Scene) -> Result<(), GltfError> {
        let vp = &scene.viewport;
        let basis = vp.basis().ok_or(GltfError::DegenerateViewport)?;
        let eye = vp.eye_world().ok_or(GltfError::DegenerateViewport)?;
        let ez = vp.eye_vcs.z.abs();
        if vp.eye_vcs.x != 0.0 || vp.eye_vcs.y != 0.0 {
            self.warnings.push(
                "gltf::oblique-camera",
                "the eye is off-centre (an oblique frustum): glTF cameras are symmetric, so the exported view is centred on the eye's axis and widened to contain the whole window",
            );
        }
        // The symmetric frustum around the eye's axis that just contains
        // the window: for a centred eye, exactly the window.
        let half_w = vp.width / 2.0 + vp.eye_vcs.x.abs();
        let half_h = vp.height / 2.0 + vp.eye_vcs.y.abs();
        let yfov = 2.0 * (half_h / ez).atan();
        let camera = json::Camera {
            name: Some("viewport".to_string()),
            orthographic: None,
            perspective: Some(json::camera::Perspective {
                aspect_ratio: Some((half_w / half_h) as f32),
                yfov: yfov as f32,
                zfar: None,
                znear: (ez * 0.01) as f32,
                extensions: None,
                extras: Default::default(),
            }),
            type_: Checked::Valid(json::camera::Type::Perspective),
            extensions: None,
            extras: Default::default(),
        };
        let index = self.root.push(camera);
        // The camera looks down its local -Z: local (x, y, z) = (u, v, n).
        // With an eye behind the view plane (ez < 0) the view is along +n.
        let (u, n) = if vp.eye_vcs.z >= 0.0 { (basis.u, basis.n) } else { (-basis.u, -basis.n) };
        let q = DQuat::from_mat3(&DMat3::from_cols(u, basis.v, n)).normalize();
        let mut camera_node = node();
        camera_node.camera = Some(index);
        camera_node.name = Some("camera".to_string());
        camera_node.translation = Some(finite3("eye", eye)?);
        camera_node.rotation = Some(json::scene::UnitQuaternion(q.as_quat().to_array()));
        let n = self.root.push(camera_node);
        self.nodes.push(n);
        Ok(())
    }

    // `..Default::default()` keeps this compiling when gltf-json's
    // `extensions` feature adds an `others` field.
    #[allow(clippy::needless_update)]
    fn lights(&mut self, scene: &Scene) -> Result<(), GltfError> {
        use json::extensions::scene::khr_lights_punctual as punctual;
        if scene.lights.is_empty() {
            return Ok(());
        }
        self.warnings.push(
            "gltf::light-falloff",
            "glTF point lights fall off with the square of distance; the format's do not, so lit brightness differs",
        );
        let mut lights = Vec::new();
        for (i, light) in scene.lights.iter().enumerate() {
            let peak = light.intensity.max_element().max(0.0);
            let color = if peak > 0.0 { light.intensity / peak } else { DVec3::ONE };
            lights.push(punctual::Light {
                color: finite3("light intensity", color.max(DVec3::ZERO))?,
                extensions: None,
                extras: Default::default(),
                intensity: peak as f32,
                name: Some(format!("light {}", i + 1)),
                range: None,
                spot: None,
                type_: Checked::Valid(punctual::Type::Point),
            });
            let mut light_node = node();
            light_node.name = Some(format!("light {}", i + 1));
            light_node.translation = Some(finite3("light position", light.position)?);
            light_node.extensions = Some(json::extensions::scene::Node {
                khr_lights_punctual: Some(punctual::KhrLightsPunctual { light: json::Index::new(i as u32) }),
                ..Default::default()
            });
            let n = self.root.push(light_node);
            self.nodes.push(n);
        }
        self.root.extensions = Some(json::extensions::root::Root {
            khr_lights_punctual: Some(json::extensions::root::KhrLightsPunctual { lights }),
            ..Default::default()
        });
        Ok(())
    }

    fn object(
        &mut self,
        object: &Object,
        transform: Option<DMat4>,
        focus: DVec3,
        scale: f64,
    ) -> Result<(), GltfError> {
        let n = self.options.tessellation;
        // A transformed plane or quadric is tessellated around the focus as
        // seen in object space (the region is then as large as the matrix
        // makes it).
        let local_focus = transform.map_or(focus, |m| m.inverse().transform_point3(focus));
        let (mut mesh, double_sided) = match &object.shape {
            Shape::Sphere { center, radius } => (tessellate::sphere(*center, *radius, n), false),
            Shape::Cuboid { min, size } => (tessellate::cuboid(*min, *size), false),
            Shape::RectXz { x_min, x_max, z_min, z_max, y } => {
                (tessellate::rect_xz(*x_min, *x_max, *z_min, *z_max, *y), true)
            }
            Shape::Triangle { vertices } => (tessellate::triangle(*vertices), true),
            Shape::Plane { point, normal } => {
                let extent = PLANE_EXTENT * scale;
                self.warnings.push(
                    "gltf::plane",
                    format!("infinite planes are exported as squares of half-size {extent:.4} around the VCS origin"),
                );
                (tessellate::plane(*point, *normal, local_focus, extent), true)
            }
            Shape::Quadric { coefficients } => match tessellate::ellipsoid_bounds(coefficients) {
                Some((lo, hi)) => {
                    let pad = (hi - lo) * 0.01;
                    (tessellate::quadric(coefficients, lo - pad, hi + pad, n), false)
                }
                None => {
                    let half = QUADRIC_EXTENT * scale;
                    self.warnings.push(
                        "gltf::quadric",
                        format!("unbounded quadrics are tessellated inside a cube of half-size {half:.4} around the VCS origin"),
                    );
                    let half = DVec3::splat(half);
                    let cells = n.saturating_mul(QUADRIC_REFINE);
                    (tessellate::quadric(coefficients, local_focus - half, local_focus + half, cells), true)
                }
            },
            Shape::Polyhedron(p) => {
                let (mesh, dropped) = tessellate::polyhedron(p);
                if dropped > 0 {
                    self.warnings.push(
                        "gltf::degenerate",
                        "zero-area polyhedron faces were left out (the validator reports them)",
                    );
                }
                (mesh, false)
            }
            Shape::Csg(_) => unreachable!("CSG operands are exported one by one"),
        };
        if let Some(m) = transform {
            mesh.transform(&m);
        }
        if object.material.texture_mapped
            || object.attributes.texture.is_some()
            || object.material.bump_mapped
        {
            self.warnings.push(
                "gltf::texture",
                "texture and bump maps are not exported to glTF; objects keep their plain colour",
            );
        }
        if mesh.indices.is_empty() {
            self.warnings.push("gltf::empty", "an object with no surface to tessellate was left out");
            return Ok(());
        }
        let material = self.material(&object.material, double_sided, object.attributes.name.clone());
        let primitive = self.primitive(&mesh, material)?;
        let mesh_index = self.root.push(json::Mesh {
            extensions: None,
            extras: Default::default(),
            name: object.attributes.name.clone(),
            primitives: vec![primitive],
            weights: None,
        });
        let mut mesh_node = node();
        mesh_node.mesh = Some(mesh_index);
        mesh_node.name = object.attributes.name.clone();
        let index = self.root.push(mesh_node);
        self.nodes.push(index);
        Ok(())
    }

    fn material(
        &mut self,
        m: &Material,
        double_sided: bool,
        name: Option<String>,
    ) -> json::Index<json::Material> {
        if m.color.max_element() > 1.0 || m.color.min_element() < 0.0 {
            self.warnings
                .push("gltf::colour", "colours outside [0, 1] are clamped (glTF base colours are factors)");
        }
        let roughness = (2.0 / (m.specular_exponent.max(0.0) + 2.0)).powf(0.25);
        let mut extensions = json::extensions::material::Material::default();
        let mut any_extension = false;
        if m.transparent && m.kt > 0.0 {
            extensions.transmission = Some(json::extensions::material::Transmission {
                transmission_factor: json::extensions::material::TransmissionFactor(unit(m.kt)),
                transmission_texture: None,
                extras: Default::default(),
            });
            let ior = if m.refractive_index < 1.0 {
                self.warnings.push(
                    "gltf::ior",
                    "refractive indices below 1 are written as 1 (KHR_materials_ior minimum)",
                );
                1.0
            } else {
                m.refractive_index
            };
            extensions.ior = Some(json::extensions::material::Ior {
                ior: json::extensions::material::IndexOfRefraction(ior as f32),
                extras: Default::default(),
            });
            any_extension = true;
        }
        let material = json::Material {
            double_sided,
            name,
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor([
                    unit(m.color.x),
                    unit(m.color.y),
                    unit(m.color.z),
                    1.0,
                ]),
                metallic_factor: json::material::StrengthFactor(if m.reflective { unit(m.ks) } else { 0.0 }),
                roughness_factor: json::material::StrengthFactor(unit(roughness)),
                ..Default::default()
            },
            extensions: any_extension.then_some(extensions),
            ..Default::default()
        };
        self.root.push(material)
    }

    /// Appends `bytes` as one bufferView; every element here is 4 bytes, so
    /// the buffer length, hence every offset, stays a multiple of 4.
    fn view(&mut self, bytes: &[u8], target: json::buffer::Target) -> json::Index<json::buffer::View> {
        let offset = self.buffer.len();
        self.buffer.extend_from_slice(bytes);
        self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: Some(Checked::Valid(target)),
            extensions: None,
            extras: Default::default(),
        })
    }

    fn accessor(
        &mut self,
        view: json::Index<json::buffer::View>,
        count: usize,
        component: json::accessor::ComponentType,
        type_: json::accessor::Type,
        bounds: Option<([f32; 3], [f32; 3])>,
    ) -> json::Index<json::Accessor> {
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Checked::Valid(json::accessor::GenericComponentType(component)),
            extensions: None,
            extras: Default::default(),
            type_: Checked::Valid(type_),
            min: bounds.map(|(lo, _)| serde_json::json!(lo)),
            max: bounds.map(|(_, hi)| serde_json::json!(hi)),
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    fn primitive(
        &mut self,
        mesh: &TriMesh,
        material: json::Index<json::Material>,
    ) -> Result<json::mesh::Primitive, GltfError> {
        let mut positions = Vec::with_capacity(mesh.positions.len() * 12);
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &mesh.positions {
            let p = finite3("vertex position", *p)?;
            for i in 0..3 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
                positions.extend_from_slice(&p[i].to_le_bytes());
            }
        }
        let mut normals = Vec::with_capacity(mesh.normals.len() * 12);
        for n in &mesh.normals {
            // Normalise in f32 so the stored vector is unit to f32 precision.
            let n = n.as_vec3().try_normalize().unwrap_or(glam::Vec3::Y);
            for c in n.to_array() {
                normals.extend_from_slice(&c.to_le_bytes());
            }
        }
        let indices: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        use json::accessor::{ComponentType, Type};
        use json::buffer::Target;
        let pv = self.view(&positions, Target::ArrayBuffer);
        let pa = self.accessor(pv, mesh.positions.len(), ComponentType::F32, Type::Vec3, Some((lo, hi)));
        let nv = self.view(&normals, Target::ArrayBuffer);
        let na = self.accessor(nv, mesh.normals.len(), ComponentType::F32, Type::Vec3, None);
        let iv = self.view(&indices, Target::ElementArrayBuffer);
        let ia = self.accessor(iv, mesh.indices.len(), ComponentType::U32, Type::Scalar, None);
        let mut attributes = std::collections::BTreeMap::new();
        attributes.insert(Checked::Valid(json::mesh::Semantic::Positions), pa);
        attributes.insert(Checked::Valid(json::mesh::Semantic::Normals), na);
        Ok(json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(ia),
            material: Some(material),
            mode: Checked::Valid(json::mesh::Mode::Triangles),
            targets: None,
        })
    }
}
