//! Must show 7: the same campaign run with `--jobs 1`, `--jobs 2` and
//! `--threads-per-job 3` into three databases gives the same job keys and identical
//! observables (bit for bit) for every key.

use crate::util::{db, dump, Dir};

#[test]
fn thread_count_does_not_change_results() {
    let d = Dir::new();
    d.write(
        "d.toml",
        "name = \"det\"\n[sweep]\nradius = [3.0, 4.0]\nv0 = [250.0, 900.0]\ntheta = [90.0, 60.0]\nseeds = 1\n[output]\nseries_every = 50\n",
    );
    d.ok(&["run", "d.toml", "--db", "one.sqlite", "--jobs", "1"]);
    d.ok(&["run", "d.toml", "--db", "two.sqlite", "--jobs", "2"]);
    // Each job split over 3 threads: the same keys, the same results.
    d.ok(&[
        "run",
        "d.toml",
        "--db",
        "split.sqlite",
        "--jobs",
        "1",
        "--threads-per-job",
        "3",
    ]);
    let observables = "n_polygons, n_beams, n_broken, damage_ratio, n_fragments, m_total, m_max, m_2nd, \
        moment_1, moment_2, m_avg, e0, e_kinetic_final, e_broken, plate_force_max, t_plate_force_max, \
        t_first_contact, steps, dt, t_end, stop_reason";
    let queries = [
        format!("SELECT key, {observables} FROM runs ORDER BY key"),
        "SELECT * FROM fragments ORDER BY key, idx".to_string(),
        "SELECT * FROM series ORDER BY key, idx".to_string(),
        "SELECT * FROM breaks ORDER BY key, idx".to_string(),
        "SELECT key, params_json, radius, v0, theta, seed, vn FROM jobs ORDER BY key".to_string(),
    ];
    let (one, two) = (db(&d.path("one.sqlite")), db(&d.path("two.sqlite")));
    let split = db(&d.path("split.sqlite"));
    for q in &queries {
        let (a, b) = (dump(&one, q), dump(&two, q));
        assert!(!a.is_empty(), "{q}");
        assert_eq!(a, b, "{q}");
        assert_eq!(a, dump(&split, q), "--threads-per-job 3: {q}");
    }
    assert_eq!(dump(&one, "SELECT count(*) FROM runs"), vec!["8"]);
    // Some of these runs break: the comparison covers fragments and breaks.
    assert!(dump(&one, "SELECT count(*) FROM breaks")[0] != "0");
}
