//! `scenetool render`.

use super::{Failure, Outcome};

pub fn run(_args: super::RenderArgs) -> Result<Outcome, Failure> {
    Err(miette::miette!("`render` is not implemented yet"))
}
