//! A flat binary BVH built with binned SAH splits (Wald 2007, "On fast
//! construction of SAH-based bounding volume hierarchies"; the layout of
//! pbrt-v4's `BVHAggregate`).
//!
//! Layout invariants:
//! - all nodes live in one `Vec`, in depth-first order; an interior node's
//!   first child is the next node, its second child is `offset`;
//! - a leaf covers primitives `offset .. offset + count` of the *leaf order*
//!   ([`Bvh::order`] maps a leaf-order position back to the input index), so
//!   callers store their primitives in that order and a leaf reads
//!   contiguous memory;
//! - the depth is bounded (SAH splits up to [`MAX_SAH_DEPTH`], median splits
//!   below), so traversal uses a fixed stack and never allocates.
//!
//! Construction is parallel over subtrees (rayon `join`) and, at the top
//! levels, over the binning passes; the result does not depend on the
//! number of threads (every decision depends only on the data).

// Axis loops index several arrays in step; iterators would hide that.
#![allow(clippy::needless_range_loop)]

use super::{Real, fmax, fmin};
use rayon::prelude::*;

/// An axis-aligned box; empty when `min > max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb<R> {
    pub min: [R; 3],
    pub max: [R; 3],
}

impl<R: Real> Aabb<R> {
    pub const EMPTY: Aabb<R> = Aabb { min: [R::INFINITY; 3], max: [R::NEG_INFINITY; 3] };

    #[inline(always)]
    pub fn grow(&mut self, other: &Aabb<R>) {
        for a in 0..3 {
            self.min[a] = fmin(self.min[a], other.min[a]);
            self.max[a] = fmax(self.max[a], other.max[a]);
        }
    }

    #[inline(always)]
    pub fn grow_point(&mut self, p: [R; 3]) {
        for a in 0..3 {
            self.min[a] = fmin(self.min[a], p[a]);
            self.max[a] = fmax(self.max[a], p[a]);
        }
    }

    /// The slab test of [`Node::hit`] on this box: the entry distance when
    /// the ray may cross it within `(t_min, t_max)` (it never misses a box
    /// the ray touches). Infinite sides are fine: a box unbounded along an
    /// axis only tests the other slabs.
    #[inline(always)]
    pub fn hit(&self, r: &BoxRay<R>, t_min: R, t_max: R) -> Option<R> {
        Node::from_box(self).hit(r, t_min, t_max)
    }

    pub fn is_empty(&self) -> bool {
        !(self.min[0] <= self.max[0] && self.min[1] <= self.max[1] && self.min[2] <= self.max[2])
    }

    /// Half the surface area (the SAH only compares ratios); 0 when empty.
    #[inline(always)]
    pub fn half_area(&self) -> R {
        if self.is_empty() {
            return R::ZERO;
        }
        let dx = self.max[0] - self.min[0];
        let dy = self.max[1] - self.min[1];
        let dz = self.max[2] - self.min[2];
        dx * dy + dy * dz + dz * dx
    }

    /// Twice the centre (the binning only needs it up to a factor).
    #[inline(always)]
    fn centroid2(&self) -> [R; 3] {
        [self.min[0] + self.max[0], self.min[1] + self.max[1], self.min[2] + self.max[2]]
    }
}

/// A node: a box, and either two children or a run of primitives.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct Node<R> {
    /// `bounds[0]` is the minimum corner, `bounds[1]` the maximum, so the
    /// slab test can pick the near plane by the ray's direction sign.
    pub bounds: [[R; 3]; 2],
    /// Interior: index of the second child. Leaf: first primitive.
    pub offset: u32,
    /// Number of primitives; 0 for an interior node.
    pub count: u16,
    /// Interior: the split axis, used to visit the nearer child first.
    pub axis: u16,
}

impl<R: Real> Node<R> {
    /// A box alone, for its slab test ([`Node::hit`]); kept as a node where
    /// the same box is tested by many rays, so that no ray copies it into
    /// one.
    pub fn from_box(b: &Aabb<R>) -> Node<R> {
        Node::leaf(b, 0, 1)
    }

