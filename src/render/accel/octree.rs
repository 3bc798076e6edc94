//! The octree of the format's effects block: objects go by their bounding
//! boxes into an octree of cubes, split in eight while a node holds more
//! than "max objects per leaf" (within a depth limit, and only while a split
//! separates the objects, see [`Octree::build`]); an object overlapping
//! several leaves is listed in each. Each cell keeps the box around its
//! objects within it (its content box), and the tree every object's box.
//! Unbounded objects are not in it (the world tests them separately).
//!
//! A split cell stores its occupied children's content boxes side by side
//! (structure of arrays, `f64`), so one visit tests them all with SIMD
//! lanes ([`Lanes`]): one test of four lanes where at most four octants are
//! occupied (a 256-byte node), two otherwise (512 bytes). The children the
//! ray does not cross inside their content box are never loaded or pushed,
//! and the ones it crosses come with their entry times. Their order needs
//! no sorting: in the frame where the ray is mirrored so that every
//! direction component is non-negative, a ray only ever moves from an
//! octant to one whose index has more bits set, so the children it
//! crosses, taken in increasing mirrored octant, are in the order the ray
//! meets them (the order of the parametric traversal of Revelles, Ureña
//! and Lastra 2000, without its mid-plane times). The walk is iterative,
//! nearer children first (the nearest next, the others over a stack, their
//! nodes prefetched), and skips every waiting child whose entry lies beyond
//! the current `t_max`, so closest-hit queries stop early (shadow rays,
//! for which any order will do, skip the ordering: [`Octree::traverse_any`]).
//! The lanes are the caller's choice (SSE2 halves, or AVX where the world
//! found it), as for the scene BVH.
//!
//! A leaf's entries are taken four at a time, in [`Chunk`]s that carry
//! their objects' boxes side by side (rounded outwards to `f32`): their
//! stamps, then one lane test of the new ones' boxes with the operations
//! of the BVH's conservative slab test ([`Aabb::hit`]).
//!
//! An object listed in several leaves is handed to the caller once per ray
//! (a [`Mailbox`] of per-object ray stamps), and only if the ray crosses its
//! box: for closest hit a second test could not find anything new (the
//! first one already searched the whole interval, and `t_max` only
//! shrinks), and any-hit (shadow) queries must not attenuate twice.

use super::Real;
use super::beam::{Beam, BeamCells, BeamTree};
use super::bvh::{Aabb, BoxRay};
use super::simd::Lanes;
use std::mem::MaybeUninit;
use std::ops::Add;

/// Levels below the root at most.
pub const MAX_DEPTH: u32 = 8;

/// A visit pushes at most seven children (the nearest one is taken next),
/// and split nodes are at most `MAX_DEPTH` deep: the most a traversal stack
/// ever holds.
const STACK_SIZE: usize = 7 * MAX_DEPTH as usize + 1;

/// Objects are put in every cell their box comes within this fraction of
/// the root's size of, and content boxes are widened by it: the ray's entry
/// and exit times are computed with rounding, and an object touching a
/// cell boundary must not fall between the two cells.
const CELL_MARGIN: f64 = 1e-9;

/// The `count` of a split child with at most four occupied octants (its
/// `index` is a [`Quad`]).
const QUAD: u32 = u32::MAX;
/// The `count` of a split child with more (its `index` is an [`Oct`]).
const OCT: u32 = u32::MAX - 1;

/// A split cell: its occupied children (those that are not empty leaves),
/// child `c` being the octant on the high side of the mid-plane along axis
/// `k` where bit `k` of `c` is set, in `N = 4 H` lanes. The occupied
/// children take the first lanes, in increasing `c`. A cell with at most
/// four (a layer of objects only fills four octants) is a [`Quad`]: one
/// test of four lanes, and four cache lines, like a node of the scene BVH.
#[derive(Clone, Debug, PartialEq)]
#[repr(C, align(64))]
struct SplitNode<const N: usize, const H: usize> {
    /// `bounds[half][3 side + axis][lane]`: the content boxes of the
    /// children in lanes `4 half + lane`, minima (`side` 0) and maxima (1).
    /// An unused lane's box is empty (`+inf` minima, `-inf` maxima).
    bounds: [[[f64; 4]; 6]; H],
    /// Per lane: a split child's node, or a leaf's first chunk in `items`.
    index: [u32; N],
    /// Per lane: [`QUAD`], [`OCT`], or a leaf's number of objects.
    count: [u32; N],
    /// Per lane: its child's octant `c`.
    octant: [u8; N],
    /// Per octant: the lane that holds it (if occupied).
    lane: [u8; 8],
    /// How many lanes are in use.
    used: u8,
}

/// A split cell of at most four occupied octants: 256 bytes.
type Quad = SplitNode<4, 1>;
/// A split cell of five to eight: 512 bytes.
type Oct = SplitNode<8, 2>;

/// Four entries of a leaf and their objects' boxes, planes indexed as in
/// [`SplitNode::bounds`] (`planes[3 side + axis][lane]`, side 0 the
/// minima, 1 the maxima), so the box test loads each plane it needs with
/// one instruction. Gathering the planes from a box per object instead
/// took about 40 of the 86 instructions of a chunk on 10,000 spheres, and
/// four cache lines to this chunk's two. The planes are `f32`, rounded
/// outwards: the box stays conservative (the exact test decides), and an
/// entry costs 32 bytes (28 and its share of the chunk's padding to 128),
/// against 4 per entry and 64 per object for boxes kept once per object,
/// which is less wherever objects are listed in fewer than about 2.3
/// leaves on average.
///
/// Tested before the object itself, the box spares the exact test (a
/// division and a square root for a sphere) for most objects of a leaf the
/// ray passes beside.
#[derive(Clone, Debug, PartialEq)]
#[repr(C, align(64))]
struct Chunk {
    /// The objects (input indices), read first (their stamps).
    objects: [u32; 4],
    planes: [[f32; 4]; 6],
}

