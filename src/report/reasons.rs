//! The words of a missing estimate: why the analysis could not make it
//! ([`Missing`]), as the report prints it in `fits.json`'s notes and in the tables'
//! note columns.

use std::fmt;

use super::format::{count, fmt_num};
use crate::analysis::Missing;

impl fmt::Display for Missing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Missing::Estimator(e) => write!(f, "{e}"),
            Missing::NoCriticalPoint => write!(f, "no criterion located the critical point"),
            Missing::Tau {
                error,
                fragments,
                runs,
                above_floor,
                floor,
            } => write!(
                f,
                "{error} ({} pooled from {}, {above_floor} of at least 3 polygon masses = {} g)",
                count(*fragments, "fragment", "fragments"),
                count(*runs, "run", "runs"),
                fmt_num(*floor)
            ),
            Missing::NoSeries { runs } => {
                if *runs == 1 {
                    write!(f, "the one run has no stored time series")
                } else {
                    write!(f, "none of the {runs} runs has a stored time series")
                }
            }
            Missing::NoContact { series } => write!(
                f,
                "no sample of the {series} stored series has a positive plate force"
            ),
            Missing::E0NotPositive => write!(f, "E0 is not positive"),
            Missing::FewSamples => write!(f, "fewer than two samples per series"),
            Missing::NoGroupCriticalPoint => write!(f, "no (R, theta) has a critical point"),
            Missing::FewVelocities {
                need,
                theta,
                radius,
                velocities,
            } => write!(
                f,
                "fewer than {need} velocities at or above v_c at theta = {theta} deg \
                 (largest R: {radius} cm, {velocities} velocities)"
            ),
            Missing::FewRadii { need, most } => write!(
                f,
                "needs {need} radii with a critical point and a common velocity at or above \
                 all their v_c (at most {most} here)"
            ),
            Missing::EdgeOfRange { exponent, lo, hi } => write!(
                f,
                "the best exponent ({}) is on the edge of the scanned range [{lo}, {hi}]: the \
                 distributions do not collapse",
                fmt_num(*exponent)
            ),
            Missing::ZeroSpreadV0 => write!(f, "the spread against v0 is 0"),
            Missing::NoSpreadVn(e) => write!(f, "no spread against v_n: {e}"),
            Missing::NoSpreadV0(e) => write!(f, "no spread against v0: {e}"),
        }
    }
}