    fn leaf(b: &Aabb<R>, first: usize, count: usize) -> Node<R> {
        Node { bounds: [b.min, b.max], offset: first as u32, count: count as u16, axis: 0 }
    }

    fn interior(b: &Aabb<R>, second: usize, axis: usize) -> Node<R> {
        Node { bounds: [b.min, b.max], offset: second as u32, count: 0, axis: axis as u16 }
    }

    pub fn aabb(&self) -> Aabb<R> {
        Aabb { min: self.bounds[0], max: self.bounds[1] }
    }

    /// The robust slab test (Williams et al. 2005; the far distance widened
    /// by 2 gamma(3) as in Ize 2013, so rounding never loses a box the ray
    /// passes through). A NaN from `0 * inf` (origin on a slab plane of a
    /// parallel ray) is ignored by `fmin`/`fmax`, which errs towards a hit.
    #[inline(always)]
    pub fn hit(&self, r: &BoxRay<R>, t_min: R, t_max: R) -> Option<R> {
        let b = &self.bounds;
        let nx = r.neg[0] & 1;
        let ny = r.neg[1] & 1;
        let nz = r.neg[2] & 1;
        let tx0 = (b[nx][0] - r.o[0]) * r.inv_d[0];
        let tx1 = (b[1 - nx][0] - r.o[0]) * r.inv_d[0];
        let ty0 = (b[ny][1] - r.o[1]) * r.inv_d[1];
        let ty1 = (b[1 - ny][1] - r.o[1]) * r.inv_d[1];
        let tz0 = (b[nz][2] - r.o[2]) * r.inv_d[2];
        let tz1 = (b[1 - nz][2] - r.o[2]) * r.inv_d[2];
        let near = fmax(tx0, fmax(ty0, fmax(tz0, t_min)));
        let far = fmin(tx1, fmin(ty1, tz1));
        // Widen away from zero; written so an infinite `far` (a parallel
        // ray outside the slab) stays infinite instead of becoming NaN.
        let widened =
            if far >= R::ZERO { far * (R::ONE + R::SLAB_SLACK) } else { far * (R::ONE - R::SLAB_SLACK) };
        let far = fmin(widened, t_max);
        if near <= far { Some(near) } else { None }
    }
}

/// The per-ray data of the slab test, computed once per ray.
#[derive(Clone, Copy, Debug)]
pub struct BoxRay<R> {
    pub o: [R; 3],
    pub inv_d: [R; 3],
    /// 1 where the direction component is negative (the near plane is the
    /// box's maximum on that axis).
    pub neg: [usize; 3],
}

impl<R: Real> BoxRay<R> {
    pub fn new(o: [R; 3], d: [R; 3]) -> BoxRay<R> {
        let inv_d = [R::ONE / d[0], R::ONE / d[1], R::ONE / d[2]];
        // The sign from the inverse, not from d: a component of -0.0 has
        // inverse -inf, and its near plane is the box's maximum.
        BoxRay {
            o,
            inv_d,
            neg: [
                (inv_d[0] < R::ZERO) as usize,
                (inv_d[1] < R::ZERO) as usize,
                (inv_d[2] < R::ZERO) as usize,
            ],
        }
    }

    /// The direction's octant: bit `k` set where component `k` is negative
    /// (as in `neg`).
    #[inline(always)]
    pub fn octant(&self) -> usize {
        self.neg[0] & 1 | (self.neg[1] & 1) << 1 | (self.neg[2] & 1) << 2
    }
}

/// SAH splits stop at this depth; deeper nodes split at the median, so the
/// depth stays below `MAX_SAH_DEPTH + 32` and fits [`STACK_SIZE`].
pub const MAX_SAH_DEPTH: u32 = 64;
/// The traversal stack (far children waiting); depth is bounded above.
pub const STACK_SIZE: usize = 128;
/// How large leaves may grow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Leaves {
    /// At most this many primitives per leaf.
    pub max: usize,
    /// Nodes of at most this many primitives become leaves without
    /// evaluating splits.
    pub unsplit: usize,
}

