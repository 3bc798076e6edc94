//! Wide BVHs collapsed from the binary SAH BVH: 4-wide (Embree's BVH4;
//! Wald et al. 2008, "Getting rid of packets") and 8-wide (Embree's BVH8 on
//! AVX machines), over `f32` boxes for meshes and over `f64` boxes for the
//! scene level. One node holds the boxes of up to `N` children in SoA form,
//! so one SIMD slab test decides all of them, and a ray visits far fewer
//! nodes than in the binary tree.
//!
//! Layout invariants:
//! - the nodes live in one `Vec` in depth-first order, the root first; a
//!   node is `32 N` bytes in `f32` (128 or 256), `56 N` in `f64` (rounded
//!   up to 256 for `N = 4`), aligned to 64 (whole cache lines);
//! - a child is an interior node (`count == INTERIOR`, `index` a node) or a
//!   leaf: a run `index .. index + count` of the caller's primitive storage.
//!   The binary leaves are kept as they are; the caller maps each one to its
//!   run when collapsing (the identity when it stores primitives in
//!   [`Bvh::order`] order, the range of packs of four for meshes);
//! - unused lanes hold an empty box and an empty leaf, so a lane that a
//!   degenerate ray "hits" anyway (a NaN ray passes every slab test) visits
//!   nothing;
//! - the depth is at most the binary tree's, so the traversal stack (at most
//!   `N - 1` waiting children per level) has a fixed size.
//!
//! The traversal is generic over the lane type ([`Lanes`]), so one tree is
//! walked by SSE on any CPU and by AVX where the CPU has it, with the same
//! decisions; the element type `R` (`f32` by default) is the binary tree's.

use super::beam::{Beam, BeamCells, BeamTree};
use super::bvh::{Aabb, BoxRay, Bvh, STACK_SIZE};
use super::simd::{Lanes, NotGreater};
use super::{Real, branch_picked, only_lane, prefetch_line};
use std::mem::MaybeUninit;

/// An empty asm block (a comment in the assembly) that keeps one side of
/// a branch distinct from the other, so LLVM keeps the branch instead of
/// computing both sides and selecting.
macro_rules! branch_marker {
    ($text:expr) => {
        // SAFETY: an asm block of a comment alone does nothing.
        unsafe { std::arch::asm!(concat!("/* ", $text, " */"), options(nomem, nostack, preserves_flags)) }
    };
}

/// The `count` of a child that is an interior node.
const INTERIOR: u32 = u32::MAX;

/// Up to `N` children.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct WideNode<const N: usize, R = f32> {
    /// `bounds[0][axis]`: the children's minima along `axis`;
    /// `bounds[1][axis]` their maxima (so the near plane is picked by the
    /// ray's direction sign, as in the scalar test).
    bounds: [[[R; N]; 3]; 2],
    /// Interior: the child node. Leaf: its first primitive (leaf order).
    index: [u32; N],
    /// [`INTERIOR`], or the leaf's primitive count (0 for an unused lane).
    count: [u32; N],
}

/// The per-ray data of the wide slab test.
#[derive(Clone, Copy, Debug)]
pub struct WideRay<L> {
    o: [L; 3],
    inv_d: [L; 3],
    /// Per axis: index into `WideNode::bounds` of the near plane.
    near: [usize; 3],
    /// The byte offsets in `WideNode::bounds` of the planes the ray enters
    /// through (`planes[axis]`) and leaves through (`planes[3 + axis]`),
    /// worked out once per ray, for the `f64` scene walk: left to LLVM,
    /// its offsets were recomputed from `near` at every node whenever
    /// register pressure rose in the caller (8 instructions a node on
    /// spheres-10k). The `f32` mesh walks keep `near`: with the offsets
    /// there, the 1M-triangle bench's shadow rays ran 3% slower.
    planes: [usize; 6],
}

impl<L> WideRay<L> {
    #[inline(always)]
    pub fn new<const N: usize, R: Real>(r: &BoxRay<R>) -> WideRay<L>
    where
        L: Lanes<N, R>,
    {
        WideRay {
            o: r.o.map(L::splat),
            inv_d: r.inv_d.map(L::splat),
            near: [r.neg[0] & 1, r.neg[1] & 1, r.neg[2] & 1],
            planes: std::array::from_fn(|i| {
                let (a, far) = (i % 3, i / 3);
                (3 * ((r.neg[a] & 1) ^ far) + a) * size_of::<[R; N]>()
            }),
        }
    }
}

