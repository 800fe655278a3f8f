//! Runs the estimators of [`crate::analysis`] over a loaded campaign and assembles
//! `fits.json`.
//!
//! Per (R, theta): the critical point by the three criteria (per-seed values
//! normalised by m_tot, bootstrap over seeds); the *primary* critical point used
//! downstream is the first of m_2nd peak, M2/M1 peak, m_max inflection that could be
//! located. With it: the N_f and d log/linear fits on both sides, and tau (log-binned
//! least squares and maximum likelihood) at the grid velocity nearest v0_c and at
//! every grid velocity above it, from the fragments pooled over seeds without each
//! run's largest. Across the campaign: the velocity-distribution collapse exponents
//! (docs/MODEL.md section 6) over the velocities at or above v_c, at the largest angle and
//! the largest radius that has at least three of them; gamma and lambda2 over R at the
//! velocity nearest 400 cm/s (the paper's) that the most radii (at least three) share
//! at or above their v_c. With two groups a shift and a scale line any two
//! distributions up, so fewer are refused; so is an exponent on the edge of the
//! scanned range.
//!
//! Per radius with runs at two or more angles: how well the seed-mean curves of
//! m_max, m_2nd, M2/M1, N_f and d over the angles collapse onto one against v_n and
//! against v0 ([`curve_spread`]). Per grid point: the timing of the plate-force peak
//! against the kinetic-energy minimum, the peak and the contact duration, averaged
//! over the seeds.
//!
//! An estimate that cannot be made is kept as its reason: in `fits.json` its numbers
//! are `null` and a `notes` entry says why.

use serde_json::{json, Map, Value};

use super::data::{CampaignData, PointStats, RunRow, Stat};
use super::tables::fmt_num;
use crate::analysis::powerlaw::pool_without_largest;
use crate::analysis::{
    collapse, critical_point, curve_spread, fit_binned, fit_log_linear, fit_mle, BinnedFit,
    BinnedOptions, Collapse, CollapseGroup, CollapseOptions, CriticalMethod, CriticalPoint,
    CriticalRun, CurvePoint, LocateOptions, LogLinearFit, MleFit, MleOptions, Observation,
    ScalingForm, SideFit, Summary,
};

/// An estimate, or the reason it could not be made.
pub type Estimate<T> = std::result::Result<T, String>;

/// Sizes of the resampling of the estimators (the report's speed knob).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Bootstrap replicates of the critical point (default: 200).
    pub critical_bootstrap: usize,
    /// Goodness-of-fit replicates of the tau MLE at the critical velocity (default:
    /// 100); above it 0 (no p-value) to keep the report fast.
    pub gof_replicates: usize,
    /// Bootstrap replicates of the velocity collapse (default: 40).
    pub collapse_bootstrap: usize,
    /// The velocity at which gamma and lambda2 are sought over R (cm/s; default:
    /// 400, the paper's): the common velocity nearest it is used.
    pub radius_scaling_v0: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            critical_bootstrap: 200,
            gof_replicates: 100,
            collapse_bootstrap: 40,
            radius_scaling_v0: 400.0,
        }
    }
}

/// tau at one velocity by both estimators.
#[derive(Debug, Clone)]
pub struct TauAt {
    /// Impact speed (cm/s).
    pub v0: f64,
    /// Whether this is the grid velocity nearest the critical point.
    pub at_critical: bool,
    /// Runs pooled.
    pub runs: usize,
    /// Pooled fragment masses without each run's largest (g).
    pub masses: Vec<f64>,
    /// Least squares on the log-binned histogram.
    pub ls: Estimate<BinnedFit>,
    /// Maximum likelihood.
    pub mle: Estimate<MleFit>,
}

/// The fits of one (R, theta).
#[derive(Debug, Clone)]
pub struct GroupFits {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Indices into [`CampaignData::runs`] of this group's runs.
    pub runs: Vec<usize>,
    /// Typical polygon mass m_tot / N_polygons, averaged over the runs (g).
    pub unit_mass: f64,
    /// The critical point by each criterion.
    pub critical: Vec<(CriticalMethod, Estimate<CriticalPoint>)>,
    /// The primary critical point (see the module docs).
    pub primary: Estimate<CriticalPoint>,
    /// N_f fits.
    pub nf: Estimate<LogLinearFit>,
    /// Damage fits.
    pub damage: Estimate<LogLinearFit>,
    /// tau per velocity (empty when there is no critical point).
    pub tau: Vec<TauAt>,
}

/// One collapse fit with what it was made on.
#[derive(Debug, Clone)]
pub struct CollapseFit {
    /// The control values (v0 in cm/s, or R in cm) of the groups.
    pub controls: Vec<f64>,
    /// The runs (indices into [`CampaignData::runs`]) of each group.
    pub members: Vec<Vec<usize>>,
    /// The fit.
    pub fit: Estimate<Collapse>,
}

/// The velocity-distribution scaling.
#[derive(Debug, Clone)]
pub struct Scaling {
    /// The radius of the v0 collapse (cm), if any.
    pub radius: Option<f64>,
    /// The angle of both collapses (degrees), if any.
    pub theta: Option<f64>,
    /// n(v_x) over v0: alpha.
    pub vx: Estimate<CollapseFit>,
    /// n(v_y) over v0: beta, lambda1.
    pub vy: Estimate<CollapseFit>,
    /// The common v0 of the collapse over R (cm/s), if any.
    pub v0: Option<f64>,
    /// n(v_y) over R: gamma, lambda2.
    pub vy_radius: Estimate<CollapseFit>,
}

