//! `fits.json`, the report's model of every fit of a campaign: one row per entry of
//! each of its tables (a missing number is `None`, `null` in the JSON) and the notes
//! that say why each number is missing, all derived from [`Fits`] and serialised with
//! serde (through [`serde_json::Value`], whose objects keep their keys sorted).

use serde::Serialize;
use serde_json::Value;

use crate::analysis::{
    collapse_of, CampaignData, CriticalPoint, Estimate, Fits, GroupFits, LogLinearFit, Missing,
    SideFit, Stat, TauAt, VnCollapse,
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

fn side_rows(g: &GroupFits, fit: &Estimate<LogLinearFit>) -> Vec<SideRow> {
    sides(fit)
        .into_iter()
        .map(|(side, f)| {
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
            }
        })
        .collect()
}

fn critical_row(g: &GroupFits, method: &'static str, c: Option<&CriticalPoint>) -> CriticalRow {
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
        rounds: g.rounds,
        grid_extremum_v0: c.map(|c| c.grid.bracket.extremum),
        bracket_v0: c.map(|c| [c.grid.bracket.lo, c.grid.bracket.hi]),
        gap_v0: c.map(|c| [c.grid.gap_lo, c.grid.gap_hi]),
        outside_bracket: c.map(|c| c.grid.outside_bracket),
        coarse_grid: c.map(|c| c.grid.coarse),
    }
}

fn tau_rows(g: &GroupFits, t: &TauAt) -> [TauRow; 2] {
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
    }
}

