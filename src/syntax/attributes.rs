//! The extension attributes: one table that the parser, the canonical writer
//! and the documentation test all read.

/// Which element an attribute may follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttributeTarget {
    Viewport,
    Effects,
    Light,
    Object,
}

impl AttributeTarget {
    pub fn name(self) -> &'static str {
        match self {
            AttributeTarget::Viewport => "the viewport",
            AttributeTarget::Effects => "the effects block",
            AttributeTarget::Light => "a light",
            AttributeTarget::Object => "an object",
        }
    }
}

/// What kind of value an attribute takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// A double-quoted string.
    Text,
    /// A number > 0.
    Positive,
    /// A number >= 0.
    NonNegative,
    /// An integer >= 1.
    Count,
}

impl ValueKind {
    pub fn describe(self) -> &'static str {
        match self {
            ValueKind::Text => "a double-quoted string",
            ValueKind::Positive => "a number > 0",
            ValueKind::NonNegative => "a number >= 0",
            ValueKind::Count => "an integer >= 1",
        }
    }
}

/// One known attribute key.
#[derive(Debug, Clone, Copy)]
pub struct AttributeSpec {
    pub key: &'static str,
    pub target: AttributeTarget,
    pub kind: ValueKind,
    pub meaning: &'static str,
}

/// Every attribute the format knows. `docs/format.md` has the same table (a
/// test checks that every key appears there).
pub const ATTRIBUTES: &[AttributeSpec] = &[
    AttributeSpec {
        key: "aa_samples",
        target: AttributeTarget::Effects,
        kind: ValueKind::Count,
        meaning: "n for n x n anti-aliasing samples per pixel",
    },
    AttributeSpec {
        key: "lens_samples",
        target: AttributeTarget::Effects,
        kind: ValueKind::Count,
        meaning: "lens samples per pixel sample for depth of field",
    },
    AttributeSpec {
        key: "shadow_samples",
        target: AttributeTarget::Effects,
        kind: ValueKind::Count,
        meaning: "samples per light for soft shadows",
    },
    AttributeSpec {
        key: "gloss_samples",
        target: AttributeTarget::Effects,
        kind: ValueKind::Count,
        meaning: "samples per blurred reflection or refraction",
    },
    AttributeSpec {
        key: "max_depth",
        target: AttributeTarget::Effects,
        kind: ValueKind::Count,
        meaning: "bound on secondary-ray recursion, whatever the threshold",
    },
    AttributeSpec {
        key: "radius",
        target: AttributeTarget::Light,
        kind: ValueKind::NonNegative,
        meaning: "radius of the light's sphere for soft shadows",
    },
    AttributeSpec {
        key: "name",
        target: AttributeTarget::Object,
        kind: ValueKind::Text,
        meaning: "a label used in diagnostics and by exporters",
    },
    AttributeSpec {
        key: "texture",
        target: AttributeTarget::Object,
        kind: ValueKind::Text,
        meaning: "image file (PNG/JPEG), relative to the scene file",
    },
    AttributeSpec {
        key: "texture_scale",
        target: AttributeTarget::Object,
        kind: ValueKind::Positive,
        meaning: "world units per repeat of planar and procedural textures",
    },
    AttributeSpec {
        key: "bump_amplitude",
        target: AttributeTarget::Object,
        kind: ValueKind::NonNegative,
        meaning: "height of the bump function",
    },
    AttributeSpec {
        key: "bump_scale",
        target: AttributeTarget::Object,
        kind: ValueKind::Positive,
        meaning: "spatial period of the bump function",
    },
    AttributeSpec {
        key: "gloss",
        target: AttributeTarget::Object,
        kind: ValueKind::NonNegative,
        meaning: "Phong exponent of blurred reflection/refraction (default: the specular exponent)",
    },
];

/// The spec of `key` for `target`, if known.
pub fn lookup(target: AttributeTarget, key: &str) -> Option<&'static AttributeSpec> {
    ATTRIBUTES.iter().find(|a| a.target == target && a.key == key)
}

/// The closest known key to `key` for `target` (for "did you mean").
pub fn suggest(target: AttributeTarget, key: &str) -> Option<&'static str> {
    ATTRIBUTES
        .iter()
        .filter(|a| a.target == target)
        .map(|a| (edit_distance(key, a.key), a.key))
        .filter(|&(d, candidate)| d <= candidate.len().max(key.len()) / 2 && d <= 3)
        .min_by_key(|&(d, _)| d)
        .map(|(_, k)| k)
}

/// Levenshtein distance over characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let substitute = diagonal + usize::from(ca != cb);
            diagonal = row[j + 1];
            row[j + 1] = substitute.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions_find_typos_only() {
        assert_eq!(suggest(AttributeTarget::Object, "textrue"), Some("texture"));
        assert_eq!(suggest(AttributeTarget::Light, "raduis"), Some("radius"));
        assert_eq!(suggest(AttributeTarget::Object, "colour"), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
