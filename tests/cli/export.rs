//! `shatter export`: one campaign into a new, compact, single-file database that
//! merges back; an existing file is never overwritten.

use crate::util::{db, dump, int, tiny_spec, Dir};

#[test]
fn export_writes_one_campaign_into_one_new_file_that_merges_back() {
    let d = Dir::new();
    d.write("a.toml", &tiny_spec("a", &[300.0, 900.0], 2));
    d.write("b.toml", &tiny_spec("b", &[600.0], 1));
    d.ok(&["run", "a.toml", "--db", "w.sqlite", "--jobs", "2"]);
    d.ok(&["run", "b.toml", "--db", "w.sqlite", "--jobs", "2"]);
    let out = d.ok(&["export", "a", "--db", "w.sqlite", "--out", "a.sqlite"]);
    assert!(out.contains("4 job(s), 4 with results"), "{out}");
    assert!(!d.path("a.sqlite-wal").exists() && !d.path("a.sqlite-shm").exists());
    let e = db(&d.path("a.sqlite"));
    assert_eq!(dump(&e, "PRAGMA journal_mode"), ["delete"]);
    assert_eq!(int(&e, "SELECT count(*) FROM campaigns"), 1);
    assert_eq!(int(&e, "SELECT count(*) FROM jobs"), 4);
    assert_eq!(int(&e, "PRAGMA freelist_count"), 0, "VACUUMed");
    crate::util::check_consistent(&d.path("a.sqlite"));
    // The same rows as in the working database, by key.
    let w = db(&d.path("w.sqlite"));
    for sql in [
        "SELECT * FROM fragments WHERE key IN (SELECT key FROM campaign_jobs WHERE campaign = 'a') ORDER BY key, idx",
        "SELECT * FROM series WHERE key IN (SELECT key FROM campaign_jobs WHERE campaign = 'a') ORDER BY key, idx",
        "SELECT key, m_max, n_fragments FROM campaign_points WHERE campaign = 'a' ORDER BY key",
    ] {
        assert_eq!(dump(&w, sql), dump(&e, sql), "{sql}");
    }
    drop(e);
    // It merges into a new working database.
    let out = d.ok(&["merge", "a.sqlite", "--into", "new.sqlite"]);
    assert!(out.contains("4 done job(s) added"), "{out}");
    // Never overwritten; an unknown campaign writes nothing.
    let before = std::fs::read(d.path("a.sqlite")).unwrap();
    let again = d.run(&["export", "b", "--db", "w.sqlite", "--out", "a.sqlite"]);
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("a.sqlite: exists already"), "{stderr}");
    assert_eq!(std::fs::read(d.path("a.sqlite")).unwrap(), before);
    let none = d.run(&["export", "zz", "--db", "w.sqlite", "--out", "zz.sqlite"]);
    assert!(String::from_utf8_lossy(&none.stderr).contains("no campaign named `zz`"));
    assert!(!d.path("zz.sqlite").exists());
}
