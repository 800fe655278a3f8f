//! Must show 3: two `shatter run` processes on one database at once: no job runs
//! twice, both exit 0, every job is done.

use std::process::Stdio;

use crate::util::{bin, check_consistent, db, int, tiny_spec, Dir};

#[test]
fn two_processes_share_the_work() {
    let d = Dir::new();
    let v0: Vec<f64> = (1..=8).map(|i| 150.0 * f64::from(i)).collect();
    d.write("c.toml", &tiny_spec("concurrent", &v0, 4));
    let spawn = || {
        bin()
            .args(["run", "c.toml", "--db", "c.sqlite", "--jobs", "1"])
            .current_dir(d.tmp.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    for child in [a, b] {
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let path = d.path("c.sqlite");
    check_consistent(&path);
    let c = db(&path);
    assert_eq!(
        int(&c, "SELECT count(*) FROM jobs WHERE status = 'done'"),
        32
    );
    assert_eq!(
        int(&c, "SELECT max(attempts) FROM jobs"),
        1,
        "a job ran twice"
    );
    assert_eq!(
        int(&c, "SELECT count(DISTINCT pid) FROM jobs"),
        2,
        "both processes ran jobs"
    );
}
