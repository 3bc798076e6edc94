//! Checks that look at more than one value: a flag that disagrees with its
//! coefficient, an effect that cannot show, a light buried in an object.
//! Single-value checks (ranges, flags, counts) happen while parsing, where
//! the value's span is at hand; [`check_source`] runs both.
//!
//! Every rule is a function from the scene (and its spans) to diagnostics,
//! listed in [`RULES`] with its code and a one-line reason, which
//! `docs/format.md` repeats in its table of diagnostics.

use crate::diag::{Diagnostic, Diagnostics};
use crate::scene::spans::{AttributeOwner, field};
use crate::scene::{Object, Scene, SceneSpans, Shape};
use crate::span::Span;
use crate::syntax::{Parsed, parse_str};
use std::path::Path;

/// A lint rule: the code it reports under and what it looks at.
pub struct Rule {
    pub code: &'static str,
    pub why: &'static str,
    pub check: fn(&Scene, &SceneSpans, &mut Diagnostics),
}

/// Every cross-field rule, in the order they run.
pub const RULES: &[Rule] = &[
    Rule {
        code: "scene::transparent_kt",
        why: "IsTransparent and kt must agree, or the transparency the author meant is lost",
        check: transparent_kt,
    },
    Rule {
        code: "scene::reflective_ks",
        why: "a reflective object with ks 0 reflects nothing",
        check: reflective_ks,
    },
    Rule {
        code: "scene::effect_without_use",
        why: "an effect switched on that no object or light can show costs time for nothing",
        check: effects_without_use,
    },
    Rule {
        code: "scene::dof_lens_large",
        why: "a lens wider than the window usually means the f-number was given as a diameter",
        check: dof_lens_large,
    },
    Rule {
        code: "scene::texture",
        why: "texture and bump attributes do nothing unless their flags are on",
        check: texture_flags,
    },
    Rule {
        code: "scene::unlit",
        why: "with no lights and no ambient light every object is black",
        check: unlit,
    },
    Rule {
        code: "scene::light_inside",
        why: "a light inside an opaque solid lights nothing outside it",
        check: light_inside,
    },
];

/// Parses and lints a scene text: every diagnostic, sorted by position.
pub fn check_source(source: &str) -> Parsed {
    check_source_in(source, None)
}

/// [`check_source`] for a scene file in `base_dir`: also checks that the
/// files the scene refers to (textures) exist there.
pub fn check_source_in(source: &str, base_dir: Option<&Path>) -> Parsed {
    let mut parsed = parse_str(source);
    if let Some(scene) = &parsed.scene {
        let mut found = lint(scene, &parsed.spans);
        if let Some(dir) = base_dir {
            found.extend(check_references(scene, &parsed.spans, dir));
        }
        parsed.diagnostics.extend(found);
    }
    parsed.diagnostics.sort_by_position();
    parsed
}

/// Texture files a scene uses, resolved against the scene's folder: a
/// missing file is an error (the render would fail after parsing), a path
/// that leaves the folder a warning (the renderer refuses it unless
/// `--allow-outside-paths` is given).
pub fn check_references(scene: &Scene, spans: &SceneSpans, base_dir: &Path) -> Diagnostics {
    let mut out = Diagnostics::default();
    for (index, (object, _)) in objects(scene, spans).into_iter().enumerate() {
        let Some(texture) = &object.attributes.texture else { continue };
        if !object.material.texture_mapped {
            continue;
        }
        let span = spans
            .attributes
            .iter()
            .rev()
            .find(|a| a.owner == AttributeOwner::Object(index) && a.key == "texture")
            .map_or(Span::UNDEFINED, |a| a.span);
        let relative = Path::new(texture);
        if leaves_folder(relative) {
            out.push(
                Diagnostic::warning(
                    "scene::texture_outside",
                    format!("the texture `{texture}` is outside the scene's folder"),
                )
                .with_label(span, "texture")
                .with_help(
                    "render refuses it unless --allow-outside-paths is given; copy it next to the scene",
                ),
            );
        }
        let path = base_dir.join(relative);
        if !path.is_file() {
            out.push(
                Diagnostic::error(
                    "scene::texture_missing",
                    format!("the texture file `{texture}` does not exist (relative to the scene's folder)"),
                )
                .with_label(span, "texture")
                .with_help("texture paths are relative to the scene file's folder"),
            );
        }
    }
    out
}

