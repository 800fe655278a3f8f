//! Integration tests of `shatter report`: a tiny campaign is run with `shatter run`
//! in a temp dir, then reported; the report's files must exist and parse, `fits.json`
//! must carry every documented key (a `null` only with a note; the v_n collapse and the
//! plate timing included), a partly run campaign must say what is missing, and an
//! unknown campaign must fail with one line.

use std::path::Path;
use std::time::Instant;

use serde_json::Value;

#[path = "cli/util.rs"]
mod util;

use util::{ok_in as ok, run_in as shatter};

/// Two radii, two angles, v0 = 200-1500 cm/s, 3 seeds: 84 jobs of well under a second.
fn spec(name: &str) -> String {
    format!(
        "name = \"{name}\"\ndescription = \"report test\"\n[model]\npolygon_size = 1.0\n\
         [sweep]\nradius = [3.0, 4.0]\n\
         v0 = [200.0, 300.0, 400.0, 550.0, 750.0, 1000.0, 1500.0]\n\
         theta = [90.0, 60.0]\nseeds = 3\n[output]\nseries_every = 100\n"
    )
}

/// Splits one CSV line into fields (RFC 4180 quoting).
fn csv_fields(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                out.last_mut().unwrap().push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(String::new()),
            (c, _) => out.last_mut().unwrap().push(c),
        }
    }
    assert!(!quoted, "unterminated quote in {line}");
    out
}

/// Parses a CSV file: header and rows, every row as wide as the header, every
/// non-empty field of a column whose name has a unit in parentheses a number.
fn parse_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = csv_fields(lines.next().expect("header"));
    let rows: Vec<Vec<String>> = lines.map(csv_fields).collect();
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{}: {r:?}", path.display());
        for (h, f) in header.iter().zip(r) {
            if h.ends_with(')') && !f.is_empty() {
                assert!(f.parse::<f64>().is_ok(), "{}: {h} = {f:?}", path.display());
            }
        }
    }
    (header, rows)
}

/// Checks that an SVG is one `<svg>` element with every tag closed in order.
fn check_svg(path: &Path) {
    let svg = std::fs::read_to_string(path).unwrap();
    assert!(svg.trim_start().starts_with("<svg"), "{}", path.display());
    assert!(svg.trim_end().ends_with("</svg>"), "{}", path.display());
    let mut stack: Vec<String> = Vec::new();
    let mut rest = svg.as_str();
    while let Some(start) = rest.find('<') {
        let end = rest[start..].find('>').expect("unterminated tag") + start;
        let tag = &rest[start + 1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') || tag.starts_with('!') || tag.ends_with('/') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "{}",
                path.display()
            );
        } else {
            stack.push(tag.split_whitespace().next().unwrap_or("").to_string());
        }
    }
    assert!(stack.is_empty(), "{}: unclosed {stack:?}", path.display());
    assert!(!svg.contains("NaN"), "{}", path.display());
}

fn has_keys(v: &Value, keys: &[&str], what: &str) {
    for k in keys {
        assert!(v.get(k).is_some(), "{what}: no key {k} in {v}");
    }
}

/// Every `null` estimate of `entry` must be explained by a note for its (R, theta).
fn explained(entry: &Value, field: &str, notes: &[Value], what_prefix: &str) {
    if !entry[field].is_null() {
        return;
    }
    let found = notes.iter().any(|n| {
        n["what"].as_str().unwrap_or("").starts_with(what_prefix)
            && n.get("radius") == entry.get("radius")
            && n.get("theta") == entry.get("theta")
    });
    assert!(found, "{field} is null without a note: {entry}");
}

