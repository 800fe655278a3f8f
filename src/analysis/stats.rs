//! Elementary statistics shared by the estimators: sample summaries (mean, standard
//! deviation, standard error), weighted and unweighted linear least squares with
//! parameter standard errors and R^2, polynomial fits, and a seeded, parallel,
//! deterministic bootstrap.
//!
//! Conventions: standard deviations use the n - 1 denominator; a least-squares fit
//! with [`Weighting::Unweighted`] or [`Weighting::Relative`] scales its covariance by
//! the residual variance (so the errors come from the scatter of the data), one with
//! [`Weighting::Sigma`] takes the given standard deviations as absolute.

use nalgebra::{DMatrix, DVector};
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::error::{check_finite, AnalysisError, Result};

/// Mean, spread and standard error of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (n - 1 denominator); `None` for a single value.
    pub std_dev: Option<f64>,
    /// Standard error of the mean, `std_dev / sqrt(n)`; `None` for a single value.
    pub std_err: Option<f64>,
}

impl Summary {
    /// Summarises `values`; `None` when the slice is empty.
    pub fn of(values: &[f64]) -> Option<Summary> {
        let n = values.len();
        let mean = mean(values)?;
        let std_dev = std_dev(values);
        Some(Summary {
            n,
            mean,
            std_dev,
            std_err: std_dev.map(|s| s / (n as f64).sqrt()),
        })
    }
}

/// Arithmetic mean; `None` for an empty slice.
pub fn mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        None
    } else {
        Some(values.iter().sum::<f64>() / values.len() as f64)
    }
}

/// Sample variance (n - 1 denominator); `None` for fewer than two values.
pub fn variance(values: &[f64]) -> Option<f64> {
    if values.len() < 2 {
        return None;
    }
    let m = mean(values)?;
    let ss: f64 = values.iter().map(|v| (v - m) * (v - m)).sum();
    Some(ss / (values.len() - 1) as f64)
}

/// Sample standard deviation (n - 1 denominator); `None` for fewer than two values.
pub fn std_dev(values: &[f64]) -> Option<f64> {
    variance(values).map(f64::sqrt)
}

/// Standard error of the mean, `std_dev / sqrt(n)`; `None` for fewer than two values.
#[cfg(test)]
pub fn std_err(values: &[f64]) -> Option<f64> {
    std_dev(values).map(|s| s / (values.len() as f64).sqrt())
}

