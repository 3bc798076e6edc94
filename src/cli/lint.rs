//! `scenetool lint`.

use super::{Failure, Outcome};

pub fn run(_args: super::LintArgs) -> Result<Outcome, Failure> {
    Err(miette::miette!("`lint` is not implemented yet"))
}
