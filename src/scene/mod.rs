//! The scene model: the one representation that lint, the converters and the
//! renderer share.
//!
//! A [`Scene`] is plain data, in world units, with `f64` precision (the
//! renderer narrows to `f32` where it can afford to). It carries no source
//! positions: those live beside it in [`SceneSpans`], which only the parser
//! produces and only diagnostics read, so importers can build a `Scene`
//! without inventing spans (the naga "span side table" design).
//!
//! Invariants a `Scene` obtained from [`crate::syntax::parse_str`] without
//! errors upholds (importers must uphold them too; lint checks them):
//! - every number is finite;
//! - the viewport is non-degenerate (H, W > 0, VPN non-zero and not parallel
//!   to UP, eye not on the view plane);
//! - every transform is affine (bottom row `0 0 0 1`) and invertible;
//! - polyhedron face indices are in range.
//!
//! The normative description of every field is `docs/format.md`.

pub mod spans;

pub use spans::{AttributeOwner, AttributeSpan, LightSpans, MATERIAL_FIELD_COUNT, ObjectSpans, SceneSpans};

use glam::{DMat4, DVec3};

/// An RGB triple of linear floats, normally in `[0, 1]`.
pub type Color = DVec3;

/// A whole scene file.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub viewport: Viewport,
    pub effects: Effects,
    pub background: Color,
    pub ambient: Color,
    pub lights: Vec<Light>,
    /// Top-level objects in file order (CSG operands are nested inside).
    pub objects: Vec<Object>,
}

/// Record 1: the viewing system (VCS as in Foley et al.).
#[derive(Debug, Clone, PartialEq)]
pub struct Viewport {
    /// Window height H in VCS units (> 0).
    pub height: f64,
    /// Window width W in VCS units (> 0).
    pub width: f64,
    pub up: DVec3,
    /// View plane normal; points from the view plane towards the eye side.
    pub vpn: DVec3,
    /// The eye (centre of projection) in VCS coordinates `(u, v, n)`.
    pub eye_vcs: DVec3,
    /// The VCS origin (window centre) in world coordinates.
    pub origin: DVec3,
}

/// The right-handed VCS basis derived from a viewport.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewBasis {
    pub u: DVec3,
    pub v: DVec3,
    pub n: DVec3,
}

impl Viewport {
    /// `n = VPN/|VPN|`, `u = normalize(UP x n)`, `v = n x u`; `None` when
    /// VPN is zero or parallel to UP.
    pub fn basis(&self) -> Option<ViewBasis> {
        let n = self.vpn.try_normalize()?;
        let u = self.up.cross(n).try_normalize()?;
        let v = n.cross(u);
        Some(ViewBasis { u, v, n })
    }

    /// The eye in world coordinates (`None` for a degenerate basis).
    pub fn eye_world(&self) -> Option<DVec3> {
        let b = self.basis()?;
        Some(self.origin + self.eye_vcs.x * b.u + self.eye_vcs.y * b.v + self.eye_vcs.z * b.n)
    }
}

/// Record 2: the effects block, in the seed's order, plus its extension
/// attributes (sample counts).
#[derive(Debug, Clone, PartialEq)]
pub struct Effects {
    /// Adaptive depth control: a secondary ray is traced only while its path
    /// weight is >= this (0 <= t < 1).
    pub adaptive_threshold: f64,
    pub antialias: bool,
    pub antialias_jitter: bool,
    pub depth_of_field: bool,
    pub depth_of_field_jitter: bool,
    /// The lens f-number N; lens diameter = focal_length / N.
    pub aperture: f64,
    pub focal_length: f64,
    /// Distance of the plane in focus beyond the view plane.
    pub focus_distance: f64,
    pub octree: bool,
    pub octree_max_per_leaf: u32,
    pub soft_shadows: bool,
    pub soft_shadows_jitter: bool,
    pub blurred_reflection: bool,
    pub blurred_reflection_jitter: bool,
    pub blurred_refraction: bool,
    pub blurred_refraction_jitter: bool,
    pub samples: SampleCounts,
}

