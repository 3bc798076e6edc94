//! `scenetool convert SCENE -o OUT.pov|.gltf|.glb`: export a scene.

use super::{ConvertArgs, ExportFormat, Failure, Outcome};
use miette::{IntoDiagnostic, WrapErr, miette};
use scenetool::export::warning::Warning;
use scenetool::export::{gltf, pov};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

pub fn run(args: ConvertArgs) -> Result<Outcome, Failure> {
    let format = match (args.to, &args.output) {
        (Some(format), _) => format,
        (None, Some(output)) => format_of(output)?,
        (None, None) => {
            return Err(miette!(
                help = "e.g. `scenetool convert scene.scene -o scene.pov` (or .gltf, .glb)",
                "exporting a scene needs an output file (-o) or --to"
            ));
        }
    };
    let output = match &args.output {
        Some(path) => path.clone(),
        None => args.input.with_extension(match format {
            ExportFormat::Pov => "pov",
            ExportFormat::Gltf => "gltf",
            ExportFormat::Glb => "glb",
        }),
    };
    if same_file(&args.input, &output) {
        return Err(miette!("refusing to write the export over its input {}", args.input.display()));
    }
    if output.exists() && !args.force {
        return Err(miette!(help = "pass --force to overwrite it", "{} already exists", output.display()));
    }

    let source = std::fs::read_to_string(&args.input)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {}", args.input.display()))?;
    let parsed = scenetool::syntax::parse_str(&source);
    let name = args.input.display().to_string();
    let color = std::io::stderr().is_terminal();
    // The parser's warnings (not lint's) are shown either way: they are
    // about the scene the export is made from.
    if !parsed.diagnostics.is_empty() {
        eprint!("{}", scenetool::diag::render_report(&parsed.diagnostics, &name, &source, color, 100));
    }
    let scene = match parsed.scene {
        Some(scene) if !parsed.diagnostics.has_errors() => scene,
        _ => {
            eprintln!("error: {name} has errors; nothing was exported");
            return Ok(Outcome::Findings);
        }
    };

    let warnings: Vec<Warning> = match format {
        ExportFormat::Pov => {
            let options = pov::PovOptions::default();
            let (text, warnings) = pov::write_string(&scene, &options).into_diagnostic()?;
            write(&output, text.as_bytes())?;
            warnings
        }
        ExportFormat::Gltf | ExportFormat::Glb => {
            let options =
                gltf::GltfOptions { tessellation: args.tessellation, ..gltf::GltfOptions::default() };
            let export = gltf::export(&scene, &options).into_diagnostic()?;
            if format == ExportFormat::Glb {
                write(&output, &export.to_glb().into_diagnostic()?)?;
            } else {
                let bin_name = output
                    .file_stem()
                    .map(|s| format!("{}.bin", s.to_string_lossy()))
                    .unwrap_or_else(|| "scene.bin".to_string());
                let bin_path = output.with_file_name(&bin_name);
                if same_file(&args.input, &bin_path) {
                    return Err(miette!(
                        "refusing to write the buffer over the input {}",
                        args.input.display()
                    ));
                }
                if bin_path.exists() && !args.force {
                    return Err(miette!(
                        help = "pass --force to overwrite it",
                        "{} already exists",
                        bin_path.display()
                    ));
                }
                let json = export.to_gltf_json(&bin_name).into_diagnostic()?;
                write(&bin_path, &export.buffer)?;
                write(&output, json.as_bytes())?;
            }
            export.warnings
        }
    };
    for warning in &warnings {
        eprintln!("warning: {warning}");
    }
    Ok(Outcome::Clean)
}

fn format_of(output: &Path) -> Result<ExportFormat, Failure> {
    let extension = output.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    match extension.as_deref() {
        Some("pov") | Some("inc") => Ok(ExportFormat::Pov),
        Some("gltf") => Ok(ExportFormat::Gltf),
        Some("glb") => Ok(ExportFormat::Glb),
        _ => Err(miette!(
            help = "use .pov, .gltf or .glb, or choose with --to pov|gltf|glb",
            "cannot tell the export format from {}",
            output.display()
        )),
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    let canonical = |p: &Path| -> Option<PathBuf> {
        if let Ok(c) = p.canonicalize() {
            return Some(c);
        }
        // A file that does not exist yet: its folder must exist.
        let parent = p.parent().filter(|x| !x.as_os_str().is_empty()).unwrap_or(Path::new("."));
        Some(parent.canonicalize().ok()?.join(p.file_name()?))
    };
    match (canonical(a), canonical(b)) {
        (Some(a), Some(b)) => a == b,
        _ => false,
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    scenetool::util::write_atomic(path, bytes)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot write {}", path.display()))
}
