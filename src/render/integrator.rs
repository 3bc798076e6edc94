//! The Whitted integrator of `docs/format.md`:
//!
//! ```text
//! I = ka Ia C + sum over lights of S Il (kd C max(0, N.L) + ks max(0, R.V)^n)
//!     + [reflective] ks I_reflected + [transparent] kt I_refracted
//! ```
//!
//! - `N` faces the viewer (a surface seen from behind, or from inside a
//!   solid, is lit on the side the ray arrived from); lights behind that side
//!   contribute nothing, not even a highlight.
//! - `S` is the light's visibility along the shadow ray: every crossed
//!   surface of a transparent blocker multiplies it by that surface's `kt`,
//!   any opaque surface makes it 0 (see [`World::transmission`]).
//! - `R` is `L` mirrored about `N`, `V` points to the viewer; no fall-off.
//! - Refraction follows Snell's law. A ray that meets a solid from outside
//!   (against the outward normal) enters it (`eta = 1 / ior`); from inside it
//!   leaves (`eta = ior`), so a ray that starts inside a transparent solid is
//!   handled by the same rule. Under total internal reflection the
//!   transmitted term follows the mirrored ray instead. Surfaces without an
//!   interior (rectangle, triangle) transmit straight through (a thin sheet).
//! - Adaptive depth control: each secondary ray has a path weight, the
//!   product of the coefficients (`ks` or `kt`) along its path; it is traced
//!   only while that weight is >= the scene's threshold and its depth (the
//!   number of bounces) is at most the maximum depth.

use super::accel::beam::Beam;
use super::light::PointLight;
use super::ray::{Hit, Ray};
use super::world::{Scratch, World};
use glam::DVec3;

/// Ray counts and depth-control cuts, summed per row then over the image
/// (integers, so the totals do not depend on the order of summation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub primary: u64,
    pub shadow: u64,
    pub reflected: u64,
    pub refracted: u64,
    /// Of the refracted rays, those that became total internal reflections.
    pub total_internal: u64,
    /// Secondary rays not traced because their path weight fell below the
    /// threshold.
    pub cut_by_threshold: u64,
    /// Secondary rays not traced because of the depth bound.
    pub cut_by_depth: u64,
    /// Pixels refined by adaptive anti-aliasing.
    pub refined_pixels: u64,
    /// Pixels whose value had a NaN or infinite channel (written as 0).
    pub nonfinite_pixels: u64,
}

impl std::ops::Add for Counters {
    type Output = Counters;

    fn add(mut self, o: Counters) -> Counters {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.reflected += o.reflected;
        self.refracted += o.refracted;
        self.total_internal += o.total_internal;
        self.cut_by_threshold += o.cut_by_threshold;
        self.cut_by_depth += o.cut_by_depth;
        self.refined_pixels += o.refined_pixels;
        self.nonfinite_pixels += o.nonfinite_pixels;
        self
    }
}

/// Moves a point off a surface along `n` (towards the side the new ray
/// leaves to).
#[inline]
pub fn offset(p: DVec3, n: DVec3, eps: f64) -> DVec3 {
    p + n * eps
}

/// A ray from a surface point in direction `d`, its origin moved off the
/// surface to the side `d` leaves to (judged by the geometric normal `n`).
#[inline]
pub fn spawn(p: DVec3, n: DVec3, eps: f64, d: DVec3) -> Ray {
    let side = if d.dot(n) >= 0.0 { n } else { -n };
    Ray::new(offset(p, side, eps), d)
}

/// Mirror direction of `d` about `n`.
#[inline]
pub fn reflect(d: DVec3, n: DVec3) -> DVec3 {
    d - 2.0 * d.dot(n) * n
}

/// Snell refraction of unit `d` through a surface with unit normal `n`
/// facing the incoming ray (`d . n < 0`) and relative index `eta = n1/n2`;
/// `None` under total internal reflection.
#[inline]
pub fn refract(d: DVec3, n: DVec3, eta: f64) -> Option<DVec3> {
    let cos_i = -d.dot(n);
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    if k < 0.0 {
        return None;
    }
    Some((eta * d + (eta * cos_i - k.sqrt()) * n).normalize())
}

/// [`World::transmission`] for a hard shadow ray its light's buffer cannot
/// answer: not inlined, so that the scene structure's walk (with its
/// baseline-ISA copy) stays out of [`Tracer::trace`]'s frame.
#[inline(never)]
fn unlisted_transmission(w: &World, ray: &Ray, t_max: f64, scratch: &mut Scratch) -> f64 {
    w.transmission(ray, t_max, scratch)
}

