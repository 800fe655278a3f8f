//! Scale-out end to end: `shatter slurm` writes a job array and a merge job; the
//! shards they produce, merged, must equal a local `shatter run` of the same campaign,
//! key by key.
//!
//! - `real_slurm_array_and_merge_match_a_local_run` submits to a real Slurm
//!   (`.ci/slurm-up.sh` starts a one-node cluster) and waits for the array and the
//!   merge. It is skipped, with a message, only where `sbatch` is not on PATH or no
//!   controller answers `scontrol ping`; under `CI=true` it fails instead.
//! - `scripts_run_by_hand_match_a_local_run` runs the same generated scripts with
//!   bash, as Slurm would (`SLURM_ARRAY_TASK_ID` = 1..N), so the scripts and `shatter
//!   merge` are tested everywhere; it also checks that merging again changes nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use rusqlite::Connection;

// The helpers of the CLI tests (binary, database reads, digests), shared.
#[path = "cli/util.rs"]
mod util;
use util::{bin, db, digest, dump, int};

/// How long the real Slurm test waits for the array and the merge.
const SLURM_WAIT: Duration = Duration::from_secs(300);

/// 12 jobs at R = 3 cm: each well under a second.
const SPEC: &str = "name = \"slurm-tiny\"\n\
description = \"tests/slurm.rs\"\n\
[model]\npolygon_size = 1.0\n\
[sweep]\nradius = [3.0]\nv0 = [100.0, 200.0, 300.0, 400.0, 500.0, 600.0]\ntheta = [90.0]\nseeds = 2\n\
[output]\nseries_every = 100\n";
const JOBS: i64 = 12;
const TASKS: u32 = 4;

fn check(out: Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn ok(args: &[&str], dir: &Path) -> String {
    let out = bin()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run shatter");
    check(out, &format!("shatter {args:?}"))
}

fn on_path(program: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|path| std::env::split_paths(&path).any(|dir| dir.join(program).is_file()))
}

/// The merged database holds every job of the campaign exactly once, done, with the
/// same observables, fragments, series and breaks as the local run; `status` works.
fn assert_matches_local(merged: &Path, local: &Path, dir: &Path) {
    let m = db(merged);
    assert_eq!(int(&m, "SELECT count(*) FROM jobs"), JOBS);
    assert_eq!(int(&m, "SELECT count(DISTINCT key) FROM jobs"), JOBS);
    assert_eq!(
        int(&m, "SELECT count(*) FROM jobs WHERE status = 'done'"),
        JOBS
    );
    assert_eq!(
        int(
            &m,
            "SELECT count(*) FROM campaign_jobs WHERE campaign = 'slurm-tiny'"
        ),
        JOBS
    );
    assert_eq!(int(&m, "SELECT count(*) FROM runs"), JOBS);
    assert_eq!(
        int(&m, "SELECT count(*) FROM jobs WHERE host IS NULL OR code_version IS NULL OR finished_at IS NULL"),
        0,
        "provenance copied"
    );
    let l = db(local);
    // Observables (all but the timings), key by key.
    let observables = "SELECT key, model_version, n_polygons, n_beams, n_broken, damage_ratio,
        n_fragments, m_total, m_max, m_2nd, moment_1, moment_2, m_avg, e0, e_kinetic_final,
        e_broken, plate_force_max, t_plate_force_max, t_first_contact, steps, dt, t_end, stop_reason
        FROM runs ORDER BY key";
    let want = dump(&l, observables);
    assert_eq!(want.len() as i64, JOBS);
    let got = dump(&m, observables);
    for (w, g) in want.iter().zip(&got) {
        assert_eq!(w, g, "runs row differs");
    }
    assert_eq!(want.len(), got.len());
    for sql in [
        "SELECT key, radius, v0, theta, seed, vn, params_json, status FROM jobs ORDER BY key",
        "SELECT * FROM fragments ORDER BY key, idx",
        "SELECT * FROM series ORDER BY key, idx",
        "SELECT * FROM breaks ORDER BY key, idx",
        "SELECT campaign, key, position FROM campaign_jobs ORDER BY campaign, key",
    ] {
        assert_eq!(dump(&l, sql), dump(&m, sql), "{sql}");
    }
    let db = merged.to_str().unwrap();
    let status = ok(&["status", "--db", db, "slurm-tiny"], dir);
    let row: Vec<&str> = status
        .lines()
        .find(|l| l.starts_with("slurm-tiny "))
        .unwrap_or_else(|| panic!("no campaign row in\n{status}"))
        .split_whitespace()
        .collect();
    assert_eq!(
        row[1..6],
        ["12", "0", "0", "12", "0"],
        "jobs pending running done failed:\n{status}"
    );
}

