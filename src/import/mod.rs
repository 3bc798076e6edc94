//! Front ends for mesh formats: OBJ (tobj) and glTF (gltf) into a [`crate::Scene`].
