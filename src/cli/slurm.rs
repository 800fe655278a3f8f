//! `shatter slurm` (being built).

/// Arguments of `shatter slurm`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `shatter slurm`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`shatter slurm` is not built yet")
}
