//! What an exporter could not reproduce exactly.

use std::fmt;

/// Something the target format cannot express, and what the exporter did
/// instead (approximated it or left it out). Exports still succeed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// Stable code such as `pov::blurred-reflection`.
    pub code: &'static str,
    pub message: String,
}

impl Warning {
    pub fn new(code: &'static str, message: impl Into<String>) -> Warning {
        Warning { code, message: message.into() }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} [{}]", self.message, self.code)
    }
}

/// Collects warnings, keeping one per (code, message) so that a scene of a
/// thousand CSG nodes gives one line, not a thousand.
#[derive(Debug, Default)]
pub(crate) struct Warnings(Vec<Warning>);

impl Warnings {
    pub(crate) fn push(&mut self, code: &'static str, message: impl Into<String>) {
        let warning = Warning::new(code, message);
        if !self.0.contains(&warning) {
            self.0.push(warning);
        }
    }

    pub(crate) fn into_vec(self) -> Vec<Warning> {
        self.0
    }
}