/// Where shadow rays leave a hit from: its primitive, whether the hit is on
/// the side the normal points to, the geometric normal on the side of the
/// viewer, and the point moved off the surface along it.
struct Shading {
    leaf: u32,
    front: bool,
    n: DVec3,
    origin: DVec3,
}

/// Traces rays through a [`World`].
pub struct Tracer<'w> {
    pub world: &'w World,
    pub max_depth: u32,
    /// Soft shadows: the pattern of each light's disk, and jitter.
    pub soft_shadows: Option<(super::sampling::Pattern, bool)>,
    /// The streams of soft shadows and glossy lobes: the render's seed
    /// (see [`super::sampling`]) `^ 0x005e_ed0f_9a7e`.
    pub streams: super::sampling::SeedStreams,
    /// Blurred reflection / refraction: `Some(jitter)` when on.
    pub blur_reflection: Option<bool>,
    pub blur_refraction: Option<bool>,
    /// The pattern of glossy samples at the first blurred bounce of a path.
    pub gloss: super::sampling::Pattern,
    /// `--no-skip`: trace what the skips avoid (see [`super::plan`]) and
    /// weight it by its zero coefficient. That work draws from a copy of
    /// the sample's random stream, so the samples that count draw the same
    /// numbers as in the skipping render.
    pub no_skip: bool,
}