/// Whether a relative reference can leave the folder it is resolved in.
pub fn leaves_folder(path: &Path) -> bool {
    use std::path::Component;
    let mut depth: i64 = 0;
    for component in path.components() {
        match component {
            Component::Prefix(_) | Component::RootDir => return true,
            Component::ParentDir => depth -= 1,
            Component::Normal(_) => depth += 1,
            Component::CurDir => {}
        }
        if depth < 0 {
            return true;
        }
    }
    false
}

/// Runs every rule of [`RULES`] on a parsed scene.
pub fn lint(scene: &Scene, spans: &SceneSpans) -> Diagnostics {
    let mut diagnostics = Diagnostics::default();
    for rule in RULES {
        (rule.check)(scene, spans, &mut diagnostics);
    }
    diagnostics
}

/// Each object (CSG operands included) with its spans.
fn objects<'a>(scene: &'a Scene, spans: &'a SceneSpans) -> Vec<(&'a Object, &'a crate::scene::ObjectSpans)> {
    objects_with_depth(scene, spans).into_iter().map(|(o, s, _)| (o, s)).collect()
}

/// Like [`objects`], with each object's CSG nesting depth (0 = top level).
fn objects_with_depth<'a>(
    scene: &'a Scene,
    spans: &'a SceneSpans,
) -> Vec<(&'a Object, &'a crate::scene::ObjectSpans, usize)> {
    let mut list = Vec::new();
    let mut index = 0;
    scene.walk_objects(|object, depth| {
        if let Some(s) = spans.objects.get(index) {
            list.push((object, s, depth));
        }
        index += 1;
    });
    list
}

/// Whether the object is a CSG node (whose own material is not used).
fn is_csg(object: &Object) -> bool {
    matches!(object.shape, Shape::Csg(_))
}

fn transparent_kt(scene: &Scene, spans: &SceneSpans, out: &mut Diagnostics) {
    for (object, s) in objects(scene, spans) {
        let m = &object.material;
        if is_csg(object) {
            continue;
        }
        if m.transparent && m.kt == 0.0 {
            out.push(
                Diagnostic::warning(
                    "scene::transparent_kt",
                    "IsTransparent is 1 but kt is 0: nothing is transmitted",
                )
                .with_label(s.fields[field::KT], "kt")
                .with_label(s.fields[field::TRANSPARENT], "IsTransparent")
                .with_help("give kt the share of light transmitted, or set IsTransparent to 0"),
            );
        } else if !m.transparent && m.kt > 0.0 {
            out.push(
                Diagnostic::warning(
                    "scene::transparent_kt",
                    format!("kt is {} but IsTransparent is 0: kt is ignored", m.kt),
                )
                .with_label(s.fields[field::KT], "kt")
                .with_label(s.fields[field::TRANSPARENT], "IsTransparent")
                .with_help("set IsTransparent to 1 for a transparent object, or kt to 0"),
            );
        }
    }
}

fn reflective_ks(scene: &Scene, spans: &SceneSpans, out: &mut Diagnostics) {
    for (object, s) in objects(scene, spans) {
        if !is_csg(object) && object.material.reflective && object.material.ks == 0.0 {
            out.push(
                Diagnostic::warning(
                    "scene::reflective_ks",
                    "IsReflective is 1 but ks is 0: nothing is reflected",
                )
                .with_label(s.fields[field::KS], "ks")
                .with_label(s.fields[field::REFLECTIVE], "IsReflective")
                .with_help("the reflected ray is weighted by ks; give it a value above 0"),
            );
        }
    }
}

fn effects_without_use(scene: &Scene, spans: &SceneSpans, out: &mut Diagnostics) {
    let effects = &scene.effects;
    let field_span = |i: usize| spans.effects_fields.get(i).copied().unwrap_or(spans.effects);
    let leaves: Vec<&Object> =
        objects(scene, spans).into_iter().map(|(o, _)| o).filter(|o| !is_csg(o)).collect();
    let any_reflective = leaves.iter().any(|o| o.material.reflective && o.material.ks > 0.0);
    let any_transparent = leaves.iter().any(|o| o.material.transparent && o.material.kt > 0.0);
    let mut warn = |on: bool, index: usize, message: &str, help: &str| {
        if on {
            out.push(
                Diagnostic::warning("scene::effect_without_use", message)
                    .with_label(field_span(index), "effect flag")
                    .with_help(help),
            );
        }
    };
    warn(
        effects.blurred_reflection && !any_reflective,
        12,
        "blurred reflections are on, but no object is reflective",
        "blurred reflection applies to objects with IsReflective 1 and ks > 0",
    );
    warn(
        effects.blurred_refraction && !any_transparent,
        14,
        "blurred refractions are on, but no object is transparent",
        "blurred refraction applies to objects with IsTransparent 1 and kt > 0",
    );
    warn(
        effects.soft_shadows && scene.lights.is_empty(),
        10,
        "soft shadows are on, but the scene has no lights",
        "soft shadows come from point lights given a radius",
    );
    warn(
        effects.octree && (leaves.len() as u64) <= u64::from(effects.octree_max_per_leaf),
        8,
        "the octree is on, but all objects fit in one leaf",
        "an octree only pays off with more objects than a leaf holds",
    );
}

