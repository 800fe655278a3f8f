//! The error type of the analysis estimators: what was wrong with the input or why a
//! fit could not be made, in words a report can print next to the missing number.

use thiserror::Error;

/// Why an estimator could not produce a number.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AnalysisError {
    /// Fewer data points than the estimator needs.
    #[error("{what}: need at least {need} points, got {got}")]
    TooFewPoints {
        /// The estimator or the quantity being estimated.
        what: &'static str,
        /// The minimum number of points.
        need: usize,
        /// The number of points supplied.
        got: usize,
    },
    /// A NaN or infinite value, or a value outside the estimator's domain (e.g. a
    /// non-positive mass or velocity where a logarithm is taken).
    #[error("{what}: invalid input value {value}")]
    InvalidValue {
        /// The estimator or the quantity being estimated.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// The feature looked for (a peak, the steepest descent) lies on the first or last
    /// grid point, or the local fit has no extremum inside its window.
    #[error("{what}: {reason}; the sweep does not bracket it")]
    NotBracketed {
        /// The estimator or the quantity being estimated.
        what: &'static str,
        /// What went wrong, with the location where known.
        reason: String,
    },
    /// A singular or otherwise degenerate least-squares problem.
    #[error("{what}: degenerate fit ({reason})")]
    Degenerate {
        /// The estimator or the quantity being estimated.
        what: &'static str,
        /// Why the problem is degenerate.
        reason: String,
    },
    /// The estimate is not defined for this input (the curves do not overlap, the
    /// observable is constant, standard errors are missing).
    #[error("{what}: {reason}")]
    Undefined {
        /// The estimator or the quantity being estimated.
        what: &'static str,
        /// Why it is not defined.
        reason: String,
    },
    /// An option out of its range.
    #[error("invalid option {name}: {reason}")]
    InvalidOption {
        /// The option's field name.
        name: &'static str,
        /// What is wrong with it and what is accepted.
        reason: String,
    },
}

/// Result alias for the analysis estimators.
pub type Result<T> = std::result::Result<T, AnalysisError>;

/// Checks that every value is finite.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(AnalysisError::InvalidValue { what, value }),
        None => Ok(()),
    }
}

/// Checks that every value is finite and strictly positive.
pub(crate) fn check_positive(what: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        Some(&value) => Err(AnalysisError::InvalidValue { what, value }),
        None => Ok(()),
    }
}
