//! Writing one campaign into a new, compact database (`shatter export`): its campaign
//! row, job list, refined velocities, jobs and their results, copied by key (runs get new `run_id`s,
//! their rows follow them), then `journal_mode=DELETE` and `VACUUM`, so that the
//! result is one file of minimal size, ready to commit and to `shatter merge` into a
//! working database. An existing file is never overwritten.
//!
//! A lean export ([`Detail::Lean`], `shatter export --lean`) keeps every job, run and
//! fragment, but the break and series rows of only the runs that a report can
//! picture: per grid point (a job's parameters but its seed, and its model
//! version), the done run of the lowest seed, which is the run that every crack
//! picture and time-series figure of `shatter report` takes at a velocity. Each other
//! run gets a `lean_runs` row with the summary of its series that the report reads in
//! their stead (the aggregates of [`SERIES_SUMMARY`]), so that the report of a lean
//! database is the report of the full one. A run that the source holds lean stays
//! lean, in either kind of export. A pictured export ([`Detail::Only`], `shatter export
//! --pictured`) is leaner still: the break and series rows of only the runs the
//! report pictures (per (R, theta) the lowest seed at the lowest v0, nearest v_c and at
//! the highest v0; the caller names them), so that, again, the report is the same.

use std::path::Path;

use super::db::{file_uri, Store, StoreError};

/// How much of each run an export keeps.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Detail {
    /// Every row of every run (but those a lean source already left out).
    #[default]
    Full,
    /// The break and series rows of the lowest seed of each grid point only; a
    /// series summary (`lean_runs`) for the other runs.
    Lean,
    /// The break and series rows of the runs with these job keys only (those that
    /// `shatter report` pictures: `report::pictured_runs`); a series summary for the
    /// other runs.
    Only(Vec<String>),
}

/// What an export wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Exported {
    /// Jobs of the campaign.
    pub jobs: usize,
    /// Of them, done jobs with their results.
    pub runs: usize,
    /// Of the runs, those written without their break and series rows (`lean_runs`).
    pub lean_runs: usize,
    /// Size of the file written, in bytes.
    pub bytes: u64,
}

/// The tables of a run's rows, their columns after `run_id`, and whether a lean run
/// keeps them.
const ROWS: [(&str, &str, bool); 3] = [
    ("fragment_rows", "idx, mass, n_polygons, x, y, vx, vy", true),
    (
        "series_rows",
        "idx, t, plate_force, e_kinetic, n_broken",
        false,
    ),
    ("break_rows", "idx, beam, i, j, t, step", false),
];

/// The columns of `lean_runs` after `run_id`.
const LEAN_COLUMNS: &str =
    "series_samples, t_first, t_last, e_kinetic_min, t_e_kinetic_min, t_contact_first, t_contact_last";

/// The series summary of the runs of `s`, a set of `(run, t, plate_force, e_kinetic)`
/// rows that the caller defines as a CTE before it: per run the sample count, the
/// first and last time, the smallest kinetic energy and the earliest time it is
/// reached, the first and last time of a positive plate force, in the columns of
/// [`LEAN_COLUMNS`] after `run`. `shatter report` summarises stored series with this
/// same query (`campaign_results`, `run` being the job key there), so a stored
/// summary stands in for the rows.
pub(crate) const SERIES_SUMMARY: &str = "
    a AS (SELECT run, COUNT(*) AS n, MIN(t) AS t0, MAX(t) AS t1, MIN(e_kinetic) AS ek,
                 MIN(CASE WHEN plate_force > 0 THEN t END) AS c0,
                 MAX(CASE WHEN plate_force > 0 THEN t END) AS c1
          FROM s GROUP BY run)
    SELECT a.run AS run, a.n AS series_samples, a.t0 AS t_first, a.t1 AS t_last,
           a.ek AS e_kinetic_min, MIN(s.t) AS t_e_kinetic_min, a.c0 AS t_contact_first,
           a.c1 AS t_contact_last
    FROM a JOIN s ON s.run = a.run AND s.e_kinetic = a.ek
    GROUP BY a.run";

