//! The render-ready form of a [`Scene`], built once per render.
//!
//! - Every primitive becomes a [`Leaf`]: its geometry in object space, its
//!   object-to-world transform with the inverse and normal matrix cached
//!   (for CSG operands, every enclosing level's matrix composed in), its
//!   material and its world bounds.
//! - CSG objects become post-order [`CsgTree`]s over leaves.
//! - Polyhedra become [`Mesh`]es with their own BVH.
//! - Top-level objects whose extent (`Geom::extent`, composed through CSG)
//!   is finite go into one scene BVH (4-wide, `f64`); the others (planes,
//!   quadrics other than ellipsoids, CSG whose result is unbounded) into a
//!   flat list tested for every ray, behind the finite slabs of their
//!   extent. A scene with a single bounded object has no tree (there is
//!   nothing to choose between): that object heads the list, behind its box.
//!
//! - Each point light gets a [`LightBuffer`] over all top-level objects, so
//!   a shadow ray tests only the objects listed in its direction from the
//!   light (the scene structure takes the rays it cannot answer).
//!
//! Nothing here allocates per ray: the CSG and mesh-crossing buffers are a
//! per-thread [`CsgScratch`] passed in by the caller.

use super::RenderError;
use super::accel::beam::{Beam, BeamQuery, BeamTree};
use super::accel::bvh::Leaves;
use super::accel::light_buffer::{Blockers, LightBuffer};
use super::accel::simd::{F64x2x2, NotGreater};
use super::accel::wide::SceneBvh;
use super::accel::{Aabb, BoxRay, Bvh, Node};
use super::camera::Camera;
use super::geometry::csg::{CsgScratch, compose};
use super::geometry::polyhedron::Isa;
use super::geometry::{CsgNode, CsgTree, Geom, Interval, Mesh, Transform, is_finite, plane, sphere};
use super::light::PointLight;
use super::material::Material;
use super::ray::{Hit, NO_LEAF, Ray};
use super::texture::{Bump, ImageTexture, Texture, bump_normal, checker};
use crate::scene::{CsgOp, Object, Scene, Shape};
use glam::DVec3;
use rayon::prelude::*;
use std::path::Path;

/// A primitive ready to intersect.
#[derive(Clone, Debug)]
pub struct Leaf {
    pub geom: Geom,
    pub xf: Option<Transform>,
    pub material: u32,
    /// The material's [`Material::shadow_transmission`], kept here so a
    /// shadow ray's test of the leaf reads one record.
    pub shadow_kt: f64,
    /// World bounds; `None` when unbounded.
    pub bounds: Option<Aabb<f64>>,
}

/// How a CSG evaluation treats one operand (per leaf; unused for the
/// others), kept apart from [`Leaf`] so the record every ray's test reads
/// does not grow.
#[derive(Clone, Copy, Debug)]
pub struct Operand {
    /// The box tested before the operand's own test: its bounds, unless
    /// they contain the whole tree's, which the scene structure and the
    /// light buffers' slabs test before an evaluation (so this box would
    /// turn no ray away).
    pub cull: Option<Aabb<f64>>,
    /// The first operand of its tree with the same transform (bit for
    /// bit): operands of one group share the ray in object space, computed
    /// once per evaluation.
    pub xf_group: u32,
}

/// A top-level object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Top {
    Leaf(u32),
    Csg(u32),
}

/// A bounded object as the closest-hit walks of the scene BVH and the
/// octree test it. An untransformed sphere (the bulk of a large scene)
/// carries its centre and radius, so its test reads this one record where
/// it would otherwise go through the object's `Top`, its `Leaf` (a record
/// of 504 bytes), and the leaf's transform and shape tags; the test is
/// [`Geom::first`]'s, on the same values, so it finds the same hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Probe {
    Sphere {
        c: DVec3,
        r: f64,
        leaf: u32,
    },
    /// Unbounded, so only among [`World::listed_probes`].
    Plane {
        p: DVec3,
        n: DVec3,
        leaf: u32,
    },
    Top(Top),
}

/// An object as a light buffer's shadow rays test it. An untransformed
/// sphere or plane carries its shape and `kt`, so its test runs inline in
/// the loop over a cell's list and reads this one record, as [`Probe`]
/// does for closest hits; the test is [`Geom::for_each_hit`]'s, on the
/// same values, so it attenuates the same. Any other object goes through
/// its `Top` (a call), behind the slabs of its extent where its own test
/// costs far more than a box test (CSG, meshes, quadrics).
#[derive(Clone, Copy, Debug)]
pub enum Blocker {
    Sphere { c: DVec3, r: f64, kt: f64 },
    Plane { p: DVec3, n: DVec3, kt: f64 },
    Top(Top, Option<Node<f64>>),
}

/// What kind of surface a primitive is, for [`World::own_blocker`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shell {
    /// A plane, rectangle or triangle: a line crosses it once.
    Flat,
    /// A sphere or box: convex, so a segment leaving it outwards does not
    /// come back.
    Convex,
}

/// The search structure over the bounded top-level objects.
#[derive(Debug)]
pub enum SceneAccel {
    Bvh,
    Octree(super::accel::Octree),
    List,
}

/// Everything a ray needs, in render-ready form.
#[derive(Debug)]
pub struct World {
    pub leaves: Vec<Leaf>,
    /// Per leaf, how CSG evaluation treats it.
    pub operands: Vec<Operand>,
    pub meshes: Vec<Mesh>,
    pub csgs: Vec<CsgTree>,
    pub objects: Vec<Top>,
    /// The 4-wide BVH over `bounded`, collapsed from the binary SAH tree;
    /// empty unless `accel` is [`SceneAccel::Bvh`].
    pub bvh: SceneBvh,
    /// The objects of the BVH's leaves, in the binary tree's `order` (what a
    /// leaf's range indexes), resolved once so a ray does not go through
    /// `order`, `bounded` and `objects` for every object it tests.
    pub bvh_tops: Vec<Top>,
    /// `bvh_tops` as the closest-hit walk tests them.
    pub bvh_probes: Vec<Probe>,
    /// Per object of the octree (an index into `bounded`), as its
    /// closest-hit walk tests it; empty without an octree.
    pub octree_probes: Vec<Probe>,
    /// Which build of [`World::intersect`] and [`World::transmission`]
    /// runs: the scene BVH's box tests in two SSE2 halves ([`F64x2x2`]) or
    /// in one AVX register (`F64x4`), with the same decisions (see
    /// [`Isa`]; no FMA in either).
    pub isa: Isa,
    /// The objects tested one by one for every ray, resolved the same way,
    /// each with the finite slabs of its extent where it has any (a
    /// cylinder's sides, a half-space's plane), tested before the object:
    /// the objects of `unbounded`, after the only bounded object (behind
    /// its box) when a scene tree over one object is skipped.
    pub listed_tops: Vec<(Top, Option<Node<f64>>)>,
    /// `listed_tops` as a beam's rays test them ([`World::intersect_in_beam`]):
    /// an inline probe without the slab (a plane's own test is cheaper than
    /// its slab's, and the call to its `Top`'s test dearer than both). The
    /// closest-hit walks keep `listed_tops`: there the inline plane cost
    /// more than it saved (spheres-10k closest hit +0.7%).
    pub listed_probes: Vec<(Probe, Option<Node<f64>>)>,
    pub accel: SceneAccel,
    /// Top-level objects with finite bounds, as indices into `objects`.
    pub bounded: Vec<u32>,
    pub unbounded: Vec<u32>,
    pub materials: Vec<Material>,
    pub images: Vec<ImageTexture>,
    pub lights: Vec<PointLight>,
    /// One per light, in the order of `lights`; empty for [`Accel::None`]
    /// (the plain reference) or when dropped by `--no-light-buffer`.
    ///
    /// [`Accel::None`]: super::Accel::None
    pub light_buffers: Vec<LightBuffer>,
    /// What a light buffer's entry names, per top-level object.
    pub buffer_objects: Vec<Blocker>,
    /// Per leaf: the top-level object it is, where a shadow ray leaving its
    /// surface cannot cross it again (see [`World::own_blocker`]); `None`
    /// for CSG operands, meshes and quadrics.
    pub own_objects: Vec<Option<(u32, Shell)>>,
    pub camera: Camera,
    pub viewport: crate::scene::Viewport,
    pub background: DVec3,
    pub ambient: DVec3,
    pub threshold: f64,
    /// Triangles over all polyhedra (for statistics).
    pub triangles: usize,
}

/// The shading data of the kept hit.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    pub p: DVec3,
    /// Unit outward normal (reversed for surfaces of subtracted operands).
    pub n: DVec3,
    /// Distance to move a spawned ray's origin off the surface (world units).
    pub eps: f64,
    /// Unit shading normal, oriented like `n` (differs from it only where
    /// bump mapping perturbs it).
    pub ns: DVec3,
    /// The object colour C at this point (the texture's where mapped).
    pub color: DVec3,
    pub material: u32,
    /// The primitive encloses a volume (refraction bends at it).
    pub solid: bool,
}

/// The geometric part of [`Surface`]: what a ray spawned at a hit needs,
/// without the material (see [`World::hit_frame`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitFrame {
    /// The hit point, on the surface ([`Surface::p`]).
    pub p: DVec3,
    /// Unit geometric normal ([`Surface::n`]).
    pub n: DVec3,
    /// Self-intersection offset ([`Surface::eps`]).
    pub eps: f64,
}

/// Per-thread buffers.
#[derive(Debug)]
pub struct Scratch {
    pub csg: CsgScratch,
    /// The random stream of the current pixel sample (seeded by pixel and
    /// sample, so the order threads take pixels in does not matter).
    pub rng: super::sampling::Rng,
    /// Inside the fan of a blurred reflection or refraction: further glossy
    /// bounces take one sample each instead of fanning out again.
    pub fanned: bool,
    /// Which objects the current octree query has already handed out.
    pub octree_mailbox: super::accel::octree::Mailbox,
    /// The current pixel's beam query (see [`World::intersect_in_beam`]);
    /// always there but while a ray uses it.
    pub beam_query: Option<Box<BeamQuery>>,
}