impl Leaves {
    /// For triangles: binning nodes of four or fewer costs more build time
    /// than the slightly better leaves save in traversal.
    pub const MESH: Leaves = Leaves { max: 8, unsplit: 4 };
    /// One primitive per leaf, for trees collapsed into a wide BVH whose
    /// primitives cost far more than a box test: every object then has its
    /// own box in a node's SIMD test instead of being tested because a
    /// leaf-mate's box was hit.
    pub const SINGLE: Leaves = Leaves { max: 1, unsplit: 1 };
}

/// At most this many primitives per leaf, whatever the [`Leaves`].
pub const MAX_LEAF: usize = Leaves::MESH.max;
const BINS: usize = 16;
/// The cost of a box test relative to one primitive test, for the SAH.
const TRAVERSAL_COST: f64 = 1.0;
/// Subtrees with at least this many primitives are built as separate rayon
/// tasks.
const PAR_SUBTREE: usize = 32 * 1024;
/// Binning passes over at least this many primitives run in parallel.
const PAR_BINNING: usize = 128 * 1024;
const CHUNK: usize = 16 * 1024;

/// A bounding volume hierarchy over primitives given by their boxes.
#[derive(Clone, Debug, Default)]
pub struct Bvh<R> {
    pub nodes: Vec<Node<R>>,
    /// Leaf order: `order[i]` is the input index of the i-th primitive in
    /// leaf order.
    pub order: Vec<u32>,
}

#[derive(Clone, Copy)]
struct PrimRef<R> {
    b: Aabb<R>,
    index: u32,
}

/// The bins of one axis.
#[derive(Clone, Copy)]
struct Bins<R> {
    b: [Aabb<R>; BINS],
    n: [u32; BINS],
}

impl<R: Real> Bins<R> {
    fn new() -> Bins<R> {
        Bins { b: [Aabb::EMPTY; BINS], n: [0; BINS] }
    }

    fn merge(mut self, other: Bins<R>) -> Bins<R> {
        for k in 0..BINS {
            self.b[k].grow(&other.b[k]);
            self.n[k] += other.n[k];
        }
        self
    }
}

/// How the centroids map to bins on one node, along one axis.
#[derive(Clone, Copy)]
struct Binning<R> {
    axis: usize,
    cmin: R,
    scale: R,
}

impl<R: Real> Binning<R> {
    #[inline(always)]
    fn bin(&self, c: &[R; 3]) -> usize {
        let k = fmax((c[self.axis] - self.cmin) * self.scale, R::ZERO).to_usize();
        k.min(BINS - 1)
    }
}

impl<R: Real> Bvh<R> {
    /// Builds over the given boxes with [`Leaves::MESH`]. Empty boxes
    /// (degenerate input) are kept as primitives but never hit. Runs on the
    /// current rayon pool.
    pub fn build(boxes: &[Aabb<R>]) -> Bvh<R> {
        Bvh::build_with(boxes, Leaves::MESH)
    }

    /// [`Bvh::build`] with the given leaf sizes.
    pub fn build_with(boxes: &[Aabb<R>], leaves: Leaves) -> Bvh<R> {
        assert!(1 <= leaves.unsplit && leaves.unsplit <= leaves.max && leaves.max <= MAX_LEAF);
        if boxes.is_empty() {
            return Bvh { nodes: Vec::new(), order: Vec::new() };
        }
        let mut refs: Vec<PrimRef<R>> =
            boxes.par_iter().enumerate().map(|(i, b)| PrimRef { b: *b, index: i as u32 }).collect();
        let bounds = bounds_of(&refs);
        let nodes = build_par(&mut refs, bounds, 0, 0, leaves);
        let order = refs.par_iter().map(|r| r.index).collect();
        Bvh { nodes, order }
    }

    /// The root box (empty for an empty hierarchy).
    pub fn bounds(&self) -> Aabb<R> {
        self.nodes.first().map_or(Aabb::EMPTY, Node::aabb)
    }

