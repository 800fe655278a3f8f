//! Data collapse of fragment velocity distributions (paper section "Scaling of the
//! velocity distribution"): at fixed R over v0,
//! `n(v_x) ~ v0^-alpha phi(v_x v0^-alpha)` and
//! `n(v_y) ~ v0^-beta psi((v_y + lambda1 v0) v0^-beta)`; at fixed v0 over R,
//! `n(v_y) ~ R^-gamma xi((v_y + lambda2 R) R^-gamma)`. With a control parameter p
//! (v0 in cm/s, or R in cm) both are one of two [`ScalingForm`]s of the rescaled
//! velocity `u = (v + lambda p) p^-a`: the collapse holds when u has the same
//! distribution for every p (the vertical factor p^a of a normalised density follows
//! from the horizontal one).
//!
//! Collapse measure: the k-sample Anderson-Darling statistic (Scholz & Stephens 1987)
//! of the rescaled samples,
//! `A^2 = (1/N) sum_j (1/n_j) sum_{l<N} (N c_jl - l n_j)^2 / (l (N - l))`, with N pooled
//! values sorted, n_j values in group j and c_jl of them among the first l: a
//! tail-weighted distance between each group's empirical distribution and the pooled
//! one. It uses every fragment (no binning, no bin-width choice), compares whole
//! distributions (widths show up in the tails, which the weighting stresses), is
//! invariant to a common rescaling of u (so it has no trivial minimum), and costs
//! O(N k) per evaluation (the groups are sorted once). Under a perfect collapse its
//! expectation is k - 1 for k groups.
//!
//! Optimisation: a grid over the exponent (`exponent_range`, `grid_points`), with
//! lambda started from a least-squares fit of the group means `<v> = -lambda p`, then
//! Nelder-Mead in (a) or (a, lambda). Uncertainty: bootstrap over runs (the seeds)
//! within each group, re-optimising from the estimate; a group holding a single run
//! resamples its fragments instead.

use super::error::{check_finite, check_positive, AnalysisError, Result};
use super::optimize::nelder_mead;
use super::stats::{bootstrap, mean, std_dev, Resampler};

/// The fragment velocities at one value of the control parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct CollapseGroup {
    /// The control parameter p: v0 (cm/s) or R (cm).
    pub control: f64,
    /// Per run (seed), the velocity component of every fragment (cm/s).
    pub runs: Vec<Vec<f64>>,
}

/// The scaling form of the rescaled velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScalingForm {
    /// `u = v p^-a` (alpha for v_x over v0).
    Scale,
    /// `u = (v + lambda p) p^-a` (beta, lambda1 for v_y over v0; gamma, lambda2 for
    /// v_y over R).
    ShiftScale,
}

/// Options of the collapse search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollapseOptions {
    /// Range of the exponent scanned before the simplex refinement (default: -1 to 2.5).
    pub exponent_range: (f64, f64),
    /// Grid points over `exponent_range` (default: 36).
    pub grid_points: usize,
    /// Bootstrap replicates for the errors (default: 100).
    pub bootstrap: usize,
    /// Seed of the bootstrap (default: 1).
    pub seed: u64,
}

impl Default for CollapseOptions {
    fn default() -> Self {
        CollapseOptions {
            exponent_range: (-1.0, 2.5),
            grid_points: 36,
            bootstrap: 100,
            seed: 1,
        }
    }
}

/// The best collapse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collapse {
    /// The scaling form fitted.
    pub form: ScalingForm,
    /// The exponent a (alpha, beta or gamma; dimensionless).
    pub exponent: f64,
    /// Its bootstrap standard error.
    pub exponent_err: f64,
    /// The shift lambda (`ShiftScale` only): dimensionless for p = v0, 1/s for p = R
    /// in cm (cm/s per cm).
    pub shift: Option<f64>,
    /// Its bootstrap standard error.
    pub shift_err: Option<f64>,
    /// The collapse measure A^2 at the optimum (about k - 1 for a perfect collapse of
    /// k groups).
    pub measure: f64,
    /// Groups (control values) used.
    pub groups: usize,
    /// Fragments used.
    pub samples: usize,
    /// Bootstrap replicates attempted.
    pub replicates: usize,
    /// Bootstrap replicates whose optimisation failed (excluded).
    pub failed: usize,
}

/// The rescaled velocity `u = (v + shift * control) * control^-exponent` (shift 0
/// for [`ScalingForm::Scale`]); for plotting the collapsed distributions.
pub fn rescale(v: f64, control: f64, exponent: f64, shift: f64) -> f64 {
    (v + shift * control) * control.powf(-exponent)
}

