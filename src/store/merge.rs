//! Folding shard databases into a target by job key (`shatter merge`, docs/ARCHITECTURE.md
//! "Scale-out"). Each shard is attached (`ATTACH DATABASE`) and copied with
//! `INSERT ... SELECT` in one `BEGIN IMMEDIATE` transaction, so a merge interrupted at
//! any moment leaves every shard either fully merged or not at all. Nothing is
//! written to a shard; it is attached read-write only so that SQLite recovers the WAL
//! of a killed writer and removes the `-wal` and `-shm` files when it is detached.
//!
//! The rules, per job key:
//! - done in the shard, not done in the target: the job row (with its provenance:
//!   host, pid, code version, timestamps, wall time) and its `runs`, `fragments`,
//!   `series` and `breaks` rows are copied;
//! - done in both: nothing changes (a done job is never overwritten);
//! - pending, running or failed in the shard: the job is registered only if the
//!   target lacks it (`failed` stays failed with its error, the others become
//!   `pending`), so a shard whose process was killed contributes exactly its finished
//!   jobs.
//!
//! Campaigns and their job lists are unioned. Merging the same shard again changes
//! nothing. A shard of another schema version, or with jobs of another model version,
//! is refused before anything is written.

use std::path::{Path, PathBuf};

use rusqlite::{params, Connection, OptionalExtension, Transaction};
use thiserror::Error;

use super::db::{Store, StoreError, SCHEMA_VERSION};
use crate::sim::MODEL_VERSION;

/// The schema name under which a shard is attached.
const SHARD: &str = "shard";

/// Tables copied for each newly merged done job, parents first.
const RESULT_TABLES: [&str; 4] = ["runs", "fragments", "series", "breaks"];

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
    /// The shard holds jobs of another model version.
    #[error("{path}: {count} job(s) of model version {found}, this binary's is {expected}; results of different models are never mixed")]
    Model {
        /// The shard.
        path: String,
        /// The first other model version found.
        found: i64,
        /// How many jobs have it.
        count: i64,
        /// This binary's [`MODEL_VERSION`].
        expected: u32,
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
    /// A job marked done in the shard without its `runs` row.
    #[error("{path}: job {key} is done but has no results; the shard is damaged")]
    Damaged {
        /// The shard.
        path: String,
        /// The job key.
        key: String,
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
}

impl ShardMerge {
    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: &ShardMerge) {
        self.campaigns_added += other.campaigns_added;
        self.done_added += other.done_added;
        self.already_present += other.already_present;
        self.skipped += other.skipped;
        self.registered += other.registered;
    }
}

impl Store {
    /// Folds the shard database at `shard` into this store (see the module docs), in
    /// one transaction. Refuses a shard of another schema or model version.
    pub fn merge_shard(&mut self, shard: &Path) -> Result<ShardMerge, MergeError> {
        let name = shard.display().to_string();
        if !shard.is_file() {
            return Err(MergeError::Missing(name));
        }
        if same_file(shard, self.path()) {
            return Err(MergeError::SelfMerge(name));
        }
        let sql = |source| MergeError::Sqlite {
            path: name.clone(),
            source,
        };
        self.conn
            .execute(
                &format!("ATTACH DATABASE ?1 AS {SHARD}"),
                [shard_uri(shard)],
            )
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
        let found = shard_schema_version(&self.conn).map_err(sql)?;
        if found != *SCHEMA_VERSION {
            return Err(MergeError::Schema {
                path: name.to_string(),
                found,
                expected: *SCHEMA_VERSION,
            });
        }
        let tx = self.conn.transaction().map_err(sql)?;
        let counts = merge_in(&tx, name)?;
        tx.commit().map_err(sql)?;
        Ok(counts)
    }
}

