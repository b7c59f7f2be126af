//! `shoal run WORLD --out DIR`: run a world file and write `DIR/trajectory.csv` and
//! `DIR/summary.json` (design.md, "Contract: what a run writes"). Worlds without a controller run
//! their vehicles open loop with the commands they state (see `run_openloop`); worlds where a
//! vehicle has a `role` run closed loop through `shoal_sim` (see `run_closedloop`).
//!
//! Exit codes: 0 the run finished and met its goal (or has none); 1 it diverged or missed its
//! goal (the files are still written, `success` is false and `reason` says why); 2 the world or
//! a vehicle file is unusable, or the output cannot be written.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

// main.rs declares only the cmd_* modules; the run's engine lives next to this file.
#[path = "run_closedloop.rs"]
mod run_closedloop;
#[path = "run_openloop.rs"]
mod run_openloop;

/// Arguments of `shoal run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The world file (TOML).
    pub world: PathBuf,
    /// Output directory; created if missing. Receives trajectory.csv and summary.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Override the world's `simulation.seed` (sensor and navigation noise of closed-loop runs).
    #[arg(long)]
    pub seed: Option<u64>,
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let mut world = shoal_world::world::load_world(&args.world)?;
    if let Some(seed) = args.seed {
        world.simulation.seed = seed;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the output directory", args.out.display()))?;
    let progress = std::io::stderr().is_terminal();
    let (success, report, error) = if world.closed_loop() {
        let o = run_closedloop::run(&world, &args.out, progress)?;
        (o.success, o.report, o.error)
    } else {
        let o = run_openloop::run(&world, &args.out, progress)?;
        (o.success, o.report, o.error)
    };
    println!("{report}");
    if let Some(err) = &error {
        eprintln!("shoal: error: {err}");
    }
    Ok(if success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
