//! `shatter refine CAMPAIGN`: adaptive refinement of a velocity sweep. Per (R, theta,
//! model point) group and criterion, it locates the critical point on what the
//! database holds, adds `--points` velocities in the bracket around it (or around a
//! criterion not bracketed yet) with all the campaign's seeds (`analysis::refine`),
//! stores them (`refinements`), registers their jobs and runs them; then again, for
//! `--rounds` rounds or until every critical point's error is below `--target-err`.
//! `--plan` only says what the next round would add; `--no-run` adds one round and
//! leaves its jobs pending (for `shatter slurm` or `shatter run`). The campaign's spec
//! comes from the store (`campaigns.spec_json`); the spec file is not read or edited.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{bail, Context};
use serde_json::{Map, Value};

use super::ExitError;
use shatter::campaign::{self, Axis, Campaign, Refinement};
use shatter::refine::{
    finest_spacing, group_states, need, propose, GroupState, Need, RefineOptions,
};
use shatter::refine::{load, load_model_points};
use shatter::refine::{CriticalMethod, FitOptions};
use shatter::runner::{self, Progress};
use shatter::store::campaign_results::{campaign_names, swept_keys};
use shatter::store::{Store, Worker};

/// Arguments of `shatter refine`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The campaign (its `name`), as registered in the database.
    pub campaign: String,
    /// The database.
    #[arg(long, default_value = "shatter.sqlite")]
    pub db: PathBuf,
    /// Rounds of refinement (each: locate, add, run).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub rounds: u32,
    /// New velocities per criterion and (R, theta, model point) group in each round.
    #[arg(long, value_name = "K", default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub points: u32,
    /// Stop once every critical point's bootstrap error is below X cm/s (a criterion
    /// below it gets no more points).
    #[arg(long, value_name = "X", value_parser = positive)]
    pub target_err: Option<f64>,
    /// The criterion to refine: m2nd_peak, m2_m1_peak, mmax_inflection or all.
    #[arg(long, value_name = "NAME", default_value = "all", value_parser = parse_criterion)]
    pub criterion: Criteria,
    /// No new velocity closer than this to another (cm/s).
    #[arg(long, value_name = "CM_S", default_value_t = 2.0, value_parser = positive)]
    pub min_spacing: f64,
    /// Only say what the next round would add; change nothing.
    #[arg(long, conflicts_with = "no_run")]
    pub plan: bool,
    /// Add one round's velocities and register their jobs, without running them (to
    /// run them with `shatter run SPEC` or as a Slurm array with `shatter slurm SPEC`).
    #[arg(long)]
    pub no_run: bool,
    /// Jobs run at the same time (default: the cores divided by --threads-per-job).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// Threads each job splits its force loops over [default: 1].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub threads_per_job: Option<u32>,
}

/// The criteria chosen by `--criterion`.
#[derive(Debug, Clone)]
pub struct Criteria(Vec<CriticalMethod>);

fn parse_criterion(s: &str) -> Result<Criteria, String> {
    if s == "all" {
        return Ok(Criteria(CriticalMethod::ALL.to_vec()));
    }
    CriticalMethod::ALL
        .iter()
        .find(|m| m.name() == s)
        .map(|&m| Criteria(vec![m]))
        .ok_or_else(|| {
            format!("`{s}` is not a criterion: m2nd_peak, m2_m1_peak, mmax_inflection or all")
        })
}

fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("`{s}` is not a positive number of cm/s")),
    }
}

/// One (R, theta, model point) group's state after an analysis.
#[derive(Clone)]
struct Group {
    /// The swept model keys' values.
    point: Map<String, Value>,
    /// The critical points of its (R, theta).
    state: GroupState,
}

