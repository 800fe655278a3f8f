//! The report's figures (SVG), after the paper's: m_max and m_2nd against v_n (every
//! theta on one plot, v_c marked); M2/M1 against v0, against v_n and against E0/m_tot;
//! N_f against v_n (linear and log v_n) and d against v_n with their fits; plate
//! force and E_k/E0 against t for chosen runs; the crack pattern of chosen jobs.
//! The distributions (F(m), n(v_x), n(v_y)) are in [`super::distributions`].
//!
//! Every figure records how many runs stand behind it; a figure that cannot be drawn
//! (no data on its axes, a stored crack pattern that does not fit the rebuilt disc) is
//! recorded as missing with the reason.

use std::collections::HashMap;
use std::path::Path;

use super::error::{write_file, Result};
use super::format::fmt_short;
use super::pictures;
use crate::analysis::{
    CampaignData, CriticalMethod, Fits, GroupFits, LogLinearFit, PointStats, SideFit, Stat,
};
use crate::chart::{write_svg, AxisScale, Plot, PlotError, PlotPoint, Series, SeriesStyle};
use crate::sim::Params;
use crate::store::campaign_results::JobDetail;

/// Where a figure belongs in the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Section {
    /// Fragment masses against the impact speed.
    Masses,
    /// N_f and d against v_n.
    Counts,
    /// Fragment-mass histograms.
    MassDistribution,
    /// Fragment velocity distributions.
    Velocities,
    /// Time series.
    TimeSeries,
    /// Crack patterns.
    CrackPatterns,
}

/// A figure written into the report folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name inside the report folder.
    pub file: String,
    /// Title.
    pub title: String,
    /// What it shows, for the caption.
    pub caption: String,
    /// Finished runs behind it.
    pub runs: usize,
    /// Report section.
    pub section: Section,
}

/// A figure that could not be drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct MissingFigure {
    /// Title.
    pub title: String,
    /// Why.
    pub reason: String,
    /// Report section.
    pub section: Section,
}

/// Collects figures as they are written.
pub struct FigureSet<'a> {
    dir: &'a Path,
    /// Written figures.
    pub made: Vec<Figure>,
    /// Figures that could not be drawn.
    pub missing: Vec<MissingFigure>,
}

impl<'a> FigureSet<'a> {
    /// An empty set writing into `dir`.
    pub fn new(dir: &'a Path) -> FigureSet<'a> {
        FigureSet {
            dir,
            made: Vec::new(),
            missing: Vec::new(),
        }
    }

    /// Writes `plot` as `file`; a plot without drawable data is recorded as missing.
    pub fn plot(
        &mut self,
        section: Section,
        file: String,
        plot: Plot,
        caption: String,
        runs: usize,
    ) -> Result<()> {
        match write_svg(&plot, &self.dir.join(&file)) {
            Ok(()) => {
                self.made.push(Figure {
                    file,
                    title: plot.title,
                    caption,
                    runs,
                    section,
                });
                Ok(())
            }
            Err(PlotError::NoData(_)) => {
                self.miss(section, plot.title, "no data points on its axes".into());
                Ok(())
            }
            Err(e) => Err(e.into()),
        }
    }

    /// Writes an SVG document made elsewhere.
    pub fn svg(
        &mut self,
        section: Section,
        file: String,
        svg: &str,
        title: String,
        caption: String,
        runs: usize,
    ) -> Result<()> {
        write_file(&self.dir.join(&file), svg)?;
        self.made.push(Figure {
            file,
            title,
            caption,
            runs,
            section,
        });
        Ok(())
    }

    /// Records a figure that cannot be drawn.
    pub fn miss(&mut self, section: Section, title: String, reason: String) {
        self.missing.push(MissingFigure {
            title,
            reason,
            section,
        });
    }
}

/// A number for a file name: `2.5` -> `2p5`, `-1` -> `m1`.
pub fn tag(x: f64) -> String {
    format!("{x}").replace('.', "p").replace('-', "m")
}

/// `θ = 90°`.
pub fn theta_label(theta: f64) -> String {
    format!("θ = {}°", fmt_short(theta))
}

fn est_points(
    points: &[&PointStats],
    x: impl Fn(&PointStats) -> f64,
    y: impl Fn(&PointStats) -> Stat,
) -> Vec<PlotPoint> {
    points
        .iter()
        .map(|p| {
            let s = y(p);
            match s.se {
                Some(e) => PlotPoint::with_err(x(p), s.mean, e),
                None => PlotPoint::new(x(p), s.mean),
            }
        })
        .collect()
}

/// The grid points of one (R, theta).
fn points_of(data: &CampaignData, radius: f64, theta: f64) -> Vec<&PointStats> {
    data.points
        .iter()
        .filter(|p| p.radius == radius && p.theta == theta)
        .collect()
}

/// The distinct radii of the fits, ascending.
fn radii(fits: &Fits) -> Vec<f64> {
    let mut r: Vec<f64> = fits.groups.iter().map(|g| g.radius).collect();
    r.dedup();
    r
}

fn runs_of<'f>(groups: impl Iterator<Item = &'f GroupFits>) -> usize {
    groups.map(|g| g.runs.len()).sum()
}

