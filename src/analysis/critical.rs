//! The critical point of the fragmentation transition per (R, theta), located on the
//! per-seed curves of a velocity sweep by the paper's three criteria: the peak of the
//! mean second-largest mass m_2nd, the peak of the average fragment mass M2/M1, and the
//! inflection (steepest descent) of the mean largest mass m_max.
//!
//! Each feature is located between grid points: a peak by the vertex of a
//! least-squares parabola through the `window` grid points around the largest mean;
//! the inflection by the minimum of the finite-difference slope of the mean curve,
//! refined by a parabola through the `window` slopes around the steepest one. The fit
//! is in ln v0 by default ([`Axis::Log`]; log-spaced sweeps are common), or in v0. The
//! uncertainty is a bootstrap over seeds: at every grid point the per-seed values are
//! redrawn with replacement, the feature is located again, and the standard deviation
//! of the replicates is the error. At fixed theta the location in v_n = v0 sin(theta)
//! is the same point scaled, and the critical specific energy is E0/m_tot = v0_c^2 / 2.
//!
//! On a grid that `shatter refine` made denser (some points `refined`, at least four
//! of the sweep's own), the same features are located on the mean curve smoothed by a
//! local quadratic regression with a tricube kernel ([`smoothed_location`]): the peak
//! is the maximum of the smoothed curve, the inflection the minimum of its slope. The
//! kernel's half-width (the bandwidth, in the fit's abscissa) is the span of the
//! bracket of the extremum on the sweep's own grid, fixed from the full data for
//! every bootstrap replicate, so that refined points add data to a window that does
//! not narrow or jump, and the error falls as they come in; a replicate is looked for
//! within one bandwidth of the estimate (one whose feature lies beyond fails and is
//! counted in `failed`). (A parabola through a
//! fixed number of points would narrow with each round; one through every point
//! between own grid points jumps with the noisy grid maximum, and a replicate's
//! vertex often left its window.) On the sweep's own grid nothing changes.
//!
//! Each location is checked against the grid it came from ([`GridCheck`]): the
//! *bracket* of the grid extremum (the grid maximum of a peak, the steepest grid
//! segment of an inflection) is the interval between its neighbours on the curve; an
//! estimate outside it was extrapolated by the parabola. The *gap* is the grid
//! interval the estimate lies in; wider than four standard errors (the estimate's
//! +-2 sigma), the grid is too coarse around it to resolve it.

use super::error::{check_finite, check_positive, AnalysisError, Result};
use super::stats::{bootstrap, mean, polyfit, Resampler};

/// The per-seed values of one observable at one impact velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPoint {
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// One value per seed (any unit; the location does not depend on it).
    pub values: Vec<f64>,
    /// Whether refinement added this velocity to the sweep's own grid (see
    /// [`locate`]).
    pub refined: bool,
}

/// What to locate on a curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// The maximum of the mean curve.
    Peak,
    /// The most negative slope of the mean curve (inflection of a falling curve).
    SteepestDescent,
}

/// The abscissa in which the local fit is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Fit in v0 (the report fits in ln v0; the tests compare the two).
    #[cfg_attr(not(test), allow(dead_code))]
    Linear,
    /// Fit in ln v0.
    Log,
}

/// Options of the locator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocateOptions {
    /// Points of the local parabola fit (odd, at least 3; default: 5). Clipped to the
    /// points available.
    pub window: usize,
    /// Abscissa of the local fit (default: [`Axis::Log`]).
    pub axis: Axis,
    /// Bootstrap replicates for the error (default: 200).
    pub bootstrap: usize,
    /// Seed of the bootstrap (default: 1).
    pub seed: u64,
}

impl Default for LocateOptions {
    fn default() -> Self {
        LocateOptions {
            window: 5,
            axis: Axis::Log,
            bootstrap: 200,
            seed: 1,
        }
    }
}

/// A located feature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Location {
    /// Impact speed of the feature (cm/s).
    pub v0: f64,
    /// Bootstrap standard error of `v0` (cm/s); NaN when a grid point has a single
    /// value (one seed), which the resampling cannot move.
    pub v0_err: f64,
    /// Bootstrap replicates attempted.
    pub replicates: usize,
    /// Replicates in which the feature could not be located (excluded).
    pub failed: usize,
    /// The smoother's bandwidth on a refined grid, in the fit's abscissa (ln v0 by
    /// default); `None` on the sweep's own grid.
    pub bandwidth: Option<f64>,
}

