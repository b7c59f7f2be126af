//! Rendering cost at 1920×1080 with noise, on one thread: the paper's 10 m face-on frame
//! (examples/frames/paper_10m.toml) and the two-pattern frame with hulls
//! (examples/frames/two_patterns.toml), built here in code with the same parameters.
//! Targets: ≤ 20 ms per frame on one core with single scattering; with multiple scattering (the
//! forward-scatter halo, `render::halo`) a 1080p frame of 8 beams ≤ 25 ms, and a region of interest
//! proportionally less (group `render_1080p_multiple_scattering_1_thread`).
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Matrix3, Vector3};
use shoal_math::pose::pose_from_matrix;
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_optics::laser::Pattern;
use shoal_optics::render::{RenderOptions, Roi, render_roi};
use shoal_optics::water::{Veiling, Water};
use shoal_optics::{HullSilhouette, Scene, SensorParams, render, render_radiance};

fn paper_camera() -> Camera {
    Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap()
}

fn paper_10m() -> Scene {
    let mut water = Water::new(0.15, 0.04, 450.0).unwrap();
    water.veiling = Veiling {
        radiance_w_m2_sr: 1.6e-4,
        wavelength_nm: 480.0,
        vertical_gradient: 0.5,
    };
    Scene {
        water,
        patterns: vec![(
            Pattern::paper(0.110, 30f64.to_radians()).unwrap(),
            Pose::translation(0.0, 0.0, 10.0),
        )],
        hulls: vec![],
    }
}

fn two_patterns() -> Scene {
    let mut water = Water::clear_ocean();
    water.veiling = Veiling {
        radiance_w_m2_sr: 2e-4,
        wavelength_nm: 480.0,
        vertical_gradient: 0.5,
    };
    let blue = Pattern::paper(0.110, 30f64.to_radians()).unwrap();
    let green = blue.clone().with_wavelength(520.0).unwrap();
    let axis_along_view = Matrix3::new(0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let hull_at =
        |x: f64, y: f64| pose_from_matrix(&axis_along_view, &Vector3::new(x, y, 8.7)).unwrap();
    Scene {
        water,
        patterns: vec![
            (blue, Pose::translation(-0.45, -0.25, 8.0)),
            (green, Pose::translation(0.45, 0.25, 8.0)),
        ],
        hulls: vec![
            (HullSilhouette::remus100(), hull_at(-0.45, -0.25)),
            (HullSilhouette::remus100(), hull_at(0.45, 0.25)),
        ],
    }
}

fn bench(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let cam = paper_camera();
    let sensor = SensorParams::default();
    let mut group = c.benchmark_group("render_1080p_noise_1_thread");
    group.sample_size(20);
    for (name, scene) in [("paper_10m", paper_10m()), ("two_patterns", two_patterns())] {
        let mut scene = scene;
        scene.water.multiple_scattering = false;
        group.bench_function(name, |b| {
            b.iter(|| pool.install(|| render(&scene, &cam, &sensor, 1)));
        });
    }
    group.finish();
    // Where the time goes: the radiance alone, and the sensor without noise.
    let mut parts = c.benchmark_group("render_1080p_parts_1_thread");
    parts.sample_size(20);
    let scene = paper_10m();
    parts.bench_function("paper_10m_radiance_only", |b| {
        b.iter(|| pool.install(|| render_radiance(&scene, &cam, &sensor)));
    });
    let quiet = SensorParams {
        noise: false,
        ..sensor
    };
    parts.bench_function("paper_10m_no_noise", |b| {
        b.iter(|| pool.install(|| render(&scene, &cam, &quiet, 1)));
    });
    parts.finish();
    // Multiple scattering on: the two-pattern frame (8 beams, hulls), whole frame and a quarter-by-
    // quarter window around the first pattern (1/16 of the pixels), and the coastal water version.
    let mut ms = c.benchmark_group("render_1080p_multiple_scattering_1_thread");
    ms.sample_size(20);
    let mut scene = two_patterns();
    scene.water.multiple_scattering = true;
    ms.bench_function("two_patterns_8_beams", |b| {
        b.iter(|| pool.install(|| render(&scene, &cam, &sensor, 1)));
    });
    let roi = Roi {
        x0: 600,
        y0: 300,
        width: 480,
        height: 270,
    };
    ms.bench_function("two_patterns_8_beams_roi_480x270", |b| {
        b.iter(|| {
            pool.install(|| render_roi(&scene, &cam, &sensor, 1, roi, &RenderOptions::default()))
        });
    });
    let mut coastal = scene.clone();
    coastal.water.attenuation_per_m = 0.4;
    coastal.water.scattering_per_m = 0.32;
    coastal.water.reference_nm = 450.0;
    ms.bench_function("two_patterns_8_beams_c0.4", |b| {
        b.iter(|| pool.install(|| render(&coastal, &cam, &sensor, 1)));
    });
    ms.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
