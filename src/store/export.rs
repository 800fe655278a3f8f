//! Writing one campaign into a new, compact database (`shatter export`): its campaign
//! row, job list, refined velocities, jobs and their results, copied by key (runs get new `run_id`s,
//! their rows follow them), then `journal_mode=DELETE` and `VACUUM`, so that the
//! result is one file of minimal size, ready to commit and to `shatter merge` into a
//! working database. An existing file is never overwritten.

use std::path::Path;

use super::db::{file_uri, Store, StoreError};

/// What an export wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Exported {
    /// Jobs of the campaign.
    pub jobs: usize,
    /// Of them, done jobs with their results.
    pub runs: usize,
    /// Size of the file written, in bytes.
    pub bytes: u64,
}

/// The tables of a run's rows and their columns after `run_id`.
const ROWS: [(&str, &str); 3] = [
    ("fragment_rows", "idx, mass, n_polygons, x, y, vx, vy"),
    ("series_rows", "idx, t, plate_force, e_kinetic, n_broken"),
    ("break_rows", "idx, beam, i, j, t, step"),
];

impl Store {
    /// Writes campaign `name` of this store into the new database `out` (see the
    /// module docs). Refuses an existing `out` and an unknown campaign; a failed
    /// export removes the file it began.
    pub fn export_campaign(&self, name: &str, out: &Path) -> Result<Exported, StoreError> {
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
        let result = export_into(self.read_path(), name, out);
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

fn export_into(source: &Path, name: &str, out: &Path) -> Result<Exported, StoreError> {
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
    let (jobs, runs) = {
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
        for (table, cols) in ROWS {
            let from: Vec<String> = cols.split(", ").map(|c| format!("s.{c}")).collect();
            tx.execute(
                &format!(
                    "INSERT INTO main.{table} (run_id, {cols})
                     SELECT m.run_id, {} FROM src.{table} s
                     JOIN src.runs sr ON sr.run_id = s.run_id
                     JOIN main.runs m ON m.key = sr.key
                     ORDER BY m.run_id, s.idx",
                    from.join(", ")
                ),
                [],
            )
            .map_err(wrap)?;
        }
        tx.commit().map_err(wrap)?;
        (jobs, runs)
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
    Ok(Exported { jobs, runs, bytes })
}