/// Locates `feature` on the mean curve of `grid` (grid points in any order; at least
/// three distinct v0 > 0), with a bootstrap error over the per-point values.
pub fn locate(grid: &[GridPoint], feature: Feature, opts: &LocateOptions) -> Result<Location> {
    let what = "critical point";
    if opts.window < 3 {
        return Err(AnalysisError::InvalidOption {
            name: "window",
            reason: format!("{} points; need at least 3", opts.window),
        });
    }
    let mut grid: Vec<&GridPoint> = grid.iter().filter(|g| !g.values.is_empty()).collect();
    grid.sort_by(|a, b| a.v0.total_cmp(&b.v0));
    let v0: Vec<f64> = grid.iter().map(|g| g.v0).collect();
    check_positive(what, &v0)?;
    for g in &grid {
        check_finite(what, &g.values)?;
    }
    if v0.windows(2).any(|w| w[0] == w[1]) {
        return Err(AnalysisError::Degenerate {
            what,
            reason: "two grid points with the same v0; merge them first".into(),
        });
    }
    let need = if feature == Feature::Peak { 3 } else { 4 };
    if grid.len() < need {
        return Err(AnalysisError::TooFewPoints {
            what,
            need,
            got: grid.len(),
        });
    }
    let u: Vec<f64> = match opts.axis {
        Axis::Linear => v0.clone(),
        Axis::Log => v0.iter().map(|v| v.ln()).collect(),
    };
    let to_v0 = |t: f64| match opts.axis {
        Axis::Linear => t,
        Axis::Log => t.exp(),
    };
    let means: Vec<f64> = grid
        .iter()
        .map(|g| mean(&g.values).unwrap_or(0.0))
        .collect();
    let refined: Vec<bool> = grid.iter().map(|g| g.refined).collect();
    // On a refined grid, the smoother's bandwidth comes from the full data and stays
    // the same in every bootstrap replicate.
    let bandwidth = is_refined(&refined).then(|| refined_bandwidth(&u, &means, &refined, feature));
    let best = match bandwidth {
        Some(h) => smoothed_location(&u, &means, h, feature, None)?,
        None => locate_on_curve(&u, &means, feature, opts.window)?,
    };
    let spread = bootstrap(opts.bootstrap, opts.seed, |rs: &mut Resampler| {
        let m: Vec<f64> = grid
            .iter()
            .map(|g| mean(&rs.resample(&g.values)).unwrap_or(0.0))
            .collect();
        match bandwidth {
            // A replicate is looked for within the kernel's reach of the estimate.
            Some(h) => smoothed_location(&u, &m, h, feature, Some((best - h, best + h))),
            None => locate_on_curve(&u, &m, feature, opts.window),
        }
        .ok()
        .map(|t| vec![to_v0(t)])
    })?;
    // A grid point with a single value cannot move under the resampling: the spread
    // would understate the error (zero with one seed everywhere), so there is none.
    let covered = grid.iter().all(|g| g.values.len() >= 2);
    Ok(Location {
        v0: to_v0(best),
        v0_err: if covered { spread.std[0] } else { f64::NAN },
        replicates: spread.replicates,
        failed: spread.failed,
        bandwidth,
    })
}

/// Which end of the grid an extremum is at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Edge {
    /// The first (lowest) grid velocity.
    Low,
    /// The last (highest) grid velocity.
    High,
}

/// Where the grid alone puts a feature: the extremum of the mean curve and the
/// interval between its neighbours (speeds in cm/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridBracket {
    /// The grid extremum: the grid speed of the largest mean (a peak), or the
    /// midpoint (in the fit's abscissa) of the steepest grid segment (an inflection).
    pub extremum: f64,
    /// The extremum's lower neighbour on the curve (the extremum itself at the low
    /// edge).
    pub lo: f64,
    /// The extremum's upper neighbour (the extremum itself at the high edge).
    pub hi: f64,
    /// The edge the extremum is at, if any: then the feature is not bracketed.
    pub edge: Option<Edge>,
}

/// The grid extremum of `feature` on the mean curve of `grid` and its bracket; `None`
/// with fewer points than the feature needs (3 for a peak, 4 for an inflection).
pub fn grid_bracket(grid: &[GridPoint], feature: Feature, axis: Axis) -> Option<GridBracket> {
    let mut grid: Vec<&GridPoint> = grid.iter().filter(|g| !g.values.is_empty()).collect();
    grid.sort_by(|a, b| a.v0.total_cmp(&b.v0));
    let need = if feature == Feature::Peak { 3 } else { 4 };
    if grid.len() < need || grid.iter().any(|g| g.v0.is_nan() || g.v0 <= 0.0) {
        return None;
    }
    let u: Vec<f64> = grid
        .iter()
        .map(|g| match axis {
            Axis::Linear => g.v0,
            Axis::Log => g.v0.ln(),
        })
        .collect();
    let to_v0 = |t: f64| match axis {
        Axis::Linear => t,
        Axis::Log => t.exp(),
    };
    let means: Vec<f64> = grid
        .iter()
        .map(|g| mean(&g.values).unwrap_or(0.0))
        .collect();
    // The abscissae in v0 (a peak's are the grid speeds themselves, exactly).
    let (x, y, max): (Vec<f64>, Vec<f64>, bool) = match feature {
        Feature::Peak => (grid.iter().map(|g| g.v0).collect(), means, true),
        Feature::SteepestDescent => (
            u.windows(2).map(|w| to_v0(0.5 * (w[0] + w[1]))).collect(),
            u.windows(2)
                .zip(means.windows(2))
                .map(|(uw, yw)| (yw[1] - yw[0]) / (uw[1] - uw[0]))
                .collect(),
            false,
        ),
    };
    let n = x.len();
    let key = |i: usize| if max { y[i] } else { -y[i] };
    let i = (0..n).max_by(|&a, &b| key(a).total_cmp(&key(b)))?;
    let edge = if i == 0 {
        Some(Edge::Low)
    } else if i == n - 1 {
        Some(Edge::High)
    } else {
        None
    };
    Some(GridBracket {
        extremum: x[i],
        lo: x[i.saturating_sub(1)],
        hi: x[(i + 1).min(n - 1)],
        edge,
    })
}

