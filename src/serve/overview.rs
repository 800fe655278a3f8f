//! The overview: every campaign with its job counts, throughput and ETA, its running
//! jobs (host, pid, elapsed time) and its failed jobs (with their errors), as JSON
//! that the overview page polls; and the page itself.
//!
//! Throughput is the number of the campaign's jobs that finished in the last
//! [`WINDOW_S`] seconds over the time they span (from the earliest start among them,
//! or the window's start if later, to now): all workers together, and right from the
//! first finished job of a run. The ETA is the jobs left (pending and running) at
//! that rate; none while no job has finished in the window.

use serde_json::{json, Value};

use super::pages;
use super::reply::Reply;
use super::sources::Sources;
use crate::store::{CampaignCounts, StoreError};

/// The throughput window (s).
pub const WINDOW_S: f64 = 600.0;

/// Most running and most failed jobs listed per campaign (the counts give the rest).
pub const LIST_LIMIT: usize = 50;

/// One campaign's progress: counts, throughput, ETA, running and failed jobs.
pub fn progress_json(store: &Sources, c: &CampaignCounts) -> Result<Value, StoreError> {
    let t = store.throughput(&c.name, WINDOW_S)?;
    let left = c.pending + c.running;
    let rate = t.rate();
    let eta = if left == 0 {
        Some(0.0)
    } else if rate > 0.0 {
        Some(left as f64 / rate)
    } else {
        None
    };
    let running: Vec<Value> = store
        .running_jobs(&c.name, LIST_LIMIT)?
        .into_iter()
        .map(|j| {
            json!({
                "key": j.key, "radius": j.radius, "theta": j.theta, "v0": j.v0,
                "seed": j.seed, "host": j.host, "pid": j.pid,
                "started_at": j.started_at, "elapsed_s": j.elapsed_s,
            })
        })
        .collect();
    let failed: Vec<Value> = store
        .failed_jobs(&c.name, LIST_LIMIT)?
        .into_iter()
        .map(|j| {
            json!({
                "key": j.key, "radius": j.radius, "theta": j.theta, "v0": j.v0,
                "seed": j.seed, "attempts": j.attempts, "error": j.error,
                "finished_at": j.finished_at,
            })
        })
        .collect();
    Ok(json!({
        "name": c.name,
        "description": c.description,
        "total": c.total,
        "pending": c.pending,
        "running": c.running,
        "done": c.done,
        "failed": c.failed,
        "throughput": {
            "window_s": t.window_s,
            "recent_done": t.recent_done,
            "jobs_per_hour": (t.recent_done > 0).then_some(rate * 3600.0),
            "since_last_s": t.since_last_s,
            "mean_wall_s": t.mean_wall_s,
        },
        "eta_s": eta,
        "running_jobs": running,
        "failed_jobs": failed,
    }))
}

/// Every campaign's progress, with the database and the time.
pub fn json(store: &Sources) -> Result<Value, StoreError> {
    let campaigns = store
        .counts()?
        .iter()
        .map(|c| progress_json(store, c))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(json!({
        "db": store.label(),
        "now": store.now_utc()?,
        "campaigns": campaigns,
    }))
}

/// The overview page (filled in by its script from `/api/overview`).
pub fn page() -> Reply {
    Reply::html(pages::layout(
        "shatter: campaigns",
        "overview",
        "",
        r#"<h1>Campaigns</h1>
<p class="meta"><span id="db"></span> · updated <span id="updated">never</span> <span id="conn"></span></p>
<div id="campaigns"><p>Loading...</p></div>"#,
    ))
}
