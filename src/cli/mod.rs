//! The command line: one file per subcommand (a clap struct and its `run`). The only
//! module that prints for the user.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod merge;
mod plan;
mod query;
mod report;
mod run;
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
    /// Pending/running/done/failed jobs per campaign.
    Status(status::Args),
    /// Run a read-only SQL query on the database.
    Query(query::Args),
    /// Write tables, fits and plots of a campaign.
    Report(report::Args),
    /// Fold shard databases into one, by job key (idempotent).
    Merge(merge::Args),
    /// Write (and optionally submit) a Slurm job array for a campaign.
    Slurm(slurm::Args),
    /// Re-run a sample of a campaign's done jobs and compare with the store, bit for bit.
    Verify(verify::Args),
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
    let cli = Cli::parse();
    init_tracing();
    let result = match cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Run(a) => run::run(a),
        Command::Status(a) => status::run(a),
        Command::Query(a) => query::run(a),
        Command::Report(a) => report::run(a),
        Command::Merge(a) => merge::run(a),
        Command::Slurm(a) => slurm::run(a),
        Command::Verify(a) => verify::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = e
                .downcast_ref::<ExitError>()
                .map(|x| x.code)
                .unwrap_or(EXIT_FAILURE);
            eprintln!("error: {e:#}");
            ExitCode::from(code)
        }
    }
}

fn init_tracing() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}
