//! `shatter status [CAMPAIGN]`: pending, running, done and failed jobs per campaign;
//! for one campaign also who runs what and why jobs failed. Read-only.

use std::path::PathBuf;

use anyhow::Context;

use super::query::{print_table, Cell};
use shatter::store::{host_name, unix_now};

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
    // A job left `running` by a dead process (or with an expired lease) is stale:
    // the next `run` returns it to pending.
    let here = host_name();
    let now = unix_now();
    let running = store
        .claimed_jobs(args.campaign.as_deref())
        .with_context(|| format!("{db}: reading jobs"))?;
    let stale_in = |name: &str| {
        running
            .iter()
            .filter(|j| j.campaign == name && j.stale(&here, now).is_some())
            .count()
    };
    let header = [
        "campaign",
        "jobs",
        "pending",
        "running",
        "done",
        "failed",
        "stale",
        "description",
    ]
    .map(String::from);
    let rows: Vec<Vec<Cell>> = counts
        .iter()
        .map(|c| {
            let stale = stale_in(&c.name);
            vec![
                Cell::Text(c.name.clone()),
                Cell::Int(c.total as i64),
                Cell::Int(c.pending as i64),
                Cell::Int((c.running - stale) as i64),
                Cell::Int(c.done as i64),
                Cell::Int(c.failed as i64),
                Cell::Int(stale as i64),
                Cell::Text(c.description.clone()),
            ]
        })
        .collect();
    let mut out = std::io::stdout().lock();
    print_table(&mut out, &header, &rows)?;
    if let Some(name) = &args.campaign {
        let shown: Vec<Vec<Cell>> = running
            .iter()
            .take(20)
            .map(|j| {
                vec![
                    Cell::Text(j.key[..12.min(j.key.len())].to_string()),
                    Cell::Real(j.radius),
                    Cell::Real(j.theta),
                    Cell::Real(j.v0),
                    Cell::Int(j.seed),
                    Cell::Text(j.host.clone().unwrap_or_default()),
                    j.pid.map_or(Cell::Null, Cell::Int),
                    Cell::Text(j.started_at.clone().unwrap_or_default()),
                    Cell::Text(j.stale(&here, now).unwrap_or("running").to_string()),
                ]
            })
            .collect();
        if !shown.is_empty() {
            let header = [
                "key",
                "radius",
                "theta",
                "v0",
                "seed",
                "host",
                "pid",
                "started_at",
                "state",
            ]
            .map(String::from);
            println!("\nrunning (first {}):", shown.len());
            print_table(&mut out, &header, &shown)?;
            let stale = stale_in(name);
            if stale > 0 {
                println!("{stale} stale job(s): the next `shatter run` of the campaign returns them to pending");
            }
        }
        let sql = "SELECT substr(j.key, 1, 12) AS key, j.radius, j.theta, j.v0, j.seed, j.attempts, j.error
                 FROM jobs j JOIN campaign_jobs c ON c.key = j.key
                 WHERE c.campaign = ?1 AND j.status = 'failed' ORDER BY c.position LIMIT 20";
        let mut stmt = store
            .conn()
            .prepare(sql)
            .with_context(|| format!("{db}: reading jobs"))?;
        let header: Vec<String> = stmt.column_names().map(|s| s.to_string()).collect();
        let rows = super::query::collect_rows(&mut stmt, [name])?;
        if !rows.is_empty() {
            println!("\nfailed (first {}):", rows.len());
            print_table(&mut out, &header, &rows)?;
        }
    }
    Ok(())
}