impl Default for Scratch {
    fn default() -> Scratch {
        Scratch {
            csg: CsgScratch::default(),
            rng: super::sampling::Rng::new(0, 0, 0),
            fanned: false,
            octree_mailbox: Default::default(),
            beam_query: Some(Default::default()),
        }
    }
}

/// The world box of an object-space box under `xf`, by interval arithmetic
/// on each row of the matrix (Arvo 1990), so that infinite sides carry
/// over: a term with a zero matrix entry contributes nothing (not
/// `0 * inf`), and a world axis is infinite only where an infinite object
/// axis maps onto it.
fn transform_bounds(b: &Aabb<f64>, xf: Option<&Transform>) -> Aabb<f64> {
    let Some(xf) = xf else { return *b };
    let mut out = Aabb { min: [0.0; 3], max: [0.0; 3] };
    for i in 0..3 {
        let row = xf.m.row(i).to_array();
        let (mut lo, mut hi) = (row[3], row[3]);
        for ((&a, &min), &max) in row[..3].iter().zip(&b.min).zip(&b.max) {
            if a != 0.0 {
                let (p, q) = (a * min, a * max);
                lo += p.min(q);
                hi += p.max(q);
            }
        }
        out.min[i] = lo;
        out.max[i] = hi;
    }
    // Widen by the rounding of these sums.
    let pad = out.min.iter().chain(&out.max).filter(|x| x.is_finite()).fold(0.0, |m: f64, x| m.max(x.abs()))
        * 1e-12;
    for a in 0..3 {
        out.min[a] -= pad;
        out.max[a] += pad;
    }
    out
}

/// [`BoxRay::new`] for a ray, with its coordinates read as `(x, y)` and
/// `z`, the way they are stored when a ray is built (a 16-byte store of
/// `(x, y)`, an 8-byte one of `z`), so the loads take their values straight
/// from those stores. Left to LLVM, `(y, z)` was read by one 16-byte load
/// at every entry of `World::intersect`, which spans both stores: it cannot
/// be forwarded and waits for them to reach the cache (8.8% of the samples
/// of `World::intersect` on the load and 5.4% on the next instruction, see
/// "Lean per-ray set-up (trav3)" in docs/performance.md).
#[inline(always)]
fn box_ray(ray: &Ray) -> BoxRay<f64> {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_div_pd, _mm_loadu_pd, _mm_set1_pd, _mm_storeu_pd};
        let (mut o, mut inv_d) = ([0.0; 3], [0.0; 3]);
        // SAFETY: `x` and `y` are adjacent fields of the `#[repr(C)]`
        // `DVec3`, so 16 bytes from `&x` are readable, and 16 bytes from
        // the start of a `[f64; 3]` writable; SSE2 is part of x86_64. The
        // division in lanes gives the bits of the scalar one.
        unsafe {
            _mm_storeu_pd(o.as_mut_ptr(), _mm_loadu_pd(&ray.o.x));
            _mm_storeu_pd(inv_d.as_mut_ptr(), _mm_div_pd(_mm_set1_pd(1.0), _mm_loadu_pd(&ray.d.x)));
        }
        o[2] = ray.o.z;
        inv_d[2] = 1.0 / ray.d.z;
        let br = BoxRay { o, inv_d, neg: inv_d.map(|x| (x < 0.0) as usize) };
        if cfg!(debug_assertions) {
            let want = BoxRay::new(ray.o.to_array(), ray.d.to_array());
            let bits = |v: [f64; 3]| v.map(f64::to_bits);
            assert!(bits(br.o) == bits(want.o) && bits(br.inv_d) == bits(want.inv_d) && br.neg == want.neg);
        }
        br
    }
    #[cfg(not(target_arch = "x86_64"))]
    BoxRay::new(ray.o.to_array(), ray.d.to_array())
}

/// The slab test of an extent with some finite side, which turns away the
/// rays that miss it before the object's own test; `None` for an extent
/// with none (it would turn nothing away).
fn slab_of(e: &Aabb<f64>) -> Option<Node<f64>> {
    e.min.iter().chain(&e.max).any(|x| x.is_finite()).then(|| Node::from_box(e))
}

/// The box of everything (an unbounded extent).
const EVERYTHING: Aabb<f64> = Aabb { min: [f64::NEG_INFINITY; 3], max: [f64::INFINITY; 3] };

fn intersect_boxes(a: &Aabb<f64>, b: &Aabb<f64>) -> Aabb<f64> {
    let mut out = *a;
    for k in 0..3 {
        out.min[k] = a.min[k].max(b.min[k]);
        out.max[k] = a.max[k].min(b.max[k]);
    }
    out
}

/// Whether `outer` contains `inner`.
fn contains(outer: &Aabb<f64>, inner: &Aabb<f64>) -> bool {
    (0..3).all(|k| outer.min[k] <= inner.min[k] && inner.max[k] <= outer.max[k])
}

/// Whether two transforms are the same bit for bit (so they map a ray to
/// the same bits).
fn same_matrices(a: Option<&Transform>, b: Option<&Transform>) -> bool {
    let bits =
        |x: &Transform| (x.m.to_cols_array().map(f64::to_bits), x.inv.to_cols_array().map(f64::to_bits));
    match (a, b) {
        (Some(a), Some(b)) => bits(a) == bits(b),
        _ => false,
    }
}

fn union_boxes(a: &Aabb<f64>, b: &Aabb<f64>) -> Aabb<f64> {
    let mut out = *a;
    out.grow(b);
    out
}

/// Cells over all lights' buffers (4 MiB of offsets): many lights get
/// coarser buffers, or none.
const LIGHT_BUFFER_CELLS: usize = 1 << 20;

/// How far from a light its buffer answers for unbounded objects (which
/// it clips to this distance): four times the farthest corner of the
/// bounded objects' boxes or the eye, so that the shading points of a
/// scene's own objects are well inside it; shadow rays from farther away
/// (a far stretch of a floor plane) go through the scene structure.
fn light_reach(light: DVec3, boxes: &[Aabb<f64>], eye: DVec3) -> f64 {
    let corners = boxes.iter().flat_map(|b| [b.min, b.max]).map(DVec3::from_array);
    let far = corners.chain([eye]).map(|p| (p - light).abs().max_element()).fold(0.0, f64::max);
    4.0 * far.max(f64::MIN_POSITIVE)
}

struct Builder<'s> {
    leaves: Vec<Leaf>,
    materials: Vec<Material>,
    polyhedra: Vec<&'s crate::scene::Polyhedron>,
    base_dir: &'s Path,
    /// Whether texture names may leave `base_dir` (`..`, absolute paths).
    allow_outside: bool,
    /// Loaded image textures, and the file names they came from (each file
    /// is loaded once).
    images: Vec<ImageTexture>,
    image_names: Vec<String>,
}

impl<'s> Builder<'s> {
    fn texture(&mut self, object: &Object) -> Result<Option<Texture>, RenderError> {
        if !object.material.texture_mapped {
            return Ok(None);
        }
        let Some(name) = &object.attributes.texture else { return Ok(Some(Texture::Checker)) };
        if let Some(i) = self.image_names.iter().position(|n| n == name) {
            return Ok(Some(Texture::Image(i as u32)));
        }
        if !self.allow_outside && crate::lint::leaves_folder(Path::new(name)) {
            return Err(RenderError::TextureOutside { name: name.clone() });
        }
        let path = self.base_dir.join(name);
        let image = ImageTexture::load(&path).map_err(|message| RenderError::Texture { path, message })?;
        self.images.push(image);
        self.image_names.push(name.clone());
        Ok(Some(Texture::Image(self.images.len() as u32 - 1)))
    }

    fn leaf(&mut self, object: &'s Object, xf: Option<Transform>) -> Result<u32, RenderError> {
        let geom = match &object.shape {
            Shape::Sphere { center, radius } => Geom::Sphere { c: *center, r: *radius },
            Shape::Cuboid { min, size } => Geom::Cuboid { min: *min, max: *min + *size },
            Shape::RectXz { x_min, x_max, z_min, z_max, y } => {
                Geom::Rect { x: [*x_min, *x_max], z: [*z_min, *z_max], y: *y }
            }
            Shape::Triangle { vertices } => Geom::Triangle { v: *vertices },
            Shape::Plane { point, normal } => Geom::Plane { p: *point, n: *normal },
            Shape::Quadric { coefficients } => Geom::Quadric { q: *coefficients },
            Shape::Polyhedron(p) => {
                self.polyhedra.push(p);
                Geom::Mesh(self.polyhedra.len() as u32 - 1)
            }
            Shape::Csg(_) => unreachable!("CSG nodes are flattened by the caller"),
        };
        let texture = self.texture(object)?;
        let material = Material::from_scene(&object.material, &object.attributes, texture);
        let shadow_kt = material.shadow_transmission();
        self.materials.push(material);
        self.leaves.push(Leaf {
            geom,
            xf,
            material: self.materials.len() as u32 - 1,
            shadow_kt,
            bounds: None,
        });
        Ok(self.leaves.len() as u32 - 1)
    }
}

impl World {
    /// Converts a scene (runs on the current rayon pool: meshes build in
    /// parallel). Texture files are resolved against `base_dir`.
    /// Texture names that leave that folder are refused.
    pub fn build(scene: &Scene, base_dir: &Path) -> Result<World, RenderError> {
        World::build_with(scene, base_dir, false, super::Accel::Scene)
    }

