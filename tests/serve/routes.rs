//! The routes over HTTP: status codes and content types of every page and JSON route,
//! the overview's JSON against the database, 404 and 400 and 405 cases, a run page
//! for a key; that no request of any method changes the database file; and the
//! errors at start (no database, a bad address, a taken port).

use std::path::Path;

use rusqlite::Connection;

use super::util::{db_bytes, ok, request, run, spec, Serve};

/// A campaign of 16 jobs (R = 3 cm) with 8 done, 1 marked running (host `testhost`,
/// pid 4242), 1 failed (`boom`) and 6 pending. Returns the temp dir.
fn campaign() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("srv.toml"),
        spec("srv", 3.0, &[200.0, 400.0, 700.0, 1000.0], 2),
    )
    .unwrap();
    ok(
        dir.path(),
        &["run", "srv.toml", "--db", "s.sqlite", "--seeds", "1"],
    );
    let c = Connection::open(dir.path().join("s.sqlite")).unwrap();
    let pending: Vec<String> = {
        let mut st = c
            .prepare("SELECT key FROM jobs WHERE status = 'pending' ORDER BY key LIMIT 2")
            .unwrap();
        st.query_map([], |r| r.get(0))
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap()
    };
    c.execute(
        "UPDATE jobs SET status = 'running', host = 'testhost', pid = 4242, attempts = 1,
             started_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-90 seconds')
         WHERE key = ?1",
        [&pending[0]],
    )
    .unwrap();
    c.execute(
        "UPDATE jobs SET status = 'failed', error = 'boom', attempts = 1,
             finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE key = ?1",
        [&pending[1]],
    )
    .unwrap();
    c.execute_batch("PRAGMA wal_checkpoint(TRUNCATE)").unwrap();
    drop(c);
    dir
}