/// Runs `shatter refine`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let name = args.campaign.clone();
    let db = args.db.display().to_string();
    if !args.db.exists() {
        bail!("{db}: no such database (`shatter run SPEC` creates it)");
    }
    let mut store = if args.plan {
        super::open_read_only(&args.db)?
    } else {
        Store::open(&args.db)?
    };
    let Some(stored) = store.stored_spec(&name)? else {
        let known = campaign_names(store.conn())?;
        bail!(
            "{db}: no campaign named `{name}` (it has: {})",
            if known.is_empty() {
                "none".to_string()
            } else {
                known.join(", ")
            }
        );
    };
    let base = Campaign::new(stored.file.clone(), stored.spec)
        .with_context(|| format!("{db}: expanding the stored spec of `{name}`"))?;
    if base.model_json != stored.model_json {
        bail!(
            "{db}: campaign `{name}` was registered with model {} but its stored spec expands to {}: register it again with `shatter run {}`",
            stored.model_json,
            base.model_json,
            stored.file
        );
    }
    let axis = Axis::of(&base.spec.sweep.velocity);
    let opts = RefineOptions {
        points: args.points as usize,
        min_spacing: args.min_spacing,
        target_err: args.target_err,
        criteria: args.criterion.0.clone(),
    };
    let fit = FitOptions::default();
    let stop = runner::signals::install().context("installing the signal handlers")?;

    let mut campaign = super::with_refinements(base.clone(), &store)?;
    if !args.plan {
        // Refined jobs of earlier rounds (merged from elsewhere, say) are linked.
        store
            .register(&campaign)
            .with_context(|| format!("{db}: registering `{name}`"))?;
    }
    let first_round = campaign
        .refinements
        .iter()
        .map(|r| r.round)
        .max()
        .unwrap_or(0)
        + 1;
    let before = analyse(&store, &name, &db, &fit)?;
    let mut now = before.clone();
    let mut added_here = 0usize;
    let mut rounds_run = 0;
    for round in first_round..first_round + args.rounds {
        println!("round {round} of `{name}`:");
        let refs = plan_round(&campaign, &now, &opts, axis, round);
        if refs.is_empty() {
            match opts.target_err {
                Some(x) if all_below(&now, &opts, x) => println!(
                    "  every critical point's error is below {x} cm/s: nothing to add"
                ),
                _ => println!(
                    "  nothing to add: the brackets are filled to the minimum spacing ({} cm/s), or too few grid points",
                    opts.min_spacing
                ),
            }
            break;
        }
        let jobs = refs.len() * campaign.spec.sweep.seeds.len();
        println!(
            "  adds {} velocities x {} seed(s) = {jobs} job(s)",
            refs.len(),
            campaign.spec.sweep.seeds.len()
        );
        if args.plan {
            println!("(--plan: nothing written; the rounds after it depend on the new runs)");
            return Ok(());
        }
        store
            .add_refinements(&name, axis, &refs)
            .with_context(|| format!("{db}: storing the refined velocities"))?;
        campaign = super::with_refinements(base.clone(), &store)?;
        store
            .register(&campaign)
            .with_context(|| format!("{db}: registering the refined jobs"))?;
        added_here += jobs;
        rounds_run += 1;
        if args.no_run {
            println!(
                "  registered as pending (--no-run): run them with `shatter run {}` or as an array with `shatter slurm {}`",
                campaign.file, campaign.file
            );
            break;
        }
        store = run_round(store, &campaign, round, &args, &stop, &db)?;
        now = analyse(&store, &name, &db, &fit)?;
    }
    summary(&campaign, &before, &now, added_here, rounds_run);
    Ok(())
}

/// A model point's values and its job keys (`None`: the whole campaign).
type Scope = (Map<String, Value>, Option<Vec<String>>);

/// The critical points of every group of campaign `name`, per model point.
fn analyse(store: &Store, name: &str, db: &str, fit: &FitOptions) -> anyhow::Result<Vec<Group>> {
    let conn = store.conn();
    let swept = swept_keys(conn, name)?;
    let scopes: Vec<Scope> = if swept.is_empty() {
        vec![(Map::new(), None)]
    } else {
        load_model_points(conn, name, &swept)?
            .into_iter()
            .map(|p| (p.values.into_iter().collect(), Some(p.keys)))
            .collect()
    };
    let mut out = Vec::new();
    for (point, keys) in scopes {
        let data = match load(conn, name, db, keys.as_deref()) {
            Ok(d) => d,
            // A model point without finished runs has nothing to refine yet.
            Err(shatter::report::ReportError::NoRuns { .. }) if keys.is_some() => continue,
            Err(e) => return Err(e.into()),
        };
        for state in group_states(&data, fit) {
            out.push(Group {
                point: point.clone(),
                state,
            });
        }
    }
    Ok(out)
}

