//! Folding shard databases into a target by job key (`shatter merge`, docs/ARCHITECTURE.md
//! "Scale-out"). Each shard is attached (`ATTACH DATABASE`) and copied with
//! `INSERT ... SELECT` in one `BEGIN IMMEDIATE` transaction, so a merge interrupted at
//! any moment leaves every shard either fully merged or not at all. Nothing is
//! written to a shard; it is attached read-write only so that SQLite recovers the WAL
//! of a killed writer and removes the `-wal` and `-shm` files when it is detached (in
//! a folder this process cannot write, it is attached `immutable=1`, and refused if
//! its `-wal` holds data).
//!
//! The rules, per job key:
//! - done in the shard, not done in the target: the job row (with its provenance:
//!   host, pid, code version, timestamps, wall time) and its `runs`, `fragment_rows`,
//!   `series_rows` and `break_rows` are copied; the run gets a new `run_id` in the
//!   target, and its rows are mapped to it by job key;
//! - done in both: nothing changes (a done job is never overwritten);
//! - pending, running or failed in the shard: the job is registered only if the
//!   target lacks it (`failed` stays failed with its error, the others become
//!   `pending`), so a shard whose process was killed contributes exactly its finished
//!   jobs.
//!
//! Campaigns, their job lists and their refined velocities (`refinements`) are
//! unioned, except that a campaign's jobs stay of
//! one model version: jobs of an older binary's model merge under their own keys, but
//! are not linked to a campaign that the target holds with jobs of another version.
//! Merging the same shard again changes nothing.
//!
//! A shard of an older schema version is read from a migrated copy: it is copied
//! (`VACUUM INTO`, which reads its `-wal` too) into a temporary folder, the copy is
//! migrated as `shatter run` would migrate it, and the copy is merged; the shard
//! itself is not changed. A shard is refused, before anything is written, when it has
//! a newer schema version (or none); when it is damaged (`PRAGMA quick_check` fails,
//! a job's parameter columns or key disagree with its `params_json`, or a run's
//! `fragments`, `breaks` or `series` rows are not as many as the run itself says); or
//! when a job done on both sides has different results (observables, fragments,
//! series or breaks; the timings `wall_seconds` and `polygon_steps_per_second` and the
//! provenance may differ).
//!
//! A run that a lean export wrote without its break and series rows (it has a
//! `lean_runs` row, see `store::export`) is not damaged: it must have no such rows, and
//! its series summary must count the samples its run says. Its `lean_runs` row is
//! copied with it, so the target knows, too, that the rows were left out on purpose;
//! for a job done on both sides of which either is lean, the break and series rows
//! are not compared (the observables and fragments are). [`Store::check_shard`] makes the checks that need no
//! target, read-only, so that a caller can check every shard before creating one.

use std::path::{Path, PathBuf};

use rusqlite::types::ValueRef;
use rusqlite::{params, Connection, OptionalExtension, Transaction};
use thiserror::Error;

use super::db::{open_ro, read_immutable, MigratedCopy, Store, StoreError, SCHEMA_VERSION};
use crate::campaign::job_key_of_version;
use crate::sim::Params;

/// The schema name under which a shard is attached.
const SHARD: &str = "shard";

/// Tables copied for each newly merged done job, parents first.
const RESULT_TABLES: [&str; 4] = ["runs", "fragments", "series", "breaks"];

/// The tables of a run's rows, which refer to it by `run_id` (`lean_runs`: the
/// summary of the rows a lean export left out).
const CHILD_TABLES: [&str; 4] = ["fragment_rows", "series_rows", "break_rows", "lean_runs"];

/// Columns of `runs` that two runs of the same job may differ in (timings).
const RUN_TIMINGS: [&str; 2] = ["wall_seconds", "polygon_steps_per_second"];

/// The parameter columns of `jobs`, which two databases must agree on for a key.
const JOB_PARAMS: [&str; 7] = [
    "model_version",
    "radius",
    "v0",
    "theta",
    "seed",
    "vn",
    "params_json",
];

