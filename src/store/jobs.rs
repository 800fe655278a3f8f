//! Jobs in the store: registering a campaign and its jobs, claiming pending jobs for
//! this process, returning stale claims, and counting states. Every write is one
//! `BEGIN IMMEDIATE` transaction.
//!
//! A claim marks a job `running` with this host, pid and a lease; the lease is renewed
//! while the process lives. A `running` job whose pid on this host is gone, or whose
//! lease has expired, is stale: the next `run` returns it to `pending`.

use std::collections::HashMap;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use rusqlite::{params, OptionalExtension, Transaction};

use super::db::{Store, StoreError};
use crate::campaign::Campaign;

/// SQL expression for "now" as an ISO 8601 UTC timestamp with milliseconds.
pub(crate) const NOW: &str = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

/// Who runs jobs: recorded with each claim (provenance) and used to recognise stale
/// claims.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Worker {
    /// Host name.
    pub host: String,
    /// Process id.
    pub pid: u32,
    /// [`crate::code_version`] of the binary.
    pub code_version: String,
}

impl Worker {
    /// This process.
    pub fn current() -> Worker {
        Worker {
            host: host_name(),
            pid: std::process::id(),
            code_version: crate::code_version(),
        }
    }
}

/// State of a job in the store.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JobState {
    /// Waiting to run.
    Pending,
    /// Claimed by a process.
    Running,
    /// Finished; its results are stored.
    Done,
    /// Panicked or diverged; `error` says why.
    Failed,
}

impl JobState {
    /// The `jobs.status` text.
    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Pending => "pending",
            JobState::Running => "running",
            JobState::Done => "done",
            JobState::Failed => "failed",
        }
    }

    fn parse(s: &str) -> Option<JobState> {
        Some(match s {
            "pending" => JobState::Pending,
            "running" => JobState::Running,
            "done" => JobState::Done,
            "failed" => JobState::Failed,
            _ => return None,
        })
    }
}

/// Job counts of one campaign.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CampaignCounts {
    /// Campaign name.
    pub name: String,
    /// Its description.
    pub description: String,
    /// Number of jobs.
    pub total: usize,
    /// Pending jobs.
    pub pending: usize,
    /// Running jobs.
    pub running: usize,
    /// Done jobs.
    pub done: usize,
    /// Failed jobs.
    pub failed: usize,
}

/// Seconds since the Unix epoch.
pub(crate) fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The host name (for provenance and stale-claim checks).
pub fn host_name() -> String {
    #[cfg(unix)]
    {
        let mut buf = [0u8; 256];
        // SAFETY: the buffer is valid for its length; gethostname NUL-terminates
        // within it on success (we also stop at the buffer end).
        let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
        if rc == 0 {
            let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
            let name = String::from_utf8_lossy(&buf[..end]).to_string();
            if !name.is_empty() {
                return name;
            }
        }
    }
    std::env::var("HOSTNAME").unwrap_or_else(|_| "unknown".into())
}

/// Whether process `pid` on this host is alive (a zombie counts as dead).
pub fn pid_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        return match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
            // The state follows the parenthesised command name.
            Ok(stat) => stat
                .rsplit_once(')')
                .and_then(|(_, rest)| rest.split_whitespace().next())
                .is_some_and(|state| state != "Z" && state != "X"),
            Err(_) => false,
        };
    }
    #[cfg(unix)]
    {
        let Ok(pid) = libc::pid_t::try_from(pid) else {
            return false;
        };
        // SAFETY: signal 0 only checks for existence and permission.
        let rc = unsafe { libc::kill(pid, 0) };
        rc == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        true // cannot tell: the lease decides
    }
}

