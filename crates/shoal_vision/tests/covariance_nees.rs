//! Is the default mode's pose covariance honest? Frames like the closed loop's (shoal_optics'
//! physical renderer, the closed loop's nose camera 1920×1080 at f = 1400 px, the default sensor
//! with shot and read noise, the paper's four-laser pattern at 450 nm), seeded and generated in
//! the test: range 3–12 m, modest relative attitude (yaw ±25°, pitch ±10°, roll ±8°), the pattern
//! anywhere in the middle of the view, water c ∈ {0.15, 0.40} m⁻¹, defocus 0.4–1.2 px. Three in
//! four frames show the formation pattern (0.11 m outlets at a REMUS 100 tail, the hull behind
//! it), a third of those with the next vehicle of the line 5 m further on (its lights in another
//! colour, its hull); one in four the docking station's pattern scaled to a 0.72 m rim (no hull).
//! Half of the frames (a third of the formation frames, every docking frame) are read out as the
//! closed loop's region-of-interest window (`readout_roi` in shoal_sim) around a predicted pose
//! 1 % of the range off, unless that window would cover most of the image.
//!
//! For every answered frame the error `e = (δφ, δt)` in the estimator's convention
//! (`R = exp([δφ]×) R̂`, `t = t̂ + δt`, camera frame) gives the normalised estimation error
//! squared `NEES = eᵀ P⁻¹ e` for the full 6×6 covariance and for its rotation and translation
//! blocks on their own. A consistent covariance has mean NEES equal to the degrees of freedom
//! (6, 3, 3) and per-component error/σ ratios of RMS 1.
//!
//! `covariance_is_consistent` asserts it over 96 frames; `nees_report` (ignored) prints the
//! per-frame table, summaries per kind of frame and the per-line consistency of the ridge fits
//! at the true pose.
#![allow(
    clippy::unwrap_used,
    clippy::format_push_string,
    clippy::uninlined_format_args
)]

mod precise_support;

use nalgebra::{Matrix2, Matrix3, Point2, Translation3, UnitQuaternion, Vector2, Vector3};
use precise_support::{PoseSpread, random_pose};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use shoal_math::{Camera, Intrinsics, PixelWindow, Pose, WindowMargins};
use shoal_optics::{HullSilhouette, Pattern, RenderOptions, Roi, Scene, SensorParams, Water};
use shoal_vision::{Estimate, Mode, Target, estimate};

/// Poses like the closed loop's: yaw ±25°, pitch ±10°, roll ±8°, the origin in the middle 40 %
/// of the view.
const CLOSED_LOOP: PoseSpread = PoseSpread {
    yaw_deg: 25.0,
    pitch_deg: 10.0,
    roll_deg: 8.0,
    centre: (0.3, 0.7),
};

struct Case {
    camera: Camera,
    scene: Scene,
    sensor: SensorParams,
    truth: Pose,
    /// The region-of-interest window the closed loop would read (None: the full frame).
    roi: Option<Roi>,
    /// Whether a second pattern (another colour) shows in the frame.
    distractor: bool,
    seed: u64,
}

/// The closed loop's nose camera (worlds/docking.toml, worlds/formation_line3.toml).
fn nose_camera() -> Camera {
    Camera::pinhole(Intrinsics::centred(1920, 1080, 1400.0)).unwrap()
}

/// A REMUS 100 hull behind lights at its tail: the lights sit 0.646 m behind the hull's middle
/// (formation worlds: lights at body x = −0.70 m, hull centre at −0.054 m); the hull's axis is the
/// pattern's z.
fn hull_behind(camera_from_pattern: &Pose) -> (HullSilhouette, Pose) {
    let pattern_from_hull = Pose::from_parts(
        Translation3::new(0.0, 0.0, 0.646),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2),
    );
    (
        HullSilhouette::remus100(),
        camera_from_pattern * pattern_from_hull,
    )
}

