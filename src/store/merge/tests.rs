//! Tests of [`super`]: shards made with the store's own claim and write paths, merged,
//! and compared by row counts and a digest of every row.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rusqlite::types::ValueRef;
use rusqlite::Connection;

use super::*;
use crate::campaign::{Campaign, Shard, Spec};
use crate::store::results::fake_result;
use crate::store::Worker;

const SPEC: &str =
    "name = \"m\"\n[sweep]\nradius = [4]\nv0 = [100, 200, 300]\ntheta = [90]\nseeds = 4\n";

/// The tables a merge touches, each with its ordering.
const TABLES: [(&str, &str); 7] = [
    ("campaigns", "name"),
    ("campaign_jobs", "campaign, key"),
    ("jobs", "key"),
    ("runs", "key"),
    ("fragments", "key, idx"),
    ("series", "key, idx"),
    ("breaks", "key, idx"),
];

fn campaign(text: &str) -> Campaign {
    let spec = Spec::parse(text, Path::new("m.toml")).unwrap();
    Campaign::new("m.toml".into(), spec).unwrap()
}

fn worker(k: u32) -> Worker {
    Worker {
        host: format!("node{k}"),
        pid: 1000 + k,
        code_version: "test".into(),
    }
}

/// Registers `c` in a new store at `path` and finishes the jobs of shard `k` of `n`
/// (all of them when `n` is 0); returns the open store.
fn shard_db(path: &Path, c: &Campaign, k: u32, n: u32) -> Store {
    let mut s = Store::open(path).unwrap();
    s.register(c).unwrap();
    let keys: Vec<String> = c
        .jobs
        .iter()
        .filter(|j| n == 0 || Shard { index: k, count: n }.contains(&j.key))
        .map(|j| j.key.clone())
        .collect();
    finish(&mut s, c, &keys, &worker(k));
    s
}

/// Claims and finishes `keys` as `me`.
fn finish(s: &mut Store, c: &Campaign, keys: &[String], me: &Worker) {
    let mut cursor = 0;
    let got = s
        .claim(keys, &mut cursor, keys.len(), me, Duration::from_secs(60))
        .unwrap();
    assert_eq!(got.len(), keys.len());
    for key in keys {
        let job = c.jobs.iter().find(|j| &j.key == key).unwrap();
        assert!(s
            .finish_done(key, &fake_result(&job.params), 0.5, me)
            .unwrap());
    }
}

/// Row counts per table and a digest of every row of every table.
fn digest(conn: &Connection) -> (Vec<i64>, String) {
    let mut h = blake3::Hasher::new();
    let mut counts = Vec::new();
    for (table, order) in TABLES {
        let mut stmt = conn
            .prepare(&format!("SELECT * FROM {table} ORDER BY {order}"))
            .unwrap();
        let ncol = stmt.column_count();
        let mut rows = stmt.query([]).unwrap();
        let mut n = 0;
        while let Some(row) = rows.next().unwrap() {
            n += 1;
            for i in 0..ncol {
                let v = match row.get_ref(i).unwrap() {
                    ValueRef::Null => "null".to_string(),
                    ValueRef::Integer(x) => format!("i{x}"),
                    ValueRef::Real(x) => format!("r{}", x.to_bits()),
                    ValueRef::Text(t) => format!("t{}", String::from_utf8_lossy(t)),
                    ValueRef::Blob(b) => format!("b{b:?}"),
                };
                h.update(v.as_bytes());
                h.update(b"\x1f");
            }
            h.update(b"\x1e");
        }
        counts.push(n);
        h.update(table.as_bytes());
    }
    (counts, h.finalize().to_hex().to_string())
}

fn int(conn: &Connection, sql: &str) -> i64 {
    conn.query_row(sql, [], |r| r.get(0)).unwrap()
}

fn paths(dir: &Path, n: u32) -> Vec<PathBuf> {
    (1..=n).map(|k| dir.join(format!("{k}.sqlite"))).collect()
}