#[test]
fn report_of_a_tiny_campaign_has_every_file_and_key() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("tiny.toml"), spec("tiny")).unwrap();
    ok(
        dir,
        &["run", "tiny.toml", "--db", "t.sqlite", "--jobs", "2"],
    );

    let started = Instant::now();
    let stdout = ok(dir, &["report", "tiny", "--db", "t.sqlite", "--out", "rep"]);
    println!(
        "report: {stdout}(wall {:.2} s)",
        started.elapsed().as_secs_f64()
    );
    assert!(stdout.contains("84 runs"), "{stdout}");
    let out = dir.join("rep");

    // fits.json.
    let fits: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fits.json")).unwrap()).unwrap();
    let notes = fits["notes"].as_array().expect("notes").clone();
    for n in &notes {
        has_keys(n, &["what", "reason"], "note");
    }
    let crit = fits["critical_points"].as_array().expect("critical_points");
    assert_eq!(crit.len(), 4 * 3, "4 (R, theta) x 3 methods");
    for c in crit {
        has_keys(
            c,
            &[
                "radius",
                "theta",
                "method",
                "v0_c",
                "v0_c_err",
                "vn_c",
                "vn_c_err",
                "specific_energy_c",
            ],
            "critical point",
        );
        explained(c, "v0_c", &notes, "critical point");
        if let Some(v) = c["v0_c"].as_f64() {
            let vn = c["vn_c"].as_f64().unwrap();
            let th = c["theta"].as_f64().unwrap().to_radians();
            assert!((vn - v * th.sin()).abs() < 1e-6 * v, "{c}");
            assert!(
                (200.0..=1500.0).contains(&v),
                "located inside the sweep: {c}"
            );
        }
    }
    for key in ["nf_fit", "damage_fit"] {
        let fits_of = fits[key].as_array().expect(key);
        assert_eq!(fits_of.len(), 4 * 2, "{key}: 4 (R, theta) x 2 sides");
        for f in fits_of {
            has_keys(
                f,
                &[
                    "radius",
                    "theta",
                    "side",
                    "slope",
                    "slope_err",
                    "intercept",
                    "intercept_err",
                    "r2",
                ],
                key,
            );
            assert!(matches!(f["side"].as_str(), Some("above" | "below")), "{f}");
            let prefix = if key == "nf_fit" {
                "N_f fit"
            } else {
                "damage fit"
            };
            explained(f, "slope", &notes, prefix);
        }
    }
    for t in fits["tau"].as_array().expect("tau") {
        has_keys(
            t,
            &[
                "radius", "theta", "v0", "method", "tau", "tau_err", "m_min", "n",
            ],
            "tau",
        );
        assert!(matches!(t["method"].as_str(), Some("ls" | "mle")), "{t}");
    }
    let vs = &fits["velocity_scaling"];
    for k in ["alpha", "beta", "lambda1", "gamma", "lambda2"] {
        has_keys(vs, &[k, &format!("{k}_err")], "velocity_scaling");
    }
    // The collapse onto v_n: both radii have theta = 90 and 60.
    let vc = fits["vn_collapse"].as_array().expect("vn_collapse");
    assert_eq!(vc.len(), 2 * 5, "2 radii x 5 observables");
    for c in vc {
        has_keys(
            c,
            &[
                "radius",
                "observable",
                "angles",
                "points_vn",
                "points_v0",
                "spread_vn",
                "spread_v0",
                "ratio",
                "noise",
            ],
            "vn_collapse",
        );
        assert_eq!(c["angles"], serde_json::json!([90.0, 60.0]), "{c}");
        for field in ["spread_vn", "spread_v0", "noise"] {
            explained(c, field, &notes, "collapse onto v_n");
        }
    }
    // Plate timing at every grid point, from the stored series.
    let pt = fits["plate_timing"].as_array().expect("plate_timing");
    assert_eq!(pt.len(), 2 * 2 * 7, "one entry per grid point");
    for p in pt {
        has_keys(
            p,
            &[
                "radius",
                "theta",
                "v0",
                "vn",
                "runs",
                "t_fmax_ms",
                "t_fmax_ms_err",
                "t_ekmin_ms",
                "t_ekmin_ms_err",
                "dt_ms",
                "dt_ms_err",
                "f_max",
                "f_max_err",
                "ek_min_over_e0",
                "contact_ms",
                "contact_ms_err",
            ],
            "plate_timing",
        );
        assert_eq!(p["runs"], 3, "{p}");
        for k in ["t_fmax_ms", "t_ekmin_ms", "dt_ms", "f_max", "contact_ms"] {
            assert!(p[k].is_f64(), "{k} in {p}");
        }
        let ek = p["ek_min_over_e0"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&ek), "{p}");
        assert!(p["contact_ms"].as_f64().unwrap() >= 0.0, "{p}");
    }
    println!("plate timing, first point: {}", pt[0]);
    println!("vn collapse, first entry: {}", vc[0]);
    let located = crit.iter().filter(|c| !c["v0_c"].is_null()).count();
    println!(
        "{located} of {} critical points located, {} tau entries, {} notes",
        crit.len(),
        fits["tau"].as_array().unwrap().len(),
        notes.len()
    );

    // CSV tables.
    let (header, rows) = parse_csv(&out.join("points.csv"));
    assert_eq!(rows.len(), 2 * 2 * 7, "one row per grid point");
    assert!(
        header.contains(&"m_max/m_tot_err".to_string()),
        "{header:?}"
    );
    for r in &rows {
        let i = header.iter().position(|h| h == "runs").unwrap();
        assert_eq!(r[i], "3");
    }
    for name in [
        "missing",
        "critical_points",
        "nf_fit",
        "damage_fit",
        "tau",
        "velocity_scaling",
        "vn_collapse",
        "plate_timing",
    ] {
        parse_csv(&out.join(format!("{name}.csv")));
    }
    assert_eq!(parse_csv(&out.join("vn_collapse.csv")).1.len(), 10);
    let (header, rows) = parse_csv(&out.join("plate_timing.csv"));
    assert_eq!(rows.len(), 28);
    assert!(
        header.contains(&"t_Ekmin - t_Fmax_err (ms)".to_string()),
        "{header:?}"
    );
    assert_eq!(parse_csv(&out.join("missing.csv")).1.len(), 0);

    // report.md and every figure it shows.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.starts_with("# Report: tiny"), "{md}");
    assert!(md.contains("84 finished runs of 84 jobs"), "{md}");
    assert!(md.contains("Every job of the campaign is done."));
    assert!(md.contains("## Collapse onto v_n\n"), "{md}");
    assert!(
        md.contains("## Plate-force peak and kinetic-energy minimum\n"),
        "{md}"
    );
    assert!(md.contains("CSV: `vn_collapse.csv`") && md.contains("CSV: `plate_timing.csv`"));
    let model = format!("model version {}", shatter::sim::MODEL_VERSION);
    assert!(md.contains("code version `") && md.contains(&model), "{md}");
    let figures: Vec<&str> = md
        .lines()
        .filter_map(|l| l.strip_prefix("!["))
        .filter_map(|l| l.split("](").nth(1))
        .filter_map(|l| l.strip_suffix(')'))
        .collect();
    println!("{} figures", figures.len());
    for f in &figures {
        check_svg(&out.join(f));
    }
    for stem in [
        "masses_vs_vn_R3.svg",
        "m2m1_vs_v0_R4.svg",
        "m2m1_vs_vn_R3.svg",
        "m2m1_vs_energy.svg",
        "nf_vs_vn_R3.svg",
        "nf_vs_log_vn_R3.svg",
        "damage_vs_vn_R4.svg",
        "mass_hist_R3_theta90.svg",
        "force_vs_t_R3_theta90.svg",
        "energy_vs_t_R4_theta60.svg",
    ] {
        assert!(
            figures.contains(&stem),
            "{stem} not in report.md: {figures:?}"
        );
    }
    assert!(
        figures.iter().filter(|f| f.starts_with("crack_")).count() >= 4,
        "{figures:?}"
    );
    // Every figure in the folder is in the report.
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".svg") {
            assert!(figures.contains(&name.as_str()), "{name} not in report.md");
        }
    }
}

