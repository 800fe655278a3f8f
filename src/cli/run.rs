//! `shatter run SPEC`: registers the campaign, returns stale claims to pending, and runs
//! the pending jobs (of one shard, with `--shard K/N`) on a worker pool. Resumable:
//! kill it at any time and run it again.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;

use super::ExitError;
use shatter::campaign::{self, Shard};
use shatter::runner::{self, Backlog, Progress};
use shatter::store::{JobState, Store, Worker, REGISTER_CHUNK};

/// Arguments of `shatter run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The campaign spec (TOML, or JSON by extension).
    pub spec: PathBuf,
    /// The database.
    #[arg(long, default_value = "shatter.sqlite")]
    pub db: PathBuf,
    /// Jobs run at the same time (default: the cores divided by --threads-per-job).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// Threads each job splits its force loops over; the results are bit for bit the
    /// same for every count [default: 1].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub threads_per_job: Option<u32>,
    /// Run only shard K of N (1 <= K <= N): a partition of the campaign's jobs into N
    /// parts of about equal expected cost.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Run only the jobs of the spec's first N seeds (the others stay pending for a
    /// later run); jobs go out seed by seed anyway, costliest first within a seed.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub seeds: Option<u32>,
    /// Re-run the campaign's failed jobs too.
    #[arg(long)]
    pub retry_failed: bool,
}

