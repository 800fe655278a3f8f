//! Reading single jobs back (for `simulate --key` and `verify`): a job by a unique
//! prefix of its key, its stored parameters, the done jobs of a campaign in sweep
//! order, and everything stored of one finished job as JSON values named as in
//! `simulate --json`, so that a rerun can be compared with it field by field.

use rusqlite::types::ValueRef;
use rusqlite::OptionalExtension;
use serde_json::{Map, Number, Value};
use thiserror::Error;

use super::db::{Store, StoreError};
use super::results::RUN_COLUMNS;
use crate::sim::Params;

/// Why a job could not be read back.
#[derive(Debug, Error)]
pub enum LookupError {
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// A key prefix that is empty or not hexadecimal.
    #[error("`{prefix}` is not a job key prefix (hex digits 0-9, a-f)")]
    BadPrefix {
        /// The prefix given.
        prefix: String,
    },
    /// No job key starts with the prefix.
    #[error("{path}: no job key starts with `{prefix}`")]
    NoSuchKey {
        /// The prefix given.
        prefix: String,
        /// The database.
        path: String,
    },
    /// Several job keys start with the prefix.
    #[error("{path}: `{prefix}` is ambiguous: {count} job keys start with it ({examples}); give more digits")]
    Ambiguous {
        /// The prefix given.
        prefix: String,
        /// The database.
        path: String,
        /// How many keys match.
        count: usize,
        /// The first few of them.
        examples: String,
    },
    /// Stored parameters that do not parse as this binary's parameters.
    #[error("{path}: job {key}: stored parameters do not parse: {reason}")]
    BadParams {
        /// The job key.
        key: String,
        /// The database.
        path: String,
        /// The parse error.
        reason: String,
    },
}

impl From<rusqlite::Error> for LookupError {
    fn from(e: rusqlite::Error) -> Self {
        LookupError::Store(StoreError::Sqlite(e))
    }
}

/// One job as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredJob {
    /// The full key.
    pub key: String,
    /// `pending`, `running`, `done` or `failed`.
    pub status: String,
    /// The model version it was registered with.
    pub model_version: u32,
    /// `code_version` of the binary that ran it (if it ran).
    pub code_version: Option<String>,
    /// Its parameters, parsed from `jobs.params_json`.
    pub params: Params,
}

/// A done job of a campaign, in sweep order.
#[derive(Debug, Clone, PartialEq)]
pub struct DoneJob {
    /// The full key.
    pub key: String,
    /// Disc radius R, cm.
    pub radius: f64,
    /// Impact angle, degrees.
    pub theta: f64,
    /// Impact speed v0, cm/s.
    pub v0: f64,
    /// Lattice seed.
    pub seed: i64,
}

/// Everything stored of one finished job, as JSON values named as in
/// `simulate --json`: the `runs` row (every column but `key`), and the rows of
/// `fragments`, `series` and `breaks` in `idx` order (every column but `key`, `idx`).
/// Reals are the stored `f64` bit for bit.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StoredRun {
    /// The `runs` row.
    pub run: Map<String, Value>,
    /// The `fragments` rows, largest first.
    pub fragments: Vec<Map<String, Value>>,
    /// The `series` rows.
    pub series: Vec<Map<String, Value>>,
    /// The `breaks` rows, in the order the beams broke.
    pub breaks: Vec<Map<String, Value>>,
    /// For a run that a lean export wrote without its break and series rows: its
    /// `lean_runs` row (every column but `run_id`), the summary of the series.
    pub lean: Option<Map<String, Value>>,
}

/// One SQL value as JSON: a real stays the same `f64` (a NaN, which SQLite cannot
/// hold anyway, becomes null).
fn json_of(v: ValueRef) -> Value {
    match v {
        ValueRef::Null => Value::Null,
        ValueRef::Integer(i) => Value::Number(Number::from(i)),
        ValueRef::Real(x) => Number::from_f64(x).map_or(Value::Null, Value::Number),
        ValueRef::Text(t) => Value::String(String::from_utf8_lossy(t).into_owned()),
        ValueRef::Blob(b) => Value::String(format!("blob of {} bytes", b.len())),
    }
}

