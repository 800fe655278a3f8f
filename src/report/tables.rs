//! Tables of the report and their two renderings: Markdown for `report.md` (values
//! with their standard errors as `x ± e`, rounded to the error's second significant
//! digit) and RFC 4180 CSV for machines (full precision, the error in its own
//! `NAME_err` column, missing values empty). Also the report's tables themselves: seed
//! averages per grid point and missing grid points (from the campaign's data), and,
//! rendered from the rows of `fits.json` (`fits.rs`), critical points, log-fits, tau,
//! velocity scaling, the collapse onto v_n and plate-force timing.

use std::fmt::Write;

use super::fits::{
    CollapseRow, CriticalRow, LogisticRow, MatchedRow, PlateRow, ScalingRow, SideRow, TauRow,
};
use super::format::{csv_field, fmt_est, fmt_num, md_escape};
use crate::analysis::{CampaignData, PointStats, Stat};
use crate::store::campaign_results::GridStatus;

/// One cell of a table.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number, rounded for reading in Markdown.
    Num(f64),
    /// A number written exactly as stored (grid coordinates: R, theta, v0).
    Exact(f64),
    /// An integer.
    Int(i64),
    /// Text.
    Text(String),
    /// A value with its standard error (`None`: not known, e.g. one seed).
    Est(f64, Option<f64>),
    /// No value (an estimate that could not be made).
    Missing,
}

impl Cell {
    fn stat(s: &Stat) -> Cell {
        Cell::Est(s.mean, s.se)
    }

    fn opt(x: Option<f64>) -> Cell {
        x.map_or(Cell::Missing, Cell::Num)
    }
}

/// A column: its name (also the CSV header), unit, and whether its cells carry an
/// error ([`Cell::Est`]; the CSV then has a second column `NAME_err`).
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Name, e.g. `m_max/m_tot`.
    pub name: String,
    /// Unit, e.g. `cm/s`; empty for dimensionless.
    pub unit: String,
    /// Whether the column holds values with errors.
    pub err: bool,
}

impl Column {
    /// A column of plain values.
    pub fn new(name: &str, unit: &str) -> Column {
        Column {
            name: name.into(),
            unit: unit.into(),
            err: false,
        }
    }

    /// A column of values with errors.
    pub fn est(name: &str, unit: &str) -> Column {
        Column {
            err: true,
            ..Column::new(name, unit)
        }
    }
}

/// A table: a file stem for its CSV, a title, columns and rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// File stem of the CSV (`NAME.csv`).
    pub name: String,
    /// Title (Markdown heading text).
    pub title: String,
    /// Columns.
    pub columns: Vec<Column>,
    /// Rows, one cell per column.
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// A table with no rows yet.
    pub fn new(name: &str, title: &str, columns: Vec<Column>) -> Table {
        Table {
            name: name.into(),
            title: title.into(),
            columns,
            rows: Vec::new(),
        }
    }

    /// The Markdown rendering (a header row with units, then the rows).
    pub fn to_markdown(&self) -> String {
        let mut out = String::new();
        let head: Vec<String> = self
            .columns
            .iter()
            .map(|c| {
                if c.unit.is_empty() {
                    md_escape(&c.name)
                } else {
                    md_escape(&format!("{} ({})", c.name, c.unit))
                }
            })
            .collect();
        let _ = writeln!(out, "| {} |", head.join(" | "));
        let _ = writeln!(out, "|{}", " --- |".repeat(self.columns.len()));
        for row in &self.rows {
            let cells: Vec<String> = row
                .iter()
                .map(|c| match c {
                    Cell::Num(x) => fmt_num(*x),
                    Cell::Exact(x) => x.to_string(),
                    Cell::Int(i) => i.to_string(),
                    Cell::Text(t) => md_escape(t),
                    Cell::Est(x, e) => fmt_est(*x, *e),
                    Cell::Missing => "—".into(),
                })
                .collect();
            let _ = writeln!(out, "| {} |", cells.join(" | "));
        }
        out
    }

    /// The CSV rendering: full precision, `NAME_err` columns for errors, empty fields
    /// for missing values.
    pub fn to_csv(&self) -> String {
        let mut head = Vec::new();
        for c in &self.columns {
            let name = if c.unit.is_empty() {
                c.name.clone()
            } else {
                format!("{} ({})", c.name, c.unit)
            };
            if c.err {
                let err = if c.unit.is_empty() {
                    format!("{}_err", c.name)
                } else {
                    format!("{}_err ({})", c.name, c.unit)
                };
                head.push(csv_field(&name));
                head.push(csv_field(&err));
            } else {
                head.push(csv_field(&name));
            }
        }
        let mut out = head.join(",");
        out.push('\n');
        for row in &self.rows {
            let mut fields = Vec::new();
            for (c, col) in row.iter().zip(&self.columns) {
                let (v, e) = match c {
                    Cell::Num(x) | Cell::Exact(x) => (x.to_string(), None),
                    Cell::Int(i) => (i.to_string(), None),
                    Cell::Text(t) => (csv_field(t), None),
                    Cell::Est(x, e) => (x.to_string(), Some(e.map(|e| e.to_string()))),
                    Cell::Missing => (String::new(), None),
                };
                fields.push(v);
                if col.err {
                    fields.push(e.flatten().unwrap_or_default());
                }
            }
            out.push_str(&fields.join(","));
            out.push('\n');
        }
        out
    }
}

