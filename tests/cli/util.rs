//! The one helper module of the integration tests: run the binary in a temp dir,
//! check its one-line errors, write specs, read the database. `tests/cli/` uses it as
//! `crate::util`; `tests/report.rs`, `replay.rs`, `frames.rs`, `simulate.rs` and
//! `slurm.rs` include it with `#[path = "cli/util.rs"]`, each using some of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use rusqlite::Connection;

/// The `shatter` binary under test.
pub fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shatter"));
    c.env_remove("RUST_LOG");
    c
}

/// Runs `shatter ARGS` in `dir`.
pub fn run_in(dir: &Path, args: &[&str]) -> Output {
    bin()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run shatter")
}

/// Runs `shatter ARGS` in `dir`, asserts success and returns the standard output.
pub fn ok_in(dir: &Path, args: &[&str]) -> String {
    let out = run_in(dir, args);
    assert!(
        out.status.success(),
        "shatter {args:?} failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The standard error of a command that must have failed (`what` names it) with one
/// `error: ` line and no panic.
pub fn error_line(out: &Output, what: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{what} should fail");
    assert!(err.starts_with("error: "), "{what}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    err
}

/// A temporary working directory with a spec and a database path.
pub struct Dir {
    pub tmp: tempfile::TempDir,
}

impl Dir {
    pub fn new() -> Dir {
        Dir {
            tmp: tempfile::tempdir().expect("temp dir"),
        }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.tmp.path().join(name)
    }

    /// Writes `text` to `name` and returns its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, text).expect("write spec");
        p
    }

    /// Runs `shatter ARGS` in this directory.
    pub fn run(&self, args: &[&str]) -> Output {
        run_in(self.tmp.path(), args)
    }

    /// Runs `shatter ARGS` and asserts success.
    pub fn ok(&self, args: &[&str]) -> String {
        ok_in(self.tmp.path(), args)
    }
}

/// A spec of tiny, fast jobs (R = 3 cm: about 0.1 s each with optimisation).
pub fn tiny_spec(name: &str, v0: &[f64], seeds: u32) -> String {
    let v: Vec<String> = v0.iter().map(|x| format!("{x:?}")).collect();
    format!(
        "name = \"{name}\"\ndescription = \"test\"\n[model]\npolygon_size = 1.0\n[sweep]\nradius = [3.0]\nv0 = [{}]\ntheta = [90.0]\nseeds = {seeds}\n[output]\nseries_every = 100\n",
        v.join(", ")
    )
}

/// Opens a database for checking (read-only).
pub fn db(path: &Path) -> Connection {
    Connection::open_with_flags(path, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY).expect("open db")
}

/// One integer from `sql`.
pub fn int(conn: &Connection, sql: &str) -> i64 {
    conn.query_row(sql, [], |r| r.get(0))
        .unwrap_or_else(|e| panic!("{sql}: {e}"))
}

/// Every row of `sql` as text, for comparisons (floats by their bits).
pub fn dump(conn: &Connection, sql: &str) -> Vec<String> {
    let mut stmt = conn.prepare(sql).unwrap_or_else(|e| panic!("{sql}: {e}"));
    let n = stmt.column_count();
    let mut rows = stmt.query([]).unwrap();
    let mut out = Vec::new();
    while let Some(row) = rows.next().unwrap() {
        let cells: Vec<String> = (0..n)
            .map(|i| match row.get_ref(i).unwrap() {
                rusqlite::types::ValueRef::Real(x) => format!("{:016x}", x.to_bits()),
                rusqlite::types::ValueRef::Integer(i) => i.to_string(),
                rusqlite::types::ValueRef::Text(t) => String::from_utf8_lossy(t).into_owned(),
                rusqlite::types::ValueRef::Null => "NULL".into(),
                rusqlite::types::ValueRef::Blob(b) => format!("{b:?}"),
            })
            .collect();
        out.push(cells.join("|"));
    }
    out
}

/// A digest of every table of the database (to show it is untouched).
pub fn digest(path: &Path) -> Vec<String> {
    let conn = db(path);
    let mut all = vec![format!(
        "user_version {}",
        int(&conn, "PRAGMA user_version")
    )];
    for t in [
        "campaigns",
        "campaign_jobs",
        "jobs",
        "runs",
        "fragments",
        "series",
        "breaks",
    ] {
        all.push(format!("table {t}"));
        all.extend(dump(&conn, &format!("SELECT * FROM {t} ORDER BY 1, 2")));
    }
    all
}

/// Checks the invariants of a store: every done job has exactly one `runs` row and
/// its fragments, series and breaks, nothing else has any; no job is left running.
pub fn check_consistent(path: &Path) {
    let c = db(path);
    let q = |sql: &str| int(&c, sql);
    assert_eq!(
        q("SELECT count(*) FROM jobs WHERE status = 'running'"),
        0,
        "running jobs left"
    );
    assert_eq!(
        q("SELECT count(*) FROM jobs WHERE status = 'done'"),
        q("SELECT count(*) FROM runs"),
        "one runs row per done job"
    );
    assert_eq!(
        q("SELECT count(*) FROM runs r JOIN jobs j USING (key) WHERE j.status != 'done'"),
        0
    );
    // Fragments exactly when a runs row, as many as n_fragments; same for breaks.
    assert_eq!(
        q("SELECT count(*) FROM fragments WHERE key NOT IN (SELECT key FROM runs)"),
        0
    );
    assert_eq!(
        q("SELECT count(*) FROM series WHERE key NOT IN (SELECT key FROM runs)"),
        0
    );
    assert_eq!(
        q("SELECT count(*) FROM breaks WHERE key NOT IN (SELECT key FROM runs)"),
        0
    );
    assert_eq!(
        q("SELECT count(*) FROM runs r WHERE n_fragments != (SELECT count(*) FROM fragments f WHERE f.key = r.key)"),
        0,
        "fragments rows = n_fragments"
    );
    assert_eq!(
        q("SELECT count(*) FROM runs r WHERE n_broken != (SELECT count(*) FROM breaks b WHERE b.key = r.key)"),
        0,
        "breaks rows = n_broken"
    );
    assert_eq!(
        q("SELECT count(*) FROM runs r WHERE (SELECT count(*) FROM series s WHERE s.key = r.key) = 0"),
        0,
        "every run has a series"
    );
    // No duplicate rows (beyond the primary keys: the same content twice).
    for (t, cols) in [
        ("fragments", "key, mass, x, y, vx, vy"),
        ("series", "key, t"),
        ("breaks", "key, beam"),
    ] {
        assert_eq!(
            q(&format!(
                "SELECT count(*) FROM (SELECT {cols} FROM {t} GROUP BY {cols} HAVING count(*) > 1)"
            )),
            0,
            "duplicate rows in {t}"
        );
    }
}
