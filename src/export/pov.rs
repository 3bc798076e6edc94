//! Scene → POV-Ray 3.7 SDL.
//!
//! The mapping, and why each piece is what it is, is documented in
//! `docs/convert.md` ("Export (POV-Ray, glTF)"). In short:
//!
//! - **Coordinates.** World coordinates are written unchanged. POV-Ray is
//!   left-handed, but that only matters where POV-Ray derives a vector itself
//!   (`look_at`, `angle`, `rotate`); the camera is written with explicit
//!   `location`, `direction`, `right` (= W·u) and `up` (= H·v), so POV-Ray
//!   traces exactly the format's rays, oblique eye included (POV-Ray's
//!   perspective camera shoots `direction + x·right + y·up` through pixel
//!   centres, without normalising `direction`).
//! - **Matrices.** The format's matrix acts on column vectors with the
//!   translation in the last column; POV-Ray's `matrix <12>` is row-vector
//!   form, i.e. the first three rows of the transpose: the columns of the
//!   format's matrix, top three entries each.
//! - **Shading.** The format's Whitted model maps onto `ambient`, `diffuse`,
//!   `phong`/`phong_size` and `reflection`; POV-Ray scales ambient and
//!   diffuse of a transmitting surface by `1 - transmit`, which the exporter
//!   undoes by dividing them by `1 - kt`.
//! - **Effects.** Depth of field becomes focal blur with the same focal plane
//!   and lens size; soft shadows become circular, oriented area lights; AA is
//!   a command-line option ([`command_line`]). Blurred reflection and
//!   refraction have no POV-Ray equivalent and are left out with a warning.

use crate::export::warning::{Warning, Warnings};
use crate::scene::{CsgOp, Light, Material, Object, Scene, Shape};
use glam::{DMat4, DVec3};
use std::fmt::Write as _;

/// Choices the scene file does not make.
#[derive(Debug, Clone, PartialEq)]
pub struct PovOptions {
    /// Secondary-ray depth bound when the scene has no `max_depth=` (the
    /// format's default, 8).
    pub default_max_depth: u32,
    /// Light radius for soft shadows when a light has no `radius=`, as a
    /// fraction of the light's distance to the VCS origin (docs/format.md).
    pub default_light_radius_fraction: f64,
    /// Area-light samples per light when the scene has no `shadow_samples=`.
    pub default_shadow_samples: u32,
    /// Focal-blur samples per pixel when the scene has no `lens_samples=`.
    pub default_lens_samples: u32,
}

impl Default for PovOptions {
    fn default() -> Self {
        PovOptions {
            default_max_depth: 8,
            default_light_radius_fraction: 0.02,
            default_shadow_samples: 16,
            default_lens_samples: 16,
        }
    }
}

/// Why a scene could not be written.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PovError {
    #[error("{what} is not a finite number ({value}); POV-Ray cannot read it")]
    NonFinite { what: &'static str, value: f64 },
    #[error("the viewport is degenerate (zero VPN, or UP parallel to VPN)")]
    DegenerateViewport,
}

/// Transmit values are clamped below 1 because the ambient/diffuse
/// compensation divides by `1 - transmit`; at this bound the refracted term
/// is 0.1% low, under half an 8-bit step.
const MAX_TRANSMIT: f64 = 0.999;

/// A direction for mesh2 `inside_vector`: any ray direction works for a
/// closed mesh as long as it is not parallel to faces, so an irrational-ish
/// one avoids the axis-aligned faces that scenes are full of.
const INSIDE_VECTOR: [f64; 3] = [0.2673, 0.5345, 0.8018];

/// Writes `scene` as POV-Ray 3.7 SDL. The text is deterministic (same scene,
/// same bytes) and starts with `#version 3.7;`.
pub fn write_string(scene: &Scene, options: &PovOptions) -> Result<(String, Vec<Warning>), PovError> {
    let mut w = Writer { out: String::new(), warnings: Warnings::default(), options, image_count: 0 };
    w.scene(scene)?;
    Ok((w.out, w.warnings.into_vec()))
}

