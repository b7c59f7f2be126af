//! What recording costs the closed loop: the same run of `worlds/docking.toml` (two simulated
//! seconds from the start pose: 200 physics steps, 20 camera frames of 1920×1080 rendered and
//! estimated, truth recorded every 0.1 s as `shoal run` does) with the `NullRecorder` and with the
//! `RerunRecorder` writing an `.rrd` file (images downscaled 4×, flushed at the end), and the
//! recorder's fixed part alone (open the file, log the scene, close it).
//!
//! After criterion's wall-clock figures, one more pass of each prints the process CPU time (all
//! threads, including rerun's encoder and writer threads, from `/proc/self/stat`), the time spent
//! inside the recorder's calls, the recording's share of the loop, and the file size per
//! simulated second. Target: recording ≤ 20 % of the loop's time.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use criterion::Criterion;
use shoal_rerun::{RerunOptions, RerunRecorder};
use shoal_sim::recorder::{
    CameraSample, EventKind, Recorder, RecorderError, SceneDescription, VehicleSample,
};
use shoal_sim::{NullRecorder, Sim};
use shoal_world::world::{World, load_world};

/// Simulated time of one run, in physics steps (100 Hz).
const STEPS: u64 = 200;

/// Forwards to a recorder and adds up the wall time spent in its calls.
struct Timed<R> {
    inner: R,
    spent: Duration,
}

impl<R: Recorder> Timed<R> {
    fn time<T>(&mut self, f: impl FnOnce(&mut R) -> T) -> T {
        let start = Instant::now();
        let out = f(&mut self.inner);
        self.spent += start.elapsed();
        out
    }
}

impl<R: Recorder> Recorder for Timed<R> {
    fn scene(&mut self, scene: &SceneDescription) -> Result<(), RecorderError> {
        self.time(|r| r.scene(scene))
    }
    fn vehicles(&mut self, t: f64, s: &[VehicleSample<'_>]) -> Result<(), RecorderError> {
        self.time(|r| r.vehicles(t, s))
    }
    fn camera(&mut self, t: f64, s: &CameraSample<'_>) -> Result<(), RecorderError> {
        self.time(|r| r.camera(t, s))
    }
    fn scalar(&mut self, t: f64, path: &str, value: f64) -> Result<(), RecorderError> {
        self.time(|r| r.scalar(t, path, value))
    }
    fn event(
        &mut self,
        t: f64,
        source: &str,
        kind: EventKind,
        message: &str,
    ) -> Result<(), RecorderError> {
        self.time(|r| r.event(t, source, kind, message))
    }
    fn flush(&mut self) -> Result<(), RecorderError> {
        self.time(Recorder::flush)
    }
}

/// The loop of `shoal run` (crates/shoal/src/run_closedloop.rs) without the CSV.
fn run(world: &World, recorder: &mut dyn Recorder) -> f64 {
    let mut sim = Sim::new(world).unwrap();
    recorder.scene(&sim.scene()).unwrap();
    let record_every = ((world.simulation.record_interval_s * world.simulation.physics_rate_hz)
        .round() as u64)
        .max(1);
    sim.record(recorder).unwrap();
    for _ in 0..STEPS {
        sim.step(recorder).unwrap();
        let (step, _) = sim.progress();
        if step.is_multiple_of(record_every) {
            sim.record(recorder).unwrap();
        }
    }
    recorder.flush().unwrap();
    sim.time()
}

fn rrd_path() -> PathBuf {
    std::env::temp_dir().join(format!("shoal_recording_cost_{}.rrd", std::process::id()))
}

fn file_recorder(path: &Path) -> RerunRecorder {
    let options = RerunOptions {
        image_downscale: 4,
        ..RerunOptions::default()
    };
    RerunRecorder::to_file(path, "bench", options).unwrap()
}

/// User + system CPU time of the whole process, seconds (Linux).
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name, which is in parentheses and may contain spaces.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    // The kernel reports clock ticks; USER_HZ is 100 on every Linux configuration in use.
    Some((utime + stime) / 100.0)
}

fn bench(c: &mut Criterion, world: &World) {
    let path = rrd_path();
    let mut group = c.benchmark_group("recording_cost_docking_2s");
    group.sample_size(10);
    group.bench_function("null_recorder", |b| {
        b.iter(|| run(world, &mut NullRecorder));
    });
    group.bench_function("rerun_file_downscale4", |b| {
        b.iter(|| {
            let mut rec = file_recorder(&path);
            let t = run(world, &mut rec);
            drop(rec);
            t
        });
    });
    // The fixed part of the recorded run: open the file, log the scene and blueprint, close.
    group.bench_function("rerun_file_open_scene_close", |b| {
        b.iter(|| {
            let mut rec = file_recorder(&path);
            let sim = Sim::new(world).unwrap();
            rec.scene(&sim.scene()).unwrap();
            rec.flush().unwrap();
            drop(rec);
            sim.time()
        });
    });
    group.finish();
    std::fs::remove_file(&path).ok();
}

/// One measured pass of each, printed: wall, process CPU, time in recorder calls, file size.
fn breakdown(world: &World) {
    let path = rrd_path();
    let measure = |recorder: &mut dyn Recorder| {
        let cpu0 = process_cpu_s();
        let start = Instant::now();
        let simulated = run(world, recorder);
        let wall = start.elapsed().as_secs_f64();
        let cpu = cpu0.zip(process_cpu_s()).map(|(a, b)| b - a);
        (simulated, wall, cpu)
    };
    let (simulated, null_wall, null_cpu) = measure(&mut NullRecorder);
    let mut timed = Timed {
        inner: file_recorder(&path),
        spent: Duration::ZERO,
    };
    let (_, rec_wall, rec_cpu) = measure(&mut timed);
    drop(timed.inner);
    let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
    std::fs::remove_file(&path).ok();
    let in_calls = timed.spent.as_secs_f64();
    println!("recording cost, docking world, {simulated:.1} s simulated, images downscaled 4×:");
    println!(
        "  wall: null {null_wall:.3} s, rerun {rec_wall:.3} s → +{:.1} %",
        100.0 * (rec_wall - null_wall) / null_wall
    );
    if let (Some(n), Some(r)) = (null_cpu, rec_cpu) {
        println!(
            "  process CPU (all threads): null {n:.2} s, rerun {r:.2} s → +{:.1} %",
            100.0 * (r - n) / n
        );
    }
    println!(
        "  inside the recorder's calls: {in_calls:.3} s = {:.1} % of the recorded loop's wall time",
        100.0 * in_calls / rec_wall
    );
    println!(
        "  file: {bytes} bytes = {:.0} kB per simulated second (one camera)",
        bytes as f64 / 1e3 / simulated
    );
}

fn main() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/docking.toml");
    let world = load_world(&path).unwrap();
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c, &world);
    c.final_summary();
    breakdown(&world);
}
