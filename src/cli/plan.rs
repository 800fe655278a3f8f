//! `shatter plan SPEC`: expands the spec and shows what `run` would do: how many jobs,
//! how many the database already has done, pending or failed, and the first rows. It
//! opens the database read-only (if it exists) and writes nothing.

use std::path::PathBuf;

use anyhow::Context;

use super::query::{print_table, Cell};
use crate::campaign;
use crate::store::JobState;

/// Arguments of `shatter plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The campaign spec (TOML, or JSON by extension).
    pub spec: PathBuf,
    /// The database.
    #[arg(long, default_value = "shatter.sqlite")]
    pub db: PathBuf,
    /// How many jobs to list.
    #[arg(long, default_value_t = 10)]
    pub show: usize,
}

/// Runs `shatter plan`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let campaign = campaign::load(&args.spec)?;
    let db = args.db.display().to_string();
    let keys: Vec<String> = campaign.jobs.iter().map(|j| j.key.clone()).collect();
    let states = if args.db.exists() {
        let mut store = super::open_read_only(&args.db)?;
        store.check_campaign(&campaign)?;
        store
            .states(&keys)
            .with_context(|| format!("{db}: reading jobs"))?
    } else {
        Default::default()
    };
    let count = |s: JobState| states.values().filter(|&&x| x == s).count();
    let spec = &campaign.spec;
    println!(
        "campaign {} ({}): {} jobs{}",
        spec.name,
        campaign.file,
        campaign.jobs.len(),
        if spec.description.is_empty() {
            String::new()
        } else {
            format!(" - {}", spec.description)
        }
    );
    println!(
        "in {db}: {} done, {} pending, {} running, {} failed; {} new",
        count(JobState::Done),
        count(JobState::Pending),
        count(JobState::Running),
        count(JobState::Failed),
        keys.len() - states.len()
    );
    let header = ["key", "radius", "theta", "v0", "vn", "seed", "status"];
    let rows: Vec<Vec<Cell>> = campaign
        .jobs
        .iter()
        .take(args.show)
        .map(|j| {
            let p = &j.params;
            vec![
                Cell::Text(j.key[..12].to_string()),
                Cell::Real(p.radius),
                Cell::Real(p.theta),
                Cell::Real(p.v0),
                Cell::Real(p.vn()),
                Cell::Int(p.seed as i64),
                Cell::Text(states.get(&j.key).map_or("new", |s| s.as_str()).to_string()),
            ]
        })
        .collect();
    if !rows.is_empty() {
        println!();
        let mut out = std::io::stdout().lock();
        print_table(&mut out, &header.map(String::from), &rows)?;
        if campaign.jobs.len() > rows.len() {
            println!("... and {} more", campaign.jobs.len() - rows.len());
        }
    }
    Ok(())
}