/// The closed loop's readout window (`readout_roi` in shoal_sim): the wing lights and the beams
/// out to 1.5× the farthest wing light of the *predicted* pose, padded by 3 σ of the track's
/// position, 48 px and a quarter of the window's size; the full frame when it would cover more
/// than 60 % of it.
fn readout_roi(camera: &Camera, pattern: &Pattern, predicted: &Pose, sigma_m: f64) -> Option<Roi> {
    let points = pattern.geometry.outline_points(1.5);
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let mut z_min = f64::MAX;
    for p in points {
        let q = predicted * p;
        z_min = z_min.min(q.z);
        let px = camera.project(&q)?;
        x0 = x0.min(px.x);
        y0 = y0.min(px.y);
        x1 = x1.max(px.x);
        y1 = y1.max(px.y);
    }
    let margins = WindowMargins {
        fixed_px: 48.0,
        fraction: 0.25,
        min_side_px: 16.0,
        max_area_fraction: 0.6,
    };
    let pad = 3.0 * sigma_m * camera.intrinsics.fx / z_min;
    let w = camera.window_around(Point2::new(x0, y0), Point2::new(x1, y1), pad, &margins)?;
    Some(Roi {
        x0: w.x0,
        y0: w.y0,
        width: w.width,
        height: w.height,
    })
}

fn cases(n: usize, seed: u64) -> Vec<Case> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let camera = nose_camera();
            let c = [0.15, 0.40][i % 2];
            let docking = i % 4 == 3;
            let (lo, hi) = if docking {
                (5.0f64, 12.0f64)
            } else {
                (3.0, 12.0)
            };
            let range = (lo.ln() + rng.random::<f64>() * (hi / lo).ln()).exp();
            let truth = random_pose(&mut rng, &camera, range, &CLOSED_LOOP);
            let side = if docking { 0.72 } else { 0.110 };
            let pattern = Pattern::paper(side, 30f64.to_radians()).unwrap();
            let mut hulls = Vec::new();
            let mut patterns = vec![(pattern.clone(), truth)];
            if !docking {
                hulls.push(hull_behind(&truth));
                // In every third formation frame the vehicle ahead of the watched one shows its
                // own lights (another colour) and hull 5 m further on.
                if i % 3 == 0 {
                    let ahead = truth
                        * Pose::from_parts(
                            Translation3::new(
                                rng.random_range(-0.5..0.5),
                                rng.random_range(-0.3..0.3),
                                5.0,
                            ),
                            UnitQuaternion::from_axis_angle(
                                &Vector3::y_axis(),
                                rng.random_range(-0.2..0.2),
                            ),
                        );
                    let colour = if i % 2 == 0 { 520.0 } else { 635.0 };
                    patterns.push((pattern.clone().with_wavelength(colour).unwrap(), ahead));
                    hulls.push(hull_behind(&ahead));
                }
            }
            // Half of the frames are read out as the closed loop's window around the pose its
            // track predicts (here the truth off by up to 1 % of the range, the track's σ).
            let roi = ((i / 2) % 2 == 1)
                .then(|| {
                    let sigma = 0.01 * range;
                    let predicted = Pose::from_parts(
                        Translation3::from(
                            truth.translation.vector
                                + Vector3::new(
                                    rng.random_range(-sigma..sigma),
                                    rng.random_range(-sigma..sigma),
                                    rng.random_range(-sigma..sigma),
                                ),
                        ),
                        truth.rotation,
                    );
                    readout_roi(&camera, &pattern, &predicted, sigma)
                })
                .flatten();
            let water =
                Water::new(c, c * shoal_optics::water::DEFAULT_SCATTERING_ALBEDO, 450.0).unwrap();
            let sensor = SensorParams {
                defocus_sigma_px: rng.random_range(0.4..1.2),
                ..SensorParams::default()
            };
            let distractor = patterns.len() > 1;
            Case {
                camera,
                scene: Scene {
                    water,
                    patterns,
                    hulls,
                },
                sensor,
                truth,
                roi,
                distractor,
                seed: seed.wrapping_mul(10_000).wrapping_add(i as u64),
            }
        })
        .collect()
}

/// The error of an estimate in the covariance's convention: (δφ, δt) with
/// `R = exp([δφ]×) R̂` and `t = t̂ + δt`.
fn error(est: &Pose, truth: &Pose) -> [f64; 6] {
    let dphi = (truth.rotation * est.rotation.inverse()).scaled_axis();
    let dt = truth.translation.vector - est.translation.vector;
    [dphi.x, dphi.y, dphi.z, dt.x, dt.y, dt.z]
}

/// NEES of a block of the error with the matching covariance block; `None` when singular.
fn nees_block<const N: usize>(e: &[f64], p: &nalgebra::SMatrix<f64, N, N>) -> Option<f64> {
    let v = nalgebra::SVector::<f64, N>::from_column_slice(e);
    let inv = p.try_inverse()?;
    Some((v.transpose() * inv * v)[(0, 0)])
}

