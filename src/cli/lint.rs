//! `scenetool lint FILE...`: every diagnostic of every file, as miette
//! reports or as JSON, one object per file.

use super::{Failure, LintArgs, Outcome, OutputFormat, read_source, use_color};
use scenetool::diag::{render_report, to_json};
use scenetool::lint::check_source_in;
use std::io::IsTerminal;

pub fn run(args: LintArgs) -> Result<Outcome, Failure> {
    let mut failed = false;
    let mut unreadable = 0usize;
    let color = use_color(std::io::stdout().is_terminal());
    for path in &args.files {
        // A file that cannot be read is reported and the others still run.
        let source = match read_source(path) {
            Ok(source) => source,
            Err(report) => {
                eprintln!("{report:?}");
                unreadable += 1;
                continue;
            }
        };
        let base_dir = (path.as_os_str() != "-").then(|| path.parent().unwrap_or(std::path::Path::new(".")));
        let parsed = check_source_in(&source.text, base_dir);
        let diagnostics = &parsed.diagnostics;
        match args.format {
            OutputFormat::Json => {
                let list: Vec<_> = diagnostics.iter().map(|d| to_json(d, &source.text)).collect();
                println!("{}", serde_json::json!({ "file": source.name, "diagnostics": list }));
            }
            OutputFormat::Human => {
                print!("{}", render_report(diagnostics, &source.name, &source.text, color, 100));
                println!(
                    "{}: {} error(s), {} warning(s)",
                    source.name,
                    diagnostics.error_count(),
                    diagnostics.warning_count()
                );
            }
        }
        failed |= diagnostics.has_errors() || (args.deny_warnings && diagnostics.warning_count() > 0);
    }
    if unreadable > 0 {
        return Err(miette::miette!(
            code = "io::read",
            "{unreadable} of {} file(s) could not be read",
            args.files.len()
        ));
    }
    Ok(if failed { Outcome::Findings } else { Outcome::Clean })
}
