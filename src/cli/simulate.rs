//! `shatter simulate` (being built).

/// Arguments of `shatter simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `shatter simulate`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`shatter simulate` is not built yet")
}
