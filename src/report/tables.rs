//! Tables of the report and their two renderings: Markdown for `report.md` (values
//! with their standard errors as `x ± e`, rounded to the error's second significant
//! digit) and RFC 4180 CSV for machines (full precision, the error in its own
//! `NAME_err` column, missing values empty). Also the report's tables themselves:
//! seed averages per grid point, critical points, log-fits, tau, velocity scaling, the
//! collapse onto v_n, plate-force timing and missing grid points.

use std::fmt::Write;

use super::fits::MS;
use super::format::{csv_field, fmt_est, fmt_num, md_escape};
use crate::analysis::{
    collapse_of, CampaignData, CriticalMethod, CriticalPoint, Estimate, Fits, GroupFits,
    LogLinearFit, Missing, PointStats, SideFit, Stat, VnCollapse,
};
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

fn reason(e: &dyn std::fmt::Display) -> Cell {
    Cell::Text(format!("missing: {e}"))
}

/// The note of a located critical point: no error (one seed), and the grid flags
/// (issue 15, item 19).
pub fn critical_note(c: &CriticalPoint) -> String {
    let mut notes = Vec::new();
    if c.v0_c_err.is_nan() {
        notes.push("no error: a grid point has a single seed".to_string());
    }
    let g = &c.grid;
    let b = &g.bracket;
    let extremum = match c.method {
        CriticalMethod::LargestInflection => "the steepest grid segment",
        _ => "the grid maximum",
    };
    if g.outside_bracket {
        notes.push(format!(
            "outside the bracket {}-{} cm/s of {extremum} ({} cm/s): extrapolated",
            speed(b.lo),
            speed(b.hi),
            speed(b.extremum)
        ));
    }
    if g.coarse {
        notes.push(format!(
            "grid too coarse: v0_c lies in the {} cm/s gap {}-{} cm/s, wider than 4 errors",
            speed(g.gap_hi - g.gap_lo),
            speed(g.gap_lo),
            speed(g.gap_hi)
        ));
    }
    notes.join("; ")
}

/// A speed in cm/s for a note, to 1 cm/s.
fn speed(x: f64) -> String {
    format!("{x:.0}")
}

/// Critical points by each criterion.
pub fn critical_table(fits: &Fits) -> Table {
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
    for g in &fits.groups {
        let rounds = Cell::Int(g.rounds as i64);
        for (m, c) in &g.critical {
            let head = [
                Cell::Exact(g.radius),
                Cell::Exact(g.theta),
                Cell::Text(m.name().into()),
            ];
            let rest = match c {
                Ok(c) => vec![
                    Cell::Est(c.v0_c, Some(c.v0_c_err)),
                    Cell::Est(c.vn_c, Some(c.vn_c_err)),
                    Cell::Est(c.specific_energy_c, Some(c.specific_energy_c_err)),
                    Cell::Int(c.runs as i64),
                    Cell::Num(c.grid.bracket.lo),
                    Cell::Num(c.grid.bracket.hi),
                    rounds.clone(),
                    Cell::Text(critical_note(c)),
                ],
                Err(e) => vec![
                    Cell::Missing,
                    Cell::Missing,
                    Cell::Missing,
                    Cell::Int(g.runs.len() as i64),
                    Cell::Missing,
                    Cell::Missing,
                    rounds.clone(),
                    reason(e),
                ],
            };
            t.rows.push(head.into_iter().chain(rest).collect());
        }
    }
    t
}

