//! OBJ import on arbitrary text: an error or a scene that lints without
//! errors, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use scenetool::import::{ImportOptions, obj};
use std::path::Path;

fuzz_target!(init: quiet_panics(), |data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let options = ImportOptions::default();
    if let Ok(import) = obj::import_str(Path::new("/nonexistent/fuzz.obj"), text, &options) {
        let written = scenetool::export::scene::write_string(&import.scene);
        let parsed = scenetool::lint::check_source(&written);
        assert!(!parsed.diagnostics.has_errors(), "imported scene has errors");
    }
});

/// The importer turns panics inside tobj/gltf into errors with
/// `catch_unwind` (tobj 4.0.5 overflows on some relative indices in debug
/// builds). libFuzzer's panic hook would abort before that; a hook that only
/// prints lets the importer's recovery run, while a panic that escapes the
/// importer still aborts in the fuzz_target wrapper and counts as a crash.
fn quiet_panics() {
    std::panic::set_hook(Box::new(|info| eprintln!("panic (caught or not): {info}")));
}
