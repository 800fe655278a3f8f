//! Seed statistics: the mean and standard error over the seeds of one grid point
//! (R, theta, v0) of each observable the report tabulates, normalised as in the
//! tables (masses by m_tot, the final kinetic energy by E0). Computed once, here, for
//! every grid point of a campaign ([`point_stats`]) or over a chosen set of seeds
//! ([`points_over`]).
//!
//! The sums are compensated (Kahan-Babuska-Neumaier, as SQLite's `SUM` and `AVG`
//! are): the mean, then the sum of squared deviations from it, which stays accurate
//! where a sum of squares would cancel (a plate force of 1e8 dyn with a seed scatter of
//! 1 dyn).

use crate::store::campaign_results::RunRow;

/// Mean and standard error of the mean over the seeds of one grid point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Standard error of the mean (sample sd / sqrt(n)); `None` for a single run.
    pub se: Option<f64>,
}

impl Stat {
    /// From the mean, the sum of squared deviations and the count.
    fn from_moments(mean: f64, ssd: f64, n: usize) -> Stat {
        let se = (n > 1).then(|| (ssd.max(0.0) / (n - 1) as f64 / n as f64).sqrt());
        Stat { mean, se }
    }

    /// The mean and standard error of `values` (NaN mean for none).
    pub fn of(values: &[f64]) -> Stat {
        let n = values.len();
        let mean = compensated_sum(values.iter().copied()) / n as f64;
        let ssd = compensated_sum(values.iter().map(|v| (v - mean) * (v - mean)));
        Stat::from_moments(mean, ssd, n)
    }
}

/// The Kahan-Babuska-Neumaier sum of `values` (the running sum plus the accumulated
/// rounding errors).
fn compensated_sum(values: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut err) = (0.0f64, 0.0f64);
    for r in values {
        let t = sum + r;
        if sum.abs() > r.abs() {
            err += (sum - t) + r;
        } else {
            err += (r - t) + sum;
        }
        sum = t;
    }
    if err.is_finite() {
        sum + err
    } else {
        sum
    }
}

/// The seed averages at one grid point (R, theta, v0).
#[derive(Debug, Clone, PartialEq)]
pub struct PointStats {
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Normal speed v_n (cm/s).
    pub vn: f64,
    /// Finished runs (seeds) averaged.
    pub runs: usize,
    /// Mean specific energy E0/m_tot (erg/g).
    pub specific_energy: f64,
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
    /// e_kinetic_final / e0.
    pub e_kinetic: Stat,
    /// Plate force peak (dyn per cm of thickness).
    pub plate_force: Stat,
    /// The refinement round that added the velocity (0: the spec's own grid).
    pub round: i64,
}

impl PointStats {
    /// The seed statistics of `at`, the runs of one grid point (at least one).
    fn of(at: &[&RunRow]) -> PointStats {
        let stat = |f: fn(&RunRow) -> f64| Stat::of(&at.iter().map(|r| f(r)).collect::<Vec<_>>());
        PointStats {
            radius: at[0].radius,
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
            round: at.iter().map(|r| r.round).max().unwrap_or(0),
        }
    }
}

/// Seed statistics per grid point of `runs` (ordered by R, theta descending, v0, as
/// the store reads them), in that order.
pub fn point_stats(runs: &[RunRow]) -> Vec<PointStats> {
    let all: Vec<&RunRow> = runs.iter().collect();
    grid_chunks(&all).map(PointStats::of).collect()
}

/// Seed statistics per grid point of radius `radius` over the runs of `seeds` only,
/// ordered as [`point_stats`] (theta descending, then v0).
pub fn points_over(runs: &[RunRow], radius: f64, seeds: &[i64]) -> Vec<PointStats> {
    let chosen: Vec<&RunRow> = runs
        .iter()
        .filter(|r| r.radius == radius && seeds.contains(&r.seed))
        .collect();
    grid_chunks(&chosen).map(PointStats::of).collect()
}

/// The runs of `runs` (ordered) split into grid points (R, theta, v0).
fn grid_chunks<'a>(runs: &'a [&'a RunRow]) -> impl Iterator<Item = &'a [&'a RunRow]> {
    runs.chunk_by(|a, b| a.radius == b.radius && a.theta == b.theta && a.v0 == b.v0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_standard_error_does_not_cancel_at_a_large_mean() {
        // 1e8 + 1, + 2, + 3: sd 1, se 1/sqrt 3 (a sum of squares would lose it).
        let s = Stat::of(&[1e8 + 1.0, 1e8 + 2.0, 1e8 + 3.0]);
        assert_eq!(s.mean, 1e8 + 2.0);
        assert!((s.se.unwrap() - 1.0 / 3f64.sqrt()).abs() < 1e-9, "{s:?}");
        assert_eq!(Stat::of(&[4.0]).se, None);
    }

    #[test]
    fn the_compensated_sum_keeps_what_a_plain_sum_loses() {
        // 1 + 1e100 + 1 - 1e100: a plain sum gives 0.
        assert_eq!(compensated_sum([1.0, 1e100, 1.0, -1e100].into_iter()), 2.0);
    }
}
