//! The positional parser: reads the records of `docs/format.md` in order,
//! checks every value as it goes (value errors are collected and parsing goes
//! on), and stops at the first structural error (a missing number, a word
//! where a number belongs, an unknown object type), saying which element and
//! field it expected and where that element began.

use super::attributes::{self, AttributeTarget, ValueKind};
use super::token::{Lexer, Token, TokenKind};
use crate::diag::{Diagnostic, Diagnostics};
use crate::scene::spans::{AttributeOwner, AttributeSpan, LightSpans, ObjectSpans};
use crate::scene::{
    Color, Csg, CsgOp, Effects, Light, Material, Object, ObjectAttributes, Polyhedron, SampleCounts, Scene,
    SceneSpans, Shape, Viewport, type_name,
};
use crate::span::Span;
use glam::{DMat4, DVec3};
use std::fmt;

/// CSG operands may nest this deep; deeper is an error (the renderer's CSG
/// evaluation recurses once per level).
pub const MAX_CSG_DEPTH: usize = 1000;

/// At most this many diagnostics of one code are reported per polyhedron;
/// the rest are summed up in one more.
const MAX_REPEATS: usize = 10;

/// The element a field belongs to, for messages.
#[derive(Debug, Clone, Copy)]
enum Element {
    Viewport,
    Effects,
    Globals,
    Light(usize),
    /// 1-based object number in file order and its type code.
    Object(usize, u32),
}

impl fmt::Display for Element {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Element::Viewport => f.write_str("the viewport"),
            Element::Effects => f.write_str("the effects block"),
            Element::Globals => f.write_str("the global attributes"),
            Element::Light(i) => write!(f, "light {}", i + 1),
            Element::Object(n, 0) => write!(f, "object {n}"),
            Element::Object(n, code) => write!(f, "object {n} ({})", type_name(*code)),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Ctx {
    element: Element,
    start: Span,
}

/// Parsing stopped; the diagnostic saying why has been recorded.
struct Stop;

type PResult<T> = Result<T, Stop>;

pub(super) struct Parser<'a> {
    lexer: Lexer<'a>,
    pub diagnostics: Diagnostics,
    pub spans: SceneSpans,
    objects_seen: usize,
}

/// One CSG node whose operands are still being read.
struct PendingCsg {
    material: Material,
    transform: Option<DMat4>,
    attributes: ObjectAttributes,
    op: CsgOp,
    left: Option<Object>,
    span_index: usize,
}

