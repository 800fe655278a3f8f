//! Adaptive refinement of a velocity sweep (`shatter refine`): where to add
//! velocities so that each (R, theta) group's critical points are located on a grid
//! fine enough around them.
//!
//! Per located criterion, the interval to refine is the bracket of its grid extremum
//! (the grid points either side of the grid maximum of a peak, or of the steepest
//! segment of the inflection; see [`GridBracket`]) joined with the middle of the
//! window the locator draws its data from: the estimate times `exp(+-h/2)`, where `h`
//! is the bandwidth of the smoother on a refined grid (see [`super::critical`]) or,
//! on the sweep's own grid, the bracket's width in ln v (the bandwidth the first
//! refined location will have). New points thus spread over the window that
//! determines the estimate, not only next to the noisy grid maximum, and each round
//! shrinks the bootstrap error. A criterion that cannot be located because its
//! extremum is at the edge of the grid is refined between the edge's neighbour and
//! one grid step (in ln v) beyond the edge; one not located for another reason (too
//! many failed bootstrap replicates, say), in its bracket. Into that interval go
//! `points` velocities, one at a time, each in the middle of the widest part of a gap
//! between the velocities there are (the grid and those just added) that lies in the
//! interval, ties going to the part nearest the estimate (or the grid extremum), then
//! to the lower one. A new velocity is rounded to a short decimal (a step of 1, 2 or 5
//! times a power of ten, at most a tenth of its part of the gap) and never lies
//! closer than `min_spacing` to another; a gap too narrow for that is full. The same
//! grid and options give the same velocities. Everything here is in the units of the
//! sweep's velocity axis (v0 or v_n, cm/s).

use super::critical::{
    critical_bracket, critical_point, CriticalMethod, CriticalPoint, CriticalRun, Edge,
    GridBracket, LocateOptions,
};
use super::dataset::{groups, CampaignData};
use super::fit_options::FitOptions;
use super::missing::{Estimate, Missing};

/// Options of a refinement round.
#[derive(Debug, Clone, PartialEq)]
pub struct RefineOptions {
    /// Velocities to add per criterion and group (default: 3).
    pub points: usize,
    /// The smallest distance of a new velocity to any other (cm/s; default: 2).
    pub min_spacing: f64,
    /// Stop refining a criterion once its bootstrap error is below this (cm/s); `None`:
    /// refine every criterion every round.
    pub target_err: Option<f64>,
    /// The criteria to refine (default: all three).
    pub criteria: Vec<CriticalMethod>,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            points: 3,
            min_spacing: 2.0,
            target_err: None,
            criteria: CriticalMethod::ALL.to_vec(),
        }
    }
}

/// One criterion of one (R, theta) group: its estimate and its grid bracket.
#[derive(Debug, Clone)]
pub struct CriterionState {
    /// The criterion.
    pub method: CriticalMethod,
    /// The critical point, or why it could not be located.
    pub estimate: Estimate<CriticalPoint>,
    /// The grid extremum and its bracket (v0, cm/s); `None` with too few grid points.
    pub bracket: Option<GridBracket>,
}

/// The criteria of one (R, theta) group.
#[derive(Debug, Clone)]
pub struct GroupState {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Finished runs of the group.
    pub runs: usize,
    /// Each of the three criteria.
    pub criteria: Vec<CriterionState>,
}

/// The critical points of every (R, theta) group of `data` by the three criteria,
/// located as the report locates them (the same bootstrap), with their brackets.
pub fn group_states(data: &CampaignData, opts: &FitOptions) -> Vec<GroupState> {
    let locate = LocateOptions {
        bootstrap: opts.critical_bootstrap,
        ..LocateOptions::default()
    };
    groups(&data.runs)
        .into_iter()
        .map(|(radius, theta, idx)| {
            let runs: Vec<CriticalRun> = idx
                .iter()
                .map(|&i| {
                    let r = &data.runs[i];
                    CriticalRun {
                        v0: r.v0,
                        m_max: r.m_max / r.m_total,
                        m_2nd: r.m_2nd / r.m_total,
                        m2_over_m1: r.m_avg / r.m_total,
                        refined: r.round > 0,
                    }
                })
                .collect();
            let criteria = CriticalMethod::ALL
                .iter()
                .map(|&method| CriterionState {
                    method,
                    estimate: critical_point(&runs, theta, method, &locate).map_err(Missing::from),
                    bracket: critical_bracket(&runs, method, &locate),
                })
                .collect();
            GroupState {
                radius,
                theta,
                runs: idx.len(),
                criteria,
            }
        })
        .collect()
}

