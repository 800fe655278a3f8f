//! `shatter`: fragmentation experiments with a bonded Voronoi-polygon disc hitting a
//! frictionless plate (Behera, Kun, McNamara & Herrmann 2005).
//!
//! Data flows one way: [`campaign`] expands a spec into jobs; [`runner`] runs them on a
//! worker pool with the [`sim`] simulator and hands results to [`store`] (SQLite);
//! `analysis` (internal) estimates from what the store holds; [`report`] writes tables, fits and
//! plots (drawn with the small internal chart library `chart`); [`verify`] compares stored
//! jobs with reruns; [`serve`] shows the store in a browser, read-only. The command
//! line lives in the binary (`src/main.rs`, `src/cli/`), the only place that talks to
//! the user, and uses this library's public API like any other program.

pub(crate) mod analysis;
pub mod campaign;
pub(crate) mod chart;
pub mod report;
/// Adaptive refinement of a sweep (`shatter refine`): where each criterion's
/// critical point lies on a campaign's grid and which velocities to add there. The
/// planning lives in the internal `analysis` layer; this is its public face.
pub mod refine {
    pub use crate::analysis::refine::*;
    pub use crate::analysis::{CampaignData, CriticalMethod, FitOptions};
    pub use crate::report::build::load;
    pub use crate::report::model_points::{load_model_points, ModelPoint};
}
pub mod runner;
pub mod serve;
pub mod sim;
pub mod store;
pub mod verify;

/// Crate version and git commit (when built from a checkout), recorded with every job.
pub fn code_version() -> String {
    let commit = env!("SHATTER_GIT_COMMIT");
    if commit.is_empty() {
        env!("CARGO_PKG_VERSION").to_string()
    } else {
        format!("{}+{}", env!("CARGO_PKG_VERSION"), commit)
    }
}
