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

/// Jobs linked per registration transaction. `run` registers a campaign of up to 40
/// chunks before its first job; a larger one starts after its first four, and the
/// writer links the rest, a chunk at a time, while the workers run (a stored result
/// or a claim waits for at most one chunk).
pub const REGISTER_CHUNK: usize = 500;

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
pub fn unix_now() -> f64 {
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

/// A job marked `running`: see [`Store::claimed_jobs`].
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimedJob {
    /// The campaign it is linked to.
    pub campaign: String,
    /// Job key.
    pub key: String,
    /// Disc radius, cm.
    pub radius: f64,
    /// Impact angle, degrees.
    pub theta: f64,
    /// Impact speed, cm/s.
    pub v0: f64,
    /// Lattice seed.
    pub seed: i64,
    /// Host of the claim.
    pub host: Option<String>,
    /// Process id of the claim.
    pub pid: Option<i64>,
    /// When it started (ISO 8601, UTC).
    pub started_at: Option<String>,
    /// Unix time, s, until which the claim holds unless renewed.
    pub lease_until: Option<f64>,
}

impl ClaimedJob {
    /// Why the claim is dead, if it is: its lease has expired, or its process is
    /// gone from this host (`here`). `now` is Unix time, s.
    pub fn stale(&self, here: &str, now: f64) -> Option<&'static str> {
        if self.lease_until.is_none_or(|t| t < now) {
            Some("stale: lease expired")
        } else if self.host.as_deref() == Some(here)
            && !self
                .pid
                .and_then(|p| u32::try_from(p).ok())
                .is_some_and(pid_alive)
        {
            Some("stale: process gone")
        } else {
            None
        }
    }
}

/// Mean wall time of the done jobs of one disc size: see
/// [`Store::wall_seconds_by_size`].
#[derive(Debug, Clone, PartialEq)]
pub struct WallTimes {
    /// Disc radius, cm.
    pub radius: f64,
    /// Polygon size, cm.
    pub polygon_size: f64,
    /// Mean wall time, s.
    pub mean_seconds: f64,
    /// How many done jobs.
    pub jobs: usize,
}

impl Store {
    /// Registers `campaign` in one go: [`Store::begin_registration`], then
    /// [`Store::register_jobs`] over all its jobs in chunks of [`REGISTER_CHUNK`].
    /// Returns how many jobs were new.
    pub fn register(&mut self, campaign: &Campaign) -> Result<usize, StoreError> {
        if self.begin_registration(campaign)? {
            return Ok(0);
        }
        let all: Vec<usize> = (0..campaign.jobs.len()).collect();
        let mut new = 0;
        for chunk in all.chunks(REGISTER_CHUNK) {
            new += self.register_jobs(campaign, chunk)?;
        }
        Ok(new)
    }

