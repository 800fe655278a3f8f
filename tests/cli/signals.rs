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
        std::thread::sleep(Duration::from_millis(50));
        waited += 50;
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
    // dt far above the stability bound (forced): these runs diverge.
    let spec = "name = \"div\"\n[model]\ndt = 1e-5\nforce = true\n[sweep]\nradius = [3.0]\nv0 = [300.0]\ntheta = [90.0]\nseeds = 2\n";
    d.write("f.toml", spec);
    d.write(
        "ok.toml",
        &spec
            .replace("name = \"div\"", "name = \"fine\"")
            .replace("dt = 1e-5\nforce = true\n", ""),
    );
    let out = d.run(&["run", "f.toml", "--db", "f.sqlite"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("FAILED") && stderr.contains("diverged at step"),
        "{stderr}"
    );
    assert!(stderr.contains("error: 2 job(s) failed"), "{stderr}");
    let c = db(&d.path("f.sqlite"));
    assert_eq!(
        int(
            &c,
            "SELECT count(*) FROM jobs WHERE status = 'failed' AND error LIKE 'diverged at step%'"
        ),
        2
    );
    assert_eq!(int(&c, "SELECT count(*) FROM runs"), 0);
    drop(c);
    d.ok(&["run", "ok.toml", "--db", "f.sqlite"]);
    // Without --retry-failed the failed jobs stay failed; with it they run again.
    let out = d.ok(&["run", "f.toml", "--db", "f.sqlite"]);
    assert!(
        out.contains("0 to run, 2 failed (use --retry-failed"),
        "{out}"
    );
    let out = d.run(&["run", "f.toml", "--db", "f.sqlite", "--retry-failed"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("re-queued 2 failed job(s)"));
    let c = db(&d.path("f.sqlite"));
    assert_eq!(
        int(
            &c,
            "SELECT count(*) FROM jobs WHERE status = 'failed' AND attempts = 2"
        ),
        2
    );
    assert_eq!(
        int(&c, "SELECT count(*) FROM jobs WHERE status = 'done'"),
        2
    );
}
