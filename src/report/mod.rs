//! Reports: everything `shatter report` derives from the store for one campaign.
//! [`data`] reads it with SQL, [`fits`] runs the estimators and assembles
//! `fits.json`, [`tables`] renders Markdown and CSV, [`figures`] and
//! [`distributions`] draw the SVG plots (with [`plots`]) and crack patterns (with
//! [`pictures`]), [`markdown`] writes `report.md`, [`build`] ties them together;
//! [`model_points`] reports a campaign that sweeps model parameters, point by point;
//! [`vtk`] writes the frames of one run for ParaView and OVITO.

pub mod build;
pub mod data;
pub mod distributions;
pub mod error;
pub mod figures;
pub mod fits;
pub mod markdown;
pub mod model_points;
pub mod pictures;
pub mod plots;
pub mod tables;
pub mod vtk;

pub use build::{write_report, ReportSummary};
pub use error::ReportError;
pub use fits::FitOptions;
