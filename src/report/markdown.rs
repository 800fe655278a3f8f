//! `report.md`: what ran (runs, grid, code and model versions), what is missing (grid
//! points without their runs, estimates that could not be made and why, figures that
//! could not be drawn), the fits, the figures inline with the number of runs behind
//! each, and the per-point tables.

use std::fmt::Write;

use super::figures::{theta_label, Figure, MissingFigure, Section};
use super::fits::Note;
use super::format::{count, fmt_num};
use super::tables::{points_table, Table};
use crate::analysis::{CampaignData, Fits};
use crate::store::campaign_results::JobTotals;

/// Everything `report.md` is made of.
pub struct ReportParts<'a> {
    /// The loaded campaign.
    pub data: &'a CampaignData,
    /// The fits.
    pub fits: &'a Fits,
    /// Why estimates are missing (the `notes` of `fits.json`).
    pub notes: &'a [Note],
    /// Grid points without all their runs.
    pub missing: &'a Table,
    /// Critical points.
    pub critical: &'a Table,
    /// The logistic fall of m_max.
    pub logistic: &'a Table,
    /// N_f fits.
    pub nf: &'a Table,
    /// Damage fits.
    pub damage: &'a Table,
    /// tau.
    pub tau: &'a Table,
    /// Velocity scaling.
    pub scaling: &'a Table,
    /// The collapse onto v_n.
    pub vn_collapse: &'a Table,
    /// The collapse onto v_n over the seeds every grid point has.
    pub vn_collapse_matched: &'a Table,
    /// Plate-force and kinetic-energy timing.
    pub plate_timing: &'a Table,
    /// Figures written.
    pub figures: &'a [Figure],
    /// Figures that could not be drawn.
    pub missing_figures: &'a [MissingFigure],
    /// The database, as given.
    pub db: &'a str,
}

fn distinct(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

fn section_title(s: Section) -> &'static str {
    match s {
        Section::Masses => "Fragment masses against the impact speed",
        Section::Counts => "Number of fragments and damage",
        Section::MassDistribution => "Fragment-mass distributions",
        Section::Velocities => "Fragment velocity distributions",
        Section::TimeSeries => "Plate force and kinetic energy",
        Section::CrackPatterns => "Crack patterns",
    }
}

fn note_line(n: &Note) -> String {
    let mut at = Vec::new();
    for (name, x, unit) in [
        ("R", n.radius, " cm"),
        ("θ", n.theta, "°"),
        ("v0", n.v0, " cm/s"),
    ] {
        if let Some(x) = x {
            at.push(format!("{name} = {x}{unit}"));
        }
    }
    let (what, reason) = (&n.what, &n.reason);
    if at.is_empty() {
        format!("- {what}: {reason}")
    } else {
        format!("- {what} at {}: {reason}", at.join(", "))
    }
}

fn table(w: &mut String, t: &Table) {
    let _ = writeln!(w, "### {}\n", t.title);
    if t.rows.is_empty() {
        let _ = writeln!(w, "(no rows)\n");
    } else {
        let _ = writeln!(w, "{}", t.to_markdown());
    }
    let _ = writeln!(w, "CSV: `{}.csv`\n", t.name);
}

/// When campaign `name` was last verified against a binary (`shatter verify`, from
/// the log beside database `db`), or that it never was.
pub fn verification_line(db: &str, name: &str) -> String {
    let log = crate::verify::log_path(std::path::Path::new(db));
    match crate::verify::last_verification(std::path::Path::new(db), name) {
        Ok(Some(v)) => {
            let outcome = if v.passed() {
                "every one the same bit for bit".to_string()
            } else {
                format!("{} of them differ or failed", v.jobs.len() - v.same())
            };
            format!(
                "Last verified {} by `shatter verify` {} (model version {}): {} of {} done \
                 jobs re-run, {outcome} (`{}`).",
                v.at,
                v.code_version,
                v.model_version,
                v.jobs.len(),
                v.done_jobs,
                log.display()
            )
        }
        Ok(None) => format!(
            "Not verified yet: `shatter verify {name}` re-runs a sample of the jobs and compares \
             them with the store."
        ),
        Err(e) => format!("Verification log unreadable: {e}."),
    }
}

/// Renders `report.md`, section by section.
pub fn render(p: &ReportParts) -> String {
    let mut out = String::new();
    let w = &mut out;
    what_ran(w, p);
    what_is_missing(w, p);
    critical_points(w, p);
    fits(w, p);
    collapse(w, p);
    plate_timing(w, p);
    figures(w, p);
    seed_averages(w, p);
    out
}

