//! The front end for scene text: a span-keeping tokenizer and a positional
//! parser that produce a [`Scene`], its [`SceneSpans`] and every diagnostic
//! found on the way.

use crate::diag::Diagnostics;
use crate::scene::{Scene, SceneSpans};

/// What parsing a scene text gives.
#[derive(Debug, Clone, Default)]
pub struct Parsed {
    /// `None` only after a structural error (missing numbers, a word where a
    /// number belongs); value errors still give a scene.
    pub scene: Option<Scene>,
    pub spans: SceneSpans,
    pub diagnostics: Diagnostics,
}

/// Parses a scene text. Never panics.
pub fn parse_str(_source: &str) -> Parsed {
    Parsed::default()
}
