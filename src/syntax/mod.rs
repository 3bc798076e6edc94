//! The front end for scene text: a span-keeping tokenizer and a positional
//! parser that produce a [`Scene`], its [`SceneSpans`] and every diagnostic
//! found on the way. The grammar is in `docs/format.md`.

pub mod attributes;
mod parser;
pub mod token;

pub use parser::MAX_CSG_DEPTH;

use crate::diag::{Diagnostic, Diagnostics};
use crate::scene::{Scene, SceneSpans};

/// What parsing a scene text gives.
#[derive(Debug, Clone, Default)]
pub struct Parsed {
    /// `None` only after a structural error (missing numbers, a word where a
    /// number belongs); value errors still give a scene, whose offending
    /// values are kept as written.
    pub scene: Option<Scene>,
    pub spans: SceneSpans,
    pub diagnostics: Diagnostics,
}

impl Parsed {
    /// The scene, if it parsed without errors.
    pub fn valid_scene(&self) -> Option<&Scene> {
        if self.diagnostics.has_errors() { None } else { self.scene.as_ref() }
    }
}

/// Parses a scene text. Never panics; files of 4 GiB or more are refused
/// (spans are 32-bit).
pub fn parse_str(source: &str) -> Parsed {
    if source.len() >= u32::MAX as usize {
        let mut diagnostics = Diagnostics::default();
        diagnostics
            .push(Diagnostic::error("scene::too_large", "scene files of 4 GiB or more are not supported"));
        return Parsed { scene: None, spans: SceneSpans::default(), diagnostics };
    }
    let mut parser = parser::Parser::new(source);
    let scene = parser.parse_scene();
    Parsed { scene, spans: parser.spans, diagnostics: parser.diagnostics }
}
