//! `fits.json`, the report's model of every fit of a campaign: one row per entry of
//! each of its tables (a missing number is `None`, `null` in the JSON) and the notes
//! that say why each number is missing, all derived from [`Fits`] and serialised with
//! serde (through [`serde_json::Value`], whose objects keep their keys sorted). The
//! CSV and Markdown tables of the report are rendered from the same rows
//! (`tables.rs`); what only a table shows (its `note` column, the sizes of the
//! velocity-scaling fits) is carried in fields that the JSON skips.

use serde::Serialize;
use serde_json::Value;

use super::format::fmt_num;

use crate::analysis::{
    collapse_of, CampaignData, CriticalMethod, CriticalPoint, CriticalSpeed, Estimate, Fits,
    GroupFits, LogLinearFit, Missing, SideFit, Stat, TauAt, VnCollapse,
};

/// Seconds to milliseconds.
pub const MS: f64 = 1e3;

/// `fits.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FitsJson {
    /// The campaign.
    pub campaign: String,
    /// Finished runs used.
    pub runs: usize,
    /// Code and model versions of the runs.
    pub versions: Vec<VersionRow>,
    /// Critical points, per (R, theta) and criterion.
    pub critical_points: Vec<CriticalRow>,
    /// The logistic fall of m_max, per (R, theta): a second estimate of the m_max
    /// inflection, which the other fits do not use.
    pub mmax_logistic: Vec<LogisticRow>,
    /// tau, per (R, theta), velocity and estimator.
    pub tau: Vec<TauRow>,
    /// The N_f fits, per (R, theta) and side of v_c.
    pub nf_fit: Vec<SideRow>,
    /// The damage fits, per (R, theta) and side of v_c.
    pub damage_fit: Vec<SideRow>,
    /// The velocity-distribution scaling exponents.
    pub velocity_scaling: ScalingRow,
    /// The collapse onto v_n, per radius and observable.
    pub vn_collapse: Vec<CollapseRow>,
    /// The same over the seeds that every grid point of the radius has.
    pub vn_collapse_matched: Vec<MatchedRow>,
    /// Plate timing per grid point (times in ms).
    pub plate_timing: Vec<PlateRow>,
    /// Why each missing number is missing.
    pub notes: Vec<Note>,
}

/// How many runs one code and model version made.
#[derive(Debug, Clone, Serialize)]
pub struct VersionRow {
    /// `jobs.code_version` (`null` if not recorded).
    pub code_version: Option<String>,
    /// `jobs.model_version`.
    pub model_version: i64,
    /// Finished runs.
    pub runs: usize,
}

/// One critical point (speeds in cm/s, the specific energy in erg/g).
#[derive(Debug, Clone, Serialize)]
pub struct CriticalRow {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// The criterion.
    pub method: &'static str,
    /// v0_c (cm/s).
    pub v0_c: Option<f64>,
    /// Its bootstrap error (cm/s).
    pub v0_c_err: Option<f64>,
    /// vn_c (cm/s).
    pub vn_c: Option<f64>,
    /// Its bootstrap error (cm/s).
    pub vn_c_err: Option<f64>,
    /// E0/m_tot at v0_c (erg/g).
    pub specific_energy_c: Option<f64>,
    /// Its bootstrap error (erg/g).
    pub specific_energy_c_err: Option<f64>,
    /// Runs of the (R, theta).
    pub runs: usize,
    /// The table's note: why the point is missing, or that it has no error.
    #[serde(skip)]
    pub note: String,
    /// Rounds of `shatter refine` whose velocities the (R, theta) has (0: none).
    pub rounds: u32,
    /// The grid extremum of the criterion: the grid maximum of a peak, the midpoint of
    /// the steepest grid segment of the inflection (cm/s).
    pub grid_extremum_v0: Option<f64>,
    /// The bracket of the grid extremum: its neighbours on the curve (cm/s).
    pub bracket_v0: Option<[f64; 2]>,
    /// The grid interval v0_c lies in (cm/s).
    pub gap_v0: Option<[f64; 2]>,
    /// v0_c lies outside `bracket_v0`: the parabola extrapolated it.
    pub outside_bracket: Option<bool>,
    /// `gap_v0` is wider than four bootstrap errors: the grid is too coarse around
    /// v0_c to resolve it.
    pub coarse_grid: Option<bool>,
}

/// The logistic fall of m_max/m_tot of one (R, theta) (speeds in cm/s, the specific
/// energy in erg/g, masses over m_tot).
#[derive(Debug, Clone, Serialize)]
pub struct LogisticRow {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// The centre v0_c, the inflection of the fitted curve in ln v0 (cm/s).
    pub v0_c: Option<f64>,
    /// Its bootstrap error over seeds (cm/s).
    pub v0_c_err: Option<f64>,
    /// vn_c (cm/s).
    pub vn_c: Option<f64>,
    /// Its bootstrap error (cm/s).
    pub vn_c_err: Option<f64>,
    /// E0/m_tot at v0_c (erg/g).
    pub specific_energy_c: Option<f64>,
    /// Its bootstrap error (erg/g).
    pub specific_energy_c_err: Option<f64>,
    /// The plateau below the fall (m_max/m_tot).
    pub m_hi: Option<f64>,
    /// The plateau above the fall (m_max/m_tot).
    pub m_lo: Option<f64>,
    /// The width of the fall in ln v0.
    pub width: Option<f64>,
    /// Root-mean-square residual of the runs about the curve (m_max/m_tot).
    pub rms: Option<f64>,
    /// Runs of the (R, theta).
    pub runs: usize,
    /// The table's note: why the fall is missing, or that it has no error.
    #[serde(skip)]
    pub note: String,
}

