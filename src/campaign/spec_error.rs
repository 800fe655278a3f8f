//! Why a spec is refused ([`SpecError`]: every message names the file, and the key
//! and the reason where there is one) and the limits a spec must stay within. Apart
//! from `spec.rs` so that the value checks (`check.rs`) and the spec share them
//! without importing each other.

use thiserror::Error;

/// Most values one sweep axis may have (a guard against a mistyped step).
pub const MAX_AXIS_VALUES: usize = 10_000;
/// Most jobs one campaign may have.
pub const MAX_JOBS: usize = 1_000_000;

/// What is wrong with a spec file. Every variant names the file.
#[derive(Debug, Error)]
pub enum SpecError {
    /// The file could not be read.
    #[error("{file}: cannot read the spec: {cause}")]
    Read {
        /// The spec file.
        file: String,
        /// The I/O error (in the message, not a separate cause: printed once).
        cause: std::io::Error,
    },
    /// The file is not valid TOML or JSON.
    #[error("{file}: {message}")]
    Syntax {
        /// The spec file.
        file: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A key is missing, unknown, of the wrong type or out of range.
    #[error("{file}: {key}: {reason}")]
    Invalid {
        /// The spec file.
        file: String,
        /// Dotted path of the key, e.g. `sweep.v0.step`.
        key: String,
        /// What is wrong and what to change.
        reason: String,
    },
}
