//! The octree of the format's effects block: objects go by their bounding
//! boxes into an octree of cubes, split in eight while a node holds more
//! than "max objects per leaf" (within a depth limit, and only while a split
//! separates the objects, see [`Octree::build`]); an object overlapping
//! several leaves is listed in each. Each node keeps the box around its
//! objects within its cell, and the tree every object's box. Unbounded
//! objects are not in it (the world tests them separately).
//!
//! Traversal is the parametric algorithm of Revelles, Ureña and Lastra
//! (2000, "An efficient parametric algorithm for octree traversal"): the
//! ray's crossing times of a node's three mid-planes, together with the
//! node's entry and exit times, give the children the ray crosses in order,
//! with no box test per child. The ray is mirrored so that every direction
//! component is non-negative (the child index is flipped back by a mask),
//! which leaves one rule for every ray. A node's interval is first clipped
//! to its object box, so its children are only those the ray crosses
//! there. It runs iteratively, nearer nodes first (the nearest child next,
//! the others over a stack), and stops once the next node starts beyond the
//! current `t_max`, so closest-hit queries stay ordered.
//!
//! An object listed in several leaves is handed to the caller once per ray
//! (a [`Mailbox`] of per-object ray stamps), and only if the ray crosses its
//! box: for closest hit a second test could not find anything new (the
//! first one already searched the whole interval, and `t_max` only
//! shrinks), and any-hit (shadow) queries must not attenuate twice.

use super::Real;
use super::bvh::{Aabb, BoxRay};

/// Levels below the root at most.
pub const MAX_DEPTH: u32 = 8;

/// A ray crosses at most four of a node's children, the nearest of which
/// is visited without the stack, so each level pushes at most three: the
/// most a traversal stack ever holds.
const STACK_SIZE: usize = 3 * MAX_DEPTH as usize + 3;

/// Objects are put in every cell their box comes within this fraction of
/// the root's size of: traversal computes a cell's entry and exit times with
/// rounding, and an object touching a cell boundary must not fall between
/// the two cells.
const CELL_MARGIN: f64 = 1e-9;

/// One cache line per node: a visit reads nothing else (the leaf's object
/// list aside).
#[derive(Clone, Debug, PartialEq)]
#[repr(C, align(64))]
struct OctNode {
    /// The cube's centre: where the mid-planes are.
    mid: [f64; 3],
    /// The box around the node's objects within its cell, rounded outwards
    /// to `f32` (a ray through the empty part of a cell skips the subtree
    /// or the object tests; a box a little too large only costs a test).
    content_min: [f32; 3],
    content_max: [f32; 3],
    /// Index of the first of eight consecutive children; 0 for a leaf.
    first_child: u32,
    /// A leaf's objects: `items[start..start + len]`.
    start: u32,
    len: u32,
    /// Bit c set where child c is not an empty leaf (the traversal skips
    /// the others without loading them).
    occupied: u8,
}

impl OctNode {
    fn new(mid: [f64; 3]) -> OctNode {
        OctNode {
            mid,
            content_min: [f32::INFINITY; 3],
            content_max: [f32::NEG_INFINITY; 3],
            first_child: 0,
            start: 0,
            len: 0,
            occupied: 0,
        }
    }

    fn is_leaf(&self) -> bool {
        self.first_child == 0
    }
}

/// An object's box rounded outwards to `f32`: tested before the object
/// itself, it spares the exact test (a division and a square root for a
/// sphere) for most objects of a leaf the ray passes beside. Kept once per
/// object, not per leaf entry: an object straddling many leaves would
/// otherwise multiply it.
#[derive(Clone, Debug, PartialEq)]
struct ObjectBox {
    min: [f32; 3],
    max: [f32; 3],
}

impl ObjectBox {
    fn new(b: &Aabb<f64>) -> ObjectBox {
        ObjectBox { min: b.min.map(f32::from_f64_down), max: b.max.map(f32::from_f64_up) }
    }

    /// The BVH's conservative slab test ([`Aabb::hit`], which never misses
    /// a box the ray touches), on this box.
    #[inline(always)]
    fn crossed_by(&self, ray: &BoxRay<f64>, t_min: f64, t_max: f64) -> bool {
        Aabb { min: self.min.map(f64::from), max: self.max.map(f64::from) }.hit(ray, t_min, t_max).is_some()
    }
}

