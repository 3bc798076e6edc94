//! Constructive solid geometry by interval lists (Roth 1982, "Ray casting
//! for modeling solids").
//!
//! Every operand gives, for the *whole line* of the ray, the sorted disjoint
//! intervals where the line is inside it; a node combines its operands'
//! lists; the visible hit is the first interval end after `t_min`. Each end
//! remembers the primitive it lies on (so the surface keeps that operand's
//! material) and whether its normal is reversed (ends contributed by a
//! subtracted operand).
//!
//! Rules at equal parameters (coplanar faces), chosen so that no
//! zero-thickness skin appears and a solid is the closure of its interior:
//! - union: touching or overlapping intervals merge (two cubes side by side
//!   have no face between them);
//! - intersection: a solid result must have positive length (two solids
//!   that only touch give nothing);
//! - difference: pieces of zero length are dropped (subtracting a cube
//!   flush with a face removes that face, leaving no skin).
//!
//! Surfaces without an interior (rectangle, triangle) are zero-length
//! intervals: in a union they are hidden where they lie inside the other
//! operand; in an intersection they are kept where they lie inside the other
//! operand (edges included); a difference keeps them where they are not
//! inside the subtracted solid (edges count as inside) and subtracting a
//! surface removes nothing.
//!
//! The tree is stored in post-order and evaluated with an explicit stack, so
//! arbitrarily deep nesting does not grow the call stack; the interval lists
//! live in one reused arena, so no evaluation allocates once warm.

use super::Transform;
use crate::render::accel::Aabb;
use crate::scene::CsgOp;

/// One end of an interval: which surface it lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct End {
    /// The primitive, or [`crate::render::ray::NO_LEAF`] for an end at
    /// infinity.
    pub leaf: u32,
    pub sub: u32,
    /// The outward normal is reversed.
    pub flip: bool,
}

impl End {
    fn flipped(self) -> End {
        End { flip: !self.flip, ..self }
    }
}

/// `[t0, t1]` along the ray's line is inside; `t0 == t1` for a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub t0: f64,
    pub t1: f64,
    pub e0: End,
    pub e1: End,
}

impl Interval {
    fn is_surface(&self) -> bool {
        self.t0 == self.t1
    }
}

/// A node of a flattened CSG tree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CsgNode {
    /// A primitive (index into the world's leaves), with every enclosing
    /// transform already composed into its own.
    Leaf(u32),
    /// Combines the two lists on top of the stack (left operand below).
    Op(CsgOp),
}

/// A CSG object in post-order.
#[derive(Clone, Debug, PartialEq)]
pub struct CsgTree {
    nodes: Vec<CsgNode>,
    /// Per node: where it begins the right operand of an intersection or a
    /// difference, the index of that operation, else `NO_SKIP`. With an
    /// empty left operand the result is empty whatever the right one is,
    /// so evaluation jumps over it.
    skip_to: Vec<u32>,
    /// World bounds of the result; `None` when unbounded.
    pub bounds: Option<Aabb<f64>>,
}

const NO_SKIP: u32 = u32::MAX;

/// Reused buffers for CSG evaluation and mesh crossings.
#[derive(Debug, Default)]
pub struct CsgScratch {
    pub arena: Vec<Interval>,
    pub stack: Vec<(usize, usize)>,
    pub tmp: Vec<Interval>,
    pub hits: Vec<(f64, u32)>,
}

/// Combines two sorted, disjoint interval lists.
pub fn combine(op: CsgOp, a: &[Interval], b: &[Interval], out: &mut Vec<Interval>) {
    match op {
        CsgOp::Union => union(a, b, out),
        CsgOp::Intersection => intersection(a, b, out),
        CsgOp::Difference => difference(a, b, out),
    }
}