/// The merge proper, inside the target's transaction, with the shard attached.
fn merge_in(tx: &Transaction, name: &str) -> Result<ShardMerge, MergeError> {
    let sql = |source| MergeError::Sqlite {
        path: name.to_string(),
        source,
    };
    // Refusals first: nothing is written for a shard that cannot be merged.
    let other_model: Option<(i64, i64)> = tx
        .query_row(
            &format!(
                "SELECT model_version, count(*) FROM {SHARD}.jobs WHERE model_version != ?1
                 GROUP BY model_version ORDER BY model_version LIMIT 1"
            ),
            [MODEL_VERSION],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .optional()
        .map_err(sql)?;
    if let Some((found, count)) = other_model {
        return Err(MergeError::Model {
            path: name.to_string(),
            found,
            count,
            expected: MODEL_VERSION,
        });
    }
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

    // The done jobs this shard brings: done there, not done here.
    tx.execute_batch(&format!(
        "DROP TABLE IF EXISTS temp.merge_new;
         CREATE TEMP TABLE merge_new (key TEXT PRIMARY KEY) WITHOUT ROWID;
         INSERT INTO temp.merge_new (key)
             SELECT s.key FROM {SHARD}.jobs s LEFT JOIN main.jobs m ON m.key = s.key
             WHERE s.status = 'done' AND (m.key IS NULL OR m.status != 'done');"
    ))
    .map_err(sql)?;
    let damaged: Option<String> = tx
        .query_row(
            &format!(
                "SELECT n.key FROM temp.merge_new n
                 WHERE NOT EXISTS (SELECT 1 FROM {SHARD}.runs r WHERE r.key = n.key) LIMIT 1"
            ),
            [],
            |r| r.get(0),
        )
        .optional()
        .map_err(sql)?;
    if let Some(key) = damaged {
        return Err(MergeError::Damaged {
            path: name.to_string(),
            key,
        });
    }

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
        .map_err(sql)?;
    tx.execute(
        &format!(
            "UPDATE main.campaigns AS m SET description = s.description,
                 spec_file = s.spec_file, spec_json = s.spec_json, updated_at = s.updated_at
             FROM {SHARD}.campaigns AS s
             WHERE s.name = m.name AND s.updated_at > m.updated_at"
        ),
        [],
    )
    .map_err(sql)?;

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
        .map_err(sql)?;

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
    .map_err(sql)?;
    for table in RESULT_TABLES.iter().rev() {
        // Defensive: a job not done here has no results, but never leave two copies.
        tx.execute(
            &format!("DELETE FROM main.{table} WHERE key IN (SELECT key FROM temp.merge_new)"),
            [],
        )
        .map_err(sql)?;
    }
    for table in RESULT_TABLES {
        let c = columns(tx, table).map_err(sql)?;
        tx.execute(
            &format!(
                "INSERT INTO main.{table} ({c}) SELECT {c} FROM {SHARD}.{table}
                 WHERE key IN (SELECT key FROM temp.merge_new)"
            ),
            [],
        )
        .map_err(sql)?;
    }

    // Campaign membership: the union.
    let c = columns(tx, "campaign_jobs").map_err(sql)?;
    tx.execute(
        &format!(
            "INSERT OR IGNORE INTO main.campaign_jobs ({c}) SELECT {c} FROM {SHARD}.campaign_jobs"
        ),
        [],
    )
    .map_err(sql)?;
    tx.execute("DROP TABLE temp.merge_new", []).map_err(sql)?;

    Ok(ShardMerge {
        campaigns_added,
        done_added,
        already_present: done_in_shard - done_added,
        skipped,
        registered,
    })
}

/// The shard's `user_version`.
fn shard_schema_version(conn: &Connection) -> Result<usize, rusqlite::Error> {
    let v: i64 = conn.query_row(&format!("PRAGMA {SHARD}.user_version"), [], |r| r.get(0))?;
    Ok(v.max(0) as usize)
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

/// A `file:` URI opening the existing `path` without creating it (`%`, `?` and `#`
/// escaped).
fn shard_uri(path: &Path) -> String {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut uri = String::from("file:");
    for ch in abs.to_string_lossy().chars() {
        match ch {
            '%' => uri.push_str("%25"),
            '?' => uri.push_str("%3f"),
            '#' => uri.push_str("%23"),
            c => uri.push(c),
        }
    }
    uri.push_str("?mode=rw");
    uri
}

/// Whether two paths name the same existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| -> Option<PathBuf> { p.canonicalize().ok() };
    matches!((canon(a), canon(b)), (Some(x), Some(y)) if x == y)
}

#[cfg(test)]
mod tests;
