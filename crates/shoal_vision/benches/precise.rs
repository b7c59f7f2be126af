//! Speed of the default mode on one thread, 1080p: a paper-style frame (anti-aliased 3-px lines,
//! θ = 30°, R = 10 m, β = 30°) and a realistic frame (veiling light with a gradient, noise, a
//! dim wing, a distractor of another wavelength). Target: ≤ 10 ms median per frame.
//! Run: `cargo bench -p shoal_vision --bench precise`.
#![allow(clippy::unwrap_used, missing_docs)]

#[path = "../tests/precise_support/mod.rs"]
mod precise_support;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use precise_support::{Lights, Scene, paper_camera, paper_lights, paper_pose, paper_style, render};
use shoal_math::Pose;
use shoal_vision::{Mode, Target, estimate};

fn realistic_scene() -> Scene {
    let pose = Pose::from_parts(
        Translation3::new(0.3, -0.1, 8.0),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 40f64.to_radians())
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 8f64.to_radians()),
    );
    let other = Pose::from_parts(
        Translation3::new(-0.4, 0.2, 12.0),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -20f64.to_radians()),
    );
    Scene {
        camera: paper_camera(),
        target: paper_lights(30.0, pose, 450.0),
        distractor: Some(Lights {
            wavelength_nm: 520.0,
            ..paper_lights(30.0, other, 520.0)
        }),
        attenuation_per_m: 0.4,
        phase_g: 0.85,
        beam_radius_m: 0.0015,
        divergence_rad: 0.001,
        blur_px: 0.8,
        veiling_dn: [4.0, 12.0, 14.0],
        gradient: [0.4, -0.3],
        read_noise_dn: 2.0,
        gain: 0.5,
        hull_radius_m: 0.09,
        peak_dn: 200.0,
    }
}

/// CPU time of this thread so far (Linux `/proc/thread-self/schedstat`, first field, ns): on a
/// machine shared with other jobs, wall time overstates the estimator's own cost.
fn thread_cpu() -> Option<std::time::Duration> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(std::time::Duration::from_nanos(ns))
}

/// Benchmark `f` by thread CPU time (falls back to wall time off Linux).
fn cpu_bench(c: &mut Criterion, name: &str, mut f: impl FnMut()) {
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let (c0, w0) = (thread_cpu(), std::time::Instant::now());
            for _ in 0..iters {
                f();
            }
            match (c0, thread_cpu()) {
                (Some(a), Some(b)) => b.saturating_sub(a),
                _ => w0.elapsed(),
            }
        });
    });
}

fn bench(c: &mut Criterion) {
    let camera = paper_camera();
    let lights = paper_lights(30.0, paper_pose(10.0, 30.0), 450.0);
    let paper = paper_style(&camera, &lights, 0.6);
    let target = Target::new(camera, lights.pattern.clone(), 450.0);
    assert!(estimate(&paper, &target, Mode::Default).is_ok());
    c.bench_function("default mode, paper frame 1080p", |b| {
        b.iter(|| estimate(std::hint::black_box(&paper), &target, Mode::Default));
    });
    let scene = realistic_scene();
    let real = render(&scene, 5).image;
    let target = Target::new(scene.camera, scene.target.pattern.clone(), 450.0);
    assert!(estimate(&real, &target, Mode::Default).is_ok());
    c.bench_function("default mode, realistic frame 1080p", |b| {
        b.iter(|| estimate(std::hint::black_box(&real), &target, Mode::Default));
    });
    let paper_target = Target::new(camera, lights.pattern.clone(), 450.0);
    cpu_bench(c, "default mode, paper frame 1080p, CPU time", || {
        let _ = estimate(std::hint::black_box(&paper), &paper_target, Mode::Default);
    });
    cpu_bench(c, "default mode, realistic frame 1080p, CPU time", || {
        let _ = estimate(std::hint::black_box(&real), &target, Mode::Default);
    });
    // Stages on the realistic frame, CPU time.
    let params = shoal_vision::precise::PreciseParams::default();
    let matched = shoal_vision::precise::colour::Matched::new(
        target.spectral.grey_weights(450.0),
        true,
        params.max_off_ratio,
    );
    let co = shoal_vision::precise::coarse::detect(&real, &matched, &params.coarse);
    eprintln!(
        "realistic frame: {} candidate blocks, {} coarse lines",
        co.candidates,
        co.lines.len()
    );
    cpu_bench(c, "stage: grey test, realistic", || {
        let _ = shoal_vision::precise::colour::is_grey(std::hint::black_box(&real));
    });
    cpu_bench(c, "stage: coarse, realistic", || {
        let _ = shoal_vision::precise::coarse::detect(
            std::hint::black_box(&real),
            &matched,
            &params.coarse,
        );
    });
    cpu_bench(c, "stage: detect (coarse + ridge), realistic", || {
        let _ = shoal_vision::precise::detect(std::hint::black_box(&real), &target, &params);
    });
    c.bench_function("paper mode, paper frame 1080p", |b| {
        b.iter(|| estimate(std::hint::black_box(&paper), &target, Mode::Paper));
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
