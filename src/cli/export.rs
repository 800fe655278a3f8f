//! `shatter export CAMPAIGN --out FILE [--db DB]`: one campaign's jobs and results
//! into a new compact database (one file, VACUUMed), to keep in a repository and to
//! `shatter merge` into a working database. Never overwrites a file.

use std::path::PathBuf;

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
}

/// Runs `shatter export`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let store = super::open_read_only(&args.db)?;
    let e = store.export_campaign(&args.campaign, &args.out)?;
    println!(
        "wrote {}: campaign {}, {} job(s), {} with results, {} bytes ({} bytes per run)",
        args.out.display(),
        args.campaign,
        e.jobs,
        e.runs,
        e.bytes,
        e.bytes.checked_div(e.runs as u64).unwrap_or(0)
    );
    Ok(())
}