/// Why a shard could not be merged. Every variant names the shard file.
#[derive(Debug, Error)]
pub enum MergeError {
    /// The shard file does not exist.
    #[error("{0}: no such shard database")]
    Missing(String),
    /// The shard is the target itself.
    #[error("{0}: is the target database itself; nothing to merge")]
    SelfMerge(String),
    /// The shard was written with another schema.
    #[error("{path}: schema version {found} differs from this binary's {expected}; merge it with the shatter that wrote it")]
    Schema {
        /// The shard.
        path: String,
        /// Its `user_version`.
        found: usize,
        /// This binary's schema version.
        expected: usize,
    },
    /// A campaign name used in the shard and the target with different models.
    #[error(
        "{path}: campaign `{name}` has a different model than in the target; refusing to mix them"
    )]
    CampaignConflict {
        /// The shard.
        path: String,
        /// The campaign name.
        name: String,
    },
    /// A damaged shard: failed integrity check, rows missing or inconsistent.
    #[error("{path}: the shard is damaged: {detail}; nothing merged")]
    Damaged {
        /// The shard.
        path: String,
        /// What is wrong (naming the job key where there is one).
        detail: String,
    },
    /// A shard that cannot be read completely from where it is.
    #[error("{path}: {detail}")]
    Unreadable {
        /// The shard.
        path: String,
        /// Why.
        detail: String,
    },
    /// A job done in both databases with different results.
    #[error("{path}: job {key}: {field} is {ours} in the shard and {theirs} in the target; the same job must give the same results, nothing merged")]
    Conflict {
        /// The shard.
        path: String,
        /// The job key.
        key: String,
        /// Table, row and column, e.g. `fragments[3].mass`.
        field: String,
        /// The shard's value.
        ours: String,
        /// The target's value.
        theirs: String,
    },
    /// Writing the target failed (the shard is not to blame).
    #[error("{target}: writing the jobs of {path}: {source}")]
    Target {
        /// The target database.
        target: String,
        /// The shard.
        path: String,
        /// The error.
        #[source]
        source: rusqlite::Error,
    },
    /// An SQLite error while reading the shard or writing the target.
    #[error("{path}: {source}")]
    Sqlite {
        /// The shard.
        path: String,
        /// The error.
        #[source]
        source: rusqlite::Error,
    },
    /// The target store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// What merging one shard did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ShardMerge {
    /// Campaigns the target did not have.
    pub campaigns_added: usize,
    /// Done jobs copied into the target (with their results).
    pub done_added: usize,
    /// Done jobs the target already had done (left as they were).
    pub already_present: usize,
    /// Jobs not done in the shard (pending, running, failed): no results copied.
    pub skipped: usize,
    /// Of the skipped, those the target lacked and that were registered there.
    pub registered: usize,
    /// Of the done jobs added, those a lean export wrote without their break and
    /// series rows.
    pub lean_added: usize,
}

impl ShardMerge {
    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: &ShardMerge) {
        self.campaigns_added += other.campaigns_added;
        self.done_added += other.done_added;
        self.already_present += other.already_present;
        self.skipped += other.skipped;
        self.registered += other.registered;
        self.lean_added += other.lean_added;
    }
}

/// The shard's name for messages and whether it must be read `immutable=1`; an error
/// if it is not a file or cannot be read.
fn shard_file(shard: &Path) -> Result<(String, bool), MergeError> {
    let name = shard.display().to_string();
    if !shard.is_file() {
        return Err(MergeError::Missing(name));
    }
    match read_immutable(shard) {
        Ok(immutable) => Ok((name, immutable)),
        Err(detail) => Err(MergeError::Unreadable { path: name, detail }),
    }
}

impl Store {
    /// Checks the shard database at `shard` on its own, read-only: schema and model
    /// version, integrity, and its rows against themselves (see the module docs).
    pub fn check_shard(shard: &Path) -> Result<(), MergeError> {
        let (name, immutable) = shard_file(shard)?;
        let sql = |source| MergeError::Sqlite {
            path: name.clone(),
            source,
        };
        let source = ShardSource::new(shard, &name, immutable)?;
        let conn = open_ro(&source.path, source.immutable).map_err(sql)?;
        check_version(&conn, "main", &name)?;
        check_contents(&conn, "main", &name)
    }

