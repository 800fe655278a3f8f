//! The command line: one file per subcommand (a clap struct and its `run`). The only
//! module that prints for the user.

use std::path::Path;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use shatter::store::Store;

mod export;
mod merge;
mod params;
mod plan;
mod query;
mod refine;
mod report;
mod run;
mod serve;
mod simulate;
mod slurm;
mod status;
mod verify;

/// Exit code of a failed command.
pub const EXIT_FAILURE: u8 = 1;
/// Exit code of a run stopped by SIGINT or SIGTERM.
pub const EXIT_INTERRUPTED: u8 = 130;

/// Fragmentation experiments: a bonded Voronoi-polygon disc hitting a frictionless plate.
#[derive(Debug, Parser)]
#[command(name = "shatter", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one impact and print its observables.
    Simulate(simulate::Args),
    /// Expand a campaign spec and show what would run; changes nothing.
    Plan(plan::Args),
    /// Run the pending jobs of a campaign (resumable).
    Run(run::Args),
    /// Add velocities where a campaign's critical points lie, and run them.
    Refine(refine::Args),
    /// Pending/running/done/failed jobs per campaign.
    Status(status::Args),
    /// Serve a read-only web view of the store: progress, plots, runs.
    Serve(serve::Args),
    /// Run a read-only SQL query on the database.
    Query(query::Args),
    /// Write tables, fits and plots of a campaign.
    Report(report::Args),
    /// Fold shard databases into one, by job key (idempotent).
    Merge(merge::Args),
    /// Write one campaign's jobs and results into a new compact database file.
    Export(export::Args),
    /// Write (and optionally submit) a Slurm job array for a campaign.
    Slurm(slurm::Args),
    /// Re-run a sample of a campaign's done jobs and compare with the store, bit for bit.
    Verify(verify::Args),
    /// List every model parameter: unit, default, allowed range, description.
    Params(params::Args),
}

/// An error that carries its own exit code (e.g. an interrupted run).
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct ExitError {
    /// Exit code to return.
    pub code: u8,
    /// Message to print after `error: `.
    pub message: String,
}

/// Parses the command line, runs it and maps errors to exit codes.
pub fn main() -> ExitCode {
    default_sigpipe();
    let cli = Cli::parse();
    init_tracing();
    let result = match cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Run(a) => run::run(a),
        Command::Refine(a) => refine::run(a),
        Command::Status(a) => status::run(a),
        Command::Serve(a) => serve::run(a),
        Command::Query(a) => query::run(a),
        Command::Report(a) => report::run(a),
        Command::Merge(a) => merge::run(a),
        Command::Export(a) => export::run(a),
        Command::Slurm(a) => slurm::run(a),
        Command::Verify(a) => verify::run(a),
        Command::Params(a) => params::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = e
                .downcast_ref::<ExitError>()
                .map(|x| x.code)
                .unwrap_or(EXIT_FAILURE);
            let message = format!("{e:#}");
            eprintln!("error: {message}");
            if let Some(note) = disk_full_note(&message) {
                eprintln!("{note}");
            }
            ExitCode::from(code)
        }
    }
}

/// A closed pipe on stdout (`shatter query ... | head`) ends the process quietly, as
/// for other Unix tools, instead of a panic on the next print. Every store write is
/// one transaction, so being ended there loses nothing but the run in progress.
fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: restores the default disposition of one signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// `campaign` with the velocities that `shatter refine` added to it in `store`
/// (stored for the spec's velocity axis); as it is when there are none.
pub(crate) fn with_refinements(
    campaign: shatter::campaign::Campaign,
    store: &Store,
) -> anyhow::Result<shatter::campaign::Campaign> {
    use anyhow::Context;
    let axis = shatter::campaign::Axis::of(&campaign.spec.sweep.velocity);
    let refs = store
        .refinements_on(&campaign.spec.name, axis)
        .with_context(|| format!("{}: reading refined velocities", store.path().display()))?;
    if refs.is_empty() {
        return Ok(campaign);
    }
    Ok(campaign.with_refinements(&refs)?)
}

