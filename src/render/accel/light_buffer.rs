//! The light buffer (Haines and Greenberg 1986, "The Light Buffer: A
//! Shadow-Testing Accelerator"): for each point light, a cube of direction
//! cells around it, each listing the objects that may lie in its
//! directions, nearest to the light first. A shadow ray then tests only the
//! objects of the cell its origin is seen in from the light, instead of
//! walking the scene structure (on the showcase a shadow ray cost 666
//! instructions through the scene BVH, see docs/performance.md).
//!
//! Why it is exact (never loses a blocker):
//! - every point of a shadow segment from `p` to the light's centre `c`
//!   lies on the ray from `c` through `p`, so any object the segment
//!   crosses has a point in that direction, and an object's world box
//!   projected from `c` onto a cube face is inside the bounding rectangle
//!   of its projected corners (when they are all in front of the face;
//!   otherwise the object is listed on the whole face);
//! - a segment to a point `t` of a sphere light of radius `rho` stays within
//!   `rho` of the segment from `c`: the point `x = t + s (p - t)` is within
//!   `(1 - s) rho` of `c + s (p - c)`, which lies in the direction of `p`. So
//!   boxes grown by `rho` cover soft shadows too;
//! - no point of either segment is farther from `c` than `|p - c| + rho`,
//!   so an object whose box is farther than that is not tested, and
//!   the lists are sorted by that distance;
//! - objects without finite bounds (planes, cylinders) enter clipped to a
//!   cube of half-size `reach` around the light: shadow segments that reach
//!   farther are sent to the scene structure instead, as are the rays of
//!   cells listing more than [`MAX_LISTED`] objects (where the scene tree
//!   prunes better than a list).

use super::{Aabb, Real};
use glam::DVec3;

/// A cell with more objects than this sends its shadow rays through the
/// scene structure.
pub const MAX_LISTED: usize = 24;

/// Marks a crowded cell's offset.
const CROWDED: u32 = 1 << 31;

/// Cells per face edge: finer for more objects, so that a cell lists few
/// (an object near the light covers many cells whatever the resolution),
/// and no more than `max_cells` over the six faces.
fn resolution(objects: usize, max_cells: usize) -> usize {
    let wanted = ((4.0 * (objects as f64).sqrt()).ceil() as usize).clamp(32, 256);
    wanted.min(((max_cells / 6) as f64).sqrt() as usize)
}

/// Fewer cells per face edge than this: no buffer (the light's shadow rays
/// walk the scene structure).
const MIN_RES: usize = 8;

/// The most cell listings a build may make, per cell: past that (objects
/// around or next to the light, covering most of its cells) the build
/// gives up rather than spend its time on cells that would be crowded.
const LISTINGS_PER_CELL: usize = 32;

/// One object of a cell's list (8 bytes: the cells a shadow ray reads are
/// scattered over the buffer, so its size is cache misses).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Entry {
    /// The caller's index of the object.
    pub object: u32,
    /// Distance from the light's centre to the object's (ungrown) box,
    /// rounded down.
    pub near: f32,
}

/// The objects a shadow segment may cross, nearest first; objects with
/// `near > within` are beyond every point of the segment.
#[derive(Clone, Copy, Debug)]
pub struct Blockers<'b> {
    pub entries: &'b [Entry],
    pub within: f64,
}

/// Why a light has an empty buffer (see [`LightBuffer::build`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Unbuilt {
    /// The cell budget allows fewer than [`MIN_RES`] cells per face edge.
    TooFewCells,
    /// The objects would be listed more than [`LISTINGS_PER_CELL`] times
    /// per cell.
    Crowded,
}

/// One light's cube of cells.
#[derive(Debug)]
pub struct LightBuffer {
    centre: DVec3,
    /// The light radius the boxes were grown by.
    rho: f64,
    /// Unbounded objects are clipped to the cube of this half-size around
    /// `centre`.
    reach: f64,
    res: usize,
    /// `res / 2` and `res - 1`, for the cell of an in-face coordinate.
    half_res: f64,
    last: f64,
    /// Cell `c` lists `entries[offsets[c]..offsets[c + 1]]` (each without
    /// the [`CROWDED`] bit, which marks a cell that lists nothing and
    /// sends its rays to the scene structure).
    offsets: Vec<u32>,
    entries: Vec<Entry>,
    /// Why there are no cells, when there are none.
    unbuilt: Option<Unbuilt>,
}