    /// Visits the leaves the ray may hit in `(t_min, t_max)`, nearer child
    /// first. `leaf(first, end, &mut t_max)` tests primitives `first..end`
    /// in leaf order, may shrink `t_max` (closest-hit) and returns `true` to
    /// stop the traversal (any-hit). Rays walk the wide trees collapsed from
    /// this one; this walk is the reference their tests compare with.
    #[cfg(test)]
    pub fn traverse<F>(&self, ray: &BoxRay<R>, t_min: R, mut t_max: R, mut leaf: F)
    where
        F: FnMut(usize, usize, &mut R) -> bool,
    {
        if self.nodes.is_empty() {
            return;
        }
        // Written before read (below `sp`): no zeroing per ray, which was a
        // memset of 512 bytes on every scene-level traversal.
        use std::mem::MaybeUninit;
        let mut stack: [MaybeUninit<u32>; STACK_SIZE] = [const { MaybeUninit::uninit() }; STACK_SIZE];
        let mut sp = 0usize;
        let mut index = 0usize;
        loop {
            let node = &self.nodes[index];
            if node.hit(ray, t_min, t_max).is_some() {
                if node.count > 0 {
                    let first = node.offset as usize;
                    if leaf(first, first + node.count as usize, &mut t_max) {
                        return;
                    }
                } else {
                    // Visit the child on the near side of the split first.
                    let (near, far) = if ray.neg[node.axis as usize] == 1 {
                        (node.offset as usize, index + 1)
                    } else {
                        (index + 1, node.offset as usize)
                    };
                    stack[sp] = MaybeUninit::new(far as u32);
                    sp += 1;
                    index = near;
                    continue;
                }
            }
            if sp == 0 {
                return;
            }
            sp -= 1;
            // SAFETY: every slot below `sp` was written by the push above.
            index = unsafe { stack[sp].assume_init() } as usize;
        }
    }

    /// The depth of the deepest leaf (root = 1); for tests and statistics.
    pub fn depth(&self) -> usize {
        fn rec<R: Real>(nodes: &[Node<R>], i: usize) -> usize {
            let n = &nodes[i];
            if n.count > 0 { 1 } else { 1 + rec(nodes, i + 1).max(rec(nodes, n.offset as usize)) }
        }
        if self.nodes.is_empty() { 0 } else { rec(&self.nodes, 0) }
    }
}

fn bounds_of<R: Real>(refs: &[PrimRef<R>]) -> (Aabb<R>, Aabb<R>) {
    let one = |refs: &[PrimRef<R>]| {
        let mut b = Aabb::EMPTY;
        let mut c = Aabb::EMPTY;
        for r in refs {
            b.grow(&r.b);
            if !r.b.is_empty() {
                c.grow_point(r.b.centroid2());
            }
        }
        (b, c)
    };
    if refs.len() >= PAR_BINNING {
        refs.par_chunks(CHUNK).map(one).reduce(
            || (Aabb::EMPTY, Aabb::EMPTY),
            |(mut b0, mut c0), (b1, c1)| {
                b0.grow(&b1);
                c0.grow(&c1);
                (b0, c0)
            },
        )
    } else {
        one(refs)
    }
}

fn bin_all<R: Real>(refs: &[PrimRef<R>], binning: &Binning<R>) -> Bins<R> {
    let one = |refs: &[PrimRef<R>]| {
        let mut bins = Bins::new();
        for r in refs {
            let k = binning.bin(&r.b.centroid2());
            bins.b[k].grow(&r.b);
            bins.n[k] += 1;
        }
        bins
    };
    if refs.len() >= PAR_BINNING {
        refs.par_chunks(CHUNK).map(one).reduce(Bins::new, Bins::merge)
    } else {
        one(refs)
    }
}

/// The bounds of a subset of primitives and of their (doubled) centroids.
type Bounds<R> = (Aabb<R>, Aabb<R>);

/// A split: the position, the axis, and the bounds of the two sides.
type Split<R> = Option<(usize, usize, [Bounds<R>; 2])>;

