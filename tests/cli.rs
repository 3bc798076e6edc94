//! The command line as a user meets it: exit statuses, output shapes, files
//! written or left alone. Hermetic: no colour, a temporary folder per test.

use assert_cmd::Command;
use std::path::{Path, PathBuf};

fn scenetool() -> Command {
    let mut cmd = Command::cargo_bin("scenetool").unwrap();
    cmd.env("NO_COLOR", "1").env_remove("CLICOLOR_FORCE");
    cmd
}

fn fixture(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(path)
}

#[test]
fn lint_exit_statuses() {
    scenetool().args(["lint"]).arg(fixture("valid/every-object.scene")).assert().code(0);
    scenetool().args(["lint"]).arg(fixture("invalid/radius.scene")).assert().code(1);
    // Warnings alone pass, unless denied.
    scenetool().args(["lint"]).arg(fixture("invalid/color_255.scene")).assert().code(0);
    scenetool().args(["lint", "--deny-warnings"]).arg(fixture("invalid/color_255.scene")).assert().code(1);
    let missing = scenetool().args(["lint", "no/such/file.scene"]).assert().code(2);
    let stderr = String::from_utf8(missing.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("no/such/file.scene"), "{stderr}");
    scenetool().args(["lint", "--no-such-flag"]).assert().code(2);
}

#[test]
fn lint_human_output_names_file_line_and_column() {
    let out = scenetool().args(["lint"]).arg(fixture("invalid/radius.scene")).assert().code(1);
    let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(stdout.contains("scene::radius"), "{stdout}");
    assert!(stdout.contains("radius.scene:12:"), "{stdout}");
    assert!(stdout.contains("1 error(s)"), "{stdout}");
}

#[test]
fn lint_json_has_every_field() {
    let out = scenetool()
        .args(["lint", "--format", "json"])
        .arg(fixture("invalid/face_index.scene"))
        .assert()
        .code(1);
    let line = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    let report: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    assert!(report["file"].as_str().unwrap().ends_with("face_index.scene"));
    let first = &report["diagnostics"][0];
    for key in [
        "severity",
        "code",
        "message",
        "help",
        "line",
        "column",
        "end_line",
        "end_column",
        "offset",
        "length",
    ] {
        assert!(first.get(key).is_some(), "missing {key} in {first}");
    }
    assert_eq!(first["code"], "scene::face_index");
    assert_eq!(first["line"], 12);
    // The label is on the out-of-range index `3`, the last number of line 12.
    let source = std::fs::read_to_string(fixture("invalid/face_index.scene")).unwrap();
    let offset = first["offset"].as_u64().unwrap() as usize;
    assert_eq!(&source[offset..offset + first["length"].as_u64().unwrap() as usize], "3");
}

#[test]
fn lint_reads_standard_input() {
    let source = std::fs::read(fixture("invalid/flag.scene")).unwrap();
    let out = scenetool().args(["lint", "--format", "json", "-"]).write_stdin(source).assert().code(1);
    let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(stdout.contains("\"file\":\"<stdin>\""), "{stdout}");
    assert!(stdout.contains("scene::flag"));
}

#[test]
fn lint_refuses_non_utf8_with_position() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("utf16.scene");
    std::fs::write(&path, [0xff, 0xfe, b'1', 0]).unwrap();
    let out = scenetool().arg("lint").arg(&path).assert().code(2);
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("utf16.scene") && stderr.contains("UTF-16"), "{stderr}");
}

#[test]
fn fmt_check_in_place_and_output() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.scene");
    std::fs::copy(fixture("valid/every-object.scene"), &path).unwrap();
    scenetool().args(["fmt", "--check"]).arg(&path).assert().code(1);
    // Refuses to write over its input through -o.
    scenetool().args(["fmt", "-o"]).arg(&path).arg(&path).assert().code(2);
    let out = dir.path().join("b.scene");
    scenetool().args(["fmt", "-o"]).arg(&out).arg(&path).assert().code(0);
    scenetool().args(["fmt", "--check"]).arg(&out).assert().code(0);
    scenetool().args(["fmt", "--in-place"]).arg(&path).assert().code(0);
    assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&out).unwrap());
    scenetool().args(["fmt", "--check"]).arg(&path).assert().code(0);
    // Only the two scenes are left: no temporary files behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn fmt_of_a_broken_scene_reports_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.scene");
    std::fs::copy(fixture("invalid/radius.scene"), &path).unwrap();
    let before = std::fs::read(&path).unwrap();
    let out = scenetool().args(["fmt", "--in-place"]).arg(&path).assert().code(1);
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("scene::radius"), "{stderr}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

#[test]
fn help_shows_examples() {
    let out = scenetool().arg("--help").assert().code(0);
    let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    for word in ["lint", "fmt", "render", "convert", "Examples", "Exit status"] {
        assert!(stdout.contains(word), "{word} missing from --help");
    }
}