/// The spread of one observable's curves over the angles, against one speed.
#[derive(Debug, Clone, PartialEq)]
pub struct SpreadAgainst {
    /// Evaluation points on the overlap range.
    pub points: usize,
    /// The overlap range of the speed (cm/s), if the curves overlap.
    pub range: Option<(f64, f64)>,
    /// The dimensionless spread (0: a perfect collapse).
    pub spread: Estimate<f64>,
    /// The seed noise on the same scale (dimensionless).
    pub noise: Estimate<f64>,
}

/// How well one observable collapses onto one curve over the angles at one radius,
/// against v_n and against v0.
#[derive(Debug, Clone, PartialEq)]
pub struct VnCollapse {
    /// Disc radius R (cm).
    pub radius: f64,
    /// The observable, named as in the tables (`m_max/m_tot`, ..., `d`).
    pub observable: &'static str,
    /// The angles with runs at this radius (degrees, descending).
    pub angles: Vec<f64>,
    /// Against v_n = v0 sin(theta).
    pub vn: SpreadAgainst,
    /// Against v0.
    pub v0: SpreadAgainst,
    /// spread_vn / spread_v0 (< 1: v_n collapses the curves better than v0).
    pub ratio: Estimate<f64>,
}

impl VnCollapse {
    /// The seed noise reported with the collapse: the one on the v_n overlap range.
    pub fn noise(&self) -> &Estimate<f64> {
        &self.vn.noise
    }
}

/// The seed mean (and standard error) of one observable at a grid point.
pub type PointObservable = fn(&PointStats) -> &Stat;

/// The observables whose collapse onto v_n is measured: name (as in the tables) and
/// the seed mean at a grid point.
pub const COLLAPSE_OBSERVABLES: [(&str, PointObservable); 5] = [
    ("m_max/m_tot", |p| &p.m_max),
    ("m_2nd/m_tot", |p| &p.m_2nd),
    ("(M2/M1)/m_tot", |p| &p.m_avg),
    ("N_f", |p| &p.n_fragments),
    ("d", |p| &p.damage),
];

/// Plate force and kinetic energy over time at one grid point, over its seeds. Times
/// in s; a mean over the runs that have what it needs (a stored time series, a
/// positive plate force), or why there is none.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateTiming {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Normal speed v_n (cm/s).
    pub vn: f64,
    /// Finished runs (seeds).
    pub runs: usize,
    /// Time of the plate-force peak (s).
    pub t_fmax: Stat,
    /// Time of the kinetic-energy minimum of the series (s).
    pub t_ekmin: Estimate<Stat>,
    /// t_ekmin - t_fmax per run (s).
    pub dt: Estimate<Stat>,
    /// Plate-force peak (dyn per cm of thickness).
    pub f_max: Stat,
    /// Kinetic-energy minimum over E0 (mean; dimensionless).
    pub ek_min_over_e0: Estimate<f64>,
    /// Last minus first sample time with a positive plate force (s).
    pub contact: Estimate<Stat>,
    /// Mean interval between the series' samples (s): the resolution of t_ekmin and
    /// of the contact duration.
    pub sample: Estimate<f64>,
}

/// Every fit of a campaign.
#[derive(Debug, Clone)]
pub struct Fits {
    /// Per (R, theta), ordered by R, then theta descending.
    pub groups: Vec<GroupFits>,
    /// The velocity scaling.
    pub scaling: Scaling,
    /// The collapse onto v_n, per radius with two or more angles and observable.
    pub vn_collapse: Vec<VnCollapse>,
    /// The same over the seeds that every grid point of the radius has.
    pub vn_collapse_matched: Vec<MatchedCollapse>,
    /// Plate force and kinetic-energy timing per grid point.
    pub plate_timing: Vec<PlateTiming>,
}

/// Splits the (sorted) runs into (R, theta) groups: (radius, theta, run indices).
pub fn groups(runs: &[RunRow]) -> Vec<(f64, f64, Vec<usize>)> {
    let mut out: Vec<(f64, f64, Vec<usize>)> = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        match out.last_mut() {
            Some((rad, th, v)) if *rad == r.radius && *th == r.theta => v.push(i),
            _ => out.push((r.radius, r.theta, vec![i])),
        }
    }
    out
}

/// Values of a control parameter (v0 or R), each with its run indices.
pub(crate) type Levels = Vec<(f64, Vec<usize>)>;

/// The distinct v0 of `idx` (ascending) with the run indices at each.
pub(crate) fn by_velocity(runs: &[RunRow], idx: &[usize]) -> Levels {
    let mut sorted = idx.to_vec();
    sorted.sort_by(|&a, &b| runs[a].v0.total_cmp(&runs[b].v0));
    let mut out: Vec<(f64, Vec<usize>)> = Vec::new();
    for i in sorted {
        match out.last_mut() {
            Some((v, list)) if *v == runs[i].v0 => list.push(i),
            _ => out.push((runs[i].v0, vec![i])),
        }
    }
    out
}

