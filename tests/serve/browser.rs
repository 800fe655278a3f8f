//! A real browser: headless Chromium loads the overview and a campaign page while a
//! small campaign runs, and the rendered DOM must show the done count go up without
//! a reload (a mark set on the page's `window` must survive); a screenshot of each
//! page is saved (`$SHATTER_SCREENSHOT_DIR`, or `serve-screenshots/` under Cargo's
//! temp dir for integration tests).
//!
//! Without Chromium the test is skipped with a printed reason, but under `CI=true`
//! (which `.ci/run` sets, after installing Debian's `chromium`) it fails.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Child, Stdio};

use serde_json::Value;

use super::cdp::{find_chromium, Browser, Page};
use super::util::{bin, ok, spec, wait_for, Serve};

/// The done count the page shows, from the DOM (`None` until it is drawn).
fn shown_done(page: &mut Page, selector: &str) -> Option<i64> {
    let v = page.eval(&format!(
        "(() => {{ const e = document.querySelector('{selector}'); \
         return e ? Number(e.textContent) : null; }})()"
    ));
    v.as_i64()
}

fn start_run(dir: &std::path::Path, seeds: &str) -> Child {
    bin()
        .args([
            "run",
            "watch.toml",
            "--db",
            "w.sqlite",
            "--jobs",
            "1",
            "--seeds",
            seeds,
        ])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start shatter run")
}

/// Waits until the page shows more than `from` done jobs, without a reload.
fn sees_done_rise(page: &mut Page, selector: &str, from: i64) -> i64 {
    page.eval("window.__shatterMark = 'not reloaded'; true");
    let now = wait_for(180, &format!("{selector} to rise above {from}"), || {
        shown_done(page, selector).filter(|&n| n > from)
    });
    assert_eq!(
        page.eval("window.__shatterMark || null"),
        Value::from("not reloaded"),
        "the page was reloaded"
    );
    now
}

fn screenshot_dir() -> PathBuf {
    std::env::var_os("SHATTER_SCREENSHOT_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("serve-screenshots"))
}

#[test]
fn chromium_sees_a_running_campaign_progress() {
    let Some(chromium) = find_chromium() else {
        if std::env::var("CI").as_deref() == Ok("true") {
            panic!(
                "CI=true but no chromium on the PATH: install Debian's `chromium` \
                 (.ci/run does) or set SHATTER_CHROMIUM"
            );
        }
        // Straight to the process's stderr, past the test harness's capture, so that
        // the skip shows in `cargo test`'s output.
        let _ = writeln!(
            std::io::stderr(),
            "skipped chromium_sees_a_running_campaign_progress: no chromium on the PATH \
             (install Debian's `chromium` or set SHATTER_CHROMIUM; under CI=true this fails)"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // R = 4 cm, 6 velocities, 2 angles, 3 seeds: 36 jobs of about 0.1 s; one seed
    // (12 jobs) before the pages load, one more seed while each page watches.
    std::fs::write(
        dir.path().join("watch.toml"),
        spec(
            "watch",
            4.0,
            &[200.0, 300.0, 400.0, 550.0, 750.0, 1000.0],
            3,
        ),
    )
    .unwrap();
    ok(
        dir.path(),
        &["run", "watch.toml", "--db", "w.sqlite", "--seeds", "1"],
    );
    let server = Serve::start(dir.path(), "w.sqlite");
    let base = format!("http://127.0.0.1:{}", server.port);
    let browser = Browser::start(&chromium, &dir.path().join("profile"));
    let mut page = browser.page();
    let shots = screenshot_dir();
    std::fs::create_dir_all(&shots).unwrap();

    // The overview.
    let cell = r#"section[data-campaign="watch"] td.done"#;
    page.navigate(&format!("{base}/"));
    wait_for(60, "the overview to show 12 done", || {
        (shown_done(&mut page, cell) == Some(12)).then_some(())
    });
    let mut run = start_run(dir.path(), "2");
    let seen = sees_done_rise(&mut page, cell, 12);
    assert!(seen <= 24, "{seen}");
    let total = page
        .eval(r#"document.querySelector('section[data-campaign="watch"] td.total').textContent"#);
    assert_eq!(total, "36");
    let png = page.screenshot();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    std::fs::write(shots.join("serve-overview.png"), &png).unwrap();
    assert!(run.wait().unwrap().success());

    // The campaign page: its progress, plots, estimates and grid, redrawn as runs land.
    let cell = "#progress td.done";
    page.navigate(&format!("{base}/campaign/watch"));
    wait_for(60, "the campaign page to show 24 done", || {
        (shown_done(&mut page, cell) == Some(24)).then_some(())
    });
    wait_for(60, "the five observable plots", || {
        let n = page.eval("document.querySelectorAll('#plots figure svg').length");
        (n == 5).then_some(())
    });
    let run_links = |page: &mut Page| {
        page.eval("document.querySelectorAll('#grid a.st-done').length")
            .as_i64()
            .unwrap()
    };
    wait_for(60, "the grid to link 24 done runs", || {
        (run_links(&mut page) == 24).then_some(())
    });
    let mut run = start_run(dir.path(), "3");
    sees_done_rise(&mut page, cell, 24);
    assert!(run.wait().unwrap().success());
    wait_for(60, "the campaign page to show 36 done", || {
        (shown_done(&mut page, cell) == Some(36)).then_some(())
    });
    wait_for(60, "the grid to link 36 done runs", || {
        (run_links(&mut page) == 36).then_some(())
    });
    assert_eq!(
        page.eval("window.__shatterMark || null"),
        Value::from("not reloaded")
    );
    let estimates = page.eval("document.querySelectorAll('#critical td.v0c').length");
    assert_eq!(estimates, 6, "three criteria at two angles");
    let histograms = page.eval("document.querySelectorAll('#histograms figure').length");
    assert_eq!(histograms, 2);
    let png = page.screenshot();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    std::fs::write(shots.join("serve-campaign.png"), &png).unwrap();
    println!("screenshots in {}", shots.display());
    let _ = page.call("Browser.close", serde_json::json!({}));
    drop(browser);
    drop(server);
}