impl<'a> Parser<'a> {
    pub fn new(source: &'a str) -> Parser<'a> {
        Parser {
            lexer: Lexer::new(source),
            diagnostics: Diagnostics::default(),
            spans: SceneSpans::default(),
            objects_seen: 0,
        }
    }

    pub fn parse_scene(&mut self) -> Option<Scene> {
        self.scene().ok()
    }

    fn scene(&mut self) -> PResult<Scene> {
        let viewport = self.viewport()?;
        let effects = self.effects()?;
        let globals = Ctx { element: Element::Globals, start: self.peek_span() };
        let (background, background_span) = self.color("background colour", globals)?;
        let (ambient, ambient_span) = self.color("ambient intensity", globals)?;
        self.spans.background = background_span;
        self.spans.ambient = ambient_span;
        let lights = self.lights(globals)?;
        let mut objects = Vec::new();
        while self.lexer.peek().is_some() {
            objects.push(self.object()?);
        }
        if objects.is_empty() {
            self.diagnostics.push(
                Diagnostic::warning("scene::no_objects", "the scene has no objects")
                    .with_label(self.lexer.end_span(), "objects would start here")
                    .with_help("an image of only the background will be rendered"),
            );
        }
        Ok(Scene { viewport, effects, background, ambient, lights, objects })
    }

    // ----- Records -------------------------------------------------------

    fn viewport(&mut self) -> PResult<Viewport> {
        let ctx = Ctx { element: Element::Viewport, start: self.peek_span() };
        let (height, h_span) = self.number("the window height H", ctx)?;
        let (width, w_span) = self.number("the window width W", ctx)?;
        let (up, up_spans) = self.vec3("the UP vector", ctx)?;
        let (vpn, vpn_spans) = self.vec3("the view plane normal (VPN)", ctx)?;
        let (eye_vcs, eye_spans) = self.vec3("the eye position (VCS)", ctx)?;
        let (origin, origin_spans) = self.vec3("the VCS origin (world)", ctx)?;
        let mut fields = vec![h_span, w_span];
        for spans in [up_spans, vpn_spans, eye_spans, origin_spans] {
            fields.extend(spans);
        }
        self.spans.viewport = ctx.start.to(origin_spans[2]);
        self.spans.viewport_fields = fields;
        let viewport = Viewport { height, width, up, vpn, eye_vcs, origin };

        for (value, span, what) in [(height, h_span, "height"), (width, w_span, "width")] {
            if value.is_finite() && value <= 0.0 {
                self.error(
                    "scene::viewport_size",
                    format!("the viewport {what} must be > 0, found {value}"),
                    span,
                    format!("viewport {what}"),
                    None,
                );
            }
        }
        let vpn_span = vpn_spans[0].to(vpn_spans[2]);
        if vpn == DVec3::ZERO {
            self.error("scene::vpn_zero", "the view plane normal is zero", vpn_span, "VPN", None);
        } else if all_finite(&[up, vpn])
            && up.cross(vpn).length_squared() <= 1e-24 * up.length_squared() * vpn.length_squared()
        {
            self.error(
                "scene::up_parallel",
                "the UP vector is parallel to the view plane normal",
                up_spans[0].to(up_spans[2]),
                "UP",
                Some("UP must have a component across VPN to fix the window's vertical direction".into()),
            );
            self.label_last(vpn_span, "VPN");
        }
        if eye_vcs.z == 0.0 {
            self.error(
                "scene::eye_on_view_plane",
                "the eye lies on the view plane (its n coordinate is 0)",
                eye_spans[2],
                "eye n = 0",
                Some("the eye's third VCS coordinate is its distance from the window; make it non-zero (usually positive)".into()),
            );
        }
        self.attributes(AttributeOwner::Viewport, AttributeTarget::Viewport, &mut AttributeSink::None)?;
        Ok(viewport)
    }

    fn effects(&mut self) -> PResult<Effects> {
        let ctx = Ctx { element: Element::Effects, start: self.peek_span() };
        let (adaptive_threshold, threshold_span) =
            self.number("the adaptive depth control threshold", ctx)?;
        let (antialias, aa_span) = self.flag("the anti-aliasing flag", ctx)?;
        let (antialias_jitter, aa_jitter_span) = self.flag("the anti-aliasing jitter flag", ctx)?;
        let (depth_of_field, dof_span) = self.flag("the depth-of-field flag", ctx)?;
        let (depth_of_field_jitter, dof_jitter_span) = self.flag("the depth-of-field jitter flag", ctx)?;
        let (aperture, aperture_span) = self.number("the lens aperture (f-number)", ctx)?;
        let (focal_length, focal_span) = self.number("the focal length", ctx)?;
        let (focus_distance, focus_span) = self.number("the focus distance", ctx)?;
        let (octree, octree_span) = self.flag("the octree flag", ctx)?;
        let (leaf, leaf_span) = self.count("the maximum objects per octree leaf", ctx)?;
        let (soft_shadows, soft_span) = self.flag("the soft-shadows flag", ctx)?;
        let (soft_shadows_jitter, soft_jitter_span) = self.flag("the soft-shadows jitter flag", ctx)?;
        let (blurred_reflection, reflection_span) = self.flag("the blurred-reflections flag", ctx)?;
        let (blurred_reflection_jitter, reflection_jitter_span) =
            self.flag("the blurred-reflections jitter flag", ctx)?;
        let (blurred_refraction, refraction_span) = self.flag("the blurred-refractions flag", ctx)?;
        let (blurred_refraction_jitter, refraction_jitter_span) =
            self.flag("the blurred-refractions jitter flag", ctx)?;
        self.spans.effects = ctx.start.to(refraction_jitter_span);
        self.spans.effects_fields = vec![
            threshold_span,
            aa_span,
            aa_jitter_span,
            dof_span,
            dof_jitter_span,
            aperture_span,
            focal_span,
            focus_span,
            octree_span,
            leaf_span,
            soft_span,
            soft_jitter_span,
            reflection_span,
            reflection_jitter_span,
            refraction_span,
            refraction_jitter_span,
        ];

        if adaptive_threshold.is_finite() && !(0.0..1.0).contains(&adaptive_threshold) {
            self.error(
                "scene::threshold",
                format!("the adaptive depth threshold must be in [0, 1), found {adaptive_threshold}"),
                threshold_span,
                "threshold",
                Some("a secondary ray is traced while its path weight is >= the threshold; 0.001 to 0.1 are usual".into()),
            );
        }
        if leaf == 0 {
            self.error(
                "scene::octree_leaf",
                "the maximum objects per octree leaf must be at least 1",
                leaf_span,
                "objects per leaf",
                None,
            );
        }
        for (effect, effect_span, jitter, jitter_span, name) in [
            (antialias, aa_span, antialias_jitter, aa_jitter_span, "anti-aliasing"),
            (depth_of_field, dof_span, depth_of_field_jitter, dof_jitter_span, "depth of field"),
            (soft_shadows, soft_span, soft_shadows_jitter, soft_jitter_span, "soft shadows"),
            (
                blurred_reflection,
                reflection_span,
                blurred_reflection_jitter,
                reflection_jitter_span,
                "blurred reflections",
            ),
            (
                blurred_refraction,
                refraction_span,
                blurred_refraction_jitter,
                refraction_jitter_span,
                "blurred refractions",
            ),
        ] {
            if jitter && !effect {
                self.diagnostics.push(
                    Diagnostic::warning(
                        "scene::jitter_without_effect",
                        format!("jitter is on but {name} is off"),
                    )
                    .with_label(jitter_span, "jitter flag")
                    .with_label(effect_span, format!("{name} flag"))
                    .with_help(format!("jitter has no effect unless {name} is on")),
                );
            }
        }
        if depth_of_field {
            for (value, span, what) in
                [(aperture, aperture_span, "aperture"), (focal_length, focal_span, "focal length")]
            {
                if value.is_finite() && value <= 0.0 {
                    self.error(
                        "scene::dof_lens",
                        format!("with depth of field on, the {what} must be > 0, found {value}"),
                        span,
                        what,
                        Some("the lens diameter is focal length / aperture (the f-number)".into()),
                    );
                }
            }
        }
        if focus_distance.is_finite() && focus_distance < 0.0 && depth_of_field {
            self.error(
                "scene::focus_distance",
                format!("the focus distance must be >= 0, found {focus_distance}"),
                focus_span,
                "focus distance",
                Some("it is measured from the view plane, away from the eye".into()),
            );
        }

        let mut samples = SampleCounts::default();
        self.attributes(
            AttributeOwner::Effects,
            AttributeTarget::Effects,
            &mut AttributeSink::Effects(&mut samples),
        )?;
        Ok(Effects {
            adaptive_threshold,
            antialias,
            antialias_jitter,
            depth_of_field,
            depth_of_field_jitter,
            aperture,
            focal_length,
            focus_distance,
            octree,
            octree_max_per_leaf: leaf.min(u32::MAX as u64) as u32,
            soft_shadows,
            soft_shadows_jitter,
            blurred_reflection,
            blurred_reflection_jitter,
            blurred_refraction,
            blurred_refraction_jitter,
            samples,
        })
    }

    fn lights(&mut self, globals: Ctx) -> PResult<Vec<Light>> {
        let (count, count_span) = self.count("the number of point lights", globals)?;
        self.spans.light_count = count_span;
        // Six numbers per light: refuse a count the rest of the file cannot hold.
        if count.saturating_mul(6) > self.lexer.max_tokens_left() as u64 {
            self.error(
                "scene::count_too_large",
                format!(
                    "{count} lights need {} numbers, more than the rest of the file holds",
                    count.saturating_mul(6)
                ),
                count_span,
                "light count",
                Some("each light is 6 numbers: intensity RGB and position xyz".into()),
            );
            self.label_last(self.lexer.end_span(), "the file ends here");
            return Err(Stop);
        }
        let mut lights = Vec::with_capacity(count as usize);
        for index in 0..count as usize {
            let ctx = Ctx { element: Element::Light(index), start: self.peek_span() };
            let (intensity, intensity_span) = self.color("its intensity", ctx)?;
            let (position, position_spans) = self.vec3("its position", ctx)?;
            let position_span = position_spans[0].to(position_spans[2]);
            self.spans.lights.push(LightSpans {
                whole: ctx.start.to(position_span),
                intensity: intensity_span,
                position: position_span,
            });
            let mut radius = None;
            self.attributes(
                AttributeOwner::Light(index),
                AttributeTarget::Light,
                &mut AttributeSink::Light(&mut radius),
            )?;
            lights.push(Light { intensity, position, radius });
        }
        Ok(lights)
    }

    /// One object, CSG operands included. Iterative: CSG nodes wait on an
    /// explicit stack until both operands are read.
    fn object(&mut self) -> PResult<Object> {
        let mut pending: Vec<PendingCsg> = Vec::new();
        loop {
            let (material, transform, span_index, code) = self.object_header(pending.len())?;
            let ctx = Ctx {
                element: Element::Object(span_index + 1, code),
                start: self.spans.objects[span_index].type_code,
            };
            if code == 4 {
                if pending.len() >= MAX_CSG_DEPTH {
                    self.error(
                        "scene::csg_depth",
                        format!("CSG nesting deeper than {MAX_CSG_DEPTH} levels"),
                        ctx.start,
                        "this operand",
                        Some(
                            "flatten the tree: a union of many objects can be written as a balanced tree"
                                .into(),
                        ),
                    );
                    return Err(Stop);
                }
                let (op_code, op_span) =
                    self.count("the CSG operation (0 union, 1 intersection, 2 difference)", ctx)?;
                let op = CsgOp::from_code(op_code).unwrap_or_else(|| {
                    self.error(
                        "scene::csg_op",
                        format!("unknown CSG operation {op_code}"),
                        op_span,
                        "operation",
                        Some("0 is union, 1 intersection, 2 difference (first minus second)".into()),
                    );
                    CsgOp::Union
                });
                self.spans.objects[span_index].geometry = op_span;
                let mut attributes = ObjectAttributes::default();
                self.object_attributes(span_index, &mut attributes)?;
                self.spans.objects[span_index].whole = ctx.start.to(op_span);
                pending.push(PendingCsg { material, transform, attributes, op, left: None, span_index });
                continue;
            }
            let shape = self.geometry(code, span_index, ctx)?;
            let mut attributes = ObjectAttributes::default();
            self.object_attributes(span_index, &mut attributes)?;
            let end = self.last_end();
            self.spans.objects[span_index].whole = ctx.start.to(end);
            let mut done = Object { material, transform, shape, attributes };
            let mut done_index = span_index;
            // Hand the finished object to its parent; close parents whose
            // second operand this was.
            loop {
                let Some(parent) = pending.last_mut() else { return Ok(done) };
                if !done.shape.has_interior() {
                    let span = self.spans.objects[done_index].type_code;
                    self.diagnostics.push(
                        Diagnostic::warning(
                            "scene::csg_operand_without_interior",
                            format!("a {} has no interior, so as a CSG operand it only contributes its surface", done.shape.type_name()),
                            )
                        .with_label(span, "operand")
                        .with_help("intersection and difference treat it as empty; use a cuboid or polyhedron for a solid"),
                    );
                }
                if parent.left.is_none() {
                    parent.left = Some(done);
                    break;
                }
                let Some(parent) = pending.pop() else { unreachable!("checked above") };
                let left =
                    parent.left.unwrap_or_else(|| unreachable!("left operand is set before the right"));
                done_index = parent.span_index;
                let whole = self.spans.objects[done_index].whole.to(end);
                self.spans.objects[done_index].whole = whole;
                done = Object {
                    material: parent.material,
                    transform: parent.transform,
                    shape: Shape::Csg(Box::new(Csg { op: parent.op, left, right: done })),
                    attributes: parent.attributes,
                };
            }
        }
    }

    /// The type code and the common attributes. Returns the material, the
    /// transform, the object's index in the span table and its type code.
    fn object_header(&mut self, depth: usize) -> PResult<(Material, Option<DMat4>, usize, u32)> {
        let number = self.objects_seen + 1;
        let start = self.peek_span();
        let what =
            if depth == 0 { "an object type code (1..8)" } else { "the CSG operand's type code (1..8)" };
        let ctx = Ctx { element: Element::Object(number, 0), start };
        let (code, code_span) = self.count(what, ctx)?;
        if !(1..=8).contains(&code) {
            self.error(
                "scene::object_type",
                format!("unknown object type {code}"),
                code_span,
                "type code",
                Some("1 sphere, 2 cuboid, 3 rectangle parallel to XZ, 4 CSG, 5 triangle, 6 plane, 7 quadric, 8 polyhedron".into()),
            );
            return Err(Stop);
        }
        let code = code as u32;
        self.objects_seen += 1;
        let span_index = self.spans.objects.len();
        self.spans.objects.push(ObjectSpans { type_code: code_span, ..ObjectSpans::default() });
        let ctx = Ctx { element: Element::Object(number, code), start: code_span };

        let (reflective, s0) = self.flag("IsReflective", ctx)?;
        let (transparent, s1) = self.flag("IsTransparent", ctx)?;
        let (specular_exponent, s2) = self.number("the specular exponent", ctx)?;
        let (refractive_index, s3) = self.number("the refractive index", ctx)?;
        let (ka, s4) = self.number("the ambient coefficient ka", ctx)?;
        let (kd, s5) = self.number("the diffuse coefficient kd", ctx)?;
        let (ks, s6) = self.number("the specular coefficient ks", ctx)?;
        let (kt, s7) = self.number("the transmission coefficient kt", ctx)?;
        let (texture_mapped, s8) = self.flag("IsTextureMapped", ctx)?;
        let (bump_mapped, s9) = self.flag("IsBumpMapped", ctx)?;
        let (transformed, s10) = self.flag("IsAffineTransformed", ctx)?;
        self.spans.objects[span_index].fields = [s0, s1, s2, s3, s4, s5, s6, s7, s8, s9, s10];

        if specular_exponent.is_finite() && specular_exponent < 0.0 {
            self.error(
                "scene::specular_exponent",
                format!("the specular exponent must be >= 0, found {specular_exponent}"),
                s2,
                "specular exponent",
                None,
            );
        }
        if refractive_index.is_finite() && refractive_index <= 0.0 {
            self.error(
                "scene::refractive_index",
                format!("the refractive index must be > 0, found {refractive_index}"),
                s3,
                "refractive index",
                Some("1 is vacuum, 1.33 water, 1.5 glass".into()),
            );
        }
        for (value, span, name) in [(ka, s4, "ka"), (kd, s5, "kd"), (ks, s6, "ks"), (kt, s7, "kt")] {
            if !value.is_finite() {
                continue;
            }
            if value < 0.0 {
                self.error(
                    "scene::coefficient",
                    format!("{name} must be >= 0, found {value}"),
                    span,
                    name,
                    None,
                );
            } else if value > 1.0 {
                self.diagnostics.push(
                    Diagnostic::warning("scene::coefficient", format!("{name} is {value}, above 1"))
                        .with_label(span, name)
                        .with_help("coefficients above 1 add energy; the image will likely clip"),
                );
            }
        }

        let transform = if transformed { Some(self.matrix(span_index, ctx)?) } else { None };
        let (color, color_span) = self.color("the object colour", ctx)?;
        self.spans.objects[span_index].color = color_span;
        let material = Material {
            reflective,
            transparent,
            specular_exponent,
            refractive_index,
            ka,
            kd,
            ks,
            kt,
            texture_mapped,
            bump_mapped,
            color,
        };
        Ok((material, transform, span_index, code))
    }

    fn matrix(&mut self, span_index: usize, ctx: Ctx) -> PResult<DMat4> {
        let mut values = [0.0; 16];
        let mut spans = [Span::UNDEFINED; 16];
        for i in 0..16 {
            let (value, span) = self.number(MATRIX_FIELDS[i], ctx)?;
            values[i] = value;
            spans[i] = span;
        }
        let whole = spans[0].to(spans[15]);
        self.spans.objects[span_index].matrix = Some(whole);
        // The file is row-major; glam's arrays are column-major.
        let matrix = DMat4::from_cols_array(&values).transpose();
        if values.iter().any(|v| !v.is_finite()) {
            return Ok(matrix);
        }
        let bottom = [values[12], values[13], values[14], values[15]];
        if bottom != [0.0, 0.0, 0.0, 1.0] {
            let last_column = [values[3], values[7], values[11], values[15]];
            let help = if last_column == [0.0, 0.0, 0.0, 1.0] {
                "the last column is 0 0 0 1: the matrix looks transposed; write it row by row, translation in the last column"
            } else {
                "the format's matrices are affine: row-major, acting on column vectors, bottom row 0 0 0 1"
            };
            self.error(
                "scene::matrix_bottom_row",
                format!(
                    "the matrix's bottom row must be 0 0 0 1, found {} {} {} {}",
                    bottom[0], bottom[1], bottom[2], bottom[3]
                ),
                spans[12].to(spans[15]),
                "bottom row",
                Some(help.into()),
            );
            return Ok(matrix);
        }
        let linear = glam::DMat3::from_mat4(matrix);
        let scale = linear.x_axis.length() * linear.y_axis.length() * linear.z_axis.length();
        if scale == 0.0 || linear.determinant().abs() <= 1e-12 * scale {
            self.error(
                "scene::matrix_singular",
                "the transformation matrix is singular (it flattens space)",
                whole,
                "matrix",
                Some("a transform must be invertible so rays can be taken into object space".into()),
            );
        }
        Ok(matrix)
    }

    fn geometry(&mut self, code: u32, span_index: usize, ctx: Ctx) -> PResult<Shape> {
        let start = self.peek_span();
        let shape = match code {
            1 => {
                let (center, _) = self.vec3("the sphere's centre", ctx)?;
                let (radius, radius_span) = self.number("the sphere's radius", ctx)?;
                if radius.is_finite() && radius <= 0.0 {
                    self.error(
                        "scene::radius",
                        format!("the radius must be > 0, found {radius}"),
                        radius_span,
                        "radius",
                        None,
                    );
                }
                Shape::Sphere { center, radius }
            }
            2 => {
                let (min, _) = self.vec3("the cuboid's minimum corner", ctx)?;
                let (size, size_spans) = self.vec3("the cuboid's thickness (dx dy dz)", ctx)?;
                for (axis, (value, span)) in
                    ["dx", "dy", "dz"].iter().zip(size.to_array().into_iter().zip(size_spans))
                {
                    if value.is_finite() && value <= 0.0 {
                        self.error(
                            "scene::cuboid_size",
                            format!("the cuboid's {axis} must be > 0, found {value}"),
                            span,
                            *axis,
                            None,
                        );
                    }
                }
                Shape::Cuboid { min, size }
            }
            3 => {
                let (x_min, x_min_span) = self.number("xmin", ctx)?;
                let (x_max, x_max_span) = self.number("xmax", ctx)?;
                let (z_min, z_min_span) = self.number("zmin", ctx)?;
                let (z_max, z_max_span) = self.number("zmax", ctx)?;
                let (y, _) = self.number("y", ctx)?;
                for (lo, hi, lo_span, hi_span, axis) in
                    [(x_min, x_max, x_min_span, x_max_span, "x"), (z_min, z_max, z_min_span, z_max_span, "z")]
                {
                    if lo.is_finite() && hi.is_finite() && lo >= hi {
                        self.error(
                            "scene::rect_bounds",
                            format!(
                                "the rectangle's {axis}min must be below its {axis}max, found {lo} >= {hi}"
                            ),
                            lo_span,
                            format!("{axis}min"),
                            Some("the rectangle's numbers are xmin xmax zmin zmax y".into()),
                        );
                        self.label_last(hi_span, format!("{axis}max"));
                    }
                }
                Shape::RectXz { x_min, x_max, z_min, z_max, y }
            }
            5 => {
                let (a, a_spans) = self.vec3("the triangle's first vertex", ctx)?;
                let (b, _) = self.vec3("the triangle's second vertex", ctx)?;
                let (c, c_spans) = self.vec3("the triangle's third vertex", ctx)?;
                let longest =
                    (b - a).length_squared().max((c - a).length_squared()).max((c - b).length_squared());
                if all_finite(&[a, b, c]) && (b - a).cross(c - a).length() <= 1e-12 * longest {
                    self.diagnostics.push(
                        Diagnostic::warning("scene::degenerate_triangle", "the triangle has zero area")
                            .with_label(a_spans[0].to(c_spans[2]), "vertices")
                            .with_help("its vertices are collinear or repeated; it will never be hit"),
                    );
                }
                Shape::Triangle { vertices: [a, b, c] }
            }
            6 => {
                let (point, _) = self.vec3("a point on the plane", ctx)?;
                let (normal, normal_spans) = self.vec3("the plane's normal", ctx)?;
                if normal == DVec3::ZERO {
                    self.error(
                        "scene::plane_normal",
                        "the plane's normal is zero",
                        normal_spans[0].to(normal_spans[2]),
                        "normal",
                        None,
                    );
                }
                Shape::Plane { point, normal }
            }
            7 => {
                let mut coefficients = [0.0; 10];
                let mut first = Span::UNDEFINED;
                for (i, name) in QUADRIC_FIELDS.iter().enumerate() {
                    let (value, span) = self.number(name, ctx)?;
                    coefficients[i] = value;
                    if i == 0 {
                        first = span;
                    }
                }
                if coefficients.iter().all(|&c| c == 0.0) {
                    self.error(
                        "scene::quadric_zero",
                        "every quadric coefficient is zero",
                        first.to(self.last_end()),
                        "coefficients",
                        Some("the coefficients are A..J of A x² + B y² + C z² + D xy + E xz + F yz + G x + H y + I z + J".into()),
                    );
                }
                Shape::Quadric { coefficients }
            }
            8 => Shape::Polyhedron(self.polyhedron(span_index, ctx)?),
            _ => unreachable!("type codes are checked in object_header"),
        };
        self.spans.objects[span_index].geometry = start.to(self.last_end());
        Ok(shape)
    }

    fn polyhedron(&mut self, span_index: usize, ctx: Ctx) -> PResult<Polyhedron> {
        let (vertex_count, vertex_count_span) = self.count("the polyhedron's vertex count", ctx)?;
        let (face_count, face_count_span) = self.count("the polyhedron's face count", ctx)?;
        let needed = vertex_count.saturating_mul(3).saturating_add(face_count.saturating_mul(3));
        if needed > self.lexer.max_tokens_left() as u64 || vertex_count > u32::MAX as u64 {
            self.error(
                "scene::count_too_large",
                format!("{vertex_count} vertices and {face_count} faces need {needed} numbers, more than the rest of the file holds"),
                vertex_count_span.to(face_count_span),
                "counts",
                Some("a polyhedron is V F, then 3 numbers per vertex and 3 indices per face".into()),
            );
            self.label_last(self.lexer.end_span(), "the file ends here");
            return Err(Stop);
        }
        let vertices_start = self.peek_span();
        let mut vertices = Vec::with_capacity(vertex_count as usize);
        for _ in 0..vertex_count {
            let (v, _) = self.vec3("a polyhedron vertex", ctx)?;
            vertices.push(v);
        }
        let vertices_span = vertices_start.to(self.last_end());
        let faces_start = self.peek_span();
        let mut faces = Vec::with_capacity(face_count as usize);
        let mut out_of_range: Vec<(Span, u64)> = Vec::new();
        let mut out_of_range_count = 0usize;
        let mut repeated: Vec<Span> = Vec::new();
        let mut repeated_count = 0usize;
        let (mut min_index, mut max_index) = (u64::MAX, 0u64);
        for _ in 0..face_count {
            let mut face = [0u32; 3];
            let mut face_spans = [Span::UNDEFINED; 3];
            for corner in 0..3 {
                let (index, span) = self.count("a face's vertex index", ctx)?;
                min_index = min_index.min(index);
                max_index = max_index.max(index);
                if index >= vertex_count {
                    out_of_range_count += 1;
                    if out_of_range.len() < MAX_REPEATS {
                        out_of_range.push((span, index));
                    }
                }
                face[corner] = index.min(u32::MAX as u64) as u32;
                face_spans[corner] = span;
            }
            if face[0] == face[1] || face[1] == face[2] || face[0] == face[2] {
                repeated_count += 1;
                if repeated.len() < MAX_REPEATS {
                    repeated.push(face_spans[0].to(face_spans[2]));
                }
            }
            faces.push(face);
        }
        let faces_span = faces_start.to(self.last_end());
        let spans = &mut self.spans.objects[span_index];
        spans.vertices = Some(vertices_span);
        spans.faces = Some(faces_span);

        if out_of_range_count > 0 {
            let one_based = min_index >= 1 && max_index <= vertex_count;
            let help = if one_based {
                format!(
                    "every index is in 1..={vertex_count}: the indices look 1-based; the format's are 0-based (subtract 1)"
                )
            } else {
                format!("indices are 0-based: valid ones are 0..={}", vertex_count.saturating_sub(1))
            };
            for (span, index) in &out_of_range {
                self.error(
                    "scene::face_index",
                    format!("vertex index {index} is out of range for {vertex_count} vertices"),
                    *span,
                    "index",
                    Some(help.clone()),
                );
            }
            if out_of_range_count > out_of_range.len() {
                self.error(
                    "scene::face_index",
                    format!(
                        "{} more out-of-range vertex indices in this polyhedron",
                        out_of_range_count - out_of_range.len()
                    ),
                    faces_span,
                    "faces",
                    None,
                );
            }
        }
        for span in &repeated {
            self.diagnostics.push(
                Diagnostic::warning("scene::repeated_index", "a face repeats a vertex index")
                    .with_label(*span, "face")
                    .with_help("the face has zero area and is ignored"),
            );
        }
        if repeated_count > repeated.len() {
            self.diagnostics.push(
                Diagnostic::warning(
                    "scene::repeated_index",
                    format!("{} more faces with a repeated vertex index", repeated_count - repeated.len()),
                )
                .with_label(faces_span, "faces"),
            );
        }
        Ok(Polyhedron { vertices, faces })
    }

    // ----- Attributes ----------------------------------------------------

    fn object_attributes(&mut self, span_index: usize, attributes: &mut ObjectAttributes) -> PResult<()> {
        self.attributes(
            AttributeOwner::Object(span_index),
            AttributeTarget::Object,
            &mut AttributeSink::Object(attributes),
        )
    }

    /// Reads every `key=value` token that follows an element.
    fn attributes(
        &mut self,
        owner: AttributeOwner,
        target: AttributeTarget,
        sink: &mut AttributeSink<'_>,
    ) -> PResult<()> {
        let mut seen: Vec<&'a str> = Vec::new();
        while let Some(Token { kind: TokenKind::Attribute { key, value }, span }) = self.lexer.peek() {
            self.lexer.next_token();
            self.spans.attributes.push(AttributeSpan { owner, key: key.to_string(), span });
            let Some(spec) = attributes::lookup(target, key) else {
                let mut diagnostic = Diagnostic::error(
                    "scene::unknown_attribute",
                    format!("unknown attribute `{key}` for {}", target.name()),
                )
                .with_label(span, "attribute");
                if let Some(suggestion) = attributes::suggest(target, key) {
                    diagnostic = diagnostic.with_help(format!("did you mean `{suggestion}`?"));
                } else if let Some(other) = attributes::ATTRIBUTES.iter().find(|a| a.key == key) {
                    diagnostic =
                        diagnostic.with_help(format!("`{key}` belongs after {}", other.target.name()));
                } else {
                    let known: Vec<&str> =
                        attributes::ATTRIBUTES.iter().filter(|a| a.target == target).map(|a| a.key).collect();
                    diagnostic = diagnostic.with_help(if known.is_empty() {
                        format!("{} takes no attributes", target.name())
                    } else {
                        format!("known attributes here: {}", known.join(", "))
                    });
                }
                self.diagnostics.push(diagnostic);
                continue;
            };
            if seen.contains(&key) {
                self.diagnostics.push(
                    Diagnostic::warning(
                        "scene::duplicate_attribute",
                        format!("`{key}` is given twice; the last one counts"),
                    )
                    .with_label(span, "repeated"),
                );
            }
            seen.push(key);
            let Some(parsed) = self.attribute_value(spec.kind, key, value, span) else { continue };
            sink.set(key, parsed);
        }
        Ok(())
    }

    fn attribute_value(
        &mut self,
        kind: ValueKind,
        key: &str,
        value: &str,
        span: Span,
    ) -> Option<AttributeValue> {
        let bad = |parser: &mut Self, why: String| {
            parser.error(
                "scene::attribute_value",
                format!("`{key}` takes {}, {why}", kind.describe()),
                span,
                "attribute",
                None,
            );
            None
        };
        if kind == ValueKind::Text {
            return match value.strip_prefix('"').and_then(|v| v.strip_suffix('"')) {
                Some(text) if value.len() >= 2 => Some(AttributeValue::Text(text.to_string())),
                _ => bad(self, format!("found `{}`", truncate(value))),
            };
        }
        if !super::token::is_number(value) {
            return bad(self, format!("found `{}`", truncate(value)));
        }
        let number: f64 = value.parse().unwrap_or(f64::NAN);
        let ok = match kind {
            ValueKind::Positive => number > 0.0 && number.is_finite(),
            ValueKind::NonNegative => number >= 0.0 && number.is_finite(),
            ValueKind::Count => is_integer_text(value) && number >= 1.0 && number <= u32::MAX as f64,
            ValueKind::Text => unreachable!(),
        };
        if ok {
            Some(AttributeValue::Number(number))
        } else {
            bad(self, format!("found {}", truncate(value)))
        }
    }

    // ----- Numbers -------------------------------------------------------

    fn number(&mut self, what: &'static str, ctx: Ctx) -> PResult<(f64, Span)> {
        let token = self.expect_number_token(what, ctx)?;
        let TokenKind::Number(text) = token.kind else { unreachable!() };
        let value: f64 = text.parse().unwrap_or(f64::INFINITY);
        if !value.is_finite() {
            self.error(
                "scene::non_finite",
                format!("{} is too large to be a finite number", truncate(text)),
                token.span,
                what,
                Some(format!("this is {what} of {}", ctx.element)),
            );
        }
        Ok((value, token.span))
    }

    fn vec3(&mut self, what: &'static str, ctx: Ctx) -> PResult<(DVec3, [Span; 3])> {
        let (x, sx) = self.number(what, ctx)?;
        let (y, sy) = self.number(what, ctx)?;
        let (z, sz) = self.number(what, ctx)?;
        Ok((DVec3::new(x, y, z), [sx, sy, sz]))
    }

    fn color(&mut self, what: &'static str, ctx: Ctx) -> PResult<(Color, Span)> {
        let (color, spans) = self.vec3(what, ctx)?;
        let span = spans[0].to(spans[2]);
        let components = color.to_array();
        if components.iter().any(|c| c.is_finite() && *c < 0.0) {
            self.error("scene::color", format!("{what} has a negative component"), span, "colour", None);
        } else if components.iter().all(|c| c.fract() == 0.0 && (0.0..=255.0).contains(c))
            && components.iter().any(|&c| c > 1.0)
        {
            self.diagnostics.push(
                Diagnostic::warning("scene::color_255", format!("{what} looks like 0-255 values"))
                    .with_label(span, "colour")
                    .with_help(format!(
                        "colours are linear floats in [0, 1]; divide by 255: {:.3} {:.3} {:.3}",
                        components[0] / 255.0,
                        components[1] / 255.0,
                        components[2] / 255.0
                    )),
            );
        }
        Ok((color, span))
    }

    /// A 0 or 1.
    fn flag(&mut self, what: &'static str, ctx: Ctx) -> PResult<(bool, Span)> {
        let token = self.expect_number_token(what, ctx)?;
        let TokenKind::Number(text) = token.kind else { unreachable!() };
        match text {
            "0" => Ok((false, token.span)),
            "1" => Ok((true, token.span)),
            _ => {
                let value: f64 = text.parse().unwrap_or(f64::NAN);
                let help = if value == 0.0 || value == 1.0 {
                    format!("flags are written as integers: write `{}`", value as u8)
                } else {
                    format!("{what} is a flag: 0 (off) or 1 (on)")
                };
                self.error(
                    "scene::flag",
                    format!("{what} must be 0 or 1, found {}", truncate(text)),
                    token.span,
                    what,
                    Some(help),
                );
                Ok((value != 0.0, token.span))
            }
        }
    }

    /// A non-negative integer.
    fn count(&mut self, what: &'static str, ctx: Ctx) -> PResult<(u64, Span)> {
        let token = self.expect_number_token(what, ctx)?;
        let TokenKind::Number(text) = token.kind else { unreachable!() };
        if let Some(value) = parse_unsigned(text) {
            return Ok((value, token.span));
        }
        let value: f64 = text.parse().unwrap_or(f64::NAN);
        if value.fract() == 0.0 && value >= 0.0 && value < u64::MAX as f64 {
            self.error(
                "scene::integer",
                format!("{what} must be an integer, found {}", truncate(text)),
                token.span,
                what,
                Some(format!("write `{}` without a fraction or exponent", value as u64)),
            );
            return Ok((value as u64, token.span));
        }
        self.error(
            "scene::integer",
            format!("{what} must be a non-negative integer, found {}", truncate(text)),
            token.span,
            what,
            Some(format!("this is {what} of {}", ctx.element)),
        );
        Ok((0, token.span))
    }

    /// The next token, which must be a number; anything else stops parsing.
    fn expect_number_token(&mut self, what: &'static str, ctx: Ctx) -> PResult<Token<'a>> {
        let Some(token) = self.lexer.next_token() else {
            let end = self.lexer.end_span();
            let mut diagnostic = Diagnostic::error(
                "scene::unexpected_end",
                format!("the file ends where {what} of {} was expected", ctx.element),
            )
            .with_label(end, format!("expected {what}"));
            if ctx.start != end && !ctx.start.is_empty() {
                diagnostic = diagnostic.with_label(ctx.start, format!("{} begins here", ctx.element));
            }
            self.diagnostics
                .push(diagnostic.with_help("the file is truncated, or numbers are missing earlier"));
            return Err(Stop);
        };
        let found = match token.kind {
            TokenKind::Number(_) => return Ok(token),
            TokenKind::Word(text) => {
                let lowered = text.to_ascii_lowercase();
                let help = if ["nan", "inf", "+inf", "-inf", "infinity", "-infinity", "+infinity"]
                    .contains(&lowered.as_str())
                {
                    "only finite numbers are allowed".to_string()
                } else if text.contains(',') {
                    "numbers are separated by whitespace, and the decimal separator is `.`".to_string()
                } else {
                    format!("numbers look like -1, .5, 2. or 1e-3; this is {what} of {}", ctx.element)
                };
                (format!("expected {what} of {}, found `{}`", ctx.element, truncate(text)), help)
            }
            TokenKind::Attribute { key, .. } => (
                format!("expected {what} of {}, found the attribute `{key}=`", ctx.element),
                "attributes go after an element's last number".to_string(),
            ),
        };
        let mut diagnostic =
            Diagnostic::error("scene::expected_number", found.0).with_label(token.span, "not a number");
        if ctx.start != token.span && !ctx.start.is_empty() {
            diagnostic = diagnostic.with_label(ctx.start, format!("{} begins here", ctx.element));
        }
        self.diagnostics.push(diagnostic.with_help(found.1));
        Err(Stop)
    }

    // ----- Helpers -------------------------------------------------------

    fn peek_span(&mut self) -> Span {
        match self.lexer.peek() {
            Some(token) => token.span,
            None => self.lexer.end_span(),
        }
    }

    fn last_end(&self) -> Span {
        let end = self.lexer.position();
        Span::new(end, end)
    }

    fn error(
        &mut self,
        code: &'static str,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
        help: Option<String>,
    ) {
        let mut diagnostic = Diagnostic::error(code, message).with_label(span, label);
        diagnostic.help = help;
        self.diagnostics.push(diagnostic);
    }

    /// Adds a secondary label to the diagnostic just recorded.
    fn label_last(&mut self, span: Span, text: impl Into<String>) {
        if let Some(last) = self.diagnostics.0.last_mut() {
            last.labels.push(crate::diag::Label { span, text: text.into() });
        }
    }
}

/// Where parsed attribute values go.
enum AttributeSink<'s> {
    None,
    Effects(&'s mut SampleCounts),
    Light(&'s mut Option<f64>),
    Object(&'s mut ObjectAttributes),
}

enum AttributeValue {
    Number(f64),
    Text(String),
}

impl AttributeSink<'_> {
    fn set(&mut self, key: &str, value: AttributeValue) {
        let number = || match &value {
            AttributeValue::Number(n) => *n,
            AttributeValue::Text(_) => f64::NAN,
        };
        let text = || match &value {
            AttributeValue::Text(t) => t.clone(),
            AttributeValue::Number(n) => n.to_string(),
        };
        match self {
            AttributeSink::None => {}
            AttributeSink::Effects(samples) => {
                let count = Some(number() as u32);
                match key {
                    "aa_samples" => samples.antialias = count,
                    "lens_samples" => samples.lens = count,
                    "shadow_samples" => samples.shadow = count,
                    "gloss_samples" => samples.gloss = count,
                    "max_depth" => samples.max_depth = count,
                    _ => {}
                }
            }
            AttributeSink::Light(radius) => **radius = Some(number()),
            AttributeSink::Object(attributes) => match key {
                "name" => attributes.name = Some(text()),
                "texture" => attributes.texture = Some(text()),
                "texture_scale" => attributes.texture_scale = Some(number()),
                "bump_amplitude" => attributes.bump_amplitude = Some(number()),
                "bump_scale" => attributes.bump_scale = Some(number()),
                "gloss" => attributes.gloss = Some(number()),
                _ => {}
            },
        }
    }
}

const MATRIX_FIELDS: [&str; 16] = [
    "matrix row 1, column 1",
    "matrix row 1, column 2",
    "matrix row 1, column 3",
    "matrix row 1, column 4",
    "matrix row 2, column 1",
    "matrix row 2, column 2",
    "matrix row 2, column 3",
    "matrix row 2, column 4",
    "matrix row 3, column 1",
    "matrix row 3, column 2",
    "matrix row 3, column 3",
    "matrix row 3, column 4",
    "matrix row 4, column 1",
    "matrix row 4, column 2",
    "matrix row 4, column 3",
    "matrix row 4, column 4",
];

const QUADRIC_FIELDS: [&str; 10] = [
    "quadric coefficient A (x²)",
    "quadric coefficient B (y²)",
    "quadric coefficient C (z²)",
    "quadric coefficient D (xy)",
    "quadric coefficient E (xz)",
    "quadric coefficient F (yz)",
    "quadric coefficient G (x)",
    "quadric coefficient H (y)",
    "quadric coefficient I (z)",
    "quadric coefficient J (constant)",
];

/// Plain digits (an optional `+`) as an integer; the fast path for counts and
/// face indices.
fn parse_unsigned(text: &str) -> Option<u64> {
    let digits = text.strip_prefix('+').unwrap_or(text);
    if digits.is_empty() || digits.len() > 19 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.bytes().try_fold(0u64, |acc, b| acc.checked_mul(10)?.checked_add(u64::from(b - b'0')))
}

fn is_integer_text(text: &str) -> bool {
    parse_unsigned(text).is_some()
}

fn all_finite(vectors: &[DVec3]) -> bool {
    vectors.iter().all(|v| v.is_finite())
}

fn truncate(text: &str) -> String {
    const MAX: usize = 40;
    if text.chars().count() <= MAX {
        text.to_string()
    } else {
        let head: String = text.chars().take(MAX).collect();
        format!("{head}…")
    }
}
