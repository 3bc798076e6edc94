//! Back ends: the canonical scene text, POV-Ray SDL and glTF, each from a
//! [`crate::Scene`].

pub mod scene;
