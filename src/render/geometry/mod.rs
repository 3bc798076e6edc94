//! The primitives, in object space, behind one closed `enum` (no trait
//! objects: the dispatch is a `match` the compiler can see through).
//!
//! Every primitive answers three questions along a ray `o + t d` (object
//! space, direction not normalised so `t` is the world-space parameter):
//! - [`Geom::first`]: the nearest crossing in `(t_min, t_max)`;
//! - [`Geom::for_each_hit`]: every crossing in a range (shadow rays through
//!   transparent blockers);
//! - [`Geom::intervals`]: where the *whole line* is inside the solid, as
//!   sorted disjoint [`Interval`]s, which is what CSG combines (Roth 1982).
//!   Surfaces without an interior (rectangle, triangle) give zero-length
//!   intervals `[t, t]`.
//!
//! and, for the one hit that is kept, its outward normal and a refined
//! point (see [`Geom::refine`]).

pub mod csg;
pub mod cuboid;
pub mod plane;
pub mod polyhedron;
pub mod quadric;
pub mod rect;
pub mod sphere;
pub mod transform;
pub mod triangle;

pub use csg::{CsgNode, CsgTree, End, Interval};
pub use polyhedron::Mesh;
pub use transform::Transform;

use crate::render::accel::Aabb;
use crate::render::ray::NO_LEAF;
use glam::DVec3;

/// A primitive in its own coordinates.
#[derive(Clone, Debug, PartialEq)]
pub enum Geom {
    Sphere {
        c: DVec3,
        r: f64,
    },
    Cuboid {
        min: DVec3,
        max: DVec3,
    },
    Rect {
        x: [f64; 2],
        z: [f64; 2],
        y: f64,
    },
    Triangle {
        v: [DVec3; 3],
    },
    Plane {
        p: DVec3,
        n: DVec3,
    },
    Quadric {
        q: [f64; 10],
    },
    /// Index into [`crate::render::world::World::meshes`].
    Mesh(u32),
}

/// Relative size of the self-intersection offset for primitives solved in
/// `f64`: 2^-32 of the coordinates' magnitude, about a million ulps, far
/// above the error of the stable solvers and far below any geometry.
pub const EPS_F64: f64 = 1.0 / 4_294_967_296.0;
/// The same for `f32` meshes: 2^-19, 32 ulps of `f32`, enough for the
/// rounding of the next ray's origin to `f32` and the triangle test.
pub const EPS_F32: f64 = 1.0 / 524_288.0;

/// The first of two crossings, nearer first, that lies in `(t_min, t_max)`
/// (`t` of a crossing by `t_of`): the closest hit of a shape the line
/// crosses twice.
#[inline(always)]
pub fn first_within<T: Copy>(
    crossings: [T; 2],
    t_of: impl Fn(T) -> f64,
    t_min: f64,
    t_max: f64,
) -> Option<T> {
    crossings.into_iter().find(|&c| {
        let t = t_of(c);
        t > t_min && t < t_max
    })
}

/// (u, v) with `p = (1 - u - v) a + u b + v c`, for a point in the
/// triangle's plane.
fn barycentric(v: &[DVec3; 3], p: DVec3) -> (f64, f64) {
    let (e1, e2, w) = (v[1] - v[0], v[2] - v[0], p - v[0]);
    let n = e1.cross(e2);
    let nn = n.length_squared();
    if nn == 0.0 {
        return (0.0, 0.0);
    }
    (w.cross(e2).dot(n) / nn, e1.cross(w).dot(n) / nn)
}

/// Whether every side of a box is finite.
pub fn is_finite(b: &Aabb<f64>) -> bool {
    b.min.iter().chain(&b.max).all(|x| x.is_finite())
}

impl Geom {
    /// Whether the primitive encloses a volume (refraction bends only at
    /// surfaces of solids; a sheet without interior lets rays through
    /// straight).
    #[inline]
    pub fn has_interior(&self) -> bool {
        !matches!(self, Geom::Rect { .. } | Geom::Triangle { .. })
    }

