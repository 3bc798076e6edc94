//! Type 8: polyhedron, a triangle mesh with its own BVH.
//!
//! The mesh is stored for traversal speed: `f32` vertices, three per
//! triangle, in packs of four triangles side by side ([`Tri4`], tested by
//! one SIMD pass) in the BVH's leaf order (a leaf reads one contiguous run
//! of packs), and the `f32` ray data computed once per ray. A triangle is
//! named by its *slot*, `4 * pack + lane`. The rest of the renderer works
//! in `f64`; the ray enters `f32` only here, and the hit point is rebuilt in
//! `f64` on the triangle's plane (see [`Mesh::refine`]).

use super::triangle::{self, Tri4, WoopRay, WoopRay4};
use crate::render::accel::simd::{F4, F4x2, NotGreater};
use crate::render::accel::wide::Bvh8;
use crate::render::accel::{Aabb, BoxRay, Bvh, Real};
use crate::scene::Polyhedron;
use glam::DVec3;
use rayon::prelude::*;

/// A polyhedron ready for rendering.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// The 8-wide tree collapsed from the binary SAH tree (whose leaf order
    /// `tris` follows).
    pub bvh: Bvh8,
    /// Triangles in leaf order, four to a pack; each binary leaf starts a
    /// new pack (unused lanes never hit).
    pub packs: Vec<Tri4>,
    /// The number of triangles (for statistics).
    pub triangles: usize,
    /// Object-space bounds.
    pub bounds: Aabb<f64>,
    /// Which build of the traversal runs (see [`Isa`]).
    pub isa: Isa,
}

/// The instruction sets the mesh traversal is compiled for. The binary
/// targets baseline x86_64 (SSE2), so the traversal is compiled a second
/// time with AVX2 enabled and picked at run time: the same source and the
/// same operations in the same order (no FMA: AVX2 does not imply it, and
/// Rust never contracts `a * b + c` by itself), so both give the same hits
/// bit for bit. The AVX2 build tests the eight boxes of a node in one
/// 256-bit register ([`crate::render::accel::simd::F8`]; the baseline in
/// two SSE halves) and gets three-operand VEX encodings (fewer register
/// copies) everywhere.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Isa {
    /// The best build this CPU runs.
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            return Isa::Avx2;
        }
        Isa::Baseline
    }
}

/// The per-ray data of a mesh traversal.
#[derive(Clone, Copy, Debug)]
pub struct MeshRay {
    pub boxes: BoxRay<f32>,
    pub woop: WoopRay<f32>,
    pub woop4: WoopRay4,
}

impl MeshRay {
    #[inline]
    pub fn new(o: DVec3, d: DVec3) -> MeshRay {
        let o = [o.x as f32, o.y as f32, o.z as f32];
        let d = [d.x as f32, d.y as f32, d.z as f32];
        let boxes = BoxRay::new(o, d);
        let woop = WoopRay::with_inverse(o, d, boxes.inv_d);
        MeshRay { boxes, woop, woop4: WoopRay4::new(&woop) }
    }
}

/// How far rounding the ray origin to `f32` may have moved it (twice the
/// actual rounding distance); `None` when `t_min < 0` (whole-line queries
/// keep every crossing).
#[inline]
fn origin_skin(o: DVec3, t_min: f64) -> Option<f64> {
    if t_min < 0.0 {
        return None;
    }
    let o32 = DVec3::new(o.x as f32 as f64, o.y as f32 as f64, o.z as f32 as f64);
    Some(2.0 * (o - o32).length())
}

