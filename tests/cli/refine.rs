//! Issue 17: `shatter refine` extends a campaign with velocities where its critical
//! points lie. On a small disc (R = 5 cm) from a coarse grid of 5 velocities: the
//! plan is deterministic and writes nothing; two rounds add velocities that become
//! jobs of the campaign (status, report, a resume of the spec, plan, export and merge
//! keep them), never closer than the minimum spacing; the peaks, not bracketed on the
//! coarse grid, are located after. The specs pin the parameters of model 3 (the
//! figures below were measured with them), not the defaults of the day.

use crate::util::{db, digest, error_line, int, Dir};

const SPEC: &str = "name = \"it\"\n[model]\npolygon_size = 1.0\nyoung_modulus = 1e10\nfriction = 0.3\ndisorder = 0.8\neps_th = 0.022\ntheta_th = 0.55\nweibull_k = 0.0\ninternal_damping = 0.0\n[sweep]\nradius = [5.0]\nv0 = [150.0, 300.0, 450.0, 600.0, 900.0]\ntheta = [90.0]\nseeds = 4\n[output]\nseries_every = 200\n";

/// The critical points of `fits.json` in `dir`: (method, v0_c, v0_c_err, rounds).
fn critical(d: &Dir, dir: &str) -> Vec<(String, Option<f64>, Option<f64>, i64)> {
    let text = std::fs::read_to_string(d.path(dir).join("fits.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["critical_points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["method"].as_str().unwrap().to_string(),
                c["v0_c"].as_f64(),
                c["v0_c_err"].as_f64(),
                c["rounds"].as_i64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn refine_adds_velocities_that_stay_part_of_the_campaign() {
    let d = Dir::new();
    d.write("it.toml", SPEC);
    d.ok(&["run", "it.toml", "--db", "a.sqlite", "--jobs", "2"]);
    std::fs::copy(d.path("a.sqlite"), d.path("b.sqlite")).unwrap();
    d.ok(&["report", "it", "--db", "a.sqlite", "--out", "coarse"]);
    let coarse = critical(&d, "coarse");
    assert!(coarse.iter().all(|c| c.3 == 0), "{coarse:?}");
    let unlocated = coarse.iter().filter(|c| c.1.is_none()).count();
    assert!(
        unlocated >= 1,
        "the coarse grid brackets every peak: {coarse:?}"
    );

    // The plan writes nothing and is the same twice.
    let before = digest(&d.path("a.sqlite"));
    let plan = d.ok(&[
        "refine", "it", "--db", "a.sqlite", "--points", "2", "--plan",
    ]);
    assert!(
        plan.contains("adds 6 velocities x 4 seed(s) = 24 job(s)"),
        "{plan}"
    );
    assert_eq!(
        plan,
        d.ok(&["refine", "it", "--db", "a.sqlite", "--points", "2", "--plan"])
    );
    assert_eq!(before, digest(&d.path("a.sqlite")));

    let out = d.ok(&[
        "refine", "it", "--db", "a.sqlite", "--rounds", "2", "--points", "2", "--jobs", "2",
    ]);
    assert!(out.contains("round 2 of `it`"), "{out}");
    let c = db(&d.path("a.sqlite"));
    assert_eq!(int(&c, "SELECT count(*) FROM refinements"), 12);
    assert_eq!(int(&c, "SELECT count(DISTINCT round) FROM refinements"), 2);
    assert_eq!(
        int(
            &c,
            "SELECT count(*) FROM campaign_jobs WHERE campaign = 'it'"
        ),
        68
    );
    assert_eq!(
        int(&c, "SELECT count(*) FROM campaign_jobs WHERE round > 0"),
        48
    );
    assert_eq!(
        int(&c, "SELECT count(*) FROM jobs WHERE status != 'done'"),
        0
    );
    // No two velocities closer than the minimum spacing (2 cm/s).
    let close = int(
        &c,
        "SELECT count(*) FROM (SELECT DISTINCT v0 FROM jobs) a, (SELECT DISTINCT v0 FROM jobs) b
         WHERE a.v0 < b.v0 AND b.v0 - a.v0 < 2",
    );
    assert_eq!(close, 0);
    drop(c);

    // The same database and options give the same velocities.
    d.ok(&[
        "refine", "it", "--db", "b.sqlite", "--rounds", "2", "--points", "2", "--jobs", "2",
    ]);
    let v = |f: &str| {
        crate::util::dump(
            &db(&d.path(f)),
            "SELECT radius, theta, model_point, velocity, round, criterion FROM refinements ORDER BY velocity",
        )
    };
    assert_eq!(v("a.sqlite"), v("b.sqlite"));

    // The report has them: rounds, every criterion located.
    d.ok(&["report", "it", "--db", "a.sqlite", "--out", "refined"]);
    let refined = critical(&d, "refined");
    assert!(refined.iter().all(|c| c.3 == 2), "{refined:?}");
    for (m, v0, err, _) in &refined {
        assert!(
            v0.is_some() && err.is_some_and(f64::is_finite),
            "{m}: {refined:?}"
        );
    }
    let md = std::fs::read_to_string(d.path("refined").join("report.md")).unwrap();
    assert!(
        md.contains("| bracket_lo (cm/s) | bracket_hi (cm/s) | rounds |"),
        "the table has the columns"
    );

    // A resume of the spec keeps the refined jobs linked; plan and status show them.
    let again = d.ok(&["run", "it.toml", "--db", "a.sqlite"]);
    assert!(again.contains("68 jobs, 0 new; 68 done"), "{again}");
    assert_eq!(
        int(
            &db(&d.path("a.sqlite")),
            "SELECT count(*) FROM campaign_jobs"
        ),
        68
    );
    let plan = d.ok(&["plan", "it.toml", "--db", "a.sqlite"]);
    assert!(
        plan.contains("refined (12 velocities from `shatter refine`, 48 jobs"),
        "{plan}"
    );
    let status = d.ok(&["status", "it", "--db", "a.sqlite"]);
    assert!(status.contains("68"), "{status}");

    // Export and merge carry them.
    d.ok(&["export", "it", "--db", "a.sqlite", "--out", "e.sqlite"]);
    assert_eq!(
        int(&db(&d.path("e.sqlite")), "SELECT count(*) FROM refinements"),
        12
    );
    d.ok(&["merge", "e.sqlite", "--into", "m.sqlite"]);
    assert_eq!(
        int(&db(&d.path("m.sqlite")), "SELECT count(*) FROM refinements"),
        12
    );
    let plan = d.ok(&["plan", "it.toml", "--db", "m.sqlite"]);
    assert!(plan.contains("68 done, 0 pending"), "{plan}");
}

#[test]
fn refine_names_what_is_wrong_in_one_line() {
    let d = Dir::new();
    let e = error_line(
        &d.run(&["refine", "it", "--db", "none.sqlite"]),
        "no database",
    );
    assert!(e.contains("none.sqlite: no such database"), "{e}");
    d.write("it.toml", &crate::util::tiny_spec("it", &[300.0], 1));
    d.ok(&["run", "it.toml", "--db", "a.sqlite"]);
    let e = error_line(
        &d.run(&["refine", "other", "--db", "a.sqlite"]),
        "unknown campaign",
    );
    assert!(e.contains("no campaign named `other` (it has: it)"), "{e}");
}

/// The acceptance test of issue 17. A small disc (R = 6 cm, about 110 polygons, 4
/// seeds) on a coarse grid of 5 velocities with a gap from 450 to 750 cm/s around the
/// peaks, as the demo has from 500 to 700: on it, the inflection's error is above
/// 25 cm/s and the three criteria lie 170 cm/s apart. Two rounds of `refine` locate
/// every criterion with a bootstrap error below 25 cm/s and bring them closer
/// together; they stay about 100 cm/s apart (the m_max inflection comes before the
/// peaks on this disc, whatever the grid).
#[test]
fn two_rounds_bring_every_error_below_the_target_and_the_criteria_closer() {
    const ACCEPT: &str = "name = \"acc\"\n[model]\npolygon_size = 1.0\nyoung_modulus = 1e10\nfriction = 0.3\ndisorder = 0.8\neps_th = 0.022\ntheta_th = 0.55\nweibull_k = 0.0\ninternal_damping = 0.0\n[sweep]\nradius = [6.0]\nv0 = [300.0, 400.0, 450.0, 750.0, 1000.0]\ntheta = [90.0]\nseeds = 4\n[output]\nseries_every = 200\n";
    const TARGET: f64 = 25.0;
    let d = Dir::new();
    d.write("acc.toml", ACCEPT);
    d.ok(&["run", "acc.toml", "--db", "a.sqlite", "--jobs", "2"]);
    d.ok(&["report", "acc", "--db", "a.sqlite", "--out", "coarse"]);
    let located = |c: &[(String, Option<f64>, Option<f64>, i64)]| -> Vec<(f64, f64)> {
        c.iter()
            .map(|(m, v, e, _)| match (v, e) {
                (Some(v), Some(e)) if e.is_finite() => (*v, *e),
                _ => panic!("{m} not located: {c:?}"),
            })
            .collect()
    };
    let spread = |p: &[(f64, f64)]| {
        let v = p.iter().map(|p| p.0);
        v.clone().fold(f64::NEG_INFINITY, f64::max) - v.fold(f64::INFINITY, f64::min)
    };
    let coarse = critical(&d, "coarse");
    let before = located(&coarse);
    assert_eq!(before.len(), 3, "{coarse:?}");
    assert!(
        before.iter().any(|p| p.1 >= TARGET),
        "the coarse grid already meets the target: {coarse:?}"
    );

    let out = d.ok(&[
        "refine", "acc", "--db", "a.sqlite", "--rounds", "2", "--jobs", "2",
    ]);
    assert!(out.contains("round 2 of `acc`"), "{out}");
    d.ok(&["report", "acc", "--db", "a.sqlite", "--out", "refined"]);
    let refined = critical(&d, "refined");
    assert!(refined.iter().all(|c| c.3 == 2), "{refined:?}");
    let after = located(&refined);
    for ((m, ..), (v, e)) in refined.iter().zip(&after) {
        assert!(*e < TARGET, "{m}: {v} +- {e} cm/s after two rounds\n{out}");
    }
    assert!(
        spread(&after) < spread(&before),
        "the criteria are {} cm/s apart after two rounds, {} before: {coarse:?} -> {refined:?}\n{out}",
        spread(&after),
        spread(&before)
    );
}