/// One group flattened: control and all its values.
struct Flat<'a> {
    p: f64,
    values: Vec<f64>,
    runs: &'a [Vec<f64>],
}

/// The collapse measure A^2 (module docs) of `groups` (control, values) rescaled with
/// `exponent` and `shift`; about k - 1 for k groups that collapse perfectly.
#[cfg(test)]
pub fn collapse_measure(groups: &[(f64, &[f64])], exponent: f64, shift: f64) -> f64 {
    let sorted: Vec<(f64, Vec<f64>)> = groups
        .iter()
        .map(|(p, v)| {
            let mut v = v.to_vec();
            v.sort_unstable_by(f64::total_cmp);
            (*p, v)
        })
        .collect();
    let views: Vec<(f64, &[f64])> = sorted.iter().map(|(p, v)| (*p, v.as_slice())).collect();
    measure_sorted(&views, exponent, shift)
}

/// The collapse measure for groups whose values are sorted ascending. The rescaling
/// is increasing within a group (p^-a > 0), so the pooled order is a k-way merge of
/// the groups: O(N k) per evaluation, no sort.
fn measure_sorted(groups: &[(f64, &[f64])], exponent: f64, shift: f64) -> f64 {
    let k = groups.len();
    let total: usize = groups.iter().map(|g| g.1.len()).sum();
    let scale: Vec<f64> = groups.iter().map(|g| g.0.powf(-exponent)).collect();
    let offset: Vec<f64> = groups.iter().map(|g| shift * g.0).collect();
    let sizes: Vec<f64> = groups.iter().map(|g| g.1.len() as f64).collect();
    let mut next = vec![0usize; k];
    let mut head: Vec<f64> = (0..k)
        .map(|j| {
            groups[j]
                .1
                .first()
                .map_or(f64::INFINITY, |v| (v + offset[j]) * scale[j])
        })
        .collect();
    let n = total as f64;
    // With c_j of group j among the first l pooled values and S = sum_j c_j^2 / n_j,
    // sum_j (N c_j - l n_j)^2 / n_j = N (N S - l^2).
    let mut s = 0.0;
    let mut a2 = 0.0;
    for l in 1..total {
        let mut j = 0;
        for i in 1..k {
            if head[i] < head[j] {
                j = i;
            }
        }
        let c = next[j] as f64;
        s += (2.0 * c + 1.0) / sizes[j];
        next[j] += 1;
        head[j] = groups[j]
            .1
            .get(next[j])
            .map_or(f64::INFINITY, |v| (v + offset[j]) * scale[j]);
        let l = l as f64;
        a2 += (n * s - l * l) / (l * (n - l));
    }
    a2
}

