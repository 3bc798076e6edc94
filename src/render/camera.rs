//! The camera of the viewport record (Foley et al.'s viewing system).
//!
//! VCS basis: `n = VPN/|VPN|`, `u = normalize(UP x n)`, `v = n x u`
//! (right-handed). The window lies in the plane `n = 0` through the VCS
//! origin and spans `[-W/2, W/2]` along `u` and `[-H/2, H/2]` along `v`. The
//! eye is at `origin + ex u + ey v + ez n`; primary rays start at the eye and
//! pass through the window, so an eye off the window's axis gives an oblique
//! frustum with no extra work.
//!
//! Pixel `(i, j)` (column, row; row 0 at the top) samples the window at
//! `((i + 0.5) / width, (j + 0.5) / height)` measured from the top-left
//! corner: right along `u`, down along `-v`.

use super::ray::Ray;
use crate::scene::Viewport;
use glam::DVec3;

/// Primary-ray generator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: DVec3,
    /// The window's top-left corner in world space.
    pub corner: DVec3,
    /// The window's full width along `u` (`W u`).
    pub across: DVec3,
    /// The window's full height, downwards (`-H v`).
    pub down: DVec3,
    /// Unit view-plane normal (for depth of field later).
    pub n: DVec3,
}

impl Camera {
    /// Fails with a sentence for a viewport no camera can come from.
    pub fn new(vp: &Viewport) -> Result<Camera, String> {
        if !(vp.width > 0.0 && vp.height > 0.0) {
            return Err(format!("the window size {} x {} is not positive", vp.height, vp.width));
        }
        let b = vp.basis().ok_or("the view-plane normal is zero or parallel to UP")?;
        if vp.eye_vcs.z == 0.0 {
            return Err("the eye lies on the view plane (its n coordinate is 0)".into());
        }
        let eye = vp.origin + vp.eye_vcs.x * b.u + vp.eye_vcs.y * b.v + vp.eye_vcs.z * b.n;
        let corner = vp.origin - 0.5 * vp.width * b.u + 0.5 * vp.height * b.v;
        let camera = Camera { eye, corner, across: vp.width * b.u, down: -vp.height * b.v, n: b.n };
        let finite = [camera.eye, camera.corner, camera.across, camera.down].iter().all(|v| v.is_finite());
        if !finite {
            return Err("the viewport has non-finite values".into());
        }
        Ok(camera)
    }

    /// The window point at `(s, t)`, both in `[0, 1]` from the top-left.
    #[inline]
    pub fn window_point(&self, s: f64, t: f64) -> DVec3 {
        self.corner + s * self.across + t * self.down
    }

    /// The ray from the eye through window point `(s, t)`, direction unit.
    #[inline]
    pub fn ray(&self, s: f64, t: f64) -> Ray {
        Ray::new(self.eye, (self.window_point(s, t) - self.eye).normalize())
    }

    /// The ray through the centre of pixel `(i, j)` of a `width x height`
    /// image.
    #[inline]
    pub fn pixel_ray(&self, i: u32, j: u32, width: u32, height: u32) -> Ray {
        self.ray((i as f64 + 0.5) / width as f64, (j as f64 + 0.5) / height as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn viewport(eye: DVec3) -> Viewport {
        Viewport { height: 2.0, width: 4.0, up: DVec3::Y, vpn: DVec3::Z, eye_vcs: eye, origin: DVec3::ZERO }
    }

    #[test]
    fn centred_eye_looks_down_minus_n() {
        let c = Camera::new(&viewport(DVec3::new(0.0, 0.0, 5.0))).unwrap();
        assert_eq!(c.eye, DVec3::new(0.0, 0.0, 5.0));
        let r = c.ray(0.5, 0.5);
        assert!((r.d - (-DVec3::Z)).length() < 1e-15);
        // u = UP x n = Y x Z = X: the top-left corner is at (-2, 1, 0).
        assert_eq!(c.window_point(0.0, 0.0), DVec3::new(-2.0, 1.0, 0.0));
        assert_eq!(c.window_point(1.0, 1.0), DVec3::new(2.0, -1.0, 0.0));
    }

    #[test]
    fn off_centre_eye_gives_an_oblique_frustum() {
        let c = Camera::new(&viewport(DVec3::new(1.0, 0.5, 5.0))).unwrap();
        // The window does not move; the eye does.
        assert_eq!(c.window_point(0.5, 0.5), DVec3::ZERO);
        assert_eq!(c.eye, DVec3::new(1.0, 0.5, 5.0));
        let r = c.ray(0.5, 0.5);
        assert!(r.d.x < 0.0 && r.d.y < 0.0);
    }

    #[test]
    fn degenerate_viewports_are_refused() {
        assert!(Camera::new(&viewport(DVec3::new(0.0, 0.0, 0.0))).is_err());
        let mut vp = viewport(DVec3::Z);
        vp.up = DVec3::Z;
        assert!(Camera::new(&vp).is_err());
    }
}