fn union(a: &[Interval], b: &[Interval], out: &mut Vec<Interval>) {
    let (mut i, mut j) = (0, 0);
    let mut current: Option<Interval> = None;
    loop {
        let next = match (a.get(i), b.get(j)) {
            (Some(x), Some(y)) => {
                if y.t0 < x.t0 {
                    j += 1;
                    *y
                } else {
                    i += 1;
                    *x
                }
            }
            (Some(x), None) => {
                i += 1;
                *x
            }
            (None, Some(y)) => {
                j += 1;
                *y
            }
            (None, None) => break,
        };
        match current.as_mut() {
            Some(c) if next.t0 <= c.t1 => {
                if next.t1 > c.t1 {
                    c.t1 = next.t1;
                    c.e1 = next.e1;
                }
            }
            _ => {
                if let Some(c) = current {
                    out.push(c);
                }
                current = Some(next);
            }
        }
    }
    if let Some(c) = current {
        out.push(c);
    }
}

fn intersection(a: &[Interval], b: &[Interval], out: &mut Vec<Interval>) {
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let (x, y) = (&a[i], &b[j]);
        let lo = x.t0.max(y.t0);
        let hi = x.t1.min(y.t1);
        if lo < hi || (lo == hi && (x.is_surface() || y.is_surface())) {
            let e0 = if x.t0 >= y.t0 { x.e0 } else { y.e0 };
            let e1 = if x.t1 <= y.t1 { x.e1 } else { y.e1 };
            out.push(Interval { t0: lo, t1: hi, e0, e1 });
        }
        if x.t1 < y.t1 {
            i += 1;
        } else if y.t1 < x.t1 {
            j += 1;
        } else {
            i += 1;
            j += 1;
        }
    }
}

fn difference(a: &[Interval], b: &[Interval], out: &mut Vec<Interval>) {
    for x in a {
        if x.is_surface() {
            let inside = b.iter().any(|y| !y.is_surface() && y.t0 <= x.t0 && x.t0 <= y.t1);
            if !inside {
                out.push(*x);
            }
            continue;
        }
        let (mut start, mut e_start) = (x.t0, x.e0);
        for y in b {
            if y.is_surface() || y.t1 <= start {
                continue;
            }
            if y.t0 >= x.t1 {
                break;
            }
            if y.t0 > start {
                out.push(Interval { t0: start, t1: y.t0, e0: e_start, e1: y.e0.flipped() });
            }
            start = y.t1;
            e_start = y.e1.flipped();
            if start >= x.t1 {
                break;
            }
        }
        if start < x.t1 {
            out.push(Interval { t0: start, t1: x.t1, e0: e_start, e1: x.e1 });
        }
    }
}

impl CsgTree {
    /// The tree of `nodes` (post-order), unbounded until `bounds` is set.
    pub fn new(nodes: Vec<CsgNode>) -> CsgTree {
        let mut skip_to = vec![NO_SKIP; nodes.len()];
        // The first node of each subtree, as a post-order walk meets them.
        let mut starts: Vec<usize> = Vec::new();
        for (i, node) in nodes.iter().enumerate() {
            match node {
                CsgNode::Leaf(_) => starts.push(i),
                CsgNode::Op(op) => {
                    let (Some(right), Some(left)) = (starts.pop(), starts.pop()) else { break };
                    if *op != CsgOp::Union {
                        skip_to[right] = i as u32;
                    }
                    starts.push(left);
                }
            }
        }
        CsgTree { nodes, skip_to, bounds: None }
    }

    /// The nodes in post-order.
    pub fn nodes(&self) -> &[CsgNode] {
        &self.nodes
    }

