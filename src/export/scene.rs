//! The canonical scene text: what `scenetool fmt` writes and what importers
//! save. One field group a line, each with a `#` comment naming its fields;
//! objects numbered; CSG operands indented. Numbers are written in their
//! shortest form that reads back to the same `f64`, so
//! `parse_str(&write_string(s))` gives `s` back exactly.
//!
//! Comments of the input are not kept: the canonical comments replace them.

use crate::scene::{Effects, Light, Material, Object, Scene, Shape, Viewport};
use std::fmt::Write;

/// Data starts the line; its comment starts at this column (or one space
/// after long data).
const COMMENT_COLUMN: usize = 28;

/// Writes a scene in canonical form.
pub fn write_string(scene: &Scene) -> String {
    let mut w = SceneWriter { out: String::with_capacity(estimate_size(scene)), indent: 0 };
    w.viewport(&scene.viewport);
    w.out.push('\n');
    w.effects(&scene.effects);
    w.out.push('\n');
    w.comment("globals");
    w.line(&nums(&scene.background.to_array()), "background colour (RGB)");
    w.line(&nums(&scene.ambient.to_array()), "ambient intensity (RGB)");
    w.line(&scene.lights.len().to_string(), "number of point lights");
    for (i, light) in scene.lights.iter().enumerate() {
        w.light(i, light);
    }
    let mut number = 0;
    for object in &scene.objects {
        w.out.push('\n');
        w.object(object, &mut number);
    }
    w.out
}

/// The shortest text that parses back to exactly `value`, in the format's
/// number grammar (exponent form for very large and very small magnitudes).
pub fn format_number(value: f64) -> String {
    let mut s = String::new();
    push_number(&mut s, value);
    s
}

fn push_number(out: &mut String, value: f64) {
    if value == 0.0 {
        out.push('0');
    } else if value.is_finite() && (value.abs() >= 1e16 || value.abs() < 1e-5) {
        let _ = write!(out, "{value:e}");
    } else {
        let _ = write!(out, "{value}");
    }
}

fn nums(values: &[f64]) -> String {
    let mut s = String::new();
    for (i, &v) in values.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        push_number(&mut s, v);
    }
    s
}

fn flag(b: bool) -> &'static str {
    if b { "1" } else { "0" }
}

/// A double-quoted attribute value. The format has no escapes, so a `"` or
/// a line break (possible in names from imported files) would end the value
/// early; they become `'` and a space.
fn quoted(text: &str) -> String {
    format!("\"{}\"", printable(text))
}

fn printable(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c == '"' {
                '\''
            } else if c.is_control() {
                ' '
            } else {
                c
            }
        })
        .collect()
}

fn estimate_size(scene: &Scene) -> usize {
    let mut size = 2048;
    scene.walk_objects(|object, _| {
        size += 400;
        if let Shape::Polyhedron(p) = &object.shape {
            size += p.vertices.len() * 40 + p.faces.len() * 24;
        }
    });
    size
}

struct SceneWriter {
    out: String,
    indent: usize,
}

impl SceneWriter {
    fn pad(&mut self) {
        for _ in 0..self.indent {
            self.out.push_str("  ");
        }
    }

    fn comment(&mut self, text: &str) {
        self.pad();
        self.out.push_str("# ");
        self.out.push_str(text);
        self.out.push('\n');
    }

    fn line(&mut self, data: &str, comment: &str) {
        self.pad();
        self.out.push_str(data);
        let used = self.indent * 2 + data.chars().count();
        let spaces = COMMENT_COLUMN.saturating_sub(used).max(1);
        self.out.extend(std::iter::repeat_n(' ', spaces));
        self.out.push_str("# ");
        self.out.push_str(comment);
        self.out.push('\n');
    }

    fn attribute(&mut self, key: &str, value: &str) {
        self.pad();
        let _ = writeln!(self.out, "{key}={value}");
    }

    fn number_attribute(&mut self, key: &str, value: Option<f64>) {
        if let Some(v) = value {
            self.attribute(key, &format_number(v));
        }
    }

    fn viewport(&mut self, v: &Viewport) {
        self.comment("viewport");
        self.line(&nums(&[v.height, v.width]), "window height H, width W (VCS units)");
        self.line(&nums(&v.up.to_array()), "UP vector");
        self.line(&nums(&v.vpn.to_array()), "view plane normal (VPN)");
        self.line(&nums(&v.eye_vcs.to_array()), "eye position (VCS u v n)");
        self.line(&nums(&v.origin.to_array()), "VCS origin (world)");
    }

