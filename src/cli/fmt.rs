//! `scenetool fmt FILE`: the canonical form of a scene, printed, checked, or
//! written back.

use super::{Failure, FmtArgs, Outcome, read_source, use_color};
use scenetool::diag::render_report;
use scenetool::export::scene::write_string;
use scenetool::syntax::parse_str;
use std::io::IsTerminal;

pub fn run(args: FmtArgs) -> Result<Outcome, Failure> {
    let source = read_source(&args.file)?;
    let parsed = parse_str(&source.text);
    let Some(scene) = parsed.valid_scene() else {
        // A scene with errors has no canonical form; say why, as lint would.
        let color = use_color(std::io::stderr().is_terminal());
        eprint!("{}", render_report(&parsed.diagnostics, &source.name, &source.text, color, 100));
        eprintln!(
            "{}: not formatted, the scene has {} error(s)",
            source.name,
            parsed.diagnostics.error_count()
        );
        return Ok(Outcome::Findings);
    };
    let formatted = write_string(scene);
    let stdin = args.file.as_os_str() == "-";
    if args.check {
        if formatted == source.text {
            return Ok(Outcome::Clean);
        }
        eprintln!("{}: not in canonical form (run `scenetool fmt --in-place`)", source.name);
        return Ok(Outcome::Findings);
    }
    let target = if args.in_place {
        if stdin {
            return Err(miette::miette!(code = "usage", "--in-place needs a file, not standard input"));
        }
        Some(args.file.clone())
    } else {
        if let Some(output) = &args.output {
            if !stdin && same_file(output, &args.file) {
                return Err(miette::miette!(
                    code = "usage",
                    help = "use --in-place to rewrite the input",
                    "{} is the input file; refusing to write over it",
                    output.display()
                ));
            }
        }
        args.output.clone()
    };
    match target {
        Some(path) => scenetool::util::write_atomic(&path, formatted.as_bytes())
            .map_err(|e| miette::miette!(code = "io::write", "cannot write {}: {e}", path.display()))?,
        None => print!("{formatted}"),
    }
    Ok(Outcome::Clean)
}

fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}
