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