/// Decides how to split `refs` (reordering it), given their bounds: `None`
/// for a leaf. The partition pass also computes both sides' bounds, so a
/// child never makes a separate pass for its own.
fn split<R: Real>(
    refs: &mut [PrimRef<R>],
    (bounds, cbounds): Bounds<R>,
    depth: u32,
    leaves: Leaves,
) -> Split<R> {
    let n = refs.len();
    let max_leaf = leaves.max;
    if n <= leaves.unsplit {
        return None;
    }
    let ext =
        [cbounds.max[0] - cbounds.min[0], cbounds.max[1] - cbounds.min[1], cbounds.max[2] - cbounds.min[2]];
    let widest = (0..3).fold(0, |best, a| if ext[a] > ext[best] { a } else { best });
    let halves = |refs: &[PrimRef<R>], mid: usize, axis: usize| {
        let (l, r) = refs.split_at(mid);
        Some((mid, axis, [bounds_of(l), bounds_of(r)]))
    };
    let median = |refs: &mut [PrimRef<R>], axis: usize| {
        let mid = n / 2;
        refs.select_nth_unstable_by(mid, |x, y| {
            let (cx, cy) = (x.b.centroid2()[axis], y.b.centroid2()[axis]);
            cx.partial_cmp(&cy).unwrap_or(std::cmp::Ordering::Equal)
        });
        halves(refs, mid, axis)
    };
    // All centroids in one point (or an empty subset): SAH cannot separate.
    if ext[widest].partial_cmp(&R::ZERO) != Some(std::cmp::Ordering::Greater) {
        return if n <= max_leaf { None } else { halves(refs, n / 2, widest) };
    }
    if depth >= MAX_SAH_DEPTH {
        return if n <= max_leaf { None } else { median(refs, widest) };
    }
    // Bin along the widest centroid axis only (as pbrt-v4 does): a third of
    // the binning work of trying all three, for a tree of nearly the same
    // quality on meshes.
    let axis = widest;
    let scale = R::from_f64(BINS as f64 * (1.0 - 1e-6)) / ext[axis];
    let binning = Binning { axis, cmin: cbounds.min[axis], scale };
    let bins = bin_all(refs, &binning);

    // Sweep: cost of splitting after bin k.
    let mut best = (f64::INFINITY, 0usize);
    let mut right_cost = [0.0f64; BINS];
    let mut acc = Aabb::EMPTY;
    let mut count = 0u32;
    for k in (1..BINS).rev() {
        acc.grow(&bins.b[k]);
        count += bins.n[k];
        right_cost[k] = acc.half_area().to_f64() * count as f64;
    }
    let mut acc = Aabb::EMPTY;
    let mut count = 0u32;
    for k in 0..BINS - 1 {
        acc.grow(&bins.b[k]);
        count += bins.n[k];
        let cost = acc.half_area().to_f64() * count as f64 + right_cost[k + 1];
        if count > 0 && (count as usize) < n && cost < best.0 {
            best = (cost, k);
        }
    }
    let area = bounds.half_area().to_f64();
    let (cost, k) = best;
    if cost == f64::INFINITY {
        return if n <= max_leaf { None } else { median(refs, widest) };
    }
    let split_cost = TRAVERSAL_COST + if area > 0.0 { cost / area } else { n as f64 };
    if n <= max_leaf && (n as f64) <= split_cost {
        return None;
    }
    // Partition in place (bins 0..=k to the left), growing each side's
    // bounds as its elements are classified (each exactly once).
    let mut sides = [(Aabb::EMPTY, Aabb::EMPTY), (Aabb::EMPTY, Aabb::EMPTY)];
    let mut i = 0;
    let mut j = n;
    while i < j {
        let c = refs[i].b.centroid2();
        let side = (binning.bin(&c) > k) as usize;
        sides[side].0.grow(&refs[i].b);
        if !refs[i].b.is_empty() {
            sides[side].1.grow_point(c);
        }
        if side == 0 {
            i += 1;
        } else {
            j -= 1;
            refs.swap(i, j);
        }
    }
    if i == 0 || i == n {
        return median(refs, axis);
    }
    Some((i, axis, sides))
}

