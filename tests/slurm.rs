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

/// A coarse grid for `shatter refine`: 15 jobs at R = 6 cm (5 velocities, 3 seeds),
/// each well under a second. The model's parameters are model 3's, pinned, so that
/// where the critical points lie (hence what `refine` adds) does not follow the
/// defaults of the day.
const REFINE_SPEC: &str = "name = \"slurm-refine\"\n\
description = \"tests/slurm.rs, refined\"\n\
[model]\npolygon_size = 1.0\nyoung_modulus = 1e10\nfriction = 0.3\ndisorder = 0.8\n\
eps_th = 0.022\ntheta_th = 0.55\nweibull_k = 0.0\ninternal_damping = 0.0\n\
[sweep]\nradius = [6.0]\nv0 = [150.0, 300.0, 450.0, 600.0, 900.0]\ntheta = [90.0]\nseeds = 3\n\
[output]\nseries_every = 200\n";
const COARSE_JOBS: i64 = 15;
const REFINE_TASKS: u32 = 3;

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

/// The merged database holds every job of campaign `name` (`jobs` of them) exactly
/// once, done, with the same observables, fragments, series, breaks, campaign links
/// (round included) and refined velocities as the local run; `status` counts them
/// all done.
fn assert_matches_local(merged: &Path, local: &Path, dir: &Path, name: &str, jobs: i64) {
    let m = db(merged);
    assert_eq!(int(&m, "SELECT count(*) FROM jobs"), jobs);
    assert_eq!(int(&m, "SELECT count(DISTINCT key) FROM jobs"), jobs);
    assert_eq!(
        int(&m, "SELECT count(*) FROM jobs WHERE status = 'done'"),
        jobs
    );
    assert_eq!(
        int(
            &m,
            &format!("SELECT count(*) FROM campaign_jobs WHERE campaign = '{name}'")
        ),
        jobs
    );
    assert_eq!(int(&m, "SELECT count(*) FROM runs"), jobs);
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
    assert_eq!(want.len() as i64, jobs);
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
        "SELECT campaign, key, position, round FROM campaign_jobs ORDER BY campaign, key",
        "SELECT campaign, axis, radius, theta, model_point, velocity, round, criterion
         FROM refinements ORDER BY campaign, radius, theta, model_point, velocity",
    ] {
        assert_eq!(dump(&l, sql), dump(&m, sql), "{sql}");
    }
    let db = merged.to_str().unwrap();
    let status = ok(&["status", "--db", db, name], dir);
    let row: Vec<&str> = status
        .lines()
        .find(|l| l.starts_with(&format!("{name} ")))
        .unwrap_or_else(|| panic!("no campaign row in\n{status}"))
        .split_whitespace()
        .collect();
    let n = jobs.to_string();
    assert_eq!(
        row[1..6],
        [n.as_str(), "0", "0", n.as_str(), "0"],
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

/// Waits until Slurm has ended the array job `array` and the merge job `merge`
/// (submitted with `--out out`); after [`SLURM_WAIT`] from `started` it cancels them
/// and fails with the jobs' logs.
fn wait_for(array: &str, merge: &str, started: Instant, out: &Path) {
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
            return;
        }
        if started.elapsed() > SLURM_WAIT {
            let _ = Command::new("scancel").args([array, merge]).status();
            panic!(
                "Slurm jobs still queued after {SLURM_WAIT:?}:\n{listed}\n{}",
                logs(out)
            );
        }
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// Submits campaign `spec` as a real Slurm array of `tasks` tasks (10 minutes each)
/// with its merge into `db`, scripts in `out`; returns what `shatter slurm` printed and
/// the ids of the array job and the merge job.
fn submit(spec: &Path, tasks: u32, db: &Path, out: &Path, dir: &Path) -> (String, String, String) {
    let printed = ok(
        &[
            "slurm",
            spec.to_str().unwrap(),
            "--tasks",
            &tasks.to_string(),
            "--submit",
            "--db",
            db.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--time",
            "10",
        ],
        dir,
    );
    let array = id_after(&printed, "array job");
    let merge = id_after(&printed, "merge job");
    (printed, array, merge)
}

/// Skips the real Slurm test `test` (printing why) where no Slurm answers; under
/// `CI=true` fails instead. Returns whether the test is to run.
fn slurm_or_skip(test: &str) -> bool {
    let Some(why) = slurm_unavailable() else {
        return true;
    };
    // CI installs and starts a one-node Slurm (.ci/slurm-up.sh): there a missing
    // controller is a failure, not a reason to skip.
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "CI=true but the real Slurm test cannot run: {why}"
    );
    eprintln!("SKIPPED {test}: {why} (.ci/slurm-up.sh installs and starts a one-node Slurm)");
    false
}

