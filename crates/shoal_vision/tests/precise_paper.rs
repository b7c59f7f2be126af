//! The paper's simulation (Fig. 3): 1920×1080, f = 5600 px, 110 mm square, beams drawn as
//! anti-aliased 3-px lines; the default mode over the paper's three sweeps must reach these
//! targets: translation error ≤ 0.5 % (median ≤ 0.2 %), rotation error ≤ 3° for β < 20° and
//! ≤ 1° for β ≥ 20°.
#![allow(
    clippy::unwrap_used,
    clippy::format_push_string,
    clippy::must_use_candidate,
    clippy::uninlined_format_args
)]

mod precise_support;

use precise_support::{errors, paper_camera, paper_lights, paper_pose, paper_style};
use shoal_vision::{Mode, Target, estimate};

fn run(theta_deg: f64, range_m: f64, yaw_deg: f64) -> (f64, f64) {
    let camera = paper_camera();
    let pose = paper_pose(range_m, yaw_deg);
    let lights = paper_lights(theta_deg, pose, 450.0);
    let img = paper_style(&camera, &lights, 0.6);
    if let Some(dir) = std::env::var_os("SHOAL_SAVE_PNG") {
        img.save(
            std::path::Path::new(&dir).join(format!("paper_{theta_deg}_{range_m}_{yaw_deg}.png")),
        )
        .unwrap();
    }
    let target = Target::new(camera, lights.pattern.clone(), 450.0);
    match estimate(&img, &target, Mode::Default) {
        Ok(e) => errors(&e.camera_from_pattern, &pose),
        Err(e) => panic!("θ {theta_deg} R {range_m} β {yaw_deg}: {e}"),
    }
}

#[test]
fn paper_sweeps_meet_the_targets() {
    let mut points = Vec::new();
    for theta in [
        10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0,
    ] {
        points.push((theta, 10.0, 0.0));
    }
    for r in [2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0] {
        points.push((30.0, r, 0.0));
    }
    for b in [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0] {
        points.push((30.0, 10.0, b));
    }
    let mut t_errs = Vec::new();
    for &(th, r, b) in &points {
        let (et, er) = run(th, r, b);
        eprintln!(
            "θ {th:>4} R {r:>4} β {b:>4}: t {:.4} %  rot {:.3}°",
            100.0 * et,
            er.to_degrees()
        );
        t_errs.push(et);
        assert!(
            et <= 0.005,
            "θ {th} R {r} β {b}: translation error {:.3} %",
            100.0 * et
        );
        let bound = if b < 20.0 { 3.0 } else { 1.0 };
        assert!(
            er.to_degrees() <= bound,
            "θ {th} R {r} β {b}: rotation error {:.3}°",
            er.to_degrees()
        );
    }
    t_errs.sort_by(f64::total_cmp);
    let median = t_errs[t_errs.len() / 2];
    assert!(
        median <= 0.002,
        "median translation error {:.3} %",
        100.0 * median
    );
}

/// The same sweeps on the team's drawing of the paper's figures (`shoal_optics::paper_style`,
/// beams drawn to 4× their real crossing), same targets.
#[test]
fn paper_sweeps_on_shoal_optics_drawing() {
    let camera = paper_camera();
    let mut points = Vec::new();
    for theta in [10.0, 20.0, 30.0, 40.0, 50.0, 60.0] {
        points.push((theta, 10.0, 0.0));
    }
    for r in [2.0, 5.0, 10.0, 15.0, 20.0] {
        points.push((30.0, r, 0.0));
    }
    for b in [10.0, 20.0, 40.0, 60.0, 70.0] {
        points.push((30.0, 10.0, b));
    }
    let mut t_errs = Vec::new();
    for &(th, r, b) in &points {
        let pose = paper_pose(r, b);
        let pattern = shoal_math::PatternGeometry::paper(0.110, f64::to_radians(th)).unwrap();
        let img = shoal_optics::paper_style::draw(
            &camera,
            &pattern,
            &pose,
            &shoal_optics::paper_style::PaperStyle::default(),
        )
        .unwrap();
        let target = Target::new(camera, pattern, 450.0);
        let e = estimate(&img, &target, Mode::Default)
            .unwrap_or_else(|e| panic!("θ {th} R {r} β {b}: {e}"));
        let (et, er) = errors(&e.camera_from_pattern, &pose);
        eprintln!(
            "optics drawing θ {th:>4} R {r:>4} β {b:>4}: t {:.4} %  rot {:.3}°",
            100.0 * et,
            er.to_degrees()
        );
        assert!(
            et <= 0.005,
            "θ {th} R {r} β {b}: translation {:.3} %",
            100.0 * et
        );
        let bound = if b < 20.0 { 3.0 } else { 1.0 };
        assert!(
            er.to_degrees() <= bound,
            "θ {th} R {r} β {b}: rotation {:.3}°",
            er.to_degrees()
        );
        t_errs.push(et);
    }
    t_errs.sort_by(f64::total_cmp);
    assert!(t_errs[t_errs.len() / 2] <= 0.002);
}
