//! Typed errors of the library. The CLI adds context at the edge; nothing here panics on
//! user input.

use std::path::PathBuf;
use thiserror::Error;

/// A physical or structural rule broken by a model description.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field}: {rule}")]
pub struct ModelError {
    /// Dotted path of the offending field, e.g. `robot[0].link[2].mass`.
    pub field: String,
    /// The rule that was broken, in words, with the offending value.
    pub rule: String,
}

impl ModelError {
    /// Builds an error for `field` breaking `rule`.
    pub fn new(field: impl Into<String>, rule: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            rule: rule.into(),
        }
    }
}

/// Anything that can go wrong reading a scenario file.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The scenario file.
        file: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The text is not valid TOML, or does not fit the format (unknown key, wrong type).
    #[error("{file}: {message}")]
    Parse {
        /// The scenario file.
        file: PathBuf,
        /// What the parser said, with the line and the key.
        message: String,
    },
    /// The file parsed but describes something physically impossible or inconsistent.
    #[error("{file}: {error}")]
    Invalid {
        /// The scenario file.
        file: PathBuf,
        /// The field and the rule broken.
        error: ModelError,
    },
    /// A `--set FIELD=VALUE` override could not be applied.
    #[error("--set {assignment}: {message}")]
    Override {
        /// The assignment as given.
        assignment: String,
        /// Why it failed.
        message: String,
    },
}

/// Errors of the numerical algorithms (they depend on the state, not on the file).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NumericError {
    /// A matrix that must be invertible is not (to working precision).
    #[error("{what} is singular (condition estimate {condition:e})")]
    Singular {
        /// Which matrix.
        what: &'static str,
        /// How badly.
        condition: f64,
    },
    /// A vector or matrix argument has the wrong size.
    #[error("size mismatch for {what}: got {got}, expected {expected}")]
    SizeMismatch {
        /// Which argument.
        what: &'static str,
        /// Its size.
        got: usize,
        /// The size required.
        expected: usize,
    },
    /// A value became NaN or infinite.
    #[error("{what} is not finite at t = {time:.3} s")]
    NotFinite {
        /// Which quantity.
        what: &'static str,
        /// Simulation time.
        time: f64,
    },
}
