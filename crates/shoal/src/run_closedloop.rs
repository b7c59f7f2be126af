//! The closed-loop run behind `shoal run` for worlds with a controller (a `role`): the
//! `shoal_sim` loop (cameras rendered and estimated, filters, controllers, dynamics), truth
//! recorded every `record_interval_s` to `trajectory.csv` with the estimate and command columns,
//! and the docking figures in `summary.json`.
//!
//! A run that stops early — Ctrl-C (SIGINT), or an error of the simulation such as a divergence —
//! still writes both files (`success` false, `reason` saying why) and flushes the recorder, so an
//! `.rrd` is complete up to the last step. Ctrl-C is caught by a handler that only sets a flag; the
//! loop checks it before every step. A second Ctrl-C quits at once.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::Context;
use shoal_sim::{NullRecorder, Recorder, Sim};
use shoal_world::world::World;

pub use super::run_openloop::Outcome;

/// Exit status of a run stopped by Ctrl-C (128 + SIGINT, as shells report it).
pub const INTERRUPTED_EXIT_CODE: u8 = 130;

/// Set by the Ctrl-C handler; read by the loop before each step.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Whether Ctrl-C stopped the run.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Install the Ctrl-C handler (once per process). The first Ctrl-C asks the loop to stop after
/// the current step; a second one exits at once.
fn catch_ctrl_c() {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        let installed = ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, Ordering::SeqCst) {
                std::process::exit(i32::from(INTERRUPTED_EXIT_CODE));
            }
            eprintln!("\nshoal: interrupted; stopping after this step (Ctrl-C again to quit now)");
        });
        if let Err(e) = installed {
            eprintln!(
                "shoal: warning: cannot catch Ctrl-C ({e}); an interrupted run will not write its summary"
            );
        }
    });
}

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
    catch_ctrl_c();
    let mut sim = Sim::new(world)?;
    recorder.scene(&sim.scene())?;
    let csv_path = out.join("trajectory.csv");
    let file = std::fs::File::create(&csv_path)
        .with_context(|| format!("{}: cannot create the file", csv_path.display()))?;
    let mut csv = std::io::BufWriter::new(file);
    let mut header = shoal_sim::output::TRAJECTORY_TRUTH_COLUMNS.join(",");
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
            for e in row.extras.cells() {
                line.push(',');
                line.push_str(&e);
            }
            writeln!(csv, "{line}").with_context(|| csv_path.display().to_string())?;
        }
        Ok(())
    };
    let started = Instant::now();
    let mut error = None;
    write_rows(&sim, recorder, &mut csv)?;
    while !sim.finished() {
        if interrupted() {
            error = Some(format!(
                "interrupted by the user (Ctrl-C) at t = {:.2} s",
                sim.time()
            ));
            break;
        }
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
    // The recording is closed even when the loop stopped on a recorder error; a failure here
    // fails the run but still leaves the summary.
    let closed = recorder
        .scalar(simulated, "run/real_time_factor", rtf)
        .and_then(|()| recorder.flush());
    if let Err(e) = closed
        && error.is_none()
    {
        error = Some(format!("recording: {e}"));
    }
    let timing = sim.timing();

    let verdict = sim.summary(error.clone())?;
    let success = verdict.success;
    let reason = verdict.reason();
    let mut report = String::new();
    for line in &verdict.lines {
        let _ = writeln!(report, "{line}");
    }
    let summary = shoal_sim::output::summary_json(world, &verdict, simulated, wall, timing);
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use shoal_sim::recorder::{
        CameraSample, EventKind, RecorderError, SceneDescription, VehicleSample,
    };

    /// Forwards everything to a rerun file recorder, but refuses camera frame number `fail_at`
    /// (counting from 0), as a full disk would.
    struct FailingCamera {
        inner: shoal_rerun::RerunRecorder,
        frames: usize,
        fail_at: usize,
        flushes: usize,
    }

    impl Recorder for FailingCamera {
        fn scene(&mut self, scene: &SceneDescription) -> Result<(), RecorderError> {
            self.inner.scene(scene)
        }
        fn vehicles(&mut self, t: f64, s: &[VehicleSample<'_>]) -> Result<(), RecorderError> {
            self.inner.vehicles(t, s)
        }
        fn camera(&mut self, t: f64, s: &CameraSample<'_>) -> Result<(), RecorderError> {
            if self.frames == self.fail_at {
                return Err(RecorderError::Backend {
                    message: "no space left on device (test)".into(),
                });
            }
            self.frames += 1;
            self.inner.camera(t, s)
        }
        fn scalar(&mut self, t: f64, path: &str, value: f64) -> Result<(), RecorderError> {
            self.inner.scalar(t, path, value)
        }
        fn event(
            &mut self,
            t: f64,
            source: &str,
            kind: EventKind,
            message: &str,
        ) -> Result<(), RecorderError> {
            self.inner.event(t, source, kind, message)
        }
        fn flush(&mut self) -> Result<(), RecorderError> {
            self.flushes += 1;
            self.inner.flush()
        }
    }

    /// An error of the simulation in mid-run (here the recorder refusing the fourth camera frame)
    /// stops the loop at that step, still writes `summary.json` with `success: false` and the
    /// error as the reason, and flushes the recording, which then decodes with the three frames
    /// taken before the failure.
    #[test]
    fn an_error_mid_run_still_writes_the_summary_and_flushes_the_recording() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let world = shoal_world::world::load_world(&root.join("worlds/docking.toml")).unwrap();
        let out = std::env::temp_dir().join(format!("shoal_closedloop_err_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).unwrap();
        let rrd = out.join("run.rrd");
        let mut recorder = FailingCamera {
            inner: shoal_rerun::RerunRecorder::to_file(
                &rrd,
                "test",
                shoal_rerun::RerunOptions::default(),
            )
            .unwrap(),
            frames: 0,
            fail_at: 3,
            flushes: 0,
        };
        let outcome = run_with(&world, &out, false, &mut recorder).unwrap();
        assert!(!outcome.success);
        let error = outcome.error.unwrap();
        assert!(error.contains("no space left on device (test)"), "{error}");
        assert_eq!(recorder.flushes, 1);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["success"], false);
        let reason = summary["reason"].as_str().unwrap();
        assert!(reason.starts_with("stopped: "), "{reason}");
        assert!(
            reason.contains("no space left on device (test)"),
            "{reason}"
        );
        // Frames at 0, 0.1 and 0.2 s were recorded; the one at 0.3 s failed.
        let simulated = summary["simulated_s"].as_f64().unwrap();
        assert!((0.29..0.32).contains(&simulated), "{simulated}");
        drop(recorder);
        let rec = shoal_rerun::read_rrd(&mut std::fs::File::open(&rrd).unwrap()).unwrap();
        let image = rec
            .entities
            .iter()
            .find(|e| e.ends_with("/image"))
            .unwrap()
            .clone();
        assert_eq!(rec.timed_rows.get(&image), Some(&3), "{image}");
        assert!(rec.scalars.contains_key("run/real_time_factor"));
        std::fs::remove_dir_all(&out).ok();
    }
}