impl Store {
    /// Registers `campaign`: creates or updates its row, inserts its jobs that the
    /// store lacks (as `pending`) and links exactly its jobs to it. A name already used
    /// with a different model is refused. Returns how many jobs were new.
    pub fn register(&mut self, campaign: &Campaign) -> Result<usize, StoreError> {
        let path = self.path_str();
        let tx = self.conn.transaction()?;
        check_conflict(&tx, campaign, &path)?;
        let spec_json = serde_json::to_string(&campaign.spec).unwrap_or_default();
        tx.execute(
            &format!(
                "INSERT INTO campaigns (name, description, spec_file, spec_json, model_json, created_at, updated_at)
                 VALUES (?1, ?2, ?3, ?4, ?5, {NOW}, {NOW})
                 ON CONFLICT (name) DO UPDATE SET description = ?2, spec_file = ?3,
                     spec_json = ?4, updated_at = {NOW}"
            ),
            params![
                campaign.spec.name,
                campaign.spec.description,
                campaign.file,
                spec_json,
                campaign.model_json
            ],
        )?;
        tx.execute(
            "DELETE FROM campaign_jobs WHERE campaign = ?1",
            [&campaign.spec.name],
        )?;
        let mut new = 0;
        {
            let mut insert_job = tx.prepare(&format!(
                "INSERT OR IGNORE INTO jobs
                     (key, model_version, radius, v0, theta, seed, vn, params_json, created_at)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, {NOW})"
            ))?;
            let mut link = tx.prepare(
                "INSERT INTO campaign_jobs (campaign, key, position) VALUES (?1, ?2, ?3)",
            )?;
            for (i, job) in campaign.jobs.iter().enumerate() {
                let p = &job.params;
                new += insert_job.execute(params![
                    job.key,
                    crate::sim::MODEL_VERSION,
                    p.radius,
                    p.v0,
                    p.theta,
                    p.seed as i64,
                    p.vn(),
                    serde_json::Value::Object(p.to_json()).to_string(),
                ])?;
                link.execute(params![campaign.spec.name, job.key, i as i64])?;
            }
        }
        tx.commit()?;
        Ok(new)
    }

    /// Refuses `campaign` if its name is taken by a different model (read only).
    pub fn check_campaign(&mut self, campaign: &Campaign) -> Result<(), StoreError> {
        let path = self.path_str();
        let tx = self
            .conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Deferred)?;
        check_conflict(&tx, campaign, &path)
    }

    /// The state of each of `keys` that the store has.
    pub fn states(&self, keys: &[String]) -> Result<HashMap<String, JobState>, StoreError> {
        let mut stmt = self
            .conn
            .prepare("SELECT status FROM jobs WHERE key = ?1")?;
        let mut out = HashMap::new();
        for key in keys {
            let s: Option<String> = stmt.query_row([key], |r| r.get(0)).optional()?;
            if let Some(state) = s.as_deref().and_then(JobState::parse) {
                out.insert(key.clone(), state);
            }
        }
        Ok(out)
    }

    /// Returns stale `running` jobs to `pending`: those of dead processes on this
    /// host, and those whose lease has expired. Returns how many.
    pub fn reclaim_stale(&mut self, me: &Worker) -> Result<usize, StoreError> {
        let now = unix_now();
        let tx = self.conn.transaction()?;
        let stale: Vec<(String, i64)> = {
            let mut stmt = tx
                .prepare("SELECT key, host, pid, lease_until FROM jobs WHERE status = 'running'")?;
            let rows = stmt.query_map([], |r| {
                Ok((
                    r.get::<_, String>(0)?,
                    r.get::<_, Option<String>>(1)?,
                    r.get::<_, Option<i64>>(2)?,
                    r.get::<_, Option<f64>>(3)?,
                ))
            })?;
            let mut stale = Vec::new();
            for row in rows {
                let (key, host, pid, lease) = row?;
                let pid = pid.unwrap_or(-1);
                let expired = lease.is_none_or(|t| t < now);
                let dead_here = host.as_deref() == Some(me.host.as_str())
                    && (pid == i64::from(me.pid) || !u32::try_from(pid).is_ok_and(pid_alive));
                if expired || dead_here {
                    stale.push((key, pid));
                }
            }
            stale
        };
        for (key, pid) in &stale {
            tx.execute(
                "UPDATE jobs SET status = 'pending', lease_until = NULL
                 WHERE key = ?1 AND status = 'running' AND pid IS ?2",
                params![key, pid],
            )?;
        }
        tx.commit()?;
        Ok(stale.len())
    }

    /// Returns the `failed` jobs among `keys` to `pending`. Returns how many.
    pub fn retry_failed(&mut self, keys: &[String]) -> Result<usize, StoreError> {
        let tx = self.conn.transaction()?;
        let mut n = 0;
        {
            let mut stmt = tx.prepare(
                "UPDATE jobs SET status = 'pending' WHERE key = ?1 AND status = 'failed'",
            )?;
            for key in keys {
                n += stmt.execute([key])?;
            }
        }
        tx.commit()?;
        Ok(n)
    }

    /// Claims up to `n` pending jobs for `me`, trying `candidates[*cursor..]` in order
    /// and advancing `cursor` past every candidate tried.
    pub fn claim(
        &mut self,
        candidates: &[String],
        cursor: &mut usize,
        n: usize,
        me: &Worker,
        lease: Duration,
    ) -> Result<Vec<String>, StoreError> {
        let until = unix_now() + lease.as_secs_f64();
        let tx = self.conn.transaction()?;
        let mut claimed = Vec::new();
        {
            let mut stmt = tx.prepare_cached(&format!(
                "UPDATE jobs SET status = 'running', host = ?2, pid = ?3, lease_until = ?4,
                     code_version = ?5, started_at = {NOW}, attempts = attempts + 1,
                     error = NULL, finished_at = NULL, wall_seconds = NULL
                 WHERE key = ?1 AND status = 'pending'"
            ))?;
            while claimed.len() < n && *cursor < candidates.len() {
                let key = &candidates[*cursor];
                *cursor += 1;
                if stmt.execute(params![key, me.host, me.pid, until, me.code_version])? == 1 {
                    claimed.push(key.clone());
                }
            }
        }
        tx.commit()?;
        Ok(claimed)
    }

    /// Returns jobs that `me` claimed to `pending` (an interrupted run).
    pub fn release(&mut self, keys: &[String], me: &Worker) -> Result<usize, StoreError> {
        let tx = self.conn.transaction()?;
        let mut n = 0;
        {
            let mut stmt = tx.prepare(
                "UPDATE jobs SET status = 'pending', lease_until = NULL, started_at = NULL
                 WHERE key = ?1 AND status = 'running' AND host = ?2 AND pid = ?3",
            )?;
            for key in keys {
                n += stmt.execute(params![key, me.host, me.pid])?;
            }
        }
        tx.commit()?;
        Ok(n)
    }

    /// Extends the lease of every job `me` holds.
    pub fn renew_leases(&mut self, me: &Worker, lease: Duration) -> Result<usize, StoreError> {
        let until = unix_now() + lease.as_secs_f64();
        let tx = self.conn.transaction()?;
        let n = tx.execute(
            "UPDATE jobs SET lease_until = ?1 WHERE status = 'running' AND host = ?2 AND pid = ?3",
            params![until, me.host, me.pid],
        )?;
        tx.commit()?;
        Ok(n)
    }

    /// Job counts per campaign (all campaigns, or the one named).
    pub fn counts(&self, campaign: Option<&str>) -> Result<Vec<CampaignCounts>, StoreError> {
        let mut stmt = self.conn.prepare(
            "SELECT c.name, c.description, count(j.key),
                    coalesce(sum(j.status = 'pending'), 0), coalesce(sum(j.status = 'running'), 0),
                    coalesce(sum(j.status = 'done'), 0), coalesce(sum(j.status = 'failed'), 0)
             FROM campaigns c
             LEFT JOIN campaign_jobs cj ON cj.campaign = c.name
             LEFT JOIN jobs j ON j.key = cj.key
             WHERE ?1 IS NULL OR c.name = ?1
             GROUP BY c.name ORDER BY c.name",
        )?;
        let rows = stmt.query_map([campaign], |r| {
            let n = |i: usize| r.get::<_, i64>(i).map(|x| x as usize);
            Ok(CampaignCounts {
                name: r.get(0)?,
                description: r.get(1)?,
                total: n(2)?,
                pending: n(3)?,
                running: n(4)?,
                done: n(5)?,
                failed: n(6)?,
            })
        })?;
        let out = rows.collect::<Result<Vec<_>, _>>()?;
        if let (Some(name), true) = (campaign, out.is_empty()) {
            return Err(StoreError::NoSuchCampaign {
                name: name.to_string(),
                path: self.path_str(),
            });
        }
        Ok(out)
    }
}

