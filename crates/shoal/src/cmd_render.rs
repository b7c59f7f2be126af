//! `shoal render` (being built; see the issue tracker).

use std::process::ExitCode;

/// Arguments of `shoal render`.
#[derive(Debug, clap::Args)]
pub struct Args {}

pub fn run(_args: &Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`shoal render` is not built yet")
}