/// One side of a log/linear fit.
#[derive(Debug, Clone, Serialize)]
pub struct SideRow {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// `above` or `below` v_c.
    pub side: &'static str,
    /// Slope (per e-fold above, s/cm below).
    pub slope: Option<f64>,
    /// Its error.
    pub slope_err: Option<f64>,
    /// Intercept.
    pub intercept: Option<f64>,
    /// Its error.
    pub intercept_err: Option<f64>,
    /// R^2.
    pub r2: Option<f64>,
    /// Runs in the fit.
    pub n: Option<usize>,
    /// The table's note: why the fit is missing.
    #[serde(skip)]
    pub note: String,
}

/// tau at one velocity by one estimator.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum TauRow {
    /// Least squares on the log-binned histogram.
    Ls {
        /// Disc radius R (cm).
        radius: f64,
        /// Impact angle (degrees).
        theta: f64,
        /// Impact speed (cm/s).
        v0: f64,
        /// `ls`.
        method: &'static str,
        /// tau.
        tau: Option<f64>,
        /// Its error.
        tau_err: Option<f64>,
        /// Lower end of the fitted mass range (g).
        m_min: Option<f64>,
        /// Upper end of the fitted mass range (g).
        m_hi: Option<f64>,
        /// Fragments in the range.
        n: Option<usize>,
        /// R^2 of the line.
        r2: Option<f64>,
        /// Whether v0 is the grid velocity nearest v0_c.
        at_critical: bool,
        /// Runs pooled.
        runs: usize,
        /// The table's note: the bins and R^2 of the fit, or why it is missing.
        #[serde(skip)]
        note: String,
    },
    /// Maximum likelihood.
    Mle {
        /// Disc radius R (cm).
        radius: f64,
        /// Impact angle (degrees).
        theta: f64,
        /// Impact speed (cm/s).
        v0: f64,
        /// `mle`.
        method: &'static str,
        /// tau.
        tau: Option<f64>,
        /// Its error.
        tau_err: Option<f64>,
        /// m_min of the tail (g).
        m_min: Option<f64>,
        /// Fragments in the tail.
        n: Option<usize>,
        /// Goodness-of-fit p-value.
        p_value: Option<f64>,
        /// Whether v0 is the grid velocity nearest v0_c.
        at_critical: bool,
        /// Runs pooled.
        runs: usize,
        /// The table's note: the bins and R^2 of the fit, or why it is missing.
        #[serde(skip)]
        note: String,
    },
}

/// The velocity-distribution scaling exponents (dimensionless) and where they were
/// fitted.
#[derive(Debug, Clone, Serialize)]
pub struct ScalingRow {
    /// alpha (n(v_x) over v0).
    pub alpha: Option<f64>,
    /// Its error.
    pub alpha_err: Option<f64>,
    /// beta (n(v_y) over v0).
    pub beta: Option<f64>,
    /// Its error.
    pub beta_err: Option<f64>,
    /// lambda1 (the shift of n(v_y) over v0).
    pub lambda1: Option<f64>,
    /// Its error.
    pub lambda1_err: Option<f64>,
    /// gamma (n(v_y) over R).
    pub gamma: Option<f64>,
    /// Its error.
    pub gamma_err: Option<f64>,
    /// lambda2 (the shift of n(v_y) over R).
    pub lambda2: Option<f64>,
    /// Its error.
    pub lambda2_err: Option<f64>,
    /// The radius of the v0 collapse (cm).
    pub radius: Option<f64>,
    /// The angle of both collapses (degrees).
    pub theta: Option<f64>,
    /// The velocity of the R collapse (cm/s).
    pub v0: Option<f64>,
    /// What the table adds to each collapse, in the order alpha, (beta, lambda1),
    /// (gamma, lambda2).
    #[serde(skip)]
    pub sizes: [ScalingSize; 3],
}

/// What a collapse of the velocity scaling was fitted on, for the table.
#[derive(Debug, Clone, Default)]
pub struct ScalingSize {
    /// Groups (velocities or radii) of the collapse, if it was made.
    pub groups: Option<usize>,
    /// Fragments in them, if it was made.
    pub samples: Option<usize>,
    /// Runs of the groups, if they could be formed.
    pub runs: Option<usize>,
    /// The table's note: the collapse measure A^2, or why it is missing.
    pub note: String,
}

/// The collapse onto v_n of one observable at one radius (dimensionless spreads).
#[derive(Debug, Clone, Serialize)]
pub struct CollapseRow {
    /// Disc radius R (cm).
    pub radius: f64,
    /// The observable.
    pub observable: &'static str,
    /// The angles (degrees, descending).
    pub angles: Vec<f64>,
    /// Evaluation points against v_n.
    pub points_vn: usize,
    /// Evaluation points against v0.
    pub points_v0: usize,
    /// The spread against v_n.
    pub spread_vn: Option<f64>,
    /// The spread against v0.
    pub spread_v0: Option<f64>,
    /// spread_vn / spread_v0.
    pub ratio: Option<f64>,
    /// The seed noise on the same scale.
    pub noise: Option<f64>,
    /// The table's note: why numbers are missing.
    #[serde(skip)]
    pub note: String,
}