impl Store {
    /// The full key of the one job whose key starts with `prefix` (as in git).
    pub fn resolve_key(&self, prefix: &str) -> Result<String, LookupError> {
        let p = prefix.trim().to_ascii_lowercase();
        if p.is_empty() || !p.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(LookupError::BadPrefix {
                prefix: prefix.to_string(),
            });
        }
        // Keys are lowercase hex: every key with the prefix lies in [p, p || 'g').
        let mut stmt = self
            .conn
            .prepare("SELECT key FROM jobs WHERE key >= ?1 AND key < ?1 || 'g' ORDER BY key")?;
        let keys = stmt
            .query_map([&p], |r| r.get::<_, String>(0))?
            .collect::<Result<Vec<_>, _>>()?;
        match keys.len() {
            1 => Ok(keys.into_iter().next().unwrap_or_default()),
            0 => Err(LookupError::NoSuchKey {
                prefix: prefix.to_string(),
                path: self.path_str(),
            }),
            count => Err(LookupError::Ambiguous {
                prefix: prefix.to_string(),
                path: self.path_str(),
                count,
                examples: keys
                    .iter()
                    .take(3)
                    .map(|k| k[..k.len().min(16)].to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
                    + if count > 3 { ", ..." } else { "" },
            }),
        }
    }

    /// The job `key` (a full key) with its parsed parameters.
    pub fn job(&self, key: &str) -> Result<StoredJob, LookupError> {
        let row = self
            .conn
            .query_row(
                "SELECT status, model_version, code_version, params_json FROM jobs WHERE key = ?1",
                [key],
                |r| {
                    Ok((
                        r.get::<_, String>(0)?,
                        r.get::<_, i64>(1)?,
                        r.get::<_, Option<String>>(2)?,
                        r.get::<_, String>(3)?,
                    ))
                },
            )
            .optional()?;
        let Some((status, model_version, code_version, json)) = row else {
            return Err(LookupError::NoSuchKey {
                prefix: key.to_string(),
                path: self.path_str(),
            });
        };
        let params: Params = serde_json::from_str(&json).map_err(|e| LookupError::BadParams {
            key: key.to_string(),
            path: self.path_str(),
            reason: e.to_string(),
        })?;
        Ok(StoredJob {
            key: key.to_string(),
            status,
            model_version: u32::try_from(model_version).unwrap_or(u32::MAX),
            code_version,
            params,
        })
    }

    /// The done jobs of campaign `name`, in sweep order (`campaign_jobs.position`).
    /// Errors if there is no such campaign.
    pub fn done_jobs(&self, name: &str) -> Result<Vec<DoneJob>, StoreError> {
        let known: Option<String> = self
            .conn
            .query_row("SELECT name FROM campaigns WHERE name = ?1", [name], |r| {
                r.get(0)
            })
            .optional()?;
        if known.is_none() {
            return Err(StoreError::NoSuchCampaign {
                name: name.to_string(),
                path: self.path_str(),
            });
        }
        let mut stmt = self.conn.prepare(
            "SELECT j.key, j.radius, j.theta, j.v0, j.seed
             FROM campaign_jobs cj JOIN jobs j ON j.key = cj.key
             WHERE cj.campaign = ?1 AND j.status = 'done' ORDER BY cj.position",
        )?;
        let rows = stmt.query_map([name], |r| {
            Ok(DoneJob {
                key: r.get(0)?,
                radius: r.get(1)?,
                theta: r.get(2)?,
                v0: r.get(3)?,
                seed: r.get(4)?,
            })
        })?;
        Ok(rows.collect::<Result<Vec<_>, _>>()?)
    }

    /// Everything stored of the finished job `key` (empty rows if it has none).
    pub fn stored_run(&self, key: &str) -> Result<StoredRun, StoreError> {
        let mut out = StoredRun::default();
        let sql = format!("SELECT {} FROM runs WHERE key = ?1", RUN_COLUMNS.join(", "));
        let mut stmt = self.conn.prepare(&sql)?;
        let mut rows = stmt.query([key])?;
        if let Some(row) = rows.next()? {
            for c in RUN_COLUMNS {
                out.run.insert((*c).to_string(), json_of(row.get_ref(*c)?));
            }
        }
        for (table, dest) in [
            ("fragments", &mut out.fragments),
            ("series", &mut out.series),
            ("breaks", &mut out.breaks),
        ] {
            let mut stmt = self.conn.prepare(&format!(
                "SELECT * FROM {table} WHERE key = ?1 ORDER BY idx"
            ))?;
            let names: Vec<String> = stmt.column_names().map(|s| s.to_string()).collect();
            let mut rows = stmt.query([key])?;
            while let Some(row) = rows.next()? {
                let mut m = Map::new();
                for (i, n) in names.iter().enumerate() {
                    if n != "key" && n != "idx" {
                        m.insert(n.clone(), json_of(row.get_ref(i)?));
                    }
                }
                dest.push(m);
            }
        }
        let mut stmt = self.conn.prepare(
            "SELECT l.* FROM lean_runs l JOIN runs r ON r.run_id = l.run_id WHERE r.key = ?1",
        )?;
        let names: Vec<String> = stmt.column_names().map(|s| s.to_string()).collect();
        let mut rows = stmt.query([key])?;
        if let Some(row) = rows.next()? {
            let mut m = Map::new();
            for (i, n) in names.iter().enumerate() {
                if n != "run_id" {
                    m.insert(n.clone(), json_of(row.get_ref(i)?));
                }
            }
            out.lean = Some(m);
        }
        Ok(out)
    }