    /// Object-space bounds; `None` when unbounded.
    pub fn bounds(&self, meshes: &[Mesh]) -> Option<Aabb<f64>> {
        let e = self.extent(meshes);
        is_finite(&e).then_some(e)
    }

    /// Object-space box around the surface and the inside, infinite along
    /// the axes where they are unbounded: a plane with an axis-aligned
    /// normal bounds its half-space on one side of that axis, a quadric
    /// per [`quadric::extent`]. CSG intersections of such boxes can be
    /// finite where no operand's is.
    pub fn extent(&self, meshes: &[Mesh]) -> Aabb<f64> {
        let from = |a: DVec3, b: DVec3| Aabb { min: a.to_array(), max: b.to_array() };
        match self {
            Geom::Sphere { c, r } => from(*c - DVec3::splat(*r), *c + DVec3::splat(*r)),
            Geom::Cuboid { min, max } => from(*min, *max),
            Geom::Rect { x, z, y } => from(DVec3::new(x[0], *y, z[0]), DVec3::new(x[1], *y, z[1])),
            Geom::Triangle { v } => from(v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2])),
            Geom::Quadric { q } => {
                let (a, b) = quadric::extent(q);
                from(a, b)
            }
            Geom::Plane { p, n } => {
                let mut e = from(DVec3::NEG_INFINITY, DVec3::INFINITY);
                let mut axes = (0..3).filter(|&k| n[k] != 0.0);
                // The inside is behind the plane: below `p` along a positive
                // normal, above it along a negative one.
                if let (Some(k), None) = (axes.next(), axes.next()) {
                    if n[k] > 0.0 {
                        e.max[k] = p[k];
                    } else {
                        e.min[k] = p[k];
                    }
                }
                e
            }
            Geom::Mesh(m) => meshes[*m as usize].bounds,
        }
    }

    /// The nearest crossing in `(t_min, t_max)` and its part (`sub`).
    #[inline(always)]
    pub fn first(&self, meshes: &[Mesh], o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<(f64, u32)> {
        let ok = |t: f64| t > t_min && t < t_max;
        match self {
            Geom::Sphere { c, r } => sphere::first(*c, *r, o, d, t_min, t_max).map(|t| (t, 0)),
            Geom::Cuboid { min, max } => {
                let (e0, e1) = cuboid::line(*min, *max, o, d)?;
                first_within([e0, e1], |e| e.0, t_min, t_max)
            }
            Geom::Rect { x, z, y } => rect::line(*x, *z, *y, o, d).filter(|&t| ok(t)).map(|t| (t, 0)),
            Geom::Triangle { v } => {
                let r = triangle::WoopRay::new(o.to_array(), d.to_array());
                let v = [v[0].to_array(), v[1].to_array(), v[2].to_array()];
                triangle::intersect(&r, &v, t_min, t_max).map(|h| (h.t, 0))
            }
            Geom::Plane { p, n } => plane::crossing(*p, *n, o, d, t_min, t_max).map(|t| (t, 0)),
            Geom::Quadric { q } => quadric::first(q, o, d, t_min, t_max).map(|t| (t, 0)),
            Geom::Mesh(m) => meshes[*m as usize].first(o, d, t_min, t_max),
        }
    }

    /// Calls `f(t, sub)` for crossings in `(t_min, t_max)` until it returns
    /// `true` (which this then returns).
    #[inline(always)]
    pub fn for_each_hit(
        &self,
        meshes: &[Mesh],
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
        f: &mut impl FnMut(f64, u32) -> bool,
    ) -> bool {
        let mut call = |t: f64, sub: u32| t > t_min && t < t_max && f(t, sub);
        match self {
            Geom::Sphere { c, r } => {
                sphere::line(*c, *r, o, d).is_some_and(|(t0, t1)| call(t0, 0) || (t1 != t0 && call(t1, 0)))
            }
            Geom::Cuboid { min, max } => cuboid::line(*min, *max, o, d)
                .is_some_and(|(e0, e1)| call(e0.0, e0.1) || (e1.0 != e0.0 && call(e1.0, e1.1))),
            Geom::Quadric { q } => match quadric::line(q, o, d) {
                quadric::Inside::Between(t0, t1) | quadric::Inside::Outside(t0, t1) => {
                    call(t0, 0) || (t1 != t0 && call(t1, 0))
                }
                quadric::Inside::Before(t) | quadric::Inside::After(t) => call(t, 0),
                quadric::Inside::None | quadric::Inside::All => false,
            },
            Geom::Mesh(m) => {
                let mut stop = false;
                meshes[*m as usize].for_each_hit(o, d, t_min, t_max, |t, sub| {
                    stop = f(t, sub);
                    stop
                });
                stop
            }
            _ => self.first(meshes, o, d, t_min, t_max).is_some_and(|(t, sub)| f(t, sub)),
        }
    }

    /// Appends where the whole line is inside, sorted and disjoint, with
    /// `leaf` as the owner of every finite end. `hits` is scratch space.
    pub fn intervals(
        &self,
        meshes: &[Mesh],
        o: DVec3,
        d: DVec3,
        leaf: u32,
        out: &mut Vec<Interval>,
        hits: &mut Vec<(f64, u32)>,
    ) {
        let end = |sub: u32| End { leaf, sub, flip: false };
        let none = End { leaf: NO_LEAF, sub: 0, flip: false };
        let mut push = |t0: f64, e0: End, t1: f64, e1: End| out.push(Interval { t0, t1, e0, e1 });
        let (ninf, inf) = (f64::NEG_INFINITY, f64::INFINITY);
        match self {
            Geom::Sphere { c, r } => {
                if let Some((t0, t1)) = sphere::line(*c, *r, o, d) {
                    push(t0, end(0), t1, end(0));
                }
            }
            Geom::Cuboid { min, max } => {
                if let Some(((t0, f0), (t1, f1))) = cuboid::line(*min, *max, o, d) {
                    push(t0, end(f0), t1, end(f1));
                }
            }
            Geom::Rect { .. } | Geom::Triangle { .. } => {
                if let Some((t, _)) = self.first(meshes, o, d, ninf, inf) {
                    push(t, end(0), t, end(0));
                }
            }
            Geom::Plane { p, n } => {
                let denom = d.dot(*n);
                if denom == 0.0 {
                    if plane::inside(*p, *n, o) {
                        push(ninf, none, inf, none);
                    }
                } else {
                    let t = (*p - o).dot(*n) / denom;
                    if denom > 0.0 { push(ninf, none, t, end(0)) } else { push(t, end(0), inf, none) }
                }
            }
            Geom::Quadric { q } => match quadric::line(q, o, d) {
                quadric::Inside::None => {}
                quadric::Inside::All => push(ninf, none, inf, none),
                quadric::Inside::Between(t0, t1) => push(t0, end(0), t1, end(0)),
                quadric::Inside::Outside(t0, t1) => {
                    push(ninf, none, t0, end(0));
                    push(t1, end(0), inf, none);
                }
                quadric::Inside::Before(t) => push(ninf, none, t, end(0)),
                quadric::Inside::After(t) => push(t, end(0), inf, none),
            },
            Geom::Mesh(m) => {
                // Every crossing of the line, in order; entering where the
                // direction opposes the outward normal. A state machine (not
                // a counter) pairs them, so an edge reported by both of its
                // triangles cannot unbalance it.
                let mesh = &meshes[*m as usize];
                hits.clear();
                mesh.for_each_hit(o, d, ninf, inf, |t, tri| {
                    hits.push((t, tri));
                    false
                });
                hits.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let mut open: Option<(f64, u32)> = None;
                for &(t, tri) in hits.iter() {
                    let facing = mesh.normal(tri).dot(d);
                    match open {
                        None if facing < 0.0 => open = Some((t, tri)),
                        Some((t0, tri0)) if facing > 0.0 => {
                            push(t0, end(tri0), t, end(tri));
                            open = None;
                        }
                        _ => {}
                    }
                }
                if let Some((t0, tri0)) = open {
                    push(t0, end(tri0), inf, none);
                }
            }
        }
    }

    /// The outward normal at a surface point (not normalised).
    #[inline]
    pub fn normal(&self, meshes: &[Mesh], p: DVec3, sub: u32) -> DVec3 {
        match self {
            Geom::Sphere { c, .. } => p - *c,
            Geom::Cuboid { .. } => cuboid::normal(sub),
            Geom::Rect { .. } => DVec3::Y,
            Geom::Triangle { v } => (v[1] - v[0]).cross(v[2] - v[0]),
            Geom::Plane { n, .. } => *n,
            Geom::Quadric { q } => quadric::gradient(q, p),
            Geom::Mesh(m) => meshes[*m as usize].normal(sub),
        }
    }

    /// Moves a point computed as `o + t d` onto the surface where the
    /// primitive allows it exactly (sphere, cuboid, planes, triangles), so
    /// the error left is that of `f64` rounding, not that of `t`.
    #[inline]
    pub fn refine(&self, meshes: &[Mesh], p: DVec3, sub: u32) -> DVec3 {
        match self {
            Geom::Sphere { c, r } => sphere::refine(*c, *r, p),
            Geom::Cuboid { min, max } => cuboid::refine(*min, *max, p, sub),
            Geom::Rect { y, .. } => DVec3::new(p.x, *y, p.z),
            Geom::Triangle { v } => plane::refine(v[0], (v[1] - v[0]).cross(v[2] - v[0]), p),
            Geom::Plane { p: q, n } => plane::refine(*q, *n, p),
            Geom::Quadric { .. } => p,
            Geom::Mesh(m) => meshes[*m as usize].refine(sub, p),
        }
    }

    /// The natural texture coordinates (u, v) of a surface point in object
    /// space (`docs/format.md` section 5.1), before taking fractional parts.
    /// `scale` is the `texture_scale` of planar mappings. Inlined by force
    /// into the hit record, where LLVM called it (for the checker floors
    /// of whitted, the showcase and depth of field).
    #[inline(always)]
    pub fn uv(&self, meshes: &[Mesh], p: DVec3, sub: u32, scale: f64) -> (f64, f64) {
        match self {
            Geom::Sphere { c, r } => {
                let d = (p - *c) / *r;
                (
                    0.5 + d.x.atan2(d.z) / std::f64::consts::TAU,
                    0.5 + d.y.clamp(-1.0, 1.0).asin() / std::f64::consts::PI,
                )
            }
            Geom::Cuboid { min, max } => {
                let q = (p - *min) / (*max - *min);
                match sub / 2 {
                    0 => (q.z, q.y),
                    1 => (q.x, q.z),
                    _ => (q.x, q.y),
                }
            }
            Geom::Rect { x, z, .. } => ((p.x - x[0]) / (x[1] - x[0]), (p.z - z[0]) / (z[1] - z[0])),
            Geom::Triangle { v } => barycentric(v, p),
            Geom::Mesh(m) => barycentric(&meshes[*m as usize].vertices(sub), p),
            Geom::Plane { n, .. } => {
                let a = n.abs();
                let (u, v) = if a.y >= a.x && a.y >= a.z {
                    (p.x, p.z)
                } else if a.x >= a.z {
                    (p.z, p.y)
                } else {
                    (p.x, p.y)
                };
                (u / scale, v / scale)
            }
            Geom::Quadric { .. } => (p.x / scale, p.z / scale),
        }
    }

    /// The relative self-intersection offset for this primitive.
    #[inline]
    pub fn eps(&self) -> f64 {
        if matches!(self, Geom::Mesh(_)) { EPS_F32 } else { EPS_F64 }
    }
}