/// Seed averages per grid point (all of `points`).
pub fn points_table(name: &str, title: &str, points: &[&PointStats]) -> Table {
    let mut t = Table::new(
        name,
        title,
        vec![
            Column::new("R", "cm"),
            Column::new("theta", "deg"),
            Column::new("v0", "cm/s"),
            Column::new("v_n", "cm/s"),
            Column::new("runs", ""),
            Column::new("E0/m_tot", "erg/g"),
            Column::est("m_max/m_tot", ""),
            Column::est("m_2nd/m_tot", ""),
            Column::est("(M2/M1)/m_tot", ""),
            Column::est("N_f", ""),
            Column::est("d", ""),
            Column::est("E_k_final/E0", ""),
            Column::est("F_plate_max", "dyn"),
        ],
    );
    for p in points {
        t.rows.push(vec![
            Cell::Exact(p.radius),
            Cell::Exact(p.theta),
            Cell::Exact(p.v0),
            Cell::Num(p.vn),
            Cell::Int(p.runs as i64),
            Cell::Num(p.specific_energy),
            Cell::stat(&p.m_max),
            Cell::stat(&p.m_2nd),
            Cell::stat(&p.m_avg),
            Cell::stat(&p.n_fragments),
            Cell::stat(&p.damage),
            Cell::stat(&p.e_kinetic),
            Cell::stat(&p.plate_force),
        ]);
    }
    t
}

/// Grid points with fewer finished runs than jobs.
pub fn missing_table(data: &CampaignData) -> Table {
    let mut t = Table::new(
        "missing",
        "Grid points without all their runs",
        vec![
            Column::new("R", "cm"),
            Column::new("theta", "deg"),
            Column::new("v0", "cm/s"),
            Column::new("jobs", ""),
            Column::new("done", ""),
            Column::new("pending", ""),
            Column::new("running", ""),
            Column::new("failed", ""),
        ],
    );
    for g in data.incomplete() {
        let GridStatus {
            radius,
            theta,
            v0,
            jobs,
            done,
            pending,
            running,
            failed,
        } = g;
        t.rows.push(vec![
            Cell::Exact(*radius),
            Cell::Exact(*theta),
            Cell::Exact(*v0),
            Cell::Int(*jobs as i64),
            Cell::Int(*done as i64),
            Cell::Int(*pending as i64),
            Cell::Int(*running as i64),
            Cell::Int(*failed as i64),
        ]);
    }
    t
}

/// A value and its error, or [`Cell::Missing`].
fn est(x: Option<f64>, e: Option<f64>) -> Cell {
    x.map_or(Cell::Missing, |x| Cell::Est(x, e))
}

/// A count, or [`Cell::Missing`].
fn count(n: Option<usize>) -> Cell {
    n.map_or(Cell::Missing, |n| Cell::Int(n as i64))
}

/// Critical points by each criterion (the rows of `fits.json`'s `critical_points`).
pub fn critical_table(rows: &[CriticalRow]) -> Table {
    let mut t = Table::new(
        "critical_points",
        "Critical points (bootstrap errors over seeds)",
        vec![
            Column::new("R", "cm"),
            Column::new("theta", "deg"),
            Column::new("method", ""),
            Column::est("v0_c", "cm/s"),
            Column::est("vn_c", "cm/s"),
            Column::est("E0/m_tot_c", "erg/g"),
            Column::new("runs", ""),
            Column::new("bracket_lo", "cm/s"),
            Column::new("bracket_hi", "cm/s"),
            Column::new("rounds", ""),
            Column::new("note", ""),
        ],
    );
    for r in rows {
        t.rows.push(vec![
            Cell::Exact(r.radius),
            Cell::Exact(r.theta),
            Cell::Text(r.method.into()),
            est(r.v0_c, r.v0_c_err),
            est(r.vn_c, r.vn_c_err),
            est(r.specific_energy_c, r.specific_energy_c_err),
            Cell::Int(r.runs as i64),
            r.bracket_v0.map_or(Cell::Missing, |b| Cell::Num(b[0])),
            r.bracket_v0.map_or(Cell::Missing, |b| Cell::Num(b[1])),
            Cell::Int(i64::from(r.rounds)),
            Cell::Text(r.note.clone()),
        ]);
    }
    t
}