#[derive(Debug, Clone)]
struct FrameStats {
    nees6: f64,
    nees_r: f64,
    nees_t: f64,
    /// Error over σ per component (δφx, δφy, δφz, δtx, δty, δtz).
    z: [f64; 6],
    rot_err_deg: f64,
    rel_trans_err: f64,
    sigma_rot_deg: f64,
    sigma_range_rel: f64,
    reprojection_rms_px: f64,
}

fn stats(e: &Estimate, truth: &Pose) -> Option<FrameStats> {
    let p = e.covariance?;
    let err = error(&e.camera_from_pattern, truth);
    let nees6 = nees_block::<6>(&err, &p)?;
    let prr: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let ptt: Matrix3<f64> = p.fixed_view::<3, 3>(3, 3).into_owned();
    let nees_r = nees_block::<3>(&err[..3], &prr)?;
    let nees_t = nees_block::<3>(&err[3..], &ptt)?;
    let mut z = [0.0; 6];
    for k in 0..6 {
        z[k] = err[k] / p[(k, k)].sqrt();
    }
    let range = truth.translation.vector.norm();
    let dir = truth.translation.vector / range;
    Some(FrameStats {
        nees6,
        nees_r,
        nees_t,
        z,
        rot_err_deg: Vector3::new(err[0], err[1], err[2]).norm().to_degrees(),
        rel_trans_err: Vector3::new(err[3], err[4], err[5]).norm() / range,
        sigma_rot_deg: prr.trace().sqrt().to_degrees(),
        sigma_range_rel: (dir.transpose() * ptt * dir)[(0, 0)].sqrt() / range,
        reprojection_rms_px: e.reprojection_rms_px,
    })
}

/// The image the closed loop's estimator gets, the target (with the window's camera for a
/// readout window) and the parameters it uses (`None`: the default mode as is).
fn frame(
    case: &Case,
) -> (
    image::RgbImage,
    Target,
    Option<shoal_vision::precise::PreciseParams>,
) {
    let p = &case.scene.patterns[0].0;
    match case.roi {
        None => (
            shoal_optics::render(&case.scene, &case.camera, &case.sensor, case.seed),
            Target::new(case.camera, p.geometry.clone(), p.wavelength_nm),
            None,
        ),
        Some(r) => {
            let img = shoal_optics::render_roi(
                &case.scene,
                &case.camera,
                &case.sensor,
                case.seed,
                r,
                &RenderOptions::default(),
            );
            let camera = case
                .camera
                .window(PixelWindow {
                    x0: r.x0,
                    y0: r.y0,
                    width: r.width,
                    height: r.height,
                })
                .unwrap();
            let params = shoal_vision::precise::PreciseParams::default()
                .for_window(case.camera.height(), r.height);
            (
                img,
                Target::new(camera, p.geometry.clone(), p.wavelength_nm),
                Some(params),
            )
        }
    }
}

struct Run {
    frames: Vec<(usize, FrameStats)>,
    failed: Vec<(usize, String)>,
    report: String,
}

fn run(list: &[Case], covariance: Option<shoal_vision::precise::refine::CovarianceParams>) -> Run {
    let mut frames = Vec::new();
    let mut failed = Vec::new();
    let mut report = String::new();
    for (i, case) in list.iter().enumerate() {
        let (img, target, params) = frame(case);
        let p = &case.scene.patterns[0].0;
        let range = case.truth.translation.vector.norm();
        let head = format!(
            "#{i:>3} c {:.2} side {:.2} R {range:>5.2} blur {:.2} {}",
            case.scene.water.attenuation_per_m,
            p.geometry.lasers[0].origin.coords.norm() * std::f64::consts::SQRT_2,
            case.sensor.defocus_sigma_px,
            case.roi.map_or_else(
                || "full     ".to_string(),
                |r| format!("{:>4}×{:<4}", r.width, r.height)
            ),
        );
        let result = match (params, covariance) {
            (None, None) => estimate(&img, &target, Mode::Default),
            (params, cov) => {
                let mut params = params.unwrap_or_default();
                if let Some(c) = cov {
                    params.covariance = c;
                }
                shoal_vision::precise::estimate_with(&img, &target, &params)
            }
        };
        match result {
            Ok(e) => match stats(&e, &case.truth) {
                Some(s) => {
                    report.push_str(&format!(
                        "{head}: rms {:.2} px rot {:.3}° (σ {:.3}°) t {:.3}% (σ_range {:.3}%) NEES6 {:>8.1} r {:>8.1} t {:>8.1} z [{}]\n",
                        s.reprojection_rms_px,
                        s.rot_err_deg,
                        s.sigma_rot_deg,
                        100.0 * s.rel_trans_err,
                        100.0 * s.sigma_range_rel,
                        s.nees6,
                        s.nees_r,
                        s.nees_t,
                        s.z.iter()
                            .map(|z| format!("{z:>6.2}"))
                            .collect::<Vec<_>>()
                            .join(" ")
                    ));
                    frames.push((i, s));
                }
                None => failed.push((i, "no covariance".into())),
            },
            Err(err) => {
                report.push_str(&format!("{head}: no pose: {err}\n"));
                failed.push((i, err.to_string()));
            }
        }
    }
    Run {
        frames,
        failed,
        report,
    }
}