/// A criterion's name in a legend.
fn criterion_label(m: CriticalMethod) -> &'static str {
    match m {
        CriticalMethod::SecondLargestPeak => "m_2nd peak",
        CriticalMethod::AverageMassPeak => "M2/M1 peak",
        CriticalMethod::LargestInflection => "m_max inflection",
    }
}

/// Every figure of the observables against the impact speed, per R.
pub fn observable_figures(set: &mut FigureSet, data: &CampaignData, fits: &Fits) -> Result<()> {
    for radius in radii(fits) {
        let groups: Vec<&GroupFits> = fits.groups.iter().filter(|g| g.radius == radius).collect();
        let runs = runs_of(groups.iter().copied());
        let r = fmt_short(radius);
        // The primary critical point (the fits' v_c) on the N_f and d plots.
        let mark = |mut plot: Plot, in_vn: bool| {
            for g in &groups {
                if let Ok(c) = &g.primary {
                    let x = if in_vn { c.vn_c } else { c.v0_c };
                    plot = plot.marker(x, format!("v_c {}", theta_label(g.theta)));
                }
            }
            plot
        };
        // Each criterion's own critical point on the plot of its observable.
        let mark_by = |mut plot: Plot, methods: &[CriticalMethod], in_vn: bool| {
            for g in &groups {
                for (m, c) in &g.critical {
                    let Ok(c) = c else { continue };
                    if !methods.contains(m) {
                        continue;
                    }
                    let x = if in_vn { c.vn_c } else { c.v0_c };
                    plot = plot.marker(
                        x,
                        format!("v_c {}, {}", criterion_label(*m), theta_label(g.theta)),
                    );
                }
            }
            plot
        };

        // m_max and m_2nd against v_n.
        let mut plot = Plot::new(
            format!("Largest and second-largest fragment, R = {r} cm"),
            "v_n = v0 sin θ (cm/s)",
            "mass / m_tot",
        );
        for g in &groups {
            let pts = points_of(data, radius, g.theta);
            let th = theta_label(g.theta);
            plot = plot
                .series(Series::new(
                    format!("m_max, {th}"),
                    est_points(&pts, |p| p.vn, |p| p.m_max),
                    SeriesStyle::LineAndMarkers,
                ))
                .series(Series::new(
                    format!("m_2nd, {th}"),
                    est_points(&pts, |p| p.vn, |p| p.m_2nd),
                    SeriesStyle::LineAndMarkers,
                ));
            let refined: Vec<&PointStats> = pts.iter().copied().filter(|p| p.round > 0).collect();
            if !refined.is_empty() {
                plot = plot
                    .series(Series::new(
                        format!("refined v0, m_max, {th}"),
                        est_points(&refined, |p| p.vn, |p| p.m_max),
                        SeriesStyle::Markers,
                    ))
                    .series(Series::new(
                        format!("refined v0, m_2nd, {th}"),
                        est_points(&refined, |p| p.vn, |p| p.m_2nd),
                        SeriesStyle::Markers,
                    ));
            }
        }
        set.plot(
            Section::Masses,
            format!("masses_vs_vn_R{}.svg", tag(radius)),
            mark_by(
                plot,
                &[
                    CriticalMethod::SecondLargestPeak,
                    CriticalMethod::LargestInflection,
                ],
                true,
            ),
            "Mean m_max/m_tot and m_2nd/m_tot over seeds (error bars: standard error) \
             against the normal speed; vertical lines: per angle the critical points of \
             these curves, the m_2nd peak and the m_max inflection; separate markers: the \
             velocities `shatter refine` added, if any."
                .into(),
            runs,
        )?;

        // M2/M1 against v0 and against v_n.
        for (in_vn, stem, x_label) in [
            (false, "m2m1_vs_v0", "v0 (cm/s)"),
            (true, "m2m1_vs_vn", "v_n = v0 sin θ (cm/s)"),
        ] {
            let mut plot = Plot::new(
                format!(
                    "Average fragment mass against {}, R = {r} cm",
                    if in_vn { "v_n" } else { "v0" }
                ),
                x_label,
                "(M2/M1) / m_tot",
            );
            for g in &groups {
                let pts = points_of(data, radius, g.theta);
                let x = move |p: &PointStats| if in_vn { p.vn } else { p.v0 };
                plot = plot.series(Series::new(
                    theta_label(g.theta),
                    est_points(&pts, x, |p| p.m_avg),
                    SeriesStyle::LineAndMarkers,
                ));
                let refined: Vec<&PointStats> =
                    pts.iter().copied().filter(|p| p.round > 0).collect();
                if !refined.is_empty() {
                    plot = plot.series(Series::new(
                        format!("refined v0, {}", theta_label(g.theta)),
                        est_points(&refined, x, |p| p.m_avg),
                        SeriesStyle::Markers,
                    ));
                }
            }
            set.plot(
                Section::Masses,
                format!("{stem}_R{}.svg", tag(radius)),
                mark_by(plot, &[CriticalMethod::AverageMassPeak], in_vn),
                "Mean average fragment mass M2/M1 (largest fragment left out), normalised by \
                 m_tot, with standard errors; vertical lines: the M2/M1 peak (its critical \
                 point); separate markers: the velocities `shatter refine` added, if any."
                    .into(),
                runs,
            )?;
        }

        // N_f (linear and log v_n) and d against v_n, with the fits.
        for (stem, what, y_label, x_scale, pick) in [
            (
                "nf_vs_vn",
                "Number of fragments",
                "N_f",
                AxisScale::Linear,
                (|g: &GroupFits| &g.nf) as fn(&GroupFits) -> &_,
            ),
            (
                "nf_vs_log_vn",
                "Number of fragments (log v_n)",
                "N_f",
                AxisScale::Log,
                |g: &GroupFits| &g.nf,
            ),
            (
                "damage_vs_vn",
                "Damage ratio",
                "d = N_broken / N_beams",
                AxisScale::Linear,
                |g: &GroupFits| &g.damage,
            ),
        ] {
            let mut plot = Plot::new(
                format!("{what}, R = {r} cm"),
                "v_n = v0 sin θ (cm/s)",
                y_label,
            )
            .scales(x_scale, AxisScale::Linear);
            for (j, g) in groups.iter().enumerate() {
                let pts = points_of(data, radius, g.theta);
                let y = |p: &PointStats| {
                    if stem == "damage_vs_vn" {
                        p.damage
                    } else {
                        p.n_fragments
                    }
                };
                let th = theta_label(g.theta);
                let data_pts = est_points(&pts, |p| p.vn, y);
                // The fits are drawn only within the data's own range of y (a
                // straight line below v_c would otherwise run to N_f < 0).
                let (y_lo, y_hi) =
                    data_pts
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                            let e = p.y_err.unwrap_or(0.0);
                            (lo.min(p.y - e), hi.max(p.y + e))
                        });
                plot =
                    plot.series(Series::new(th.clone(), data_pts, SeriesStyle::Markers).colour(j));
                if let Ok(f) = pick(g) {
                    let vn: Vec<f64> = pts.iter().map(|p| p.vn).collect();
                    for (side, curve) in fit_curves(f, &vn) {
                        let clipped: Vec<PlotPoint> = curve
                            .into_iter()
                            .filter(|p| p.y >= y_lo && p.y <= y_hi)
                            .collect();
                        // Above v_c a solid line, below it a dashed one.
                        let (label, style) = if side == "above" {
                            (format!("fit above v_c, {th}"), SeriesStyle::Line)
                        } else {
                            (
                                format!("fit below v_c (dashed), {th}"),
                                SeriesStyle::DashedLine,
                            )
                        };
                        plot = plot.series(Series::new(label, clipped, style).colour(j));
                    }
                }
            }
            set.plot(
                Section::Counts,
                format!("{stem}_R{}.svg", tag(radius)),
                mark(plot, true),
                "Means over seeds with standard errors; solid lines: a ln(v_n/v_c) + c above \
                 the critical point, dashed: a straight line below it (fits over the \
                 individual runs), each drawn within the range of the data; vertical \
                 lines: the critical point the fits use."
                    .into(),
                runs,
            )?;
        }
    }

    // M2/M1 against the specific energy, one series per (R, theta).
    let mut plot = Plot::new(
        "Average fragment mass against specific energy",
        "E0 / m_tot (erg/g)",
        "(M2/M1) / m_tot",
    )
    .scales(AxisScale::Log, AxisScale::Linear);
    for g in &fits.groups {
        let pts = points_of(data, g.radius, g.theta);
        plot = plot.series(Series::new(
            format!("R = {} cm, {}", fmt_short(g.radius), theta_label(g.theta)),
            est_points(&pts, |p| p.specific_energy, |p| p.m_avg),
            SeriesStyle::LineAndMarkers,
        ));
    }
    set.plot(
        Section::Masses,
        "m2m1_vs_energy.svg".into(),
        plot,
        "Mean M2/M1 / m_tot against E0/m_tot = v0^2/2 for every radius and angle: the peak \
         (the critical specific energy) moves with R."
            .into(),
        runs_of(fits.groups.iter()),
    )?;
    Ok(())
}