impl Tracer<'_> {
    /// The colour seen along a primary ray; with `beam`, a ray from its
    /// apex inside the beam begun by [`World::begin_beam`], whose query
    /// finds its first hit. `pixel` and `sample` seed the sample's random
    /// stream.
    pub fn primary(
        &self,
        ray: &Ray,
        beam: Option<&Beam>,
        pixel: u64,
        sample: u64,
        scratch: &mut Scratch,
        counters: &mut Counters,
    ) -> DVec3 {
        counters.primary += 1;
        // Only jittered soft shadows and glossy lobes draw random numbers;
        // without them the stream's hashing is skipped.
        let draws = self.soft_shadows.is_some_and(|(_, jitter)| jitter)
            || self.blur_reflection == Some(true)
            || self.blur_refraction == Some(true);
        if draws {
            scratch.rng = self.streams.pixel(pixel).sample(sample);
        }
        scratch.fanned = false;
        let hit = match beam {
            Some(beam) => self.world.intersect_in_beam(ray, beam, scratch),
            None => self.world.intersect(ray, 0.0, f64::INFINITY, scratch),
        };
        self.shade(ray, hit, 0, 1.0, scratch, counters)
    }

    /// Whether a secondary ray of path weight `weight` leaving a hit at
    /// `depth` is traced; counts the cut when not.
    #[inline]
    fn allowed(&self, depth: u32, weight: f64, counters: &mut Counters) -> bool {
        if weight < self.world.threshold {
            counters.cut_by_threshold += 1;
            false
        } else if depth >= self.max_depth {
            counters.cut_by_depth += 1;
            false
        } else {
            true
        }
    }

    /// The colour along `ray` (unit direction), `depth` bounces deep, with
    /// path weight `weight`.
    pub fn trace(
        &self,
        ray: &Ray,
        depth: u32,
        weight: f64,
        scratch: &mut Scratch,
        counters: &mut Counters,
    ) -> DVec3 {
        let hit = self.world.intersect(ray, 0.0, f64::INFINITY, scratch);
        self.shade(ray, hit, depth, weight, scratch, counters)
    }

    /// The colour along `ray` given its first hit ([`Tracer::trace`]'s
    /// shading).
    #[inline(always)]
    fn shade(
        &self,
        ray: &Ray,
        hit: Option<Hit>,
        depth: u32,
        weight: f64,
        scratch: &mut Scratch,
        counters: &mut Counters,
    ) -> DVec3 {
        let w = self.world;
        let Some(hit) = hit else {
            return w.background;
        };
        let s = w.surface_with(ray, &hit, self.no_skip);
        let m = &w.materials[s.material as usize];
        let front = s.n.dot(ray.d) < 0.0;
        // n: geometric, facing the ray (offsets, which side a light is on);
        // ns: the shading normal on the same side (differs under bump maps).
        let n = if front { s.n } else { -s.n };
        let ns = if front { s.ns } else { -s.ns };
        let v = -ray.d;
        let c = s.color;
        let mut out = m.ka * w.ambient * c;

        let shadow_origin = offset(s.p, n, s.eps);
        // The hard shadow ray's look-up radius (see below), the same for
        // every light.
        let off = 2.0 * (shadow_origin - s.p).abs().max_element();
        for (index, light) in w.lights.iter().enumerate() {
            let to = light.position - s.p;
            let dist = to.length();
            if dist.is_nan() || dist <= 0.0 {
                continue;
            }
            let l = to / dist;
            // A light behind the geometric surface is shadowed by it, bump
            // map or not (bump maps change shading, never shadows).
            if n.dot(l) <= 0.0 {
                continue;
            }
            let nsl = ns.dot(l);
            let vis = match self.soft_shadows {
                Some((pattern, jitter)) if light.radius > 0.0 || self.no_skip => {
                    let from = Shading { leaf: hit.leaf, front, n, origin: shadow_origin };
                    self.area_visibility(index, light, (pattern, jitter), &from, to, l, scratch, counters)
                }
                _ => {
                    // The ray ends `|shadow_origin - s.p|` from the light,
                    // which its buffer is grown by far more than.
                    counters.shadow += 1;
                    let ray = Ray::new(shadow_origin, l);
                    match w.light_blockers(index, shadow_origin, dist, off) {
                        Some(b) => w.transmission_among(
                            &b,
                            w.own_blocker(hit.leaf, front, n.dot(to)),
                            &ray,
                            dist,
                            scratch,
                        ),
                        None => unlisted_transmission(w, &ray, dist, scratch),
                    }
                }
            };
            if vis <= 0.0 {
                continue;
            }
            let r = 2.0 * nsl * ns - l;
            let rv = r.dot(v);
            // pow(0, n) is 0 for every exponent but 0, so a highlight facing
            // away skips the pow call (a measured share of the trace time)
            // and the value stays bit for bit what it was.
            let spec = if m.ks != 0.0 && (rv > 0.0 || m.exponent == 0.0) {
                m.ks * m.phong(rv.max(0.0))
            } else {
                0.0
            };
            out += vis * light.intensity * (m.kd * nsl.max(0.0) * c + DVec3::splat(spec));
        }

        // [reflective] ks and [transparent] kt: a zero skips the ray.
        let ks = if m.reflective { m.ks } else { 0.0 };
        let kt = if m.transparent { m.kt } else { 0.0 };
        if (ks != 0.0 || self.no_skip) && self.allowed(depth, weight * m.ks, counters) {
            let kept_stream = (ks == 0.0).then(|| scratch.rng.clone());
            let lobe = self.blur_reflection.map(|jitter| (m.gloss, jitter));
            let axis = reflect(ray.d, ns).normalize();
            let (sum, rays) = self.lobe(axis, n, 1.0, lobe, &s, depth, weight * m.ks, scratch, counters);
            counters.reflected += rays;
            out += ks * sum;
            if let Some(rng) = kept_stream {
                scratch.rng = rng;
            }
        }

        if (kt != 0.0 || self.no_skip) && self.allowed(depth, weight * m.kt, counters) {
            let kept_stream = (kt == 0.0).then(|| scratch.rng.clone());
            let eta = if !s.solid {
                1.0
            } else if front {
                1.0 / m.ior
            } else {
                m.ior
            };
            let (axis, side) = match refract(ray.d, ns, eta) {
                Some(t) => (t, -1.0),
                None => {
                    counters.total_internal += 1;
                    (reflect(ray.d, ns).normalize(), 1.0)
                }
            };
            let lobe = self.blur_refraction.map(|jitter| (m.gloss, jitter));
            let (sum, rays) = self.lobe(axis, n, side, lobe, &s, depth, weight * m.kt, scratch, counters);
            counters.refracted += rays;
            out += kt * sum;
            if let Some(rng) = kept_stream {
                scratch.rng = rng;
            }
        }
        out
    }

    /// The visibility of light `index`'s disk from `from` (`to` and `l`:
    /// the offset and direction from the hit to the light's centre): the
    /// mean over the points of `pattern`. Kept out of [`Tracer::trace`] (it
    /// is called once per light and hit for all its samples), so that the
    /// hard-shadow path's registers and frame do not pay for it.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn area_visibility(
        &self,
        index: usize,
        light: &PointLight,
        (pattern, jitter): (super::sampling::Pattern, bool),
        from: &Shading,
        to: DVec3,
        l: DVec3,
        scratch: &mut Scratch,
        counters: &mut Counters,
    ) -> f64 {
        let w = self.world;
        let shadow_origin = from.origin;
        // The light's disk facing the point, sampled by the pattern (a
        // point when --no-skip samples a light of radius 0).
        let kept_stream = (light.radius == 0.0).then(|| scratch.rng.clone());
        let from_centre = (light.position - shadow_origin).length();
        let blockers = w.light_blockers(index, shadow_origin, from_centre, light.radius);
        let own = blockers.and_then(|_| w.own_blocker(from.leaf, from.front, from.n.dot(to) - light.radius));
        let (a, b) = super::sampling::basis(l);
        let shift = super::sampling::shift(jitter, &mut scratch.rng);
        let mut sum = 0.0;
        for (u1, u2) in pattern.points(shift) {
            let (x, y) = super::sampling::concentric_disk(u1, u2);
            let target = light.position + light.radius * (x * a + y * b);
            let to = target - shadow_origin;
            let len = to.length();
            counters.shadow += 1;
            let ray = Ray::new(shadow_origin, to / len);
            sum += match &blockers {
                Some(b) => w.transmission_among(b, own, &ray, len, scratch),
                None => w.transmission(&ray, len, scratch),
            };
        }
        if let Some(rng) = kept_stream {
            scratch.rng = rng;
        }
        sum / pattern.count() as f64
    }

    /// The mean colour along `axis` (`lobe = None`) or over the Phong lobe
    /// `cos^g` around it; `side` is +1 when the rays leave on the side of the
    /// facing normal `n` (reflection), -1 when they pass through. The first
    /// blurred bounce of a path takes the samples of the gloss pattern
    /// (regular, or shifted at random); bounces inside that fan take one
    /// each (the lobe axis, or one jittered direction), so the ray tree does
    /// not grow as a power of the sample count per bounce. A sampled
    /// direction on the wrong side of the surface is
    /// mirrored back across the tangent plane rather than dropped, so the
    /// lobe's energy is kept (no darkening near grazing angles). Returns the
    /// mean and the number of rays traced.
    ///
    /// Inlined, so that a sharp bounce is one call of [`Tracer::trace`]
    /// (the call of a separate `lobe` cost about 70 instructions per
    /// secondary ray on Whitted); the glossy fan is not.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn lobe(
        &self,
        axis: DVec3,
        n: DVec3,
        side: f64,
        lobe: Option<(f64, bool)>,
        s: &super::world::Surface,
        depth: u32,
        weight: f64,
        scratch: &mut Scratch,
        counters: &mut Counters,
    ) -> (DVec3, u64) {
        match lobe {
            None => {
                let r = spawn(s.p, n, s.eps, axis);
                (self.trace(&r, depth + 1, weight, scratch, counters), 1)
            }
            Some(lobe) => self.glossy_lobe(axis, n, side, lobe, s, depth, weight, scratch, counters),
        }
    }

    /// [`Tracer::lobe`] over a Phong lobe `(g, jitter)`.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn glossy_lobe(
        &self,
        axis: DVec3,
        n: DVec3,
        side: f64,
        (g, jitter): (f64, bool),
        s: &super::world::Surface,
        depth: u32,
        weight: f64,
        scratch: &mut Scratch,
        counters: &mut Counters,
    ) -> (DVec3, u64) {
        let pattern = if scratch.fanned { super::sampling::Pattern::new(1) } else { self.gloss };
        let count = pattern.count();
        let was = scratch.fanned;
        scratch.fanned = true;
        let (a, b) = super::sampling::basis(axis);
        let shift = super::sampling::shift(jitter, &mut scratch.rng);
        let mut sum = DVec3::ZERO;
        for (u1, u2) in pattern.points(shift) {
            let dir = if count == 1 && !jitter {
                axis
            } else {
                let cos = u1.powf(1.0 / (g + 1.0));
                let sin = (1.0 - cos * cos).max(0.0).sqrt();
                let phi = std::f64::consts::TAU * u2;
                let mut d = cos * axis + sin * (phi.cos() * a + phi.sin() * b);
                if d.dot(n) * side < 0.0 {
                    d -= 2.0 * d.dot(n) * n;
                }
                d.normalize()
            };
            sum += self.trace(&spawn(s.p, n, s.eps, dir), depth + 1, weight, scratch, counters);
        }
        scratch.fanned = was;
        (sum / count as f64, count as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snell_and_total_internal_reflection() {
        let n = DVec3::Y;
        let d = DVec3::new(1.0, -1.0, 0.0).normalize();
        let t = refract(d, n, 1.0 / 1.5).unwrap();
        let sin_t = t.x;
        assert!((sin_t - (45f64.to_radians().sin() / 1.5)).abs() < 1e-12);
        // From glass to air at 45 degrees: beyond the critical angle (41.8).
        assert!(refract(d, n, 1.5).is_none());
        assert_eq!(reflect(d, n), DVec3::new(1.0, 1.0, 0.0).normalize());
    }
}
