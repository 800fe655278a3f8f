//! Writing a job's outcome: its `runs` row, its `fragment_rows`, `series_rows` and
//! `break_rows` (referring to the run by its `run_id`), and its `done` status, all in
//! one transaction; or its `failed` status and message. Both
//! only take effect while the job is still claimed by the writing process, so a job
//! that was reclaimed meanwhile is never written twice.

use rusqlite::types::Value;
use rusqlite::{params, params_from_iter, Transaction};

use super::db::{Store, StoreError};
use super::jobs::{Worker, NOW};
use crate::sim::{RunResult, StopReason};

/// Declares the observables of a run that `runs` stores, once: each is a field of
/// [`RunResult`] and the column of the same name. From the list come
/// [`RUN_COLUMNS`] (the names, for the insert, the reads and the comparisons of
/// `verify`) and [`run_values`] (the values, in the same order); a field and its
/// column cannot be swapped, as both are the one identifier.
macro_rules! run_columns {
    ($($field:ident),* $(,)?) => {
        /// The `runs` columns besides `key`, named as in `simulate --json`.
        pub const RUN_COLUMNS: &[&str] = &[$(stringify!($field)),*];

        /// The values of [`RUN_COLUMNS`] of `r`, in their order.
        fn run_values(r: &RunResult) -> Vec<Value> {
            vec![$(r.$field.column_value()),*]
        }
    };
}

run_columns!(
    model_version,
    n_polygons,
    n_beams,
    n_broken,
    damage_ratio,
    n_fragments,
    m_total,
    m_max,
    m_2nd,
    moment_1,
    moment_2,
    m_avg,
    e0,
    e_kinetic_final,
    e_broken,
    plate_force_max,
    t_plate_force_max,
    t_first_contact,
    steps,
    dt,
    t_end,
    stop_reason,
    wall_seconds,
    polygon_steps_per_second,
);

/// A field of [`RunResult`] as the value of its `runs` column.
trait ColumnValue {
    fn column_value(&self) -> Value;
}

impl ColumnValue for f64 {
    fn column_value(&self) -> Value {
        Value::Real(*self)
    }
}

impl ColumnValue for u32 {
    fn column_value(&self) -> Value {
        Value::Integer(i64::from(*self))
    }
}

impl ColumnValue for u64 {
    /// As SQLite's signed integer (a step count far below 2^63).
    fn column_value(&self) -> Value {
        Value::Integer(*self as i64)
    }
}

impl ColumnValue for StopReason {
    fn column_value(&self) -> Value {
        Value::Text(self.as_str().to_string())
    }
}

impl Store {
    /// Stores `result` for `key` and marks it `done`, in one transaction. Returns
    /// false (and writes nothing) if `me` no longer holds the job.
    pub fn finish_done(
        &mut self,
        key: &str,
        result: &RunResult,
        wall_seconds: f64,
        me: &Worker,
    ) -> Result<bool, StoreError> {
        let tx = self.conn.transaction()?;
        if !mark(&tx, key, "done", None, wall_seconds, me)? {
            return Ok(false);
        }
        insert_result(&tx, key, result)?;
        tx.commit()?;
        Ok(true)
    }

    /// Marks `key` `failed` with `error`. Returns false if `me` no longer holds it.
    pub fn finish_failed(
        &mut self,
        key: &str,
        error: &str,
        wall_seconds: f64,
        me: &Worker,
    ) -> Result<bool, StoreError> {
        let tx = self.conn.transaction()?;
        if !mark(&tx, key, "failed", Some(error), wall_seconds, me)? {
            return Ok(false);
        }
        tx.commit()?;
        Ok(true)
    }
}

