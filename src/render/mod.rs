//! The built-in Whitted ray tracer.
//!
//! [`render`] takes a [`Scene`] exactly as `docs/format.md` defines it and
//! returns a linear-light [`Image`]; [`write_image`] writes it as PNG, EXR or
//! PFM by extension, atomically. `docs/renderer.md` explains the conventions
//! (camera, offsets, CSG rules, depth control) in prose; the module docs
//! below say the same next to the code.
//!
//! The pipeline of one render:
//!
//! ```text
//! Scene ──world::World::build──▶ World (flattened leaves, cached inverse
//!        (parallel mesh BVHs)        matrices, CSG post-order trees, mesh
//!                                    BVHs, scene BVH + unbounded list)
//! World ──parallel::render_rows──▶ per pixel: camera ray ─▶ integrator::Tracer
//!                                      (Whitted: shadows, reflection, refraction)
//! ```
//!
//! Design points:
//! - closed `enum` dispatch over the eight primitive kinds, no trait objects;
//! - `f64` for rays and analytic primitives, `f32` (watertight test, flat
//!   SAH BVH, leaf-ordered triangles) inside polyhedra;
//! - self-intersection offsets proportional to the magnitude of the hit
//!   point (never one fixed epsilon);
//! - no allocation per ray (per-thread scratch buffers);
//! - bit-identical output for every thread count.

pub mod accel;
pub mod camera;
pub mod film;
pub mod geometry;
pub mod integrator;
pub mod light;
pub mod material;
pub mod parallel;
pub mod plan;
pub mod ray;
pub mod sampling;
pub mod texture;
pub mod world;

pub use film::{FileKind, Image, WriteError, write_image};
pub use integrator::Counters;

use crate::scene::Scene;
use accel::beam::Beam;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How to render.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    /// Worker threads; `None` = one per core.
    pub threads: Option<usize>,
    /// The most bounces a path may have, whatever the threshold allows.
    pub max_depth: u32,
    /// Folder that relative file names in the scene (textures) resolve
    /// against: the scene file's folder.
    pub base_dir: PathBuf,
    /// Accept texture names that leave `base_dir` (`..` or absolute paths);
    /// refused by default, since a scene may come from anywhere.
    pub allow_outside_paths: bool,
    /// Anti-aliasing (the scene's effect, or the command line's override).
    pub aa: AntiAliasing,
    /// Seeds every random sample (jitter); the same seed gives the same
    /// image on any number of threads.
    pub seed: u64,
    /// Soft shadows (`None`: point lights cast hard shadows).
    pub soft_shadows: Option<SoftShadows>,
    /// Depth of field (`None`: a pinhole at the eye).
    pub depth_of_field: Option<DepthOfField>,
    /// Blurred reflection and refraction: `Some(jitter)` when on.
    pub blurred_reflection: Option<bool>,
    pub blurred_refraction: Option<bool>,
    /// Glossy samples at the first blurred bounce of a path.
    pub gloss_samples: u32,
    pub accel: Accel,
    /// Turn off every skip of the render plan (`render --no-skip`, hidden):
    /// the tracer does the work they avoid and weights it by the zero that
    /// made it skippable, so each skip's saving and image difference can be
    /// measured (`cargo bench --bench skips`).
    pub no_skip: bool,
    /// Shadow rays look their light's buffer up (`render
    /// --no-light-buffer`, hidden, turns that off to measure it).
    pub light_buffers: bool,
}

/// Area-light sampling: each light is a sphere of its radius whose
/// visibility is the mean over samples on its disk facing the point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftShadows {
    /// Shadow rays per light (the points of a [`sampling::Pattern`]).
    pub samples: u32,
    pub jitter: bool,
}

/// The thin lens of `docs/format.md`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthOfField {
    /// Focal length / f-number.
    pub lens_diameter: f64,
    /// Distance of the plane in focus beyond the view plane.
    pub focus_distance: f64,
    /// Lens samples per pixel sample (the points of a [`sampling::Pattern`]).
    pub samples: u32,
    pub jitter: bool,
}

impl SoftShadows {
    pub const DEFAULT_SAMPLES: u32 = 16;
}

impl DepthOfField {
    pub const DEFAULT_SAMPLES: u32 = 16;
}

