//! A 4-wide BVH collapsed from the binary SAH BVH, for `f32` meshes
//! (Embree's BVH4; Wald et al. 2008, "Getting rid of packets"): one node
//! holds the boxes of up to four children in SoA form, so one SIMD slab test
//! decides all four, and a ray visits about half as many nodes as in the
//! binary tree.
//!
//! Layout invariants:
//! - the nodes live in one `Vec` in depth-first order, the root first; a
//!   node is 128 bytes, aligned to 64 (two cache lines);
//! - a child is an interior node (`count == INTERIOR`, `index` a node) or a
//!   leaf: a run `index .. index + count` of the caller's primitive storage.
//!   The binary leaves are kept as they are; the caller maps each one to its
//!   run when collapsing (the identity when it stores primitives in
//!   [`Bvh::order`] order, the range of packs of four for meshes);
//! - unused lanes hold an empty box and an empty leaf, so a lane that a
//!   degenerate ray "hits" anyway (a NaN ray passes every slab test) visits
//!   nothing;
//! - the depth is at most the binary tree's, so the traversal stack (at most
//!   three waiting children per level) has a fixed size.

use super::Real;
use super::bvh::{Aabb, BoxRay, Bvh, STACK_SIZE};
use super::simd::F4;
use std::mem::MaybeUninit;

/// The `count` of a child that is an interior node.
const INTERIOR: u32 = u32::MAX;
/// Children waiting on the traversal stack: three per level at most.
const WIDE_STACK: usize = 3 * STACK_SIZE;

/// Four children.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct Node4 {
    /// `bounds[0][axis]`: the four children's minima along `axis`;
    /// `bounds[1][axis]` their maxima (so the near plane is picked by the
    /// ray's direction sign, as in the scalar test).
    bounds: [[F4; 3]; 2],
    /// Interior: the child node. Leaf: its first primitive (leaf order).
    index: [u32; 4],
    /// [`INTERIOR`], or the leaf's primitive count (0 for an unused lane).
    count: [u32; 4],
}

/// The per-ray data of the 4-wide slab test.
#[derive(Clone, Copy, Debug)]
pub struct Ray4 {
    o: [F4; 3],
    inv_d: [F4; 3],
    /// Per axis: index into `Node4::bounds` of the near plane.
    near: [usize; 3],
}

impl Ray4 {
    #[inline]
    pub fn new(r: &BoxRay<f32>) -> Ray4 {
        Ray4 {
            o: r.o.map(F4::splat),
            inv_d: r.inv_d.map(F4::splat),
            near: [r.neg[0] & 1, r.neg[1] & 1, r.neg[2] & 1],
        }
    }
}

impl Node4 {
    /// The slab test of [`super::Node::hit`] on four boxes at once (the
    /// same operations in the same order, so the same decisions): a mask of
    /// the children hit and their entry distances.
    #[inline(always)]
    fn hit(&self, r: &Ray4, t_min: F4, t_max: F4) -> (u32, F4) {
        let b = &self.bounds;
        let slab = |a: usize, side: usize| (b[side][a] - r.o[a]) * r.inv_d[a];
        let (nx, ny, nz) = (r.near[0], r.near[1], r.near[2]);
        let near = slab(0, nx).max(slab(1, ny).max(slab(2, nz).max(t_min)));
        let far = slab(0, 1 - nx).min(slab(1, 1 - ny).min(slab(2, 1 - nz)));
        let widened = far.select_non_negative(
            far * F4::splat(1.0 + f32::SLAB_SLACK),
            far * F4::splat(1.0 - f32::SLAB_SLACK),
        );
        let far = widened.min(t_max);
        (near.le_mask(far), near)
    }
}

/// A 4-wide BVH over the primitives of a binary [`Bvh`].
#[derive(Clone, Debug, Default)]
pub struct Bvh4 {
    nodes: Vec<Node4>,
}

