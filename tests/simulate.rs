//! Integration tests of `shatter simulate`: the JSON contract, determinism, pictures,
//! and one-line errors for user mistakes.

#[path = "cli/util.rs"]
mod util;

use util::bin as shatter;

fn run_json(args: &[&str]) -> serde_json::Value {
    let out = shatter()
        .args(["simulate", "--json"])
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn json_has_every_documented_key() {
    let v = run_json(&["--radius", "4", "--v0", "600", "--seed", "2"]);
    for k in [
        "params",
        "n_polygons",
        "n_beams",
        "n_broken",
        "damage_ratio",
        "n_fragments",
        "m_total",
        "m_max",
        "m_2nd",
        "moment_1",
        "moment_2",
        "m_avg",
        "e0",
        "e_kinetic_final",
        "plate_force_max",
        "t_plate_force_max",
        "steps",
        "dt",
        "t_end",
        "stop_reason",
        "wall_seconds",
        "polygon_steps_per_second",
        "fragments",
        "series",
    ] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    let p = &v["params"];
    assert_eq!(p["radius"], 4.0);
    assert_eq!(p["v0"], 600.0);
    assert_eq!(p["theta"], 90.0);
    assert_eq!(p["seed"], 2);
    let f = &v["fragments"][0];
    for k in ["mass", "n_polygons", "x", "y", "vx", "vy"] {
        assert!(f.get(k).is_some(), "fragment key {k}");
    }
    let s = &v["series"][0];
    for k in ["t", "plate_force", "e_kinetic", "n_broken"] {
        assert!(s.get(k).is_some(), "series key {k}");
    }
    // Consistency of the observables.
    let frags = v["fragments"].as_array().unwrap();
    assert_eq!(frags.len() as u64, v["n_fragments"].as_u64().unwrap());
    let mass: f64 = frags.iter().map(|f| f["mass"].as_f64().unwrap()).sum();
    let m_total = v["m_total"].as_f64().unwrap();
    assert!((mass - m_total).abs() < 1e-9 * m_total);
    let m1 = v["moment_1"].as_f64().unwrap();
    let m2 = v["moment_2"].as_f64().unwrap();
    if m1 > 0.0 {
        assert!((v["m_avg"].as_f64().unwrap() - m2 / m1).abs() < 1e-12 * m2 / m1);
    }
    let d = v["n_broken"].as_f64().unwrap() / v["n_beams"].as_f64().unwrap();
    assert!((v["damage_ratio"].as_f64().unwrap() - d).abs() < 1e-15);
}

#[test]
fn same_seed_gives_byte_identical_json() {
    let strip = |mut v: serde_json::Value| {
        let m = v.as_object_mut().unwrap();
        m.remove("wall_seconds");
        m.remove("polygon_steps_per_second");
        serde_json::to_string(&v).unwrap()
    };
    let args = ["--radius", "4", "--v0", "700", "--seed", "5"];
    let a = strip(run_json(&args));
    let b = strip(run_json(&args));
    assert_eq!(a, b);
    let c = strip(run_json(&["--radius", "4", "--v0", "700", "--seed", "6"]));
    assert_ne!(a, c);
}

#[test]
fn human_summary_and_pictures() {
    let dir = tempfile::tempdir().unwrap();
    let pic = dir.path().join("crack.svg");
    let snaps = dir.path().join("snaps");
    let out = shatter()
        .args(["simulate", "--radius", "4", "--v0", "800", "--picture"])
        .arg(&pic)
        .args(["--snapshots", "0.0001,0.0003", "--picture-dir"])
        .arg(&snaps)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("fragments"), "{text}");
    let svg = std::fs::read_to_string(&pic).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(
        svg.matches('Z').count() > 30,
        "every polygon a closed subpath"
    );
    assert!(svg.contains(r#"class="cracks""#), "cracks drawn");
    let n = std::fs::read_dir(&snaps).unwrap().count();
    assert_eq!(n, 2);
}

fn error_of(args: &[&str]) -> String {
    let out = shatter().arg("simulate").args(args).output().unwrap();
    util::error_line(&out, &format!("simulate {args:?}"))
}

#[test]
fn user_mistakes_are_one_line_errors() {
    assert!(error_of(&["--radius", "-3"]).contains("radius"));
    assert!(error_of(&["--v0", "-10"]).contains("v0"));
    assert!(error_of(&["--theta", "0"]).contains("theta"));
    assert!(error_of(&["--theta", "120"]).contains("theta"));
    assert!(error_of(&["--set", "nonsense=1"]).contains("nonsense"));
    assert!(error_of(&["--set", "eps_th=abc"]).contains("eps_th"));
    assert!(error_of(&["--set", "eps_th"]).contains("KEY=VALUE"));
    let e = error_of(&["--radius", "4", "--set", "dt=1e-5"]);
    assert!(
        e.contains("stability bound") && e.contains("--force"),
        "{e}"
    );
}

#[test]
fn forced_huge_time_step_diverges_with_a_reason() {
    let e = error_of(&["--radius", "4", "--set", "dt=1e-5", "--force"]);
    assert!(e.contains("diverged"), "{e}");
}

/// A reader that closes the pipe early (`| head -1`) ends `shatter` quietly: no panic
/// message about a broken pipe.
#[test]
fn a_closed_stdout_pipe_ends_quietly() {
    use std::io::Read;
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_shatter"))
        .args(["simulate", "--radius", "4", "--v0", "300", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes away before the run ends: its output goes to a closed pipe.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let mut nothing = String::new();
    assert_eq!(
        out.stdout.as_slice().read_to_string(&mut nothing).unwrap(),
        0
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.contains("Broken pipe"), "{err}");
}

/// `--threads N` changes no bit of the output (but the two timings).
#[test]
fn threads_change_no_bit_of_the_output() {
    let strip = |mut v: serde_json::Value| {
        let m = v.as_object_mut().unwrap();
        m.remove("wall_seconds");
        m.remove("polygon_steps_per_second");
        v
    };
    let args = [
        "--radius", "5", "--v0", "900", "--theta", "70", "--seed", "4",
    ];
    let one = strip(run_json(&args));
    assert!(one["n_broken"].as_u64().unwrap() > 0, "a run that breaks");
    for n in ["2", "3"] {
        let mut a = args.to_vec();
        a.extend(["--threads", n]);
        assert!(one == strip(run_json(&a)), "--threads {n}");
    }
}