// Two cache lines: the memory figures of docs/renderer.md count on it.
const _: () = assert!(size_of::<Chunk>() == 128);

impl Chunk {
    /// The chunk of `objects`, their boxes' planes taken from `rounded`
    /// (per object, from [`rounded_planes`]).
    fn new(objects: [u32; 4], rounded: &[[f32; 6]]) -> Chunk {
        let boxes = objects.map(|i| &rounded[i as usize]);
        Chunk { objects, planes: std::array::from_fn(|p| boxes.map(|b| b[p])) }
    }
}

/// A box's planes (`3 side + axis`) as `f32`, rounded outwards: once per
/// object, not per chunk (an object may be listed in thousands).
fn rounded_planes(b: &Aabb<f64>) -> [f32; 6] {
    std::array::from_fn(|p| if p < 3 { f32::from_f64_down(b.min[p]) } else { f32::from_f64_up(b.max[p - 3]) })
}

/// `plane_offsets(row)[flip]`: the byte offsets of the planes a ray enters
/// (entries 0-2, by axis) and leaves (3-5) through, in six rows
/// `3 side + axis` of `row` bytes each, where bit `k` of `flip` is set for
/// a negative direction component `k`. A table whose row a ray refers to
/// (copied per ray, 24 instructions; worked out from the direction, the
/// offsets took about 45).
const fn plane_offsets(row: usize) -> [[usize; 6]; 8] {
    let mut table = [[0; 6]; 8];
    let mut flip = 0;
    while flip < 8 {
        let mut i = 0;
        while i < 6 {
            let (k, far) = (i % 3, i / 3);
            table[flip][i] = (3 * ((flip >> k & 1) ^ far) + k) * row;
            i += 1;
        }
        flip += 1;
    }
    table
}

static NODE_PLANES: [[usize; 6]; 8] = plane_offsets(size_of::<[f64; 4]>());
static CHUNK_PLANES: [[usize; 6]; 8] = plane_offsets(size_of::<[f32; 4]>());

/// The per-ray data of the box tests, in lanes: the ray's own inverse
/// direction (infinite components included), with the scalar slab test's
/// operations in its order, so that the NaN of `0 * inf` (an origin on a
/// slab plane of a parallel ray) is ignored and errs towards a hit.
struct RayLanes<L> {
    o: [L; 3],
    inv: [L; 3],
    /// The byte offsets, in a half of [`SplitNode::bounds`], of the planes
    /// the ray enters (`node_planes[k]`, axis `k`) and leaves
    /// (`node_planes[3 + k]`) through, and the same planes' in
    /// [`Chunk::planes`]: a row of a table, picked once per ray. As indices, each box
    /// test scaled them again (six shifts a node on 10,000 spheres, with
    /// the indices spilled).
    node_planes: &'static [usize; 6],
    chunk_planes: &'static [usize; 6],
    t_min: L,
}

impl<L: Lanes<4, f64>> RayLanes<L> {
    #[inline(always)]
    fn new(ray: &BoxRay<f64>, t_min: f64) -> RayLanes<L> {
        let flip = ray.octant();
        RayLanes {
            o: ray.o.map(L::splat),
            inv: ray.inv_d.map(L::splat),
            node_planes: &NODE_PLANES[flip],
            chunk_planes: &CHUNK_PLANES[flip],
            t_min: L::splat(t_min),
        }
    }

    /// [`Aabb::hit`] (the BVH's conservative slab test, which never misses
    /// a box the ray touches) on a chunk's four boxes at once, with its
    /// operations in its order, so it decides as the scalar test does on
    /// the rounded boxes: bit `j` set where the ray may cross box `j` in
    /// `(t_min, t_max)`.
    #[inline(always)]
    fn crosses(&self, chunk: &Chunk, t_max: f64) -> u32 {
        let base = (&chunk.planes as *const [[f32; 4]; 6]).cast::<u8>();
        // SAFETY: `chunk_planes` holds offsets of whole planes inside
        // `planes` (`RayLanes::new`).
        let plane = |i: usize| L::load_f32(unsafe { &*base.add(self.chunk_planes[i]).cast::<[f32; 4]>() });
        let x0 = (plane(0) - self.o[0]) * self.inv[0];
        let x1 = (plane(3) - self.o[0]) * self.inv[0];
        let y0 = (plane(1) - self.o[1]) * self.inv[1];
        let y1 = (plane(4) - self.o[1]) * self.inv[1];
        let z0 = (plane(2) - self.o[2]) * self.inv[2];
        let z1 = (plane(5) - self.o[2]) * self.inv[2];
        let near = x0.max(y0.max(z0.max(self.t_min)));
        let far = x1.min(y1.min(z1));
        // `far >= 0 ? far (1 + s) : far (1 - s)` is the larger product.
        let widened = (far * L::splat(1.0 + f64::SLAB_SLACK)).max(far * L::splat(1.0 - f64::SLAB_SLACK));
        near.le_mask(widened.min(L::splat(t_max)))
    }
}

/// An octree over object boxes.
#[derive(Clone, Debug, PartialEq)]
pub struct Octree {
    /// The split cells, by number of occupied octants.
    quads: Vec<Quad>,
    octs: Vec<Oct>,
    /// The root as a child: `(index, count)` as in [`SplitNode`].
    root: (u32, u32),
    /// The root cell (a cube).
    cube: Aabb<f64>,
    /// Leaf contents, each leaf's contiguous, in chunks of four, the last
    /// one filled up with copies of the leaf's last entry: a
    /// copy is never new to the mailbox (its first lane has just been
    /// stamped), so it drops out of the chunk's test by itself, and the walk
    /// takes whole chunks without a short-chunk case.
    items: Vec<Chunk>,
    /// The number of input objects (the size a [`Mailbox`] needs).
    objects: usize,
}