/// The face and in-face coordinates (each in [-1, 1]) of a direction: the
/// axis of its largest component `k` and its sign make the face, the next
/// two components (in the order `k + 1`, `k + 2`) over that one the
/// coordinates.
#[inline(always)]
fn face_of(d: DVec3) -> Option<(usize, f64, f64)> {
    let a = d.abs();
    let (k, w, p, q) = if a.x >= a.y && a.x >= a.z {
        (0, d.x, d.y, d.z)
    } else if a.y >= a.z {
        (1, d.y, d.z, d.x)
    } else {
        (2, d.z, d.x, d.y)
    };
    // 0 or NaN: no direction.
    if w.is_nan() || w == 0.0 {
        return None;
    }
    let inv = 1.0 / w.abs();
    Some((2 * k + (w < 0.0) as usize, p * inv, q * inv))
}

/// Slack on in-face coordinates for the rounding of a ray's projection
/// against its box's.
const PAD: f64 = 1e-9;

impl LightBuffer {
    /// Builds the buffer of a light at `centre` of radius `rho` over
    /// `objects`: each object's caller index and world box (an unbounded
    /// object's extent, clipped here to `reach`), with at most `max_cells`
    /// cells. An empty buffer (no cells: every look-up says "every
    /// object") when that allows fewer than [`MIN_RES`] cells per face
    /// edge or the objects would be listed more than [`LISTINGS_PER_CELL`]
    /// times per cell.
    pub fn build(
        centre: DVec3,
        rho: f64,
        reach: f64,
        objects: &[(u32, Aabb<f64>)],
        max_cells: usize,
    ) -> LightBuffer {
        let res = resolution(objects.len(), max_cells);
        let empty = |why| LightBuffer {
            centre,
            rho,
            reach,
            res: 0,
            half_res: 0.0,
            last: 0.0,
            offsets: Vec::new(),
            entries: Vec::new(),
            unbuilt: Some(why),
        };
        if res < MIN_RES {
            return empty(Unbuilt::TooFewCells);
        }
        let clip = Aabb {
            min: (centre - DVec3::splat(reach)).to_array(),
            max: (centre + DVec3::splat(reach)).to_array(),
        };
        let mut boxes: Vec<(Entry, Aabb<f64>)> = objects
            .iter()
            .map(|&(object, b)| {
                let mut b = b;
                for k in 0..3 {
                    b.min[k] = b.min[k].max(clip.min[k]);
                    b.max[k] = b.max[k].min(clip.max[k]);
                }
                (Entry { object, near: f32::from_f64_down(distance_to_box(centre, &b)) }, b)
            })
            .filter(|(_, b)| (0..3).all(|k| b.min[k] <= b.max[k]))
            .collect();
        boxes.sort_by(|a, b| a.0.near.total_cmp(&b.0.near).then(a.0.object.cmp(&b.0.object)));
        // Each object's cell rectangles: (face, columns, rows).
        let mut rects = Vec::new();
        let mut listings = 0;
        for (n, (_, b)) in boxes.iter().enumerate() {
            let grown = grow(b, rho);
            for face in 0..6 {
                if let Some([c0, c1, r0, r1]) = face_rect(&grown, centre, face, res) {
                    listings += (c1 - c0 + 1) * (r1 - r0 + 1);
                    rects.push((n, face, c0, c1, r0, r1));
                }
            }
            if listings > LISTINGS_PER_CELL * 6 * res * res {
                return empty(Unbuilt::Crowded);
            }
        }
        let mut counts = vec![0u32; 6 * res * res];
        for &(_, face, c0, c1, r0, r1) in &rects {
            for row in r0..=r1 {
                for col in c0..=c1 {
                    counts[(face * res + row) * res + col] += 1;
                }
            }
        }
        let mut offsets = Vec::with_capacity(counts.len() + 1);
        let mut start = 0u32;
        for n in counts.iter_mut() {
            if *n as usize > MAX_LISTED {
                offsets.push(start | CROWDED);
                *n = CROWDED;
            } else {
                offsets.push(start);
                // From here on, where the cell's next entry goes.
                (start, *n) = (start + *n, start);
            }
        }
        offsets.push(start);
        let mut entries = vec![Entry { object: 0, near: 0.0 }; start as usize];
        // Objects in order of distance, so every cell's list is sorted.
        for (n, face, c0, c1, r0, r1) in rects {
            for row in r0..=r1 {
                for col in c0..=c1 {
                    let next = &mut counts[(face * res + row) * res + col];
                    if *next != CROWDED {
                        entries[*next as usize] = boxes[n].0;
                        *next += 1;
                    }
                }
            }
        }
        LightBuffer {
            centre,
            rho,
            reach,
            res,
            half_res: res as f64 * 0.5,
            last: (res - 1) as f64,
            offsets,
            entries,
            unbuilt: None,
        }
    }

