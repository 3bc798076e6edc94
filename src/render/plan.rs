//! The render plan: which effects run for a scene, which are skipped, and
//! why. Derived once, before tracing, from the scene and the settings; the
//! skips are applied to the settings the tracer uses.
//!
//! Every skip is exact (the image does not change) except the two marked
//! "approximation", whose error bounds are stated:
//! - depth of field when the largest circle of confusion over the scene's
//!   depth range is under a tenth of a pixel (every lens ray of a pixel then
//!   lands within 0.1 px of the pinhole ray's point);
//! - blurred reflection or refraction when every such object's lobe is
//!   narrower than a pixel's angular footprint (the half-width of the
//!   `cos^g` lobe, where it falls to half, is under the angle one pixel
//!   subtends at the eye).
//!
//! Exact skips happen inside the tracer as well (it never casts what cannot
//! contribute): no shadow rays without lights, no reflection rays for
//! objects with IsReflective 0 or ks 0, no refraction rays for IsTransparent
//! 0 or kt 0, hard shadows for lights of radius 0, texture and bump
//! evaluation only for objects that have them.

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

/// Derives the plan and applies its skips to `settings`.
pub fn plan(scene: &Scene, world: &World, settings: &mut RenderSettings) -> RenderPlan {
    let mut items = Vec::new();
    let mut item = |what: &'static str, runs: bool, why: String| items.push(PlanItem { what, runs, why });
    let materials = &world.materials;
    let lights = world.lights.len();

    item(
        "shadow rays",
        lights > 0,
        if lights > 0 { format!("{lights} light(s)") } else { "no lights".into() },
    );
    let reflective = materials.iter().filter(|m| m.reflective && m.ks > 0.0).count();
    item(
        "reflection rays",
        reflective > 0,
        format!("{reflective} primitive(s) with IsReflective 1 and ks > 0"),
    );
    let transparent = materials.iter().filter(|m| m.transparent && m.kt > 0.0).count();
    item(
        "refraction rays",
        transparent > 0,
        format!("{transparent} primitive(s) with IsTransparent 1 and kt > 0"),
    );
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
        if lights == 0 || sized == 0 {
            item("soft shadows", false, "skipped: no light has a radius > 0".into());
            settings.soft_shadows = None;
        } else {
            item(
                "soft shadows",
                true,
                format!("{} rays per light, {sized} of {lights} light(s) sized", soft.samples),
            );
        }
    } else {
        item("soft shadows", false, "off in the scene".into());
    }

    // Depth of field: the largest circle of confusion over the depth range.
    let pixel = scene.viewport.width / settings.width as f64;
    let e = scene.viewport.eye_vcs.z.abs();
    if let Some(dof) = settings.depth_of_field {
        let (near, far) = depth_range(world);
        let zf = e + dof.focus_distance;
        let coc = |z: f64| {
            if z.is_infinite() {
                dof.lens_diameter * e / zf
            } else {
                dof.lens_diameter * e * (zf - z).abs() / (zf * z)
            }
        };
        let largest = coc(near.max(1e-9)).max(coc(far)) / pixel;
        if largest < 0.1 {
            item(
                "depth of field",
                false,
                format!("skipped (approximation): largest circle of confusion {largest:.3} px < 0.1 px"),
            );
            settings.depth_of_field = None;
        } else {
            item(
                "depth of field",
                true,
                format!("{} lens samples, largest circle of confusion {largest:.1} px", dof.samples),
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
        if users == 0 {
            item(what, false, "skipped: no object uses it".into());
            *on = None;
        } else if widest < footprint {
            item(
                what,
                false,
                format!(
                    "skipped (approximation): widest lobe {:.4} rad < pixel footprint {footprint:.4} rad",
                    widest
                ),
            );
            *on = None;
        } else {
            item(what, true, format!("{} samples at a path's first glossy bounce", settings.gloss_samples));
        }
    }

    let textured = materials.iter().filter(|m| m.texture.is_some()).count();
    let bumped = materials.iter().filter(|m| m.bump.is_some()).count();
    item("textures", textured > 0, format!("{textured} primitive(s)"));
    item("bump maps", bumped > 0, format!("{bumped} primitive(s)"));
    item(
        "octree",
        false,
        if scene.effects.octree {
            "the scene asks for one; this renderer always uses its BVH (same image)".into()
        } else {
            "off; the BVH is used".into()
        },
    );
    RenderPlan { items }
}

/// Nearest and farthest distance along the view direction over the bounded
/// objects' boxes (far = infinity when an unbounded object exists).
fn depth_range(world: &World) -> (f64, f64) {
    let Some(b) = world.viewport.basis() else { return (0.0, f64::INFINITY) };
    let eye = world.camera.eye;
    let view = -b.n * world.viewport.eye_vcs.z.signum();
    let (mut near, mut far) = (f64::INFINITY, 0.0f64);
    for node in world.bvh.nodes.iter().filter(|n| n.count > 0) {
        let bb = node.aabb();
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