#[test]
fn shards_merge_to_the_whole_campaign_and_twice_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(SPEC);
    let shards = paths(dir.path(), 4);
    for (k, p) in shards.iter().enumerate() {
        drop(shard_db(p, &c, k as u32 + 1, 4));
    }
    let mut target = Store::open(&dir.path().join("all.sqlite")).unwrap();
    let mut total = ShardMerge::default();
    for p in &shards {
        total.add(&target.merge_shard(p).unwrap());
    }
    assert_eq!(total.campaigns_added, 1);
    assert_eq!(total.done_added, 12);
    assert_eq!(total.already_present, 0);
    assert_eq!(
        total.skipped,
        3 * 12,
        "each shard holds the others' jobs pending"
    );
    let first = c
        .jobs
        .iter()
        .filter(|j| Shard::of_key(&j.key, 4) == 1)
        .count();
    assert_eq!(
        total.registered,
        12 - first,
        "the first shard registers the jobs it did not run; later ones add none"
    );
    let conn = target.conn();
    assert_eq!(
        int(conn, "SELECT count(*) FROM jobs WHERE status = 'done'"),
        12
    );
    assert_eq!(int(conn, "SELECT count(*) FROM runs"), 12);
    assert_eq!(int(conn, "SELECT count(*) FROM campaign_jobs"), 12);
    // Provenance: each job says which shard's worker ran it.
    for job in &c.jobs {
        let host: String = conn
            .query_row("SELECT host FROM jobs WHERE key = ?1", [&job.key], |r| {
                r.get(0)
            })
            .unwrap();
        assert_eq!(host, format!("node{}", Shard::of_key(&job.key, 4)));
    }
    let counts = target.counts(Some("m")).unwrap();
    assert_eq!((counts[0].total, counts[0].done), (12, 12));

    let before = digest(target.conn());
    let mut again = ShardMerge::default();
    for p in &shards {
        again.add(&target.merge_shard(p).unwrap());
    }
    assert_eq!(again.done_added, 0);
    assert_eq!(again.already_present, 12);
    assert_eq!(again.campaigns_added, 0);
    assert_eq!(
        digest(target.conn()),
        before,
        "merging twice changes nothing"
    );
}

#[test]
fn merged_rows_equal_a_local_run() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(SPEC);
    let local = shard_db(&dir.path().join("local.sqlite"), &c, 1, 0);
    let shards = paths(dir.path(), 3);
    for (k, p) in shards.iter().enumerate() {
        drop(shard_db(p, &c, k as u32 + 1, 3));
    }
    let mut target = Store::open(&dir.path().join("all.sqlite")).unwrap();
    for p in &shards {
        target.merge_shard(p).unwrap();
    }
    // Everything but who ran it and when is the same as one local run.
    for (table, order) in TABLES {
        let cols = match table {
            "jobs" => "key, model_version, radius, v0, theta, seed, vn, params_json, status, attempts, error, wall_seconds",
            "campaigns" => "name, description, spec_file, spec_json, model_json",
            // run_id is per database: a local run numbers in finishing order.
            "runs" => "key, n_polygons, n_fragments, m_max, steps, wall_seconds",
            _ => "*",
        };
        let q = format!("SELECT {cols} FROM {table} ORDER BY {order}");
        let rows = |conn: &Connection| crate::store::db::dump_rows(conn, &q);
        let (a, b) = (rows(local.conn()), rows(target.conn()));
        assert!(!a.is_empty(), "{table}");
        assert_eq!(a, b, "{table}");
    }
}