/// How pixels are sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AntiAliasing {
    /// n for n x n (n²) samples per pixel, the points of a
    /// [`sampling::Pattern`]; 1 = one sample at the pixel centre.
    pub samples: u32,
    /// The pixel's pattern shifted by one uniformly random offset (on the
    /// torus) instead of the regular pattern.
    pub jitter: bool,
    pub mode: AaMode,
    /// Adaptive mode: a pixel is refined to all n x n samples only when one
    /// of its two first samples differs by more than this in some channel
    /// from the other or from one of its eight neighbours'.
    pub threshold: f64,
}

impl AntiAliasing {
    /// The default `aa_samples`.
    pub const DEFAULT_SAMPLES: u32 = 3;
    /// The default contrast threshold (linear units; about 5/255).
    pub const DEFAULT_THRESHOLD: f64 = 0.02;
    /// Largest accepted n.
    pub const MAX_SAMPLES: u32 = 64;

    /// Off: one sample per pixel, at its centre.
    pub const OFF: AntiAliasing = AntiAliasing {
        samples: 1,
        jitter: false,
        mode: AaMode::Adaptive,
        threshold: Self::DEFAULT_THRESHOLD,
    };
}

/// Whether every pixel gets all n x n samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AaMode {
    /// Two samples per pixel first; the rest only where they differ from
    /// each other or from a neighbour's.
    Adaptive,
    /// All n x n samples everywhere.
    Full,
}

impl RenderSettings {
    /// The width when none is given.
    pub const DEFAULT_WIDTH: u32 = 640;
    /// The depth bound when neither the command line nor the scene's
    /// `max_depth=` attribute gives one.
    pub const DEFAULT_MAX_DEPTH: u32 = 8;
    /// The largest accepted depth bound (the tracer recurses once per bounce).
    pub const MAX_MAX_DEPTH: u32 = 1000;
    /// The largest accepted image, in pixels.
    pub const MAX_PIXELS: u64 = 1 << 28;

    /// Settings for `scene` at the requested size. Missing dimensions follow
    /// the window's aspect `W / H`: default width 640, height `width * H / W`
    /// rounded (or width from height). Both given with another aspect is
    /// allowed (the pixels are then not square); the returned warnings say
    /// so. A zero or oversized image is an error.
    pub fn for_scene(
        scene: &Scene,
        width: Option<u32>,
        height: Option<u32>,
    ) -> Result<(RenderSettings, Vec<String>), RenderError> {
        let (vw, vh) = (scene.viewport.width, scene.viewport.height);
        let aspect = if vw > 0.0 && vh > 0.0 && (vh / vw).is_finite() { vh / vw } else { 1.0 };
        let round = |x: f64| x.round().clamp(0.0, u32::MAX as f64) as u32;
        let (w, h) = match (width, height) {
            (Some(w), Some(h)) => (w, h),
            (Some(w), None) => (w, round(w as f64 * aspect).max(1)),
            (None, Some(h)) => (round(h as f64 / aspect).max(1), h),
            (None, None) => (Self::DEFAULT_WIDTH, round(Self::DEFAULT_WIDTH as f64 * aspect).max(1)),
        };
        let mut warnings = Vec::new();
        if let (Some(w), Some(h)) = (width, height) {
            let expected = w as f64 * aspect;
            if (h as f64 - expected).abs() > 1.0 {
                warnings.push(format!(
                    "{w}x{h} pixels do not have the window's aspect ({vw} x {vh} units, which would be \
                     {w}x{}); the pixels will not be square",
                    round(expected)
                ));
            }
        }
        let settings = RenderSettings {
            width: w,
            height: h,
            threads: None,
            max_depth: scene.effects.samples.max_depth.unwrap_or(Self::DEFAULT_MAX_DEPTH),
            base_dir: PathBuf::from("."),
            allow_outside_paths: false,
            aa: if scene.effects.antialias {
                AntiAliasing {
                    samples: scene.effects.samples.antialias.unwrap_or(AntiAliasing::DEFAULT_SAMPLES),
                    jitter: scene.effects.antialias_jitter,
                    ..AntiAliasing::OFF
                }
            } else {
                AntiAliasing::OFF
            },
            seed: 0,
            soft_shadows: scene.effects.soft_shadows.then(|| SoftShadows {
                samples: scene.effects.samples.shadow.unwrap_or(SoftShadows::DEFAULT_SAMPLES),
                jitter: scene.effects.soft_shadows_jitter,
            }),
            blurred_reflection: scene
                .effects
                .blurred_reflection
                .then_some(scene.effects.blurred_reflection_jitter),
            blurred_refraction: scene
                .effects
                .blurred_refraction
                .then_some(scene.effects.blurred_refraction_jitter),
            gloss_samples: scene.effects.samples.gloss.unwrap_or(16),
            accel: Accel::Scene,
            no_skip: false,
            light_buffers: true,
            depth_of_field: (scene.effects.depth_of_field && scene.effects.aperture > 0.0).then(|| {
                DepthOfField {
                    lens_diameter: scene.effects.focal_length / scene.effects.aperture,
                    focus_distance: scene.effects.focus_distance,
                    samples: scene.effects.samples.lens.unwrap_or(DepthOfField::DEFAULT_SAMPLES),
                    jitter: scene.effects.depth_of_field_jitter,
                }
            }),
        };
        settings.validate()?;
        Ok((settings, warnings))
    }