    /// Whether a lean export wrote the finished job `key` without its break and series
    /// rows (it has a `lean_runs` row).
    pub fn is_lean(&self, key: &str) -> Result<bool, StoreError> {
        let n: i64 = self.conn.query_row(
            "SELECT count(*) FROM lean_runs l JOIN runs r ON r.run_id = l.run_id WHERE r.key = ?1",
            [key],
            |r| r.get(0),
        )?;
        Ok(n > 0)
    }

    /// The current UTC time from SQLite, `YYYY-MM-DDTHH:MM:SSZ` (works read-only).
    pub fn now_utc(&self) -> Result<String, StoreError> {
        Ok(self
            .conn
            .query_row("SELECT strftime('%Y-%m-%dT%H:%M:%SZ', 'now')", [], |r| {
                r.get(0)
            })?)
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
            .claim(&keys, &mut cursor, 3, &me, Duration::from_secs(60))
            .unwrap();
        for k in &got {
            let job = c.jobs.iter().find(|j| &j.key == k).unwrap();
            assert!(s
                .finish_done(k, &fake_result(&job.params), 0.1, &me)
                .unwrap());
        }
        (dir, s, c)
    }

    #[test]
    fn prefixes_resolve_uniquely_or_say_why_not() {
        let (_d, s, c) = stored();
        let key = &c.jobs[0].key;
        assert_eq!(&s.resolve_key(&key[..12]).unwrap(), key);
        assert_eq!(&s.resolve_key(&key.to_uppercase()).unwrap(), key);
        assert_eq!(&s.resolve_key(key).unwrap(), key);
        let e = s.resolve_key("").unwrap_err().to_string();
        assert!(e.contains("not a job key prefix"), "{e}");
        assert!(matches!(
            s.resolve_key("xyz"),
            Err(LookupError::BadPrefix { .. })
        ));
        // Two keys sharing a prefix: ambiguous; one more digit decides.
        for k in ["abc1", "abc2"] {
            s.conn
                .execute(
                    "INSERT INTO jobs (key, model_version, radius, v0, theta, seed, vn, params_json, created_at)
                     VALUES (?1, 3, 1, 1, 90, 1, 1, '{\"bogus\": 1}', 'now')",
                    [k],
                )
                .unwrap();
        }
        let e = s.resolve_key("abc").unwrap_err().to_string();
        assert!(e.contains("`abc` is ambiguous: 2 job keys"), "{e}");
        assert!(
            e.contains("abc1, abc2") && e.contains("give more digits"),
            "{e}"
        );
        assert_eq!(s.resolve_key("abc2").unwrap(), "abc2");
        let e = s.resolve_key("abd").unwrap_err().to_string();
        assert!(e.contains("no job key starts with `abd`"), "{e}");
        let e = s.job("abc1").unwrap_err().to_string();
        assert!(
            e.contains("job abc1: stored parameters do not parse"),
            "{e}"
        );
    }

