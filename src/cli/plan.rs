//! `shatter plan` (being built).

/// Arguments of `shatter plan`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `shatter plan`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`shatter plan` is not built yet")
}
