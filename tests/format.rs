//! The format front end: every fixture parses, formats and round-trips;
//! every invalid fixture gives its diagnostic, whose rendering is kept as a
//! snapshot; spans point at the text they claim to.

use scenetool::diag::render_report;
use scenetool::export::scene::write_string;
use scenetool::lint::check_source_in;
use scenetool::syntax::parse_str;
use std::path::{Path, PathBuf};

fn fixtures(dir: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(dir);
    let mut files: Vec<PathBuf> =
        walk(&root).into_iter().filter(|p| p.extension().is_some_and(|e| e == "scene")).collect();
    files.sort();
    assert!(!files.is_empty(), "no fixtures in {}", root.display());
    files
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() { out.extend(walk(&path)) } else { out.push(path) }
    }
    out
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap()
}

#[test]
fn every_valid_fixture_lints_without_errors() {
    for path in fixtures("valid") {
        let source = read(&path);
        let parsed = check_source_in(&source, path.parent());
        let report = render_report(&parsed.diagnostics, &path.display().to_string(), &source, false, 80);
        assert!(!parsed.diagnostics.has_errors(), "{}:\n{report}", path.display());
        assert!(parsed.scene.is_some());
    }
}

#[test]
fn fmt_round_trips_every_valid_fixture() {
    for path in fixtures("valid") {
        let source = read(&path);
        let original = parse_str(&source).scene.expect("valid fixture parses");
        let formatted = write_string(&original);
        let reparsed = parse_str(&formatted);
        assert!(!reparsed.diagnostics.has_errors(), "{}: formatted text has errors", path.display());
        assert_eq!(reparsed.scene.as_ref(), Some(&original), "{}: parse(fmt(x)) != parse(x)", path.display());
        // The canonical form is a fixed point.
        assert_eq!(write_string(reparsed.scene.as_ref().unwrap()), formatted, "{}", path.display());
    }
}

#[test]
fn every_invalid_fixture_reports_its_code_and_matches_its_snapshot() {
    for path in fixtures("invalid") {
        let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
        let expected = format!("scene::{stem}");
        let source = read(&path);
        let parsed = check_source_in(&source, path.parent());
        assert!(
            parsed.diagnostics.iter().any(|d| d.code == expected),
            "{}: expected {expected}, got {:?}",
            path.display(),
            parsed.diagnostics.iter().map(|d| d.code).collect::<Vec<_>>()
        );
        for diagnostic in parsed.diagnostics.iter() {
            let span = diagnostic.span().expect("every diagnostic points somewhere");
            assert!(span.end as usize <= source.len(), "{stem}: span past the end");
        }
        let name = format!("fixtures/invalid/{stem}.scene");
        let report = render_report(&parsed.diagnostics, &name, &source, false, 80);
        insta::assert_snapshot!(stem, report);
    }
}

#[test]
fn spans_point_at_their_text() {
    for path in fixtures("valid") {
        let source = read(&path);
        let parsed = parse_str(&source);
        let scene = parsed.scene.unwrap();
        let mut index = 0;
        scene.walk_objects(|object, _| {
            let spans = &parsed.spans.objects[index];
            assert_eq!(
                &source[spans.type_code.range()],
                object.shape.type_code().to_string(),
                "{}",
                path.display()
            );
            let flag = |b: bool| if b { "1" } else { "0" };
            assert_eq!(&source[spans.fields[10].range()], flag(object.transform.is_some()));
            assert_eq!(&source[spans.fields[0].range()], flag(object.material.reflective));
            let whole = &source[spans.whole.range()];
            assert!(whole.starts_with(&source[spans.type_code.range()]));
            index += 1;
        });
        assert_eq!(index, parsed.spans.objects.len());
        for attribute in &parsed.spans.attributes {
            assert!(source[attribute.span.range()].starts_with(&format!("{}=", attribute.key)));
        }
    }
}