fn mark(
    tx: &Transaction,
    key: &str,
    status: &str,
    error: Option<&str>,
    wall_seconds: f64,
    me: &Worker,
) -> Result<bool, StoreError> {
    let mut stmt = tx.prepare_cached(&format!(
        "UPDATE jobs SET status = ?2, error = ?3, wall_seconds = ?4, finished_at = {NOW},
             lease_until = NULL
         WHERE key = ?1 AND status = 'running' AND host = ?5 AND pid = ?6"
    ))?;
    let n = stmt.execute(params![key, status, error, wall_seconds, me.host, me.pid])?;
    Ok(n == 1)
}

fn insert_result(tx: &Transaction, key: &str, r: &RunResult) -> Result<(), StoreError> {
    let placeholders: Vec<String> = (1..=RUN_COLUMNS.len() + 1)
        .map(|i| format!("?{i}"))
        .collect();
    let mut run = tx.prepare_cached(&format!(
        "INSERT INTO runs (key, {}) VALUES ({})",
        RUN_COLUMNS.join(", "),
        placeholders.join(", ")
    ))?;
    let values = std::iter::once(Value::Text(key.to_string())).chain(run_values(r));
    run.execute(params_from_iter(values))?;
    let run_id = tx.last_insert_rowid();
    let mut frag = tx.prepare_cached(
        "INSERT INTO fragment_rows (run_id, idx, mass, n_polygons, x, y, vx, vy)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
    )?;
    for (i, f) in r.fragments.iter().enumerate() {
        frag.execute(params![
            run_id,
            i as i64,
            f.mass,
            f.n_polygons,
            f.x,
            f.y,
            f.vx,
            f.vy
        ])?;
    }
    let mut sample = tx.prepare_cached(
        "INSERT INTO series_rows (run_id, idx, t, plate_force, e_kinetic, n_broken)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
    )?;
    for (i, s) in r.series.iter().enumerate() {
        sample.execute(params![
            run_id,
            i as i64,
            s.t,
            s.plate_force,
            s.e_kinetic,
            s.n_broken
        ])?;
    }
    let mut brk = tx.prepare_cached(
        "INSERT INTO break_rows (run_id, idx, beam, i, j, t, step)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
    )?;
    for (i, b) in r.breaks.iter().enumerate() {
        brk.execute(params![
            run_id,
            i as i64,
            b.beam,
            b.i,
            b.j,
            b.t,
            b.step as i64
        ])?;
    }
    Ok(())
}