/// What ran: the database and spec, the runs, the grid, the versions, the verification.
fn what_ran(w: &mut String, p: &ReportParts) {
    let d = p.data;
    let _ = writeln!(w, "# Report: {}\n", d.info.name);
    if !d.info.description.is_empty() {
        let _ = writeln!(w, "{}\n", d.info.description);
    }
    let jobs = JobTotals::of(&d.grid).jobs;
    let seeds = {
        let mut s: Vec<i64> = d.runs.iter().map(|r| r.seed).collect();
        s.sort_unstable();
        s.dedup();
        s.len()
    };
    let _ = writeln!(w, "## What ran\n");
    let _ = writeln!(
        w,
        "- Database `{}`, campaign spec `{}`.",
        p.db, d.info.spec_file
    );
    let _ = writeln!(
        w,
        "- {} finished runs of {} jobs, at {} of {} grid points; {} distinct seeds.",
        d.runs.len(),
        jobs,
        d.points.len(),
        d.grid.len(),
        seeds
    );
    let _ = writeln!(
        w,
        "- R = {} cm; θ = {}°; v0 = {} cm/s.",
        list(&distinct(d.grid.iter().map(|g| g.radius).collect())),
        list(&distinct(d.grid.iter().map(|g| g.theta).collect())),
        list(&distinct(d.grid.iter().map(|g| g.v0).collect()))
    );
    let _ = writeln!(w, "- Made by:");
    for v in &d.versions {
        let _ = writeln!(
            w,
            "  - code version `{}`, model version {}: {}",
            v.code_version.as_deref().unwrap_or("(not recorded)"),
            v.model_version,
            count(v.runs, "run", "runs")
        );
    }
    let _ = writeln!(w, "- {}", verification_line(p.db, &d.info.name));
    let _ = writeln!(
        w,
        "- This report: `shatter report` {}.\n",
        crate::code_version()
    );
}

/// What is missing: grid points without their runs, estimates and figures that could not be made.
fn what_is_missing(w: &mut String, p: &ReportParts) {
    let _ = writeln!(w, "## What is missing\n");
    let incomplete = p.missing;
    if incomplete.rows.is_empty() {
        let _ = writeln!(w, "Every job of the campaign is done.\n");
    } else {
        let _ = writeln!(
            w,
            "{} grid points lack some or all of their runs (`missing.csv`); the estimates \
             below use the runs that are there.\n",
            incomplete.rows.len()
        );
        let _ = writeln!(w, "{}", incomplete.to_markdown());
    }
    match p.notes {
        n if !n.is_empty() => {
            let _ = writeln!(
                w,
                "Estimates that could not be made ({}; `null` in `fits.json`):\n",
                n.len()
            );
            for note in n {
                let _ = writeln!(w, "{}", note_line(note));
            }
            let _ = writeln!(w);
        }
        _ => {
            let _ = writeln!(w, "Every estimate could be made.\n");
        }
    }
    if !p.missing_figures.is_empty() {
        let _ = writeln!(w, "Figures that could not be drawn:\n");
        for m in p.missing_figures {
            let _ = writeln!(w, "- {}: {}", m.title, m.reason);
        }
        let _ = writeln!(w);
    }
}

/// The critical points, with the criterion the fits use per (R, theta).
fn critical_points(w: &mut String, p: &ReportParts) {
    let _ = writeln!(w, "## Critical points\n");
    let _ = writeln!(
        w,
        "Located between grid points by a local parabola (in ln v0, 5 points) around the \
         peak of mean m_2nd/m_tot (`m2nd_peak`), the peak of mean (M2/M1)/m_tot \
         (`m2_m1_peak`) and the steepest descent of mean m_max/m_tot (`mmax_inflection`); \
         errors: bootstrap over seeds; v_n,c = v0_c sin θ and the critical specific energy \
         E0/m_tot_c = v0_c²/2 follow from it. Each estimate is checked against its grid: \
         the note says when it lies outside the bracket of the grid extremum (the grid \
         points either side of the grid maximum of a peak, or of the steepest grid segment \
         of the inflection), so that the parabola extrapolated it, and when the grid \
         interval it lies in is wider than four errors, so that the grid is too coarse \
         around it (`outside_bracket` and `coarse_grid` in `fits.json`); `bracket_lo` and \
         `bracket_hi` are that bracket in v0, `rounds` the rounds of `shatter refine` whose velocities the (R, θ) \
         has (0: the spec's grid only; on a refined grid each criterion is located on the \
         mean curve smoothed by a local quadratic with a tricube kernel, as wide either \
         side as the bracket on the spec's grid: the peak of the smoothed curve, or the \
         steepest point of its slope). The fits below use \
         the first criterion that could be located (in this order):\n"
    );
    for g in &p.fits.groups {
        let which = match &g.primary {
            Ok(c) => format!(
                "`{}`, v0_c = {} cm/s, from {}",
                c.method.name(),
                fmt_num(c.v0_c),
                count(c.runs, "run", "runs")
            ),
            Err(e) => format!("none ({e})"),
        };
        let _ = writeln!(
            w,
            "- R = {} cm, {}: {which}",
            g.radius,
            theta_label(g.theta)
        );
    }
    let _ = writeln!(w);
    table(w, p.critical);
    let _ = writeln!(
        w,
        "A second estimate of the m_max inflection (`mmax_logistic`), which the fits below \
         do not use: one logistic curve in ln v0, m_lo + (m_hi - m_lo) / (1 + exp((ln v0 - \
         ln v0_c) / w)), fitted by least squares to m_max/m_tot of every run (not to the \
         seed means); v0_c is the inflection of the fitted curve. It uses the whole fall, \
         where `mmax_inflection` uses the steepest segment of the seed means and the \
         points around it, which a few runs place on a grid where the mean falls about \
         evenly. It is located only where the grid reaches both plateaus (two widths w \
         either side of v0_c) with a grid point beyond v0_c on either side, and three grid \
         points within those two widths (else the fit is a step between two grid points).\n"
    );
    table(w, p.logistic);
}