/// Runs every estimator on `data`.
pub fn fit_all(data: &CampaignData, opts: &FitOptions) -> Fits {
    let groups: Vec<GroupFits> = groups(&data.runs)
        .into_iter()
        .map(|(radius, theta, idx)| fit_group(data, radius, theta, idx, opts))
        .collect();
    let scaling = fit_scaling(data, &groups, opts);
    Fits {
        groups,
        scaling,
        vn_collapse: vn_collapse(&data.points),
        vn_collapse_matched: vn_collapse_matched(&data.runs),
        plate_timing: plate_timing(data),
    }
}

/// The distinct values of `values`, ascending.
fn ascending(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The collapse onto v_n of every observable in [`COLLAPSE_OBSERVABLES`], at every
/// radius of `points` with two or more angles.
pub fn vn_collapse(points: &[PointStats]) -> Vec<VnCollapse> {
    let mut out = Vec::new();
    for radius in ascending(points.iter().map(|p| p.radius)) {
        let at: Vec<&PointStats> = points.iter().filter(|p| p.radius == radius).collect();
        let mut angles: Vec<f64> = at.iter().map(|p| p.theta).collect();
        angles.sort_by(|a, b| b.total_cmp(a));
        angles.dedup();
        if angles.len() < 2 {
            continue;
        }
        for (observable, stat) in COLLAPSE_OBSERVABLES {
            let against = |x: fn(&PointStats) -> f64| -> SpreadAgainst {
                let curves: Vec<Vec<CurvePoint>> = angles
                    .iter()
                    .map(|&th| {
                        at.iter()
                            .filter(|p| p.theta == th)
                            .map(|p| CurvePoint {
                                x: x(p),
                                y: stat(p).mean,
                                se: stat(p).se,
                            })
                            .collect()
                    })
                    .collect();
                match curve_spread(&curves) {
                    Ok(c) => SpreadAgainst {
                        points: c.points,
                        range: c.range,
                        spread: c.spread.map_err(|e| e.to_string()),
                        noise: c.noise.map_err(|e| e.to_string()),
                    },
                    Err(e) => SpreadAgainst {
                        points: 0,
                        range: None,
                        spread: Err(e.to_string()),
                        noise: Err(e.to_string()),
                    },
                }
            };
            let vn = against(|p| p.vn);
            let v0 = against(|p| p.v0);
            let ratio = match (&vn.spread, &v0.spread) {
                (Ok(a), Ok(b)) if *b > 0.0 => Ok(a / b),
                (Ok(_), Ok(_)) => Err("the spread against v0 is 0".to_string()),
                (Err(e), _) => Err(format!("no spread against v_n: {e}")),
                (_, Err(e)) => Err(format!("no spread against v0: {e}")),
            };
            out.push(VnCollapse {
                radius,
                observable,
                angles: angles.clone(),
                vn,
                v0,
                ratio,
            });
        }
    }
    out
}

/// The collapse onto v_n of one radius over a set of seeds.
#[derive(Debug, Clone)]
pub struct MatchedCollapse {
    /// The seeds (ascending) that have a finished run at every grid point of the radius.
    pub seeds: Vec<i64>,
    /// The collapse over those seeds' runs only.
    pub collapse: VnCollapse,
}

/// The seeds (ascending) with a finished run at every grid point (theta, v0) that the
/// runs `runs` of radius `radius` have.
pub fn common_seeds(runs: &[RunRow], radius: f64) -> Vec<i64> {
    let at: Vec<&RunRow> = runs.iter().filter(|r| r.radius == radius).collect();
    let mut points: Vec<(f64, f64)> = at.iter().map(|r| (r.theta, r.v0)).collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    points.dedup();
    let mut seeds: Vec<i64> = at.iter().map(|r| r.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    seeds.retain(|&s| {
        points.iter().all(|&(th, v0)| {
            at.iter()
                .any(|r| r.seed == s && r.theta == th && r.v0 == v0)
        })
    });
    seeds
}

/// Seed means per grid point of radius `radius` over the runs of `seeds` only, ordered
/// as [`PointStats`] are (theta descending, then v0).
pub fn points_over(runs: &[RunRow], radius: f64, seeds: &[i64]) -> Vec<PointStats> {
    let chosen: Vec<&RunRow> = runs
        .iter()
        .filter(|r| r.radius == radius && seeds.contains(&r.seed))
        .collect();
    chosen
        .chunk_by(|a, b| a.theta == b.theta && a.v0 == b.v0)
        .map(|at| {
            let stat =
                |f: fn(&RunRow) -> f64| stat_all(&at.iter().map(|r| f(r)).collect::<Vec<_>>());
            PointStats {
                radius,
                theta: at[0].theta,
                v0: at[0].v0,
                vn: stat(|r| r.vn).mean,
                runs: at.len(),
                specific_energy: stat(|r| r.specific_energy).mean,
                m_max: stat(|r| r.m_max / r.m_total),
                m_2nd: stat(|r| r.m_2nd / r.m_total),
                m_avg: stat(|r| r.m_avg / r.m_total),
                n_fragments: stat(|r| r.n_fragments as f64),
                damage: stat(|r| r.damage_ratio),
                e_kinetic: stat(|r| r.e_kinetic_over_e0),
                plate_force: stat(|r| r.plate_force_max),
            }
        })
        .collect()
}

/// [`vn_collapse`] per radius over the seeds that every grid point of the radius has
/// ([`common_seeds`]): the seed scatter then cancels between the angles (radii
/// without such a seed are left out).
pub fn vn_collapse_matched(runs: &[RunRow]) -> Vec<MatchedCollapse> {
    let mut out = Vec::new();
    for radius in ascending(runs.iter().map(|r| r.radius)) {
        let seeds = common_seeds(runs, radius);
        if seeds.is_empty() {
            continue;
        }
        let points = points_over(runs, radius, &seeds);
        for collapse in vn_collapse(&points) {
            out.push(MatchedCollapse {
                seeds: seeds.clone(),
                collapse,
            });
        }
    }
    out
}

/// Mean and standard error of `values`, or `why` when there are none.
fn stat_of(values: &[f64], why: &str) -> Estimate<Stat> {
    Summary::of(values)
        .map(|s| Stat {
            mean: s.mean,
            se: s.std_err,
        })
        .ok_or_else(|| why.to_string())
}

/// [`stat_of`] for values known to be there (a grid point's runs); NaN for none.
fn stat_all(values: &[f64]) -> Stat {
    stat_of(values, "").unwrap_or(Stat {
        mean: f64::NAN,
        se: None,
    })
}

/// Plate force and kinetic-energy timing per grid point (R, theta, v0) of `data`.
pub fn plate_timing(data: &CampaignData) -> Vec<PlateTiming> {
    let mut out: Vec<PlateTiming> = Vec::new();
    let mut start = 0;
    while start < data.runs.len() {
        let r0 = &data.runs[start];
        let end = start
            + data.runs[start..]
                .iter()
                .take_while(|r| r.radius == r0.radius && r.theta == r0.theta && r.v0 == r0.v0)
                .count();
        let idx: Vec<usize> = (start..end).collect();
        start = end;
        let runs: Vec<&RunRow> = idx.iter().map(|&i| &data.runs[i]).collect();
        let with_series: Vec<(&RunRow, &super::data::SeriesSummary)> = idx
            .iter()
            .filter_map(|&i| data.series[i].as_ref().map(|s| (&data.runs[i], s)))
            .collect();
        let none = format!("none of the {} runs has a stored time series", runs.len());
        let values = |f: fn(&RunRow) -> f64| -> Vec<f64> { runs.iter().map(|r| f(r)).collect() };
        let t_fmax_all = values(|r| r.t_plate_force_max);
        let f_max_all = values(|r| r.plate_force_max);
        let t_ek: Vec<f64> = with_series.iter().map(|(_, s)| s.t_e_kinetic_min).collect();
        let dt: Vec<f64> = with_series
            .iter()
            .map(|(r, s)| s.t_e_kinetic_min - r.t_plate_force_max)
            .collect();
        let ek: Vec<f64> = with_series
            .iter()
            .filter(|(r, _)| r.e0 > 0.0)
            .map(|(r, s)| s.e_kinetic_min / r.e0)
            .collect();
        let contact: Vec<f64> = with_series
            .iter()
            .filter_map(|(_, s)| s.contact.map(|(a, b)| b - a))
            .collect();
        let sample: Vec<f64> = with_series
            .iter()
            .filter_map(|(_, s)| s.sample_interval())
            .collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let contact_why = if with_series.is_empty() {
            none.clone()
        } else {
            format!(
                "no sample of the {} stored series has a positive plate force",
                with_series.len()
            )
        };
        out.push(PlateTiming {
            radius: r0.radius,
            theta: r0.theta,
            v0: r0.v0,
            vn: r0.vn,
            runs: runs.len(),
            t_fmax: stat_all(&t_fmax_all),
            t_ekmin: stat_of(&t_ek, &none),
            dt: stat_of(&dt, &none),
            f_max: stat_all(&f_max_all),
            ek_min_over_e0: if ek.is_empty() {
                Err(if with_series.is_empty() {
                    none.clone()
                } else {
                    "E0 is not positive".to_string()
                })
            } else {
                Ok(mean(&ek))
            },
            contact: stat_of(&contact, &contact_why),
            sample: if sample.is_empty() {
                Err(if with_series.is_empty() {
                    none.clone()
                } else {
                    "fewer than two samples per series".to_string()
                })
            } else {
                Ok(mean(&sample))
            },
        });
    }
    out
}

fn fit_group(
    data: &CampaignData,
    radius: f64,
    theta: f64,
    idx: Vec<usize>,
    opts: &FitOptions,
) -> GroupFits {
    let runs: Vec<&RunRow> = idx.iter().map(|&i| &data.runs[i]).collect();
    let unit_mass = runs.iter().map(|r| r.unit_mass()).sum::<f64>() / runs.len().max(1) as f64;
    let crit_runs: Vec<CriticalRun> = runs
        .iter()
        .map(|r| CriticalRun {
            v0: r.v0,
            m_max: r.m_max / r.m_total,
            m_2nd: r.m_2nd / r.m_total,
            m2_over_m1: r.m_avg / r.m_total,
        })
        .collect();
    let locate = LocateOptions {
        bootstrap: opts.critical_bootstrap,
        ..LocateOptions::default()
    };
    let critical: Vec<(CriticalMethod, Estimate<CriticalPoint>)> = CriticalMethod::ALL
        .iter()
        .map(|&m| {
            let c = critical_point(&crit_runs, theta, m, &locate).map_err(|e| e.to_string());
            (m, c)
        })
        .collect();
    let primary = critical
        .iter()
        .find_map(|(_, c)| c.as_ref().ok().copied())
        .ok_or_else(|| "no criterion located the critical point".to_string());
    let obs = |f: fn(&RunRow) -> f64| -> Vec<Observation> {
        runs.iter()
            .map(|r| Observation {
                vn: r.vn,
                value: f(r),
            })
            .collect()
    };
    let (nf, damage) = match &primary {
        Ok(c) => {
            // Without an error on v_c (a single seed somewhere), the fits carry
            // their own errors only.
            let vc_err = if c.vn_c_err.is_nan() { 0.0 } else { c.vn_c_err };
            (
                Ok(fit_log_linear(
                    &obs(|r| r.n_fragments as f64),
                    c.vn_c,
                    vc_err,
                )),
                Ok(fit_log_linear(&obs(|r| r.damage_ratio), c.vn_c, vc_err)),
            )
        }
        Err(e) => (Err(e.clone()), Err(e.clone())),
    };
    let tau = match &primary {
        Ok(c) => fit_taus(data, &idx, c.v0_c, unit_mass, opts),
        Err(_) => Vec::new(),
    };
    GroupFits {
        radius,
        theta,
        runs: idx,
        unit_mass,
        critical,
        primary,
        nf,
        damage,
        tau,
    }
}

/// tau at the grid velocity nearest `v0_c` (in ln v0) and at every one above it.
fn fit_taus(
    data: &CampaignData,
    idx: &[usize],
    v0_c: f64,
    unit_mass: f64,
    opts: &FitOptions,
) -> Vec<TauAt> {
    let levels = by_velocity(&data.runs, idx);
    let nearest = levels
        .iter()
        .map(|(v, _)| *v)
        .min_by(|a, b| (a / v0_c).ln().abs().total_cmp(&(b / v0_c).ln().abs()));
    levels
        .iter()
        .filter(|(v, _)| Some(*v) == nearest || *v > v0_c)
        .map(|(v0, at)| {
            let at_critical = Some(*v0) == nearest;
            let per_run: Vec<Vec<f64>> =
                at.iter().map(|&i| data.fragments[i].mass.clone()).collect();
            let masses = pool_without_largest(&per_run);
            let floor = 3.0 * unit_mass;
            let context = format!(
                " ({} fragments pooled from {} runs, {} of at least 3 polygon masses = {} g)",
                masses.len(),
                at.len(),
                masses.iter().filter(|&&m| m >= floor).count(),
                fmt_num(floor)
            );
            let ls = fit_binned(
                &masses,
                &BinnedOptions {
                    unit_mass: Some(unit_mass),
                    ..BinnedOptions::default()
                },
            )
            .map_err(|e| format!("{e}{context}"));
            let mle = fit_mle(
                &masses,
                &MleOptions {
                    m_min_floor: Some(floor),
                    gof_replicates: if at_critical { opts.gof_replicates } else { 0 },
                    ..MleOptions::default()
                },
            )
            .map_err(|e| format!("{e}{context}"));
            TauAt {
                v0: *v0,
                at_critical,
                runs: at.len(),
                masses,
                ls,
                mle,
            }
        })
        .collect()
}

/// Velocity components of every fragment, per run, of the runs `at`.
fn components(data: &CampaignData, at: &[usize], y: bool) -> Vec<Vec<f64>> {
    at.iter()
        .map(|&i| {
            let f = &data.fragments[i];
            if y {
                f.vy.clone()
            } else {
                f.vx.clone()
            }
        })
        .collect()
}

fn fit_scaling(data: &CampaignData, groups: &[GroupFits], opts: &FitOptions) -> Scaling {
    let copts = CollapseOptions {
        bootstrap: opts.collapse_bootstrap,
        ..CollapseOptions::default()
    };
    let theta = groups.iter().map(|g| g.theta).max_by(f64::total_cmp);
    // The v0 collapse: the largest R at that theta with MIN_COLLAPSE_GROUPS
    // velocities at or above v_c.
    let mut chosen: Option<(&GroupFits, Levels)> = None;
    let mut why = "no (R, theta) has a critical point".to_string();
    for g in groups.iter().rev().filter(|g| Some(g.theta) == theta) {
        let Ok(c) = &g.primary else { continue };
        let above: Levels = by_velocity(&data.runs, &g.runs)
            .into_iter()
            .filter(|(v, _)| *v >= c.v0_c)
            .collect();
        if above.len() >= MIN_COLLAPSE_GROUPS {
            chosen = Some((g, above));
            break;
        }
        why = format!(
            "fewer than {MIN_COLLAPSE_GROUPS} velocities at or above v_c at theta = {} deg \
             (largest R: {} cm, {} velocities)",
            g.theta,
            g.radius,
            above.len()
        );
    }
    let fit_over_v0 = |y: bool, form: ScalingForm| -> Estimate<CollapseFit> {
        let (_, levels) = chosen.as_ref().ok_or_else(|| why.clone())?;
        let gs: Vec<CollapseGroup> = levels
            .iter()
            .map(|(v, at)| CollapseGroup {
                control: *v,
                runs: components(data, at, y),
            })
            .collect();
        Ok(CollapseFit {
            controls: levels.iter().map(|(v, _)| *v).collect(),
            members: levels.iter().map(|(_, at)| at.clone()).collect(),
            fit: checked_collapse(&gs, form, &copts),
        })
    };
    let vx = fit_over_v0(false, ScalingForm::Scale);
    let vy = fit_over_v0(true, ScalingForm::ShiftScale);

    // The R collapse: at theta, the velocity at or above v_c of every radius that
    // the most radii share (at least MIN_COLLAPSE_GROUPS), nearest
    // radius_scaling_v0.
    let mut v0_radii: Vec<(f64, Levels)> = Vec::new();
    for g in groups.iter().filter(|g| Some(g.theta) == theta) {
        let Ok(c) = &g.primary else { continue };
        for (v, at) in by_velocity(&data.runs, &g.runs) {
            if v < c.v0_c {
                continue;
            }
            match v0_radii.iter_mut().find(|(x, _)| *x == v) {
                Some((_, list)) => list.push((g.radius, at)),
                None => v0_radii.push((v, vec![(g.radius, at)])),
            }
        }
    }
    let most = v0_radii.iter().map(|(_, l)| l.len()).max().unwrap_or(0);
    let target = opts.radius_scaling_v0;
    let common = v0_radii
        .iter()
        .filter(|(_, l)| l.len() == most && most >= MIN_COLLAPSE_GROUPS)
        .min_by(|a, b| {
            (a.0 / target)
                .ln()
                .abs()
                .total_cmp(&(b.0 / target).ln().abs())
        });
    let vy_radius = match common {
        None => Err(format!(
            "needs {MIN_COLLAPSE_GROUPS} radii with a critical point and a common velocity \
             at or above all their v_c (at most {most} here)"
        )),
        Some((_, list)) => {
            let gs: Vec<CollapseGroup> = list
                .iter()
                .map(|(r, at)| CollapseGroup {
                    control: *r,
                    runs: components(data, at, true),
                })
                .collect();
            Ok(CollapseFit {
                controls: list.iter().map(|(r, _)| *r).collect(),
                members: list.iter().map(|(_, at)| at.clone()).collect(),
                fit: checked_collapse(&gs, ScalingForm::ShiftScale, &copts),
            })
        }
    };
    Scaling {
        radius: chosen.as_ref().map(|(g, _)| g.radius),
        theta,
        vx,
        vy,
        v0: common.map(|(v, _)| *v),
        vy_radius,
    }
}

/// Fewest groups (velocities or radii) a collapse is fitted on: with two, a shift
/// and a scale can always line two distributions up.
pub const MIN_COLLAPSE_GROUPS: usize = 3;

/// [`collapse`], refusing an optimum on the edge of the scanned exponent range (no
/// collapse inside it).
fn checked_collapse(
    groups: &[CollapseGroup],
    form: ScalingForm,
    opts: &CollapseOptions,
) -> Estimate<Collapse> {
    let c = collapse(groups, form, opts).map_err(|e| e.to_string())?;
    let (lo, hi) = opts.exponent_range;
    let tol = 1e-3 * (hi - lo);
    if c.exponent <= lo + tol || c.exponent >= hi - tol {
        return Err(format!(
            "the best exponent ({}) is on the edge of the scanned range [{lo}, {hi}]: the \
             distributions do not collapse",
            fmt_num(c.exponent)
        ));
    }
    Ok(c)
}

/// The collapse of an optional fit, or the reason there is none.
pub fn collapse_of(f: &Estimate<CollapseFit>) -> Estimate<&Collapse> {
    match f {
        Ok(c) => c.fit.as_ref().map_err(|e| e.clone()),
        Err(e) => Err(e.clone()),
    }
}

/// A JSON number, or `null` for a non-finite value.
fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

fn opt(x: Option<f64>) -> Value {
    x.map_or(Value::Null, num)
}

/// Collects `notes` entries.
struct Notes(Vec<Value>);

impl Notes {
    fn add(&mut self, what: &str, at: &[(&str, f64)], reason: &str) {
        let mut m = Map::new();
        m.insert("what".into(), what.into());
        for (k, v) in at {
            m.insert((*k).into(), num(*v));
        }
        m.insert("reason".into(), reason.into());
        self.0.push(Value::Object(m));
    }
}

fn side_json(radius: f64, theta: f64, side: &str, f: Option<&SideFit>) -> Value {
    json!({
        "radius": num(radius),
        "theta": num(theta),
        "side": side,
        "slope": opt(f.map(|f| f.slope)),
        "slope_err": opt(f.map(|f| f.slope_err)),
        "intercept": opt(f.map(|f| f.intercept)),
        "intercept_err": opt(f.map(|f| f.intercept_err)),
        "r2": opt(f.map(|f| f.r2)),
        "n": f.map(|f| f.n),
    })
}

fn log_fit_json(
    what: &str,
    g: &GroupFits,
    fit: &Estimate<LogLinearFit>,
    notes: &mut Notes,
) -> Vec<Value> {
    let at = [("radius", g.radius), ("theta", g.theta)];
    let sides: [(&str, Estimate<&SideFit>); 2] = match fit {
        Ok(f) => [
            ("above", f.above.as_ref().map_err(|e| e.to_string())),
            ("below", f.below.as_ref().map_err(|e| e.to_string())),
        ],
        Err(e) => [("above", Err(e.clone())), ("below", Err(e.clone()))],
    };
    sides
        .into_iter()
        .map(|(side, f)| {
            if let Err(e) = &f {
                notes.add(&format!("{what} ({side} v_c)"), &at, e);
            }
            side_json(g.radius, g.theta, side, f.ok())
        })
        .collect()
}

/// `vn_collapse` entries, with a note for each spread or noise that is missing (and
/// for a missing ratio whose spreads are both there).
fn vn_collapse_json(list: &[VnCollapse], notes: &mut Notes) -> Vec<Value> {
    list.iter()
        .map(|c| {
            let at = [("radius", c.radius)];
            let what = |field: &str| format!("collapse onto v_n ({}): {field}", c.observable);
            for (field, e) in [
                ("spread_vn", &c.vn.spread),
                ("spread_v0", &c.v0.spread),
                ("noise", c.noise()),
            ] {
                if let Err(e) = e {
                    notes.add(&what(field), &at, e);
                }
            }
            if let (Err(e), Ok(_), Ok(_)) = (&c.ratio, &c.vn.spread, &c.v0.spread) {
                notes.add(&what("ratio"), &at, e);
            }
            collapse_entry(c)
        })
        .collect()
}

/// One collapse as JSON (missing values null).
fn collapse_entry(c: &VnCollapse) -> Value {
    json!({
        "radius": num(c.radius),
        "observable": c.observable,
        "angles": c.angles.iter().map(|&a| num(a)).collect::<Vec<_>>(),
        "points_vn": c.vn.points,
        "points_v0": c.v0.points,
        "spread_vn": opt(c.vn.spread.as_ref().ok().copied()),
        "spread_v0": opt(c.v0.spread.as_ref().ok().copied()),
        "ratio": opt(c.ratio.as_ref().ok().copied()),
        "noise": opt(c.noise().as_ref().ok().copied()),
    })
}

/// `vn_collapse_matched` entries: [`collapse_entry`] with the seeds (the reasons for
/// missing values are those of `vn_collapse`, noted there).
fn vn_collapse_matched_json(list: &[MatchedCollapse]) -> Vec<Value> {
    list.iter()
        .map(|m| {
            let mut v = collapse_entry(&m.collapse);
            v["seeds"] = json!(m.seeds);
            v
        })
        .collect()
}

/// Seconds to milliseconds.
pub const MS: f64 = 1e3;

/// `plate_timing` entries (times in ms), with a note per grid point whose kinetic-energy
/// minimum or contact duration is missing; one note for the campaign instead when no
/// run has a stored time series.
fn plate_timing_json(data: &CampaignData, list: &[PlateTiming], notes: &mut Notes) -> Vec<Value> {
    let any_series = data.series.iter().any(Option::is_some);
    if !any_series && !list.is_empty() {
        notes.add(
            "plate timing (t_Ekmin, contact)",
            &[],
            "no run of the campaign has a stored time series",
        );
    }
    let ms = |s: &Estimate<Stat>| {
        let s = s.as_ref().ok();
        (
            opt(s.map(|s| s.mean * MS)),
            opt(s.and_then(|s| s.se).map(|e| e * MS)),
        )
    };
    list.iter()
        .map(|p| {
            let at = [("radius", p.radius), ("theta", p.theta), ("v0", p.v0)];
            if any_series {
                if let Err(e) = &p.t_ekmin {
                    notes.add("plate timing (t_Ekmin)", &at, e);
                }
                if let (Err(e), Ok(_)) = (&p.contact, &p.t_ekmin) {
                    notes.add("plate timing (contact)", &at, e);
                }
            }
            let (t_ek, t_ek_err) = ms(&p.t_ekmin);
            let (dt, dt_err) = ms(&p.dt);
            let (contact, contact_err) = ms(&p.contact);
            json!({
                "radius": num(p.radius),
                "theta": num(p.theta),
                "v0": num(p.v0),
                "vn": num(p.vn),
                "runs": p.runs,
                "t_fmax_ms": num(p.t_fmax.mean * MS),
                "t_fmax_ms_err": opt(p.t_fmax.se.map(|e| e * MS)),
                "t_ekmin_ms": t_ek,
                "t_ekmin_ms_err": t_ek_err,
                "dt_ms": dt,
                "dt_ms_err": dt_err,
                "f_max": num(p.f_max.mean),
                "f_max_err": opt(p.f_max.se),
                "ek_min_over_e0": opt(p.ek_min_over_e0.as_ref().ok().copied()),
                "contact_ms": contact,
                "contact_ms_err": contact_err,
                "sample_ms": opt(p.sample.as_ref().ok().map(|s| s * MS)),
            })
        })
        .collect()
}

/// Assembles `fits.json` for campaign `name`.
pub fn to_json(name: &str, data: &CampaignData, fits: &Fits) -> Value {
    let mut notes = Notes(Vec::new());
    let mut critical = Vec::new();
    let mut tau = Vec::new();
    let mut nf = Vec::new();
    let mut damage = Vec::new();
    for g in &fits.groups {
        let at = [("radius", g.radius), ("theta", g.theta)];
        for (m, c) in &g.critical {
            let ok = c.as_ref().ok();
            if let Err(e) = c {
                notes.add(&format!("critical point ({})", m.name()), &at, e);
            }
            critical.push(json!({
                "radius": num(g.radius),
                "theta": num(g.theta),
                "method": m.name(),
                "v0_c": opt(ok.map(|c| c.v0_c)),
                "v0_c_err": opt(ok.map(|c| c.v0_c_err)),
                "vn_c": opt(ok.map(|c| c.vn_c)),
                "vn_c_err": opt(ok.map(|c| c.vn_c_err)),
                "specific_energy_c": opt(ok.map(|c| c.specific_energy_c)),
                "specific_energy_c_err": opt(ok.map(|c| c.specific_energy_c_err)),
                "runs": g.runs.len(),
            }));
        }
        if let Err(e) = &g.primary {
            notes.add("tau", &at, &format!("no critical point: {e}"));
        }
        nf.extend(log_fit_json("N_f fit", g, &g.nf, &mut notes));
        damage.extend(log_fit_json("damage fit", g, &g.damage, &mut notes));
        for t in &g.tau {
            let at = [("radius", g.radius), ("theta", g.theta), ("v0", t.v0)];
            if let Err(e) = &t.ls {
                notes.add("tau (ls)", &at, e);
            }
            if let Err(e) = &t.mle {
                notes.add("tau (mle)", &at, e);
            }
            let ls = t.ls.as_ref().ok();
            let mle = t.mle.as_ref().ok();
            tau.push(json!({
                "radius": num(g.radius),
                "theta": num(g.theta),
                "v0": num(t.v0),
                "method": "ls",
                "tau": opt(ls.map(|f| f.tau)),
                "tau_err": opt(ls.map(|f| f.tau_err)),
                "m_min": opt(ls.map(|f| f.m_lo)),
                "m_hi": opt(ls.map(|f| f.m_hi)),
                "n": ls.map(|f| f.n_in_range),
                "r2": opt(ls.map(|f| f.r2)),
                "at_critical": t.at_critical,
                "runs": t.runs,
            }));
            tau.push(json!({
                "radius": num(g.radius),
                "theta": num(g.theta),
                "v0": num(t.v0),
                "method": "mle",
                "tau": opt(mle.map(|f| f.tau)),
                "tau_err": opt(mle.map(|f| f.tau_err)),
                "m_min": opt(mle.map(|f| f.m_min)),
                "n": mle.map(|f| f.n_tail),
                "p_value": opt(mle.and_then(|f| f.p_value)),
                "at_critical": t.at_critical,
                "runs": t.runs,
            }));
        }
    }
    let s = &fits.scaling;
    let vx = collapse_of(&s.vx);
    let vy = collapse_of(&s.vy);
    let vr = collapse_of(&s.vy_radius);
    for (what, e) in [
        ("velocity scaling alpha (n(v_x) over v0)", &vx),
        ("velocity scaling beta, lambda1 (n(v_y) over v0)", &vy),
        ("velocity scaling gamma, lambda2 (n(v_y) over R)", &vr),
    ] {
        if let Err(e) = e {
            notes.add(what, &[], e);
        }
    }
    let (vx, vy, vr) = (vx.ok(), vy.ok(), vr.ok());
    let scaling = json!({
        "alpha": opt(vx.map(|c| c.exponent)),
        "alpha_err": opt(vx.map(|c| c.exponent_err)),
        "beta": opt(vy.map(|c| c.exponent)),
        "beta_err": opt(vy.map(|c| c.exponent_err)),
        "lambda1": opt(vy.and_then(|c| c.shift)),
        "lambda1_err": opt(vy.and_then(|c| c.shift_err)),
        "gamma": opt(vr.map(|c| c.exponent)),
        "gamma_err": opt(vr.map(|c| c.exponent_err)),
        "lambda2": opt(vr.and_then(|c| c.shift)),
        "lambda2_err": opt(vr.and_then(|c| c.shift_err)),
        "radius": opt(s.radius),
        "theta": opt(s.theta),
        "v0": opt(s.v0),
    });
    let vn_collapse = vn_collapse_json(&fits.vn_collapse, &mut notes);
    let vn_collapse_matched = vn_collapse_matched_json(&fits.vn_collapse_matched);
    let plate_timing = plate_timing_json(data, &fits.plate_timing, &mut notes);
    let versions: Vec<Value> = data
        .versions
        .iter()
        .map(|v| json!({"code_version": v.code_version, "model_version": v.model_version, "runs": v.runs}))
        .collect();
    json!({
        "campaign": name,
        "runs": data.runs.len(),
        "versions": versions,
        "critical_points": critical,
        "tau": tau,
        "nf_fit": nf,
        "damage_fit": damage,
        "velocity_scaling": scaling,
        "vn_collapse": vn_collapse,
        "vn_collapse_matched": vn_collapse_matched,
        "plate_timing": plate_timing,
        "notes": notes.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::powerlaw::sample_power_law;
    use crate::analysis::stats::Resampler;
    use crate::report::data::load;
    use crate::report::data::testdb::{empty, insert, FakeRun};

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
        let data = load(&conn, "syn", "mem").unwrap();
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
        assert!(collapse_of(&s.vy_radius).unwrap_err().contains("radii"));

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
        let data = load(&conn, "vn", "mem").unwrap();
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
        let data = load(&conn, "m", "mem").unwrap();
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
        use crate::report::data::testdb::add_series;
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
        let data = load(&conn, "pt", "mem").unwrap();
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
        let data = load(&conn, "low", "mem").unwrap();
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
