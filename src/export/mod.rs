//! Back ends: the canonical scene text, POV-Ray SDL and glTF, each from a
//! [`crate::Scene`].

pub mod gltf;
pub mod pov;
pub mod scene;
pub mod tessellate;
pub mod warning;
