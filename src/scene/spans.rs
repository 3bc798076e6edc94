//! Source positions of a parsed scene, kept beside the [`super::Scene`] so
//! that only diagnostics ever see them. Objects are listed in the pre-order of
//! [`super::Scene::walk_objects`], so the n-th visited object has
//! `objects[n]`.

use crate::span::Span;

/// IsReflective .. IsAffineTransformed: the eleven numbers before the matrix.
pub const MATERIAL_FIELD_COUNT: usize = 11;

/// Index of each common object field in [`ObjectSpans::fields`].
pub mod field {
    pub const REFLECTIVE: usize = 0;
    pub const TRANSPARENT: usize = 1;
    pub const SPECULAR_EXPONENT: usize = 2;
    pub const REFRACTIVE_INDEX: usize = 3;
    pub const KA: usize = 4;
    pub const KD: usize = 5;
    pub const KS: usize = 6;
    pub const KT: usize = 7;
    pub const TEXTURE_MAPPED: usize = 8;
    pub const BUMP_MAPPED: usize = 9;
    pub const TRANSFORMED: usize = 10;
}

/// Where each part of the scene was written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneSpans {
    /// The whole viewport record.
    pub viewport: Span,
    /// Each of the 14 viewport numbers.
    pub viewport_fields: Vec<Span>,
    /// The whole effects record.
    pub effects: Span,
    /// Each of the 16 effects numbers.
    pub effects_fields: Vec<Span>,
    pub background: Span,
    pub ambient: Span,
    /// The light count.
    pub light_count: Span,
    pub lights: Vec<LightSpans>,
    /// Every object, CSG operands included, in file order.
    pub objects: Vec<ObjectSpans>,
    /// Every extension attribute token, by owner, in file order.
    pub attributes: Vec<AttributeSpan>,
}

/// Where a light was written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LightSpans {
    pub whole: Span,
    pub intensity: Span,
    pub position: Span,
}

/// Where an object was written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjectSpans {
    /// From the type code to the last number of the object (for CSG: to the
    /// end of its second operand).
    pub whole: Span,
    pub type_code: Span,
    /// The eleven common numbers (see [`field`]).
    pub fields: [Span; MATERIAL_FIELD_COUNT],
    pub matrix: Option<Span>,
    pub color: Span,
    /// The geometry numbers (for CSG: the operation code only).
    pub geometry: Span,
    /// For a polyhedron: the vertex list and the face list.
    pub vertices: Option<Span>,
    pub faces: Option<Span>,
}

/// Which element an extension attribute belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttributeOwner {
    Viewport,
    Effects,
    Light(usize),
    /// Index into [`SceneSpans::objects`].
    Object(usize),
}

/// One `key=value` token.
#[derive(Debug, Clone, PartialEq)]
pub struct AttributeSpan {
    pub owner: AttributeOwner,
    pub key: String,
    pub span: Span,
}