    /// Checks the size, thread count and depth bound.
    pub fn validate(&self) -> Result<(), RenderError> {
        if self.width == 0 || self.height == 0 {
            return Err(RenderError::EmptyImage { width: self.width, height: self.height });
        }
        if self.width as u64 * self.height as u64 > Self::MAX_PIXELS {
            return Err(RenderError::ImageTooLarge { width: self.width, height: self.height });
        }
        if self.threads == Some(0) {
            return Err(RenderError::Threads("0 threads were asked for; use at least 1".into()));
        }
        if self.aa.samples == 0 || self.aa.samples > AntiAliasing::MAX_SAMPLES {
            return Err(RenderError::Samples {
                what: "anti-aliasing",
                n: self.aa.samples,
                max: AntiAliasing::MAX_SAMPLES,
            });
        }
        for (what, n) in [
            ("shadow", self.soft_shadows.map(|s| s.samples)),
            ("lens", self.depth_of_field.map(|d| d.samples)),
            ("gloss", Some(self.gloss_samples)),
        ] {
            if let Some(n) = n.filter(|&n| n == 0 || n > 4096) {
                return Err(RenderError::Samples { what, n, max: 4096 });
            }
        }
        if !(self.aa.threshold >= 0.0 && self.aa.threshold.is_finite()) {
            return Err(RenderError::AaThreshold(self.aa.threshold));
        }
        if self.max_depth > Self::MAX_MAX_DEPTH {
            return Err(RenderError::MaxDepth { depth: self.max_depth, limit: Self::MAX_MAX_DEPTH });
        }
        Ok(())
    }
}

/// How the scene's top-level objects are searched (polyhedra keep their own
/// BVH whatever this says; unbounded objects are always a separate list).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Accel {
    /// The scene's choice: the octree when its octree flag is 1, else the
    /// BVH. (Issue 4 suggested a plain list when the flag is 0; every
    /// accelerator gives the same image, and a list would make each
    /// unflagged scene of many objects slow for nothing.)
    #[default]
    Scene,
    Octree,
    Bvh,
    /// Test every object for every ray (the reference for the others).
    None,
}

/// Why a render could not run.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("the image would be empty ({width}x{height} pixels): width and height must be at least 1")]
    EmptyImage { width: u32, height: u32 },
    #[error("the image would be too large ({width}x{height} pixels; at most 2^28 pixels)")]
    ImageTooLarge { width: u32, height: u32 },
    #[error("the viewport gives no camera: {0}")]
    Viewport(String),
    #[error("object {object} has a singular (non-invertible) transform")]
    SingularTransform { object: usize },
    #[error("could not start the worker threads: {0}")]
    Threads(String),
    #[error("{n} {what} samples is outside 1..={max}")]
    Samples { what: &'static str, n: u32, max: u32 },
    #[error(
        "the texture `{name}` is outside the scene's folder; pass --allow-outside-paths to use it anyway"
    )]
    TextureOutside { name: String },
    #[error("cannot load the texture `{}`: {message}", path.display())]
    Texture { path: PathBuf, message: String },
    #[error("a maximum depth of {depth} is above the limit of {limit}")]
    MaxDepth { depth: u32, limit: u32 },
    #[error("an anti-aliasing threshold of {0} is not a finite number >= 0")]
    AaThreshold(f64),
}

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    pub primary: u64,
    pub shadow: u64,
    pub reflected: u64,
    /// Transmitted rays, including those that became total internal
    /// reflections.
    pub refracted: u64,
    pub total_internal: u64,
}

