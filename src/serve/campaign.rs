//! The campaign page: its progress (as on the overview), the report's main plots
//! (m_max, m_2nd, M2/M1, N_f and d against v0 or v_n, the mass histogram) drawn by
//! the page's script from the current data, the current critical-point estimates
//! with their errors, and the table of grid points with a link to every run. The
//! page polls the progress and fetches the data again when the counts change.

use std::collections::BTreeMap;

use serde_json::{json, Value};

use super::estimates::{group_estimates, Stat};
use super::failure::{known_campaign, Failure};
use super::overview::progress_json;
use super::pages::{esc, layout};
use super::reply::Reply;
use super::sources::Sources;

fn stat(s: &Stat) -> Value {
    json!([s.mean, s.se])
}

/// The campaign's page (404 for an unknown campaign).
pub fn page(store: &Sources, name: &str) -> Result<Reply, Failure> {
    known_campaign(store, name, false)?;
    let body = format!(
        r#"<p class="crumbs"><a href="/">campaigns</a> / {n}</p>
<h1>Campaign {n}</h1>
<p class="meta" id="description"></p>
<div id="progress"><p>Loading...</p></div>
<h2>Observables</h2>
<p class="controls">against <label><input type="radio" name="axis" value="v0" checked> v0</label>
<label><input type="radio" name="axis" value="vn"> v_n = v0 sin θ</label>
· <label><input type="checkbox" id="xlog"> log x</label></p>
<div id="plots" class="plots"></div>
<h2>Fragment-mass histogram</h2>
<div id="histograms" class="plots"></div>
<h2>Critical point</h2>
<div id="critical"></div>
<h2>Grid points</h2>
<div id="grid"></div>"#,
        n = esc(name)
    );
    Ok(Reply::html(layout(
        &format!("shatter: {name}"),
        "campaign",
        name,
        &body,
    )))
}

/// The campaign's progress, JSON (404 for an unknown campaign).
pub fn progress(store: &Sources, name: &str) -> Result<Reply, Failure> {
    known_campaign(store, name, true)?;
    let counts = store.counts()?;
    let Some(c) = counts.iter().find(|c| c.name == name) else {
        return Err(Failure::Reply(Reply::error(
            404,
            &format!("no campaign named `{name}`"),
            true,
        )));
    };
    Ok(Reply::json(&progress_json(store, c)?))
}

/// The campaign's plot data, estimates and grid table, JSON (404 for an unknown
/// campaign).
pub fn data(store: &Sources, name: &str) -> Result<Reply, Failure> {
    known_campaign(store, name, true)?;
    let runs = store.campaign_runs(name)?;
    let masses: BTreeMap<String, Vec<f64>> = store.campaign_masses(name)?;
    let groups: Vec<Value> = group_estimates(&runs, |k| masses.get(k).map(Vec::as_slice))
        .iter()
        .map(|g| {
            let points: Vec<Value> = g
                .points
                .iter()
                .map(|p| {
                    json!({
                        "v0": p.v0, "vn": p.vn, "runs": p.runs,
                        "m_max": stat(&p.m_max), "m_2nd": stat(&p.m_2nd),
                        "m_avg": stat(&p.m_avg), "n_fragments": stat(&p.n_fragments),
                        "damage": stat(&p.damage),
                    })
                })
                .collect();
            let critical: Vec<Value> = g
                .critical
                .iter()
                .map(|c| match &c.value {
                    Ok([v0, v0e, vn, vne]) => json!({
                        "method": c.method, "v0_c": v0, "v0_c_err": v0e,
                        "vn_c": vn, "vn_c_err": vne, "note": null,
                    }),
                    Err(why) => json!({
                        "method": c.method, "v0_c": null, "v0_c_err": null,
                        "vn_c": null, "vn_c_err": null, "note": why,
                    }),
                })
                .collect();
            let histograms: Vec<Value> = g
                .histograms
                .iter()
                .map(|h| {
                    let bins: Vec<Value> = h
                        .bins
                        .iter()
                        .map(|b| json!([b.center, b.density, b.count]))
                        .collect();
                    json!({ "v0": h.v0, "runs": h.runs, "bins": bins })
                })
                .collect();
            json!({
                "radius": g.radius, "theta": g.theta, "unit_mass": g.unit_mass,
                "points": points, "critical": critical, "histograms": histograms,
            })
        })
        .collect();
    let jobs = store.campaign_jobs(name)?;
    let grid: Vec<Value> = jobs
        .chunk_by(|a, b| a.radius == b.radius && a.theta == b.theta && a.v0 == b.v0)
        .map(|at| {
            let seeds: Vec<Value> = at
                .iter()
                .map(|j| json!({ "seed": j.seed, "key": j.key, "status": j.status }))
                .collect();
            json!({
                "radius": at[0].radius, "theta": at[0].theta, "v0": at[0].v0,
                "vn": at[0].vn, "jobs": seeds,
            })
        })
        .collect();
    Ok(Reply::json(&json!({
        "name": name,
        "runs": runs.len(),
        "groups": groups,
        "grid": grid,
    })))
}
