//! Property tests of the front end: it never panics on any input, and the
//! canonical writer and the parser are inverse on every scene.

use glam::{DMat4, DVec3};
use proptest::prelude::*;
use scenetool::export::scene::write_string;
use scenetool::lint::check_source;
use scenetool::scene::*;
use scenetool::syntax::parse_str;

fn real() -> BoxedStrategy<f64> {
    prop_oneof![
        Just(0.0),
        Just(1.0),
        -10.0..10.0f64,
        prop::num::f64::NORMAL.prop_filter("finite", |v| v.is_finite()),
        (1u32..1000).prop_map(|n| n as f64 / 8.0),
    ]
    .boxed()
}

/// Attribute values must be in range to survive parsing (out-of-range ones
/// are errors and dropped).
fn positive() -> BoxedStrategy<f64> {
    prop_oneof![1e-6..1e6f64, (1u32..100).prop_map(f64::from)].boxed()
}

fn vec3() -> BoxedStrategy<DVec3> {
    (real(), real(), real()).prop_map(|(x, y, z)| DVec3::new(x, y, z)).boxed()
}

fn material() -> BoxedStrategy<Material> {
    (any::<[bool; 4]>(), real(), real(), real(), real(), real(), real(), vec3())
        .prop_map(|(flags, specular_exponent, refractive_index, ka, kd, ks, kt, color)| Material {
            reflective: flags[0],
            transparent: flags[1],
            specular_exponent,
            refractive_index,
            ka,
            kd,
            ks,
            kt,
            texture_mapped: flags[2],
            bump_mapped: flags[3],
            color,
        })
        .boxed()
}

fn text() -> BoxedStrategy<String> {
    "[a-zA-Z0-9 _./#=\u{a0}-]{0,12}".boxed()
}

fn attributes() -> BoxedStrategy<ObjectAttributes> {
    (
        prop::option::of(text()),
        prop::option::of(text()),
        prop::option::of(positive()),
        prop::option::of(positive().prop_union(Just(0.0).boxed())),
        prop::option::of(positive()),
        prop::option::of(positive().prop_union(Just(0.0).boxed())),
    )
        .prop_map(|(name, texture, texture_scale, bump_amplitude, bump_scale, gloss)| ObjectAttributes {
            name,
            texture,
            texture_scale,
            bump_amplitude,
            bump_scale,
            gloss,
        })
        .boxed()
}

fn transform() -> impl Strategy<Value = Option<DMat4>> {
    prop::option::of(prop::array::uniform12(real()).prop_map(|m| {
        DMat4::from_cols_array(&[
            m[0], m[1], m[2], 0.0, m[3], m[4], m[5], 0.0, m[6], m[7], m[8], 0.0, m[9], m[10], m[11], 1.0,
        ])
    }))
}

fn leaf_shape() -> BoxedStrategy<Shape> {
    prop_oneof![
        (vec3(), real()).prop_map(|(center, radius)| Shape::Sphere { center, radius }),
        (vec3(), vec3()).prop_map(|(min, size)| Shape::Cuboid { min, size }),
        (real(), real(), real(), real(), real()).prop_map(|(x_min, x_max, z_min, z_max, y)| Shape::RectXz {
            x_min,
            x_max,
            z_min,
            z_max,
            y
        }),
        (vec3(), vec3(), vec3()).prop_map(|(a, b, c)| Shape::Triangle { vertices: [a, b, c] }),
        (vec3(), vec3()).prop_map(|(point, normal)| Shape::Plane { point, normal }),
        prop::array::uniform10(real()).prop_map(|coefficients| Shape::Quadric { coefficients }),
        (prop::collection::vec(vec3(), 1..6), prop::collection::vec(prop::array::uniform3(0u32..6), 0..6))
            .prop_map(|(vertices, faces)| Shape::Polyhedron(Polyhedron { vertices, faces })),
    ]
    .boxed()
}

fn object() -> BoxedStrategy<Object> {
    let leaf = (material(), transform(), leaf_shape(), attributes()).prop_map(
        |(material, transform, shape, attributes)| Object { material, transform, shape, attributes },
    );
    leaf.prop_recursive(3, 8, 2, |inner| {
        (material(), transform(), attributes(), 0u64..3, inner.clone(), inner).prop_map(
            |(material, transform, attributes, op, left, right)| Object {
                material,
                transform,
                shape: Shape::Csg(Box::new(Csg { op: CsgOp::from_code(op).unwrap(), left, right })),
                attributes,
            },
        )
    })
    .boxed()
}

