//! Realistic frames (seeded, generated in the test): attenuation c ∈ {0.15, 0.4, 1.0} m⁻¹, range
//! 2–20 m, yaw ±60°, pitch ±15°, roll ±10°, the pattern anywhere across the field of view (beams
//! may leave the frame), half of the frames with a distractor pattern of another wavelength, a
//! hull hiding the beam roots in a third, defocus, veiling light with a gradient, shot and read
//! noise; the paper's camera (f = 5600 px, 1920×1080) and a wide one (f = 1400 px, 1280×720).
//! Invariants checked: of the frames whose dimmest beam has a peak SNR ≥ 8, at least 95 % are
//! answered within 1 % translation and 3° rotation error; no frame at all is answered "ok" with a
//! translation error above 10 %.
#![allow(
    clippy::unwrap_used,
    clippy::format_push_string,
    clippy::must_use_candidate,
    clippy::uninlined_format_args
)]

mod precise_support;

use nalgebra::{Translation3, UnitQuaternion};
use precise_support::{
    Lights, PoseSpread, Scene, errors, paper_camera, paper_lights, random_pose, render,
};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_vision::{Mode, Target, estimate};

/// Poses of these frames: yaw ±60°, pitch ±15°, roll ±10°, the origin anywhere in the middle
/// 60 % of the view.
const WIDE: PoseSpread = PoseSpread {
    yaw_deg: 60.0,
    pitch_deg: 15.0,
    roll_deg: 10.0,
    centre: (0.2, 0.8),
};

pub struct Case {
    pub scene: Scene,
    pub seed: u64,
}

fn wide_camera() -> Camera {
    Camera::pinhole(Intrinsics::centred(1280, 720, 1400.0)).unwrap()
}

pub fn cases(n: usize, seed: u64) -> Vec<Case> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let camera = if i % 2 == 0 {
                paper_camera()
            } else {
                wide_camera()
            };
            let c = [0.15, 0.4, 1.0][(i / 2) % 3];
            let range = (2f64.ln() + rng.random::<f64>() * (10f64).ln()).exp();
            let pose = random_pose(&mut rng, &camera, range, &WIDE);
            let target = paper_lights(30.0, pose, 450.0);
            let distractor = ((i / 6) % 2 == 1).then(|| {
                let r2 = rng.random_range(2.0..20.0);
                let p2 = random_pose(&mut rng, &camera, r2, &WIDE);
                Lights {
                    wavelength_nm: if i % 4 < 2 { 520.0 } else { 638.0 },
                    ..paper_lights(30.0, p2, 520.0)
                }
            });
            let veil = 6.0 + 20.0 * c;
            let scene = Scene {
                camera,
                target,
                distractor,
                attenuation_per_m: c,
                phase_g: 0.85,
                beam_radius_m: 0.0015,
                divergence_rad: 0.001,
                blur_px: rng.random_range(0.3..1.5),
                veiling_dn: [0.3 * veil, 0.9 * veil, veil],
                gradient: [rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6)],
                read_noise_dn: 1.5,
                gain: 0.3,
                hull_radius_m: if i % 3 == 0 { 0.09 } else { 0.0 },
                peak_dn: (230.0 * (-c * range / 8.0).exp()).clamp(20.0, 230.0),
            };
            Case {
                scene,
                seed: seed.wrapping_mul(1000).wrapping_add(i as u64),
            }
        })
        .collect()
}

#[test]
fn realistic_frames_meet_the_targets() {
    let list = cases(240, 7);
    let (mut eligible, mut good, mut ok_total, mut worst_ok) = (0usize, 0usize, 0usize, 0.0f64);
    let mut report = String::new();
    for (i, case) in list.iter().enumerate() {
        let r = render(&case.scene, case.seed);
        let snr = r.beam_snr.iter().copied().fold(f64::MAX, f64::min);
        let t = &case.scene.target;
        let target = Target::new(case.scene.camera, t.pattern.clone(), t.wavelength_nm);
        let result = estimate(&r.image, &target, Mode::Default);
        let truth = t.camera_from_pattern;
        let line = match &result {
            Ok(e) => {
                let (et, er) = errors(&e.camera_from_pattern, &truth);
                ok_total += 1;
                worst_ok = worst_ok.max(et);
                let within = et <= 0.01 && er.to_degrees() <= 3.0;
                if snr >= 8.0 {
                    eligible += 1;
                    good += usize::from(within);
                }
                format!(
                    "ok t {:.3}% r {:.2}° {}",
                    100.0 * et,
                    er.to_degrees(),
                    if within { "" } else { "OUT" }
                )
            }
            Err(e) => {
                eligible += usize::from(snr >= 8.0);
                format!("no pose: {e}")
            }
        };
        if let Some(dir) = std::env::var_os("SHOAL_SAVE_PNG") {
            r.image
                .save(std::path::Path::new(&dir).join(format!("real_{i}.png")))
                .unwrap();
        }
        report.push_str(&format!(
            "#{i:>3} f {:>4} c {:.2} R {:>5.2} snr {:>6.1} distr {} : {line}\n",
            case.scene.camera.intrinsics.fx,
            case.scene.attenuation_per_m,
            truth.translation.vector.norm(),
            snr,
            u8::from(case.scene.distractor.is_some()),
        ));
    }
    eprintln!("{report}");
    eprintln!(
        "eligible {eligible}, good {good}, ok {ok_total}, worst ok translation {:.3} %",
        100.0 * worst_ok
    );
    assert!(eligible >= 60, "too few frames with SNR ≥ 8: {eligible}");
    assert!(
        good as f64 >= 0.95 * eligible as f64,
        "{good} of {eligible} within 1 % and 3°"
    );
    assert!(
        worst_ok <= 0.10,
        "a frame answered ok with {:.1} % error",
        100.0 * worst_ok
    );
}

