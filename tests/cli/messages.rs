//! The CLI's one-line user errors, word for word (insta snapshots): every malformed
//! spec of `tests/fixtures/bad-specs/` under `plan`, and the errors of `report`,
//! `status` and `simulate` for a campaign, database or argument that is not there.
//! A changed message shows as a snapshot diff (`cargo insta review`).

use std::path::PathBuf;

use crate::util::{error_line, tiny_spec, Dir};

/// The stderr of `shatter ARGS` in `d`, which must fail with one `error: ` line;
/// the temporary directory and the fixtures folder written as `[DIR]`, `[FIXTURES]`.
fn one_line_error(d: &Dir, args: &[&str]) -> String {
    let stderr = error_line(&d.run(args), &format!("{args:?}"));
    let dir = d.tmp.path().to_string_lossy().into_owned();
    stderr
        .trim_end()
        .replace(&fixtures().to_string_lossy().into_owned(), "[FIXTURES]")
        .replace(&dir, "[DIR]")
}

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bad-specs")
}

#[test]
fn bad_spec_messages() {
    let d = Dir::new();
    let mut files: Vec<String> = std::fs::read_dir(fixtures())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f != "expected.txt")
        .collect();
    files.sort();
    let lines: Vec<String> = files
        .iter()
        .map(|f| {
            let path = fixtures().join(f);
            one_line_error(&d, &["plan", path.to_str().unwrap(), "--db", "db.sqlite"])
        })
        .collect();
    insta::assert_snapshot!(lines.join("\n"));
}

#[test]
fn missing_campaign_database_and_argument_messages() {
    let d = Dir::new();
    d.write("c.toml", &tiny_spec("here", &[200.0], 1));
    d.ok(&["run", "c.toml", "--db", "db.sqlite"]);
    let lines = [
        one_line_error(&d, &["report", "nope", "--db", "db.sqlite"]),
        one_line_error(&d, &["report", "here", "--db", "absent.sqlite"]),
        one_line_error(&d, &["status", "nope", "--db", "db.sqlite"]),
        one_line_error(&d, &["run", "absent.toml", "--db", "db.sqlite"]),
        one_line_error(&d, &["simulate", "--radius", "-3"]),
    ];
    insta::assert_snapshot!(lines.join("\n"));
}
