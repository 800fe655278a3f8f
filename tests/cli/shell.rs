//! Must show 8: the database opens in the stock `sqlite3` shell, and every SQL example
//! of README.md runs there.

use std::path::PathBuf;
use std::process::Command;

use crate::util::{tiny_spec, Dir};

/// The ```sql blocks of README.md, one statement each.
fn readme_queries() -> Vec<String> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("README.md");
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = Vec::new();
    let mut block: Option<String> = None;
    for line in text.lines() {
        match (&mut block, line.trim_start()) {
            (None, l) if l.starts_with("```sql") => block = Some(String::new()),
            (Some(b), l) if l.starts_with("```") => {
                out.push(b.trim().to_string());
                block = None;
            }
            (Some(b), _) => {
                b.push_str(line);
                b.push('\n');
            }
            _ => {}
        }
    }
    out
}

#[test]
fn stock_sqlite3_shell_runs_the_readme_queries() {
    let Ok(version) = Command::new("sqlite3").arg("--version").output() else {
        panic!("the sqlite3 shell is not installed (apt-get install sqlite3; .ci/run installs it)");
    };
    eprintln!(
        "sqlite3 {}",
        String::from_utf8_lossy(&version.stdout).trim()
    );
    let d = Dir::new();
    // The README's queries name the campaign `demo`; a tiny stand-in has that name.
    d.write("demo.toml", &tiny_spec("demo", &[300.0, 900.0], 2));
    d.ok(&["run", "demo.toml", "--jobs", "2"]);
    let queries = readme_queries();
    assert!(
        queries.len() >= 3,
        "README has {} SQL examples",
        queries.len()
    );
    for sql in &queries {
        let out = Command::new("sqlite3")
            .args(["-bail", "-header", "shatter.sqlite", sql])
            .current_dir(d.tmp.path())
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success() && stderr.is_empty(), "{sql}\n{stderr}");
        assert!(stdout.lines().count() >= 2, "{sql}: no rows\n{stdout}");
        // And through `shatter query` too.
        d.ok(&["query", sql]);
    }
    // The shell sees the schema version and the tables.
    let out = Command::new("sqlite3")
        .args([
            "shatter.sqlite",
            "PRAGMA user_version; SELECT count(*) FROM runs;",
        ])
        .current_dir(d.tmp.path())
        .output()
        .unwrap();
    assert_eq!(String::from_utf8_lossy(&out.stdout), "3\n4\n");
}
