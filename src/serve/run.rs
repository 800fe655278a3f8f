//! The run page: one job's parameters, status and provenance, its observables, its
//! largest fragments, its time series (drawn by the page's script from
//! `/api/run/KEY`) and its crack picture. The picture is drawn from the store: the
//! disc follows from the stored parameters (and seed), the broken beams are stored;
//! nothing is simulated again.

use serde_json::{json, Map, Value};

use super::estimates::crack_picture;
use super::failure::{resolve, Failure};
use super::pages::{esc, layout};
use super::reply::Reply;
use super::sources::Sources;
use crate::sim::Break;
use crate::store::read::{LookupError, StoredJob, StoredRun};
use crate::store::Store;

/// Fragments listed on the page (largest first).
pub const FRAGMENTS_SHOWN: usize = 20;

/// The job of `prefix` with everything stored of it, from the database where it has
/// got furthest.
fn load<'a>(
    sources: &'a Sources,
    prefix: &str,
    json: bool,
) -> Result<(&'a Store, StoredJob, StoredRun), Failure> {
    let key = resolve(sources, prefix, json)?;
    let Some(store) = sources.store_of(&key)? else {
        return Err(Failure::Reply(Reply::error(
            404,
            &format!("no job key starts with `{prefix}`"),
            json,
        )));
    };
    let job = store.job(&key).map_err(|e| match e {
        LookupError::Store(e) => Failure::Store(e),
        e => Failure::Reply(Reply::error(500, &e.to_string(), json)),
    })?;
    let run = store.stored_run(&key)?;
    Ok((store, job, run))
}

/// One number or text of a stored row for a table cell.
fn cell(v: &Value) -> String {
    match v {
        Value::Null => "–".into(),
        Value::String(s) => s.clone(),
        v => v.to_string(),
    }
}

/// A two-column table of `map`.
fn table(map: &Map<String, Value>) -> String {
    let mut out = String::from("<table class=\"kv\">\n");
    for (k, v) in map {
        out.push_str(&format!(
            "<tr><th>{}</th><td>{}</td></tr>\n",
            esc(k),
            esc(&cell(v))
        ));
    }
    out.push_str("</table>\n");
    out
}

/// The broken beams of a stored run.
fn breaks(run: &StoredRun) -> Vec<Break> {
    let int = |m: &Map<String, Value>, k: &str| m.get(k).and_then(Value::as_u64).unwrap_or(0);
    run.breaks
        .iter()
        .map(|b| Break {
            beam: int(b, "beam") as u32,
            i: int(b, "i") as u32,
            j: int(b, "j") as u32,
            t: b.get("t").and_then(Value::as_f64).unwrap_or(f64::NAN),
            step: int(b, "step"),
        })
        .collect()
}

/// The crack picture of a finished run, or why there is none.
fn picture(job: &StoredJob, run: &StoredRun) -> Result<String, String> {
    let Some(n) = run.run.get("n_polygons").and_then(Value::as_i64) else {
        return Err(format!(
            "job {} has no results yet ({})",
            job.key, job.status
        ));
    };
    if run.lean.is_some() {
        return Err(format!(
            "a lean export left out the broken beams of job {} (`shatter simulate --key {} --picture crack.svg` recomputes them)",
            job.key,
            &job.key[..12.min(job.key.len())]
        ));
    }
    crack_picture(&job.params, n, &breaks(run))
}

/// Everything stored of one job, JSON: parameters, status, provenance, observables,
/// fragments, time series (as columns), the number of broken beams stored, and for a
/// run that a lean export wrote without its breaks and series, its `lean_runs` summary.
pub fn json(sources: &Sources, prefix: &str) -> Result<Reply, Failure> {
    let (store, job, run) = load(sources, prefix, true)?;
    let prov = store.job_provenance(&job.key)?.unwrap_or_default();
    let mut series: Map<String, Value> = Map::new();
    for name in ["t", "plate_force", "e_kinetic", "n_broken"] {
        let col: Vec<Value> = run
            .series
            .iter()
            .map(|row| row.get(name).cloned().unwrap_or(Value::Null))
            .collect();
        series.insert(name.into(), Value::Array(col));
    }
    Ok(Reply::json(&json!({
        "key": job.key,
        "status": job.status,
        "model_version": job.model_version,
        "code_version": job.code_version,
        "campaigns": prov.campaigns,
        "database": store.path().display().to_string(),
        "provenance": {
            "attempts": prov.attempts, "error": prov.error, "host": prov.host,
            "pid": prov.pid, "started_at": prov.started_at,
            "finished_at": prov.finished_at, "wall_seconds": prov.wall_seconds,
        },
        "params": serde_json::to_value(&job.params).unwrap_or(Value::Null),
        "run": if run.run.is_empty() { Value::Null } else { Value::Object(run.run.clone()) },
        "fragments": run.fragments,
        "series": series,
        "broken_beams": run.breaks.len(),
        // A run that a lean export wrote without its breaks and series: the summary.
        "lean": run.lean,
    })))
}

