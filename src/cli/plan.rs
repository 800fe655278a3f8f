//! `shatter plan SPEC`: expands the spec and shows what `run` would do: how many jobs,
//! how many the database already has done, pending or failed, and the first rows. It
//! opens the database read-only (if it exists) and writes nothing.

use std::path::PathBuf;

use anyhow::Context;

use super::query::{print_table, Cell};
use shatter::campaign;
use shatter::store::{JobState, WallTimes};

/// Arguments of `shatter plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The campaign spec (TOML, or JSON by extension).
    pub spec: PathBuf,
    /// The database.
    #[arg(long, default_value = "shatter.sqlite")]
    pub db: PathBuf,
    /// How many jobs to list.
    #[arg(long, default_value_t = 10)]
    pub show: usize,
}

/// Runs `shatter plan`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut campaign = campaign::load(&args.spec)?;
    let db = args.db.display().to_string();
    let store = if args.db.exists() {
        let mut store = super::open_read_only(&args.db)?;
        store.check_campaign(&campaign)?;
        // The velocities `shatter refine` added are part of the campaign.
        campaign = super::with_refinements(campaign, &store)?;
        Some(store)
    } else {
        None
    };
    let keys: Vec<String> = campaign.jobs.iter().map(|j| j.key.clone()).collect();
    let (states, walls) = if let Some(store) = store {
        let states = store
            .states(&keys)
            .with_context(|| format!("{db}: reading jobs"))?;
        let walls = store
            .wall_seconds_by_size()
            .with_context(|| format!("{db}: reading wall times"))?;
        (states, walls)
    } else {
        Default::default()
    };
    let count = |s: JobState| states.values().filter(|&&x| x == s).count();
    let spec = &campaign.spec;
    println!(
        "campaign {} ({}): {} jobs{}",
        spec.name,
        campaign.file,
        campaign.jobs.len(),
        if spec.description.is_empty() {
            String::new()
        } else {
            format!(" - {}", spec.description)
        }
    );
    println!(
        "in {db}: {} done, {} pending, {} running, {} failed; {} new",
        count(JobState::Done),
        count(JobState::Pending),
        count(JobState::Running),
        count(JobState::Failed),
        keys.len() - states.len()
    );
    println!("{}", estimate(&campaign.jobs, &states, &walls));
    print_axes(&spec.sweep);
    print_refinements(&campaign);
    let swept: Vec<&str> = spec.sweep.model.iter().map(|a| a.key.as_str()).collect();
    let mut header: Vec<String> = ["key", "radius", "theta", "v0", "vn", "seed"]
        .map(String::from)
        .to_vec();
    header.extend(swept.iter().map(|k| k.to_string()));
    header.push("status".into());
    // New jobs first (what an extended sweep adds), then pending, failed, running and
    // done ones; each group in sweep order.
    let rank = |j: &campaign::Job| match states.get(&j.key) {
        None => 0,
        Some(JobState::Pending) => 1,
        Some(JobState::Failed) => 2,
        Some(JobState::Running) => 3,
        Some(JobState::Done) => 4,
    };
    let mut listed: Vec<&campaign::Job> = campaign.jobs.iter().collect();
    listed.sort_by_key(|j| rank(j));
    let rows: Vec<Vec<Cell>> = listed
        .into_iter()
        .take(args.show)
        .map(|j| {
            let p = &j.params;
            let mut row = vec![
                Cell::Text(j.key[..12].to_string()),
                Cell::Real(p.radius),
                Cell::Real(p.theta),
                Cell::Real(p.v0),
                Cell::Real(p.vn()),
                Cell::Int(p.seed as i64),
            ];
            let all = p.to_json();
            row.extend(swept.iter().map(|k| match all.get(*k) {
                Some(serde_json::Value::Number(n)) if n.is_f64() => {
                    Cell::Real(n.as_f64().unwrap_or(f64::NAN))
                }
                Some(serde_json::Value::Number(n)) => Cell::Int(n.as_i64().unwrap_or(0)),
                Some(serde_json::Value::String(s)) => Cell::Text(s.clone()),
                Some(v) => Cell::Text(v.to_string()),
                None => Cell::Text(String::new()),
            }));
            row.push(Cell::Text(
                states.get(&j.key).map_or("new", |s| s.as_str()).to_string(),
            ));
            row
        })
        .collect();
    if !rows.is_empty() {
        println!();
        let mut out = std::io::stdout().lock();
        print_table(&mut out, &header, &rows)?;
        if campaign.jobs.len() > rows.len() {
            println!("... and {} more", campaign.jobs.len() - rows.len());
        }
    }
    Ok(())
}

