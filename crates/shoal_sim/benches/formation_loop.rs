//! The closed loop's cost on `worlds/formation_line3.toml` (target: real time or better): three
//! REMUS 100s, two 1920×1080 cameras at 10 Hz rendered and estimated, filters, controllers and physics
//! at 100 Hz. Measured: ten simulated seconds of formation keeping, from a state 5 s into the
//! run (tracks established, so the cameras read out a window around the watched lights), with
//! and without the region-of-interest readout. Real-time factor = 10 s / the time per iteration.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use shoal_sim::{NullRecorder, Sim};
use shoal_world::world::load_world;

fn bench(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/formation_line3.toml");
    let world = load_world(&path).unwrap();
    let mut full = world.clone();
    full.simulation.roi_readout = false;
    let mut group = c.benchmark_group("formation_line3");
    group.sample_size(10);
    for (name, w) in [
        ("ten_simulated_seconds_roi", &world),
        ("ten_simulated_seconds_full_frames", &full),
    ] {
        group.bench_function(name, |b| {
            b.iter_batched(
                || {
                    let mut sim = Sim::new(w).unwrap();
                    for _ in 0..500 {
                        sim.step(&mut NullRecorder).unwrap();
                    }
                    sim
                },
                |mut sim| {
                    for _ in 0..1000 {
                        sim.step(&mut NullRecorder).unwrap();
                    }
                    sim.time()
                },
                criterion::BatchSize::PerIteration,
            );
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