/// Per-thread state of octree queries: which objects the current query
/// has already handed out (the query's stamp per object, a new stamp per
/// query, so starting a query costs nothing and checking an object is one
/// load).
#[derive(Clone, Debug, Default)]
pub struct Mailbox {
    stamps: Vec<u32>,
    current: u32,
}

impl Mailbox {
    /// Starts a query over `objects` objects.
    #[inline(always)]
    pub(super) fn begin(&mut self, objects: usize) {
        if self.stamps.len() < objects {
            self.stamps.resize(objects, 0);
        }
        self.current = self.current.wrapping_add(1);
        if self.current == 0 {
            // After 2^32 queries old stamps could match again.
            self.stamps.fill(0);
            self.current = 1;
        }
    }

    /// Whether the current query meets `object` for the first time (and
    /// marks it met).
    #[inline(always)]
    pub(super) fn first_meeting(&mut self, object: u32) -> bool {
        let stamp = &mut self.stamps[object as usize];
        let first = *stamp != self.current;
        *stamp = self.current;
        first
    }
}

fn overlaps(a: &Aabb<f64>, b: &Aabb<f64>, margin: f64) -> bool {
    (0..3).all(|k| a.min[k] <= b.max[k] + margin && b.min[k] <= a.max[k] + margin)
}

/// `MIRRORED[flip][octants]`: bit `m` set where bit `m ^ flip` of
/// `octants` is (eight bits), i.e. a set of octants in the mirrored
/// frame's index order.
const MIRRORED: [[u8; 256]; 8] = {
    let mut table = [[0u8; 256]; 8];
    let mut flip = 0;
    while flip < 8 {
        let mut mask = 0;
        while mask < 256 {
            let mut m = 0;
            while m < 8 {
                if mask >> (m ^ flip) & 1 == 1 {
                    table[flip][mask] |= 1 << m;
                }
                m += 1;
            }
            mask += 1;
        }
        flip += 1;
    }
    table
};

impl<const N: usize, const H: usize> SplitNode<N, H> {
    /// A node over `children`: (octant, child as `(index, count)`, content
    /// box), in increasing octant, at most `N` of them.
    fn new(children: &[(usize, (u32, u32), Aabb<f64>)]) -> SplitNode<N, H> {
        const { assert!(N == 4 * H) };
        let mut n = SplitNode {
            bounds: [std::array::from_fn(|i| [if i < 3 { f64::INFINITY } else { f64::NEG_INFINITY }; 4]); H],
            index: [0; N],
            count: [0; N],
            octant: [0; N],
            lane: [0; 8],
            used: children.len() as u8,
        };
        for (l, &(c, (index, count), b)) in children.iter().enumerate() {
            (n.index[l], n.count[l], n.octant[l], n.lane[c]) = (index, count, c as u8, l as u8);
            for k in 0..3 {
                n.bounds[l / 4][k][l % 4] = b.min[k];
                n.bounds[l / 4][3 + k][l % 4] = b.max[k];
            }
        }
        n
    }

    /// The children whose content box the beam may meet, waiting in `cells`
    /// with their distance bounds, four lanes at a time.
    #[inline(always)]
    fn beam_children<L: Lanes<4, f64> + Add<Output = L>>(&self, beam: &Beam, cells: &mut BeamCells) {
        for h in 0..H {
            let used = (self.used as usize).saturating_sub(4 * h).min(4);
            let mut meet = beam.may_meet_lanes::<L>(&self.bounds[h]) & ((1 << used) - 1);
            if meet == 0 {
                continue;
            }
            let bounds = beam.distance_bounds::<L>(&self.bounds[h]);
            while meet != 0 {
                let j = meet.trailing_zeros() as usize;
                meet &= meet - 1;
                let l = (4 * h + j) % N;
                cells.wait(bounds[j], (self.index[l], self.count[l]));
            }
        }
    }

    /// Which lanes' children the ray crosses inside their content box
    /// within `(t_min, t_max)` (bit `l` for lane `l`), and their entry
    /// times.
    #[inline(always)]
    fn hit<L: Lanes<4, f64>>(&self, r: &RayLanes<L>, t_max: L) -> (u32, [f64; N]) {
        let mut near = [0.0; N];
        let mut mask = 0;
        for h in 0..H {
            let (m, entry) = self.half_hit(h, r, t_max);
            mask |= m << (4 * h);
            near[4 * h..4 * h + 4].copy_from_slice(&entry.to_array());
        }
        (mask, near)
    }

    /// [`SplitNode::hit`] on lanes `4 half .. 4 half + 4`: the slab test
    /// without the widened far distance (content boxes carry a margin far
    /// larger than its rounding).
    // Written out, not as closures: the AVX build needs every step inlined
    // into the caller compiled with AVX.
    #[inline(always)]
    fn half_hit<L: Lanes<4, f64>>(&self, half: usize, r: &RayLanes<L>, t_max: L) -> (u32, L) {
        let b = (&self.bounds[half] as *const [[f64; 4]; 6]).cast::<u8>();
        // SAFETY: `node_planes` holds offsets of whole planes inside a
        // half of `bounds` (`RayLanes::new`).
        let slab = |i: usize| {
            (L::load(unsafe { &*b.add(r.node_planes[i]).cast::<[f64; 4]>() }) - r.o[i % 3]) * r.inv[i % 3]
        };
        let [x0, y0, z0, x1, y1, z1] = [slab(0), slab(1), slab(2), slab(3), slab(4), slab(5)];
        let near = x0.max(y0.max(z0.max(r.t_min)));
        let far = x1.min(y1.min(z1.min(t_max)));
        (near.le_mask(far), near)
    }

