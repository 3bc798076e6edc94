//! scenetool: lint, convert and render scenes of a classic positional
//! ray-tracer format.
//!
//! The pipeline, front ends to back ends around one model:
//!
//! ```text
//!  .scene text ──syntax::parse_str──▶ Scene + SceneSpans + Diagnostics ──lint──▶ Diagnostics
//!  .obj / .gltf / .glb ──import──▶ Scene
//!                                   Scene ──export::scene──▶ canonical .scene text (fmt)
//!                                   Scene ──export::pov / export::gltf──▶ POV-Ray SDL, glTF
//!                                   Scene ──render──▶ image
//! ```
//!
//! [`scene::Scene`] is the only thing the converters and the renderer see;
//! source positions stay in [`scene::SceneSpans`] for diagnostics. The format
//! itself is specified in `docs/format.md`. Library code never prints or
//! exits; that is the CLI's job (`src/cli`).

#![deny(clippy::exit)]
#![warn(clippy::print_stdout, clippy::print_stderr)]

pub mod crosscheck;
pub mod diag;
pub mod export;
pub mod import;
pub mod lint;
pub mod render;
pub mod scene;
pub mod span;
pub mod syntax;
pub mod util;

pub use diag::{Diagnostic, Diagnostics, Severity};
pub use scene::Scene;
pub use span::Span;
