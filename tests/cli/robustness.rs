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
fn merge_refuses_conflicting_results_and_writes_nothing() {
    let d = Dir::new();
    finished(&d, "a.sqlite");
    let key = fast_key(&d.path("a.sqlite"));
    for (sql, field) in [
        (
            "UPDATE runs SET m_max = 2 * m_max WHERE key = ?",
            "runs.m_max",
        ),
        (
            "UPDATE fragments SET mass = mass * 1.5 WHERE key = ? AND idx = 1",
            "fragments[1].mass",
        ),
        (
            "UPDATE series SET plate_force = plate_force + 1 WHERE key = ? AND idx = 3",
            "series[3].plate_force",
        ),
    ] {
        std::fs::copy(d.path("a.sqlite"), d.path("b.sqlite")).unwrap();
        tamper(&d.path("b.sqlite"), &sql.replace('?', &format!("'{key}'")));
        for (first, second) in [("a.sqlite", "b.sqlite"), ("b.sqlite", "a.sqlite")] {
            let _ = std::fs::remove_file(d.path("t.sqlite"));
            d.ok(&["merge", first, "--into", "t.sqlite"]);
            let before = digest(&d.path("t.sqlite"));
            let out = d.run(&["merge", second, "--into", "t.sqlite"]);
            let e = stderr(&out);
            assert_eq!(out.status.code(), Some(1), "{sql}: {e}");
            assert!(
                e.starts_with(&format!("error: {second}: job {key}: {field} is ")),
                "{sql}: {e}"
            );
            assert_eq!(e.lines().count(), 1, "{e}");
            assert_eq!(
                before,
                digest(&d.path("t.sqlite")),
                "{sql}: nothing written"
            );
        }
    }
    // A job whose columns disagree with its parameters.
    std::fs::copy(d.path("a.sqlite"), d.path("c.sqlite")).unwrap();
    tamper(
        &d.path("c.sqlite"),
        &format!("UPDATE jobs SET v0 = 9999 WHERE key = '{key}'"),
    );
    let out = d.run(&["merge", "c.sqlite", "--into", "new.sqlite"]);
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{e}");
    assert!(e.contains("c.sqlite: the shard is damaged"), "{e}");
    assert!(
        e.contains("jobs.v0 is 9999 but its params_json says 900"),
        "{e}"
    );
    assert!(
        !d.path("new.sqlite").exists(),
        "no target made for a refused shard"
    );
}