/// Shards a (partitions 1 and 2 of 3) and b (2 and 3): partition 2 is in both.
/// Returns their paths and the keys of partitions 2 and 3.
fn overlapping(dir: &Path, c: &Campaign) -> (PathBuf, PathBuf, Vec<String>, Vec<String>) {
    let keys_of = |k: u32| -> Vec<String> {
        c.jobs
            .iter()
            .filter(|j| Shard { index: k, count: 3 }.contains(&j.key))
            .map(|j| j.key.clone())
            .collect()
    };
    let (p1, p2, p3) = (keys_of(1), keys_of(2), keys_of(3));
    assert!(!p1.is_empty() && !p2.is_empty() && !p3.is_empty());
    let a = dir.join("a.sqlite");
    let b = dir.join("b.sqlite");
    let mut sa = Store::open(&a).unwrap();
    sa.register(c).unwrap();
    finish(&mut sa, c, &[p1.clone(), p2.clone()].concat(), &worker(1));
    let mut sb = Store::open(&b).unwrap();
    sb.register(c).unwrap();
    finish(&mut sb, c, &[p2.clone(), p3.clone()].concat(), &worker(2));
    // Another machine, another speed: timings and provenance may differ.
    sb.conn
        .execute(
            "UPDATE runs SET wall_seconds = wall_seconds * 3,
                 polygon_steps_per_second = polygon_steps_per_second / 3",
            [],
        )
        .unwrap();
    (a, b, p2, p3)
}

#[test]
fn overlapping_shards_leave_one_copy_and_done_is_never_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(SPEC);
    let (a, b, p2, p3) = overlapping(dir.path(), &c);
    let mut target = Store::open(&dir.path().join("all.sqlite")).unwrap();
    let ma = target.merge_shard(&a).unwrap();
    let mb = target.merge_shard(&b).unwrap();
    assert_eq!(ma.done_added, 12 - p3.len());
    assert_eq!(mb.done_added, p3.len());
    assert_eq!(mb.already_present, p2.len());
    let conn = target.conn();
    assert_eq!(int(conn, "SELECT count(*) FROM jobs"), 12);
    assert_eq!(int(conn, "SELECT count(*) FROM runs"), 12);
    // Fragments: exactly one set per job (fake results have 1 + seed % 3 of them).
    let want: i64 = c.jobs.iter().map(|j| 1 + (j.params.seed % 3) as i64).sum();
    assert_eq!(int(conn, "SELECT count(*) FROM fragments"), want);
    for key in &p2 {
        let (host, wall): (String, f64) = conn
            .query_row(
                "SELECT j.host, r.wall_seconds FROM jobs j JOIN runs r ON r.key = j.key
                 WHERE j.key = ?1",
                [key],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .unwrap();
        assert_eq!(host, "node1", "{key}: overwritten by the second shard");
        assert_eq!(wall, 0.01, "{key}: a's timing kept");
    }
}

#[test]
fn conflicting_results_are_refused_naming_key_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(SPEC);
    let (a, b, p2, _) = overlapping(dir.path(), &c);
    let key = &p2[0];
    let tampered = dir.path().join("tampered.sqlite");
    for (sql, field) in [
        (
            "UPDATE runs SET m_max = 2 * m_max WHERE key = ?1",
            "runs.m_max",
        ),
        (
            "UPDATE runs SET stop_reason = 'max_time' WHERE key = ?1",
            "runs.stop_reason",
        ),
        (
            "UPDATE fragments SET mass = mass + 1 WHERE key = ?1 AND idx = 0",
            "fragments[0].mass",
        ),
        (
            "UPDATE series SET e_kinetic = 7 WHERE key = ?1 AND idx = 4",
            "series[4].e_kinetic",
        ),
        (
            "UPDATE breaks SET t = 1 WHERE key = ?1 AND idx = 0",
            "breaks[0].t",
        ),
        (
            "UPDATE runs SET n_fragments = n_fragments + 1 WHERE key = ?1;
             INSERT INTO fragments SELECT key, idx + 100, mass, n_polygons, x, y, vx, vy
                 FROM fragments WHERE key = ?1 AND idx = 0",
            "runs.n_fragments",
        ),
    ] {
        std::fs::copy(&b, &tampered).unwrap();
        let t = Connection::open(&tampered).unwrap();
        for stmt in sql.split(';') {
            t.execute(stmt, [key]).unwrap();
        }
        drop(t);
        // Either order: the second merge finds the conflict.
        for (first, second) in [(&a, &tampered), (&tampered, &a)] {
            let path = dir.path().join("all.sqlite");
            let _ = std::fs::remove_file(&path);
            let mut target = Store::open(&path).unwrap();
            target.merge_shard(first).unwrap();
            let before = digest(target.conn());
            let e = target.merge_shard(second).unwrap_err().to_string();
            let name = second.display().to_string();
            assert!(
                e.starts_with(&format!("{name}: job {key}: {field} is ")),
                "{e}"
            );
            assert!(e.contains("nothing merged"), "{e}");
            assert_eq!(digest(target.conn()), before, "{field}: nothing written");
        }
    }
}