impl<const N: usize, R: Real> WideNode<N, R> {
    /// The lanes whose child is a leaf (or unused), with lanes `L`: the
    /// counts read as `f32` are NaN for [`INTERIOR`] (all bits set) and
    /// tiny non-negative numbers otherwise, so a leaf is a lane equal to
    /// itself (one load, compare and mask instead of eight comparisons).
    #[inline(always)]
    fn leaf_lanes<L: Lanes<N, R>>(&self) -> u32 {
        if size_of::<R>() == size_of::<u32>() {
            // SAFETY: `R` is `f32` (the only 32-bit `Real`), for which every
            // bit pattern is a value, and `count` is `N` 4-byte words.
            let counts = L::load(unsafe { &*(self.count.as_ptr() as *const [R; N]) });
            return counts.le_mask(counts);
        }
        (0..N).fold(0, |m, k| m | ((self.count[k] != INTERIOR) as u32) << k)
    }

    /// The slab test of [`super::Node::hit`] on `N` boxes at once, with
    /// the same decisions (`ORDERED`; otherwise a superset, see below): a
    /// mask of the children hit and their entry distances.
    ///
    /// The traversal waits for this result at every node, so its latency
    /// is what a ray's time is made of. The scalar test's order of
    /// operations (kept exactly, for NaN slabs and the widened far
    /// distance) is a longer chain than a box test needs: the result is
    /// taken from a shorter one, the nearest entry as two levels of `max`
    /// and the far distance not widened, which gives the same mask and the
    /// same entry distances unless a slab is NaN or an entry lies within
    /// the widening of the far distance. The exact test runs beside it and
    /// is only compared with it, in a branch that almost never goes the
    /// other way, so the processor goes on with the short result at once
    /// and checks it later.
    ///
    /// Without `ORDERED` (any-hit and every-hit walks, whose answer is the
    /// set of hits, not the order of the visits) the check is the same for
    /// every ray, and the mask may be a superset of the exact one: the
    /// short entry with the widened far distance. The short entry is the
    /// largest of a subset of the exact one's terms (a NaN drops one more
    /// term in it than in the exact chain), so it is never larger, and
    /// every child the exact test hits is hit; a child it adds holds no hit
    /// in range, since the exact test is conservative.
    #[inline(always)]
    fn hit<L: NotGreater<N, R>, const ORDERED: bool>(&self, r: &WideRay<L>, t_min: L, t_max: L) -> (u32, L) {
        let [x0, y0, z0, x1, y1, z1] = if size_of::<R>() == size_of::<f64>() {
            let b = (&self.bounds as *const [[[R; N]; 3]; 2]).cast::<u8>();
            // SAFETY: `r.planes` holds offsets of whole planes inside
            // `bounds` (`WideRay::new`).
            let slab = |i: usize| {
                (L::load(unsafe { &*b.add(r.planes[i]).cast::<[R; N]>() }) - r.o[i % 3]) * r.inv_d[i % 3]
            };
            [slab(0), slab(1), slab(2), slab(3), slab(4), slab(5)]
        } else {
            let b = &self.bounds;
            let slab = |a: usize, side: usize| (L::load(&b[side][a]) - r.o[a]) * r.inv_d[a];
            let (nx, ny, nz) = (r.near[0], r.near[1], r.near[2]);
            [slab(0, nx), slab(1, ny), slab(2, nz), slab(0, 1 - nx), slab(1, 1 - ny), slab(2, 1 - nz)]
        };
        let exact_near = || x0.max(y0.max(z0.max(t_min)));
        let far = x1.min(y1.min(z1));
        // The scalar test's `far >= 0 ? far (1 + s) : far (1 - s)` is the
        // larger of the two products (equal at 0 and infinity, NaN for a
        // NaN `far`, bit for bit). Then `near <= min(far, t_max)`, where
        // `min` gives `t_max` for a NaN `far`, is
        // `!(near > far) && near <= t_max`.
        let widened = (far * L::splat(R::ONE + R::SLAB_SLACK)).max(far * L::splat(R::ONE - R::SLAB_SLACK));
        if branch_picked::<N>() {
            // The walk starts loading the next node behind predicted
            // branches while this test runs, so its latency is hidden and
            // the short chain only adds work (the f64 scene tree: 10,000
            // spheres 326 -> 336 ms with it).
            let near = exact_near();
            return (near.not_gt_mask(widened) & near.le_mask(t_max), near);
        }
        // Without NaNs `max` is associative (up to the sign of a zero,
        // which no comparison sees), and the widening only moves `far` by
        // a few units in the last place.
        let short_near = x0.max(y0).max(z0.max(t_min));
        let in_range = short_near.le_mask(t_max);
        let short = short_near.not_gt_mask(far) & in_range;
        if !ORDERED {
            // The superset below: only the widening can add a child.
            let widened_mask = short_near.not_gt_mask(widened) & in_range;
            if widened_mask & !short != 0 {
                cold();
                return (widened_mask, short_near);
            }
            return (short, short_near);
        }
        let near = exact_near();
        let exact = near.not_gt_mask(widened) & near.le_mask(t_max);
        // With equal entries, a child the short test hits the exact one
        // hits too (`far <= widened`); the check is written as that
        // inclusion, not as an equality, which the compiler would use to
        // take the exact mask on the common path and wait for it.
        if exact & !short != 0 || short_near.eq_mask(near) != (1 << N) - 1 {
            cold();
            return (exact, near);
        }
        (short, short_near)
    }
}

