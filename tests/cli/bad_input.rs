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
