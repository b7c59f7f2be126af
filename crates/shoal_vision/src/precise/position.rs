//! Position-only estimate from two beams of one wing light: the pattern's position with its
//! covariance, flagged [`crate::Partial::Position`].
//!
//! Two lines fix four of the pose's six degrees of freedom; what else the image gives is where
//! each visible beam starts. The two outlets `O_a`, `O_b` (the segments' ends on the outlet side)
//! and the wing light `P` (the lines' crossing) are three points of known pattern coordinates:
//! perspective-three-point (Lambda Twist, [`crate::paper::p3p`]) solves the pose. The outlets'
//! image positions are only as good as the beams' visible starts (they are not sharp), so the
//! rotation is not reported; the position of the pattern's origin is, with the covariance of the
//! three image points (the crossing's from the lines, the ends' with `end_sigma_px` along the
//! line) propagated through the solver by central differences.
//!
//! Which end of a segment is its outlet: for a *virtual* wing light (crossing behind both
//! outlets) the end nearer the crossing; for a *real* one (the beams cross inside both segments)
//! either end, so every choice that gives a physical pose is solved. When the choices (or the
//! assignments of lines to beams) disagree on the position by more than the caller's tolerance
//! ([`super::PreciseParams::max_translation_sigma`]) the answer is refused; when they agree the
//! covariance is widened to cover all of them.

use nalgebra::{Matrix2, Matrix3, Matrix6, Point3, Vector2, Vector3};

use super::ippe::PlanarPose;
use super::model::PatternModel;
use super::refine::{self, Pinhole};
use super::register::{self, RegisterParams};
use super::ridge::BeamLine;
use super::{PreciseParams, to_pose};
use crate::paper::p3p;
use crate::types::{
    Estimate, EstimateError, ImageLine, Partial, Target, UNKNOWN_ROTATION_VARIANCE,
};

/// Parameters of the position-only estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionParams {
    /// One-sigma uncertainty of a segment's end (a beam's visible start) along its line, pixels.
    pub end_sigma_px: f64,
    /// A crossing counts as inside a segment (real wing light) or outside it (virtual) when it
    /// is this many pixels past the segment's end.
    pub margin_px: f64,
    /// Most lines (the strongest) paired.
    pub max_lines: usize,
}

impl Default for PositionParams {
    fn default() -> Self {
        Self {
            end_sigma_px: 2.0,
            margin_px: 3.0,
            max_lines: 4,
        }
    }
}

/// One solved hypothesis.
struct Solution {
    pose: PlanarPose,
    /// (line, laser) for the two beams.
    assign: [(usize, usize); 2],
    wing: usize,
    /// The image points (end on line a, end on line b, crossing) and their covariance.
    points: [Vector2<f64>; 3],
    cov: [Matrix2<f64>; 3],
}

/// The P3P poses for image points `px` of pattern points `x`, nearest `near` first if given.
fn p3p_poses(k: &Pinhole, px: &[Vector2<f64>; 3], x: &[Vector3<f64>; 3]) -> Vec<PlanarPose> {
    let bearings: [Vector3<f64>; 3] = std::array::from_fn(|i| {
        let n = k.normalise(&px[i]);
        Vector3::new(n.x, n.y, 1.0)
    });
    let points: [Point3<f64>; 3] = std::array::from_fn(|i| Point3::from(x[i]));
    p3p::lambda_twist(&bearings, &points)
        .into_iter()
        .map(|p| PlanarPose {
            rotation: *p.rotation.to_rotation_matrix().matrix(),
            translation: p.translation.vector,
        })
        .collect()
}

/// Along-line coordinates of a segment's ends relative to `x`.
fn ends_from(l: &BeamLine, x: &Vector2<f64>) -> (f64, f64) {
    let u = l.direction();
    (u.dot(&(l.a - x)), u.dot(&(l.b - x)))
}

/// Covariance of a segment end: `end_sigma` along the line, the line's offset sigma across.
fn end_covariance(l: &BeamLine, end_sigma: f64) -> Matrix2<f64> {
    let u = l.direction();
    let n = l.normal;
    let across = l.uncertainty[(1, 1)].max(0.0) + 1e-4;
    u * u.transpose() * end_sigma * end_sigma + n * n.transpose() * across
}

