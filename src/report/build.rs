//! Writing a whole report: load the campaign, run the fits, write `fits.json`, the
//! CSV tables, the figures and `report.md` into one folder, and last [`MANIFEST`],
//! the list of the files written. A new report into the same folder first removes
//! the files that the manifest lists, and nothing else, so that no stale figure
//! outlives a rerun and no file of the user's is touched.

use std::path::{Path, PathBuf};

use rusqlite::Connection;

use super::distributions::{mass_figures, velocity_figures};
use super::error::{write_file, ReportError, Result};
use super::figures::{choose, crack_figures, observable_figures, series_figures, FigureSet};
use super::fits::FitsJson;
use super::markdown::{render, ReportParts};
use super::tables::{
    critical_table, log_fit_table, logistic_table, missing_table, plate_timing_table, points_table,
    scaling_table, tau_table, vn_collapse_matched_table, vn_collapse_table,
};
use crate::analysis::{fit_all, CampaignData, FitOptions, Fits};
use crate::store::campaign_results::{
    campaign_names, load_details, read_campaign, read_grid, read_info, JobTotals,
};

/// The file, in a report's folder, that lists the files the report wrote.
pub const MANIFEST: &str = "manifest.txt";

/// The manifest's first line; the file names follow, one a line.
const MANIFEST_HEAD: &str =
    "# Written by `shatter report`: the files of this report. The next report into this folder removes these files, and only these, before writing its own.";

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

/// The dataset of the jobs `scope` of campaign `name` (all of its jobs for `None`).
/// Errors if the campaign does not exist or has no finished run; `db` names the
/// database in messages.
pub fn load(
    conn: &Connection,
    name: &str,
    db: &str,
    scope: Option<&[String]>,
) -> Result<CampaignData> {
    let Some(info) = read_info(conn, name, db)? else {
        return Err(ReportError::UnknownCampaign {
            name: name.to_string(),
            db: db.to_string(),
            known: campaign_names(conn)?,
        });
    };
    let grid = read_grid(conn, name, scope)?;
    let total = JobTotals::of(&grid);
    if total.done == 0 {
        return Err(ReportError::NoRuns {
            name: name.to_string(),
            jobs: total.jobs,
            pending: total.pending,
            running: total.running,
            failed: total.failed,
        });
    }
    Ok(CampaignData::new(read_campaign(conn, info, grid, scope)?))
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
    let data = load(conn, name, db, scope)?;
    let fits = fit_all(&data, opts);
    let model = FitsJson::new(name, &data, &fits);
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    clear_previous(dir, name)?;
    let mut written = vec!["fits.json".to_string()];
    write_file(&dir.join("fits.json"), &model.to_text())?;

    let all_points: Vec<_> = data.points.iter().collect();
    let points = points_table(
        "points",
        "Seed averages per grid point (mean and standard error)",
        &all_points,
    );
    let missing = missing_table(&data);
    // The fit tables: the rows of fits.json.
    let critical = critical_table(&model.critical_points);
    let logistic = logistic_table(&model.mmax_logistic);
    let nf = log_fit_table("nf_fit", "N_f", &model.nf_fit);
    let damage = log_fit_table("damage_fit", "d", &model.damage_fit);
    let tau = tau_table(&model.tau);
    let scaling = scaling_table(&model.velocity_scaling);
    let vn_collapse = vn_collapse_table(&model.vn_collapse);
    let vn_collapse_matched = vn_collapse_matched_table(&model.vn_collapse_matched);
    let plate_timing = plate_timing_table(&model.plate_timing);
    let tables = [
        &points,
        &missing,
        &critical,
        &logistic,
        &nf,
        &damage,
        &tau,
        &scaling,
        &vn_collapse,
        &vn_collapse_matched,
        &plate_timing,
    ];
    for t in tables {
        let file = format!("{}.csv", t.name);
        write_file(&dir.join(&file), &t.to_csv())?;
        written.push(file);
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
        notes: &model.notes,
        missing: &missing,
        critical: &critical,
        logistic: &logistic,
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
    written.push("report.md".into());
    written.extend(set.made.iter().map(|f| f.file.clone()));
    write_manifest(dir, &written)?;
    let summary = ReportSummary {
        dir: dir.to_path_buf(),
        runs: data.runs.len(),
        incomplete_points: missing.rows.len(),
        figures: set.made.len(),
        missing_figures: set.missing.len(),
        notes: model.notes.len(),
        tables: tables.len(),
    };
    Ok((summary, data, fits))
}

/// Writes [`MANIFEST`] listing `files` (sorted, once each).
pub(crate) fn write_manifest(dir: &Path, files: &[String]) -> Result<()> {
    let mut names: Vec<&str> = files.iter().map(String::as_str).collect();
    names.sort_unstable();
    names.dedup();
    let mut text = format!("{MANIFEST_HEAD}\n");
    for name in names {
        text.push_str(name);
        text.push('\n');
    }
    write_file(&dir.join(MANIFEST), &text)
}

/// The files an earlier report in `dir` wrote: those its [`MANIFEST`] lists. A report
/// of this campaign from before manifests (a `fits.json` naming it, no manifest)
/// counts as having written the CSV and SVG files its `report.md` names. Only plain
/// file names in `dir` count (no paths, no hidden files).
fn previous_files(dir: &Path, name: &str) -> Vec<PathBuf> {
    let plain = |f: &str| {
        !f.is_empty()
            && !f.starts_with('.')
            && !f.contains(['/', '\\'])
            && Path::new(f).file_name().is_some_and(|n| n == f)
    };
    let listed: Vec<String> = if let Ok(text) = std::fs::read_to_string(dir.join(MANIFEST)) {
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.trim().to_string())
            .collect()
    } else {
        let Ok(fits) = std::fs::read_to_string(dir.join("fits.json")) else {
            return Vec::new();
        };
        let ours = serde_json::from_str::<serde_json::Value>(&fits)
            .ok()
            .is_some_and(|v| v["campaign"].as_str() == Some(name));
        let md = std::fs::read_to_string(dir.join("report.md")).unwrap_or_default();
        if !ours {
            return Vec::new();
        }
        md.split(|c: char| !(c.is_alphanumeric() || matches!(c, '_' | '-' | '.')))
            .filter(|w| w.ends_with(".svg") || w.ends_with(".csv"))
            .map(String::from)
            .collect()
    };
    let mut out: Vec<PathBuf> = listed
        .iter()
        .filter(|f| plain(f))
        .map(|f| dir.join(f))
        .collect();
    out.sort();
    out.dedup();
    out
}