/// The crack picture of a finished run, SVG (404 before it has results).
pub fn crack(sources: &Sources, prefix: &str) -> Result<Reply, Failure> {
    let (_, job, run) = load(sources, prefix, false)?;
    if run.run.is_empty() {
        return Err(Failure::Reply(Reply::error(
            404,
            &format!("job {} has no results yet ({})", job.key, job.status),
            false,
        )));
    }
    picture(&job, &run)
        .map(Reply::svg)
        .map_err(|why| Failure::Reply(Reply::error(500, &why, false)))
}

/// The run page (404 for an unknown key, 400 for an ambiguous prefix).
pub fn page(sources: &Sources, prefix: &str) -> Result<Reply, Failure> {
    let (store, job, run) = load(sources, prefix, false)?;
    let prov = store.job_provenance(&job.key)?.unwrap_or_default();
    let key = esc(&job.key);
    let p = &job.params;
    let mut body = String::new();
    let campaigns: Vec<String> = prov
        .campaigns
        .iter()
        .map(|c| format!("<a href=\"/campaign/{0}\">{0}</a>", esc(c)))
        .collect();
    body.push_str(&format!(
        "<p class=\"crumbs\"><a href=\"/\">campaigns</a> / {} / run</p>\n\
         <h1>Run R = {} cm, θ = {}°, v0 = {} cm/s, seed {}</h1>\n\
         <p class=\"meta\">job <code>{key}</code> · <span id=\"status\" class=\"st-{st}\">{st}</span></p>\n",
        campaigns.join(", "),
        p.radius,
        p.theta,
        p.v0,
        p.seed,
        st = esc(&job.status),
    ));
    let mut prov_map = Map::new();
    let opt = |v: Option<String>| v.map_or(Value::Null, Value::String);
    prov_map.insert("status".into(), Value::String(job.status.clone()));
    prov_map.insert("attempts".into(), json!(prov.attempts));
    prov_map.insert("host".into(), opt(prov.host.clone()));
    prov_map.insert("pid".into(), json!(prov.pid));
    prov_map.insert("started_at".into(), opt(prov.started_at.clone()));
    prov_map.insert("finished_at".into(), opt(prov.finished_at.clone()));
    prov_map.insert("wall_seconds".into(), json!(prov.wall_seconds));
    prov_map.insert("code_version".into(), opt(job.code_version.clone()));
    prov_map.insert("model_version".into(), json!(job.model_version));
    prov_map.insert(
        "database".into(),
        Value::String(store.path().display().to_string()),
    );
    if let Some(e) = &prov.error {
        prov_map.insert("error".into(), Value::String(e.clone()));
    }
    let params = match serde_json::to_value(p) {
        Ok(Value::Object(m)) => m,
        _ => Map::new(),
    };
    body.push_str("<div class=\"cols\">\n<div>\n<h2>Parameters</h2>\n");
    body.push_str(&table(&params));
    body.push_str("</div>\n<div>\n<h2>Job</h2>\n");
    body.push_str(&table(&prov_map));
    if run.run.is_empty() {
        body.push_str(
            "<p class=\"note\">No results yet: this page reloads when the job's status changes.</p>\n",
        );
        body.push_str("</div>\n</div>\n");
    } else {
        body.push_str("<h2>Observables</h2>\n");
        body.push_str(&table(&run.run));
        body.push_str("</div>\n<div>\n<h2>Crack picture</h2>\n");
        match picture(&job, &run) {
            Ok(svg) => body.push_str(&format!(
                "<div class=\"crack\">{svg}</div>\n<p class=\"note\">The disc reassembled: every \
                 polygon at its initial place, coloured by the fragment it ends in (grey: the \
                 largest), the broken beams drawn black; rebuilt from the stored parameters and \
                 broken beams (<a href=\"/run/{key}/crack.svg\">SVG</a>).</p>\n"
            )),
            Err(why) => body.push_str(&format!(
                "<p class=\"note\">No crack picture: {}</p>\n",
                esc(&why)
            )),
        }
        body.push_str(
            "</div>\n</div>\n<h2>Time series</h2>\n<div id=\"series\" class=\"plots\"></div>\n",
        );
        body.push_str(&format!(
            "<h2>Largest fragments</h2>\n<p class=\"meta\">{} of {} fragments</p>\n\
             <table class=\"grid\"><tr><th>#</th><th>mass (g)</th><th>polygons</th><th>x (cm)</th>\
             <th>y (cm)</th><th>v_x (cm/s)</th><th>v_y (cm/s)</th></tr>\n",
            run.fragments.len().min(FRAGMENTS_SHOWN),
            run.fragments.len()
        ));
        for (i, f) in run.fragments.iter().take(FRAGMENTS_SHOWN).enumerate() {
            let c = |k: &str| esc(&f.get(k).map_or_else(String::new, cell));
            body.push_str(&format!(
                "<tr><td>{i}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                c("mass"),
                c("n_polygons"),
                c("x"),
                c("y"),
                c("vx"),
                c("vy")
            ));
        }
        body.push_str("</table>\n");
    }
    Ok(Reply::html(layout(
        &format!("shatter: run {}", &job.key[..job.key.len().min(12)]),
        "run",
        &job.key,
        &body,
    )))
}