/// [`CollapseRow`] over the seeds that every grid point of the radius has.
#[derive(Debug, Clone, Serialize)]
pub struct MatchedRow {
    /// The collapse.
    #[serde(flatten)]
    pub collapse: CollapseRow,
    /// The seeds.
    pub seeds: Vec<i64>,
}

/// Plate timing at one grid point (times in ms, means and standard errors over the
/// seeds).
#[derive(Debug, Clone, Serialize)]
pub struct PlateRow {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Impact speed (cm/s).
    pub v0: f64,
    /// Normal speed (cm/s).
    pub vn: f64,
    /// Finished runs.
    pub runs: usize,
    /// Time of the plate-force peak (ms).
    pub t_fmax_ms: f64,
    /// Its standard error (ms).
    pub t_fmax_ms_err: Option<f64>,
    /// Time of the kinetic-energy minimum (ms).
    pub t_ekmin_ms: Option<f64>,
    /// Its standard error (ms).
    pub t_ekmin_ms_err: Option<f64>,
    /// t_ekmin - t_fmax (ms).
    pub dt_ms: Option<f64>,
    /// Its standard error (ms).
    pub dt_ms_err: Option<f64>,
    /// Plate-force peak (dyn per cm of thickness).
    pub f_max: f64,
    /// Its standard error.
    pub f_max_err: Option<f64>,
    /// Kinetic-energy minimum over E0.
    pub ek_min_over_e0: Option<f64>,
    /// Contact duration (ms).
    pub contact_ms: Option<f64>,
    /// Its standard error (ms).
    pub contact_ms_err: Option<f64>,
    /// Sample interval of the series (ms).
    pub sample_ms: Option<f64>,
    /// The table's note: why numbers are missing.
    #[serde(skip)]
    pub note: String,
}

/// Why one estimate is missing, and where.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Note {
    /// The estimate.
    pub what: String,
    /// Disc radius R (cm), where the estimate belongs to one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Impact angle (degrees), where the estimate belongs to one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta: Option<f64>,
    /// Impact speed (cm/s), where the estimate belongs to one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub v0: Option<f64>,
    /// Why it is missing.
    pub reason: String,
}

/// Where a note belongs: (R, theta, v0), as far as known.
type At = (Option<f64>, Option<f64>, Option<f64>);

/// Collects the notes, in the order of `fits.json`.
struct Notes(Vec<Note>);

impl Notes {
    fn add(&mut self, what: &str, at: At, reason: &dyn std::fmt::Display) {
        self.0.push(Note {
            what: what.to_string(),
            radius: at.0,
            theta: at.1,
            v0: at.2,
            reason: reason.to_string(),
        });
    }
}