/// An octree over object boxes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Octree {
    nodes: Vec<OctNode>,
    /// Leaf contents (input indices), each leaf's contiguous.
    items: Vec<u32>,
    /// Per input object (the size a [`Mailbox`] needs).
    boxes: Vec<ObjectBox>,
}

/// Per-thread state of octree queries: which objects the current query
/// has already handed out (the query's stamp per object, a new stamp per
/// query, so starting a query costs nothing and checking an object is one
/// load), and the traversal stack, kept here so that a query neither
/// allocates nor sets up a stack of its own.
#[derive(Clone, Debug, Default)]
pub struct Mailbox {
    stamps: Vec<u32>,
    current: u32,
    stack: Vec<Pending>,
}

impl Mailbox {
    fn begin(&mut self, objects: usize) {
        if self.stamps.len() < objects {
            self.stamps.resize(objects, 0);
            self.stack.reserve(STACK_SIZE);
        }
        self.current = self.current.wrapping_add(1);
        if self.current == 0 {
            // After 2^32 queries old stamps could match again.
            self.stamps.fill(0);
            self.current = 1;
        }
    }
}

fn overlaps(a: &Aabb<f64>, b: &Aabb<f64>, margin: f64) -> bool {
    (0..3).all(|k| a.min[k] <= b.max[k] + margin && b.min[k] <= a.max[k] + margin)
}

/// A node waiting to be visited, with the times the ray enters and leaves
/// it.
#[derive(Clone, Copy, Debug)]
struct Pending {
    node: u32,
    enter: f64,
    exit: f64,
}

/// Stands in for an infinite inverse direction component (a zero or
/// subnormal component): every time stays a finite product or a clean
/// +-inf, never 0 * inf, i.e. the traversal is exact for a ray whose
/// component is +-1e-300 instead, which crosses the same cells (objects
/// touching a cell boundary are listed on both sides).
const HUGE_INVERSE: f64 = 1e300;

/// `f64::max` and `min` without their NaN rules (a single instruction each;
/// no time here is NaN, see [`HUGE_INVERSE`]).
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

