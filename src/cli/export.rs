//! `shatter export CAMPAIGN --out FILE [--db DB] [--lean]`: one campaign's jobs and
//! results into a new compact database (one file, VACUUMed), to keep in a repository
//! and to `shatter merge` into a working database. Never overwrites a file. `--lean`
//! keeps the break and series rows of only the runs that the report pictures (the
//! lowest seed of each grid point) and a series summary of the others, so that the
//! campaign's report regenerates the same from the smaller file. `--pictured` keeps
//! them for only the runs the report pictures: per (R, theta) the lowest seed at the
//! lowest v0, nearest v_c and at the highest v0.

use std::path::PathBuf;

use anyhow::Context;
use shatter::report::{pictured_runs, FitOptions};
use shatter::store::export::Detail;

/// Arguments of `shatter export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The campaign (its `name`).
    pub campaign: String,
    /// The new database file (must not exist).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// The database to read.
    #[arg(long, default_value = "shatter.sqlite")]
    pub db: PathBuf,
    /// Keep the broken beams and time series of only the lowest seed of each grid
    /// point (the runs `shatter report` pictures); of the other runs keep the
    /// observables, the fragments and a summary of the series (table `lean_runs`).
    /// The campaign's report is the same; `verify` and `simulate --key` recompute
    /// what was left out.
    #[arg(long, conflicts_with = "pictured")]
    pub lean: bool,
    /// Leaner than `--lean`: keep the broken beams and time series of only the runs
    /// whose crack picture and time series `shatter report` draws (per (R, theta) the
    /// lowest seed at the lowest v0, nearest v_c and at the highest v0), and a
    /// summary of the series of the others. The campaign's report is the same.
    #[arg(long)]
    pub pictured: bool,
}

/// Runs `shatter export`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let store = super::open_read_only(&args.db)?;
    let detail = if args.pictured {
        let db = args.db.display().to_string();
        let keys = pictured_runs(store.conn(), &args.campaign, &db, &FitOptions::default())
            .with_context(|| format!("choosing the pictured runs of {}", args.campaign))?;
        Detail::Only(keys)
    } else if args.lean {
        Detail::Lean
    } else {
        Detail::Full
    };
    let e = store.export_campaign(&args.campaign, &args.out, &detail)?;
    println!(
        "wrote {}: campaign {}, {} job(s), {} with results, {} bytes ({} bytes per run)",
        args.out.display(),
        args.campaign,
        e.jobs,
        e.runs,
        e.bytes,
        e.bytes.checked_div(e.runs as u64).unwrap_or(0)
    );
    if e.lean_runs > 0 {
        let kept = if args.pictured {
            "kept for the runs the report pictures"
        } else {
            "kept for the lowest seed of each grid point"
        };
        println!(
            "lean: {} of the {} runs without their break and series rows ({kept})",
            e.lean_runs, e.runs
        );
    }
    Ok(())
}
