//! The report of a campaign that sweeps model parameters: one full report per model
//! point (the jobs that share the values of the swept keys) in a folder of its own,
//! and a summary that sets the points side by side: `model_points.csv` with a column
//! per swept key (the three critical points and their spread, the critical specific
//! energy, tau at v_c by both estimators with the fragments in each fit, the mass
//! fraction in fragments of 3 to 100 polygons at v_c, the crack picture at v_c), and
//! plots of the observables against v0 with one curve per model point.

use std::fmt::Write;
use std::path::Path;

use std::collections::BTreeMap;

use serde::Serialize;
use serde_json::Value;

use super::build::{clear_previous, write_manifest, write_single, ReportSummary};
use rusqlite::Connection;

use super::error::{write_file, ReportError, Result};
use super::figures::{crack_file_name, nearest_critical_run, tag, theta_label};
use super::format::{fmt_num, fmt_short};
use super::tables::{Cell, Column, Table};
use crate::analysis::CriticalMethod;
use crate::analysis::{CampaignData, FitOptions, Fits, GroupFits, PointStats, Stat, TauAt};
use crate::chart::{write_svg, Plot, PlotPoint, Series, SeriesStyle};
use crate::store::campaign_results::{read_grid, read_job_params, JobTotals};

/// One model point of a campaign that sweeps model parameters: the values of the
/// swept keys and the jobs that have them.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelPoint {
    /// The swept keys and their values at this point, in key order.
    pub values: Vec<(String, serde_json::Value)>,
    /// Job keys of the campaign at this point.
    pub keys: Vec<String>,
}

