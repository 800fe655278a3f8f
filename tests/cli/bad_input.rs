//! Must show 4: malformed specs (`tests/fixtures/bad-specs/`, each with the expected
//! message substring in `expected.txt`) are refused with a one-line error naming the
//! file, the key and the reason; nothing panics; the database is untouched. Also a
//! campaign name reused with a different model, and a missing spec file.

use std::path::PathBuf;

use crate::util::{digest, tiny_spec, Dir};

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bad-specs")
}

fn expected() -> Vec<(String, String)> {
    let text = std::fs::read_to_string(fixtures().join("expected.txt")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (f, want) = l.split_once('\t').expect("FILE<TAB>SUBSTRING");
            (f.to_string(), want.to_string())
        })
        .collect()
}

/// Checks one refusal: exit code 1, one `error: ` line on stderr naming `file` and
/// containing `want`.
fn assert_refused(out: &std::process::Output, file: &str, want: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{file}: {stderr}");
    assert!(!stderr.contains("panicked"), "{file}: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{file}: one line: {stderr}");
    assert!(lines[0].starts_with("error: "), "{file}: {stderr}");
    assert!(lines[0].contains(file), "{file}: names the file: {stderr}");
    assert!(lines[0].contains(want), "{file}: {stderr:?} lacks {want:?}");
}

#[test]
fn corpus_of_bad_specs_is_refused_and_writes_nothing() {
    let cases = expected();
    assert!(cases.len() >= 25, "only {} bad specs", cases.len());
    // Every fixture file has an expectation.
    let mut files: Vec<String> = std::fs::read_dir(fixtures())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f != "expected.txt")
        .collect();
    files.sort();
    let mut listed: Vec<String> = cases.iter().map(|(f, _)| f.clone()).collect();
    listed.sort();
    assert_eq!(files, listed, "fixtures and expected.txt disagree");

    let d = Dir::new();
    d.write("good.toml", &tiny_spec("bad", &[200.0], 1));
    d.ok(&["run", "good.toml", "--db", "db.sqlite"]);
    let before = digest(&d.path("db.sqlite"));
    for (file, want) in &cases {
        let path = fixtures().join(file);
        let path = path.to_str().unwrap();
        for cmd in ["plan", "run"] {
            assert_refused(&d.run(&[cmd, path, "--db", "db.sqlite"]), file, want);
            assert_refused(&d.run(&[cmd, path, "--db", "fresh.sqlite"]), file, want);
            assert!(
                !d.path("fresh.sqlite").exists(),
                "{file}: {cmd} created a database"
            );
        }
    }
    assert_eq!(before, digest(&d.path("db.sqlite")), "the database changed");
}

#[test]
fn reused_name_with_another_model_is_refused() {
    let d = Dir::new();
    d.write("a.toml", &tiny_spec("same", &[200.0], 1));
    d.ok(&["run", "a.toml", "--db", "db.sqlite"]);
    let before = digest(&d.path("db.sqlite"));
    let changed = tiny_spec("same", &[200.0], 1)
        .replace("polygon_size = 1.0", "polygon_size = 1.0\neps_th = 0.004");
    d.write("b.toml", &changed);
    for cmd in ["plan", "run"] {
        let out = d.run(&[cmd, "b.toml", "--db", "db.sqlite"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains("campaign `same` already exists"),
            "{stderr}"
        );
        assert!(
            stderr.contains("`eps_th`: unset there, 0.004 here"),
            "{stderr}"
        );
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
    }
    assert_eq!(before, digest(&d.path("db.sqlite")));
}

#[test]
fn missing_spec_file_is_one_line() {
    let d = Dir::new();
    let out = d.run(&["run", "nowhere.toml"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr.starts_with("error: nowhere.toml: cannot read the spec"),
        "{stderr}"
    );
    assert!(!d.path("shatter.sqlite").exists());
}

/// The first-hour errors of issue 15: each is one line that says what is wrong and
/// what to do, and comes before any work.
#[test]
fn command_line_mistakes_get_early_clear_errors() {
    let d = Dir::new();
    let refused = |args: &[&str], want: &str| {
        let out = d.run(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_ne!(out.status.code(), Some(0), "{args:?}: {stderr}");
        assert!(stderr.contains(want), "{args:?}: {stderr:?} lacks {want:?}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?}: nothing simulated");
    };
    refused(
        &["simulate", "--seed", "-1"],
        "--seed <SEED>': must be zero or positive, got -1",
    );
    refused(
        &["simulate", "--set", "eps_t=0.01"],
        "unknown parameter `eps_t`; did you mean `eps_th`? (`shatter params` lists them)",
    );
    refused(
        &["simulate", "--radius", "5", "--set", "dt_factor=1.5"],
        "1.5 is above the stability bound of the gear integrator (about 0.45)",
    );
    refused(
        &[
            "simulate",
            "--radius",
            "20",
            "--v0",
            "400",
            "--picture",
            "/nonexistent/dir/x.svg",
        ],
        "--picture /nonexistent/dir/x.svg: the folder /nonexistent/dir does not exist",
    );
    d.write("f", "a file");
    refused(
        &[
            "simulate",
            "--radius",
            "20",
            "--picture-dir",
            "f/snaps",
            "--snapshots",
            "0.001",
        ],
        "--picture-dir f/snaps: cannot create the folder",
    );
    d.write("s.toml", &tiny_spec("s", &[300.0], 1));
    d.ok(&["run", "s.toml"]);
    refused(
        &["report", "s", "--out", "f"],
        "--out f: exists and is not a folder",
    );
    refused(
        &["query", "DELETE FROM jobs"],
        "`query` is read-only by design: it runs only statements that read",
    );
    refused(
        &["query", "PRAGMA journal_mode=DELETE"],
        "to change the database use the sqlite3 shell",
    );
    // `--force` accepts a factor above the bound.
    let out = d.run(&[
        "simulate",
        "--radius",
        "3",
        "--set",
        "polygon_size=1",
        "--set",
        "dt_factor=0.6",
        "--force",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `shatter params` lists every model key with unit, default, range and a line of
/// description, as a table and as JSON.
#[test]
fn params_lists_every_key() {
    let d = Dir::new();
    let table = d.ok(&["params"]);
    let row = table
        .lines()
        .find(|l| l.starts_with("eps_th "))
        .expect("an eps_th row");
    assert!(
        row.contains("0.00704") && row.contains("> 0") && row.contains("breaking threshold"),
        "{row}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&d.ok(&["params", "--format", "json"])).unwrap();
    let rows = json.as_array().unwrap();
    let simulated: serde_json::Value = serde_json::from_str(&d.ok(&[
        "simulate",
        "--radius",
        "3",
        "--set",
        "polygon_size=1",
        "--json",
    ]))
    .unwrap();
    let keys: Vec<&str> = rows.iter().map(|r| r["key"].as_str().unwrap()).collect();
    let mut want: Vec<&str> = simulated["params"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    let mut got = keys.clone();
    got.sort_unstable();
    want.sort_unstable();
    assert_eq!(got, want);
    let dt = rows.iter().find(|r| r["key"] == "dt_factor").unwrap();
    assert_eq!(dt["default"], 0.3);
    assert_eq!(dt["unit"], "-");
    // `--velocity` is understood as `--v0`.
    let v = d.ok(&[
        "simulate",
        "--radius",
        "3",
        "--set",
        "polygon_size=1",
        "--velocity",
        "321",
        "--json",
    ]);
    assert!(v.contains("\"v0\":321.0"), "{}", &v[..200.min(v.len())]);
}
