//! `shatter query` (being built).

/// Arguments of `shatter query`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `shatter query`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`shatter query` is not built yet")
}