/// Runs `shatter run`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let campaign = campaign::load(&args.spec)?;
    let db = args.db.display().to_string();
    let stop = runner::signals::install().context("installing the signal handlers")?;
    let mut store = Store::open(&args.db)?;
    // The velocities `shatter refine` added are part of the campaign.
    let campaign = Arc::new(super::with_refinements(campaign, &store)?);
    tracing::debug!(
        jobs = campaign.jobs.len(),
        seconds = t0.elapsed().as_secs_f64(),
        "expanded"
    );
    let complete = store
        .begin_registration(&campaign)
        .with_context(|| format!("{db}: registering the campaign"))?;
    let me = Worker::current();
    let reclaimed = store
        .reclaim_stale(&me)
        .with_context(|| format!("{db}: reclaiming stale jobs"))?;
    let shard = args.shard.unwrap_or(Shard::ALL);
    let seeds = &campaign.spec.sweep.seeds;
    let order: Vec<usize> = campaign::dispatch_indices(
        &campaign.jobs,
        seeds,
        args.seeds.map_or(seeds.len(), |n| n as usize),
    )
    .into_iter()
    .collect();
    // The shards are balanced by expected cost over the whole campaign.
    let order: Vec<usize> = if shard.count > 1 {
        let of = campaign::campaign_shards(&campaign.jobs, shard.count);
        order
            .into_iter()
            .filter(|&i| of[i] == shard.index)
            .collect()
    } else {
        order
    };
    let jobs: Vec<&campaign::Job> = order.iter().map(|&i| &campaign.jobs[i]).collect();

    // Registration: the jobs to run first, in dispatch order, then the campaign's
    // others (other shards and seeds). A small campaign is registered before the
    // first job; a large one after its first chunk, the rest while the workers run.
    let mut to_register: Vec<usize> = Vec::new();
    if !complete {
        let mut chosen = vec![false; campaign.jobs.len()];
        for &i in &order {
            chosen[i] = true;
        }
        to_register.extend(&order);
        to_register.extend((0..campaign.jobs.len()).filter(|&i| !chosen[i]));
    }
    let now = if to_register.len() <= 40 * REGISTER_CHUNK {
        to_register.len()
    } else {
        4 * REGISTER_CHUNK
    };
    let mut new = 0;
    for chunk in to_register[..now].chunks(REGISTER_CHUNK) {
        new += store
            .register_jobs(&campaign, chunk)
            .with_context(|| format!("{db}: registering the campaign"))?;
    }
    let later = to_register.len() - now;
    tracing::debug!(
        now,
        later,
        seconds = t0.elapsed().as_secs_f64(),
        "registered"
    );
    let backlog = (later > 0).then(|| Backlog {
        campaign: Arc::clone(&campaign),
        order: to_register[now..].to_vec(),
        registered: now.min(jobs.len()),
    });

    let keys: Vec<String> = jobs.iter().map(|j| j.key.clone()).collect();
    let retried = if args.retry_failed {
        store
            .retry_failed(&keys)
            .with_context(|| format!("{db}: re-queuing failed jobs"))?
    } else {
        0
    };
    drop(keys);
    // Jobs not linked yet count as to run (they are new, or pending, or done for
    // another campaign: then the claim skips them).
    let states = store.campaign_states(&campaign.spec.name)?;
    let (mut done, mut failed, mut running) = (0, 0, 0);
    for j in &jobs {
        match states.get(&j.key) {
            Some(JobState::Done) => done += 1,
            Some(JobState::Failed) => failed += 1,
            Some(JobState::Running) => running += 1,
            _ => {}
        }
    }
    let pending = jobs.len() - done - failed - running;
    drop(states);
    tracing::debug!(seconds = t0.elapsed().as_secs_f64(), "counted");
    let name = &campaign.spec.name;
    let mut subset = Vec::new();
    if let Some(n) = args.seeds.filter(|&n| (n as usize) < seeds.len()) {
        subset.push(format!("first {n} of {} seeds", seeds.len()));
    }
    if shard.count > 1 {
        subset.push(format!("shard {shard}"));
    }
    let shard_note = if subset.is_empty() {
        String::new()
    } else {
        format!(
            " ({}: {} of {})",
            subset.join(", "),
            jobs.len(),
            campaign.jobs.len()
        )
    };
    let registering = if later > 0 {
        format!(" (registering {later} more while running)")
    } else {
        String::new()
    };
    println!(
        "campaign {name}: {} jobs{shard_note}, {new} new{registering}; {done} done, {pending} to run, {failed} failed{}",
        jobs.len(),
        if failed > 0 { " (use --retry-failed to re-run them)" } else { "" }
    );
    if reclaimed > 0 {
        println!("returned {reclaimed} stale running job(s) to pending");
    }
    if retried > 0 {
        println!("re-queued {retried} failed job(s)");
    }

    let (cfg, sim) = super::pool_and_simulator(args.jobs, args.threads_per_job);
    let per_job = cfg.threads_per_job;
    let mut progress = Progress::new(pending);
    let summary = runner::run(store, &jobs, backlog, &me, &cfg, sim, &mut progress, &stop)
        .with_context(|| format!("{db}: running {name}"))?;
    progress.finish();

    let s = &summary;
    let overhead = if s.sim_seconds > 0.0 {
        format!(
            " ({:.2} % of simulation time)",
            100.0 * (s.write_seconds + s.claim_seconds) / s.sim_seconds
        )
    } else {
        String::new()
    };
    println!(
        "{} done, {} failed{} in {:.1} s with {} thread(s){}; simulation {:.1} s, store {:.3} s writing + {:.3} s claiming{overhead}",
        s.done,
        s.failed,
        if s.lost > 0 { format!(", {} lost to another process", s.lost) } else { String::new() },
        s.wall_seconds,
        cfg.threads,
        if per_job > 1 { format!(" x {per_job} per job") } else { String::new() },
        s.sim_seconds,
        s.write_seconds,
        s.claim_seconds,
    );
    if s.interrupted {
        return Err(ExitError {
            code: super::EXIT_INTERRUPTED,
            message: format!(
                "interrupted: {} in-flight job(s) returned to pending; run again to resume",
                s.released
            ),
        }
        .into());
    }
    if s.failed > 0 {
        anyhow::bail!(
            "{} job(s) failed (see `shatter status {name}`; `--retry-failed` re-runs them)",
            s.failed
        );
    }
    Ok(())
}
