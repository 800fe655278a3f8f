//! `shatter export`: one campaign into a new, compact, single-file database that
//! merges back; an existing file is never overwritten.

use crate::util::{db, dump, int, tiny_spec, Dir};

#[test]
fn export_writes_one_campaign_into_one_new_file_that_merges_back() {
    let d = Dir::new();
    d.write("a.toml", &tiny_spec("a", &[300.0, 900.0], 2));
    d.write("b.toml", &tiny_spec("b", &[600.0], 1));
    d.ok(&["run", "a.toml", "--db", "w.sqlite", "--jobs", "2"]);
    d.ok(&["run", "b.toml", "--db", "w.sqlite", "--jobs", "2"]);
    let out = d.ok(&["export", "a", "--db", "w.sqlite", "--out", "a.sqlite"]);
    assert!(out.contains("4 job(s), 4 with results"), "{out}");
    assert!(!d.path("a.sqlite-wal").exists() && !d.path("a.sqlite-shm").exists());
    let e = db(&d.path("a.sqlite"));
    assert_eq!(dump(&e, "PRAGMA journal_mode"), ["delete"]);
    assert_eq!(int(&e, "SELECT count(*) FROM campaigns"), 1);
    assert_eq!(int(&e, "SELECT count(*) FROM jobs"), 4);
    assert_eq!(int(&e, "PRAGMA freelist_count"), 0, "VACUUMed");
    crate::util::check_consistent(&d.path("a.sqlite"));
    // The same rows as in the working database, by key.
    let w = db(&d.path("w.sqlite"));
    for sql in [
        "SELECT * FROM fragments WHERE key IN (SELECT key FROM campaign_jobs WHERE campaign = 'a') ORDER BY key, idx",
        "SELECT * FROM series WHERE key IN (SELECT key FROM campaign_jobs WHERE campaign = 'a') ORDER BY key, idx",
        "SELECT key, m_max, n_fragments FROM campaign_points WHERE campaign = 'a' ORDER BY key",
    ] {
        assert_eq!(dump(&w, sql), dump(&e, sql), "{sql}");
    }
    drop(e);
    // It merges into a new working database.
    let out = d.ok(&["merge", "a.sqlite", "--into", "new.sqlite"]);
    assert!(out.contains("4 done job(s) added"), "{out}");
    // Never overwritten; an unknown campaign writes nothing.
    let before = std::fs::read(d.path("a.sqlite")).unwrap();
    let again = d.run(&["export", "b", "--db", "w.sqlite", "--out", "a.sqlite"]);
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("a.sqlite: exists already"), "{stderr}");
    assert_eq!(std::fs::read(d.path("a.sqlite")).unwrap(), before);
    let none = d.run(&["export", "zz", "--db", "w.sqlite", "--out", "zz.sqlite"]);
    assert!(String::from_utf8_lossy(&none.stderr).contains("no campaign named `zz`"));
    assert!(!d.path("zz.sqlite").exists());
}

