//! What the pages derive from stored numbers with the library's estimators and
//! pictures: seed means per grid point, the critical point by the three criteria
//! (with bootstrap errors), the log-binned fragment-mass histogram, and the crack
//! picture of one run (the disc rebuilt from its parameters, the stored broken beams
//! drawn on it). This is the one file of `serve` that calls into [`crate::analysis`]
//! and [`crate::report`], so that those calls can follow a restructuring of either in
//! one place.

use crate::analysis::powerlaw::{log_histogram, pool_without_largest};
use crate::analysis::{critical_point, CriticalMethod, CriticalRun, LocateOptions, Summary};
use crate::sim::{Break, Params};
use crate::store::dashboard::RunPoint;

/// Bootstrap replicates of each critical-point estimate on the page (the report's
/// default).
pub const CRITICAL_BOOTSTRAP: usize = 200;

/// Most velocities drawn on one mass histogram (spread over the grid, first and last
/// kept), as in the report.
pub const MAX_HISTOGRAMS: usize = 8;

/// Mean and standard error of the mean over the seeds of one grid point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Standard error; `None` for a single run.
    pub se: Option<f64>,
}

/// The seed means at one grid point (R, theta, v0).
#[derive(Debug, Clone, PartialEq)]
pub struct PointSummary {
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Normal speed v_n (cm/s), mean over the runs.
    pub vn: f64,
    /// Finished runs (seeds).
    pub runs: usize,
    /// m_max / m_tot.
    pub m_max: Stat,
    /// m_2nd / m_tot.
    pub m_2nd: Stat,
    /// (M2/M1) / m_tot.
    pub m_avg: Stat,
    /// N_f.
    pub n_fragments: Stat,
    /// Damage ratio d.
    pub damage: Stat,
}

/// One criterion's critical point, or why it could not be located.
#[derive(Debug, Clone, PartialEq)]
pub struct CriticalEstimate {
    /// The criterion, as named in `fits.json` (`m2nd_peak`, `m2_m1_peak`,
    /// `mmax_inflection`).
    pub method: &'static str,
    /// (v0_c, its error, v_n_c, its error) in cm/s; an error NaN where a grid point
    /// has a single seed; or the reason there is none.
    pub value: Result<[f64; 4], String>,
}

/// One bin of a log-binned mass histogram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassBin {
    /// Geometric centre of the bin (g).
    pub center: f64,
    /// F(m): count / (n * width) (1/g).
    pub density: f64,
    /// Fragments in the bin.
    pub count: usize,
}

/// The fragment-mass histogram at one v0 of a (R, theta) group.
#[derive(Debug, Clone, PartialEq)]
pub struct MassHistogram {
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Runs pooled.
    pub runs: usize,
    /// The non-empty bins.
    pub bins: Vec<MassBin>,
}

/// Everything the campaign page shows of one (R, theta).
#[derive(Debug, Clone, PartialEq)]
pub struct GroupEstimates {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Typical polygon mass m_tot / N_polygons, mean over the runs (g).
    pub unit_mass: f64,
    /// Seed means per v0, ascending.
    pub points: Vec<PointSummary>,
    /// The critical point by each criterion.
    pub critical: Vec<CriticalEstimate>,
    /// Mass histograms of up to [`MAX_HISTOGRAMS`] velocities.
    pub histograms: Vec<MassHistogram>,
}

fn stat(values: &[f64]) -> Stat {
    match Summary::of(values) {
        Some(s) => Stat {
            mean: s.mean,
            se: s.std_err,
        },
        None => Stat {
            mean: f64::NAN,
            se: None,
        },
    }
}

/// Up to `k` items spread evenly over `items`, the first and last kept.
fn spread<T: Clone>(items: &[T], k: usize) -> Vec<T> {
    if items.len() <= k || k < 2 {
        return items.to_vec();
    }
    let mut idx: Vec<usize> = (0..k)
        .map(|j| (j as f64 * (items.len() - 1) as f64 / (k - 1) as f64).round() as usize)
        .collect();
    idx.dedup();
    idx.into_iter().map(|i| items[i].clone()).collect()
}

