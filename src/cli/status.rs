//! `shatter status` (being built).

/// Arguments of `shatter status`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `shatter status`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`shatter status` is not built yet")
}
