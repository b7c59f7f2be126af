//! shoal's default estimator mode: the VIOVG idea (Optica 2022) made as precise as the geometry
//! allows and robust to real water. Stages, one module each:
//!
//! 1. [`colour`]: the matched channel direction of the target's wavelength (the paper's Eq. 4
//!    weights, from `target.spectral`); excess colour off that direction counts against a pixel,
//!    so a pattern of another wavelength scores below zero. Grey images (R = G = B) switch the
//!    colour test off. Lens distortion is removed first by resampling onto the pinhole grid.
//! 2. [`coarse`]: block averaging, background subtraction (veiling light and its gradient), ridge
//!    candidates, Hough lines — fast, on a decimated image.
//! 3. [`ridge`]: sub-pixel lines on the intensity ridge at full resolution in narrow bands,
//!    robust weighted total least squares, with the (φ, d) covariance of each line. When more
//!    lines are found than the pattern has beams, [`colour::select_by_colour`] groups them by
//!    their measured colour and drops a group decisively farther from the signature (a second
//!    pattern of a near wavelength).
//! 4. [`register`] + [`ippe`]: choice of four lines and their registration to the lasers by
//!    hypotheses, each solved by IPPE (Collins & Bartoli 2014, hand-written) on the crossings;
//!    non-physical hypotheses (a segment behind its outlet, an outlet behind the camera) dropped.
//! 5. [`refine`]: Levenberg–Marquardt on the wing-light points and the beam lines together,
//!    whitened by their covariances; a 6×6 pose covariance propagated from the lines'
//!    uncertainties ([`ridge::BeamLine::uncertainty`]: section scatter, inflated for residuals
//!    correlated along the line, plus the offset a brightness gradient causes) through the
//!    refinement, with its curvature along the widest directions and the lines' variance factor
//!    ([`refine::pose_covariance`]).
//!
//! **Symmetry rule.** Poses `T` and `T ∘ S` for a symmetry `S` of the pattern ([`model`]) give
//! the same image when the beams look alike. When `target.relative_power` makes the beams differ,
//! the twin whose labels best explain the measured beam brightness is taken (compared between
//! beams seen under similar scattering angles), if it is decisively better. Otherwise — and among
//! the twins that remain tied — the rule is: **the pattern's +z axis points away from the camera
//! (R₃₃ > 0), and then the pattern's +y axis is as close as possible to the camera's +y (down),
//! i.e. the largest R₂₂.** For the paper's pattern (normal +z, wings along x) this is the pattern
//! seen from behind, upright: `R = I` is the pattern facing the camera like the paper's Fig. 3a.
//!
//! **No confident wrong pose.** A pose is returned only if: it lies in front of the camera within
//! [`PreciseParams::min_range_m`]..[`PreciseParams::max_range_m`]; the whitened χ² per degree of
//! freedom and the pixel RMS of the line residuals are small; the pose covariance says the
//! rotation and the range are known well; and no *distinct* (non-twin) pose explains the lines
//! nearly as well. Otherwise an [`EstimateError`] says which test failed.

// `!(x > 0.0)` is used on purpose: it is also true for NaN, which must fail every test.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Hypotheses are small tuples of indices and poses; naming each would add nothing.
#![allow(clippy::type_complexity)]

pub mod coarse;
pub mod colour;
pub mod ippe;
pub mod model;
pub mod p3l;
pub mod position;
pub mod refine;
pub mod register;
pub mod ridge;

use image::RgbImage;
use nalgebra::{Point2, Rotation3, Translation3, UnitQuaternion, Vector2};
use shoal_math::Pose;

use crate::types::{Estimate, EstimateError, ImageLine, Target};
use coarse::CoarseParams;
use colour::{ColourGroupParams, Matched};
use ippe::PlanarPose;
use model::PatternModel;
use refine::{CovarianceParams, Pinhole};
use register::{Candidate, RegisterParams};
use ridge::{BeamLine, RidgeParams};