impl Default for Effects {
    /// Every effect off, adaptive depth control at 0.01, octree leaves of 8:
    /// a plain Whitted render. The lens values are 0, which only matters once
    /// depth of field is switched on (it needs them > 0).
    fn default() -> Self {
        Effects {
            adaptive_threshold: 0.01,
            antialias: false,
            antialias_jitter: false,
            depth_of_field: false,
            depth_of_field_jitter: false,
            aperture: 0.0,
            focal_length: 0.0,
            focus_distance: 0.0,
            octree: false,
            octree_max_per_leaf: 8,
            soft_shadows: false,
            soft_shadows_jitter: false,
            blurred_reflection: false,
            blurred_reflection_jitter: false,
            blurred_refraction: false,
            blurred_refraction_jitter: false,
            samples: SampleCounts::default(),
        }
    }
}

/// Optional per-effect sample counts (extension attributes of the effects
/// block); `None` means "the renderer's default".
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SampleCounts {
    /// `aa_samples=`: n for n x n supersampling.
    pub antialias: Option<u32>,
    /// `lens_samples=`: samples on the lens per pixel sample.
    pub lens: Option<u32>,
    /// `shadow_samples=`: samples per light for soft shadows.
    pub shadow: Option<u32>,
    /// `gloss_samples=`: samples per blurred reflection/refraction.
    pub gloss: Option<u32>,
    /// `max_depth=`: bound on recursion whatever the threshold says.
    pub max_depth: Option<u32>,
}

/// A point light (record 3).
#[derive(Debug, Clone, PartialEq)]
pub struct Light {
    pub intensity: Color,
    pub position: DVec3,
    /// `radius=`: the light's radius for soft shadows (`None` = default).
    pub radius: Option<f64>,
}

/// The common attributes of record 4 shared by every object type.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub reflective: bool,
    pub transparent: bool,
    /// Phong exponent n of the specular highlight (>= 0).
    pub specular_exponent: f64,
    /// Refractive index (> 0).
    pub refractive_index: f64,
    pub ka: f64,
    pub kd: f64,
    pub ks: f64,
    pub kt: f64,
    pub texture_mapped: bool,
    pub bump_mapped: bool,
    pub color: Color,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            reflective: false,
            transparent: false,
            specular_exponent: 20.0,
            refractive_index: 1.0,
            ka: 0.1,
            kd: 0.7,
            ks: 0.2,
            kt: 0.0,
            texture_mapped: false,
            bump_mapped: false,
            color: DVec3::splat(0.8),
        }
    }
}

/// Extension attributes an object may carry (`key=value` after its last
/// number). All optional; see the attribute table in `docs/format.md`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjectAttributes {
    /// `name="..."`: a label for diagnostics and exporters.
    pub name: Option<String>,
    /// `texture="file.png"`: image texture, relative to the scene file.
    pub texture: Option<String>,
    /// `texture_scale=`: world units per texture repeat for planar and
    /// procedural mappings.
    pub texture_scale: Option<f64>,
    /// `bump_amplitude=`: height of the bump function.
    pub bump_amplitude: Option<f64>,
    /// `bump_scale=`: spatial period of the bump function.
    pub bump_scale: Option<f64>,
    /// `gloss=`: Phong exponent for blurred reflection/refraction, overriding
    /// the specular exponent.
    pub gloss: Option<f64>,
}

/// One object of record 4.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub material: Material,
    /// Object-to-world matrix (`p_world = M p_object`) when
    /// IsAffineTransformed is 1.
    pub transform: Option<DMat4>,
    pub shape: Shape,
    pub attributes: ObjectAttributes,
}

/// The eight object types, with their geometry.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Type 1.
    Sphere { center: DVec3, radius: f64 },
    /// Type 2: axis-aligned box from `min` to `min + size`.
    Cuboid { min: DVec3, size: DVec3 },
    /// Type 3: two-sided rectangle in the plane `y`, parallel to XZ.
    RectXz { x_min: f64, x_max: f64, z_min: f64, z_max: f64, y: f64 },
    /// Type 4.
    Csg(Box<Csg>),
    /// Type 5.
    Triangle { vertices: [DVec3; 3] },
    /// Type 6: interior (for CSG) is the half-space opposite the normal.
    Plane { point: DVec3, normal: DVec3 },
    /// Type 7: `A x² + B y² + C z² + D xy + E xz + F yz + G x + H y + I z + J`
    /// in that order; interior where the value is negative.
    Quadric { coefficients: [f64; 10] },
    /// Type 8.
    Polyhedron(Polyhedron),
}

/// A CSG node: exactly two operands.
#[derive(Debug, Clone, PartialEq)]
pub struct Csg {
    pub op: CsgOp,
    pub left: Object,
    pub right: Object,
}

