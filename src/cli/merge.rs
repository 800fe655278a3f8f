//! `shatter merge SHARD.sqlite... --into FILE`: folds shard databases (from
//! `shatter run --shard K/N`, e.g. the tasks of `shatter slurm`) into one, by job key.
//! Idempotent: merging a shard again changes nothing. Every shard is checked on its
//! own (versions, integrity, row counts) before the target is opened or created, so a
//! damaged or mistyped shard leaves no new target behind. Each shard is then one
//! transaction; a shard refused at that point (a conflict with the target) stops the
//! merge with its name, after the shards before it were merged.

use std::path::PathBuf;

use shatter::store::merge::{MergeError, ShardMerge};
use shatter::store::Store;

/// Arguments of `shatter merge`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The shard databases.
    #[arg(required = true, value_name = "SHARD.sqlite")]
    pub shards: Vec<PathBuf>,
    /// The database to merge into (created if missing).
    #[arg(long, value_name = "FILE")]
    pub into: PathBuf,
}

/// Runs `shatter merge`.
pub fn run(args: Args) -> anyhow::Result<()> {
    // Before creating the target: a mistyped or damaged shard leaves nothing behind.
    if let Some(missing) = args.shards.iter().find(|p| !p.is_file()) {
        return Err(MergeError::Missing(missing.display().to_string()).into());
    }
    for shard in &args.shards {
        Store::check_shard(shard)?;
    }
    let into = args.into.display().to_string();
    let mut store = Store::open(&args.into)?;
    let mut total = ShardMerge::default();
    for shard in &args.shards {
        let m = store.merge_shard(shard)?;
        println!("{}: {}", shard.display(), describe(&m));
        total.add(&m);
    }
    println!(
        "merged {} shard(s) into {into}: {}",
        args.shards.len(),
        describe(&total)
    );
    Ok(())
}

/// One line of counts.
fn describe(m: &ShardMerge) -> String {
    let mut s = format!(
        "{} done job(s) added, {} already present, {} skipped (not done in the shard)",
        m.done_added, m.already_present, m.skipped
    );
    if m.registered > 0 {
        s.push_str(&format!(", {} of them registered as new", m.registered));
    }
    if m.lean_added > 0 {
        s.push_str(&format!(
            "; {} of the added runs from a lean export (break and series rows left out on purpose)",
            m.lean_added
        ));
    }
    if m.campaigns_added > 0 {
        s.push_str(&format!("; {} campaign(s) added", m.campaigns_added));
    }
    s
}
