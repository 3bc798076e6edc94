//! `scenetool crosscheck`: built-in tracer against POV-Ray.

use super::{CrosscheckArgs, Failure, Outcome};

pub fn run(_args: CrosscheckArgs) -> Result<Outcome, Failure> {
    Err(miette::miette!("`crosscheck` is not implemented yet"))
}