/// The sides of a log/linear fit: (`above`/`below`, the fit or why there is none).
fn sides(fit: &Estimate<LogLinearFit>) -> [(&'static str, Estimate<&SideFit>); 2] {
    match fit {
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
    }
}

/// A table's note for a missing estimate.
fn missing(e: &dyn std::fmt::Display) -> String {
    format!("missing: {e}")
}

fn side_rows(g: &GroupFits, fit: &Estimate<LogLinearFit>) -> Vec<SideRow> {
    sides(fit)
        .into_iter()
        .map(|(side, f)| {
            let note = f.as_ref().err().map_or_else(String::new, |e| missing(e));
            let f = f.ok();
            SideRow {
                radius: g.radius,
                theta: g.theta,
                side,
                slope: f.map(|f| f.slope),
                slope_err: f.map(|f| f.slope_err),
                intercept: f.map(|f| f.intercept),
                intercept_err: f.map(|f| f.intercept_err),
                r2: f.map(|f| f.r2),
                n: f.map(|f| f.n),
                note,
            }
        })
        .collect()
}

/// The note of a located critical point: no error (one seed), and the grid flags
/// (issue 15, item 19).
fn critical_note(c: &CriticalPoint) -> String {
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

fn critical_row(g: &GroupFits, method: &'static str, c: &Estimate<CriticalPoint>) -> CriticalRow {
    let note = match c {
        Ok(c) => critical_note(c),
        Err(e) => missing(e),
    };
    let c = c.as_ref().ok();
    CriticalRow {
        radius: g.radius,
        theta: g.theta,
        method,
        v0_c: c.map(|c| c.v0_c),
        v0_c_err: c.map(|c| c.v0_c_err),
        vn_c: c.map(|c| c.vn_c),
        vn_c_err: c.map(|c| c.vn_c_err),
        specific_energy_c: c.map(|c| c.specific_energy_c),
        specific_energy_c_err: c.map(|c| c.specific_energy_c_err),
        runs: g.runs.len(),
        note,
        rounds: g.rounds,
        grid_extremum_v0: c.map(|c| c.grid.bracket.extremum),
        bracket_v0: c.map(|c| [c.grid.bracket.lo, c.grid.bracket.hi]),
        gap_v0: c.map(|c| [c.grid.gap_lo, c.grid.gap_hi]),
        outside_bracket: c.map(|c| c.grid.outside_bracket),
        coarse_grid: c.map(|c| c.grid.coarse),
    }
}

fn logistic_row(g: &GroupFits) -> LogisticRow {
    let f = g.logistic.as_ref().ok();
    let note = match &g.logistic {
        Ok(f) if f.v0_c_err.is_nan() => "no error: a grid point has a single seed".to_string(),
        Ok(_) => String::new(),
        Err(e) => missing(e),
    };
    let at = f.map(|f| CriticalSpeed::at(f.v0_c, f.v0_c_err, g.theta));
    LogisticRow {
        radius: g.radius,
        theta: g.theta,
        v0_c: at.map(|a| a.v0_c),
        v0_c_err: at.map(|a| a.v0_c_err),
        vn_c: at.map(|a| a.vn_c),
        vn_c_err: at.map(|a| a.vn_c_err),
        specific_energy_c: at.map(|a| a.specific_energy_c),
        specific_energy_c_err: at.map(|a| a.specific_energy_c_err),
        m_hi: f.map(|f| f.m_hi),
        m_lo: f.map(|f| f.m_lo),
        width: f.map(|f| f.width),
        rms: f.map(|f| f.rms),
        runs: g.runs.len(),
        note,
    }
}

fn tau_rows(g: &GroupFits, t: &TauAt) -> [TauRow; 2] {
    let ls_note = match &t.ls {
        Ok(f) => format!("{} bins, R^2 = {}", f.bins_used, fmt_num(f.r2)),
        Err(e) => missing(e),
    };
    let mle_note = match &t.mle {
        Ok(f) => format!("KS distance {}", fmt_num(f.ks_distance)),
        Err(e) => missing(e),
    };
    let ls = t.ls.as_ref().ok();
    let mle = t.mle.as_ref().ok();
    [
        TauRow::Ls {
            radius: g.radius,
            theta: g.theta,
            v0: t.v0,
            method: "ls",
            tau: ls.map(|f| f.tau),
            tau_err: ls.map(|f| f.tau_err),
            m_min: ls.map(|f| f.m_lo),
            m_hi: ls.map(|f| f.m_hi),
            n: ls.map(|f| f.n_in_range),
            r2: ls.map(|f| f.r2),
            at_critical: t.at_critical,
            runs: t.runs,
            note: ls_note,
        },
        TauRow::Mle {
            radius: g.radius,
            theta: g.theta,
            v0: t.v0,
            method: "mle",
            tau: mle.map(|f| f.tau),
            tau_err: mle.map(|f| f.tau_err),
            m_min: mle.map(|f| f.m_min),
            n: mle.map(|f| f.n_tail),
            p_value: mle.and_then(|f| f.p_value),
            at_critical: t.at_critical,
            runs: t.runs,
            note: mle_note,
        },
    ]
}

fn scaling_row(fits: &Fits) -> ScalingRow {
    let s = &fits.scaling;
    let vx = collapse_of(&s.vx).ok();
    let vy = collapse_of(&s.vy).ok();
    let vr = collapse_of(&s.vy_radius).ok();
    ScalingRow {
        alpha: vx.map(|c| c.exponent),
        alpha_err: vx.map(|c| c.exponent_err),
        beta: vy.map(|c| c.exponent),
        beta_err: vy.map(|c| c.exponent_err),
        lambda1: vy.and_then(|c| c.shift),
        lambda1_err: vy.and_then(|c| c.shift_err),
        gamma: vr.map(|c| c.exponent),
        gamma_err: vr.map(|c| c.exponent_err),
        lambda2: vr.and_then(|c| c.shift),
        lambda2_err: vr.and_then(|c| c.shift_err),
        radius: s.radius,
        theta: s.theta,
        v0: s.v0,
        sizes: [&s.vx, &s.vy, &s.vy_radius].map(scaling_size),
    }
}

fn scaling_size(fit: &Estimate<crate::analysis::CollapseFit>) -> ScalingSize {
    let runs = fit
        .as_ref()
        .ok()
        .map(|f| f.members.iter().map(Vec::len).sum::<usize>());
    match collapse_of(fit) {
        Ok(c) => ScalingSize {
            groups: Some(c.groups),
            samples: Some(c.samples),
            runs,
            note: format!("A^2 = {}", fmt_num(c.measure)),
        },
        Err(e) => ScalingSize {
            groups: None,
            samples: None,
            runs,
            note: missing(&e),
        },
    }
}

/// One collapse as a row (missing values `None`).
/// The table's note of a collapse: each missing number's reason, once.
fn collapse_note(c: &VnCollapse) -> String {
    let mut why: Vec<String> = Vec::new();
    let mut add = |label: &str, e: &Missing| {
        if !why.iter().any(|w| w.ends_with(e.to_string().as_str())) {
            why.push(format!("{label}: {e}"));
        }
    };
    for (label, e) in [("spread v_n", &c.vn.spread), ("spread v0", &c.v0.spread)] {
        if let Err(e) = e {
            add(label, e);
        }
    }
    if let (Err(e), Ok(_), Ok(_)) = (&c.ratio, &c.vn.spread, &c.v0.spread) {
        add("ratio", e);
    }
    if let Err(e) = c.noise() {
        add("noise", e);
    }
    if why.is_empty() {
        String::new()
    } else {
        missing(&why.join("; "))
    }
}

fn collapse_row(c: &VnCollapse) -> CollapseRow {
    CollapseRow {
        radius: c.radius,
        observable: c.observable,
        angles: c.angles.clone(),
        points_vn: c.vn.points,
        points_v0: c.v0.points,
        spread_vn: c.vn.spread.as_ref().ok().copied(),
        spread_v0: c.v0.spread.as_ref().ok().copied(),
        ratio: c.ratio.as_ref().ok().copied(),
        noise: c.noise().as_ref().ok().copied(),
        note: collapse_note(c),
    }
}

/// A mean and its standard error in ms.
fn ms(s: &Estimate<Stat>) -> (Option<f64>, Option<f64>) {
    let s = s.as_ref().ok();
    (s.map(|s| s.mean * MS), s.and_then(|s| s.se).map(|e| e * MS))
}

fn plate_row(p: &crate::analysis::PlateTiming) -> PlateRow {
    let (t_ekmin_ms, t_ekmin_ms_err) = ms(&p.t_ekmin);
    let (dt_ms, dt_ms_err) = ms(&p.dt);
    let (contact_ms, contact_ms_err) = ms(&p.contact);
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
        String::new()
    } else {
        missing(&why.join("; "))
    };
    PlateRow {
        radius: p.radius,
        theta: p.theta,
        v0: p.v0,
        vn: p.vn,
        runs: p.runs,
        t_fmax_ms: p.t_fmax.mean * MS,
        t_fmax_ms_err: p.t_fmax.se.map(|e| e * MS),
        t_ekmin_ms,
        t_ekmin_ms_err,
        dt_ms,
        dt_ms_err,
        f_max: p.f_max.mean,
        f_max_err: p.f_max.se,
        ek_min_over_e0: p.ek_min_over_e0.as_ref().ok().copied(),
        contact_ms,
        contact_ms_err,
        sample_ms: p.sample.as_ref().ok().map(|s| s * MS),
        note,
    }
}

/// Why each estimate of `fits` is missing, in the order of `fits.json`: per (R, theta)
/// the critical points, tau without a critical point, the N_f and damage fits, tau
/// per velocity; then the velocity scaling, the collapse onto v_n (each spread or noise
/// that is missing, and a missing ratio whose spreads are both there) and the plate
/// timing (per grid point whose kinetic-energy minimum or contact is missing; one note
/// for the campaign instead when no run has a stored time series).
pub fn notes(data: &CampaignData, fits: &Fits) -> Vec<Note> {
    let mut notes = Notes(Vec::new());
    for g in &fits.groups {
        let at = (Some(g.radius), Some(g.theta), None);
        for (m, c) in &g.critical {
            if let Err(e) = c {
                notes.add(&format!("critical point ({})", m.name()), at, e);
            }
        }
        if let Err(e) = &g.logistic {
            notes.add("critical point (mmax_logistic)", at, e);
        }
        if let Err(e) = &g.primary {
            notes.add("tau", at, &format!("no critical point: {e}"));
        }
        for (what, fit) in [("N_f fit", &g.nf), ("damage fit", &g.damage)] {
            for (side, f) in sides(fit) {
                if let Err(e) = &f {
                    notes.add(&format!("{what} ({side} v_c)"), at, e);
                }
            }
        }
        for t in &g.tau {
            let at = (Some(g.radius), Some(g.theta), Some(t.v0));
            if let Err(e) = &t.ls {
                notes.add("tau (ls)", at, e);
            }
            if let Err(e) = &t.mle {
                notes.add("tau (mle)", at, e);
            }
        }
    }
    let s = &fits.scaling;
    for (what, e) in [
        (
            "velocity scaling alpha (n(v_x) over v0)",
            collapse_of(&s.vx),
        ),
        (
            "velocity scaling beta, lambda1 (n(v_y) over v0)",
            collapse_of(&s.vy),
        ),
        (
            "velocity scaling gamma, lambda2 (n(v_y) over R)",
            collapse_of(&s.vy_radius),
        ),
    ] {
        if let Err(e) = e {
            notes.add(what, (None, None, None), &e);
        }
    }
    for c in &fits.vn_collapse {
        let at = (Some(c.radius), None, None);
        let what = |field: &str| format!("collapse onto v_n ({}): {field}", c.observable);
        for (field, e) in [
            ("spread_vn", &c.vn.spread),
            ("spread_v0", &c.v0.spread),
            ("noise", c.noise()),
        ] {
            if let Err(e) = e {
                notes.add(&what(field), at, e);
            }
        }
        if let (Err(e), Ok(_), Ok(_)) = (&c.ratio, &c.vn.spread, &c.v0.spread) {
            notes.add(&what("ratio"), at, e);
        }
    }
    let any_series = data.series.iter().any(Option::is_some);
    if !any_series && !fits.plate_timing.is_empty() {
        notes.add(
            "plate timing (t_Ekmin, contact)",
            (None, None, None),
            &"no run of the campaign has a stored time series",
        );
    }
    if any_series {
        for p in &fits.plate_timing {
            let at = (Some(p.radius), Some(p.theta), Some(p.v0));
            if let Err(e) = &p.t_ekmin {
                notes.add("plate timing (t_Ekmin)", at, e);
            }
            if let (Err(e), Ok(_)) = (&p.contact, &p.t_ekmin) {
                notes.add("plate timing (contact)", at, e);
            }
        }
    }
    notes.0
}

impl FitsJson {
    /// The model of `fits.json` for campaign `name`.
    pub fn new(name: &str, data: &CampaignData, fits: &Fits) -> FitsJson {
        let g = &fits.groups;
        FitsJson {
            campaign: name.to_string(),
            runs: data.runs.len(),
            versions: data
                .versions
                .iter()
                .map(|v| VersionRow {
                    code_version: v.code_version.clone(),
                    model_version: v.model_version,
                    runs: v.runs,
                })
                .collect(),
            critical_points: g
                .iter()
                .flat_map(|g| {
                    g.critical
                        .iter()
                        .map(move |(m, c)| critical_row(g, m.name(), c))
                })
                .collect(),
            mmax_logistic: g.iter().map(logistic_row).collect(),
            tau: g
                .iter()
                .flat_map(|g| g.tau.iter().flat_map(move |t| tau_rows(g, t)))
                .collect(),
            nf_fit: g.iter().flat_map(|g| side_rows(g, &g.nf)).collect(),
            damage_fit: g.iter().flat_map(|g| side_rows(g, &g.damage)).collect(),
            velocity_scaling: scaling_row(fits),
            vn_collapse: fits.vn_collapse.iter().map(collapse_row).collect(),
            vn_collapse_matched: fits
                .vn_collapse_matched
                .iter()
                .map(|m| MatchedRow {
                    collapse: collapse_row(&m.collapse),
                    seeds: m.seeds.clone(),
                })
                .collect(),
            plate_timing: fits.plate_timing.iter().map(plate_row).collect(),
            notes: notes(data, fits),
        }
    }

    /// As a JSON value (objects with sorted keys, non-finite numbers `null`).
    pub fn to_value(&self) -> Value {
        serde_json::to_value(self).expect("the rows serialise: plain numbers and strings")
    }

    /// The text of `fits.json`: pretty-printed, with a final newline.
    pub fn to_text(&self) -> String {
        let v = self.to_value();
        serde_json::to_string_pretty(&v).unwrap_or_else(|_| v.to_string()) + "\n"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::fit_all;
    use crate::analysis::vn_collapse::{vn_collapse, COLLAPSE_OBSERVABLES};
    use crate::store::campaign_results::testdb::{empty, insert, FakeRun};
    use serde_json::json;

    /// `fits.json` of campaign `name` as a JSON value.
    fn to_json(name: &str, data: &CampaignData, fits: &Fits) -> Value {
        FitsJson::new(name, data, fits).to_value()
    }

    /// Campaign `name` of the synthetic store, as the report loads it.
    fn load(conn: &rusqlite::Connection, name: &str, db: &str) -> CampaignData {
        crate::report::build::load(conn, name, db, None).unwrap()
    }

    use crate::analysis::fits::tests::{quick, synthetic};

    #[test]
    fn known_answers_are_assembled() {
        // The data and the analysis' numbers: `analysis::fits`'s tests.
        let data = crate::analysis::fits::tests::synthetic_campaign();
        let fits = fit_all(&data, &quick());
        let g = &fits.groups[0];
        let c = g.primary.as_ref().unwrap();
        let nf = g.nf.as_ref().unwrap().above.as_ref().unwrap();
        let at = g.tau.iter().find(|t| t.at_critical).unwrap();
        let mle = at.mle.as_ref().unwrap();
        let s = &fits.scaling;
        let vx = collapse_of(&s.vx).unwrap();
        let vy = collapse_of(&s.vy).unwrap();

        // fits.json: the documented keys, and nulls with notes for R = 20 cm.
        let json = to_json("syn", &data, &fits);
        let crit = json["critical_points"].as_array().unwrap();
        assert_eq!(crit.len(), 6);
        for c in crit {
            for k in [
                "radius",
                "theta",
                "method",
                "v0_c",
                "v0_c_err",
                "vn_c",
                "vn_c_err",
                "specific_energy_c",
            ] {
                assert!(c.get(k).is_some(), "{k} in {c}");
            }
        }
        let peak = crit
            .iter()
            .find(|c| c["radius"] == 10.0 && c["method"] == "m2nd_peak")
            .unwrap();
        assert_eq!(peak["v0_c"].as_f64(), Some(c.v0_c));
        assert_eq!(
            peak["specific_energy_c"].as_f64(),
            Some(0.5 * c.v0_c * c.v0_c)
        );
        let r20: Vec<&Value> = crit.iter().filter(|c| c["radius"] == 20.0).collect();
        assert!(r20.iter().all(|c| c["v0_c"].is_null()));
        let notes = json["notes"].as_array().unwrap();
        let about_r20 = |prefix: &str| {
            notes
                .iter()
                .any(|n| n["radius"] == 20.0 && n["what"].as_str().unwrap().starts_with(prefix))
        };
        assert!(about_r20("critical point (m2nd_peak)"));
        assert!(about_r20("N_f fit (above v_c)"));
        assert!(about_r20("damage fit (below v_c)"));
        let nf_json = json["nf_fit"].as_array().unwrap();
        assert_eq!(nf_json.len(), 4);
        let above = nf_json
            .iter()
            .find(|f| f["radius"] == 10.0 && f["side"] == "above")
            .unwrap();
        assert_eq!(above["slope"].as_f64(), Some(nf.slope));
        for k in ["slope_err", "intercept", "intercept_err", "r2"] {
            assert!(above[k].is_f64(), "{k}");
        }
        let tau = json["tau"].as_array().unwrap();
        assert_eq!(tau.len(), 2 * g.tau.len());
        let mle_json = tau
            .iter()
            .find(|t| t["method"] == "mle" && t["v0"] == 250.0)
            .unwrap();
        assert_eq!(mle_json["tau"].as_f64(), Some(mle.tau));
        assert_eq!(mle_json["n"].as_u64(), Some(mle.n_tail as u64));
        let vs = &json["velocity_scaling"];
        assert_eq!(vs["alpha"].as_f64(), Some(vx.exponent));
        assert_eq!(vs["lambda1_err"].as_f64(), vy.shift_err);
        for k in ["gamma", "gamma_err", "lambda2", "lambda2_err"] {
            assert!(vs.get(k).is_some(), "{k}");
        }
    }

    /// The shape of a JSON value: each number, string, bool or null by its kind; an
    /// array of objects as one object with, per key, the kinds its entries have
    /// (`number | null` where some are missing, `absent` where some lack the key);
    /// other arrays by the kinds of their
    /// elements.
    fn shape(v: &Value) -> Value {
        fn kind(v: &Value) -> &'static str {
            match v {
                Value::Null => "null",
                Value::Bool(_) => "bool",
                Value::Number(_) => "number",
                Value::String(_) => "string",
                Value::Array(_) => "array",
                Value::Object(_) => "object",
            }
        }
        fn union(kinds: &mut Vec<&'static str>, k: &'static str) {
            if !kinds.contains(&k) {
                kinds.push(k);
                kinds.sort_unstable();
            }
        }
        match v {
            Value::Object(m) => {
                Value::Object(m.iter().map(|(k, v)| (k.clone(), shape(v))).collect())
            }
            Value::Array(a) if !a.is_empty() && a.iter().all(Value::is_object) => {
                let mut keys: std::collections::BTreeMap<String, Vec<&'static str>> =
                    std::collections::BTreeMap::new();
                for e in a {
                    for k in e.as_object().unwrap().keys() {
                        keys.entry(k.clone()).or_default();
                    }
                }
                for e in a {
                    for (k, kinds) in keys.iter_mut() {
                        union(kinds, e.get(k).map_or("absent", kind));
                    }
                }
                let one: serde_json::Map<String, Value> = keys
                    .into_iter()
                    .map(|(k, kinds)| (k, Value::from(kinds.join(" | "))))
                    .collect();
                Value::Array(vec![Value::Object(one)])
            }
            Value::Array(a) => {
                let mut kinds = Vec::new();
                for e in a {
                    union(&mut kinds, kind(e));
                }
                Value::Array(kinds.into_iter().map(Value::from).collect())
            }
            other => Value::from(kind(other)),
        }
    }

    /// The keys of `fits.json` and the kinds of their values, for a campaign with a
    /// critical point, tau, the velocity collapse (R = 10 cm) and one without (R = 20
    /// cm): a renamed, dropped or retyped field shows as a snapshot diff.
    #[test]
    fn fits_json_has_its_documented_shape() {
        let conn = empty();
        insert(&conn, "syn", &synthetic(), &[]);
        let data = load(&conn, "syn", "mem");
        let fits = fit_all(&data, &quick());
        let json = shape(&to_json("syn", &data, &fits));
        insta::assert_snapshot!(serde_json::to_string_pretty(&json).unwrap());
    }

    /// The spread against v_n of d at R = 5 cm, as the analysis gives it.
    fn d_spread(data: &CampaignData) -> f64 {
        let list = vn_collapse(&data.points);
        let d = list
            .iter()
            .find(|c| c.radius == 5.0 && c.observable == "d")
            .unwrap();
        *d.vn.spread.as_ref().unwrap()
    }

    #[test]
    fn curves_of_v_n_collapse_against_v_n_and_not_against_v0() {
        // The data and the analysis' numbers: `analysis::vn_collapse`'s tests.
        let data = crate::analysis::vn_collapse::tests::three_angles();
        let got = d_spread(&data);
        // fits.json and the table.
        let fits = fit_all(&data, &quick());
        let json = to_json("vn", &data, &fits);
        let entries = json["vn_collapse"].as_array().unwrap();
        assert_eq!(entries.len(), 10);
        for e in entries {
            for k in [
                "radius",
                "observable",
                "angles",
                "points_vn",
                "points_v0",
                "spread_vn",
                "spread_v0",
                "ratio",
                "noise",
            ] {
                assert!(e.get(k).is_some(), "{k} in {e}");
            }
        }
        let dj = entries
            .iter()
            .find(|e| e["radius"] == 5.0 && e["observable"] == "d")
            .unwrap();
        assert_eq!(dj["spread_vn"].as_f64(), Some(got));
        assert_eq!(dj["angles"], json!([90.0, 60.0, 45.0]));
        let notes = json["notes"].as_array().unwrap();
        assert!(notes
            .iter()
            .any(|n| n["what"] == "collapse onto v_n (N_f): noise" && n["radius"] == 3.0));
        let t = crate::report::tables::vn_collapse_table(
            &FitsJson::new("vn", &data, &fits).vn_collapse,
        );
        assert_eq!(t.rows.len(), 10);
        let csv = t.to_csv();
        assert!(csv.starts_with(
            "R (cm),observable,angles,points v_n,points v0,spread v_n,spread v0,ratio,noise,note\n"
        ));
        assert!(csv.contains("5,d,\"90, 60, 45\",6,14,"), "{csv}");
    }

    #[test]
    fn matched_seeds_take_out_the_seed_scatter() {
        // The data and the analysis' numbers: `analysis::vn_collapse`'s tests.
        let data = crate::analysis::vn_collapse::tests::matched_seeds();
        // In fits.json and the table, with the seeds.
        let fits = fit_all(&data, &quick());
        let json = to_json("m", &data, &fits);
        let collapse = serde_json::json!({
            "vn_collapse": shape(&json["vn_collapse"]),
            "vn_collapse_matched": shape(&json["vn_collapse_matched"]),
        });
        insta::assert_snapshot!(serde_json::to_string_pretty(&collapse).unwrap());
        let e = &json["vn_collapse_matched"][0];
        assert_eq!(e["seeds"], json!([1]));
        assert_eq!(e["radius"], 5.0);
        let t = crate::report::tables::vn_collapse_matched_table(
            &FitsJson::new("m", &data, &fits).vn_collapse_matched,
        );
        assert!(
            t.to_csv().starts_with("R (cm),seeds,observable,"),
            "{}",
            t.to_csv()
        );
        assert_eq!(t.rows.len(), COLLAPSE_OBSERVABLES.len());
    }

    #[test]
    fn plate_timing_has_the_known_times() {
        // The data and the analysis' numbers: `analysis::plate_timing`'s tests.
        let data = crate::analysis::plate_timing::tests::known_timing();
        // fits.json in ms, a note for the point without a series.
        let fits = fit_all(&data, &quick());
        let json = to_json("pt", &data, &fits);
        let e = &json["plate_timing"][0];
        for (k, want) in [
            ("t_fmax_ms", 2.1),
            ("t_fmax_ms_err", 0.1 / 3f64.sqrt()),
            ("t_ekmin_ms", 2.2),
            ("dt_ms", 0.1),
            ("f_max", 2e6),
            ("ek_min_over_e0", 0.1),
            ("contact_ms", 3.9),
            ("contact_ms_err", 0.1 / 3f64.sqrt()),
            ("sample_ms", 0.1),
        ] {
            let got = e[k].as_f64().unwrap();
            assert!(
                (got - want).abs() < 1e-6 * want.abs().max(1.0),
                "{k}: {got}"
            );
        }
        for k in [
            "radius",
            "theta",
            "v0",
            "vn",
            "runs",
            "t_ekmin_ms_err",
            "dt_ms_err",
            "f_max_err",
        ] {
            assert!(e.get(k).is_some(), "{k}");
        }
        let e = &json["plate_timing"][1];
        assert!(e["t_ekmin_ms"].is_null() && e["contact_ms"].is_null());
        assert!(e["f_max"].as_f64().is_some() && e["f_max_err"].is_null());
        let notes = json["notes"].as_array().unwrap();
        assert!(notes
            .iter()
            .any(|n| n["what"] == "plate timing (t_Ekmin)" && n["v0"] == 500.0));
        let t = crate::report::tables::plate_timing_table(
            &FitsJson::new("pt", &data, &fits).plate_timing,
        );
        let md = t.to_markdown();
        assert!(md.contains("| 30 | 90 | 250 |"), "{md}");
        assert!(md.contains("t_Ekmin - t_Fmax (ms)"), "{md}");
    }

    #[test]
    fn a_sweep_without_a_peak_gives_reasons_not_numbers() {
        let conn = empty();
        let runs: Vec<FakeRun> = synthetic()
            .into_iter()
            .filter(|r| r.radius == 10.0 && r.v0 <= 200.0)
            .map(|mut r| {
                // M2/M1 rising with v0 (no peak inside the sweep either).
                r.fragments = vec![(r.m_max, 0.0, 0.0), (r.v0 / 50.0, 0.0, 0.0)];
                r
            })
            .collect();
        insert(&conn, "low", &runs, &[]);
        let data = load(&conn, "low", "mem");
        let fits = fit_all(&data, &quick());
        let g = &fits.groups[0];
        assert!(g.primary.is_err());
        assert!(g.tau.is_empty());
        let json = to_json("low", &data, &fits);
        for key in ["critical_points", "nf_fit", "damage_fit"] {
            for e in json[key].as_array().unwrap() {
                let field = if key == "critical_points" {
                    "v0_c"
                } else {
                    "slope"
                };
                assert!(e[field].is_null(), "{key}: {e}");
            }
        }
        assert!(json["velocity_scaling"]["alpha"].is_null());
        let notes = json["notes"].as_array().unwrap();
        assert!(notes.iter().any(|n| n["what"] == "tau"));
        assert!(notes.iter().any(|n| n["what"]
            .as_str()
            .unwrap()
            .starts_with("velocity scaling alpha")));
    }
}
