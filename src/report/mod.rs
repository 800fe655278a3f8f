//! Reports: everything `shatter report` writes for one campaign, from the store's
//! rows ([`crate::store::campaign_results`]) and the analysis ([`crate::analysis`]):
//! [`fits`] is the model of `fits.json` (rows and notes, serialised), [`reasons`]
//! words why an estimate is missing, [`tables`] renders Markdown and CSV (in the
//! formats of [`format`]), [`figures`] and [`distributions`] draw the SVG plots (with
//! [`crate::chart`]) and crack patterns (with [`pictures`]), [`markdown`] writes
//! `report.md`, [`build`] ties them together into one report and [`write`] picks one
//! report or one per model point; [`model_points`] reports a campaign that sweeps
//! model parameters, point by point; [`vtk`] writes the frames of one run for ParaView
//! and OVITO.

pub(crate) mod build;
pub(crate) mod distributions;
pub(crate) mod error;
pub(crate) mod figures;
pub(crate) mod fits;
pub(crate) mod format;
pub(crate) mod markdown;
pub(crate) mod model_points;
pub mod pictures;
pub(crate) mod reasons;
pub(crate) mod tables;
pub mod vtk;
pub(crate) mod write;

pub use crate::analysis::FitOptions;
pub use build::ReportSummary;
pub use error::ReportError;
pub use format::csv_field;
pub use write::{pictured_runs, write_report};