#[test]
fn merge_refuses_a_damaged_shard() {
    let d = Dir::new();
    finished(&d, "a.sqlite");
    let key = fast_key(&d.path("a.sqlite"));
    // A page of an index that the merge never reads: only an integrity check sees it.
    std::fs::copy(d.path("a.sqlite"), d.path("corrupt.sqlite")).unwrap();
    let root = int(
        &db(&d.path("corrupt.sqlite")),
        "SELECT rootpage FROM sqlite_master WHERE name = 'jobs_point'",
    );
    overwrite_page(&d.path("corrupt.sqlite"), root);
    // Rows missing, as from lost pages of a table.
    std::fs::copy(d.path("a.sqlite"), d.path("short.sqlite")).unwrap();
    tamper(
        &d.path("short.sqlite"),
        &format!("DELETE FROM series WHERE key = '{key}' AND idx IN (2, 3)"),
    );
    std::fs::copy(d.path("a.sqlite"), d.path("nobreaks.sqlite")).unwrap();
    tamper(
        &d.path("nobreaks.sqlite"),
        &format!("DELETE FROM breaks WHERE key = '{key}'"),
    );
    d.ok(&["merge", "a.sqlite", "--into", "t.sqlite"]);
    let before = digest(&d.path("t.sqlite"));
    for (shard, want) in [
        ("corrupt.sqlite", "integrity check: "),
        ("short.sqlite", "series rows, its run says"),
        ("nobreaks.sqlite", "0 breaks rows, its run says"),
    ] {
        for target in ["t.sqlite", "fresh.sqlite"] {
            let out = d.run(&["merge", shard, "--into", target]);
            let e = stderr(&out);
            assert_eq!(out.status.code(), Some(1), "{shard}: {e}");
            assert!(
                e.starts_with(&format!("error: {shard}: the shard is damaged: ")),
                "{e}"
            );
            assert!(e.contains(want), "{shard}: {e}");
        }
        assert_eq!(
            before,
            digest(&d.path("t.sqlite")),
            "{shard}: nothing written"
        );
        assert!(!d.path("fresh.sqlite").exists(), "no target made");
    }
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
fn a_second_report_leaves_the_users_files_alone() {
    let d = Dir::new();
    finished(&d, "r.sqlite");
    std::fs::create_dir(d.path("rep")).unwrap();
    d.ok(&["report", "t", "--db", "r.sqlite", "--out", "rep"]);
    let rep = d.path("rep");
    let manifest = std::fs::read_to_string(rep.join("manifest.txt")).unwrap();
    assert!(manifest.lines().any(|l| l == "fits.json"), "{manifest}");
    assert!(manifest.lines().any(|l| l == "points.csv"), "{manifest}");
    for f in ["important.csv", "my-figure.svg", "query-export.csv"] {
        std::fs::write(rep.join(f), "mine").unwrap();
    }
    // A file the first report wrote and the second will not: removed.
    std::fs::write(rep.join("stale_R9.svg"), "old").unwrap();
    std::fs::write(
        rep.join("manifest.txt"),
        format!("{manifest}stale_R9.svg\n"),
    )
    .unwrap();
    let out = bin()
        .args(["report", "t", "--db", "../r.sqlite", "--out", "."])
        .current_dir(&rep)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    for f in ["important.csv", "my-figure.svg", "query-export.csv"] {
        assert_eq!(std::fs::read_to_string(rep.join(f)).unwrap(), "mine", "{f}");
    }
    assert!(!rep.join("stale_R9.svg").exists());
    assert!(rep.join("points.csv").exists());
    assert_eq!(
        std::fs::read_to_string(rep.join("manifest.txt")).unwrap(),
        manifest
    );
}

#[test]
fn query_statements_that_would_create_files_are_refused() {
    let d = Dir::new();
    finished(&d, "q.sqlite");
    for (sql, file) in [
        ("VACUUM INTO 'vacuumed.db'", "vacuumed.db"),
        ("ATTACH 'file:attached.db?mode=rwc' AS x", "attached.db"),
        ("ATTACH 'plain.db' AS x", "plain.db"),
    ] {
        let out = d.run(&["query", sql, "--db", "q.sqlite"]);
        let e = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{sql}: {e}");
        assert!(e.starts_with("error: q.sqlite: query: "), "{sql}: {e}");
        assert!(!d.path(file).exists(), "{sql} created {file}");
        assert!(
            !d.path("file:attached.db?mode=rwc").exists(),
            "{sql}: created a file named like the URI"
        );
    }
}

#[test]
fn query_streams_rows_and_stops_at_limits_and_signals() {
    let d = Dir::new();
    finished(&d, "q.sqlite");
    // Rows come as they are found: the first ones show up long before any end.
    let mut child = bin()
        .args([
            "query",
            &format!("{ENDLESS} SELECT x FROM c"),
            "--db",
            "q.sqlite",
            "--format",
            "csv",
            "--timeout",
            "30",
        ])
        .current_dir(d.tmp.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        let lines: Vec<String> = BufReader::new(stdout)
            .lines()
            .take(4)
            .map(|l| l.unwrap_or_default())
            .collect();
        let _ = tx.send(lines);
    });
    let first = rx.recv_timeout(Duration::from_secs(10));
    let _ = child.kill();
    let _ = child.wait();
    assert_eq!(
        first.expect("no rows within 10 s: rows are not streamed"),
        ["x", "1", "2", "3"]
    );

    // --timeout stops a query that produces nothing.
    let started = Instant::now();
    let count = format!("{ENDLESS} SELECT count(*) FROM c");
    let out = d.run(&["query", &count, "--db", "q.sqlite", "--timeout", "1"]);
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{e}");
    assert!(e.contains("stopped after 1 s (--timeout)"), "{e}");
    assert!(started.elapsed() < Duration::from_secs(10));

    // --max-rows ends the output properly and says there was more.
    let out = d.run(&[
        "query",
        &format!("{ENDLESS} SELECT x FROM c"),
        "--db",
        "q.sqlite",
        "--format",
        "json",
        "--max-rows",
        "3",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v, serde_json::json!([{"x": 1}, {"x": 2}, {"x": 3}]));
    assert!(stderr(&out).contains("--max-rows 3"), "{}", stderr(&out));

    // SIGINT and SIGTERM stop it cleanly with exit code 130.
    for sig in [libc::SIGINT, libc::SIGTERM] {
        let child = bin()
            .args(["query", &count, "--db", "q.sqlite", "--timeout", "0"])
            .current_dir(d.tmp.path())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(500));
        let sent = Instant::now();
        // SAFETY: sending a signal to our own child.
        unsafe { libc::kill(child.id() as libc::pid_t, sig) };
        let out = child.wait_with_output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(130),
            "signal {sig}: {}",
            stderr(&out)
        );
        assert!(
            stderr(&out).contains("query interrupted"),
            "{}",
            stderr(&out)
        );
        assert!(sent.elapsed() < Duration::from_secs(5));
    }
}

