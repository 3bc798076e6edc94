//! The cross-check against POV-Ray: the POV-Ray side of `crosscheck`
//! (export, render, read back) and the comparison suite over the fixtures.

mod common;

use scenetool::crosscheck::povray::{self, PovRayError, PovRender};
use scenetool::crosscheck::{RgbImage, compare};
use scenetool::export::pov::PovOptions;
use std::path::Path;

fn fixture_scene(path: &Path) -> scenetool::Scene {
    let source = std::fs::read_to_string(path).unwrap();
    let parsed = scenetool::syntax::parse_str(&source);
    assert!(!parsed.diagnostics.has_errors(), "{}: {:?}", path.display(), parsed.diagnostics);
    parsed.scene.unwrap()
}

fn pov_render(scene: &scenetool::Scene, scene_dir: &Path, work: &Path, w: u32, h: u32) -> RgbImage {
    let exe = povray::find(None).expect("povray is not installed: run scripts/setup.d/povray.sh");
    let job = PovRender {
        executable: &exe,
        width: w,
        height: h,
        antialias: false,
        scene_dir,
        work_dir: work,
        name: "pov",
    };
    povray::render(scene, &PovOptions::default(), &job).unwrap().0
}

#[test]
fn a_missing_povray_is_a_not_found_error() {
    let err = povray::find(Some(Path::new("/no/such/povray"))).unwrap_err();
    assert!(matches!(err, PovRayError::NotFound(_)));
}

/// The POV-Ray side reads back a 16-bit linear image of the requested
/// size, finds textures through the scene's folder, and is deterministic.
#[test]
fn povray_side_renders_fixtures_at_the_requested_size() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/export");
    let scene = fixture_scene(&dir.join("textures.scene"));
    let work = tempfile::tempdir().unwrap();
    let a = pov_render(&scene, &dir, work.path(), 40, 30);
    assert_eq!((a.width, a.height), (40, 30));
    let b = pov_render(&scene, &dir, work.path(), 40, 30);
    let m = compare(&a, &b).unwrap();
    assert_eq!(m.rmse, 0.0);
    // Not a blank image: the texture made it.
    let distinct: std::collections::BTreeSet<[u16; 3]> =
        a.pixels.iter().map(|p| p.map(|c| (c * 65535.0) as u16)).collect();
    assert!(distinct.len() > 50);
}