    /// Folds the shard database at `shard` into this store (see the module docs), in
    /// one transaction. Refuses a shard of another schema or model version, a damaged
    /// one, and one whose results conflict with the target's.
    pub fn merge_shard(&mut self, shard: &Path) -> Result<ShardMerge, MergeError> {
        let (name, immutable) = shard_file(shard)?;
        if same_file(shard, self.path()) {
            return Err(MergeError::SelfMerge(name));
        }
        let sql = |source| MergeError::Sqlite {
            path: name.clone(),
            source,
        };
        let source = ShardSource::new(shard, &name, immutable)?;
        let uri = if source.immutable {
            format!("{}?mode=ro&immutable=1", super::db::file_uri(&source.path))
        } else {
            shard_uri(&source.path)
        };
        self.conn
            .execute(&format!("ATTACH DATABASE ?1 AS {SHARD}"), [uri])
            .map_err(sql)?;
        let result = self.merge_attached(&name);
        let detached = self
            .conn
            .execute(&format!("DETACH DATABASE {SHARD}"), [])
            .map_err(sql);
        let counts = result?;
        detached?;
        Ok(counts)
    }

    fn merge_attached(&mut self, name: &str) -> Result<ShardMerge, MergeError> {
        let sql = |source| MergeError::Sqlite {
            path: name.to_string(),
            source,
        };
        check_version(&self.conn, SHARD, name)?;
        let target = self.path_str();
        let tx = self
            .conn
            .transaction()
            .map_err(|source| MergeError::Target {
                target: target.clone(),
                path: name.to_string(),
                source,
            })?;
        check_contents(&tx, SHARD, name)?;
        let counts = merge_in(&tx, name, &target)?;
        tx.commit().map_err(sql)?;
        Ok(counts)
    }
}

/// Where a shard is read from: the file itself, or for a shard of an older schema
/// version a migrated copy in a temporary folder ([`MigratedCopy`]).
struct ShardSource {
    /// The file to read.
    path: PathBuf,
    /// Whether it must be read `immutable=1`.
    immutable: bool,
    /// The migrated copy that `path` names, if it is one (removed with this).
    _copy: Option<MigratedCopy>,
}

impl ShardSource {
    /// The shard `shard` (named `name` in messages) as it can be merged: itself when
    /// its schema is this binary's; a migrated copy when it is older (1 or more); an
    /// error when it is newer or has none.
    fn new(shard: &Path, name: &str, immutable: bool) -> Result<ShardSource, MergeError> {
        let sql = |source| MergeError::Sqlite {
            path: name.to_string(),
            source,
        };
        let found = {
            let conn = open_ro(shard, immutable).map_err(sql)?;
            let v: i64 = conn
                .query_row("PRAGMA user_version", [], |r| r.get(0))
                .map_err(sql)?;
            v.max(0) as usize
        };
        let itself = ShardSource {
            path: shard.to_path_buf(),
            immutable,
            _copy: None,
        };
        if found == 0 || found >= *SCHEMA_VERSION {
            // This schema; or one check_version refuses with its message.
            return Ok(itself);
        }
        let copy =
            MigratedCopy::new(shard, immutable).map_err(|detail| MergeError::Unreadable {
                path: name.to_string(),
                detail: format!("schema version {found}: {detail}"),
            })?;
        Ok(ShardSource {
            path: copy.path().to_path_buf(),
            immutable: false,
            _copy: Some(copy),
        })
    }
}

/// Refuses a database `schema` of another schema version than this binary's.
fn check_version(conn: &Connection, schema: &str, name: &str) -> Result<(), MergeError> {
    let found: i64 = conn
        .query_row(&format!("PRAGMA {schema}.user_version"), [], |r| r.get(0))
        .map_err(|source| MergeError::Sqlite {
            path: name.to_string(),
            source,
        })?;
    let found = found.max(0) as usize;
    if found != *SCHEMA_VERSION {
        return Err(MergeError::Schema {
            path: name.to_string(),
            found,
            expected: *SCHEMA_VERSION,
        });
    }
    Ok(())
}

