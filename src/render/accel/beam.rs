//! Pixel beams: the pyramid from the eye through one pixel's rectangle of
//! the view window, which holds every pinhole primary ray of that pixel
//! (its anti-aliasing samples, jittered or not, stay inside the pixel).
//!
//! A refined pixel traces many rays through the same few objects, and each
//! ray's closest-hit walk descends the scene structure from its root again.
//! A beam query ([`BeamQuery`]) walks the structure once per pixel instead
//! (any [`BeamTree`]: the octree, the scene BVH), nearest first and only as
//! far as the pixel's rays need,
//! and hands each ray the objects the beam may meet in order of their
//! distance from the eye, so a ray stops at the first object that lies
//! beyond its nearest hit.
//!
//! Both tests here are conservative (they never drop a box a ray of the
//! pixel meets): the side test keeps a relative slack far larger than the
//! rounding of the planes, the rays and the boxes, and the distance bound is
//! shrunk by more than its rounding.

use super::Aabb;
use super::octree::Mailbox;
use super::simd::{F64x2x2, Lanes};
use crate::render::geometry::polyhedron::Isa;
use glam::DVec3;
use std::ops::Add;

/// Relative slack of the side test and of the distance bound: rounding
/// moves a computed ray, plane or distance by about 1e-16 of the
/// coordinates' magnitude; this is 1e-9.
const SLACK: f64 = 1e-9;

/// The pyramid with apex `apex` bounded by four planes through it: a point
/// `x` is inside where `n_k . x >= n_k . apex` for every plane `k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beam {
    pub apex: DVec3,
    /// The planes' inward normals.
    normals: [[f64; 3]; 4],
    /// Per plane and axis, the row (`3 side + axis`, as in boxes side by
    /// side: minima, then maxima) of a box's corner farthest along the
    /// normal: the maximum where the normal's component is >= 0.
    rows: [[usize; 3]; 4],
    /// Per plane: `n_k . apex` less the slack a box may lie outside the
    /// plane by and still be kept, for boxes within `reach` of the origin
    /// (see [`Beam::new`]).
    thresholds: [f64; 4],
}

impl Beam {
    /// The beam from `apex` through the convex quadrilateral `corners`
    /// (in order around it, either way round), for boxes whose coordinates
    /// are at most `reach` in magnitude; `None` where the apex lies in the
    /// quadrilateral's plane or a value is not finite.
    pub fn new(apex: DVec3, corners: [DVec3; 4], reach: f64) -> Option<Beam> {
        let centre = corners.iter().fold(DVec3::ZERO, |s, &c| s + 0.25 * c);
        let normals: [DVec3; 4] = std::array::from_fn(|k| {
            let n = (corners[k] - apex).cross(corners[(k + 1) % 4] - apex);
            // Inward: towards the quadrilateral's centre.
            if n.dot(centre - apex) >= 0.0 { n } else { -n }
        });
        // The products `n . x` of the test carry an error of about 1e-16
        // of `|n| |x|`, and so does `n . apex`.
        let scale = reach + apex.abs().max_element();
        let thresholds = normals.map(|n| n.dot(apex) - SLACK * n.length() * scale);
        let inside =
            normals.iter().all(|n| n.dot(centre - apex) > 0.0) && thresholds.iter().all(|t| t.is_finite());
        inside.then_some(Beam {
            apex,
            normals: normals.map(|n| n.to_array()),
            rows: normals.map(|n| std::array::from_fn(|a| if n[a] >= 0.0 { 3 + a } else { a })),
            thresholds,
        })
    }

    /// Whether the box may hold a point of the beam (false only when the
    /// whole box lies outside one of the four planes).
    pub fn may_meet(&self, b: &Aabb<f64>) -> bool {
        self.may_meet_lanes::<F64x2x2>(&splat_rows(b)) & 1 == 1
    }

    /// [`Beam::may_meet`] on four boxes side by side: bit `j` set where box
    /// `j` may meet the beam.
    #[inline(always)]
    pub fn may_meet_lanes<L: Lanes<4, f64> + Add<Output = L>>(&self, boxes: &impl BoxRows) -> u32 {
        let mut keep = 0b1111;
        for k in 0..4 {
            let [x, y, z] = self.rows[k];
            let n = self.normals[k];
            let far = boxes.row::<L>(x) * L::splat(n[0])
                + boxes.row::<L>(y) * L::splat(n[1])
                + boxes.row::<L>(z) * L::splat(n[2]);
            keep &= L::splat(self.thresholds[k]).le_mask(far);
        }
        keep
    }

