//! `shatter report`'s entry: the report of one campaign, as one report or, for a
//! campaign that sweeps model parameters, one per model point with a summary.

use std::path::Path;

use rusqlite::Connection;

use super::build::{load, write_single, ReportSummary};
use super::error::Result;
use super::figures::choose;
use super::model_points::{load_model_points, write_model_report};
use crate::analysis::{fit_all, FitOptions};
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

/// The job keys of the runs whose broken beams and time series the report of campaign
/// `name` pictures (per (R, theta) the lowest seed at the lowest v0, nearest v_c and at
/// the highest v0; of each model point for a campaign that sweeps model parameters),
/// sorted: what a pictured export (`shatter export --pictured`) keeps.
pub fn pictured_runs(
    conn: &Connection,
    name: &str,
    db: &str,
    opts: &FitOptions,
) -> Result<Vec<String>> {
    let swept = swept_keys(conn, name)?;
    let scopes: Vec<Option<Vec<String>>> = if swept.is_empty() {
        vec![None]
    } else {
        load_model_points(conn, name, &swept)?
            .into_iter()
            .map(|p| Some(p.keys))
            .collect()
    };
    let mut keys = Vec::new();
    for scope in &scopes {
        let data = match load(conn, name, db, scope.as_deref()) {
            Ok(d) => d,
            // A model point without a finished run has no report and no picture.
            Err(super::ReportError::NoRuns { .. }) if scope.is_some() => continue,
            Err(e) => return Err(e),
        };
        let fits = fit_all(&data, opts);
        keys.extend(
            choose(&data, &fits)
                .iter()
                .flatten()
                .map(|c| data.runs[c.run].key.clone()),
        );
    }
    keys.sort();
    keys.dedup();
    Ok(keys)
}
