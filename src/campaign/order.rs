//! The order in which a campaign's jobs are handed to the workers: seed by seed in
//! the order of the spec's `seeds`, so that a campaign stopped early (or run with
//! `--seeds N`) has every sweep point at its first seeds; within one seed, the
//! costliest jobs first (largest disc in polygon sizes, then highest normal velocity,
//! then highest v0), so that the last jobs of a run are short ones and no worker
//! idles long at the end while another finishes a big job.

use std::cmp::Ordering;

use super::Job;

/// Where each seed stands in `seeds` (those not in the list go last): a lookup in
/// O(log n), so that ordering a campaign of many seeds stays O(n log n).
struct SeedRank(Vec<(u64, usize)>);

impl SeedRank {
    fn new(seeds: &[u64]) -> SeedRank {
        let mut v: Vec<(u64, usize)> = seeds.iter().copied().zip(0..).collect();
        // The first listing of a seed wins, as a linear search would find it.
        v.sort_by_key(|&(s, i)| (s, i));
        v.dedup_by_key(|&mut (s, _)| s);
        SeedRank(v)
    }

    fn of(&self, seed: u64) -> usize {
        match self.0.binary_search_by_key(&seed, |&(s, _)| s) {
            Ok(k) => self.0[k].1,
            Err(_) => usize::MAX,
        }
    }
}

/// Cost proxies of a job, largest first: disc radius in polygon sizes, normal
/// velocity (cm/s), v0 (cm/s).
fn cost(job: &Job) -> [f64; 3] {
    let p = &job.params;
    [
        p.radius / p.lattice.polygon_size,
        p.v0 * p.theta.to_radians().sin(),
        p.v0,
    ]
}

/// The jobs in dispatch order (see the module docs); ties keep their sweep order.
pub fn dispatch_order(jobs: &[Job], seeds: &[u64]) -> Vec<Job> {
    dispatch_indices(jobs, seeds, usize::MAX)
        .into_iter()
        .map(|i| jobs[i].clone())
        .collect()
}

/// The indices into `jobs` of the jobs of the first `n_seeds` seeds of `seeds`, in
/// dispatch order (see the module docs); ties keep their sweep order.
pub fn dispatch_indices(jobs: &[Job], seeds: &[u64], n_seeds: usize) -> Vec<usize> {
    let rank = SeedRank::new(seeds);
    // The sort key of every job, computed once.
    let keys: Vec<(usize, [f64; 3])> = jobs
        .iter()
        .map(|j| (rank.of(j.params.seed), cost(j)))
        .collect();
    let mut order: Vec<usize> = (0..jobs.len())
        .filter(|&i| n_seeds >= seeds.len() || keys[i].0 < n_seeds)
        .collect();
    order.sort_by(|&a, &b| {
        let ((ra, ca), (rb, cb)) = (&keys[a], &keys[b]);
        ra.cmp(rb).then_with(|| {
            ca.iter()
                .zip(cb)
                .map(|(x, y)| y.total_cmp(x))
                .find(|o| *o != Ordering::Equal)
                .unwrap_or(Ordering::Equal)
        })
    });
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::{Campaign, Spec};

    fn campaign() -> Campaign {
        let text = r#"
            name = "order"
            [sweep]
            radius = [5.0, 10.0]
            v0 = [100.0, 300.0, 200.0]
            theta = [90.0, 45.0]
            seeds = [7, 3]
        "#;
        let spec = Spec::parse(text, std::path::Path::new("order.toml")).unwrap();
        Campaign::new("order.toml".into(), spec).unwrap()
    }

    #[test]
    fn seed_major_then_costliest_first() {
        let c = campaign();
        let order = dispatch_order(&c.jobs, &c.spec.sweep.seeds);
        assert_eq!(order.len(), c.jobs.len());
        let seeds: Vec<u64> = order.iter().map(|j| j.params.seed).collect();
        let half = order.len() / 2;
        assert!(seeds[..half].iter().all(|&s| s == 7), "{seeds:?}");
        assert!(seeds[half..].iter().all(|&s| s == 3), "{seeds:?}");
        for part in [&order[..half], &order[half..]] {
            for w in part.windows(2) {
                let (a, b) = (cost(&w[0]), cost(&w[1]));
                assert!(a >= b, "{a:?} before {b:?}");
            }
        }
        let first = &order[0].params;
        assert_eq!((first.radius, first.v0, first.theta), (10.0, 300.0, 90.0));
        let last = &order[half - 1].params;
        assert_eq!((last.radius, last.v0, last.theta), (5.0, 100.0, 45.0));
        // Every job exactly once.
        let mut a: Vec<&str> = order.iter().map(|j| j.key.as_str()).collect();
        let mut b: Vec<&str> = c.jobs.iter().map(|j| j.key.as_str()).collect();
        a.sort_unstable();
        b.sort_unstable();
        assert_eq!(a, b);
    }

    #[test]
    fn first_seeds_keeps_whole_seeds() {
        let c = campaign();
        let seeds = &c.spec.sweep.seeds;
        let one = dispatch_indices(&c.jobs, seeds, 1);
        assert_eq!(one.len(), c.jobs.len() / 2);
        assert!(one.iter().all(|&i| c.jobs[i].params.seed == 7));
        assert_eq!(dispatch_indices(&c.jobs, seeds, 2).len(), c.jobs.len());
        assert_eq!(dispatch_indices(&c.jobs, seeds, 9).len(), c.jobs.len());
    }
}
