//! Partitions of a campaign's jobs into shards, `K/N` (1 <= K <= N). `run --shard K/N`
//! and `shatter slurm` use [`balanced_shards`]: the jobs, costliest first, each go to
//! the shard with the least expected cost so far (the longest-processing-time rule),
//! with a job's cost taken as (R / a)^3 (the polygon count grows as R^2, the duration
//! of the impact as R). It depends only on the expanded campaign, so every process
//! that expands the same spec agrees on it. [`Shard::of_key`] is the plain partition
//! by key hash, for sets of jobs that are not one campaign.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fmt;
use std::str::FromStr;

use super::Job;

use thiserror::Error;

/// One shard of a partition: shard `index` (1-based) of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, 1..=count.
    pub index: u32,
    /// How many shards.
    pub count: u32,
}

/// Why a `K/N` shard could not be parsed.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ShardParseError {
    /// Not of the form `K/N`.
    #[error("expected K/N (e.g. 2/8), got {0:?}")]
    Format(String),
    /// K or N is not a positive integer.
    #[error("{what} in {input:?} is not a positive integer")]
    NotANumber {
        /// `K` or `N`.
        what: &'static str,
        /// The whole input.
        input: String,
    },
    /// N is zero.
    #[error("the number of shards must be at least 1, got {0}")]
    ZeroCount(u32),
    /// K is outside 1..=N.
    #[error("shard index must be between 1 and {count}, got {index}")]
    IndexOutOfRange {
        /// K.
        index: u32,
        /// N.
        count: u32,
    },
}

impl Shard {
    /// The whole set (one shard).
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// The shard (1-based) that a job key belongs to in a partition into `count` shards.
    pub fn of_key(key: &str, count: u32) -> u32 {
        let hash = blake3::hash(key.as_bytes());
        let mut first = [0u8; 8];
        first.copy_from_slice(&hash.as_bytes()[..8]);
        let h = u64::from_le_bytes(first);
        1 + (h % u64::from(count.max(1))) as u32
    }

    /// Whether the job with this key belongs to this shard.
    pub fn contains(&self, key: &str) -> bool {
        Shard::of_key(key, self.count) == self.index
    }
}

/// The shard (1-based) of each of `jobs` in a partition into `count` shards balanced
/// by expected cost (see the module docs). Ties go by job key, then to the lowest
/// shard, so the result is the same on every machine.
pub fn balanced_shards(jobs: &[Job], count: u32) -> Vec<u32> {
    let count = count.max(1);
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    let cost: Vec<f64> = jobs.iter().map(job_cost).collect();
    order.sort_by(|&a, &b| {
        cost[b]
            .total_cmp(&cost[a])
            .then_with(|| jobs[a].key.cmp(&jobs[b].key))
    });
    // (load, shard) in a min-heap; loads are non-negative, so their bits order them.
    let mut heap: BinaryHeap<Reverse<(u64, u32)>> =
        (1..=count).map(|k| Reverse((0f64.to_bits(), k))).collect();
    let mut shard = vec![0; jobs.len()];
    for i in order {
        let Some(Reverse((load, k))) = heap.pop() else {
            break;
        };
        shard[i] = k;
        heap.push(Reverse(((f64::from_bits(load) + cost[i]).to_bits(), k)));
    }
    shard
}

/// The shard of each job of a campaign: its spec's own jobs (round 0) balanced by
/// [`balanced_shards`] as if there were no others, then the jobs of each refinement
/// round balanced among themselves. So refining a campaign leaves every earlier job in
/// the shard it had (a shard database from the earlier array already holds it), and
/// spreads each round's new jobs over all shards.
pub fn campaign_shards(jobs: &[Job], count: u32) -> Vec<u32> {
    let mut shard = vec![0; jobs.len()];
    let mut rounds: Vec<u32> = jobs.iter().map(|j| j.round).collect();
    rounds.sort_unstable();
    rounds.dedup();
    for round in rounds {
        let idx: Vec<usize> = (0..jobs.len())
            .filter(|&i| jobs[i].round == round)
            .collect();
        let part: Vec<Job> = idx.iter().map(|&i| jobs[i].clone()).collect();
        for (&i, k) in idx.iter().zip(balanced_shards(&part, count)) {
            shard[i] = k;
        }
    }
    shard
}

/// The expected cost of a job, in units of one polygon-radius cubed: (R / a)^3.
pub fn job_cost(job: &Job) -> f64 {
    (job.params.radius / job.params.lattice.polygon_size).powi(3)
}