/// A child during the collapse: a node of the binary tree.
struct Child {
    node: usize,
    half_area: f32,
}

impl Bvh4 {
    /// Collapses a binary tree: each wide node takes the binary node's two
    /// children, then repeatedly opens the interior child of largest area
    /// (the one a ray is most likely to enter) until it has four.
    /// `leaf(first, count)` gives the run a binary leaf of primitives
    /// `first .. first + count` (leaf order) becomes.
    pub fn collapse(bvh: &Bvh<f32>, leaf: impl Fn(u32, u32) -> (u32, u32)) -> Bvh4 {
        let mut nodes = Vec::with_capacity(bvh.nodes.len() / 2 + 1);
        if !bvh.nodes.is_empty() {
            collapse_into(bvh, 0, &leaf, &mut nodes);
        }
        Bvh4 { nodes }
    }

    /// The number of wide nodes (for tests and statistics).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The depth of the deepest leaf (root node = 1).
    pub fn depth(&self) -> usize {
        fn rec(nodes: &[Node4], i: usize) -> usize {
            let n = &nodes[i];
            1 + (0..4)
                .filter(|&k| n.count[k] == INTERIOR)
                .map(|k| rec(nodes, n.index[k] as usize))
                .max()
                .unwrap_or(0)
        }
        if self.nodes.is_empty() { 0 } else { rec(&self.nodes, 0) }
    }

    /// Every leaf run `(first, count)`, in depth-first order (for tests).
    pub fn leaves(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        let mut todo = if self.nodes.is_empty() { vec![] } else { vec![0usize] };
        while let Some(i) = todo.pop() {
            let n = &self.nodes[i];
            for k in 0..4 {
                if n.count[k] == INTERIOR {
                    todo.push(n.index[k] as usize);
                } else if n.count[k] > 0 {
                    out.push((n.index[k] as usize, n.count[k] as usize));
                }
            }
        }
        out
    }

    /// Visits the leaves the ray may hit in `(t_min, t_max)`, nearest entry
    /// first, skipping waiting children whose entry lies beyond the current
    /// `t_max`. `leaf(first, end, &mut t_max)` tests primitives
    /// `first..end` in leaf order, may shrink `t_max` (closest hit) and
    /// returns `true` to stop.
    #[inline]
    pub fn traverse<F>(&self, ray: &BoxRay<f32>, t_min: f32, t_max: f32, leaf: F)
    where
        F: FnMut(usize, usize, &mut f32) -> bool,
    {
        self.walk::<true, F>(ray, t_min, t_max, leaf)
    }

    /// [`Bvh4::traverse`] without sorting the children of a node by
    /// distance: for queries that want every hit or any hit, where the
    /// order does not matter (shadow rays, crossing lists).
    #[inline]
    pub fn traverse_any<F>(&self, ray: &BoxRay<f32>, t_min: f32, t_max: f32, leaf: F)
    where
        F: FnMut(usize, usize, &mut f32) -> bool,
    {
        self.walk::<false, F>(ray, t_min, t_max, leaf)
    }