/// All parameters of the default mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreciseParams {
    pub coarse: CoarseParams,
    pub ridge: RidgeParams,
    pub register: RegisterParams,
    /// Colour test: largest ratio of off-signature to on-signature excess colour.
    pub max_off_ratio: f32,
    /// Grouping of the refined lines by their measured colour ([`colour::select_by_colour`]):
    /// keeps a second pattern of a near wavelength out.
    pub colour_groups: ColourGroupParams,
    /// Plausible range of the pattern, metres.
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// Largest whitened χ² per degree of freedom accepted.
    pub max_chi2_per_dof: f64,
    /// Largest RMS of the line residuals, pixels.
    pub max_line_rms_px: f64,
    /// The caller's tolerance: largest one-sigma rotation uncertainty accepted, radians
    /// (`shoal estimate --max-rotation-sigma-deg`) …
    pub max_rotation_sigma: f64,
    /// … and largest one-sigma translation uncertainty accepted, as a fraction of the range
    /// (`--max-translation-sigma-pct`). A pose is refused only when its covariance says it
    /// misses this tolerance, or when another pose that fits differs from it by more.
    pub max_translation_sigma: f64,
    /// Distinct poses within this χ² of the best fit about equally well: if they lie within the
    /// tolerance above of the best, the rule picks one and its covariance is widened to cover
    /// the others; if one lies farther, the answer is refused as ambiguous.
    pub ambiguity_chi2: f64,
    /// Brightness decides between symmetric twins when its mismatch is lower by this much.
    pub power_margin: f64,
    /// Beams count as seen under similar scattering angles below this |Δ cos|.
    pub power_max_dcos: f64,
    /// Fewest pixels on each side of an image.
    pub min_image_side: u32,
    /// Lines whose median peak signal is below this many pixel-noise sigmas are dropped.
    pub min_line_snr: f64,
    /// How the reported pose covariance models the lines ([`refine::pose_covariance`]); the
    /// rotation and translation sigma gates above use that covariance.
    pub covariance: CovarianceParams,
    /// Answer with a position-only estimate ([`crate::Partial::Position`]) when only two beams
    /// (one wing) are found. Off by default: a caller must read [`Estimate::partial`] before
    /// using such an answer (its rotation is not an estimate).
    pub position_only: bool,
    /// The position-only estimate's parameters ([`position`]).
    pub position: position::PositionParams,
}

impl Default for PreciseParams {
    fn default() -> Self {
        Self {
            coarse: CoarseParams::default(),
            ridge: RidgeParams::default(),
            register: RegisterParams::default(),
            max_off_ratio: 1.0,
            colour_groups: ColourGroupParams::default(),
            min_range_m: 0.2,
            max_range_m: 200.0,
            max_chi2_per_dof: 40.0,
            max_line_rms_px: 1.5,
            max_rotation_sigma: 3f64.to_radians(),
            max_translation_sigma: 0.01,
            ambiguity_chi2: 9.0,
            power_margin: 0.15,
            power_max_dcos: 0.15,
            min_image_side: 16,
            min_line_snr: 4.5,
            covariance: CovarianceParams::default(),
            position_only: false,
            position: position::PositionParams::default(),
        }
    }
}

/// What the detector saw, for diagnostics and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Refined beam lines in undistorted pixel coordinates.
    pub lines: Vec<BeamLine>,
    /// Robust per-pixel noise sigma of the matched signal, DN.
    pub pixel_sigma: f32,
}

/// Run the default pipeline with default parameters.
pub fn estimate(image: &RgbImage, target: &Target) -> Result<Estimate, EstimateError> {
    estimate_with(image, target, &PreciseParams::default())
}

impl PreciseParams {
    /// These parameters for a window `window_height` rows tall read out of a sensor
    /// `full_height` rows tall (a region-of-interest readout): the coarse stage keeps the full
    /// frame's block size, since a beam is as many pixels wide in a window as in the full frame
    /// (a window at the block size of its own height would search blocks 4× finer, many times
    /// the candidates).
    #[must_use]
    pub fn for_window(mut self, full_height: u32, window_height: u32) -> Self {
        let factor = coarse::block_factor(full_height, &self.coarse);
        self.coarse.target_rows = (window_height / factor).max(1);
        self
    }
}

/// Detect and refine the target-colour beam lines (stages 1–3).
pub fn detect(
    image: &RgbImage,
    target: &Target,
    params: &PreciseParams,
) -> Result<Detection, EstimateError> {
    detect_traced(image, target, params, &mut Trace::default())
}