    /// The objects a shadow segment from `from`, `distance` from the
    /// light's centre, to a point within `radius` of the centre may cross; `None` when the buffer cannot say
    /// (a crowded cell, a segment longer than the clipping, a light larger
    /// than the boxes were grown for, or `from` at the centre): then every
    /// object must be considered.
    #[inline(always)]
    pub fn blockers(&self, from: DVec3, distance: f64, radius: f64) -> Option<Blockers<'_>> {
        // (An empty buffer has no offsets: its look-up fails at them.)
        if radius > self.rho {
            return None;
        }
        let within = (distance + radius) * (1.0 + 1e-9);
        // Negated, so that a NaN distance fails too, in one comparison.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(within < self.reach) {
            return None;
        }
        let (face, u, v) = face_of(from - self.centre)?;
        let cell = (face * self.res + self.index(v)) * self.res + self.index(u);
        let (start, end) = self.offsets.get(cell..cell + 2).map(|o| (o[0], o[1]))?;
        if start & CROWDED != 0 {
            return None;
        }
        let entries = self.entries.get(start as usize..(end & !CROWDED) as usize)?;
        Some(Blockers { entries, within })
    }

    /// The cell column (or row) of an in-face coordinate, clamped to the
    /// face.
    #[inline(always)]
    fn index(&self, u: f64) -> usize {
        cell_index(u, self.half_res, self.last)
    }

    /// Cells per face edge and entries over all cells (for the render
    /// plan).
    pub fn size(&self) -> (usize, usize) {
        (self.res, self.entries.len())
    }

    /// Why the buffer answers nothing, if it does not (see
    /// [`LightBuffer::build`]).
    pub fn unbuilt(&self) -> Option<Unbuilt> {
        self.unbuilt
    }

    /// Whether the buffer answers at all.
    pub fn is_built(&self) -> bool {
        self.unbuilt.is_none()
    }
}

/// The column (or row) of in-face coordinate `u` on a face of `2 half_res`
/// cells per edge (`last` the last one's index), clamped to the face (a
/// NaN to its last cell).
#[inline(always)]
fn cell_index(u: f64, half_res: f64, last: f64) -> usize {
    let x = (u + 1.0) * half_res;
    // Written so that a NaN takes the `else` of both comparisons.
    let x = if x < last { x } else { last };
    let x = if x > 0.0 { x } else { 0.0 };
    // SAFETY: `x` is in `[0, last]` and `last` < 256, so it fits an `i32`.
    unsafe { x.to_int_unchecked::<i32>() as usize }
}

fn distance_to_box(p: DVec3, b: &Aabb<f64>) -> f64 {
    let lo = DVec3::from_array(b.min) - p;
    let hi = p - DVec3::from_array(b.max);
    lo.max(hi).max(DVec3::ZERO).length()
}