impl RayCounts {
    pub fn total(&self) -> u64 {
        self.primary + self.shadow + self.reflected + self.refracted
    }
}

/// What a render measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderStats {
    pub rays: RayCounts,
    /// Secondary rays not traced because their path weight was below the
    /// scene's adaptive-depth threshold.
    pub cut_by_threshold: u64,
    /// Secondary rays not traced because of the maximum depth.
    pub cut_by_max_depth: u64,
    /// Pixels that adaptive anti-aliasing refined to all n x n samples (all
    /// of them in full mode).
    pub refined_pixels: u64,
    /// Pixels with a NaN or infinite value (written as black; should be 0).
    pub nonfinite_samples: u64,
    /// Building the render-ready scene (BVHs, matrices).
    pub build_time: Duration,
    pub trace_time: Duration,
    pub threads: usize,
    /// Top-level objects, primitives (CSG operands counted one by one) and
    /// polyhedron triangles.
    pub objects: usize,
    pub primitives: usize,
    pub triangles: usize,
}

/// A finished render.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    pub image: Image,
    pub stats: RenderStats,
    /// Which effects ran and which were skipped, and why.
    pub plan: plan::RenderPlan,
}

/// Renders `scene`. `progress(n)` is called (from worker threads) each time
/// `n` more pixels are done. The library never prints.
pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Rendered, RenderError> {
    settings.validate()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads.unwrap_or(0))
        .build()
        .map_err(|e| RenderError::Threads(e.to_string()))?;
    pool.install(|| {
        let start = Instant::now();
        // The scene's octree is skipped for fewer objects than a leaf
        // holds, its BVH for a single bounded object; --no-skip asks for
        // them explicitly.
        let accel = match settings.accel {
            Accel::Scene if settings.no_skip && scene.effects.octree => Accel::Octree,
            Accel::Scene if settings.no_skip => Accel::Bvh,
            accel => accel,
        };
        let mut world =
            world::World::build_with(scene, &settings.base_dir, settings.allow_outside_paths, accel)?;
        if !settings.light_buffers {
            world.drop_light_buffers();
        }
        let build_time = start.elapsed();
        let mut effective = settings.clone();
        let plan = plan::plan(scene, &world, &mut effective);
        let (image, c, trace_time) = trace_image(&world, &effective, progress);
        let stats = RenderStats {
            rays: RayCounts {
                primary: c.primary,
                shadow: c.shadow,
                reflected: c.reflected,
                refracted: c.refracted,
                total_internal: c.total_internal,
            },
            cut_by_threshold: c.cut_by_threshold,
            cut_by_max_depth: c.cut_by_depth,
            refined_pixels: c.refined_pixels,
            nonfinite_samples: c.nonfinite_pixels,
            build_time,
            trace_time,
            threads: rayon::current_num_threads(),
            objects: world.objects.len(),
            primitives: world.leaves.len(),
            triangles: world.triangles,
        };
        Ok(Rendered { image, stats, plan })
    })
}