/// One collapse as a row (missing values `None`).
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
                        .map(move |(m, c)| critical_row(g, m.name(), c.as_ref().ok()))
                })
                .collect(),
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
    use crate::analysis::dataset::common_seeds;
    use crate::analysis::plate_timing::plate_timing;
    use crate::analysis::powerlaw::sample_power_law;
    use crate::analysis::seeds::points_over;
    use crate::analysis::stats::Resampler;
    use crate::analysis::vn_collapse::{vn_collapse, vn_collapse_matched};
    use crate::analysis::{fit_all, CriticalMethod, FitOptions, PointStats, COLLAPSE_OBSERVABLES};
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

    const VC: f64 = 257.0;
    const TAU: f64 = 1.8;
    const ALPHA: f64 = 0.9;
    const BETA: f64 = 0.6;
    const LAMBDA1: f64 = 0.4;

    /// R = 10 cm, normal impact, v0 = 50..=600 step 50, 5 seeds: m_2nd/m_tot a
    /// log-normal bump peaking at VC, N_f = 20 ln(v_n/VC) + 10 above VC and linear
    /// below, 300 power-law fragments per run (TAU, m_min 1 g) with v_x ~ v0^ALPHA and
    /// v_y = -LAMBDA1 v0 + v0^BETA noise from v0 = 250 on. Plus R = 20 cm with two velocities
    /// only (nothing can be located there).
    fn synthetic() -> Vec<FakeRun> {
        let mut rs = Resampler::new(11);
        let mut runs = Vec::new();
        for i in 1..=12 {
            let v0 = 50.0 * i as f64;
            let z = (v0 / VC).ln() / 0.35;
            for seed in 1..=5 {
                let above = v0 >= VC;
                let nf = if above {
                    20.0 * (v0 / VC).ln() + 10.0
                } else {
                    10.0 * v0 / VC
                };
                // The grid point nearest VC (250) already has the power law.
                let k = if v0 >= 250.0 { 300 } else { 3 };
                let mut fragments: Vec<(f64, f64, f64)> = (0..k)
                    .map(|_| {
                        let m = sample_power_law(&mut rs, TAU, 1.0);
                        let vx = v0.powf(ALPHA) * rs.normal();
                        let vy = -LAMBDA1 * v0 + v0.powf(BETA) * rs.normal();
                        (m, vx, vy)
                    })
                    .collect();
                fragments.sort_by(|a, b| b.0.total_cmp(&a.0));
                runs.push(FakeRun {
                    radius: 10.0,
                    theta: 90.0,
                    v0,
                    seed,
                    m_max: 100.0 / (1.0 + (v0 / VC).powi(3)),
                    m_2nd: 100.0 * (0.25 * (-0.5 * z * z).exp() + 0.005 * rs.normal()),
                    n_fragments: (nf + 0.5 * rs.normal()).round().max(1.0) as i64,
                    damage: 0.01 * v0 / VC,
                    plate_force: 1e6 * v0,
                    fragments,
                });
            }
        }
        for v0 in [100.0, 200.0] {
            runs.push(FakeRun {
                radius: 20.0,
                theta: 90.0,
                v0,
                seed: 1,
                m_max: 90.0,
                m_2nd: 5.0,
                n_fragments: 2,
                damage: 0.01,
                plate_force: 1.0,
                fragments: vec![(90.0, 0.0, 0.0), (5.0, 1.0, -1.0)],
            });
        }
        runs
    }

    fn quick() -> FitOptions {
        FitOptions {
            critical_bootstrap: 100,
            gof_replicates: 20,
            collapse_bootstrap: 20,
            radius_scaling_v0: 400.0,
        }
    }

    #[test]
    fn known_answers_are_recovered_and_assembled() {
        let conn = empty();
        insert(&conn, "syn", &synthetic(), &[]);
        let data = load(&conn, "syn", "mem");
        let fits = fit_all(&data, &quick());
        assert_eq!(fits.groups.len(), 2);
        let g = &fits.groups[0];
        assert_eq!((g.radius, g.theta), (10.0, 90.0));

        // The peak of m_2nd, located between the grid points 250 and 300.
        let c = g.primary.as_ref().unwrap();
        assert_eq!(c.method, CriticalMethod::SecondLargestPeak);
        println!("v0_c = {:.1} +- {:.1}", c.v0_c, c.v0_c_err);
        assert!((c.v0_c - VC).abs() < 3.0 * c.v0_c_err + 5.0, "{c:?}");
        assert!(c.v0_c_err > 0.0);

        // N_f = 20 ln(v_n/v_c) + 10 above.
        let nf = g.nf.as_ref().unwrap().above.as_ref().unwrap();
        println!(
            "a = {:.2} +- {:.2}, N_c = {:.2}",
            nf.slope, nf.slope_err, nf.intercept
        );
        assert!((nf.slope - 20.0).abs() < 3.0 * nf.slope_err + 1.0, "{nf:?}");

        // tau at the velocity nearest v_c (250) and above.
        let at = g.tau.iter().find(|t| t.at_critical).unwrap();
        assert_eq!(at.v0, 250.0);
        assert!(g
            .tau
            .iter()
            .filter(|t| !t.at_critical)
            .all(|t| t.v0 > c.v0_c));
        let mle = at.mle.as_ref().unwrap();
        println!("tau mle = {:.3} +- {:.3}", mle.tau, mle.tau_err);
        assert!((mle.tau - TAU).abs() < 2.0 * mle.tau_err + 0.03, "{mle:?}");
        assert!(mle.p_value.is_some());
        let ls = at.ls.as_ref().unwrap();
        println!("tau ls = {:.3} +- {:.3}", ls.tau, ls.tau_err);
        assert!((ls.tau - TAU).abs() < 0.2, "{ls:?}");

        // The velocity collapse over v0 at R = 10 cm.
        let s = &fits.scaling;
        assert_eq!(s.radius, Some(10.0));
        let vx = collapse_of(&s.vx).unwrap();
        let vy = collapse_of(&s.vy).unwrap();
        println!(
            "alpha = {:.3} +- {:.3}, beta = {:.3} +- {:.3}, lambda1 = {:?}",
            vx.exponent, vx.exponent_err, vy.exponent, vy.exponent_err, vy.shift
        );
        assert!(
            (vx.exponent - ALPHA).abs() < 3.0 * vx.exponent_err + 0.05,
            "{vx:?}"
        );
        assert!(
            (vy.exponent - BETA).abs() < 3.0 * vy.exponent_err + 0.05,
            "{vy:?}"
        );
        assert!((vy.shift.unwrap() - LAMBDA1).abs() < 0.05, "{vy:?}");
        // R = 20 cm has no critical point, and two radii are too few: no R collapse.
        assert!(s.v0.is_none());
        assert!(
            matches!(
                collapse_of(&s.vy_radius).unwrap_err(),
                Missing::FewRadii { need: 3, most: 1 }
            ),
            "{:?}",
            s.vy_radius
        );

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

    /// A run of the collapse campaign at normal speed `vn` (cm/s): every observable a
    /// function of v_n only, m_max and m_2nd with a seed offset of +-1 g (se 0.01 in
    /// units of m_tot = 100 g over two seeds), d shifted by `d_offset`.
    fn vn_run(radius: f64, theta: f64, vn: f64, seed: i64, d_offset: f64) -> FakeRun {
        let v0 = vn / theta.to_radians().sin();
        let pm = if seed == 1 { -1.0 } else { 1.0 };
        let m_max = 100.0 / (1.0 + (vn / 250.0).powi(2)) + pm;
        let m_2nd = 5.0 + vn / 100.0 + pm;
        FakeRun {
            radius,
            theta,
            v0,
            seed,
            m_max,
            m_2nd,
            n_fragments: (20.0 * (vn / 100.0).ln()).round() as i64 + 2,
            damage: 0.001 * vn + d_offset,
            plate_force: 1.0,
            fragments: vec![(m_max, 0.0, 0.0), (m_2nd, 0.0, 0.0), (vn / 200.0, 0.0, 0.0)],
        }
    }

    #[test]
    fn curves_of_v_n_collapse_against_v_n_and_not_against_v0() {
        // R = 5 cm: theta = 90, 60, 45 sampled at the same v_n (v0 = v_n / sin theta),
        // two seeds; d at 60 deg shifted by 0.01. R = 3 cm: two angles, one seed (no
        // noise). R = 8 cm: one angle (no entry).
        let vns = [100.0, 150.0, 200.0, 300.0, 400.0, 600.0];
        let mut runs = Vec::new();
        for th in [90.0, 60.0, 45.0] {
            for &vn in &vns {
                for seed in [1, 2] {
                    let offset = if th == 60.0 { 0.01 } else { 0.0 };
                    runs.push(vn_run(5.0, th, vn, seed, offset));
                }
            }
        }
        for th in [90.0, 45.0] {
            runs.extend(vns.iter().map(|&vn| vn_run(3.0, th, vn, 1, 0.0)));
        }
        runs.extend(vns.iter().map(|&vn| vn_run(8.0, 90.0, vn, 1, 0.0)));
        let conn = empty();
        insert(&conn, "vn", &runs, &[]);
        let data = load(&conn, "vn", "mem");
        let list = vn_collapse(&data.points);
        assert_eq!(list.len(), 2 * COLLAPSE_OBSERVABLES.len(), "{list:?}");
        assert!(list.iter().all(|c| c.radius != 8.0));
        let at = |r: f64, q: &str| {
            list.iter()
                .find(|c| c.radius == r && c.observable == q)
                .unwrap()
        };
        for (q, _) in COLLAPSE_OBSERVABLES {
            let c = at(5.0, q);
            assert_eq!(c.angles, vec![90.0, 60.0, 45.0]);
            assert_eq!(c.vn.points, vns.len(), "{c:?}");
            // v0 overlap: [100 / sin 45, 600]: 5 grid v0 of 90 deg (150-600), 4 of 60
            // deg (173-462), 5 of 45 deg (141-566).
            assert_eq!(c.v0.points, 14, "{c:?}");
            let v0 = *c.v0.spread.as_ref().unwrap();
            assert!(v0 > 0.02, "{q}: {c:?}");
            if q != "d" {
                let vn = *c.vn.spread.as_ref().unwrap();
                assert!(vn < 1e-9, "{q}: {c:?}");
                assert!(*c.ratio.as_ref().unwrap() < 1e-6, "{q}: {c:?}");
            }
        }
        // d: offsets 0, 0.01, 0 at every v_n: population sd sqrt(2) 0.01 / 3, over the
        // range of d on [100, 600]: 0.61 - 0.1.
        let d = at(5.0, "d");
        let want = 2f64.sqrt() * 0.01 / 3.0 / 0.51;
        let got = *d.vn.spread.as_ref().unwrap();
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        // m_max/m_tot: se 0.01 at every point, over the range f(100) - f(600).
        let f = |vn: f64| 1.0 / (1.0 + (vn / 250.0f64).powi(2));
        let noise = *at(5.0, "m_max/m_tot").noise().as_ref().unwrap();
        assert!(
            (noise - 0.01 / (f(100.0) - f(600.0))).abs() < 1e-9,
            "{noise}"
        );
        // Identical seeds of N_f: noise 0; one seed at R = 3 cm: no noise, a reason.
        assert_eq!(*at(5.0, "N_f").noise().as_ref().unwrap(), 0.0);
        assert!(at(3.0, "N_f").noise().is_err());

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
        let t = crate::report::tables::vn_collapse_table(&fits);
        assert_eq!(t.rows.len(), 10);
        let csv = t.to_csv();
        assert!(csv.starts_with(
            "R (cm),observable,angles,points v_n,points v0,spread v_n,spread v0,ratio,noise,note\n"
        ));
        assert!(csv.contains("5,d,\"90, 60, 45\",6,14,"), "{csv}");
    }

    #[test]
    fn matched_seeds_take_out_the_seed_scatter() {
        // R = 5 cm: theta = 90 with seeds 1 and 2 (m_max -1 and +1 around the curve),
        // theta = 45 with seed 1 only, at the same v_n. All seeds: the angles' means
        // differ by 1 (of m_tot 100); seed 1 alone: the same curve. R = 3 cm: no seed
        // at every grid point (90 has seed 2 only, 45 seed 1 only): no entry.
        let vns = [100.0, 150.0, 200.0, 300.0, 400.0, 600.0];
        let mut runs = Vec::new();
        for &vn in &vns {
            runs.push(vn_run(5.0, 90.0, vn, 1, 0.0));
            runs.push(vn_run(5.0, 90.0, vn, 2, 0.0));
            runs.push(vn_run(5.0, 45.0, vn, 1, 0.0));
            runs.push(vn_run(3.0, 90.0, vn, 2, 0.0));
            runs.push(vn_run(3.0, 45.0, vn, 1, 0.0));
        }
        let conn = empty();
        insert(&conn, "m", &runs, &[]);
        let data = load(&conn, "m", "mem");
        assert_eq!(common_seeds(&data.runs, 5.0), vec![1]);
        assert!(common_seeds(&data.runs, 3.0).is_empty());
        let pts = points_over(&data.runs, 5.0, &[1]);
        assert_eq!(pts.len(), 2 * vns.len());
        assert!(pts.iter().all(|p| p.runs == 1 && p.m_max.se.is_none()));
        assert_eq!(pts[0].theta, 90.0, "theta descending, as the stored points");
        // Over seeds 1 and 2 the points equal the stored seed means.
        let both = points_over(&data.runs, 5.0, &[1, 2]);
        let stored: Vec<&PointStats> = data.points.iter().filter(|p| p.radius == 5.0).collect();
        for (a, b) in both.iter().zip(&stored) {
            assert_eq!((a.theta, a.v0, a.runs), (b.theta, b.v0, b.runs));
            assert!((a.m_max.mean - b.m_max.mean).abs() < 1e-12);
            assert_eq!(a.m_max.se.is_some(), b.m_max.se.is_some());
        }
        let all = vn_collapse(&data.points);
        let matched = vn_collapse_matched(&data.runs);
        assert_eq!(matched.len(), COLLAPSE_OBSERVABLES.len());
        assert!(matched
            .iter()
            .all(|m| m.seeds == [1] && m.collapse.radius == 5.0));
        let spread = |c: &VnCollapse| *c.vn.spread.as_ref().unwrap();
        let of = |list: &[VnCollapse], q: &str| {
            list.iter()
                .find(|c| c.radius == 5.0 && c.observable == q)
                .cloned()
                .unwrap()
        };
        let m_all = of(&all, "m_max/m_tot");
        let m_one = matched
            .iter()
            .find(|m| m.collapse.observable == "m_max/m_tot")
            .unwrap();
        assert!(spread(&m_all) > 1e-3, "{m_all:?}");
        assert!(spread(&m_one.collapse) < 1e-12, "{m_one:?}");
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
        let t = crate::report::tables::vn_collapse_matched_table(&fits);
        assert!(
            t.to_csv().starts_with("R (cm),seeds,observable,"),
            "{}",
            t.to_csv()
        );
        assert_eq!(t.rows.len(), COLLAPSE_OBSERVABLES.len());
    }

    #[test]
    fn plate_timing_has_the_known_times() {
        use crate::store::campaign_results::testdb::add_series;
        // R = 30 cm, theta = 90, v0 = 250, seeds 1-3: the force peaks at 2.0, 2.1,
        // 2.2 ms and E_k is smallest (0.1 E0) 0.1 ms later; the plate pushes from 0.3
        // ms to 4.1, 4.2, 4.3 ms; samples every 0.1 ms. v0 = 500: one run, no series.
        let run = |v0: f64, seed: i64| FakeRun {
            radius: 30.0,
            theta: 90.0,
            v0,
            seed,
            m_max: 50.0,
            m_2nd: 10.0,
            n_fragments: 3,
            damage: 0.1,
            plate_force: 1e6 * seed as f64,
            fragments: vec![(50.0, 0.0, 0.0), (10.0, 0.0, 0.0)],
        };
        let conn = empty();
        let runs = [run(250.0, 1), run(250.0, 2), run(250.0, 3), run(500.0, 1)];
        insert(&conn, "pt", &runs, &[]);
        let e0 = 0.5 * 100.0 * 250.0 * 250.0;
        for s in 1..=3usize {
            let k_min = 20 + s;
            let rows: Vec<(f64, f64, f64)> = (0..60usize)
                .map(|k| {
                    let t = k as f64 * 1e-4;
                    let force = if (3..=40 + s).contains(&k) { 5.0 } else { 0.0 };
                    let d = k as f64 - k_min as f64;
                    (t, force, e0 * (0.1 + 0.01 * d * d))
                })
                .collect();
            add_series(
                &conn,
                &format!("pt-{}", s - 1),
                (19 + s) as f64 * 1e-4,
                &rows,
            );
        }
        let data = load(&conn, "pt", "mem");
        let list = plate_timing(&data);
        assert_eq!(list.len(), 2);
        let p = &list[0];
        assert_eq!((p.radius, p.theta, p.v0, p.runs), (30.0, 90.0, 250.0, 3));
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        let se3 = 1e-4 / 3f64.sqrt();
        assert!(close(p.t_fmax.mean, 2.1e-3) && close(p.t_fmax.se.unwrap(), se3));
        let t_ek = p.t_ekmin.as_ref().unwrap();
        assert!(
            close(t_ek.mean, 2.2e-3) && close(t_ek.se.unwrap(), se3),
            "{t_ek:?}"
        );
        let dt = p.dt.as_ref().unwrap();
        assert!(close(dt.mean, 1e-4) && dt.se.unwrap() < 1e-12, "{dt:?}");
        assert!(close(p.f_max.mean, 2e6) && close(p.f_max.se.unwrap(), 1e6 / 3f64.sqrt()));
        assert!(close(*p.ek_min_over_e0.as_ref().unwrap(), 0.1));
        let c = p.contact.as_ref().unwrap();
        assert!(close(c.mean, 3.9e-3) && close(c.se.unwrap(), se3), "{c:?}");
        assert!(close(*p.sample.as_ref().unwrap(), 1e-4));
        let q = &list[1];
        assert_eq!((q.v0, q.runs), (500.0, 1));
        assert!(q.t_ekmin.is_err() && q.contact.is_err() && q.dt.is_err());
        assert_eq!(q.f_max.se, None);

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
        let t = crate::report::tables::plate_timing_table(&fits);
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