/// Debug helper: `SHOAL_CASE=i cargo test --test realistic_frames debug_case -- --ignored`.
#[test]
#[ignore = "diagnostics only"]
fn debug_case() {
    let i: usize = std::env::var("SHOAL_CASE").unwrap().parse().unwrap();
    let list = cases(240, 7);
    let case = &list[i];
    let r = render(&case.scene, case.seed);
    let t = &case.scene.target;
    let target = Target::new(case.scene.camera, t.pattern.clone(), t.wavelength_nm);
    let p = shoal_vision::precise::PreciseParams::default();
    let det = shoal_vision::precise::detect(&r.image, &target, &p).unwrap();
    let m =
        shoal_vision::precise::colour::Matched::new(target.spectral.grey_weights(450.0), true, 1.0);
    let co = shoal_vision::precise::coarse::detect(&r.image, &m, &p.coarse);
    for l in &co.lines {
        eprintln!(
            "coarse {:?} {:?} {:.0}..{:.0} votes {}",
            l.at(l.t0),
            l.at(l.t1),
            l.t0,
            l.t1,
            l.votes
        );
    }
    for l in &det.lines {
        eprintln!(
            "line n {:?} d {:.2} a {:?} b {:?} bright {:.1} snr {:.1} w {:.2} sec {} rms {:.3} cov {:?}",
            l.normal.as_slice(),
            l.d,
            l.a.as_slice(),
            l.b.as_slice(),
            l.brightness,
            l.peak_snr,
            l.width_px,
            l.sections,
            l.rms_px,
            l.covariance.as_slice()
        );
    }
    let truth = t.camera_from_pattern;
    for (k, laser) in t.pattern.lasers.iter().enumerate() {
        let l = laser.transformed(&truth);
        let a = case.scene.camera.project(&l.at(0.0));
        let b = case.scene.camera.project(&l.at(1.0));
        eprintln!("truth beam {k}: {a:?} -> {b:?}");
    }
    eprintln!("snr {:?}", r.beam_snr);
    eprintln!(
        "{:?}",
        estimate(&r.image, &target, Mode::Default).map(|e| errors(&e.camera_from_pattern, &truth))
    );
}

#[test]
#[ignore = "diagnostics only"]
fn debug_candidates() {
    use shoal_vision::precise::{model::PatternModel, refine::Pinhole, register};
    let i: usize = std::env::var("SHOAL_CASE").unwrap().parse().unwrap();
    let list = cases(240, 7);
    let case = &list[i];
    let r = render(&case.scene, case.seed);
    let t = &case.scene.target;
    let target = Target::new(case.scene.camera, t.pattern.clone(), t.wavelength_nm);
    let p = shoal_vision::precise::PreciseParams::default();
    let det = shoal_vision::precise::detect(&r.image, &target, &p).unwrap();
    let model = PatternModel::new(&t.pattern).unwrap();
    let ki = case.scene.camera.intrinsics;
    let k = Pinhole {
        fx: ki.fx,
        fy: ki.fy,
        cx: ki.cx,
        cy: ki.cy,
    };
    let truth = t.camera_from_pattern;
    for c in register::candidates(&k, &model, &det.lines, &p.register) {
        let pose = shoal_vision::precise::ippe::PlanarPose {
            rotation: c.refined.pose.rotation,
            translation: c.refined.pose.translation,
        };
        let est = Pose::from_parts(
            Translation3::from(pose.translation),
            UnitQuaternion::from_matrix(&pose.rotation),
        );
        let (sr, st) = shoal_vision::precise::refine::sigmas(&c.refined.covariance);
        eprintln!(
            "assign {:?} chi2 {:.1} m {} err {:?} sig {:.2}° {:.3}% linerms {:.3} ptrms {:.3}",
            c.assign,
            c.refined.chi2,
            c.refined.residuals,
            errors(&est, &truth),
            sr.to_degrees(),
            100.0 * st / pose.translation.norm(),
            c.problem.line_rms_px(&model, &pose),
            c.problem.point_rms_px(&model, &pose)
        );
        let tp = shoal_vision::precise::ippe::PlanarPose {
            rotation: truth.rotation.to_rotation_matrix().into_inner(),
            translation: truth.translation.vector,
        };
        let mut rr = Vec::new();
        c.problem.residuals(&model, &tp, &mut rr);
        eprintln!(
            "   at truth: chi2 {:.1} linerms {:.3} ptrms {:.3} res {:?}",
            rr.iter().map(|x| x * x).sum::<f64>(),
            c.problem.line_rms_px(&model, &tp),
            c.problem.point_rms_px(&model, &tp),
            rr
        );
        let mut rr2 = Vec::new();
        c.problem.residuals(&model, &pose, &mut rr2);
        eprintln!("   at est: res {:?}", rr2);
        for (wi, m, _) in &c.problem.points {
            eprintln!("   wing {wi} measured {:?}", m.as_slice());
        }
    }
    for w in &model.wings {
        let x = truth * nalgebra::Point3::from(w.point);
        eprintln!(
            "truth wing {:?} at {:?}",
            w.beams,
            case.scene.camera.project(&x)
        );
    }
}
