//! Point lights. No fall-off with distance (as in the format and in
//! POV-Ray's default point lights).

use crate::scene;
use glam::DVec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub intensity: DVec3,
    pub position: DVec3,
    /// Radius of the light's sphere for soft shadows: `radius=`, or by
    /// default 2% of the light's distance to the VCS origin.
    pub radius: f64,
}

impl PointLight {
    /// The default radius as a fraction of the distance to the VCS origin.
    pub const DEFAULT_RADIUS_FRACTION: f64 = 0.02;

    pub fn from_scene(l: &scene::Light, vcs_origin: DVec3) -> PointLight {
        let radius = l.radius.unwrap_or(Self::DEFAULT_RADIUS_FRACTION * (l.position - vcs_origin).length());
        PointLight { intensity: l.intensity, position: l.position, radius }
    }
}