/// Whether every chosen criterion of every group is located with an error below `x`.
fn all_below(groups: &[Group], opts: &RefineOptions, x: f64) -> bool {
    groups.iter().all(|g| {
        g.state
            .criteria
            .iter()
            .filter(|c| opts.criteria.contains(&c.method))
            .all(|c| c.estimate.as_ref().is_ok_and(|e| e.v0_c_err < x))
    })
}

/// The velocities of round `round`, printing per group and criterion where it stands
/// and what it adds.
fn plan_round(
    campaign: &Campaign,
    groups: &[Group],
    opts: &RefineOptions,
    axis: Axis,
    round: u32,
) -> Vec<Refinement> {
    let mut out = Vec::new();
    for g in groups {
        let (radius, theta) = (g.state.radius, g.state.theta);
        let scale = match axis {
            Axis::V0 => 1.0,
            Axis::Vn => theta.to_radians().sin(),
        };
        let existing = velocities(campaign, radius, theta, &g.point, axis);
        let mut wanted = Vec::new();
        let mut lines = Vec::new();
        for c in &g.state.criteria {
            if !opts.criteria.contains(&c.method) {
                continue;
            }
            let now = describe(c);
            match need(c, opts, scale) {
                Need::Done { .. } => lines.push(format!("{now}: below the target")),
                Need::Cannot => lines.push(format!("{now}: too few grid points to refine")),
                Need::Refine { lo, hi, centre } => {
                    lines.push(now);
                    wanted.push((c.method, lo, hi, centre));
                }
            }
        }
        let new = propose(&existing, &wanted, opts);
        println!("  {}:", group_label(radius, theta, &g.point));
        for (c, line) in g
            .state
            .criteria
            .iter()
            .filter(|c| opts.criteria.contains(&c.method))
            .zip(lines)
        {
            let adds: Vec<String> = new
                .iter()
                .filter(|(_, m)| *m == c.method)
                .map(|(v, _)| v.to_string())
                .collect();
            let adds = if adds.is_empty() {
                String::new()
            } else {
                format!(" -> {} = {}", axis.as_str(), adds.join(", "))
            };
            println!("    {line}{adds}");
        }
        out.extend(new.into_iter().map(|(velocity, m)| Refinement {
            radius,
            theta,
            model_point: g.point.clone(),
            velocity,
            round,
            criterion: m.name().to_string(),
        }));
    }
    out
}

