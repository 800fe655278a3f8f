//! `shatter report CAMPAIGN [--db FILE] [--out DIR]`: tables, fits and plots of one
//! campaign into `DIR` (default `reports/CAMPAIGN/`), from a read-only connection.

use std::path::PathBuf;
use std::time::Instant;

use shatter::report::{write_report, FitOptions};

/// Arguments of `shatter report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The campaign (its `name`).
    pub campaign: String,
    /// The database.
    #[arg(long, default_value = "shatter.sqlite")]
    pub db: PathBuf,
    /// Output folder (default: reports/CAMPAIGN/).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs `shatter report`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let started = Instant::now();
    let db = args.db.display().to_string();
    let store = super::open_read_only(&args.db)?;
    let dir = args
        .out
        .unwrap_or_else(|| PathBuf::from("reports").join(&args.campaign));
    super::prepare_output_dir(&dir, "--out")?;
    let s = write_report(
        store.conn(),
        &args.campaign,
        &db,
        &dir,
        &FitOptions::default(),
    )?;
    println!(
        "wrote {}: {} runs, {} tables, {} figures ({} not drawable), {} estimates missing, {} grid points incomplete, in {:.2} s",
        s.dir.join("report.md").display(),
        s.runs,
        s.tables,
        s.figures,
        s.missing_figures,
        s.notes,
        s.incomplete_points,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
