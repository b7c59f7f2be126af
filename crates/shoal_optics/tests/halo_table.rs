//! The tabulated multiple-scattering halo (`render::halo_table`) against the exact per-pixel
//! small-angle evaluation it stands for (`RenderOptions::halo_table = None`), on scenes the table
//! finds hard: outlets in view (the glow), beams running away at 45° and nearly end-on, a beam
//! passing close to the camera, a wide and a narrow camera, clear to turbid water, hulls, and a
//! region of interest (which must equal the same rectangle of the whole frame, bit for bit).
#![allow(clippy::unwrap_used)]

use std::fmt::Write as _;

use nalgebra::{Matrix3, Point3, Vector3};
use shoal_math::pose::pose_from_matrix;
use shoal_math::{Camera, Intrinsics, PatternGeometry, Pose};
use shoal_optics::laser::{LaserRadiometry, Pattern};
use shoal_optics::render::{RenderOptions, Roi, render_radiance_roi};
use shoal_optics::{HullSilhouette, Scene};

mod common;
use common::{sensor, water};

fn exact() -> RenderOptions {
    RenderOptions {
        halo_table: None,
        ..RenderOptions::default()
    }
}

/// Beams from `origin` along `dir` (camera frame); a dark one is added, as a pattern needs two.
fn beams(c: f64, rays: &[(Point3<f64>, Vector3<f64>)]) -> Scene {
    let mut rays = rays.to_vec();
    rays.push((rays[0].0, Vector3::y()));
    let g = PatternGeometry::new(&rays).unwrap();
    let mut radiometry = vec![LaserRadiometry::default(); rays.len()];
    radiometry.last_mut().unwrap().power_w = 0.0;
    let p = Pattern::new(g, 450.0, radiometry).unwrap();
    Scene {
        water: water(c, true),
        patterns: vec![(p, Pose::identity())],
        hulls: vec![],
    }
}

/// Worst errors of the tabulated image against the exact one, both relative to the exact image's
/// peak: the largest absolute difference, and the difference of the summed light.
fn compare(scene: &Scene, cam: &Camera) -> (f64, f64) {
    let roi = Roi::full(cam);
    let s = sensor();
    let fast = render_radiance_roi(scene, cam, &s, roi, &RenderOptions::default());
    let slow = render_radiance_roi(scene, cam, &s, roi, &exact());
    let tot = |v: &[f64; 3]| v.iter().sum::<f64>();
    let peak = slow.data.iter().map(tot).fold(0.0, f64::max);
    let worst = fast
        .data
        .iter()
        .zip(&slow.data)
        .map(|(a, b)| (tot(a) - tot(b)).abs())
        .fold(0.0, f64::max);
    let sum_fast: f64 = fast.data.iter().map(tot).sum();
    let sum_slow: f64 = slow.data.iter().map(tot).sum();
    (worst / peak, (sum_fast - sum_slow).abs() / sum_slow)
}

fn wide() -> Camera {
    Camera::pinhole(Intrinsics::centred(320, 240, 700.0)).unwrap()
}

fn narrow() -> Camera {
    Camera::pinhole(Intrinsics::centred(480, 270, 5600.0 / 4.0)).unwrap()
}

#[test]
fn tabulated_halo_matches_exact_evaluation() {
    let side = |r: f64| (Point3::new(-0.15 * r, 0.0, r), Vector3::x());
    let away = |r: f64| {
        (
            Point3::new(-0.15 * r, 0.02 * r, r),
            Vector3::new(1.0, 0.0, 1.0),
        )
    };
    let end_on = |r: f64| (Point3::new(0.01, -0.02, r), Vector3::new(0.08, 0.05, 1.0));
    let close = (Point3::new(-0.6, 0.2, 0.4), Vector3::new(1.0, -0.2, 0.3));
    let mut report = String::new();
    let mut worst: (f64, f64) = (0.0, 0.0);
    for c in [0.15, 0.4, 1.0] {
        for (name, rays, cam) in [
            ("side-on 2 m, wide", vec![side(2.0)], wide()),
            ("side-on 6 m, narrow", vec![side(6.0)], narrow()),
            ("45° away 3 m, wide", vec![away(3.0)], wide()),
            ("45° away 8 m, narrow", vec![away(8.0)], narrow()),
            ("nearly end-on 4 m", vec![end_on(4.0)], wide()),
            ("passing the camera", vec![close], wide()),
            ("paper pattern 4 m", Vec::new(), wide()),
        ] {
            let scene = if rays.is_empty() {
                let mut s = beams(c, &[side(2.0)]);
                s.patterns = vec![(
                    Pattern::paper(0.110, 30f64.to_radians()).unwrap(),
                    Pose::translation(0.0, 0.0, 4.0),
                )];
                s
            } else {
                beams(c, &rays)
            };
            let (px, sum) = compare(&scene, &cam);
            writeln!(
                report,
                "c {c} {name}: worst pixel {px:.2e} of peak, total {sum:.2e}"
            )
            .unwrap();
            worst = (worst.0.max(px), worst.1.max(sum));
        }
    }
    eprintln!("{report}");
    assert!(
        worst.0 < 0.01 && worst.1 < 0.005,
        "tabulated halo off the exact one:\n{report}"
    );
}

#[test]
fn tabulated_halo_with_hulls_and_in_a_window_matches_the_whole_frame() {
    let cam = Camera::pinhole(Intrinsics::centred(640, 360, 1400.0)).unwrap();
    let mut scene = beams(0.4, &[(Point3::new(-0.2, 0.0, 3.0), Vector3::x())]);
    scene.patterns.push((
        Pattern::paper(0.110, 30f64.to_radians()).unwrap(),
        Pose::translation(0.3, 0.1, 4.0),
    ));
    let axis_along_view = Matrix3::new(0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    scene.hulls.push((
        HullSilhouette::remus100(),
        pose_from_matrix(&axis_along_view, &Vector3::new(0.3, 0.1, 4.7)).unwrap(),
    ));
    let (px, sum) = compare(&scene, &cam);
    assert!(
        px < 0.01 && sum < 0.005,
        "worst pixel {px:.2e}, total {sum:.2e}"
    );
    let s = sensor();
    let opts = RenderOptions::default();
    let full = render_radiance_roi(&scene, &cam, &s, Roi::full(&cam), &opts);
    let roi = Roi {
        x0: 250,
        y0: 120,
        width: 200,
        height: 110,
    };
    let part = render_radiance_roi(&scene, &cam, &s, roi, &opts);
    for y in 0..roi.height {
        for x in 0..roi.width {
            let bits = |v: [f64; 3]| v.map(f64::to_bits);
            assert_eq!(
                bits(part.get(x, y)),
                bits(full.get(x + roi.x0, y + roi.y0)),
                "pixel ({}, {})",
                x + roi.x0,
                y + roi.y0
            );
        }
    }
}