/// The estimates of every (R, theta) of `runs` (ordered by R, theta descending, v0,
/// seed, as [`crate::store::Store::campaign_runs`] returns them); `masses(key)` gives
/// the fragment masses of a run (g), if stored.
pub fn group_estimates<'a>(
    runs: &[RunPoint],
    masses: impl Fn(&str) -> Option<&'a [f64]>,
) -> Vec<GroupEstimates> {
    runs.chunk_by(|a, b| a.radius == b.radius && a.theta == b.theta)
        .map(|group| {
            let levels: Vec<&[RunPoint]> = group.chunk_by(|a, b| a.v0 == b.v0).collect();
            let unit_mass = group
                .iter()
                .map(|r| r.m_total / r.n_polygons.max(1) as f64)
                .sum::<f64>()
                / group.len() as f64;
            let points = levels
                .iter()
                .map(|at| {
                    let of =
                        |f: fn(&RunPoint) -> f64| stat(&at.iter().map(f).collect::<Vec<f64>>());
                    PointSummary {
                        v0: at[0].v0,
                        vn: of(|r| r.vn).mean,
                        runs: at.len(),
                        m_max: of(|r| r.m_max / r.m_total),
                        m_2nd: of(|r| r.m_2nd / r.m_total),
                        m_avg: of(|r| r.m_avg / r.m_total),
                        n_fragments: of(|r| r.n_fragments as f64),
                        damage: of(|r| r.damage_ratio),
                    }
                })
                .collect();
            let crit_runs: Vec<CriticalRun> = group
                .iter()
                .map(|r| CriticalRun {
                    v0: r.v0,
                    m_max: r.m_max / r.m_total,
                    m_2nd: r.m_2nd / r.m_total,
                    m2_over_m1: r.m_avg / r.m_total,
                    refined: false,
                })
                .collect();
            let opts = LocateOptions {
                bootstrap: CRITICAL_BOOTSTRAP,
                ..LocateOptions::default()
            };
            let theta = group[0].theta;
            let critical = CriticalMethod::ALL
                .iter()
                .map(|&m| CriticalEstimate {
                    method: m.name(),
                    value: critical_point(&crit_runs, theta, m, &opts)
                        .map(|c| [c.v0_c, c.v0_c_err, c.vn_c, c.vn_c_err])
                        .map_err(|e| e.to_string()),
                })
                .collect();
            let lo = 0.5 * unit_mass;
            let histograms = spread(&levels, MAX_HISTOGRAMS)
                .iter()
                .map(|at| {
                    let per_run: Vec<Vec<f64>> = at
                        .iter()
                        .filter_map(|r| masses(&r.key).map(<[f64]>::to_vec))
                        .collect();
                    let pooled = pool_without_largest(&per_run);
                    let bins = log_histogram(&pooled, lo, 5.0)
                        .map(|bins| {
                            bins.iter()
                                .filter(|b| b.count > 0)
                                .map(|b| MassBin {
                                    center: b.center,
                                    density: b.density,
                                    count: b.count,
                                })
                                .collect()
                        })
                        .unwrap_or_default();
                    MassHistogram {
                        v0: at[0].v0,
                        runs: per_run.len(),
                        bins,
                    }
                })
                .collect();
            GroupEstimates {
                radius: group[0].radius,
                theta,
                unit_mass,
                points,
                critical,
                histograms,
            }
        })
        .collect()
}

