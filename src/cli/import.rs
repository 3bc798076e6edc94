//! `scenetool convert MESH`: import OBJ or glTF as a scene.
//!
//! Output rules: without `-o`, the scene goes next to the input with the
//! `.scene` extension; the input is never overwritten, an existing file only
//! with `--force`; the file is written atomically. With `--into`, the
//! objects are appended to that scene (its header is kept) and the result
//! goes to the output path, so the scene named by `--into` is only replaced
//! when it is also `-o` (with `--force`).

use super::{ConvertArgs, Failure, MeshAs, Outcome, UpAxisArg};
use miette::miette;
use scenetool::import::{self, ImportOptions, MeshMode, UpAxis};
use std::path::{Path, PathBuf};

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => std::path::absolute(a).ok() == std::path::absolute(b).ok(),
    }
}

pub fn run(args: ConvertArgs) -> Result<Outcome, Failure> {
    let input = &args.input;
    let output: PathBuf = args.output.clone().unwrap_or_else(|| input.with_extension("scene"));
    if same_file(input, &output) {
        return Err(miette!(
            help = "choose another output with -o",
            "refusing to write the scene over the input {}",
            input.display()
        ));
    }
    if output.exists() && !args.force {
        return Err(miette!(help = "pass --force to overwrite it", "{} already exists", output.display()));
    }
    let scene_dir = match output.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let options = ImportOptions {
        mode: match args.mesh_as {
            MeshAs::Polyhedron => MeshMode::Polyhedron,
            MeshAs::Triangles => MeshMode::Triangles,
        },
        bake_transforms: args.bake_transforms,
        allow_outside_paths: args.allow_outside_paths,
        up_axis: match args.up_axis {
            UpAxisArg::Y => UpAxis::Y,
            UpAxisArg::Z => UpAxis::Z,
        },
        flip_winding: args.flip_winding,
        scene_dir: Some(scene_dir),
    };
    let imported = import::import_path(input, &options).map_err(|e| match e.help() {
        Some(help) => miette!(help = help, "{e}"),
        None => miette!("{e}"),
    })?;
    let scene = match &args.into {
        Some(into) => {
            let text =
                std::fs::read_to_string(into).map_err(|e| miette!("{}: cannot read: {e}", into.display()))?;
            let parsed = scenetool::syntax::parse_str(&text);
            match parsed.scene {
                Some(existing) if !parsed.diagnostics.has_errors() => {
                    import::append_into(existing, imported.scene)
                }
                _ => {
                    let name = into.display().to_string();
                    let report =
                        scenetool::diag::render_report(&parsed.diagnostics, &name, &text, false, 100);
                    return Err(miette!(
                        help = "fix the scene first (scenetool lint shows every problem)",
                        "{name} has errors, so the mesh cannot be added to it\n{report}"
                    ));
                }
            }
        }
        None => imported.scene,
    };
    let text = scenetool::export::scene::write_string(&scene);
    scenetool::util::write_atomic(&output, text.as_bytes())
        .map_err(|e| miette!("{}: cannot write: {e}", output.display()))?;
    for w in imported.warnings.iter() {
        eprintln!("warning[{}]: {}", w.code, w.message);
    }
    eprintln!("{} -> {}: {}", input.display(), output.display(), imported.summary);
    Ok(Outcome::Clean)
}
