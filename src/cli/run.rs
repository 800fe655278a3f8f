//! `shatter run` (being built).

/// Arguments of `shatter run`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `shatter run`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`shatter run` is not built yet")
}
