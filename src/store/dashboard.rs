//! What `shatter serve` reads of the store, besides the counts ([`Store::counts`]) and
//! single jobs ([`super::read`]): a campaign's throughput over a recent window, its
//! running and failed jobs, every job of it with its grid point and status, the
//! observables of its finished runs, the fragment masses of those runs, and the
//! provenance of one job. Plain reads: they work on a read-only connection and see
//! what a `run` writing the same database (WAL) has committed.

use rusqlite::{params, OptionalExtension};

use super::db::{Store, StoreError};

/// Done jobs in a recent window, for throughput and ETA.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Throughput {
    /// The window (s).
    pub window_s: f64,
    /// Jobs of the campaign that finished `done` within the window.
    pub recent_done: usize,
    /// The time those jobs span (s): from the earliest start among them (or the
    /// window's start, if later) to now; `None` when `recent_done` is 0.
    pub span_s: Option<f64>,
    /// Seconds since the campaign's last job finished; `None` if none has.
    pub since_last_s: Option<f64>,
    /// Mean wall time of the campaign's done jobs (s); `None` if there are none.
    pub mean_wall_s: Option<f64>,
}

impl Throughput {
    /// Finished jobs per second over the window (0 when none finished in it).
    pub fn rate(&self) -> f64 {
        match self.span_s {
            Some(s) if s > 0.0 => self.recent_done as f64 / s,
            _ => 0.0,
        }
    }
}

/// A job being run now.
#[derive(Debug, Clone, PartialEq)]
pub struct RunningJob {
    /// The job key.
    pub key: String,
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Lattice seed.
    pub seed: i64,
    /// The host that claimed it.
    pub host: Option<String>,
    /// The claiming process.
    pub pid: Option<i64>,
    /// When it was claimed (UTC, ISO 8601).
    pub started_at: Option<String>,
    /// Seconds since then.
    pub elapsed_s: Option<f64>,
}

/// A job that failed.
#[derive(Debug, Clone, PartialEq)]
pub struct FailedJob {
    /// The job key.
    pub key: String,
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Lattice seed.
    pub seed: i64,
    /// Attempts made.
    pub attempts: i64,
    /// Why it failed.
    pub error: Option<String>,
    /// When (UTC, ISO 8601).
    pub finished_at: Option<String>,
}

/// One job of a campaign: its grid point and status.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignJob {
    /// The job key.
    pub key: String,
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Normal speed v_n = v0 sin(theta) (cm/s).
    pub vn: f64,
    /// Lattice seed.
    pub seed: i64,
    /// `pending`, `running`, `done` or `failed`.
    pub status: String,
}

/// The observables of one finished run of a campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPoint {
    /// The job key.
    pub key: String,
    /// Disc radius R (cm).
    pub radius: f64,
    /// Impact angle (degrees).
    pub theta: f64,
    /// Impact speed v0 (cm/s).
    pub v0: f64,
    /// Normal speed v_n (cm/s).
    pub vn: f64,
    /// Lattice seed.
    pub seed: i64,
    /// Polygons of the disc.
    pub n_polygons: i64,
    /// Total mass m_tot (g).
    pub m_total: f64,
    /// Largest fragment mass (g).
    pub m_max: f64,
    /// Second-largest fragment mass (g).
    pub m_2nd: f64,
    /// Average fragment mass M2/M1 (g).
    pub m_avg: f64,
    /// Number of fragments.
    pub n_fragments: i64,
    /// Damage ratio d (dimensionless).
    pub damage_ratio: f64,
}

/// Provenance of one job: who ran it, when, and how it ended.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JobProvenance {
    /// Attempts made.
    pub attempts: i64,
    /// Why it failed, if it did.
    pub error: Option<String>,
    /// The host that ran (or runs) it.
    pub host: Option<String>,
    /// Its process id there.
    pub pid: Option<i64>,
    /// When it was claimed (UTC, ISO 8601).
    pub started_at: Option<String>,
    /// When it finished (UTC, ISO 8601).
    pub finished_at: Option<String>,
    /// Its wall time (s).
    pub wall_seconds: Option<f64>,
    /// The campaigns it belongs to, by name.
    pub campaigns: Vec<String>,
}

/// Seconds between the SQL time `col` and now (NULL stays NULL).
fn age(col: &str) -> String {
    format!("(julianday('now') - julianday({col})) * 86400.0")
}

