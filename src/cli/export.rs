//! `scenetool convert SCENE -o OUT.pov|.gltf|.glb`: export a scene.

use super::{ConvertArgs, Failure, Outcome};

pub fn run(_args: ConvertArgs) -> Result<Outcome, Failure> {
    Err(miette::miette!("scene export is not implemented yet"))
}