/// POV-Ray command-line options that render `scene` comparably with the
/// built-in tracer at `width` x `height`: linear output (`File_Gamma=1.0`,
/// with `assumed_gamma 1` in the file), no alpha, no display, and
/// anti-aliasing only when the scene asks for it.
pub fn command_line(scene: &Scene, width: u32, height: u32, antialias: bool) -> Vec<String> {
    let mut args = vec![
        format!("+W{width}"),
        format!("+H{height}"),
        "-D".to_string(),
        "-UA".to_string(),
        "+FN8".to_string(),
        "File_Gamma=1.0".to_string(),
        "-GS".to_string(),
        "-GR".to_string(),
        "-GD".to_string(),
    ];
    if antialias && scene.effects.antialias {
        // Method 1 (adaptive, non-recursive) with threshold 0 supersamples
        // every pixel, like the built-in tracer's n x n grid.
        let n = scene.effects.samples.antialias.unwrap_or(3).clamp(1, 9);
        args.push("+AM1".to_string());
        args.push("+A0.0".to_string());
        args.push(format!("+R{n}"));
        if scene.effects.antialias_jitter {
            args.push("+J1.0".to_string());
        } else {
            args.push("-J".to_string());
        }
    } else {
        args.push("-A".to_string());
    }
    args
}

struct Writer<'a> {
    out: String,
    warnings: Warnings,
    options: &'a PovOptions,
    /// Numbers the `#declare`d image functions.
    image_count: usize,
}