#[test]
fn real_slurm_array_and_merge_match_a_local_run() {
    if !slurm_or_skip("real_slurm_array_and_merge_match_a_local_run") {
        return;
    }
    let started = Instant::now();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let spec = dir.join("tiny.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let merged = dir.join("merged.sqlite");
    let out = dir.join("slurm");
    let (_, array, merge) = submit(&spec, TASKS, &merged, &out, dir);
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

    wait_for(&array, &merge, started, &out);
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
    assert_matches_local(&merged, &local, dir, "slurm-tiny", JOBS);
    eprintln!(
        "real Slurm: array {array} and merge {merge} done and checked in {:.1} s",
        started.elapsed().as_secs_f64()
    );
}

/// The numbers of `  adds N velocities x S seed(s) = M job(s)` in `refine`'s output.
fn refine_adds(said: &str) -> (i64, i64) {
    let line = said
        .lines()
        .find(|l| l.trim_start().starts_with("adds "))
        .unwrap_or_else(|| panic!("refine added nothing:\n{said}"));
    let n = |w: &str| -> i64 {
        id_after(line, w)
            .parse()
            .unwrap_or_else(|e| panic!("{line}: {e}"))
    };
    (n("adds"), n("="))
}

/// The critical points of `DIR/fits.json`.
fn critical_points(dir: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("fits.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["critical_points"].as_array().unwrap().clone()
}

/// Refinement after a Slurm campaign: a coarse grid run as a real array and merged;
/// `shatter refine --no-run` on the merged database adds velocities, pending; a
/// second `shatter slurm` shards them (the same --out: each shard database keeps its
/// coarse runs, so the tasks run only the refined jobs) and merges them back. The
/// merged database then equals a local run of the same (coarse run, the same refine,
/// `shatter run`), and its report has the refined round.
#[test]
fn real_slurm_runs_the_refined_jobs_of_a_merged_database() {
    if !slurm_or_skip("real_slurm_runs_the_refined_jobs_of_a_merged_database") {
        return;
    }
    let started = Instant::now();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let spec = dir.join("refine.toml");
    std::fs::write(&spec, REFINE_SPEC).unwrap();
    let merged = dir.join("merged.sqlite");
    let m_db = merged.to_str().unwrap();
    let out = dir.join("slurm");
    let submit_here = || submit(&spec, REFINE_TASKS, &merged, &out, dir);
    let merge_line = |added: i64, present: i64| {
        format!(
            "merged {REFINE_TASKS} shard(s) into {}: {added} done job(s) added, {present} already present",
            merged.display()
        )
    };

    // 1. The coarse grid as an array, merged; meanwhile the same locally.
    let (printed, array, merge) = submit_here();
    assert!(
        printed.contains(&format!(
            "campaign slurm-refine: {COARSE_JOBS} jobs in {REFINE_TASKS} task(s)"
        )),
        "{printed}"
    );
    let local = dir.join("local.sqlite");
    let l_db = local.to_str().unwrap();
    ok(&["run", "refine.toml", "--db", l_db, "--jobs", "1"], dir);
    wait_for(&array, &merge, started, &out);
    let log = logs(&out);
    assert!(log.contains(&merge_line(COARSE_JOBS, 0)), "{log}");

    // 2. Refine the merged database without running.
    let refine = |db: &str| {
        ok(
            &[
                "refine",
                "slurm-refine",
                "--db",
                db,
                "--rounds",
                "1",
                "--points",
                "2",
                "--no-run",
            ],
            dir,
        )
    };
    let said = refine(m_db);
    let (velocities, refined) = refine_adds(&said);
    assert!(velocities > 0, "{said}");
    assert_eq!(refined, 3 * velocities, "every seed: {said}");
    let jobs = COARSE_JOBS + refined;
    {
        let c = db(&merged);
        assert_eq!(
            int(
                &c,
                "SELECT count(*) FROM refinements WHERE campaign = 'slurm-refine' AND round = 1"
            ),
            velocities
        );
        assert_eq!(int(&c, "SELECT count(*) FROM refinements"), velocities);
        // The pending jobs are exactly the refined velocities with every seed, linked
        // to the campaign as round 1.
        let pending = dump(
            &c,
            "SELECT v0, seed FROM jobs WHERE status = 'pending' ORDER BY v0, seed",
        );
        let want = dump(
            &c,
            "SELECT r.velocity, s.column1 FROM refinements r, (VALUES (1), (2), (3)) s
             ORDER BY 1, 2",
        );
        assert_eq!(pending, want);
        assert_eq!(
            dump(
                &c,
                "SELECT key FROM jobs WHERE status = 'pending' ORDER BY key"
            ),
            dump(
                &c,
                "SELECT key FROM campaign_jobs WHERE campaign = 'slurm-refine' AND round = 1
                 ORDER BY key"
            )
        );
        assert_eq!(
            int(&c, "SELECT count(*) FROM jobs WHERE status = 'done'"),
            COARSE_JOBS
        );
    }
    let plan = ok(&["plan", "refine.toml", "--db", m_db], dir);
    for want in [
        format!("refined ({velocities} velocities from `shatter refine`, {refined} jobs"),
        format!("{COARSE_JOBS} done, {refined} pending"),
    ] {
        assert!(plan.contains(&want), "{want:?} not in\n{plan}");
    }

    // The same refine locally (the same coarse runs: the same velocities), then run.
    let same = |text: &str| -> Vec<String> {
        // The hint names the spec as registered: absolute by the tasks, relative here.
        text.lines()
            .filter(|l| !l.contains("registered as pending"))
            .map(String::from)
            .collect()
    };
    assert_eq!(same(&refine(l_db)), same(&said));
    ok(&["run", "refine.toml", "--db", l_db, "--jobs", "1"], dir);

    // 3. The refined jobs as a second array, merged into the same database.
    let second = Instant::now();
    let (printed, array, merge) = submit_here();
    for want in [
        format!("{velocities} refined velocities (1 round(s) of `shatter refine` in {m_db})"),
        format!("campaign slurm-refine: {jobs} jobs in {REFINE_TASKS} task(s)"),
        format!("note: {REFINE_TASKS} shard database(s) from an earlier submission"),
    ] {
        assert!(printed.contains(&want), "{want:?} not in\n{printed}");
    }
    wait_for(&array, &merge, second, &out);
    let log = logs(&out);
    assert!(log.contains(&merge_line(refined, COARSE_JOBS)), "{log}");
    // Each job ran once over both arrays: the second array's tasks ran the refined
    // jobs only, their coarse jobs being done in their shard databases.
    let mut ran = 0;
    let mut runs = 0;
    for k in 1..=REFINE_TASKS {
        let task = std::fs::read_to_string(out.join(format!("logs/task-{array}_{k}.out")))
            .unwrap_or_else(|e| panic!("task {k} of array {array}: {e}\n{log}"));
        let line = task
            .lines()
            .find(|l| l.starts_with("campaign slurm-refine: "))
            .unwrap_or_else(|| panic!("task {k}:\n{task}"));
        ran += id_after(line, "done,").parse::<i64>().unwrap();
        let shard = out.join(format!("shards/{k}.sqlite"));
        runs += int(&db(&shard), "SELECT count(*) FROM runs");
    }
    assert_eq!(ran, refined, "{log}");
    assert_eq!(runs, jobs, "{log}");

    // 4. Nothing pending; the same as the local run, refined velocities included.
    assert_matches_local(&merged, &local, dir, "slurm-refine", jobs);
    assert_eq!(
        int(
            &db(&merged),
            "SELECT count(*) FROM campaign_jobs WHERE round = 1"
        ),
        refined
    );

    // The report has the refined round, with the same critical points as the local one.
    for (db, to) in [(m_db, "report-merged"), (l_db, "report-local")] {
        ok(&["report", "slurm-refine", "--db", db, "--out", to], dir);
    }
    let got = critical_points(&dir.join("report-merged"));
    assert_eq!(got.len(), 3, "{got:?}");
    for c in &got {
        assert_eq!(c["rounds"].as_i64(), Some(1), "{c}");
        assert!(c["bracket_v0"].is_array(), "{c}");
    }
    assert_eq!(got, critical_points(&dir.join("report-local")));
    let md = std::fs::read_to_string(dir.join("report-merged/report.md")).unwrap();
    assert!(
        md.contains("| bracket_lo (cm/s) | bracket_hi (cm/s) | rounds |"),
        "{md}"
    );
    // Its table: per criterion the bracket (columns 8 and 9) and the round (10).
    let table = md
        .split("### Critical points")
        .nth(1)
        .and_then(|t| t.split("CSV: `critical_points.csv`").next())
        .expect("the critical-points table");
    let rows: Vec<Vec<&str>> = table
        .lines()
        .filter(|l| l.starts_with("| 6 | 90 | "))
        .map(|l| l.split('|').map(str::trim).collect())
        .collect();
    assert_eq!(rows.len(), 3, "{md}");
    for (row, c) in rows.iter().zip(&got) {
        assert_eq!(row[3], c["method"].as_str().unwrap(), "{md}");
        let bracket = c["bracket_v0"].as_array().unwrap();
        for (cell, v) in row[8..10].iter().zip(bracket) {
            // Printed to 0.1 cm/s.
            let (cell, v) = (cell.parse::<f64>().unwrap(), v.as_f64().unwrap());
            assert!((cell - v).abs() <= 0.05 + 1e-9, "{cell} vs {v}: {md}");
        }
        assert_eq!(row[10], "1", "{md}");
    }
    // The figures mark the refined velocities.
    let svg = std::fs::read_to_string(dir.join("report-merged/masses_vs_vn_R6.svg")).unwrap();
    assert!(
        svg.contains("refined v0"),
        "no refined series in the figure"
    );
    eprintln!(
        "real Slurm: a coarse array, refine ({velocities} velocities, {refined} jobs) and a second array done and checked in {:.1} s",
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
    assert_matches_local(&merged, &local, dir, "slurm-tiny", JOBS);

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
