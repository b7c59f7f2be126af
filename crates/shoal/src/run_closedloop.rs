//! The closed-loop run behind `shoal run` for worlds with a controller (a `role`): the
//! `shoal_sim` loop (cameras rendered and estimated, filters, controllers, dynamics), truth
//! recorded every `record_interval_s` to `trajectory.csv` with the estimate and command columns,
//! and the docking figures in `summary.json`.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use shoal_sim::{NullRecorder, Recorder, Sim};
use shoal_world::world::World;

pub use super::run_openloop::Outcome;

/// Run the world and write `out/trajectory.csv` and `out/summary.json`.
pub fn run(world: &World, out: &Path, progress: bool) -> anyhow::Result<Outcome> {
    let mut recorder = NullRecorder;
    run_with(world, out, progress, &mut recorder)
}

/// [`run`] reporting to `recorder`.
pub fn run_with(
    world: &World,
    out: &Path,
    progress: bool,
    recorder: &mut dyn Recorder,
) -> anyhow::Result<Outcome> {
    let mut sim = Sim::new(world)?;
    recorder.scene(&sim.scene())?;
    let csv_path = out.join("trajectory.csv");
    let file = std::fs::File::create(&csv_path)
        .with_context(|| format!("{}: cannot create the file", csv_path.display()))?;
    let mut csv = std::io::BufWriter::new(file);
    let mut header = String::from("t,vehicle,x,y,z,roll_deg,pitch_deg,yaw_deg,u,v,w,p,q,r");
    for c in sim.extra_columns() {
        header.push(',');
        header.push_str(c);
    }
    writeln!(csv, "{header}").with_context(|| csv_path.display().to_string())?;
    let rate = world.simulation.physics_rate_hz;
    let record_every = ((world.simulation.record_interval_s * rate).round() as u64).max(1);
    let (_, total) = sim.progress();
    let bar = if progress {
        let bar = indicatif::ProgressBar::new(total);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}% sim {msg} eta {eta}")
        {
            bar.set_style(style);
        }
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let write_rows = |sim: &Sim<'_>,
                      recorder: &mut dyn Recorder,
                      csv: &mut std::io::BufWriter<std::fs::File>|
     -> anyhow::Result<()> {
        for row in sim.record(recorder)? {
            let mut line = format!("{},{}", row.t, row.vehicle);
            for x in row.truth {
                let _ = write!(line, ",{x}");
            }
            for e in &row.extras {
                line.push(',');
                line.push_str(e);
            }
            writeln!(csv, "{line}").with_context(|| csv_path.display().to_string())?;
        }
        Ok(())
    };
    let started = Instant::now();
    let mut error = None;
    write_rows(&sim, recorder, &mut csv)?;
    while !sim.finished() {
        if let Err(e) = sim.step(recorder) {
            error = Some(format!("{}: {e}", world.path.display()));
            break;
        }
        let (step, _) = sim.progress();
        if step.is_multiple_of(record_every) || sim.finished() {
            write_rows(&sim, recorder, &mut csv)?;
        }
        if step.is_multiple_of(10) {
            bar.set_position(step);
            bar.set_message(format!("{:.1} s", sim.time()));
        }
    }
    bar.finish_and_clear();
    csv.flush()
        .with_context(|| csv_path.display().to_string())?;
    let wall = started.elapsed().as_secs_f64();
    let simulated = sim.time();
    let rtf = if wall > 0.0 {
        simulated / wall
    } else {
        f64::INFINITY
    };
    recorder.scalar(simulated, "run/real_time_factor", rtf)?;
    recorder.flush()?;
    let timing = sim.timing();

    let verdict = sim.summary(error.clone())?;
    let success = verdict.success;
    let reason = verdict.reason();
    let mut report = String::new();
    for line in &verdict.lines {
        let _ = writeln!(report, "{line}");
    }
    let first_docking = verdict.vehicles.iter().find(|v| v["role"] == "docking");
    let summary = serde_json::json!({
        "success": success,
        "reason": reason,
        "world": world.path.display().to_string(),
        "seed": world.simulation.seed,
        "duration_s": world.simulation.duration_s,
        "simulated_s": simulated,
        "physics_rate_hz": rate,
        "lateral_error_at_mouth_m": first_docking.map(|v| v["lateral_error_at_mouth_m"].clone()),
        "entry_heading_error_deg": first_docking.map(|v| v["entry_heading_error_deg"].clone()),
        "estimator_availability": first_docking.map(|v| v["estimator_availability"].clone()),
        "metrics": verdict.metrics,
        "wall_time_s": wall,
        "real_time_factor": rtf,
        "time_s": {
            "render": timing.render_s,
            "estimate": timing.estimate_s,
            "physics": timing.physics_s,
            "control": timing.control_s,
        },
        "vehicles": verdict.vehicles,
    });
    let summary_path = super::run_openloop::write_summary(out, &summary)?;
    let _ = write!(
        report,
        "{}: {reason}\ntime: render {:.1} s, estimate {:.1} s, physics {:.1} s, control {:.1} s\nwrote {} and {} ({simulated:.1} s simulated in {wall:.1} s, {rtf:.2}× real time)",
        if success { "ok" } else { "FAILED" },
        timing.render_s,
        timing.estimate_s,
        timing.physics_s,
        timing.control_s,
        csv_path.display(),
        summary_path.display()
    );
    Ok(Outcome {
        success,
        report,
        error,
    })
}