/// Writes the spec into `dir` and runs it locally into `dir/local.sqlite`.
fn setup(dir: &Path) -> (PathBuf, PathBuf) {
    let spec = dir.join("tiny.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let local = dir.join("local.sqlite");
    ok(
        &[
            "run",
            "tiny.toml",
            "--db",
            local.to_str().unwrap(),
            "--jobs",
            "2",
        ],
        dir,
    );
    (spec, local)
}

/// The job id after `word` in `text` ("... array job 12 ...").
fn id_after(text: &str, word: &str) -> String {
    let rest = text
        .split(word)
        .nth(1)
        .unwrap_or_else(|| panic!("no {word:?} in {text:?}"));
    let id: String = rest
        .trim_start()
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    assert!(!id.is_empty(), "no job id after {word:?} in {text:?}");
    id
}

/// The logs of the Slurm jobs, for failure messages.
fn logs(out: &Path) -> String {
    let mut s = String::new();
    if let Ok(entries) = std::fs::read_dir(out.join("logs")) {
        let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        for p in paths {
            let text = std::fs::read_to_string(&p).unwrap_or_default();
            s.push_str(&format!("--- {}\n{text}", p.display()));
        }
    }
    s
}

/// Why the real Slurm test cannot run here, or `None` when a controller answers:
/// `sbatch` must be on PATH and `scontrol ping` must report the controller UP.
fn slurm_unavailable() -> Option<String> {
    if !on_path("sbatch") {
        return Some("sbatch is not on PATH".into());
    }
    match Command::new("scontrol").arg("ping").output() {
        Ok(out) => {
            let text = String::from_utf8_lossy(&out.stdout).into_owned();
            if out.status.success() && text.contains("UP") {
                None
            } else {
                Some(format!(
                    "no Slurm controller answers (scontrol ping: {})",
                    text.trim()
                ))
            }
        }
        Err(e) => Some(format!("scontrol cannot run: {e}")),
    }
}

#[test]
fn real_slurm_array_and_merge_match_a_local_run() {
    if let Some(why) = slurm_unavailable() {
        // CI installs and starts a one-node Slurm (.ci/slurm-up.sh): there a missing
        // controller is a failure, not a reason to skip.
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but the real Slurm test cannot run: {why}"
        );
        eprintln!(
            "SKIPPED real_slurm_array_and_merge_match_a_local_run: {why} \
             (.ci/slurm-up.sh installs and starts a one-node Slurm)"
        );
        return;
    }
    let started = Instant::now();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let spec = dir.join("tiny.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let merged = dir.join("merged.sqlite");
    let out = dir.join("slurm");
    let tasks = TASKS.to_string();
    let printed = ok(
        &[
            "slurm",
            spec.to_str().unwrap(),
            "--tasks",
            &tasks,
            "--submit",
            "--db",
            merged.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--time",
            "10",
        ],
        dir,
    );
    let array = id_after(&printed, "array job");
    let merge = id_after(&printed, "merge job");
    let script = std::fs::read_to_string(out.join("array.sbatch")).unwrap();
    // The tasks run a copy of the binary in --out (the same bytes).
    let copy = out.join("shatter");
    assert!(
        script.contains(&format!("exec '{}' run ", copy.display())),
        "{script}"
    );
    assert_eq!(
        std::fs::read(&copy).unwrap(),
        std::fs::read(env!("CARGO_BIN_EXE_shatter")).unwrap()
    );

    // Meanwhile, the same campaign locally.
    let local = dir.join("local.sqlite");
    ok(
        &[
            "run",
            "tiny.toml",
            "--db",
            local.to_str().unwrap(),
            "--jobs",
            "1",
        ],
        dir,
    );

    let ids = format!("{array},{merge}");
    loop {
        let q = Command::new("squeue")
            .args(["-h", "-o", "%i %T", "-j", &ids])
            .output()
            .expect("run squeue");
        let listed = String::from_utf8_lossy(&q.stdout).trim().to_string();
        // squeue lists only pending and running jobs; once both ids are gone (or
        // forgotten: "Invalid job id"), the array and the merge have ended.
        if listed.is_empty() {
            break;
        }
        if started.elapsed() > SLURM_WAIT {
            let _ = Command::new("scancel").args([&array, &merge]).status();
            panic!(
                "Slurm jobs still queued after {SLURM_WAIT:?}:\n{listed}\n{}",
                logs(&out)
            );
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    let log = logs(&out);
    assert!(
        log.contains(&format!(
            "merged {TASKS} shard(s) into {}",
            merged.display()
        )),
        "the merge job did not merge every shard:\n{log}"
    );
    for k in 1..=TASKS {
        assert!(
            out.join(format!("shards/{k}.sqlite")).is_file(),
            "shard {k}\n{log}"
        );
    }
    assert_matches_local(&merged, &local, dir);
    eprintln!(
        "real Slurm: array {array} and merge {merge} done and checked in {:.1} s",
        started.elapsed().as_secs_f64()
    );
}

#[test]
fn scripts_run_by_hand_match_a_local_run() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let (spec, local) = setup(dir);
    let merged = dir.join("merged.sqlite");
    let out = dir.join("slurm");
    let tasks = TASKS.to_string();
    let printed = ok(
        &[
            "slurm",
            spec.to_str().unwrap(),
            "--tasks",
            &tasks,
            "--db",
            merged.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--cpus-per-task",
            "2",
            "--account",
            "phys",
            "--sbatch-arg=--constraint=avx2",
        ],
        dir,
    );
    assert!(printed.contains("12 jobs in 4 task(s)"), "{printed}");
    assert!(printed.contains("balanced by expected cost"), "{printed}");
    // The tasks run a copy of the binary in --out, with the options passed through.
    let copy = out.join("shatter");
    assert!(copy.is_file(), "{printed}");
    let array = std::fs::read_to_string(out.join("array.sbatch")).unwrap();
    assert!(
        array.contains(&format!("exec '{}' run", copy.display())),
        "{array}"
    );
    assert!(
        array.contains("#SBATCH --account=phys\n#SBATCH --constraint=avx2\n"),
        "{array}"
    );
    assert!(!merged.exists(), "nothing merged without the jobs");
    // As Slurm runs them, from another directory.
    let elsewhere = tempfile::tempdir().unwrap();
    for k in 1..=TASKS {
        let out = Command::new("bash")
            .arg(out.join("array.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .env_remove("RUST_LOG")
            .current_dir(elsewhere.path())
            .output()
            .unwrap();
        let text = check(out, &format!("array task {k}"));
        assert!(text.contains(&format!("(shard {k}/4: ")), "{text}");
    }
    let run_merge = || {
        let out = Command::new("bash")
            .arg(out.join("merge.sbatch"))
            .env_remove("RUST_LOG")
            .current_dir(elsewhere.path())
            .output()
            .unwrap();
        check(out, "merge.sbatch")
    };
    let first = run_merge();
    assert!(
        first.contains("merging 4 of 4 shard database(s)"),
        "{first}"
    );
    assert!(
        first.contains(": 12 done job(s) added, 0 already present"),
        "{first}"
    );
    assert_matches_local(&merged, &local, dir);

    // Merging again changes nothing.
    let before = digest(&merged);
    let again = run_merge();
    assert!(
        again.contains(": 0 done job(s) added, 12 already present"),
        "{again}"
    );
    assert_eq!(digest(&merged), before);

    // Without task ids the array script refuses to run.
    let out = Command::new("bash")
        .arg(out.join("array.sbatch"))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not run as a Slurm array task"));
}

#[test]
fn merge_refuses_another_schema_version_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let spec = dir.join("tiny.toml");
    std::fs::write(&spec, SPEC.replace("seeds = 2", "seeds = [1]")).unwrap();
    let shard = dir.join("1.sqlite");
    ok(
        &["run", "tiny.toml", "--shard", "1/4", "--db", "1.sqlite"],
        dir,
    );
    {
        let c = Connection::open(&shard).unwrap();
        let v: i64 = c
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .unwrap();
        c.pragma_update(None, "user_version", v + 1).unwrap();
    }
    let out = bin()
        .args(["merge", "1.sqlite", "--into", "all.sqlite"])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: 1.sqlite: schema version "), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    let out = bin()
        .args(["slurm", "tiny.toml", "--tasks", "2", "--submit"])
        .env("PATH", dir)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: sbatch not found on PATH"), "{err}");
    assert!(
        dir.join("slurm/slurm-tiny/array.sbatch").is_file(),
        "scripts written first"
    );
}