impl Store {
    /// Throughput of campaign `name` over the last `window_s` seconds.
    pub fn throughput(&self, name: &str, window_s: f64) -> Result<Throughput, StoreError> {
        let sql = format!(
            "WITH d AS (SELECT {fin} AS fin_age, {start} AS start_age, j.wall_seconds AS wall
                        FROM campaign_jobs cj JOIN jobs j ON j.key = cj.key
                        WHERE cj.campaign = ?1 AND j.status = 'done')
             SELECT (SELECT count(*) FROM d WHERE fin_age <= ?2),
                    (SELECT max(coalesce(start_age, fin_age)) FROM d WHERE fin_age <= ?2),
                    (SELECT min(fin_age) FROM d),
                    (SELECT avg(wall) FROM d)",
            fin = age("j.finished_at"),
            start = age("j.started_at"),
        );
        let (n, span, last, wall) = self.conn.query_row(&sql, params![name, window_s], |r| {
            Ok((
                r.get::<_, i64>(0)?,
                r.get::<_, Option<f64>>(1)?,
                r.get::<_, Option<f64>>(2)?,
                r.get::<_, Option<f64>>(3)?,
            ))
        })?;
        Ok(Throughput {
            window_s,
            recent_done: n.max(0) as usize,
            span_s: (n > 0).then(|| span.unwrap_or(window_s).clamp(0.0, window_s)),
            since_last_s: last.map(|s| s.max(0.0)),
            mean_wall_s: wall,
        })
    }

    /// The running jobs of campaign `name` (at most `limit`), longest-running first.
    pub fn running_jobs(&self, name: &str, limit: usize) -> Result<Vec<RunningJob>, StoreError> {
        let sql = format!(
            "SELECT j.key, j.radius, j.theta, j.v0, j.seed, j.host, j.pid, j.started_at, {age}
             FROM campaign_jobs cj JOIN jobs j ON j.key = cj.key
             WHERE cj.campaign = ?1 AND j.status = 'running'
             ORDER BY j.started_at, cj.position LIMIT ?2",
            age = age("j.started_at"),
        );
        let mut stmt = self.conn.prepare(&sql)?;
        let rows = stmt.query_map(params![name, limit as i64], |r| {
            Ok(RunningJob {
                key: r.get(0)?,
                radius: r.get(1)?,
                theta: r.get(2)?,
                v0: r.get(3)?,
                seed: r.get(4)?,
                host: r.get(5)?,
                pid: r.get(6)?,
                started_at: r.get(7)?,
                elapsed_s: r.get::<_, Option<f64>>(8)?.map(|s| s.max(0.0)),
            })
        })?;
        Ok(rows.collect::<Result<Vec<_>, _>>()?)
    }

    /// The failed jobs of campaign `name` (at most `limit`), in sweep order.
    pub fn failed_jobs(&self, name: &str, limit: usize) -> Result<Vec<FailedJob>, StoreError> {
        let mut stmt = self.conn.prepare(
            "SELECT j.key, j.radius, j.theta, j.v0, j.seed, j.attempts, j.error, j.finished_at
             FROM campaign_jobs cj JOIN jobs j ON j.key = cj.key
             WHERE cj.campaign = ?1 AND j.status = 'failed'
             ORDER BY cj.position LIMIT ?2",
        )?;
        let rows = stmt.query_map(params![name, limit as i64], |r| {
            Ok(FailedJob {
                key: r.get(0)?,
                radius: r.get(1)?,
                theta: r.get(2)?,
                v0: r.get(3)?,
                seed: r.get(4)?,
                attempts: r.get(5)?,
                error: r.get(6)?,
                finished_at: r.get(7)?,
            })
        })?;
        Ok(rows.collect::<Result<Vec<_>, _>>()?)
    }

    /// Every job of campaign `name`, ordered by (R, theta descending, v0, seed).
    pub fn campaign_jobs(&self, name: &str) -> Result<Vec<CampaignJob>, StoreError> {
        let mut stmt = self.conn.prepare(
            "SELECT j.key, j.radius, j.theta, j.v0, j.vn, j.seed, j.status
             FROM campaign_jobs cj JOIN jobs j ON j.key = cj.key
             WHERE cj.campaign = ?1
             ORDER BY j.radius, j.theta DESC, j.v0, j.seed, j.key",
        )?;
        let rows = stmt.query_map([name], |r| {
            Ok(CampaignJob {
                key: r.get(0)?,
                radius: r.get(1)?,
                theta: r.get(2)?,
                v0: r.get(3)?,
                vn: r.get(4)?,
                seed: r.get(5)?,
                status: r.get(6)?,
            })
        })?;
        Ok(rows.collect::<Result<Vec<_>, _>>()?)
    }

    /// The observables of every finished run of campaign `name`, ordered by (R,
    /// theta descending, v0, seed).
    pub fn campaign_runs(&self, name: &str) -> Result<Vec<RunPoint>, StoreError> {
        let mut stmt = self.conn.prepare(
            "SELECT key, radius, theta, v0, vn, seed, n_polygons, m_total, m_max, m_2nd,
                    m_avg, n_fragments, damage_ratio
             FROM campaign_points WHERE campaign = ?1
             ORDER BY radius, theta DESC, v0, seed, key",
        )?;
        let rows = stmt.query_map([name], |r| {
            Ok(RunPoint {
                key: r.get(0)?,
                radius: r.get(1)?,
                theta: r.get(2)?,
                v0: r.get(3)?,
                vn: r.get(4)?,
                seed: r.get(5)?,
                n_polygons: r.get(6)?,
                m_total: r.get(7)?,
                m_max: r.get(8)?,
                m_2nd: r.get(9)?,
                m_avg: r.get(10)?,
                n_fragments: r.get(11)?,
                damage_ratio: r.get(12)?,
            })
        })?;
        Ok(rows.collect::<Result<Vec<_>, _>>()?)
    }

    /// The fragment masses (g, largest first) of every finished run of campaign
    /// `name`, by job key (keys ascending).
    pub fn campaign_masses(&self, name: &str) -> Result<Vec<(String, Vec<f64>)>, StoreError> {
        let mut stmt = self.conn.prepare(
            "SELECT r.key, f.mass
             FROM campaign_jobs cj JOIN runs r ON r.key = cj.key
             JOIN fragment_rows f ON f.run_id = r.run_id
             WHERE cj.campaign = ?1 ORDER BY r.key, f.idx",
        )?;
        let mut rows = stmt.query([name])?;
        let mut out: Vec<(String, Vec<f64>)> = Vec::new();
        while let Some(r) = rows.next()? {
            let key = r.get_ref(0)?.as_str().map_err(rusqlite::Error::from)?;
            let mass: f64 = r.get(1)?;
            match out.last_mut() {
                Some((k, v)) if k == key => v.push(mass),
                _ => out.push((key.to_string(), vec![mass])),
            }
        }
        Ok(out)
    }

    /// Who ran the job `key` (a full key), when, and the campaigns it is in; `None`
    /// if there is no such job.
    pub fn job_provenance(&self, key: &str) -> Result<Option<JobProvenance>, StoreError> {
        let found = self
            .conn
            .query_row(
                "SELECT attempts, error, host, pid, started_at, finished_at, wall_seconds
                 FROM jobs WHERE key = ?1",
                [key],
                |r| {
                    Ok(JobProvenance {
                        attempts: r.get(0)?,
                        error: r.get(1)?,
                        host: r.get(2)?,
                        pid: r.get(3)?,
                        started_at: r.get(4)?,
                        finished_at: r.get(5)?,
                        wall_seconds: r.get(6)?,
                        campaigns: Vec::new(),
                    })
                },
            )
            .optional()?;
        let Some(mut p) = found else {
            return Ok(None);
        };
        let mut stmt = self
            .conn
            .prepare("SELECT campaign FROM campaign_jobs WHERE key = ?1 ORDER BY campaign")?;
        p.campaigns = stmt
            .query_map([key], |r| r.get(0))?
            .collect::<Result<Vec<String>, _>>()?;
        Ok(Some(p))
    }

    /// The status of job `key` (a full key); `None` if there is no such job.
    pub fn job_status(&self, key: &str) -> Result<Option<String>, StoreError> {
        Ok(self
            .conn
            .query_row("SELECT status FROM jobs WHERE key = ?1", [key], |r| {
                r.get(0)
            })
            .optional()?)
    }

    /// Whether a campaign named `name` exists.
    pub fn has_campaign(&self, name: &str) -> Result<bool, StoreError> {
        Ok(self
            .conn
            .query_row(
                "SELECT 1 FROM campaigns WHERE name = ?1",
                [name],
                |_| Ok(()),
            )
            .optional()?
            .is_some())
    }
}