/// The fitted curves of both sides over the speeds `vn` of their side: (side, points).
fn fit_curves(f: &LogLinearFit, vn: &[f64]) -> Vec<(&'static str, Vec<PlotPoint>)> {
    let mut out = Vec::new();
    for (name, side) in [("above", &f.above), ("below", &f.below)] {
        let Ok(s) = side else { continue };
        let on_side: Vec<f64> = vn
            .iter()
            .copied()
            .filter(|&v| {
                if name == "above" {
                    v >= s.vn_c
                } else {
                    v <= s.vn_c
                }
            })
            .chain([s.vn_c])
            .collect();
        out.push((name, curve(s, &on_side)));
    }
    out
}

fn curve(s: &SideFit, xs: &[f64]) -> Vec<PlotPoint> {
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0) {
        return Vec::new();
    }
    (0..=40)
        .map(|k| {
            let v = lo * (hi / lo).powf(k as f64 / 40.0);
            PlotPoint::new(v, s.eval(v))
        })
        .collect()
}

/// A job drawn in the time-series plots and the crack pictures.
#[derive(Debug, Clone, PartialEq)]
pub struct Chosen {
    /// Index into [`CampaignData::runs`].
    pub run: usize,
    /// Why it was chosen (`lowest v0`, `nearest v_c`, `highest v0`).
    pub why: &'static str,
}