    /// One visit: the child to go to next, the other crossed children
    /// pushed onto `stack[*sp..]` farthest first; `None` when the ray
    /// crosses none.
    #[inline(always)]
    fn step<L: Lanes<4, f64>, const ORDERED: bool>(
        &self,
        tree: &Octree,
        r: &RayLanes<L>,
        t_max: f64,
        flip: usize,
        stack: &mut [MaybeUninit<(f64, u32, u32)>; STACK_SIZE],
        sp: &mut usize,
    ) -> Option<(u32, u32)> {
        let (mask, near) = self.hit(r, L::splat(t_max));
        if mask == 0 {
            return None;
        }
        if mask & (mask - 1) == 0 {
            // One child crossed (the common case deep in the tree): no
            // order to find.
            let l = super::only_lane::<N>(mask);
            return Some((self.index[l], self.count[l]));
        }
        if !ORDERED {
            // Any order will do: the highest lane next, the others waiting.
            let top = 31 - mask.leading_zeros() as usize;
            let mut lanes = mask & ((1 << self.used) - 1) & !(1 << top);
            while lanes != 0 {
                let l = lanes.trailing_zeros() as usize % N;
                lanes &= lanes - 1;
                stack[*sp] = MaybeUninit::new((near[l], self.index[l], self.count[l]));
                tree.prefetch(self.index[l], self.count[l]);
                *sp += 1;
            }
            return Some((self.index[top % N], self.count[top % N]));
        }
        // The crossed children in the order the ray meets them: increasing
        // octant in the mirrored frame. The nearest next; the others wait,
        // farthest lowest.
        let mut octants = 0usize;
        // (A NaN ray crosses unused lanes too.)
        let mut lanes = mask & ((1 << self.used) - 1);
        while lanes != 0 {
            octants |= 1 << self.octant[lanes.trailing_zeros() as usize % N];
            lanes &= lanes - 1;
        }
        let mut mirrored = MIRRORED[flip & 7][octants & 0xff] as u32;
        let first = self.lane[(mirrored.trailing_zeros() as usize ^ flip) & 7] as usize % N;
        mirrored &= mirrored.wrapping_sub(1);
        while mirrored != 0 {
            let m = 31 - mirrored.leading_zeros() as usize;
            mirrored ^= 1 << m;
            let l = self.lane[(m ^ flip) & 7] as usize % N;
            stack[*sp] = MaybeUninit::new((near[l], self.index[l], self.count[l]));
            tree.prefetch(self.index[l], self.count[l]);
            *sp += 1;
        }
        Some((self.index[first], self.count[first]))
    }
}

impl Octree {
    /// Builds over `boxes` with at most `max_per_leaf` objects per leaf
    /// where the depth limit allows and the objects do not straddle the
    /// octants: a node stays a leaf when splitting it would leave each
    /// octant, on average, with 7/8 or more of its objects.
    pub fn build(boxes: &[Aabb<f64>], max_per_leaf: usize) -> Octree {
        let mut tree = Octree {
            quads: Vec::new(),
            octs: Vec::new(),
            root: (0, 0),
            cube: Aabb::EMPTY,
            items: Vec::new(),
            objects: boxes.len(),
        };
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
        let all: Vec<u32> = (0..boxes.len() as u32).filter(|&i| !boxes[i as usize].is_empty()).collect();
        let margin = CELL_MARGIN * 2.0 * half;
        let rounded: Vec<[f32; 6]> = boxes.iter().map(rounded_planes).collect();
        tree.root = tree.fill(cube, all, boxes, &rounded, max_per_leaf.max(1), margin, 0).0;
        tree.cube = cube;
        tree
    }