/// Whether a hit at `t` could be the face the ray starts on: the origin's
/// distance to the face's plane (`t |d.n|`) is within what rounding the
/// origin to `f32` and translating the vertices to it in `f32` can make
/// of a distance of 0. A ray starting on a face must not hit that face
/// itself at a `t` made of rounding noise.
#[inline]
fn starts_on(tri: &[[f32; 3]; 3], o: DVec3, d: DVec3, t: f32, skin: Option<f64>) -> bool {
    let Some(skin) = skin else { return false };
    let v = |p: [f32; 3]| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let (a, b, c) = (v(tri[0]), v(tri[1]), v(tri[2]));
    let reach = (a - o).abs().max((b - o).abs()).max((c - o).abs()).max_element();
    // A point of a triangle that contains the origin is within sqrt(3)
    // reach of it: farther hits (every hit of a ray from elsewhere, as a
    // rule) are not the start face, and skip the plane test.
    let t = t as f64;
    let n = (b - a).cross(c - a);
    let off = t * d.dot(n).abs();
    let tolerance = skin + 8.0 * f32::EPSILON as f64 * reach;
    // The plane test below (`off / |n| <= tolerance`) squared, without its
    // square root and division, where it fails by a margin far above their
    // rounding (every hit away from the origin): the same decision for a
    // fraction of the latency, which the traversal waits for (the hit
    // shrinks its `t_max`). A squared side that underflows, or a NaN, goes
    // to the exact test.
    let limit = tolerance * tolerance * n.length_squared();
    if limit >= f64::MIN_POSITIVE && off * off > limit * (1.0 + 1e-9) {
        return false;
    }
    let far = 2.0 * reach + skin;
    if t * t * d.length_squared() > far * far {
        return false;
    }
    let len = n.length();
    len > 0.0 && off / len <= tolerance
}

impl Mesh {
    /// Builds the BVH on the current rayon pool. Faces with an index out of
    /// range (which a valid scene never has) are left out.
    pub fn new(p: &Polyhedron) -> Mesh {
        let nv = p.vertices.len();
        let verts: Vec<[f32; 3]> =
            p.vertices.par_iter().map(|v| [v.x as f32, v.y as f32, v.z as f32]).collect();
        let tris: Vec<[[f32; 3]; 3]> = p
            .faces
            .par_iter()
            .filter(|f| f.iter().all(|&i| (i as usize) < nv))
            .map(|f| [verts[f[0] as usize], verts[f[1] as usize], verts[f[2] as usize]])
            .collect();
        let boxes: Vec<Aabb<f32>> = tris
            .par_iter()
            .map(|t| {
                let mut b = Aabb::EMPTY;
                for v in t {
                    b.grow_point(*v);
                }
                b
            })
            .collect();
        let bvh = Bvh::build(&boxes);
        // Each binary leaf becomes a run of packs: `sources[k]` is the leaf
        // order position and lane count of pack `k`, and `first_pack` maps
        // a leaf's first position to its run.
        let mut first_pack = vec![0u32; tris.len()];
        let mut sources: Vec<(u32, u32)> = Vec::with_capacity(tris.len() / 3 + 1);
        for n in bvh.nodes.iter().filter(|n| n.count > 0) {
            first_pack[n.offset as usize] = sources.len() as u32;
            let (first, count) = (n.offset, n.count as u32);
            sources.extend((0..count.div_ceil(4)).map(|k| (first + 4 * k, (count - 4 * k).min(4))));
        }
        let b = bvh.bounds();
        let bounds = Aabb {
            min: [b.min[0] as f64, b.min[1] as f64, b.min[2] as f64],
            max: [b.max[0] as f64, b.max[1] as f64, b.max[2] as f64],
        };
        // The collapse is sequential; it runs beside the parallel gather.
        let (packs, bvh) = rayon::join(
            || {
                sources
                    .par_iter()
                    .map(|&(first, lanes)| {
                        Tri4::from_fn(|k| {
                            (k < lanes as usize).then(|| tris[bvh.order[first as usize + k] as usize])
                        })
                    })
                    .collect::<Vec<Tri4>>()
            },
            || Bvh8::collapse(&bvh, |first, count| (first_pack[first as usize], count.div_ceil(4))),
        );
        Mesh { bvh, packs, triangles: tris.len(), bounds, isa: Isa::detect() }
    }