/// The run of group `g` with the lowest seed at speed `v0`.
fn first_at(data: &CampaignData, g: &GroupFits, v0: f64) -> Option<usize> {
    g.runs
        .iter()
        .copied()
        .filter(|&i| data.runs[i].v0 == v0)
        .min_by_key(|&i| data.runs[i].seed)
}

/// The grid speed of group `g` nearest its primary critical point (in log v0).
fn near_critical(data: &CampaignData, g: &GroupFits) -> Option<f64> {
    g.primary.as_ref().ok().and_then(|c| {
        g.runs
            .iter()
            .map(|&i| data.runs[i].v0)
            .min_by(|a, b| (a / c.v0_c).ln().abs().total_cmp(&(b / c.v0_c).ln().abs()))
    })
}

/// The run (lowest seed) of group `g` at the grid speed nearest its primary v_c.
pub fn nearest_critical_run(data: &CampaignData, g: &GroupFits) -> Option<usize> {
    near_critical(data, g).and_then(|v0| first_at(data, g, v0))
}

/// The file name of the crack picture of a run.
pub fn crack_file_name(radius: f64, theta: f64, v0: f64, seed: i64) -> String {
    format!(
        "crack_R{}_theta{}_v0{}_seed{}.svg",
        tag(radius),
        tag(theta),
        tag(v0),
        seed
    )
}

