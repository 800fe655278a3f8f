//! Why an estimate of a campaign is missing: a typed reason carrying the numbers that
//! explain it. The analysis only classifies; the report words the reason
//! (`report/reasons.rs`) next to the missing number, in its notes and tables.

use super::error::AnalysisError;

/// An estimate, or the reason it could not be made.
pub type Estimate<T> = std::result::Result<T, Missing>;

/// Why an estimate of a campaign could not be made.
#[derive(Debug, Clone, PartialEq)]
pub enum Missing {
    /// An estimator refused its input.
    Estimator(AnalysisError),
    /// No criterion located the critical point of the (R, theta).
    NoCriticalPoint,
    /// A tau fit was refused: the estimator's reason and the sample it was given.
    Tau {
        /// The estimator's reason.
        error: AnalysisError,
        /// Fragments pooled (each run's largest left out).
        fragments: usize,
        /// Runs pooled.
        runs: usize,
        /// Fragments of at least `floor`.
        above_floor: usize,
        /// The mass floor of the fit: 3 polygon masses (g).
        floor: f64,
    },
    /// No run of the grid point has a stored time series.
    NoSeries {
        /// Finished runs of the grid point.
        runs: usize,
    },
    /// No sample of the stored series has a positive plate force.
    NoContact {
        /// Stored series of the grid point.
        series: usize,
    },
    /// The impact energy E0 of the runs is not positive.
    E0NotPositive,
    /// The stored series have fewer than two samples each.
    FewSamples,
    /// No (R, theta) of the campaign has a critical point (no velocity collapse).
    NoGroupCriticalPoint,
    /// Too few velocities at or above v_c for the collapse over v0.
    FewVelocities {
        /// The fewest velocities a collapse is fitted on.
        need: usize,
        /// The angle of the collapse (degrees).
        theta: f64,
        /// The largest radius with a critical point at that angle (cm).
        radius: f64,
        /// Its velocities at or above v_c.
        velocities: usize,
    },
    /// Too few radii share a velocity at or above their v_c for the collapse over R.
    FewRadii {
        /// The fewest radii a collapse is fitted on.
        need: usize,
        /// The most radii that share such a velocity.
        most: usize,
    },
    /// The best exponent of a collapse lies on the edge of the scanned range.
    EdgeOfRange {
        /// The best exponent.
        exponent: f64,
        /// The scanned range's lower end.
        lo: f64,
        /// The scanned range's upper end.
        hi: f64,
    },
    /// The spread of the curves against v0 is 0 (no ratio).
    ZeroSpreadV0,
    /// The spread against v_n is missing (no ratio).
    NoSpreadVn(Box<Missing>),
    /// The spread against v0 is missing (no ratio).
    NoSpreadV0(Box<Missing>),
}

impl From<AnalysisError> for Missing {
    fn from(e: AnalysisError) -> Missing {
        Missing::Estimator(e)
    }
}
