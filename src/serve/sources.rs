//! The databases one server reads: one file, or a folder of them, the shard
//! databases that the tasks of a Slurm array write (`shatter slurm`:
//! `DIR/shards/k.sqlite`), listed again at every request so that the shards of tasks
//! that start later are seen. Every shard registers the whole campaign and runs its
//! own part of it, so over several databases a job's state is the most advanced one
//! it has in any of them (done, then running, then failed, then pending), and its
//! results come from the database where it is done.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use crate::store::dashboard::{CampaignJob, FailedJob, RunPoint, RunningJob, Throughput};
use crate::store::read::LookupError;
use crate::store::{CampaignCounts, Store, StoreError};

/// One database file or a folder of them, with a read-only connection to each.
pub struct Sources {
    path: PathBuf,
    folder: bool,
    stores: Vec<Store>,
}

/// How far a job has got: the larger wins when databases disagree.
fn rank(status: &str) -> u8 {
    match status {
        "done" => 3,
        "running" => 2,
        "failed" => 1,
        _ => 0,
    }
}

impl Sources {
    /// Opens `path` read-only: a database file (an error if it does not exist or is
    /// not a shatter database), or a folder, whose `*.sqlite` files are opened now
    /// and at every [`refresh`](Sources::refresh).
    pub fn open(path: &Path) -> Result<Sources, StoreError> {
        let folder = path.is_dir();
        let mut s = Sources {
            path: path.to_path_buf(),
            folder,
            stores: Vec::new(),
        };
        if folder {
            s.refresh();
        } else {
            s.stores.push(Store::open_read_only(path)?);
        }
        Ok(s)
    }