/// The estimated time of the jobs still to run, from the mean wall time of the
/// store's done jobs of the same radius and polygon size; a size without any is
/// scaled from the nearest measured one of the same polygon size as (R / R')^3 (the
/// polygon count grows as R^2, the duration of the impact as R), and said so.
fn estimate(
    jobs: &[campaign::Job],
    states: &std::collections::HashMap<String, JobState>,
    walls: &[WallTimes],
) -> String {
    let todo: Vec<&campaign::Job> = jobs
        .iter()
        .filter(|j| !matches!(states.get(&j.key), Some(JobState::Done)))
        .collect();
    if todo.is_empty() {
        return "estimate: nothing left to run".into();
    }
    let (mut seconds, mut scaled, mut unknown) = (0.0, 0usize, 0usize);
    for j in &todo {
        let p = &j.params;
        let same_a: Vec<&WallTimes> = walls
            .iter()
            .filter(|w| w.polygon_size == p.lattice.polygon_size)
            .collect();
        if let Some(w) = same_a.iter().find(|w| w.radius == p.radius) {
            seconds += w.mean_seconds;
        } else if let Some(w) = same_a.iter().min_by(|a, b| {
            (a.radius.ln() - p.radius.ln())
                .abs()
                .total_cmp(&(b.radius.ln() - p.radius.ln()).abs())
        }) {
            seconds += w.mean_seconds * (p.radius / w.radius).powi(3);
            scaled += 1;
        } else {
            unknown += 1;
        }
    }
    let n = todo.len();
    if unknown == n {
        return format!(
            "estimate: {n} job(s) to run; no done job of the same polygon size in the database to estimate from"
        );
    }
    let mut notes = Vec::new();
    if scaled > 0 {
        notes.push(format!(
            "{scaled} scaled as R^3 from the nearest radius measured"
        ));
    }
    if unknown > 0 {
        notes.push(format!("{unknown} without any estimate"));
    }
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    format!(
        "estimate: {n} job(s) to run, about {} of one core, {} with --jobs {cores} (from the mean wall times of done jobs of the same size{})",
        duration(seconds),
        duration(seconds / cores as f64),
        if notes.is_empty() {
            String::new()
        } else {
            format!("; {}", notes.join(", "))
        }
    )
}

/// A duration for people: seconds, minutes or hours.
fn duration(s: f64) -> String {
    if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// One line per axis of the sweep: its name, its number of values and the values.
fn print_axes(sweep: &campaign::Sweep) {
    let list = |xs: Vec<String>| {
        let n = xs.len();
        let shown: Vec<String> = xs.into_iter().take(12).collect();
        let more = if n > shown.len() { ", ..." } else { "" };
        format!("{n}: {}{more}", shown.join(", "))
    };
    let nums = |xs: &[f64]| list(xs.iter().map(|x| x.to_string()).collect());
    let (vname, v) = match &sweep.velocity {
        campaign::Velocity::V0(v) => ("v0", v),
        campaign::Velocity::Vn(v) => ("vn", v),
    };
    println!("axes:");
    println!("  radius  {}", nums(&sweep.radius));
    println!("  theta   {}", nums(&sweep.theta));
    println!("  {vname:<7} {}", nums(v));
    println!(
        "  seeds   {}",
        list(sweep.seeds.iter().map(|s| s.to_string()).collect())
    );
    for a in &sweep.model {
        let shown = a
            .values
            .iter()
            .map(|x| match x {
                serde_json::Value::String(s) => s.clone(),
                other => other.to_string(),
            })
            .collect();
        println!("  {:<7} {} (model)", a.key, list(shown));
    }
}

/// The velocities `shatter refine` added, per (R, theta, model point) and round.
fn print_refinements(campaign: &campaign::Campaign) {
    if campaign.refinements.is_empty() {
        return;
    }
    let axis = campaign::Axis::of(&campaign.spec.sweep.velocity).as_str();
    println!(
        "refined ({} velocities from `shatter refine`, {} jobs with every seed):",
        campaign.refinements.len(),
        campaign.jobs.len() - campaign.spec_jobs()
    );
    let mut lines: Vec<(String, Vec<String>)> = Vec::new();
    for r in &campaign.refinements {
        let mut head = format!("  R = {} cm, theta = {} deg", r.radius, r.theta);
        for (k, v) in &r.model_point {
            head.push_str(&format!(", {k} = {v}"));
        }
        head.push_str(&format!(", round {}: {axis} =", r.round));
        match lines.iter_mut().find(|(h, _)| *h == head) {
            Some((_, vs)) => vs.push(r.velocity.to_string()),
            None => lines.push((head, vec![r.velocity.to_string()])),
        }
    }
    for (head, vs) in lines {
        println!("{head} {}", vs.join(", "));
    }
}
