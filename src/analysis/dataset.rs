//! The dataset of one campaign as the estimators see it: the stored rows
//! ([`CampaignRows`]: the finished runs, their fragments and series summaries, the
//! job counts per grid point) with the seed statistics per grid point, and the ways
//! the runs are grouped: by (R, theta), by velocity within a group, by the seeds that
//! every grid point of a radius has.

use super::seeds::{point_stats, PointStats};
use crate::store::campaign_results::{
    CampaignInfo, CampaignRows, GridStatus, RunFragments, RunRow, SeriesSummary, VersionCount,
};

/// Everything the analysis and the report need of one campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignData {
    /// The campaign.
    pub info: CampaignInfo,
    /// Finished runs, ordered by (R, theta descending, v0, seed).
    pub runs: Vec<RunRow>,
    /// Fragments of each run (parallel to `runs`).
    pub fragments: Vec<RunFragments>,
    /// Time-series summary of each run (parallel to `runs`; `None`: no series stored).
    pub series: Vec<Option<SeriesSummary>>,
    /// Seed statistics per grid point with at least one finished run, ordered as the
    /// runs.
    pub points: Vec<PointStats>,
    /// Job counts per grid point (every point of the campaign), ordered.
    pub grid: Vec<GridStatus>,
    /// Code and model versions of the finished runs.
    pub versions: Vec<VersionCount>,
}

impl CampaignData {
    /// The dataset of the stored `rows`: the seed statistics computed once.
    pub fn new(rows: CampaignRows) -> CampaignData {
        let CampaignRows {
            info,
            runs,
            fragments,
            series,
            grid,
            versions,
        } = rows;
        CampaignData {
            points: point_stats(&runs),
            info,
            runs,
            fragments,
            series,
            grid,
            versions,
        }
    }

    /// Grid points with fewer finished runs than jobs.
    pub fn incomplete(&self) -> impl Iterator<Item = &GridStatus> {
        self.grid.iter().filter(|g| g.done < g.jobs)
    }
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
pub type Levels = Vec<(f64, Vec<usize>)>;

/// The distinct v0 of `idx` (ascending) with the run indices at each.
pub fn by_velocity(runs: &[RunRow], idx: &[usize]) -> Levels {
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

/// The runs of `runs` (ordered) split into grid points (R, theta, v0): index ranges.
pub fn grid_points(runs: &[RunRow]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    while start < runs.len() {
        let r0 = &runs[start];
        let end = start
            + runs[start..]
                .iter()
                .take_while(|r| r.radius == r0.radius && r.theta == r0.theta && r.v0 == r0.v0)
                .count();
        out.push(start..end);
        start = end;
    }
    out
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

/// The distinct values of `values`, ascending.
pub(crate) fn ascending(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The dataset of campaign `name` of a test database (`store::campaign_results::testdb`),
/// read back as the report reads it.
#[cfg(test)]
pub(crate) fn from_test_db(conn: &rusqlite::Connection, name: &str) -> CampaignData {
    use crate::store::campaign_results::{read_campaign, read_grid, read_info};
    let info = read_info(conn, name, "mem").unwrap().unwrap();
    let grid = read_grid(conn, name, None).unwrap();
    CampaignData::new(read_campaign(conn, info, grid, None).unwrap())
}