    /// A lower bound on the distance from the apex to any point of the box
    /// (0 with the apex inside): no ray from the apex with a unit direction
    /// meets the box before this parameter.
    pub fn distance_bound(&self, b: &Aabb<f64>) -> f64 {
        self.distance_bounds::<F64x2x2>(&splat_rows(b))[0]
    }

    /// The boxes' distances from the apex along `axis` (0 where the apex
    /// lies between their planes).
    #[inline(always)]
    fn gap<L: Lanes<4, f64>>(&self, boxes: &impl BoxRows, axis: usize) -> L {
        let apex = L::splat(self.apex[axis]);
        (boxes.row::<L>(axis) - apex).max(apex - boxes.row::<L>(3 + axis)).max(L::splat(0.0))
    }

    /// [`Beam::distance_bound`] of four boxes side by side.
    #[inline(always)]
    pub fn distance_bounds<L: Lanes<4, f64> + Add<Output = L>>(&self, boxes: &impl BoxRows) -> [f64; 4] {
        // Written out, not as closures: in the AVX2 build they stayed calls.
        let (x, y, z) = (self.gap::<L>(boxes, 0), self.gap::<L>(boxes, 1), self.gap::<L>(boxes, 2));
        let mut bounds = (x * x + y * y + z * z).to_array();
        for b in &mut bounds {
            let d = b.sqrt();
            *b = if d > 0.0 { d * (1.0 - SLACK) } else { 0.0 };
        }
        bounds
    }
}

/// Four boxes side by side, as the scene structures store them: six rows
/// `3 side + axis` (minima, then maxima) of four lanes, a box per lane.
pub trait BoxRows {
    /// Row `r` (`r < 6`) in lanes `L`.
    fn row<L: Lanes<4, f64>>(&self, r: usize) -> L;
}

impl BoxRows for [[f64; 4]; 6] {
    #[inline(always)]
    fn row<L: Lanes<4, f64>>(&self, r: usize) -> L {
        debug_assert!(r < 6);
        // SAFETY: the beam asks for rows below 6 only (`Beam::rows`).
        L::load(unsafe { self.get_unchecked(r) })
    }
}

impl BoxRows for [[f32; 4]; 6] {
    #[inline(always)]
    fn row<L: Lanes<4, f64>>(&self, r: usize) -> L {
        debug_assert!(r < 6);
        // SAFETY: as for `f64` rows.
        L::load_f32(unsafe { self.get_unchecked(r) })
    }
}

/// One box in every lane.
fn splat_rows(b: &Aabb<f64>) -> [[f64; 4]; 6] {
    std::array::from_fn(|r| [if r < 3 { b.min[r] } else { b.max[r - 3] }; 4])
}

/// A scene structure a beam query can walk: cells `(index, count)`, as
/// the structure's walks name them.
pub trait BeamTree {
    /// The number of objects a query stamps ([`BeamCells::first_meeting`]):
    /// 0 for a structure that holds each object in one cell only.
    fn stamped_objects(&self) -> usize;
    /// The largest magnitude of a coordinate of any box in the structure.
    fn reach(&self) -> f64;
    /// The root cell and its distance bound, unless the beam misses it.
    fn beam_root(&self, beam: &Beam) -> Option<(f64, (u32, u32))>;
    /// Opens `cell`: its child cells the beam may meet into
    /// [`BeamCells::wait`], its objects into [`BeamCells::found`]; box
    /// tests in lanes `L` (the caller's choice of instruction set).
    fn beam_open<L: Lanes<4, f64> + Add<Output = L>>(
        &self,
        beam: &Beam,
        cell: (u32, u32),
        cells: &mut BeamCells,
    );
}

/// What a [`BeamTree`] fills when it opens a cell.
#[derive(Clone, Debug, Default)]
pub struct BeamCells {
    /// `(bound, index, count)`: the cells not opened yet, nearest last (a
    /// sorted vector: a pixel's beam keeps a dozen or so waiting, where a
    /// binary heap's sifting cost more than moving them).
    waiting: Vec<(f64, u32, u32)>,
    /// `(bound, object)`, bounds non-decreasing.
    found: Vec<(f64, u32)>,
    /// Which objects this query has met (for structures that list an
    /// object in several cells): its own, as the rays it serves shade in
    /// between and their walks stamp the tree's.
    met: Mailbox,
}

