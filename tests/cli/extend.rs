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