    #[inline(always)]
    fn walk<const ORDERED: bool, F>(&self, ray: &BoxRay<f32>, t_min: f32, mut t_max: f32, mut leaf: F)
    where
        F: FnMut(usize, usize, &mut f32) -> bool,
    {
        if self.nodes.is_empty() {
            return;
        }
        let r = Ray4::new(ray);
        let t_min4 = F4::splat(t_min);
        // Entries are written before they are read (below `sp`), so the
        // stack needs no initialisation: zeroing 4.6 kB per ray would cost
        // a noticeable part of a primary ray.
        let mut stack: [MaybeUninit<(f32, u32, u32)>; WIDE_STACK] =
            [const { MaybeUninit::uninit() }; WIDE_STACK];
        let mut sp = 0usize;
        let (mut index, mut count) = (0u32, INTERIOR);
        loop {
            if count != INTERIOR {
                let first = index as usize;
                if leaf(first, first + count as usize, &mut t_max) {
                    return;
                }
            } else {
                // SAFETY: `collapse_into` writes only indices of nodes it
                // pushed, and the root exists (checked above).
                let node = unsafe { self.nodes.get_unchecked(index as usize) };
                let (mask, near) = node.hit(&r, t_min4, F4::splat(t_max));
                // `mask` without its lowest lane: zero when at most one
                // child is hit, a power of two when exactly two are.
                let rest = mask & mask.wrapping_sub(1);
                if mask == 0 {
                    // Nothing hit: take a waiting child below.
                } else if rest == 0 {
                    // One child hit (the common case deep in the tree).
                    let k = mask.trailing_zeros() as usize;
                    (index, count) = (node.index[k], node.count[k]);
                    continue;
                } else if !ORDERED {
                    let near = near.to_array();
                    let mut lanes = mask;
                    while lanes != 0 {
                        let k = lanes.trailing_zeros() as usize;
                        lanes &= lanes - 1;
                        stack[sp] = MaybeUninit::new((near[k], node.index[k], node.count[k]));
                        sp += 1;
                    }
                } else if rest & rest.wrapping_sub(1) == 0 {
                    // Two children hit: nearer first (on a tie the later
                    // lane, as the general sort below has it).
                    let near = near.to_array();
                    let a = mask.trailing_zeros() as usize;
                    let b = rest.trailing_zeros() as usize;
                    let (first, second) = if near[b] <= near[a] { (b, a) } else { (a, b) };
                    stack[sp] = MaybeUninit::new((near[second], node.index[second], node.count[second]));
                    sp += 1;
                    (index, count) = (node.index[first], node.count[first]);
                    continue;
                } else {
                    let near = near.to_array();
                    // The hit children, sorted by entry distance, farthest
                    // first (at most four: insertion sort), straight onto
                    // the stack; the nearest is then taken off the top.
                    let base = sp;
                    for (k, &entry) in near.iter().enumerate() {
                        if mask & (1 << k) == 0 {
                            continue;
                        }
                        let mut j = sp;
                        // SAFETY: slots `base..sp` were written in this loop.
                        while j > base && unsafe { stack[j - 1].assume_init() }.0 < entry {
                            stack[j] = stack[j - 1];
                            j -= 1;
                        }
                        stack[j] = MaybeUninit::new((entry, node.index[k], node.count[k]));
                        sp += 1;
                    }
                    sp -= 1;
                    // SAFETY: written just above.
                    let (_, i, c) = unsafe { stack[sp].assume_init() };
                    (index, count) = (i, c);
                    continue;
                }
            }
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                // SAFETY: every slot below `sp` was written by the push above.
                let (entry, i, c) = unsafe { stack[sp].assume_init() };
                if entry <= t_max {
                    (index, count) = (i, c);
                    break;
                }
            }
        }
    }
}

