//! Command-line definitions (clap derive) and dispatch; one file per
//! subcommand. Nothing here computes anything the library could.

mod convert;
mod crosscheck;
mod export;
mod fmt;
mod import;
mod lint;
mod render;

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "scenetool",
    version,
    about = "Lint, format, convert and render scenes of a classic positional ray-tracer format",
    after_help = "Examples:\n  scenetool render                      render the built-in showcase scene\n  scenetool lint scene.scene            report every problem with line and column\n  scenetool fmt --in-place scene.scene  rewrite canonically, with field comments\n  scenetool convert bunny.obj           import a mesh as a ready-to-render scene\n  scenetool convert scene.scene -o scene.pov   export to POV-Ray SDL\n\nExit status: 0 ok, 1 findings or failed check, 2 usage, I/O or unsupported input."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Validate scene files and report every problem.
    #[command(
        after_help = "Examples:\n  scenetool lint a.scene b.scene\n  scenetool lint --format json - < a.scene"
    )]
    Lint(LintArgs),
    /// Rewrite a scene canonically, with comments naming every field.
    #[command(
        after_help = "Examples:\n  scenetool fmt a.scene            print the canonical form\n  scenetool fmt --check a.scene    exit 1 if not formatted\n  scenetool fmt --in-place a.scene"
    )]
    Fmt(FmtArgs),
    /// Render a scene with the built-in ray tracer.
    #[command(
        after_help = "Examples:\n  scenetool render                       the built-in showcase\n  scenetool render a.scene -o a.png --width 800\n  scenetool render a.scene -o a.exr      linear float output"
    )]
    Render(RenderArgs),
    /// Import OBJ/glTF meshes, or export a scene to POV-Ray or glTF.
    #[command(
        after_help = "Examples:\n  scenetool convert bunny.obj -o bunny.scene\n  scenetool convert Duck.glb --as triangles\n  scenetool convert a.scene -o a.pov\n  scenetool convert a.scene -o a.glb"
    )]
    Convert(ConvertArgs),
    /// Render a scene with the built-in tracer and with POV-Ray, and compare.
    #[command(after_help = "Examples:\n  scenetool crosscheck a.scene --width 160 --out check/")]
    Crosscheck(CrosscheckArgs),
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum OutputFormat {
    Human,
    Json,
}

#[derive(Args, Debug)]
pub struct LintArgs {
    /// Scene files; `-` reads standard input.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Output style.
    #[arg(long, value_enum, default_value_t = OutputFormat::Human)]
    pub format: OutputFormat,
    /// Exit 1 on warnings too.
    #[arg(long)]
    pub deny_warnings: bool,
}