/// What a criterion needs, on the sweep's axis (cm/s).
#[derive(Debug, Clone, PartialEq)]
pub enum Need {
    /// Nothing: its error is below the target.
    Done {
        /// The error (cm/s, v0).
        err: f64,
    },
    /// Velocities in `[lo, hi]`, nearest `centre` first among equal gaps.
    Refine {
        /// Lower end of the interval.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// The estimate, or the grid extremum where there is none.
        centre: f64,
    },
    /// It cannot be refined: too few grid points to tell where it lies.
    Cannot,
}

/// What `state` needs under `opts`; `scale` converts v0 to the sweep's axis
/// (sin theta for a v_n sweep, else 1).
pub fn need(state: &CriterionState, opts: &RefineOptions, scale: f64) -> Need {
    let Some(b) = state.bracket else {
        return Need::Cannot;
    };
    match &state.estimate {
        Ok(c) => {
            if let Some(target) = opts.target_err {
                if c.v0_c_err.is_finite() && c.v0_c_err < target {
                    return Need::Done { err: c.v0_c_err };
                }
            }
            // The bracket and the middle of the smoother's window around the estimate
            // (half its bandwidth either side; on the sweep's own grid, the bracket's
            // width).
            let h = c.bandwidth.unwrap_or((b.hi / b.lo).ln());
            let half = (0.5 * h).exp();
            Need::Refine {
                lo: b.lo.min(c.v0_c / half) * scale,
                hi: b.hi.max(c.v0_c * half) * scale,
                centre: c.v0_c * scale,
            }
        }
        Err(_) => {
            // Not located: around the grid extremum, one grid step beyond an edge.
            let (lo, hi) = match b.edge {
                Some(Edge::Low) => (b.extremum * b.extremum / b.hi, b.hi),
                Some(Edge::High) => (b.lo, b.extremum * b.extremum / b.lo),
                None => (b.lo, b.hi),
            };
            Need::Refine {
                lo: lo * scale,
                hi: hi * scale,
                centre: b.extremum * scale,
            }
        }
    }
}

/// The velocities to add to a group whose velocities are `existing` (any order), one
/// batch of up to `opts.points` per interval of `wanted` (criterion, lo, hi, centre),
/// the intervals in their order, each seeing the velocities added before it.
/// Returns (velocity, criterion) in the order they were chosen.
pub fn propose(
    existing: &[f64],
    wanted: &[(CriticalMethod, f64, f64, f64)],
    opts: &RefineOptions,
) -> Vec<(f64, CriticalMethod)> {
    let mut grid: Vec<f64> = existing.to_vec();
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let mut out = Vec::new();
    for &(method, lo, hi, centre) in wanted {
        if grid.is_empty() || !(lo > 0.0 && hi > lo) {
            continue;
        }
        let mut added = 0;
        // Beyond an edge of the grid: first the point one step out, where the
        // feature may be.
        for end in [lo, hi] {
            let outside = end < grid[0] || end > grid[grid.len() - 1];
            if added < opts.points && outside {
                let v = round_to(end, nice_step(end / 50.0));
                if v > 0.0 && grid.iter().all(|g| (g - v).abs() >= opts.min_spacing) {
                    insert_sorted(&mut grid, v);
                    out.push((v, method));
                    added += 1;
                }
            }
        }
        while added < opts.points {
            let mut best: Option<(f64, f64, f64)> = None; // (width, distance, candidate)
            for w in grid.windows(2) {
                // The part of the gap inside the interval.
                let (x, y) = (w[0], w[1]);
                let (x2, y2) = (x.max(lo), y.min(hi));
                if y2 <= x2 {
                    continue;
                }
                let Some(c) = inside(x, y, x2, y2, opts.min_spacing) else {
                    continue;
                };
                let width = y2 - x2;
                let dist = (0.5 * (x2 + y2) - centre).abs();
                let better = match best {
                    None => true,
                    Some((bw, bd, _)) => {
                        let tol = 1e-9 * bw.max(width);
                        width > bw + tol || ((width - bw).abs() <= tol && dist < bd)
                    }
                };
                if better {
                    best = Some((width, dist, c));
                }
            }
            let Some((_, _, c)) = best else {
                break;
            };
            insert_sorted(&mut grid, c);
            out.push((c, method));
            added += 1;
        }
    }
    out
}