/// How a located feature sits on its grid (speeds in cm/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridCheck {
    /// The grid extremum and its bracket.
    pub bracket: GridBracket,
    /// Lower end of the grid interval the estimate lies in.
    pub gap_lo: f64,
    /// Upper end of that interval.
    pub gap_hi: f64,
    /// The estimate lies outside the bracket of the grid extremum.
    pub outside_bracket: bool,
    /// The gap is wider than four standard errors of the estimate (never with no
    /// error).
    pub coarse: bool,
}

/// Checks the estimate `v0` (error `err`, cm/s) of `feature` against `grid`.
fn grid_check(
    grid: &[GridPoint],
    feature: Feature,
    axis: Axis,
    v0: f64,
    err: f64,
) -> Option<GridCheck> {
    let bracket = grid_bracket(grid, feature, axis)?;
    let mut speeds: Vec<f64> = grid
        .iter()
        .filter(|g| !g.values.is_empty())
        .map(|g| g.v0)
        .collect();
    speeds.sort_by(f64::total_cmp);
    let j = speeds
        .windows(2)
        .position(|w| w[0] <= v0 && v0 < w[1])
        .unwrap_or(speeds.len().saturating_sub(2));
    let (gap_lo, gap_hi) = (speeds[j], speeds[j + 1]);
    Some(GridCheck {
        bracket,
        gap_lo,
        gap_hi,
        outside_bracket: v0 < bracket.lo || v0 > bracket.hi,
        coarse: err.is_finite() && gap_hi - gap_lo > 4.0 * err,
    })
}

/// Locates the feature on one curve `y(u)` (u sorted ascending) of the sweep's own
/// grid; returns u.
fn locate_on_curve(u: &[f64], y: &[f64], feature: Feature, window: usize) -> Result<f64> {
    match feature {
        Feature::Peak => vertex_near_extremum(u, y, window, true),
        Feature::SteepestDescent => {
            let mid: Vec<f64> = u.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
            let slope: Vec<f64> = u
                .windows(2)
                .zip(y.windows(2))
                .map(|(uw, yw)| (yw[1] - yw[0]) / (uw[1] - uw[0]))
                .collect();
            vertex_near_extremum(&mid, &slope, window, false)
        }
    }
}

/// Whether a grid is refined: refinement added points (`refined`) and the sweep's own
/// grid keeps at least 4.
fn is_refined(refined: &[bool]) -> bool {
    refined.iter().any(|&r| r) && refined.iter().filter(|&&r| !r).count() >= 4
}

/// The bandwidth of the smoother on a refined grid (in the fit's abscissa): the span
/// of the bracket of the extremum on the sweep's own grid (the points not `refined`):
/// from the own point below the largest own mean to the one above it (a peak), or
/// between the midpoints of the own segments either side of the steepest own segment
/// (the inflection). At an edge of the own grid, where one side is missing, twice the
/// side there is.
fn refined_bandwidth(u: &[f64], y: &[f64], refined: &[bool], feature: Feature) -> f64 {
    let own: Vec<usize> = (0..u.len()).filter(|&i| !refined[i]).collect();
    let (x, v): (Vec<f64>, Vec<f64>) = match feature {
        Feature::Peak => (
            own.iter().map(|&i| u[i]).collect(),
            own.iter().map(|&i| y[i]).collect(),
        ),
        Feature::SteepestDescent => own
            .windows(2)
            .map(|w| {
                (
                    0.5 * (u[w[0]] + u[w[1]]),
                    -(y[w[1]] - y[w[0]]) / (u[w[1]] - u[w[0]]),
                )
            })
            .unzip(),
    };
    let n = x.len();
    let i = (0..n)
        .max_by(|&a, &b| v[a].total_cmp(&v[b]))
        .expect("a refined grid has own points");
    let (lo, hi) = (i.saturating_sub(1), (i + 1).min(n - 1));
    let span = x[hi] - x[lo];
    if lo == i || hi == i {
        2.0 * span
    } else {
        span
    }
}

/// Steps of the scan per bandwidth.
const SCAN_STEPS: f64 = 50.0;