/// The lowest lane of a non-zero `mask` of eight lanes, by a tree of
/// predicted branches, for the reason of `only_lane`: the load of the next
/// node starts on the predicted lane while the slab test that produced
/// `mask` is still running, where `tzcnt` would make it wait for the test
/// (the ray runs one node test after another with nothing to overlap).
/// Each leaf of the tree holds a distinct (empty) asm block, so LLVM can
/// neither fold the tree into `tzcnt` and `cmov` (as it does with
/// `only_lane`'s chain of comparisons for eight lanes) nor into a table
/// lookup.
#[inline(always)]
fn predicted_lane8(mask: u32) -> usize {
    macro_rules! lane {
        ($k:literal) => {{
            branch_marker!(concat!("lane ", $k));
            $k
        }};
    }
    if mask & 0x0f != 0 {
        if mask & 0x03 != 0 {
            if mask & 0x01 != 0 { lane!(0) } else { lane!(1) }
        } else if mask & 0x04 != 0 {
            lane!(2)
        } else {
            lane!(3)
        }
    } else if mask & 0x30 != 0 {
        if mask & 0x10 != 0 { lane!(4) } else { lane!(5) }
    } else if mask & 0x40 != 0 {
        lane!(6)
    } else {
        lane!(7)
    }
}

/// Marks the rare branch of [`WideNode::hit`] as a branch (a call the
/// compiler must keep conditional, so it cannot turn the choice of result
/// into a select that waits for both).
#[cold]
#[inline(never)]
fn cold() {
    std::hint::black_box(());
}

/// An `N`-wide BVH over the primitives of a binary [`Bvh`], with boxes in `R`.
#[derive(Clone, Debug, Default)]
pub struct WideBvh<const N: usize, R = f32> {
    nodes: Vec<WideNode<N, R>>,
}

/// Four children per node: traversed with [`super::simd::F4`].
pub type Bvh4 = WideBvh<4>;
/// Eight children per node: traversed with [`super::simd::F8`] (AVX) or
/// [`super::simd::F4x2`].
pub type Bvh8 = WideBvh<8>;
/// The scene level: four children per node in `f64`, traversed with
/// [`super::simd::F64x4`] (AVX) or [`super::simd::F64x2x2`].
pub type SceneBvh = WideBvh<4, f64>;

/// The scene level's beam queries (see [`super::beam`]): cells are interior
/// nodes; a leaf lane's objects are found with the lane's box.
impl BeamTree for SceneBvh {
    /// None: a leaf holds its objects alone.
    fn stamped_objects(&self) -> usize {
        0
    }

    /// Over the root's children's boxes (which hold everything).
    fn reach(&self) -> f64 {
        let Some(root) = self.nodes.first() else { return 0.0 };
        (0..4)
            .filter(|&k| root.count[k] != 0)
            .flat_map(|k| root.bounds.iter().flat_map(move |side| side.iter().map(move |axis| axis[k].abs())))
            .fold(0.0, f64::max)
    }

    fn beam_root(&self, _: &Beam) -> Option<(f64, (u32, u32))> {
        (!self.nodes.is_empty()).then_some((0.0, (0, INTERIOR)))
    }

    #[inline(always)]
    fn beam_open<L: Lanes<4, f64> + std::ops::Add<Output = L>>(
        &self,
        beam: &Beam,
        (index, _): (u32, u32),
        cells: &mut BeamCells,
    ) {
        let node = &self.nodes[index as usize];
        // SAFETY: `bounds` is six rows of four `f64` (`3 side + axis`).
        let rows = unsafe { &*(&node.bounds as *const [[[f64; 4]; 3]; 2]).cast::<[[f64; 4]; 6]>() };

        let used = (0..4).fold(0, |m, k| m | ((node.count[k] != 0) as u32) << k);
        let mut meet = beam.may_meet_lanes::<L>(rows) & used;
        if meet == 0 {
            return;
        }
        let bounds = beam.distance_bounds::<L>(rows);
        while meet != 0 {
            let k = meet.trailing_zeros() as usize % 4;
            meet &= meet - 1;
            let (first, count) = (node.index[k], node.count[k]);
            if count == INTERIOR {
                cells.wait(bounds[k], (first, count));
            } else {
                for object in first..first + count {
                    cells.found(bounds[k], object);
                }
            }
        }
    }
}