impl Store {
    /// Writes campaign `name` of this store into the new database `out` with the rows
    /// `detail` says (see the module docs). Refuses an existing `out` and an unknown
    /// campaign; a failed export removes the file it began.
    pub fn export_campaign(
        &self,
        name: &str,
        out: &Path,
        detail: &Detail,
    ) -> Result<Exported, StoreError> {
        let out_name = out.display().to_string();
        if out.exists() {
            return Err(StoreError::Exists(out_name));
        }
        let known: i64 = self.conn.query_row(
            "SELECT count(*) FROM campaigns WHERE name = ?1",
            [name],
            |r| r.get(0),
        )?;
        if known == 0 {
            return Err(StoreError::NoSuchCampaign {
                name: name.to_string(),
                path: self.path_str(),
            });
        }
        let result = export_into(self.read_path(), name, out, detail);
        if result.is_err() {
            for suffix in ["", "-wal", "-shm"] {
                let mut p = out.as_os_str().to_owned();
                p.push(suffix);
                let _ = std::fs::remove_file(p);
            }
        }
        result
    }
}

fn export_into(
    source: &Path,
    name: &str,
    out: &Path,
    detail: &Detail,
) -> Result<Exported, StoreError> {
    let mut target = Store::open(out)?;
    let wrap = |source| StoreError::Open {
        path: out.display().to_string(),
        source,
    };
    target
        .conn
        .execute(
            "ATTACH DATABASE ?1 AS src",
            [format!("{}?mode=ro", file_uri(source))],
        )
        .map_err(wrap)?;
    let (jobs, runs, lean_runs) = {
        let tx = target.conn.transaction().map_err(wrap)?;
        tx.execute(
            "INSERT INTO campaigns SELECT * FROM src.campaigns WHERE name = ?1",
            [name],
        )
        .map_err(wrap)?;
        let jobs = tx
            .execute(
                "INSERT INTO jobs SELECT j.* FROM src.jobs j
                 WHERE j.key IN (SELECT key FROM src.campaign_jobs WHERE campaign = ?1)
                 ORDER BY j.key",
                [name],
            )
            .map_err(wrap)?;
        tx.execute(
            "INSERT INTO campaign_jobs SELECT * FROM src.campaign_jobs WHERE campaign = ?1",
            [name],
        )
        .map_err(wrap)?;
        tx.execute(
            "INSERT INTO refinements SELECT * FROM src.refinements WHERE campaign = ?1",
            [name],
        )
        .map_err(wrap)?;
        let cols: Vec<String> = {
            let mut stmt = tx
                .prepare("SELECT name FROM pragma_table_info('runs', 'main') ORDER BY cid")
                .map_err(wrap)?;
            let names = stmt
                .query_map([], |r| r.get::<_, String>(0))
                .map_err(wrap)?
                .collect::<Result<Vec<_>, _>>()
                .map_err(wrap)?;
            names.into_iter().filter(|c| c != "run_id").collect()
        };
        let c = cols.join(", ");
        let runs = tx
            .execute(
                &format!(
                    "INSERT INTO runs ({c}) SELECT {c} FROM src.runs
                     WHERE key IN (SELECT key FROM main.jobs WHERE status = 'done')
                     ORDER BY key"
                ),
                [],
            )
            .map_err(wrap)?;
        // Runs the source holds lean stay lean.
        tx.execute(
            &format!(
                "INSERT INTO main.lean_runs (run_id, {LEAN_COLUMNS})
                 SELECT m.run_id, {} FROM src.lean_runs l
                 JOIN src.runs sr ON sr.run_id = l.run_id
                 JOIN main.runs m ON m.key = sr.key
                 ORDER BY m.run_id",
                LEAN_COLUMNS
                    .split(", ")
                    .map(|c| format!("l.{c}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            [],
        )
        .map_err(wrap)?;
        if *detail != Detail::Full {
            tx.execute_batch("CREATE TEMP TABLE export_lean (run_id INTEGER PRIMARY KEY);")
                .map_err(wrap)?;
        }
        match detail {
            Detail::Full => {}
            // Per grid point (parameters but the seed, model version) the done run
            // of the lowest seed keeps its rows.
            Detail::Lean => tx
                .execute_batch(
                    "INSERT INTO temp.export_lean (run_id)
                     SELECT run_id FROM (
                         SELECT m.run_id, row_number() OVER (
                             PARTITION BY j.model_version, json_remove(j.params_json, '$.seed')
                             ORDER BY j.seed, j.key) AS rank
                         FROM main.runs m JOIN main.jobs j ON j.key = m.key)
                     WHERE rank > 1 AND run_id NOT IN (SELECT run_id FROM main.lean_runs);",
                )
                .map_err(wrap)?,
            // The named runs keep their rows.
            Detail::Only(keys) => {
                tx.execute_batch("CREATE TEMP TABLE export_keep (key TEXT PRIMARY KEY);")
                    .map_err(wrap)?;
                {
                    let mut insert = tx
                        .prepare("INSERT OR IGNORE INTO temp.export_keep (key) VALUES (?1)")
                        .map_err(wrap)?;
                    for k in keys {
                        insert.execute([k]).map_err(wrap)?;
                    }
                }
                tx.execute_batch(
                    "INSERT INTO temp.export_lean (run_id)
                     SELECT run_id FROM main.runs
                     WHERE key NOT IN (SELECT key FROM temp.export_keep)
                       AND run_id NOT IN (SELECT run_id FROM main.lean_runs);
                     DROP TABLE temp.export_keep;",
                )
                .map_err(wrap)?;
            }
        }
        if *detail != Detail::Full {
            // Every run that does not keep its rows (and is not lean already) gets its
            // summary, one of none if it has no series sample.
            tx.execute(
                &format!(
                    "INSERT INTO main.lean_runs (run_id, {LEAN_COLUMNS})
                     WITH s AS (SELECT m.run_id AS run, x.t, x.plate_force, x.e_kinetic
                           FROM temp.export_lean lean JOIN main.runs m ON m.run_id = lean.run_id
                           JOIN src.runs sr ON sr.key = m.key
                           JOIN src.series_rows x ON x.run_id = sr.run_id),
                     {SERIES_SUMMARY}"
                ),
                [],
            )
            .map_err(wrap)?;
            tx.execute_batch(
                "INSERT INTO main.lean_runs (run_id, series_samples)
                 SELECT run_id, 0 FROM temp.export_lean
                 WHERE run_id NOT IN (SELECT run_id FROM main.lean_runs);
                 DROP TABLE temp.export_lean;",
            )
            .map_err(wrap)?;
        }
        for (table, cols, lean_keeps) in ROWS {
            let from: Vec<String> = cols.split(", ").map(|c| format!("s.{c}")).collect();
            let kept = if lean_keeps {
                ""
            } else {
                "WHERE m.run_id NOT IN (SELECT run_id FROM main.lean_runs)"
            };
            tx.execute(
                &format!(
                    "INSERT INTO main.{table} (run_id, {cols})
                     SELECT m.run_id, {} FROM src.{table} s
                     JOIN src.runs sr ON sr.run_id = s.run_id
                     JOIN main.runs m ON m.key = sr.key
                     {kept}
                     ORDER BY m.run_id, s.idx",
                    from.join(", ")
                ),
                [],
            )
            .map_err(wrap)?;
        }
        let lean_runs: i64 = tx
            .query_row("SELECT count(*) FROM main.lean_runs", [], |r| r.get(0))
            .map_err(wrap)?;
        tx.commit().map_err(wrap)?;
        (jobs, runs, lean_runs as usize)
    };
    target
        .conn
        .execute("DETACH DATABASE src", [])
        .map_err(wrap)?;
    let mode: String = target
        .conn
        .query_row("PRAGMA journal_mode = DELETE", [], |r| r.get(0))
        .map_err(wrap)?;
    debug_assert_eq!(mode, "delete");
    target.conn.execute_batch("VACUUM").map_err(wrap)?;
    drop(target);
    let bytes = std::fs::metadata(out).map_or(0, |m| m.len());
    Ok(Exported {
        jobs,
        runs,
        lean_runs,
        bytes,
    })
}