fn scene() -> BoxedStrategy<Scene> {
    let viewport = (real(), real(), vec3(), vec3(), vec3(), vec3()).prop_map(
        |(height, width, up, vpn, eye_vcs, origin)| Viewport { height, width, up, vpn, eye_vcs, origin },
    );
    let samples = prop::array::uniform5(prop::option::of(1u32..100)).prop_map(|s| SampleCounts {
        antialias: s[0],
        lens: s[1],
        shadow: s[2],
        gloss: s[3],
        max_depth: s[4],
    });
    let effects = (real(), any::<[bool; 13]>(), real(), real(), real(), any::<u32>(), samples).prop_map(
        |(adaptive_threshold, f, aperture, focal_length, focus_distance, octree_max_per_leaf, samples)| {
            Effects {
                adaptive_threshold,
                antialias: f[0],
                antialias_jitter: f[1],
                depth_of_field: f[2],
                depth_of_field_jitter: f[3],
                aperture,
                focal_length,
                focus_distance,
                octree: f[4],
                octree_max_per_leaf,
                soft_shadows: f[5],
                soft_shadows_jitter: f[6],
                blurred_reflection: f[7],
                blurred_reflection_jitter: f[8],
                blurred_refraction: f[9],
                blurred_refraction_jitter: f[10],
                samples,
            }
        },
    );
    let light = (vec3(), vec3(), prop::option::of(positive()))
        .prop_map(|(intensity, position, radius)| Light { intensity, position, radius });
    (
        viewport,
        effects,
        vec3(),
        vec3(),
        prop::collection::vec(light, 0..3),
        prop::collection::vec(object(), 0..4),
    )
        .prop_map(|(viewport, effects, background, ambient, lights, objects)| Scene {
            viewport,
            effects,
            background,
            ambient,
            lights,
            objects,
        })
        .boxed()
}

fn token() -> BoxedStrategy<String> {
    prop_oneof![
        4 => (0u32..10).prop_map(|n| n.to_string()),
        2 => (-1e3..1e3f64).prop_map(|v| v.to_string()),
        1 => Just("1e999".to_string()),
        1 => Just("-.5e-3".to_string()),
        1 => "[a-z]{1,6}",
        1 => "[a-z_]{1,8}=[0-9.]{0,4}",
        1 => "[a-z_]{1,8}=\"[a-z #]{0,6}\"?",
        1 => Just("# comment\n".to_string()),
        1 => Just("\u{a0}".to_string()),
        1 => Just("\u{fffd}".to_string()),
    ]
    .boxed()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn writer_and_parser_are_inverse(scene in scene()) {
        let text = write_string(&scene);
        let parsed = parse_str(&text);
        prop_assert_eq!(parsed.scene.as_ref(), Some(&scene), "text:\n{}", text);
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = check_source(&text);
    }

    #[test]
    fn random_token_streams_never_panic(tokens in prop::collection::vec(token(), 0..120), seps in prop::collection::vec(prop_oneof![Just(" "), Just("\n"), Just("\t"), Just("\u{a0}")], 120)) {
        let mut text = String::new();
        for (token, sep) in tokens.iter().zip(&seps) {
            text.push_str(token);
            text.push_str(sep);
        }
        let parsed = check_source(&text);
        for diagnostic in parsed.diagnostics.iter() {
            let span = diagnostic.span().unwrap();
            prop_assert!(span.end as usize <= text.len());
            prop_assert!(text.is_char_boundary(span.start as usize) && text.is_char_boundary(span.end as usize));
        }
    }
}

/// Every prefix of a fixture that ends on a token boundary either is a
/// complete scene or fails with an error that points at the end of the file.
#[test]
fn every_truncation_is_reported_at_the_end_of_the_file() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/valid/every-object.scene");
    let source = std::fs::read_to_string(path).unwrap();
    let mut lexer = scenetool::syntax::token::Lexer::new(&source);
    let mut checked = 0;
    while let Some(token) = lexer.next_token() {
        let prefix = &source[..token.span.end as usize];
        let parsed = parse_str(prefix);
        if parsed.diagnostics.has_errors() {
            let end = prefix.trim_end().len() as u32;
            let error = parsed.diagnostics.iter().find(|d| d.is_error()).unwrap();
            assert!(
                ["scene::unexpected_end", "scene::count_too_large"].contains(&error.code),
                "prefix of {} bytes: {}",
                prefix.len(),
                error.message
            );
            assert!(
                error.labels.iter().any(|l| l.span.start == end),
                "prefix of {} bytes: {} does not point at the end",
                prefix.len(),
                error.message
            );
        }
        checked += 1;
    }
    assert!(checked > 100);
}
