//! The fragment-mass exponent tau of `F(m) ~ m^-tau`, by two estimators.
//!
//! 1. [`fit_binned`]: least squares on a log-binned histogram, the paper's method.
//!    Bins are equidistant in log m (`bins_per_decade`, default 5) starting at the
//!    lower end of the fit range; a bin's value is its density, count / (n * width)
//!    in 1/g with n all masses given; the fit is a straight line through
//!    (log10 of the bin's geometric centre, log10 density), slope -tau, error from the
//!    residual scatter (optionally weighted by the counts).
//! 2. [`fit_mle`]: the continuous maximum-likelihood estimator of Clauset, Shalizi &
//!    Newman (SIAM Rev. 51, 661, 2009): `tau = 1 + n / sum ln(m / m_min)` over the
//!    n masses `m >= m_min`, standard error `(tau - 1) / sqrt(n)`, m_min chosen to
//!    minimise the Kolmogorov-Smirnov distance between the tail and the fitted law, and
//!    a semi-parametric bootstrap goodness-of-fit p-value (seeded).
//!
//! Fit range. Fragment masses are sums of polygon masses, so the distribution is lumpy
//! (one polygon, two polygons, ...) and shaped by the Voronoi cell-size distribution
//! over the first few polygon masses, and below the critical point it carries a hump of
//! large unbroken pieces. The binned fit therefore starts at `lo_units` (default 3)
//! typical polygon masses (`unit_mass`, e.g. m_tot / N_polygons; the smallest mass if
//! not given) and ends, unless `m_hi` is given, just before the first bin with fewer
//! than `min_count` (default 10) fragments or before the minimum that precedes the hump
//! (the first bin whose density exceeds its left neighbour's by more than two Poisson
//! standard errors; that neighbour is excluded too). The MLE searches m_min only at or
//! above `m_min_floor` (pass a few polygon masses) and needs `min_tail` masses (default
//! 20) above it. Callers usually drop each run's largest fragment first (as the moments
//! M_k do), see [`pool_without_largest`].

use super::error::{check_positive, AnalysisError, Result};
use super::stats::{fit_line, Resampler, Weighting};
use rayon::prelude::*;

/// Draws one mass from the continuous power law `p(m) ~ m^-tau` on `[m_min, inf)`
/// (g), by inversion. `tau > 1`.
pub fn sample_power_law(rs: &mut Resampler, tau: f64, m_min: f64) -> f64 {
    m_min * (1.0 - rs.uniform()).powf(-1.0 / (tau - 1.0))
}

/// Pools the fragment masses of several runs (g), dropping the largest fragment of
/// each run (the convention of the moments M_k).
pub fn pool_without_largest(runs: &[Vec<f64>]) -> Vec<f64> {
    let mut out = Vec::new();
    for run in runs {
        let Some(imax) = (0..run.len()).max_by(|&a, &b| run[a].total_cmp(&run[b])) else {
            continue;
        };
        out.extend(
            run.iter()
                .enumerate()
                .filter(|(i, _)| *i != imax)
                .map(|(_, m)| *m),
        );
    }
    out
}

/// One bin of a log-binned mass histogram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogBin {
    /// Lower edge (g).
    pub lo: f64,
    /// Upper edge (g).
    pub hi: f64,
    /// Geometric centre `sqrt(lo * hi)` (g).
    pub center: f64,
    /// Masses in `[lo, hi)`.
    pub count: usize,
    /// `count / (n * (hi - lo))` with n all masses histogrammed (1/g).
    pub density: f64,
}