    /// [`World::build`] with a chosen scene-level accelerator, and whether
    /// textures may come from outside `base_dir`.
    pub fn build_with(
        scene: &Scene,
        base_dir: &Path,
        allow_outside: bool,
        accel: super::Accel,
    ) -> Result<World, RenderError> {
        let camera = Camera::new(&scene.viewport).map_err(RenderError::Viewport)?;
        let mut b = Builder {
            leaves: Vec::new(),
            materials: Vec::new(),
            polyhedra: Vec::new(),
            base_dir,
            allow_outside,
            images: Vec::new(),
            image_names: Vec::new(),
        };
        let mut csgs = Vec::new();
        let mut objects = Vec::new();
        let singular = |index: usize| RenderError::SingularTransform { object: index + 1 };
        for (index, object) in scene.objects.iter().enumerate() {
            let own = match &object.transform {
                Some(m) => Some(Transform::new(*m).ok_or_else(|| singular(index))?),
                None => None,
            };
            if !matches!(object.shape, Shape::Csg(_)) {
                objects.push(Top::Leaf(b.leaf(object, own)?));
                continue;
            }
            // Iterative post-order walk: (object, enclosing transform, expanded).
            let mut nodes = Vec::new();
            let mut stack: Vec<(&Object, Option<Transform>, bool)> = vec![(object, None, false)];
            while let Some((o, outer, expanded)) = stack.pop() {
                let own = match &o.transform {
                    Some(m) => Some(Transform::new(*m).ok_or_else(|| singular(index))?),
                    None => None,
                };
                let xf = compose(outer.as_ref(), own.as_ref()).ok_or_else(|| singular(index))?;
                match &o.shape {
                    Shape::Csg(c) if !expanded => {
                        stack.push((o, outer, true));
                        stack.push((&c.right, xf, false));
                        stack.push((&c.left, xf, false));
                    }
                    Shape::Csg(c) => nodes.push(CsgNode::Op(c.op)),
                    _ => nodes.push(CsgNode::Leaf(b.leaf(o, xf)?)),
                }
            }
            csgs.push(CsgTree::new(nodes));
            objects.push(Top::Csg(csgs.len() as u32 - 1));
        }
        let Builder { mut leaves, materials, polyhedra, images, .. } = b;
        let meshes: Vec<Mesh> = polyhedra.par_iter().map(|p| Mesh::new(p)).collect();
        let triangles = meshes.iter().map(|m| m.triangles).sum();
        // Extents (boxes that may be infinite along some axes) compose
        // through CSG; an object is bounded where its extent is finite.
        let extents: Vec<Aabb<f64>> = leaves
            .iter()
            .map(|leaf| transform_bounds(&leaf.geom.extent(&meshes), leaf.xf.as_ref()))
            .collect();
        for (leaf, e) in leaves.iter_mut().zip(&extents) {
            leaf.bounds = is_finite(e).then_some(*e);
        }
        let mut csg_extents = Vec::with_capacity(csgs.len());
        let mut operands: Vec<Operand> =
            (0..leaves.len() as u32).map(|l| Operand { cull: None, xf_group: l }).collect();
        for tree in &mut csgs {
            let mut stack: Vec<Aabb<f64>> = Vec::new();
            for node in tree.nodes() {
                match node {
                    CsgNode::Leaf(l) => stack.push(extents[*l as usize]),
                    CsgNode::Op(op) => {
                        let r = stack.pop().unwrap_or(EVERYTHING);
                        let l = stack.pop().unwrap_or(EVERYTHING);
                        stack.push(match op {
                            CsgOp::Union => union_boxes(&l, &r),
                            CsgOp::Intersection => intersect_boxes(&l, &r),
                            CsgOp::Difference => l,
                        });
                    }
                }
            }
            let e = stack.pop().unwrap_or(EVERYTHING);
            tree.bounds = is_finite(&e).then_some(e);
            csg_extents.push(e);
            let members: Vec<u32> = tree
                .nodes()
                .iter()
                .filter_map(|n| if let CsgNode::Leaf(l) = n { Some(*l) } else { None })
                .collect();
            for (k, &l) in members.iter().enumerate() {
                let leaf = &leaves[l as usize];
                let cull = leaf.bounds.filter(|b| !tree.bounds.is_some_and(|t| contains(b, &t)));
                let same =
                    |other: &&u32| same_matrices(leaves[**other as usize].xf.as_ref(), leaf.xf.as_ref());
                let first = members[..k].iter().find(same).map_or(l, |&f| operands[f as usize].xf_group);
                operands[l as usize] = Operand { cull, xf_group: first };
            }
        }
        let bounds_of = |top: &Top| match top {
            Top::Leaf(l) => leaves[*l as usize].bounds,
            Top::Csg(c) => csgs[*c as usize].bounds,
        };
        let mut bounded = Vec::new();
        let mut unbounded = Vec::new();
        let mut boxes = Vec::new();
        for (i, top) in objects.iter().enumerate() {
            match bounds_of(top) {
                Some(bb) => {
                    bounded.push(i as u32);
                    boxes.push(bb);
                }
                None => unbounded.push(i as u32),
            }
        }
        let plain = accel == super::Accel::None;
        let max_per_leaf = scene.effects.octree_max_per_leaf.max(1) as usize;
        let use_octree = match accel {
            super::Accel::Scene => scene.effects.octree,
            super::Accel::Octree => true,
            _ => false,
        };
        // The render plan's octree skip: the scene's octree over no more
        // objects than one leaf holds would be a single leaf, i.e. the plain
        // list plus a box test and a mailbox stamp per ray.
        // An explicit `Accel::Octree` (or --no-skip) still builds it.
        let small = accel == super::Accel::Scene && boxes.len() <= max_per_leaf;
        // The scene BVH's skip: a tree over a single object has nothing to
        // choose between, and its root test (a wide node with three empty
        // lanes) costs more than the object's box alone (about 33
        // instructions per ray on a one-mesh scene). An explicit
        // `Accel::Bvh` (or --no-skip) still builds it.
        let lone = accel == super::Accel::Scene && !use_octree && boxes.len() == 1;
        let (bvh, accel) = if lone {
            (Bvh::default(), SceneAccel::Bvh)
        } else if use_octree && small {
            (Bvh::default(), SceneAccel::List)
        } else if use_octree {
            (Bvh::default(), SceneAccel::Octree(super::accel::Octree::build(&boxes, max_per_leaf)))
        } else if accel == super::Accel::None {
            (Bvh::default(), SceneAccel::List)
        } else {
            // One object per leaf: the wide nodes then test every object's
            // own box, four at a time, before its (far dearer) surface test.
            (Bvh::build_with(&boxes, Leaves::SINGLE), SceneAccel::Bvh)
        };
        let bvh_tops: Vec<Top> = bvh.order.iter().map(|&i| objects[bounded[i as usize] as usize]).collect();
        let probe = |top: &Top| match *top {
            Top::Leaf(l) => match (&leaves[l as usize].geom, &leaves[l as usize].xf) {
                (&Geom::Sphere { c, r }, None) => Probe::Sphere { c, r, leaf: l },
                (&Geom::Plane { p, n }, None) => Probe::Plane { p, n, leaf: l },
                _ => Probe::Top(*top),
            },
            Top::Csg(_) => Probe::Top(*top),
        };
        let bvh_probes = bvh_tops.iter().map(probe).collect();
        let octree_probes = match accel {
            SceneAccel::Octree(_) => bounded.iter().map(|&o| probe(&objects[o as usize])).collect(),
            _ => Vec::new(),
        };
        let lone_top = lone.then(|| (objects[bounded[0] as usize], Some(Node::from_box(&boxes[0]))));
        let top_extent = |top: &Top| match top {
            Top::Leaf(l) => extents[*l as usize],
            Top::Csg(c) => csg_extents[*c as usize],
        };
        let listed_tops: Vec<(Top, Option<Node<f64>>)> = lone_top
            .into_iter()
            .chain(unbounded.iter().map(|&o| {
                let top = objects[o as usize];
                (top, slab_of(&top_extent(&top)))
            }))
            .collect();
        let listed_probes = listed_tops
            .iter()
            .map(|(top, slab)| match probe(top) {
                Probe::Top(_) => (Probe::Top(*top), *slab),
                inline => (inline, None),
            })
            .collect();
        let bvh = SceneBvh::collapse(&bvh, |first, count| (first, count));
        let costly = |top: &Top| match top {
            Top::Csg(_) => true,
            Top::Leaf(l) => matches!(leaves[*l as usize].geom, Geom::Mesh(_) | Geom::Quadric { .. }),
        };
        // The shapes the closest-hit walks test inline are the ones the
        // shadow rays do.
        let buffer_objects = objects
            .iter()
            .map(|top| match probe(top) {
                Probe::Sphere { c, r, leaf } => Blocker::Sphere { c, r, kt: leaves[leaf as usize].shadow_kt },
                Probe::Plane { p, n, leaf } => Blocker::Plane { p, n, kt: leaves[leaf as usize].shadow_kt },
                Probe::Top(top) => Blocker::Top(top, slab_of(&top_extent(&top)).filter(|_| costly(&top))),
            })
            .collect();
        let mut own_objects = vec![None; leaves.len()];
        for (i, top) in objects.iter().enumerate() {
            if let Top::Leaf(l) = top {
                own_objects[*l as usize] = match leaves[*l as usize].geom {
                    Geom::Plane { .. } | Geom::Rect { .. } | Geom::Triangle { .. } => {
                        Some((i as u32, Shell::Flat))
                    }
                    Geom::Sphere { .. } | Geom::Cuboid { .. } => Some((i as u32, Shell::Convex)),
                    _ => None,
                };
            }
        }
        let lights: Vec<PointLight> =
            scene.lights.iter().map(|l| PointLight::from_scene(l, scene.viewport.origin)).collect();
        let soft = scene.effects.soft_shadows;
        let light_buffers = if plain {
            Vec::new()
        } else {
            let extents: Vec<(u32, Aabb<f64>)> =
                objects.iter().enumerate().map(|(i, top)| (i as u32, top_extent(top))).collect();
            lights
                .par_iter()
                .map(|l| {
                    let reach = light_reach(l.position, &boxes, camera.eye);
                    // Grown at least by far more than any shadow ray's
                    // origin offset, so hard shadow rays use it as they are.
                    let rho = if soft { l.radius } else { 0.0 }.max(1e-7 * reach);
                    LightBuffer::build(l.position, rho, reach, &extents, LIGHT_BUFFER_CELLS / lights.len())
                })
                .collect()
        };
        Ok(World {
            light_buffers,
            buffer_objects,
            own_objects,
            bvh_tops,
            bvh_probes,
            octree_probes,
            listed_tops,
            listed_probes,
            leaves,
            operands,
            meshes,
            csgs,
            objects,
            bvh,
            isa: Isa::detect(),
            accel,
            bounded,
            unbounded,
            materials,
            images,
            lights,
            camera,
            viewport: scene.viewport.clone(),
            background: scene.background,
            ambient: scene.ambient,
            threshold: scene.effects.adaptive_threshold,
            triangles,
        })
    }