fn detect_traced(
    image: &RgbImage,
    target: &Target,
    params: &PreciseParams,
    trace: &mut Trace,
) -> Result<Detection, EstimateError> {
    let cam = &target.camera;
    let (w, h) = image.dimensions();
    if w != cam.width() || h != cam.height() {
        return Err(EstimateError::SizeMismatch {
            width: w,
            height: h,
            cam_width: cam.width(),
            cam_height: cam.height(),
        });
    }
    if w < params.min_image_side || h < params.min_image_side {
        return Err(EstimateError::NoBeams {
            detail: format!(
                "image {w}×{h} is too small (need ≥ {0}×{0} pixels)",
                params.min_image_side
            ),
        });
    }
    let undistorted;
    let img = match cam.distortion {
        Some(d) if d != shoal_math::Distortion::default() => {
            undistorted = colour::undistort(image, cam);
            &undistorted
        }
        _ => image,
    };
    let grey = colour::is_grey(img);
    let matched = Matched::new(
        target.spectral.grey_weights(target.wavelength_nm),
        !grey,
        params.max_off_ratio,
    );
    let coarse = coarse::detect(img, &matched, &params.coarse);
    trace.coarse.clone_from(&coarse.lines);
    if coarse.lines.is_empty() {
        return Err(EstimateError::NoBeams {
            detail: format!(
                "no line of the target's colour among {} candidate blocks",
                coarse.candidates
            ),
        });
    }
    let block = f64::from(coarse::block_factor(h, &params.coarse));
    let mut lines = refine_all(
        img,
        &matched,
        coarse.pixel_sigma,
        &coarse.lines,
        block,
        params,
    );
    // Merge duplicates (one beam found twice): nearly the same line, keep the better supported.
    lines.sort_by_key(|l| std::cmp::Reverse(l.sections));
    let mut kept: Vec<BeamLine> = Vec::new();
    for l in lines {
        if !kept.iter().any(|k| duplicate_lines(k, &l)) {
            kept.push(l);
        }
    }
    if matched.use_colour && kept.len() > target.pattern.lasers.len() {
        let colours: Vec<_> = kept
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let avoid: Vec<_> = kept
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, o)| (o.normal, o.d))
                    .collect();
                colour::line_colour(
                    img,
                    l.a,
                    l.b,
                    l.normal,
                    1.5 * l.width_px + 1.0,
                    &avoid,
                    params.colour_groups.min_samples,
                )
            })
            .collect();
        let keep = colour::select_by_colour(&colours, matched.unit, &params.colour_groups);
        let mut k = keep.iter();
        kept.retain(|_| *k.next().unwrap_or(&true));
    }
    // Strongest first: supported length × SNR.
    kept.sort_by(|a, b| {
        let s = |l: &BeamLine| l.sections as f64 * l.peak_snr.max(0.0).sqrt();
        s(b).total_cmp(&s(a))
    });
    trace.lines.clone_from(&kept);
    for i in 0..kept.len() {
        for j in i + 1..kept.len() {
            if let Some((p, _)) = refine::crossing(&kept[i], &kept[j])
                && p.x >= 0.0
                && p.y >= 0.0
                && p.x < f64::from(w)
                && p.y < f64::from(h)
            {
                trace.crossings.push(p);
            }
        }
    }
    Ok(Detection {
        lines: kept,
        pixel_sigma: coarse.pixel_sigma,
    })
}