fn keys(db: &Path, sql: &str) -> Vec<String> {
    let c = Connection::open_with_flags(db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY).unwrap();
    let mut st = c.prepare(sql).unwrap();
    st.query_map([], |r| r.get(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap()
}

/// (method, path, status, content type) of every route and of its error cases.
fn cases(db: &Path) -> Vec<(&'static str, String, u16, &'static str)> {
    let done = keys(
        db,
        "SELECT key FROM jobs WHERE status = 'done' ORDER BY key",
    );
    let pending = keys(
        db,
        "SELECT key FROM jobs WHERE status = 'pending' ORDER BY key",
    );
    let all = keys(db, "SELECT key FROM jobs ORDER BY key");
    let ambiguous = all
        .windows(2)
        .find(|w| w[0][..1] == w[1][..1])
        .map(|w| w[0][..1].to_string())
        .expect("two of 16 keys share a first digit");
    let (d, p) = (&done[0], &pending[0]);
    let html = "text/html";
    let json = "application/json";
    let mut c = vec![
        ("GET", "/".to_string(), 200, html),
        ("HEAD", "/".to_string(), 200, html),
        ("GET", "/?refresh=1".to_string(), 200, html),
        ("GET", "/api/overview".to_string(), 200, json),
        ("GET", "/campaign/srv".to_string(), 200, html),
        ("GET", "/api/campaign/srv".to_string(), 200, json),
        ("GET", "/api/campaign/srv/data".to_string(), 200, json),
        ("GET", format!("/run/{}", &d[..12]), 200, html),
        ("GET", format!("/run/{d}"), 200, html),
        ("GET", format!("/run/{d}/crack.svg"), 200, "image/svg+xml"),
        ("GET", format!("/api/run/{d}"), 200, json),
        ("GET", format!("/run/{p}"), 200, html),
        ("GET", format!("/api/run/{p}"), 200, json),
        ("GET", "/static/app.js".to_string(), 200, "text/javascript"),
        ("GET", "/static/style.css".to_string(), 200, "text/css"),
        // Unknown campaign, run or page: 404.
        ("GET", "/campaign/nope".to_string(), 404, html),
        ("GET", "/api/campaign/nope".to_string(), 404, json),
        ("GET", "/api/campaign/nope/data".to_string(), 404, json),
        ("GET", format!("/run/{}", "f".repeat(64)), 404, html),
        ("GET", format!("/api/run/{}", "0".repeat(64)), 404, json),
        ("GET", format!("/run/{p}/crack.svg"), 404, html),
        ("GET", "/nothing/here".to_string(), 404, html),
        ("GET", "/favicon.ico".to_string(), 404, html),
        // Malformed: 400.
        ("GET", "/campaign/bad%20name".to_string(), 400, html),
        ("GET", "/campaign/bad%zzname".to_string(), 400, html),
        ("GET", "/campaign/".to_string(), 400, html),
        ("GET", "/run/not-hex".to_string(), 400, html),
        ("GET", "/api/run/xyz".to_string(), 400, json),
        ("GET", format!("/run/{ambiguous}"), 400, html),
        ("GET", format!("/run/{}", "a".repeat(65)), 400, html),
        // Anything but GET and HEAD: 405.
        ("POST", "/".to_string(), 405, html),
        ("PUT", "/api/overview".to_string(), 405, json),
        ("DELETE", format!("/run/{d}"), 405, html),
        ("PATCH", "/campaign/srv".to_string(), 405, html),
        ("POST", "/api/campaign/srv/data".to_string(), 405, json),
    ];
    for k in &done[1..] {
        c.push(("GET", format!("/run/{k}"), 200, html));
    }
    c
}

#[test]
fn every_route_answers_with_its_status_and_nothing_writes() {
    let dir = campaign();
    let db = dir.path().join("s.sqlite");
    let before = db_bytes(&db);
    assert!(before.0.starts_with(b"SQLite format 3\0"));
    let server = Serve::start(dir.path(), "s.sqlite");
    for (method, path, status, kind) in cases(&db) {
        let r = request(server.port, method, &path, "127.0.0.1");
        assert_eq!(r.status, status, "{method} {path}: {}", r.text());
        let ct = r.header("content-type").unwrap_or("");
        assert!(ct.starts_with(kind), "{method} {path}: {ct}");
        assert_eq!(
            r.header("cache-control"),
            Some("no-store"),
            "{method} {path}"
        );
        if method == "HEAD" {
            assert!(r.body.is_empty(), "HEAD {path}");
        } else {
            assert!(!r.body.is_empty(), "{method} {path}");
        }
        if status == 405 {
            assert_eq!(r.header("allow"), Some("GET, HEAD"));
        }
        if status >= 400 && kind == "application/json" {
            assert!(r.json()["error"].is_string(), "{path}: {}", r.text());
        }
        assert_eq!(
            db_bytes(&db),
            before,
            "{method} {path} changed the database files"
        );
    }
    // A page elsewhere cannot read the store through a name pointed at loopback.
    let r = request(server.port, "GET", "/api/overview", "evil.example:8000");
    assert_eq!(r.status, 403, "{}", r.text());
    let r = request(server.port, "GET", "/", "localhost:1");
    assert_eq!(r.status, 200);
    drop(server);
    assert_eq!(
        db_bytes(&db),
        before,
        "the server changed the database files"
    );
}

#[test]
fn overview_json_counts_as_the_database() {
    let dir = campaign();
    let server = Serve::start(dir.path(), "s.sqlite");
    let o = server.get("/api/overview").json();
    assert_eq!(o["db"], "s.sqlite");
    assert!(o["now"].as_str().unwrap().ends_with('Z'));
    let list = o["campaigns"].as_array().unwrap();
    assert_eq!(list.len(), 1);
    let c = &list[0];
    assert_eq!(c["name"], "srv");
    assert_eq!(c["description"], "serve test");
    for (k, n) in [
        ("total", 16),
        ("done", 8),
        ("pending", 6),
        ("running", 1),
        ("failed", 1),
    ] {
        assert_eq!(c[k], n, "{k}: {c}");
    }
    let t = &c["throughput"];
    assert_eq!(t["recent_done"], 8, "{t}");
    assert!(t["jobs_per_hour"].as_f64().unwrap() > 0.0, "{t}");
    assert!(t["mean_wall_s"].as_f64().unwrap() > 0.0, "{t}");
    // 7 jobs left at a positive rate.
    assert!(c["eta_s"].as_f64().unwrap() > 0.0, "{c}");
    let running = c["running_jobs"].as_array().unwrap();
    assert_eq!(running.len(), 1);
    assert_eq!(running[0]["host"], "testhost");
    assert_eq!(running[0]["pid"], 4242);
    let elapsed = running[0]["elapsed_s"].as_f64().unwrap();
    assert!((80.0..3600.0).contains(&elapsed), "{elapsed}");
    let failed = c["failed_jobs"].as_array().unwrap();
    assert_eq!(failed.len(), 1);
    assert_eq!(failed[0]["error"], "boom");
    assert_eq!(failed[0]["attempts"], 1);
    // The campaign's own route says the same.
    let one = server.get("/api/campaign/srv").json();
    assert_eq!(one["done"], 8);
    assert_eq!(one["running_jobs"][0]["key"], c["running_jobs"][0]["key"]);
    assert_eq!(one["failed_jobs"], c["failed_jobs"]);

    // The campaign data: two angles, four velocities with one seed each, the grid
    // with every job and its status.
    let d = server.get("/api/campaign/srv/data").json();
    assert_eq!(d["runs"], 8);
    let groups = d["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 2);
    assert_eq!(
        (groups[0]["theta"].as_f64(), groups[1]["theta"].as_f64()),
        (Some(90.0), Some(60.0))
    );
    for g in groups {
        assert_eq!(g["points"].as_array().unwrap().len(), 4, "{g}");
        assert_eq!(g["critical"].as_array().unwrap().len(), 3);
        let p = &g["points"][0];
        assert!(p["m_max"][0].as_f64().unwrap() > 0.0, "{p}");
        assert!(p["m_max"][1].is_null(), "one seed: no standard error: {p}");
        for c in g["critical"].as_array().unwrap() {
            assert!(c["v0_c"].is_number() || c["note"].is_string(), "{c}");
        }
    }
    let grid = d["grid"].as_array().unwrap();
    assert_eq!(grid.len(), 8);
    let statuses: Vec<&str> = grid
        .iter()
        .flat_map(|g| g["jobs"].as_array().unwrap())
        .map(|j| j["status"].as_str().unwrap())
        .collect();
    assert_eq!(statuses.len(), 16);
    assert_eq!(statuses.iter().filter(|s| **s == "done").count(), 8);
    assert_eq!(statuses.iter().filter(|s| **s == "failed").count(), 1);
}

#[test]
fn a_run_page_shows_the_stored_run() {
    let dir = campaign();
    let db = dir.path().join("s.sqlite");
    let c = Connection::open_with_flags(&db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY).unwrap();
    let (key, m_max, n_polygons, n_broken): (String, f64, i64, i64) = c
        .query_row(
            "SELECT key, m_max, n_polygons, n_broken FROM runs ORDER BY n_broken DESC LIMIT 1",
            [],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
        )
        .unwrap();
    let samples: i64 = c
        .query_row("SELECT count(*) FROM series WHERE key = ?1", [&key], |r| {
            r.get(0)
        })
        .unwrap();
    let server = Serve::start(dir.path(), "s.sqlite");
    let page = server.get(&format!("/run/{}", &key[..12]));
    assert_eq!(page.status, 200);
    let html = page.text();
    assert!(html.contains(&key), "the page names the full key");
    assert!(html.contains("<a href=\"/campaign/srv\">srv</a>"));
    assert!(html.contains(&format!("<th>n_polygons</th><td>{n_polygons}</td>")));
    assert!(
        html.contains("<th>eps_th</th>"),
        "the parameters are listed"
    );
    assert!(html.contains("<svg") && html.contains(&format!("{n_broken} broken beams")));
    let j = server.get(&format!("/api/run/{key}")).json();
    assert_eq!(j["key"], key);
    assert_eq!(j["status"], "done");
    assert_eq!(j["campaigns"], serde_json::json!(["srv"]));
    assert_eq!(j["params"]["radius"], 3.0);
    assert_eq!(
        j["run"]["m_max"].as_f64().unwrap().to_bits(),
        m_max.to_bits()
    );
    assert_eq!(j["broken_beams"], n_broken);
    assert_eq!(j["series"]["t"].as_array().unwrap().len() as i64, samples);
    assert!(samples > 0);
    let svg = server.get(&format!("/run/{key}/crack.svg")).text();
    assert!(
        svg.contains("R = 3 cm, v0 = ") && svg.contains(&format!("{n_broken} broken beam")),
        "{svg}"
    );
    // A job without results: its parameters and status, no picture.
    let p: String = c
        .query_row(
            "SELECT key FROM jobs WHERE status = 'pending' LIMIT 1",
            [],
            |r| r.get(0),
        )
        .unwrap();
    let html = server.get(&format!("/run/{p}")).text();
    assert!(html.contains("No results yet"), "{html}");
    assert!(server.get(&format!("/api/run/{p}")).json()["run"].is_null());
}

#[test]
fn start_errors_are_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let check = |args: &[&str], want: &str| {
        let out = run(dir.path(), args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(out.stdout.is_empty());
    };
    check(
        &["serve", "--db", "nope.sqlite"],
        "error: nope.sqlite: no such database",
    );
    std::fs::write(dir.path().join("junk.sqlite"), vec![7u8; 4096]).unwrap();
    check(
        &["serve", "--db", "junk.sqlite"],
        "junk.sqlite: file is not a database",
    );
    std::fs::write(dir.path().join("t.toml"), spec("t", 3.0, &[200.0], 1)).unwrap();
    ok(dir.path(), &["run", "t.toml", "--db", "s.sqlite"]);
    check(
        &["serve", "--db", "s.sqlite", "--bind", "127.0.0.1"],
        "--bind `127.0.0.1`: no port",
    );
    check(
        &["serve", "--db", "s.sqlite", "--bind", "127.0.0.1:notaport"],
        "--bind `127.0.0.1:notaport`",
    );
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    check(
        &["serve", "--db", "s.sqlite", "--bind", &addr],
        &format!("{addr}: cannot listen"),
    );
}
