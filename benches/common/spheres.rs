//! The 10,000-spheres scene shared by the render and error benchmarks.

use glam::DVec3;
use scenetool::scene::{Effects, Light, Material, Object, Scene, Shape, Viewport};

/// 100 x 100 spheres on a plane, one in five a mirror, two lights, with
/// the given effects line (the render benchmark leaves the octree off, the
/// error benchmark turns it on as a user of the format would).
pub fn spheres_scene(effects: Effects) -> Scene {
    let mut objects = vec![Object::new(
        Material { kd: 0.8, ks: 0.0, ..Material::default() },
        Shape::Plane { point: DVec3::ZERO, normal: DVec3::Y },
    )];
    for i in 0..100 {
        for j in 0..100 {
            let center = DVec3::new(i as f64 - 49.5, 0.4, -(j as f64));
            let reflective = (i * 7 + j * 3) % 5 == 0;
            let color = DVec3::new((i % 3) as f64 / 2.0, (j % 4) as f64 / 3.0, 0.6);
            objects.push(Object::new(
                Material { reflective, ks: if reflective { 0.6 } else { 0.2 }, color, ..Material::default() },
                Shape::Sphere { center, radius: 0.4 },
            ));
        }
    }
    let viewport = Viewport {
        height: 3.0,
        width: 4.0,
        up: DVec3::Y,
        vpn: DVec3::new(0.0, 0.35, 1.0),
        eye_vcs: DVec3::new(0.0, 0.0, 4.0),
        origin: DVec3::new(0.0, 2.0, 6.0),
    };
    let lights = vec![
        Light { intensity: DVec3::splat(0.8), position: DVec3::new(-20.0, 30.0, 20.0), radius: None },
        Light { intensity: DVec3::splat(0.3), position: DVec3::new(30.0, 10.0, 0.0), radius: None },
    ];
    Scene { viewport, effects, background: DVec3::splat(0.1), ambient: DVec3::splat(0.2), lights, objects }
}