/// Log-binned histogram of `masses` (g) with `bins_per_decade` bins per decade,
/// starting at `lo` (g) and extending past the largest mass. Masses below `lo` count
/// in the normalisation n but in no bin.
pub fn log_histogram(masses: &[f64], lo: f64, bins_per_decade: f64) -> Result<Vec<LogBin>> {
    let what = "log-binned histogram";
    check_positive(what, masses)?;
    check_positive(what, &[lo, bins_per_decade])?;
    let max = masses.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if masses.is_empty() || max < lo {
        return Err(AnalysisError::TooFewPoints {
            what,
            need: 1,
            got: 0,
        });
    }
    let ratio = 10f64.powf(1.0 / bins_per_decade);
    let nbins = ((max / lo).log10() * bins_per_decade).floor() as usize + 1;
    let mut counts = vec![0usize; nbins];
    for &m in masses {
        if m >= lo {
            let k = (((m / lo).log10() * bins_per_decade).floor() as usize).min(nbins - 1);
            counts[k] += 1;
        }
    }
    let n = masses.len() as f64;
    Ok(counts
        .iter()
        .enumerate()
        .map(|(k, &count)| {
            let lo_k = lo * ratio.powi(k as i32);
            let hi_k = lo_k * ratio;
            LogBin {
                lo: lo_k,
                hi: hi_k,
                center: (lo_k * hi_k).sqrt(),
                count,
                density: count as f64 / (n * (hi_k - lo_k)),
            }
        })
        .collect())
}

/// Options of the log-binned least-squares fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinnedOptions {
    /// Lower end of the fit range (g); default: `lo_units * unit_mass`.
    pub m_lo: Option<f64>,
    /// Upper end of the fit range (g); default: chosen from the histogram (module docs).
    pub m_hi: Option<f64>,
    /// Typical polygon mass (g); default: the smallest mass.
    pub unit_mass: Option<f64>,
    /// Lower end in units of `unit_mass` (default: 3).
    pub lo_units: f64,
    /// Bins per decade of mass (default: 5).
    pub bins_per_decade: f64,
    /// Fewest fragments a bin needs for the automatic range to go on (default: 10).
    pub min_count: usize,
    /// Weight bins by their counts (the inverse variance of log density) instead of
    /// equally (default: false, equal weights, as a plain fit to the plot).
    pub weighted: bool,
}

impl Default for BinnedOptions {
    fn default() -> Self {
        BinnedOptions {
            m_lo: None,
            m_hi: None,
            unit_mass: None,
            lo_units: 3.0,
            bins_per_decade: 5.0,
            min_count: 10,
            weighted: false,
        }
    }
}

/// The log-binned least-squares estimate of tau.
#[derive(Debug, Clone, PartialEq)]
pub struct BinnedFit {
    /// The exponent tau (minus the slope of log density on log mass).
    pub tau: f64,
    /// Standard error of tau from the fit.
    pub tau_err: f64,
    /// Prefactor A of the fitted density `A m^-tau` (1/g times g^tau).
    pub amplitude: f64,
    /// Lower end of the fitted range (g).
    pub m_lo: f64,
    /// Upper end of the fitted range (g).
    pub m_hi: f64,
    /// Masses inside the fitted range.
    pub n_in_range: usize,
    /// Number of masses histogrammed.
    pub n: usize,
    /// Coefficient of determination of the straight line.
    pub r2: f64,
    /// The histogram from `m_lo` on; the non-empty bins among the first `fitted_end`
    /// were fitted.
    pub bins: Vec<LogBin>,
    /// End (exclusive) of the fitted bins in `bins`.
    pub fitted_end: usize,
    /// Bins fitted (non-empty bins before `fitted_end`).
    pub bins_used: usize,
}