    /// The nearest hit in `(t_min, t_max)`: its `t` and triangle slot.
    #[inline]
    pub fn first(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<(f64, u32)> {
        let mut best: Option<(f32, u32)> = None;
        self.each_candidate::<true>(o, d, t_min, t_max, |t, slot, t_max| {
            *t_max = t;
            best = Some((t, slot));
            false
        });
        best.map(|(t, i)| (t as f64, i))
    }

    /// Calls `f(t, slot)` for hits in `(t_min, t_max)` in no particular
    /// order until it returns `true`. Inlined by force: left to LLVM,
    /// `World::transmission` called it, and a shadow ray paid a frame and
    /// its stack probes for the wrapper (shadow rays on the 1M torus 1710
    /// -> 1691 instructions each, measured with the in-place `Tri4::get`;
    /// the same for `Mesh::first` cost a closest-hit ray 9 more, so that
    /// one is left to LLVM).
    #[inline(always)]
    pub fn for_each_hit(
        &self,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
        mut f: impl FnMut(f64, u32) -> bool,
    ) {
        self.each_candidate::<false>(o, d, t_min, t_max, |t, slot, _| f(t as f64, slot));
    }

    /// The one traversal behind [`Mesh::first`] and [`Mesh::for_each_hit`]:
    /// calls `hit(t, slot, &mut t_max)` for every hit below the current
    /// `t_max`, in leaf order within a leaf (so ties go to the first slot,
    /// as a scalar loop would have it); `hit` may shrink `t_max` and
    /// returns `true` to stop. `ORDERED` visits the nearer boxes first (for
    /// the closest hit); otherwise boxes come in tree order.
    #[inline(always)]
    fn each_candidate<const ORDERED: bool>(
        &self,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
        hit: impl FnMut(f32, u32, &mut f32) -> bool,
    ) {
        match self.isa {
            Isa::Baseline => self.candidates::<F4x2, ORDERED>(o, d, t_min, t_max, hit),
            // SAFETY: `Isa::Avx2` is only chosen where the CPU has AVX2.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.candidates_avx2::<ORDERED>(o, d, t_min, t_max, hit) },
        }
    }

    /// [`Mesh::candidates`] compiled with AVX2 (the body is inlined here,
    /// so all of the traversal is).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn candidates_avx2<const ORDERED: bool>(
        &self,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
        hit: impl FnMut(f32, u32, &mut f32) -> bool,
    ) {
        self.candidates::<crate::render::accel::simd::F8, ORDERED>(o, d, t_min, t_max, hit)
    }

    /// The traversal, with the 8-wide box tests in lanes `L`.
    #[inline(always)]
    fn candidates<L: NotGreater<8>, const ORDERED: bool>(
        &self,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
        mut hit: impl FnMut(f32, u32, &mut f32) -> bool,
    ) {
        let r = MeshRay::new(o, d);
        let skin = origin_skin(o, t_min);
        let t_min = f32::from_f64_down(t_min);
        let t_min4 = F4::splat(t_min);
        let visit = |first: usize, end: usize, t_max: &mut f32| {
            for p in first..end {
                // SAFETY: the collapse names only runs of packs it was
                // given (`Mesh::new`), all inside `packs`.
                let pack = unsafe { self.packs.get_unchecked(p) };
                let (hits, ts, on_edge) = triangle::intersect4(&r.woop4, pack, t_min4, F4::splat(*t_max));
                let mut lanes = hits | on_edge;
                if lanes == 0 {
                    continue;
                }
                let ts = ts.to_array();
                while lanes != 0 {
                    let lane = lanes.trailing_zeros() as usize;
                    lanes &= lanes - 1;
                    let t = if on_edge & (1 << lane) != 0 {
                        // An edge function of exactly 0: the scalar test
                        // recomputes it in f64.
                        match triangle::intersect(&r.woop, &pack.get(lane), t_min, *t_max) {
                            Some(h) => h.t,
                            None => continue,
                        }
                    } else {
                        ts[lane]
                    };
                    if t >= *t_max || starts_on(&pack.get(lane), o, d, t, skin) {
                        continue;
                    }
                    if hit(t, (4 * p + lane) as u32, t_max) {
                        return true;
                    }
                }
            }
            false
        };
        let t_max = f32::from_f64_up(t_max);
        if ORDERED {
            self.bvh.traverse_in::<L, _, _>(&r.boxes, t_min, t_max, &self.packs, visit);
        } else {
            self.bvh.traverse_any_in::<L, _, _>(&r.boxes, t_min, t_max, &self.packs, visit);
        }
    }

