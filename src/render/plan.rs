//! The render plan: which effects run for a scene, which are skipped, and
//! why. Derived once, before tracing, from the scene and the settings; the
//! skips are applied to the settings the tracer uses (and decided per
//! surface in `integrator.rs` and `world.rs`).
//!
//! `RenderSettings::no_skip` (`render --no-skip`, hidden) turns every skip
//! off: the work is done and weighted by the zero that made it skippable,
//! drawing from a copy of the sample's random stream so the samples that
//! count are unchanged. `tests/skips.rs` compares the two images for every
//! skip; `cargo bench --bench skips` times them (`docs/performance.md`).
//!
//! Exact skips (bit-identical to `--no-skip`):
//! - no reflection rays from surfaces with IsReflective 0 or ks 0, no
//!   refraction rays through IsTransparent 0 or kt 0 (`--no-skip` traces them
//!   where adaptive depth control allows: at a threshold above 0 it cuts a
//!   weight of 0 anyway, which is the format's rule, not a skip);
//! - one hard shadow ray for a light of radius 0 (soft shadows are off when
//!   no light has a radius; `--no-skip` samples the point as many times as a light of radius);
//! - texture and bump evaluation only on objects that have them
//!   (`--no-skip`: the object colour at the computed (u, v), a bump of
//!   amplitude 0);
//! - the scene's octree over no more bounded objects than one leaf holds is
//!   a plain list (`--no-skip` builds the one-leaf octree);
//! - blurred reflection or refraction off when no object uses it.
//!
//! Structural: no shadow rays without lights (there is nothing to cast;
//! `--no-skip` does the same work).
//!
//! Approximations, with their bounds (`tests/skips.rs` checks them):
//! - depth of field when the largest circle of confusion over the scene's
//!   depth range is under a tenth of a pixel: every lens ray meets the scene
//!   within half of it (0.05 px) of the pinhole ray's point, so a pixel
//!   differs from the lens-sampled one by at most the skipped image's
//!   contrast over its 3 x 3 neighbourhood (plus 1/255). The range is the
//!   bounded objects' boxes, to infinity when something is unbounded or
//!   when a mirror or refracting surface may show what lies beyond them;
//!   not covered: concave mirrors and lenses that form real images nearer
//!   than the nearest object;
//! - blurred reflection or refraction when every such object's lobe is
//!   narrower than a pixel's angular footprint (the half-width of the
//!   `cos^g` lobe, where it falls to half, is under the angle one pixel
//!   subtends at the eye). The N regular points of the pattern reach `sqrt(log2(2N))`
//!   half-widths off the axis (2.24 for the default 16: the lowest
//!   point's `u = 1/(2N)`; a jittered pattern passes 3 with probability
//!   N 2^-9 per fan), and off a flat or convex mirror a
//!   turn of the direction by one footprint moves what is seen by at most one
//!   pixel (through a flat refracting face, by at most the refractive index
//!   in pixels): a pixel differs from the sampled one by at most the skipped
//!   image's contrast over the pixels within `ceil(sqrt(log2(2N)))` (times
//!   the index for refraction) of it, plus 1/255.

use super::accel::light_buffer::Unbuilt;
use super::{RenderSettings, world::World};
use crate::scene::Scene;
use std::fmt;

/// One line of the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanItem {
    pub what: &'static str,
    pub runs: bool,
    pub why: String,
}

/// The plan of one render.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderPlan {
    pub items: Vec<PlanItem>,
}

impl fmt::Display for RenderPlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for item in &self.items {
            writeln!(f, "  {:<22} {:<4} {}", item.what, if item.runs { "on" } else { "off" }, item.why)?;
        }
        Ok(())
    }
}

/// The angle (radians) where the Phong lobe `cos^g` falls to half.
pub fn lobe_half_width(g: f64) -> f64 {
    if g <= 0.0 { std::f64::consts::FRAC_PI_2 } else { 0.5f64.powf(1.0 / g).acos() }
}