#[test]
fn damaged_shards_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(SPEC);
    let good = dir.path().join("good.sqlite");
    drop(shard_db(&good, &c, 0, 0));
    Store::check_shard(&good).unwrap();
    let key = c.jobs[0].key.clone();
    let bad = dir.path().join("bad.sqlite");
    for (sql, want) in [
        ("UPDATE jobs SET v0 = 9999 WHERE key = ?1", "jobs.v0 is 9999 but its params_json says 100"),
        (
            "UPDATE jobs SET params_json = replace(params_json, '\"eps_th\":', '\"eps_th\":1') WHERE key = ?1",
            "params_json hashes to another key",
        ),
        ("DELETE FROM series WHERE key = ?1 AND idx = 2", "4 series rows, its run says 5"),
        ("DELETE FROM fragments WHERE key = ?1 AND idx = 0", "fragments rows, its run says"),
        ("UPDATE runs SET n_broken = n_broken + 1 WHERE key = ?1", "breaks rows, its run says"),
        ("DELETE FROM runs WHERE key = ?1", "is done but has no results"),
        ("UPDATE jobs SET status = 'failed' WHERE key = ?1", "has results but is not done"),
    ] {
        std::fs::copy(&good, &bad).unwrap();
        let t = Connection::open(&bad).unwrap();
        t.pragma_update(None, "foreign_keys", "OFF").unwrap();
        t.execute(sql, [&key]).unwrap();
        drop(t);
        let name = bad.display().to_string();
        let e = Store::check_shard(&bad).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{name}: the shard is damaged: ")), "{e}");
        assert!(e.contains(want), "{sql}: {e}");
        let mut target = Store::open(&dir.path().join("all.sqlite")).unwrap();
        let before = digest(target.conn());
        let e2 = target.merge_shard(&bad).unwrap_err().to_string();
        assert_eq!(e, e2);
        assert_eq!(digest(target.conn()), before, "{sql}: nothing written");
    }
}

#[test]
fn a_killed_shard_contributes_exactly_its_finished_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(SPEC);
    let keys: Vec<String> = c.jobs.iter().map(|j| j.key.clone()).collect();
    let path = dir.path().join("killed.sqlite");
    // Kept open, as by a killed process: its writes are still in the WAL file.
    let mut shard = Store::open(&path).unwrap();
    shard.register(&c).unwrap();
    let me = worker(7);
    finish(&mut shard, &c, &keys[..5], &me);
    let mut cursor = 0;
    let claimed = shard
        .claim(&keys[5..7], &mut cursor, 2, &me, Duration::from_secs(600))
        .unwrap();
    assert_eq!(claimed.len(), 2);
    assert!(shard.finish_failed(&keys[6], "diverged", 0.1, &me).unwrap());
    assert!(path.with_extension("sqlite-wal").exists());

    let mut target = Store::open(&dir.path().join("all.sqlite")).unwrap();
    let m = target.merge_shard(&path).unwrap();
    assert_eq!(m.done_added, 5);
    assert_eq!(m.skipped, 7);
    assert_eq!(m.registered, 7);
    let state = |s: &Store, key: &str| -> (String, Option<String>, Option<String>) {
        s.conn()
            .query_row(
                "SELECT status, host, error FROM jobs WHERE key = ?1",
                [key],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .unwrap()
    };
    for key in &keys[..5] {
        assert_eq!(state(&target, key).0, "done");
    }
    assert_eq!(
        state(&target, &keys[5]),
        ("pending".into(), None, None),
        "its claim is void"
    );
    assert_eq!(
        state(&target, &keys[6]),
        (
            "failed".into(),
            Some("node7".into()),
            Some("diverged".into())
        )
    );
    for key in &keys[7..] {
        assert_eq!(state(&target, key).0, "pending");
    }
    assert_eq!(int(target.conn(), "SELECT count(*) FROM runs"), 5);

    // The rest finished in another shard later: added over pending and failed rows.
    let rest = dir.path().join("rest.sqlite");
    let mut s2 = Store::open(&rest).unwrap();
    s2.register(&c).unwrap();
    finish(&mut s2, &c, &keys[5..], &worker(8));
    drop(s2);
    let m2 = target.merge_shard(&rest).unwrap();
    assert_eq!(m2.done_added, 7);
    assert_eq!(m2.registered, 0);
    let counts = target.counts(Some("m")).unwrap();
    assert_eq!((counts[0].done, counts[0].failed), (12, 0));
    assert_eq!(
        state(&target, &keys[6]),
        ("done".into(), Some("node8".into()), None)
    );
    drop(shard);
}