/// The checks of a shard that need no target: integrity, model version, each job's
/// parameters against its `params_json` and key, each run's rows against its counts.
fn check_contents(conn: &Connection, s: &str, name: &str) -> Result<(), MergeError> {
    let sql = |source| MergeError::Sqlite {
        path: name.to_string(),
        source,
    };
    let damaged = |detail: String| MergeError::Damaged {
        path: name.to_string(),
        detail,
    };
    let integrity: String = conn
        .query_row(&format!("PRAGMA {s}.quick_check(1)"), [], |r| r.get(0))
        .map_err(sql)?;
    if integrity != "ok" {
        return Err(damaged(format!("integrity check: {integrity}")));
    }
    // Every job: its columns and key follow from its parameters.
    let mut stmt = conn
        .prepare(&format!(
            "SELECT key, radius, v0, theta, seed, vn, params_json, model_version FROM {s}.jobs ORDER BY key"
        ))
        .map_err(sql)?;
    let mut rows = stmt.query([]).map_err(sql)?;
    while let Some(r) = rows.next().map_err(sql)? {
        let key: String = r.get(0).map_err(sql)?;
        let json: String = r.get(6).map_err(sql)?;
        let p: Params = serde_json::from_str(&json).map_err(|e| {
            damaged(format!(
                "job {key}: params_json is not a parameter set: {e}"
            ))
        })?;
        let columns: [(&str, f64, f64); 5] = [
            ("radius", r.get(1).map_err(sql)?, p.radius),
            ("v0", r.get(2).map_err(sql)?, p.v0),
            ("theta", r.get(3).map_err(sql)?, p.theta),
            (
                "seed",
                r.get::<_, i64>(4).map_err(sql)? as f64,
                p.seed as f64,
            ),
            ("vn", r.get(5).map_err(sql)?, p.vn()),
        ];
        for (column, stored, from_json) in columns {
            if stored.to_bits() != from_json.to_bits() {
                return Err(damaged(format!(
                    "job {key}: jobs.{column} is {stored} but its params_json says {from_json}"
                )));
            }
        }
        // Jobs of another model version (an older binary's) keep their own keys.
        let version: i64 = r.get(7).map_err(sql)?;
        let want = u32::try_from(version)
            .map(|v| job_key_of_version(&p, v))
            .unwrap_or_default();
        if want != key {
            return Err(damaged(format!(
                "job {key}: its params_json hashes to another key ({want})"
            )));
        }
    }
    drop(rows);
    drop(stmt);

    // Every job's results: exactly when done, as many rows as the run says. The
    // simulator samples the series at step 0, every `series_every` steps, and at
    // the last step: 1 + ceil(steps / series_every) samples.
    let mut stmt = conn
        .prepare(&format!(
            "SELECT j.key, j.status = 'done', r.key IS NOT NULL,
                 r.n_fragments, (SELECT count(*) FROM {s}.fragments f WHERE f.key = j.key),
                 r.n_broken, (SELECT count(*) FROM {s}.breaks b WHERE b.key = j.key),
                 r.steps, json_extract(j.params_json, '$.series_every'),
                 (SELECT count(*) FROM {s}.series x WHERE x.key = j.key),
                 l.series_samples
             FROM {s}.jobs j LEFT JOIN {s}.runs r ON r.key = j.key
             LEFT JOIN {s}.lean_runs l ON l.run_id = r.run_id ORDER BY j.key"
        ))
        .map_err(sql)?;
    let mut rows = stmt.query([]).map_err(sql)?;
    while let Some(r) = rows.next().map_err(sql)? {
        let key: String = r.get(0).map_err(sql)?;
        let done: bool = r.get(1).map_err(sql)?;
        let has_run: bool = r.get(2).map_err(sql)?;
        let n = |i| r.get::<_, Option<i64>>(i).map_err(sql);
        let (fragments, breaks, series) = (n(4)?, n(6)?, n(9)?);
        if !done {
            if has_run || fragments != Some(0) || breaks != Some(0) || series != Some(0) {
                return Err(damaged(format!("job {key} has results but is not done")));
            }
            continue;
        }
        if !has_run {
            return Err(damaged(format!("job {key} is done but has no results")));
        }
        let every = n(8)?.filter(|&e| e > 0);
        let expected_series = match (n(7)?, every) {
            (Some(steps), Some(every)) => Some(1 + (steps + every - 1) / every),
            _ => None,
        };
        let lean = n(10)?;
        if let Some(samples) = lean {
            // Rows left out by a lean export: none stored, as many summarised as the
            // run took.
            if breaks != Some(0) || series != Some(0) {
                return Err(damaged(format!(
                    "job {key}: a lean export left out its break and series rows, yet {} break and {} series rows are stored",
                    breaks.unwrap_or(0),
                    series.unwrap_or(0)
                )));
            }
            if expected_series.is_some_and(|want| want != samples) {
                return Err(damaged(format!(
                    "job {key}: its lean summary counts {samples} series samples, its run says {}",
                    expected_series.unwrap_or(0)
                )));
            }
        }
        for (what, want, got) in [
            ("fragments", n(3)?, fragments),
            ("breaks", n(5)?, breaks),
            ("series", expected_series, series),
        ] {
            if lean.is_some() && what != "fragments" {
                continue;
            }
            if want != got {
                let show = |x: Option<i64>| x.map_or("?".to_string(), |x| x.to_string());
                return Err(damaged(format!(
                    "job {key}: {} {what} rows, its run says {}",
                    show(got),
                    show(want)
                )));
            }
        }
    }
    drop(rows);
    drop(stmt);
    for table in CHILD_TABLES {
        let orphan: Option<i64> = conn
            .query_row(
                &format!(
                    "SELECT run_id FROM {s}.{table}
                     WHERE run_id NOT IN (SELECT run_id FROM {s}.runs) LIMIT 1"
                ),
                [],
                |r| r.get(0),
            )
            .optional()
            .map_err(sql)?;
        if let Some(id) = orphan {
            return Err(damaged(format!(
                "{table} rows of run_id {id}, which has no run"
            )));
        }
    }
    Ok(())
}