/// How the points of a least-squares fit are weighted.
#[derive(Debug, Clone, Copy)]
pub enum Weighting<'a> {
    /// All points weigh the same; errors from the residual scatter.
    Unweighted,
    /// Absolute standard deviations of the y values (same units as y); weights
    /// `1/sigma^2`, covariance `(X^T W X)^-1` without rescaling (the report's fits
    /// weigh relatively; the tests check this one).
    #[cfg_attr(not(test), allow(dead_code))]
    Sigma(&'a [f64]),
    /// Relative weights (any positive scale); covariance rescaled by the reduced
    /// chi-square, as for an unweighted fit.
    Relative(&'a [f64]),
}

/// A general linear least-squares fit `y = sum_k p_k f_k(x)`.
#[derive(Debug, Clone, PartialEq)]
pub struct LeastSquares {
    /// Fitted parameters, in the order of the design columns.
    pub params: Vec<f64>,
    /// Covariance matrix of the parameters (row-major, `params.len()` squared); `None`
    /// when there are no degrees of freedom left to estimate the scatter.
    pub covariance: Option<Vec<f64>>,
    /// Coefficient of determination (weighted where the fit is weighted).
    pub r2: f64,
    /// Weighted sum of squared residuals (chi-square for [`Weighting::Sigma`]).
    pub rss: f64,
    /// Number of points.
    pub n: usize,
}

/// Solves a linear least-squares problem with the design matrix given row by row
/// (`rows[i][k] = f_k(x_i)`).
pub fn least_squares(
    what: &'static str,
    rows: &[Vec<f64>],
    y: &[f64],
    weighting: Weighting<'_>,
) -> Result<LeastSquares> {
    let n = rows.len();
    let p = rows.first().map_or(0, Vec::len);
    if p == 0 || n < p {
        return Err(AnalysisError::TooFewPoints {
            what,
            need: p.max(1),
            got: n,
        });
    }
    if y.len() != n {
        return Err(AnalysisError::Degenerate {
            what,
            reason: format!("{} y values for {} design rows", y.len(), n),
        });
    }
    check_finite(what, y)?;
    for row in rows {
        check_finite(what, row)?;
    }
    let w: Vec<f64> = match weighting {
        Weighting::Unweighted => vec![1.0; n],
        Weighting::Sigma(s) | Weighting::Relative(s) => {
            if s.len() != n {
                return Err(AnalysisError::Degenerate {
                    what,
                    reason: format!("{} weights for {} points", s.len(), n),
                });
            }
            let mut w = Vec::with_capacity(n);
            for &si in s {
                let wi = match weighting {
                    Weighting::Sigma(_) => 1.0 / (si * si),
                    _ => si,
                };
                if !(wi.is_finite() && wi > 0.0) {
                    return Err(AnalysisError::InvalidValue { what, value: si });
                }
                w.push(wi);
            }
            w
        }
    };
    let x = DMatrix::from_fn(n, p, |i, k| rows[i][k] * w[i].sqrt());
    let b = DVector::from_fn(n, |i, _| y[i] * w[i].sqrt());
    let xtx = x.transpose() * &x;
    let inv = xtx
        .clone()
        .try_inverse()
        .filter(|m| m.iter().all(|v| v.is_finite()))
        .ok_or_else(|| AnalysisError::Degenerate {
            what,
            reason: "singular normal equations (too few distinct x values?)".into(),
        })?;
    let beta = &inv * (x.transpose() * &b);
    let resid = &b - &x * &beta;
    let rss = resid.norm_squared();
    let wsum: f64 = w.iter().sum();
    let ybar = y.iter().zip(&w).map(|(yi, wi)| yi * wi).sum::<f64>() / wsum;
    let tss: f64 = y
        .iter()
        .zip(&w)
        .map(|(yi, wi)| wi * (yi - ybar) * (yi - ybar))
        .sum();
    let r2 = if tss > 0.0 { 1.0 - rss / tss } else { 1.0 };
    let covariance = match weighting {
        Weighting::Sigma(_) => Some(inv),
        _ if n > p => Some(inv * (rss / (n - p) as f64)),
        _ => None,
    };
    Ok(LeastSquares {
        params: beta.iter().copied().collect(),
        covariance: covariance.map(|c| c.transpose().iter().copied().collect()),
        r2,
        rss,
        n,
    })
}

/// A straight-line fit `y = slope * x + intercept`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// Slope (units of y per unit of x).
    pub slope: f64,
    /// Standard error of the slope.
    pub slope_err: f64,
    /// Intercept at x = 0 (units of y).
    pub intercept: f64,
    /// Standard error of the intercept.
    pub intercept_err: f64,
    /// Covariance of slope and intercept.
    pub covariance: f64,
    /// Coefficient of determination.
    pub r2: f64,
    /// Number of points.
    pub n: usize,
}

/// Fits a straight line. Needs at least three points (two for [`Weighting::Sigma`])
/// so that the parameter errors are defined.
pub fn fit_line(x: &[f64], y: &[f64], weighting: Weighting<'_>) -> Result<LineFit> {
    let need = if matches!(weighting, Weighting::Sigma(_)) {
        2
    } else {
        3
    };
    if x.len() < need {
        return Err(AnalysisError::TooFewPoints {
            what: "line fit",
            need,
            got: x.len(),
        });
    }
    let rows: Vec<Vec<f64>> = x.iter().map(|&xi| vec![xi, 1.0]).collect();
    let ls = least_squares("line fit", &rows, y, weighting)?;
    let cov = ls.covariance.clone().unwrap_or_else(|| vec![f64::NAN; 4]);
    Ok(LineFit {
        slope: ls.params[0],
        slope_err: cov[0].max(0.0).sqrt(),
        intercept: ls.params[1],
        intercept_err: cov[3].max(0.0).sqrt(),
        covariance: cov[1],
        r2: ls.r2,
        n: ls.n,
    })
}

/// A polynomial fit in the local variable `t = x - x_ref`: `y = sum_k c_k t^k`.
#[derive(Debug, Clone, PartialEq)]
pub struct PolyFit {
    /// The reference point subtracted from x before fitting (conditioning).
    pub x_ref: f64,
    /// Coefficients `c_0 .. c_degree` in powers of `x - x_ref`.
    pub coeffs: Vec<f64>,
    /// Coefficient of determination.
    pub r2: f64,
}

impl PolyFit {
    /// Evaluates the polynomial at `x`.
    #[cfg(test)]
    pub fn eval(&self, x: f64) -> f64 {
        let t = x - self.x_ref;
        self.coeffs.iter().rev().fold(0.0, |acc, c| acc * t + c)
    }
}

