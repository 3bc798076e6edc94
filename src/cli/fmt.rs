//! `scenetool fmt`.

use super::{Failure, Outcome};

pub fn run(_args: super::FmtArgs) -> Result<Outcome, Failure> {
    Err(miette::miette!("`fmt` is not implemented yet"))
}