/// The model points of campaign `name` over the keys `swept`: its jobs grouped by
/// their values of those keys (read from `params_json`), ordered by the values
/// (numbers ascending, others as text).
pub fn load_model_points(
    conn: &Connection,
    name: &str,
    swept: &[String],
) -> Result<Vec<ModelPoint>> {
    let mut points: Vec<ModelPoint> = Vec::new();
    for (key, text) in read_job_params(conn, name)? {
        let params: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| ReportError::Params {
                key: key.clone(),
                reason: e.to_string(),
            })?;
        let values: Vec<(String, serde_json::Value)> = swept
            .iter()
            .map(|k| (k.clone(), params[k.as_str()].clone()))
            .collect();
        match points.iter_mut().find(|p| p.values == values) {
            Some(p) => p.keys.push(key),
            None => points.push(ModelPoint {
                values,
                keys: vec![key],
            }),
        }
    }
    let order = |a: &serde_json::Value, b: &serde_json::Value| match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x.total_cmp(&y),
        _ => a.to_string().cmp(&b.to_string()),
    };
    points.sort_by(|a, b| {
        a.values
            .iter()
            .zip(&b.values)
            .map(|((_, x), (_, y))| order(x, y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    Ok(points)
}

/// Smallest and largest fragment, in polygon masses, of the "intermediate" mass
/// fraction.
const INTERMEDIATE: (f64, f64) = (3.0, 100.0);

/// The text of a swept value (strings without quotes).
fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The swept values of a model point as `key{eq}value`, joined by `sep`.
fn joined(point: &ModelPoint, eq: &str, sep: &str) -> String {
    point
        .values
        .iter()
        .map(|(k, v)| format!("{k}{eq}{}", value_text(v)))
        .collect::<Vec<_>>()
        .join(sep)
}

/// The folder of a model point: `key=value` of every swept key, joined by `_`.
pub fn point_dir(point: &ModelPoint) -> String {
    joined(point, "=", "_")
}

/// The label of a model point in legends: `key = value, ...`.
fn point_label(point: &ModelPoint) -> String {
    joined(point, " = ", ", ")
}

/// The mean over the runs at `v0` of `group` of the mass fraction in fragments of
/// 3 to 100 polygon masses (each run's own m_tot / N_polygons).
fn intermediate_fraction(data: &CampaignData, group: &GroupFits, v0: f64) -> Option<f64> {
    let fractions: Vec<f64> = group
        .runs
        .iter()
        .filter(|&&i| data.runs[i].v0 == v0)
        .map(|&i| {
            let run = &data.runs[i];
            let unit = run.unit_mass();
            let inside: f64 = data.fragments[i]
                .mass
                .iter()
                .filter(|&&m| m >= INTERMEDIATE.0 * unit && m <= INTERMEDIATE.1 * unit)
                .sum();
            inside / run.m_total
        })
        .collect();
    (!fractions.is_empty()).then(|| fractions.iter().sum::<f64>() / fractions.len() as f64)
}

/// One row of the summary: a model point at one (R, theta).
struct Row<'a> {
    point: &'a ModelPoint,
    dir: String,
    data: &'a CampaignData,
    group: &'a GroupFits,
}

impl Row<'_> {
    fn critical(&self, m: CriticalMethod) -> Option<(f64, f64, f64, f64)> {
        self.group
            .critical
            .iter()
            .find(|(k, _)| *k == m)
            .and_then(|(_, e)| e.as_ref().ok())
            .map(|c| {
                (
                    c.v0_c,
                    c.v0_c_err,
                    c.specific_energy_c,
                    c.specific_energy_c_err,
                )
            })
    }

    /// (max - min) / mean of the three critical velocities, if all three are located.
    fn spread(&self) -> Option<f64> {
        let v: Vec<f64> = CriticalMethod::ALL
            .iter()
            .filter_map(|&m| self.critical(m).map(|c| c.0))
            .collect();
        (v.len() == 3).then(|| {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (hi - lo) / (v.iter().sum::<f64>() / 3.0)
        })
    }

    /// tau at the grid velocity nearest the primary critical point.
    fn tau(&self) -> Option<&TauAt> {
        self.group.tau.iter().find(|t| t.at_critical)
    }

    /// The least-squares tau at v_c: (tau, error, fragments in the fit, bins).
    fn tau_ls(&self) -> Option<(f64, f64, usize, usize)> {
        let f = self.tau()?.ls.as_ref().ok()?;
        Some((f.tau, f.tau_err, f.n_in_range, f.bins_used))
    }

    /// The maximum-likelihood tau at v_c: (tau, error, fragments in the tail, m_min).
    fn tau_mle(&self) -> Option<(f64, f64, usize, f64)> {
        let f = self.tau()?.mle.as_ref().ok()?;
        Some((f.tau, f.tau_err, f.n_tail, f.m_min))
    }

    /// The mass fraction in fragments of 3 to 100 polygons at v_c.
    fn fraction(&self) -> Option<f64> {
        intermediate_fraction(self.data, self.group, self.tau()?.v0)
    }

    /// The row's entry in the summary's `fits.json`.
    fn json(&self) -> PointJson {
        PointJson {
            model: self.point.values.iter().cloned().collect(),
            dir: self.dir.clone(),
            radius: self.group.radius,
            theta: self.group.theta,
            runs: self.group.runs.len(),
            critical: CriticalMethod::ALL
                .iter()
                .map(|&m| {
                    let c = self.critical(m).map(|(v, e, se, see)| CriticalJson {
                        v0_c: v,
                        v0_c_err: e,
                        specific_energy_c: se,
                        specific_energy_c_err: see,
                    });
                    (m.name(), c)
                })
                .collect(),
            spread: self.spread(),
            tau_v0: self.tau().map(|t| t.v0),
            tau_ls: self.tau_ls().map(|(tau, tau_err, n, bins)| TauLsJson {
                tau,
                tau_err,
                n,
                bins,
            }),
            tau_mle: self
                .tau_mle()
                .map(|(tau, tau_err, n_tail, m_min)| TauMleJson {
                    tau,
                    tau_err,
                    n_tail,
                    m_min,
                }),
            intermediate_fraction: self.fraction(),
            crack_picture: self.crack_picture(),
        }
    }

    /// The sub-report's crack picture of the run nearest the primary v_c.
    fn crack_picture(&self) -> Option<String> {
        let run = nearest_critical_run(self.data, self.group)?;
        let r = &self.data.runs[run];
        Some(format!(
            "{}/{}",
            self.dir,
            crack_file_name(self.group.radius, self.group.theta, r.v0, r.seed)
        ))
    }
}

/// The summary's `fits.json` (non-finite numbers `null`, keys sorted).
#[derive(Debug, Serialize)]
struct SummaryJson {
    /// The campaign.
    campaign: String,
    /// The swept model keys.
    swept: Vec<String>,
    /// One entry per model point and (R, theta).
    points: Vec<PointJson>,
    /// The folders of the model points without finished runs.
    without_runs: Vec<String>,
}

/// A model point at one (R, theta) in the summary's `fits.json`.
#[derive(Debug, Serialize)]
struct PointJson {
    /// The swept keys and their values.
    model: serde_json::Map<String, Value>,
    /// The sub-report's folder.
    dir: String,
    /// Disc radius R (cm).
    radius: f64,
    /// Impact angle (degrees).
    theta: f64,
    /// Runs of the (R, theta).
    runs: usize,
    /// The critical point by each criterion (`null`: not located).
    critical: BTreeMap<&'static str, Option<CriticalJson>>,
    /// (max - min) / mean of the three critical velocities.
    spread: Option<f64>,
    /// The grid velocity of tau (cm/s).
    tau_v0: Option<f64>,
    /// Least-squares tau there.
    tau_ls: Option<TauLsJson>,
    /// Maximum-likelihood tau there.
    tau_mle: Option<TauMleJson>,
    /// The mass fraction in fragments of 3 to 100 polygons there.
    intermediate_fraction: Option<f64>,
    /// The crack picture there, relative to the summary.
    crack_picture: Option<String>,
}

/// One critical point (cm/s; erg/g).
#[derive(Debug, Serialize)]
struct CriticalJson {
    v0_c: f64,
    v0_c_err: f64,
    specific_energy_c: f64,
    specific_energy_c_err: f64,
}

/// Least-squares tau: the exponent, its error, fragments in the fit, bins.
#[derive(Debug, Serialize)]
struct TauLsJson {
    tau: f64,
    tau_err: f64,
    n: usize,
    bins: usize,
}

/// Maximum-likelihood tau: the exponent, its error, fragments in the tail, m_min (g).
#[derive(Debug, Serialize)]
struct TauMleJson {
    tau: f64,
    tau_err: f64,
    n_tail: usize,
    m_min: f64,
}

fn summary_table(swept: &[String], rows: &[Row]) -> Table {
    let mut columns: Vec<Column> = swept.iter().map(|k| Column::new(k, "")).collect();
    columns.extend([
        Column::new("R", "cm"),
        Column::new("theta", "deg"),
        Column::new("runs", ""),
        Column::est("v0_c m_2nd peak", "cm/s"),
        Column::est("v0_c M2/M1 peak", "cm/s"),
        Column::est("v0_c m_max inflection", "cm/s"),
        Column::new("spread", "%"),
        Column::est("E0/m_tot at m_max inflection", "erg/g"),
        Column::new("tau v0", "cm/s"),
        Column::est("tau LS", ""),
        Column::new("LS n", ""),
        Column::est("tau MLE", ""),
        Column::new("MLE n", ""),
        Column::new("3-100 polygon mass fraction", ""),
        Column::new("crack picture at v_c", ""),
    ]);
    let mut t = Table::new(
        "model_points",
        "Model points side by side (tau and the mass fraction at the grid velocity nearest the primary v_c)",
        columns,
    );
    for row in rows {
        let mut cells: Vec<Cell> = row
            .point
            .values
            .iter()
            .map(|(_, v)| match v.as_f64() {
                Some(x) if v.is_number() => Cell::Exact(x),
                _ => Cell::Text(value_text(v)),
            })
            .collect();
        let est = |c: Option<(f64, f64)>| match c {
            Some((v, e)) => Cell::Est(v, e.is_finite().then_some(e)),
            None => Cell::Missing,
        };
        cells.extend([
            Cell::Exact(row.group.radius),
            Cell::Exact(row.group.theta),
            Cell::Int(row.group.runs.len() as i64),
            est(row
                .critical(CriticalMethod::SecondLargestPeak)
                .map(|c| (c.0, c.1))),
            est(row
                .critical(CriticalMethod::AverageMassPeak)
                .map(|c| (c.0, c.1))),
            est(row
                .critical(CriticalMethod::LargestInflection)
                .map(|c| (c.0, c.1))),
            row.spread().map_or(Cell::Missing, |s| Cell::Num(100.0 * s)),
            est(row
                .critical(CriticalMethod::LargestInflection)
                .map(|c| (c.2, c.3))),
            row.tau().map_or(Cell::Missing, |t| Cell::Exact(t.v0)),
            est(row.tau_ls().map(|f| (f.0, f.1))),
            row.tau_ls()
                .map_or(Cell::Missing, |f| Cell::Int(f.2 as i64)),
            est(row.tau_mle().map(|f| (f.0, f.1))),
            row.tau_mle()
                .map_or(Cell::Missing, |f| Cell::Int(f.2 as i64)),
            row.fraction().map_or(Cell::Missing, Cell::Num),
            row.crack_picture().map_or(Cell::Missing, Cell::Text),
        ]);
        t.rows.push(cells);
    }
    t
}

/// The distinct (R, theta) of `rows`: radius ascending, angle descending.
fn groups_of(rows: &[Row]) -> Vec<(f64, f64)> {
    let mut groups: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.group.radius, r.group.theta))
        .collect();
    groups.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.total_cmp(&a.1)));
    groups.dedup();
    groups
}