/// One step of the iterative object walk (deep CSG must not overflow the
/// stack): open an object, or close a CSG block after its operands.
enum Step<'s> {
    Open(&'s Object, usize),
    Close(&'s Object, usize),
}

impl Writer<'_> {
    fn num(&self, what: &'static str, x: f64) -> Result<String, PovError> {
        number(what, x)
    }

    fn vec(&self, what: &'static str, v: DVec3) -> Result<String, PovError> {
        Ok(format!("<{}, {}, {}>", number(what, v.x)?, number(what, v.y)?, number(what, v.z)?))
    }

    /// A mesh2 block `keyword { count, item, item, ... }`, items wrapped
    /// into lines of about 100 characters.
    fn list_block(
        &mut self,
        depth: usize,
        keyword: &str,
        count: usize,
        mut item: impl FnMut(&Self, &mut String, usize) -> Result<(), PovError>,
    ) -> Result<(), PovError> {
        self.line(depth, &format!("{keyword} {{ {count},"));
        let mut row = String::new();
        for i in 0..count {
            if i > 0 {
                row.push_str(", ");
            }
            item(self, &mut row, i)?;
            if row.len() > 100 {
                self.line(depth + 1, &row);
                row.clear();
            }
        }
        if !row.is_empty() {
            self.line(depth + 1, &row);
        }
        self.line(depth, "}");
        Ok(())
    }

    fn line(&mut self, depth: usize, text: &str) {
        for _ in 0..depth {
            self.out.push_str("  ");
        }
        self.out.push_str(text);
        self.out.push('\n');
    }

    fn scene(&mut self, scene: &Scene) -> Result<(), PovError> {
        self.out.push_str("#version 3.7;\n");
        self.out.push_str("// Exported by scenetool. Render linear, e.g.:\n");
        let _ = writeln!(
            self.out,
            "//   povray +Iscene.pov +Oscene.png {}",
            command_line(scene, 640, header_height(scene, 640), true).join(" ")
        );
        self.out.push_str("// Texture files are named relative to the scene file: add +L<its folder>.\n");
        self.out.push('\n');
        self.global_settings(scene)?;
        self.camera(scene)?;
        let bg = self.vec("background", scene.background)?;
        let _ = writeln!(self.out, "background {{ rgb {bg} }}\n");
        for light in &scene.lights {
            self.light(scene, light)?;
        }
        if !scene.lights.is_empty() {
            self.out.push('\n');
        }
        for object in &scene.objects {
            self.object_tree(object)?;
        }
        self.effect_warnings(scene);
        Ok(())
    }

    fn global_settings(&mut self, scene: &Scene) -> Result<(), PovError> {
        let effects = &scene.effects;
        let depth = effects.samples.max_depth.unwrap_or(self.options.default_max_depth);
        // POV-Ray counts the primary ray as trace level 1, the format's
        // depth counts secondary rays: depth d means d + 1 levels.
        let levels = depth.saturating_add(1).clamp(1, 256);
        let ambient = self.vec("ambient", scene.ambient)?;
        let bailout = self.num("adaptive threshold", effects.adaptive_threshold.max(0.0))?;
        self.out.push_str("global_settings {\n");
        self.out.push_str("  assumed_gamma 1.0\n");
        let _ = writeln!(self.out, "  ambient_light rgb {ambient}");
        let _ = writeln!(self.out, "  max_trace_level {levels}");
        let _ = writeln!(self.out, "  adc_bailout {bailout}");
        self.out.push_str("}\n\n");
        Ok(())
    }

    fn camera(&mut self, scene: &Scene) -> Result<(), PovError> {
        let vp = &scene.viewport;
        let basis = vp.basis().ok_or(PovError::DegenerateViewport)?;
        let eye = vp.eye_world().ok_or(PovError::DegenerateViewport)?;
        let direction = vp.origin - eye;
        let right = basis.u * vp.width;
        let up = basis.v * vp.height;
        self.out.push_str("camera {\n  perspective\n");
        let _ = writeln!(self.out, "  location {}", self.vec("eye", eye)?);
        let _ = writeln!(self.out, "  direction {}", self.vec("camera direction", direction)?);
        let _ = writeln!(self.out, "  right {}", self.vec("camera right", right)?);
        let _ = writeln!(self.out, "  up {}", self.vec("camera up", up)?);
        let effects = &scene.effects;
        if effects.depth_of_field && effects.aperture > 0.0 && effects.focal_length > 0.0 {
            // POV-Ray's focal surface is the plane through `focal_point`
            // spanned by right and up (tracepixel.cpp scales the unnormalised
            // pixel direction by one factor), i.e. parallel to the view plane
            // as the format requires, even for an oblique eye. The central
            // ray meets the focus plane (focus_distance beyond the view
            // plane, away from the eye) at this multiple of `direction`:
            let s = 1.0 + effects.focus_distance / vp.eye_vcs.z.abs();
            let focal_point = eye + direction * s;
            // POV-Ray samples the lens on a disc of radius aperture/4
            // (radius aperture/2 times grid points within radius 0.5).
            let diameter = effects.focal_length / effects.aperture;
            let samples = effects.samples.lens.unwrap_or(self.options.default_lens_samples).max(2);
            let _ = writeln!(self.out, "  aperture {}", self.num("aperture", 2.0 * diameter)?);
            let _ = writeln!(self.out, "  focal_point {}", self.vec("focal point", focal_point)?);
            let _ = writeln!(self.out, "  blur_samples {samples}");
            // Variance 0 disables POV-Ray's early exit, so every pixel gets
            // all samples and noise is comparable with the built-in tracer.
            self.out.push_str("  confidence 0.999\n  variance 0\n");
            if vp.eye_vcs.x != 0.0 || vp.eye_vcs.y != 0.0 {
                self.warnings.push(
                    "pov::oblique-lens",
                    "depth of field with an off-centre eye: POV-Ray's lens disc is perpendicular to the central ray, not parallel to the view plane",
                );
            }
        }
        self.out.push_str("}\n\n");
        Ok(())
    }

    fn light(&mut self, scene: &Scene, light: &Light) -> Result<(), PovError> {
        let position = self.vec("light position", light.position)?;
        let color = self.vec("light intensity", light.intensity)?;
        let effects = &scene.effects;
        let radius = light.radius.unwrap_or_else(|| {
            self.options.default_light_radius_fraction * (light.position - scene.viewport.origin).length()
        });
        // A light of radius 0 is a point even with soft shadows on (and an
        // area light with zero axes would not parse).
        if effects.soft_shadows && radius > 0.0 {
            let samples = effects.samples.shadow.unwrap_or(self.options.default_shadow_samples).max(1);
            // POV-Ray's grid is n x n; `circular` bends it into a disc and
            // `orient` turns the disc to face each lit point, which makes it
            // the silhouette of a spherical light of that radius.
            let n = ((samples as f64).sqrt().ceil() as u32).max(2);
            let d = self.num("light radius", 2.0 * radius)?;
            let jitter = if effects.soft_shadows_jitter { " jitter" } else { "" };
            let _ = writeln!(
                self.out,
                "light_source {{ {position} color rgb {color}\n  area_light <{d}, 0, 0>, <0, 0, {d}>, {n}, {n} circular orient{jitter}\n}}"
            );
        } else {
            let _ = writeln!(self.out, "light_source {{ {position} color rgb {color} }}");
        }
        Ok(())
    }

    fn effect_warnings(&mut self, scene: &Scene) {
        let effects = &scene.effects;
        if effects.blurred_reflection {
            self.warnings.push(
                "pov::blurred-reflection",
                "blurred reflections have no POV-Ray 3.7 equivalent; exported as sharp reflections",
            );
        }
        if effects.blurred_refraction {
            self.warnings.push(
                "pov::blurred-refraction",
                "blurred refractions have no POV-Ray 3.7 equivalent; exported as sharp refractions",
            );
        }
        if effects.antialias {
            self.warnings.push(
                "pov::antialias",
                "anti-aliasing is a POV-Ray command-line setting (+A +R); see the options in the file's header",
            );
        }
    }

    fn object_tree(&mut self, root: &Object) -> Result<(), PovError> {
        let mut stack = vec![Step::Open(root, 0)];
        while let Some(step) = stack.pop() {
            match step {
                Step::Open(object, depth) => {
                    if let Shape::Csg(csg) = &object.shape {
                        let keyword = match csg.op {
                            // `merge` rather than `union`: the union of two
                            // solids has no surfaces inside it, which shows
                            // through transparent operands.
                            CsgOp::Union => "merge",
                            CsgOp::Intersection => "intersection",
                            CsgOp::Difference => "difference",
                        };
                        self.comment(object, depth);
                        self.line(depth, &format!("{keyword} {{"));
                        stack.push(Step::Close(object, depth));
                        stack.push(Step::Open(&csg.right, depth + 1));
                        stack.push(Step::Open(&csg.left, depth + 1));
                    } else {
                        self.primitive(object, depth)?;
                    }
                }
                Step::Close(object, depth) => {
                    if let Some(m) = object.transform {
                        let text = self.matrix(&m)?;
                        self.line(depth + 1, &text);
                    }
                    self.line(depth, "}");
                }
            }
        }
        Ok(())
    }

    fn comment(&mut self, object: &Object, depth: usize) {
        if let Some(name) = &object.attributes.name {
            let clean: String = name.chars().filter(|c| !c.is_control()).collect();
            self.line(depth, &format!("// {clean}"));
        }
    }

    fn primitive(&mut self, object: &Object, depth: usize) -> Result<(), PovError> {
        self.comment(object, depth);
        let inner = depth + 1;
        match &object.shape {
            Shape::Sphere { center, radius } => {
                let text = format!(
                    "sphere {{ {}, {}",
                    self.vec("sphere centre", *center)?,
                    self.num("radius", *radius)?
                );
                self.line(depth, &text);
            }
            Shape::Cuboid { min, size } => {
                let text = format!(
                    "box {{ {}, {}",
                    self.vec("cuboid corner", *min)?,
                    self.vec("cuboid corner", *min + *size)?
                );
                self.line(depth, &text);
            }
            Shape::RectXz { x_min, x_max, z_min, z_max, y } => {
                // A polygon is exactly the two-sided, zero-thickness
                // rectangle; a thin box would add edges that catch light.
                let corners = [
                    DVec3::new(*x_min, *y, *z_min),
                    DVec3::new(*x_max, *y, *z_min),
                    DVec3::new(*x_max, *y, *z_max),
                    DVec3::new(*x_min, *y, *z_max),
                    DVec3::new(*x_min, *y, *z_min),
                ];
                let mut text = String::from("polygon { 5");
                for c in corners {
                    text.push_str(", ");
                    text.push_str(&self.vec("rectangle", c)?);
                }
                self.line(depth, &text);
            }
            Shape::Triangle { vertices } => {
                let text = format!(
                    "triangle {{ {}, {}, {}",
                    self.vec("triangle vertex", vertices[0])?,
                    self.vec("triangle vertex", vertices[1])?,
                    self.vec("triangle vertex", vertices[2])?
                );
                self.line(depth, &text);
            }
            Shape::Plane { point, normal } => {
                // POV-Ray's plane is n·p = d with n normalised; its inside,
                // like the format's interior, is opposite the normal.
                let n = normal.try_normalize().unwrap_or(DVec3::Y);
                let d = n.dot(*point);
                let text =
                    format!("plane {{ {}, {}", self.vec("plane normal", n)?, self.num("plane distance", d)?);
                self.line(depth, &text);
            }
            Shape::Quadric { coefficients: c } => {
                // Same order as the format: <A,B,C> squares, <D,E,F> the
                // xy, xz, yz terms, <G,H,I> linear, J constant.
                let text = format!(
                    "quadric {{ {}, {}, {}, {}",
                    self.vec("quadric", DVec3::new(c[0], c[1], c[2]))?,
                    self.vec("quadric", DVec3::new(c[3], c[4], c[5]))?,
                    self.vec("quadric", DVec3::new(c[6], c[7], c[8]))?,
                    self.num("quadric", c[9])?
                );
                self.line(depth, &text);
            }
            Shape::Polyhedron(mesh) => {
                if mesh.faces.is_empty() || mesh.vertices.is_empty() {
                    self.warnings.push(
                        "pov::empty-mesh",
                        "a polyhedron without faces was left out (POV-Ray rejects an empty mesh2)",
                    );
                    // Keep CSG operand positions valid with an object that
                    // has no surface and no inside.
                    self.line(
                        depth,
                        "sphere { <0, 0, 0>, 1 scale 0.000001 no_image no_shadow no_reflection }",
                    );
                    return Ok(());
                }
                self.line(depth, "mesh2 {");
                self.list_block(inner, "vertex_vectors", mesh.vertices.len(), |w, row, i| {
                    row.push_str(&w.vec("polyhedron vertex", mesh.vertices[i])?);
                    Ok(())
                })?;
                let textured = object.material.texture_mapped;
                if textured {
                    // Each face maps barycentrically: its corners are uv
                    // (0,0), (1,0), (0,1).
                    self.line(inner, "uv_vectors { 3, <0, 0>, <1, 0>, <0, 1> }");
                }
                self.list_block(inner, "face_indices", mesh.faces.len(), |_, row, i| {
                    let f = mesh.faces[i];
                    let _ = write!(row, "<{}, {}, {}>", f[0], f[1], f[2]);
                    Ok(())
                })?;
                if textured {
                    self.list_block(inner, "uv_indices", mesh.faces.len(), |_, row, _| {
                        row.push_str("<0, 1, 2>");
                        Ok(())
                    })?;
                }
                let iv = DVec3::from_array(INSIDE_VECTOR);
                let text = format!("inside_vector {}", self.vec("inside vector", iv)?);
                self.line(inner, &text);
            }
            Shape::Csg(_) => unreachable!("CSG nodes are opened by object_tree"),
        }
        self.material(object, inner)?;
        if let Some(m) = object.transform {
            let text = self.matrix(&m)?;
            self.line(inner, &text);
        }
        self.line(depth, "}");
        Ok(())
    }

    fn matrix(&self, m: &DMat4) -> Result<String, PovError> {
        // Row-vector form: POV-Ray's rows are the format's columns.
        let mut text = String::from("matrix <");
        for (i, col) in [m.x_axis, m.y_axis, m.z_axis, m.w_axis].iter().enumerate() {
            for (j, value) in [col.x, col.y, col.z].iter().enumerate() {
                if i + j > 0 {
                    text.push_str(", ");
                }
                text.push_str(&self.num("matrix", *value)?);
            }
        }
        text.push('>');
        Ok(text)
    }

    /// The colour: plain, or the format's texture (docs/format.md 5.1) as a
    /// POV-Ray function pattern of the object's natural (u, v), written in
    /// object coordinates so it moves with the object's matrix.
    fn pigment(&mut self, object: &Object, transmit: f64, depth: usize) -> Result<String, PovError> {
        let m = &object.material;
        let c = m.color;
        let t = self.num("kt", transmit)?;
        let rgbt = |w: &Self, k: f64| -> Result<String, PovError> {
            Ok(format!(
                "rgbt <{}, {}, {}, {t}>",
                w.num("colour", c.x * k)?,
                w.num("colour", c.y * k)?,
                w.num("colour", c.z * k)?
            ))
        };
        if !m.texture_mapped {
            return Ok(format!("pigment {{ {} }}", rgbt(self, 1.0)?));
        }
        let Some((u, v)) = self.uv(object)? else {
            return Ok(format!("pigment {{ {} }}", rgbt(self, 1.0)?));
        };
        // A polyhedron carries per-face uv_vectors; its pattern space is (u, v, 0).
        let uv_mapping = if matches!(object.shape, Shape::Polyhedron(_)) { "uv_mapping " } else { "" };
        match &object.attributes.texture {
            None => {
                // Checker of 8 x 8 squares per repeat: even squares C, odd
                // 0.25 C. POV-Ray's mod keeps the sign, hence the abs.
                Ok(format!(
                    "pigment {{ {uv_mapping}function {{ abs(mod(floor(8*({u})) + floor(8*({v})), 2)) }} color_map {{ [0.5 {}] [0.5 {}] }} }}",
                    rgbt(self, 1.0)?,
                    rgbt(self, 0.25)?
                ))
            }
            Some(file) => {
                let kind = match file.rsplit('.').next().map(|e| e.to_ascii_lowercase()).as_deref() {
                    Some("jpg") | Some("jpeg") => "jpeg",
                    _ => "png",
                };
                let escaped = file.replace('\\', "\\\\");
                self.image_count += 1;
                let name = format!("ST_image_{}", self.image_count);
                // Linear texels (gamma 1.0) and bilinear interpolation, as
                // the format says; a function pigment yields one channel at
                // a time, so the colour is the average of three maps at 3x.
                self.line(
                    depth,
                    &format!(
                        "#declare {name} = function {{ pigment {{ image_map {{ {kind} \"{escaped}\" gamma 1.0 interpolate 2 }} }} }}"
                    ),
                );
                let channel = |ch: &str, rgb: &str| {
                    format!(
                        "[1 {uv_mapping}function {{ {name}({u}, {v}, 0).{ch} }} color_map {{ [0 rgbt <0, 0, 0, {t}>] [1 rgbt <{rgb}, {t}>] }}]"
                    )
                };
                Ok(format!(
                    "pigment {{ average pigment_map {{ {} {} {} }} }}",
                    channel("red", "3, 0, 0"),
                    channel("green", "0, 3, 0"),
                    channel("blue", "0, 0, 3")
                ))
            }
        }
    }

    /// The natural (u, v) of docs/format.md 5.1 as POV-Ray function
    /// expressions of the object-space point (x, y, z).
    fn uv(&mut self, object: &Object) -> Result<Option<(String, String)>, PovError> {
        let n = |w: &Self, x: f64| w.num("texture mapping", x);
        let scale = object.attributes.texture_scale.unwrap_or(1.0);
        Ok(Some(match &object.shape {
            Shape::Sphere { center, radius } => {
                let (cx, cy, cz, r) =
                    (n(self, center.x)?, n(self, center.y)?, n(self, center.z)?, n(self, *radius)?);
                (
                    format!("0.5 + atan2((x-({cx}))/{r}, (z-({cz}))/{r})/(2*pi)"),
                    format!("0.5 + asin(min(1, max(-1, (y-({cy}))/{r})))/pi"),
                )
            }
            Shape::RectXz { x_min, x_max, z_min, z_max, .. } => (
                format!("(x-({}))/{}", n(self, *x_min)?, n(self, x_max - x_min)?),
                format!("(z-({}))/{}", n(self, *z_min)?, n(self, z_max - z_min)?),
            ),
            Shape::Cuboid { min, size } => {
                let max = *min + *size;
                let (x0, y0, z0) = (n(self, min.x)?, n(self, min.y)?, n(self, min.z)?);
                let (x1, y1, z1) = (n(self, max.x)?, n(self, max.y)?, n(self, max.z)?);
                let (dx, dy, dz) = (n(self, size.x)?, n(self, size.y)?, n(self, size.z)?);
                // The face a point lies on is the one it is nearest to.
                let ex = format!("min(abs(x-({x0})), abs(x-({x1})))");
                let ey = format!("min(abs(y-({y0})), abs(y-({y1})))");
                let ez = format!("min(abs(z-({z0})), abs(z-({z1})))");
                let pick = |fx: String, fy: String, fz: String| {
                    format!("select({ex} - min({ey}, {ez}), {fx}, select({ey} - {ez}, {fy}, {fz}))")
                };
                (
                    pick(format!("(z-({z0}))/{dz}"), format!("(x-({x0}))/{dx}"), format!("(x-({x0}))/{dx}")),
                    pick(format!("(y-({y0}))/{dy}"), format!("(z-({z0}))/{dz}"), format!("(y-({y0}))/{dy}")),
                )
            }
            Shape::Triangle { vertices: [a, b, c] } => {
                // Barycentric (u, v) with p = (1-u-v) a + u b + v c are
                // linear in p: u = alpha.(p - a), v = beta.(p - a).
                let (e1, e2) = (*b - *a, *c - *a);
                let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
                let denom = d00 * d11 - d01 * d01;
                if denom.abs() < 1e-300 {
                    return Ok(None);
                }
                let alpha = (e1 * d11 - e2 * d01) / denom;
                let beta = (e2 * d00 - e1 * d01) / denom;
                let lin = |w: &Self, g: DVec3| -> Result<String, PovError> {
                    Ok(format!(
                        "({})*x + ({})*y + ({})*z + ({})",
                        n(w, g.x)?,
                        n(w, g.y)?,
                        n(w, g.z)?,
                        n(w, -g.dot(*a))?
                    ))
                };
                (lin(self, alpha)?, lin(self, beta)?)
            }
            Shape::Plane { normal, .. } => {
                let s = n(self, scale)?;
                let a = normal.abs();
                if a.y >= a.x && a.y >= a.z {
                    (format!("x/{s}"), format!("z/{s}"))
                } else if a.x >= a.z {
                    (format!("z/{s}"), format!("y/{s}"))
                } else {
                    (format!("x/{s}"), format!("y/{s}"))
                }
            }
            Shape::Quadric { .. } => {
                let s = n(self, scale)?;
                (format!("x/{s}"), format!("z/{s}"))
            }
            Shape::Polyhedron(_) => ("x".to_string(), "y".to_string()),
            Shape::Csg(_) => return Ok(None),
        }))
    }

    /// The format's bump function h(p) = A sin(2 pi x/s) sin(2 pi y/s)
    /// sin(2 pi z/s) as a POV-Ray function normal. POV-Ray adds
    /// -(2/15) bump_size grad(f) to the normal (four samples of a tetrahedral
    /// stencil, normal.cpp), so bump_size 7.5 adds -grad(h), as the format
    /// does; unlike the format, POV-Ray keeps the gradient's normal
    /// component, which only matters where the bumps are steep.
    fn bump(&mut self, object: &Object) -> Result<String, PovError> {
        let a = object.attributes.bump_amplitude.unwrap_or(0.05);
        let s = object.attributes.bump_scale.unwrap_or(0.5);
        if a > 0.5 {
            self.warnings
                .push("pov::bump", "bump amplitudes above 0.5 are clipped by POV-Ray's pattern range [0, 1]");
        }
        self.warnings.push(
            "pov::bump-approx",
            "bump maps are approximated: POV-Ray estimates the gradient numerically and keeps its normal component",
        );
        let (a, s, accuracy) =
            (self.num("bump amplitude", a)?, self.num("bump scale", s)?, self.num("bump scale", s / 1000.0)?);
        Ok(format!(
            " normal {{ function {{ 0.5 + {a}*sin(2*pi*x/{s})*sin(2*pi*y/{s})*sin(2*pi*z/{s}) }} bump_size 7.5 accuracy {accuracy} }}"
        ))
    }

    fn material(&mut self, object: &Object, depth: usize) -> Result<(), PovError> {
        let m: &Material = &object.material;
        let transmit = if m.transparent { m.kt.clamp(0.0, MAX_TRANSMIT) } else { 0.0 };
        if m.transparent && m.kt > MAX_TRANSMIT {
            self.warnings.push(
                "pov::transmit",
                format!("kt above {MAX_TRANSMIT} is written as transmit {MAX_TRANSMIT} (POV-Ray hides ambient and diffuse at transmit 1)"),
            );
        }
        // POV-Ray multiplies ambient and diffuse (not phong, not reflection)
        // by 1 - transmit; dividing here restores the format's ka and kd.
        let compensate = 1.0 / (1.0 - transmit);
        let pigment = self.pigment(object, transmit, depth)?;
        let normal = if m.bump_mapped { self.bump(object)? } else { String::new() };
        let mut finish = format!(
            "finish {{ ambient {} diffuse {} phong {} phong_size {} specular 0",
            self.num("ka", m.ka * compensate)?,
            self.num("kd", m.kd * compensate)?,
            self.num("ks", m.ks)?,
            self.num("specular exponent", m.specular_exponent)?
        );
        if m.reflective {
            let _ = write!(finish, " reflection {{ {} }}", self.num("ks", m.ks)?);
        }
        finish.push_str(" }");
        self.line(depth, &format!("texture {{ {pigment}{normal} {finish} }}"));
        if m.transparent {
            // A rectangle or triangle has no inside to refract into: a ray
            // crosses it unbent (the built-in tracer does the same).
            let ior = if object.shape.has_interior() { m.refractive_index } else { 1.0 };
            let text = format!("interior {{ ior {} }}", self.num("refractive index", ior)?);
            self.line(depth, &text);
        }
        Ok(())
    }
}