    fn effects(&mut self, e: &Effects) {
        self.comment("effects");
        self.line(&nums(&[e.adaptive_threshold]), "adaptive depth control threshold");
        self.line(
            &format!("{} {}", flag(e.antialias), flag(e.antialias_jitter)),
            "anti-aliasing, with jitter",
        );
        self.line(
            &format!("{} {}", flag(e.depth_of_field), flag(e.depth_of_field_jitter)),
            "depth of field, with jitter",
        );
        self.line(
            &nums(&[e.aperture, e.focal_length, e.focus_distance]),
            "aperture (f-number), focal length, focus distance",
        );
        self.line(&format!("{} {}", flag(e.octree), e.octree_max_per_leaf), "octree, max objects per leaf");
        self.line(
            &format!("{} {}", flag(e.soft_shadows), flag(e.soft_shadows_jitter)),
            "soft shadows, with jitter",
        );
        self.line(
            &format!("{} {}", flag(e.blurred_reflection), flag(e.blurred_reflection_jitter)),
            "blurred reflections, with jitter",
        );
        self.line(
            &format!("{} {}", flag(e.blurred_refraction), flag(e.blurred_refraction_jitter)),
            "blurred refractions, with jitter",
        );
        let s = &e.samples;
        for (key, value) in [
            ("aa_samples", s.antialias),
            ("lens_samples", s.lens),
            ("shadow_samples", s.shadow),
            ("gloss_samples", s.gloss),
            ("max_depth", s.max_depth),
        ] {
            if let Some(v) = value {
                self.attribute(key, &v.to_string());
            }
        }
    }

    fn light(&mut self, index: usize, light: &Light) {
        let data = format!("{}  {}", nums(&light.intensity.to_array()), nums(&light.position.to_array()));
        self.line(&data, &format!("light {}: intensity (RGB), position", index + 1));
        self.number_attribute("radius", light.radius);
    }

    /// Pre-order, iteratively, so deep CSG trees cannot overflow the stack.
    fn object(&mut self, root: &Object, number: &mut usize) {
        let base_indent = self.indent;
        let mut stack: Vec<(&Object, usize, &str)> = vec![(root, 0, "")];
        while let Some((object, depth, role)) = stack.pop() {
            self.indent = base_indent + depth;
            *number += 1;
            // The name goes into the comment too, so a reader sees which
            // imported group each object was without scanning for `name=`.
            let label = match &object.attributes.name {
                Some(name) => {
                    format!("object {}{role}: {} {}", number, object.shape.type_name(), quoted(name))
                }
                None => format!("object {}{role}: {}", number, object.shape.type_name()),
            };
            self.comment(&label);
            self.header(object);
            match &object.shape {
                Shape::Csg(csg) => {
                    self.line(&csg.op.code().to_string(), &format!("CSG operation: {}", csg.op.name()));
                    self.object_attributes(object);
                    stack.push((&csg.right, depth + 1, " (second operand)"));
                    stack.push((&csg.left, depth + 1, " (first operand)"));
                }
                shape => {
                    self.geometry(shape);
                    self.object_attributes(object);
                }
            }
        }
        self.indent = base_indent;
    }

    fn header(&mut self, object: &Object) {
        let m: &Material = &object.material;
        self.line(&object.shape.type_code().to_string(), &format!("type: {}", object.shape.type_name()));
        self.line(
            &format!(
                "{} {} {} {}",
                flag(m.reflective),
                flag(m.transparent),
                format_number(m.specular_exponent),
                format_number(m.refractive_index)
            ),
            "IsReflective, IsTransparent, specular exponent, refractive index",
        );
        self.line(&nums(&[m.ka, m.kd, m.ks, m.kt]), "ka, kd, ks, kt");
        self.line(
            &format!(
                "{} {} {}",
                flag(m.texture_mapped),
                flag(m.bump_mapped),
                flag(object.transform.is_some())
            ),
            "IsTextureMapped, IsBumpMapped, IsAffineTransformed",
        );
        if let Some(matrix) = &object.transform {
            // Row-major in the file; glam rows are the transpose's columns.
            let rows = matrix.transpose().to_cols_array_2d();
            for (i, row) in rows.iter().enumerate() {
                self.line(&nums(row), &format!("matrix row {}", i + 1));
            }
        }
        self.line(&nums(&m.color.to_array()), "colour (RGB)");
    }