#[derive(Args, Debug)]
pub struct FmtArgs {
    /// The scene file; `-` reads standard input.
    pub file: PathBuf,
    /// Exit 1 if the file is not already formatted; write nothing.
    #[arg(long, conflicts_with_all = ["output", "in_place"])]
    pub check: bool,
    /// Write the result here instead of standard output.
    #[arg(short, long, conflicts_with = "in_place")]
    pub output: Option<PathBuf>,
    /// Rewrite the file itself.
    #[arg(long)]
    pub in_place: bool,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The scene file; without one, the built-in showcase scene.
    pub scene: Option<PathBuf>,
    /// Output image: .png (8-bit), .exr or .pfm (linear float).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Image width in pixels (default 640).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels (default: width * H / W).
    #[arg(long)]
    pub height: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Bound on secondary-ray recursion whatever the threshold says.
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
    /// Print ray counts, phase times and the NaN/Inf sample count.
    #[arg(long)]
    pub stats: bool,
    /// Accept texture paths that leave the scene's folder (`..`, absolute).
    #[arg(long)]
    pub allow_outside_paths: bool,
    /// Print the render plan: which effects ran, which were skipped and why.
    #[arg(long)]
    pub plan: bool,
    /// Anti-aliasing: n for n x n samples per pixel (1 = off); overrides the
    /// scene's AA flag and `aa_samples=`.
    #[arg(long, value_name = "N")]
    pub aa_samples: Option<u32>,
    /// Adaptive anti-aliasing refines a pixel when one of its two first
    /// samples differs by more than this (linear units) in some channel from
    /// the other or from one of its eight neighbours'.
    #[arg(long, value_name = "T", default_value_t = 0.02)]
    pub aa_threshold: f64,
    /// `adaptive`: two samples per pixel, the rest where they differ from
    /// each other or from a neighbour's;
    /// `full`: all n x n everywhere.
    #[arg(long, value_enum, default_value_t = AaModeArg::Adaptive)]
    pub aa_mode: AaModeArg,
    /// Shadow rays per light for soft shadows (when the scene turns them on).
    #[arg(long, value_name = "N")]
    pub shadow_samples: Option<u32>,
    /// Lens samples per pixel sample for depth of field (when on).
    #[arg(long, value_name = "N")]
    pub lens_samples: Option<u32>,
    /// Glossy samples at the first blurred reflection or refraction of a path.
    #[arg(long, value_name = "N")]
    pub gloss_samples: Option<u32>,
    /// Scene-level accelerator: `scene` (octree when the scene's flag is 1,
    /// else BVH), `octree`, `bvh`, or `none` (test every object).
    #[arg(long, value_enum, default_value_t = AccelArg::Scene)]
    pub accel: AccelArg,
    /// Seed of every random sample (jitter); same seed, same image.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Turn off every skip of the render plan, to measure what each saves
    /// (hidden: for `scripts/skips.sh` and docs/performance.md).
    #[arg(long, hide = true)]
    pub no_skip: bool,
    /// Trace shadow rays through the scene structure only, without the
    /// lights' buffers (hidden: to measure them, docs/performance.md).
    #[arg(long, hide = true)]
    pub no_light_buffer: bool,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum AccelArg {
    Scene,
    Octree,
    Bvh,
    None,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum AaModeArg {
    Adaptive,
    Full,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum MeshAs {
    Polyhedron,
    Triangles,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    Pov,
    Gltf,
    Glb,
}

#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// A mesh (.obj, .gltf, .glb) to import, or a .scene to export.
    pub input: PathBuf,
    /// Output file; for a mesh, defaults to INPUT with the .scene extension.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Import meshes as one polyhedron per mesh, or one triangle per face.
    #[arg(long = "as", value_enum, default_value_t = MeshAs::Polyhedron)]
    pub mesh_as: MeshAs,
    /// Append the imported objects to this scene, keeping its header.
    #[arg(long)]
    pub into: Option<PathBuf>,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
    /// Export format (default: from the output extension).
    #[arg(long)]
    pub to: Option<ExportFormat>,
    /// Import: apply glTF node transforms to the vertices instead of writing
    /// each object's matrix (IsAffineTransformed).
    #[arg(long)]
    pub bake_transforms: bool,
    /// Import: accept buffer, image, MTL and texture paths that leave the
    /// model's folder (absolute or `../`).
    #[arg(long)]
    pub allow_outside_paths: bool,
    /// Import: the source's up axis; the scene is Y-up.
    #[arg(long, value_enum, default_value_t = UpAxisArg::Y)]
    pub up_axis: UpAxisArg,
    /// Import: reverse the winding of every face (for clockwise sources).
    #[arg(long)]
    pub flip_winding: bool,
    /// glTF export: segments around a sphere's equator (rings are half as
    /// many); quadrics are sampled on a grid of this many cells per axis.
    #[arg(long, default_value_t = 48, value_parser = clap::value_parser!(u32).range(3..=4096))]
    pub tessellation: u32,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum UpAxisArg {
    Y,
    Z,
}

#[derive(Args, Debug)]
pub struct CrosscheckArgs {
    /// The scene file.
    pub scene: PathBuf,
    /// Image width in pixels.
    #[arg(long)]
    pub width: Option<u32>,
    /// Folder for both renders, the difference and the side-by-side image
    /// (default: SCENE's stem + `.crosscheck` in the current folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Image height in pixels (default: width * H / W).
    #[arg(long)]
    pub height: Option<u32>,
    /// The POV-Ray executable (default: `povray` on PATH).
    #[arg(long)]
    pub povray: Option<PathBuf>,
    /// Exit 1 when the RMSE (0..1 units) is above this; 0.0178 is 35 dB.
    #[arg(long, default_value_t = 0.0178)]
    pub max_rmse: f64,
    /// Exit 1 when more than this percentage of pixels differ by more than
    /// 8/255 in some channel.
    #[arg(long, default_value_t = 1.0)]
    pub max_bad_pixels: f64,
    /// Keep the scene's anti-aliasing on both sides (default: off on both).
    #[arg(long)]
    pub antialias: bool,
    /// Worker threads for the built-in tracer (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// How a subcommand ended when it ran to completion.
pub enum Outcome {
    /// Exit 0.
    Clean,
    /// Exit 1: errors found, a check failed.
    Findings,
}

/// A subcommand that could not run (exit 2).
pub type Failure = miette::Report;

/// A scene text read from a file or standard input, with the name that
/// diagnostics show for it.
pub struct Source {
    pub name: String,
    pub text: String,
}

/// Reads a text file (`-` is standard input), refusing what is not UTF-8
/// text with a message naming the file and the line and column.
pub fn read_source(path: &std::path::Path) -> Result<Source, Failure> {
    use std::io::Read;
    let (name, bytes) = if path.as_os_str() == "-" {
        let mut bytes = Vec::new();
        std::io::stdin()
            .read_to_end(&mut bytes)
            .map_err(|e| miette::miette!(code = "io::read", "cannot read standard input: {e}"))?;
        ("<stdin>".to_string(), bytes)
    } else {
        let bytes = std::fs::read(path)
            .map_err(|e| miette::miette!(code = "io::read", "cannot read {}: {e}", path.display()))?;
        (path.display().to_string(), bytes)
    };
    let text = scenetool::util::decode_text(&bytes)
        .map_err(|e| miette::miette!(code = "io::encoding", "{name}: {e}"))?;
    Ok(Source { name, text })
}

/// Whether colour should be used on a stream.
pub fn use_color(stream_is_terminal: bool) -> bool {
    stream_is_terminal && std::env::var_os("NO_COLOR").is_none()
}

pub fn dispatch(cli: Cli) -> ExitCode {
    let result = match cli.command {
        Command::Lint(args) => lint::run(args),
        Command::Fmt(args) => fmt::run(args),
        Command::Render(args) => render::run(args),
        Command::Convert(args) => convert::run(args),
        Command::Crosscheck(args) => crosscheck::run(args),
    };
    match result {
        Ok(Outcome::Clean) => ExitCode::SUCCESS,
        Ok(Outcome::Findings) => ExitCode::from(1),
        Err(report) => {
            eprintln!("{report:?}");
            ExitCode::from(2)
        }
    }
}
