//! The `scenetool` binary. All logic is in the library; `cli` only turns
//! arguments into library calls and results into output and exit statuses
//! (0 ok, 1 findings or a failed check, 2 usage, I/O or unsupported input).

mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    cli::dispatch(cli::Cli::parse())
}