    fn geometry(&mut self, shape: &Shape) {
        match shape {
            Shape::Sphere { center, radius } => {
                let mut values = center.to_array().to_vec();
                values.push(*radius);
                self.line(&nums(&values), "sphere: centre, radius");
            }
            Shape::Cuboid { min, size } => {
                self.line(&nums(&min.to_array()), "cuboid: minimum corner");
                self.line(&nums(&size.to_array()), "cuboid: thickness dx dy dz");
            }
            Shape::RectXz { x_min, x_max, z_min, z_max, y } => {
                self.line(&nums(&[*x_min, *x_max, *z_min, *z_max, *y]), "rectangle: xmin xmax zmin zmax y");
            }
            Shape::Triangle { vertices } => {
                for (i, v) in vertices.iter().enumerate() {
                    self.line(&nums(&v.to_array()), &format!("triangle: vertex {}", i + 1));
                }
            }
            Shape::Plane { point, normal } => {
                self.line(&nums(&point.to_array()), "plane: a point on it");
                self.line(&nums(&normal.to_array()), "plane: normal");
            }
            Shape::Quadric { coefficients } => {
                self.line(&nums(&coefficients[..3]), "quadric: A x², B y², C z²");
                self.line(&nums(&coefficients[3..6]), "quadric: D xy, E xz, F yz");
                self.line(&nums(&coefficients[6..9]), "quadric: G x, H y, I z");
                self.line(&nums(&coefficients[9..]), "quadric: J (constant)");
            }
            Shape::Polyhedron(p) => {
                self.line(&p.vertices.len().to_string(), "polyhedron: number of vertices");
                self.line(&p.faces.len().to_string(), "polyhedron: number of faces");
                self.comment("vertices (x y z), numbered from 0");
                for v in &p.vertices {
                    self.pad();
                    push_number(&mut self.out, v.x);
                    self.out.push(' ');
                    push_number(&mut self.out, v.y);
                    self.out.push(' ');
                    push_number(&mut self.out, v.z);
                    self.out.push('\n');
                }
                self.comment("faces (vertex indices, counter-clockwise seen from outside)");
                for f in &p.faces {
                    self.pad();
                    let _ = writeln!(self.out, "{} {} {}", f[0], f[1], f[2]);
                }
            }
            Shape::Csg(_) => unreachable!("CSG nodes are written by `object`"),
        }
    }

    fn object_attributes(&mut self, object: &Object) {
        let a = &object.attributes;
        if let Some(name) = &a.name {
            self.attribute("name", &quoted(name));
        }
        if let Some(texture) = &a.texture {
            self.attribute("texture", &quoted(texture));
        }
        self.number_attribute("texture_scale", a.texture_scale);
        self.number_attribute("bump_amplitude", a.bump_amplitude);
        self.number_attribute("bump_scale", a.bump_scale);
        self.number_attribute("gloss", a.gloss);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_with_quotes_and_line_breaks_stay_one_value() {
        let mut scene = crate::syntax::parse_str(
            "4 4 0 1 0 0 0 1 0 0 10 0 0 0 0 0 0 0 0 2.8 1 10 0 8 0 0 0 0 0 0 0 0 0 .2 .2 .2 0 \
             1 0 0 20 1 .1 .7 .2 0 0 0 0 1 0 0 0 0 0 1",
        )
        .scene
        .unwrap();
        scene.objects[0].attributes.name = Some("a \"b\"\nc".into());
        let parsed = crate::syntax::parse_str(&write_string(&scene));
        assert!(!parsed.diagnostics.has_errors());
        assert_eq!(parsed.scene.unwrap().objects[0].attributes.name.as_deref(), Some("a 'b' c"));
    }

    #[test]
    fn numbers_read_back_exactly() {
        for v in [0.1, 1.0 / 3.0, 1e-300, 6.02e23, -2.5, 123456.789, 1e16, 9.999e15, 1e-5, 9e-6] {
            let text = format_number(v);
            assert!(crate::syntax::token::is_number(&text), "{text}");
            assert_eq!(text.parse::<f64>().unwrap(), v, "{text}");
        }
        assert_eq!(format_number(-0.0), "0");
        assert_eq!(format_number(2.0), "2");
    }
}