/// The velocities (on `axis`) the campaign has at a group.
fn velocities(
    campaign: &Campaign,
    radius: f64,
    theta: f64,
    point: &Map<String, Value>,
    axis: Axis,
) -> Vec<f64> {
    let mut v: Vec<f64> = campaign
        .jobs
        .iter()
        .filter(|j| j.params.radius == radius && j.params.theta == theta)
        .filter(|j| {
            let p = j.params.to_json();
            point.iter().all(|(k, x)| p.get(k) == Some(x))
        })
        .map(|j| axis.speed(j.params.v0, theta))
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn group_label(radius: f64, theta: f64, point: &Map<String, Value>) -> String {
    let mut s = format!("R = {radius} cm, theta = {theta} deg");
    for (k, v) in point {
        s.push_str(&format!(", {k} = {v}"));
    }
    s
}

/// `m2nd_peak 577 +- 46 cm/s (bracket 400-700, coarse grid)` or why it is missing.
fn describe(c: &shatter::refine::CriterionState) -> String {
    match &c.estimate {
        Ok(p) => {
            let mut flags = Vec::new();
            if p.grid.outside_bracket {
                flags.push("outside the bracket");
            }
            if p.grid.coarse {
                flags.push("coarse grid");
            }
            format!(
                "{} {:.1} +- {:.1} cm/s (bracket {:.0}-{:.0}{}{})",
                c.method.name(),
                p.v0_c,
                p.v0_c_err,
                p.grid.bracket.lo,
                p.grid.bracket.hi,
                if flags.is_empty() { "" } else { ", " },
                flags.join(", ")
            )
        }
        Err(e) => format!("{} not located ({})", c.method.name(), e),
    }
}

/// Runs the jobs of `round` (those still pending), reopening the store after.
fn run_round(
    store: Store,
    campaign: &Campaign,
    round: u32,
    args: &Args,
    stop: &std::sync::atomic::AtomicBool,
    db: &str,
) -> anyhow::Result<Store> {
    let seeds = &campaign.spec.sweep.seeds;
    let order: Vec<usize> = campaign::dispatch_indices(&campaign.jobs, seeds, seeds.len())
        .into_iter()
        .filter(|&i| campaign.jobs[i].round == round)
        .collect();
    let jobs: Vec<&campaign::Job> = order.iter().map(|&i| &campaign.jobs[i]).collect();
    let (cfg, sim) = super::pool_and_simulator(args.jobs, args.threads_per_job);
    let me = Worker::current();
    let mut progress = Progress::new(jobs.len());
    let path = store.path().to_path_buf();
    let s = runner::run(store, &jobs, None, &me, &cfg, sim, &mut progress, stop)
        .with_context(|| format!("{db}: running round {round}"))?;
    progress.finish();
    println!(
        "  ran {} job(s) in {:.1} s: {} done, {} failed",
        s.done + s.failed,
        s.wall_seconds,
        s.done,
        s.failed
    );
    if s.interrupted {
        return Err(ExitError {
            code: super::EXIT_INTERRUPTED,
            message: format!(
                "interrupted: {} in-flight job(s) returned to pending; `shatter run {}` runs the rest",
                s.released, campaign.file
            ),
        }
        .into());
    }
    if s.failed > 0 {
        bail!(
            "{} job(s) of round {round} failed (see `shatter status {}`)",
            s.failed,
            campaign.spec.name
        );
    }
    Ok(Store::open(&path)?)
}

/// The critical points before and after, and the runs against a uniform grid.
fn summary(campaign: &Campaign, before: &[Group], after: &[Group], added: usize, rounds: u32) {
    println!("critical points before -> after ({rounds} round(s) here):");
    let key = |g: &Group| {
        (
            g.state.radius.to_bits(),
            g.state.theta.to_bits(),
            Value::Object(g.point.clone()).to_string(),
        )
    };
    let old: BTreeMap<_, &Group> = before.iter().map(|g| (key(g), g)).collect();
    let axis = Axis::of(&campaign.spec.sweep.velocity);
    let seeds = campaign.spec.sweep.seeds.len();
    let mut uniform = 0usize;
    for g in after {
        let (radius, theta) = (g.state.radius, g.state.theta);
        println!("  {}:", group_label(radius, theta, &g.point));
        let prev = old.get(&key(g));
        let show = |c: Option<&shatter::refine::CriterionState>| match c.map(|c| &c.estimate) {
            Some(Ok(p)) => format!("{:.1} +- {:.1}", p.v0_c, p.v0_c_err),
            Some(Err(_)) => "not located".to_string(),
            None => "-".to_string(),
        };
        let mut spreads = Vec::new();
        for c in &g.state.criteria {
            let p = prev.and_then(|p| p.state.criteria.iter().find(|x| x.method == c.method));
            println!(
                "    {:<16} {} -> {} cm/s",
                c.method.name(),
                show(p),
                show(Some(c))
            );
        }
        for s in [prev.map(|p| &p.state), Some(&g.state)] {
            let v: Vec<f64> = s
                .map(|s| {
                    s.criteria
                        .iter()
                        .filter_map(|c| c.estimate.as_ref().ok().map(|p| p.v0_c))
                        .collect()
                })
                .unwrap_or_default();
            spreads.push(if v.len() == 3 {
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                format!("{:.1}", hi - lo)
            } else {
                "-".into()
            });
        }
        println!(
            "    spread of the three (max - min): {} -> {} cm/s",
            spreads[0], spreads[1]
        );
        let v = velocities(campaign, radius, theta, &g.point, axis);
        if let (Some(d), Some(lo), Some(hi)) = (finest_spacing(&v), v.first(), v.last()) {
            let n = ((hi - lo) / d).round() as usize + 1;
            uniform += n * seeds;
            println!(
                "    grid: {} velocities from {lo} to {hi} cm/s, finest step {d} cm/s; a uniform grid of that step: {n} velocities",
                v.len()
            );
        }
    }
    let refined = campaign.jobs.len() - campaign.spec_jobs();
    println!(
        "jobs: {} of the spec + {refined} refined ({added} added here) = {}; a uniform grid of the same finest step, with {seeds} seed(s): {uniform}",
        campaign.spec_jobs(),
        campaign.jobs.len()
    );
}
