//! The fits of one (R, theta) group of a campaign: the critical point by the three
//! criteria (per-seed values normalised by m_tot, bootstrap over seeds); the
//! *primary* critical point used downstream is the first of m_2nd peak, M2/M1 peak,
//! m_max inflection that could be located (without an error on it, a single seed
//! somewhere, the fits that use it carry their own errors only). With it: the N_f and
//! d log/linear fits on both sides, and tau (log-binned least squares and maximum
//! likelihood, the mass floor 3 polygon masses) at the grid velocity nearest v0_c and
//! at every grid velocity above it, from the fragments pooled over seeds without each
//! run's largest. Beside the three criteria, the logistic fall of m_max
//! ([`super::logistic`]), which nothing downstream uses.

use super::critical::{critical_point, CriticalMethod, CriticalPoint, CriticalRun, LocateOptions};
use super::dataset::{by_velocity, CampaignData};
use super::fit_options::FitOptions;
use super::logfit::{fit_log_linear, LogLinearFit, Observation};
use super::logistic::{logistic_fall, LogisticFall};
use super::missing::{Estimate, Missing};
use super::powerlaw::{
    fit_binned, fit_mle, pool_without_largest, BinnedFit, BinnedOptions, MleFit, MleOptions,
};
use crate::store::campaign_results::RunRow;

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
    /// The logistic fall of m_max/m_tot: a second estimate of the m_max inflection.
    pub logistic: Estimate<LogisticFall>,
    /// N_f fits.
    pub nf: Estimate<LogLinearFit>,
    /// Damage fits.
    pub damage: Estimate<LogLinearFit>,
    /// tau per velocity (empty when there is no critical point).
    pub tau: Vec<TauAt>,
    /// Rounds of refinement whose velocities the group's runs include (0: the
    /// spec's own grid only).
    pub rounds: u32,
}

pub(crate) fn fit_group(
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
            refined: r.round > 0,
        })
        .collect();
    let locate = LocateOptions {
        bootstrap: opts.critical_bootstrap,
        ..LocateOptions::default()
    };
    let critical: Vec<(CriticalMethod, Estimate<CriticalPoint>)> = CriticalMethod::ALL
        .iter()
        .map(|&m| {
            let c = critical_point(&crit_runs, theta, m, &locate).map_err(Missing::from);
            (m, c)
        })
        .collect();
    let logistic =
        logistic_fall(&crit_runs, opts.critical_bootstrap, locate.seed).map_err(Missing::from);
    let primary = critical
        .iter()
        .find_map(|(_, c)| c.as_ref().ok().copied())
        .ok_or(Missing::NoCriticalPoint);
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
    let rounds = runs.iter().map(|r| r.round).max().unwrap_or(0).max(0) as u32;
    GroupFits {
        rounds,
        radius,
        theta,
        runs: idx,
        unit_mass,
        critical,
        primary,
        logistic,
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
            let why = |error| Missing::Tau {
                error,
                fragments: masses.len(),
                runs: at.len(),
                above_floor: masses.iter().filter(|&&m| m >= floor).count(),
                floor,
            };
            let ls = fit_binned(
                &masses,
                &BinnedOptions {
                    unit_mass: Some(unit_mass),
                    ..BinnedOptions::default()
                },
            )
            .map_err(why);
            let mle = fit_mle(
                &masses,
                &MleOptions {
                    m_min_floor: Some(floor),
                    gof_replicates: if at_critical { opts.gof_replicates } else { 0 },
                    ..MleOptions::default()
                },
            )
            .map_err(why);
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
