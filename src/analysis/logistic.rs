//! A second estimate of the m_max inflection (`mmax_logistic`): one logistic curve in
//! ln v0,
//!
//! `m_max/m_tot = m_lo + (m_hi - m_lo) / (1 + exp((ln v0 - ln v0_c) / w))`,
//!
//! fitted by least squares to every run of one (R, theta) (not to the seed means), whose
//! centre v0_c is the inflection of the fitted curve in ln v0. The report's own
//! `mmax_inflection` is local: the steepest segment of the seed-mean curve and a
//! parabola around it. On a grid where the mean falls about evenly, that segment is
//! placed by a few runs or not at all; the logistic uses the whole fall. It is shown
//! beside the three criteria, and nothing downstream uses it. It is located only when
//! the grid reaches both plateaus: the centre lies inside the grid, at least one grid
//! point beyond it on either side, and the grid reaches two widths either side of it
//! (where the curve is within 12 % of its plateaus), else the plateaus are guesses and
//! the centre with them; and only when the grid resolves the fall, with at least three
//! grid points within those two widths, else the fit is a step between two grid
//! points, anywhere between them. The error is the bootstrap over seeds, as for the criteria.

use super::critical::{grid_of, CriticalRun};
use super::error::{check_finite, check_positive, AnalysisError, Result};
use super::optimize::nelder_mead;
use super::stats::{bootstrap, mean, Resampler};

const WHAT: &str = "m_max logistic";

/// The fitted logistic fall of m_max/m_tot of one (R, theta).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogisticFall {
    /// The centre v0_c: the inflection in ln v0 (cm/s).
    pub v0_c: f64,
    /// Its bootstrap standard error over seeds (cm/s); NaN when a grid point has a
    /// single run.
    pub v0_c_err: f64,
    /// The plateau below the fall, m_hi (the unit of the runs' m_max: m_tot here).
    pub m_hi: f64,
    /// The plateau above it, m_lo.
    pub m_lo: f64,
    /// The width w in ln v0: from v0_c e^-w to v0_c e^w the curve falls from 73 % to
    /// 27 % of the way.
    pub width: f64,
    /// Root-mean-square residual of the runs about the curve.
    pub rms: f64,
    /// Runs fitted.
    pub runs: usize,
    /// Distinct velocities.
    pub grid_points: usize,
    /// Bootstrap replicates attempted.
    pub replicates: usize,
    /// Replicates not located (excluded from the error).
    pub failed: usize,
}

/// The curve at `u` = ln v0 for parameters `q` = (m_lo, m_hi, ln v0_c, ln w).
fn curve(q: &[f64], u: f64) -> f64 {
    q[0] + (q[1] - q[0]) / (1.0 + ((u - q[2]) / q[3].exp()).exp())
}

/// Least squares of `points` (ln v0, value) from the start `q0`; the fitted parameters
/// and their sum of squares.
fn fit(points: &[(f64, f64)], q0: &[f64; 4]) -> ([f64; 4], f64) {
    let ss = |q: &[f64]| {
        points
            .iter()
            .map(|&(u, y)| (y - curve(q, u)).powi(2))
            .sum::<f64>()
    };
    let step = [0.05, 0.05, 0.1, 0.3];
    let mut best = nelder_mead(ss, q0, &step, 1e-9, 20_000);
    // A restart from the first minimum: the simplex may have collapsed early.
    let again = nelder_mead(ss, &best.x, &step, 1e-9, 20_000);
    if again.value <= best.value {
        best = again;
    }
    ([best.x[0], best.x[1], best.x[2], best.x[3]], best.value)
}

