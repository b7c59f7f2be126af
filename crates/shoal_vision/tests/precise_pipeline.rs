//! End-to-end behaviour of the default mode on synthetic frames:
//! - a pattern of another wavelength alone in view is not mistaken for the target (no pose);
//! - grey images (R = G = B) still give the pose (the colour test is off);
//! - a distorted wide-angle camera gives the pose (the image is undistorted first) and the
//!   reported wing lights land on the true, distorted projections;
//! - the symmetry rule: without power information the twin with R₃₃ > 0 and the largest R₂₂ is
//!   returned; with unequal beam powers the true pose is returned even against the rule.
#![allow(clippy::unwrap_used)]

mod precise_support;

use nalgebra::{Translation3, UnitQuaternion, Vector3};
use precise_support::{Lights, Scene, errors, paper_camera, paper_lights, render};
use shoal_math::{Camera, Distortion, Intrinsics, Pose};
use shoal_vision::{Mode, Target, estimate};

fn scene(camera: Camera, pose: Pose) -> Scene {
    Scene {
        camera,
        target: paper_lights(30.0, pose, 450.0),
        distractor: None,
        attenuation_per_m: 0.4,
        phase_g: 0.85,
        beam_radius_m: 0.0015,
        divergence_rad: 0.001,
        blur_px: 0.7,
        veiling_dn: [4.0, 12.0, 14.0],
        gradient: [0.3, 0.2],
        read_noise_dn: 1.5,
        gain: 0.3,
        hull_radius_m: 0.0,
        peak_dn: 200.0,
    }
}

fn pose(t: [f64; 3], yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Pose {
    Pose::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw_deg.to_radians())
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), pitch_deg.to_radians())
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll_deg.to_radians()),
    )
}

fn target_of(s: &Scene) -> Target {
    Target::new(s.camera, s.target.pattern.clone(), s.target.wavelength_nm)
}

#[test]
fn another_wavelength_alone_is_not_the_target() {
    for wl in [520.0, 638.0] {
        let mut s = scene(paper_camera(), pose([0.1, 0.0, 8.0], 25.0, 5.0, 0.0));
        s.target.wavelength_nm = wl; // drawn in another colour …
        let img = render(&s, 3).image;
        let mut target = target_of(&s);
        target.wavelength_nm = 450.0; // … while the estimator looks for 450 nm.
        let r = estimate(&img, &target, Mode::Default);
        assert!(
            r.is_err(),
            "{wl} nm pattern taken for the 450 nm target: {r:?}"
        );
        // Looking for the right wavelength finds it.
        target.wavelength_nm = wl;
        let e = estimate(&img, &target, Mode::Default).unwrap();
        let (et, er) = errors(&e.camera_from_pattern, &s.target.camera_from_pattern);
        assert!(et < 0.01 && er.to_degrees() < 3.0, "{wl} nm: {et} {er}");
    }
}

#[test]
fn grey_images_work() {
    let s = scene(paper_camera(), pose([-0.2, 0.1, 9.0], -35.0, 8.0, 4.0));
    let rgb = render(&s, 4).image;
    // A monochrome sensor sees the 450 nm beams fully: its grey level is the blue channel.
    let grey = image::GrayImage::from_fn(rgb.width(), rgb.height(), |x, y| {
        image::Luma([rgb.get_pixel(x, y)[2]])
    });
    let img = image::DynamicImage::ImageLuma8(grey).to_rgb8();
    let e = estimate(&img, &target_of(&s), Mode::Default).unwrap();
    let (et, er) = errors(&e.camera_from_pattern, &s.target.camera_from_pattern);
    assert!(et < 0.01 && er.to_degrees() < 3.0, "{et} {er}");
}

#[test]
fn distorted_wide_camera() {
    let camera = Camera::new(
        Intrinsics::centred(1280, 720, 1400.0),
        Some(Distortion::from_array([-0.12, 0.03, 0.0005, -0.0003, 0.0])),
    )
    .unwrap();
    for (t, yaw) in [([0.6, -0.3, 4.0], 30.0), ([-0.9, 0.4, 6.0], -45.0)] {
        let s = scene(camera, pose(t, yaw, 5.0, -3.0));
        let img = render(&s, 5).image;
        let e = estimate(&img, &target_of(&s), Mode::Default).unwrap();
        let truth = s.target.camera_from_pattern;
        let (et, er) = errors(&e.camera_from_pattern, &truth);
        assert!(et < 0.01 && er.to_degrees() < 3.0, "{t:?}: {et} {er}");
        let wl = s
            .target
            .pattern
            .wing_lights(shoal_math::pattern::CrossingTolerance::default());
        for (w, px) in wl.iter().zip(&e.wing_lights_px) {
            let p = camera.project(&(truth * w.point)).unwrap();
            assert!((p - px).norm() < 1.0, "wing light at {px} instead of {p}");
        }
    }
}

#[test]
fn symmetry_rule_and_unequal_powers() {
    // Upside down (roll 180°): R₂₂ < 0, against the rule.
    let truth = pose([0.1, -0.05, 7.0], 20.0, 0.0, 180.0);
    let mut s = scene(paper_camera(), truth);
    s.target.powers = vec![1.0, 0.5, 0.5, 1.0];
    let img = render(&s, 6).image;
    let mut target = target_of(&s);
    // Without power information: the rule's twin (the pattern turned upright, R₂₂ > 0).
    let e = estimate(&img, &target, Mode::Default).unwrap();
    let r = e.camera_from_pattern.rotation.to_rotation_matrix();
    assert!(r[(2, 2)] > 0.0 && r[(1, 1)] > 0.0, "rule not applied: {r}");
    let (et, er) = errors(&e.camera_from_pattern, &truth);
    assert!(et < 0.01, "the twin has the same position: {et}");
    assert!(er.to_degrees() > 170.0, "{}", er.to_degrees());
    // With the powers: the true pose.
    target.relative_power = Some(s.target.powers.clone());
    let e = estimate(&img, &target, Mode::Default).unwrap();
    let (et, er) = errors(&e.camera_from_pattern, &truth);
    assert!(
        et < 0.01 && er.to_degrees() < 3.0,
        "{et} {}",
        er.to_degrees()
    );
}

#[test]
fn distractor_in_view_is_ignored() {
    let mut s = scene(paper_camera(), pose([0.25, 0.05, 9.0], 30.0, -5.0, 3.0));
    s.distractor = Some(Lights {
        wavelength_nm: 520.0,
        ..paper_lights(30.0, pose([-0.2, -0.02, 7.0], -20.0, 0.0, 0.0), 520.0)
    });
    let img = render(&s, 7).image;
    let e = estimate(&img, &target_of(&s), Mode::Default).unwrap();
    let (et, er) = errors(&e.camera_from_pattern, &s.target.camera_from_pattern);
    assert!(et < 0.01 && er.to_degrees() < 3.0, "{et} {er}");
    assert!(e.covariance.is_some());
    assert!(e.reprojection_rms_px < 0.5);
}