/// A made-up [`RunResult`] for tests of the store and the runner.
#[cfg(test)]
pub(crate) fn fake_result(p: &crate::sim::Params) -> RunResult {
    use crate::sim::{Break, Fragment, Sample, StopReason, MODEL_VERSION};
    let n = 1 + (p.seed % 3) as u32;
    let fragments: Vec<Fragment> = (0..n)
        .map(|i| Fragment {
            mass: p.v0 / f64::from(i + 1),
            n_polygons: 10 / (i + 1),
            x: 0.0,
            y: f64::from(i),
            vx: 1.0,
            vy: -1.0,
        })
        .collect();
    RunResult {
        params: p.clone(),
        model_version: MODEL_VERSION,
        n_polygons: 10,
        n_beams: 20,
        n_broken: n,
        damage_ratio: f64::from(n) / 20.0,
        n_fragments: n,
        m_total: 50.0,
        m_max: fragments[0].mass,
        m_2nd: fragments.get(1).map_or(0.0, |f| f.mass),
        moment_1: 1.0,
        moment_2: 2.0,
        m_avg: 2.0,
        e0: 0.5 * 50.0 * p.v0 * p.v0,
        e_kinetic_final: 1.0,
        e_broken: 0.5,
        plate_force_max: 3.0,
        t_plate_force_max: 1e-4,
        t_first_contact: 1e-5,
        // Five samples, as the simulator takes them: step 0, then every series_every.
        steps: 4 * u64::from(p.series_every),
        dt: 1e-6,
        t_end: 1e-4,
        stop_reason: StopReason::Settled,
        wall_seconds: 0.01,
        polygon_steps_per_second: 1e5,
        series: (0..5)
            .map(|i| Sample {
                t: f64::from(i) * 1e-5,
                plate_force: 1.0,
                e_kinetic: 2.0,
                n_broken: i,
            })
            .collect(),
        breaks: (0..n)
            .map(|i| Break {
                beam: i,
                i,
                j: i + 1,
                t: 1e-5,
                step: u64::from(i),
            })
            .collect(),
        fragments,
        polygon_fragment: Vec::new(),
        snapshots: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::{Campaign, Spec};
    use std::path::Path;
    use std::time::Duration;

    #[test]
    fn run_columns_are_the_json_names() {
        let p = crate::sim::Params::default();
        let json = serde_json::to_value(fake_result(&p)).unwrap();
        let obj = json.as_object().unwrap();
        let scalar: Vec<&String> = obj
            .iter()
            .filter(|(_, v)| !v.is_array() && !v.is_object())
            .map(|(k, _)| k)
            .collect();
        for k in &scalar {
            assert!(RUN_COLUMNS.contains(&k.as_str()), "runs lacks column {k}");
        }
        assert_eq!(scalar.len(), RUN_COLUMNS.len());
    }

    /// The `runs` table has exactly the declared columns (with `run_id` and `key`),
    /// and the `run_points` view, which `report` reads, shows every one of them.
    #[test]
    fn the_schema_has_the_declared_run_columns() {
        let dir = tempfile::tempdir().unwrap();
        let s = Store::open(&dir.path().join("s.sqlite")).unwrap();
        let columns = |t: &str| -> Vec<String> {
            let mut stmt = s
                .conn()
                .prepare(&format!("SELECT name FROM pragma_table_info('{t}')"))
                .unwrap();
            stmt.query_map([], |r| r.get(0))
                .unwrap()
                .collect::<rusqlite::Result<Vec<String>>>()
                .unwrap()
        };
        let mut runs = columns("runs");
        runs.retain(|c| c != "run_id" && c != "key");
        assert_eq!(runs, RUN_COLUMNS, "runs columns in the declared order");
        let view = columns("run_points");
        for c in RUN_COLUMNS {
            assert!(view.iter().any(|v| v == c), "run_points lacks {c}");
        }
    }

    #[test]
    fn done_writes_everything_once() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Store::open(&dir.path().join("s.sqlite")).unwrap();
        let text = "name = \"t\"\n[sweep]\nradius = [4]\nv0 = [100]\ntheta = [90]\nseeds = [2]\n";
        let c = Campaign::new("t".into(), Spec::parse(text, Path::new("t.toml")).unwrap()).unwrap();
        s.register(&c).unwrap();
        let keys = vec![c.jobs[0].key.clone()];
        let me = super::super::Worker::current();
        let mut cursor = 0;
        s.claim(&keys, &mut cursor, 1, &me, Duration::from_secs(60))
            .unwrap();
        let r = fake_result(&c.jobs[0].params);
        assert!(s.finish_done(&keys[0], &r, 0.1, &me).unwrap());
        assert!(
            !s.finish_done(&keys[0], &r, 0.1, &me).unwrap(),
            "second write refused"
        );
        assert!(!s.finish_failed(&keys[0], "x", 0.1, &me).unwrap());
        let count = |t: &str| -> i64 {
            s.conn()
                .query_row(&format!("SELECT count(*) FROM {t}"), [], |r| r.get(0))
                .unwrap()
        };
        assert_eq!(count("runs"), 1);
        assert_eq!(count("fragments"), 3);
        assert_eq!(count("series"), 5);
        assert_eq!(count("breaks"), 3);
        let (vn, se): (f64, f64) = s
            .conn()
            .query_row("SELECT vn, specific_energy FROM run_points", [], |r| {
                Ok((r.get(0)?, r.get(1)?))
            })
            .unwrap();
        assert!((vn - 100.0).abs() < 1e-9);
        assert!((se - 0.5 * 100.0 * 100.0).abs() < 1e-6);
    }
}
