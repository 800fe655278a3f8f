//! `shatter verify CAMPAIGN [--db FILE] [--sample N] [--seed S]`: re-runs a
//! deterministic sample of the campaign's done jobs with this binary, compares every
//! stored observable, fragment, break and series sample with the recomputed ones bit
//! for bit, and prints per job `same` or the first field that differs with both
//! values. Exit status 1 when any job differs or fails to rerun. The database is only
//! read; the outcome is appended to the log beside it (`DB.verified.json`), which
//! `shatter report` quotes.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use super::ExitError;
use shatter::runner;
use shatter::sim::MODEL_VERSION;
use shatter::store::Store;
use shatter::verify::{self, JobCheck, Verification, DEFAULT_SAMPLE};

/// Arguments of `shatter verify`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The campaign (its `name`).
    pub campaign: String,
    /// The database (read only).
    #[arg(long, default_value = "shatter.sqlite")]
    pub db: PathBuf,
    /// How many done jobs to re-run, spread over the grid [default: 5].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..), conflicts_with = "all")]
    pub sample: Option<u64>,
    /// Re-run every done job.
    #[arg(long)]
    pub all: bool,
    /// Seed of the sample: another seed, other jobs.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// Do not append the outcome to the verification log.
    #[arg(long)]
    pub no_log: bool,
}

/// Runs `shatter verify`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let db = args.db.display().to_string();
    let store = Store::open_read_only(&args.db)?;
    let done = store
        .done_jobs(&args.campaign)
        .with_context(|| format!("{db}: reading the done jobs"))?;
    if done.is_empty() {
        anyhow::bail!(
            "{db}: campaign `{}` has no done jobs to verify (run it first)",
            args.campaign
        );
    }
    let n = if args.all {
        done.len()
    } else {
        args.sample
            .map_or(DEFAULT_SAMPLE, |n| usize::try_from(n).unwrap_or(usize::MAX))
    };
    let picked: Vec<_> = verify::sample(done.len(), n, args.seed)
        .into_iter()
        .map(|i| &done[i])
        .collect();
    let mut jobs = Vec::with_capacity(picked.len());
    let mut stored = Vec::with_capacity(picked.len());
    for d in &picked {
        jobs.push(store.job(&d.key)?);
        stored.push(
            store
                .stored_run(&d.key)
                .with_context(|| format!("{db}: reading job {}", d.key))?,
        );
    }
    // Results of another model differ by design: say so rather than rerun them and
    // report every one as a mismatch.
    let mut other: Vec<u32> = jobs
        .iter()
        .map(|j| j.model_version)
        .filter(|&v| v != MODEL_VERSION)
        .collect();
    if !other.is_empty() {
        let n = other.len();
        other.sort_unstable();
        other.dedup();
        let versions: Vec<String> = other.iter().map(|v| v.to_string()).collect();
        anyhow::bail!(
            "{db}: {n} of the {} sampled jobs of `{}` were made by model version {}; this binary is model version {MODEL_VERSION}, whose results differ by design (verify them with a binary of that model, or run the campaign again with this one)",
            jobs.len(),
            args.campaign,
            versions.join(", ")
        );
    }
    let code = shatter::code_version();
    println!(
        "verify {}: {} of {} done jobs (sample seed {}) with shatter {code}, model version {MODEL_VERSION}",
        args.campaign,
        picked.len(),
        done.len(),
        args.seed
    );
    let threads = args
        .jobs
        .map_or(runner::RunConfig::default().threads, |t| t as usize);
    let started = Instant::now();
    let params: Vec<_> = jobs.iter().map(|j| j.params.clone()).collect();
    let fresh = runner::rerun(&params, threads)?;
    let seconds = started.elapsed().as_secs_f64();
    let mut checks = Vec::with_capacity(picked.len());
    for (((d, job), st), r) in picked.iter().zip(&jobs).zip(&stored).zip(&fresh) {
        let (result, difference, error) = match r {
            Ok(r) => match verify::first_difference(job, st, r) {
                None => ("same", None, None),
                Some(diff) => ("differs", Some(diff), None),
            },
            Err(e) => ("failed", None, Some(e.clone())),
        };
        let point = format!(
            "{} R={} theta={} v0={} seed={}",
            &d.key[..12],
            d.radius,
            d.theta,
            d.v0,
            d.seed
        );
        match (&difference, &error) {
            (Some(x), _) => println!(
                "{point}: differs at {}: stored {}, recomputed {}",
                x.field, x.stored, x.recomputed
            ),
            (_, Some(e)) => println!("{point}: rerun failed: {e}"),
            _ if st.lean.is_some() => println!(
                "{point}: same (a lean export left out its breaks and series: their count and summary compared)"
            ),
            _ => println!("{point}: same"),
        }
        checks.push(JobCheck {
            key: d.key.clone(),
            radius: d.radius,
            theta: d.theta,
            v0: d.v0,
            seed: d.seed,
            result: result.into(),
            difference,
            error,
        });
    }
    let v = Verification {
        campaign: args.campaign.clone(),
        at: store.now_utc()?,
        code_version: code,
        model_version: MODEL_VERSION,
        sample: n,
        seed: args.seed,
        done_jobs: done.len(),
        jobs: checks,
        seconds,
    };
    let same = v.same();
    let bad = v.jobs.len() - same;
    let logged = if args.no_log {
        String::new()
    } else {
        let path = verify::log_path(&args.db);
        verify::append_log(&path, &v).context("writing the verification log")?;
        format!("; logged in {}", path.display())
    };
    println!(
        "{same} same, {bad} not, of {} jobs in {seconds:.1} s with {threads} thread(s){logged}",
        v.jobs.len()
    );
    if bad > 0 {
        return Err(ExitError {
            code: super::EXIT_FAILURE,
            message: format!(
                "{bad} of {} verified jobs of `{}` do not reproduce the store",
                v.jobs.len(),
                args.campaign
            ),
        }
        .into());
    }
    Ok(())
}