/// Derives the plan and applies its skips to `settings` (none with
/// `settings.no_skip`: each item then says what it would have skipped).
pub fn plan(scene: &Scene, world: &World, settings: &mut RenderSettings) -> RenderPlan {
    let mut items = Vec::new();
    let mut item = |what: &'static str, runs: bool, why: String| items.push(PlanItem { what, runs, why });
    let no_skip = settings.no_skip;
    let materials = &world.materials;
    let primitives = materials.len();
    let lights = world.lights.len();
    // An item's reason, and what --no-skip does instead of `skipped`.
    let unskipped = |why: String, skipped: Option<(String, String)>| match skipped {
        Some((_, instead)) if no_skip => format!("{why}; --no-skip: {instead}"),
        Some((skipped, _)) if !skipped.is_empty() => format!("{why}; {skipped}"),
        _ => why,
    };

    item(
        "shadow rays",
        lights > 0,
        if lights > 0 { format!("{lights} light(s)") } else { "no lights (nothing to cast)".into() },
    );
    let reflective = materials.iter().filter(|m| m.reflective && m.ks > 0.0).count();
    let transparent = materials.iter().filter(|m| m.transparent && m.kt > 0.0).count();
    for (what, users, flag, k) in [
        ("reflection rays", reflective, "IsReflective", "ks"),
        ("refraction rays", transparent, "IsTransparent", "kt"),
    ] {
        let rest = primitives - users;
        item(
            what,
            users > 0 || (no_skip && rest > 0),
            unskipped(
                format!("{users} of {primitives} primitive(s) with {flag} 1 and {k} > 0"),
                (rest > 0).then(|| {
                    (
                        format!("skipped on the other {rest}"),
                        format!(
                            "also traced from the other {rest} (where depth control allows), weighted by 0"
                        ),
                    )
                }),
            ),
        );
    }
    let aa = settings.aa;
    item(
        "anti-aliasing",
        aa.samples > 1,
        if aa.samples > 1 {
            format!(
                "{n}x{n} {}, {}",
                if aa.jitter { "jittered" } else { "regular" },
                match aa.mode {
                    super::AaMode::Adaptive => format!("adaptive (threshold {})", aa.threshold),
                    super::AaMode::Full => "full".into(),
                },
                n = aa.samples
            )
        } else {
            "one sample per pixel".into()
        },
    );

    // Soft shadows: only lights with a radius.
    if let Some(soft) = settings.soft_shadows {
        let sized = world.lights.iter().filter(|l| l.radius > 0.0).count();
        let point = lights - sized;
        if sized == 0 && !no_skip {
            item("soft shadows", false, "skipped: no light has a radius > 0".into());
            settings.soft_shadows = None;
        } else {
            item(
                "soft shadows",
                lights > 0,
                unskipped(
                    format!("{} rays per light, {sized} of {lights} light(s) sized", soft.samples),
                    (point > 0).then(|| {
                        (
                            format!("hard shadows for the {point} of radius 0"),
                            format!("also sampled at the {point} of radius 0"),
                        )
                    }),
                ),
            );
        }
    } else {
        item("soft shadows", false, "off in the scene".into());
    }

    // Depth of field: the largest circle of confusion over the depth range.
    let pixel = scene.viewport.width / settings.width as f64;
    let e = scene.viewport.eye_vcs.z.abs();
    if let Some(dof) = settings.depth_of_field {
        let (near, mut far) = depth_range(world);
        // What a mirror or a refracting surface shows lies beyond it, at up
        // to any depth (a flat mirror's image of a far object): the range's
        // far end is then infinity.
        if reflective + transparent > 0 {
            far = f64::INFINITY;
        }
        let zf = e + dof.focus_distance;
        let coc = |z: f64| {
            if z.is_infinite() {
                dof.lens_diameter * e / zf
            } else {
                dof.lens_diameter * e * (zf - z).abs() / (zf * z)
            }
        };
        let largest = coc(near.max(1e-9)).max(coc(far)) / pixel;
        let approximation =
            format!("skipped (approximation): largest circle of confusion {largest:.3} px < 0.1 px");
        if largest < 0.1 && !no_skip {
            item("depth of field", false, approximation);
            settings.depth_of_field = None;
        } else {
            item(
                "depth of field",
                true,
                unskipped(
                    format!("{} lens samples, largest circle of confusion {largest:.3} px", dof.samples),
                    (largest < 0.1).then(|| (String::new(), format!("would be {approximation}"))),
                ),
            );
        }
    } else {
        item("depth of field", false, "off in the scene".into());
    }

    // Blurred reflection / refraction: lobes against a pixel's footprint.
    let footprint = (pixel / e).atan();
    for (what, on, users) in [
        ("blurred reflection", &mut settings.blurred_reflection, reflective),
        ("blurred refraction", &mut settings.blurred_refraction, transparent),
    ] {
        if on.is_none() {
            item(what, false, "off in the scene".into());
            continue;
        }
        let reflect = what == "blurred reflection";
        let widest = materials
            .iter()
            .filter(|m| if reflect { m.reflective && m.ks > 0.0 } else { m.transparent && m.kt > 0.0 })
            .map(|m| lobe_half_width(m.gloss))
            .fold(0.0, f64::max);
        let skipped = if users == 0 {
            Some("skipped: no object uses it".to_string())
        } else if widest < footprint {
            Some(format!(
                "skipped (approximation): widest lobe {widest:.4} rad < pixel footprint {footprint:.4} rad"
            ))
        } else {
            None
        };
        match skipped {
            Some(why) if !no_skip => {
                item(what, false, why);
                *on = None;
            }
            skipped => item(
                what,
                true,
                unskipped(
                    format!("{} samples at a path's first glossy bounce", settings.gloss_samples),
                    skipped.map(|why| (String::new(), format!("would be {why}"))),
                ),
            ),
        }
    }

    for (what, users) in [
        ("textures", materials.iter().filter(|m| m.texture.is_some()).count()),
        ("bump maps", materials.iter().filter(|m| m.bump.is_some()).count()),
    ] {
        let rest = primitives - users;
        item(
            what,
            users > 0 || (no_skip && rest > 0),
            unskipped(
                format!("{users} of {primitives} primitive(s)"),
                (rest > 0).then(|| {
                    (
                        format!("skipped on the other {rest}"),
                        format!("an identity one evaluated on the other {rest}"),
                    )
                }),
            ),
        );
    }
    let max_per_leaf = scene.effects.octree_max_per_leaf.max(1) as usize;
    let bounded = world.bounded.len();
    let (runs, why) = match &world.accel {
        super::world::SceneAccel::Octree(tree) => (
            true,
            unskipped(
                format!("{} nodes over {bounded} bounded object(s)", tree.len()),
                (bounded <= max_per_leaf).then(|| {
                    (String::new(), format!("built for no more than a leaf holds ({max_per_leaf})"))
                }),
            ),
        ),
        super::world::SceneAccel::Bvh if world.bvh.is_empty() && bounded == 1 => {
            (false, "no scene tree: its only bounded object is tested behind its box".to_string())
        }
        super::world::SceneAccel::Bvh => (false, format!("BVH over {bounded} bounded object(s)")),
        super::world::SceneAccel::List if scene.effects.octree && settings.accel == super::Accel::Scene => (
            false,
            format!(
                "skipped: {bounded} bounded object(s), no more than a leaf holds ({max_per_leaf}); a plain list"
            ),
        ),
        super::world::SceneAccel::List => (false, format!("plain list of {bounded} object(s)")),
    };
    item("octree", runs, why);
    let built = world.light_buffers.iter().filter(|b| b.is_built()).count();
    let unbuilt = world.light_buffers.iter().find_map(|b| b.unbuilt());
    let (runs, why) = match world.light_buffers.iter().find(|b| b.is_built()) {
        _ if world.lights.is_empty() => (false, "no lights".to_string()),
        None if settings.accel == super::Accel::None => (false, "off with a plain list".to_string()),
        None if !settings.light_buffers => (false, "off on the command line".to_string()),
        None => match unbuilt {
            Some(Unbuilt::TooFewCells) => {
                (false, format!("not built: {} lights leave too few cells for each", world.lights.len()))
            }
            _ => (false, "not built: objects around the lights would crowd every cell".to_string()),
        },
        Some(b) => {
            let (res, entries) = b.size();
            let lights = world.lights.len();
            let what = format!("{res} x {res} cells per cube face, {entries} entries in the first");
            (true, format!("{built} of {lights} light(s), {what}"))
        }
    };
    item("light buffers", runs, why);
    RenderPlan { items }
}

/// Nearest and farthest distance along the view direction over the bounded
/// objects' boxes (far = infinity when an unbounded object exists).
fn depth_range(world: &World) -> (f64, f64) {
    let Some(b) = world.viewport.basis() else { return (0.0, f64::INFINITY) };
    let eye = world.camera.eye;
    let view = -b.n * world.viewport.eye_vcs.z.signum();
    let (mut near, mut far) = (f64::INFINITY, 0.0f64);
    for bb in world.bounded.iter().filter_map(|&o| world.top_bounds(o)) {
        for k in 0..8 {
            let c = glam::DVec3::new(
                if k & 1 == 0 { bb.min[0] } else { bb.max[0] },
                if k & 2 == 0 { bb.min[1] } else { bb.max[1] },
                if k & 4 == 0 { bb.min[2] } else { bb.max[2] },
            );
            let z = (c - eye).dot(view);
            near = near.min(z);
            far = far.max(z);
        }
    }
    if !world.unbounded.is_empty() {
        far = f64::INFINITY;
        near = near.min(world.viewport.eye_vcs.z.abs() * 0.01);
    }
    if near == f64::INFINITY {
        return (0.0, f64::INFINITY);
    }
    (near.max(1e-6), far)
}