/// The seed means of one observable against v0 at (R, theta), as plot points.
fn curve(
    data: &CampaignData,
    radius: f64,
    theta: f64,
    y: fn(&PointStats) -> Stat,
) -> Vec<PlotPoint> {
    data.points
        .iter()
        .filter(|p| p.radius == radius && p.theta == theta)
        .map(|p| {
            let s = y(p);
            match s.se {
                Some(e) => PlotPoint::with_err(p.v0, s.mean, e),
                None => PlotPoint::new(p.v0, s.mean),
            }
        })
        .collect()
}

/// Writes the report of campaign `name`, which sweeps the model keys `swept`, into
/// `dir`: a sub-report per model point and the summary.
pub fn write_model_report(
    conn: &rusqlite::Connection,
    name: &str,
    db: &str,
    dir: &Path,
    opts: &FitOptions,
    swept: &[String],
) -> Result<ReportSummary> {
    let points = load_model_points(conn, name, swept)?;
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    clear_previous(dir, name)?;
    let mut done = Vec::new();
    let mut skipped = Vec::new();
    let mut total = ReportSummary {
        dir: dir.to_path_buf(),
        runs: 0,
        incomplete_points: 0,
        figures: 0,
        missing_figures: 0,
        notes: 0,
        tables: 0,
    };
    for point in &points {
        let sub = point_dir(point);
        match write_single(conn, name, db, &dir.join(&sub), opts, Some(&point.keys)) {
            Ok((s, data, fits)) => {
                total.runs += s.runs;
                total.incomplete_points += s.incomplete_points;
                total.figures += s.figures;
                total.missing_figures += s.missing_figures;
                total.notes += s.notes;
                total.tables += s.tables;
                done.push((point, sub, data, fits));
            }
            Err(ReportError::NoRuns { .. }) => skipped.push(point),
            Err(e) => return Err(e),
        }
    }
    if done.is_empty() {
        let total = JobTotals::of(&read_grid(conn, name, None)?);
        return Err(ReportError::NoRuns {
            name: name.to_string(),
            jobs: total.jobs,
            pending: total.pending,
            running: total.running,
            failed: total.failed,
        });
    }
    let rows: Vec<Row> = done
        .iter()
        .flat_map(
            |(point, sub, data, fits): &(&ModelPoint, String, CampaignData, Fits)| {
                fits.groups.iter().map(move |group| Row {
                    point,
                    dir: sub.clone(),
                    data,
                    group,
                })
            },
        )
        .collect();
    let table = summary_table(swept, &rows);
    write_file(&dir.join("model_points.csv"), &table.to_csv())?;
    total.tables += 1;
    let json = serde_json::to_value(SummaryJson {
        campaign: name.to_string(),
        swept: swept.to_vec(),
        points: rows.iter().map(Row::json).collect(),
        without_runs: skipped.iter().map(|p| point_dir(p)).collect(),
    })
    .expect("the summary serialises: plain numbers and strings");
    let pretty = serde_json::to_string_pretty(&json).unwrap_or_else(|_| json.to_string());
    write_file(&dir.join("fits.json"), &(pretty + "\n"))?;

    // One plot per observable and (R, theta), a curve per model point.
    let groups = groups_of(&rows);
    type Obs = (
        &'static str,
        &'static str,
        &'static str,
        fn(&PointStats) -> Stat,
    );
    let observables: [Obs; 4] = [
        ("m_max", "m_max / m_tot", "Largest fragment", |p| p.m_max),
        ("m_2nd", "m_2nd / m_tot", "Second-largest fragment", |p| {
            p.m_2nd
        }),
        ("m2m1", "(M2/M1) / m_tot", "Average fragment mass", |p| {
            p.m_avg
        }),
        ("nf", "N_f", "Number of fragments", |p| p.n_fragments),
    ];
    let mut figures = Vec::new();
    for &(radius, theta) in &groups {
        for (stem, y_label, what, y) in observables {
            let mut plot = Plot::new(
                format!(
                    "{what}, R = {} cm, {}",
                    fmt_short(radius),
                    theta_label(theta)
                ),
                "v0 (cm/s)",
                y_label,
            );
            for (k, (point, _, data, _)) in done.iter().enumerate() {
                let pts = curve(data, radius, theta, y);
                if !pts.is_empty() {
                    plot = plot.series(
                        Series::new(point_label(point), pts, SeriesStyle::LineAndMarkers).colour(k),
                    );
                }
            }
            let file = format!("{stem}_vs_v0_R{}_theta{}.svg", tag(radius), tag(theta));
            write_svg(&plot, &dir.join(&file))?;
            figures.push((file, plot.title.clone()));
        }
    }
    if let [key] = swept {
        figures.extend(lever_figures(dir, key, &rows)?);
    }
    total.figures += figures.len();

    let mut md = String::new();
    let _ = writeln!(md, "# Report: {name} (model sweep)\n");
    if let Some((_, _, data, _)) = done.first() {
        if !data.info.description.is_empty() {
            let _ = writeln!(md, "{}\n", data.info.description);
        }
        let _ = writeln!(
            md,
            "- Database `{db}`, campaign spec `{}`.",
            data.info.spec_file
        );
    }
    let _ = writeln!(
        md,
        "- Swept model keys: {}; {} model points with runs{}.",
        swept
            .iter()
            .map(|k| format!("`{k}`"))
            .collect::<Vec<_>>()
            .join(", "),
        done.len(),
        if skipped.is_empty() {
            String::new()
        } else {
            format!(
                ", {} without runs yet ({})",
                skipped.len(),
                skipped
                    .iter()
                    .map(|p| point_label(p))
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        }
    );
    let _ = writeln!(
        md,
        "- {} finished runs; each model point has its full report in its own folder (linked in the table).",
        total.runs
    );
    let _ = writeln!(
        md,
        "- This report: `shatter report` {}.\n",
        crate::code_version()
    );
    let _ = writeln!(md, "## Model points\n");
    let _ = writeln!(
        md,
        "Spread: (largest - smallest) / mean of the three critical velocities. tau and the \
         mass fraction in fragments of {} to {} polygon masses (m_tot / N_polygons of each run) \
         are taken at the grid velocity nearest the primary critical point (the first of m_2nd \
         peak, M2/M1 peak, m_max inflection that could be located), fragments pooled over seeds \
         without each run's largest. LS n and MLE n: fragments in each fit. Missing entries: \
         see the model point's own report.\n",
        fmt_num(INTERMEDIATE.0),
        fmt_num(INTERMEDIATE.1)
    );
    md.push_str(&table.to_markdown());
    md.push('\n');
    let _ = writeln!(md, "Reports of the model points:\n");
    for (point, sub, _, _) in &done {
        let _ = writeln!(md, "- [{}]({sub}/report.md)", point_label(point));
    }
    let _ = writeln!(
        md,
        "\n## Observables against v0, one curve per model point\n"
    );
    for (file, title) in &figures {
        let _ = writeln!(md, "![{title}]({file})\n");
    }
    write_file(&dir.join("report.md"), &md)?;
    let mut written: Vec<String> = ["report.md", "fits.json", "model_points.csv"]
        .map(String::from)
        .to_vec();
    written.extend(figures.into_iter().map(|(file, _)| file));
    write_manifest(dir, &written)?;
    Ok(total)
}

/// With one numeric swept key: the three critical velocities, their spread, tau at
/// v_c by both estimators and the intermediate mass fraction against the key's value,
/// a curve per (R, theta). Returns (file, title) of each plot written.
fn lever_figures(dir: &Path, key: &str, rows: &[Row]) -> Result<Vec<(String, String)>> {
    let lever = |r: &Row| r.point.values.first().and_then(|(_, v)| v.as_f64());
    if rows.iter().any(|r| lever(r).is_none()) {
        return Ok(Vec::new());
    }
    let groups = groups_of(rows);
    let at = |g: (f64, f64)| format!("R = {} cm, {}", fmt_short(g.0), theta_label(g.1));
    let points = |g: (f64, f64), y: &dyn Fn(&Row) -> Option<(f64, f64)>| -> Vec<PlotPoint> {
        let mut v: Vec<PlotPoint> = rows
            .iter()
            .filter(|r| (r.group.radius, r.group.theta) == g)
            .filter_map(|r| {
                let x = lever(r)?;
                let (m, e) = y(r)?;
                Some(if e.is_finite() {
                    PlotPoint::with_err(x, m, e)
                } else {
                    PlotPoint::new(x, m)
                })
            })
            .collect();
        v.sort_by(|a, b| a.x.total_cmp(&b.x));
        v
    };
    let mut plots: Vec<(String, Plot)> = Vec::new();
    let mut critical = Plot::new(
        format!("Critical velocity against {key}"),
        key,
        "v0_c (cm/s)",
    );
    let mut spread = Plot::new(
        format!("Spread of the three criteria against {key}"),
        key,
        "(max - min) / mean of v0_c",
    );
    let mut tau = Plot::new(format!("tau at v_c against {key}"), key, "tau");
    let mut fraction = Plot::new(
        format!("Mass in fragments of 3 to 100 polygons at v_c, against {key}"),
        key,
        "mass fraction",
    );
    let mut k = 0;
    for &g in &groups {
        for (method, name) in [
            (CriticalMethod::SecondLargestPeak, "m_2nd peak"),
            (CriticalMethod::AverageMassPeak, "M2/M1 peak"),
            (CriticalMethod::LargestInflection, "m_max inflection"),
        ] {
            critical = critical.series(
                Series::new(
                    format!("{name}, {}", at(g)),
                    points(g, &|r| r.critical(method).map(|c| (c.0, c.1))),
                    SeriesStyle::LineAndMarkers,
                )
                .colour(k),
            );
            k += 1;
        }
        spread = spread.series(Series::new(
            at(g),
            points(g, &|r| r.spread().map(|s| (s, f64::NAN))),
            SeriesStyle::LineAndMarkers,
        ));
        tau = tau
            .series(Series::new(
                format!("LS, {}", at(g)),
                points(g, &|r| r.tau_ls().map(|f| (f.0, f.1))),
                SeriesStyle::LineAndMarkers,
            ))
            .series(Series::new(
                format!("MLE, {}", at(g)),
                points(g, &|r| r.tau_mle().map(|f| (f.0, f.1))),
                SeriesStyle::LineAndMarkers,
            ));
        fraction = fraction.series(Series::new(
            at(g),
            points(g, &|r| r.fraction().map(|f| (f, f64::NAN))),
            SeriesStyle::LineAndMarkers,
        ));
    }
    plots.push((format!("critical_vs_{key}.svg"), critical));
    plots.push((format!("spread_vs_{key}.svg"), spread));
    plots.push((format!("tau_vs_{key}.svg"), tau));
    plots.push((format!("fraction_vs_{key}.svg"), fraction));
    let mut out = Vec::new();
    for (file, mut plot) in plots {
        plot.series.retain(|s| !s.points.is_empty());
        if plot.series.is_empty() {
            continue;
        }
        write_svg(&plot, &dir.join(&file))?;
        out.push((file, plot.title.clone()));
    }
    Ok(out)
}