fn grow(b: &Aabb<f64>, by: f64) -> Aabb<f64> {
    Aabb { min: b.min.map(|x| x - by), max: b.max.map(|x| x + by) }
}

/// The cells of `face` that the box may be seen in from `centre`: columns
/// `c0..=c1`, rows `r0..=r1`; `None` when no direction of the box falls on
/// the face.
///
/// A direction on the face of axis `k` has its `k` component (away from
/// the centre) at least as large as the other two, so the box's points on
/// the face are at least as far along `k` as the box is from the centre
/// along those two: the box is clipped there first, which keeps a box
/// beside the light (straddling the face's base plane) off most of the
/// face.
fn face_rect(b: &Aabb<f64>, centre: DVec3, face: usize, res: usize) -> Option<[usize; 4]> {
    let (k, sign) = (face / 2, if face % 2 == 0 { 1.0 } else { -1.0 });
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    let c = centre.to_array();
    let gap = |a: usize| (b.min[a] - c[a]).max(c[a] - b.max[a]).max(0.0);
    let m = gap(i).max(gap(j));
    // The box's extent along k, measured away from the centre, clipped.
    let (w0, w1) =
        if sign > 0.0 { (b.min[k] - c[k], b.max[k] - c[k]) } else { (c[k] - b.max[k], c[k] - b.min[k]) };
    let w0 = w0.max(m);
    if w0 > w1 || w1 <= 0.0 {
        return None;
    }
    if w0 <= 0.0 {
        // The box spans the face's axis through the centre.
        return Some([0, res - 1, 0, res - 1]);
    }
    let (mut u0, mut u1, mut v0, mut v1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for w in [w0, w1] {
        for ci in [b.min[i] - c[i], b.max[i] - c[i]] {
            let u = ci / w;
            (u0, u1) = (u0.min(u), u1.max(u));
        }
        for cj in [b.min[j] - c[j], b.max[j] - c[j]] {
            let v = cj / w;
            (v0, v1) = (v0.min(v), v1.max(v));
        }
    }
    let index = |u: f64| cell_index(u, res as f64 * 0.5, (res - 1) as f64);
    let clamp = |u: f64| u.clamp(-1.0, 1.0);
    let ([u0, u1], [v0, v1]) = ([u0 - PAD, u1 + PAD].map(clamp), [v0 - PAD, v1 + PAD].map(clamp));
    Some([index(u0), index(u1), index(v0), index(v1)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sampling::Rng;

    fn cube(c: DVec3, h: f64) -> Aabb<f64> {
        Aabb { min: (c - DVec3::splat(h)).to_array(), max: (c + DVec3::splat(h)).to_array() }
    }

    /// Whether the segment from `a` to `b` crosses the box (slab test).
    fn crosses(b: &Aabb<f64>, a: DVec3, e: DVec3) -> bool {
        let d = e - a;
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for k in 0..3 {
            if d[k] == 0.0 {
                if a[k] < b.min[k] || a[k] > b.max[k] {
                    return false;
                }
                continue;
            }
            let (p, q) = ((b.min[k] - a[k]) / d[k], (b.max[k] - a[k]) / d[k]);
            t0 = t0.max(p.min(q));
            t1 = t1.min(p.max(q));
        }
        t0 <= t1
    }

    /// Every box a segment crosses is listed in its cell (or the cell
    /// defers), for hard and soft shadows, with boxes around, beside and
    /// containing the light.
    #[test]
    fn a_cell_lists_every_box_its_segments_cross() {
        let mut rng = Rng::new(7, 0, 0);
        let mut next = || rng.next_f32() as f64;
        let centre = DVec3::new(0.3, 2.0, -0.5);
        let mut objects: Vec<(u32, Aabb<f64>)> = (0..60)
            .map(|i| {
                let c = DVec3::new(next() * 8.0 - 4.0, next() * 8.0 - 4.0, next() * 8.0 - 4.0);
                (i, cube(c, 0.05 + 0.6 * next()))
            })
            .collect();
        objects.push((60, cube(centre, 0.1)));
        // An unbounded slab (a floor), clipped by the buffer.
        objects.push((
            61,
            Aabb {
                min: [f64::NEG_INFINITY, -3.0, f64::NEG_INFINITY],
                max: [f64::INFINITY, -2.9, f64::INFINITY],
            },
        ));
        for rho in [0.0, 0.4] {
            let lb = LightBuffer::build(centre, rho, 100.0, &objects, 1 << 22);
            let (mut listed, mut deferred) = (0, 0);
            for _ in 0..20000 {
                let p = DVec3::new(next() * 12.0 - 6.0, next() * 12.0 - 6.0, next() * 12.0 - 6.0);
                let (x, y) = crate::render::sampling::concentric_disk(next(), next());
                let t = centre + rho * DVec3::new(x, y, next() * 2.0 - 1.0).clamp_length_max(1.0);
                let Some(b) = lb.blockers(p, (p - centre).length(), rho) else {
                    deferred += 1;
                    continue;
                };
                listed += 1;
                assert!(b.entries.windows(2).all(|w| w[0].near <= w[1].near));
                for (object, bx) in &objects {
                    if crosses(bx, p, t) {
                        let e = b.entries.iter().find(|e| e.object == *object);
                        assert!(
                            e.is_some_and(|e| e.near as f64 <= b.within),
                            "object {object} missing at {p} (rho {rho})"
                        );
                    }
                }
            }
            assert!(listed > 10 * deferred, "{listed} listed, {deferred} deferred");
        }
    }

    /// Boxes around the light cover every cell: past the listing budget
    /// the build gives up, and so it does with too few cells allowed;
    /// either way every look-up defers.
    #[test]
    fn a_build_past_its_budgets_is_empty_and_defers() {
        let nested: Vec<(u32, Aabb<f64>)> =
            (0..200).map(|i| (i, cube(DVec3::ZERO, 1.0 + i as f64))).collect();
        let p = DVec3::new(500.0, 1.0, 2.0);
        let around = LightBuffer::build(DVec3::ZERO, 0.0, 1e4, &nested, 1 << 22);
        assert!(around.unbuilt() == Some(Unbuilt::Crowded) && around.blockers(p, p.length(), 0.0).is_none());
        let few = LightBuffer::build(DVec3::ZERO, 0.0, 1e4, &nested[..1], 6 * 7 * 7);
        assert!(few.unbuilt() == Some(Unbuilt::TooFewCells) && few.blockers(p, p.length(), 0.0).is_none());
        let enough = LightBuffer::build(DVec3::ZERO, 0.0, 1e4, &nested[..1], 6 * 8 * 8);
        assert!(enough.is_built() && enough.size().0 == 8);
    }

    #[test]
    fn segments_beyond_the_clipping_and_larger_lights_defer() {
        let lb = LightBuffer::build(DVec3::ZERO, 0.1, 10.0, &[(0, cube(DVec3::X, 0.2))], 1 << 22);
        assert!(lb.blockers(DVec3::new(5.0, 0.0, 0.0), (DVec3::new(5.0, 0.0, 0.0)).length(), 0.0).is_some());
        assert!(
            lb.blockers(DVec3::new(20.0, 0.0, 0.0), (DVec3::new(20.0, 0.0, 0.0)).length(), 0.0).is_none()
        );
        assert!(lb.blockers(DVec3::new(5.0, 0.0, 0.0), (DVec3::new(5.0, 0.0, 0.0)).length(), 0.2).is_none());
        assert!(lb.blockers(DVec3::ZERO, (DVec3::ZERO).length(), 0.0).is_none());
        // The box is on the +x face only.
        assert_eq!(
            lb.blockers(DVec3::new(5.0, 0.0, 0.0), (DVec3::new(5.0, 0.0, 0.0)).length(), 0.0)
                .unwrap()
                .entries
                .len(),
            1
        );
        assert_eq!(
            lb.blockers(DVec3::new(-5.0, 0.0, 0.0), (DVec3::new(-5.0, 0.0, 0.0)).length(), 0.0)
                .unwrap()
                .entries
                .len(),
            0
        );
    }
}
