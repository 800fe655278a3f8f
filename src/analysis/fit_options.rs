//! The sizes of the resampling of a campaign's fits (the report's speed knob) and the
//! velocity at which the collapse over R is sought.

/// Sizes of the resampling of the estimators (the report's speed knob).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Bootstrap replicates of the critical point (default: 200).
    pub critical_bootstrap: usize,
    /// Goodness-of-fit replicates of the tau MLE at the critical velocity (default:
    /// 100); above it 0 (no p-value) to keep the report fast.
    pub gof_replicates: usize,
    /// Bootstrap replicates of the velocity collapse (default: 40).
    pub collapse_bootstrap: usize,
    /// The velocity at which gamma and lambda2 are sought over R (cm/s; default:
    /// 400, the paper's): the common velocity nearest it is used.
    pub radius_scaling_v0: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            critical_bootstrap: 200,
            gof_replicates: 100,
            collapse_bootstrap: 40,
            radius_scaling_v0: 400.0,
        }
    }
}