/// Estimates tau by least squares on the log-binned histogram of `masses` (g).
pub fn fit_binned(masses: &[f64], opts: &BinnedOptions) -> Result<BinnedFit> {
    let what = "log-binned tau fit";
    check_positive(what, masses)?;
    if masses.is_empty() {
        return Err(AnalysisError::TooFewPoints {
            what,
            need: 3,
            got: 0,
        });
    }
    let smallest = masses.iter().copied().fold(f64::INFINITY, f64::min);
    let m_lo = opts
        .m_lo
        .unwrap_or(opts.lo_units * opts.unit_mass.unwrap_or(smallest));
    let bins = log_histogram(masses, m_lo, opts.bins_per_decade)?;
    let n = masses.len() as f64;
    let end = match opts.m_hi {
        Some(m_hi) => bins
            .iter()
            .take_while(|b| b.hi <= m_hi * (1.0 + 1e-12))
            .count(),
        None => {
            let mut end = bins.len();
            for (k, b) in bins.iter().enumerate() {
                if b.count < opts.min_count {
                    end = k;
                    break;
                }
                if k > 0 {
                    let prev = &bins[k - 1];
                    let var = |b: &LogBin| b.count as f64 / (n * (b.hi - b.lo)).powi(2);
                    if b.density - prev.density > 2.0 * (var(b) + var(prev)).sqrt() {
                        end = k - 1;
                        break;
                    }
                }
            }
            end
        }
    };
    if end < 3 {
        return Err(AnalysisError::TooFewPoints {
            what: "log-binned tau fit (bins in range)",
            need: 3,
            got: end,
        });
    }
    // Empty bins (possible only with a given m_hi) have no logarithm: left out.
    let used: Vec<&LogBin> = bins[..end].iter().filter(|b| b.count > 0).collect();
    if used.len() < 3 {
        return Err(AnalysisError::TooFewPoints {
            what: "log-binned tau fit (non-empty bins in range)",
            need: 3,
            got: used.len(),
        });
    }
    let x: Vec<f64> = used.iter().map(|b| b.center.log10()).collect();
    let y: Vec<f64> = used.iter().map(|b| b.density.log10()).collect();
    let w: Vec<f64> = used.iter().map(|b| b.count as f64).collect();
    let weighting = if opts.weighted {
        Weighting::Relative(&w)
    } else {
        Weighting::Unweighted
    };
    let f = fit_line(&x, &y, weighting)?;
    Ok(BinnedFit {
        tau: -f.slope,
        tau_err: f.slope_err,
        amplitude: 10f64.powf(f.intercept),
        m_lo,
        m_hi: bins[end - 1].hi,
        n_in_range: used.iter().map(|b| b.count).sum(),
        n: masses.len(),
        r2: f.r2,
        bins_used: used.len(),
        fitted_end: end,
        bins,
    })
}

/// Options of the maximum-likelihood fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MleOptions {
    /// Fix m_min (g) instead of choosing it by the KS distance.
    pub m_min: Option<f64>,
    /// Smallest m_min considered (g), e.g. three polygon masses; default: none.
    pub m_min_floor: Option<f64>,
    /// Fewest masses the tail above m_min must hold (default: 20).
    pub min_tail: usize,
    /// Most m_min candidates scanned; when there are more distinct masses, candidates
    /// are taken evenly by rank (default: 200).
    pub max_candidates: usize,
    /// Bootstrap replicates of the goodness-of-fit p-value; 0 skips it (default: 100,
    /// p to about +-0.05; Clauset et al. use 2500 for +-0.01).
    pub gof_replicates: usize,
    /// Seed of the goodness-of-fit bootstrap (default: 1).
    pub seed: u64,
}

impl Default for MleOptions {
    fn default() -> Self {
        MleOptions {
            m_min: None,
            m_min_floor: None,
            min_tail: 20,
            max_candidates: 200,
            gof_replicates: 100,
            seed: 1,
        }
    }
}

/// The maximum-likelihood estimate of tau.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MleFit {
    /// The exponent tau.
    pub tau: f64,
    /// Its standard error `(tau - 1) / sqrt(n_tail)`.
    pub tau_err: f64,
    /// Lower cut-off of the power law (g).
    pub m_min: f64,
    /// Masses at or above m_min.
    pub n_tail: usize,
    /// Masses given.
    pub n: usize,
    /// Kolmogorov-Smirnov distance of the tail from the fitted law.
    pub ks_distance: f64,
    /// Goodness-of-fit p-value: the fraction of synthetic data sets (power law above
    /// m_min, the empirical body below) fitting worse; `None` when not computed. The
    /// power law is plausible for p > 0.1 (Clauset et al.).
    pub p_value: Option<f64>,
    /// Goodness-of-fit replicates attempted.
    pub gof_replicates: usize,
    /// Goodness-of-fit replicates whose fit failed (excluded).
    pub gof_failed: usize,
}