/// Position of the pattern from two beam lines.
pub fn estimate(
    k: &Pinhole,
    model: &PatternModel,
    target: &Target,
    lines: &[BeamLine],
    params: &PreciseParams,
) -> Result<Estimate, EstimateError> {
    let pp = &params.position;
    let n = lines.len().min(pp.max_lines);
    let reg: RegisterParams = params.register;
    let mut sols: Vec<Solution> = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let Some((x, x_cov)) = refine::crossing(&lines[i], &lines[j]) else {
                continue;
            };
            let (ei, ej) = (ends_from(&lines[i], &x), ends_from(&lines[j], &x));
            let m = pp.margin_px;
            let inside = |e: (f64, f64)| e.0.min(e.1) < -m && e.0.max(e.1) > m;
            let outside = |e: (f64, f64)| e.0.min(e.1) > m || e.0.max(e.1) < -m;
            let real = inside(ei) && inside(ej);
            let virt = outside(ei) && outside(ej);
            if !(real || virt) {
                continue;
            }
            for (wi, wing) in model.wings.iter().enumerate() {
                let (la, lb) = wing.beams;
                let sa = (wing.point - model.origins[la]).dot(&model.directions[la]);
                let sb = (wing.point - model.origins[lb]).dot(&model.directions[lb]);
                let wing_real = sa > 0.0 && sb > 0.0;
                if wing_real != real {
                    continue;
                }
                for (li, lj) in [(la, lb), (lb, la)] {
                    let end_choices: Vec<(Vector2<f64>, Vector2<f64>)> = if real {
                        let (a, b) = (&lines[i], &lines[j]);
                        vec![(a.a, b.a), (a.a, b.b), (a.b, b.a), (a.b, b.b)]
                    } else {
                        let near = |l: &BeamLine, e: (f64, f64)| {
                            if e.0.abs() < e.1.abs() { l.a } else { l.b }
                        };
                        vec![(near(&lines[i], ei), near(&lines[j], ej))]
                    };
                    for (pa, pb) in end_choices {
                        let px = [pa, pb, x];
                        let xs = [model.origins[li], model.origins[lj], wing.point];
                        let assign = [(i, li), (j, lj)];
                        for pose in p3p_poses(k, &px, &xs) {
                            if !register::physical(k, model, lines, &assign, &pose, &reg) {
                                continue;
                            }
                            sols.push(Solution {
                                pose,
                                assign,
                                wing: wi,
                                points: px,
                                cov: [
                                    end_covariance(&lines[i], pp.end_sigma_px),
                                    end_covariance(&lines[j], pp.end_sigma_px),
                                    x_cov,
                                ],
                            });
                        }
                    }
                }
            }
        }
    }
    let Some(first) = sols.first() else {
        return Err(EstimateError::Registration {
            detail: format!(
                "{} lines: no two of them give a physical position of the pattern",
                lines.len()
            ),
        });
    };
    let pick = first.pose.translation;
    let range = pick.norm();
    // Disagreeing hypotheses: refuse when farther apart than the tolerance.
    let spread = sols
        .iter()
        .map(|s| (s.pose.translation - pick).norm())
        .fold(0.0, f64::max);
    if spread > params.max_translation_sigma * range {
        return Err(EstimateError::Unreliable {
            detail: format!(
                "two beams: the outlets could be at either end of the segments, positions \
                 {:.1} % of the range apart (tolerance {:.2} %)",
                100.0 * spread / range,
                100.0 * params.max_translation_sigma
            ),
        });
    }
    // Covariance of the chosen hypothesis' position: central differences of the P3P solution
    // (the one nearest the unperturbed) with respect to the six image coordinates.
    let xs = [
        model.origins[first.assign[0].1],
        model.origins[first.assign[1].1],
        model.wings[first.wing].point,
    ];
    let mut jac = nalgebra::SMatrix::<f64, 3, 6>::zeros();
    let h = 1e-3;
    for q in 0..6 {
        let moved = |sign: f64| -> Option<Vector3<f64>> {
            let mut px = first.points;
            px[q / 2][q % 2] += sign * h;
            p3p_poses(k, &px, &xs)
                .into_iter()
                .map(|p| p.translation)
                .min_by(|a, b| (a - pick).norm().total_cmp(&(b - pick).norm()))
        };
        let (Some(plus), Some(minus)) = (moved(1.0), moved(-1.0)) else {
            return Err(EstimateError::Solver {
                detail: "two beams: the position's covariance could not be propagated".into(),
            });
        };
        jac.set_column(q, &((plus - minus) / (2.0 * h)));
    }
    let mut cov_y = Matrix6::zeros();
    for (b, c) in first.cov.iter().enumerate() {
        cov_y.fixed_view_mut::<2, 2>(2 * b, 2 * b).copy_from(c);
    }
    let mut cov_t: Matrix3<f64> = jac * cov_y * jac.transpose();
    for s in &sols[1..] {
        let d = s.pose.translation - pick;
        cov_t += d * d.transpose();
    }
    let sigma_t = cov_t.symmetric_eigen().eigenvalues.max().max(0.0).sqrt();
    if !(range >= params.min_range_m && range <= params.max_range_m) {
        return Err(EstimateError::Unreliable {
            detail: format!(
                "range {range:.2} m is outside {}..{} m",
                params.min_range_m, params.max_range_m
            ),
        });
    }
    if !(sigma_t <= params.max_translation_sigma * range) {
        return Err(EstimateError::Unreliable {
            detail: format!(
                "two beams: position uncertain by {:.2} % of the range (> {:.2} %)",
                100.0 * sigma_t / range,
                100.0 * params.max_translation_sigma
            ),
        });
    }
    let mut covariance = Matrix6::zeros();
    for d in 0..3 {
        covariance[(d, d)] = UNKNOWN_ROTATION_VARIANCE;
    }
    covariance.fixed_view_mut::<3, 3>(3, 3).copy_from(&cov_t);
    let to_image = |p: Vector2<f64>| target.camera.normalized_to_pixel(k.normalise(&p));
    let wing_lights_px = model
        .wings
        .iter()
        .enumerate()
        .map(|(wi, w)| {
            let p = if wi == first.wing {
                first.points[2]
            } else {
                k.project(&(first.pose.rotation * w.point + first.pose.translation))
            };
            to_image(p)
        })
        .collect();
    let mut ordered = first.assign;
    ordered.sort_by_key(|a| a.1);
    let image_lines = ordered
        .iter()
        .map(|&(li, _)| {
            let l = &lines[li];
            ImageLine {
                a: to_image(l.a),
                b: to_image(l.b),
                covariance: Some(l.uncertainty),
            }
        })
        .collect();
    Ok(Estimate {
        camera_from_pattern: to_pose(&first.pose),
        wing_lights_px,
        lines: image_lines,
        reprojection_rms_px: 0.0,
        covariance: Some(covariance),
        partial: Some(Partial::Position),
    })
}