    /// The first step of registering `campaign`: refuses a name already used with a
    /// different model, creates or updates the campaign's row, and unlinks the jobs
    /// its spec no longer has. Returns true when every job of the campaign is already
    /// linked to it (the same spec registered before, by this model version): then
    /// there is nothing more to do. Otherwise the jobs are to be linked with
    /// [`Store::register_jobs`], in as many transactions as the caller likes, so that
    /// a campaign of a million jobs can start running after its first chunk.
    pub fn begin_registration(&mut self, campaign: &Campaign) -> Result<bool, StoreError> {
        let path = self.path_str();
        let name = &campaign.spec.name;
        let tx = self.conn.transaction()?;
        check_conflict(&tx, campaign, &path)?;
        let spec_json = serde_json::to_string(&campaign.spec).unwrap_or_default();
        let old_spec: Option<String> = tx
            .query_row(
                "SELECT spec_json FROM campaigns WHERE name = ?1",
                [name],
                |r| r.get(0),
            )
            .optional()?;
        tx.execute(
            &format!(
                "INSERT INTO campaigns (name, description, spec_file, spec_json, model_json, created_at, updated_at)
                 VALUES (?1, ?2, ?3, ?4, ?5, {NOW}, {NOW})
                 ON CONFLICT (name) DO UPDATE SET description = ?2, spec_file = ?3,
                     spec_json = ?4, updated_at = {NOW}"
            ),
            params![
                name,
                campaign.spec.description,
                campaign.file,
                spec_json,
                campaign.model_json
            ],
        )?;
        let n = campaign.jobs.len();
        let linked: i64 = tx.query_row(
            "SELECT count(*) FROM campaign_jobs WHERE campaign = ?1",
            [name],
            |r| r.get(0),
        )?;
        // The same spec expands to the same jobs, but a new model version gives them
        // new keys: sample three positions to tell.
        let complete =
            old_spec.as_deref() == Some(spec_json.as_str()) && linked == n as i64 && n > 0 && {
                let mut stmt = tx.prepare(
                    "SELECT key FROM campaign_jobs WHERE campaign = ?1 AND position = ?2",
                )?;
                let mut same = true;
                for i in [0, n / 2, n - 1] {
                    let key: Option<String> = stmt
                        .query_row(params![name, i as i64], |r| r.get(0))
                        .optional()?;
                    same &= key.as_deref() == Some(campaign.jobs[i].key.as_str());
                }
                same
            };
        if !complete && linked > 0 {
            // Unlink what the spec no longer has (a sweep made smaller, a new model
            // version): one pass over the stored links against the sorted keys.
            let mut keys: Vec<&str> = campaign.jobs.iter().map(|j| j.key.as_str()).collect();
            keys.sort_unstable();
            let stale: Vec<String> = {
                let mut stmt = tx.prepare("SELECT key FROM campaign_jobs WHERE campaign = ?1")?;
                let rows = stmt.query_map([name], |r| r.get::<_, String>(0))?;
                let mut stale = Vec::new();
                for key in rows {
                    let key = key?;
                    if keys.binary_search(&key.as_str()).is_err() {
                        stale.push(key);
                    }
                }
                stale
            };
            let mut unlink =
                tx.prepare("DELETE FROM campaign_jobs WHERE campaign = ?1 AND key = ?2")?;
            for key in &stale {
                unlink.execute(params![name, key])?;
            }
        }
        tx.commit()?;
        Ok(complete)
    }

