//! Serving while `shatter run` writes the same database (WAL): every request is
//! answered, the done count never goes back, and the server's connections see every
//! job the run commits.

use std::process::Stdio;

use super::util::{bin, ok, spec, Serve};

#[test]
fn serves_while_a_run_writes() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("live.toml"),
        spec("live", 3.0, &[200.0, 300.0, 400.0, 550.0, 750.0, 1000.0], 3),
    )
    .unwrap();
    ok(
        dir.path(),
        &["run", "live.toml", "--db", "l.sqlite", "--seeds", "1"],
    );
    let server = Serve::start(dir.path(), "l.sqlite");
    let done = |path: &str| -> i64 {
        let r = server.get(path);
        assert_eq!(r.status, 200, "{path} while the run writes: {}", r.text());
        let j = r.json();
        let c = if path == "/api/overview" {
            &j["campaigns"][0]
        } else {
            &j
        };
        c["done"].as_i64().unwrap()
    };
    assert_eq!(done("/api/overview"), 12);
    let mut run = bin()
        .args(["run", "live.toml", "--db", "l.sqlite"])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut last = 12;
    let mut polls = 0;
    loop {
        let finished = run.try_wait().unwrap().is_some();
        let now = done(if polls % 2 == 0 {
            "/api/overview"
        } else {
            "/api/campaign/live"
        });
        assert!(now >= last, "done went back from {last} to {now}");
        last = now;
        let data = server.get("/api/campaign/live/data");
        assert_eq!(data.status, 200, "{}", data.text());
        polls += 1;
        if finished {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let out = run.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(done("/api/overview"), 36, "after {polls} polls");
    let d = server.get("/api/campaign/live/data").json();
    assert_eq!(d["runs"], 36);
    assert_eq!(d["groups"][0]["points"][0]["runs"], 3);
}

/// `--db DIR`: the shard databases of an array, one of them written after the server
/// started, read as one campaign.
#[test]
fn follows_the_shards_of_an_array() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("arr.toml"),
        spec("arr", 3.0, &[200.0, 400.0, 700.0], 2),
    )
    .unwrap();
    std::fs::create_dir(dir.path().join("shards")).unwrap();
    ok(
        dir.path(),
        &[
            "run",
            "arr.toml",
            "--shard",
            "1/2",
            "--db",
            "shards/1.sqlite",
        ],
    );
    let first: i64 = rusqlite::Connection::open(dir.path().join("shards/1.sqlite"))
        .unwrap()
        .query_row("SELECT count(*) FROM jobs WHERE status = 'done'", [], |r| {
            r.get(0)
        })
        .unwrap();
    assert!((1..12).contains(&first), "{first}");
    let server = Serve::start(dir.path(), "shards");
    let o = server.get("/api/overview").json();
    assert_eq!(o["db"], "shards (1 database)");
    assert_eq!(o["campaigns"][0]["total"], 12);
    assert_eq!(o["campaigns"][0]["done"], first);
    assert_eq!(o["campaigns"][0]["pending"], 12 - first);
    ok(
        dir.path(),
        &[
            "run",
            "arr.toml",
            "--shard",
            "2/2",
            "--db",
            "shards/2.sqlite",
        ],
    );
    let o = server.get("/api/overview").json();
    assert_eq!(o["db"], "shards (2 databases)");
    assert_eq!(o["campaigns"][0]["done"], 12, "{o}");
    assert_eq!(o["campaigns"][0]["throughput"]["recent_done"], 12);
    let d = server.get("/api/campaign/arr/data").json();
    assert_eq!(d["runs"], 12);
    let key: String = rusqlite::Connection::open(dir.path().join("shards/2.sqlite"))
        .unwrap()
        .query_row(
            "SELECT key FROM jobs WHERE status = 'done' LIMIT 1",
            [],
            |r| r.get(0),
        )
        .unwrap();
    let j = server.get(&format!("/api/run/{}", &key[..12])).json();
    assert_eq!(j["status"], "done");
    assert_eq!(j["database"], "shards/2.sqlite");
    assert_eq!(server.get(&format!("/run/{key}")).status, 200);
    assert_eq!(server.get(&format!("/run/{key}/crack.svg")).status, 200);
}
