//! `shatter status [CAMPAIGN]`: pending, running, done and failed jobs per campaign;
//! for one campaign also who runs what and why jobs failed. Read-only.

use std::path::PathBuf;

use anyhow::Context;

use super::query::{print_table, Cell};

/// Arguments of `shatter status`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Only this campaign, with its running and failed jobs.
    pub campaign: Option<String>,
    /// The database.
    #[arg(long, default_value = "shatter.sqlite")]
    pub db: PathBuf,
}

/// Runs `shatter status`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let db = args.db.display().to_string();
    let store = super::open_read_only(&args.db)?;
    let counts = store.counts(args.campaign.as_deref())?;
    if counts.is_empty() {
        println!("{db}: no campaigns yet");
        return Ok(());
    }
    let header = [
        "campaign",
        "jobs",
        "pending",
        "running",
        "done",
        "failed",
        "description",
    ]
    .map(String::from);
    let rows: Vec<Vec<Cell>> = counts
        .iter()
        .map(|c| {
            vec![
                Cell::Text(c.name.clone()),
                Cell::Int(c.total as i64),
                Cell::Int(c.pending as i64),
                Cell::Int(c.running as i64),
                Cell::Int(c.done as i64),
                Cell::Int(c.failed as i64),
                Cell::Text(c.description.clone()),
            ]
        })
        .collect();
    let mut out = std::io::stdout().lock();
    print_table(&mut out, &header, &rows)?;
    if let Some(name) = &args.campaign {
        for (title, sql) in [
            (
                "running",
                "SELECT substr(j.key, 1, 12) AS key, j.radius, j.theta, j.v0, j.seed, j.host, j.pid, j.started_at
                 FROM jobs j JOIN campaign_jobs c ON c.key = j.key
                 WHERE c.campaign = ?1 AND j.status = 'running' ORDER BY c.position LIMIT 20",
            ),
            (
                "failed",
                "SELECT substr(j.key, 1, 12) AS key, j.radius, j.theta, j.v0, j.seed, j.attempts, j.error
                 FROM jobs j JOIN campaign_jobs c ON c.key = j.key
                 WHERE c.campaign = ?1 AND j.status = 'failed' ORDER BY c.position LIMIT 20",
            ),
        ] {
            let mut stmt = store.conn().prepare(sql).with_context(|| format!("{db}: reading jobs"))?;
            let header: Vec<String> = stmt.column_names().map(|s| s.to_string()).collect();
            let rows = super::query::collect_rows(&mut stmt, [name])?;
            if !rows.is_empty() {
                println!("\n{title} (first {}):", rows.len());
                print_table(&mut out, &header, &rows)?;
            }
        }
    }
    Ok(())
}
