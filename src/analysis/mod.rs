//! Fits and estimators over stored results. The estimators (critical point, log-fits,
//! power-law exponent, velocity-distribution collapse, the spread of curves over
//! impact angles) work on plain slices and structs; the campaign analysis configures
//! them over the dataset of a campaign ([`dataset`], [`seeds`]): the fits of each
//! (R, theta) group ([`group_fits`]), the velocity scaling ([`scaling`]), the collapse
//! onto v_n ([`vn_collapse`]) and the plate timing ([`plate_timing`]), all gathered in
//! [`Fits`]; [`refine`] chooses the velocities that adaptive refinement adds. Why an estimate is missing is a typed reason ([`Missing`]); the report
//! words it. Pure computation: no SQL, no files; every estimate carries an
//! uncertainty and all randomness is seeded.

pub mod collapse;
pub mod critical;
pub mod curves;
pub mod dataset;
pub mod error;
pub mod fit_options;
pub mod fits;
pub mod group_fits;
pub mod logfit;
pub mod logistic;
pub mod missing;
pub mod optimize;
pub mod plate_timing;
pub mod powerlaw;
#[cfg(test)]
mod powerlaw_crosscheck;
pub mod refine;
pub mod scaling;
pub mod seeds;
pub mod stats;
pub mod vn_collapse;

pub use critical::{
    critical_point, CriticalMethod, CriticalPoint, CriticalRun, CriticalSpeed, LocateOptions,
};
pub use dataset::{by_velocity, CampaignData};
pub use fit_options::FitOptions;
pub use fits::{fit_all, Fits};
pub use group_fits::{GroupFits, TauAt};
pub use logfit::{LogLinearFit, SideFit};
pub use missing::{Estimate, Missing};
pub use plate_timing::PlateTiming;
pub use scaling::{collapse_of, CollapseFit};
pub use seeds::{PointStats, Stat};
pub use stats::Summary;
pub use vn_collapse::VnCollapse;