/// Mean NEES (6-dof, rotation, translation) and RMS error/σ per component.
fn summary(frames: &[(usize, FrameStats)]) -> ([f64; 3], [f64; 6], String) {
    let n = frames.len().max(1) as f64;
    let mean = |f: &dyn Fn(&FrameStats) -> f64| frames.iter().map(|(_, s)| f(s)).sum::<f64>() / n;
    let nees = [mean(&|s| s.nees6), mean(&|s| s.nees_r), mean(&|s| s.nees_t)];
    let mut rms = [0.0; 6];
    for (k, r) in rms.iter_mut().enumerate() {
        *r = mean(&|s| s.z[k] * s.z[k]).sqrt();
    }
    let mut med: Vec<f64> = frames.iter().map(|(_, s)| s.nees6).collect();
    med.sort_by(f64::total_cmp);
    let median = med.get(med.len() / 2).copied().unwrap_or(f64::NAN);
    let text = format!(
        "{} frames: mean NEES 6-dof {:.2} (median {:.2}, expect 6), rotation {:.2} (expect 3), translation {:.2} (expect 3)\n\
         RMS error/σ: δφx {:.2} δφy {:.2} δφz {:.2} δtx {:.2} δty {:.2} δtz {:.2}\n\
         mean |rotation error| {:.3}°, mean σ_rot {:.3}°; mean translation error {:.3} %, mean σ_range {:.3} %",
        frames.len(),
        nees[0],
        median,
        nees[1],
        nees[2],
        rms[0],
        rms[1],
        rms[2],
        rms[3],
        rms[4],
        rms[5],
        mean(&|s| s.rot_err_deg),
        mean(&|s| s.sigma_rot_deg),
        100.0 * mean(&|s| s.rel_trans_err),
        100.0 * mean(&|s| s.sigma_range_rel),
    );
    (nees, rms, text)
}

/// Frames whose error is beyond this rotation (degrees) or relative translation are wrong
/// answers (a twin or mirror registration), not what a covariance describes; they are counted
/// apart.
const GROSS_ROTATION_DEG: f64 = 3.0;
const GROSS_TRANSLATION: f64 = 0.01;

fn gross(s: &FrameStats) -> bool {
    s.rot_err_deg >= GROSS_ROTATION_DEG || s.rel_trans_err >= GROSS_TRANSLATION
}

/// Over 96 rendered frames the mean NEES is within a factor 2 of 6 (the full 6×6) and a factor 3
/// of 3 (the rotation and translation blocks), and the RMS error/σ of every component within a
/// factor 2 of 1: the covariance the closed loop's filter receives is neither grossly over- nor
/// under-confident.
#[test]
fn covariance_is_consistent() {
    let list = cases(96, 5);
    let r = run(&list, None);
    eprintln!("{}", r.report);
    let (wrong, frames): (Vec<_>, Vec<_>) = r.frames.iter().cloned().partition(|(_, s)| gross(s));
    let (nees, rms, text) = summary(&frames);
    eprintln!("{text}");
    assert!(
        r.frames.len() >= 88,
        "only {} of {} frames answered: {:?}",
        r.frames.len(),
        list.len(),
        r.failed
    );
    assert!(
        wrong.len() <= 1,
        "{} frames answered with gross errors: {:?}",
        wrong.len(),
        wrong
            .iter()
            .map(|(i, s)| (i, s.rot_err_deg, s.rel_trans_err))
            .collect::<Vec<_>>()
    );
    assert!(
        (2.0..=12.0).contains(&nees[0]),
        "mean 6-dof NEES {:.2} not within [2, 12]\n{text}",
        nees[0]
    );
    assert!(
        (1.0..=9.0).contains(&nees[1]),
        "mean rotation NEES {:.2} not within [1, 9]\n{text}",
        nees[1]
    );
    assert!(
        (1.0..=9.0).contains(&nees[2]),
        "mean translation NEES {:.2} not within [1, 9]\n{text}",
        nees[2]
    );
    for (k, z) in rms.iter().enumerate() {
        assert!(
            (0.5..=2.0).contains(z),
            "component {k}: RMS error/σ {z:.2} not within [0.5, 2]\n{text}"
        );
    }
}