/// The logistic fall of m_max per (R, theta) (the rows of `fits.json`'s
/// `mmax_logistic`).
pub fn logistic_table(rows: &[LogisticRow]) -> Table {
    let mut t = Table::new(
        "mmax_logistic",
        "The m_max inflection by a logistic fall fitted to every run (bootstrap errors over seeds)",
        vec![
            Column::new("R", "cm"),
            Column::new("theta", "deg"),
            Column::est("v0_c", "cm/s"),
            Column::est("vn_c", "cm/s"),
            Column::est("E0/m_tot_c", "erg/g"),
            Column::new("m_hi", "m_tot"),
            Column::new("m_lo", "m_tot"),
            Column::new("width", "ln v0"),
            Column::new("rms", "m_tot"),
            Column::new("runs", ""),
            Column::new("note", ""),
        ],
    );
    for r in rows {
        t.rows.push(vec![
            Cell::Exact(r.radius),
            Cell::Exact(r.theta),
            est(r.v0_c, r.v0_c_err),
            est(r.vn_c, r.vn_c_err),
            est(r.specific_energy_c, r.specific_energy_c_err),
            Cell::opt(r.m_hi),
            Cell::opt(r.m_lo),
            Cell::opt(r.width),
            Cell::opt(r.rms),
            Cell::Int(r.runs as i64),
            Cell::Text(r.note.clone()),
        ]);
    }
    t
}

/// The log/linear fits of one observable (`what`: e.g. `N_f`; the rows of
/// `fits.json`'s `nf_fit` or `damage_fit`).
pub fn log_fit_table(name: &str, what: &str, rows: &[SideRow]) -> Table {
    let mut t = Table::new(
        name,
        &format!("{what} = a ln(v_n/v_c) + {what}_c above v_c, {what} = s v_n + {what}_0 below"),
        vec![
            Column::new("R", "cm"),
            Column::new("theta", "deg"),
            Column::new("side", ""),
            Column::est("slope", "per e-fold above, s/cm below"),
            Column::est("intercept", ""),
            Column::new("R^2", ""),
            Column::new("runs", ""),
            Column::new("note", ""),
        ],
    );
    for r in rows {
        t.rows.push(vec![
            Cell::Exact(r.radius),
            Cell::Exact(r.theta),
            Cell::Text(r.side.into()),
            est(r.slope, r.slope_err),
            est(r.intercept, r.intercept_err),
            Cell::opt(r.r2),
            count(r.n),
            Cell::Text(r.note.clone()),
        ]);
    }
    t
}

/// tau by both estimators at each fitted velocity (the rows of `fits.json`'s `tau`).
pub fn tau_table(rows: &[TauRow]) -> Table {
    let mut t = Table::new(
        "tau",
        "Fragment-mass exponent tau (fragments pooled over seeds, largest of each run left out)",
        vec![
            Column::new("R", "cm"),
            Column::new("theta", "deg"),
            Column::new("v0", "cm/s"),
            Column::new("at v_c", ""),
            Column::new("runs", ""),
            Column::new("method", ""),
            Column::est("tau", ""),
            Column::new("m_min", "g"),
            Column::new("m_hi", "g"),
            Column::new("n", ""),
            Column::new("p (GoF)", ""),
            Column::new("note", ""),
        ],
    );
    for r in rows {
        let (radius, theta, v0, at_critical, runs, method, tau, tau_err) = match r {
            TauRow::Ls {
                radius,
                theta,
                v0,
                at_critical,
                runs,
                method,
                tau,
                tau_err,
                ..
            }
            | TauRow::Mle {
                radius,
                theta,
                v0,
                at_critical,
                runs,
                method,
                tau,
                tau_err,
                ..
            } => (radius, theta, v0, at_critical, runs, method, tau, tau_err),
        };
        let head = [
            Cell::Exact(*radius),
            Cell::Exact(*theta),
            Cell::Exact(*v0),
            Cell::Text(if *at_critical { "yes" } else { "" }.into()),
            Cell::Int(*runs as i64),
            Cell::Text((*method).into()),
            est(*tau, *tau_err),
        ];
        let rest = match r {
            TauRow::Ls {
                m_min,
                m_hi,
                n,
                note,
                ..
            } => [
                Cell::opt(*m_min),
                Cell::opt(*m_hi),
                count(*n),
                Cell::Missing,
                Cell::Text(note.clone()),
            ],
            TauRow::Mle {
                m_min,
                n,
                p_value,
                note,
                ..
            } => [
                Cell::opt(*m_min),
                Cell::Missing,
                count(*n),
                Cell::opt(*p_value),
                Cell::Text(note.clone()),
            ],
        };
        t.rows.push(head.into_iter().chain(rest).collect());
    }
    t
}