#[test]
fn other_schema_or_model_version_is_refused_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(SPEC);
    let mut target = Store::open(&dir.path().join("all.sqlite")).unwrap();
    let base = dir.path().join("base.sqlite");
    drop(shard_db(&base, &c, 1, 2));
    target.merge_shard(&base).unwrap();
    let before = digest(target.conn());

    let newer = dir.path().join("newer.sqlite");
    let s = shard_db(&newer, &c, 2, 2);
    s.conn
        .pragma_update(None, "user_version", (*SCHEMA_VERSION + 1) as i64)
        .unwrap();
    drop(s);
    let e = target.merge_shard(&newer).unwrap_err().to_string();
    assert!(e.starts_with(&newer.display().to_string()), "{e}");
    assert!(
        e.contains(&format!(
            "schema version {} differs from this binary's {}",
            *SCHEMA_VERSION + 1,
            *SCHEMA_VERSION
        )),
        "{e}"
    );
    assert!(!e.contains('\n'), "{e}");

    let other = dir.path().join("other-model.sqlite");
    let s = shard_db(&other, &c, 2, 2);
    s.conn
        .execute(
            "UPDATE jobs SET model_version = 99 WHERE rowid IN (SELECT rowid FROM jobs LIMIT 2)",
            [],
        )
        .unwrap();
    drop(s);
    // A model version that does not make the job's key is damage.
    let e = target.merge_shard(&other).unwrap_err().to_string();
    assert!(e.starts_with(&other.display().to_string()), "{e}");
    assert!(e.contains("hashes to another key"), "{e}");

    assert_eq!(
        digest(target.conn()),
        before,
        "a refused shard writes nothing"
    );
    // The target is still usable: nothing stays attached.
    target.merge_shard(&base).unwrap();
}

#[test]
fn campaign_conflict_missing_file_and_self_merge_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(SPEC);
    let target_path = dir.path().join("all.sqlite");
    let mut target = Store::open(&target_path).unwrap();
    drop(shard_db(&dir.path().join("a.sqlite"), &c, 1, 2));
    target.merge_shard(&dir.path().join("a.sqlite")).unwrap();
    let before = digest(target.conn());

    let c2 = campaign(&SPEC.replace("[sweep]", "[model]\neps_th = 0.01\n[sweep]"));
    let b = dir.path().join("b.sqlite");
    drop(shard_db(&b, &c2, 1, 1));
    let e = target.merge_shard(&b).unwrap_err().to_string();
    assert!(e.contains("campaign `m` has a different model"), "{e}");
    assert!(e.starts_with(&b.display().to_string()), "{e}");

    let none = dir.path().join("none.sqlite");
    let e = target.merge_shard(&none).unwrap_err().to_string();
    assert_eq!(e, format!("{}: no such shard database", none.display()));
    assert!(!none.exists(), "not created");

    let e = target.merge_shard(&target_path).unwrap_err().to_string();
    assert!(e.contains("is the target database itself"), "{e}");

    let junk = dir.path().join("junk.sqlite");
    std::fs::write(&junk, "not a database at all, just text").unwrap();
    let e = target.merge_shard(&junk).unwrap_err().to_string();
    assert!(e.starts_with(&junk.display().to_string()), "{e}");
    assert_eq!(digest(target.conn()), before);
}

