//! The paper's pipeline on the paper's own simulation images (VIOVG, Fig. 3: 1920×1080,
//! f = 5600 px, centred principal point, 110 mm square, beams drawn anti-aliased 3 px wide).
//!
//! Invariant checked: on a noise-free drawing of the pattern at a known pose, the paper mode
//! finds four lines, registers the crossings to the right wing-lights and recovers the pose to
//! the accuracy the paper reports for its own simulation (translation < 4 %, rotation < 11°),
//! within 2× (< 8 %, < 22°), and it is deterministic.
#![allow(clippy::unwrap_used)]

use nalgebra::{Translation3, UnitQuaternion, Vector3};
use shoal_math::pattern::PatternGeometry;
use shoal_math::pose::relative_translation_error;
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_optics::paper_style::{PaperStyle, draw};
use shoal_vision::{Mode, Target, estimate};

fn setup(theta_deg: f64) -> (Camera, PatternGeometry) {
    (
        Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap(),
        PatternGeometry::paper(0.110, theta_deg.to_radians()).unwrap(),
    )
}

/// Camera at range `r` in front of the pattern, the pattern yawed by `beta` about the vertical.
fn pose(r: f64, beta_deg: f64) -> Pose {
    Pose::from_parts(
        Translation3::new(0.0, 0.0, r),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), beta_deg.to_radians()),
    )
}

fn run(theta_deg: f64, r: f64, beta_deg: f64) -> (f64, f64) {
    let (cam, pattern) = setup(theta_deg);
    let truth = pose(r, beta_deg);
    let img = draw(&cam, &pattern, &truth, &PaperStyle::default()).unwrap();
    let target = Target::new(cam, pattern, 450.0);
    let est = estimate(&img, &target, Mode::Paper).unwrap();
    let again = estimate(&img, &target, Mode::Paper).unwrap();
    assert_eq!(est, again, "deterministic");
    let t = relative_translation_error(&est.camera_from_pattern, &truth) * 100.0;
    let rot = est
        .camera_from_pattern
        .rotation
        .angle_to(&truth.rotation)
        .to_degrees();
    eprintln!(
        "θ {theta_deg}° R {r} m β {beta_deg}°: translation {t:.3} %, rotation {rot:.2}°, wing-lights {:?}",
        est.wing_lights_px
    );
    // Registered wing-lights near their true images.
    let wl = target
        .pattern
        .wing_lights(shoal_math::pattern::CrossingTolerance::default());
    for (w, px) in wl.iter().zip(&est.wing_lights_px) {
        let true_px = target.camera.project(&(truth * w.point)).unwrap();
        assert!((true_px - px).norm() < 5.0, "{true_px:?} vs {px:?}");
    }
    (t, rot)
}

#[test]
fn paper_setup_face_on_10m() {
    let (t, r) = run(30.0, 10.0, 0.0);
    assert!(t < 8.0 && r < 22.0, "translation {t} %, rotation {r}°");
}

/// Evenly spread points of the paper's three sweeps (θ 20–60° at 10 m; R 2–20 m at θ = 30°;
/// β 0–70°), each within twice the paper's reported bound for that sweep
/// (θ: 2.5 %, 10° for θ > 20°; R: 4 %, 11°; β: 3 %, 10°).
#[test]
fn paper_sweeps_within_twice_the_papers_bounds() {
    let cases = [
        (20.0, 10.0, 0.0, 2.5, 10.0),
        (40.0, 10.0, 0.0, 2.5, 10.0),
        (60.0, 10.0, 0.0, 2.5, 10.0),
        (30.0, 2.0, 0.0, 4.0, 11.0),
        (30.0, 11.0, 0.0, 4.0, 11.0),
        (30.0, 20.0, 0.0, 4.0, 11.0),
        (30.0, 10.0, 35.0, 3.0, 10.0),
        (30.0, 10.0, 70.0, 3.0, 10.0),
    ];
    for (theta, r, beta, tb, rb) in cases {
        let (t, rot) = run(theta, r, beta);
        assert!(
            t < 2.0 * tb && rot < 2.0 * rb,
            "θ {theta}° R {r} m β {beta}°: translation {t} % (bound {tb}), rotation {rot}° (bound {rb})"
        );
    }
}