#[test]
fn read_only_folders_are_read_and_blamed_right() {
    use std::os::unix::fs::PermissionsExt;
    let mode = |p: &Path, m: u32| std::fs::set_permissions(p, std::fs::Permissions::from_mode(m));
    let d = Dir::new();
    mode(d.tmp.path(), 0o755).unwrap();
    std::fs::create_dir(d.path("ro")).unwrap();
    std::fs::create_dir(d.path("out")).unwrap();
    mode(&d.path("out"), 0o777).unwrap();
    d.write("t.toml", &tiny_spec("t", &[300.0, 900.0], 1));
    d.ok(&["run", "t.toml", "--db", "ro/w.sqlite", "--jobs", "2"]);
    d.ok(&["run", "t.toml", "--db", "out/s.sqlite", "--jobs", "2"]);
    std::fs::copy(d.path("out/s.sqlite"), d.path("out/t.sqlite")).unwrap();
    mode(&d.path("out/t.sqlite"), 0o644).unwrap();
    mode(&d.path("ro"), 0o555).unwrap();
    // The test is only worth something if the folder really is read-only to the command.
    let probe = unprivileged(
        d.tmp.path(),
        &["merge", "out/s.sqlite", "--into", "ro/p.sqlite"],
    );
    assert!(
        !probe.status.success(),
        "the folder is writable: the test would prove nothing"
    );
    assert!(!d.path("ro/p.sqlite").exists());

    for args in [
        vec!["status", "--db", "ro/w.sqlite"],
        vec!["status", "t", "--db", "ro/w.sqlite"],
        vec![
            "query",
            "SELECT count(*) AS n FROM runs",
            "--db",
            "ro/w.sqlite",
        ],
        vec!["plan", "t.toml", "--db", "ro/w.sqlite"],
        vec!["report", "t", "--db", "ro/w.sqlite", "--out", "out/rep"],
    ] {
        let out = unprivileged(d.tmp.path(), &args);
        let e = stderr(&out);
        assert!(out.status.success(), "{args:?}: {e}");
        assert!(
            e.contains("note: ro/w.sqlite: opened as immutable"),
            "{args:?}: {e}"
        );
    }
    assert!(d.path("out/rep/report.md").exists());
    // A shard in a read-only folder merges.
    let out = unprivileged(
        d.tmp.path(),
        &["merge", "ro/w.sqlite", "--into", "out/new.sqlite"],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        int(&db(&d.path("out/new.sqlite")), "SELECT count(*) FROM runs"),
        2
    );
    // Commands that write say that the database is read-only, naming it.
    for (args, name) in [
        (vec!["run", "t.toml", "--db", "ro/w.sqlite"], "ro/w.sqlite"),
        (
            vec!["merge", "out/s.sqlite", "--into", "ro/w.sqlite"],
            "ro/w.sqlite",
        ),
        (
            vec!["merge", "out/s.sqlite", "--into", "out/t.sqlite"],
            "out/t.sqlite",
        ),
    ] {
        let out = unprivileged(d.tmp.path(), &args);
        let e = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {e}");
        assert!(
            e.starts_with(&format!("error: {name}: read-only")),
            "{args:?}: {e}"
        );
    }
}

#[test]
fn bad_files_are_named_and_leave_nothing_behind() {
    let d = Dir::new();
    finished(&d, "good.sqlite");
    d.write("bad.sqlite", &"not a database, just text\n".repeat(200));
    for args in [
        vec!["status", "--db", "bad.sqlite"],
        vec!["query", "SELECT 1", "--db", "bad.sqlite"],
        vec!["report", "t", "--db", "bad.sqlite", "--out", "rep"],
        vec!["run", "t.toml", "--db", "bad.sqlite"],
        vec!["merge", "good.sqlite", "--into", "bad.sqlite"],
        vec!["merge", "bad.sqlite", "--into", "new.sqlite"],
    ] {
        let out = d.run(&args);
        let e = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {e}");
        assert!(
            e.contains("bad.sqlite: file is not a database"),
            "{args:?}: {e}"
        );
    }
    assert!(
        !d.path("new.sqlite").exists(),
        "a refused merge made a target"
    );
    assert!(!d.path("rep").exists());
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
