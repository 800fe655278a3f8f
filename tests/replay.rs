//! Integration tests of issue 16: `simulate --key` replays a stored job (a unique key
//! prefix is enough) with every output option of `simulate`; `verify` re-runs stored
//! jobs, passes on an untouched store and names the field and both values of a stored
//! value changed by SQL.

use serde_json::Value;

#[path = "cli/util.rs"]
mod util;

use util::{db, Dir};

/// 6 speeds x 3 seeds of R = 3 cm: 18 jobs, so that (18 > 16 hex digits) two keys
/// share their first digit.
fn campaign(d: &Dir) {
    d.write(
        "r.toml",
        &util::tiny_spec("rp", &[200.0, 400.0, 600.0, 800.0, 1000.0, 1200.0], 3),
    );
    d.ok(&["run", "r.toml", "--db", "r.sqlite", "--jobs", "2"]);
}

fn text(conn: &rusqlite::Connection, sql: &str) -> String {
    conn.query_row(sql, [], |r| r.get(0))
        .unwrap_or_else(|e| panic!("{sql}: {e}"))
}

/// `simulate --json` output without the two timings, and with -0.0 as the 0.0 that
/// the store keeps of it.
fn strip(json: &str) -> Value {
    fn zero(v: &mut Value) {
        match v {
            Value::Number(n) if n.as_f64() == Some(0.0) && n.is_f64() => *v = Value::from(0.0),
            Value::Array(a) => a.iter_mut().for_each(zero),
            Value::Object(m) => m.values_mut().for_each(zero),
            _ => {}
        }
    }
    let mut v: Value = serde_json::from_str(json).expect("--json parses");
    let m = v.as_object_mut().unwrap();
    m.remove("wall_seconds");
    m.remove("polygon_steps_per_second");
    zero(&mut v);
    v
}

/// An error of `shatter ARGS`: one line, no panic.
fn one_line_error(d: &Dir, args: &[&str]) -> String {
    util::error_line(&d.run(args), &format!("{args:?}"))
}