fn check_conflict(tx: &Transaction, campaign: &Campaign, path: &str) -> Result<(), StoreError> {
    let old: Option<String> = tx
        .query_row(
            "SELECT model_json FROM campaigns WHERE name = ?1",
            [&campaign.spec.name],
            |r| r.get(0),
        )
        .optional()?;
    match old {
        Some(old) if old != campaign.model_json => Err(StoreError::CampaignConflict {
            name: campaign.spec.name.clone(),
            path: path.to_string(),
            detail: first_difference(&old, &campaign.model_json),
        }),
        _ => Ok(()),
    }
}

/// Names the first model key that differs between two `model_json` texts.
fn first_difference(old: &str, new: &str) -> String {
    let parse = |s: &str| match serde_json::from_str::<serde_json::Value>(s) {
        Ok(serde_json::Value::Object(m)) => m,
        _ => serde_json::Map::new(),
    };
    let (a, b) = (parse(old), parse(new));
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    for k in keys {
        let show = |v: Option<&serde_json::Value>| v.map_or("unset".to_string(), |v| v.to_string());
        if a.get(k) != b.get(k) {
            return format!("`{k}`: {} there, {} here", show(a.get(k)), show(b.get(k)));
        }
    }
    "model differs".into()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::{Campaign, Spec};
    use std::path::Path;

    pub(crate) fn campaign(text: &str) -> Campaign {
        let spec = Spec::parse(text, Path::new("t.toml")).unwrap();
        Campaign::new("t.toml".into(), spec).unwrap()
    }

    pub(crate) const SPEC: &str = "name = \"t\"\n[model]\neps_th = 0.007\n[sweep]\nradius = [4]\nv0 = [100, 200]\ntheta = [90]\nseeds = 2\n";

    fn store() -> (tempfile::TempDir, Store) {
        let dir = tempfile::tempdir().unwrap();
        let s = Store::open(&dir.path().join("s.sqlite")).unwrap();
        (dir, s)
    }

    fn other(pid: u32) -> Worker {
        Worker {
            host: "elsewhere".into(),
            pid,
            code_version: "x".into(),
        }
    }

    #[test]
    fn register_is_idempotent_and_extends() {
        let (_d, mut s) = store();
        let c = campaign(SPEC);
        assert_eq!(s.register(&c).unwrap(), 4);
        assert_eq!(s.register(&c).unwrap(), 0);
        let c3 = campaign(&SPEC.replace("seeds = 2", "seeds = 3"));
        assert_eq!(s.register(&c3).unwrap(), 2);
        let counts = s.counts(Some("t")).unwrap();
        assert_eq!(counts[0].total, 6);
        assert_eq!(counts[0].pending, 6);
    }

    #[test]
    fn every_model_parameter_is_a_column_of_job_params() {
        let (_d, mut s) = store();
        let c = campaign(&SPEC.replace(
            "seeds = 2",
            "seeds = 2\nweibull_k = [0, 5]\ntension_only = [true, false]",
        ));
        s.register(&c).unwrap();
        let stmt = s.conn.prepare("SELECT * FROM job_params").unwrap();
        let mut names: Vec<String> = stmt.column_names().map(String::from).collect();
        assert_eq!(names[..2], ["key", "model_version"]);
        names.drain(..2);
        names.sort();
        let mut want = crate::sim::Params::keys();
        want.sort();
        assert_eq!(names, want, "the view follows sim::Params");
        for job in &c.jobs {
            let (k, tension, eps, integrator): (f64, bool, f64, String) = s
                .conn
                .query_row(
                    "SELECT weibull_k, tension_only, eps_th, integrator FROM job_params WHERE key = ?1",
                    [&job.key],
                    |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
                )
                .unwrap();
            assert_eq!(k, job.params.weibull_k);
            assert_eq!(tension, job.params.tension_only);
            assert_eq!(eps, 0.007);
            assert_eq!(integrator, "gear");
        }
    }

    #[test]
    fn same_name_other_model_is_refused() {
        let (_d, mut s) = store();
        s.register(&campaign(SPEC)).unwrap();
        let c = campaign(&SPEC.replace("eps_th = 0.007", "eps_th = 0.008"));
        let e = s.register(&c).unwrap_err().to_string();
        assert!(e.contains("campaign `t` already exists"), "{e}");
        assert!(e.contains("`eps_th`: 0.007 there, 0.008 here"), "{e}");
        assert!(s.check_campaign(&c).is_err());
    }

    #[test]
    fn claim_release_and_stale_reclaim() {
        let (_d, mut s) = store();
        let c = campaign(SPEC);
        s.register(&c).unwrap();
        let keys: Vec<String> = c.jobs.iter().map(|j| j.key.clone()).collect();
        let me = Worker::current();
        let mut cursor = 0;
        let got = s
            .claim(&keys, &mut cursor, 2, &me, Duration::from_secs(60))
            .unwrap();
        assert_eq!(got, keys[..2]);
        // A second process trying the same keys gets the others.
        let mut cursor2 = 0;
        let got2 = s
            .claim(&keys, &mut cursor2, 4, &other(1), Duration::from_secs(60))
            .unwrap();
        assert_eq!(got2, keys[2..]);
        assert_eq!(s.release(&got, &me).unwrap(), 2);
        assert_eq!(s.release(&got2, &me).unwrap(), 0, "not mine");
        // Live claims elsewhere with a valid lease stay; an expired lease is stale.
        assert_eq!(s.reclaim_stale(&me).unwrap(), 0);
        s.conn
            .execute("UPDATE jobs SET lease_until = 0 WHERE key = ?1", [&keys[2]])
            .unwrap();
        assert_eq!(s.reclaim_stale(&me).unwrap(), 1);
        // A claim by a dead pid on this host is stale.
        let dead = Worker {
            pid: u32::MAX - 1,
            ..me.clone()
        };
        let mut c3 = 0;
        assert_eq!(
            s.claim(&keys, &mut c3, 1, &dead, Duration::from_secs(600))
                .unwrap()
                .len(),
            1
        );
        assert_eq!(s.reclaim_stale(&me).unwrap(), 1);
        let states = s.states(&keys).unwrap();
        assert_eq!(states[&keys[3]], JobState::Running);
        assert_eq!(
            states.values().filter(|&&x| x == JobState::Pending).count(),
            3
        );
    }

    #[test]
    fn pid_liveness() {
        assert!(pid_alive(std::process::id()));
        assert!(!pid_alive(u32::MAX - 1));
    }
}
