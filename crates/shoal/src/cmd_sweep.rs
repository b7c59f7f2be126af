//! `shoal sweep` (being built; see the issue tracker).

use std::process::ExitCode;

/// Arguments of `shoal sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {}

pub fn run(_args: &Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`shoal sweep` is not built yet")
}
