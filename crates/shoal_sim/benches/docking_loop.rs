//! The closed loop's cost on `worlds/docking.toml`: one simulated second (100 physics steps,
//! 10 camera frames of 1920×1080 rendered and estimated, 100 filter and controller steps), from
//! the start pose, and the render + estimate of one frame alone.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use shoal_sim::{NullRecorder, Sim};
use shoal_world::world::load_world;

fn bench(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/docking.toml");
    let world = load_world(&path).unwrap();
    let mut group = c.benchmark_group("docking_loop");
    group.sample_size(10);
    group.bench_function("one_simulated_second", |b| {
        b.iter(|| {
            let mut sim = Sim::new(&world).unwrap();
            let mut rec = NullRecorder;
            for _ in 0..100 {
                sim.step(&mut rec).unwrap();
            }
            sim.time()
        });
    });
    group.bench_function("one_frame_step", |b| {
        b.iter(|| {
            // The first step takes a frame (t = 0).
            let mut sim = Sim::new(&world).unwrap();
            sim.step(&mut NullRecorder).unwrap();
            sim.time()
        });
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
