//! Realistic frames from shoal's physical renderer (`shoal_optics::render`: single-scattering
//! beam radiance, veiling light, hulls, vignetting, defocus, shot and read noise, 8-bit
//! quantisation), seeded and generated in the test: c ∈ {0.15, 0.4, 1.0} m⁻¹, range 2–20 m,
//! yaw ±60°, pitch ±15°, roll ±10°, the pattern anywhere across the field of view, half of the
//! frames with a distractor pattern of another wavelength (520 or 638 nm), a REMUS-sized hull
//! through the pattern in a third (it hides the beam roots), the paper's camera (f = 5600 px,
//! 1920×1080) and a wide one (f = 1400 px, 1280×720).
//!
//! Invariants: of the frames whose dimmest beam has a peak SNR ≥ 8 (the 75th percentile, over
//! the beam's in-frame length up to 1.5× its wing-light crossing, of the noise-free ridge height
//! over the local background divided by the shot + read noise sigma there), at least 95 % are
//! answered within 1 % translation and 3° rotation error; no frame is answered "ok" with a
//! translation error above 10 %.
#![allow(
    clippy::unwrap_used,
    clippy::format_push_string,
    clippy::must_use_candidate,
    clippy::uninlined_format_args
)]

mod precise_support;

use nalgebra::{Translation3, UnitQuaternion, Vector2, Vector3};
use precise_support::{PoseSpread, random_pose};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_optics::{HullSilhouette, Pattern, Scene, SensorParams, Water};
use shoal_vision::{Mode, Target, estimate};

/// Poses of these frames: yaw ±60°, pitch ±15°, roll ±10°, the origin anywhere in the middle
/// 60 % of the view.
const WIDE: PoseSpread = PoseSpread {
    yaw_deg: 60.0,
    pitch_deg: 15.0,
    roll_deg: 10.0,
    centre: (0.2, 0.8),
};

struct Case {
    camera: Camera,
    scene: Scene,
    sensor: SensorParams,
    truth: Pose,
    seed: u64,
}

fn cases(n: usize, seed: u64) -> Vec<Case> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let pattern = |wl: f64| {
        Pattern::paper(0.110, 30f64.to_radians())
            .unwrap()
            .with_wavelength(wl)
            .unwrap()
    };
    (0..n)
        .map(|i| {
            let camera = if i % 2 == 0 {
                Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap()
            } else {
                Camera::pinhole(Intrinsics::centred(1280, 720, 1400.0)).unwrap()
            };
            let c = [0.15, 0.4, 1.0][(i / 2) % 3];
            let range = (2f64.ln() + rng.random::<f64>() * 10f64.ln()).exp();
            let truth = random_pose(&mut rng, &camera, range, &WIDE);
            let mut patterns = vec![(pattern(450.0), truth)];
            if (i / 6) % 2 == 1 {
                let r2 = rng.random_range(2.0..20.0);
                let p2 = random_pose(&mut rng, &camera, r2, &WIDE);
                patterns.push((pattern(if i % 4 < 2 { 520.0 } else { 638.0 }), p2));
            }
            let mut hulls = Vec::new();
            if i % 3 == 0 {
                // The lasers ring the hull's mid-section; the hull's axis is the pattern's z.
                let pattern_from_hull = Pose::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(
                        &Vector3::y_axis(),
                        -std::f64::consts::FRAC_PI_2,
                    ),
                );
                hulls.push((HullSilhouette::remus100(), truth * pattern_from_hull));
            }
            let water =
                Water::new(c, c * shoal_optics::water::DEFAULT_SCATTERING_ALBEDO, 450.0).unwrap();
            let sensor = SensorParams {
                defocus_sigma_px: rng.random_range(0.3..1.5),
                ..SensorParams::default()
            };
            Case {
                camera,
                scene: Scene {
                    water,
                    patterns,
                    hulls,
                },
                sensor,
                truth,
                seed: 1000 + i as u64,
            }
        })
        .collect()
}

/// Peak SNR of each target beam (see the module doc).
fn beam_snr(case: &Case, clean: &image::RgbImage) -> Vec<f64> {
    let (pattern, truth) = &case.scene.patterns[0];
    let resp = case.sensor.response.rgb(pattern.wavelength_nm);
    let ch = (0..3).max_by(|&a, &b| resp[a].total_cmp(&resp[b])).unwrap();
    let fw = case.sensor.full_well_electrons;
    let read = case.sensor.read_noise_electrons;
    let (w, h) = clean.dimensions();
    let at = |p: Vector2<f64>| -> Option<f64> {
        let (x, y) = (p.x.round(), p.y.round());
        (x >= 0.0 && y >= 0.0 && x < f64::from(w) && y < f64::from(h))
            .then(|| f64::from(clean.get_pixel(x as u32, y as u32)[ch]))
    };
    let geometry = &pattern.geometry;
    let reach = geometry
        .wing_lights(shoal_math::pattern::CrossingTolerance::default())
        .iter()
        .filter(|w| w.kind == shoal_math::WingLightKind::Real)
        .map(|w| w.arc_lengths.0.max(w.arc_lengths.1))
        .fold(0.2, f64::max)
        * 1.5;
    geometry
        .lasers
        .iter()
        .map(|laser| {
            let l = laser.transformed(truth);
            let mut snrs = Vec::new();
            for k in 0..=100 {
                let s = reach * f64::from(k) / 100.0;
                let (Some(p), Some(q)) = (
                    case.camera.project(&l.at(s)),
                    case.camera.project(&l.at(s + 0.01)),
                ) else {
                    continue;
                };
                let p = Vector2::new(p.x, p.y);
                let d = Vector2::new(q.x, q.y) - p;
                if d.norm() < 1e-9 {
                    continue;
                }
                let n = Vector2::new(-d.y, d.x).normalize();
                let Some(_) = at(p) else { continue };
                let peak = (-2..=2)
                    .filter_map(|o| at(p + n * f64::from(o)))
                    .fold(0.0, f64::max);
                let bg: Vec<f64> = [-10.0, 10.0]
                    .iter()
                    .filter_map(|o| at(p + n * *o))
                    .collect();
                if bg.is_empty() {
                    continue;
                }
                let bg = bg.iter().sum::<f64>() / bg.len() as f64;
                let electrons = peak / 255.0 * fw;
                let sigma_dn = (electrons + read * read).sqrt() * 255.0 / fw;
                snrs.push((peak - bg).max(0.0) / sigma_dn.max(1e-9));
            }
            snrs.sort_by(f64::total_cmp);
            snrs.get(snrs.len() * 3 / 4).copied().unwrap_or(0.0)
        })
        .collect()
}