/// The feature on a refined grid: the mean curve `y(u)` is smoothed by a local
/// quadratic regression with the tricube kernel of half-width `h` (every point within
/// `h` of the abscissa enters, weighted by `(1 - (d/h)^3)^3`); the peak is the
/// maximum of the smoothed curve, the inflection the minimum of its slope. They are
/// found on a scan of step `h / 50` over the curve, refined by a parabola through the
/// three scan values around the best; the local fit needs two points on each side
/// with weight. The best at the first or last abscissa where the fit exists is not
/// bracketed. Refined points thus add data to a window of fixed width, which does not
/// narrow as the grid gets denser. With `range`, the scan covers only that interval
/// of u (a bootstrap replicate is looked for within one bandwidth of the estimate, so
/// that a replicate whose maximum jumps to a distant bump of a flat curve fails, and
/// is counted as failed, instead of dominating the spread).
fn smoothed_location(
    u: &[f64],
    y: &[f64],
    h: f64,
    feature: Feature,
    range: Option<(f64, f64)>,
) -> Result<f64> {
    let what = "critical point";
    let kind = match feature {
        Feature::Peak => "maximum",
        Feature::SteepestDescent => "steepest descent",
    };
    if !(h > 0.0 && h.is_finite()) || u.len() < 4 {
        return Err(AnalysisError::Degenerate {
            what,
            reason: format!("no bandwidth for the smoother ({h})"),
        });
    }
    let step = h / SCAN_STEPS;
    let (first, last) = match range {
        Some((lo, hi)) => (lo.max(u[0]), hi.min(u[u.len() - 1])),
        None => (u[0], u[u.len() - 1]),
    };
    if last <= first {
        return Err(AnalysisError::NotBracketed {
            what,
            reason: "the scan range lies outside the curve".into(),
        });
    }
    let steps = ((last - first) / step).floor() as usize;
    // The smoothed value (a peak) or minus the smoothed slope (the inflection).
    let score = |c: f64| -> Option<f64> {
        let p = local_quadratic(u, y, c, h)?;
        Some(match feature {
            Feature::Peak => p[0],
            Feature::SteepestDescent => -p[1] / h,
        })
    };
    let scores: Vec<Option<f64>> = (0..=steps)
        .map(|k| score(first + step * k as f64))
        .collect();
    let valid: Vec<usize> = (0..scores.len()).filter(|&k| scores[k].is_some()).collect();
    let (Some(&k_first), Some(&k_last)) = (valid.first(), valid.last()) else {
        return Err(AnalysisError::TooFewPoints {
            what,
            need: 4,
            got: u.len(),
        });
    };
    let k = valid
        .iter()
        .copied()
        .max_by(|&a, &b| {
            scores[a]
                .unwrap_or(f64::MIN)
                .total_cmp(&scores[b].unwrap_or(f64::MIN))
        })
        .expect("a valid scan point");
    let (Some(a), Some(b), Some(c)) = (
        scores.get(k.wrapping_sub(1)).copied().flatten(),
        scores[k],
        scores.get(k + 1).copied().flatten(),
    ) else {
        return Err(AnalysisError::NotBracketed {
            what,
            reason: if k == k_first || k == k_last {
                format!(
                    "the smoothed curve's {kind} is at its {} end",
                    if k == k_first { "low" } else { "high" }
                )
            } else {
                format!(
                    "the smoothed curve's {kind} is next to a stretch too sparse for the local fit"
                )
            },
        });
    };
    let den = a - 2.0 * b + c;
    let offset = if den < 0.0 { 0.5 * (a - c) / den } else { 0.0 };
    Ok(first + step * (k as f64 + offset))
}

/// The tricube-weighted least-squares quadratic in `(u - c) / h` over the points
/// within `h` of `c`: `[p0, p1, p2]`, or `None` without two points with weight on each
/// side of `c` or with a singular system.
fn local_quadratic(u: &[f64], y: &[f64], c: f64, h: f64) -> Option<[f64; 3]> {
    let (mut below, mut above) = (0usize, 0usize);
    let mut s = [0.0f64; 5];
    let mut t = [0.0f64; 3];
    for (&ui, &yi) in u.iter().zip(y) {
        let d = (ui - c) / h;
        if d.abs() >= 1.0 {
            continue;
        }
        let w = (1.0 - d.abs().powi(3)).powi(3);
        if d < 0.0 {
            below += 1;
        } else if d > 0.0 {
            above += 1;
        }
        let mut dk = w;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += dk;
            if k < 3 {
                t[k] += dk * yi;
            }
            dk *= d;
        }
    }
    if below < 2 || above < 2 {
        return None;
    }
    // The normal equations, by Cramer's rule (3 x 3, scaled abscissa).
    let m = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]];
    let det3 = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let det = det3(&m);
    if det.is_nan() || det.abs() <= 1e-12 * s[0].powi(3) {
        return None;
    }
    let mut p = [0.0; 3];
    for (j, pj) in p.iter_mut().enumerate() {
        let mut mj = m;
        for (row, tr) in mj.iter_mut().zip(t) {
            row[j] = tr;
        }
        *pj = det3(&mj) / det;
    }
    Some(p)
}