/// The log/linear fits of one observable (`what`: e.g. `N_f`).
pub fn log_fit_table(
    name: &str,
    what: &str,
    fits: &Fits,
    pick: impl Fn(&GroupFits) -> &Estimate<LogLinearFit>,
) -> Table {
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
    for g in &fits.groups {
        let sides: [(&str, Estimate<&SideFit>); 2] = match pick(g) {
            Ok(f) => [
                (
                    "above",
                    f.above.as_ref().map_err(|e| Missing::from(e.clone())),
                ),
                (
                    "below",
                    f.below.as_ref().map_err(|e| Missing::from(e.clone())),
                ),
            ],
            Err(e) => [("above", Err(e.clone())), ("below", Err(e.clone()))],
        };
        for (side, f) in sides {
            let head = [
                Cell::Exact(g.radius),
                Cell::Exact(g.theta),
                Cell::Text(side.into()),
            ];
            let rest = match f {
                Ok(f) => vec![
                    Cell::Est(f.slope, Some(f.slope_err)),
                    Cell::Est(f.intercept, Some(f.intercept_err)),
                    Cell::Num(f.r2),
                    Cell::Int(f.n as i64),
                    Cell::Text(String::new()),
                ],
                Err(e) => vec![
                    Cell::Missing,
                    Cell::Missing,
                    Cell::Missing,
                    Cell::Missing,
                    reason(&e),
                ],
            };
            t.rows.push(head.into_iter().chain(rest).collect());
        }
    }
    t
}

/// tau by both estimators at each fitted velocity.
pub fn tau_table(fits: &Fits) -> Table {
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
    for g in &fits.groups {
        for a in &g.tau {
            let head = || {
                [
                    Cell::Exact(g.radius),
                    Cell::Exact(g.theta),
                    Cell::Exact(a.v0),
                    Cell::Text(if a.at_critical { "yes" } else { "" }.into()),
                    Cell::Int(a.runs as i64),
                ]
            };
            let ls = match &a.ls {
                Ok(f) => vec![
                    Cell::Text("ls".into()),
                    Cell::Est(f.tau, Some(f.tau_err)),
                    Cell::Num(f.m_lo),
                    Cell::Num(f.m_hi),
                    Cell::Int(f.n_in_range as i64),
                    Cell::Missing,
                    Cell::Text(format!("{} bins, R^2 = {}", f.bins_used, fmt_num(f.r2))),
                ],
                Err(e) => missing_tau("ls", e),
            };
            let mle = match &a.mle {
                Ok(f) => vec![
                    Cell::Text("mle".into()),
                    Cell::Est(f.tau, Some(f.tau_err)),
                    Cell::Num(f.m_min),
                    Cell::Missing,
                    Cell::Int(f.n_tail as i64),
                    Cell::opt(f.p_value),
                    Cell::Text(format!("KS distance {}", fmt_num(f.ks_distance))),
                ],
                Err(e) => missing_tau("mle", e),
            };
            t.rows.push(head().into_iter().chain(ls).collect());
            t.rows.push(head().into_iter().chain(mle).collect());
        }
    }
    t
}

fn missing_tau(method: &str, e: &Missing) -> Vec<Cell> {
    vec![
        Cell::Text(method.into()),
        Cell::Missing,
        Cell::Missing,
        Cell::Missing,
        Cell::Missing,
        Cell::Missing,
        reason(e),
    ]
}

/// The velocity-distribution scaling exponents.
pub fn scaling_table(fits: &Fits) -> Table {
    let s = &fits.scaling;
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
    let rows = [
        ("n(v_x): alpha", "v0", fixed(s.radius), &s.vx),
        ("n(v_y): beta, lambda1", "v0", fixed(s.radius), &s.vy),
        (
            "n(v_y): gamma, lambda2",
            "R",
            format!(
                "v0 = {} cm/s, theta = {} deg",
                s.v0.map_or("—".into(), |x| x.to_string()),
                s.theta.map_or("—".into(), |x| x.to_string())
            ),
            &s.vy_radius,
        ),
    ];
    for (dist, control, at, fit) in rows {
        let head = [
            Cell::Text(dist.into()),
            Cell::Text(control.into()),
            Cell::Text(at),
        ];
        let runs = match fit {
            Ok(f) => Cell::Int(f.members.iter().map(Vec::len).sum::<usize>() as i64),
            Err(_) => Cell::Missing,
        };
        let rest = match collapse_of(fit) {
            Ok(c) => vec![
                Cell::Est(c.exponent, Some(c.exponent_err)),
                match (c.shift, c.shift_err) {
                    (Some(x), e) => Cell::Est(x, e),
                    _ => Cell::Missing,
                },
                Cell::Int(c.groups as i64),
                Cell::Int(c.samples as i64),
                runs,
                Cell::Text(format!("A^2 = {}", fmt_num(c.measure))),
            ],
            Err(e) => vec![
                Cell::Missing,
                Cell::Missing,
                Cell::Missing,
                Cell::Missing,
                runs,
                reason(&e),
            ],
        };
        t.rows.push(head.into_iter().chain(rest).collect());
    }
    t
}