/// The image height matching the window's aspect at `width` pixels.
fn header_height(scene: &Scene, width: u32) -> u32 {
    let aspect = scene.viewport.height / scene.viewport.width;
    if aspect.is_finite() && aspect > 0.0 { ((width as f64 * aspect).round() as u32).max(1) } else { width }
}

/// A number as POV-Ray reads it: the shortest text that reads back to the
/// same `f64`, exponent form outside [1e-6, 1e15) so that huge or tiny
/// values stay short, `-0` written as `0`.
fn number(what: &'static str, x: f64) -> Result<String, PovError> {
    if !x.is_finite() {
        return Err(PovError::NonFinite { what, value: x });
    }
    if x == 0.0 {
        return Ok("0".to_string());
    }
    let a = x.abs();
    Ok(if (1e-6..1e15).contains(&a) { format!("{x}") } else { format!("{x:e}") })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_and_never_print_nan() {
        for x in [0.1, -2.5, 1e-9, 3e20, 123456.0, -0.0] {
            let text = number("x", x).unwrap();
            assert_eq!(text.parse::<f64>().unwrap(), if x == 0.0 { 0.0 } else { x }, "{text}");
            assert!(!text.contains("NaN") && !text.contains("inf"));
        }
        assert!(number("x", f64::NAN).is_err());
        assert!(number("x", f64::INFINITY).is_err());
    }
}