    /// Puts `items` into the cell `cube`: a leaf, or a split node whose
    /// children are filled in turn. Returns the cell as a child
    /// `(index, count)` and its content box.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &mut self,
        cube: Aabb<f64>,
        items: Vec<u32>,
        boxes: &[Aabb<f64>],
        rounded: &[[f32; 6]],
        max: usize,
        margin: f64,
        depth: u32,
    ) -> ((u32, u32), Aabb<f64>) {
        if items.is_empty() {
            return ((0, 0), Aabb::EMPTY);
        }
        let mut content = Aabb::EMPTY;
        for &i in &items {
            content.grow(&boxes[i as usize]);
        }
        let content = Aabb {
            min: std::array::from_fn(|k| (content.min[k] - margin).max(cube.min[k] - margin)),
            max: std::array::from_fn(|k| (content.max[k] + margin).min(cube.max[k] + margin)),
        };
        let make_leaf = |tree: &mut Octree, items: Vec<u32>| {
            let leaf = (tree.items.len() as u32, items.len() as u32);
            tree.items.extend(
                items.chunks(4).map(|c| Chunk::new(std::array::from_fn(|j| c[j.min(c.len() - 1)]), rounded)),
            );
            (leaf, content)
        };
        if items.len() <= max || depth >= MAX_DEPTH {
            return make_leaf(self, items);
        }
        let mid: [f64; 3] = std::array::from_fn(|k| 0.5 * (cube.min[k] + cube.max[k]));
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
        let mut filled = Vec::new();
        for (c, (cb, inside)) in children.into_iter().enumerate() {
            if !inside.is_empty() {
                let (child, b) = self.fill(cb, inside, boxes, rounded, max, margin, depth + 1);
                filled.push((c, child, b));
            }
        }
        let node = if filled.len() <= 4 {
            self.quads.push(Quad::new(&filled));
            (self.quads.len() as u32 - 1, QUAD)
        } else {
            self.octs.push(Oct::new(&filled));
            (self.octs.len() as u32 - 1, OCT)
        };
        (node, content)
    }

    /// Starts loading a waiting child into the cache (its node, or a
    /// leaf's entries), so it is there when the child comes off the stack;
    /// the address is chosen without a branch, which would mispredict.
    #[inline(always)]
    fn prefetch(&self, index: u32, count: u32) {
        let quad = self.quads.as_ptr().wrapping_add(index as usize) as *const u8;
        let oct = self.octs.as_ptr().wrapping_add(index as usize) as *const u8;
        let entries = self.items.as_ptr().wrapping_add(index as usize) as *const u8;
        let p = if count == QUAD {
            quad
        } else if count == OCT {
            oct
        } else {
            entries
        };
        for line in 0..size_of::<Quad>() / 64 {
            super::prefetch_line(p.wrapping_add(64 * line));
        }
    }

    /// Number of cells, leaves and split ones (for statistics).
    pub fn len(&self) -> usize {
        if self.objects == 0 { 0 } else { 1 + 8 * (self.quads.len() + self.octs.len()) }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Visits, once each, the objects of the leaves the ray crosses in
    /// `(t_min, t_max)`, nearer leaves first; `visit(object, &mut t_max)`
    /// may shrink `t_max` and returns `true` to stop. `mailbox` is the
    /// calling thread's (any one will do; it is only reused to save
    /// allocating per ray). The children's box tests run in lanes `L`
    /// (the caller's choice of instruction set, as for the scene BVH).
    #[inline(always)]
    pub fn traverse<L: Lanes<4, f64>>(
        &self,
        ray: &BoxRay<f64>,
        t_min: f64,
        t_max: f64,
        mailbox: &mut Mailbox,
        visit: impl FnMut(u32, &mut f64) -> bool,
    ) {
        self.search::<L, true>(ray, t_min, t_max, mailbox, visit)
    }

    /// [`Octree::traverse`] without putting crossed children in order: for
    /// queries that want any hit or every hit (shadow rays), where the
    /// order does not matter.
    #[inline(always)]
    pub fn traverse_any<L: Lanes<4, f64>>(
        &self,
        ray: &BoxRay<f64>,
        t_min: f64,
        t_max: f64,
        mailbox: &mut Mailbox,
        visit: impl FnMut(u32, &mut f64) -> bool,
    ) {
        self.search::<L, false>(ray, t_min, t_max, mailbox, visit)
    }

    #[inline(always)]
    fn search<L: Lanes<4, f64>, const ORDERED: bool>(
        &self,
        ray: &BoxRay<f64>,
        t_min: f64,
        t_max: f64,
        mailbox: &mut Mailbox,
        mut visit: impl FnMut(u32, &mut f64) -> bool,
    ) {
        if self.objects == 0 {
            return;
        }
        let mut t_max = t_max;
        mailbox.begin(self.objects);
        let Mailbox { stamps, current } = mailbox;
        let current = *current;
        // In the frame where the ray is mirrored so that every direction
        // component is non-negative, `flip` maps child indices back.
        let flip = ray.octant();
        let r = RayLanes::<L>::new(ray, t_min);
        // Entries are written before they are read (below `sp`), so the
        // stack needs no initialisation.
        let mut stack: [MaybeUninit<(f64, u32, u32)>; STACK_SIZE] =
            [const { MaybeUninit::uninit() }; STACK_SIZE];
        let mut sp = 0usize;
        let (mut index, mut count) = self.root;
        loop {
            let split = match count {
                // SAFETY: `fill` only stores indices of nodes it pushed.
                QUAD => Some(
                    unsafe { self.quads.get_unchecked(index as usize) }
                        .step::<L, ORDERED>(self, &r, t_max, flip, &mut stack, &mut sp),
                ),
                OCT => Some(
                    unsafe { self.octs.get_unchecked(index as usize) }
                        .step::<L, ORDERED>(self, &r, t_max, flip, &mut stack, &mut sp),
                ),
                _ => None,
            };
            if let Some(next) = split {
                if let Some(child) = next {
                    (index, count) = child;
                    continue;
                }
            } else {
                // Four entries at a time: the stamps first (an object
                // listed in several leaves is mostly met again in a later
                // one, where it costs a load), then one box test for the
                // new ones. An object is stamped when first met whether or
                // not the ray crosses its box: the test over
                // `(t_min, t_max)` fails again in any later leaf, as
                // `t_max` only shrinks.
                // SAFETY: `fill` stores a leaf's `count` entries from its
                // `index`, in whole chunks.
                let chunks =
                    unsafe { self.items.get_unchecked(index as usize..(index + count.div_ceil(4)) as usize) };
                for chunk in chunks {
                    let lanes = &chunk.objects;
                    let mut new = 0;
                    for (j, &i) in lanes.iter().enumerate() {
                        // SAFETY: `fill` lists only input indices, and
                        // `begin` made `stamps` as long as the input.
                        let stamp = unsafe { stamps.get_unchecked_mut(i as usize) };
                        if *stamp != current {
                            *stamp = current;
                            new |= 1 << j;
                        }
                    }
                    if new == 0 {
                        continue;
                    }
                    let mut hit = r.crosses(chunk, t_max) & new;
                    while hit != 0 {
                        let i = lanes[hit.trailing_zeros() as usize];
                        hit &= hit - 1;
                        if visit(i, &mut t_max) {
                            return;
                        }
                    }
                }
            }
            // The next waiting child that starts before the nearest hit.
            // SAFETY: every slot below `sp` was written by a push above.
            match unsafe { super::next_waiting(&stack, &mut sp, t_max) } {
                Some(next) => (index, count) = next,
                None => return,
            }
        }
    }
}