/// The tail fit at one m_min from the logarithms of the ascending tail masses:
/// (tau, KS distance). Gives up (`None`) as soon as the distance exceeds `bound`.
fn fit_tail(ln_tail: &[f64], ln_sum: f64, ln_m_min: f64, bound: f64) -> Option<(f64, f64)> {
    let n = ln_tail.len() as f64;
    let s = ln_sum - n * ln_m_min;
    if s.is_nan() || s <= 0.0 {
        return None;
    }
    let tau = 1.0 + n / s;
    let mut d: f64 = 0.0;
    for (j, &lm) in ln_tail.iter().enumerate() {
        let p = 1.0 - ((1.0 - tau) * (lm - ln_m_min)).exp();
        d = d.max((j + 1) as f64 / n - p).max(p - j as f64 / n);
        if d > bound {
            return None;
        }
    }
    Some((tau, d))
}

/// (tau, m_min, index of m_min in `sorted`, KS distance) for ascending `sorted`.
fn fit_sorted(sorted: &[f64], opts: &MleOptions) -> Option<(f64, f64, usize, f64)> {
    let n = sorted.len();
    let ln: Vec<f64> = sorted.iter().map(|m| m.ln()).collect();
    let mut suffix = vec![0.0; n + 1];
    for i in (0..n).rev() {
        suffix[i] = suffix[i + 1] + ln[i];
    }
    if let Some(m_min) = opts.m_min {
        let i = sorted.partition_point(|&m| m < m_min);
        if n - i < opts.min_tail.max(2) {
            return None;
        }
        let (tau, d) = fit_tail(&ln[i..], suffix[i], m_min.ln(), f64::INFINITY)?;
        return Some((tau, m_min, i, d));
    }
    let floor = opts.m_min_floor.unwrap_or(f64::NEG_INFINITY);
    let last = n.checked_sub(opts.min_tail.max(2))?;
    let mut candidates: Vec<usize> = (0..=last)
        .filter(|&i| (i == 0 || sorted[i] != sorted[i - 1]) && sorted[i] >= floor)
        .collect();
    if candidates.len() > opts.max_candidates.max(1) {
        let c = candidates.len();
        let k = opts.max_candidates.max(2);
        candidates = (0..k).map(|j| candidates[j * (c - 1) / (k - 1)]).collect();
        candidates.dedup();
    }
    // Branch and bound: a candidate's KS scan stops once it is worse than the best.
    let mut best: Option<(f64, f64, usize, f64)> = None;
    for i in candidates {
        let bound = best.map_or(f64::INFINITY, |b| b.3);
        if let Some((tau, d)) = fit_tail(&ln[i..], suffix[i], ln[i], bound) {
            if d < bound {
                best = Some((tau, sorted[i], i, d));
            }
        }
    }
    best
}