/// Refuses a shard whose jobs present in the target have other parameters there, or
/// whose jobs done on both sides have other results (`temp.merge_common`: the keys
/// done on both sides).
fn check_conflicts(tx: &Transaction, name: &str) -> Result<(), MergeError> {
    let sql = |source| MergeError::Sqlite {
        path: name.to_string(),
        source,
    };
    let conflict =
        |key: String, field: String, ours: String, theirs: String| MergeError::Conflict {
            path: name.to_string(),
            key,
            field,
            ours,
            theirs,
        };
    // The first differing column of two joined rows `s` and `m`, or NULL.
    let first_difference = |cols: &[String]| -> String {
        let cases: Vec<String> = cols
            .iter()
            .map(|c| format!("CASE WHEN s.{c} IS NOT m.{c} THEN '{c}' END"))
            .collect();
        if cases.len() == 1 {
            cases[0].clone()
        } else {
            format!("coalesce({})", cases.join(", "))
        }
    };
    let value = |table: &str, key: &str, idx: Option<i64>, col: &str, schema: &str| {
        let q = match idx {
            Some(_) => format!("SELECT {col} FROM {schema}.{table} WHERE key = ?1 AND idx = ?2"),
            None => format!("SELECT {col} FROM {schema}.{table} WHERE key = ?1"),
        };
        let shown = |r: &rusqlite::Row<'_>| Ok(show(r.get_ref(0)?));
        match idx {
            Some(i) => tx.query_row(&q, params![key, i], shown),
            None => tx.query_row(&q, params![key], shown),
        }
        .optional()
        .map(|v| v.unwrap_or_else(|| "missing".into()))
    };

    let job_cols: Vec<String> = JOB_PARAMS.iter().map(|c| c.to_string()).collect();
    let found: Option<(String, String)> = tx
        .query_row(
            &format!(
                "SELECT key, field FROM (SELECT s.key, {} AS field
                     FROM {SHARD}.jobs s JOIN main.jobs m ON m.key = s.key)
                 WHERE field IS NOT NULL ORDER BY key LIMIT 1",
                first_difference(&job_cols)
            ),
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .optional()
        .map_err(sql)?;
    if let Some((key, col)) = found {
        let ours = value("jobs", &key, None, &col, SHARD).map_err(sql)?;
        let theirs = value("jobs", &key, None, &col, "main").map_err(sql)?;
        return Err(conflict(key, format!("jobs.{col}"), ours, theirs));
    }

    for table in RESULT_TABLES {
        let cols: Vec<String> = columns(tx, table)
            .map_err(sql)?
            .split(", ")
            .filter(|c| !matches!(*c, "key" | "idx" | "run_id") && !RUN_TIMINGS.contains(c))
            .map(String::from)
            .collect();
        let keyed = table != "runs";
        let on = if keyed {
            "m.key = s.key AND m.idx = s.idx"
        } else {
            "m.key = s.key"
        };
        let idx = if keyed { "s.idx" } else { "NULL" };
        // Break and series rows only where neither side is lean.
        let common = match table {
            "series" | "breaks" => "temp.merge_full",
            _ => "temp.merge_common",
        };
        // Rows of the shard that differ from, or are missing in, the target.
        let found: Option<(String, Option<i64>, String)> = tx
            .query_row(
                &format!(
                    "SELECT key, idx, field FROM (
                         SELECT s.key AS key, {idx} AS idx,
                             CASE WHEN m.key IS NULL THEN '' ELSE {} END AS field
                         FROM {SHARD}.{table} s LEFT JOIN main.{table} m ON {on}
                         WHERE s.key IN (SELECT key FROM {common}))
                     WHERE field IS NOT NULL ORDER BY key, idx LIMIT 1",
                    first_difference(&cols)
                ),
                [],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .optional()
            .map_err(sql)?;
        if let Some((key, idx, col)) = found {
            let at = idx.map_or(String::new(), |i| format!("[{i}]"));
            if col.is_empty() {
                return Err(conflict(
                    key,
                    format!("{table}{at}"),
                    "present".into(),
                    "missing".into(),
                ));
            }
            let ours = value(table, &key, idx, &col, SHARD).map_err(sql)?;
            let theirs = value(table, &key, idx, &col, "main").map_err(sql)?;
            return Err(conflict(key, format!("{table}{at}.{col}"), ours, theirs));
        }
        if keyed {
            // Rows the target has and the shard lacks.
            let found: Option<(String, i64)> = tx
                .query_row(
                    &format!(
                        "SELECT m.key, m.idx FROM main.{table} m
                         WHERE m.key IN (SELECT key FROM {common})
                           AND NOT EXISTS (SELECT 1 FROM {SHARD}.{table} s
                                           WHERE s.key = m.key AND s.idx = m.idx)
                         ORDER BY m.key, m.idx LIMIT 1"
                    ),
                    [],
                    |r| Ok((r.get(0)?, r.get(1)?)),
                )
                .optional()
                .map_err(sql)?;
            if let Some((key, i)) = found {
                return Err(conflict(
                    key,
                    format!("{table}[{i}]"),
                    "missing".into(),
                    "present".into(),
                ));
            }
        }
    }
    Ok(())
}