/// Per (R, theta): the runs (lowest seed) at the lowest v0, nearest the primary v_c
/// and at the highest v0, without repeats.
pub fn choose(data: &CampaignData, fits: &Fits) -> Vec<Vec<Chosen>> {
    fits.groups
        .iter()
        .map(|g| {
            let first_at = |v0: f64| first_at(data, g, v0);
            let v: Vec<f64> = g.runs.iter().map(|&i| data.runs[i].v0).collect();
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let near = near_critical(data, g);
            let mut out: Vec<Chosen> = Vec::new();
            for (v0, why) in [
                (Some(lo), "lowest v0"),
                (near, "nearest v_c"),
                (Some(hi), "highest v0"),
            ] {
                let Some(run) = v0.and_then(first_at) else {
                    continue;
                };
                if let Some(prev) = out.iter_mut().find(|c| c.run == run) {
                    if why == "nearest v_c" {
                        prev.why = why;
                    }
                    continue;
                }
                out.push(Chosen { run, why });
            }
            out.sort_by(|a, b| data.runs[a.run].v0.total_cmp(&data.runs[b.run].v0));
            out
        })
        .collect()
}

/// Plate force and E_k/E0 against t, per (R, theta), for the chosen runs.
pub fn series_figures(
    set: &mut FigureSet,
    data: &CampaignData,
    fits: &Fits,
    chosen: &[Vec<Chosen>],
    details: &HashMap<String, JobDetail>,
) -> Result<()> {
    for (g, picks) in fits.groups.iter().zip(chosen) {
        let name = format!("R = {} cm, {}", fmt_short(g.radius), theta_label(g.theta));
        let mut force = Plot::new(
            format!("Plate force, {name}"),
            "t (ms)",
            "plate force (dyn)",
        );
        let mut energy = Plot::new(format!("Kinetic energy, {name}"), "t (ms)", "E_k / E0");
        for c in picks {
            let run = &data.runs[c.run];
            let Some(d) = details.get(&run.key) else {
                continue;
            };
            let label = format!("v0 = {} cm/s ({})", fmt_short(run.v0), c.why);
            if d.lean {
                set.miss(
                    Section::TimeSeries,
                    format!("Time series, {name}, {label}, seed {}", run.seed),
                    lean_reason(&run.key, &data.info.db, "time series"),
                );
                continue;
            }
            let s = &d.series;
            let pf = s.t.iter().zip(&s.plate_force);
            force = force.series(Series::new(
                label.clone(),
                pf.map(|(t, f)| PlotPoint::new(t * 1e3, *f)).collect(),
                SeriesStyle::Line,
            ));
            let ek = s.t.iter().zip(&s.e_kinetic);
            energy = energy.series(Series::new(
                label,
                ek.map(|(t, e)| PlotPoint::new(t * 1e3, e / run.e0))
                    .collect(),
                SeriesStyle::Line,
            ));
        }
        let stem = format!("R{}_theta{}", tag(g.radius), tag(g.theta));
        let caption = "Stored time series (seed as in the legend's run: the lowest) of the \
                       runs at the lowest v0, nearest the critical point and at the highest v0. \
                       Forces in dyn, for the disc's thickness of 1 cm, as everywhere in the \
                       report."
            .to_string();
        set.plot(
            Section::TimeSeries,
            format!("force_vs_t_{stem}.svg"),
            force,
            caption.clone(),
            picks.len(),
        )?;
        set.plot(
            Section::TimeSeries,
            format!("energy_vs_t_{stem}.svg"),
            energy,
            caption,
            picks.len(),
        )?;
    }
    Ok(())
}

/// The crack pattern (the disc reassembled) of every chosen job.
pub fn crack_figures(
    set: &mut FigureSet,
    data: &CampaignData,
    fits: &Fits,
    chosen: &[Vec<Chosen>],
    details: &HashMap<String, JobDetail>,
) -> Result<()> {
    for (g, picks) in fits.groups.iter().zip(chosen) {
        for c in picks {
            let run = &data.runs[c.run];
            let title = format!(
                "Crack pattern, R = {} cm, {}, v0 = {} cm/s, seed {} ({})",
                fmt_short(g.radius),
                theta_label(g.theta),
                fmt_short(run.v0),
                run.seed,
                c.why
            );
            match crack_svg(
                run.n_polygons,
                &run.key,
                &data.info.db,
                details.get(&run.key),
            ) {
                Ok(svg) => set.svg(
                    Section::CrackPatterns,
                    crack_file_name(g.radius, g.theta, run.v0, run.seed),
                    &svg,
                    title,
                    format!(
                        "The disc reassembled: every polygon at its initial place, coloured by \
                         the fragment it ends in (grey: the largest), broken beams drawn black. \
                         {}",
                        replay_note(&run.key, &data.info.db)
                    ),
                    1,
                )?,
                Err(reason) => set.miss(Section::CrackPatterns, title, reason),
            }
        }
    }
    Ok(())
}