impl BeamCells {
    /// A cell the beam may meet, not before `bound`.
    #[inline(always)]
    pub fn wait(&mut self, bound: f64, cell: (u32, u32)) {
        let at = self.waiting.partition_point(|&(b, _, _)| b > bound);
        self.waiting.insert(at, (bound, cell.0, cell.1));
    }

    /// An object the beam may meet, not before `bound`: at its place by
    /// bound, which is never before the objects the current ray has
    /// visited (those have bounds below the nearest waiting cell's, and
    /// this one's cell was that cell).
    #[inline(always)]
    pub fn found(&mut self, bound: f64, object: u32) {
        let at = self.found.partition_point(|&(f, _)| f <= bound);
        self.found.insert(at, (bound, object));
    }

    /// Whether this query meets `object` for the first time (and marks it).
    #[inline(always)]
    pub fn first_meeting(&mut self, object: u32) -> bool {
        self.met.first_meeting(object)
    }
}

/// Per-thread state of a beam query: the cells of the structure the beam
/// may meet that no ray of it has needed yet, and the objects found so far.
#[derive(Clone, Debug)]
pub struct BeamQuery {
    cells: BeamCells,
    /// The build cells are opened in.
    isa: Isa,
}

impl Default for BeamQuery {
    fn default() -> BeamQuery {
        BeamQuery { cells: BeamCells::default(), isa: Isa::Baseline }
    }
}

impl BeamQuery {
    /// Starts the query over `tree` of the beam from `apex` through the
    /// quadrilateral `corners` ([`Beam::new`], for the tree's boxes), its
    /// cells opened in the build `isa` (one the CPU runs); costs nothing
    /// until a ray asks ([`BeamQuery::closest`]). The beam, unless there is
    /// none.
    pub fn begin(
        &mut self,
        tree: &impl BeamTree,
        apex: DVec3,
        corners: [DVec3; 4],
        isa: Isa,
    ) -> Option<Beam> {
        let beam = Beam::new(apex, corners, tree.reach())?;
        self.isa = isa;
        let c = &mut self.cells;
        c.waiting.clear();
        c.found.clear();
        c.met.begin(tree.stamped_objects());
        if let Some((bound, root)) = tree.beam_root(&beam) {
            c.wait(bound, root);
        }
        Some(beam)
    }

    /// For a ray from the beam's apex with a unit direction inside the
    /// beam: `visit(object, &mut t_max)`, which may shrink `t_max`, for
    /// every object the beam may meet whose distance bound is below `t_max`,
    /// once each, nearest bound first; so every object the ray meets in
    /// `(0, t_max)` is visited. Cells are opened only as far as the rays so
    /// far have needed: what they held stays in the query for the next ray.
    #[inline(always)]
    pub fn closest(
        &mut self,
        tree: &impl BeamTree,
        beam: &Beam,
        mut t_max: f64,
        mut visit: impl FnMut(u32, &mut f64),
    ) {
        let mut next = 0;
        loop {
            let c = &mut self.cells;
            let cell = c.waiting.last().map_or(f64::INFINITY, |&(bound, _, _)| bound);
            while let Some(&(bound, object)) = c.found.get(next) {
                // (Bounds are never NaN.)
                if bound >= t_max.min(cell) {
                    break;
                }
                visit(object, &mut t_max);
                next += 1;
            }
            // Negated, so that a NaN `t_max` stops too.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(cell < t_max) {
                return;
            }
            self.open_nearest(tree, beam);
        }
    }

    /// Opens the nearest waiting cell. A call of its own (once per cell a
    /// pixel's rays need, not per ray), so the rays' loop over the found
    /// objects keeps its registers.
    #[inline(never)]
    fn open_nearest(&mut self, tree: &impl BeamTree, beam: &Beam) {
        let Some((_, index, count)) = self.cells.waiting.pop() else { return };
        match self.isa {
            Isa::Baseline => tree.beam_open::<F64x2x2>(beam, (index, count), &mut self.cells),
            // SAFETY: `Isa::Avx2` is only chosen where the CPU has AVX2.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { open_avx2(tree, beam, (index, count), &mut self.cells) },
        }
    }
}