/// Whether fitted parameters `q` are a located fall on the grid `u` (sorted ln v0; see
/// the module docs); `Err` says why not.
fn check(q: &[f64; 4], u: &[f64]) -> Result<()> {
    let (lo, hi, c, w) = (q[0], q[1], q[2], q[3].exp());
    if !(q.iter().all(|x| x.is_finite()) && w.is_finite()) {
        return Err(AnalysisError::Degenerate {
            what: WHAT,
            reason: "the fit did not converge".into(),
        });
    }
    if hi <= lo {
        return Err(AnalysisError::Undefined {
            what: WHAT,
            reason: "the fitted curve does not fall".into(),
        });
    }
    let n = u.len();
    if c < u[1] || c > u[n - 2] {
        let reason = if c < u[0] || c > u[n - 1] {
            format!(
                "the fitted centre lies {} the grid ({:.1}-{:.1} cm/s)",
                if c < u[0] { "below" } else { "above" },
                u[0].exp(),
                u[n - 1].exp()
            )
        } else {
            format!(
                "the fitted centre {:.4} cm/s has no grid point beyond it on one side",
                c.exp()
            )
        };
        return Err(AnalysisError::NotBracketed { what: WHAT, reason });
    }
    if c - 2.0 * w < u[0] || c + 2.0 * w > u[n - 1] {
        return Err(AnalysisError::NotBracketed {
            what: WHAT,
            reason: format!(
                "the grid does not reach both plateaus (two widths either side of the \
                 fitted centre: {:.4} to {:.4} cm/s)",
                (c - 2.0 * w).exp(),
                (c + 2.0 * w).exp()
            ),
        });
    }
    let inside = u.iter().filter(|&&x| (x - c).abs() <= 2.0 * w).count();
    if inside < 3 {
        return Err(AnalysisError::NotBracketed {
            what: WHAT,
            reason: format!(
                "the fall is steeper than the grid resolves ({inside} grid points within two \
                 widths of the fitted centre {:.4} cm/s; need 3)",
                c.exp()
            ),
        });
    }
    Ok(())
}