/// The velocity-distribution scaling exponents (`fits.json`'s `velocity_scaling`),
/// one line per collapse.
pub fn scaling_table(s: &ScalingRow) -> Table {
    let mut t = Table::new(
        "velocity_scaling",
        "Velocity-distribution scaling (bootstrap errors over seeds)",
        vec![
            Column::new("distribution", ""),
            Column::new("control", ""),
            Column::new("at", ""),
            Column::est("exponent", ""),
            Column::est("shift", ""),
            Column::new("groups", ""),
            Column::new("fragments", ""),
            Column::new("runs", ""),
            Column::new("note", ""),
        ],
    );
    let fixed = |r: Option<f64>| {
        format!(
            "R = {} cm, theta = {} deg",
            r.map_or("—".into(), |x| x.to_string()),
            s.theta.map_or("—".into(), |x| x.to_string())
        )
    };
    let lines = [
        (
            "n(v_x): alpha",
            "v0",
            fixed(s.radius),
            est(s.alpha, s.alpha_err),
            Cell::Missing,
        ),
        (
            "n(v_y): beta, lambda1",
            "v0",
            fixed(s.radius),
            est(s.beta, s.beta_err),
            est(s.lambda1, s.lambda1_err),
        ),
        (
            "n(v_y): gamma, lambda2",
            "R",
            format!(
                "v0 = {} cm/s, theta = {} deg",
                s.v0.map_or("—".into(), |x| x.to_string()),
                s.theta.map_or("—".into(), |x| x.to_string())
            ),
            est(s.gamma, s.gamma_err),
            est(s.lambda2, s.lambda2_err),
        ),
    ];
    for ((dist, control, at, exponent, shift), size) in lines.into_iter().zip(&s.sizes) {
        t.rows.push(vec![
            Cell::Text(dist.into()),
            Cell::Text(control.into()),
            Cell::Text(at),
            exponent,
            shift,
            count(size.groups),
            count(size.samples),
            count(size.runs),
            Cell::Text(size.note.clone()),
        ]);
    }
    t
}

/// The collapse onto v_n (`fits.json`'s `vn_collapse`): per radius and observable,
/// the spread of the angles' curves against v_n and against v0, their ratio and the
/// seed noise (all dimensionless).
pub fn vn_collapse_table(rows: &[CollapseRow]) -> Table {
    let rows: Vec<(&CollapseRow, Option<&[i64]>)> = rows.iter().map(|c| (c, None)).collect();
    collapse_table(
        "vn_collapse",
        "Spread of the curves over the angles (degrees) against v_n and against v0",
        false,
        &rows,
    )
}

/// [`vn_collapse_table`] over the seeds that every grid point of the radius has
/// (`fits.json`'s `vn_collapse_matched`).
pub fn vn_collapse_matched_table(rows: &[MatchedRow]) -> Table {
    let rows: Vec<(&CollapseRow, Option<&[i64]>)> = rows
        .iter()
        .map(|m| (&m.collapse, Some(m.seeds.as_slice())))
        .collect();
    collapse_table(
        "vn_collapse_matched",
        "The same over the seeds that every grid point of the radius has",
        true,
        &rows,
    )
}