#[test]
fn partly_run_campaign_reports_what_is_missing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let text = "name = \"half\"\n[sweep]\nradius = [3.0]\nv0 = [300.0, 600.0, 1200.0]\n\
                theta = [90.0]\nseeds = 2\n[output]\nseries_every = 100\n";
    std::fs::write(dir.join("half.toml"), text).unwrap();
    ok(
        dir,
        &["run", "half.toml", "--db", "h.sqlite", "--shard", "1/2"],
    );
    let stdout = ok(dir, &["report", "half", "--db", "h.sqlite", "--out", "rep"]);
    println!("{stdout}");
    let out = dir.join("rep");
    let (_, missing) = parse_csv(&out.join("missing.csv"));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let fits: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fits.json")).unwrap()).unwrap();
    let runs = fits["runs"].as_u64().unwrap();
    assert!(runs < 6, "a shard runs part of the jobs: {runs}");
    assert!(
        !missing.is_empty(),
        "missing.csv lists the incomplete points"
    );
    assert!(
        md.contains(&format!("{runs} finished runs of 6 jobs")),
        "{md}"
    );
    assert!(
        md.contains("grid points lack some or all of their runs"),
        "{md}"
    );
    // Three velocities cannot bracket a peak with a 5-point window and 2 seeds: the
    // notes say so rather than inventing a number.
    assert!(!fits["notes"].as_array().unwrap().is_empty());
}