/// The collapse onto v_n: per radius and observable, the spread of the angles' curves
/// against v_n and against v0, their ratio and the seed noise (all dimensionless).
pub fn vn_collapse_table(fits: &Fits) -> Table {
    let rows: Vec<(&VnCollapse, Option<&[i64]>)> =
        fits.vn_collapse.iter().map(|c| (c, None)).collect();
    collapse_table(
        "vn_collapse",
        "Spread of the curves over the angles (degrees) against v_n and against v0",
        false,
        &rows,
    )
}

/// [`vn_collapse_table`] over the seeds that every grid point of the radius has.
pub fn vn_collapse_matched_table(fits: &Fits) -> Table {
    let rows: Vec<(&VnCollapse, Option<&[i64]>)> = fits
        .vn_collapse_matched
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
    rows: &[(&VnCollapse, Option<&[i64]>)],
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
        let mut why: Vec<String> = Vec::new();
        let mut cell = |label: &str, e: &Estimate<f64>| match e {
            Ok(x) => Cell::Num(*x),
            Err(e) => {
                if !why.iter().any(|w| w.ends_with(e.to_string().as_str())) {
                    why.push(format!("{label}: {e}"));
                }
                Cell::Missing
            }
        };
        let mut row = vec![Cell::Exact(c.radius)];
        if let Some(seeds) = seeds {
            let list: Vec<String> = seeds.iter().map(|s| s.to_string()).collect();
            row.push(Cell::Text(list.join(", ")));
        }
        row.extend([
            Cell::Text(c.observable.into()),
            Cell::Text(angles.join(", ")),
            Cell::Int(c.vn.points as i64),
            Cell::Int(c.v0.points as i64),
            cell("spread v_n", &c.vn.spread),
            cell("spread v0", &c.v0.spread),
            match (&c.ratio, &c.vn.spread, &c.v0.spread) {
                (Ok(x), _, _) => Cell::Num(*x),
                (Err(e), Ok(_), Ok(_)) => cell("ratio", &Err(e.clone())),
                _ => Cell::Missing,
            },
            cell("noise", c.noise()),
        ]);
        let note = if why.is_empty() {
            Cell::Text(String::new())
        } else {
            reason(&why.join("; "))
        };
        t.rows.push(row.into_iter().chain([note]).collect());
    }
    t
}

fn ms(s: &Estimate<Stat>) -> Cell {
    match s {
        Ok(s) => Cell::Est(s.mean * MS, s.se.map(|e| e * MS)),
        Err(_) => Cell::Missing,
    }
}

/// The plate-force peak against the kinetic-energy minimum per grid point (times in
/// ms, mean ± standard error over the seeds).
pub fn plate_timing_table(fits: &Fits) -> Table {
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
    for p in &fits.plate_timing {
        let mut why: Vec<String> = Vec::new();
        for e in [&p.t_ekmin, &p.contact] {
            if let Err(e) = e {
                let e = e.to_string();
                if !why.contains(&e) {
                    why.push(e);
                }
            }
        }
        let note = if why.is_empty() {
            Cell::Text(String::new())
        } else {
            reason(&why.join("; "))
        };
        t.rows.push(vec![
            Cell::Exact(p.radius),
            Cell::Exact(p.theta),
            Cell::Exact(p.v0),
            Cell::Num(p.vn),
            Cell::Int(p.runs as i64),
            Cell::Est(p.t_fmax.mean * MS, p.t_fmax.se.map(|e| e * MS)),
            ms(&p.t_ekmin),
            ms(&p.dt),
            Cell::stat(&p.f_max),
            p.ek_min_over_e0
                .as_ref()
                .map_or(Cell::Missing, |x| Cell::Num(*x)),
            ms(&p.contact),
            p.sample
                .as_ref()
                .map_or(Cell::Missing, |x| Cell::Num(x * MS)),
            note,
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
