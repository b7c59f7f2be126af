//! `shoal run` (being built; see the issue tracker).

use std::process::ExitCode;

/// Arguments of `shoal run`.
#[derive(Debug, clap::Args)]
pub struct Args {}

pub fn run(_args: &Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`shoal run` is not built yet")
}
