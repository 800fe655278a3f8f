//! SIGINT stops a run cleanly: exit code 130, no job left running, in-flight jobs back
//! to pending, and the next run finishes the rest. A diverging job becomes `failed`
//! with its message, the sweep goes on, and `--retry-failed` re-runs it.

use std::process::Stdio;
use std::time::Duration;

use crate::util::{bin, check_consistent, db, int, Dir};

#[test]
fn sigint_exits_130_and_releases_jobs() {
    let d = Dir::new();
    d.write(
        "i.toml",
        "name = \"int\"\n[sweep]\nradius = [4.0]\nv0 = [200.0, 400.0, 600.0, 800.0]\ntheta = [90.0]\nseeds = 4\n",
    );
    let child = bin()
        .args(["run", "i.toml", "--db", "i.sqlite", "--jobs", "2"])
        .current_dir(d.tmp.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until some job is done and others are in flight.
    let path = d.path("i.sqlite");
    let mut waited = 0;
    loop {
        std::thread::sleep(Duration::from_millis(5));
        waited += 5;
        assert!(waited < 60_000, "no job finished");
        if path.exists() {
            let c = db(&path);
            let done = c.query_row("SELECT count(*) FROM jobs WHERE status = 'done'", [], |r| {
                r.get::<_, i64>(0)
            });
            if done.unwrap_or(0) >= 1 {
                break;
            }
        }
    }
    // SAFETY: sending a signal to our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    check_consistent(&path);
    let c = db(&path);
    let done = int(&c, "SELECT count(*) FROM jobs WHERE status = 'done'");
    assert!(done < 16, "interrupted before the end");
    assert_eq!(
        int(&c, "SELECT count(*) FROM jobs WHERE status = 'pending'"),
        16 - done
    );
    drop(c);
    d.ok(&["run", "i.toml", "--db", "i.sqlite", "--jobs", "2"]);
    check_consistent(&path);
    assert_eq!(int(&db(&path), "SELECT count(*) FROM runs"), 16);
}

#[test]
fn diverging_job_fails_and_the_sweep_goes_on() {
    let d = Dir::new();
    // dt far above the stability bound (forced): some of these runs diverge (seeds 2
    // and 4 with the simulator of 2026-12), the others end, exploded.
    let spec = "name = \"div\"\n[model]\ndt = 1e-5\nforce = true\n[sweep]\nradius = [3.0]\nv0 = [300.0]\ntheta = [90.0]\nseeds = 4\n";
    d.write("f.toml", spec);
    let out = d.run(&["run", "f.toml", "--db", "f.sqlite", "--jobs", "1"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let c = db(&d.path("f.sqlite"));
    let failed = int(&c, "SELECT count(*) FROM jobs WHERE status = 'failed'");
    assert!(
        failed >= 1,
        "no run diverged: pick a larger dt for this test\n{stderr}"
    );
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("FAILED") && stderr.contains("diverged at step"),
        "{stderr}"
    );
    assert!(
        stderr.contains(&format!("error: {failed} job(s) failed")),
        "{stderr}"
    );
    assert_eq!(
        int(
            &c,
            "SELECT count(*) FROM jobs WHERE status = 'failed' AND error LIKE 'diverged at step%'"
        ),
        failed
    );
    // The sweep went on: every other job is done, with its results.
    assert_eq!(
        int(&c, "SELECT count(*) FROM jobs WHERE status = 'done'"),
        4 - failed
    );
    assert_eq!(int(&c, "SELECT count(*) FROM runs"), 4 - failed);
    check_consistent(&d.path("f.sqlite"));
    drop(c);
    // Without --retry-failed the failed jobs stay failed; with it they run again.
    let out = d.ok(&["run", "f.toml", "--db", "f.sqlite"]);
    assert!(
        out.contains(&format!("0 to run, {failed} failed (use --retry-failed")),
        "{out}"
    );
    let out = d.run(&["run", "f.toml", "--db", "f.sqlite", "--retry-failed"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(&format!("re-queued {failed} failed job(s)")),
        "{stdout}"
    );
    let c = db(&d.path("f.sqlite"));
    assert_eq!(
        int(&c, "SELECT count(*) FROM jobs WHERE attempts = 2"),
        failed
    );
    assert_eq!(
        int(&c, "SELECT count(*) FROM jobs WHERE status = 'failed'"),
        failed,
        "deterministic"
    );
}