/// The worker pool of `--jobs` and `--threads-per-job` (the default: all cores shared
/// out among jobs of `per_job` threads each), and the simulator each job runs with.
pub(crate) fn pool_and_simulator(
    jobs: Option<u32>,
    threads_per_job: Option<u32>,
) -> (
    shatter::runner::RunConfig,
    impl Fn(&shatter::sim::Params) -> Result<shatter::sim::RunResult, shatter::sim::SimError>
        + Send
        + Sync
        + 'static,
) {
    use shatter::runner::RunConfig;
    let per_job = threads_per_job.map_or(1, |n| n as usize);
    let cfg = RunConfig {
        threads: jobs.map_or_else(
            || (RunConfig::default().threads / per_job).max(1),
            |n| n as usize,
        ),
        threads_per_job: per_job,
        ..RunConfig::default()
    };
    let sim = move |p: &shatter::sim::Params| {
        let opts = shatter::sim::RunOptions {
            threads: per_job,
            ..shatter::sim::RunOptions::default()
        };
        shatter::sim::simulate(p, &opts)
    };
    (cfg, sim)
}

/// Opens `db` read-only for a command that only reads, printing the store's note (an
/// `immutable` fallback) to stderr.
pub(crate) fn open_read_only(db: &Path) -> anyhow::Result<Store> {
    let store = Store::open_read_only(db)?;
    if let Some(note) = store.note() {
        eprintln!("note: {note}");
    }
    Ok(store)
}

/// Refuses, before any work, an output file `path` (named by option `what`) whose
/// folder does not exist or cannot be written.
pub(crate) fn check_output_file(path: &Path, what: &str) -> anyhow::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        anyhow::bail!(
            "{what} {}: the folder {} does not exist",
            path.display(),
            dir.display()
        );
    }
    if path.is_dir() {
        anyhow::bail!("{what} {}: is a folder, not a file", path.display());
    }
    probe_write(dir).map_err(|e| {
        anyhow::anyhow!(
            "{what} {}: cannot write in {}: {e}",
            path.display(),
            dir.display()
        )
    })
}

/// Checks, before any work, that the output folder `dir` (named by option `what`)
/// can be made and written: it is a writable folder, or the nearest folder above it
/// that exists is writable. Creates nothing.
pub(crate) fn prepare_output_dir(dir: &Path, what: &str) -> anyhow::Result<()> {
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!("{what} {}: exists and is not a folder", dir.display());
    }
    let mut above = dir;
    while !above.exists() {
        match above.parent() {
            Some(p) if !p.as_os_str().is_empty() => above = p,
            _ => {
                above = Path::new(".");
                break;
            }
        }
    }
    if !above.is_dir() {
        anyhow::bail!(
            "{what} {}: cannot create the folder: {} is not a folder",
            dir.display(),
            above.display()
        );
    }
    probe_write(above).map_err(|e| {
        anyhow::anyhow!(
            "{what} {}: cannot write in {}: {e}",
            dir.display(),
            above.display()
        )
    })
}

/// Creates and removes a small file in `dir`.
fn probe_write(dir: &Path) -> std::io::Result<()> {
    let probe = dir.join(format!(".shatter-write-probe-{}", std::process::id()));
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)?;
    std::fs::remove_file(&probe)
}

/// What to tell the user after SQLite's "database or disk is full": committed
/// transactions may sit in the `-wal` file, which is part of the database.
fn disk_full_note(message: &str) -> Option<&'static str> {
    message.contains("database or disk is full").then_some(
        "note: the disk is full. Every job reported done is committed, but may be only in \
         the database's `-wal` file (FILE-wal beside FILE): that file is part of the \
         database. Never delete it; copy it together with the database if you move it, or \
         once there is space, fold it in (`sqlite3 FILE 'PRAGMA wal_checkpoint(TRUNCATE)'`, \
         or the next `shatter run` on the database when it ends).",
    )
}

fn init_tracing() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disk_full_names_the_wal_file() {
        let note = disk_full_note("x.sqlite: running demo: database or disk is full").unwrap();
        assert!(note.contains("-wal"), "{note}");
        assert!(
            note.contains("copy it together with the database"),
            "{note}"
        );
        assert!(disk_full_note("x.sqlite: database is locked").is_none());
    }
}
