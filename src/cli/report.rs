//! `shatter report` (being built).

/// Arguments of `shatter report`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `shatter report`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`shatter report` is not built yet")
}
