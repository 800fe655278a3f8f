//! Integration test of `simulate --vtk`: the frames are read back by an independent
//! reader (Python's meshio, `tests/frames/check_frames.py`) and agree with `--json`
//! (cell counts, fragment fields, break times, frame times); `--json` is the same with
//! and without `--vtk`. Without meshio the check is skipped with a reason, except
//! under `CI=true`, where it fails.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

#[path = "cli/util.rs"]
mod util;

use util::Dir;

/// Whether meshio can be imported; in CI (`CI=true`) it must be.
fn have_meshio() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import meshio"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("CI=true but python3 cannot import meshio (.ci/run installs it)");
        }
        eprintln!("skipping: python3 cannot import meshio (python3 -m pip install meshio)");
    }
    ok
}

#[test]
fn vtk_frames_read_back_with_meshio_and_leave_the_json_alone() {
    let d = Dir::new();
    let run = [
        "simulate", "--radius", "4", "--v0", "900", "--seed", "3", "--json",
    ];
    let plain = d.ok(&run);
    let mut with_vtk = run.to_vec();
    with_vtk.extend(["--vtk", "frames", "--vtk-every", "40"]);
    let framed = d.ok(&with_vtk);
    // Not one simulated bit changes (the timings aside).
    let raw = |s: &str| {
        let mut v: Value = serde_json::from_str(s).unwrap();
        let m = v.as_object_mut().unwrap();
        m.remove("wall_seconds");
        m.remove("polygon_steps_per_second");
        serde_json::to_string(&v).unwrap()
    };
    assert_eq!(raw(&plain), raw(&framed));
    d.write("run.json", &framed);
    let v: Value = serde_json::from_str(&framed).unwrap();
    assert!(
        v["n_fragments"].as_u64().unwrap() > 3,
        "a run that breaks up"
    );
    for f in [
        "frames/run.pvd",
        "frames/plate.vtu",
        "frames/run.xyz",
        "frames/disc_000000.vtu",
    ] {
        assert!(d.path(f).exists(), "{f}");
    }
    if !have_meshio() {
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/frames/check_frames.py");
    let out = Command::new("python3")
        .arg(&script)
        .args([d.path("frames"), d.path("run.json")])
        .arg("40")
        .args(["--svg", &d.path("frames.svg").display().to_string()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for check in ["pvd:", "cells:", "fields:", "beams:", "xyz:", "drew frames"] {
        assert!(stdout.contains(check), "{stdout}");
    }
    let svg = std::fs::read_to_string(d.path("frames.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.matches("<path fill=").count() > 4);
}