/// A child during the collapse: a node of the binary tree.
struct Child<R> {
    node: usize,
    half_area: R,
}

impl<const N: usize, R: Real> WideBvh<N, R> {
    /// Collapses a binary tree: each wide node takes the binary node's two
    /// children, then repeatedly opens the interior child of largest area
    /// (the one a ray is most likely to enter) until it has `N`.
    /// `leaf(first, count)` gives the run a binary leaf of primitives
    /// `first .. first + count` (leaf order) becomes.
    pub fn collapse(bvh: &Bvh<R>, leaf: impl Fn(u32, u32) -> (u32, u32)) -> WideBvh<N, R> {
        let mut nodes = Vec::with_capacity(bvh.nodes.len() / (N - 1) + 1);
        if !bvh.nodes.is_empty() {
            collapse_into(bvh, 0, &leaf, &mut nodes);
        }
        WideBvh { nodes }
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
        fn rec<const N: usize, R>(nodes: &[WideNode<N, R>], i: usize) -> usize {
            let n = &nodes[i];
            1 + (0..N)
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
            for k in 0..N {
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
    /// `t_max`, with box tests in lanes `L`. `leaf(first, end, &mut t_max)`
    /// tests primitives `first..end` in leaf order, may shrink `t_max`
    /// (closest hit) and returns `true` to stop.
    #[inline(always)]
    pub fn traverse<L: NotGreater<N, R>, F>(&self, ray: &BoxRay<R>, t_min: R, t_max: R, leaf: F)
    where
        F: FnMut(usize, usize, &mut R) -> bool,
    {
        self.walk::<L, F>(ray, t_min, t_max, self.root_store(), leaf)
    }

    /// [`WideBvh::traverse`] that prefetches a waiting leaf's first
    /// primitives in `store` (the caller's storage the leaf runs index).
    #[inline(always)]
    pub fn traverse_in<L: NotGreater<N, R>, T, F>(
        &self,
        ray: &BoxRay<R>,
        t_min: R,
        t_max: R,
        store: &[T],
        leaf: F,
    ) where
        F: FnMut(usize, usize, &mut R) -> bool,
    {
        self.walk::<L, F>(ray, t_min, t_max, LeafStore::of(store), leaf)
    }

    /// [`WideBvh::traverse`] without sorting the children of a node by
    /// distance: for queries that want every hit or any hit, where the
    /// order does not matter (shadow rays, crossing lists).
    #[inline(always)]
    pub fn traverse_any<L: NotGreater<N, R>, F>(&self, ray: &BoxRay<R>, t_min: R, t_max: R, leaf: F)
    where
        F: FnMut(usize, usize, &mut R) -> bool,
    {
        self.walk_any::<L, F>(ray, t_min, t_max, self.root_store(), leaf)
    }

    /// [`WideBvh::traverse_any`] that prefetches a waiting leaf's first
    /// primitives in `store`, as [`WideBvh::traverse_in`] (a walk of eight
    /// lanes tests leaves where it finds them, so there none waits).
    #[inline(always)]
    pub fn traverse_any_in<L: NotGreater<N, R>, T, F>(
        &self,
        ray: &BoxRay<R>,
        t_min: R,
        t_max: R,
        store: &[T],
        leaf: F,
    ) where
        F: FnMut(usize, usize, &mut R) -> bool,
    {
        self.walk_any::<L, F>(ray, t_min, t_max, LeafStore::of(store), leaf)
    }

    /// The walk of [`WideBvh::traverse_any`]. Its waiting children carry
    /// no entry distance and are not checked against `t_max` when they
    /// come off the stack: every caller's `t_max` stays as it was (a
    /// shadow ray stops at its first opaque hit, a crossing list wants
    /// them all), so the check never dropped a child, and a `leaf` that
    /// did shrink it would still be held to it by the node and leaf tests,
    /// which read the current `t_max`. The stack's entries are 8 bytes
    /// instead of 12, and the entry distances are never stored.
    #[inline(always)]
    fn walk_any<L: NotGreater<N, R>, F>(
        &self,
        ray: &BoxRay<R>,
        t_min: R,
        mut t_max: R,
        store: LeafStore,
        mut leaf: F,
    ) where
        F: FnMut(usize, usize, &mut R) -> bool,
    {
        const { assert!(N <= 8, "the stack holds 7 waiting children per level") };
        if self.nodes.is_empty() {
            return;
        }
        let r = WideRay::<L>::new(ray);
        let t_min_lanes = L::splat(t_min);
        // Written before read, as in `walk`.
        let mut stack: [MaybeUninit<(u32, u32)>; 7 * STACK_SIZE] =
            [const { MaybeUninit::uninit() }; 7 * STACK_SIZE];
        let mut sp = 0usize;
        let (mut index, mut count) = (0u32, INTERIOR);
        loop {
            // Eight lanes never carry a leaf here (the root is a node, and
            // leaves are tested where they are found, below).
            if N != 8 && count != INTERIOR {
                let first = index as usize;
                if leaf(first, first + count as usize, &mut t_max) {
                    return;
                }
            } else {
                // SAFETY: as in `walk`.
                let node = unsafe { self.nodes.get_unchecked(index as usize) };
                let (mask, _) = node.hit::<L, false>(&r, t_min_lanes, L::splat(t_max));
                // Eight lanes (a mesh): the leaves hit are tested here at
                // once, in lane order, and only interior children go on.
                // Their packs' loads then overlap (they would otherwise wait
                // for the node tests in between), and no leaf is pushed,
                // popped and told from a node by a branch.
                let mask = if N == 8 {
                    let leaves = mask & node.leaf_lanes::<L>();
                    let mut lanes = leaves;
                    while lanes != 0 {
                        let k = lanes.trailing_zeros() as usize;
                        lanes &= lanes - 1;
                        let first = node.index[k] as usize;
                        if leaf(first, first + node.count[k] as usize, &mut t_max) {
                            return;
                        }
                    }
                    mask ^ leaves
                } else {
                    mask
                };
                if mask != 0 {
                    // The next child, the others waiting in lane order (so
                    // they come off the stack highest lane first): for four
                    // lanes the highest one (the order of pushing them all
                    // and popping the top, which the products of the scene
                    // level's transmissions depend on), for eight (a mesh:
                    // one object, whose hits all have the same `kt`) the
                    // lowest, picked by predicted branches.
                    let next = if N == 8 {
                        predicted_lane8(mask)
                    } else if mask & mask.wrapping_sub(1) == 0 {
                        only_lane::<N>(mask)
                    } else {
                        31 - mask.leading_zeros() as usize
                    };
                    // Eight lanes: what is left of the mask is interior
                    // children only, so their count is known (no load, and
                    // the prefetch needs no choice of address).
                    let child_count = |k: usize| if N == 8 { INTERIOR } else { node.count[k] };
                    let mut lanes = mask ^ (1 << next);
                    while lanes != 0 {
                        let k = lanes.trailing_zeros() as usize;
                        lanes &= lanes - 1;
                        stack[sp] = MaybeUninit::new((node.index[k], child_count(k)));
                        self.prefetch(node.index[k], child_count(k), store);
                        sp += 1;
                    }
                    (index, count) = (node.index[next], child_count(next));
                    continue;
                }
            }
            if sp == 0 {
                return;
            }
            sp -= 1;
            // SAFETY: every slot below the old `sp` was written by a push.
            (index, count) = unsafe { stack[sp].assume_init() };
        }
    }

    /// The nearest-first walk of [`WideBvh::traverse`].
    #[inline(always)]
    fn walk<L: NotGreater<N, R>, F>(
        &self,
        ray: &BoxRay<R>,
        t_min: R,
        mut t_max: R,
        store: LeafStore,
        mut leaf: F,
    ) where
        F: FnMut(usize, usize, &mut R) -> bool,
    {
        const { assert!(N <= 8, "the stack holds 7 waiting children per level") };
        if self.nodes.is_empty() {
            return;
        }
        let r = WideRay::<L>::new(ray);
        let t_min_lanes = L::splat(t_min);
        // Entries are written before they are read (below `sp`), so the
        // stack needs no initialisation: zeroing several kB per ray would
        // cost a noticeable part of a primary ray. `N - 1` children wait
        // per level at most; the size is a bound for both widths.
        let mut stack: [MaybeUninit<(R, u32, u32)>; 7 * STACK_SIZE] =
            [const { MaybeUninit::uninit() }; 7 * STACK_SIZE];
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
                let (mask, near) = node.hit::<L, true>(&r, t_min_lanes, L::splat(t_max));
                // `mask` without its lowest lane: zero when at most one
                // child is hit, a power of two when exactly two are.
                let rest = mask & mask.wrapping_sub(1);
                if mask == 0 {
                    // Nothing hit: take a waiting child below.
                } else if rest == 0 {
                    // One child hit (the common case deep in the tree).
                    let k = if N == 8 { predicted_lane8(mask) } else { only_lane::<N>(mask) };
                    (index, count) = (node.index[k], node.count[k]);
                    continue;
                } else if rest & rest.wrapping_sub(1) == 0 {
                    // Two children hit: nearer first (on a tie the later
                    // lane, as the general sort below has it).
                    let near = near.to_array();
                    let (a, b) = if N == 8 {
                        (predicted_lane8(mask), predicted_lane8(rest))
                    } else {
                        (mask.trailing_zeros() as usize, rest.trailing_zeros() as usize)
                    };
                    // A branch, as the lanes are (not a `cmov`: a distinct
                    // asm block on each side).
                    let (first, second) = if near[b] <= near[a] {
                        branch_marker!("b first");
                        (b, a)
                    } else {
                        branch_marker!("a first");
                        (a, b)
                    };
                    stack[sp] = MaybeUninit::new((near[second], node.index[second], node.count[second]));
                    self.prefetch(node.index[second], node.count[second], store);
                    sp += 1;
                    (index, count) = (node.index[first], node.count[first]);
                    continue;
                } else {
                    let near = near.to_array();
                    // The hit children, sorted by entry distance, farthest
                    // first (insertion sort of at most `N`), straight onto
                    // the stack; the nearest is then taken off the top.
                    let base = sp;
                    let mut lanes = mask;
                    while lanes != 0 {
                        let k = lanes.trailing_zeros() as usize;
                        lanes &= lanes - 1;
                        let entry = near[k];
                        let mut j = sp;
                        // SAFETY: slots `base..sp` were written in this loop.
                        while j > base && unsafe { stack[j - 1].assume_init() }.0 < entry {
                            stack[j] = stack[j - 1];
                            j -= 1;
                        }
                        stack[j] = MaybeUninit::new((entry, node.index[k], node.count[k]));
                        self.prefetch(node.index[k], node.count[k], store);
                        sp += 1;
                    }
                    sp -= 1;
                    // SAFETY: written just above.
                    let (_, i, c) = unsafe { stack[sp].assume_init() };
                    (index, count) = (i, c);
                    continue;
                }
            }
            // SAFETY: every slot below `sp` was written by a push above.
            match unsafe { super::next_waiting(&stack, &mut sp, t_max) } {
                Some(next) => (index, count) = next,
                None => return,
            }
        }
    }
}

impl<const N: usize, R> WideBvh<N, R> {
    /// Starts loading a waiting child into the cache, so it is there when
    /// the child comes off the stack: a node's lines, or as many of a
    /// leaf's first primitives in `store`. The address is a choice, not a
    /// branch, which would mispredict.
    #[inline(always)]
    fn prefetch(&self, index: u32, count: u32, store: LeafStore) {
        let node = self.nodes.as_ptr().wrapping_add(index as usize) as *const u8;
        let leaf = store.base.wrapping_add(index as usize * store.stride);
        let p = if count == INTERIOR { node } else { leaf };
        for line in 0..size_of::<WideNode<N, R>>() / 64 {
            prefetch_line(p.wrapping_add(64 * line));
        }
    }