/// The finest spacing of the sorted velocities `v` (cm/s), `None` with fewer than two.
pub fn finest_spacing(v: &[f64]) -> Option<f64> {
    v.windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .min_by(f64::total_cmp)
}

/// A short decimal near the middle of the part (x2, y2) of the gap (x, y), inside that
/// part and at least `min_spacing` from both ends of the gap, or `None` if there is
/// none.
fn inside(x: f64, y: f64, x2: f64, y2: f64, min_spacing: f64) -> Option<f64> {
    if y - x < 2.0 * min_spacing {
        return None;
    }
    let mid = 0.5 * (x2 + y2);
    let mut step = nice_step((y2 - x2) / 10.0);
    while step >= 1e-3 {
        let c = round_to(mid, step);
        if c - x >= min_spacing && y - c >= min_spacing && c >= x2 && c <= y2 {
            return Some(c);
        }
        step /= 10.0;
    }
    None
}

/// The largest of 1, 2, 5 times a power of ten that is at most `x` (x > 0).
fn nice_step(x: f64) -> f64 {
    let p = 10f64.powi(x.log10().floor() as i32);
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&s| s <= x * (1.0 + 1e-12))
        .unwrap_or(p)
}

/// `x` rounded to a multiple of `step` (a nice step), as the short decimal it is.
fn round_to(x: f64, step: f64) -> f64 {
    let v = (x / step).round() * step;
    // Through its decimal text, so that 0.1 * 53 reads 5.3.
    format!("{v:.6}").parse().unwrap_or(v)
}

