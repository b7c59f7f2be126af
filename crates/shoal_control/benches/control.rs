//! Cost of one control step of the pieces the sim calls: filter propagation, a delayed
//! measurement update (re-filtering through 0.1 s of history at 20 Hz), a formation follower
//! step and a thrust allocation.
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};
use shoal_control::{
    Autopilot, ControlEvents, ControlInput, Controller, FilterGeometry, FilterParams,
    FormationFollower, FormationParams, Navigation, PoseMeasurement, RelativePoseFilter,
    ThrusterAllocator, ThrusterConfig,
};
use shoal_math::Pose;

fn nav(t: f64) -> Navigation {
    Navigation::from_euler(
        Vector3::new(1.5 * t, 0.0, 5.0),
        0.0,
        0.0,
        0.0,
        Vector3::new(1.5, 0.0, 0.0),
        Vector3::zeros(),
    )
}

fn measurement(t: f64) -> PoseMeasurement {
    PoseMeasurement {
        stamp: t,
        camera_from_pattern: Pose::from_parts(
            Translation3::new(0.0, 0.0, 4.0),
            UnitQuaternion::identity(),
        ),
        covariance: Some(Matrix6::from_diagonal(&Vector6::new(
            1e-3, 1e-3, 1e-3, 4e-4, 4e-4, 6e-3,
        ))),
    }
}

fn bench(c: &mut Criterion) {
    let g = FilterGeometry::forward_camera(0.6, -0.6);
    let mut f = RelativePoseFilter::new(FilterParams::vehicle(), g, 0).unwrap();
    let dt = 0.05;
    let mut k = 0usize;
    for _ in 0..40 {
        let t = k as f64 * dt;
        f.propagate(t, &nav(t)).unwrap();
        f.update(&measurement(t)).unwrap();
        k += 1;
    }
    c.bench_function("filter propagate + update delayed 0.1 s", |b| {
        b.iter(|| {
            let t = k as f64 * dt;
            f.propagate(t, &nav(t)).unwrap();
            f.update(&measurement(t - 0.1)).unwrap();
            k += 1;
        });
    });
    let track = f.output().unwrap();
    let mut follower = FormationFollower::new(
        FormationParams::remus_behind(0, 5.0),
        Autopilot::remus100().unwrap(),
    )
    .unwrap();
    let n = nav(0.0);
    let tracks = [track];
    c.bench_function("formation follower step (torpedo)", |b| {
        b.iter(|| {
            follower.step(&ControlInput {
                t: 0.0,
                dt,
                nav: &n,
                tracks: &tracks,
                events: ControlEvents::default(),
            })
        });
    });
    let a = ThrusterAllocator::new(ThrusterConfig::bluerov2_heavy()).unwrap();
    let tau = nalgebra::Vector6::new(150.0, 40.0, 60.0, 0.0, 0.0, 10.0);
    c.bench_function("thrust allocation, saturating (8 thrusters)", |b| {
        b.iter(|| a.allocate(&tau));
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