/// Traces every pixel of an already built world (on the current rayon
/// pool). Public for benchmarks that time tracing apart from building.
pub fn trace_image(
    world: &world::World,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> (Image, Counters, Duration) {
    let start = Instant::now();
    let (w, h) = (settings.width, settings.height);
    let mut image = Image::new(w, h);
    let tracer = integrator::Tracer {
        world,
        max_depth: settings.max_depth,
        soft_shadows: settings.soft_shadows.map(|s| (sampling::Pattern::new(s.samples), s.jitter)),
        streams: sampling::SeedStreams::new(settings.seed ^ 0x005e_ed0f_9a7e),
        blur_reflection: settings.blurred_reflection,
        blur_refraction: settings.blurred_refraction,
        gloss: sampling::Pattern::new(settings.gloss_samples),
        no_skip: settings.no_skip,
    };
    let camera = world.camera;
    let aa = settings.aa;
    let n = aa.samples.max(1);
    let lens_streams = sampling::SeedStreams::new(settings.seed ^ 0x1e25);
    let aa_streams = sampling::SeedStreams::new(settings.seed);
    // Depth of field: lens basis, diameter, and the focus plane as the
    // parameter along the pinhole ray from the eye through the window
    // (window at t = 1; the focus plane is `focus_distance` beyond it, on
    // the side away from the eye).
    let vp = &world.viewport;
    let dof = settings.depth_of_field.filter(|d| d.lens_diameter > 0.0 || settings.no_skip).map(|d| {
        let ez = vp.eye_vcs.z;
        (d, 1.0 + d.focus_distance / ez.abs(), sampling::Pattern::new(d.samples))
    });
    let basis = vp.basis();
    // One pixel sample (window point s, t): a pinhole ray, or the mean over
    // the lens.
    // `beam`: the pixel's, when its pinhole rays take their first hits from
    // a beam query.
    let sample_window = |s: f64,
                         t: f64,
                         beam: Option<&Beam>,
                         pixel: u64,
                         sample: u64,
                         scratch: &mut world::Scratch,
                         counters: &mut Counters| {
        let pinhole = camera.ray(s, t);
        let Some((d, t_focus, lens)) = dof else {
            return tracer.primary(&pinhole, beam, pixel, sample, scratch, counters);
        };
        let Some(b) = basis else { return tracer.primary(&pinhole, beam, pixel, sample, scratch, counters) };
        let focus = camera.eye + t_focus * (camera.window_point(s, t) - camera.eye);
        let shift = sampling::shift(d.jitter, &mut lens_streams.pixel(pixel).sample(sample));
        let mut sum = glam::DVec3::ZERO;
        for (k, (u1, u2)) in lens.points(shift).enumerate() {
            let (x, y) = sampling::concentric_disk(u1, u2);
            let origin = camera.eye + 0.5 * d.lens_diameter * (x * b.u + y * b.v);
            let ray = ray::Ray::new(origin, (focus - origin).normalize());
            let index = sample * lens.count() as u64 + k as u64;
            sum += tracer.primary(&ray, None, pixel, index, scratch, counters);
        }
        sum / lens.count() as f64
    };
    let pixel_index = |i: u32, j: u32| j as u64 * w as u64 + i as u64;
    // The sample at the centre of pixel (i, j), with sample index `index`.
    let centre_sample =
        |i: u32, j: u32, index: u64, scratch: &mut world::Scratch, counters: &mut Counters| {
            let (s, t) = ((i as f64 + 0.5) / w as f64, (j as f64 + 0.5) / h as f64);
            sample_window(s, t, None, pixel_index(i, j), index, scratch, counters)
        };
    // A pixel's pattern: the n² points of `sampling::Pattern`, with jitter
    // shifted by one random offset per pixel.
    let pattern = sampling::Pattern::new(n * n);
    let pixel_shift =
        |i: u32, j: u32| sampling::shift(aa.jitter, &mut aa_streams.pixel(pixel_index(i, j)).sample(0));
    // Sample `k` of pixel (i, j), at `(da, db)` in the pixel.
    let pattern_sample = |i: u32,
                          j: u32,
                          (da, db): (f64, f64),
                          k: u32,
                          beam: Option<&Beam>,
                          scratch: &mut world::Scratch,
                          counters: &mut Counters| {
        let (s, t) = ((i as f64 + da) / w as f64, (j as f64 + db) / h as f64);
        sample_window(s, t, beam, pixel_index(i, j), k as u64, scratch, counters)
    };
    // The beam of pixel (i, j) with its query begun, for pinhole rays where
    // the scene structure has beam queries (see `accel::beam`): the rays of
    // the pattern, at `(i + da) / w` with `da` in [0, 1), lie inside it.
    let pixel_beam = |i: u32, j: u32, scratch: &mut world::Scratch| {
        if dof.is_some() {
            return None;
        }
        let (s0, s1) = (i as f64 / w as f64, (i + 1) as f64 / w as f64);
        let (t0, t1) = (j as f64 / h as f64, (j + 1) as f64 / h as f64);
        let corners = [(s0, t0), (s1, t0), (s1, t1), (s0, t1)].map(|(s, t)| camera.window_point(s, t));
        world.begin_beam(camera.eye, corners, scratch)
    };
    let finish = |c: glam::DVec3, counters: &mut Counters| {
        let v = [c.x as f32, c.y as f32, c.z as f32];
        if v.iter().all(|x| x.is_finite()) {
            v
        } else {
            counters.nonfinite_pixels += 1;
            [0.0; 3]
        }
    };
    if n == 1 {
        let counters = parallel::map_rows(w, &mut image.pixels, progress, |i, j, scratch, counters| {
            finish(centre_sample(i, j, 0, scratch, counters), counters)
        });
        return (image, counters, start.elapsed());
    }
    // The probes, a pixel's first two samples, are two points of its
    // pattern, so a refined pixel reuses them: the two nearest the diagonal's
    // quarter and three-quarter points (with jitter, shifted with the rest,
    // so each is uniform in the pixel). Two samples half a pixel apart
    // disagree on a texture or a scatter of objects finer than the pixel,
    // which one probe and its neighbours (all seeing the same phase of the
    // pattern) do not show; and their mean is a better estimate of a flat
    // pixel than one sample.
    let probed = sampling::probe_points(pattern);
    let probe = |i: u32, j: u32, scratch: &mut world::Scratch, counters: &mut Counters| {
        let shift = pixel_shift(i, j);
        probed.map(|k| pattern_sample(i, j, pattern.point(k, shift), k, None, scratch, counters))
    };
    // The mean of all n² samples, given the probes (the first two terms of
    // the sum, so full and adaptive mode add in the same order).
    let all_samples =
        |i: u32, j: u32, probes: [glam::DVec3; 2], scratch: &mut world::Scratch, counters: &mut Counters| {
            counters.refined_pixels += 1;
            let shift = pixel_shift(i, j);
            let beam = pixel_beam(i, j, scratch);
            let mut sum = probes[0] + probes[1];
            for (k, point) in pattern.points(shift).enumerate() {
                if !probed.contains(&(k as u32)) {
                    sum += pattern_sample(i, j, point, k as u32, beam.as_ref(), scratch, counters);
                }
            }
            sum / pattern.count() as f64
        };
    let counters = if aa.mode == AaMode::Full {
        parallel::map_rows(w, &mut image.pixels, progress, |i, j, scratch, counters| {
            let probes = probe(i, j, scratch, counters);
            finish(all_samples(i, j, probes, scratch, counters), counters)
        })
    } else {
        // Adaptive: the probes of every pixel first; then the other samples only
        // where they show an edge or a feature (`Probes::needs_refining`).
        let mut probes = vec![[glam::DVec3::ZERO; 2]; image.pixels.len()];
        let first = parallel::map_rows(w, &mut probes, &|_| {}, |i, j, scratch, counters| {
            probe(i, j, scratch, counters)
        });
        let probes = Probes::new(&probes, w, h);
        let second = parallel::map_rows(w, &mut image.pixels, progress, |i, j, scratch, counters| {
            if !probes.needs_refining(i, j, aa.threshold) {
                return finish(probes.mean(i, j), counters);
            }
            finish(all_samples(i, j, probes.at(i, j), scratch, counters), counters)
        });
        first + second
    };
    (image, counters, start.elapsed())
}

/// The probes of every pixel, the first pass of adaptive anti-aliasing,
/// with each pixel's range: the channel-wise least and greatest of its two
/// probes, and whether either has a NaN channel.
struct Probes<'a> {
    values: &'a [[glam::DVec3; 2]],
    own: Vec<ProbeRange>,
    /// `own` joined over each pixel and its left and right neighbours.
    rows: Vec<ProbeRange>,
    width: u32,
    height: u32,
}