/// Removes the files an earlier report wrote into `dir` ([`previous_files`]), so that
/// no stale figure outlives a rerun. Nothing else in `dir` is touched.
pub(crate) fn clear_previous(dir: &Path, name: &str) -> Result<()> {
    for path in previous_files(dir, name) {
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => {
                return Err(ReportError::Io {
                    path: path.display().to_string(),
                    source,
                })
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::campaign_results::testdb::{empty, insert, FakeRun};

    #[test]
    fn unknown_and_empty_campaigns_are_errors() {
        let conn = empty();
        let run = FakeRun {
            radius: 3.0,
            theta: 90.0,
            v0: 100.0,
            seed: 1,
            m_max: 1.0,
            m_2nd: 1.0,
            n_fragments: 3,
            damage: 0.1,
            plate_force: 1.0,
            fragments: vec![(1.0, 0.0, 1.0)],
        };
        insert(&conn, "empty", &[], &[run]);
        let e = load(&conn, "nope", "mem", None).unwrap_err().to_string();
        assert!(
            e.contains("no campaign named `nope`") && e.contains("empty"),
            "{e}"
        );
        let e = load(&conn, "empty", "mem", None).unwrap_err().to_string();
        assert!(
            e.contains("no finished runs") && e.contains("1 pending"),
            "{e}"
        );
    }

    #[test]
    fn only_the_files_of_the_manifest_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        for f in [
            "old.svg",
            "points.csv",
            "important.csv",
            "mine.svg",
            "notes.md",
        ] {
            std::fs::write(d.join(f), "x").unwrap();
        }
        let outside = tempfile::tempdir().unwrap();
        std::fs::write(outside.path().join("victim.csv"), "x").unwrap();
        let escape = format!("{}/victim.csv", outside.path().display());
        write_manifest(
            d,
            &[
                "old.svg".into(),
                "points.csv".into(),
                "gone.svg".into(),
                "../victim.csv".into(),
                escape,
            ],
        )
        .unwrap();
        clear_previous(d, "any").unwrap();
        assert!(!d.join("old.svg").exists());
        assert!(!d.join("points.csv").exists());
        for f in ["important.csv", "mine.svg", "notes.md"] {
            assert!(d.join(f).exists(), "{f} removed");
        }
        assert!(
            outside.path().join("victim.csv").exists(),
            "left the folder"
        );
    }

    #[test]
    fn a_report_without_manifest_loses_only_the_files_it_names() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("fits.json"), r#"{"campaign": "c"}"#).unwrap();
        std::fs::write(
            d.join("report.md"),
            "![m](masses_vs_vn_R10.svg)\nCSV: `points.csv`\n",
        )
        .unwrap();
        for f in ["masses_vs_vn_R10.svg", "points.csv", "important.csv"] {
            std::fs::write(d.join(f), "x").unwrap();
        }
        clear_previous(d, "other").unwrap();
        assert!(d.join("points.csv").exists(), "another campaign's folder");
        clear_previous(d, "c").unwrap();
        assert!(!d.join("masses_vs_vn_R10.svg").exists());
        assert!(!d.join("points.csv").exists());
        assert!(d.join("important.csv").exists());
    }
}
