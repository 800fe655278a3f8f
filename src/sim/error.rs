//! Errors of the simulator: bad parameters, a time step above the stability bound, a
//! diverging run.

use thiserror::Error;

/// What can go wrong in building or running one simulation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A parameter key that does not exist.
    #[error("unknown parameter `{0}`{hint} (`shatter params` lists them)", hint = super::did_you_mean(.0))]
    UnknownKey(String),
    /// A parameter value outside its range or of the wrong type.
    #[error("parameter `{key}`: {reason}")]
    InvalidParam {
        /// The parameter key.
        key: String,
        /// What is wrong with its value.
        reason: String,
    },
    /// The requested time step exceeds the stability bound.
    #[error(
        "dt = {dt:.3e} s exceeds the stability bound {bound:.3e} s (use --force to run anyway)"
    )]
    TimeStepTooLarge {
        /// Requested time step, s.
        dt: f64,
        /// Stability bound, s.
        bound: f64,
    },
    /// The lattice could not be built.
    #[error("geometry: {0}")]
    Geometry(String),
    /// The run diverged: non-finite state or energy growing without bound.
    #[error("diverged at step {step} (t = {t:.4e} s): {reason}")]
    Diverged {
        /// Step at which divergence was detected.
        step: u64,
        /// Simulated time, s.
        t: f64,
        /// What was detected.
        reason: String,
    },
    /// The threads of a run could not be started.
    #[error("starting the threads of the run: {0}")]
    Threads(String),
}