    /// The store of a walk whose caller names none: a waiting leaf
    /// prefetches the root (always cached).
    fn root_store(&self) -> LeafStore {
        LeafStore { base: self.nodes.as_ptr() as *const u8, stride: 0 }
    }
}

/// Where a walk finds a leaf's primitives, for prefetching them: leaf
/// `index` starts at `base + index * stride`.
#[derive(Clone, Copy)]
struct LeafStore {
    base: *const u8,
    stride: usize,
}

impl LeafStore {
    fn of<T>(items: &[T]) -> LeafStore {
        LeafStore { base: items.as_ptr() as *const u8, stride: size_of::<T>() }
    }
}

/// Appends the wide node for binary node `root` (interior or, for a tree
/// that is a single leaf, a leaf) and its subtree; returns its index.
fn collapse_into<const N: usize, R: Real>(
    bvh: &Bvh<R>,
    root: usize,
    leaf: &impl Fn(u32, u32) -> (u32, u32),
    out: &mut Vec<WideNode<N, R>>,
) -> u32 {
    let nodes = &bvh.nodes;
    let child = |node: usize| Child { node, half_area: nodes[node].aabb().half_area() };
    let mut children: [Child<R>; N] = std::array::from_fn(|_| child(root));
    let mut len = 1;
    if nodes[root].count == 0 {
        children[0] = child(root + 1);
        children[1] = child(nodes[root].offset as usize);
        len = 2;
    }
    while len < N {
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
    let mut min = [[R::INFINITY; N]; 3];
    let mut max = [[R::NEG_INFINITY; N]; 3];
    out.push(WideNode { bounds: [min, max], index: [0; N], count: [0; N] });
    let mut index = [0u32; N];
    let mut count = [0u32; N];
    for (k, c) in children[..len].iter().enumerate() {
        let n = &nodes[c.node];
        let b: Aabb<R> = n.aabb();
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
    out[me] = WideNode { bounds: [min, max], index, count };
    me as u32
}

#[cfg(test)]
mod tests {
    use super::super::simd::{F4, F4x2};
    use super::*;

    fn boxes(n: usize, seed: u64) -> Vec<Aabb<f32>> {
        super::super::bvh::tests::scattered_boxes(n, seed, 0.3)
    }

    fn every_primitive_in_exactly_one_leaf<const N: usize>() {
        for n in [1, 3, 5, 9, 100, 20_000] {
            let bvh = Bvh::build(&boxes(n, 7));
            let wide = WideBvh::<N>::collapse(&bvh, |first, count| (first, count));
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
    fn every_primitive_is_in_exactly_one_leaf() {
        every_primitive_in_exactly_one_leaf::<4>();
        every_primitive_in_exactly_one_leaf::<8>();
    }

    /// The primitives of every leaf that `walk` visits, sorted.
    type Walk<'a> = &'a dyn Fn(&BoxRay<f32>) -> Vec<usize>;

    fn reaches_the_same_boxes_as_the_binary_tree(bvh: &Bvh<f32>, walks: &[Walk]) {
        let mut rng = crate::render::sampling::Rng::new(5, 0, 0);
        let mut next = || rng.next_f32() - 0.5;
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
            binary.sort();
            for walk in walks {
                assert_eq!(binary, walk(&ray));
            }
            found += binary.len();
        }
        assert!(found > 100, "{found}");
    }

    /// The primitives of every leaf a walk visits, sorted.
    fn visited<const N: usize, R: Real, L: NotGreater<N, R>>(
        wide: &WideBvh<N, R>,
        ray: &BoxRay<R>,
        ordered: bool,
    ) -> Vec<usize> {
        let mut out = Vec::new();
        let leaf = |first, end, _: &mut R| {
            out.extend(first..end);
            false
        };
        if ordered {
            wide.traverse::<L, _>(ray, R::ZERO, R::INFINITY, leaf);
        } else {
            wide.traverse_any::<L, _>(ray, R::ZERO, R::INFINITY, leaf);
        }
        out.sort();
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn visited_avx(wide: &Bvh8, ray: &BoxRay<f32>, ordered: bool) -> Vec<usize> {
        visited::<8, f32, super::super::simd::F8>(wide, ray, ordered)
    }

    #[test]
    fn traversal_reaches_the_same_boxes_as_the_binary_tree() {
        let input = boxes(5000, 99);
        let bvh = Bvh::build(&input);
        let four = Bvh4::collapse(&bvh, |first, count| (first, count));
        let eight = Bvh8::collapse(&bvh, |first, count| (first, count));
        let mut walks: Vec<Walk> = Vec::new();
        let w4 = |r: &BoxRay<f32>| visited::<4, f32, F4>(&four, r, true);
        let w4_any = |r: &BoxRay<f32>| visited::<4, f32, F4>(&four, r, false);
        let w8 = |r: &BoxRay<f32>| visited::<8, f32, F4x2>(&eight, r, true);
        let w8_any = |r: &BoxRay<f32>| visited::<8, f32, F4x2>(&eight, r, false);
        walks.extend([&w4 as Walk, &w4_any, &w8, &w8_any]);
        #[cfg(target_arch = "x86_64")]
        let (avx, avx_any);
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            avx = |r: &BoxRay<f32>| unsafe { visited_avx(&eight, r, true) };
            avx_any = |r: &BoxRay<f32>| unsafe { visited_avx(&eight, r, false) };
            walks.extend([&avx as Walk, &avx_any]);
        }
        reaches_the_same_boxes_as_the_binary_tree(&bvh, &walks);
    }

    #[test]
    fn a_nan_ray_visits_no_unused_lane() {
        // Three boxes: the root has unused lanes in both widths.
        let input = boxes(3, 1);
        let bvh = Bvh::build(&input);
        let ray = BoxRay::new([f32::NAN; 3], [f32::NAN; 3]);
        let four = Bvh4::collapse(&bvh, |first, count| (first, count));
        let eight = Bvh8::collapse(&bvh, |first, count| (first, count));
        let mut walks =
            vec![visited::<4, f32, F4>(&four, &ray, true), visited::<8, f32, F4x2>(&eight, &ray, true)];
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            walks.push(unsafe { visited_avx(&eight, &ray, true) });
        }
        for got in walks {
            assert!(got.len() <= input.len() && got.iter().all(|&i| i < input.len()), "{got:?}");
        }
    }

    /// The boxes of [`boxes`] in `f64`, translated far from the origin, where
    /// `f32` could no longer tell them apart.
    fn far_boxes(n: usize, seed: u64) -> Vec<Aabb<f64>> {
        let far = 1.0e5;
        boxes(n, seed)
            .iter()
            .map(|b| Aabb {
                min: b.min.map(|x| x as f64 * 1e-4 + far),
                max: b.max.map(|x| x as f64 * 1e-4 + far),
            })
            .collect()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn visited_f64_avx(wide: &SceneBvh, ray: &BoxRay<f64>, ordered: bool) -> Vec<usize> {
        visited::<4, f64, super::super::simd::F64x4>(wide, ray, ordered)
    }

    #[test]
    fn the_f64_scene_tree_reaches_the_same_boxes_as_the_binary_tree() {
        use super::super::bvh::Leaves;
        use super::super::simd::F64x2x2;
        let input = far_boxes(3000, 42);
        for leaves in [Leaves::MESH, Leaves::SINGLE] {
            let bvh = Bvh::build_with(&input, leaves);
            let wide = SceneBvh::collapse(&bvh, |first, count| (first, count));
            let mut seen = vec![0u32; input.len()];
            for (first, count) in wide.leaves() {
                seen[first..first + count].iter_mut().for_each(|s| *s += 1);
            }
            assert!(seen.iter().all(|&s| s == 1));
            let mut rng = crate::render::sampling::Rng::new(11, 0, 0);
            let mut next = || rng.next_f64() - 0.5;
            let mut found = 0;
            for _ in 0..300 {
                // Origins around the cluster (1e-3 across, 1e5 from the origin).
                let o = [1.0e5 + 2e-3 * next(), 1.0e5 + 2e-3 * next(), 1.0e5 + 2e-3 * next()];
                let ray = BoxRay::new(o, [next(), next(), next()]);
                let mut binary = Vec::new();
                bvh.traverse(&ray, 0.0, f64::INFINITY, |first, end, _| {
                    binary.extend(first..end);
                    false
                });
                binary.sort();
                // The same leaves: a wide child's box is a binary leaf's box,
                // tested with the same operations.
                for ordered in [true, false] {
                    assert_eq!(binary, visited::<4, f64, F64x2x2>(&wide, &ray, ordered));
                    #[cfg(target_arch = "x86_64")]
                    if std::is_x86_feature_detected!("avx2") {
                        // SAFETY: the CPU has AVX2 (checked just above).
                        assert_eq!(binary, unsafe { visited_f64_avx(&wide, &ray, ordered) });
                    }
                }
                found += binary.len();
            }
            assert!(found > 100, "{found}");
        }
    }

    #[test]
    fn the_ordered_f64_walk_stops_at_the_nearest_hit() {
        use super::super::bvh::Leaves;
        use super::super::simd::F64x2x2;
        let input = far_boxes(2000, 3);
        let bvh = Bvh::build_with(&input, Leaves::SINGLE);
        let wide = SceneBvh::collapse(&bvh, |first, count| (first, count));
        let mut rng = crate::render::sampling::Rng::new(12, 0, 0);
        let mut next = || rng.next_f64() - 0.5;
        for _ in 0..300 {
            let o = [1.0e5 + 2e-3 * next(), 1.0e5 + 2e-3 * next(), 1.0e5 + 2e-3 * next()];
            let ray = BoxRay::new(o, [next(), next(), next()]);
            // Brute force: the nearest entry over all boxes.
            let want =
                input.iter().filter_map(|b| b.hit(&ray, 0.0, f64::INFINITY)).fold(f64::INFINITY, f64::min);
            let mut got = f64::INFINITY;
            wide.traverse::<F64x2x2, _>(&ray, 0.0, f64::INFINITY, |first, end, t_max| {
                for i in first..end {
                    if let Some(t) = input[bvh.order[i] as usize].hit(&ray, 0.0, *t_max) {
                        got = got.min(t);
                        *t_max = got;
                    }
                }
                false
            });
            assert_eq!(got.to_bits(), want.to_bits());
        }
    }
}
