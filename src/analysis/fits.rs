//! Every fit of a campaign, from its dataset: per (R, theta) group
//! ([`super::group_fits`]) the critical points, the N_f and d fits and tau; across the
//! campaign the velocity scaling ([`super::scaling`]), the collapse onto v_n over the
//! angles ([`super::vn_collapse`]) and the plate timing per grid point
//! ([`super::plate_timing`]). An estimate that cannot be made is kept as its reason
//! ([`super::Missing`]).

use super::dataset::{groups, CampaignData};
use super::fit_options::FitOptions;
use super::group_fits::{fit_group, GroupFits};
use super::plate_timing::{plate_timing, PlateTiming};
use super::scaling::{fit_scaling, Scaling};
use super::vn_collapse::{vn_collapse, vn_collapse_matched, MatchedCollapse, VnCollapse};

/// Every fit of a campaign.
#[derive(Debug, Clone)]
pub struct Fits {
    /// Per (R, theta), ordered by R, then theta descending.
    pub groups: Vec<GroupFits>,
    /// The velocity scaling.
    pub scaling: Scaling,
    /// The collapse onto v_n, per radius with two or more angles and observable.
    pub vn_collapse: Vec<VnCollapse>,
    /// The same over the seeds that every grid point of the radius has.
    pub vn_collapse_matched: Vec<MatchedCollapse>,
    /// Plate force and kinetic-energy timing per grid point.
    pub plate_timing: Vec<PlateTiming>,
}

/// Runs every estimator on `data`.
pub fn fit_all(data: &CampaignData, opts: &FitOptions) -> Fits {
    let groups: Vec<GroupFits> = groups(&data.runs)
        .into_iter()
        .map(|(radius, theta, idx)| fit_group(data, radius, theta, idx, opts))
        .collect();
    let scaling = fit_scaling(data, &groups, opts);
    Fits {
        groups,
        scaling,
        vn_collapse: vn_collapse(&data.points),
        vn_collapse_matched: vn_collapse_matched(&data.runs),
        plate_timing: plate_timing(data),
    }
}
