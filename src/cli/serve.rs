//! `shatter serve`: a read-only web view of the store (overview, campaign and run
//! pages) on a local address; see [`shatter::serve`].

use std::io::Write;
use std::path::PathBuf;

use shatter::serve::{parse_bind, Server};

/// Arguments of `shatter serve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The database (opened read-only), or a folder of databases: the shards of a
    /// Slurm array (`shatter slurm`'s DIR/shards), each job shown as it stands in
    /// the shard that runs it.
    #[arg(long, default_value = "shatter.sqlite")]
    pub db: PathBuf,
    /// Address and port to listen on. Loopback by default; any other address (e.g.
    /// 0.0.0.0:8000) lets anyone who can reach it read the database. Port 0 picks a
    /// free port.
    #[arg(long, default_value = "127.0.0.1:8000", value_name = "HOST:PORT")]
    pub bind: String,
}

/// Runs `shatter serve` (until interrupted).
pub fn run(args: Args) -> anyhow::Result<()> {
    let addr = parse_bind(&args.bind)?;
    let server = Server::bind(&args.db, addr)?;
    if let Some(note) = server.note() {
        eprintln!("note: {note}");
    }
    let addr = server.addr();
    if !addr.ip().is_loopback() {
        eprintln!(
            "note: listening on {addr}, not on loopback: anyone who can reach this address \
             can read {}",
            args.db.display()
        );
    }
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "serving {} read-only at http://{addr}/ (Ctrl-C stops)",
        args.db.display()
    )?;
    out.flush()?;
    drop(out);
    server.run();
    Ok(())
}