fn dof_lens_large(scene: &Scene, spans: &SceneSpans, out: &mut Diagnostics) {
    let e = &scene.effects;
    if !e.depth_of_field || e.aperture <= 0.0 || e.focal_length <= 0.0 {
        return;
    }
    let diameter = e.focal_length / e.aperture;
    let window = scene.viewport.width.max(scene.viewport.height);
    if diameter > window {
        let aperture = spans.effects_fields.get(5).copied().unwrap_or(spans.effects);
        out.push(
            Diagnostic::warning(
                "scene::dof_lens_large",
                format!("the lens diameter ({diameter}) is larger than the viewport ({window})"),
            )
            .with_label(aperture, "aperture (f-number)")
            .with_help("the lens diameter is focal length / aperture; the aperture is an f-number such as 2.8 or 8, not a diameter"),
        );
    }
}

fn texture_flags(scene: &Scene, spans: &SceneSpans, out: &mut Diagnostics) {
    for (object, s) in objects(scene, spans) {
        let a = &object.attributes;
        let m = &object.material;
        if !m.texture_mapped && (a.texture.is_some() || a.texture_scale.is_some()) {
            out.push(
                Diagnostic::warning(
                    "scene::texture",
                    "texture attributes are given but IsTextureMapped is 0",
                )
                .with_label(s.fields[field::TEXTURE_MAPPED], "IsTextureMapped")
                .with_help("set IsTextureMapped to 1 to use the texture"),
            );
        }
        if m.texture_mapped && a.texture.is_none() && !is_csg(object) {
            out.push(
                Diagnostic::advice(
                    "scene::texture",
                    "IsTextureMapped is 1 without a `texture=` file: the procedural checker is used",
                )
                .with_label(s.fields[field::TEXTURE_MAPPED], "IsTextureMapped")
                .with_help("add texture=\"file.png\" after the object's numbers for an image texture"),
            );
        }
        if !m.bump_mapped && (a.bump_amplitude.is_some() || a.bump_scale.is_some()) {
            out.push(
                Diagnostic::warning("scene::texture", "bump attributes are given but IsBumpMapped is 0")
                    .with_label(s.fields[field::BUMP_MAPPED], "IsBumpMapped")
                    .with_help("set IsBumpMapped to 1 to use the bump map"),
            );
        }
    }
}

fn unlit(scene: &Scene, spans: &SceneSpans, out: &mut Diagnostics) {
    if scene.lights.is_empty() && scene.ambient == glam::DVec3::ZERO && !scene.objects.is_empty() {
        out.push(
            Diagnostic::warning(
                "scene::unlit",
                "the scene has no lights and no ambient light: every object renders black",
            )
            .with_label(spans.light_count, "no lights")
            .with_label(spans.ambient, "ambient intensity 0")
            .with_help("add a light, or an ambient intensity above 0"),
        );
    }
}

fn light_inside(scene: &Scene, spans: &SceneSpans, out: &mut Diagnostics) {
    for (light_index, light) in scene.lights.iter().enumerate() {
        for (object, s, depth) in objects_with_depth(scene, spans) {
            // Only top-level opaque solids, whose inside is plain to see (a
            // CSG operand may have been cut away).
            if depth > 0 || object.transform.is_some() || object.material.transparent {
                continue;
            }
            let inside = match &object.shape {
                Shape::Sphere { center, radius } => (light.position - *center).length() < *radius,
                Shape::Cuboid { min, size } => {
                    let max = *min + *size;
                    light.position.cmpgt(*min).all() && light.position.cmplt(max).all()
                }
                _ => false,
            };
            if inside {
                let light_span = spans.lights.get(light_index).map_or(Span::UNDEFINED, |l| l.position);
                out.push(
                    Diagnostic::warning(
                        "scene::light_inside",
                        format!("light {} is inside an opaque {}", light_index + 1, object.shape.type_name()),
                    )
                    .with_label(light_span, "light position")
                    .with_label(s.type_code, "this object")
                    .with_help("the light can only reach the inside of that object"),
                );
            }
        }
    }
}