    /// Numbers that serde_json parses 1 ulp off without its `float_roundtrip`
    /// feature: the stored parameters must come back bit for bit, or a replay would
    /// run another experiment (and hash to another key).
    #[test]
    fn parameters_read_back_bit_for_bit() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Store::open(&dir.path().join("s.sqlite")).unwrap();
        let text = "name = \"t\"\n[sweep]\nradius = [4]\nv0 = [100]\ntheta = [90]\nseeds = 1\n";
        let mut c =
            Campaign::new("t".into(), Spec::parse(text, Path::new("t.toml")).unwrap()).unwrap();
        let job = &mut c.jobs[0];
        job.params.v0 = f64::from_bits(0x3feed663dba3496e) * 500.0;
        job.params.strength.eps_th = f64::from_bits(0x3fed35bd989ac6ee) * 0.03;
        job.params.strength.theta_th = f64::from_bits(0x3fe2810c71ad3a03);
        job.key = crate::campaign::job_key(&job.params);
        s.register(&c).unwrap();
        let back = s.job(&c.jobs[0].key).unwrap();
        assert_eq!(back.params, c.jobs[0].params);
        assert_eq!(crate::campaign::job_key(&back.params), c.jobs[0].key);
    }

    /// A real run written with `finish_done` and read back by column name: every
    /// observable of `simulate --json` that has a column equals its stored value, bit
    /// for bit. Two columns swapped in the insert fail this (the run's observables
    /// are all different numbers).
    #[test]
    fn every_run_column_round_trips_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Store::open(&dir.path().join("s.sqlite")).unwrap();
        let text = "name = \"rt\"\n[sweep]\nradius = [4]\nv0 = [700]\ntheta = [60]\nseeds = 1\n";
        let c = Campaign::new(
            "rt".into(),
            Spec::parse(text, Path::new("rt.toml")).unwrap(),
        )
        .unwrap();
        s.register(&c).unwrap();
        let keys: Vec<String> = c.jobs.iter().map(|j| j.key.clone()).collect();
        let me = Worker::current();
        let mut cursor = 0;
        let got = s
            .claim(&keys, &mut cursor, 1, &me, Duration::from_secs(60))
            .unwrap();
        let result =
            crate::sim::simulate(&c.jobs[0].params, &crate::sim::RunOptions::default()).unwrap();
        assert!(s.finish_done(&got[0], &result, 0.1, &me).unwrap());
        let json = serde_json::to_value(&result).unwrap();
        let run = s.stored_run(&got[0]).unwrap();
        let mut compared = 0;
        for (column, stored) in &run.run {
            let Some(want) = json.get(column) else {
                continue; // key, model_version: not observables of the result
            };
            match (want.as_f64(), stored.as_f64()) {
                (Some(a), Some(b)) => assert_eq!(a.to_bits(), b.to_bits(), "runs.{column}"),
                _ => assert_eq!(want, stored, "runs.{column}"),
            }
            compared += 1;
        }
        assert!(
            compared >= RUN_COLUMNS.len() - 2,
            "{compared} columns compared"
        );
        // The observables are distinct numbers, so a swap of two columns shows; but
        // for `t_first_contact`, the first contact, which is one step (= `dt`) after the
        // start, as the disc starts a hair above the plate.
        let mut values: Vec<u64> = run
            .run
            .iter()
            .filter(|(c, _)| json.get(c.as_str()).is_some() && c.as_str() != "t_first_contact")
            .filter_map(|(_, v)| v.as_f64().map(f64::to_bits))
            .collect();
        let n = values.len();
        values.sort_unstable();
        values.dedup();
        assert_eq!(values.len(), n, "two observables of the test run are equal");
        for (i, f) in run.fragments.iter().enumerate() {
            assert_eq!(
                f["mass"].as_f64().unwrap().to_bits(),
                result.fragments[i].mass.to_bits()
            );
            assert_eq!(
                f["vy"].as_f64().unwrap().to_bits(),
                result.fragments[i].vy.to_bits()
            );
        }
    }

    #[test]
    fn jobs_and_results_read_back_as_stored() {
        let (_d, s, c) = stored();
        let done = s.done_jobs("t").unwrap();
        assert_eq!(done.len(), 3);
        assert!(s.done_jobs("nope").is_err());
        let job = s.job(&done[0].key).unwrap();
        assert_eq!(job.status, "done");
        let want = c.jobs.iter().find(|j| j.key == done[0].key).unwrap();
        assert_eq!(job.params, want.params);
        assert!(job.code_version.is_some());
        let r = fake_result(&want.params);
        let run = s.stored_run(&done[0].key).unwrap();
        assert_eq!(run.run.len(), RUN_COLUMNS.len());
        assert_eq!(
            run.run["m_max"].as_f64().unwrap().to_bits(),
            r.m_max.to_bits()
        );
        assert_eq!(run.run["stop_reason"], "settled");
        assert_eq!(run.fragments.len(), r.fragments.len());
        assert_eq!(run.series.len(), r.series.len());
        assert_eq!(run.breaks.len(), r.breaks.len());
        assert_eq!(run.breaks[0]["step"], 0);
        assert!(!run.fragments[0].contains_key("key") && !run.fragments[0].contains_key("idx"));
        let pending = c
            .jobs
            .iter()
            .find(|j| !done.iter().any(|d| d.key == j.key))
            .unwrap();
        assert_eq!(s.stored_run(&pending.key).unwrap(), StoredRun::default());
        assert!(s.now_utc().unwrap().ends_with('Z'));
    }
}