#[derive(Clone, Copy)]
struct ProbeRange {
    lo: glam::DVec3,
    hi: glam::DVec3,
    nan: bool,
}

impl ProbeRange {
    fn join(self, other: ProbeRange) -> ProbeRange {
        ProbeRange { lo: self.lo.min(other.lo), hi: self.hi.max(other.hi), nan: self.nan | other.nan }
    }
}

impl<'a> Probes<'a> {
    fn new(values: &'a [[glam::DVec3; 2]], width: u32, height: u32) -> Probes<'a> {
        let own: Vec<ProbeRange> = values
            .iter()
            .map(|[a, b]| ProbeRange { lo: a.min(*b), hi: a.max(*b), nan: a.is_nan() || b.is_nan() })
            .collect();
        // Each pixel's range joined with its left and right neighbours'
        // (the rows of the 3 x 3 neighbourhood, which `needs_refining` joins).
        let w = width as usize;
        let rows = (0..own.len())
            .map(|k| {
                let (x, row) = (k % w, k - k % w);
                let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
                (x0..=x1).map(|x| own[row + x]).fold(own[k], ProbeRange::join)
            })
            .collect();
        Probes { values, own, rows, width, height }
    }

    fn at(&self, i: u32, j: u32) -> [glam::DVec3; 2] {
        self.values[j as usize * self.width as usize + i as usize]
    }

    fn mean(&self, i: u32, j: u32) -> glam::DVec3 {
        let [a, b] = self.at(i, j);
        0.5 * (a + b)
    }

    /// Whether pixel (i, j) needs all its samples: some channel of one of
    /// its probes differs by more than `threshold` from its other probe or
    /// from a probe of one of its eight neighbours. Comparing with the
    /// neighbours (not only samples inside the pixel) is what finds an edge
    /// that crosses the pixel between its samples; both pixels beside an
    /// edge are refined, as the edge may lie in either. Comparing samples,
    /// not pixel means, keeps a pattern finer than the pixel refined where
    /// a pixel's probes happen to agree: some of the 18 samples around it
    /// do not (Whitted's far checkerboard at 8 x 8 and threshold 0.1: RMSE
    /// 0.0106 with means, 0.0079 with samples, for 3% more rays). A NaN
    /// probe always counts as different.
    ///
    /// The largest difference in a channel between one of the pixel's
    /// probes and any of the 18 is the neighbourhood's greatest minus the
    /// pixel's least, or the pixel's greatest minus the neighbourhood's
    /// least: the same subtraction of the same two numbers as the pairwise
    /// test would find (so the same decision, bit for bit, NaN from
    /// infinities included), for a tenth of the work (it was 6% of a 2 x 2
    /// render of the 10,000 spheres).
    fn needs_refining(&self, i: u32, j: u32, threshold: f64) -> bool {
        let at = |y: u32| y as usize * self.width as usize + i as usize;
        let own = self.own[at(j)];
        let (j0, j1) = (j.saturating_sub(1), (j + 1).min(self.height - 1));
        let around = (j0..=j1).map(|y| self.rows[at(y)]).fold(own, ProbeRange::join);
        let (up, down) = (around.hi - own.lo, own.hi - around.lo);
        around.nan
            || (0..3).any(|c| up[c] > threshold || down[c] > threshold || up[c].is_nan() || down[c].is_nan())
    }
}

#[cfg(test)]
mod probe_tests {
    use super::*;
    use glam::DVec3;