fn build_seq<R: Real>(
    refs: &mut [PrimRef<R>],
    bounds: Bounds<R>,
    base: usize,
    depth: u32,
    leaves: Leaves,
    nodes: &mut Vec<Node<R>>,
) {
    let me = nodes.len();
    nodes.push(Node::leaf(&bounds.0, base, refs.len()));
    if let Some((mid, axis, [lb, rb])) = split(refs, bounds, depth, leaves) {
        let (left, right) = refs.split_at_mut(mid);
        build_seq(left, lb, base, depth + 1, leaves, nodes);
        let second = nodes.len();
        build_seq(right, rb, base + mid, depth + 1, leaves, nodes);
        nodes[me] = Node::interior(&bounds.0, second, axis);
    }
}

fn build_par<R: Real>(
    refs: &mut [PrimRef<R>],
    bounds: Bounds<R>,
    base: usize,
    depth: u32,
    leaves: Leaves,
) -> Vec<Node<R>> {
    let n = refs.len();
    if n < PAR_SUBTREE {
        let mut nodes = Vec::with_capacity(n);
        build_seq(refs, bounds, base, depth, leaves, &mut nodes);
        return nodes;
    }
    let Some((mid, axis, [lb, rb])) = split(refs, bounds, depth, leaves) else {
        return vec![Node::leaf(&bounds.0, base, n)];
    };
    let (left, right) = refs.split_at_mut(mid);
    let (lv, rv) = rayon::join(
        || build_par(left, lb, base, depth + 1, leaves),
        || build_par(right, rb, base + mid, depth + 1, leaves),
    );
    let second = 1 + lv.len();
    let mut nodes = Vec::with_capacity(1 + lv.len() + rv.len());
    nodes.push(Node::interior(&bounds.0, second, axis));
    let shift = |mut node: Node<R>, by: usize| {
        if node.count == 0 {
            node.offset += by as u32;
        }
        node
    };
    nodes.extend(lv.into_iter().map(|node| shift(node, 1)));
    nodes.extend(rv.into_iter().map(|node| shift(node, second)));
    nodes
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    fn boxes(n: usize) -> Vec<Aabb<f32>> {
        scattered_boxes(n, 12345, 0.1)
    }

    /// A deterministic scatter of `n` cubes in [0, 10]^3, half-sizes in
    /// [0.01, 0.01 + max_half) (shared with the wide BVH's tests).
    pub(in crate::render::accel) fn scattered_boxes(n: usize, seed: u64, max_half: f32) -> Vec<Aabb<f32>> {
        let mut rng = crate::render::sampling::Rng::new(seed, 0, 0);
        let mut next = || rng.next_f32();
        (0..n)
            .map(|_| {
                let c = [next() * 10.0, next() * 10.0, next() * 10.0];
                let h = 0.01 + next() * max_half;
                Aabb { min: [c[0] - h, c[1] - h, c[2] - h], max: [c[0] + h, c[1] + h, c[2] + h] }
            })
            .collect()
    }

    fn check(bvh: &Bvh<f32>, input: &[Aabb<f32>]) {
        // Every primitive appears once; every node contains its children.
        let mut seen = vec![false; input.len()];
        for &i in &bvh.order {
            assert!(!seen[i as usize]);
            seen[i as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
        for (i, node) in bvh.nodes.iter().enumerate() {
            let contains = |outer: &Aabb<f32>, inner: &Aabb<f32>| {
                (0..3).all(|a| outer.min[a] <= inner.min[a] && inner.max[a] <= outer.max[a])
            };
            let b = node.aabb();
            if node.count == 0 {
                assert!(contains(&b, &bvh.nodes[i + 1].aabb()));
                assert!(contains(&b, &bvh.nodes[node.offset as usize].aabb()));
            } else {
                for k in node.offset..node.offset + node.count as u32 {
                    assert!(contains(&b, &input[bvh.order[k as usize] as usize]));
                }
            }
        }
    }

    #[test]
    fn builds_a_valid_tree_small_and_large() {
        for n in [1, 2, 7, 100, 5000, 70_000] {
            let input = boxes(n);
            let bvh = Bvh::build(&input);
            check(&bvh, &input);
            assert!(bvh.depth() < STACK_SIZE);
        }
    }

    #[test]
    fn single_leaves_hold_one_primitive_each() {
        for n in [1, 2, 3, 9, 5000] {
            let input = boxes(n);
            let bvh = Bvh::build_with(&input, Leaves::SINGLE);
            check(&bvh, &input);
            assert!(bvh.nodes.iter().all(|node| node.count <= 1));
            assert_eq!(bvh.nodes.len(), 2 * n - 1);
            assert!(bvh.depth() < STACK_SIZE);
        }
        // Identical boxes (no SAH split possible) are split at the middle.
        let same = vec![Aabb { min: [0.0f32; 3], max: [1.0; 3] }; 1000];
        let bvh = Bvh::build_with(&same, Leaves::SINGLE);
        check(&bvh, &same);
        assert!(bvh.nodes.iter().all(|node| node.count <= 1) && bvh.depth() <= 11);
    }

    #[test]
    fn identical_boxes_still_split_and_stay_shallow() {
        let input = vec![Aabb { min: [0.0f32; 3], max: [1.0; 3] }; 10_000];
        let bvh = Bvh::build(&input);
        check(&bvh, &input);
        assert!(bvh.depth() <= 20, "{}", bvh.depth());
    }

    #[test]
    fn traversal_finds_exactly_the_boxes_a_ray_crosses() {
        let input = boxes(3000);
        let bvh = Bvh::build(&input);
        let o = [-1.0f32, 5.0, 5.0];
        let d = [1.0f32, 0.013, -0.007];
        let ray = BoxRay::new(o, d);
        let mut found = Vec::new();
        bvh.traverse(&ray, 0.0, f32::INFINITY, |first, end, _| {
            for i in first..end {
                let b = &input[bvh.order[i] as usize];
                let leafnode = Node::leaf(b, 0, 1);
                if leafnode.hit(&ray, 0.0, f32::INFINITY).is_some() {
                    found.push(bvh.order[i]);
                }
            }
            false
        });
        found.sort();
        let brute: Vec<u32> = (0..input.len() as u32)
            .filter(|&i| Node::leaf(&input[i as usize], 0, 1).hit(&ray, 0.0, f32::INFINITY).is_some())
            .collect();
        assert_eq!(found, brute);
        assert!(!brute.is_empty());
    }

    #[test]
    fn same_tree_on_any_thread_count() {
        let input = boxes(200_000);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let a = one.install(|| Bvh::build(&input));
        let b = Bvh::build(&input);
        assert_eq!(a.order, b.order);
        assert_eq!(a.nodes.len(), b.nodes.len());
    }
}

#[cfg(test)]
mod slab_tests {
    use super::*;

    #[test]
    fn a_parallel_ray_beside_a_box_misses_it() {
        let node = Node::leaf(&Aabb { min: [0.0f64, 0.0, 0.0], max: [1.0, 1.0, 1.0] }, 0, 1);
        // Along x, above the box: the y slab gives (-inf, -inf).
        assert!(node.hit(&BoxRay::new([-1.0, 3.0, 0.5], [1.0, 0.0, 0.0]), 0.0, f64::INFINITY).is_none());
        assert!(node.hit(&BoxRay::new([-1.0, 0.5, 0.5], [1.0, 0.0, 0.0]), 0.0, f64::INFINITY).is_some());
        // Below it (the +inf side) as well.
        assert!(node.hit(&BoxRay::new([-1.0, -3.0, 0.5], [1.0, 0.0, 0.0]), 0.0, f64::INFINITY).is_none());
        // Negative zero components: still a hit straight through.
        assert!(node.hit(&BoxRay::new([0.5, 0.5, 2.0], [-0.0, -0.0, -1.0]), 0.0, f64::INFINITY).is_some());
    }
}
