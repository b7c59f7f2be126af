//! Where paper mode's error comes from (VIOVG Fig. 3 setup: 1920×1080, f = 5600 px, 110 mm
//! square, θ = 30°, R = 10 m).
//!
//! Invariant checked: P3P with the fourth point choosing (the paper's solver) is exact on exact
//! crossings, so the pose error of the pipeline is what its crossings' pixel error makes of it.
//! Face-on, four coplanar points barely fix the tilt: crossings displaced by 0.5 px RMS (about what
//! the Hough stage's integer, 0.5°-quantised lines leave, see the sweep's `wing_light_rms_px`) give
//! rotation errors of degrees, while at 30° yaw the same noise costs far less rotation.
#![allow(clippy::unwrap_used)]

use nalgebra::{Point2, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use shoal_math::pattern::{CrossingTolerance, PatternGeometry};
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_vision::paper::p3p::p3p_candidates;
use shoal_vision::paper::registration::SymmetryRule;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median rotation error (°) of the paper's solver over seeded trials with crossings displaced
/// by Gaussian noise of `sigma_px` per axis.
fn rotation_error(beta_deg: f64, sigma_px: f64) -> f64 {
    let cam = Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap();
    let pattern = PatternGeometry::paper(0.110, 30f64.to_radians()).unwrap();
    let wl = pattern.wing_lights(CrossingTolerance::default());
    let pts: Vec<_> = wl.iter().map(|w| w.point).collect();
    let truth = Pose::from_parts(
        Translation3::new(0.0, 0.0, 10.0),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), beta_deg.to_radians()),
    );
    let clean: Vec<Point2<f64>> = pts
        .iter()
        .map(|p| cam.project(&(truth * p)).unwrap())
        .collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
    // Box–Muller standard normal.
    let mut gauss = move || {
        let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
        let v: f64 = rng.random_range(0.0..1.0);
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let rule = SymmetryRule::default();
    let errs: Vec<f64> = (0..200)
        .map(|_| {
            let img: Vec<Point2<f64>> = clean
                .iter()
                .map(|p| Point2::new(p.x + sigma_px * gauss(), p.y + sigma_px * gauss()))
                .collect();
            let best = p3p_candidates(&cam, &img, &pts)
                .into_iter()
                .find(|c| rule.accepts(&c.pose))
                .unwrap();
            best.pose.rotation.angle_to(&truth.rotation).to_degrees()
        })
        .collect();
    median(errs)
}

#[test]
fn rotation_error_comes_from_the_crossings() {
    let exact = rotation_error(0.0, 0.0);
    assert!(exact < 1e-6, "exact crossings: {exact}°");
    let face_on = rotation_error(0.0, 0.5);
    let yawed = rotation_error(30.0, 0.5);
    eprintln!("0.5 px noise: face-on median {face_on:.2}°, 30° yaw median {yawed:.2}°");
    assert!(face_on > 2.0, "face-on, 0.5 px: {face_on}°");
    assert!(
        yawed < face_on / 3.0,
        "30° yaw, 0.5 px: {yawed}° vs face-on {face_on}°"
    );
}