#[cfg(test)]
mod tests {
    use super::super::results::fake_result;
    use super::*;
    use crate::campaign::{Campaign, Spec};
    use crate::store::Worker;
    use std::path::Path;
    use std::time::Duration;

    /// Six jobs: three done (fake results), one running, one failed, one pending.
    fn stored() -> (tempfile::TempDir, Store, Campaign) {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Store::open(&dir.path().join("s.sqlite")).unwrap();
        let text =
            "name = \"t\"\n[sweep]\nradius = [4]\nv0 = [100, 200, 300]\ntheta = [90]\nseeds = 2\n";
        let c = Campaign::new("t".into(), Spec::parse(text, Path::new("t.toml")).unwrap()).unwrap();
        s.register(&c).unwrap();
        let keys: Vec<String> = c.jobs.iter().map(|j| j.key.clone()).collect();
        let me = Worker::current();
        let mut cursor = 0;
        let got = s
            .claim(&keys, &mut cursor, 5, &me, Duration::from_secs(60))
            .unwrap();
        for k in &got[..3] {
            let job = c.jobs.iter().find(|j| &j.key == k).unwrap();
            assert!(s
                .finish_done(k, &fake_result(&job.params), 0.25, &me)
                .unwrap());
        }
        assert!(s.finish_failed(&got[3], "diverged", 0.5, &me).unwrap());
        (dir, s, c)
    }