/// Vertex of the parabola through the `window` points around the largest (`max`) or
/// smallest value of `y`. The extremum must not be the first or last point, the
/// parabola must open the right way, and its vertex must lie inside the window.
fn vertex_near_extremum(u: &[f64], y: &[f64], window: usize, max: bool) -> Result<f64> {
    let what = "critical point";
    let n = u.len();
    let key = |i: usize| if max { y[i] } else { -y[i] };
    let i = (0..n)
        .max_by(|&a, &b| key(a).total_cmp(&key(b)))
        .expect("non-empty curve");
    let kind = if max { "maximum" } else { "steepest slope" };
    if i == 0 || i == n - 1 {
        return Err(AnalysisError::NotBracketed {
            what,
            reason: format!(
                "the {kind} is at the {} grid point",
                if i == 0 { "first" } else { "last" }
            ),
        });
    }
    let k = window.min(n);
    let start = i.saturating_sub(k / 2).min(n - k);
    let (us, ys) = (&u[start..start + k], &y[start..start + k]);
    let p = polyfit(us, ys, 2)?;
    let c2 = p.coeffs[2];
    if (max && c2 >= 0.0) || (!max && c2 <= 0.0) {
        return Err(AnalysisError::NotBracketed {
            what,
            reason: format!("the local parabola around the {kind} has no {kind}"),
        });
    }
    let vertex = p.x_ref - p.coeffs[1] / (2.0 * c2);
    if vertex < us[0] || vertex > us[k - 1] {
        return Err(AnalysisError::NotBracketed {
            what,
            reason: format!("the local parabola's vertex falls outside its {k}-point window"),
        });
    }
    Ok(vertex)
}

/// One finished run of a sweep at fixed (R, theta), as needed for the critical point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalRun {
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Largest fragment mass (g, or normalised by m_tot).
    pub m_max: f64,
    /// Second-largest fragment mass (same unit as `m_max`).
    pub m_2nd: f64,
    /// Average fragment mass M2/M1 (same unit as `m_max`).
    pub m2_over_m1: f64,
    /// Whether refinement added its velocity to the sweep's own grid.
    pub refined: bool,
}

/// The paper's three criteria for the critical point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CriticalMethod {
    /// Peak of the mean second-largest mass.
    SecondLargestPeak,
    /// Peak of the mean average fragment mass M2/M1.
    AverageMassPeak,
    /// Inflection (steepest descent) of the mean largest mass.
    LargestInflection,
}

impl CriticalMethod {
    /// All three criteria.
    pub const ALL: [CriticalMethod; 3] = [
        CriticalMethod::SecondLargestPeak,
        CriticalMethod::AverageMassPeak,
        CriticalMethod::LargestInflection,
    ];

    /// Stable machine-readable name (used in `fits.json`).
    pub fn name(self) -> &'static str {
        match self {
            CriticalMethod::SecondLargestPeak => "m2nd_peak",
            CriticalMethod::AverageMassPeak => "m2_m1_peak",
            CriticalMethod::LargestInflection => "mmax_inflection",
        }
    }

    fn feature(self) -> Feature {
        match self {
            CriticalMethod::LargestInflection => Feature::SteepestDescent,
            _ => Feature::Peak,
        }
    }

    fn value(self, run: &CriticalRun) -> f64 {
        match self {
            CriticalMethod::SecondLargestPeak => run.m_2nd,
            CriticalMethod::AverageMassPeak => run.m2_over_m1,
            CriticalMethod::LargestInflection => run.m_max,
        }
    }
}

/// The critical point of one (R, theta) by one criterion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalPoint {
    /// The criterion.
    pub method: CriticalMethod,
    /// Critical impact speed (cm/s).
    pub v0_c: f64,
    /// Its bootstrap standard error (cm/s); NaN when a grid point has one seed.
    pub v0_c_err: f64,
    /// Critical normal speed v_n = v0_c sin(theta) (cm/s).
    pub vn_c: f64,
    /// Its standard error (cm/s).
    pub vn_c_err: f64,
    /// Critical specific energy E0/m_tot = v0_c^2 / 2 (erg/g = cm^2/s^2).
    pub specific_energy_c: f64,
    /// Its standard error, `v0_c * v0_c_err` (erg/g).
    pub specific_energy_c_err: f64,
    /// Runs used.
    pub runs: usize,
    /// Distinct velocities used.
    pub grid_points: usize,
    /// Bootstrap replicates attempted and failed.
    pub replicates: usize,
    /// Bootstrap replicates that failed (feature not bracketed).
    pub failed: usize,
    /// The smoother's bandwidth on a refined grid (ln v0 with the default axis; see
    /// [`Location::bandwidth`]); `None` on the sweep's own grid.
    pub bandwidth: Option<f64>,
    /// How the estimate sits on the grid: the bracket of the grid extremum, the grid
    /// interval around the estimate and the flags.
    pub grid: GridCheck,
}

/// A critical impact speed and what follows from it at an impact angle: the normal
/// speed and the specific energy, each with its error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalSpeed {
    /// Critical impact speed v0_c (cm/s).
    pub v0_c: f64,
    /// Its standard error (cm/s).
    pub v0_c_err: f64,
    /// v_n,c = v0_c sin(theta) (cm/s).
    pub vn_c: f64,
    /// Its standard error (cm/s).
    pub vn_c_err: f64,
    /// E0/m_tot = v0_c^2 / 2 (erg/g).
    pub specific_energy_c: f64,
    /// Its standard error, `v0_c * v0_c_err` (erg/g).
    pub specific_energy_c_err: f64,
}

