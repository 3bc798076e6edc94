//! Scene parser and lint on arbitrary bytes: never a panic; every span
//! stays inside the input and on character boundaries.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = scenetool::util::decode_text(data) else { return };
    let parsed = scenetool::lint::check_source(&text);
    for diagnostic in parsed.diagnostics.iter() {
        for label in &diagnostic.labels {
            assert!(label.span.end as usize <= text.len());
            assert!(text.is_char_boundary(label.span.start as usize));
            assert!(text.is_char_boundary(label.span.end as usize));
        }
    }
    let _ = scenetool::diag::render_report(&parsed.diagnostics, "fuzz.scene", &text, false, 80);
});