/// The N_f and damage fits, tau and the velocity scaling.
fn fits(w: &mut String, p: &ReportParts) {
    let _ = writeln!(w, "## Number of fragments and damage ratio fits\n");
    table(w, p.nf);
    table(w, p.damage);
    let _ = writeln!(w, "## Fragment-mass exponent τ\n");
    let _ = writeln!(
        w,
        "Least squares (`ls`) on the log-binned histogram from 3 polygon masses to the \
         first sparse bin or the hump of large fragments; maximum likelihood (`mle`, \
         Clauset-Shalizi-Newman) with m_min by the KS distance (at least 3 polygon masses), \
         error (τ-1)/√n, goodness-of-fit p-value (bootstrap) at the critical velocity.\n"
    );
    table(w, p.tau);
    let _ = writeln!(w, "## Velocity-distribution scaling\n");
    table(w, p.scaling);
}

/// The collapse onto v_n, over all seeds and over the seeds every grid point has.
fn collapse(w: &mut String, p: &ReportParts) {
    let _ = writeln!(w, "## Collapse onto v_n\n");
    let _ = writeln!(
        w,
        "Per radius with runs at two or more angles and per observable (seed means of \
         m_max/m_tot, m_2nd/m_tot, (M2/M1)/m_tot, N_f, d), with x = v_n = v0 sin θ and \
         with x = v0: on the overlap range L of the angles' x (the largest smallest x to \
         the smallest largest x), each angle's curve is interpolated linearly in ln x at \
         the union of all angles' grid x inside L; the spread is the square root of the \
         mean, over those points, of the population variance over the angles, divided by \
         the range (max − min) of the seed means of all grid points inside L. It is \
         dimensionless, 0 for a perfect collapse; ratio = spread(v_n)/spread(v0) is below 1 \
         where v_n collapses the curves better than v0. The noise is the root mean square \
         standard error of the grid points inside the v_n overlap range on the same scale: \
         a spread near it is a collapse within the seed scatter.\n"
    );
    table(w, p.vn_collapse);
    let _ = writeln!(
        w,
        "Where the angles ran different numbers of seeds, the seed means above differ by \
         the seed scatter as well. The table below repeats the measure over the seeds that \
         every grid point of the radius has, so that each angle's curve is made of the \
         same lattices.\n"
    );
    table(w, p.vn_collapse_matched);
}

/// The plate-force peak against the kinetic-energy minimum.
fn plate_timing(w: &mut String, p: &ReportParts) {
    let _ = writeln!(w, "## Plate-force peak and kinetic-energy minimum\n");
    let _ = writeln!(
        w,
        "Per grid point, over the seeds: the time of the plate-force peak t_Fmax (from the \
         run), the time t_Ekmin of the smallest kinetic energy of the stored series and \
         their difference (paired per run; the paper has the peak at the kinetic-energy \
         minimum), the peak F_max, the smallest kinetic energy over E0, and the contact \
         duration (last minus first sample with a positive plate force); t_Ekmin and the \
         contact are resolved to the sample interval of the series.\n"
    );
    table(w, p.plate_timing);
}

/// The figures, by section, with their captions.
fn figures(w: &mut String, p: &ReportParts) {
    let _ = writeln!(w, "## Figures\n");
    let mut sections: Vec<Section> = p.figures.iter().map(|f| f.section).collect();
    sections.sort();
    sections.dedup();
    for s in sections {
        let _ = writeln!(w, "### {}\n", section_title(s));
        for f in p.figures.iter().filter(|f| f.section == s) {
            let _ = writeln!(w, "![{}]({})\n", f.title, f.file);
            let _ = writeln!(
                w,
                "*{}* {} ({}.)\n",
                f.title,
                f.caption,
                count(f.runs, "run", "runs")
            );
        }
    }
}

/// The seed averages per (R, theta).
fn seed_averages(w: &mut String, p: &ReportParts) {
    let d = p.data;
    let _ = writeln!(w, "## Seed averages per grid point\n");
    let _ = writeln!(
        w,
        "Mean ± standard error over the seeds; all points in `points.csv`. M2/M1 leaves \
         the largest fragment out.\n"
    );
    for g in &p.fits.groups {
        let pts: Vec<_> = d
            .points
            .iter()
            .filter(|q| q.radius == g.radius && q.theta == g.theta)
            .collect();
        let title = format!("R = {} cm, {}", g.radius, theta_label(g.theta));
        let t = points_table("points", &title, &pts);
        let _ = writeln!(w, "### {title} ({})\n", count(g.runs.len(), "run", "runs"));
        let _ = writeln!(w, "{}", t.to_markdown());
    }
}