#[test]
fn replay_by_key_prefix_prints_the_stored_run() {
    let d = Dir::new();
    campaign(&d);
    let conn = db(&d.path("r.sqlite"));
    let key = text(
        &conn,
        "SELECT key FROM campaign_points WHERE v0 = 800 AND seed = 2",
    );
    let prefix = &key[..8];
    let replay = d.ok(&["simulate", "--key", prefix, "--db", "r.sqlite", "--json"]);
    let r = strip(&replay);
    // Every stored observable, fragment and break is the replayed one, bit for bit.
    let runs = util::dump(
        &conn,
        &format!(
            "SELECT n_broken, n_fragments, m_max, m_2nd, moment_2, e_kinetic_final, \
             plate_force_max, t_end, steps FROM runs WHERE key = '{key}'"
        ),
    );
    let from_json = ["n_broken", "n_fragments", "m_max", "m_2nd", "moment_2"]
        .iter()
        .chain(&["e_kinetic_final", "plate_force_max", "t_end", "steps"])
        .map(|k| match &r[*k] {
            Value::Number(n) if n.is_f64() => format!("{:016x}", n.as_f64().unwrap().to_bits()),
            v => v.to_string(),
        })
        .collect::<Vec<_>>()
        .join("|");
    assert_eq!(runs, vec![from_json]);
    let frags = util::dump(
        &conn,
        &format!("SELECT mass, x, vy FROM fragments WHERE key = '{key}' ORDER BY idx"),
    );
    let bits = |v: &Value| format!("{:016x}", v.as_f64().unwrap().to_bits());
    let json_frags: Vec<String> = r["fragments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| format!("{}|{}|{}", bits(&f["mass"]), bits(&f["x"]), bits(&f["vy"])))
        .collect();
    assert_eq!(frags, json_frags);
    assert!(r["n_broken"].as_u64().unwrap() > 0, "a run that breaks");
    let breaks = util::dump(
        &conn,
        &format!("SELECT beam, t FROM breaks WHERE key = '{key}' ORDER BY idx"),
    );
    let json_breaks: Vec<String> = r["breaks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| format!("{}|{}", b["beam"], bits(&b["t"])))
        .collect();
    assert_eq!(breaks, json_breaks);

    // The same as the command line that makes the same experiment.
    let explicit = [
        "simulate",
        "--radius",
        "3",
        "--v0",
        "800",
        "--theta",
        "90",
        "--seed",
        "2",
        "--set",
        "series_every=100",
        "--json",
    ];
    assert_eq!(strip(&d.ok(&explicit)), r);
    // Every output option works on a replay, and draws what the explicit run draws.
    d.ok(&[
        "simulate",
        "--key",
        prefix,
        "--db",
        "r.sqlite",
        "--picture",
        "replay.svg",
        "--snapshots",
        "0.0002",
        "--picture-dir",
        "snaps",
    ]);
    let mut explicit_pic: Vec<&str> = explicit[..explicit.len() - 1].to_vec();
    explicit_pic.extend(["--picture", "explicit.svg"]);
    d.ok(&explicit_pic);
    let read = |f: &str| std::fs::read_to_string(d.path(f)).unwrap();
    assert_eq!(read("replay.svg"), read("explicit.svg"));
    assert!(read("replay.svg").contains("class=\"cracks\""));
    assert_eq!(std::fs::read_dir(d.path("snaps")).unwrap().count(), 1);
    // The full key works too, in upper case as well.
    let full = d.ok(&[
        "simulate",
        "--key",
        &key.to_uppercase(),
        "--db",
        "r.sqlite",
        "--json",
    ]);
    assert_eq!(strip(&full), r);
}

#[test]
fn unknown_and_ambiguous_prefixes_are_one_line_errors() {
    let d = Dir::new();
    campaign(&d);
    let conn = db(&d.path("r.sqlite"));
    let shared = text(
        &conn,
        "SELECT substr(key, 1, 1) FROM jobs GROUP BY 1 HAVING count(*) > 1 LIMIT 1",
    );
    let e = one_line_error(&d, &["simulate", "--key", &shared, "--db", "r.sqlite"]);
    assert!(
        e.contains(&format!("`{shared}` is ambiguous")) && e.contains("give more digits"),
        "{e}"
    );
    let absent = text(
        &conn,
        "WITH RECURSIVE h(c) AS (SELECT 0 UNION ALL SELECT c + 1 FROM h WHERE c < 255)
         SELECT printf('%02x', c) FROM h
         WHERE printf('%02x', c) NOT IN (SELECT substr(key, 1, 2) FROM jobs) LIMIT 1",
    );
    let e = one_line_error(&d, &["simulate", "--key", &absent, "--db", "r.sqlite"]);
    assert!(
        e.contains(&format!("no job key starts with `{absent}`")),
        "{e}"
    );
    assert!(e.contains("r.sqlite"), "{e}");
    let e = one_line_error(&d, &["simulate", "--key", "xyz", "--db", "r.sqlite"]);
    assert!(e.contains("`xyz` is not a job key prefix"), "{e}");
    let e = one_line_error(&d, &["simulate", "--key", "ab", "--db", "none.sqlite"]);
    assert!(e.contains("none.sqlite: no such database"), "{e}");
    // --key takes the parameters from the store: none may be given besides.
    let out = d.run(&["simulate", "--key", &shared, "--v0", "100"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be used with"));
    let out = d.run(&["simulate", "--db", "r.sqlite"]);
    assert!(!out.status.success(), "--db needs --key");
}

/// The lines of `verify` output that name a job: (key prefix, rest).
fn job_lines(out: &str) -> Vec<(String, String)> {
    out.lines()
        .filter(|l| l.contains(" R=") && l.contains(": "))
        .map(|l| {
            let (k, rest) = l.split_once(' ').unwrap();
            (k.to_string(), rest.to_string())
        })
        .collect()
}

#[test]
fn verify_passes_on_the_store_and_names_a_tampered_value() {
    let d = Dir::new();
    campaign(&d);
    let out = d.ok(&["verify", "rp", "--db", "r.sqlite", "--sample", "4"]);
    let jobs = job_lines(&out);
    assert_eq!(jobs.len(), 4, "{out}");
    assert!(jobs.iter().all(|(_, r)| r.ends_with(": same")), "{out}");
    assert!(out.contains("4 same, 0 not, of 4 jobs"), "{out}");
    // Spread over the grid: four different speeds; the same sample every time.
    let mut speeds: Vec<&str> = jobs
        .iter()
        .map(|(_, r)| r.split("v0=").nth(1).unwrap().split(' ').next().unwrap())
        .collect();
    speeds.dedup();
    assert!(speeds.len() >= 3, "{out}");
    let again = d.ok(&[
        "verify", "rp", "--db", "r.sqlite", "--sample", "4", "--no-log",
    ]);
    assert_eq!(job_lines(&again), jobs);
    // The log beside the database, and the report quotes it.
    let log: Value =
        serde_json::from_str(&std::fs::read_to_string(d.path("r.sqlite.verified.json")).unwrap())
            .unwrap();
    let v = &log["verifications"];
    assert_eq!(v.as_array().unwrap().len(), 1, "--no-log wrote nothing");
    assert_eq!(v[0]["campaign"], "rp");
    assert_eq!(v[0]["done_jobs"], 18);
    assert!(v[0]["code_version"].as_str().unwrap().starts_with("0."));
    d.ok(&["report", "rp", "--db", "r.sqlite", "--out", "rep"]);
    let md = std::fs::read_to_string(d.path("rep/report.md")).unwrap();
    let line = md
        .lines()
        .find(|l| l.contains("Last verified"))
        .expect("verified line");
    assert!(line.contains(v[0]["at"].as_str().unwrap()), "{line}");
    assert!(
        line.contains("4 of 18 done jobs re-run, every one the same"),
        "{line}"
    );
    // Every crack picture names its key and the command that replays it.
    let cracks: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("*Crack pattern"))
        .collect();
    assert!(!cracks.is_empty());
    let conn = db(&d.path("r.sqlite"));
    for c in &cracks {
        let short = c.split("--key ").nth(1).unwrap().split(' ').next().unwrap();
        assert_eq!(short.len(), 12, "{c}");
        assert!(c.contains("--db r.sqlite --picture"), "{c}");
        let n = util::int(
            &conn,
            &format!("SELECT count(*) FROM jobs WHERE key LIKE '{short}%'"),
        );
        assert_eq!(n, 1, "{c}");
    }
    drop(conn);

    // Tamper with one fragment velocity of one sampled job and one count of another.
    let (k1, k2) = (&jobs[1].0, &jobs[3].0);
    let rw = rusqlite::Connection::open(d.path("r.sqlite")).unwrap();
    let (stored_vx, n_broken): (f64, i64) = rw
        .query_row(
            &format!(
                "SELECT (SELECT vx FROM fragments WHERE key LIKE '{k1}%' AND idx = 0),
                        (SELECT n_broken FROM runs WHERE key LIKE '{k2}%')"
            ),
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    let tampered = stored_vx + 1e-6;
    rw.execute(
        &format!("UPDATE fragments SET vx = ?1 WHERE key LIKE '{k1}%' AND idx = 0"),
        [tampered],
    )
    .unwrap();
    rw.execute(
        &format!("UPDATE runs SET n_broken = n_broken + 1 WHERE key LIKE '{k2}%'"),
        [],
    )
    .unwrap();
    drop(rw);
    let out = d.run(&["verify", "rp", "--db", "r.sqlite", "--sample", "4"]);
    assert!(!out.status.success(), "a difference fails");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("2 of 4 verified jobs of `rp` do not reproduce"),
        "{stderr}"
    );
    let lines = job_lines(&stdout);
    assert_eq!(lines.len(), 4, "{stdout}");
    assert!(
        lines[0].1.ends_with(": same") && lines[2].1.ends_with(": same"),
        "{stdout}"
    );
    let want = format!("differs at fragments[0].vx: stored {tampered:?}, recomputed {stored_vx:?}");
    assert!(lines[1].1.ends_with(&want), "{stdout}\nwant {want}");
    let want = format!(
        "differs at runs.n_broken: stored {}, recomputed {n_broken}",
        n_broken + 1
    );
    assert!(lines[3].1.ends_with(&want), "{stdout}\nwant {want}");
    d.ok(&["report", "rp", "--db", "r.sqlite", "--out", "rep"]);
    let md = std::fs::read_to_string(d.path("rep/report.md")).unwrap();
    assert!(
        md.contains("4 of 18 done jobs re-run, 2 of them differ or failed"),
        "{md}"
    );

    // Mistakes are one line.
    let e = one_line_error(&d, &["verify", "nope", "--db", "r.sqlite"]);
    assert!(e.contains("no campaign named `nope`"), "{e}");
    let e = one_line_error(&d, &["verify", "rp", "--db", "none.sqlite"]);
    assert!(e.contains("no such database"), "{e}");
}

/// Jobs of an older model (as a database made by an older binary holds them): `verify`
/// says which model made them instead of reporting mismatches, and `simulate --key`
/// warns before replaying one.
#[test]
fn jobs_of_an_older_model_are_named_not_mismatched() {
    let d = Dir::new();
    campaign(&d);
    let conn = db(&d.path("r.sqlite"));
    let v = util::int(&conn, "SELECT max(model_version) FROM jobs");
    let key = text(&conn, "SELECT key FROM jobs ORDER BY key LIMIT 1");
    drop(conn);
    let rw = rusqlite::Connection::open(d.path("r.sqlite")).unwrap();
    rw.execute("UPDATE jobs SET model_version = model_version - 1", [])
        .unwrap();
    drop(rw);
    let e = one_line_error(&d, &["verify", "rp", "--db", "r.sqlite", "--sample", "3"]);
    let want = format!(
        "3 of the 3 sampled jobs of `rp` were made by model version {}; this binary is model version {v},",
        v - 1
    );
    assert!(e.contains(&want), "{e}");
    let out = d.ok(&[
        "simulate",
        "--key",
        &key[..12],
        "--db",
        "r.sqlite",
        "--json",
    ]);
    assert!(out.contains("\"model_version\""), "{out}");
    let o = d.run(&["simulate", "--key", &key[..12], "--db", "r.sqlite"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!(
            "was made by model version {}; this binary implements model version {v}",
            v - 1
        )),
        "{err}"
    );
}