/// Every file under `dir` (relative path, bytes), sorted.
fn files(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// `export --lean`: the break and series rows of only the lowest seed of each grid
/// point, a series summary of the other runs; the report made of it is the report of
/// the full database byte for byte, the file is smaller, it merges (the merge and
/// `verify` say that rows were left out on purpose), a resume runs nothing, and rows
/// that contradict the lean record are refused as damage.
#[test]
fn a_lean_export_keeps_what_the_report_reads_and_merges() {
    let d = Dir::new();
    // The strength of the first model-4 calibration, pinned: at the later, weaker
    // defaults this tiny disc breaks into so many fragments (kept in both files) that
    // the share of break and series rows the lean file drops is smaller.
    let spec = tiny_spec("c", &[300.0, 600.0, 900.0], 6)
        .replace("[model]\n", "[model]\neps_th = 0.0075\ntheta_th = 0.275\n");
    d.write("c.toml", &spec);
    d.ok(&["run", "c.toml", "--db", "w.sqlite", "--jobs", "2"]);
    for sub in ["full", "lean"] {
        std::fs::create_dir(d.path(sub)).unwrap();
    }
    d.ok(&["export", "c", "--db", "w.sqlite", "--out", "full/c.sqlite"]);
    let out = d.ok(&[
        "export",
        "c",
        "--db",
        "w.sqlite",
        "--out",
        "lean/c.sqlite",
        "--lean",
    ]);
    assert!(out.contains("18 job(s), 18 with results"), "{out}");
    assert!(
        out.contains("lean: 15 of the 18 runs without their break and series rows"),
        "{out}"
    );
    crate::util::check_consistent(&d.path("full/c.sqlite"));

    // Break and series rows of seed 1 only, all the fragments; the others summarised.
    let w = db(&d.path("w.sqlite"));
    let l = db(&d.path("lean/c.sqlite"));
    for sql in [
        "SELECT * FROM breaks b JOIN jobs j USING (key) WHERE j.seed = 1 ORDER BY key, idx",
        "SELECT * FROM series s JOIN jobs j USING (key) WHERE j.seed = 1 ORDER BY key, idx",
        "SELECT * FROM fragments ORDER BY key, idx",
        "SELECT key, m_max, n_broken, steps FROM runs ORDER BY key",
    ] {
        assert_eq!(dump(&w, sql), dump(&l, sql), "{sql}");
    }
    assert!(
        int(
            &w,
            "SELECT count(*) FROM breaks b JOIN jobs j USING (key) WHERE j.seed = 1"
        ) > 0
    );
    assert_eq!(
        int(
            &l,
            "SELECT count(*) FROM breaks b JOIN jobs j USING (key) WHERE j.seed > 1"
        ),
        0
    );
    assert_eq!(
        int(
            &l,
            "SELECT count(*) FROM series s JOIN jobs j USING (key) WHERE j.seed > 1"
        ),
        0
    );
    assert_eq!(
        dump(&l, "SELECT j.seed FROM lean_runs JOIN runs USING (run_id) JOIN jobs j USING (key) ORDER BY j.key"),
        dump(&w, "SELECT seed FROM jobs WHERE seed > 1 ORDER BY key"),
    );
    // Each summary is the aggregate of the rows it stands for.
    let summary = "SELECT r.key, count(*), min(s.t), max(s.t), min(s.e_kinetic) FROM runs r
                   JOIN series s ON s.key = r.key JOIN jobs j ON j.key = r.key
                   WHERE j.seed > 1 GROUP BY r.key ORDER BY r.key";
    let stored = "SELECT r.key, series_samples, t_first, t_last, e_kinetic_min FROM lean_runs
                  JOIN runs r USING (run_id) ORDER BY r.key";
    assert_eq!(dump(&w, summary), dump(&l, stored));
    drop((w, l));
    let (full, lean) = (
        std::fs::metadata(d.path("full/c.sqlite")).unwrap().len(),
        std::fs::metadata(d.path("lean/c.sqlite")).unwrap().len(),
    );
    assert!(lean < full, "lean {lean} bytes, full {full}");
    // The rows of the runs (a tiny disc's file is mostly schema and jobs).
    let rows = |f: &str| {
        int(
            &db(&d.path(f)),
            "SELECT sum(pgsize) FROM dbstat WHERE name IN
                 ('fragment_rows', 'series_rows', 'break_rows', 'lean_runs')",
        )
    };
    let (full_rows, lean_rows) = (rows("full/c.sqlite"), rows("lean/c.sqlite"));
    assert!(
        lean_rows * 2 < full_rows,
        "rows: lean {lean_rows} bytes, full {full_rows}"
    );

    // The same report, file for file and byte for byte (both databases are named
    // c.sqlite, so even report.md is the same).
    for sub in ["full", "lean"] {
        crate::util::ok_in(
            &d.path(sub),
            &["report", "c", "--db", "c.sqlite", "--out", "report"],
        );
    }
    let (a, b) = (files(&d.path("full/report")), files(&d.path("lean/report")));
    assert!(a.iter().any(|(f, _)| f.starts_with("crack_")), "{a:?}");
    assert!(a.iter().any(|(f, _)| f.starts_with("force_vs_t_")));
    assert!(a.iter().any(|(f, _)| f == "plate_timing.csv"));
    assert_eq!(a.len(), b.len());
    for ((fa, xa), (fb, xb)) in a.iter().zip(&b) {
        assert_eq!(fa, fb);
        assert!(xa == xb, "{fa} differs");
    }

    // It merges, saying that rows were left out on purpose; again it changes nothing;
    // a resume runs nothing; a full copy of the same jobs merges over it.
    let out = d.ok(&["merge", "lean/c.sqlite", "--into", "m.sqlite"]);
    assert!(out.contains("18 done job(s) added"), "{out}");
    assert!(
        out.contains("15 of the added runs from a lean export"),
        "{out}"
    );
    let again = d.ok(&[
        "merge",
        "lean/c.sqlite",
        "full/c.sqlite",
        "--into",
        "m.sqlite",
    ]);
    assert!(
        again.contains(" 0 done job(s) added, 36 already present"),
        "{again}"
    );
    let run = d.ok(&["run", "c.toml", "--db", "m.sqlite"]);
    assert!(run.contains("18 jobs, 0 new; 18 done, 0 to run"), "{run}");
    assert!(run.contains("0 done, 0 failed"), "{run}");
    assert_eq!(
        int(&db(&d.path("m.sqlite")), "SELECT count(*) FROM lean_runs"),
        15
    );
    // The lean record survives a full export of the merged database.
    let out = d.ok(&["export", "c", "--db", "m.sqlite", "--out", "again.sqlite"]);
    assert!(out.contains("lean: 15 of the 18 runs"), "{out}");

    // verify compares what was kept, and the summary of what was not.
    let v = d.ok(&["verify", "c", "--db", "lean/c.sqlite", "--all"]);
    assert!(v.contains("18 same, 0 not"), "{v}");
    assert_eq!(
        v.matches("same (a lean export left out its breaks and series")
            .count(),
        15,
        "{v}"
    );
    // A replay of a lean run says so and recomputes it.
    let key: String = db(&d.path("lean/c.sqlite"))
        .query_row(
            "SELECT key FROM lean_runs JOIN runs USING (run_id) ORDER BY key LIMIT 1",
            [],
            |r| r.get(0),
        )
        .unwrap();
    let out = d.run(&["simulate", "--key", &key, "--db", "lean/c.sqlite", "--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("a lean export left them out"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");

    // Rows that contradict the lean record are damage.
    for (name, sql, says) in [
        (
            "breaks.sqlite",
            "INSERT INTO break_rows SELECT l.run_id, 0, 0, 0, 1, 0.0, 0 FROM lean_runs l LIMIT 1",
            "a lean export left out its break and series rows, yet 1 break",
        ),
        (
            "count.sqlite",
            "UPDATE lean_runs SET series_samples = series_samples + 1",
            "its lean summary counts",
        ),
    ] {
        std::fs::copy(d.path("lean/c.sqlite"), d.path(name)).unwrap();
        rusqlite::Connection::open(d.path(name))
            .unwrap()
            .execute(sql, [])
            .unwrap();
        let out = d.run(&["merge", name, "--into", "x.sqlite"]);
        let e = crate::util::error_line(&out, name);
        assert!(
            e.contains("the shard is damaged") && e.contains(says),
            "{e}"
        );
    }
    assert!(!d.path("x.sqlite").exists());
}

/// `export --pictured`: the break and series rows of only the runs that the report
/// pictures (per (R, theta) the lowest seed at the lowest v0, nearest v_c and at the
/// highest v0); the report made of it is the report of the full database byte for
/// byte, and the file keeps fewer rows than a lean one.
#[test]
fn a_pictured_export_keeps_the_pictured_runs_only_and_reports_the_same() {
    let d = Dir::new();
    let spec = tiny_spec("p", &[200.0, 300.0, 450.0, 600.0, 900.0], 2)
        .replace("[model]\n", "[model]\neps_th = 0.0075\ntheta_th = 0.275\n");
    d.write("p.toml", &spec);
    d.ok(&["run", "p.toml", "--db", "w.sqlite", "--jobs", "2"]);
    for sub in ["full", "lean", "pict"] {
        std::fs::create_dir(d.path(sub)).unwrap();
    }
    d.ok(&["export", "p", "--db", "w.sqlite", "--out", "full/p.sqlite"]);
    d.ok(&[
        "export",
        "p",
        "--db",
        "w.sqlite",
        "--out",
        "lean/p.sqlite",
        "--lean",
    ]);
    let out = d.ok(&[
        "export",
        "p",
        "--db",
        "w.sqlite",
        "--out",
        "pict/p.sqlite",
        "--pictured",
    ]);
    assert!(out.contains("10 job(s), 10 with results"), "{out}");
    assert!(
        out.contains("kept for the runs the report pictures"),
        "{out}"
    );
    let kept = |f: &str| {
        int(
            &db(&d.path(f)),
            "SELECT count(*) FROM runs WHERE run_id NOT IN (SELECT run_id FROM lean_runs)",
        )
    };
    // Seed 1 at every v0 in the lean file; two or three velocities of seed 1 here.
    assert_eq!(kept("lean/p.sqlite"), 5);
    let pictured = kept("pict/p.sqlite");
    assert!((2..=3).contains(&pictured), "{pictured} runs kept");
    let p = db(&d.path("pict/p.sqlite"));
    assert_eq!(
        int(
            &p,
            "SELECT count(*) FROM breaks b JOIN jobs j USING (key) WHERE j.seed > 1"
        ),
        0
    );
    // The lowest and the highest v0 of seed 1 keep their rows, and all the fragments
    // are there.
    for v0 in [200.0, 900.0] {
        let sql = format!(
            "SELECT count(*) FROM series s JOIN jobs j USING (key) WHERE j.seed = 1 AND j.v0 = {v0}"
        );
        assert!(int(&p, &sql) > 0, "{sql}");
    }
    let w = db(&d.path("w.sqlite"));
    let all = "SELECT * FROM fragments ORDER BY key, idx";
    assert_eq!(dump(&w, all), dump(&p, all));
    drop((w, p));

    // The same report as from the full file, file for file and byte for byte.
    for sub in ["full", "pict"] {
        crate::util::ok_in(
            &d.path(sub),
            &["report", "p", "--db", "p.sqlite", "--out", "report"],
        );
    }
    let (a, b) = (files(&d.path("full/report")), files(&d.path("pict/report")));
    assert!(a.iter().any(|(f, _)| f.starts_with("crack_")), "{a:?}");
    assert_eq!(a.len(), b.len());
    for ((fa, xa), (fb, xb)) in a.iter().zip(&b) {
        assert_eq!(fa, fb);
        assert!(xa == xb, "{fa} differs");
    }
    // It merges like a lean file.
    let out = d.ok(&["merge", "pict/p.sqlite", "--into", "m.sqlite"]);
    assert!(
        out.contains(&format!(
            "{} of the added runs from a lean export",
            10 - pictured
        )),
        "{out}"
    );
    // --lean and --pictured together are refused.
    let both = d.run(&[
        "export",
        "p",
        "--db",
        "w.sqlite",
        "--out",
        "x.sqlite",
        "--lean",
        "--pictured",
    ]);
    assert!(!both.status.success());
    assert!(!d.path("x.sqlite").exists());
}

/// A report whose pictured runs came lean out of another campaign's export (here: the
/// seed-2 runs of a lean export, reported by a campaign of seed 2 alone) draws no crack
/// picture of an intact disc and no empty time series: each is a missing figure that
/// says a lean export left the rows out and names the command that recomputes them.
#[test]
fn a_report_of_lean_runs_pictures_none_of_them_and_says_why() {
    let d = Dir::new();
    d.write("c.toml", &tiny_spec("c", &[300.0, 600.0, 900.0], 2));
    d.write(
        "s2.toml",
        &tiny_spec("s2", &[300.0, 600.0, 900.0], 2).replace("seeds = 2", "seeds = [2]"),
    );
    d.ok(&["run", "c.toml", "--db", "w.sqlite", "--jobs", "2"]);
    d.ok(&[
        "export",
        "c",
        "--db",
        "w.sqlite",
        "--out",
        "lean.sqlite",
        "--lean",
    ]);
    d.ok(&["merge", "lean.sqlite", "--into", "m.sqlite"]);
    let out = d.ok(&["run", "s2.toml", "--db", "m.sqlite", "--jobs", "2"]);
    assert!(out.contains("3 jobs, 0 new"), "{out}");
    d.ok(&["report", "s2", "--db", "m.sqlite", "--out", "rep"]);
    let names: Vec<String> = std::fs::read_dir(d.path("rep"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.iter().any(|f| f.starts_with("crack_")), "{names:?}");
    let md = std::fs::read_to_string(d.path("rep/report.md")).unwrap();
    assert!(
        md.contains("a lean export left out the run's broken beams. Job `")
            && md.contains("a lean export left out the run's time series. Job `")
            && md.contains("--db m.sqlite --picture crack.svg"),
        "{md}"
    );
}