    /// The `*.sqlite` files of the folder, by name.
    fn listed(&self) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&self.path)
            .map(|d| {
                d.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|e| e == "sqlite") && p.is_file())
                    .collect()
            })
            .unwrap_or_default();
        files.sort();
        files
    }

    /// Opens the folder's databases that are not open yet (a file that cannot be
    /// opened yet, e.g. one being created, is tried again next time).
    pub fn refresh(&mut self) {
        if !self.folder {
            return;
        }
        for p in self.listed() {
            if self.stores.iter().any(|s| s.path() == p) {
                continue;
            }
            match Store::open_read_only(&p) {
                Ok(s) => self.stores.push(s),
                Err(e) => tracing::debug!("{e}"),
            }
        }
        self.stores.sort_by(|a, b| a.path().cmp(b.path()));
    }

    /// The file or folder, for the pages.
    pub fn label(&self) -> String {
        let p = self.path.display().to_string();
        if self.folder {
            let n = self.stores.len();
            format!("{p} ({n} database{})", if n == 1 { "" } else { "s" })
        } else {
            p
        }
    }

    /// Notes on how the databases were opened (e.g. as immutable).
    pub fn notes(&self) -> Vec<String> {
        self.stores
            .iter()
            .filter_map(|s| s.note().map(str::to_string))
            .collect()
    }

    fn single(&self) -> Option<&Store> {
        match self.stores.as_slice() {
            [s] if !self.folder => Some(s),
            _ => None,
        }
    }

    /// The current UTC time (`YYYY-MM-DDTHH:MM:SSZ`).
    pub fn now_utc(&self) -> Result<String, StoreError> {
        match self.stores.first() {
            Some(s) => s.now_utc(),
            None => Ok(String::new()),
        }
    }

    /// Whether any database has campaign `name`.
    pub fn has_campaign(&self, name: &str) -> Result<bool, StoreError> {
        for s in &self.stores {
            if s.has_campaign(name)? {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// The jobs of campaign `name` with their most advanced state over the
    /// databases, ordered as [`Store::campaign_jobs`].
    pub fn campaign_jobs(&self, name: &str) -> Result<Vec<CampaignJob>, StoreError> {
        if let Some(s) = self.single() {
            return s.campaign_jobs(name);
        }
        let mut by_key: BTreeMap<String, CampaignJob> = BTreeMap::new();
        for s in &self.stores {
            for j in s.campaign_jobs(name)? {
                match by_key.get_mut(&j.key) {
                    Some(old) if rank(&old.status) >= rank(&j.status) => {}
                    Some(old) => *old = j,
                    None => {
                        by_key.insert(j.key.clone(), j);
                    }
                }
            }
        }
        let mut jobs: Vec<CampaignJob> = by_key.into_values().collect();
        jobs.sort_by(|a, b| {
            a.radius
                .total_cmp(&b.radius)
                .then(b.theta.total_cmp(&a.theta))
                .then(a.v0.total_cmp(&b.v0))
                .then(a.seed.cmp(&b.seed))
                .then(a.key.cmp(&b.key))
        });
        Ok(jobs)
    }

    /// Job counts per campaign, by name.
    pub fn counts(&self) -> Result<Vec<CampaignCounts>, StoreError> {
        if let Some(s) = self.single() {
            return s.counts(None);
        }
        let mut out: BTreeMap<String, CampaignCounts> = BTreeMap::new();
        for s in &self.stores {
            for c in s.counts(None)? {
                out.entry(c.name.clone()).or_insert(CampaignCounts {
                    name: c.name,
                    description: c.description,
                    ..CampaignCounts::default()
                });
            }
        }
        for c in out.values_mut() {
            for j in self.campaign_jobs(&c.name)? {
                c.total += 1;
                match j.status.as_str() {
                    "done" => c.done += 1,
                    "running" => c.running += 1,
                    "failed" => c.failed += 1,
                    _ => c.pending += 1,
                }
            }
        }
        Ok(out.into_values().collect())
    }

    /// Throughput of campaign `name` over the last `window_s` seconds, all databases
    /// together.
    pub fn throughput(&self, name: &str, window_s: f64) -> Result<Throughput, StoreError> {
        let mut all = Throughput {
            window_s,
            recent_done: 0,
            span_s: None,
            since_last_s: None,
            mean_wall_s: None,
        };
        let (mut wall_sum, mut wall_n) = (0.0, 0usize);
        for s in &self.stores {
            let t = s.throughput(name, window_s)?;
            all.recent_done += t.recent_done;
            all.span_s = match (all.span_s, t.span_s) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
            all.since_last_s = match (all.since_last_s, t.since_last_s) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            if let Some(w) = t.mean_wall_s {
                let n = s
                    .counts(Some(name))
                    .ok()
                    .and_then(|c| c.first().map(|c| c.done))
                    .unwrap_or(0);
                wall_sum += w * n as f64;
                wall_n += n;
            }
        }
        all.mean_wall_s = (wall_n > 0).then(|| wall_sum / wall_n as f64);
        Ok(all)
    }

    /// The running jobs of campaign `name` (at most `limit`), longest-running first.
    pub fn running_jobs(&self, name: &str, limit: usize) -> Result<Vec<RunningJob>, StoreError> {
        let mut out = Vec::new();
        for s in &self.stores {
            out.extend(s.running_jobs(name, limit)?);
        }
        out.sort_by(|a, b| {
            b.elapsed_s
                .unwrap_or(0.0)
                .total_cmp(&a.elapsed_s.unwrap_or(0.0))
                .then(a.key.cmp(&b.key))
        });
        out.truncate(limit);
        Ok(out)
    }

    /// The failed jobs of campaign `name` (at most `limit`) that no database has done.
    pub fn failed_jobs(&self, name: &str, limit: usize) -> Result<Vec<FailedJob>, StoreError> {
        if let Some(s) = self.single() {
            return s.failed_jobs(name, limit);
        }
        let failed: BTreeSet<String> = self
            .campaign_jobs(name)?
            .into_iter()
            .filter(|j| j.status == "failed")
            .map(|j| j.key)
            .collect();
        let mut out: Vec<FailedJob> = Vec::new();
        for s in &self.stores {
            for f in s.failed_jobs(name, failed.len())? {
                if failed.contains(&f.key) && !out.iter().any(|o| o.key == f.key) {
                    out.push(f);
                }
            }
        }
        out.truncate(limit);
        Ok(out)
    }

    /// The finished runs of campaign `name`, each once, ordered as
    /// [`Store::campaign_runs`].
    pub fn campaign_runs(&self, name: &str) -> Result<Vec<RunPoint>, StoreError> {
        if let Some(s) = self.single() {
            return s.campaign_runs(name);
        }
        let mut by_key: BTreeMap<String, RunPoint> = BTreeMap::new();
        for s in &self.stores {
            for r in s.campaign_runs(name)? {
                by_key.entry(r.key.clone()).or_insert(r);
            }
        }
        let mut runs: Vec<RunPoint> = by_key.into_values().collect();
        runs.sort_by(|a, b| {
            a.radius
                .total_cmp(&b.radius)
                .then(b.theta.total_cmp(&a.theta))
                .then(a.v0.total_cmp(&b.v0))
                .then(a.seed.cmp(&b.seed))
                .then(a.key.cmp(&b.key))
        });
        Ok(runs)
    }

    /// The fragment masses of every finished run of campaign `name`, by key.
    pub fn campaign_masses(&self, name: &str) -> Result<BTreeMap<String, Vec<f64>>, StoreError> {
        let mut out = BTreeMap::new();
        for s in &self.stores {
            for (k, m) in s.campaign_masses(name)? {
                out.entry(k).or_insert(m);
            }
        }
        Ok(out)
    }

    /// The full key of the one job whose key starts with `prefix`, over all the
    /// databases.
    pub fn resolve_key(&self, prefix: &str) -> Result<String, LookupError> {
        let mut found: Vec<String> = Vec::new();
        for s in &self.stores {
            match s.resolve_key(prefix) {
                Ok(k) => found.push(k),
                Err(LookupError::NoSuchKey { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        found.sort();
        found.dedup();
        match found.len() {
            1 => Ok(found.remove(0)),
            0 => Err(LookupError::NoSuchKey {
                prefix: prefix.to_string(),
                path: self.path.display().to_string(),
            }),
            count => Err(LookupError::Ambiguous {
                prefix: prefix.to_string(),
                path: self.path.display().to_string(),
                count,
                examples: found
                    .iter()
                    .take(3)
                    .map(|k| k[..k.len().min(16)].to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            }),
        }
    }

    /// The database where job `key` (a full key) has got furthest.
    pub fn store_of(&self, key: &str) -> Result<Option<&Store>, StoreError> {
        let mut best: Option<(u8, &Store)> = None;
        for s in &self.stores {
            if let Some(st) = s.job_status(key)? {
                let r = rank(&st);
                if best.is_none_or(|(b, _)| r > b) {
                    best = Some((r, s));
                }
            }
        }
        Ok(best.map(|(_, s)| s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::{Campaign, Spec};
    use crate::store::results::fake_result;
    use crate::store::Worker;
    use std::time::Duration;

    /// A campaign of six jobs registered in `db`, with `done` and `failed` of them
    /// finished there (by index) and `running` claimed.
    fn shard(db: &Path, done: &[usize], failed: &[usize], running: &[usize]) -> Campaign {
        let mut s = Store::open(db).unwrap();
        let text =
            "name = \"t\"\n[sweep]\nradius = [4]\nv0 = [100, 200, 300]\ntheta = [90]\nseeds = 2\n";
        let c = Campaign::new("t".into(), Spec::parse(text, Path::new("t.toml")).unwrap()).unwrap();
        s.register(&c).unwrap();
        let me = Worker::current();
        let pick: Vec<String> = done
            .iter()
            .chain(failed)
            .chain(running)
            .map(|&i| c.jobs[i].key.clone())
            .collect();
        let mut cursor = 0;
        let got = s
            .claim(&pick, &mut cursor, pick.len(), &me, Duration::from_secs(60))
            .unwrap();
        assert_eq!(got.len(), pick.len());
        for &i in done {
            let j = &c.jobs[i];
            assert!(s
                .finish_done(&j.key, &fake_result(&j.params), 0.1, &me)
                .unwrap());
        }
        for &i in failed {
            assert!(s.finish_failed(&c.jobs[i].key, "boom", 0.1, &me).unwrap());
        }
        c
    }

    #[test]
    fn a_folder_of_shards_reads_as_one_campaign() {
        let dir = tempfile::tempdir().unwrap();
        let c = shard(&dir.path().join("1.sqlite"), &[0, 1], &[], &[]);
        let mut src = Sources::open(dir.path()).unwrap();
        let counts = src.counts().unwrap();
        assert_eq!(
            (counts[0].total, counts[0].done, counts[0].pending),
            (6, 2, 4)
        );
        // A shard that appears later is read from the next refresh on.
        shard(&dir.path().join("2.sqlite"), &[2], &[3], &[4]);
        std::fs::write(dir.path().join("notes.txt"), "not a database").unwrap();
        src.refresh();
        assert!(src.label().ends_with("(2 databases)"), "{}", src.label());
        let c2 = &src.counts().unwrap()[0];
        assert_eq!(
            (c2.total, c2.done, c2.failed, c2.running, c2.pending),
            (6, 3, 1, 1, 1)
        );
        assert_eq!(src.campaign_runs("t").unwrap().len(), 3);
        assert_eq!(src.campaign_masses("t").unwrap().len(), 3);
        assert_eq!(src.failed_jobs("t", 10).unwrap().len(), 1);
        assert_eq!(src.running_jobs("t", 10).unwrap().len(), 1);
        let t = src.throughput("t", 600.0).unwrap();
        assert_eq!(t.recent_done, 3);
        assert!(src.has_campaign("t").unwrap() && !src.has_campaign("u").unwrap());
        let jobs = src.campaign_jobs("t").unwrap();
        assert_eq!(jobs.iter().filter(|j| j.status == "done").count(), 3);
        // A job done in shard 2 (pending in shard 1) is read from shard 2.
        let key = &c.jobs[2].key;
        assert_eq!(&src.resolve_key(&key[..10]).unwrap(), key);
        let s = src.store_of(key).unwrap().unwrap();
        assert!(s.path().ends_with("2.sqlite"));
        let s = src.store_of(&c.jobs[0].key).unwrap().unwrap();
        assert!(s.path().ends_with("1.sqlite"));
        assert!(src.store_of("nope").unwrap().is_none());
        assert!(matches!(
            src.resolve_key("0000000000000000"),
            Err(LookupError::NoSuchKey { .. })
        ));
    }

    #[test]
    fn a_missing_file_is_an_error_an_empty_folder_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let e = Sources::open(&dir.path().join("none.sqlite"))
            .err()
            .unwrap();
        assert!(e.to_string().contains("no such database"), "{e}");
        let src = Sources::open(dir.path()).unwrap();
        assert!(src.counts().unwrap().is_empty());
        assert_eq!(src.now_utc().unwrap(), "");
    }
}
