//! `scenetool convert MESH`: import OBJ or glTF as a scene.

use super::{ConvertArgs, Failure, Outcome};

pub fn run(_args: ConvertArgs) -> Result<Outcome, Failure> {
    Err(miette::miette!("mesh import is not implemented yet"))
}