/// Fits a polynomial of `degree` (unweighted) in powers of `x - mean(x)`; needs at
/// least `degree + 1` points.
pub fn polyfit(x: &[f64], y: &[f64], degree: usize) -> Result<PolyFit> {
    let x_ref = mean(x).ok_or(AnalysisError::TooFewPoints {
        what: "polynomial fit",
        need: degree + 1,
        got: 0,
    })?;
    let rows: Vec<Vec<f64>> = x
        .iter()
        .map(|&xi| (0..=degree).map(|k| (xi - x_ref).powi(k as i32)).collect())
        .collect();
    let ls = least_squares("polynomial fit", &rows, y, Weighting::Unweighted)?;
    Ok(PolyFit {
        x_ref,
        coeffs: ls.params,
        r2: ls.r2,
    })
}

/// A seeded random source for resampling (ChaCha8; identical streams on every
/// platform).
#[derive(Debug, Clone)]
pub struct Resampler {
    rng: ChaCha8Rng,
}

impl Resampler {
    /// A resampler seeded with `seed`.
    pub fn new(seed: u64) -> Resampler {
        Resampler {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The resampler of replicate `index` of a bootstrap seeded with `seed`: streams
    /// of different replicates are independent, and each depends only on
    /// `(seed, index)`, so results do not depend on the thread count.
    pub fn for_replicate(seed: u64, index: u64) -> Resampler {
        Resampler::new(splitmix64(seed ^ splitmix64(index.wrapping_add(0x5eed))))
    }

    /// A uniform number in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform index in `0..n` without modulo bias (Lemire's method); `n > 0`.
    pub fn index(&mut self, n: usize) -> usize {
        assert!(n > 0, "Resampler::index needs n > 0");
        let n = n as u64;
        let threshold = n.wrapping_neg() % n;
        loop {
            let m = u128::from(self.rng.next_u64()) * u128::from(n);
            if (m as u64) >= threshold {
                return (m >> 64) as usize;
            }
        }
    }

    /// A standard normal deviate (Box-Muller), for the tests' synthetic data.
    #[cfg(test)]
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Draws `values.len()` elements of `values` with replacement.
    pub fn resample<T: Clone>(&mut self, values: &[T]) -> Vec<T> {
        (0..values.len())
            .map(|_| values[self.index(values.len())].clone())
            .collect()
    }
}

/// SplitMix64 finaliser: a bijective mixing of 64-bit words.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Spread of bootstrap replicates of a vector-valued estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct BootstrapSpread {
    /// Replicates attempted.
    pub replicates: usize,
    /// Replicates whose estimate failed (excluded from the spread).
    pub failed: usize,
    /// Mean of the successful replicates, per component.
    pub mean: Vec<f64>,
    /// Standard deviation of the successful replicates, per component: the bootstrap
    /// standard error.
    pub std: Vec<f64>,
}

/// Runs `replicates` bootstrap replicates of `estimate` in parallel. Replicate `i`
/// gets [`Resampler::for_replicate`]`(seed, i)`, so the result is deterministic. An
/// estimate returns `None` when it fails on a replicate; at least two successes, and
/// at least half of the replicates, are required.
pub fn bootstrap<F>(replicates: usize, seed: u64, estimate: F) -> Result<BootstrapSpread>
where
    F: Fn(&mut Resampler) -> Option<Vec<f64>> + Sync,
{
    if replicates < 2 {
        return Err(AnalysisError::InvalidOption {
            name: "bootstrap",
            reason: format!("{replicates} replicates; need at least 2"),
        });
    }
    let results: Vec<Option<Vec<f64>>> = (0..replicates as u64)
        .into_par_iter()
        .map(|i| {
            let mut rs = Resampler::for_replicate(seed, i);
            estimate(&mut rs).filter(|v| v.iter().all(|x| x.is_finite()))
        })
        .collect();
    let ok: Vec<&Vec<f64>> = results.iter().flatten().collect();
    let failed = replicates - ok.len();
    if ok.len() < 2 || 2 * ok.len() < replicates {
        return Err(AnalysisError::Degenerate {
            what: "bootstrap",
            reason: format!("{failed} of {replicates} replicates failed"),
        });
    }
    let dim = ok[0].len();
    let mut mean_v = vec![0.0; dim];
    let mut std_v = vec![0.0; dim];
    for k in 0..dim {
        let col: Vec<f64> = ok.iter().map(|v| v[k]).collect();
        mean_v[k] = mean(&col).unwrap_or(f64::NAN);
        std_v[k] = std_dev(&col).unwrap_or(f64::NAN);
    }
    Ok(BootstrapSpread {
        replicates,
        failed,
        mean: mean_v,
        std: std_v,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_of_known_sample() {
        let s = Summary::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(s.mean, 2.5);
        let sd = (5.0f64 / 3.0).sqrt();
        assert!((s.std_dev.unwrap() - sd).abs() < 1e-12);
        assert!((s.std_err.unwrap() - sd / 2.0).abs() < 1e-12);
        assert_eq!(Summary::of(&[7.0]).unwrap().std_err, None);
        assert!(Summary::of(&[]).is_none());
    }

    #[test]
    fn line_fit_recovers_slope_with_honest_errors() {
        // y = 2x + 1 plus Gaussian noise of sd 0.5: the slope error from the scatter
        // must match the textbook sd / sqrt(sum (x - xbar)^2).
        let mut rs = Resampler::new(1);
        let x: Vec<f64> = (0..200).map(|i| i as f64 * 0.05).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|xi| 2.0 * xi + 1.0 + 0.5 * rs.normal())
            .collect();
        let f = fit_line(&x, &y, Weighting::Unweighted).unwrap();
        let xbar = mean(&x).unwrap();
        let sxx: f64 = x.iter().map(|xi| (xi - xbar).powi(2)).sum();
        let expected_err = 0.5 / sxx.sqrt();
        println!(
            "slope {} +- {} (expected err ~{expected_err})",
            f.slope, f.slope_err
        );
        assert!((f.slope - 2.0).abs() < 3.0 * f.slope_err);
        assert!((f.intercept - 1.0).abs() < 3.0 * f.intercept_err);
        assert!((f.slope_err / expected_err - 1.0).abs() < 0.15);
        assert!(f.r2 > 0.9 && f.r2 < 1.0);
    }

    #[test]
    fn weighted_fit_with_absolute_sigma() {
        // Exact data: sigma-weighted errors are (X^T W X)^-1, independent of residuals.
        let x = [0.0, 1.0, 2.0];
        let y = [1.0, 3.0, 5.0];
        let s = [1.0, 1.0, 1.0];
        let f = fit_line(&x, &y, Weighting::Sigma(&s)).unwrap();
        assert!((f.slope - 2.0).abs() < 1e-12 && (f.intercept - 1.0).abs() < 1e-12);
        // Var(slope) = n / (n sxx... ) = 3 / (3*5 - 3^2) = 0.5.
        assert!((f.slope_err - 0.5f64.sqrt()).abs() < 1e-12);
        assert_eq!(f.r2, 1.0);
    }

    #[test]
    fn polyfit_recovers_a_parabola() {
        let x: Vec<f64> = (0..7).map(|i| 100.0 + 10.0 * i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| 3.0 - 0.01 * (v - 127.0).powi(2)).collect();
        let p = polyfit(&x, &y, 2).unwrap();
        let vertex = p.x_ref - p.coeffs[1] / (2.0 * p.coeffs[2]);
        assert!((vertex - 127.0).abs() < 1e-9);
        assert!((p.eval(127.0) - 3.0).abs() < 1e-9);
    }

    #[test]
    fn degenerate_line_fit_is_an_error() {
        let e = fit_line(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0], Weighting::Unweighted);
        assert!(matches!(e, Err(AnalysisError::Degenerate { .. })), "{e:?}");
    }

    #[test]
    fn index_is_uniform_and_in_range() {
        let mut rs = Resampler::new(7);
        let mut counts = [0usize; 5];
        for _ in 0..50_000 {
            counts[rs.index(5)] += 1;
        }
        for c in counts {
            assert!((c as f64 - 10_000.0).abs() < 400.0, "{counts:?}");
        }
    }

    #[test]
    fn bootstrap_of_the_mean_matches_the_standard_error() {
        let mut rs = Resampler::new(3);
        let data: Vec<f64> = (0..400).map(|_| rs.normal()).collect();
        let spread = bootstrap(400, 11, |r| mean(&r.resample(&data)).map(|m| vec![m])).unwrap();
        let se = std_err(&data).unwrap();
        println!("bootstrap std {} vs standard error {se}", spread.std[0]);
        assert!((spread.std[0] / se - 1.0).abs() < 0.15);
        assert_eq!(spread.failed, 0);
        // Deterministic whatever the thread count.
        let again = bootstrap(400, 11, |r| mean(&r.resample(&data)).map(|m| vec![m])).unwrap();
        assert_eq!(spread, again);
    }
}