impl FromStr for Shard {
    type Err = ShardParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| ShardParseError::Format(s.to_string()))?;
        let num = |x: &str, what| {
            x.trim()
                .parse::<u32>()
                .map_err(|_| ShardParseError::NotANumber {
                    what,
                    input: s.to_string(),
                })
        };
        let index = num(k, "K")?;
        let count = num(n, "N")?;
        if count == 0 {
            return Err(ShardParseError::ZeroCount(count));
        }
        if index == 0 || index > count {
            return Err(ShardParseError::IndexOutOfRange { index, count });
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod balance_tests {
    use super::*;
    use crate::campaign::{Campaign, Spec};

    #[test]
    fn shards_of_a_mixed_campaign_have_about_equal_cost() {
        let text = "name = \"b\"\n[sweep]\nradius = [5.0, 10.0, 20.0]\nv0 = [100.0, 200.0, 300.0, 400.0, 500.0]\ntheta = [90.0]\nseeds = 3\n";
        let spec = Spec::parse(text, std::path::Path::new("b.toml")).unwrap();
        let c = Campaign::new("b.toml".into(), spec).unwrap();
        let shards = balanced_shards(&c.jobs, 4);
        assert_eq!(shards, balanced_shards(&c.jobs, 4), "deterministic");
        let mut load = [0.0; 4];
        let mut jobs = [0; 4];
        for (j, &k) in c.jobs.iter().zip(&shards) {
            load[k as usize - 1] += job_cost(j);
            jobs[k as usize - 1] += 1;
        }
        let (lo, hi) = load
            .iter()
            .fold((f64::MAX, 0.0f64), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        // 15 jobs of cost 8000 dominate: the shards get 4, 4, 4 and 3 of them, and
        // the 1000s and 125s fill the gaps (the total is 136 875).
        assert!(hi / lo < 1.1, "{load:?}");
        assert_eq!(jobs.iter().sum::<usize>(), 45);
        assert!(shards.iter().all(|&k| (1..=4).contains(&k)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_table() {
        let ok: &[(&str, u32, u32)] = &[
            ("1/1", 1, 1),
            ("2/8", 2, 8),
            ("8/8", 8, 8),
            (" 3 / 4", 3, 4),
        ];
        for &(s, k, n) in ok {
            assert_eq!(s.parse::<Shard>(), Ok(Shard { index: k, count: n }), "{s}");
        }
        let bad: &[(&str, &str)] = &[
            ("", "expected K/N"),
            ("3", "expected K/N"),
            ("a/4", "K in \"a/4\" is not a positive integer"),
            ("1/b", "N in \"1/b\" is not a positive integer"),
            ("-1/4", "K in"),
            ("1/0", "at least 1"),
            ("0/4", "between 1 and 4, got 0"),
            ("5/4", "between 1 and 4, got 5"),
            ("1/2/3", "N in"),
        ];
        for &(s, want) in bad {
            let e = s.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains(want), "{s:?}: {e:?} lacks {want:?}");
        }
    }

    #[test]
    fn real_job_keys_in_exactly_one_shard_for_n_1_to_8() {
        // The keys of an actual campaign (hex blake3), not synthetic strings.
        let text = "name = \"p\"\n[sweep]\nradius = [3, 4]\nv0 = [100, 200, 300]\ntheta = [45, 90]\nseeds = 5\n";
        let spec = crate::campaign::Spec::parse(text, std::path::Path::new("p.toml")).unwrap();
        let c = crate::campaign::Campaign::new("p.toml".into(), spec).unwrap();
        assert_eq!(c.jobs.len(), 60);
        for n in 1u32..=8 {
            let mut union: Vec<&str> = Vec::new();
            for k in 1..=n {
                let shard = Shard { index: k, count: n };
                union.extend(
                    c.jobs
                        .iter()
                        .filter(|j| shard.contains(&j.key))
                        .map(|j| j.key.as_str()),
                );
            }
            let mut all: Vec<&str> = c.jobs.iter().map(|j| j.key.as_str()).collect();
            union.sort_unstable();
            all.sort_unstable();
            assert_eq!(
                union, all,
                "N = {n}: the shards' union is every key, each once"
            );
        }
    }

    #[test]
    fn display_round_trips() {
        for s in ["1/1", "2/8", "17/20"] {
            assert_eq!(s.parse::<Shard>().unwrap().to_string(), s);
        }
    }

    #[test]
    fn assignment_is_pinned() {
        // These values must never change: shards written by one version of shatter are
        // merged by another. (Checked by hand: blake3("a") starts 17762fddd969a453, and
        // 0x53a469d9dd2f7617 mod 2 = 1, mod 7 = 4.)
        let table: &[(&str, u32, u32)] =
            &[("a", 2, 2), ("a", 7, 5), ("job", 3, 3), ("0123abcd", 5, 5)];
        for &(key, n, want) in table {
            assert_eq!(Shard::of_key(key, n), want, "{key} in {n}");
        }
    }

    #[test]
    fn every_key_in_exactly_one_shard_and_balanced() {
        let keys: Vec<String> = (0..4000).map(|i| format!("key-{i}")).collect();
        for n in 1u32..=8 {
            let mut sizes = vec![0usize; n as usize];
            for key in &keys {
                let hits: Vec<u32> = (1..=n)
                    .filter(|&k| Shard { index: k, count: n }.contains(key))
                    .collect();
                assert_eq!(hits.len(), 1, "{key} in {hits:?} of {n}");
                sizes[hits[0] as usize - 1] += 1;
            }
            let expect = keys.len() / n as usize;
            for s in sizes {
                assert!(s.abs_diff(expect) < expect / 5 + 10, "{n}: {s} vs {expect}");
            }
        }
    }
}