fn insert_sorted(grid: &mut Vec<f64>, v: f64) {
    let i = grid.partition_point(|&g| g < v);
    grid.insert(i, v);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(points: usize) -> RefineOptions {
        RefineOptions {
            points,
            ..RefineOptions::default()
        }
    }

    #[test]
    fn the_demo_gap_is_filled_from_the_widest_gap_towards_the_estimate() {
        let grid = [100.0, 300.0, 350.0, 400.0, 500.0, 700.0, 1000.0];
        let m = CriticalMethod::SecondLargestPeak;
        let got = propose(&grid, &[(m, 400.0, 700.0, 577.0)], &opts(3));
        assert_eq!(got, [(600.0, m), (550.0, m), (650.0, m)]);
        // Deterministic, whatever the order of the grid.
        let mut shuffled = grid.to_vec();
        shuffled.reverse();
        assert_eq!(
            propose(&shuffled, &[(m, 400.0, 700.0, 577.0)], &opts(3)),
            got
        );
        // A second criterion sees the first's velocities.
        let a = CriticalMethod::AverageMassPeak;
        let both = propose(
            &grid,
            &[(m, 400.0, 700.0, 577.0), (a, 400.0, 700.0, 505.0)],
            &opts(3),
        );
        let second: Vec<f64> = both[3..].iter().map(|(v, _)| *v).collect();
        assert_eq!(second, [450.0, 525.0, 475.0]);
    }

    #[test]
    fn no_velocity_comes_closer_than_the_minimum_spacing() {
        let m = CriticalMethod::LargestInflection;
        let got = propose(
            &[100.0, 103.0, 106.0],
            &[(m, 100.0, 106.0, 103.0)],
            &opts(5),
        );
        assert!(got.is_empty(), "{got:?}");
        let got = propose(&[100.0, 105.0], &[(m, 100.0, 105.0, 102.0)], &opts(5));
        assert_eq!(got.len(), 1, "{got:?}");
        let v = got[0].0;
        assert!(v - 100.0 >= 2.0 && 105.0 - v >= 2.0, "{v}");
        // Rounding keeps short decimals.
        let got = propose(&[10.0, 13.0], &[(m, 10.0, 13.0, 11.0)], &opts(1));
        assert!(got.is_empty(), "3 cm/s is below twice the spacing: {got:?}");
        let got = propose(&[10.0, 14.3], &[(m, 10.0, 14.3, 11.0)], &opts(1));
        assert_eq!(got[0].0.to_string(), "12.2", "{got:?}");
    }

    #[test]
    fn a_peak_at_the_edge_is_looked_for_one_step_beyond() {
        let grid = [100.0, 200.0, 400.0];
        let b = GridBracket {
            extremum: 400.0,
            lo: 200.0,
            hi: 400.0,
            edge: Some(Edge::High),
        };
        let state = CriterionState {
            method: CriticalMethod::SecondLargestPeak,
            estimate: Err(Missing::NoCriticalPoint),
            bracket: Some(b),
        };
        let Need::Refine { lo, hi, centre } = need(&state, &opts(2), 1.0) else {
            panic!("should refine")
        };
        assert_eq!((lo, hi, centre), (200.0, 800.0, 400.0));
        let got = propose(&grid, &[(state.method, lo, hi, centre)], &opts(2));
        assert_eq!(got[0].0, 800.0, "{got:?}");
        assert_eq!(got[1].0, 600.0, "{got:?}");
    }

    #[test]
    fn a_criterion_below_the_target_error_is_done() {
        let grid: Vec<CriticalRun> = (1..=9)
            .flat_map(|i| {
                let v0 = 100.0 * i as f64;
                (0..3).map(move |s| CriticalRun {
                    v0,
                    m_max: 0.0,
                    m_2nd: 1.0 - ((v0 - 437.0) / 300.0).powi(2) + 0.01 * f64::from(s),
                    m2_over_m1: 0.0,
                    refined: false,
                })
            })
            .collect();
        let lo = LocateOptions::default();
        let m = CriticalMethod::SecondLargestPeak;
        let state = CriterionState {
            method: m,
            estimate: critical_point(&grid, 90.0, m, &lo).map_err(Missing::from),
            bracket: critical_bracket(&grid, m, &lo),
        };
        let err = state.estimate.as_ref().unwrap().v0_c_err;
        let target = RefineOptions {
            target_err: Some(err + 1.0),
            ..opts(3)
        };
        assert_eq!(need(&state, &target, 1.0), Need::Done { err });
        let tight = RefineOptions {
            target_err: Some(err / 2.0),
            ..opts(3)
        };
        assert!(matches!(need(&state, &tight, 1.0), Need::Refine { .. }));
        // The bracket (300-500) and, on the sweep's own grid, the bracket's width
        // (in ln v0) centred on the estimate; on a v_n axis the interval is scaled.
        let v0_c = state.estimate.as_ref().unwrap().v0_c;
        let half = (500.0f64 / 300.0).ln() * 0.5;
        let Need::Refine { lo: a, hi: b, .. } = need(&state, &tight, 0.5) else {
            panic!()
        };
        assert_eq!(a, 150.0);
        assert!((b - 0.5 * v0_c * half.exp()).abs() < 1e-9, "{b} {v0_c}");
        assert!(b > 250.0);
    }

    /// The interval is the part of a gap that lies inside it: a window ending between
    /// grid points takes the middle of its part of the gap.
    #[test]
    fn an_interval_inside_a_gap_takes_its_part() {
        let m = CriticalMethod::SecondLargestPeak;
        let got = propose(
            &[400.0, 500.0, 700.0],
            &[(m, 450.0, 640.0, 560.0)],
            &opts(2),
        );
        assert_eq!(got, [(570.0, m), (535.0, m)], "{got:?}");
    }
}