/// Picks the frames of one kind for a summary.
type Selector = dyn Fn(&Case) -> bool;

/// The image line of a laser beam at a pose: (unit normal, distance) with `n · p = d`.
fn truth_line(
    camera: &Camera,
    laser: &shoal_math::pattern::LaserRay,
    pose: &Pose,
) -> (Vector2<f64>, f64) {
    let l = laser.transformed(pose);
    let a = camera.project(&l.at(0.0)).unwrap();
    let b = camera.project(&l.at(1.0)).unwrap();
    let dir = (b - a).normalize();
    let n = Vector2::new(-dir.y, dir.x);
    (n, n.dot(&a.coords))
}

/// Diagnostics: the per-frame table (96 frames, or `SHOAL_FRAMES`), the summary per kind of
/// frame, and the χ² of every detected line's two end points against the true beam under the
/// line's section covariance and under its uncertainty (χ²₂ when they are right; `SHOAL_LINES=1`
/// prints each line). `SHOAL_COV=systematic_px,0|1` replaces the covariance model
/// (`CovarianceParams`: systematic term, variance factor off/on).
/// `cargo test -p shoal_vision --test covariance_nees nees_report -- --ignored --nocapture`.
#[test]
#[ignore = "diagnostics only"]
fn nees_report() {
    let n: usize = std::env::var("SHOAL_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(96);
    let list = cases(n, 5);
    // SHOAL_COV="systematic_px,variance_factor(0|1)" overrides the covariance model.
    let cov = std::env::var("SHOAL_COV").ok().map(|v| {
        let mut it = v.split(',');
        shoal_vision::precise::refine::CovarianceParams {
            systematic_px: it.next().unwrap().parse().unwrap(),
            variance_factor: it.next().unwrap() == "1",
            curved_directions: it.next().map_or(2, |s| s.parse().unwrap()),
            ..Default::default()
        }
    });
    let mut r = run(&list, cov);
    eprintln!("{}", r.report);
    let wrong: Vec<usize> = r
        .frames
        .iter()
        .filter(|f| gross(&f.1))
        .map(|f| f.0)
        .collect();
    r.frames.retain(|f| !gross(&f.1));
    let (_, _, text) = summary(&r.frames);
    eprintln!(
        "{} of {} frames answered, gross errors in {:?} (left out)",
        r.frames.len() + wrong.len(),
        list.len(),
        wrong
    );
    eprintln!("all: {text}\n");
    let groups: [(&str, &Selector); 5] = [
        (
            "full frames, formation pattern, no distractor",
            &|c: &Case| c.roi.is_none() && !c.distractor && c.scene.hulls.len() == 1,
        ),
        (
            "readout windows, formation pattern, no distractor",
            &|c: &Case| c.roi.is_some() && !c.distractor && c.scene.hulls.len() == 1,
        ),
        ("docking pattern", &|c: &Case| c.scene.hulls.is_empty()),
        ("with a distractor", &|c: &Case| c.distractor),
        ("without a distractor", &|c: &Case| !c.distractor),
    ];
    for (name, keep) in groups {
        let sel: Vec<(usize, FrameStats)> = r
            .frames
            .iter()
            .filter(|(i, _)| keep(&list[*i]))
            .cloned()
            .collect();
        let (_, _, text) = summary(&sel);
        eprintln!("{name}: {text}\n");
    }
    // Line-level consistency at the true pose.
    let (mut chi2_sum, mut count, mut offs) = (0.0, 0usize, Vec::new());
    let mut chi2s: Vec<(f64, f64, f64)> = Vec::new();
    for (fi, case) in list.iter().enumerate() {
        let (img, target, params) = frame(case);
        let p = &case.scene.patterns[0].0;
        let Ok(det) = shoal_vision::precise::detect(&img, &target, &params.unwrap_or_default())
        else {
            continue;
        };
        for line in &det.lines {
            // The true beam this line lies on: the nearest in angle and offset.
            let best = p
                .geometry
                .lasers
                .iter()
                .map(|laser| truth_line(&target.camera, laser, &case.truth))
                .map(|(n, d)| {
                    let (n, d) = if n.dot(&line.normal) < 0.0 {
                        (-n, -d)
                    } else {
                        (n, d)
                    };
                    let ea = n.dot(&line.a) - d;
                    let eb = n.dot(&line.b) - d;
                    (ea, eb)
                })
                .min_by(|x, y| (x.0.abs() + x.1.abs()).total_cmp(&(y.0.abs() + y.1.abs())));
            let Some((ea, eb)) = best else { continue };
            if ea.abs() + eb.abs() > 10.0 {
                continue;
            }
            let dir = line.direction();
            let (ta, tb) = (dir.dot(&line.a), dir.dot(&line.b));
            let g = Matrix2::new(-ta, 1.0, -tb, 1.0);
            let c = g * line.covariance * g.transpose();
            let e = Vector2::new(ea, eb);
            let chi2 = (e.transpose() * c.try_inverse().unwrap() * e)[(0, 0)];
            let cu = g * line.uncertainty * g.transpose();
            let chi2_u = (e.transpose() * cu.try_inverse().unwrap() * e)[(0, 0)];
            chi2_sum += chi2;
            chi2s.push((chi2, chi2_u, line.correlation_factor));
            if std::env::var_os("SHOAL_LINES").is_some() {
                let dir = line.direction();
                eprintln!(
                    "LINE {fi} chi2u {chi2_u:.3} sc {:.4} w {:.3} n {} gb {:.5} tau {:.3} snr {:.2} ea {:.5} eb {:.5} sa {:.5} sb {:.5} roi {} len {:.1} bright {:.1}",
                    (dir.x * dir.y).abs(),
                    line.width_px,
                    line.sections,
                    line.gradient_bias_px,
                    line.correlation_factor,
                    line.peak_snr,
                    ea,
                    eb,
                    cu[(0, 0)].sqrt(),
                    cu[(1, 1)].sqrt(),
                    u8::from(case.roi.is_some()),
                    line.length(),
                    line.brightness,
                );
            }
            count += 1;
            offs.push((
                fi,
                chi2,
                ea,
                eb,
                c[(0, 0)].sqrt(),
                c[(1, 1)].sqrt(),
                line.width_px,
                line.sections,
                line.rms_px,
                line.length(),
            ));
        }
    }
    for o in &offs {
        eprintln!(
            "line #{:>3} χ² {:>9.1}  end offsets {:>7.3} {:>7.3} px  σ {:.3} {:.3} px  width {:.2} px  sections {:>4} rms {:.3} px len {:.0}",
            o.0, o.1, o.2, o.3, o.4, o.5, o.6, o.7, o.8, o.9
        );
    }
    eprintln!(
        "{count} lines: mean end-point χ² at the true pose {:.2} (expect 2)",
        chi2_sum / count.max(1) as f64
    );
    let med = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let trimmed = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        let keep = v.len() * 95 / 100;
        v[..keep].iter().sum::<f64>() / keep.max(1) as f64
    };
    let c0: Vec<f64> = chi2s.iter().map(|c| c.0).collect();
    let c1: Vec<f64> = chi2s.iter().map(|c| c.1).collect();
    let t: Vec<f64> = chi2s.iter().map(|c| c.2).collect();
    eprintln!(
        "line χ² with the section covariance: median {:.2} (χ²₂: 1.39), mean of the lower 95 % {:.2}; \
         with the correlation-inflated uncertainty: median {:.2}, mean of the lower 95 % {:.2}, mean {:.2}; \
         correlation factor median {:.2} mean {:.2}",
        med(c0.clone()),
        trimmed(&c0),
        med(c1.clone()),
        trimmed(&c1),
        c1.iter().sum::<f64>() / c1.len().max(1) as f64,
        med(t.clone()),
        t.iter().sum::<f64>() / t.len().max(1) as f64,
    );
}
