//! Fits and estimators over stored results: critical point, log-fits, power-law
//! exponent, velocity-distribution collapse, the spread of curves over impact angles.
//! Pure computation on plain slices and structs (the report module fills them from
//! SQL); every estimate carries an uncertainty and all randomness is seeded.

pub mod collapse;
pub mod critical;
pub mod curves;
pub mod error;
pub mod logfit;
pub mod optimize;
pub mod powerlaw;
#[cfg(test)]
mod powerlaw_crosscheck;
pub mod stats;

pub use collapse::{collapse, Collapse, CollapseGroup, CollapseOptions, ScalingForm};
pub use critical::{critical_point, CriticalMethod, CriticalPoint, CriticalRun, LocateOptions};
pub use curves::{curve_spread, CurvePoint, CurveSpread};
pub use error::{AnalysisError, Result};
pub use logfit::{fit_log_linear, fit_side, LogLinearFit, Observation, Side, SideFit};
pub use powerlaw::{fit_binned, fit_mle, BinnedFit, BinnedOptions, MleFit, MleOptions};
pub use stats::{LineFit, Summary};
