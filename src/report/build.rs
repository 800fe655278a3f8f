//! Writing a whole report: load the campaign, run the fits, write `fits.json`, the
//! CSV tables, the figures and `report.md` into one folder.

use std::path::{Path, PathBuf};

use rusqlite::Connection;

use super::data::{load_details, load_scoped, swept_keys, CampaignData};
use super::distributions::{mass_figures, velocity_figures};
use super::error::{write_file, ReportError, Result};
use super::figures::{choose, crack_figures, observable_figures, series_figures, FigureSet};
use super::fits::{fit_all, to_json, FitOptions, Fits, GroupFits};
use super::markdown::{render, ReportParts};
use super::model_points::write_model_report;
use super::tables::{
    critical_table, log_fit_table, missing_table, plate_timing_table, points_table, scaling_table,
    tau_table, vn_collapse_matched_table, vn_collapse_table,
};

/// What a written report holds.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportSummary {
    /// The folder written.
    pub dir: PathBuf,
    /// Finished runs used.
    pub runs: usize,
    /// Grid points lacking runs.
    pub incomplete_points: usize,
    /// Figures written.
    pub figures: usize,
    /// Figures that could not be drawn.
    pub missing_figures: usize,
    /// Estimates that could not be made (`notes` of `fits.json`).
    pub notes: usize,
    /// CSV files written.
    pub tables: usize,
}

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

/// Writes the report of the jobs `scope` of campaign `name` (all of them for `None`)
/// into `dir`; returns what it wrote with the data and fits it was made of.
pub fn write_single(
    conn: &Connection,
    name: &str,
    db: &str,
    dir: &Path,
    opts: &FitOptions,
    scope: Option<&[String]>,
) -> Result<(ReportSummary, CampaignData, Fits)> {
    let data = load_scoped(conn, name, db, scope)?;
    let fits = fit_all(&data, opts);
    let json = to_json(name, &data, &fits);
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    clear_previous(dir, name)?;
    let pretty = serde_json::to_string_pretty(&json).unwrap_or_else(|_| json.to_string());
    write_file(&dir.join("fits.json"), &(pretty + "\n"))?;

    let all_points: Vec<_> = data.points.iter().collect();
    let points = points_table(
        "points",
        "Seed averages per grid point (mean and standard error)",
        &all_points,
    );
    let missing = missing_table(&data);
    let critical = critical_table(&fits);
    let nf = log_fit_table("nf_fit", "N_f", &fits, |g: &GroupFits| &g.nf);
    let damage = log_fit_table("damage_fit", "d", &fits, |g: &GroupFits| &g.damage);
    let tau = tau_table(&fits);
    let scaling = scaling_table(&fits);
    let vn_collapse = vn_collapse_table(&fits);
    let vn_collapse_matched = vn_collapse_matched_table(&fits);
    let plate_timing = plate_timing_table(&fits);
    let tables = [
        &points,
        &missing,
        &critical,
        &nf,
        &damage,
        &tau,
        &scaling,
        &vn_collapse,
        &vn_collapse_matched,
        &plate_timing,
    ];
    for t in tables {
        write_file(&dir.join(format!("{}.csv", t.name)), &t.to_csv())?;
    }

    let chosen = choose(&data, &fits);
    let keys: Vec<String> = chosen
        .iter()
        .flatten()
        .map(|c| data.runs[c.run].key.clone())
        .collect();
    let details = load_details(conn, &keys)?;
    let mut set = FigureSet::new(dir);
    observable_figures(&mut set, &data, &fits)?;
    mass_figures(&mut set, &data, &fits)?;
    velocity_figures(&mut set, &data, &fits)?;
    series_figures(&mut set, &data, &fits, &chosen, &details)?;
    crack_figures(&mut set, &data, &fits, &chosen, &details)?;

    let md = render(&ReportParts {
        data: &data,
        fits: &fits,
        json: &json,
        missing: &missing,
        critical: &critical,
        nf: &nf,
        damage: &damage,
        tau: &tau,
        scaling: &scaling,
        vn_collapse: &vn_collapse,
        vn_collapse_matched: &vn_collapse_matched,
        plate_timing: &plate_timing,
        figures: &set.made,
        missing_figures: &set.missing,
        db,
    });
    write_file(&dir.join("report.md"), &md)?;
    let summary = ReportSummary {
        dir: dir.to_path_buf(),
        runs: data.runs.len(),
        incomplete_points: missing.rows.len(),
        figures: set.made.len(),
        missing_figures: set.missing.len(),
        notes: json["notes"].as_array().map_or(0, Vec::len),
        tables: tables.len(),
    };
    Ok((summary, data, fits))
}

/// Removes the SVG and CSV files of an earlier report of the same campaign in `dir`
/// (recognised by its `fits.json`), so that no stale figure outlives a rerun. Other
/// folders are left alone.
fn clear_previous(dir: &Path, name: &str) -> Result<()> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| ReportError::Io { path, source }
    };
    let Ok(text) = std::fs::read_to_string(dir.join("fits.json")) else {
        return Ok(());
    };
    let ours = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .is_some_and(|v| v["campaign"].as_str() == Some(name));
    if !ours {
        return Ok(());
    }
    for entry in std::fs::read_dir(dir).map_err(io(dir))? {
        let path = entry.map_err(io(dir))?.path();
        let ext = path.extension().and_then(|e| e.to_str());
        if path.is_file() && matches!(ext, Some("svg" | "csv")) {
            std::fs::remove_file(&path).map_err(io(&path))?;
        }
    }
    Ok(())
}