    /// The rule as first written: every own probe against every probe of
    /// the 3 x 3 neighbourhood.
    fn pairwise(p: &Probes, i: u32, j: u32, threshold: f64) -> bool {
        let own = p.at(i, j);
        let differs = |q: DVec3| {
            own.iter().any(|&o| {
                let d = (q - o).abs();
                d.is_nan() || d.max_element() > threshold
            })
        };
        let (i0, i1) = (i.saturating_sub(1), (i + 1).min(p.width - 1));
        let (j0, j1) = (j.saturating_sub(1), (j + 1).min(p.height - 1));
        (j0..=j1).any(|y| (i0..=i1).any(|x| p.at(x, y).into_iter().any(differs)))
    }

    #[test]
    fn ranges_decide_as_the_pairwise_comparison() {
        let mut rng = sampling::Rng::new(11, 0, 0);
        // Few distinct values, so that ties, equal infinities and NaN meet.
        let values = [0.0, 0.01, 0.02, 0.5, 1.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -0.0];
        let mut pick = |rare: bool| {
            let k = rng.next_u64() as usize % if rare { values.len() } else { 5 };
            values[k]
        };
        for round in 0..200 {
            let (w, h) = (1 + round % 5, 1 + round % 3);
            let rare = round % 4 == 0;
            let probes: Vec<[DVec3; 2]> =
                (0..w * h).map(|_| [0, 1].map(|_| DVec3::new(pick(rare), pick(rare), pick(rare)))).collect();
            let p = Probes::new(&probes, w, h);
            // (Settings refuse a threshold that is NaN, infinite or
            // negative, where the two would differ.)
            for threshold in [0.0, 0.01, 0.3, 1e300] {
                for j in 0..h {
                    for i in 0..w {
                        assert_eq!(
                            p.needs_refining(i, j, threshold),
                            pairwise(&p, i, j, threshold),
                            "{probes:?} {i} {j} {threshold}"
                        );
                    }
                }
            }
        }
    }
}