#[test]
fn unknown_or_missing_campaign_fails_with_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let text = "name = \"one\"\n[sweep]\nradius = [3.0]\nv0 = [300.0]\ntheta = [90.0]\n\
                seeds = 1\n[output]\nseries_every = 100\n";
    std::fs::write(dir.join("one.toml"), text).unwrap();
    ok(dir, &["run", "one.toml", "--db", "o.sqlite"]);
    for (args, want) in [
        (
            vec!["report", "nope", "--db", "o.sqlite"],
            "no campaign named `nope`",
        ),
        (
            vec!["report", "one", "--db", "absent.sqlite"],
            "no such database",
        ),
    ] {
        let out = shatter(dir, &args);
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(err.starts_with("error: ") && err.contains(want), "{err}");
    }
    assert!(!dir.join("reports").exists(), "nothing written on failure");
}

/// A campaign that sweeps a model key: a sub-report per model point holding exactly
/// that point's runs, and a summary table with a column for the swept key.
#[test]
fn a_model_sweep_reports_each_point_and_sets_them_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    // The strength pinned (the first model-4 calibration), so that every criterion is
    // bracketed on this grid of a tiny disc whatever the defaults.
    let spec =
        "name = \"ms\"\n[model]\neps_th = 0.0075\ntheta_th = 0.275\n[sweep]\nradius = [3.0]\n\
                v0 = [200.0, 400.0, 700.0, 1000.0, 1500.0]\ntheta = [90.0]\nseeds = 2\n\
                weibull_k = [0.0, 4.0]\nfriction = [0.3]\n[output]\nseries_every = 100\n";
    let one = "name = \"one\"\n[model]\nfriction = 0.3\neps_th = 0.0075\ntheta_th = 0.275\n[sweep]\nradius = [3.0]\n\
               v0 = [200.0, 400.0, 700.0, 1000.0, 1500.0]\ntheta = [90.0]\nseeds = 2\n\
               weibull_k = [0.0, 4.0]\n[output]\nseries_every = 100\n";
    std::fs::write(dir.path().join("one.toml"), one).unwrap();
    std::fs::write(dir.path().join("ms.toml"), spec).unwrap();
    let plan = ok(dir.path(), &["plan", "ms.toml"]);
    assert!(plan.contains("weibull_k 2: 0.0, 4.0 (model)"), "{plan}");
    assert!(plan.contains("friction 1: 0.3 (model)"), "{plan}");
    ok(dir.path(), &["run", "ms.toml", "--jobs", "2"]);
    ok(dir.path(), &["report", "ms", "--out", "rep"]);
    let rep = dir.path().join("rep");
    let (header, rows) = parse_csv(&rep.join("model_points.csv"));
    assert_eq!(header[0], "friction");
    assert_eq!(header[1], "weibull_k");
    let col = |name: &str| header.iter().position(|h| h.starts_with(name)).unwrap();
    let k: Vec<&str> = rows.iter().map(|r| r[1].as_str()).collect();
    assert_eq!(k, ["0", "4"]);
    for r in &rows {
        assert_eq!(r[col("runs")], "10", "{r:?}");
    }
    for sub in ["friction=0.3_weibull_k=0.0", "friction=0.3_weibull_k=4.0"] {
        let fits: Value = serde_json::from_str(
            &std::fs::read_to_string(rep.join(sub).join("fits.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(fits["runs"], 10, "{sub}");
        let (h, points) = parse_csv(&rep.join(sub).join("points.csv"));
        assert_eq!(points.len(), 5, "{sub}: one grid point per v0");
        let runs = h.iter().position(|c| c == "runs").unwrap();
        for p in &points {
            assert_eq!(p[runs], "2", "{sub}: {p:?}");
        }
    }
    // The two points are different experiments: their curves differ.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(rep.join("fits.json")).unwrap()).unwrap();
    assert_eq!(
        summary["swept"],
        serde_json::json!(["friction", "weibull_k"])
    );
    assert_eq!(summary["points"].as_array().unwrap().len(), 2);
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(md.contains("(model sweep)"), "{md}");
    assert!(rep.join("m_max_vs_v0_R3_theta90.svg").exists());
    let a = std::fs::read_to_string(rep.join("friction=0.3_weibull_k=0.0/points.csv")).unwrap();
    let b = std::fs::read_to_string(rep.join("friction=0.3_weibull_k=4.0/points.csv")).unwrap();
    assert_ne!(a, b);
    // The same jobs under one swept key: the summary is also drawn against the key.
    ok(dir.path(), &["run", "one.toml"]);
    ok(dir.path(), &["report", "one", "--out", "one"]);
    let one = dir.path().join("one");
    for plot in ["critical_vs_weibull_k.svg", "spread_vs_weibull_k.svg"] {
        assert!(one.join(plot).exists(), "{plot}");
    }
    assert!(!rep.join("critical_vs_weibull_k.svg").exists());
}