/// Fits the logistic fall to `runs` (their `v0` and `m_max`) with `replicates`
/// bootstrap replicates over the runs of each velocity, seeded by `seed`.
pub fn logistic_fall(runs: &[CriticalRun], replicates: usize, seed: u64) -> Result<LogisticFall> {
    let grid = grid_of(runs, |r| r.m_max);
    let v0: Vec<f64> = grid.iter().map(|g| g.v0).collect();
    check_positive(WHAT, &v0)?;
    for g in &grid {
        check_finite(WHAT, &g.values)?;
    }
    if grid.len() < 5 {
        return Err(AnalysisError::TooFewPoints {
            what: WHAT,
            need: 5,
            got: grid.len(),
        });
    }
    let u: Vec<f64> = v0.iter().map(|v| v.ln()).collect();
    let u = &u;
    // (ln v0, value) of every run, from the values of each grid point in turn.
    let points = |values: &mut dyn Iterator<Item = &[f64]>| -> Vec<(f64, f64)> {
        values
            .enumerate()
            .flat_map(|(k, vs)| vs.iter().map(move |&y| (u[k], y)))
            .collect()
    };
    let all = points(&mut grid.iter().map(|g| g.values.as_slice()));
    // Start: the plateaus at the extreme grid means, the centre where the means cross
    // half way (the middle of the grid if they never do), width a tenth of the span.
    let means: Vec<f64> = grid
        .iter()
        .map(|g| mean(&g.values).unwrap_or(0.0))
        .collect();
    let (lo0, hi0) = (
        means.iter().copied().fold(f64::INFINITY, f64::min),
        means.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let half = 0.5 * (lo0 + hi0);
    let c0 = (1..grid.len())
        .find(|&k| means[k - 1] >= half && means[k] < half)
        .map_or(0.5 * (u[0] + u[u.len() - 1]), |k| {
            let t = (means[k - 1] - half) / (means[k - 1] - means[k]);
            u[k - 1] + t * (u[k] - u[k - 1])
        });
    let w0 = (0.1 * (u[u.len() - 1] - u[0])).max(1e-3).ln();
    let (q, ss) = fit(&all, &[lo0, hi0, c0, w0]);
    check(&q, u)?;
    let spread = bootstrap(replicates, seed, |rs: &mut Resampler| {
        let sample: Vec<Vec<f64>> = grid.iter().map(|g| rs.resample(&g.values)).collect();
        let (r, _) = fit(&points(&mut sample.iter().map(Vec::as_slice)), &q);
        check(&r, u).ok().map(|_| vec![r[2].exp()])
    })?;
    let covered = grid.iter().all(|g| g.values.len() >= 2);
    Ok(LogisticFall {
        v0_c: q[2].exp(),
        v0_c_err: if covered { spread.std[0] } else { f64::NAN },
        m_hi: q[1],
        m_lo: q[0],
        width: q[3].exp(),
        rms: (ss / all.len() as f64).sqrt(),
        runs: all.len(),
        grid_points: grid.len(),
        replicates: spread.replicates,
        failed: spread.failed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs at `v0s`, `seeds` each, of a logistic fall centred at `vc` with width `w`
    /// from 0.95 to 0.1, plus Gaussian noise of sd `noise`.
    fn sweep(v0s: &[f64], seeds: usize, vc: f64, w: f64, noise: f64) -> Vec<CriticalRun> {
        let mut rs = Resampler::new(5);
        let mut runs = Vec::new();
        for &v0 in v0s {
            for _ in 0..seeds {
                let m = 0.1 + 0.85 / (1.0 + ((v0 / vc).ln() / w).exp()) + noise * rs.normal();
                runs.push(CriticalRun {
                    v0,
                    m_max: m,
                    m_2nd: 0.0,
                    m2_over_m1: 0.0,
                    refined: false,
                });
            }
        }
        runs
    }

    fn wide_grid() -> Vec<f64> {
        vec![
            50.0, 100.0, 150.0, 200.0, 250.0, 300.0, 350.0, 400.0, 500.0, 700.0, 1000.0,
        ]
    }

    #[test]
    fn a_noiseless_fall_is_recovered_exactly() {
        let f = logistic_fall(&sweep(&wide_grid(), 3, 265.0, 0.25, 0.0), 20, 1).unwrap();
        assert!((f.v0_c - 265.0).abs() < 1e-3, "{f:?}");
        assert!((f.width - 0.25).abs() < 1e-5 && (f.m_hi - 0.95).abs() < 1e-5);
        assert!((f.m_lo - 0.1).abs() < 1e-5 && f.rms < 1e-6);
        assert!(f.v0_c_err < 1e-3);
    }

    #[test]
    fn a_noisy_fall_is_recovered_within_its_error() {
        let f = logistic_fall(&sweep(&wide_grid(), 5, 240.0, 0.25, 0.08), 100, 1).unwrap();
        assert!(f.v0_c_err > 1.0 && f.v0_c_err < 30.0, "{f:?}");
        assert!((f.v0_c - 240.0).abs() < 3.0 * f.v0_c_err, "{f:?}");
        assert!((f.rms - 0.08).abs() < 0.02, "{f:?}");
        assert_eq!((f.runs, f.grid_points), (55, 11));
    }

    #[test]
    fn a_grid_without_the_plateaus_is_not_located() {
        // 175-350 cm/s around a fall of width 0.25 reaches neither plateau.
        let grid = [175.0, 200.0, 225.0, 250.0, 275.0, 300.0, 325.0, 350.0];
        let e = logistic_fall(&sweep(&grid, 5, 250.0, 0.25, 0.05), 50, 1).unwrap_err();
        assert!(matches!(e, AnalysisError::NotBracketed { .. }), "{e:?}");
    }

    #[test]
    fn a_fall_beyond_the_grid_is_not_located_nor_a_rise() {
        let e = logistic_fall(&sweep(&wide_grid(), 3, 2000.0, 0.2, 0.0), 20, 1).unwrap_err();
        assert!(matches!(e, AnalysisError::NotBracketed { .. }), "{e:?}");
        let mut rise = sweep(&wide_grid(), 3, 265.0, 0.25, 0.0);
        for r in &mut rise {
            r.m_max = 1.05 - r.m_max;
        }
        // A rise is a fall with a negative width, which the fit cannot take: it either
        // finds no fall or puts the plateaus the wrong way round.
        assert!(logistic_fall(&rise, 20, 1).is_err());
        let few = sweep(&[100.0, 200.0, 300.0, 400.0], 3, 250.0, 0.2, 0.0);
        assert!(matches!(
            logistic_fall(&few, 20, 1),
            Err(AnalysisError::TooFewPoints {
                need: 5,
                got: 4,
                ..
            })
        ));
    }

    #[test]
    fn a_step_between_two_grid_points_is_not_located() {
        let mut runs = sweep(&wide_grid(), 3, 265.0, 0.25, 0.0);
        for r in &mut runs {
            r.m_max = if r.v0 <= 250.0 { 0.9 } else { 0.3 };
        }
        let e = logistic_fall(&runs, 20, 1).unwrap_err();
        assert!(e.to_string().contains("steeper than the grid"), "{e}");
    }

    #[test]
    fn one_seed_gives_no_error() {
        let f = logistic_fall(&sweep(&wide_grid(), 1, 265.0, 0.25, 0.02), 20, 1).unwrap();
        assert!(
            f.v0_c_err.is_nan() && (f.v0_c - 265.0).abs() < 20.0,
            "{f:?}"
        );
    }
}