/// A collapse table, with a seeds column when `with_seeds` (the rows then carry them).
fn collapse_table(
    name: &str,
    title: &str,
    with_seeds: bool,
    rows: &[(&CollapseRow, Option<&[i64]>)],
) -> Table {
    let mut columns = vec![Column::new("R", "cm")];
    if with_seeds {
        columns.push(Column::new("seeds", ""));
    }
    columns.extend([
        Column::new("observable", ""),
        Column::new("angles", ""),
        Column::new("points v_n", ""),
        Column::new("points v0", ""),
        Column::new("spread v_n", ""),
        Column::new("spread v0", ""),
        Column::new("ratio", ""),
        Column::new("noise", ""),
        Column::new("note", ""),
    ]);
    let mut t = Table::new(name, title, columns);
    for (c, seeds) in rows {
        let angles: Vec<String> = c.angles.iter().map(|a| a.to_string()).collect();
        let mut row = vec![Cell::Exact(c.radius)];
        if let Some(seeds) = seeds {
            let list: Vec<String> = seeds.iter().map(|s| s.to_string()).collect();
            row.push(Cell::Text(list.join(", ")));
        }
        row.extend([
            Cell::Text(c.observable.into()),
            Cell::Text(angles.join(", ")),
            Cell::Int(c.points_vn as i64),
            Cell::Int(c.points_v0 as i64),
            Cell::opt(c.spread_vn),
            Cell::opt(c.spread_v0),
            Cell::opt(c.ratio),
            Cell::opt(c.noise),
            Cell::Text(c.note.clone()),
        ]);
        t.rows.push(row);
    }
    t
}

/// The plate-force peak against the kinetic-energy minimum per grid point (times in
/// ms, mean ± standard error over the seeds; `fits.json`'s `plate_timing`).
pub fn plate_timing_table(rows: &[PlateRow]) -> Table {
    let mut t = Table::new(
        "plate_timing",
        "Plate-force peak and kinetic-energy minimum (mean ± standard error over the seeds)",
        vec![
            Column::new("R", "cm"),
            Column::new("theta", "deg"),
            Column::new("v0", "cm/s"),
            Column::new("v_n", "cm/s"),
            Column::new("runs", ""),
            Column::est("t_Fmax", "ms"),
            Column::est("t_Ekmin", "ms"),
            Column::est("t_Ekmin - t_Fmax", "ms"),
            Column::est("F_max", "dyn"),
            Column::new("E_k_min/E0", ""),
            Column::est("contact", "ms"),
            Column::new("sample interval", "ms"),
            Column::new("note", ""),
        ],
    );
    for p in rows {
        t.rows.push(vec![
            Cell::Exact(p.radius),
            Cell::Exact(p.theta),
            Cell::Exact(p.v0),
            Cell::Num(p.vn),
            Cell::Int(p.runs as i64),
            Cell::Est(p.t_fmax_ms, p.t_fmax_ms_err),
            est(p.t_ekmin_ms, p.t_ekmin_ms_err),
            est(p.dt_ms, p.dt_ms_err),
            Cell::Est(p.f_max, p.f_max_err),
            Cell::opt(p.ek_min_over_e0),
            est(p.contact_ms, p.contact_ms_err),
            Cell::opt(p.sample_ms),
            Cell::Text(p.note.clone()),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Table {
        let mut t = Table::new(
            "t",
            "Sample",
            vec![
                Column::new("v0", "cm/s"),
                Column::est("N_f", ""),
                Column::new("note", ""),
            ],
        );
        t.rows.push(vec![
            Cell::Num(250.0),
            Cell::Est(12.5, Some(0.25)),
            Cell::Text("a, \"b\"".into()),
        ]);
        t.rows
            .push(vec![Cell::Num(0.1), Cell::Est(3.0, None), Cell::Missing]);
        t.rows
            .push(vec![Cell::Int(7), Cell::Missing, Cell::Text("x|y".into())]);
        t
    }

    #[test]
    fn csv_has_error_columns_full_precision_and_quoting() {
        let csv = sample().to_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], "v0 (cm/s),N_f,N_f_err,note");
        assert_eq!(lines[1], "250,12.5,0.25,\"a, \"\"b\"\"\"");
        assert_eq!(lines[2], "0.1,3,,");
        assert_eq!(lines[3], "7,,,x|y");
        assert_eq!(lines.len(), 4);
    }

    #[test]
    fn markdown_has_units_errors_and_missing_marks() {
        let md = sample().to_markdown();
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines[0], "| v0 (cm/s) | N_f | note |");
        assert_eq!(lines[1], "| --- | --- | --- |");
        assert_eq!(lines[2], "| 250.0 | 12.50 ± 0.25 | a, \"b\" |");
        assert_eq!(lines[3], "| 0.1000 | 3.000 | — |");
        assert_eq!(lines[4], "| 7 | — | x\\|y |");
    }
}