impl BeamTree for Octree {
    fn stamped_objects(&self) -> usize {
        self.objects
    }

    /// The largest magnitude of a coordinate of the tree's cube.
    fn reach(&self) -> f64 {
        self.cube.min.iter().chain(&self.cube.max).fold(0.0, |m, x| m.max(x.abs()))
    }

    fn beam_root(&self, beam: &Beam) -> Option<(f64, (u32, u32))> {
        (self.objects > 0 && beam.may_meet(&self.cube)).then(|| (beam.distance_bound(&self.cube), self.root))
    }

    /// A split cell's children, four at a time; a leaf's objects, a chunk
    /// at a time, each the first time the query meets it (the tree lists
    /// an object in every leaf it overlaps).
    #[inline(always)]
    fn beam_open<L: Lanes<4, f64> + Add<Output = L>>(
        &self,
        beam: &Beam,
        (index, count): (u32, u32),
        cells: &mut BeamCells,
    ) {
        match count {
            QUAD => self.quads[index as usize].beam_children::<L>(beam, cells),
            OCT => self.octs[index as usize].beam_children::<L>(beam, cells),
            _ => {
                let chunks = &self.items[index as usize..(index + count.div_ceil(4)) as usize];
                for chunk in chunks {
                    let mut new = 0;
                    for (j, &i) in chunk.objects.iter().enumerate() {
                        new |= (cells.first_meeting(i) as u32) << j;
                    }
                    if new == 0 {
                        continue;
                    }
                    let mut meet = beam.may_meet_lanes::<L>(&chunk.planes) & new;
                    if meet == 0 {
                        continue;
                    }
                    let bounds = beam.distance_bounds::<L>(&chunk.planes);
                    while meet != 0 {
                        let j = meet.trailing_zeros() as usize % 4;
                        meet &= meet - 1;
                        cells.found(bounds[j], chunk.objects[j]);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::simd::F64x2x2;
    use super::*;

    /// A cell of the tree as the tests see it.
    struct Cell {
        cube: Aabb<f64>,
        depth: u32,
        /// A leaf's number of objects; `None` where the cell is split.
        leaf: Option<u32>,
    }

    impl<const N: usize, const H: usize> SplitNode<N, H> {
        /// The used lanes: (octant, child, content box), checked against
        /// the octant-to-lane map.
        fn lanes(&self) -> Vec<(usize, (u32, u32), Aabb<f64>)> {
            (0..self.used as usize)
                .map(|l| {
                    let c = self.octant[l] as usize;
                    assert_eq!(self.lane[c] as usize, l);
                    let b = &self.bounds[l / 4];
                    let content = Aabb {
                        min: std::array::from_fn(|k| b[k][l % 4]),
                        max: std::array::from_fn(|k| b[3 + k][l % 4]),
                    };
                    (c, (self.index[l], self.count[l]), content)
                })
                .collect()
        }

        /// Every child the scalar slab test finds on its content box is in
        /// the lanes' mask, and no unused lane (for a ray that is not NaN);
        /// the number found.
        fn check_lanes(&self, ray: &BoxRay<f64>) -> usize {
            let (mask, _) = self.hit(&RayLanes::<F64x2x2>::new(ray, 0.0), F64x2x2::splat(f64::INFINITY));
            let mut found = 0;
            for (l, (_, _, content)) in self.lanes().iter().enumerate() {
                if content.hit(ray, 0.0, f64::INFINITY).is_some() {
                    assert!(mask >> l & 1 == 1, "{ray:?} misses lane {l} of {self:?}");
                    found += 1;
                }
            }
            if !ray.o[0].is_nan() {
                assert_eq!(mask >> self.used, 0, "{ray:?} crosses an unused lane");
            }
            found
        }
    }

    impl Octree {
        /// Every cell, parents before children.
        fn cells(&self) -> Vec<Cell> {
            let mut out = Vec::new();
            if self.is_empty() {
                return out;
            }
            let mut todo = vec![(self.root, self.cube, 0)];
            while let Some(((index, count), cube, depth)) = todo.pop() {
                let lanes = match count {
                    QUAD => self.quads[index as usize].lanes(),
                    OCT => self.octs[index as usize].lanes(),
                    _ => {
                        out.push(Cell { cube, depth, leaf: Some(count) });
                        continue;
                    }
                };
                out.push(Cell { cube, depth, leaf: None });
                let mid: [f64; 3] = std::array::from_fn(|k| 0.5 * (cube.min[k] + cube.max[k]));
                for c in 0..8 {
                    let pick = |k: usize| {
                        if c >> k & 1 == 0 { (cube.min[k], mid[k]) } else { (mid[k], cube.max[k]) }
                    };
                    let child = Aabb {
                        min: std::array::from_fn(|k| pick(k).0),
                        max: std::array::from_fn(|k| pick(k).1),
                    };
                    let child_ref = lanes.iter().find(|l| l.0 == c).map_or((0, 0), |l| l.1);
                    todo.push((child_ref, child, depth + 1));
                }
            }
            out
        }

        /// [`Octree::traverse`] in the baseline lanes and, where the CPU has
        /// AVX2, also in AVX lanes, which must visit the same objects in
        /// the same order with the same `t_max` handed back.
        fn walk(
            &self,
            ray: &BoxRay<f64>,
            t_min: f64,
            t_max: f64,
            mailbox: &mut Mailbox,
            visit: impl FnMut(u32, &mut f64) -> bool,
        ) {
            self.walk_in(true, ray, t_min, t_max, mailbox, visit)
        }

        /// [`Octree::walk`] with [`Octree::traverse_any`].
        fn walk_any(
            &self,
            ray: &BoxRay<f64>,
            t_min: f64,
            t_max: f64,
            mailbox: &mut Mailbox,
            visit: impl FnMut(u32, &mut f64) -> bool,
        ) {
            self.walk_in(false, ray, t_min, t_max, mailbox, visit)
        }

        fn walk_in(
            &self,
            ordered: bool,
            ray: &BoxRay<f64>,
            t_min: f64,
            t_max: f64,
            mailbox: &mut Mailbox,
            mut visit: impl FnMut(u32, &mut f64) -> bool,
        ) {
            let mut record = Vec::new();
            let mut recorded = |i: u32, t: &mut f64| {
                let stop = visit(i, t);
                record.push((i, t.to_bits(), stop));
                stop
            };
            if ordered {
                self.traverse::<F64x2x2>(ray, t_min, t_max, mailbox, &mut recorded);
            } else {
                self.traverse_any::<F64x2x2>(ray, t_min, t_max, mailbox, &mut recorded);
            }
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                let mut replay = record.iter();
                // SAFETY: the CPU has AVX2 (checked just above).
                unsafe {
                    walk_avx(self, ordered, ray, t_min, t_max, mailbox, &mut |i, t| {
                        let &(want, t_bits, stop) = replay.next().expect("AVX visits more objects");
                        assert_eq!(i, want, "AVX visits another object");
                        *t = f64::from_bits(t_bits);
                        stop
                    })
                };
                assert!(replay.next().is_none(), "AVX visits fewer objects");
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn walk_avx(
        tree: &Octree,
        ordered: bool,
        ray: &BoxRay<f64>,
        t_min: f64,
        t_max: f64,
        mailbox: &mut Mailbox,
        visit: &mut dyn FnMut(u32, &mut f64) -> bool,
    ) {
        use super::super::simd::F64x4;
        if ordered {
            tree.traverse::<F64x4>(ray, t_min, t_max, mailbox, visit);
        } else {
            tree.traverse_any::<F64x4>(ray, t_min, t_max, mailbox, visit);
        }
    }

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
        assert!(tree.cells().iter().all(|c| c.leaf.is_none_or(|len| len <= 4)));
        let ray = BoxRay::new([-1.0, 3.05, 2.05], [1.0, 0.0, 0.0]);
        let mut seen = Vec::new();
        tree.walk(&ray, 0.0, f64::INFINITY, &mut Mailbox::default(), |i, _| {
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

    #[test]
    fn leaves_are_visited_in_the_order_the_ray_meets_them() {
        // A row of boxes along each axis, crossed both ways: the objects come
        // out nearest first whatever the direction's signs (the mirrored
        // octant order), with no sorting by distance.
        let boxes: Vec<Aabb<f64>> = (0..16)
            .flat_map(|i| {
                let along = |k: usize| {
                    let mut c = [0.5; 3];
                    c[k] = i as f64 + 0.5;
                    Aabb { min: c.map(|x| x - 0.3), max: c.map(|x| x + 0.3) }
                };
                [along(0), along(1), along(2)]
            })
            .collect();
        let tree = Octree::build(&boxes, 1);
        for k in 0..3 {
            for sign in [1.0, -1.0] {
                let mut o = [0.5; 3];
                o[k] = if sign > 0.0 { -1.0 } else { 17.0 };
                let mut d = [0.0; 3];
                d[k] = sign;
                // Slightly off the axis, so that no component is zero.
                d[(k + 1) % 3] = 1e-3 * sign;
                let mut seen = Vec::new();
                tree.walk(&BoxRay::new(o, d), 0.0, f64::INFINITY, &mut Mailbox::default(), |i, _| {
                    if i as usize % 3 == k {
                        seen.push(i as usize / 3);
                    }
                    false
                });
                let mut want: Vec<usize> = (0..16).collect();
                if sign < 0.0 {
                    want.reverse();
                }
                assert_eq!(seen, want, "axis {k}, sign {sign}");
            }
        }
    }

    /// Rays for the slab tests: origins inside, outside and exactly on the
    /// boxes' planes, directions with zero and negative zero components.
    fn slab_rays(stream: &mut Stream, boxes: &[Aabb<f64>]) -> Vec<BoxRay<f64>> {
        (0..4000)
            .map(|i| {
                let mut o: [f64; 3] = std::array::from_fn(|_| stream.range(-4.0, 4.0));
                if i % 3 == 0 {
                    let b = &boxes[stream.next() as usize % boxes.len()];
                    let k = stream.next() as usize % 3;
                    o[k] = if i % 2 == 0 { b.min[k] } else { b.max[k] };
                }
                let mut d: [f64; 3] = std::array::from_fn(|_| stream.range(-1.0, 1.0));
                match i % 5 {
                    0 => d[i % 3] = 0.0,
                    1 => d[i % 3] = -0.0,
                    _ => {}
                }
                if i == 17 {
                    return BoxRay::new([f64::NAN; 3], [f64::NAN; 3]);
                }
                BoxRay::new(o, d)
            })
            .collect()
    }

    /// `RayLanes::crosses` in lanes `L` on every chunk, as masks.
    fn lane_crossings<L: Lanes<4, f64>>(
        ray: &BoxRay<f64>,
        chunks: &[Chunk],
        t_min: f64,
        t_max: f64,
    ) -> Vec<u32> {
        let r = RayLanes::<L>::new(ray, t_min);
        chunks.iter().map(|c| r.crosses(c, t_max)).collect()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn lane_crossings_avx(ray: &BoxRay<f64>, chunks: &[Chunk], t_min: f64, t_max: f64) -> Vec<u32> {
        lane_crossings::<super::super::simd::F64x4>(ray, chunks, t_min, t_max)
    }

    #[test]
    fn rounding_outwards_gives_the_nearest_f32_on_the_outer_side() {
        // The rounding of the chunks' planes (`Real` for `f32`).
        use super::super::next_toward_neg_inf;
        let next_up = |f: f32| -next_toward_neg_inf(-f);
        let mut stream = Stream::new(3);
        let specials = [0.0, -0.0, 1e-320, -1e-320, 1e39, -1e39, f64::INFINITY, f64::NEG_INFINITY, 0.1, -0.1];
        let values = specials
            .into_iter()
            .chain((0..10_000).map(|_| stream.range(-1.0, 1.0) * 10f64.powi(stream.next() as i32 % 80 - 40)));
        for x in values {
            let (down, up) = (f32::from_f64_down(x), f32::from_f64_up(x));
            assert!((down as f64) <= x && (up as f64) >= x, "{x}");
            assert!(down == up || next_up(down) == up, "{x}: {down} {up} must be neighbours");
            assert!(down == up || next_toward_neg_inf(up) == down, "{x}: {down} {up} must be neighbours");
            if x == x as f32 as f64 {
                assert_eq!((down, up), (x as f32, x as f32));
            }
        }
    }

    #[test]
    fn chunk_lanes_decide_as_the_scalar_slab_test_on_the_rounded_boxes() {
        let mut stream = Stream::new(5);
        // Random boxes, flat ones (a rectangle's box) and an empty one.
        let mut boxes = random_boxes(&mut stream, 397);
        boxes.push(Aabb { min: [-1.0, 0.5, -1.0], max: [1.0, 0.5, 1.0] });
        boxes.push(Aabb { min: [0.25; 3], max: [0.25; 3] });
        boxes.push(Aabb::EMPTY);
        let planes: Vec<[f32; 6]> = boxes.iter().map(rounded_planes).collect();
        let chunks: Vec<Chunk> = (0..boxes.len() as u32 / 4)
            .map(|c| Chunk::new(std::array::from_fn(|j| 4 * c + j as u32), &planes))
            .collect();
        // The boxes the chunks hold, for the scalar test.
        let rounded: Vec<Aabb<f64>> = boxes
            .iter()
            .zip(&planes)
            .map(|(b, p)| {
                let r = Aabb {
                    min: std::array::from_fn(|k| p[k] as f64),
                    max: std::array::from_fn(|k| p[3 + k] as f64),
                };
                assert!((0..3).all(|k| r.min[k] <= b.min[k] && r.max[k] >= b.max[k]));
                r
            })
            .collect();
        let mut crossed = 0;
        for ray in slab_rays(&mut stream, &boxes) {
            for (t_min, t_max) in [(0.0, f64::INFINITY), (0.5, 3.0), (-2.0, 0.0)] {
                let scalar: Vec<u32> = rounded
                    .chunks_exact(4)
                    .map(|c| (0..4).fold(0, |m, j| m | (c[j].hit(&ray, t_min, t_max).is_some() as u32) << j))
                    .collect();
                assert_eq!(lane_crossings::<F64x2x2>(&ray, &chunks, t_min, t_max), scalar, "{ray:?}");
                #[cfg(target_arch = "x86_64")]
                if std::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU has AVX2 (checked just above).
                    assert_eq!(unsafe { lane_crossings_avx(&ray, &chunks, t_min, t_max) }, scalar);
                }
                crossed += scalar.iter().map(|m| m.count_ones()).sum::<u32>();
            }
        }
        assert!(crossed > 10_000, "{crossed}: the rays must meet the boxes");
    }

    #[test]
    fn child_lanes_never_miss_a_child_the_scalar_test_finds() {
        // The node test (without the widened far distance) against the
        // scalar slab test on each child's content box: every child the
        // scalar test finds is found, the empty lanes never.
        let mut stream = Stream::new(9);
        let boxes = random_boxes(&mut stream, 600);
        let tree = Octree::build(&boxes, 2);
        assert!(!tree.quads.is_empty() && !tree.octs.is_empty());
        let mut found = 0;
        for ray in slab_rays(&mut stream, &boxes) {
            found += tree.quads.iter().map(|n| n.check_lanes(&ray)).sum::<usize>();
            found += tree.octs.iter().map(|n| n.check_lanes(&ray)).sum::<usize>();
        }
        assert!(found > 10_000, "{found}");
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
        let cells = tree.cells();
        (0..count)
            .map(|i| {
                let spread = if i % 2 == 0 { 5.0 } else { 9.0 };
                let mut o: [f64; 3] = std::array::from_fn(|_| stream.range(-spread, spread));
                if i % 3 == 0 {
                    let cube = &cells[stream.next() as usize % cells.len()].cube;
                    let k = stream.next() as usize % 3;
                    o[k] = 0.5 * (cube.min[k] + cube.max[k]);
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
                tree.walk(&ray, t_min, f64::INFINITY, &mut mailbox, |i, t_max| {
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
                tree.walk_any(&ray, 0.0, t_max, &mut mailbox, |i, _| {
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
        let cells = tree.cells();
        assert_eq!(cells.iter().map(|c| c.depth).max(), Some(MAX_DEPTH));
        let full = cells.iter().filter(|c| c.leaf == Some(20)).count();
        assert_eq!(full, 1);
        let ray = BoxRay::new([point[0], point[1], -10.0], [0.0, 0.0, 1.0]);
        let mut visits = Vec::new();
        tree.walk(&ray, 0.0, f64::INFINITY, &mut Mailbox::default(), |i, _| {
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
        tree.walk(&ray, 0.0, f64::INFINITY, &mut Mailbox::default(), |i, _| {
            visits.push(i);
            false
        });
        // The fifty central boxes; the corner ones share the leaf but the
        // ray passes beside their boxes.
        assert_eq!(visits, (0..50).collect::<Vec<u32>>());
    }
}