/// The CSG operation codes of the format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CsgOp {
    /// 0
    Union,
    /// 1
    Intersection,
    /// 2: first minus second.
    Difference,
}

impl CsgOp {
    pub fn from_code(code: u64) -> Option<CsgOp> {
        match code {
            0 => Some(CsgOp::Union),
            1 => Some(CsgOp::Intersection),
            2 => Some(CsgOp::Difference),
            _ => None,
        }
    }

    pub fn code(self) -> u32 {
        match self {
            CsgOp::Union => 0,
            CsgOp::Intersection => 1,
            CsgOp::Difference => 2,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            CsgOp::Union => "union",
            CsgOp::Intersection => "intersection",
            CsgOp::Difference => "difference",
        }
    }
}

/// A triangle mesh; faces are 0-based, counter-clockwise seen from outside.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Polyhedron {
    pub vertices: Vec<DVec3>,
    pub faces: Vec<[u32; 3]>,
}

impl Shape {
    /// The format's type code (1..=8).
    pub fn type_code(&self) -> u32 {
        match self {
            Shape::Sphere { .. } => 1,
            Shape::Cuboid { .. } => 2,
            Shape::RectXz { .. } => 3,
            Shape::Csg(_) => 4,
            Shape::Triangle { .. } => 5,
            Shape::Plane { .. } => 6,
            Shape::Quadric { .. } => 7,
            Shape::Polyhedron(_) => 8,
        }
    }

    /// A lower-case name for messages and comments.
    pub fn type_name(&self) -> &'static str {
        type_name(self.type_code())
    }

    /// Whether the shape encloses a volume (matters for CSG operands).
    pub fn has_interior(&self) -> bool {
        !matches!(self, Shape::RectXz { .. } | Shape::Triangle { .. })
    }
}

/// The name of a type code, or `"unknown"`.
pub fn type_name(code: u32) -> &'static str {
    match code {
        1 => "sphere",
        2 => "cuboid",
        3 => "rectangle",
        4 => "csg",
        5 => "triangle",
        6 => "plane",
        7 => "quadric",
        8 => "polyhedron",
        _ => "unknown",
    }
}

impl Object {
    /// An untransformed object with the given material and no attributes.
    pub fn new(material: Material, shape: Shape) -> Object {
        Object { material, transform: None, shape, attributes: ObjectAttributes::default() }
    }

    /// Visits this object and every CSG operand below it in pre-order (the
    /// order of the file). Iterative, so deep CSG nesting cannot overflow the
    /// stack.
    pub fn walk<'a>(&'a self, mut visit: impl FnMut(&'a Object, usize)) {
        let mut stack: Vec<(&Object, usize)> = vec![(self, 0)];
        while let Some((object, depth)) = stack.pop() {
            visit(object, depth);
            if let Shape::Csg(csg) = &object.shape {
                stack.push((&csg.right, depth + 1));
                stack.push((&csg.left, depth + 1));
            }
        }
    }
}

impl Scene {
    /// Visits every object, including CSG operands, in file (pre-)order with
    /// its nesting depth. The visiting index is the object's index in
    /// [`SceneSpans::objects`].
    pub fn walk_objects<'a>(&'a self, mut visit: impl FnMut(&'a Object, usize)) {
        for object in &self.objects {
            object.walk(&mut visit);
        }
    }
}

impl Drop for Csg {
    // Dropping a deeply nested CSG tree recursively would overflow the stack
    // (every level is a Box); move nested nodes onto a heap stack instead.
    fn drop(&mut self) {
        let mut pending: Vec<Box<Csg>> = Vec::new();
        let detach = |object: &mut Object, pending: &mut Vec<Box<Csg>>| {
            if matches!(object.shape, Shape::Csg(_)) {
                let placeholder = Shape::Quadric { coefficients: [0.0; 10] };
                if let Shape::Csg(csg) = std::mem::replace(&mut object.shape, placeholder) {
                    pending.push(csg);
                }
            }
        };
        detach(&mut self.left, &mut pending);
        detach(&mut self.right, &mut pending);
        while let Some(mut csg) = pending.pop() {
            detach(&mut csg.left, &mut pending);
            detach(&mut csg.right, &mut pending);
            // `csg` now has no nested CSG and drops without recursion.
        }
    }
}