#[test]
fn renderer_frames_meet_the_targets() {
    let list = cases(216, 21);
    let (mut eligible, mut good, mut worst_ok) = (0usize, 0usize, 0.0f64);
    let mut report = String::new();
    for (i, case) in list.iter().enumerate() {
        let img = shoal_optics::render(&case.scene, &case.camera, &case.sensor, case.seed);
        let clean_sensor = SensorParams {
            noise: false,
            ..case.sensor
        };
        let clean = shoal_optics::render(&case.scene, &case.camera, &clean_sensor, case.seed);
        let snr = beam_snr(case, &clean).into_iter().fold(f64::MAX, f64::min);
        let p = &case.scene.patterns[0].0;
        let target = Target::new(case.camera, p.geometry.clone(), p.wavelength_nm);
        let result = estimate(&img, &target, Mode::Default);
        let line = match &result {
            Ok(e) => {
                let et = shoal_math::pose::relative_translation_error(
                    &e.camera_from_pattern,
                    &case.truth,
                );
                let er = e
                    .camera_from_pattern
                    .rotation
                    .angle_to(&case.truth.rotation)
                    .to_degrees();
                worst_ok = worst_ok.max(et);
                let within = et <= 0.01 && er <= 3.0;
                if snr >= 8.0 {
                    eligible += 1;
                    good += usize::from(within);
                }
                format!(
                    "ok t {:.3}% r {er:.2}° {}",
                    100.0 * et,
                    if within { "" } else { "OUT" }
                )
            }
            Err(e) => {
                eligible += usize::from(snr >= 8.0);
                format!("no pose: {e}")
            }
        };
        if let Some(dir) = std::env::var_os("SHOAL_SAVE_PNG") {
            img.save(std::path::Path::new(&dir).join(format!("rend_{i}.png")))
                .unwrap();
        }
        report.push_str(&format!(
            "#{i} f {} c {:.2} R {:.2} snr {snr:.1} others {} hull {} : {line}\n",
            case.camera.intrinsics.fx,
            case.scene.water.attenuation_per_m,
            case.truth.translation.vector.norm(),
            case.scene.patterns.len() - 1,
            case.scene.hulls.len(),
        ));
    }
    eprintln!("{report}");
    eprintln!(
        "eligible {eligible}, good {good}, worst ok translation {:.3} %",
        100.0 * worst_ok
    );
    assert!(eligible >= 40, "too few frames with SNR ≥ 8: {eligible}");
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

/// Diagnostics: `SHOAL_CASE=i cargo test --test realistic_renderer debug_case -- --ignored`.
#[test]
#[ignore = "diagnostics only"]
fn debug_case() {
    let i: usize = std::env::var("SHOAL_CASE").unwrap().parse().unwrap();
    let list = cases(216, 21);
    let case = &list[i];
    let img = shoal_optics::render(&case.scene, &case.camera, &case.sensor, case.seed);
    let p = &case.scene.patterns[0].0;
    let target = Target::new(case.camera, p.geometry.clone(), p.wavelength_nm);
    let img = if std::env::var_os("SHOAL_CLEAN").is_some() {
        let clean = SensorParams {
            noise: false,
            ..case.sensor
        };
        shoal_optics::render(&case.scene, &case.camera, &clean, case.seed)
    } else {
        img
    };
    let det = shoal_vision::precise::detect(
        &img,
        &target,
        &shoal_vision::precise::PreciseParams::default(),
    )
    .unwrap();
    eprintln!("pixel sigma {}", det.pixel_sigma);
    if let Some(l) = det.lines.get(3) {
        let d = l.direction();
        for k in 0..40 {
            let t = l.along(l.a) + f64::from(k) * 12.0 * (l.along(l.b) - l.along(l.a)).signum();
            let q = l.normal * l.d + d * t;
            let row: Vec<u8> = (-3..=3)
                .map(|o| {
                    let r = q + l.normal * f64::from(o);
                    img.get_pixel(r.x.round() as u32, r.y.round() as u32)[2]
                })
                .collect();
            eprintln!("  at {:.0},{:.0}: {row:?}", q.x, q.y);
        }
    }
    for l in &det.lines {
        eprintln!(
            "line a {:?} b {:?} bright {:.1} snr {:.1} w {:.2} sec {} rms {:.3}",
            l.a.as_slice(),
            l.b.as_slice(),
            l.brightness,
            l.peak_snr,
            l.width_px,
            l.sections,
            l.rms_px
        );
    }
    for laser in &p.geometry.lasers {
        let l = laser.transformed(&case.truth);
        eprintln!(
            "truth {:?} -> {:?}",
            case.camera.project(&l.at(0.0)),
            case.camera.project(&l.at(1.0))
        );
    }
}
