//! Must show 2: adding seeds to a spec runs only the new jobs.

use crate::util::{check_consistent, db, dump, int, tiny_spec, Dir};

#[test]
fn more_seeds_run_only_the_new_jobs() {
    let d = Dir::new();
    d.write("e.toml", &tiny_spec("extend", &[200.0, 400.0], 2));
    let out = d.ok(&["run", "e.toml", "--db", "e.sqlite", "--jobs", "2"]);
    assert!(out.contains("4 jobs, 4 new"), "{out}");
    assert!(out.contains("4 done, 0 failed"), "{out}");
    let before = dump(
        &db(&d.path("e.sqlite")),
        "SELECT key, started_at, finished_at, attempts FROM jobs ORDER BY key",
    );

    d.write("e.toml", &tiny_spec("extend", &[200.0, 400.0], 3));
    let plan = d.ok(&["plan", "e.toml", "--db", "e.sqlite"]);
    assert!(plan.contains("6 jobs"), "{plan}");
    assert!(
        plan.contains("4 done, 0 pending, 0 running, 0 failed; 2 new"),
        "{plan}"
    );
    let out = d.ok(&["run", "e.toml", "--db", "e.sqlite", "--jobs", "2"]);
    assert!(out.contains("6 jobs, 2 new; 4 done, 2 to run"), "{out}");
    assert!(out.contains("2 done, 0 failed"), "{out}");

    let c = db(&d.path("e.sqlite"));
    assert_eq!(int(&c, "SELECT count(*) FROM runs"), 6);
    assert_eq!(
        int(
            &c,
            "SELECT count(*) FROM jobs WHERE seed = 3 AND status = 'done'"
        ),
        2
    );
    assert_eq!(int(&c, "SELECT max(attempts) FROM jobs"), 1);
    let after = dump(
        &c,
        "SELECT key, started_at, finished_at, attempts FROM jobs WHERE seed < 3 ORDER BY key",
    );
    assert_eq!(before, after, "old jobs untouched");
    assert_eq!(
        int(
            &c,
            "SELECT count(*) FROM campaign_jobs WHERE campaign = 'extend'"
        ),
        6
    );
    check_consistent(&d.path("e.sqlite"));

    // The same jobs asked for by another campaign do not run again.
    d.write("other.toml", &tiny_spec("other", &[400.0], 3));
    let out = d.ok(&["run", "other.toml", "--db", "e.sqlite"]);
    assert!(out.contains("3 jobs, 0 new; 3 done, 0 to run"), "{out}");
}

#[test]
fn seeds_option_runs_the_first_seeds_and_leaves_the_rest_pending() {
    let d = Dir::new();
    d.write("s.toml", &tiny_spec("subset", &[200.0, 400.0], 3));
    let out = d.ok(&["run", "s.toml", "--db", "s.sqlite", "--seeds", "1"]);
    assert!(
        out.contains("2 jobs (first 1 of 3 seeds: 2 of 6), 6 new; 0 done, 2 to run"),
        "{out}"
    );
    assert!(out.contains("2 done, 0 failed"), "{out}");
    let c = db(&d.path("s.sqlite"));
    assert_eq!(
        int(
            &c,
            "SELECT count(*) FROM jobs WHERE status = 'done' AND seed = 1"
        ),
        2
    );
    assert_eq!(
        int(&c, "SELECT count(*) FROM jobs WHERE status = 'pending'"),
        4
    );
    let out = d.ok(&["run", "s.toml", "--db", "s.sqlite", "--seeds", "9"]);
    assert!(out.contains("6 jobs, 0 new; 2 done, 4 to run"), "{out}");
    assert_eq!(int(&c, "SELECT count(*) FROM runs"), 6);
    check_consistent(&d.path("s.sqlite"));
    let bad = d.run(&["run", "s.toml", "--db", "s.sqlite", "--seeds", "0"]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("--seeds"), "{err}");
}

/// A campaign too large to register before the first job (issue 19, item 2): `run`
/// starts after the first chunk and links the rest while the workers run, so jobs
/// start before the last job is registered; at the end every job is linked, at its
/// sweep position, and the jobs not run are pending.
#[test]
fn a_large_campaign_starts_before_it_is_fully_registered() {
    let d = Dir::new();
    let v0: Vec<f64> = (0..25).map(|i| 300.0 + 10.0 * f64::from(i)).collect();
    d.write("big.toml", &tiny_spec("big", &v0, 1000));
    let out = d.ok(&["run", "big.toml", "--seeds", "1", "--jobs", "1"]);
    let first = out.lines().next().unwrap_or_default();
    assert!(
        first.starts_with("campaign big: 25 jobs (first 1 of 1000 seeds: 25 of 25000), 2000 new (registering 23000 more while running)"),
        "{first}"
    );
    let conn = db(&d.path("shatter.sqlite"));
    assert_eq!(int(&conn, "SELECT count(*) FROM campaign_jobs"), 25_000);
    assert_eq!(
        int(
            &conn,
            "SELECT count(DISTINCT position) FROM campaign_jobs WHERE position BETWEEN 0 AND 24999"
        ),
        25_000
    );
    assert_eq!(
        int(&conn, "SELECT count(*) FROM jobs WHERE status = 'done'"),
        25
    );
    assert_eq!(
        int(&conn, "SELECT count(*) FROM jobs WHERE status = 'pending'"),
        24_975
    );
    // The first job started before the last job was registered.
    assert_eq!(
        int(
            &conn,
            "SELECT (SELECT min(started_at) FROM jobs WHERE status = 'done')
                  < (SELECT max(created_at) FROM jobs)"
        ),
        1
    );
    // Every linked job is the one the spec puts at that position: the same links as
    // `plan` expects (nothing new), and a second run finds nothing to register.
    let plan = d.ok(&["plan", "big.toml"]);
    assert!(
        plan.contains("25 done, 24975 pending, 0 running, 0 failed; 0 new"),
        "{plan}"
    );
    let again = d.ok(&["run", "big.toml", "--seeds", "1"]);
    assert!(
        again.starts_with(
            "campaign big: 25 jobs (first 1 of 1000 seeds: 25 of 25000), 0 new; 25 done, 0 to run"
        ),
        "{again}"
    );
    check_consistent(&d.path("shatter.sqlite"));
}

/// `plan` of an extended sweep lists the new jobs first and estimates their time from
/// the stored wall times of the done ones (issue 15, item 12).
#[test]
fn plan_shows_new_jobs_first_with_an_estimate() {
    let d = Dir::new();
    let v0 = [300.0, 600.0, 900.0];
    d.write("e.toml", &tiny_spec("e", &v0, 1));
    let before = d.ok(&["plan", "e.toml"]);
    assert!(
        before.contains("estimate: 3 job(s) to run; no done job of the same polygon size"),
        "{before}"
    );
    d.ok(&["run", "e.toml"]);
    d.write("e.toml", &tiny_spec("e", &v0, 2));
    let plan = d.ok(&["plan", "e.toml", "--show", "4"]);
    assert!(
        plan.contains("3 done, 0 pending, 0 running, 0 failed; 3 new"),
        "{plan}"
    );
    assert!(plan.contains("estimate: 3 job(s) to run, about "), "{plan}");
    assert!(
        plan.contains("(from the mean wall times of done jobs of the same size)"),
        "{plan}"
    );
    let status: Vec<&str> = plan
        .lines()
        .skip_while(|l| !l.starts_with("key "))
        .skip(2)
        .take(4)
        .map(|l| l.split_whitespace().last().unwrap())
        .collect();
    assert_eq!(status, ["new", "new", "new", "done"], "{plan}");
}
