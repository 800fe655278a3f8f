//! Must show 6: a database with a newer schema version than the binary is refused
//! with a clear message, by every command, and left as it was.

use crate::util::{digest, tiny_spec, Dir};

#[test]
fn newer_schema_is_refused() {
    let d = Dir::new();
    d.write("s.toml", &tiny_spec("s", &[200.0], 1));
    d.ok(&["run", "s.toml", "--db", "s.sqlite"]);
    {
        let c = rusqlite::Connection::open(d.path("s.sqlite")).unwrap();
        c.pragma_update(None, "user_version", 999).unwrap();
    }
    let before = digest(&d.path("s.sqlite"));
    for args in [
        vec!["run", "s.toml", "--db", "s.sqlite"],
        vec!["plan", "s.toml", "--db", "s.sqlite"],
        vec!["status", "--db", "s.sqlite"],
        vec!["query", "SELECT count(*) FROM runs", "--db", "s.sqlite"],
    ] {
        let out = d.run(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("schema version 999 is newer than this binary's"),
            "{args:?}: {stderr}"
        );
        assert!(stderr.contains("use a newer shatter"), "{stderr}");
    }
    assert_eq!(before, digest(&d.path("s.sqlite")));
}

/// Issue 15, item 11: the units of every column are queryable (`columns`), the time
/// of first contact is named so, and a committed result file of an older schema
/// (reports/results/, schema 3) still merges: from a migrated copy, the file itself
/// unchanged.
#[test]
fn units_are_queryable_and_an_older_schema_file_still_merges() {
    let d = Dir::new();
    let committed = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("reports/results/sensitivity-combined-r30-seed1.sqlite");
    let src = d.path("old.sqlite");
    std::fs::copy(&committed, &src).unwrap();
    let old_version = crate::util::int(&crate::util::db(&src), "PRAGMA user_version");
    assert!(
        old_version < 4,
        "the committed file is of schema {old_version}"
    );
    let before = digest(&src);
    let out = d.ok(&["merge", "old.sqlite", "--into", "all.sqlite"]);
    assert!(out.contains("done job(s) added"), "{out}");
    assert_eq!(before, digest(&src), "the older file is left as it was");
    let c = crate::util::db(&d.path("all.sqlite"));
    let runs = crate::util::int(&c, "SELECT count(*) FROM runs");
    assert!(runs > 0);
    assert_eq!(
        runs,
        crate::util::int(&crate::util::db(&src), "SELECT count(*) FROM runs")
    );
    // The values of the renamed column came along.
    assert_eq!(
        crate::util::int(
            &c,
            "SELECT count(*) FROM campaign_points WHERE t_first_contact > 0"
        ),
        runs
    );
    // Merging it again changes nothing; the report reads the merged database.
    let again = d.ok(&["merge", "old.sqlite", "--into", "all.sqlite"]);
    assert!(again.contains(" 0 done job(s) added"), "{again}");
    let unit = d.ok(&[
        "query",
        "SELECT unit FROM columns WHERE tbl = 'runs' AND name = 't_first_contact'",
        "--db",
        "all.sqlite",
        "--format",
        "csv",
    ]);
    assert_eq!(unit.trim().lines().last(), Some("s"), "{unit}");
    let out = d.run(&["query", "SELECT t_contact FROM runs", "--db", "all.sqlite"]);
    let e = crate::util::error_line(&out, "the old column name");
    assert!(e.contains("t_contact"), "{e}");
}