/// Finds the exponent (and shift) of the best collapse of `groups` with a bootstrap
/// error. Needs at least two groups with distinct controls > 0, each with fragments.
pub fn collapse(
    groups: &[CollapseGroup],
    form: ScalingForm,
    opts: &CollapseOptions,
) -> Result<Collapse> {
    let what = "velocity collapse";
    let flat: Vec<Flat> = groups
        .iter()
        .map(|g| Flat {
            p: g.control,
            values: {
                let mut v: Vec<f64> = g.runs.iter().flatten().copied().collect();
                v.sort_unstable_by(f64::total_cmp);
                v
            },
            runs: &g.runs,
        })
        .filter(|f| !f.values.is_empty())
        .collect();
    if flat.len() < 2 {
        return Err(AnalysisError::TooFewPoints {
            what: "velocity collapse (groups with fragments)",
            need: 2,
            got: flat.len(),
        });
    }
    let controls: Vec<f64> = flat.iter().map(|f| f.p).collect();
    check_positive(what, &controls)?;
    let mut distinct = controls.clone();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    if distinct.len() < 2 {
        return Err(AnalysisError::Degenerate {
            what,
            reason: "all groups have the same control value".into(),
        });
    }
    for f in &flat {
        check_finite(what, &f.values)?;
    }
    if opts.grid_points < 2
        || opts.exponent_range.0.partial_cmp(&opts.exponent_range.1)
            != Some(std::cmp::Ordering::Less)
    {
        return Err(AnalysisError::InvalidOption {
            name: "exponent_range/grid_points",
            reason: "need an increasing range and at least 2 grid points".into(),
        });
    }
    let views: Vec<(f64, &[f64])> = flat.iter().map(|f| (f.p, f.values.as_slice())).collect();

    // Initial shift: <v>_j = -lambda p_j through the origin.
    let means: Vec<f64> = flat
        .iter()
        .map(|f| mean(&f.values).unwrap_or(0.0))
        .collect();
    let lambda0 = -controls.iter().zip(&means).map(|(p, m)| p * m).sum::<f64>()
        / controls.iter().map(|p| p * p).sum::<f64>();
    let pooled: Vec<f64> = flat.iter().flat_map(|f| f.values.iter().copied()).collect();
    let p_mean = mean(&controls).unwrap_or(1.0);
    let lambda_step = 0.1
        * lambda0
            .abs()
            .max(std_dev(&pooled).unwrap_or(1.0) / p_mean)
            .max(1e-9);

    let (lo, hi) = opts.exponent_range;
    let da = (hi - lo) / (opts.grid_points - 1) as f64;
    let shift_of = |x: &[f64]| {
        if form == ScalingForm::ShiftScale {
            x[1]
        } else {
            0.0
        }
    };
    let start = match form {
        ScalingForm::Scale => vec![lo],
        ScalingForm::ShiftScale => vec![lo, lambda0],
    };
    let grid_best = (0..opts.grid_points)
        .map(|i| {
            let mut x = start.clone();
            x[0] = lo + da * i as f64;
            let m = measure_sorted(&views, x[0], shift_of(&x));
            (x, m)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(x, _)| x)
        .expect("grid_points >= 2");
    let steps: Vec<f64> = match form {
        ScalingForm::Scale => vec![da],
        ScalingForm::ShiftScale => vec![da, lambda_step],
    };
    let refine = |views: &[(f64, &[f64])], x0: &[f64], steps: &[f64]| {
        let obj = |x: &[f64]| measure_sorted(views, x[0], shift_of(x));
        let first = nelder_mead(obj, x0, steps, 1e-4, 600);
        let small: Vec<f64> = steps.iter().map(|s| 0.2 * s).collect();
        nelder_mead(obj, &first.x, &small, 1e-4, 600)
    };
    let best = refine(&views, &grid_best, &steps);

    let spread = bootstrap(opts.bootstrap, opts.seed, |rs: &mut Resampler| {
        let resampled: Vec<(f64, Vec<f64>)> = flat
            .iter()
            .map(|f| {
                let mut values: Vec<f64> = if f.runs.len() >= 2 {
                    rs.resample(f.runs).into_iter().flatten().collect()
                } else {
                    rs.resample(&f.values)
                };
                values.sort_unstable_by(f64::total_cmp);
                (f.p, values)
            })
            .collect();
        if resampled.iter().any(|(_, v)| v.is_empty()) {
            return None;
        }
        let views: Vec<(f64, &[f64])> = resampled.iter().map(|(p, v)| (*p, v.as_slice())).collect();
        // One simplex pass from the estimate (half steps) suffices for a replicate.
        let half: Vec<f64> = steps.iter().map(|s| 0.5 * s).collect();
        let obj = |x: &[f64]| measure_sorted(&views, x[0], shift_of(x));
        let m = nelder_mead(obj, &best.x, &half, 1e-3, 300);
        let inside = m.x[0] > lo - (hi - lo) && m.x[0] < hi + (hi - lo);
        inside.then_some(m.x)
    })?;
    Ok(Collapse {
        form,
        exponent: best.x[0],
        exponent_err: spread.std[0],
        shift: (form == ScalingForm::ShiftScale).then(|| best.x[1]),
        shift_err: (form == ScalingForm::ShiftScale).then(|| spread.std[1]),
        measure: best.value,
        groups: flat.len(),
        samples: pooled.len(),
        replicates: spread.replicates,
        failed: spread.failed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Groups at `controls`, 5 runs of `per_run` fragments each, with
    /// v = -lambda p + width p^a e, e standard Laplace (a non-Gaussian shape).
    fn groups(
        controls: &[f64],
        a: f64,
        lambda: f64,
        width: f64,
        per_run: usize,
        seed: u64,
    ) -> Vec<CollapseGroup> {
        let mut rs = Resampler::new(seed);
        controls
            .iter()
            .map(|&p| CollapseGroup {
                control: p,
                runs: (0..5)
                    .map(|_| {
                        (0..per_run)
                            .map(|_| {
                                let u = rs.uniform() - 0.5;
                                let e = -u.signum() * (1.0 - 2.0 * u.abs()).ln();
                                -lambda * p + width * p.powf(a) * e
                            })
                            .collect()
                    })
                    .collect(),
            })
            .collect()
    }

    const V0: [f64; 6] = [300.0, 400.0, 500.0, 600.0, 700.0, 800.0];

    #[test]
    fn recovers_alpha_of_a_pure_scaling() {
        let g = groups(&V0, 0.92, 0.0, 0.3, 150, 1);
        let c = collapse(&g, ScalingForm::Scale, &CollapseOptions::default()).unwrap();
        println!(
            "alpha = {:.4} +- {:.4} (A2 = {:.3}, failed {})",
            c.exponent, c.exponent_err, c.measure, c.failed
        );
        assert!((c.exponent - 0.92).abs() < 3.0 * c.exponent_err, "{c:?}");
        assert!(
            (c.exponent - 0.92).abs() < 0.1 && c.exponent_err < 0.1,
            "{c:?}"
        );
        assert!(c.shift.is_none());
    }

    #[test]
    fn recovers_beta_and_lambda1() {
        let g = groups(&V0, 0.58, 0.38, 2.0, 150, 2);
        let c = collapse(&g, ScalingForm::ShiftScale, &CollapseOptions::default()).unwrap();
        let (l, le) = (c.shift.unwrap(), c.shift_err.unwrap());
        println!(
            "beta = {:.4} +- {:.4}, lambda1 = {:.4} +- {:.4} (A2 = {:.3})",
            c.exponent, c.exponent_err, l, le, c.measure
        );
        assert!((c.exponent - 0.58).abs() < 3.0 * c.exponent_err, "{c:?}");
        assert!((l - 0.38).abs() < 3.0 * le, "{c:?}");
        assert!(c.exponent_err < 0.1 && le < 0.05, "{c:?}");
    }

    #[test]
    fn recovers_gamma_and_lambda2_across_radii() {
        let radii = [15.0, 20.0, 25.0, 30.0];
        let g = groups(&radii, 0.12, 6.2, 40.0, 300, 3);
        let c = collapse(&g, ScalingForm::ShiftScale, &CollapseOptions::default()).unwrap();
        let (l, le) = (c.shift.unwrap(), c.shift_err.unwrap());
        println!(
            "gamma = {:.4} +- {:.4}, lambda2 = {:.4} +- {:.4} 1/s (A2 = {:.3})",
            c.exponent, c.exponent_err, l, le, c.measure
        );
        assert!((c.exponent - 0.12).abs() < 3.0 * c.exponent_err, "{c:?}");
        assert!((l - 6.2).abs() < 3.0 * le, "{c:?}");
        assert!(c.exponent_err < 0.3 && le < 1.0, "{c:?}");
    }

    #[test]
    fn measure_is_smallest_at_the_true_exponent() {
        let g = groups(&V0, 0.92, 0.0, 0.3, 150, 4);
        let flat: Vec<(f64, Vec<f64>)> = g.iter().map(|g| (g.control, g.runs.concat())).collect();
        let views: Vec<(f64, &[f64])> = flat.iter().map(|(p, v)| (*p, v.as_slice())).collect();
        let at = |a: f64| collapse_measure(&views, a, 0.0);
        println!(
            "A2(0.42) = {:.2}, A2(0.92) = {:.3}, A2(1.42) = {:.2}",
            at(0.42),
            at(0.92),
            at(1.42)
        );
        // Six groups that collapse: A2 near its null expectation 5; far from it off
        // the true exponent.
        assert!(at(0.92) < 15.0, "{}", at(0.92));
        assert!(
            at(0.92) < at(0.67) && at(0.67) < at(0.42),
            "not decreasing towards 0.92"
        );
        assert!(
            at(0.92) < at(1.17) && at(1.17) < at(1.42),
            "not increasing away from 0.92"
        );
        assert!(at(0.42) > 2.5 * at(0.92) && at(1.42) > 2.5 * at(0.92));
        // Common rescaling leaves the measure unchanged: no trivial minimum.
        let scaled: Vec<(f64, Vec<f64>)> = flat
            .iter()
            .map(|(p, v)| (*p, v.iter().map(|x| 7.0 * x).collect()))
            .collect();
        let sv: Vec<(f64, &[f64])> = scaled.iter().map(|(p, v)| (*p, v.as_slice())).collect();
        assert!((collapse_measure(&sv, 0.92, 0.0) - at(0.92)).abs() < 1e-9);
    }

    #[test]
    fn one_group_is_an_error() {
        let g = groups(&[400.0], 0.9, 0.0, 1.0, 10, 5);
        assert!(matches!(
            collapse(&g, ScalingForm::Scale, &CollapseOptions::default()),
            Err(AnalysisError::TooFewPoints { .. })
        ));
    }
}