    /// Sends every shadow ray through the scene structure (`--no-light-buffer`).
    pub fn drop_light_buffers(&mut self) {
        self.light_buffers.clear();
    }

    /// World bounds of a top-level object (`None` when unbounded).
    pub fn top_bounds(&self, object: u32) -> Option<Aabb<f64>> {
        match self.objects[object as usize] {
            Top::Leaf(l) => self.leaves[l as usize].bounds,
            Top::Csg(c) => self.csgs[c as usize].bounds,
        }
    }

    /// The ray in a leaf's object space (direction not renormalised).
    #[inline]
    fn local(leaf: &Leaf, ray: &Ray) -> (DVec3, DVec3) {
        match &leaf.xf {
            Some(xf) => (xf.point_to_object(ray.o), xf.vector_to_object(ray.d)),
            None => (ray.o, ray.d),
        }
    }

    /// The nearest hit in `(t_min, t_max)`.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64, scratch: &mut Scratch) -> Option<Hit> {
        match self.isa {
            Isa::Baseline => self.intersect_baseline(ray, t_min, t_max, scratch),
            // SAFETY: `Isa::Avx2` is only chosen where the CPU has AVX2.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.intersect_avx2(ray, t_min, t_max, scratch) },
        }
    }

    /// The beam from `apex` through the window quadrilateral `corners`
    /// with its query begun, for a pixel whose primary rays all come from
    /// `apex` inside it, for [`World::intersect_in_beam`]; `None` where the
    /// scene structure has no beam queries (then those rays go through
    /// [`World::intersect`]).
    pub fn begin_beam(&self, apex: DVec3, corners: [DVec3; 4], scratch: &mut Scratch) -> Option<Beam> {
        let query = scratch.beam_query.as_mut()?;
        match &self.accel {
            SceneAccel::Octree(tree) => query.begin(tree, apex, corners, self.isa),
            SceneAccel::Bvh if !self.bvh.is_empty() => query.begin(&self.bvh, apex, corners, self.isa),
            _ => None,
        }
    }

    /// [`World::intersect`] over `(0, inf)` for a primary ray of the beam
    /// begun by [`World::begin_beam`]: the listed objects first, so their
    /// nearest hit bounds how far the beam query must look, then the scene
    /// structure's objects by the query, nearest bound first. The same hit as
    /// [`World::intersect`]: a bounded object's hit at the listed objects'
    /// distance wins, as it does there.
    pub fn intersect_in_beam(&self, ray: &Ray, beam: &Beam, scratch: &mut Scratch) -> Option<Hit> {
        // One build per structure, each with its walk inlined.
        match &self.accel {
            SceneAccel::Octree(tree) => {
                self.intersect_in_beam_of(tree, &self.octree_probes, ray, beam, scratch)
            }
            _ => self.intersect_in_beam_of(&self.bvh, &self.bvh_probes, ray, beam, scratch),
        }
    }

    /// [`World::intersect_in_beam`] with the query's objects those of
    /// `tree`, tested from `probes`.
    #[inline(always)]
    fn intersect_in_beam_of(
        &self,
        tree: &impl BeamTree,
        probes: &[Probe],
        ray: &Ray,
        beam: &Beam,
        scratch: &mut Scratch,
    ) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_listed = f64::INFINITY;
        let mut br = None;
        // `black_box`: LLVM otherwise made the box ray (its divisions) for
        // every ray, with or without a slab to test.
        let first_box_ray = || box_ray(std::hint::black_box(ray));
        for (probe, slab) in &self.listed_probes {
            if let Some(slab) = slab
                && slab.hit(br.get_or_insert_with(first_box_ray), 0.0, t_listed).is_none()
            {
                continue;
            }
            if let Some(h) = self.hit_probe(probe, ray, 0.0, t_listed, scratch) {
                t_listed = h.t;
                best = Some(h);
            }
        }
        // The next larger value: hits at `t_listed` itself count.
        let t_max = if t_listed.is_finite() { f64::from_bits(t_listed.to_bits() + 1) } else { t_listed };
        // Out of `scratch` while the walk's probes use it (a pointer: the
        // query itself is several vectors).
        let Some(mut query) = scratch.beam_query.take() else {
            return self.intersect(ray, 0.0, f64::INFINITY, scratch);
        };
        query.closest(tree, beam, t_max, |i, t_max| {
            if let Some(h) = self.hit_probe(&probes[i as usize], ray, 0.0, *t_max, scratch) {
                *t_max = h.t;
                best = Some(h);
            }
        });
        scratch.beam_query = Some(query);
        best
    }

    /// [`World::intersect_in`] in SSE2 halves, a function of its own like
    /// the AVX2 build: inlined, the whole walk went into every caller,
    /// whose own code then grew with every change to it (the 1M-triangle
    /// bench's primary-ray closure stopped being inlined into its tile
    /// loop when the sphere probes came in).
    #[inline(never)]
    fn intersect_baseline(&self, ray: &Ray, t_min: f64, t_max: f64, scratch: &mut Scratch) -> Option<Hit> {
        self.intersect_in::<F64x2x2>(ray, t_min, t_max, scratch)
    }

    /// [`World::intersect_in`] compiled with AVX2 (all of it: the object
    /// tests are inlined into the traversal's leaf step).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn intersect_avx2(&self, ray: &Ray, t_min: f64, t_max: f64, scratch: &mut Scratch) -> Option<Hit> {
        self.intersect_in::<super::accel::simd::F64x4>(ray, t_min, t_max, scratch)
    }

    /// [`World::intersect`] with the scene BVH's box tests in lanes `L`.
    #[inline(always)]
    fn intersect_in<L: NotGreater<4, f64>>(
        &self,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        scratch: &mut Scratch,
    ) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_max = t_max;
        let br = box_ray(ray);
        match &self.accel {
            // The leaf steps are inlined by force: left to LLVM, the AVX
            // build called them (whitted's trace 796 -> 716 ms inlined).
            SceneAccel::Bvh => self.bvh.traverse::<L, _>(
                &br,
                t_min,
                t_max,
                #[inline(always)]
                |first, end, t_max| {
                    for probe in &self.bvh_probes[first..end] {
                        if let Some(h) = self.hit_probe(probe, ray, t_min, *t_max, scratch) {
                            *t_max = h.t;
                            best = Some(h);
                        }
                    }
                    false
                },
            ),
            SceneAccel::Octree(tree) => {
                // The leaf step holds `scratch`, and the traversal needs its
                // mailbox: the same step with the mailbox taken out.
                let mut mailbox = std::mem::take(&mut scratch.octree_mailbox);
                tree.traverse::<L>(
                    &br,
                    t_min,
                    t_max,
                    &mut mailbox,
                    #[inline(always)]
                    |i, t_max| {
                        let probe = &self.octree_probes[i as usize];
                        if let Some(h) = self.hit_probe(probe, ray, t_min, *t_max, scratch) {
                            *t_max = h.t;
                            best = Some(h);
                        }
                        false
                    },
                );
                scratch.octree_mailbox = mailbox;
            }
            SceneAccel::List => {
                let mut t = t_max;
                for &object in &self.bounded {
                    if let Some(h) =
                        self.hit_top_outlined(self.objects[object as usize], ray, t_min, t, scratch)
                    {
                        t = h.t;
                        best = Some(h);
                    }
                }
            }
        }
        if let Some(h) = best {
            t_max = h.t;
        }
        for (top, slab) in &self.listed_tops {
            if slab.as_ref().is_some_and(|b| b.hit(&br, t_min, t_max).is_none()) {
                continue;
            }
            if let Some(h) = self.hit_top_outlined(*top, ray, t_min, t_max, scratch) {
                t_max = h.t;
                best = Some(h);
            }
        }
        best
    }

    #[inline(always)]
    fn hit_probe(
        &self,
        probe: &Probe,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        scratch: &mut Scratch,
    ) -> Option<Hit> {
        match *probe {
            Probe::Sphere { c, r, leaf } => {
                let t = super::geometry::sphere::first(c, r, ray.o, ray.d, t_min, t_max)?;
                Some(Hit { t, leaf, sub: 0, flip: false })
            }
            Probe::Plane { p, n, leaf } => {
                let t = plane::crossing(p, n, ray.o, ray.d, t_min, t_max)?;
                Some(Hit { t, leaf, sub: 0, flip: false })
            }
            Probe::Top(top) => self.hit_top_outlined(top, ray, t_min, t_max, scratch),
        }
    }

    /// [`World::hit_top`] as a call, for the walks' leaf steps and the
    /// unbounded objects: inlined there, every kind of object's test (the
    /// mesh walks and CSG with them) went into each walk, and the frame,
    /// spills and set-up of the whole went into every closest-hit ray. The
    /// untransformed spheres, most objects of a large scene, keep their
    /// inlined test ([`Probe::Sphere`]). On the 10,000 spheres (octree, 160
    /// x 120, 4 x 4 at threshold 0.1) closest hit went from 1,313 to 1,229
    /// instructions per ray; Whitted's whole render from 397.8 M to 395.8 M.
    /// Cold, so that the walks keep their registers across the leaf steps
    /// and save them only around the call: the scene BVH's closest hit on
    /// the same spheres 891 -> 857 per ray, Whitted 392.7 M -> 389.8 M.
    #[inline(never)]
    #[cold]
    fn hit_top_outlined(
        &self,
        top: Top,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        scratch: &mut Scratch,
    ) -> Option<Hit> {
        self.hit_top(top, ray, t_min, t_max, scratch)
    }

    #[inline(always)]
    fn hit_top(&self, top: Top, ray: &Ray, t_min: f64, t_max: f64, scratch: &mut Scratch) -> Option<Hit> {
        match top {
            Top::Leaf(l) => {
                let leaf = &self.leaves[l as usize];
                let (o, d) = Self::local(leaf, ray);
                let (t, sub) = leaf.geom.first(&self.meshes, o, d, t_min, t_max)?;
                Some(Hit { t, leaf: l, sub, flip: false })
            }
            Top::Csg(c) => {
                let (s, e) = self.csg_intervals(c, ray, scratch);
                first_end(&scratch.csg.arena[s..e], t_min, t_max)
            }
        }
    }

    /// Evaluates a CSG tree along the whole line of `ray`; returns the range
    /// of the result in `scratch.csg.arena`.
    pub fn csg_intervals(&self, csg: u32, ray: &Ray, scratch: &mut Scratch) -> (usize, usize) {
        let tree = &self.csgs[csg as usize];
        // The object-space ray is computed once per transform (the
        // operands of one object usually share theirs). The box ray is
        // computed for every evaluation: made conditional (a tree without
        // an operand box to test, see `Operand::cull`, needs none), the
        // build laid out the closest-hit and shadow-ray walks worse
        // (whitted, which has no CSG: 452.9 M -> 457.4 M instructions).
        let br = box_ray(ray);
        let mut local: Option<(u32, DVec3, DVec3)> = None;
        tree.evaluate(&mut scratch.csg, |l, out: &mut Vec<Interval>, hits| {
            let (leaf, operand) = (&self.leaves[l as usize], &self.operands[l as usize]);
            if let Some(b) = &operand.cull
                && b.hit(&br, f64::NEG_INFINITY, f64::INFINITY).is_none()
            {
                return;
            }
            let (o, d) = match &leaf.xf {
                None => (ray.o, ray.d),
                Some(xf) => {
                    let (_, o, d) = match local {
                        Some(cached) if cached.0 == operand.xf_group => cached,
                        _ => *local.insert((
                            operand.xf_group,
                            xf.point_to_object(ray.o),
                            xf.vector_to_object(ray.d),
                        )),
                    };
                    (o, d)
                }
            };
            leaf.geom.intervals(&self.meshes, o, d, l, out, hits);
        })
    }

    /// The fraction of a light's intensity that reaches along `ray` over
    /// `(0, t_max)`: every crossed surface of a transparent blocker
    /// multiplies it by its `kt`, an opaque one stops it (any-hit traversal).
    /// The dispatch is inlined by force, as that of [`World::intersect`]:
    /// with `Mesh::for_each_hit` inlined into the builds it picks, LLVM
    /// stopped inlining it into the integrator (whitted at 40 x 30: 33
    /// instructions per shadow ray for the call).
    #[inline(always)]
    pub fn transmission(&self, ray: &Ray, t_max: f64, scratch: &mut Scratch) -> f64 {
        match self.isa {
            Isa::Baseline => self.transmission_in::<F64x2x2>(ray, t_max, scratch),
            // SAFETY: `Isa::Avx2` is only chosen where the CPU has AVX2.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.transmission_avx2(ray, t_max, scratch) },
        }
    }

    /// [`World::transmission_in`] compiled with AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn transmission_avx2(&self, ray: &Ray, t_max: f64, scratch: &mut Scratch) -> f64 {
        self.transmission_in::<super::accel::simd::F64x4>(ray, t_max, scratch)
    }

    /// [`World::transmission`] with the scene BVH's box tests in lanes `L`.
    ///
    /// The `f64` box ray (three divisions) is made only for a box test
    /// that runs: none for a scene tree that is empty, none for a listed
    /// mesh. A mesh's walk starts with its root's slab test of its
    /// children, whose boxes make up the mesh's box, so the listed slab in
    /// front of it turned away nothing the walk would not (and every shadow
    /// ray that leaves the mesh passed it); the hits, which the triangle
    /// tests decide, are the same.
    #[inline(always)]
    fn transmission_in<L: NotGreater<4, f64>>(&self, ray: &Ray, t_max: f64, scratch: &mut Scratch) -> f64 {
        let mut s = 1.0;
        match &self.accel {
            SceneAccel::Bvh if self.bvh.is_empty() => {}
            SceneAccel::Bvh => self.bvh.traverse_any::<L, _>(
                &box_ray(ray),
                0.0,
                t_max,
                #[inline(always)]
                |first, end, _| {
                    for &top in &self.bvh_tops[first..end] {
                        if self.attenuate_top(top, ray, t_max, scratch, &mut s) {
                            return true;
                        }
                    }
                    false
                },
            ),
            SceneAccel::Octree(tree) => {
                // The traversal hands out an object in several leaves once,
                // so it attenuates once.
                let mut mailbox = std::mem::take(&mut scratch.octree_mailbox);
                tree.traverse_any::<L>(
                    &box_ray(ray),
                    0.0,
                    t_max,
                    &mut mailbox,
                    #[inline(always)]
                    |i, _| self.attenuate(self.bounded[i as usize], ray, t_max, scratch, &mut s),
                );
                scratch.octree_mailbox = mailbox;
            }
            SceneAccel::List => {
                for &object in &self.bounded {
                    if self.attenuate(object, ray, t_max, scratch, &mut s) {
                        break;
                    }
                }
            }
        }
        if s > 0.0 {
            let mut br = None;
            // `black_box`: LLVM otherwise made the box ray before the loop
            // (its divisions cannot trap, so it may), for every ray.
            let first_box_ray = || box_ray(std::hint::black_box(ray));
            for (top, slab) in &self.listed_tops {
                if let Some(slab) = slab
                    && !self.tests_own_box(*top)
                    && slab.hit(br.get_or_insert_with(first_box_ray), 0.0, t_max).is_none()
                {
                    continue;
                }
                if self.attenuate_top(*top, ray, t_max, scratch, &mut s) {
                    break;
                }
            }
        }
        s
    }

    /// Whether an object's own test begins with a test of its box (a
    /// mesh's walk), so a slab test in front of it only repeats that.
    #[inline(always)]
    fn tests_own_box(&self, top: Top) -> bool {
        matches!(top, Top::Leaf(l) if matches!(self.leaves[l as usize].geom, Geom::Mesh(_)))
    }

    /// What may block a shadow segment from `from`, `distance` from light
    /// `light`'s centre, to within `radius` of that centre, by the light's
    /// buffer; `None` when every object must be considered. Inlined by
    /// force: left to LLVM, it was called from the integrator or not as
    /// unrelated code in the closest-hit walks grew or shrank (about 7
    /// instructions per shadow ray for the call).
    #[inline(always)]
    pub fn light_blockers(
        &self,
        light: usize,
        from: DVec3,
        distance: f64,
        radius: f64,
    ) -> Option<Blockers<'_>> {
        self.light_buffers.get(light)?.blockers(from, distance, radius)
    }

    /// The object of a hit on `leaf` that cannot block shadow rays from
    /// the hit to the points of a light: every such point is more than
    /// `clearance` in front of the surface along `n` (the geometric normal
    /// on the side the shadow ray leaves from), and the hit is on the
    /// outside of a convex object (`outside`) or on a flat one. A line
    /// crosses a flat surface once (here, at its origin), and a segment
    /// that leaves a convex object outwards stays out: so its test can
    /// only find the ray's own origin, which the offset is there to avoid.
    #[inline]
    pub fn own_blocker(&self, leaf: u32, outside: bool, clearance: f64) -> Option<u32> {
        match self.own_objects[leaf as usize] {
            Some((object, Shell::Flat)) if clearance > 0.0 => Some(object),
            Some((object, Shell::Convex)) if outside && clearance > 0.0 => Some(object),
            _ => None,
        }
    }

    /// [`World::transmission`] of a shadow ray whose possible blockers are
    /// `b` ([`World::light_blockers`]): those alone are tested (but `own`,
    /// see [`World::own_blocker`]), nearest to the light first, until one
    /// is opaque or the rest lie beyond the segment. Inlined by force: with
    /// the spheres' and planes' tests inline in its loop LLVM stopped
    /// inlining it, and the call cost soft shadows (many shadow rays per
    /// hit) 4.6% of their trace instructions.
    #[inline(always)]
    pub fn transmission_among(
        &self,
        b: &Blockers<'_>,
        own: Option<u32>,
        ray: &Ray,
        t_max: f64,
        scratch: &mut Scratch,
    ) -> f64 {
        let mut s = 1.0;
        let mut br = None;
        let own = own.unwrap_or(u32::MAX);
        for e in b.entries {
            if e.near as f64 > b.within {
                break;
            }
            if e.object == own {
                continue;
            }
            let opaque = match self.buffer_objects[e.object as usize] {
                Blocker::Sphere { c, r, kt } => {
                    let mut cross = |t: f64| {
                        t > 0.0 && t < t_max && {
                            s *= kt;
                            s == 0.0
                        }
                    };
                    sphere::line(c, r, ray.o, ray.d)
                        .is_some_and(|(t0, t1)| cross(t0) || (t1 != t0 && cross(t1)))
                }
                Blocker::Plane { p, n, kt } => {
                    plane::crossing(p, n, ray.o, ray.d, 0.0, t_max).is_some_and(|_| {
                        s *= kt;
                        s == 0.0
                    })
                }
                Blocker::Top(top, slab) => {
                    self.attenuate_listed(top, slab.as_ref(), &mut br, ray, t_max, scratch, &mut s)
                }
            };
            if opaque {
                break;
            }
        }
        s
    }

    /// The attenuation by one listed object of [`World::transmission_among`]
    /// (its slab first, with the box ray `br` made at the first slab), kept
    /// out of that loop: inlined there, LLVM hoisted the set-up of every
    /// primitive's test (the mesh test's `f32` ray, the box ray's
    /// reciprocals) above the loop, about 130 instructions per shadow ray
    /// whichever objects the cell lists (Whitted's are spheres and a plane,
    /// without slabs).
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn attenuate_listed(
        &self,
        top: Top,
        slab: Option<&Node<f64>>,
        br: &mut Option<BoxRay<f64>>,
        ray: &Ray,
        t_max: f64,
        scratch: &mut Scratch,
        s: &mut f64,
    ) -> bool {
        if let Some(slab) = slab
            && slab.hit(br.get_or_insert_with(|| box_ray(ray)), 0.0, t_max).is_none()
        {
            return false;
        }
        self.attenuate_top(top, ray, t_max, scratch, s)
    }

    /// Multiplies `s` by the transmission of every crossing of one object;
    /// `true` once `s` is 0.
    #[inline(always)]
    fn attenuate(&self, object: u32, ray: &Ray, t_max: f64, scratch: &mut Scratch, s: &mut f64) -> bool {
        self.attenuate_top(self.objects[object as usize], ray, t_max, scratch, s)
    }

    #[inline(always)]
    fn attenuate_top(&self, top: Top, ray: &Ray, t_max: f64, scratch: &mut Scratch, s: &mut f64) -> bool {
        match top {
            Top::Leaf(l) => {
                let leaf = &self.leaves[l as usize];
                let kt = leaf.shadow_kt;
                let (o, d) = Self::local(leaf, ray);
                leaf.geom.for_each_hit(&self.meshes, o, d, 0.0, t_max, &mut |_, _| {
                    *s *= kt;
                    *s == 0.0
                })
            }
            Top::Csg(c) => {
                let (a, e) = self.csg_intervals(c, ray, scratch);
                for iv in &scratch.csg.arena[a..e] {
                    let ends: &[(f64, u32)] = if iv.t0 == iv.t1 {
                        &[(iv.t0, iv.e0.leaf)]
                    } else {
                        &[(iv.t0, iv.e0.leaf), (iv.t1, iv.e1.leaf)]
                    };
                    for &(t, leaf) in ends {
                        if t > 0.0 && t < t_max && leaf != NO_LEAF {
                            *s *= self.leaves[leaf as usize].shadow_kt;
                            if *s == 0.0 {
                                return true;
                            }
                        }
                    }
                }
                false
            }
        }
    }

    /// Point, unit geometric normal and offset of a hit, as
    /// [`World::surface`] computes them (the same operations, so the same
    /// bits), without the shading normal, the colour and the material: for
    /// a caller that only spawns a ray from the hit (a shadow ray in the
    /// render bench, doing what Embree's `rtcIntersect1` hands its caller,
    /// the geometric normal and `t`).
    #[inline]
    pub fn hit_frame(&self, ray: &Ray, hit: &Hit) -> HitFrame {
        self.frames(&self.leaves[hit.leaf as usize], ray, hit).1
    }

    /// The hit's point in `leaf`'s object space (where textures and bumps
    /// are evaluated) and its [`HitFrame`] in world space.
    #[inline(always)]
    fn frames(&self, leaf: &Leaf, ray: &Ray, hit: &Hit) -> (DVec3, HitFrame) {
        let (o, d) = Self::local(leaf, ray);
        let max_abs = |v: DVec3| v.abs().max_element();
        // Self-intersection offset: proportional to the magnitude of the
        // coordinates the hit was computed in (and, for primitives without
        // an exact refinement, to the distance travelled), carried to world
        // space by the transform's norm; never one fixed epsilon.
        let (p_obj, n_obj, eps_obj) = match leaf.geom {
            // One fetch of the triangle for both (and no dispatch).
            Geom::Mesh(m) => {
                let (p, n) = self.meshes[m as usize].refine_with_normal(hit.sub, o + hit.t * d);
                (p, n, super::geometry::EPS_F32 * max_abs(p))
            }
            ref geom => {
                let p = geom.refine(&self.meshes, o + hit.t * d, hit.sub);
                let mut eps = geom.eps() * max_abs(p);
                if matches!(geom, Geom::Quadric { .. }) {
                    eps += super::geometry::EPS_F64 * (hit.t.abs() * max_abs(d) + max_abs(o));
                }
                (p, geom.normal(&self.meshes, p, hit.sub), eps)
            }
        };
        let (p, n, eps) = match &leaf.xf {
            Some(xf) => {
                let p = xf.point_to_world(p_obj);
                (p, xf.normal_to_world(n_obj), eps_obj * xf.scale + super::geometry::EPS_F64 * max_abs(p))
            }
            None => (p_obj, n_obj, eps_obj),
        };
        let mut n = n.normalize();
        if !n.is_finite() {
            // A degenerate gradient (the apex of a cone): face the ray.
            n = -ray.d;
        }
        if hit.flip {
            n = -n;
        }
        // A floor for hits at the coordinate origin, where magnitude is 0.
        (p_obj, HitFrame { p, n, eps: eps.max(1e-300) })
    }

    /// Point, normal, offset and material of a hit.
    pub fn surface(&self, ray: &Ray, hit: &Hit) -> Surface {
        self.surface_with(ray, hit, false)
    }

    /// [`World::surface`]; with `no_skip`, objects without a texture or a
    /// bump map get identity ones (the object colour at every (u, v), a bump
    /// of amplitude 0), so the texture and bump work is done for every hit.
    #[inline]
    pub fn surface_with(&self, ray: &Ray, hit: &Hit, no_skip: bool) -> Surface {
        let leaf = &self.leaves[hit.leaf as usize];
        let (p_obj, HitFrame { p, n, eps }) = self.frames(leaf, ray, hit);
        let m = &self.materials[leaf.material as usize];
        let color = match m.texture {
            // black_box: the identity texture ignores (u, v), which must
            // still be computed.
            None if no_skip => {
                std::hint::black_box(leaf.geom.uv(&self.meshes, p_obj, hit.sub, m.texture_scale));
                m.color
            }
            None => m.color,
            Some(texture) => {
                let (u, v) = leaf.geom.uv(&self.meshes, p_obj, hit.sub, m.texture_scale);
                match texture {
                    Texture::Checker => checker(m.color, u, v),
                    Texture::Image(i) => self.images[i as usize].sample(u, v),
                }
            }
        };
        let ns = match m.bump {
            None if !no_skip => n,
            bump => {
                let g = bump.unwrap_or(Bump::IDENTITY).gradient(p_obj);
                bump_normal(n, leaf.xf.as_ref().map_or(g, |xf| xf.normal_to_world(g)))
            }
        };
        Surface { p, n, eps, ns, color, material: leaf.material, solid: leaf.geom.has_interior() }
    }
}