fn to_pose(p: &PlanarPose) -> Pose {
    let r = Rotation3::from_matrix_eps(
        &p.rotation,
        1e-13,
        16,
        Rotation3::from_matrix_unchecked(p.rotation),
    );
    Pose::from_parts(
        Translation3::from(p.translation),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

fn rotation_angle(a: &nalgebra::Matrix3<f64>, b: &nalgebra::Matrix3<f64>) -> f64 {
    let c = ((a.transpose() * b).trace() - 1.0) / 2.0;
    c.clamp(-1.0, 1.0).acos()
}

/// Whether `b` is `a ∘ S` for a symmetry `S` (same pose up to the pattern's symmetry).
fn twins(model: &PatternModel, a: &PlanarPose, b: &PlanarPose, rot_tol: f64, t_tol: f64) -> bool {
    model.symmetries.iter().any(|s| {
        let c = register::compose(a, &s.rotation, &s.translation);
        rotation_angle(&c.rotation, &b.rotation) < rot_tol
            && (c.translation - b.translation).norm() < t_tol * b.translation.norm().max(1e-9)
    })
}

/// Run the default pipeline.
pub fn estimate_with(
    image: &RgbImage,
    target: &Target,
    params: &PreciseParams,
) -> Result<Estimate, EstimateError> {
    estimate_traced(image, target, params).0
}

/// What the pipeline saw on the way to its answer, for diagnostics (`shoal estimate --overlay`).
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// The coarse stage's lines (undistorted pixels).
    pub coarse: Vec<coarse::CoarseLine>,
    /// The refined beam lines (undistorted pixels).
    pub lines: Vec<BeamLine>,
    /// Crossings of every two refined lines inside the image (undistorted pixels).
    pub crossings: Vec<Vector2<f64>>,
}

/// [`estimate_with`], also returning what was seen on the way ([`Trace`]).
pub fn estimate_traced(
    image: &RgbImage,
    target: &Target,
    params: &PreciseParams,
) -> (Result<Estimate, EstimateError>, Trace) {
    let mut trace = Trace::default();
    let result = run(image, target, params, &mut trace);
    (result, trace)
}

fn run(
    image: &RgbImage,
    target: &Target,
    params: &PreciseParams,
    trace: &mut Trace,
) -> Result<Estimate, EstimateError> {
    let model = PatternModel::new(&target.pattern).ok_or_else(|| EstimateError::Solver {
        detail: "the pattern has fewer than 4 wing lights".into(),
    })?;
    let det = detect_traced(image, target, params, trace)?;
    let ki = target.camera.intrinsics;
    let k = Pinhole {
        fx: ki.fx,
        fy: ki.fy,
        cx: ki.cx,
        cy: ki.cy,
    };
    let needed = model.origins.len().min(4);
    let mut first_error = None;
    if det.lines.len() >= needed {
        let cands = register::candidates(&k, &model, &det.lines, &params.register);
        match solve(&model, target, &det.lines, &cands, params) {
            Ok(e) => return Ok(e),
            Err(e) => first_error = Some(e),
        }
    }
    // One beam hidden (or one line not a beam): three lines, P3L.
    if det.lines.len() >= 3 && model.origins.len() >= 3 {
        let cands = register::candidates_of(&k, &model, &det.lines, &params.register, 3);
        match solve(&model, target, &det.lines, &cands, params) {
            Ok(e) => return Ok(e),
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    if params.position_only && det.lines.len() >= 2 {
        match position::estimate(&k, &model, target, &det.lines, params) {
            Ok(e) => return Ok(e),
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    Err(first_error.unwrap_or(EstimateError::TooFewLines {
        found: det.lines.len(),
        needed,
    }))
}

/// Refine every coarse line, skipping its sections near the other coarse lines (a crossing
/// beam would bias the centroids). A coarse line that is not a beam — a Hough line through what
/// several beams left after their own lines were taken, common around the beams of a compressed
/// frame — has no light to keep out, yet at a small angle to a real beam its keep-out zone can
/// cover that beam's whole length. So the lines that fail get a second chance, strongest first:
/// each keeps out the lines refined at the first attempt and those already taken at the second
/// (a spurious line that no longer finds the beams it was made of fails; one that converges on
/// a line already taken is a duplicate and is dropped). Each line taken at the second chance is
/// then refined once more keeping out all the others taken, which restores the keep-outs of the
/// weaker beams that cross it.
fn refine_all(
    img: &RgbImage,
    matched: &Matched,
    pixel_sigma: f32,
    coarse: &[coarse::CoarseLine],
    block: f64,
    params: &PreciseParams,
) -> Vec<BeamLine> {
    let refine_among = |c: &coarse::CoarseLine, others: &[coarse::CoarseLine]| {
        ridge::refine(img, matched, pixel_sigma, c, others, block, &params.ridge)
            .filter(|l| l.peak_snr >= params.min_line_snr)
    };
    let as_coarse = |l: &BeamLine| {
        let dir = l.direction();
        coarse::CoarseLine {
            point: [l.a.x, l.a.y],
            dir: [dir.x, dir.y],
            t0: 0.0,
            t1: (l.b - l.a).norm(),
            votes: 0,
        }
    };
    let first: Vec<Option<BeamLine>> = (0..coarse.len())
        .map(|i| {
            let mut others = coarse.to_vec();
            others.remove(i);
            refine_among(&coarse[i], &others)
        })
        .collect();
    let accepted: Vec<coarse::CoarseLine> = coarse
        .iter()
        .zip(&first)
        .filter(|(_, r)| r.is_some())
        .map(|(c, _)| *c)
        .collect();
    let mut retry: Vec<(usize, BeamLine)> = first
        .iter()
        .enumerate()
        .filter(|(_, r)| r.is_none())
        .filter_map(|(i, _)| refine_among(&coarse[i], &accepted).map(|l| (i, l)))
        .collect();
    let mut lines: Vec<BeamLine> = first.into_iter().flatten().collect();
    if retry.is_empty() {
        return lines;
    }
    retry.sort_by_key(|(i, l)| (std::cmp::Reverse(l.sections), *i));
    let keep_out = |taken: &[(usize, BeamLine)], skip: Option<usize>| -> Vec<coarse::CoarseLine> {
        accepted
            .iter()
            .copied()
            .chain(
                taken
                    .iter()
                    .enumerate()
                    .filter(|&(k, _)| Some(k) != skip)
                    .map(|(_, (_, l))| as_coarse(l)),
            )
            .collect()
    };
    let mut taken: Vec<(usize, BeamLine)> = Vec::new();
    for (i, line) in retry {
        // Until one is taken, the keep-outs are those the retry had: its line stands.
        let l = if taken.is_empty() {
            Some(line)
        } else {
            refine_among(&coarse[i], &keep_out(&taken, None))
        };
        if let Some(l) = l
            && !lines
                .iter()
                .chain(taken.iter().map(|(_, t)| t))
                .any(|k| duplicate_lines(k, &l))
        {
            taken.push((i, l));
        }
    }
    for k in 0..taken.len() {
        if let Some(l) = refine_among(&coarse[taken[k].0], &keep_out(&taken, Some(k))) {
            taken[k].1 = l;
        }
    }
    lines.extend(taken.into_iter().map(|(_, l)| l));
    lines
}

/// Whether two refined lines are one beam found twice (nearly the same line).
fn duplicate_lines(k: &BeamLine, l: &BeamLine) -> bool {
    let cos = k.normal.dot(&l.normal).abs();
    let mid = (l.a + l.b) / 2.0;
    cos > 0.9998 && k.distance(mid).abs() < 3.0
}

/// The answer from registered candidates: the ambiguity rule, the symmetry rule, the
/// covariance and the gates.
fn solve(
    model: &PatternModel,
    target: &Target,
    lines: &[BeamLine],
    cands: &[Candidate],
    params: &PreciseParams,
) -> Result<Estimate, EstimateError> {
    let Some(best) = cands.first() else {
        return Err(EstimateError::Registration {
            detail: format!(
                "no physical assignment of {} lines to the pattern's {} lasers",
                lines.len(),
                model.origins.len()
            ),
        });
    };
    // Ambiguity: distinct (non-twin) poses nearly as good. Those within the caller's tolerance
    // of the best are kept (the answer's covariance is widened to cover them); one farther off
    // makes the answer ambiguous.
    let mut rivals: Vec<&Candidate> = Vec::new();
    for other in &cands[1..] {
        if other.refined.chi2 > best.refined.chi2 + params.ambiguity_chi2 {
            break;
        }
        if twins(model, &best.refined.pose, &other.refined.pose, 1e-3, 1e-3)
            || rivals
                .iter()
                .any(|r| twins(model, &r.refined.pose, &other.refined.pose, 1e-3, 1e-3))
        {
            continue;
        }
        let (rot, dt) = nearest_twin_distance(model, &other.refined.pose, &best.refined.pose);
        if rot > params.max_rotation_sigma || dt > params.max_translation_sigma {
            return Err(EstimateError::Unreliable {
                detail: format!(
                    "two different poses fit the lines (χ² {:.1} and {:.1}, {:.1}° and {:.2} % \
                     apart, more than the tolerance {:.1}° / {:.2} %)",
                    best.refined.chi2,
                    other.refined.chi2,
                    rot.to_degrees(),
                    100.0 * dt,
                    params.max_rotation_sigma.to_degrees(),
                    100.0 * params.max_translation_sigma
                ),
            });
        }
        rivals.push(other);
    }
    // Among the best and its rivals, the pattern's rule picks (each as its chosen twin).
    let mut options: Vec<(&Candidate, (PlanarPose, Vec<(usize, usize)>))> = std::iter::once(best)
        .chain(rivals.iter().copied())
        .map(|c| (c, choose_twin(model, lines, c, target, params)))
        .collect();
    let key = |p: &PlanarPose| (p.rotation[(2, 2)] > 0.0, p.rotation[(1, 1)]);
    let pick = (0..options.len())
        .max_by(|&a, &b| {
            let (ka, kb) = (key(&options[a].1.0), key(&options[b].1.0));
            ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
        })
        .unwrap_or(0);
    let (cand, chosen) = options.swap_remove(pick);
    let covariance =
        refine::pose_covariance(&cand.problem, model, &cand.refined.pose, &params.covariance)
            .ok_or_else(|| EstimateError::Solver {
                detail: "the pose covariance could not be propagated from the lines".into(),
            })?;
    let mut covariance = twin_covariance(&cand.refined.pose, &chosen.0, &covariance.covariance);
    // Widen to cover the other poses that fit: add δ δᵀ for each (its nearest twin).
    for (_, other) in &options {
        let twin = nearest_twin_pose(model, &other.0, &chosen.0);
        let delta = refine::pose_difference(&twin, &chosen.0);
        covariance += delta * delta.transpose();
    }
    gate(model, cand, &chosen.0, &covariance, params)?;
    Ok(build_estimate(model, target, lines, &chosen, &covariance))
}

/// The symmetric twin of `pose` nearest `reference` in rotation.
fn nearest_twin_pose(
    model: &PatternModel,
    pose: &PlanarPose,
    reference: &PlanarPose,
) -> PlanarPose {
    model
        .symmetries
        .iter()
        .map(|s| register::compose(pose, &s.rotation, &s.translation))
        .min_by(|a, b| {
            rotation_angle(&a.rotation, &reference.rotation)
                .total_cmp(&rotation_angle(&b.rotation, &reference.rotation))
        })
        .unwrap_or(*pose)
}

/// Rotation angle and relative translation distance from `reference` to the nearest twin of
/// `pose`.
fn nearest_twin_distance(
    model: &PatternModel,
    pose: &PlanarPose,
    reference: &PlanarPose,
) -> (f64, f64) {
    let twin = nearest_twin_pose(model, pose, reference);
    let rot = rotation_angle(&twin.rotation, &reference.rotation);
    let dt =
        (twin.translation - reference.translation).norm() / reference.translation.norm().max(1e-9);
    (rot, dt)
}

/// The covariance of `twin = best ∘ S` from that of `best` (left increments `(ω, δt)` of
/// `R ← exp([ω]×) R`, `t ← t + δt`). With `S: X ↦ R_s X + t_s`, the twin's rotation `R R_s`
/// takes the same ω, and its translation `R t_s + t` moves by `δt + ω × (R t_s)`: the Jacobian
/// is `[[I, 0], [−[R t_s]×, I]]`, the identity when the symmetry fixes the pattern's origin.
fn twin_covariance(
    best: &PlanarPose,
    twin: &PlanarPose,
    cov: &nalgebra::Matrix6<f64>,
) -> nalgebra::Matrix6<f64> {
    // R t_s = twin.t − best.t.
    let lever = twin.translation - best.translation;
    let mut j = nalgebra::Matrix6::identity();
    j.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(-lever.cross_matrix()));
    j * cov * j.transpose()
}

/// The symmetric twin of the best candidate picked by brightness, then by the rule.
fn choose_twin(
    model: &PatternModel,
    lines: &[BeamLine],
    best: &Candidate,
    target: &Target,
    params: &PreciseParams,
) -> (PlanarPose, Vec<(usize, usize)>) {
    let mut twins: Vec<(PlanarPose, Vec<(usize, usize)>, Option<f64>)> = model
        .symmetries
        .iter()
        .map(|s| {
            let pose = register::compose(&best.refined.pose, &s.rotation, &s.translation);
            let assign: Vec<(usize, usize)> = best
                .assign
                .iter()
                .map(|&(l, k)| (l, s.perm.iter().position(|&p| p == k).unwrap_or(k)))
                .collect();
            let mismatch = target.relative_power.as_ref().and_then(|p| {
                register::power_mismatch(model, lines, &assign, &pose, p, params.power_max_dcos)
            });
            (pose, assign, mismatch)
        })
        .collect();
    if let Some(lowest) = twins
        .iter()
        .filter_map(|t| t.2)
        .min_by(f64::total_cmp)
        .filter(|_| twins.iter().all(|t| t.2.is_some()))
    {
        twins.retain(|t| t.2.is_some_and(|m| m <= lowest + params.power_margin));
    }
    let key = |p: &PlanarPose| (p.rotation[(2, 2)] > 0.0, p.rotation[(1, 1)]);
    twins
        .into_iter()
        .max_by(|a, b| {
            let (ka, kb) = (key(&a.0), key(&b.0));
            ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
        })
        .map_or_else(|| (best.refined.pose, best.assign.clone()), |t| (t.0, t.1))
}

fn gate(
    model: &PatternModel,
    best: &Candidate,
    pose: &PlanarPose,
    covariance: &nalgebra::Matrix6<f64>,
    params: &PreciseParams,
) -> Result<(), EstimateError> {
    let unreliable = |detail: String| Err(EstimateError::Unreliable { detail });
    let range = pose.translation.norm();
    if !(range >= params.min_range_m && range <= params.max_range_m) {
        return unreliable(format!(
            "range {range:.2} m is outside {}..{} m",
            params.min_range_m, params.max_range_m
        ));
    }
    if model
        .wings
        .iter()
        .any(|w| (pose.rotation * w.point + pose.translation).z <= 0.0)
    {
        return unreliable("a wing light would be behind the camera".into());
    }
    let dof = (best.refined.residuals as f64 - 6.0).max(1.0);
    let chi2_dof = best.refined.chi2 / dof;
    if chi2_dof > params.max_chi2_per_dof {
        return unreliable(format!(
            "the lines do not fit the pattern (χ²/dof = {chi2_dof:.1} > {})",
            params.max_chi2_per_dof
        ));
    }
    let line_rms = best.problem.line_rms_px(model, &best.refined.pose);
    if line_rms > params.max_line_rms_px {
        return unreliable(format!(
            "beam lines miss the projected beams by {line_rms:.2} px RMS (> {} px)",
            params.max_line_rms_px
        ));
    }
    let (sr, st) = refine::sigmas(covariance);
    if !(sr <= params.max_rotation_sigma) {
        return unreliable(format!(
            "rotation uncertain by {:.2}° (> {:.2}°)",
            sr.to_degrees(),
            params.max_rotation_sigma.to_degrees()
        ));
    }
    if !(st <= params.max_translation_sigma * range) {
        return unreliable(format!(
            "translation uncertain by {:.2} % of the range (> {:.2} %)",
            100.0 * st / range,
            100.0 * params.max_translation_sigma
        ));
    }
    Ok(())
}

fn build_estimate(
    model: &PatternModel,
    target: &Target,
    lines: &[BeamLine],
    chosen: &(PlanarPose, Vec<(usize, usize)>),
    covariance: &nalgebra::Matrix6<f64>,
) -> Estimate {
    let (pose, assign) = chosen;
    let ki = target.camera.intrinsics;
    let k = Pinhole {
        fx: ki.fx,
        fy: ki.fy,
        cx: ki.cx,
        cy: ki.cy,
    };
    // Undistorted pixel → original (distorted) pixel.
    let to_image = |p: Vector2<f64>| target.camera.normalized_to_pixel(k.normalise(&p));
    let mut wing_lights_px = Vec::with_capacity(model.wings.len());
    let mut sq = 0.0;
    for wing in &model.wings {
        let find = |laser: usize| assign.iter().find(|a| a.1 == laser).map(|a| a.0);
        let projected = k.project(&(pose.rotation * wing.point + pose.translation));
        let measured = match (find(wing.beams.0), find(wing.beams.1)) {
            (Some(a), Some(b)) => refine::crossing(&lines[a], &lines[b]).map(|c| c.0),
            _ => None,
        };
        let p = measured.unwrap_or(projected);
        sq += (p - projected).norm_squared();
        wing_lights_px.push(to_image(p));
    }
    let reprojection_rms_px = (sq / model.wings.len().max(1) as f64).sqrt();
    let mut ordered: Vec<(usize, usize)> = assign.clone();
    ordered.sort_by_key(|a| a.1);
    let image_lines = ordered
        .iter()
        .map(|&(li, _)| {
            let l = &lines[li];
            let a = to_image(l.a);
            let b = to_image(l.b);
            ImageLine {
                a: Point2::new(a.x, a.y),
                b: Point2::new(b.x, b.y),
                covariance: Some(l.uncertainty),
            }
        })
        .collect();
    Estimate {
        camera_from_pattern: to_pose(pose),
        wing_lights_px: wing_lights_px
            .into_iter()
            .map(|p| Point2::new(p.x, p.y))
            .collect(),
        lines: image_lines,
        reprojection_rms_px,
        covariance: Some(*covariance),
        partial: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// A short beam drawn by hand (Gaussian cross-profile of a known line, grey) and two coarse
    /// lines: the beam's, and a spurious one at 6° to it, over the same stretch (what a Hough
    /// transform leaves from several beams' remains). The spurious line's keep-out zone covers
    /// the whole beam, so the first attempt fails; the second chance gives back the drawn line,
    /// once.
    #[test]
    fn a_spurious_coarse_line_does_not_hide_a_beam() {
        let (w, h) = (400u32, 200u32);
        let dir = Vector2::new(0.2f64.cos(), 0.2f64.sin());
        let n = Vector2::new(-dir.y, dir.x);
        let centre = Vector2::new(200.0, 100.0);
        let mut img = RgbImage::new(w, h);
        for (x, y, px) in img.enumerate_pixels_mut() {
            let p = Vector2::new(f64::from(x), f64::from(y)) - centre;
            let (s, q) = (dir.dot(&p), n.dot(&p));
            let v = if s.abs() < 60.0 {
                12.0 + 100.0 * (-0.5 * q * q / 1.2).exp()
            } else {
                12.0
            };
            let v = v.round() as u8;
            *px = image::Rgb([v, v, v]);
        }
        let beam = coarse::CoarseLine {
            point: [centre.x + 1.0, centre.y - 1.0],
            dir: [dir.x, dir.y],
            t0: -60.0,
            t1: 60.0,
            votes: 40,
        };
        let a = 0.2 + 6f64.to_radians();
        let spurious = coarse::CoarseLine {
            point: [centre.x, centre.y + 2.0],
            dir: [a.cos(), a.sin()],
            t0: -70.0,
            t1: 70.0,
            votes: 12,
        };
        let matched = Matched::new([1.0, 1.0, 1.0], false, 1.0);
        let params = PreciseParams::default();
        let block = 2.0;
        let first = ridge::refine(
            &img,
            &matched,
            1.0,
            &beam,
            &[spurious],
            block,
            &params.ridge,
        );
        assert!(
            first.is_none(),
            "the keep-out should hide the beam at first"
        );
        let lines = refine_all(&img, &matched, 1.0, &[beam, spurious], block, &params);
        let real: Vec<_> = lines
            .iter()
            .filter(|l| l.normal.dot(&n).abs() > 0.9999)
            .collect();
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert_eq!(real.len(), 1, "{lines:?}");
        let l = real[0];
        let sign = l.normal.dot(&n).signum();
        let d_true = n.dot(&centre);
        assert!((sign * l.d - d_true).abs() < 0.05, "{} vs {d_true}", l.d);
    }
}