/// The crack picture (SVG) of a stored run: its disc rebuilt from `params`, every
/// polygon at its initial place coloured by the fragment it ends in, the `breaks`
/// drawn black. Refused (with the reason) where the rebuilt disc is not the stored
/// one: another polygon count than `n_polygons`, or a broken beam that is not a beam
/// of the disc.
pub fn crack_picture(params: &Params, n_polygons: i64, breaks: &[Break]) -> Result<String, String> {
    crate::report::pictures::stored_run(params, n_polygons, breaks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Disc;

    fn run(key: &str, theta: f64, v0: f64, seed: i64, m_2nd: f64) -> RunPoint {
        RunPoint {
            key: key.into(),
            radius: 4.0,
            theta,
            v0,
            vn: v0 * theta.to_radians().sin(),
            seed,
            n_polygons: 50,
            m_total: 100.0,
            m_max: 100.0 - v0 / 10.0,
            m_2nd,
            m_avg: m_2nd / 2.0,
            n_fragments: (v0 / 10.0) as i64,
            damage_ratio: v0 / 1000.0,
        }
    }

    #[test]
    fn groups_points_and_critical_points() {
        // A bump of m_2nd at v0 = 400, symmetric in ln v0 (the axis of the fit), over
        // five velocities, two seeds; one run at 60 deg.
        let mut runs = Vec::new();
        for (k, v0) in [100.0, 200.0, 400.0, 800.0, 1600.0].iter().enumerate() {
            let bump = 20.0 - 5.0 * (k as f64 - 2.0).powi(2);
            for seed in 1..=2 {
                runs.push(run(
                    &format!("{k}{seed}"),
                    90.0,
                    *v0,
                    seed,
                    bump + seed as f64,
                ));
            }
        }
        runs.push(run("x", 60.0, 100.0, 1, 3.0));
        let masses = [10.0, 4.0, 2.0, 1.5, 1.0];
        let g = group_estimates(&runs, |_| Some(&masses[..]));
        assert_eq!(g.len(), 2);
        assert_eq!((g[0].theta, g[1].theta), (90.0, 60.0));
        assert_eq!(g[0].points.len(), 5);
        let p = &g[0].points[2];
        assert_eq!((p.v0, p.runs), (400.0, 2));
        assert!((p.m_2nd.mean - 0.215).abs() < 1e-12, "{:?}", p.m_2nd);
        assert!((p.m_2nd.se.unwrap() - 0.005).abs() < 1e-12);
        assert_eq!(g[1].points[0].m_2nd.se, None);
        let peak = &g[0].critical[0];
        assert_eq!(peak.method, "m2nd_peak");
        let v = peak.value.as_ref().unwrap();
        assert!((v[0] - 400.0).abs() < 1e-6, "{v:?}");
        assert!(v[1].is_finite() && v[1] >= 0.0, "{v:?}");
        assert_eq!(v[2], v[0], "v_n = v0 at 90 deg");
        // One velocity at 60 deg: no critical point, with the reason.
        assert!(g[1].critical.iter().all(|c| c.value.is_err()));
        // The histogram pools all but each run's largest fragment.
        let h = &g[0].histograms[0];
        assert_eq!((h.v0, h.runs), (100.0, 2));
        assert_eq!(h.bins.iter().map(|b| b.count).sum::<usize>(), 8);
        assert!(h.bins.iter().all(|b| b.density > 0.0));
    }

    #[test]
    fn histograms_are_spread_over_the_velocities() {
        let runs: Vec<RunPoint> = (1..=20)
            .map(|k| run(&k.to_string(), 90.0, 50.0 * k as f64, 1, 1.0))
            .collect();
        let g = group_estimates(&runs, |_| None);
        let v: Vec<f64> = g[0].histograms.iter().map(|h| h.v0).collect();
        assert_eq!(v.len(), MAX_HISTOGRAMS);
        assert_eq!((v[0], v[v.len() - 1]), (50.0, 1000.0));
        assert!(g[0]
            .histograms
            .iter()
            .all(|h| h.bins.is_empty() && h.runs == 0));
    }

    #[test]
    fn crack_picture_checks_the_disc() {
        let p = Params {
            radius: 3.0,
            ..Params::default()
        };
        let disc = Disc::build(&p).unwrap();
        let n = disc.polygons.len() as i64;
        let beam = &disc.beams[0];
        let breaks = vec![Break {
            beam: 0,
            i: beam.i,
            j: beam.j,
            t: 1e-4,
            step: 3,
        }];
        let svg = crack_picture(&p, n, &breaks).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("1 broken beam, N_f = "),
            "{svg}"
        );
        assert!(crack_picture(&p, n + 1, &breaks)
            .unwrap_err()
            .contains("polygons"));
        let mut bad = breaks.clone();
        bad[0].i = beam.j;
        bad[0].j = beam.i + beam.j + 1;
        assert!(crack_picture(&p, n, &bad)
            .unwrap_err()
            .contains("not a beam"));
    }
}
