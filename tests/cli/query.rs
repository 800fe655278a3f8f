//! Must show 5: `query` is read-only (`DELETE` fails and deletes nothing), prints
//! table, CSV and JSON, and reports invalid SQL with SQLite's message.

use crate::util::{db, digest, int, tiny_spec, Dir};

fn setup() -> Dir {
    let d = Dir::new();
    d.write("q.toml", &tiny_spec("q", &[300.0, 600.0], 2));
    d.ok(&["run", "q.toml", "--db", "q.sqlite", "--jobs", "2"]);
    d
}

#[test]
fn query_is_read_only_and_formats() {
    let d = setup();
    let before = digest(&d.path("q.sqlite"));
    for sql in [
        "DELETE FROM runs",
        "DROP TABLE fragment_rows",
        "DELETE FROM fragments",
        "INSERT INTO campaigns (name, spec_file, spec_json, model_json, created_at, updated_at) VALUES ('x', '', '', '', '', '')",
        "UPDATE jobs SET status = 'pending'",
        "PRAGMA user_version = 7",
        "CREATE TABLE t (x)",
    ] {
        let out = d.run(&["query", sql, "--db", "q.sqlite"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{sql}: {stderr}");
        assert!(stderr.contains("readonly") || stderr.contains("read-only") || stderr.contains("read only"), "{sql}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    assert_eq!(before, digest(&d.path("q.sqlite")), "the database changed");
    assert_eq!(
        int(&db(&d.path("q.sqlite")), "SELECT count(*) FROM runs"),
        4
    );

    let sql =
        "SELECT seed, v0, n_fragments, m_max / m_total AS frac FROM run_points ORDER BY v0, seed";
    let table = d.ok(&["query", sql, "--db", "q.sqlite"]);
    let lines: Vec<&str> = table.lines().collect();
    assert!(
        lines[0]
            .split_whitespace()
            .eq(["seed", "v0", "n_fragments", "frac"]),
        "{table}"
    );
    assert!(lines[1].starts_with("----"), "{table}");
    assert_eq!(lines.len(), 2 + 4 + 1, "{table}");
    assert_eq!(lines[6], "(4 rows)");

    let csv = d.ok(&["query", sql, "--db", "q.sqlite", "--format", "csv"]);
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows[0], "seed,v0,n_fragments,frac");
    assert_eq!(rows.len(), 5);
    assert!(rows[1].starts_with("1,300,"), "{csv}");

    let json = d.ok(&["query", sql, "--db", "q.sqlite", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_str(&json).expect("valid JSON");
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), 4);
    assert_eq!(a[0]["seed"], 1);
    assert_eq!(a[0]["v0"], 300.0);
    let frac = a[3]["frac"].as_f64().unwrap();
    assert!(frac > 0.0 && frac <= 1.0, "{json}");
    // Full precision in CSV and JSON: the same number as the database has.
    let exact: f64 = db(&d.path("q.sqlite"))
        .query_row(
            "SELECT m_max / m_total FROM run_points ORDER BY v0 DESC, seed DESC LIMIT 1",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(frac.to_bits(), exact.to_bits());
    let last_csv: f64 = rows[4].rsplit(',').next().unwrap().parse().unwrap();
    assert_eq!(last_csv.to_bits(), exact.to_bits());
}

#[test]
fn invalid_sql_prints_sqlites_message() {
    let d = setup();
    for (sql, want) in [
        ("SELEC * FROM runs", "syntax error"),
        ("SELECT * FROM nowhere", "no such table: nowhere"),
        ("SELECT nope FROM runs", "no such column: nope"),
    ] {
        let out = d.run(&["query", sql, "--db", "q.sqlite"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.starts_with("error: "), "{stderr}");
        assert!(stderr.contains(want), "{sql}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let out = d.run(&["query", "SELECT 1", "--db", "missing.sqlite"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no such database"));
    assert!(!d.path("missing.sqlite").exists());
}

#[test]
fn status_counts_per_campaign() {
    let d = setup();
    let out = d.ok(&["status", "--db", "q.sqlite"]);
    let row = out
        .lines()
        .find(|l| l.starts_with("q "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(
        row.split_whitespace()
            .take(6)
            .eq(["q", "4", "0", "0", "4", "0"]),
        "{out}"
    );
    let out = d.run(&["status", "nope", "--db", "q.sqlite"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("no campaign named `nope`"));
}