/// A stored value as the user would write it.
fn show(v: ValueRef<'_>) -> String {
    match v {
        ValueRef::Null => "NULL".into(),
        ValueRef::Integer(i) => i.to_string(),
        ValueRef::Real(x) => format!("{x:?}"),
        ValueRef::Text(t) => format!("'{}'", String::from_utf8_lossy(t)),
        ValueRef::Blob(b) => format!("<{} bytes>", b.len()),
    }
}

/// The merge proper, inside the target's transaction, with the shard attached and
/// checked on its own ([`check_contents`]).
fn merge_in(tx: &Transaction, name: &str, target: &str) -> Result<ShardMerge, MergeError> {
    let sql = |source| MergeError::Sqlite {
        path: name.to_string(),
        source,
    };
    let write = |source| MergeError::Target {
        target: target.to_string(),
        path: name.to_string(),
        source,
    };
    // Refusals first: nothing is written for a shard that cannot be merged.
    let conflict: Option<String> = tx
        .query_row(
            &format!(
                "SELECT s.name FROM {SHARD}.campaigns s JOIN main.campaigns m ON m.name = s.name
                 WHERE m.model_json != s.model_json ORDER BY s.name LIMIT 1"
            ),
            [],
            |r| r.get(0),
        )
        .optional()
        .map_err(sql)?;
    if let Some(campaign) = conflict {
        return Err(MergeError::CampaignConflict {
            path: name.to_string(),
            name: campaign,
        });
    }

    // The done jobs this shard brings (done there, not done here), and those done on
    // both sides (whose results must agree).
    tx.execute_batch(&format!(
        "DROP TABLE IF EXISTS temp.merge_new;
         CREATE TEMP TABLE merge_new (key TEXT PRIMARY KEY) WITHOUT ROWID;
         INSERT INTO temp.merge_new (key)
             SELECT s.key FROM {SHARD}.jobs s LEFT JOIN main.jobs m ON m.key = s.key
             WHERE s.status = 'done' AND (m.key IS NULL OR m.status != 'done');
         DROP TABLE IF EXISTS temp.merge_common;
         CREATE TEMP TABLE merge_common (key TEXT PRIMARY KEY) WITHOUT ROWID;
         INSERT INTO temp.merge_common (key)
             SELECT s.key FROM {SHARD}.jobs s JOIN main.jobs m ON m.key = s.key
             WHERE s.status = 'done' AND m.status = 'done';
         DROP TABLE IF EXISTS temp.merge_full;
         CREATE TEMP TABLE merge_full (key TEXT PRIMARY KEY) WITHOUT ROWID;
         INSERT INTO temp.merge_full (key)
             SELECT key FROM temp.merge_common
             WHERE key NOT IN (SELECT r.key FROM {SHARD}.runs r
                               JOIN {SHARD}.lean_runs l ON l.run_id = r.run_id)
               AND key NOT IN (SELECT r.key FROM main.runs r
                               JOIN main.lean_runs l ON l.run_id = r.run_id);"
    ))
    .map_err(write)?;
    check_conflicts(tx, name)?;

    let count = |q: &str| -> Result<usize, MergeError> {
        tx.query_row(q, [], |r| r.get::<_, i64>(0))
            .map(|n| n.max(0) as usize)
            .map_err(sql)
    };
    let done_in_shard = count(&format!(
        "SELECT count(*) FROM {SHARD}.jobs WHERE status = 'done'"
    ))?;
    let skipped = count(&format!(
        "SELECT count(*) FROM {SHARD}.jobs WHERE status != 'done'"
    ))?;
    let done_added = count("SELECT count(*) FROM temp.merge_new")?;
    let lean_added = count(&format!(
        "SELECT count(*) FROM {SHARD}.lean_runs l JOIN {SHARD}.runs r ON r.run_id = l.run_id
         WHERE r.key IN (SELECT key FROM temp.merge_new)"
    ))?;

    // Campaigns: add the missing ones; take a newer spec (an extended sweep).
    let campaigns_added = tx
        .execute(
            &format!(
                "INSERT INTO main.campaigns ({c}) SELECT {c} FROM {SHARD}.campaigns
                 WHERE name NOT IN (SELECT name FROM main.campaigns)",
                c = columns(tx, "campaigns").map_err(sql)?
            ),
            [],
        )
        .map_err(write)?;
    tx.execute(
        &format!(
            "UPDATE main.campaigns AS m SET description = s.description,
                 spec_file = s.spec_file, spec_json = s.spec_json, updated_at = s.updated_at
             FROM {SHARD}.campaigns AS s
             WHERE s.name = m.name AND s.updated_at > m.updated_at"
        ),
        [],
    )
    .map_err(write)?;

    // Jobs the target lacks and the shard has not finished: registered. A failed job
    // stays failed (with its error and where it ran); the claims of the shard's
    // processes mean nothing here, so running ones become pending.
    let job_cols = columns(tx, "jobs").map_err(sql)?;
    let registered_values: Vec<String> = job_cols
        .split(", ")
        .map(|c| match c {
            "status" => "CASE WHEN status = 'failed' THEN 'failed' ELSE 'pending' END".to_string(),
            "host" | "pid" | "lease_until" | "started_at" => {
                format!("CASE WHEN status = 'failed' THEN {c} END")
            }
            _ => c.to_string(),
        })
        .collect();
    let registered = tx
        .execute(
            &format!(
                "INSERT INTO main.jobs ({job_cols}) SELECT {} FROM {SHARD}.jobs
                 WHERE status != 'done' AND key NOT IN (SELECT key FROM main.jobs)",
                registered_values.join(", ")
            ),
            [],
        )
        .map_err(write)?;

    // Done jobs: the job row with its provenance, then its results.
    let assignments: Vec<String> = job_cols
        .split(", ")
        .filter(|c| *c != "key")
        .map(|c| format!("{c} = excluded.{c}"))
        .collect();
    tx.execute(
        &format!(
            "INSERT INTO main.jobs ({job_cols}) SELECT {job_cols} FROM {SHARD}.jobs
             WHERE key IN (SELECT key FROM temp.merge_new)
             ON CONFLICT (key) DO UPDATE SET {}",
            assignments.join(", ")
        ),
        [],
    )
    .map_err(write)?;
    // Defensive: a job not done here has no results, but never leave two copies.
    for table in CHILD_TABLES {
        tx.execute(
            &format!(
                "DELETE FROM main.{table} WHERE run_id IN (SELECT run_id FROM main.runs
                     WHERE key IN (SELECT key FROM temp.merge_new))"
            ),
            [],
        )
        .map_err(write)?;
    }
    tx.execute(
        "DELETE FROM main.runs WHERE key IN (SELECT key FROM temp.merge_new)",
        [],
    )
    .map_err(write)?;
    // Runs get new ids here; their rows follow them by key.
    let c = run_columns(tx).map_err(sql)?;
    tx.execute(
        &format!(
            "INSERT INTO main.runs ({c}) SELECT {c} FROM {SHARD}.runs
             WHERE key IN (SELECT key FROM temp.merge_new) ORDER BY key"
        ),
        [],
    )
    .map_err(write)?;
    for table in CHILD_TABLES {
        let cols: Vec<String> = columns(tx, table)
            .map_err(sql)?
            .split(", ")
            .filter(|c| *c != "run_id")
            .map(String::from)
            .collect();
        let into = cols.join(", ");
        let from: Vec<String> = cols.iter().map(|c| format!("s.{c}")).collect();
        tx.execute(
            &format!(
                "INSERT INTO main.{table} (run_id, {into})
                 SELECT m.run_id, {} FROM {SHARD}.{table} s
                 JOIN {SHARD}.runs sr ON sr.run_id = s.run_id
                 JOIN main.runs m ON m.key = sr.key
                 WHERE sr.key IN (SELECT key FROM temp.merge_new)",
                from.join(", ")
            ),
            [],
        )
        .map_err(write)?;
    }

    // Campaign membership: the union, but a campaign's jobs stay of one model
    // version: a shard's links to jobs of another version than the target's links of
    // the same campaign are left out (an old export merged into a campaign that was
    // run again by a newer binary), so that no report mixes two models.
    let c = columns(tx, "campaign_jobs").map_err(sql)?;
    let from: Vec<String> = c.split(", ").map(|x| format!("s.{x}")).collect();
    tx.execute_batch(
        "CREATE TEMP TABLE merge_versions AS
             SELECT DISTINCT t.campaign, tj.model_version FROM main.campaign_jobs t
             JOIN main.jobs tj ON tj.key = t.key",
    )
    .map_err(write)?;
    tx.execute(
        &format!(
            "INSERT OR IGNORE INTO main.campaign_jobs ({c}) SELECT {} FROM {SHARD}.campaign_jobs s
             JOIN {SHARD}.jobs sj ON sj.key = s.key
             WHERE NOT EXISTS (SELECT 1 FROM temp.merge_versions v
                 WHERE v.campaign = s.campaign AND v.model_version != sj.model_version)",
            from.join(", ")
        ),
        [],
    )
    .map_err(write)?;
    tx.execute_batch("DROP TABLE temp.merge_versions;")
        .map_err(write)?;
    // The refined velocities: the union (the campaigns agree on their model).
    tx.execute(
        &format!("INSERT OR IGNORE INTO main.refinements SELECT * FROM {SHARD}.refinements"),
        [],
    )
    .map_err(write)?;
    tx.execute_batch(
        "DROP TABLE temp.merge_new; DROP TABLE temp.merge_common; DROP TABLE temp.merge_full;",
    )
    .map_err(write)?;

    Ok(ShardMerge {
        campaigns_added,
        done_added,
        already_present: done_in_shard - done_added,
        skipped,
        registered,
        lean_added,
    })
}

/// The columns of `runs` but `run_id` (ids are per database), comma separated.
fn run_columns(tx: &Transaction) -> Result<String, rusqlite::Error> {
    Ok(columns(tx, "runs")?
        .split(", ")
        .filter(|c| *c != "run_id")
        .collect::<Vec<_>>()
        .join(", "))
}

/// The columns of the target's `table`, comma separated, in schema order. Shard and
/// target have the same schema version, hence the same columns.
fn columns(tx: &Transaction, table: &str) -> Result<String, rusqlite::Error> {
    let mut stmt = tx.prepare("SELECT name FROM pragma_table_info(?1, 'main') ORDER BY cid")?;
    let names = stmt
        .query_map(params![table], |r| r.get::<_, String>(0))?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(names.join(", "))
}

/// A `file:` URI opening the existing `path` read-write without creating it.
fn shard_uri(path: &Path) -> String {
    format!("{}?mode=rw", super::db::file_uri(path))
}

/// Whether two paths name the same existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| -> Option<PathBuf> { p.canonicalize().ok() };
    matches!((canon(a), canon(b)), (Some(x), Some(y)) if x == y)
}

#[cfg(test)]
mod tests;