impl CriticalSpeed {
    /// The speed `v0_c` ± `v0_c_err` (cm/s) at impact angle `theta_deg` (degrees).
    pub fn at(v0_c: f64, v0_c_err: f64, theta_deg: f64) -> Self {
        let s = theta_deg.to_radians().sin();
        CriticalSpeed {
            v0_c,
            v0_c_err,
            vn_c: v0_c * s,
            vn_c_err: v0_c_err * s,
            specific_energy_c: 0.5 * v0_c * v0_c,
            specific_energy_c_err: v0_c * v0_c_err,
        }
    }
}

/// Groups runs by v0 (exactly equal speeds, as stored) into grid points of one
/// observable.
pub fn grid_of(runs: &[CriticalRun], value: impl Fn(&CriticalRun) -> f64) -> Vec<GridPoint> {
    let mut sorted: Vec<&CriticalRun> = runs.iter().collect();
    sorted.sort_by(|a, b| a.v0.total_cmp(&b.v0));
    let mut grid: Vec<GridPoint> = Vec::new();
    for r in sorted {
        match grid.last_mut() {
            Some(g) if g.v0 == r.v0 => g.values.push(value(r)),
            _ => grid.push(GridPoint {
                v0: r.v0,
                values: vec![value(r)],
                refined: r.refined,
            }),
        }
    }
    grid
}

/// The critical point of one sweep at fixed (R, theta) by `method`. `theta_deg` is
/// the impact angle to the horizontal (degrees, 0 < theta <= 90).
pub fn critical_point(
    runs: &[CriticalRun],
    theta_deg: f64,
    method: CriticalMethod,
    opts: &LocateOptions,
) -> Result<CriticalPoint> {
    if !(theta_deg > 0.0 && theta_deg <= 90.0) {
        return Err(AnalysisError::InvalidValue {
            what: "impact angle (degrees)",
            value: theta_deg,
        });
    }
    let grid = grid_of(runs, |r| method.value(r));
    let loc = locate(&grid, method.feature(), opts)?;
    let check = grid_check(&grid, method.feature(), opts.axis, loc.v0, loc.v0_err).ok_or(
        AnalysisError::TooFewPoints {
            what: "critical point",
            need: 4,
            got: grid.len(),
        },
    )?;
    let at = CriticalSpeed::at(loc.v0, loc.v0_err, theta_deg);
    Ok(CriticalPoint {
        method,
        v0_c: at.v0_c,
        v0_c_err: at.v0_c_err,
        vn_c: at.vn_c,
        vn_c_err: at.vn_c_err,
        specific_energy_c: at.specific_energy_c,
        specific_energy_c_err: at.specific_energy_c_err,
        runs: runs.len(),
        grid_points: grid.len(),
        replicates: loc.replicates,
        failed: loc.failed,
        bandwidth: loc.bandwidth,
        grid: check,
    })
}

