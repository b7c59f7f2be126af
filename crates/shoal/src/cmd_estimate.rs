//! `shoal estimate` (being built; see the issue tracker).

use std::process::ExitCode;

/// Arguments of `shoal estimate`.
#[derive(Debug, clap::Args)]
pub struct Args {}

pub fn run(_args: &Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`shoal estimate` is not built yet")
}