    /// Evaluates the tree for one ray; `leaf(index, out, hits)` appends a
    /// primitive's intervals. Returns the root's range in `scratch.arena`.
    pub fn evaluate(
        &self,
        scratch: &mut CsgScratch,
        mut leaf: impl FnMut(u32, &mut Vec<Interval>, &mut Vec<(f64, u32)>),
    ) -> (usize, usize) {
        let CsgScratch { arena, stack, tmp, hits } = scratch;
        arena.clear();
        stack.clear();
        let mut i = 0;
        while let Some(node) = self.nodes.get(i) {
            let skip = self.skip_to[i];
            if skip != NO_SKIP && stack.last().is_some_and(|&(start, end)| start == end) {
                // An empty left operand of an intersection or a difference:
                // its right operand stands as empty too, and the operation
                // (next) gives the empty result.
                stack.push((arena.len(), arena.len()));
                i = skip as usize;
                continue;
            }
            i += 1;
            match *node {
                CsgNode::Leaf(l) => {
                    let start = arena.len();
                    leaf(l, arena, hits);
                    stack.push((start, arena.len()));
                }
                CsgNode::Op(op) => {
                    let (Some(rb), Some(ra)) = (stack.pop(), stack.pop()) else {
                        return (0, 0);
                    };
                    if rb.0 == rb.1 && op != CsgOp::Union {
                        // An empty right operand: a difference leaves the
                        // left one as it is, an intersection is empty. (A
                        // union would still merge touching intervals.)
                        let end = if op == CsgOp::Difference { ra.1 } else { ra.0 };
                        if cfg!(debug_assertions) {
                            tmp.clear();
                            combine(op, &arena[ra.0..ra.1], &[], tmp);
                            assert_eq!(tmp[..], arena[ra.0..end]);
                        }
                        arena.truncate(end);
                        stack.push((ra.0, end));
                        continue;
                    }
                    tmp.clear();
                    combine(op, &arena[ra.0..ra.1], &arena[rb.0..rb.1], tmp);
                    arena.truncate(ra.0);
                    arena.extend_from_slice(tmp);
                    stack.push((ra.0, arena.len()));
                }
            }
        }
        stack.pop().unwrap_or((0, 0))
    }
}

