//! Adversarial scene files: each gives its expected diagnostic (or a clean
//! parse), never a panic, a hang or an unbounded allocation.

use assert_cmd::Command;
use scenetool::lint::check_source;
use scenetool::util::{TextError, decode_text};

const HEADER: &str =
    "4 4  0 1 0  0 0 1  0 0 10  0 0 0\n0.01  0 0  0 0  2.8 1 10  0 8  0 0  0 0  0 0\n0 0 0  0.2 0.2 0.2  0\n";

fn codes(source: &str) -> Vec<&'static str> {
    check_source(source).diagnostics.iter().map(|d| d.code).collect()
}

fn first_error(source: &str) -> scenetool::Diagnostic {
    check_source(source).diagnostics.into_iter().find(|d| d.is_error()).expect("an error")
}

#[test]
fn empty_whitespace_and_comment_only_files_end_at_the_viewport() {
    for source in ["", "   \n\t\u{a0}\n", "# only a comment\n# another\n"] {
        let error = first_error(source);
        assert_eq!(error.code, "scene::unexpected_end", "{source:?}");
        assert!(error.message.contains("window height"), "{}", error.message);
    }
}

#[test]
fn binary_garbage_is_a_word_where_a_number_belongs() {
    let garbage =
        String::from_utf8_lossy(&[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0xff, 0x00]).into_owned();
    assert_eq!(first_error(&garbage).code, "scene::expected_number");
}

#[test]
fn utf16_and_nul_bytes_are_refused_before_parsing() {
    let utf16: Vec<u8> = "\u{feff}4 4".encode_utf16().flat_map(|u| u.to_le_bytes()).collect();
    assert_eq!(decode_text(&utf16), Err(TextError::Utf16));
    assert!(matches!(decode_text(b"4 4\n0\x001"), Err(TextError::Nul { line: 2, column: 2 })));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nul.scene");
    std::fs::write(&path, b"4 4 \x00").unwrap();
    let out = Command::cargo_bin("scenetool").unwrap().arg("lint").arg(&path).assert().code(2);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("nul.scene") && stderr.contains("NUL byte at line 1"), "{stderr}");
}

#[test]
fn a_100_mb_line_of_digits_is_one_non_finite_number() {
    let mut source = "9".repeat(100 * 1024 * 1024);
    source.push_str(" 4");
    let error = first_error(&source);
    assert_eq!(error.code, "scene::non_finite");
    assert_eq!(error.span().unwrap().len(), 100 * 1024 * 1024);
    // The message quotes a bounded amount of it.
    assert!(error.message.len() < 200, "the message quotes a bounded prefix");
}

#[test]
fn special_number_spellings() {
    assert!(
        codes(&format!("{HEADER}1  0 0 20 1  0.1 0.7 0.2 0  0 0 0  1 0 0  0 0 0 1e999"))
            .contains(&"scene::non_finite")
    );
    for word in ["nan", "inf", "-inf", "NaN", "Infinity"] {
        let error = first_error(&format!("{HEADER}1  0 0 20 1  0.1 0.7 0.2 0  0 0 0  1 0 0  0 0 0 {word}"));
        assert_eq!(error.code, "scene::expected_number", "{word}");
        assert!(error.help.as_deref().unwrap().contains("finite"), "{word}");
    }
    // -0 is a number like any other: a radius of -0 is not > 0.
    assert!(
        codes(&format!("{HEADER}1  0 0 20 1  0.1 0.7 0.2 0  0 0 0  1 0 0  0 0 0 -0"))
            .contains(&"scene::radius")
    );
    // A flag of -0 is not written 0.
    assert!(
        codes(&format!("{HEADER}1  -0 0 20 1  0.1 0.7 0.2 0  0 0 0  1 0 0  0 0 0 1"))
            .contains(&"scene::flag")
    );
}

#[test]
fn crlf_line_endings_parse_like_lf_and_columns_stay_right() {
    let lf = format!("{HEADER}1  0 0 20 1  0.1 0.7 0.2 0  0 0 0  1 0 0  0 0 0 -1\n");
    let crlf = lf.replace('\n', "\r\n");
    let a = check_source(&lf);
    let b = check_source(&crlf);
    assert_eq!(a.scene, b.scene);
    let position = |parsed: &scenetool::syntax::Parsed, text: &str| {
        let error = parsed.diagnostics.iter().find(|d| d.code == "scene::radius").unwrap();
        scenetool::Span::line_column(text, error.span().unwrap().start as usize)
    };
    let expected_column = lf.lines().nth(3).unwrap().find("-1").unwrap() + 1;
    assert_eq!(position(&a, &lf), (4, expected_column));
    assert_eq!(position(&b, &crlf), (4, expected_column));
}

#[test]
fn huge_counts_fail_at_once_with_a_span_on_the_count() {
    let source = format!(
        "{HEADER}8  0 0 20 1  0.1 0.7 0.2 0  0 0 0  1 1 1  1000000000000 4  0 0 0  1 0 0  0 1 0  0 1 2"
    );
    let error = first_error(&source);
    assert_eq!(error.code, "scene::count_too_large");
    assert_eq!(&source[error.span().unwrap().range()], "1000000000000 4");
    let lights = "4 4  0 1 0  0 0 1  0 0 10  0 0 0\n0.01  0 0  0 0  2.8 1 10  0 8  0 0  0 0  0 0\n0 0 0  0.2 0.2 0.2  99999999999999\n";
    let error = first_error(lights);
    assert_eq!(error.code, "scene::count_too_large");
    assert_eq!(&lights[error.span().unwrap().range()], "99999999999999");
    // A count beyond u64 is an integer error, not a panic.
    let error = first_error(&lights.replace("99999999999999", "99999999999999999999999"));
    assert_eq!(error.code, "scene::integer");
}
