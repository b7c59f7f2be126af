//! CPU time per 1080p frame on one thread, read from /proc/thread-self/stat (Linux), so the figure
//! holds on a loaded machine where criterion's wall-clock times are inflated by other processes.
//! `cargo run --release -p shoal_optics --example cpu_time`
#![allow(clippy::unwrap_used, clippy::float_cmp)]

use shoal_math::{Camera, Intrinsics, Pose};
use shoal_optics::laser::Pattern;
use shoal_optics::water::Water;
use shoal_optics::{Scene, SensorParams, render};

fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").unwrap();
    let after = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields 14 and 15 (utime, stime) are at 11 and 12 after the command name; clock ticks.
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    ticks / 100.0
}

fn main() {
    let cam = Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap();
    let mut water = Water::new(0.15, 0.04, 450.0).unwrap();
    water.veiling.radiance_w_m2_sr = 1.6e-4;
    water.veiling.vertical_gradient = 0.5;
    let blue = Pattern::paper(0.110, 30f64.to_radians()).unwrap();
    let green = blue.clone().with_wavelength(520.0).unwrap();
    let one = Scene {
        water,
        patterns: vec![(blue.clone(), Pose::translation(0.0, 0.0, 10.0))],
        hulls: vec![],
    };
    let two = Scene {
        water,
        patterns: vec![
            (blue, Pose::translation(-0.45, -0.25, 8.0)),
            (green, Pose::translation(0.45, 0.25, 8.0)),
        ],
        hulls: vec![],
    };
    let axis_along_view = nalgebra::Matrix3::new(0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let hull_at = |x: f64, y: f64| {
        shoal_math::pose::pose_from_matrix(&axis_along_view, &nalgebra::Vector3::new(x, y, 8.7))
            .unwrap()
    };
    let mut with_hulls = two.clone();
    with_hulls.hulls = vec![
        (
            shoal_optics::HullSilhouette::remus100(),
            hull_at(-0.45, -0.25),
        ),
        (
            shoal_optics::HullSilhouette::remus100(),
            hull_at(0.45, 0.25),
        ),
    ];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let sensor = SensorParams::default();
    let quiet = SensorParams {
        noise: false,
        ..sensor
    };
    for (name, scene) in [
        ("paper_10m", &one),
        ("two_patterns (no hulls)", &two),
        ("two_patterns with hulls", &with_hulls),
    ] {
        // Pixels the beams reach (radiance above the background).
        let lit = shoal_optics::render_radiance(scene, &cam, &sensor);
        let bg = shoal_optics::render_radiance(
            &Scene {
                patterns: vec![],
                ..scene.clone()
            },
            &cam,
            &sensor,
        );
        let n_lit = lit
            .data
            .iter()
            .zip(&bg.data)
            .filter(|(a, b)| a != b)
            .count();
        println!("{name}: {n_lit} pixels with beam light");
        for (label, s) in [("with noise", &sensor), ("noise off", &quiet)] {
            let n = 60;
            let (t0, w0) = pool.install(|| (cpu_seconds(), std::time::Instant::now()));
            pool.install(|| {
                for i in 0..n {
                    std::hint::black_box(render(scene, &cam, s, i));
                }
            });
            let (t1, w1) = pool.install(|| (cpu_seconds(), w0.elapsed()));
            println!(
                "{name}, {label}: {:.1} ms CPU per frame ({:.1} ms wall)",
                (t1 - t0) * 1e3 / f64::from(n as u32),
                w1.as_secs_f64() * 1e3 / f64::from(n as u32)
            );
        }
    }
}
