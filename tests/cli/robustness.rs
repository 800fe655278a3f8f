//! Issue 19, items 3 to 10: what `merge`, `run`, `query` and `report` do with the
//! user's data when something is off: conflicting or damaged shards, databases of a
//! newer schema, many processes creating one database, files beside a report,
//! statements that would create files, endless queries, read-only folders, bad files
//! and a full disk.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rusqlite::Connection;

use crate::util::{bin, db, digest, int, tiny_spec, Dir};

/// A database with two finished tiny jobs, `name` in `d`.
fn finished(d: &Dir, name: &str) {
    d.write("t.toml", &tiny_spec("t", &[300.0, 900.0], 1));
    d.ok(&["run", "t.toml", "--db", name, "--jobs", "2"]);
}

/// Runs SQL on a database file directly (no foreign keys, as a tamperer would).
fn tamper(path: &Path, sql: &str) {
    let c = Connection::open(path).unwrap();
    c.pragma_update(None, "foreign_keys", "OFF").unwrap();
    c.execute_batch(sql).unwrap();
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The key of the job with v0 = 900 (the one with more fragments).
fn fast_key(path: &Path) -> String {
    db(path)
        .query_row("SELECT key FROM jobs WHERE v0 = 900", [], |r| r.get(0))
        .unwrap()
}

/// Overwrites page `page` (1-based) of the database with garbage.
fn overwrite_page(path: &Path, page: i64) {
    use std::io::{Seek, SeekFrom, Write};
    let size = int(&db(path), "PRAGMA page_size");
    let mut f = std::fs::OpenOptions::new().write(true).open(path).unwrap();
    f.seek(SeekFrom::Start(((page - 1) * size) as u64)).unwrap();
    f.write_all(&vec![0xa5; size as usize]).unwrap();
}

const ENDLESS: &str = "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c)";

/// `shatter ARGS` run in `dir` as a user without root's bypass of file permissions:
/// as root (tests run as root in CI containers), through `setpriv` as `nobody`.
fn unprivileged(dir: &Path, args: &[&str]) -> std::process::Output {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let mut cmd = if root {
        let mut c = Command::new("setpriv");
        c.args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"]);
        c.arg(env!("CARGO_BIN_EXE_shatter"));
        c
    } else {
        bin()
    };
    cmd.env_remove("RUST_LOG")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("running shatter (as root this needs setpriv, from util-linux)")
}

#[test]
fn a_refused_newer_database_is_not_changed_at_all() {
    let d = Dir::new();
    finished(&d, "n.sqlite");
    finished(&d, "shard.sqlite");
    {
        let c = Connection::open(d.path("n.sqlite")).unwrap();
        let mode: String = c
            .query_row("PRAGMA journal_mode = DELETE", [], |r| r.get(0))
            .unwrap();
        assert_eq!(mode, "delete");
        c.pragma_update(None, "user_version", 999).unwrap();
    }
    let bytes = std::fs::read(d.path("n.sqlite")).unwrap();
    for args in [
        vec!["run", "t.toml", "--db", "n.sqlite"],
        vec!["merge", "shard.sqlite", "--into", "n.sqlite"],
    ] {
        let out = d.run(&args);
        let e = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {e}");
        assert!(e.contains("schema version 999 is newer"), "{e}");
        assert!(
            std::fs::read(d.path("n.sqlite")).unwrap() == bytes,
            "{args:?} changed the refused database"
        );
        assert!(!d.path("n.sqlite-wal").exists(), "{args:?}");
    }
}

#[test]
fn processes_starting_at_once_on_a_new_database_all_succeed() {
    let d = Dir::new();
    d.write("c.toml", &tiny_spec("c", &[300.0], 1));
    let mut failures = Vec::new();
    for round in 0..30 {
        let name = format!("c{round}.sqlite");
        let path = d.path(&name);
        let runners: Vec<_> = (0..5)
            .map(|_| {
                bin()
                    .args(["run", "c.toml", "--db", &name, "--jobs", "1"])
                    .current_dir(d.tmp.path())
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        // A reader racing the creation sees no database or a complete one.
        let mut reads = 0;
        while reads < 20 && !runners.is_empty() {
            let out = d.run(&["query", "SELECT count(*) FROM jobs", "--db", &name]);
            let e = stderr(&out);
            if !out.status.success() && !e.contains("no such database") {
                failures.push(format!("round {round}: query: {e}"));
            }
            reads += 1;
            if path.exists() && out.status.success() {
                break;
            }
        }
        for r in runners {
            let out = r.wait_with_output().unwrap();
            if !out.status.success() {
                failures.push(format!("round {round}: run: {}", stderr(&out)));
            }
        }
        let c = db(&path);
        assert_eq!(int(&c, "SELECT count(*) FROM runs"), 1, "round {round}");
    }
    assert!(
        failures.is_empty(),
        "{} failures: {failures:#?}",
        failures.len()
    );
    let leftovers: Vec<String> = std::fs::read_dir(d.tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn a_full_disk_says_the_wal_file_holds_committed_data() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!(
            "SKIPPED a_full_disk_says_the_wal_file_holds_committed_data: needs root for a \
             small tmpfs in a private mount namespace"
        );
        return;
    }
    let d = Dir::new();
    let v0: Vec<f64> = (1..=12).map(|i| 100.0 * f64::from(i)).collect();
    d.write("f.toml", &tiny_spec("f", &v0, 4));
    std::fs::create_dir(d.path("full")).unwrap();
    let script = format!(
        "mount -t tmpfs -o size=400k tmpfs full && cd full && exec {} run ../f.toml --db f.sqlite --jobs 1",
        env!("CARGO_BIN_EXE_shatter")
    );
    let out = Command::new("unshare")
        .args(["-m", "sh", "-c", &script])
        .current_dir(d.tmp.path())
        .output()
        .expect("unshare (util-linux)");
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{e}");
    assert!(e.contains("database or disk is full"), "{e}");
    assert!(e.contains("`-wal` file"), "{e}");
    assert!(e.contains("copy it together with the database"), "{e}");
}