/// The first interval end in `(t_min, t_max)` as a hit.
fn first_end(intervals: &[Interval], t_min: f64, t_max: f64) -> Option<Hit> {
    for iv in intervals {
        let (t, e) = if iv.t0 > t_min {
            (iv.t0, iv.e0)
        } else if iv.t1 > t_min {
            (iv.t1, iv.e1)
        } else {
            continue;
        };
        if t < t_max && e.leaf != NO_LEAF {
            return Some(Hit { t, leaf: e.leaf, sub: e.sub, flip: e.flip });
        }
        return None;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Accel;
    use crate::render::sampling::Rng;
    use crate::scene::{Effects, Light, Material as SceneMaterial, Viewport};

    /// A column (a cylinder along y, moved), a capped cylinder (a cylinder
    /// along y between the planes y = 0 and y = 2), a tilted plane and a
    /// sphere; materials plain.
    const SCENE: &str = "\
4 4   0 1 0   0 0 1   0 0 8   0 0 0
0   0 0   0 0 0 0 0   0 1   0 0   0 0   0 0
0 0 0   0.2 0.2 0.2
1
1 1 1   0 9 9
7   0 0 10 1   0.2 0.7 0 0   0 0 1
    1 0 0 3
    0 1 0 0
    0 0 1 -1
    0 0 0 1
  1 1 1   1 0 1 0 0 0 0 0 0 -0.25
4   0 0 10 1   0 0 0 0   0 0 0   1 1 1   1
  4   0 0 10 1   0 0 0 0   0 0 0   1 1 1   1
    7   0 0 10 1   0.2 0.7 0 0   0 0 0   1 1 1   1 0 1 0 0 0 2 0 0 0.75
    6   0 0 10 1   0.2 0.7 0 0   0 0 0   1 1 1   0 2 0   0 1 0
  6   0 0 10 1   0.2 0.7 0 0   0 0 0   1 1 1   0 0 0   0 -1 0
6   0 0 10 1   0.2 0.7 0 0   0 0 0   1 1 1   0 -3 0   0.1 1 0.2
1   0 0 10 1   0.2 0.7 0 0   0 0 0   1 1 1   0 1 -2 0.5
";

    fn world() -> World {
        let scene = crate::syntax::parse_str(SCENE).scene.expect("the test scene parses");
        World::build(&scene, Path::new(".")).unwrap()
    }

    #[test]
    fn extents_bound_capped_cylinders_and_give_unbounded_objects_slabs() {
        let w = world();
        // The capped cylinder, (x + 1)² + z² < 0.25 for 0 < y < 2, is
        // bounded and goes into the BVH with its tight box.
        let capped = w.bounded.iter().find(|&&o| matches!(w.objects[o as usize], Top::Csg(_))).unwrap();
        let b = w.top_bounds(*capped).unwrap();
        for (got, want) in b.min.iter().zip([-1.5, 0.0, -0.5]).chain(b.max.iter().zip([-0.5, 2.0, 0.5])) {
            assert!((got - want).abs() < 1e-5, "{b:?}");
        }
        // The column and the tilted plane stay unbounded; the column gets
        // its slabs (x in 3 +- 0.5, z in -1 +- 0.5), the plane none.
        assert_eq!(w.listed_tops.len(), 2);
        let slabs: Vec<_> = w.listed_tops.iter().map(|(_, s)| s.map(|n| n.aabb())).collect();
        let column = slabs[0].unwrap();
        assert!((column.min[0] - 2.5).abs() < 1e-5 && (column.max[2] + 0.5).abs() < 1e-5, "{column:?}");
        assert_eq!((column.min[1], column.max[1]), (f64::NEG_INFINITY, f64::INFINITY));
        assert!(slabs[1].is_none());
    }

    #[test]
    fn slabs_and_bvh_find_the_hits_of_a_brute_force_search() {
        let w = world();
        let mut scratch = Scratch::default();
        let mut rng = Rng::new(7, 0, 0);
        let mut hits = 0;
        for _ in 0..20_000 {
            let mut r = || 8.0 * rng.next_f64() - 4.0;
            let o = DVec3::new(r(), r(), r() + 6.0);
            let d = (DVec3::new(r(), r(), r() - 6.0) - o).normalize();
            let ray = Ray::new(o, d);
            let found = w.intersect(&ray, 0.0, f64::INFINITY, &mut scratch);
            let mut best: Option<Hit> = None;
            for &top in &w.objects {
                let t_max = best.map_or(f64::INFINITY, |h| h.t);
                if let Some(h) = w.hit_top(top, &ray, 0.0, t_max, &mut scratch) {
                    best = Some(h);
                }
            }
            assert_eq!(found.map(|h| (h.t, h.leaf)), best.map(|h| (h.t, h.leaf)), "{ray:?}");
            hits += found.is_some() as usize;
            let t = best.map_or(10.0, |h| 0.5 * h.t);
            let all = w.transmission(&ray, t, &mut scratch);
            let mut s = 1.0;
            for &top in &w.objects {
                w.attenuate_top(top, &ray, t, &mut scratch, &mut s);
            }
            assert_eq!(all, s);
        }
        assert!(hits > 5_000, "{hits} hits: the rays must meet the objects");
    }

    /// The CSG evaluation's shortcuts (operand boxes that add nothing to
    /// the tree's skipped, one object-space ray per shared transform, empty
    /// right operands of differences and intersections not combined) give
    /// the intervals of the plain evaluation, bit for bit: the showcase's
    /// drilled cube and `SCENE`'s capped cylinder, random rays through their
    /// boxes.
    #[test]
    fn csg_shortcuts_give_the_intervals_of_the_plain_evaluation() {
        let showcase = include_str!("../../fixtures/showcase.scene");
        let mut evaluated = 0;
        for text in [showcase, SCENE] {
            let scene = crate::syntax::parse_str(text).scene.expect("the scene parses");
            let w = World::build(&scene, Path::new(".")).unwrap();
            let (mut scratch, mut plain) = (Scratch::default(), CsgScratch::default());
            let mut rng = Rng::new(41, 0, 0);
            for (c, tree) in w.csgs.iter().enumerate() {
                let b = tree.bounds.expect("both trees are bounded");
                if text == showcase {
                    // The drilled cube: one transform for all five operands,
                    // no operand box left to test.
                    let ops: Vec<&Operand> = tree
                        .nodes()
                        .iter()
                        .filter_map(|n| {
                            if let CsgNode::Leaf(l) = n { Some(&w.operands[*l as usize]) } else { None }
                        })
                        .collect();
                    assert_eq!(ops.len(), 5);
                    assert!(ops.iter().all(|o| o.xf_group == ops[0].xf_group && o.cull.is_none()));
                }
                let (lo, hi) = (DVec3::from_array(b.min), DVec3::from_array(b.max));
                for _ in 0..5000 {
                    let mut next = || DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64());
                    let o = lo + (hi - lo) * (3.0 * next() - 1.0);
                    let ray = Ray::new(o, (lo + (hi - lo) * next() - o).normalize());
                    let (s, e) = w.csg_intervals(c as u32, &ray, &mut scratch);
                    let br = box_ray(&ray);
                    let (ps, pe) = tree.evaluate(&mut plain, |l, out, hits| {
                        let leaf = &w.leaves[l as usize];
                        if leaf.bounds.is_some_and(|b| b.hit(&br, f64::NEG_INFINITY, f64::INFINITY).is_none())
                        {
                            return;
                        }
                        let (o, d) = World::local(leaf, &ray);
                        leaf.geom.intervals(&w.meshes, o, d, l, out, hits);
                    });
                    let bits = |v: &[Interval]| {
                        v.iter().map(|i| (i.t0.to_bits(), i.t1.to_bits(), i.e0, i.e1)).collect::<Vec<_>>()
                    };
                    assert_eq!(bits(&scratch.csg.arena[s..e]), bits(&plain.arena[ps..pe]), "{ray:?}");
                    evaluated += (e > s) as usize;
                }
            }
        }
        assert!(evaluated > 2000, "{evaluated} rays met the objects");
    }

    /// Spheres of random sizes in [-5, 5]^3, a third of them transparent,
    /// and a floor plane (unbounded).
    fn spheres(n: usize) -> Scene {
        let mut rng = Rng::new(21, 0, 0);
        let mut next = || rng.next_f64();
        let mut objects: Vec<Object> = (0..n)
            .map(|i| {
                let center = DVec3::new(10.0 * next() - 5.0, 10.0 * next() - 5.0, 10.0 * next() - 5.0);
                let kt = if i % 3 == 0 { 0.5 } else { 0.0 };
                let material =
                    SceneMaterial { kd: 0.7, kt, transparent: kt > 0.0, ..SceneMaterial::default() };
                Object::new(material, Shape::Sphere { center, radius: 0.05 + 0.3 * next() })
            })
            .collect();
        let floor = Shape::Plane { point: DVec3::new(0.0, -6.0, 0.0), normal: DVec3::Y };
        objects.push(Object::new(SceneMaterial::default(), floor));
        Scene {
            viewport: Viewport {
                height: 3.0,
                width: 4.0,
                up: DVec3::Y,
                vpn: DVec3::Z,
                eye_vcs: DVec3::new(0.0, 0.0, 12.0),
                origin: DVec3::ZERO,
            },
            effects: Effects::default(),
            background: DVec3::ZERO,
            ambient: DVec3::splat(0.2),
            lights: vec![Light { intensity: DVec3::ONE, position: DVec3::new(3.0, 9.0, 9.0), radius: None }],
            objects,
        }
    }

    /// A ray's nearest hit (`t`, leaf, sub-primitive) and transmission, as bits.
    type Answer = (Option<(u64, u32, u32)>, u64);

    /// For random rays through the scene.
    fn answers(world: &World, rays: usize) -> Vec<Answer> {
        let mut rng = Rng::new(22, 0, 0);
        let mut next = || rng.next_f64() - 0.5;
        let mut scratch = Scratch::default();
        (0..rays)
            .map(|_| {
                let o = DVec3::new(14.0 * next(), 14.0 * next(), 14.0 * next());
                let ray = Ray::new(o, DVec3::new(next(), next(), next()));
                let hit = world.intersect(&ray, 0.0, f64::INFINITY, &mut scratch);
                let s = world.transmission(&ray, 20.0, &mut scratch);
                (hit.map(|h| (h.t.to_bits(), h.leaf, h.sub)), s.to_bits())
            })
            .collect()
    }

    #[test]
    fn the_hit_frame_is_the_surfaces_point_normal_and_offset() {
        // The showcase has every kind of object (transforms, CSG, a mesh).
        let showcase = crate::syntax::parse_str(include_str!("../../fixtures/showcase.scene"));
        let scenes = [showcase.scene.expect("the showcase parses"), one_mesh(true)];
        for scene in &scenes {
            let world = World::build(scene, Path::new(".")).unwrap();
            let mut rng = Rng::new(31, 0, 0);
            let mut next = || rng.next_f64() - 0.5;
            let mut scratch = Scratch::default();
            let mut hits = 0;
            for _ in 0..4000 {
                let o = DVec3::new(14.0 * next(), 14.0 * next(), 14.0 * next());
                let ray = Ray::new(o, DVec3::new(next(), next(), next()));
                let Some(hit) = world.intersect(&ray, 0.0, f64::INFINITY, &mut scratch) else { continue };
                let s = world.surface(&ray, &hit);
                let f = world.hit_frame(&ray, &hit);
                let bits = |v: DVec3| v.to_array().map(f64::to_bits);
                assert_eq!((bits(f.p), bits(f.n), f.eps.to_bits()), (bits(s.p), bits(s.n), s.eps.to_bits()));
                hits += 1;
            }
            assert!(hits > 500, "{hits}");
        }
    }

    /// A scene whose only bounded object is a mesh (a soup of small
    /// triangles, a third of the scene's box across), with a floor plane
    /// or without one.
    fn one_mesh(floor: bool) -> Scene {
        let mut scene = spheres(0);
        scene.objects.clear();
        let mut rng = Rng::new(23, 0, 0);
        let mut next = || 6.0 * rng.next_f64() - 3.0;
        let mut vertices = Vec::new();
        let mut faces = Vec::new();
        for i in 0..3000u32 {
            let c = DVec3::new(next(), next(), next());
            for _ in 0..3 {
                vertices.push(c + 0.1 * DVec3::new(next(), next(), next()));
            }
            faces.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        let material = SceneMaterial { kd: 0.7, ..SceneMaterial::default() };
        scene
            .objects
            .push(Object::new(material, Shape::Polyhedron(crate::scene::Polyhedron { vertices, faces })));
        if floor {
            let plane = Shape::Plane { point: DVec3::new(0.0, -6.0, 0.0), normal: DVec3::Y };
            scene.objects.push(Object::new(SceneMaterial::default(), plane));
        }
        scene
    }

    #[test]
    fn a_lone_bounded_object_skips_the_scene_tree_with_the_same_answers() {
        let dir = Path::new(".");
        for floor in [false, true] {
            let scene = one_mesh(floor);
            let mut skipped = World::build(&scene, dir).unwrap();
            // No tree: the mesh heads the list, behind its box.
            assert!(matches!(skipped.accel, SceneAccel::Bvh) && skipped.bvh.is_empty());
            assert_eq!(skipped.listed_tops.len(), 1 + floor as usize);
            assert!(matches!(skipped.listed_tops[0], (Top::Leaf(_), Some(_))));
            let tree = World::build_with(&scene, dir, false, Accel::Bvh).unwrap();
            assert_eq!(tree.bvh.len(), 1);
            let want = answers(&tree, 3000);
            assert!(want.iter().filter(|(hit, _)| hit.is_some()).count() > 300);
            assert!(want.iter().filter(|(_, s)| *s == 0f64.to_bits()).count() > 300);
            assert_eq!(answers(&skipped, 3000), want);
            skipped.isa = Isa::Baseline;
            assert_eq!(answers(&skipped, 3000), want);
            // And the plain list (every object, no boxes) agrees.
            assert_eq!(answers(&World::build_with(&scene, dir, false, Accel::None).unwrap(), 3000), want);
        }
    }

    /// Shadow rays through the light buffers, hard and soft, from points on
    /// surfaces (skipping the own object where [`World::own_blocker`]
    /// allows) and from anywhere, see what the plain list sees: 400 spheres
    /// (a third transparent), the CSG, column and tilted plane of `SCENE`,
    /// a light among the spheres and one outside them. The rays are the
    /// integrator's: to a point of the light's disk from the offset origin
    /// (soft), or along the direction from the hit to the light's centre
    /// from the offset origin (hard).
    #[test]
    fn light_buffers_answer_shadow_rays_as_the_plain_list_does() {
        for soft in [true, false] {
            let mut scene = crate::syntax::parse_str(SCENE).scene.unwrap();
            scene.objects.extend(spheres(400).objects);
            scene.effects.soft_shadows = soft;
            scene.lights = vec![
                Light { intensity: DVec3::ONE, position: DVec3::new(0.5, 0.5, 0.5), radius: Some(0.3) },
                Light { intensity: DVec3::ONE, position: DVec3::new(3.0, 9.0, 9.0), radius: Some(0.6) },
            ];
            let dir = Path::new(".");
            let listed = World::build(&scene, dir).unwrap();
            let plain = World::build_with(&scene, dir, false, Accel::None).unwrap();
            assert!(listed.light_buffers.len() == 2 && plain.light_buffers.is_empty());
            let mut rng = Rng::new(31, 0, 0);
            let mut scratch = Scratch::default();
            let (mut answered, mut shaded, mut partial, mut own_skips) = (0, 0, 0, 0);
            for _ in 0..4000 {
                let mut next = || rng.next_f64() - 0.5;
                let o = DVec3::new(14.0 * next(), 14.0 * next(), 14.0 * next());
                let d = DVec3::new(next(), next(), next()).normalize();
                let (x, y, z) = (next(), next(), next());
                // A point on a surface, as the integrator leaves it, or `o`.
                let hit = listed.intersect(&Ray::new(o, d), 0.0, f64::INFINITY, &mut scratch);
                let (p, from, own_leaf) = match hit {
                    Some(h) => {
                        let s = listed.surface(&Ray::new(o, d), &h);
                        let front = s.n.dot(d) < 0.0;
                        let n = if front { s.n } else { -s.n };
                        (s.p, crate::render::integrator::offset(s.p, n, s.eps), Some((h.leaf, front, n)))
                    }
                    None => (o, o, None),
                };
                for (index, light) in listed.lights.iter().enumerate() {
                    let (ray, len, b, radius) = if soft {
                        let target =
                            light.position + light.radius * DVec3::new(x, y, z).clamp_length_max(1.0);
                        let to = target - from;
                        let len = to.length();
                        let centre = (light.position - from).length();
                        let b = listed.light_blockers(index, from, centre, light.radius);
                        (Ray::new(from, to / len), len, b, light.radius)
                    } else {
                        let to = light.position - p;
                        let dist = to.length();
                        let off = 2.0 * (from - p).abs().max_element();
                        (Ray::new(from, to / dist), dist, listed.light_blockers(index, from, dist, off), 0.0)
                    };
                    let want = plain.transmission(&ray, len, &mut scratch);
                    let Some(b) = b else { continue };
                    answered += 1;
                    let own = own_leaf.and_then(|(leaf, front, n)| {
                        listed.own_blocker(leaf, front, n.dot(light.position - p) - radius)
                    });
                    own_skips += own.is_some() as usize;
                    shaded += own_leaf.is_some() as usize;
                    partial += (want > 0.0 && want < 1.0) as usize;
                    let got = listed.transmission_among(&b, own, &ray, len, &mut scratch);
                    assert!(
                        (got - want).abs() <= 1e-12,
                        "{got} against {want} from {from} to light {index}, soft {soft}"
                    );
                }
            }
            assert!(
                answered > 4000 && shaded > 2000 && own_skips > 1000 && partial > 100,
                "{answered} {shaded} {own_skips} {partial} (soft {soft})"
            );
        }
    }

    #[test]
    fn both_builds_of_the_scene_level_and_the_octree_agree_with_the_plain_list() {
        let scene = spheres(2000);
        let dir = Path::new(".");
        let mut wide = World::build_with(&scene, dir, false, Accel::Bvh).unwrap();
        assert!(matches!(wide.accel, SceneAccel::Bvh) && wide.bvh.len() > 500);
        let list = answers(&World::build_with(&scene, dir, false, Accel::None).unwrap(), 3000);
        assert!(list.iter().filter(|(hit, _)| hit.is_some()).count() > 1000);
        assert!(
            list.iter().filter(|(_, s)| f64::from_bits(*s) > 0.0 && f64::from_bits(*s) < 1.0).count() > 100
        );
        let detected = answers(&wide, 3000);
        wide.isa = Isa::Baseline;
        let baseline = answers(&wide, 3000);
        // Bit for bit between the two builds (same operations, no FMA).
        assert_eq!(detected, baseline);
        // The octree's walk (its spheres tested from their probes too).
        let octree = World::build_with(&scene, dir, false, Accel::Octree).unwrap();
        assert!(matches!(octree.accel, SceneAccel::Octree(_)));
        assert!(octree.octree_probes.iter().all(|p| matches!(p, Probe::Sphere { .. })));
        let octree = answers(&octree, 3000);
        for (got, want) in baseline.iter().chain(&octree).zip(list.iter().chain(&list)) {
            // The same nearest hit as testing every object...
            assert_eq!(got.0, want.0);
            // ...and the same transmission up to the order of the factors.
            let (g, w) = (f64::from_bits(got.1), f64::from_bits(want.1));
            assert!((g - w).abs() <= 1e-15, "{g} {w}");
        }
    }

    /// A pixel's rays take the same nearest hit from its beam query as from
    /// the walks of the octree and of the scene BVH: on 2,000 spheres over a
    /// floor and on the showcase (every kind of object: transforms, CSG, a
    /// mesh, unbounded ones), for points all over each pixel, its corners
    /// and edges included.
    #[test]
    fn beam_queries_find_the_hits_of_the_walk() {
        let showcase = crate::syntax::parse_str(include_str!("../../fixtures/showcase.scene"));
        let scenes = [spheres(2000), showcase.scene.expect("the showcase parses")];
        for (scene, accel) in scenes.iter().flat_map(|s| [(s, Accel::Octree), (s, Accel::Bvh)]) {
            let world = World::build_with(scene, Path::new("."), false, accel).unwrap();
            let camera = world.camera;
            let (w, h) = (40, 30);
            let mut rng = Rng::new(23, 0, 0);
            let mut scratch = Scratch::default();
            let (mut rays, mut hits) = (0, 0);
            for j in 0..h {
                for i in 0..w {
                    let (s0, t0) = (i as f64 / w as f64, j as f64 / h as f64);
                    let (s1, t1) = ((i + 1) as f64 / w as f64, (j + 1) as f64 / h as f64);
                    let corners =
                        [(s0, t0), (s1, t0), (s1, t1), (s0, t1)].map(|(s, t)| camera.window_point(s, t));
                    let beam =
                        world.begin_beam(camera.eye, corners, &mut scratch).expect("an octree has beams");
                    for k in 0..12 {
                        let (da, db) = match k {
                            0 => (0.0, 0.0),
                            1 => (0.0, rng.next_f64()),
                            2 => (rng.next_f64(), 0.0),
                            3 => (0.5, 0.5),
                            _ => (rng.next_f64(), rng.next_f64()),
                        };
                        let ray = camera.ray((i as f64 + da) / w as f64, (j as f64 + db) / h as f64);
                        let want = world.intersect(&ray, 0.0, f64::INFINITY, &mut scratch);
                        let got = world.intersect_in_beam(&ray, &beam, &mut scratch);
                        let key = |h: Option<Hit>| h.map(|h| (h.t.to_bits(), h.leaf, h.sub, h.flip));
                        assert_eq!(key(got), key(want), "pixel ({i}, {j}) at ({da}, {db})");
                        rays += 1;
                        hits += want.is_some() as usize;
                    }
                }
            }
            assert!(hits > rays / 3, "{accel:?}: {hits} of {rays}");
        }
    }
}