/// Names the job `key` that made a picture, and the command that replays it from `db`
/// (a 12-digit key prefix, as `shatter status` prints it).
pub fn replay_note(key: &str, db: &str) -> String {
    let short = &key[..key.len().min(12)];
    let db = if db == "shatter.sqlite" {
        String::new()
    } else {
        format!(" --db {db}")
    };
    format!(
        "Job `{short}`: `shatter simulate --key {short}{db} --picture crack.svg --vtk frames` \
         redraws it and writes its frames for ParaView."
    )
}

/// Why a picture of the lean run `key` is not drawn: a lean export left out its `what`;
/// with the command that recomputes it from `db` (`replay_note`).
fn lean_reason(key: &str, db: &str, what: &str) -> String {
    format!(
        "a lean export left out the run's {what}. {}",
        replay_note(key, db)
    )
}

/// Rebuilds the disc of the stored job `key` (of database `db`) and draws its crack
/// pattern; checks that the rebuilt disc is the stored one (polygon count, beam
/// indices). Refuses a lean run, whose broken beams are not stored: its picture would
/// be the intact disc.
fn crack_svg(
    n_polygons: i64,
    key: &str,
    db: &str,
    detail: Option<&JobDetail>,
) -> std::result::Result<String, String> {
    let d = detail.ok_or("the job's parameters are not in the database")?;
    if d.lean {
        return Err(lean_reason(key, db, "broken beams"));
    }
    let params: Params = serde_json::from_str(&d.params_json)
        .map_err(|e| format!("stored parameters do not parse: {e}"))?;
    pictures::stored_run(&params, n_polygons, &d.breaks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Disc;

    #[test]
    fn replay_notes_name_the_key_and_the_database() {
        let key = "0123456789abcdef0123";
        let n = replay_note(key, "runs/demo.sqlite");
        assert!(n.contains("Job `0123456789ab`"), "{n}");
        assert!(
            n.contains("`shatter simulate --key 0123456789ab --db runs/demo.sqlite --picture"),
            "{n}"
        );
        assert!(!replay_note(key, "shatter.sqlite").contains("--db"));
    }

    #[test]
    fn tags_are_file_name_safe() {
        assert_eq!(tag(30.0), "30");
        assert_eq!(tag(2.5), "2p5");
        assert_eq!(tag(-1.0), "m1");
    }

    #[test]
    fn crack_picture_refuses_a_mismatched_disc_and_a_lean_run() {
        const KEY: &str = "0123456789abcdef";
        const DB: &str = "runs/x.sqlite";
        let p = Params {
            radius: 3.0,
            ..Params::default()
        };
        let disc = Disc::build(&p).unwrap();
        let json = serde_json::to_string(&p).unwrap();
        let beam = &disc.beams[0];
        let good = JobDetail {
            params_json: json.clone(),
            breaks: vec![crate::sim::Break {
                beam: 0,
                i: beam.i,
                j: beam.j,
                t: 1e-4,
                step: 3,
            }],
            ..JobDetail::default()
        };
        let n = disc.polygons.len() as i64;
        let svg = crack_svg(n, KEY, DB, Some(&good)).unwrap();
        assert!(
            svg.contains("<svg") && svg.contains("1 broken beam, N_f = "),
            "{svg}"
        );
        let e = crack_svg(n + 1, KEY, DB, Some(&good)).unwrap_err();
        assert!(e.contains("polygons"), "{e}");
        let mut bad = good.clone();
        bad.breaks[0].beam = disc.beams.len() as u32 + 5;
        assert!(crack_svg(n, KEY, DB, Some(&bad))
            .unwrap_err()
            .contains("not a beam"));
        assert!(crack_svg(n, KEY, DB, None).is_err());
        // A lean run's beams were left out: no picture of an intact disc, a reason.
        let lean = JobDetail {
            breaks: Vec::new(),
            lean: true,
            ..good
        };
        let e = crack_svg(n, KEY, DB, Some(&lean)).unwrap_err();
        assert!(
            e.contains("a lean export left out the run's broken beams. Job `0123456789ab`")
                && e.contains("--key 0123456789ab --db runs/x.sqlite"),
            "{e}"
        );
    }
}