/// Appends the wide node for binary node `root` (interior or, for a tree
/// that is a single leaf, a leaf) and its subtree; returns its index.
fn collapse_into(
    bvh: &Bvh<f32>,
    root: usize,
    leaf: &impl Fn(u32, u32) -> (u32, u32),
    out: &mut Vec<Node4>,
) -> u32 {
    let nodes = &bvh.nodes;
    let child = |node: usize| Child { node, half_area: nodes[node].aabb().half_area() };
    let mut children = [child(root), child(root), child(root), child(root)];
    let mut len = 1;
    if nodes[root].count == 0 {
        children[0] = child(root + 1);
        children[1] = child(nodes[root].offset as usize);
        len = 2;
    }
    while len < 4 {
        let open =
            (0..len).filter(|&k| nodes[children[k].node].count == 0).fold(None, |best: Option<usize>, k| {
                match best {
                    Some(b) if children[k].half_area <= children[b].half_area => Some(b),
                    _ => Some(k),
                }
            });
        let Some(k) = open else { break };
        let n = children[k].node;
        // Keep the depth-first order of the binary tree among the children.
        for j in (k + 1..len).rev() {
            children.swap(j, j + 1);
        }
        children[k] = child(n + 1);
        children[k + 1] = child(nodes[n].offset as usize);
        len += 1;
    }
    let me = out.len();
    out.push(Node4 {
        bounds: [[F4::splat(f32::INFINITY); 3], [F4::splat(f32::NEG_INFINITY); 3]],
        index: [0; 4],
        count: [0; 4],
    });
    let mut min = [[f32::INFINITY; 4]; 3];
    let mut max = [[f32::NEG_INFINITY; 4]; 3];
    let mut index = [0u32; 4];
    let mut count = [0u32; 4];
    for (k, c) in children[..len].iter().enumerate() {
        let n = &nodes[c.node];
        let b: Aabb<f32> = n.aabb();
        for a in 0..3 {
            min[a][k] = b.min[a];
            max[a][k] = b.max[a];
        }
        if n.count > 0 {
            (index[k], count[k]) = leaf(n.offset, n.count as u32);
        } else {
            (index[k], count[k]) = (collapse_into(bvh, c.node, leaf, out), INTERIOR);
        }
    }
    out[me] = Node4 { bounds: [min.map(F4::new), max.map(F4::new)], index, count };
    me as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxes(n: usize, seed: u64) -> Vec<Aabb<f32>> {
        super::super::bvh::tests::scattered_boxes(n, seed, 0.3)
    }

    #[test]
    fn every_primitive_is_in_exactly_one_leaf() {
        for n in [1, 3, 5, 9, 100, 20_000] {
            let bvh = Bvh::build(&boxes(n, 7));
            let wide = Bvh4::collapse(&bvh, |first, count| (first, count));
            let mut seen = vec![0u32; n];
            for (first, count) in wide.leaves() {
                for s in &mut seen[first..first + count] {
                    *s += 1;
                }
            }
            assert!(seen.iter().all(|&s| s == 1), "n = {n}");
            assert!(wide.depth() <= bvh.depth());
            assert!(wide.len() < bvh.nodes.len().max(2));
        }
    }

    #[test]
    fn traversal_reaches_the_same_boxes_as_the_binary_tree() {
        let input = boxes(5000, 99);
        let bvh = Bvh::build(&input);
        let wide = Bvh4::collapse(&bvh, |first, count| (first, count));
        let mut s = 5u64;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 40) as f32) / (1u64 << 24) as f32 - 0.5
        };
        let mut found = 0;
        for _ in 0..200 {
            let o = [5.0 + 20.0 * next(), 5.0 + 20.0 * next(), 5.0 + 20.0 * next()];
            let d = [next(), next(), next()];
            let ray = BoxRay::new(o, d);
            let mut binary = Vec::new();
            bvh.traverse(&ray, 0.0, f32::INFINITY, |first, end, _| {
                binary.extend(first..end);
                false
            });
            let mut four = Vec::new();
            wide.traverse(&ray, 0.0, f32::INFINITY, |first, end, _| {
                four.extend(first..end);
                false
            });
            binary.sort();
            four.sort();
            assert_eq!(binary, four);
            found += four.len();
        }
        assert!(found > 100, "{found}");
    }

    #[test]
    fn a_nan_ray_visits_no_unused_lane() {
        // Three boxes: the root has an unused lane.
        let input = boxes(3, 1);
        let bvh = Bvh::build(&input);
        let wide = Bvh4::collapse(&bvh, |first, count| (first, count));
        let ray = BoxRay::new([f32::NAN; 3], [f32::NAN; 3]);
        let mut visited = 0;
        wide.traverse(&ray, 0.0, f32::INFINITY, |first, end, _| {
            assert!(end <= input.len() && first <= end);
            visited += end - first;
            false
        });
        assert!(visited <= input.len());
    }
}