#[test]
fn uri_escapes_what_sqlite_would_parse() {
    let uri = shard_uri(Path::new("/a b/x%y?z#w.sqlite"));
    assert_eq!(uri, "file:/a b/x%25y%3fz%23w.sqlite?mode=rw");
}

/// Rewrites every job of the store at `path` as if an older binary of model version
/// `v` had made it: its `model_version` and its key (and the rows that refer to it).
fn as_model_version(path: &Path, v: u32) {
    let conn = Connection::open(path).unwrap();
    conn.execute_batch("PRAGMA foreign_keys = OFF").unwrap();
    let jobs: Vec<(String, String)> = {
        let mut stmt = conn.prepare("SELECT key, params_json FROM jobs").unwrap();
        let rows = stmt.query_map([], |r| Ok((r.get(0)?, r.get(1)?))).unwrap();
        rows.map(Result::unwrap).collect()
    };
    for (key, json) in jobs {
        let p: Params = serde_json::from_str(&json).unwrap();
        let old = crate::campaign::job_key_of_version(&p, v);
        for sql in [
            "UPDATE jobs SET key = ?2, model_version = ?3 WHERE key = ?1",
            "UPDATE runs SET key = ?2, model_version = ?3 WHERE key = ?1",
        ] {
            conn.execute(sql, rusqlite::params![key, old, v]).unwrap();
        }
        conn.execute(
            "UPDATE campaign_jobs SET key = ?2 WHERE key = ?1",
            rusqlite::params![key, old],
        )
        .unwrap();
    }
}

/// Results of an older model version (a committed export made before a model bump)
/// merge under their own keys; a campaign that the target already holds with jobs of
/// this binary's version does not get the old jobs linked, so no report mixes them.
#[test]
fn jobs_of_an_older_model_merge_but_do_not_join_a_newer_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(SPEC);
    let old = dir.path().join("old.sqlite");
    drop(shard_db(&old, &c, 0, 0));
    let older = crate::sim::MODEL_VERSION - 1;
    as_model_version(&old, older);
    Store::check_shard(&old).unwrap();

    // Into an empty store: everything, linked as it was.
    let mut fresh = Store::open(&dir.path().join("fresh.sqlite")).unwrap();
    fresh.merge_shard(&old).unwrap();
    let linked_old: i64 = fresh
        .conn()
        .query_row(
            "SELECT count(*) FROM campaign_jobs c JOIN jobs j USING (key) WHERE j.model_version = ?1",
            [older],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(linked_old, c.jobs.len() as i64);
    let runs: i64 = fresh
        .conn()
        .query_row("SELECT count(*) FROM runs", [], |r| r.get(0))
        .unwrap();
    assert_eq!(runs, c.jobs.len() as i64);

    // Into a store where the campaign is registered by this binary: the old runs
    // arrive, the links stay of one version.
    let mut now = Store::open(&dir.path().join("now.sqlite")).unwrap();
    now.register(&c).unwrap();
    now.merge_shard(&old).unwrap();
    let versions: Vec<i64> = {
        let mut stmt = now
            .conn()
            .prepare("SELECT DISTINCT j.model_version FROM campaign_jobs c JOIN jobs j USING (key)")
            .unwrap();
        let rows = stmt.query_map([], |r| r.get(0)).unwrap();
        rows.map(Result::unwrap).collect()
    };
    assert_eq!(versions, [i64::from(crate::sim::MODEL_VERSION)]);
    let old_runs: i64 = now
        .conn()
        .query_row(
            "SELECT count(*) FROM runs WHERE model_version = ?1",
            [older],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(old_runs, c.jobs.len() as i64);
}
