//! Must show 8: the database (schema 7) opens in the stock `sqlite3` shell, and every SQL example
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
    assert_eq!(String::from_utf8_lossy(&out.stdout), "7\n4\n");
}

/// The README's demo command writes only files that git ignores, so a new user's
/// checkout stays clean after it (issue 15, item 4): its database (the default
/// `shatter.sqlite`, with its `-wal` and `-shm`) and its report folder.
#[test]
fn the_readme_demo_writes_only_ignored_files() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let demo = readme
        .lines()
        .find(|l| l.starts_with("cargo run --release -- run campaigns/demo.toml"))
        .expect("the demo command in README.md");
    let out = demo
        .split("--out ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .expect("the demo's report goes to an --out folder");
    assert!(
        !demo.contains("--db"),
        "the demo uses the default database: {demo}"
    );
    if !root.join(".git").exists() {
        println!(
            "skipped the git check: {} is not a git checkout",
            root.display()
        );
        return;
    }
    let files = [
        "shatter.sqlite".to_string(),
        "shatter.sqlite-wal".to_string(),
        "shatter.sqlite-shm".to_string(),
        format!("{out}/report.md"),
        format!("{out}/fits.json"),
        format!("{out}/m_max.svg"),
    ];
    // `git check-ignore` exits 0 if any of its paths is ignored: one path a call.
    for f in &files {
        let ok = Command::new("git")
            .arg("-C")
            .arg(&root)
            .args(["check-ignore", "--no-index", "-q", f])
            .status()
            .expect("git")
            .success();
        assert!(
            ok,
            "{f} is not ignored by git: the demo would dirty the checkout"
        );
    }
}
