//! `shatter report`'s entry: the report of one campaign, as one report or, for a
//! campaign that sweeps model parameters, one per model point with a summary.

use std::path::Path;

use rusqlite::Connection;

use super::build::{write_single, ReportSummary};
use super::error::Result;
use super::model_points::write_model_report;
use crate::analysis::FitOptions;
use crate::store::campaign_results::swept_keys;

/// Writes the report of campaign `name` from `conn` into `dir` (created if needed).
/// `db` names the database in the report.
/// A campaign that sweeps model parameters gets a report per model point, each in
/// a folder of its own, and a summary ([`write_model_report`]).
pub fn write_report(
    conn: &Connection,
    name: &str,
    db: &str,
    dir: &Path,
    opts: &FitOptions,
) -> Result<ReportSummary> {
    let swept = swept_keys(conn, name)?;
    if !swept.is_empty() {
        return write_model_report(conn, name, db, dir, opts, &swept);
    }
    write_single(conn, name, db, dir, opts, None).map(|(summary, _, _)| summary)
}