#[test]
fn documentation_lists_every_attribute_and_diagnostic_code() {
    let doc = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/format.md"));
    for attribute in scenetool::syntax::attributes::ATTRIBUTES {
        assert!(
            doc.contains(&format!("`{}`", attribute.key)),
            "docs/format.md lacks attribute `{}`",
            attribute.key
        );
    }
    for path in fixtures("invalid") {
        let code = format!("`scene::{}`", path.file_stem().unwrap().to_str().unwrap());
        assert!(doc.contains(&code), "docs/format.md lacks {code}");
    }
    for rule in scenetool::lint::RULES {
        assert!(doc.contains(&format!("`{}`", rule.code)), "docs/format.md lacks {}", rule.code);
    }
}

#[test]
fn value_errors_are_all_reported_in_one_run() {
    let source = "4 -4  0 1 0  0 0 1  0 0 10  0 0 0\n\
                  2  0 0  0 0  2.8 1 10  0 8  0 0  0 0  0 0\n\
                  0 0 0  0.2 0.2 0.2  0\n\
                  1  2 0 20 1  0.1 0.7 0.2 0  0 0 0  1 0 0  0 0 0 -1\n";
    let parsed = parse_str(source);
    let codes: Vec<_> = parsed.diagnostics.iter().map(|d| d.code).collect();
    for code in ["scene::viewport_size", "scene::threshold", "scene::flag", "scene::radius"] {
        assert!(codes.contains(&code), "{code} missing from {codes:?}");
    }
    assert!(parsed.scene.is_some(), "value errors do not stop parsing");
}

#[test]
fn structural_errors_name_the_element_and_where_it_began() {
    let source = "4 4  0 1 0  0 0 1  0 0 10  0 0 0\n0.01  0 0  0 0  2.8 1 10  0 8  0 0  0 0  0 0\n\
                  0 0 0  0.2 0.2 0.2  0\n2  0 0 20 1  0.1 0.7 0.2 0  0 0 0  1 0 0  0 0 0  1 x 1\n";
    let parsed = parse_str(source);
    assert!(parsed.scene.is_none());
    let error = parsed.diagnostics.iter().find(|d| d.code == "scene::expected_number").unwrap();
    assert!(error.message.contains("object 1 (cuboid)"), "{}", error.message);
    assert!(error.message.contains("thickness"), "{}", error.message);
    assert_eq!(&source[error.labels[0].span.range()], "x");
    assert_eq!(&source[error.labels[1].span.range()], "2", "second label marks where the cuboid began");
}

#[test]
fn deep_csg_nesting_is_refused_without_overflowing_the_stack() {
    let header = "4 4  0 1 0  0 0 1  0 0 10  0 0 0\n0.01  0 0  0 0  2.8 1 10  0 8  0 0  0 0  0 0\n0 0 0  0.2 0.2 0.2  0\n";
    let material = "0 0 20 1  0.1 0.7 0.2 0  0 0 0  1 0 0";
    let sphere = format!("1  {material}  0 0 0 1\n");
    let depth = 100_000;
    let mut source = String::from(header);
    for _ in 0..depth {
        source.push_str(&format!("4  {material}  0\n{sphere}"));
    }
    source.push_str(&sphere);
    let parsed = parse_str(&source);
    assert!(parsed.diagnostics.iter().any(|d| d.code == "scene::csg_depth"));

    // At the limit, the scene parses and drops without recursion.
    let depth = scenetool::syntax::MAX_CSG_DEPTH;
    let mut source = String::from(header);
    for _ in 0..depth {
        source.push_str(&format!("4  {material}  0\n{sphere}"));
    }
    source.push_str(&sphere);
    let parsed = parse_str(&source);
    assert!(!parsed.diagnostics.has_errors(), "{:?}", parsed.diagnostics.iter().next());
    let scene = parsed.scene.unwrap();
    let formatted = write_string(&scene);
    assert_eq!(parse_str(&formatted).scene.as_ref(), Some(&scene));
}
