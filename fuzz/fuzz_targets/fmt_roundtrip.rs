//! The `fmt` law on arbitrary input: whenever a text parses without errors,
//! its canonical form parses to the same scene and is a fixed point.
#![no_main]
use libfuzzer_sys::fuzz_target;
use scenetool::export::scene::write_string;
use scenetool::syntax::parse_str;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let parsed = parse_str(text);
    let Some(scene) = parsed.valid_scene() else { return };
    let formatted = write_string(scene);
    let reparsed = parse_str(&formatted);
    assert!(!reparsed.diagnostics.has_errors(), "canonical text has errors:\n{formatted}");
    assert_eq!(reparsed.scene.as_ref(), Some(scene));
    assert_eq!(write_string(reparsed.scene.as_ref().unwrap()), formatted);
});