#[inline(always)]
fn smaller(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

impl Octree {
    /// Builds over `boxes` with at most `max_per_leaf` objects per leaf
    /// where the depth limit allows and the objects do not straddle the
    /// octants: a node stays a leaf when splitting it would leave each
    /// octant, on average, with 7/8 or more of its objects.
    pub fn build(boxes: &[Aabb<f64>], max_per_leaf: usize) -> Octree {
        let mut tree = Octree { boxes: boxes.iter().map(ObjectBox::new).collect(), ..Octree::default() };
        if boxes.is_empty() {
            return tree;
        }
        let mut root = Aabb::EMPTY;
        for b in boxes.iter().filter(|b| !b.is_empty()) {
            root.grow(b);
        }
        if root.is_empty() {
            root = Aabb { min: [0.0; 3], max: [0.0; 3] };
        }
        // A cube around everything, so the octants stay cubes, with its
        // lower corner at the objects' lower corner: along an axis where
        // the objects span less than the cube (a flat layer of objects),
        // they then stay inside the lower cells down to the level whose
        // cells are about as wide as the objects' extent, where a centred
        // cube would cut every one of them with its first mid-plane and
        // list it in two layers of leaves.
        let size = (0..3).map(|k| root.max[k] - root.min[k]).fold(0.0, f64::max);
        let half = 0.5 * size * (1.0 + 1e-9) + 1e-300;
        let low: [f64; 3] = std::array::from_fn(|k| root.min[k] - 1e-9 * half);
        let cube = Aabb { min: low, max: low.map(|l| l + 2.0 * half) };
        let centre = low.map(|l| l + half);
        tree.nodes.push(OctNode::new(centre));
        let all: Vec<u32> = (0..boxes.len() as u32).filter(|&i| !boxes[i as usize].is_empty()).collect();
        let margin = CELL_MARGIN * 2.0 * half;
        tree.fill(0, cube, all, boxes, max_per_leaf.max(1), margin, 0);
        tree
    }

    #[allow(clippy::too_many_arguments)]
    fn fill(
        &mut self,
        node: usize,
        cube: Aabb<f64>,
        items: Vec<u32>,
        boxes: &[Aabb<f64>],
        max: usize,
        margin: f64,
        depth: u32,
    ) {
        let mut content = Aabb::EMPTY;
        for &i in &items {
            content.grow(&boxes[i as usize]);
        }
        let n = &mut self.nodes[node];
        n.content_min =
            std::array::from_fn(|k| f32::from_f64_down((content.min[k] - margin).max(cube.min[k] - margin)));
        n.content_max =
            std::array::from_fn(|k| f32::from_f64_up((content.max[k] + margin).min(cube.max[k] + margin)));
        let make_leaf = |tree: &mut Octree, items: Vec<u32>| {
            tree.nodes[node].start = tree.items.len() as u32;
            tree.nodes[node].len = items.len() as u32;
            tree.items.extend(items);
        };
        if items.len() <= max || depth >= MAX_DEPTH {
            return make_leaf(self, items);
        }
        let mid = self.nodes[node].mid;
        let children: Vec<(Aabb<f64>, Vec<u32>)> = (0..8)
            .map(|c| {
                let pick = |k: usize, bit: usize| {
                    if c & bit == 0 { (cube.min[k], mid[k]) } else { (mid[k], cube.max[k]) }
                };
                let (x, y, z) = (pick(0, 1), pick(1, 2), pick(2, 4));
                let cb = Aabb { min: [x.0, y.0, z.0], max: [x.1, y.1, z.1] };
                let inside =
                    items.iter().copied().filter(|&i| overlaps(&cb, &boxes[i as usize], margin)).collect();
                (cb, inside)
            })
            .collect();
        // A split that leaves each octant, on average, with 7/8 or more of
        // the node's objects (most of them straddle every octant) hardly
        // shortens any ray's list, and repeated down to the depth limit it
        // multiplies the nodes by up to eight per level: stop here.
        let listed: usize = children.iter().map(|(_, inside)| inside.len()).sum();
        if listed >= 7 * items.len() {
            return make_leaf(self, items);
        }
        let first = self.nodes.len();
        self.nodes[node].first_child = first as u32;
        self.nodes[node].occupied =
            children.iter().enumerate().fold(0, |m, (c, (_, inside))| m | ((!inside.is_empty() as u8) << c));
        for (cb, _) in &children {
            let centre = std::array::from_fn(|k| 0.5 * (cb.min[k] + cb.max[k]));
            self.nodes.push(OctNode::new(centre));
        }
        for (c, (cb, inside)) in children.into_iter().enumerate() {
            self.fill(first + c, cb, inside, boxes, max, margin, depth + 1);
        }
    }

    /// Number of nodes (for statistics).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Visits, once each, the objects of the leaves the ray crosses in
    /// `(t_min, t_max)`, nearer leaves first; `visit(object, &mut t_max)`
    /// may shrink `t_max` and returns `true` to stop. `mailbox` is the
    /// calling thread's (any one will do; it is only reused to save
    /// allocating per ray).
    pub fn traverse(
        &self,
        ray: &BoxRay<f64>,
        t_min: f64,
        t_max: f64,
        mailbox: &mut Mailbox,
        mut visit: impl FnMut(u32, &mut f64) -> bool,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        mailbox.begin(self.boxes.len());
        let Mailbox { stamps, current, stack } = mailbox;
        let current = *current;
        stack.clear();
        let mut t_max = t_max;
        let inv: [f64; 3] = ray.inv_d.map(|v| if v.is_finite() { v } else { HUGE_INVERSE.copysign(v) });
        let o = ray.o;
        // In the mirrored frame every direction component is non-negative,
        // so a node's "near" child along an axis is the low one; `flip`
        // maps mirrored child indices back.
        let flip = (0..3).fold(0usize, |f, k| f | (((inv[k] < 0.0) as usize) << k));
        // The root's interval is the query's: the root's object box clips
        // it like every node's. The nearest child crossed is visited next
        // without going through the stack.
        let mut next = Some(Pending { node: 0, enter: t_min, exit: t_max });
        while let Some(Pending { node, enter, exit }) = next.take().or_else(|| stack.pop()) {
            if enter > t_max {
                // Everything still on the stack starts later still.
                break;
            }
            // Where the ray crosses the cell only through its empty part
            // (outside the box around its objects), the subtree or the
            // leaf's object tests are skipped.
            let n = &self.nodes[node as usize];
            let (mut enter, mut exit) = (enter, smaller(exit, t_max));
            for k in 0..3 {
                let (a, c) =
                    ((n.content_min[k] as f64 - o[k]) * inv[k], (n.content_max[k] as f64 - o[k]) * inv[k]);
                enter = larger(enter, smaller(a, c));
                exit = smaller(exit, larger(a, c));
            }
            if enter > exit {
                continue;
            }
            // From here on the interval is the part of the cell's inside
            // the object box: the children are only the ones the ray
            // crosses there, and theirs the parts of it inside them.
            if n.is_leaf() {
                for &i in &self.items[n.start as usize..(n.start + n.len) as usize] {
                    // An object is stamped when first met whether or not the
                    // ray crosses its box: the test over `(t_min, t_max)`
                    // fails again in any later leaf, as `t_max` only shrinks.
                    let stamp = &mut stamps[i as usize];
                    if *stamp != current {
                        *stamp = current;
                        if self.boxes[i as usize].crossed_by(ray, t_min, t_max) && visit(i, &mut t_max) {
                            return;
                        }
                    }
                }
                continue;
            }
            // The mid-plane crossings. The first child crossed lies beyond
            // every mid-plane crossed before the node is entered; the ray
            // moves to the next child at each crossing inside
            // `[enter, exit)`. The children are generated from the last
            // one back, so that the stack pops them nearest first.
            let tm: [f64; 3] = std::array::from_fn(|k| (n.mid[k] - o[k]) * inv[k]);
            let first = (0..3).fold(0usize, |c, k| c | (((tm[k] < enter) as usize) << k));
            let crossed = (0..3).fold(0usize, |c, k| c | (((tm[k] >= enter && tm[k] < exit) as usize) << k));
            let mut axes = [0usize, 1, 2];
            // The interval inside the object box mostly crosses one
            // mid-plane or none; only two or three need sorting by time.
            if crossed & crossed.wrapping_sub(1) != 0 {
                if tm[axes[0]] < tm[axes[1]] {
                    axes.swap(0, 1);
                }
                if tm[axes[1]] < tm[axes[2]] {
                    axes.swap(1, 2);
                }
                if tm[axes[0]] < tm[axes[1]] {
                    axes.swap(0, 1);
                }
            }
            let mut child = first | crossed;
            let mut until = exit;
            for &k in &axes {
                if crossed >> k & 1 == 1 {
                    let real = child ^ flip;
                    if n.occupied >> real & 1 == 1 {
                        stack.push(Pending { node: n.first_child + real as u32, enter: tm[k], exit: until });
                    }
                    child ^= 1 << k;
                    until = tm[k];
                }
            }
            let real = first ^ flip;
            if n.occupied >> real & 1 == 1 {
                next = Some(Pending { node: n.first_child + real as u32, enter, exit: until });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leaves_hold_at_most_max_and_rays_find_every_box() {
        let boxes: Vec<Aabb<f64>> = (0..500)
            .map(|i| {
                let c = [(i % 10) as f64, ((i / 10) % 10) as f64, (i / 100) as f64];
                Aabb { min: c.map(|x| x - 0.2), max: c.map(|x| x + 0.2) }
            })
            .collect();
        let tree = Octree::build(&boxes, 4);
        assert!(tree.len() > 8);
        // The boxes do not overlap, so no leaf above the depth limit holds
        // more than four.
        assert!(tree.nodes.iter().all(|n| !n.is_leaf() || n.len <= 4));
        let ray = BoxRay::new([-1.0, 3.05, 2.05], [1.0, 0.0, 0.0]);
        let mut seen = Vec::new();
        tree.traverse(&ray, 0.0, f64::INFINITY, &mut Mailbox::default(), |i, _| {
            seen.push(i);
            false
        });
        seen.sort();
        seen.dedup();
        // Every box the ray crosses (those at y = 3, z = 2) is visited, and
        // the traversal stays near the ray (a small fraction of all boxes).
        let crossed: Vec<u32> = (0..10).map(|x| 200 + 30 + x).collect();
        assert!(crossed.iter().all(|c| seen.contains(c)), "{seen:?}");
        assert!(seen.len() < 40, "{} boxes visited", seen.len());
    }

    /// The renderer's own generator as a fixed, reproducible stream for
    /// the random cases.
    struct Stream(crate::render::sampling::Rng);

    impl Stream {
        fn new(seed: u64) -> Stream {
            Stream(crate::render::sampling::Rng::new(seed, 0, 0))
        }

        fn next(&mut self) -> u64 {
            self.0.next_u64()
        }

        fn unit(&mut self) -> f64 {
            self.0.next_f64()
        }

        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
    }

    /// Random boxes: many small ones, some large and some long and thin
    /// (which straddle many cells).
    fn random_boxes(stream: &mut Stream, count: usize) -> Vec<Aabb<f64>> {
        (0..count)
            .map(|i| {
                let size: [f64; 3] = match i % 10 {
                    0 => [stream.range(2.0, 6.0); 3],
                    1 => [stream.range(4.0, 9.0), 0.05, 0.05],
                    _ => std::array::from_fn(|_| stream.range(0.05, 0.6)),
                };
                let min: [f64; 3] = std::array::from_fn(|k| stream.range(-5.0, 5.0 - size[k]));
                Aabb { min, max: std::array::from_fn(|k| min[k] + size[k]) }
            })
            .collect()
    }

    /// The exact part of the line `o + t d` inside `b`, as a time interval,
    /// with zero direction components handled by position alone.
    fn line_in_box(o: [f64; 3], d: [f64; 3], b: &Aabb<f64>) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..3 {
            if d[k] == 0.0 {
                if o[k] < b.min[k] || o[k] > b.max[k] {
                    return None;
                }
            } else {
                let (a, c) = ((b.min[k] - o[k]) / d[k], (b.max[k] - o[k]) / d[k]);
                t0 = t0.max(a.min(c));
                t1 = t1.min(a.max(c));
            }
        }
        (t0 <= t1).then_some((t0, t1))
    }

    /// A box as a solid object: the first crossing of its surface in
    /// `(t_min, t_max)`.
    fn first_crossing(o: [f64; 3], d: [f64; 3], b: &Aabb<f64>, t_min: f64, t_max: f64) -> Option<f64> {
        let (t0, t1) = line_in_box(o, d, b)?;
        [t0, t1].into_iter().find(|&t| t > t_min && t < t_max)
    }

    /// Random rays: origins outside and inside the root, some exactly on
    /// one of the tree's mid-planes; directions with zero (and negative
    /// zero) components among them.
    fn random_rays(stream: &mut Stream, tree: &Octree, count: usize) -> Vec<([f64; 3], [f64; 3])> {
        (0..count)
            .map(|i| {
                let spread = if i % 2 == 0 { 5.0 } else { 9.0 };
                let mut o: [f64; 3] = std::array::from_fn(|_| stream.range(-spread, spread));
                if i % 3 == 0 {
                    let node = &tree.nodes[stream.next() as usize % tree.nodes.len()];
                    let k = stream.next() as usize % 3;
                    o[k] = node.mid[k];
                }
                let mut d: [f64; 3] = std::array::from_fn(|_| stream.range(-1.0, 1.0));
                match i % 7 {
                    0 => d[i % 3] = 0.0,
                    1 => d[i % 3] = -0.0,
                    2 => {
                        d[i % 3] = 0.0;
                        d[(i + 1) % 3] = -0.0;
                    }
                    _ => {}
                }
                if d == [0.0; 3] {
                    d[2] = 1.0;
                }
                (o, d)
            })
            .collect()
    }

    #[test]
    fn closest_hit_equals_brute_force_on_random_rays() {
        let mut stream = Stream::new(7);
        let mut mailbox = Mailbox::default();
        for (boxes, max_per_leaf) in [(60, 1), (400, 4), (400, 8), (1500, 3)] {
            let boxes = random_boxes(&mut stream, boxes);
            let tree = Octree::build(&boxes, max_per_leaf);
            for (o, d) in random_rays(&mut stream, &tree, 3000) {
                let ray = BoxRay::new(o, d);
                let t_min = if stream.unit() < 0.5 { 0.0 } else { stream.range(-2.0, 4.0) };
                let brute = boxes
                    .iter()
                    .enumerate()
                    .filter_map(|(i, b)| Some((first_crossing(o, d, b, t_min, f64::INFINITY)?, i as u32)))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                let mut found: Option<(f64, u32)> = None;
                tree.traverse(&ray, t_min, f64::INFINITY, &mut mailbox, |i, t_max| {
                    if let Some(t) = first_crossing(o, d, &boxes[i as usize], t_min, *t_max) {
                        *t_max = t;
                        found = Some((t, i));
                    }
                    false
                });
                assert_eq!(found.map(|f| f.0), brute.map(|b| b.0), "ray {o:?} + t {d:?}, t_min {t_min}");
            }
        }
    }

    #[test]
    fn any_hit_visits_every_crossed_object_once() {
        let mut stream = Stream::new(11);
        let mut mailbox = Mailbox::default();
        for (boxes, max_per_leaf) in [(300, 2), (1000, 8)] {
            let boxes = random_boxes(&mut stream, boxes);
            let tree = Octree::build(&boxes, max_per_leaf);
            for (o, d) in random_rays(&mut stream, &tree, 3000) {
                let ray = BoxRay::new(o, d);
                let t_max = if stream.unit() < 0.3 { f64::INFINITY } else { stream.range(0.5, 20.0) };
                let mut visits = Vec::new();
                tree.traverse(&ray, 0.0, t_max, &mut mailbox, |i, _| {
                    visits.push(i);
                    false
                });
                let mut distinct = visits.clone();
                distinct.sort_unstable();
                distinct.dedup();
                assert_eq!(distinct.len(), visits.len(), "an object visited twice: {visits:?}");
                // Every box the open segment (0, t_max) passes through.
                for (i, b) in boxes.iter().enumerate() {
                    if let Some((t0, t1)) = line_in_box(o, d, b)
                        && t1 > 0.0
                        && t0 < t_max
                    {
                        assert!(
                            distinct.binary_search(&(i as u32)).is_ok(),
                            "box {i} ({t0}..{t1}) not visited by ray {o:?} + t {d:?} up to {t_max}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_depth_limit_holds_where_leaves_cannot_be_split() {
        // Twenty copies of one point (away from every mid-plane): every
        // split keeps them together, so only the depth limit ends the
        // splitting.
        let point = [0.123456, 0.0371, 0.2987];
        let mut boxes = vec![Aabb { min: point, max: point }; 20];
        boxes.push(Aabb { min: [-4.0; 3], max: [-3.9; 3] });
        boxes.push(Aabb { min: [4.0; 3], max: [4.1; 3] });
        let tree = Octree::build(&boxes, 2);
        fn depth(tree: &Octree, node: usize) -> u32 {
            let n = &tree.nodes[node];
            if n.is_leaf() {
                0
            } else {
                1 + (0..8).map(|c| depth(tree, n.first_child as usize + c)).max().unwrap()
            }
        }
        assert_eq!(depth(&tree, 0), MAX_DEPTH);
        let full = tree.nodes.iter().filter(|n| n.is_leaf() && n.len == 20).count();
        assert_eq!(full, 1);
        let ray = BoxRay::new([point[0], point[1], -10.0], [0.0, 0.0, 1.0]);
        let mut visits = Vec::new();
        tree.traverse(&ray, 0.0, f64::INFINITY, &mut Mailbox::default(), |i, _| {
            visits.push(i);
            false
        });
        assert_eq!(visits, (0..20).collect::<Vec<u32>>());
    }

    #[test]
    fn objects_straddling_every_octant_are_not_split_further() {
        // Fifty boxes around the centre, each in all eight octants, and two
        // small ones in far corners: a split would leave each octant with
        // nearly all fifty, so the root stays a leaf.
        let mut stream = Stream::new(3);
        let mut boxes: Vec<Aabb<f64>> = (0..50)
            .map(|_| {
                let r = stream.range(0.5, 1.5);
                Aabb { min: [-r; 3], max: [r; 3] }
            })
            .collect();
        boxes.push(Aabb { min: [-4.0; 3], max: [-3.9; 3] });
        boxes.push(Aabb { min: [3.9; 3], max: [4.0; 3] });
        let tree = Octree::build(&boxes, 8);
        assert_eq!(tree.len(), 1);
        let ray = BoxRay::new([-10.0, 0.1, 0.2], [1.0, 0.0, 0.0]);
        let mut visits = Vec::new();
        tree.traverse(&ray, 0.0, f64::INFINITY, &mut Mailbox::default(), |i, _| {
            visits.push(i);
            false
        });
        // The fifty central boxes; the corner ones share the leaf but the
        // ray passes beside their boxes.
        assert_eq!(visits, (0..50).collect::<Vec<u32>>());
    }
}
