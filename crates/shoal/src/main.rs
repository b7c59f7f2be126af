//! `shoal`: the command-line program. Each subcommand lives in its own module; this file only
//! parses arguments, dispatches, and turns errors into a one-line message and an exit code.

mod cmd_batch;
mod cmd_design;
mod cmd_estimate;
mod cmd_render;
mod cmd_run;
mod cmd_sweep;
// The plotting ground shared by `shoal sweep` and `shoal batch`.
mod figure;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// shoal: a simulator for groups of AUVs that guide each other with vector lights.
#[derive(Debug, Parser)]
#[command(name = "shoal", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Render the camera view described by a frame file to a PNG.
    Render(cmd_render::Args),
    /// Estimate the relative pose of a vector-light pattern in one or more images.
    Estimate(cmd_estimate::Args),
    /// Run the estimator over the paper's simulation sweeps and plot the errors.
    Sweep(cmd_sweep::Args),
    /// Run a world file (open loop or closed loop) and write its trajectory and summary.
    Run(cmd_run::Args),
    /// Run a Monte Carlo batch of a world (or merge shard outputs) and aggregate the results.
    Batch(cmd_batch::Args),
    /// Search light patterns and wavelengths for a water, a camera and a range envelope.
    Design(cmd_design::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => cmd_render::run(&args),
        Command::Estimate(args) => cmd_estimate::run(&args),
        Command::Sweep(args) => cmd_sweep::run(&args),
        Command::Run(args) => cmd_run::run(&args),
        Command::Batch(args) => cmd_batch::run(&args),
        Command::Design(args) => cmd_design::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("shoal: error: {err:#}");
            ExitCode::from(2)
        }
    }
}
