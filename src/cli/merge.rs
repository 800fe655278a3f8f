//! `shatter merge` (being built).

/// Arguments of `shatter merge`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `shatter merge`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`shatter merge` is not built yet")
}