    /// A triangle's vertices (by slot) in `f64`.
    pub fn vertices(&self, tri: u32) -> [DVec3; 3] {
        let t = self.packs[tri as usize / 4].get(tri as usize % 4);
        let v = |p: [f32; 3]| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        [v(t[0]), v(t[1]), v(t[2])]
    }

    /// The face normal by the right-hand rule (outward for counter-clockwise
    /// faces), not normalised.
    pub fn normal(&self, tri: u32) -> DVec3 {
        let [a, b, c] = self.vertices(tri);
        (b - a).cross(c - a)
    }

    /// Puts a point onto the triangle's plane, in `f64`. The point is then
    /// off the true surface only by `f64` rounding, so the offset of a
    /// spawned ray needs to cover only the rounding of the next ray's
    /// origin to `f32`.
    pub fn refine(&self, tri: u32, p: DVec3) -> DVec3 {
        self.refine_with_normal(tri, p).0
    }

    /// [`Mesh::refine`] and [`Mesh::normal`] from one fetch of the
    /// vertices (the refinement needs the normal anyway).
    #[inline]
    pub fn refine_with_normal(&self, tri: u32, p: DVec3) -> (DVec3, DVec3) {
        let [a, b, c] = self.vertices(tri);
        let n = (b - a).cross(c - a);
        let nn = n.length_squared();
        (if nn > 0.0 { p - n * ((p - a).dot(n) / nn) } else { p }, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An octahedron with outward counter-clockwise faces.
    pub fn octahedron() -> Polyhedron {
        let vertices = vec![DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z];
        let faces =
            vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
        Polyhedron { vertices, faces }
    }

    #[test]
    fn octahedron_hits_and_outward_normals() {
        let m = Mesh::new(&octahedron());
        let o = DVec3::new(0.1, 0.2, -3.0);
        let (t, tri) = m.first(o, DVec3::Z, 0.0, f64::INFINITY).unwrap();
        // The face x + y - z = 1 region: z = 0.1 + 0.2 - 1 = -0.7.
        assert!((t - 2.3).abs() < 1e-6, "{t}");
        assert!(m.normal(tri).z < 0.0);
        let mut ts = Vec::new();
        m.for_each_hit(o, DVec3::Z, f64::NEG_INFINITY, f64::INFINITY, |t, _| {
            ts.push(t);
            false
        });
        ts.sort_by(f64::total_cmp);
        assert_eq!(ts.len(), 2);
        assert!((ts[1] - 3.7).abs() < 1e-6);
        assert!(m.first(DVec3::new(0.9, 0.9, -3.0), DVec3::Z, 0.0, f64::INFINITY).is_none());
    }

    /// A soup of small random triangles in the unit cube (seeded).
    fn soup(n: usize) -> Polyhedron {
        let mut rng = crate::render::sampling::Rng::new(4242, 0, 0);
        let mut next = || rng.next_f32() as f64;
        let mut vertices = Vec::new();
        let mut faces = Vec::new();
        for i in 0..n as u32 {
            let c = DVec3::new(next(), next(), next());
            for _ in 0..3 {
                vertices.push(c + 0.05 * DVec3::new(next() - 0.5, next() - 0.5, next() - 0.5));
            }
            faces.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        Polyhedron { vertices, faces }
    }

    /// Every crossing by brute force with the scalar watertight test: `t`
    /// and the triangle's vertices.
    fn brute(p: &Polyhedron, o: DVec3, d: DVec3) -> Vec<(f32, [[f32; 3]; 3])> {
        let f = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
        let r = WoopRay::new(f(o), f(d));
        let mut hits: Vec<(f32, [[f32; 3]; 3])> = p
            .faces
            .iter()
            .map(|face| face.map(|i| f(p.vertices[i as usize])))
            .filter_map(|tri| triangle::intersect(&r, &tri, 0.0, f32::INFINITY).map(|h| (h.t, tri)))
            .collect();
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
        hits
    }

    fn f32s(v: [DVec3; 3]) -> [[f32; 3]; 3] {
        v.map(|p| [p.x as f32, p.y as f32, p.z as f32])
    }

    /// Both builds of the traversal (the same one twice on a CPU without
    /// AVX2).
    fn every_isa(m: Mesh) -> Vec<Mesh> {
        vec![Mesh { isa: Isa::Baseline, ..m.clone() }, Mesh { isa: Isa::detect(), ..m }]
    }

    #[test]
    fn closest_and_every_hit_agree_with_brute_force() {
        let p = soup(3000);
        for m in every_isa(Mesh::new(&p)) {
            closest_and_every_hit_agree(&p, &m);
        }
    }

    fn closest_and_every_hit_agree(p: &Polyhedron, m: &Mesh) {
        assert_eq!(m.triangles, 3000);
        let mut rng = crate::render::sampling::Rng::new(99, 0, 0);
        let mut next = || rng.next_f32() as f64;
        let mut hit_rays = 0;
        for _ in 0..500 {
            let o = DVec3::new(next(), next(), -2.0);
            let d = DVec3::new(0.2 * next() - 0.1, 0.2 * next() - 0.1, 1.0).normalize();
            let want = brute(p, o, d);
            let got = m.first(o, d, 0.0, f64::INFINITY);
            assert_eq!(got.map(|h| h.0 as f32), want.first().map(|h| h.0));
            if let Some((_, slot)) = got {
                hit_rays += 1;
                // The slot names a triangle at that distance.
                assert!(want.iter().any(|h| h.0 == want[0].0 && h.1 == f32s(m.vertices(slot))));
            }
            let mut all = Vec::new();
            m.for_each_hit(o, d, 0.0, f64::INFINITY, |t, slot| {
                all.push((t as f32, f32s(m.vertices(slot))));
                false
            });
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.partial_cmp(&b.1).unwrap()));
            let mut want = want;
            want.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.partial_cmp(&b.1).unwrap()));
            assert_eq!(all, want);
            // Any hit: stopping at the first reported crossing.
            let mut any = 0;
            m.for_each_hit(o, d, 0.0, f64::INFINITY, |_, _| {
                any += 1;
                true
            });
            assert_eq!(any, want.len().min(1));
        }
        assert!(hit_rays > 100, "{hit_rays}");
    }

    #[test]
    fn every_triangle_is_reachable() {
        let p = soup(2000);
        for m in every_isa(Mesh::new(&p)) {
            every_triangle_reachable(&p, &m);
        }
    }

    fn every_triangle_reachable(p: &Polyhedron, m: &Mesh) {
        for face in &p.faces {
            let v = face.map(|i| p.vertices[i as usize]);
            let target = (v[0] + v[1] + v[2]) / 3.0;
            let o = target - DVec3::new(0.1, 0.2, 3.0);
            let d = target - o;
            let tri = f32s(v);
            let mut found = false;
            m.for_each_hit(o, d, 0.0, f64::INFINITY, |_, slot| {
                found |= f32s(m.vertices(slot)) == tri;
                false
            });
            assert!(found, "{face:?}");
        }
    }

    #[test]
    fn refine_lands_on_the_plane() {
        let m = Mesh::new(&octahedron());
        let (t, tri) = m.first(DVec3::new(0.1, 0.2, -3.0), DVec3::Z, 0.0, f64::INFINITY).unwrap();
        let p = m.refine(tri, DVec3::new(0.1, 0.2, -3.0 + t));
        let n = m.normal(tri).normalize();
        assert!((p - DVec3::new(0.0, 0.0, -1.0)).dot(n).abs() < 1e-15);
    }
}
