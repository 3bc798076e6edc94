//! `scenetool convert`: a mesh in (import) or a scene out (export), chosen by
//! the input's extension.

use super::{ConvertArgs, Failure, Outcome};

pub fn run(args: ConvertArgs) -> Result<Outcome, Failure> {
    let extension =
        args.input.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).unwrap_or_default();
    match extension.as_str() {
        "obj" | "gltf" | "glb" => super::import::run(args),
        _ => super::export::run(args),
    }
}