    #[test]
    fn a_campaign_reads_back_by_state() {
        let (_d, s, c) = stored();
        let t = s.throughput("t", 600.0).unwrap();
        assert_eq!(t.recent_done, 3);
        let span = t.span_s.unwrap();
        assert!((0.0..=600.0).contains(&span), "{span}");
        assert!(t.rate() > 0.0 || span == 0.0);
        assert!(t.since_last_s.is_some());
        assert_eq!(t.mean_wall_s, Some(0.25));
        // Nothing finishes in an empty window.
        let none = s.throughput("t", -1.0).unwrap();
        assert_eq!((none.recent_done, none.span_s, none.rate()), (0, None, 0.0));

        let running = s.running_jobs("t", 10).unwrap();
        assert_eq!(running.len(), 1);
        assert_eq!(running[0].pid, Some(i64::from(std::process::id())));
        assert!(running[0].elapsed_s.is_some());
        let failed = s.failed_jobs("t", 10).unwrap();
        assert_eq!(failed.len(), 1);
        assert_eq!(failed[0].error.as_deref(), Some("diverged"));
        assert_eq!(s.failed_jobs("t", 0).unwrap().len(), 0);

        let jobs = s.campaign_jobs("t").unwrap();
        assert_eq!(jobs.len(), c.jobs.len());
        let count = |st: &str| jobs.iter().filter(|j| j.status == st).count();
        assert_eq!(
            (
                count("done"),
                count("running"),
                count("failed"),
                count("pending")
            ),
            (3, 1, 1, 1)
        );
        assert!(jobs.windows(2).all(|w| w[0].v0 <= w[1].v0));

        let runs = s.campaign_runs("t").unwrap();
        assert_eq!(runs.len(), 3);
        let masses = s.campaign_masses("t").unwrap();
        assert_eq!(masses.len(), 3);
        for (key, m) in &masses {
            let job = c.jobs.iter().find(|j| &j.key == key).unwrap();
            let want: Vec<f64> = fake_result(&job.params)
                .fragments
                .iter()
                .map(|f| f.mass)
                .collect();
            assert_eq!(m, &want);
        }
        assert!(masses.windows(2).all(|w| w[0].0 < w[1].0));

        let p = s.job_provenance(&failed[0].key).unwrap().unwrap();
        assert_eq!(p.error.as_deref(), Some("diverged"));
        assert_eq!(p.campaigns, ["t"]);
        assert_eq!(p.attempts, 1);
        assert!(s.job_provenance("nope").unwrap().is_none());
        assert_eq!(
            s.job_status(&failed[0].key).unwrap().as_deref(),
            Some("failed")
        );
        assert_eq!(s.job_status("nope").unwrap(), None);
        assert!(s.has_campaign("t").unwrap());
        assert!(!s.has_campaign("u").unwrap());
        assert!(s.campaign_jobs("u").unwrap().is_empty());
    }

    #[test]
    fn the_reads_work_read_only() {
        let (d, s, _c) = stored();
        drop(s);
        let s = Store::open_read_only(&d.path().join("s.sqlite")).unwrap();
        assert_eq!(s.throughput("t", 600.0).unwrap().recent_done, 3);
        assert_eq!(s.campaign_runs("t").unwrap().len(), 3);
        assert_eq!(s.campaign_masses("t").unwrap().len(), 3);
    }
}