/// Composes the transforms of nested CSG levels: a leaf's object-to-world
/// matrix is `outer * ... * inner * own`.
pub fn compose(outer: Option<&Transform>, own: Option<&Transform>) -> Option<Option<Transform>> {
    match (outer, own) {
        (None, None) => Some(None),
        (Some(t), None) | (None, Some(t)) => Some(Some(*t)),
        (Some(o), Some(i)) => Transform::then_outer(i, o).map(Some),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(leaf: u32) -> End {
        End { leaf, sub: 0, flip: false }
    }
    fn iv(t0: f64, t1: f64, leaf: u32) -> Interval {
        Interval { t0, t1, e0: e(leaf), e1: e(leaf) }
    }
    fn run(op: CsgOp, a: &[Interval], b: &[Interval]) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        combine(op, a, b, &mut out);
        out.iter().map(|i| (i.t0, i.t1)).collect()
    }

    #[test]
    fn union_merges_overlapping_and_touching() {
        let a = [iv(0.0, 1.0, 0), iv(3.0, 4.0, 0)];
        let b = [iv(0.5, 2.0, 1), iv(4.0, 5.0, 1)];
        assert_eq!(run(CsgOp::Union, &a, &b), vec![(0.0, 2.0), (3.0, 5.0)]);
        // A surface inside a solid disappears; outside it stays.
        assert_eq!(
            run(CsgOp::Union, &[iv(1.0, 1.0, 0), iv(9.0, 9.0, 0)], &b),
            vec![(0.5, 2.0), (4.0, 5.0), (9.0, 9.0)]
        );
    }

    #[test]
    fn intersection_needs_positive_length_for_solids() {
        let a = [iv(0.0, 2.0, 0)];
        let b = [iv(1.0, 3.0, 1)];
        let mut out = Vec::new();
        combine(CsgOp::Intersection, &a, &b, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!((out[0].t0, out[0].e0.leaf, out[0].t1, out[0].e1.leaf), (1.0, 1, 2.0, 0));
        assert!(run(CsgOp::Intersection, &[iv(0.0, 1.0, 0)], &[iv(1.0, 2.0, 1)]).is_empty());
        assert_eq!(run(CsgOp::Intersection, &[iv(1.5, 1.5, 0)], &b), vec![(1.5, 1.5)]);
    }

    #[test]
    fn difference_flips_the_subtracted_ends_and_drops_slivers() {
        let a = [iv(0.0, 4.0, 0)];
        let b = [iv(1.0, 2.0, 1), iv(3.0, 5.0, 1)];
        let mut out = Vec::new();
        combine(CsgOp::Difference, &a, &b, &mut out);
        assert_eq!(out.iter().map(|i| (i.t0, i.t1)).collect::<Vec<_>>(), vec![(0.0, 1.0), (2.0, 3.0)]);
        assert!(out[0].e1.flip && out[0].e1.leaf == 1 && !out[0].e0.flip);
        assert!(out[1].e0.flip && out[1].e1.flip);
        // Flush faces: no zero-length skin.
        assert!(run(CsgOp::Difference, &[iv(0.0, 1.0, 0)], &[iv(0.0, 1.0, 1)]).is_empty());
        assert_eq!(run(CsgOp::Difference, &[iv(0.0, 2.0, 0)], &[iv(0.0, 1.0, 1)]), vec![(1.0, 2.0)]);
        // Infinite subtrahend (a half-space) cuts the rest off.
        let half = [Interval {
            t0: 1.5,
            t1: f64::INFINITY,
            e0: e(1),
            e1: End { leaf: crate::render::ray::NO_LEAF, sub: 0, flip: false },
        }];
        assert_eq!(run(CsgOp::Difference, &a, &half), vec![(0.0, 1.5)]);
        // Subtracting a surface removes nothing.
        assert_eq!(run(CsgOp::Difference, &a, &[iv(1.0, 1.0, 1)]), vec![(0.0, 4.0)]);
    }

    #[test]
    fn an_empty_left_operand_skips_the_right_one() {
        use CsgNode::{Leaf, Op};
        // (l0 - (l1 u l2)) u (l3 n l4), and l0 n (l1 - l2): leaves 0 and 3
        // are missed by the ray; the others are [1, 2].
        let trees = [
            vec![
                Leaf(0),
                Leaf(1),
                Leaf(2),
                Op(CsgOp::Union),
                Op(CsgOp::Difference),
                Leaf(3),
                Leaf(4),
                Op(CsgOp::Intersection),
                Op(CsgOp::Union),
            ],
            vec![Leaf(0), Leaf(1), Leaf(2), Op(CsgOp::Difference), Op(CsgOp::Intersection)],
        ]
        .map(CsgTree::new);
        for (tree, expected_calls) in trees.iter().zip([vec![0, 3], vec![0]]) {
            let mut called = Vec::new();
            let mut scratch = CsgScratch::default();
            let (s, e) = tree.evaluate(&mut scratch, |l, out, _| {
                called.push(l);
                if l != 0 && l != 3 {
                    out.push(iv(1.0, 2.0, l));
                }
            });
            assert_eq!(called, expected_calls);
            assert_eq!(e - s, 0);
        }
        // A non-empty left operand still evaluates the right one.
        let tree = CsgTree::new(vec![Leaf(1), Leaf(2), Op(CsgOp::Difference)]);
        let mut called = Vec::new();
        let mut scratch = CsgScratch::default();
        let (s, e) = tree.evaluate(&mut scratch, |l, out, _| {
            called.push(l);
            out.push(iv(if l == 1 { 0.0 } else { 1.0 }, 2.0, l));
        });
        assert_eq!(called, vec![1, 2]);
        assert_eq!(scratch.arena[s..e].iter().map(|i| (i.t0, i.t1)).collect::<Vec<_>>(), vec![(0.0, 1.0)]);
    }

    #[test]
    fn deep_trees_evaluate_without_recursion() {
        // ((((l0 u l1) u l2) u ...) : 100_000 levels.
        let mut nodes = vec![CsgNode::Leaf(0)];
        for _ in 0..100_000 {
            nodes.push(CsgNode::Leaf(0));
            nodes.push(CsgNode::Op(CsgOp::Union));
        }
        let tree = CsgTree::new(nodes);
        let mut scratch = CsgScratch::default();
        let (s, e) = tree.evaluate(&mut scratch, |l, out, _| out.push(iv(1.0, 2.0, l)));
        assert_eq!(e - s, 1);
    }
}
