//! Point lights. No fall-off with distance (as in the format and in
//! POV-Ray's default point lights).

use crate::scene;
use glam::DVec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub intensity: DVec3,
    pub position: DVec3,
    /// For soft shadows (issue 4); `None` = the default radius.
    pub radius: Option<f64>,
}

impl PointLight {
    pub fn from_scene(l: &scene::Light) -> PointLight {
        PointLight { intensity: l.intensity, position: l.position, radius: l.radius }
    }
}
