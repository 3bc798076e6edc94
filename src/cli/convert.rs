//! `scenetool convert`.

use super::{Failure, Outcome};

pub fn run(_args: super::ConvertArgs) -> Result<Outcome, Failure> {
    Err(miette::miette!("`convert` is not implemented yet"))
}