/// [`BeamTree::beam_open`] compiled with AVX2, in one AVX register of lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn open_avx2(tree: &impl BeamTree, beam: &Beam, cell: (u32, u32), cells: &mut BeamCells) {
    tree.beam_open::<super::simd::F64x4>(beam, cell, cells);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sampling::Rng;

    fn unit_beam() -> Beam {
        // From the origin through the square [-1, 1]² at z = -1.
        let c = |x: f64, y: f64| DVec3::new(x, y, -1.0);
        Beam::new(DVec3::ZERO, [c(-1.0, -1.0), c(1.0, -1.0), c(1.0, 1.0), c(-1.0, 1.0)], 10.0).unwrap()
    }

    fn cube(c: DVec3, h: f64) -> Aabb<f64> {
        Aabb { min: (c - DVec3::splat(h)).to_array(), max: (c + DVec3::splat(h)).to_array() }
    }

    #[test]
    fn boxes_inside_outside_and_behind() {
        let beam = unit_beam();
        assert!(beam.may_meet(&cube(DVec3::new(0.0, 0.0, -5.0), 0.1)));
        // Beside the pyramid, above it, behind the apex.
        assert!(!beam.may_meet(&cube(DVec3::new(3.0, 0.0, -1.0), 0.5)));
        assert!(!beam.may_meet(&cube(DVec3::new(0.0, 4.0, -2.0), 0.5)));
        assert!(!beam.may_meet(&cube(DVec3::new(0.0, 0.0, 5.0), 1.0)));
        // Straddling a side plane; around the apex.
        assert!(beam.may_meet(&cube(DVec3::new(2.0, 0.0, -1.5), 0.6)));
        assert!(beam.may_meet(&cube(DVec3::ZERO, 0.1)));
        assert_eq!(beam.distance_bound(&cube(DVec3::ZERO, 0.1)), 0.0);
        let d = beam.distance_bound(&cube(DVec3::new(0.0, 0.0, -5.0), 1.0));
        assert!(d <= 4.0 && d > 4.0 * (1.0 - 1e-8));
    }

    #[test]
    fn corners_in_either_order_make_the_same_beam() {
        let c = |x: f64, y: f64| DVec3::new(x, y, -1.0);
        let reversed =
            Beam::new(DVec3::ZERO, [c(-1.0, 1.0), c(1.0, 1.0), c(1.0, -1.0), c(-1.0, -1.0)], 10.0).unwrap();
        let beam = unit_beam();
        let mut rng = Rng::new(3, 0, 0);
        for _ in 0..1000 {
            let mut r = || 6.0 * rng.next_f64() - 3.0;
            let b = cube(DVec3::new(r(), r(), r()), 0.3);
            assert_eq!(beam.may_meet(&b), reversed.may_meet(&b));
        }
        // The apex in the corners' plane.
        assert!(
            Beam::new(c(0.0, 0.0), [c(-1.0, -1.0), c(1.0, -1.0), c(1.0, 1.0), c(-1.0, 1.0)], 10.0).is_none()
        );
    }

    /// Every box that a ray through the quadrilateral meets is kept, and
    /// the ray meets it no nearer than the bound: rays aimed at random
    /// points of the square (its edges and corners included), boxes around
    /// random points of those rays, some of them tiny and far away.
    #[test]
    fn boxes_met_by_a_ray_through_the_pixel_are_kept() {
        let mut rng = Rng::new(7, 0, 0);
        let apex = DVec3::new(1e3, -2e3, 5e2);
        let (corner, across, down) =
            (apex + DVec3::new(-0.01, 0.01, -1.0), DVec3::new(0.02, 0.0, 0.0), DVec3::new(0.0, -0.02, 0.0));
        let beam =
            Beam::new(apex, [corner, corner + across, corner + across + down, corner + down], 1e5).unwrap();
        let edges = [0.0, 1.0, 0.5, 1e-12, 1.0 - 1e-12];
        for n in 0..20_000 {
            let pick = |rng: &mut Rng| {
                if n % 4 == 0 { edges[(rng.next_u64() % 5) as usize] } else { rng.next_f64() }
            };
            let (s, t) = (pick(&mut rng), pick(&mut rng));
            let d = (corner + s * across + t * down - apex).normalize();
            let along = 10f64.powf(6.0 * rng.next_f64() - 2.0);
            let h = along * 10f64.powf(-6.0 * rng.next_f64() - 3.0);
            let b = cube(apex + along * d, h);
            assert!(beam.may_meet(&b), "{s} {t} {along} {h}");
            assert!(beam.distance_bound(&b) <= along, "{s} {t} {along} {h}");
        }
    }
}