/// The grid extremum of `method` on the sweep `runs` at fixed (R, theta) and its
/// bracket (see [`grid_bracket`]), whether or not the feature can be located.
pub fn critical_bracket(
    runs: &[CriticalRun],
    method: CriticalMethod,
    opts: &LocateOptions,
) -> Option<GridBracket> {
    grid_bracket(
        &grid_of(runs, |r| method.value(r)),
        method.feature(),
        opts.axis,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic sweep: v0 = 50..=600 step 50, five seeds, with a peak of m_2nd
    /// (a log-normal bump centred at `vc`), a sigmoid m_max falling with its steepest
    /// point at `vc` in ln v0, and Gaussian noise of sd `noise`.
    fn sweep(vc: f64, noise: f64, seed: u64) -> Vec<CriticalRun> {
        let mut rs = Resampler::new(seed);
        let mut runs = Vec::new();
        for i in 1..=12 {
            let v0 = 50.0 * i as f64;
            let z = (v0 / vc).ln() / 0.35;
            for _ in 0..5 {
                let m_2nd = 0.25 * (-0.5 * z * z).exp() + noise * rs.normal();
                let m_max = 1.0 / (1.0 + (v0 / vc).powi(3)) + noise * rs.normal();
                let m2 = 0.1 * (-0.5 * (z / 1.2).powi(2)).exp() + 0.4 * noise * rs.normal();
                runs.push(CriticalRun {
                    v0,
                    m_max,
                    m_2nd,
                    m2_over_m1: m2,
                    refined: false,
                });
            }
        }
        runs
    }

    #[test]
    fn peak_between_grid_points_is_recovered() {
        // True peak at 257 cm/s, between the grid points 250 and 300.
        let runs = sweep(257.0, 0.01, 5);
        let opts = LocateOptions::default();
        for method in [
            CriticalMethod::SecondLargestPeak,
            CriticalMethod::AverageMassPeak,
        ] {
            let c = critical_point(&runs, 90.0, method, &opts).unwrap();
            println!(
                "{}: v0_c = {:.1} +- {:.1} cm/s (failed {}/{})",
                method.name(),
                c.v0_c,
                c.v0_c_err,
                c.failed,
                c.replicates
            );
            // A 5-point parabola on a log-normal bump is nearly unbiased here.
            assert!((c.v0_c - 257.0).abs() < 3.0 * c.v0_c_err + 4.0, "{c:?}");
            assert!((c.v0_c - 257.0).abs() < 15.0, "{c:?}");
            assert!(c.v0_c_err > 0.0 && c.v0_c_err < 30.0);
        }
    }

    #[test]
    fn inflection_between_grid_points_is_recovered() {
        let runs = sweep(231.0, 0.01, 9);
        let c = critical_point(
            &runs,
            90.0,
            CriticalMethod::LargestInflection,
            &LocateOptions::default(),
        )
        .unwrap();
        println!(
            "mmax_inflection: v0_c = {:.1} +- {:.1} cm/s",
            c.v0_c, c.v0_c_err
        );
        assert!((c.v0_c - 231.0).abs() < 3.0 * c.v0_c_err + 4.0, "{c:?}");
        assert!((c.v0_c - 231.0).abs() < 15.0, "{c:?}");
    }

    #[test]
    fn noiseless_parabola_is_exact_and_scales_to_vn() {
        // A curve that is exactly a parabola in v0: the 5-point fit finds its vertex.
        let grid: Vec<CriticalRun> = (1..=9)
            .map(|i| {
                let v0 = 100.0 * i as f64;
                CriticalRun {
                    v0,
                    m_max: 0.0,
                    m_2nd: 1.0 - ((v0 - 437.0) / 300.0).powi(2),
                    m2_over_m1: 0.0,
                    refined: false,
                }
            })
            .collect();
        let opts = LocateOptions {
            axis: Axis::Linear,
            ..LocateOptions::default()
        };
        let c = critical_point(&grid, 60.0, CriticalMethod::SecondLargestPeak, &opts).unwrap();
        assert!((c.v0_c - 437.0).abs() < 1e-9, "{c:?}");
        assert!((c.vn_c - 437.0 * 60f64.to_radians().sin()).abs() < 1e-9);
        assert!((c.specific_energy_c - 0.5 * 437.0 * 437.0).abs() < 1e-6);
        // One seed per point: the bootstrap cannot move it, so there is no error.
        assert!(
            c.v0_c_err.is_nan() && c.specific_energy_c_err.is_nan(),
            "{c:?}"
        );
    }

    #[test]
    fn peak_on_the_edge_is_not_bracketed() {
        let runs = sweep(700.0, 0.0, 1);
        let e = critical_point(
            &runs,
            90.0,
            CriticalMethod::SecondLargestPeak,
            &LocateOptions::default(),
        );
        assert!(
            matches!(e, Err(AnalysisError::NotBracketed { .. })),
            "{e:?}"
        );
    }

    /// The demo's case (issue 15, item 19): a peak between two grid points 200 cm/s
    /// apart, the grid maximum below it. The estimate is flagged as on a coarse grid
    /// but inside the bracket; a fine grid around the same peak is not flagged.
    #[test]
    fn a_peak_in_a_wide_grid_gap_is_flagged_coarse() {
        let runs_at = |speeds: &[f64]| -> Vec<CriticalRun> {
            let mut rs = Resampler::new(3);
            let mut runs = Vec::new();
            for &v0 in speeds {
                let z = (v0 / 580.0).ln() / 0.3;
                for _ in 0..3 {
                    runs.push(CriticalRun {
                        v0,
                        m_max: 0.0,
                        m_2nd: 0.25 * (-0.5 * z * z).exp() + 0.02 * rs.normal(),
                        m2_over_m1: 0.0,
                        refined: false,
                    });
                }
            }
            runs
        };
        let opts = LocateOptions::default();
        let coarse = runs_at(&[300.0, 350.0, 400.0, 500.0, 700.0, 1000.0, 1500.0]);
        let c = critical_point(&coarse, 90.0, CriticalMethod::SecondLargestPeak, &opts).unwrap();
        let g = c.grid;
        assert_eq!(g.bracket.extremum, 500.0, "{g:?}");
        assert_eq!(
            (g.bracket.lo, g.bracket.hi, g.bracket.edge),
            (400.0, 700.0, None)
        );
        assert_eq!((g.gap_lo, g.gap_hi), (500.0, 700.0), "{c:?}");
        assert!(!g.outside_bracket, "{c:?}");
        assert!(g.coarse, "{c:?}");
        // A parabola's vertex can fall outside the bracket of the grid maximum.
        assert!(
            grid_check(
                &grid_of(&coarse, |r| r.m_2nd),
                Feature::Peak,
                Axis::Log,
                750.0,
                1.0
            )
            .unwrap()
            .outside_bracket
        );
        let fine: Vec<f64> = (0..=12).map(|i| 520.0 + 10.0 * f64::from(i)).collect();
        let fine = runs_at(&[&[300.0, 400.0, 500.0][..], &fine, &[700.0, 1000.0]].concat());
        let f = critical_point(&fine, 90.0, CriticalMethod::SecondLargestPeak, &opts).unwrap();
        assert!(!f.grid.outside_bracket && !f.grid.coarse, "{f:?}");
        // One seed: no error, so no judgement of the grid.
        let one: Vec<CriticalRun> = coarse.iter().step_by(3).copied().collect();
        let o = critical_point(&one, 90.0, CriticalMethod::SecondLargestPeak, &opts).unwrap();
        assert!(o.v0_c_err.is_nan() && !o.grid.coarse, "{o:?}");
    }

    #[test]
    fn a_bracket_at_the_edge_says_which() {
        let runs = sweep(700.0, 0.0, 1);
        let b = critical_bracket(
            &runs,
            CriticalMethod::SecondLargestPeak,
            &LocateOptions::default(),
        )
        .unwrap();
        assert_eq!(b.edge, Some(Edge::High));
        assert_eq!((b.extremum, b.lo, b.hi), (600.0, 550.0, 600.0));
        let i = critical_bracket(
            &sweep(231.0, 0.0, 9),
            CriticalMethod::LargestInflection,
            &LocateOptions::default(),
        )
        .unwrap();
        assert_eq!(i.edge, None);
        assert!(i.lo < 231.0 && 231.0 < i.hi, "{i:?}");
    }

    /// A refined sweep: the own grid of `sweep` plus refined velocities every `step`
    /// cm/s in 180-370 (about the smoother's support around 257 cm/s), with the same
    /// curves and noise.
    fn refined_sweep(vc: f64, noise: f64, step: usize) -> Vec<CriticalRun> {
        let mut runs = sweep(vc, noise, 4);
        let mut rs = Resampler::new(11);
        for v in (180..=370).step_by(step).filter(|v| v % 50 != 0) {
            let v0 = v as f64;
            let z = (v0 / vc).ln() / 0.35;
            for _ in 0..5 {
                runs.push(CriticalRun {
                    v0,
                    m_max: 1.0 / (1.0 + (v0 / vc).powi(3)) + noise * rs.normal(),
                    m_2nd: 0.25 * (-0.5 * z * z).exp() + noise * rs.normal(),
                    m2_over_m1: 0.1 * (-0.5 * (z / 1.2).powi(2)).exp() + 0.4 * noise * rs.normal(),
                    refined: true,
                });
            }
        }
        runs
    }

    /// On a refined grid the smoother locates every criterion near the truth, with a
    /// bandwidth fixed by the own grid, and its error falls as refinement adds points.
    #[test]
    fn a_refined_grid_is_located_by_the_smoother_and_its_error_falls() {
        let opts = LocateOptions::default();
        for method in CriticalMethod::ALL {
            let own = critical_point(&sweep(257.0, 0.02, 4), 90.0, method, &opts).unwrap();
            assert_eq!(own.bandwidth, None);
            let sparse =
                critical_point(&refined_sweep(257.0, 0.02, 20), 90.0, method, &opts).unwrap();
            let dense =
                critical_point(&refined_sweep(257.0, 0.02, 5), 90.0, method, &opts).unwrap();
            println!(
                "{}: own {:.1} +- {:.1}, refined every 20: {:.1} +- {:.1}, every 5: {:.1} +- {:.1}",
                method.name(),
                own.v0_c,
                own.v0_c_err,
                sparse.v0_c,
                sparse.v0_c_err,
                dense.v0_c,
                dense.v0_c_err
            );
            // The bracket of the own grid's extremum: 200-300 cm/s (peak) or the
            // midpoints of the neighbouring segments (inflection), in ln v0.
            let h = dense.bandwidth.unwrap();
            assert!(h > 0.2 && h < 0.6, "{h}");
            assert_eq!(sparse.bandwidth, dense.bandwidth);
            assert!(
                (dense.v0_c - 257.0).abs() < 3.0 * dense.v0_c_err + 5.0,
                "{dense:?}"
            );
            assert!(dense.v0_c_err < sparse.v0_c_err, "{sparse:?} {dense:?}");
            assert!(dense.v0_c_err < own.v0_c_err, "{own:?} {dense:?}");
            assert_eq!(dense.failed, 0, "{dense:?}");
        }
    }

    #[test]
    fn bootstrap_error_shrinks_with_less_noise() {
        let noisy = critical_point(
            &sweep(257.0, 0.03, 2),
            90.0,
            CriticalMethod::SecondLargestPeak,
            &LocateOptions::default(),
        )
        .unwrap();
        let quiet = critical_point(
            &sweep(257.0, 0.003, 2),
            90.0,
            CriticalMethod::SecondLargestPeak,
            &LocateOptions::default(),
        )
        .unwrap();
        println!(
            "error at noise 0.03: {:.2}, at 0.003: {:.2}",
            noisy.v0_c_err, quiet.v0_c_err
        );
        assert!(quiet.v0_c_err < noisy.v0_c_err / 3.0);
    }
}
