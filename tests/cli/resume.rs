//! Must show 1: a campaign of 40 small jobs, killed with SIGKILL at several random
//! moments and restarted until done: every job done exactly once, one `runs` row per
//! job, no duplicate fragments, series or breaks, fragments exactly with a runs row.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::util::{bin, check_consistent, db, int, tiny_spec, Dir};

/// A small xorshift generator: random kill moments without a dependency. The seed is
/// printed so that a failure can be replayed.
struct Rng(u64);
impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0 % n
    }
}

#[test]
fn sigkill_at_random_moments_loses_and_duplicates_nothing() {
    let d = Dir::new();
    let v0: Vec<f64> = (1..=10).map(|i| 100.0 * f64::from(i)).collect();
    let spec = d.write("resume.toml", &tiny_spec("resume", &v0, 4));
    let spec = spec.to_str().unwrap();
    let seed = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
        | 1;
    eprintln!("kill-moment seed: {seed}");
    let mut rng = Rng(seed);
    // KILLS rounds: start a run and SIGKILL it a random moment after it has finished
    // 1 to 4 more jobs (so the kills land however fast the machine is: a wall-clock
    // deadline let CI finish 40 jobs within two rounds); then one run to the end.
    const KILLS: usize = 6;
    let path = d.path("r.sqlite");
    let mut kills = 0;
    let mut finished = false;
    while kills < KILLS && !finished {
        let target = done_so_far(&path) + 1 + rng.below(4) as i64;
        let extra = Duration::from_millis(rng.below(40));
        // Reaped either by `try_wait` (it finished) or by `wait` after the kill.
        #[allow(clippy::zombie_processes)]
        let mut child = bin()
            .args(["run", spec, "--db", "r.sqlite", "--jobs", "2"])
            .current_dir(d.tmp.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // A stuck run is killed anyway after this long (and the test goes on).
        let give_up = Instant::now() + Duration::from_secs(120);
        let mut kill_at: Option<Instant> = None;
        while !finished {
            if let Some(status) = child.try_wait().unwrap() {
                assert!(status.success(), "run failed: {status}");
                finished = true;
                break;
            }
            let now = Instant::now();
            if kill_at.is_none() && (done_so_far(&path) >= target || now > give_up) {
                kill_at = Some(now + extra);
            }
            if kill_at.is_some_and(|t| now >= t) {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        if !finished {
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();
            kills += 1;
            if path.exists() {
                // Between kills the store is always consistent, bar jobs left running.
                let c = db(&path);
                let done = int(&c, "SELECT count(*) FROM jobs WHERE status = 'done'");
                assert_eq!(done, int(&c, "SELECT count(*) FROM runs"));
            }
        }
    }
    assert!(
        kills >= 3,
        "only {kills} kills before the campaign finished"
    );
    if !finished {
        d.ok(&["run", spec, "--db", "r.sqlite", "--jobs", "2"]);
    }
    check_consistent(&path);
    let c = db(&path);
    assert_eq!(
        int(&c, "SELECT count(*) FROM jobs WHERE status = 'done'"),
        40
    );
    assert_eq!(int(&c, "SELECT count(*) FROM runs"), 40);
    assert_eq!(int(&c, "SELECT count(DISTINCT key) FROM runs"), 40);
    // How many claims the kills cost (jobs killed in flight ran again).
    eprintln!(
        "{kills} kills; attempts: {}",
        int(&c, "SELECT sum(attempts) FROM jobs")
    );
    // A finished campaign runs nothing more.
    let out = d.ok(&["run", spec, "--db", "r.sqlite"]);
    assert!(out.contains("0 done, 0 failed"), "{out}");
}

/// Jobs done so far in the store at `path` (0 while it is not yet there or not yet
/// set up by the run).
fn done_so_far(path: &std::path::Path) -> i64 {
    if !path.exists() {
        return 0;
    }
    let Ok(c) =
        rusqlite::Connection::open_with_flags(path, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
    else {
        return 0;
    };
    c.query_row("SELECT count(*) FROM jobs WHERE status = 'done'", [], |r| {
        r.get(0)
    })
    .unwrap_or(0)
}

/// Jobs left `running` by a killed process show as stale in `status` (issue 15,
/// item 13), and the next `run` returns them to pending.
#[test]
fn status_marks_the_jobs_of_a_dead_process_stale() {
    let d = Dir::new();
    let spec = "name = \"slow\"\n[model]\npolygon_size = 1.0\n[sweep]\nradius = [12.0]\nv0 = [400.0, 500.0]\ntheta = [90.0]\nseeds = 1\n";
    d.write("slow.toml", spec);
    let path = d.path("shatter.sqlite");
    let mut child = bin()
        .args(["run", "slow.toml", "--jobs", "2"])
        .current_dir(d.path("."))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let give_up = Instant::now() + Duration::from_secs(60);
    while Instant::now() < give_up
        && !(path.exists()
            && rusqlite::Connection::open(&path)
                .and_then(|c| {
                    c.query_row(
                        "SELECT count(*) FROM jobs WHERE status = 'running'",
                        [],
                        |r| r.get::<_, i64>(0),
                    )
                })
                .is_ok_and(|n| n == 2))
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL: the claims stay behind
    child.wait().unwrap();
    let c = db(&path);
    let running = int(&c, "SELECT count(*) FROM jobs WHERE status = 'running'");
    assert_eq!(running, 2, "the run finished before it was killed");
    let status = d.ok(&["status", "slow"]);
    assert_eq!(status.matches("stale: process gone").count(), 2, "{status}");
    assert!(status.contains("2 stale job(s)"), "{status}");
    let line = status.lines().find(|l| l.starts_with("slow ")).unwrap();
    let cells: Vec<&str> = line.split_whitespace().collect();
    // jobs, pending, running, done, failed, stale
    assert_eq!(&cells[1..7], ["2", "0", "0", "0", "0", "2"], "{status}");
}