/// Estimates tau by maximum likelihood with m_min from the KS distance, and the
/// bootstrap goodness-of-fit p-value, from `masses` (g).
pub fn fit_mle(masses: &[f64], opts: &MleOptions) -> Result<MleFit> {
    let what = "maximum-likelihood tau fit";
    check_positive(what, masses)?;
    let mut sorted = masses.to_vec();
    sorted.sort_by(f64::total_cmp);
    // Too few: count the masses that may form the tail (at or above m_min, or the floor).
    let lowest = opts.m_min.or(opts.m_min_floor).unwrap_or(f64::NEG_INFINITY);
    let (tau, m_min, i0, d) = fit_sorted(&sorted, opts).ok_or(AnalysisError::TooFewPoints {
        what: "maximum-likelihood tau fit (masses at or above m_min)",
        need: opts.min_tail.max(2),
        got: sorted.iter().filter(|&&m| m >= lowest).count(),
    })?;
    let n = sorted.len();
    let n_tail = n - i0;
    let (p_value, gof_failed) = if opts.gof_replicates == 0 {
        (None, 0)
    } else {
        let body = &sorted[..i0];
        let p_tail = n_tail as f64 / n as f64;
        let outcomes: Vec<Option<bool>> = (0..opts.gof_replicates as u64)
            .into_par_iter()
            .map(|r| {
                let mut rs = Resampler::for_replicate(opts.seed, r);
                let mut synth: Vec<f64> = (0..n)
                    .map(|_| {
                        if body.is_empty() || rs.uniform() < p_tail {
                            sample_power_law(&mut rs, tau, m_min)
                        } else {
                            body[rs.index(body.len())]
                        }
                    })
                    .collect();
                synth.sort_by(f64::total_cmp);
                fit_sorted(&synth, opts).map(|(_, _, _, ds)| ds >= d)
            })
            .collect();
        let ok: Vec<bool> = outcomes.iter().flatten().copied().collect();
        let failed = outcomes.len() - ok.len();
        let p = if ok.is_empty() {
            None
        } else {
            Some(ok.iter().filter(|&&w| w).count() as f64 / ok.len() as f64)
        };
        (p, failed)
    };
    Ok(MleFit {
        tau,
        tau_err: (tau - 1.0) / (n_tail as f64).sqrt(),
        m_min,
        n_tail,
        n,
        ks_distance: d,
        p_value,
        gof_replicates: opts.gof_replicates,
        gof_failed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn power_law(n: usize, tau: f64, m_min: f64, seed: u64) -> Vec<f64> {
        let mut rs = Resampler::new(seed);
        (0..n)
            .map(|_| sample_power_law(&mut rs, tau, m_min))
            .collect()
    }

    /// A body below `m_min` (uniform on [m_min/10, m_min)) holding `body` of the
    /// masses, and a power law above.
    fn with_body(n: usize, body: f64, tau: f64, m_min: f64, seed: u64) -> Vec<f64> {
        let mut rs = Resampler::new(seed);
        (0..n)
            .map(|_| {
                if rs.uniform() < body {
                    m_min * (0.1 + 0.9 * rs.uniform())
                } else {
                    sample_power_law(&mut rs, tau, m_min)
                }
            })
            .collect()
    }

    #[test]
    fn too_few_counts_the_masses_that_may_form_the_tail() {
        // 100 masses, 12 of them at or above the floor: the message says 12, not 100.
        let mut masses: Vec<f64> = (0..88).map(|k| 1.0 + k as f64 * 0.01).collect();
        masses.extend((0..12).map(|k| 10.0 + k as f64));
        let opts = MleOptions {
            m_min_floor: Some(5.0),
            gof_replicates: 0,
            ..MleOptions::default()
        };
        let e = fit_mle(&masses, &opts).unwrap_err().to_string();
        assert!(e.contains("need at least 20 points, got 12"), "{e}");
        assert!(e.contains("at or above m_min"), "{e}");
    }

    #[test]
    fn binned_fit_recovers_tau_within_two_errors() {
        let masses = power_law(50_000, 1.835, 1.0, 1);
        let opts = BinnedOptions {
            unit_mass: Some(1.0 / 3.0),
            ..BinnedOptions::default()
        };
        let f = fit_binned(&masses, &opts).unwrap();
        println!(
            "binned: tau = {:.4} +- {:.4}, range [{:.2}, {:.1}] g, {} bins, R^2 = {:.5}",
            f.tau, f.tau_err, f.m_lo, f.m_hi, f.bins_used, f.r2
        );
        assert!((f.tau - 1.835).abs() < 2.0 * f.tau_err, "{f:?}");
        assert!(f.tau_err < 0.05 && f.bins_used >= 10);
    }

    #[test]
    fn binned_errors_cover_the_truth() {
        // Over 40 independent samples the 2-sigma interval must cover the truth in at
        // least 85 % of cases (95 % expected for honest errors).
        let opts = BinnedOptions {
            m_lo: Some(1.0),
            ..BinnedOptions::default()
        };
        let mut covered = 0;
        for seed in 0..40 {
            let f = fit_binned(&power_law(5_000, 2.2, 1.0, 100 + seed), &opts).unwrap();
            covered += usize::from((f.tau - 2.2).abs() < 2.0 * f.tau_err);
        }
        println!("binned 2-sigma coverage: {covered}/40");
        assert!(covered >= 34, "{covered}/40");
    }

    #[test]
    fn binned_fit_stops_before_the_hump_of_large_fragments() {
        // Power law tau = 2 on [1, inf) plus a hump of 500 large pieces around 400 g:
        // the automatic range must end below the hump, and a fit through it is poor.
        let mut rs = Resampler::new(5);
        let mut masses = power_law(40_000, 2.0, 1.0, 6);
        masses.extend((0..500).map(|_| 400.0 * (1.0 + 0.1 * rs.normal())));
        let opts = BinnedOptions {
            m_lo: Some(1.0),
            ..BinnedOptions::default()
        };
        let f = fit_binned(&masses, &opts).unwrap();
        println!(
            "with hump: tau = {:.4} +- {:.4}, range [{:.1}, {:.1}] g, {} bins",
            f.tau, f.tau_err, f.m_lo, f.m_hi, f.bins_used
        );
        assert!(f.m_hi < 300.0, "{f:?}");
        assert!((f.tau - 2.0).abs() < 3.0 * f.tau_err, "{f:?}");
        let all = fit_binned(
            &masses,
            &BinnedOptions {
                m_hi: Some(1e4),
                ..opts
            },
        )
        .unwrap();
        println!(
            "through the hump: tau = {:.4} +- {:.4}",
            all.tau, all.tau_err
        );
        // Through the hump the straight line fits far worse.
        assert!(all.tau_err > 5.0 * f.tau_err && all.r2 < f.r2, "{all:?}");
    }

    #[test]
    fn mle_recovers_tau_and_m_min() {
        let masses = with_body(20_000, 0.4, 1.835, 5.0, 2);
        let f = fit_mle(&masses, &MleOptions::default()).unwrap();
        println!(
            "mle: tau = {:.4} +- {:.4}, m_min = {:.3} g, n_tail = {}, D = {:.4}, p = {:?}",
            f.tau, f.tau_err, f.m_min, f.n_tail, f.ks_distance, f.p_value
        );
        assert!((f.tau - 1.835).abs() < 2.0 * f.tau_err, "{f:?}");
        assert!((f.m_min / 5.0 - 1.0).abs() < 0.2, "{f:?}");
        assert!(f.p_value.unwrap() > 0.1, "{f:?}");
        assert_eq!(f.tau_err, (f.tau - 1.0) / (f.n_tail as f64).sqrt());
    }

    #[test]
    fn mle_errors_cover_the_truth() {
        let opts = MleOptions {
            m_min: Some(1.0),
            gof_replicates: 0,
            ..MleOptions::default()
        };
        let mut covered = 0;
        for seed in 0..40 {
            let f = fit_mle(&power_law(2_000, 2.5, 1.0, 300 + seed), &opts).unwrap();
            covered += usize::from((f.tau - 2.5).abs() < 2.0 * f.tau_err);
        }
        println!("mle 2-sigma coverage: {covered}/40");
        assert!(covered >= 34, "{covered}/40");
    }

    #[test]
    fn gof_rejects_a_log_normal() {
        let mut rs = Resampler::new(8);
        let masses: Vec<f64> = (0..5_000)
            .map(|_| (1.0 + 0.6 * rs.normal()).exp())
            .collect();
        let f = fit_mle(
            &masses,
            &MleOptions {
                min_tail: 500,
                ..MleOptions::default()
            },
        )
        .unwrap();
        println!(
            "log-normal: tau = {:.3}, m_min = {:.3}, p = {:?}",
            f.tau, f.m_min, f.p_value
        );
        assert!(f.p_value.unwrap() < 0.05, "{f:?}");
    }

    #[test]
    fn mle_is_deterministic_and_respects_the_floor() {
        let masses = with_body(3_000, 0.3, 2.0, 2.0, 4);
        let opts = MleOptions {
            m_min_floor: Some(4.0),
            ..MleOptions::default()
        };
        let a = fit_mle(&masses, &opts).unwrap();
        let b = fit_mle(&masses, &opts).unwrap();
        assert_eq!(a, b);
        assert!(a.m_min >= 4.0);
    }

    #[test]
    fn pooling_drops_the_largest_of_each_run() {
        let pooled = pool_without_largest(&[vec![1.0, 5.0, 2.0], vec![], vec![3.0]]);
        assert_eq!(pooled, vec![1.0, 2.0]);
    }

    #[test]
    fn histogram_density_integrates_to_the_fraction_above_lo() {
        let masses = power_law(10_000, 2.0, 1.0, 9);
        let bins = log_histogram(&masses, 2.0, 4.0).unwrap();
        let total: f64 = bins.iter().map(|b| b.density * (b.hi - b.lo)).sum();
        let above = masses.iter().filter(|&&m| m >= 2.0).count() as f64 / 1e4;
        assert!((total - above).abs() < 1e-12);
    }
}