    /// Links the jobs `campaign.jobs[i]` for each `i` of `indices` to the campaign
    /// (at sweep position `i`), inserting those the store lacks as `pending`, in one
    /// transaction. Idempotent. Returns how many jobs were new.
    pub fn register_jobs(
        &mut self,
        campaign: &Campaign,
        indices: &[usize],
    ) -> Result<usize, StoreError> {
        let tx = self.conn.transaction()?;
        let mut new = 0;
        {
            let mut insert_job = tx.prepare_cached(&format!(
                "INSERT OR IGNORE INTO jobs
                     (key, model_version, radius, v0, theta, seed, vn, params_json, created_at)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, {NOW})"
            ))?;
            let mut link = tx.prepare_cached(
                "INSERT INTO campaign_jobs (campaign, key, position, round) VALUES (?1, ?2, ?3, ?4)
                 ON CONFLICT (campaign, key) DO UPDATE SET position = excluded.position,
                     round = excluded.round",
            )?;
            for &i in indices {
                let job = &campaign.jobs[i];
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
                link.execute(params![campaign.spec.name, job.key, i as i64, job.round])?;
            }
        }
        tx.commit()?;
        Ok(new)
    }

    /// The state of every job linked to campaign `name`, in one pass.
    pub fn campaign_states(&self, name: &str) -> Result<HashMap<String, JobState>, StoreError> {
        let mut stmt = self.conn.prepare(
            "SELECT j.key, j.status FROM campaign_jobs c JOIN jobs j USING (key)
             WHERE c.campaign = ?1",
        )?;
        let rows = stmt.query_map([name], |r| {
            Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?))
        })?;
        let mut out = HashMap::new();
        for row in rows {
            let (key, status) = row?;
            if let Some(state) = JobState::parse(&status) {
                out.insert(key, state);
            }
        }
        Ok(out)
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

    /// The jobs marked `running` (of campaign `name`, or of every campaign), with
    /// what tells whether their claims are alive, in sweep order.
    pub fn claimed_jobs(&self, name: Option<&str>) -> Result<Vec<ClaimedJob>, StoreError> {
        let mut stmt = self.conn.prepare(
            "SELECT c.campaign, j.key, j.radius, j.theta, j.v0, j.seed, j.host, j.pid,
                    j.started_at, j.lease_until
             FROM jobs j JOIN campaign_jobs c ON c.key = j.key
             WHERE j.status = 'running' AND (?1 IS NULL OR c.campaign = ?1)
             ORDER BY c.campaign, c.position",
        )?;
        let rows = stmt.query_map([name], |r| {
            Ok(ClaimedJob {
                campaign: r.get(0)?,
                key: r.get(1)?,
                radius: r.get(2)?,
                theta: r.get(3)?,
                v0: r.get(4)?,
                seed: r.get(5)?,
                host: r.get(6)?,
                pid: r.get(7)?,
                started_at: r.get(8)?,
                lease_until: r.get(9)?,
            })
        })?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// Mean wall time, s, of the done jobs of each (radius, polygon size), over the
    /// whole store: what `plan` estimates the time of new jobs from.
    pub fn wall_seconds_by_size(&self) -> Result<Vec<WallTimes>, StoreError> {
        let mut stmt = self.conn.prepare(
            "SELECT j.radius, json_extract(j.params_json, '$.polygon_size') AS a,
                    avg(j.wall_seconds), count(*)
             FROM jobs j WHERE j.status = 'done' AND j.wall_seconds IS NOT NULL
             GROUP BY j.radius, a ORDER BY j.radius, a",
        )?;
        let rows = stmt.query_map([], |r| {
            Ok(WallTimes {
                radius: r.get(0)?,
                polygon_size: r.get::<_, Option<f64>>(1)?.unwrap_or(f64::NAN),
                mean_seconds: r.get(2)?,
                jobs: r.get::<_, i64>(3)? as usize,
            })
        })?;
        Ok(rows.collect::<Result<_, _>>()?)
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

    /// Links of `name` as (position, key), in position order.
    fn links(s: &Store, name: &str) -> Vec<(i64, String)> {
        let mut stmt = s
            .conn
            .prepare(
                "SELECT position, key FROM campaign_jobs WHERE campaign = ?1 ORDER BY position",
            )
            .unwrap();
        stmt.query_map([name], |r| Ok((r.get(0)?, r.get(1)?)))
            .unwrap()
            .map(Result::unwrap)
            .collect()
    }

    #[test]
    fn a_registration_in_chunks_resumes_and_shrinks() {
        let (_d, mut s) = store();
        let c = campaign(&SPEC.replace("seeds = 2", "seeds = 3"));
        // Stopped after the first chunk: the campaign is not complete, and the next
        // registration links the rest.
        assert!(!s.begin_registration(&c).unwrap());
        assert_eq!(s.register_jobs(&c, &[4, 0]).unwrap(), 2);
        assert!(!s.begin_registration(&c).unwrap());
        assert_eq!(s.register_jobs(&c, &[0, 1, 2, 3, 4, 5]).unwrap(), 4);
        assert!(s.begin_registration(&c).unwrap());
        let expect: Vec<(i64, String)> = c
            .jobs
            .iter()
            .enumerate()
            .map(|(i, j)| (i as i64, j.key.clone()))
            .collect();
        assert_eq!(links(&s, "t"), expect);
        // Fewer seeds: the jobs of seed 3 are unlinked (they stay in the store), and
        // the positions follow the new sweep.
        let c2 = campaign(SPEC);
        assert!(!s.begin_registration(&c2).unwrap());
        assert_eq!(s.register(&c2).unwrap(), 0);
        let expect: Vec<(i64, String)> = c2
            .jobs
            .iter()
            .enumerate()
            .map(|(i, j)| (i as i64, j.key.clone()))
            .collect();
        assert_eq!(links(&s, "t"), expect);
        assert!(s.begin_registration(&c2).unwrap());
        let jobs: i64 = s
            .conn
            .query_row("SELECT count(*) FROM jobs", [], |r| r.get(0))
            .unwrap();
        assert_eq!(jobs, 6);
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
            assert_eq!(k, job.params.strength.weibull_k);
            assert_eq!(tension, job.params.strength.tension_only);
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
