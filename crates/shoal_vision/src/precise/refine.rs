//! Joint Levenberg–Marquardt refinement of `camera_from_pattern` on the wing-light points and the
//! beam lines together (Hartley & Zisserman, App. 6; Triggs et al. 2000 for the whitening).
//!
//! Residuals, all whitened by the measurement covariances from [`super::ridge`]:
//! - each assigned beam: the signed distances of the measured segment's two end points from the
//!   projected 3D beam line `ℓ = K(R O + t) × K(R d)`; their 2×2 covariance is `G C Gᵀ` with `C`
//!   the line's (φ, d) covariance and `G = [[−t_a, 1], [−t_b, 1]]` (`t` the along-line coordinate);
//! - each wing light whose two beams are assigned: the projected point minus the measured crossing,
//!   whose covariance is propagated from the two lines ([`crossing`]).
//!
//! The crossings are functions of the lines, so each datum would be counted twice; both blocks
//! are weighted by ½ so that the normal equations carry the lines' information once. The update
//! is `R ← exp([ω]×) R`, `t ← t + δt`; the Jacobian is by forward differences. The fit's own
//! covariance (rotation vector ω, then t) is `s² (JᵀJ)⁻¹` with `s² = max(1, χ²/(m − 6))`
//! ([`Refined::covariance`]).
//!
//! That covariance is not the pose's error: the ½ weights only approximate "each line once"
//! (the crossings carry part of the lines' information, in directions that depend on the
//! geometry), the `m − 6` degrees of freedom count the crossings as if they were new data, and
//! the whitening is the lines' section scatter, which understates their error. The pose
//! covariance reported by the estimator is [`pose_covariance`]: the lines' uncertainties
//! ([`BeamLine::uncertainty`]) propagated through this refinement to first order, plus the
//! second-order spread along the widest directions (where the fit's valley curves: a small
//! planar pattern's tilt ambiguity), scaled by the lines' a-posteriori variance factor when that
//! exceeds 1. `crates/shoal_vision/tests/covariance_nees.rs` checks it against the true error of
//! rendered frames.

use nalgebra::{Matrix2, Matrix3, Matrix6, Rotation3, Vector2, Vector3, Vector6};

use super::ippe::PlanarPose;
use super::model::PatternModel;
use super::ridge::BeamLine;

/// Pinhole intrinsics in pixels (undistorted).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Pinhole {
    /// Homogeneous image of a camera-frame point or direction.
    #[must_use]
    pub fn homogeneous(&self, x: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            self.fx * x.x + self.cx * x.z,
            self.fy * x.y + self.cy * x.z,
            x.z,
        )
    }

    /// Pixel of a camera-frame point (caller ensures z > 0).
    #[must_use]
    pub fn project(&self, x: &Vector3<f64>) -> Vector2<f64> {
        Vector2::new(self.fx * x.x / x.z + self.cx, self.fy * x.y / x.z + self.cy)
    }

    /// Normalised coordinates of a pixel.
    #[must_use]
    pub fn normalise(&self, p: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new((p.x - self.cx) / self.fx, (p.y - self.cy) / self.fy)
    }
}

/// Intersection of two lines with its covariance. `None` for (nearly) parallel lines.
#[must_use]
pub fn crossing(l1: &BeamLine, l2: &BeamLine) -> Option<(Vector2<f64>, Matrix2<f64>)> {
    let n = Matrix2::new(l1.normal.x, l1.normal.y, l2.normal.x, l2.normal.y);
    let det = n.determinant();
    if det.abs() < 1e-6 {
        return None;
    }
    let ninv = n.try_inverse()?;
    let p = ninv * Vector2::new(l1.d, l2.d);
    // ∂p/∂d_k = N⁻¹ e_k; ∂p/∂φ_k = −N⁻¹ e_k (n_k' · p), n_k' = line direction.
    let e1 = ninv.column(0).into_owned();
    let e2 = ninv.column(1).into_owned();
    let j1 = nalgebra::Matrix2::from_columns(&[-e1 * l1.direction().dot(&p), e1]);
    let j2 = nalgebra::Matrix2::from_columns(&[-e2 * l2.direction().dot(&p), e2]);
    let cov = j1 * l1.covariance * j1.transpose() + j2 * l2.covariance * j2.transpose();
    p.iter().all(|x| x.is_finite()).then_some((p, cov))
}

/// Inverse square root (upper-triangular factor) of a 2×2 covariance with a floor `floor²` added.
fn sqrt_info(cov: &Matrix2<f64>, floor: f64) -> Option<Matrix2<f64>> {
    let c = cov + Matrix2::identity() * floor * floor;
    let chol = c.cholesky()?;
    chol.l().try_inverse()
}

/// A measurement prepared for the residuals.
#[derive(Debug, Clone)]
pub struct Problem {
    pub k: Pinhole,
    /// (laser, end points a and b, 2×2 whitening) per assigned beam.
    pub beams: Vec<(usize, Vector2<f64>, Vector2<f64>, Matrix2<f64>)>,
    /// (wing index, measured crossing, 2×2 whitening) per measured wing light.
    pub points: Vec<(usize, Vector2<f64>, Matrix2<f64>)>,
    /// The measured line of each entry of `beams`, same order.
    pub lines: Vec<BeamLine>,
    /// For each entry of `points`, the entries of `beams` whose lines cross there.
    pub point_beams: Vec<(usize, usize)>,
}

/// Floor on the measurement sigma, pixels (keeps the whitening finite on perfect lines).
pub const SIGMA_FLOOR_PX: f64 = 0.005;

/// Weight `1/√2` of each residual block (see the module doc: lines and crossings carry the same
/// information, so each is counted half).
const HALF: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The map `G` from a line's `(φ, d)` increments to the signed offsets of its two end points:
/// rows `(−t, 1)` with `t` an end's along-line coordinate.
#[must_use]
pub fn end_point_map(l: &BeamLine) -> Matrix2<f64> {
    let dir = l.direction();
    let (ta, tb) = (dir.dot(&l.a), dir.dot(&l.b));
    Matrix2::new(-ta, 1.0, -tb, 1.0)
}

impl Problem {
    /// Build from lines assigned to lasers (`assign[i] = (line index, laser)`).
    #[must_use]
    pub fn new(
        k: Pinhole,
        model: &PatternModel,
        lines: &[BeamLine],
        assign: &[(usize, usize)],
    ) -> Option<Self> {
        let mut beams = Vec::with_capacity(assign.len());
        let mut used = Vec::with_capacity(assign.len());
        for &(li, laser) in assign {
            let l = &lines[li];
            let g = end_point_map(l);
            let w = sqrt_info(&(g * l.covariance * g.transpose()), SIGMA_FLOOR_PX)?;
            beams.push((laser, l.a, l.b, w));
            used.push(*l);
        }
        let mut points = Vec::new();
        let mut point_beams = Vec::new();
        for (wi, wing) in model.wings.iter().enumerate() {
            let slot = |laser: usize| assign.iter().position(|a| a.1 == laser);
            let (Some(a), Some(b)) = (slot(wing.beams.0), slot(wing.beams.1)) else {
                continue;
            };
            if let Some((p, cov)) = crossing(&used[a], &used[b]) {
                points.push((wi, p, sqrt_info(&cov, SIGMA_FLOOR_PX)?));
                point_beams.push((a, b));
            }
        }
        Some(Self {
            k,
            beams,
            points,
            lines: used,
            point_beams,
        })
    }

    /// The same problem with the measurements taken from `lines` (one per entry of `beams`,
    /// the crossings recomputed) and the whitening kept; `None` when two crossing lines became
    /// parallel.
    #[must_use]
    pub fn with_lines(&self, lines: &[BeamLine]) -> Option<Self> {
        let mut out = self.clone();
        for (beam, l) in out.beams.iter_mut().zip(lines) {
            beam.1 = l.a;
            beam.2 = l.b;
        }
        for (point, &(a, b)) in out.points.iter_mut().zip(&self.point_beams) {
            point.1 = crossing(&lines[a], &lines[b])?.0;
        }
        out.lines = lines.to_vec();
        Some(out)
    }

    /// Number of residuals.
    #[must_use]
    pub fn len(&self) -> usize {
        2 * (self.beams.len() + self.points.len())
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whitened residuals at a pose, into `out`. Returns false when a point falls behind the
    /// camera (the pose is then invalid).
    pub fn residuals(&self, model: &PatternModel, pose: &PlanarPose, out: &mut Vec<f64>) -> bool {
        out.clear();
        for &(laser, a, b, w) in &self.beams {
            let Some(r) = self.beam_offsets(model, pose, laser, a, b) else {
                return false;
            };
            let rw = w * r * HALF;
            out.push(rw.x);
            out.push(rw.y);
        }
        for &(wi, m, w) in &self.points {
            let Some(p) = self.wing_pixel(model, pose, wi) else {
                return false;
            };
            let rw = w * (p - m) * HALF;
            out.push(rw.x);
            out.push(rw.y);
        }
        true
    }

    /// [`Problem::residuals`] with the measurements taken from `lines` (one per entry of
    /// `beams`, the crossings recomputed from them) but the whitening of this problem: the
    /// residuals as a function of the measured lines, for their derivatives.
    pub fn residuals_with(
        &self,
        model: &PatternModel,
        pose: &PlanarPose,
        lines: &[BeamLine],
        out: &mut Vec<f64>,
    ) -> bool {
        out.clear();
        for (&(laser, _, _, w), l) in self.beams.iter().zip(lines) {
            let Some(r) = self.beam_offsets(model, pose, laser, l.a, l.b) else {
                return false;
            };
            let rw = w * r * HALF;
            out.push(rw.x);
            out.push(rw.y);
        }
        for (&(wi, _, w), &(a, b)) in self.points.iter().zip(&self.point_beams) {
            let (Some(p), Some((m, _))) = (
                self.wing_pixel(model, pose, wi),
                crossing(&lines[a], &lines[b]),
            ) else {
                return false;
            };
            let rw = w * (p - m) * HALF;
            out.push(rw.x);
            out.push(rw.y);
        }
        true
    }

    /// Signed distances (pixels) of the end points `a`, `b` from the projected beam of `laser`;
    /// `None` when the outlet is behind the camera or the beam projects to a point.
    fn beam_offsets(
        &self,
        model: &PatternModel,
        pose: &PlanarPose,
        laser: usize,
        a: Vector2<f64>,
        b: Vector2<f64>,
    ) -> Option<Vector2<f64>> {
        let o = pose.rotation * model.origins[laser] + pose.translation;
        let d = pose.rotation * model.directions[laser];
        let l = self.k.homogeneous(&o).cross(&self.k.homogeneous(&d));
        let norm = (l.x * l.x + l.y * l.y).sqrt();
        if !(norm > 0.0) || o.z <= 0.0 {
            return None;
        }
        let l = l / norm;
        Some(Vector2::new(
            l.x * a.x + l.y * a.y + l.z,
            l.x * b.x + l.y * b.y + l.z,
        ))
    }

    /// Projected pixel of wing light `wi`; `None` behind the camera.
    fn wing_pixel(
        &self,
        model: &PatternModel,
        pose: &PlanarPose,
        wi: usize,
    ) -> Option<Vector2<f64>> {
        let x = pose.rotation * model.wings[wi].point + pose.translation;
        (x.z > 0.0).then(|| self.k.project(&x))
    }

    /// Unwhitened RMS distance of the measured segment ends from the projected beams, pixels.
    #[must_use]
    pub fn line_rms_px(&self, model: &PatternModel, pose: &PlanarPose) -> f64 {
        let mut s = 0.0;
        for &(laser, a, b, _) in &self.beams {
            let o = pose.rotation * model.origins[laser] + pose.translation;
            let d = pose.rotation * model.directions[laser];
            let l = self.k.homogeneous(&o).cross(&self.k.homogeneous(&d));
            let norm = (l.x * l.x + l.y * l.y).sqrt().max(f64::MIN_POSITIVE);
            let l = l / norm;
            s += (l.x * a.x + l.y * a.y + l.z).powi(2) + (l.x * b.x + l.y * b.y + l.z).powi(2);
        }
        (s / (2.0 * self.beams.len().max(1) as f64)).sqrt()
    }

    /// RMS pixel distance of the measured crossings from the projected wing lights.
    #[must_use]
    pub fn point_rms_px(&self, model: &PatternModel, pose: &PlanarPose) -> f64 {
        let mut s = 0.0;
        for &(wi, m, _) in &self.points {
            let x = pose.rotation * model.wings[wi].point + pose.translation;
            s += (self.k.project(&x) - m).norm_squared();
        }
        (s / self.points.len().max(1) as f64).sqrt()
    }
}

/// Apply an increment `(ω, δt)` to a pose.
#[must_use]
pub fn apply(pose: &PlanarPose, delta: &Vector6<f64>) -> PlanarPose {
    let w = Vector3::new(delta[0], delta[1], delta[2]);
    let r = Rotation3::new(w).into_inner() * pose.rotation;
    PlanarPose {
        rotation: r,
        translation: pose.translation + Vector3::new(delta[3], delta[4], delta[5]),
    }
}

/// Result of a refinement.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    pub pose: PlanarPose,
    pub chi2: f64,
    /// The fit's own covariance `s² (JᵀJ)⁻¹` (see the module doc; the estimate reports
    /// [`pose_covariance`]).
    pub covariance: Matrix6<f64>,
    pub residuals: usize,
}

/// χ² of a pose, `None` when invalid.
#[must_use]
pub fn chi2(problem: &Problem, model: &PatternModel, pose: &PlanarPose) -> Option<f64> {
    let mut r = Vec::with_capacity(problem.len());
    problem
        .residuals(model, pose, &mut r)
        .then(|| r.iter().map(|x| x * x).sum())
}

/// Levenberg–Marquardt from `start`.
#[must_use]
pub fn refine(
    problem: &Problem,
    model: &PatternModel,
    start: &PlanarPose,
    max_iterations: usize,
) -> Option<Refined> {
    let m = problem.len();
    if m < 6 {
        return None;
    }
    let mut pose = *start;
    let mut r0 = Vec::with_capacity(m);
    let mut r1 = Vec::with_capacity(m);
    if !problem.residuals(model, &pose, &mut r0) {
        return None;
    }
    let mut cost: f64 = r0.iter().map(|x| x * x).sum();
    let mut lambda = 1e-3;
    let mut jac = vec![Vector6::<f64>::zeros(); m];
    let mut jtj = Matrix6::zeros();
    for _ in 0..max_iterations {
        // Forward-difference Jacobian.
        let tscale = pose.translation.norm().max(1e-3);
        for p in 0..6 {
            let h = if p < 3 { 1e-7 } else { 1e-7 * tscale };
            let mut delta = Vector6::zeros();
            delta[p] = h;
            if !problem.residuals(model, &apply(&pose, &delta), &mut r1) {
                return None;
            }
            for (i, row) in jac.iter_mut().enumerate() {
                row[p] = (r1[i] - r0[i]) / h;
            }
        }
        jtj = Matrix6::zeros();
        let mut jtr = Vector6::zeros();
        for (row, r) in jac.iter().zip(&r0) {
            jtj += row * row.transpose();
            jtr += row * *r;
        }
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj;
            for d in 0..6 {
                a[(d, d)] += lambda * jtj[(d, d)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-jtr))) else {
                lambda *= 10.0;
                continue;
            };
            let cand = apply(&pose, &step);
            if problem.residuals(model, &cand, &mut r1) {
                let c: f64 = r1.iter().map(|x| x * x).sum();
                if c < cost {
                    let rel = (cost - c) / cost.max(1e-300);
                    pose = cand;
                    cost = c;
                    std::mem::swap(&mut r0, &mut r1);
                    lambda = (lambda * 0.3).max(1e-9);
                    improved = true;
                    if rel < 1e-12 {
                        return finish(pose, cost, &jtj, m);
                    }
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    finish(pose, cost, &jtj, m)
}

fn finish(pose: PlanarPose, cost: f64, jtj: &Matrix6<f64>, m: usize) -> Option<Refined> {
    let dof = (m as f64 - 6.0).max(1.0);
    let s2 = (cost / dof).max(1.0);
    let covariance = jtj.try_inverse().map(|c| c * s2)?;
    // Orthonormalise the rotation against accumulated round-off.
    let r = Rotation3::from_matrix_eps(
        &pose.rotation,
        1e-13,
        16,
        Rotation3::from_matrix_unchecked(pose.rotation),
    );
    Some(Refined {
        pose: PlanarPose {
            rotation: r.into_inner(),
            translation: pose.translation,
        },
        chi2: cost,
        covariance,
        residuals: m,
    })
}

/// How [`pose_covariance`] models the measured lines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CovarianceParams {
    /// Standard deviation of an error of each segment end's offset from the true beam that the
    /// image cannot show, pixels, independent between ends and lines: the camera model's own
    /// error. Default 0: in shoal the image is rendered through the very camera model the
    /// estimator is given, so there is no calibration error, and the errors the rendered frames
    /// do show are in [`BeamLine::uncertainty`] and the variance factor. With a real camera give
    /// the calibration's RMS reprojection error here.
    pub systematic_px: f64,
    /// Scale the covariance by the lines' a-posteriori variance factor `χ²/dof` when it exceeds
    /// 1, i.e. when the lines disagree with one another (and with the pattern) more than their
    /// uncertainties allow — a beam pulled aside by another pattern's light, a model error the
    /// uncertainties miss. Default on. The redundancy is small (two per line beyond the pose's
    /// six: 2 for four lines), so the factor is a noisy estimate; it is never applied below 1,
    /// which on consistent lines inflates the covariance by `E max(1, χ²₂/2) = 1 + e⁻¹ ≈ 1.37`
    /// on average.
    pub variance_factor: bool,
    /// Widest directions of the first-order covariance along which the curvature of the fit is
    /// measured and added (0: first order only). Default 2: a planar pattern has one long,
    /// curved valley (its tilt ambiguity) and the next direction is often an order of magnitude
    /// narrower; each direction costs two re-fits.
    pub curved_directions: usize,
    /// LM iterations for each of those re-fits (default 40, as the registration's refinement:
    /// they start one sigma from the optimum).
    pub curved_iterations: usize,
}

impl Default for CovarianceParams {
    fn default() -> Self {
        Self {
            systematic_px: 0.0,
            variance_factor: true,
            curved_directions: 2,
            curved_iterations: 40,
        }
    }
}

/// The pose covariance from [`pose_covariance`], with what went into it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseCovariance {
    /// Covariance of (rotation vector ω, translation), left increment as in [`apply`].
    pub covariance: Matrix6<f64>,
    /// χ² of the lines' end points at the pose under their uncertainties, and its degrees of
    /// freedom (two per line, less the pose's six).
    pub chi2_lines: f64,
    pub dof: usize,
    /// The factor `covariance` was scaled by (1 when not scaled).
    pub variance_factor: f64,
}

/// Covariance of the refined pose, propagated from the measured lines' uncertainties
/// ([`BeamLine::uncertainty`] plus `params.systematic_px` at each end) through the refinement
/// itself, with a second-order term along the widest directions ([`CovarianceParams::
/// curved_directions`]) and the variance factor ([`CovarianceParams::variance_factor`]). First
/// order: the pose minimises `|r(θ, y)|²` over θ for the measured lines `y`, so to first order
/// `δθ = A δy` with `A = −(JᵀJ)⁻¹ Jᵀ ∂r/∂y` and `Cov θ = A Cov(y) Aᵀ` (forward propagation of
/// covariance, Hartley & Zisserman §5.2; the "sandwich" form since the whitening of `r` need not
/// be `Cov(y)⁻¹`). This counts every line once, however often the residuals use it (its
/// segment and its crossings), and does not assume that the whitening of the fit is the lines'
/// true uncertainty. Derivatives by central differences. `None` when a derivative cannot be
/// taken or `JᵀJ` is singular.
#[must_use]
pub fn pose_covariance(
    problem: &Problem,
    model: &PatternModel,
    pose: &PlanarPose,
    params: &CovarianceParams,
) -> Option<PoseCovariance> {
    let n = problem.lines.len();
    let a = line_sensitivity(problem, model, pose)?;
    // Cov(y): each line's (φ, d) uncertainty plus the systematic end-point term mapped into
    // (φ, d) by G⁻¹; and the lines' own χ² at the pose.
    let mut cov_y = nalgebra::DMatrix::<f64>::zeros(2 * n, 2 * n);
    let mut chi2_lines = 0.0;
    let s2 = params.systematic_px * params.systematic_px;
    for (k, (l, &(laser, a, b, _))) in problem.lines.iter().zip(&problem.beams).enumerate() {
        let g = end_point_map(l);
        let ginv = g.try_inverse()?;
        let c = l.uncertainty + ginv * ginv.transpose() * s2;
        cov_y.fixed_view_mut::<2, 2>(2 * k, 2 * k).copy_from(&c);
        let e = problem.beam_offsets(model, pose, laser, a, b)?;
        let ce = g * c * g.transpose();
        chi2_lines += (e.transpose() * ce.try_inverse()? * e)[(0, 0)];
    }
    let full = &a * &cov_y * a.transpose();
    let mut covariance: Matrix6<f64> = full.fixed_view::<6, 6>(0, 0).into_owned();
    covariance = (covariance + covariance.transpose()) * 0.5;
    if params.curved_directions > 0 {
        covariance += curvature_term(problem, model, pose, &a, &cov_y, &covariance, params);
    }
    let dof = (2 * n).saturating_sub(6);
    let variance_factor = if params.variance_factor && dof > 0 {
        (chi2_lines / dof as f64).max(1.0)
    } else {
        1.0
    };
    covariance *= variance_factor;
    covariance
        .iter()
        .all(|x| x.is_finite())
        .then_some(PoseCovariance {
            covariance,
            chi2_lines,
            dof,
            variance_factor,
        })
}

/// The second-order part of the pose error along the `params.curved_directions` widest
/// directions `u` (variance `λ`) of the first-order covariance `p`: the lines are moved by
/// `±w = ±Cov(y) Aᵀ u / √λ` (the move that takes the linearised pose by `±√λ u`), the pose
/// refined again from `pose` for each, and `m = (θ₊ + θ₋)/2 − θ̂` is how far the valley of the fit
/// curves off its tangent at one sigma. For `θ = θ̂ + √λ u s + m s²` with `s ~ N(0, 1)` the error
/// has mean `m` and variance `2 m mᵀ` on top of the first order: `3 m mᵀ` is added. Along a
/// planar pattern's tilt ambiguity (seen nearly face-on, the two IPPE solutions merge) the valley
/// is long and curved, and this term is what keeps the thin directions of the covariance honest.
fn curvature_term(
    problem: &Problem,
    model: &PatternModel,
    pose: &PlanarPose,
    a: &nalgebra::DMatrix<f64>,
    cov_y: &nalgebra::DMatrix<f64>,
    p: &Matrix6<f64>,
    params: &CovarianceParams,
) -> Matrix6<f64> {
    let eig = p.symmetric_eigen();
    let mut order: Vec<usize> = (0..6).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let mut out = Matrix6::zeros();
    for &i in order.iter().take(params.curved_directions.min(6)) {
        let lambda = eig.eigenvalues[i];
        if !(lambda > 0.0) {
            continue;
        }
        let u = nalgebra::DVector::from_column_slice(eig.eigenvectors.column(i).as_slice());
        let w = cov_y * a.transpose() * u / lambda.sqrt();
        let refit = |sign: f64| {
            let lines: Vec<BeamLine> = problem
                .lines
                .iter()
                .enumerate()
                .map(|(k, l)| l.perturbed(sign * w[2 * k], sign * w[2 * k + 1]))
                .collect();
            let moved = problem.with_lines(&lines)?;
            refine(&moved, model, pose, params.curved_iterations).map(|r| r.pose)
        };
        // A re-fit that fails (a pose behind the camera one sigma away) leaves this direction
        // at first order rather than the whole estimate without a covariance.
        if let (Some(plus), Some(minus)) = (refit(1.0), refit(-1.0)) {
            let m = (pose_difference(&plus, pose) + pose_difference(&minus, pose)) * 0.5;
            out += m * m.transpose() * 3.0;
        }
    }
    out
}

/// `(ω, δt)` with `a = (exp([ω]×) R_b, t_b + δt)`.
#[must_use]
pub fn pose_difference(a: &PlanarPose, b: &PlanarPose) -> Vector6<f64> {
    let w = Rotation3::from_matrix_unchecked(a.rotation * b.rotation.transpose()).scaled_axis();
    let dt = a.translation - b.translation;
    Vector6::new(w.x, w.y, w.z, dt.x, dt.y, dt.z)
}

/// `A = ∂θ/∂y = −(JᵀJ)⁻¹ Jᵀ ∂r/∂y` at `pose` (6 × 2n, y the lines' (φ, d) in `problem.lines`
/// order): how the refined pose moves with the measured lines. Central differences; `None` when
/// a residual is invalid or `JᵀJ` singular.
#[must_use]
pub fn line_sensitivity(
    problem: &Problem,
    model: &PatternModel,
    pose: &PlanarPose,
) -> Option<nalgebra::DMatrix<f64>> {
    let m = problem.len();
    let n = problem.lines.len();
    if m < 6 || n == 0 {
        return None;
    }
    let (mut rp, mut rm) = (Vec::with_capacity(m), Vec::with_capacity(m));
    // ∂r/∂θ, with the LM's steps (1e-7 rad, 1e-7 of the range).
    let tscale = pose.translation.norm().max(1e-3);
    let mut jac = nalgebra::DMatrix::<f64>::zeros(m, 6);
    for p in 0..6 {
        let h = if p < 3 { 1e-7 } else { 1e-7 * tscale };
        let mut delta = Vector6::zeros();
        delta[p] = h;
        if !(problem.residuals(model, &apply(pose, &delta), &mut rp)
            && problem.residuals(model, &apply(pose, &(-delta)), &mut rm))
        {
            return None;
        }
        for i in 0..m {
            jac[(i, p)] = (rp[i] - rm[i]) / (2.0 * h);
        }
    }
    // ∂r/∂y; steps that move the segment ends by about 1e-4 px: a tenth of the smallest line
    // sigma seen (1e-3 px), and 1e9 times the rounding of pixel coordinates (~1e-13 px).
    let mut jy = nalgebra::DMatrix::<f64>::zeros(m, 2 * n);
    let mut lines = problem.lines.clone();
    for k in 0..n {
        let base = problem.lines[k];
        let reach = base.a.norm().max(base.b.norm()).max(1.0);
        for (q, (hphi, hd)) in [(1e-4 / reach, 0.0), (0.0, 1e-4)].into_iter().enumerate() {
            let h = hphi + hd;
            lines[k] = base.perturbed(hphi, hd);
            let ok_p = problem.residuals_with(model, pose, &lines, &mut rp);
            lines[k] = base.perturbed(-hphi, -hd);
            let ok_m = problem.residuals_with(model, pose, &lines, &mut rm);
            lines[k] = base;
            if !(ok_p && ok_m) {
                return None;
            }
            for i in 0..m {
                jy[(i, 2 * k + q)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
    }
    let jtj: Matrix6<f64> = (jac.transpose() * &jac)
        .fixed_view::<6, 6>(0, 0)
        .into_owned();
    let hinv = jtj.cholesky()?.inverse();
    let hinv = nalgebra::DMatrix::from_column_slice(6, 6, hinv.as_slice());
    Some(-(hinv * jac.transpose() * jy))
}

/// Largest standard deviation of the rotation block (rad) and of the translation block (m).
#[must_use]
pub fn sigmas(cov: &Matrix6<f64>) -> (f64, f64) {
    let rot: Matrix3<f64> = cov.fixed_view::<3, 3>(0, 0).into_owned();
    let tr: Matrix3<f64> = cov.fixed_view::<3, 3>(3, 3).into_owned();
    let maxeig = |m: Matrix3<f64>| {
        m.symmetric_eigen()
            .eigenvalues
            .iter()
            .copied()
            .fold(0.0, f64::max)
            .sqrt()
    };
    (maxeig(rot), maxeig(tr))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use shoal_math::pattern::PatternGeometry;

    /// A measured line on the image of `laser` at `pose`, from its outlet out to `reach` metres
    /// along the beam, with (φ, d) covariance `cov`.
    fn beam_line(
        k: &Pinhole,
        model: &PatternModel,
        pose: &PlanarPose,
        laser: usize,
        reach: f64,
        cov: Matrix2<f64>,
    ) -> BeamLine {
        let o = pose.rotation * model.origins[laser] + pose.translation;
        let e = o + pose.rotation * model.directions[laser] * reach;
        let (pa, pb) = (k.project(&o), k.project(&e));
        let dir = (pb - pa).normalize();
        let normal = Vector2::new(-dir.y, dir.x);
        let d = normal.dot(&pa);
        BeamLine {
            normal,
            d,
            covariance: cov,
            uncertainty: cov,
            correlation_factor: 1.0,
            gradient_bias_px: 0.0,
            a: pa,
            b: pb,
            brightness: 100.0,
            peak_snr: 50.0,
            width_px: 1.0,
            sections: 500,
            rms_px: 0.05,
        }
    }

    /// Lines drawn from their covariance and refined: the scatter of the refined poses matches
    /// the propagated covariance with its curvature term (mean NEES 6); the first-order
    /// propagation alone and the fit's own `s² (JᵀJ)⁻¹` do not.
    #[test]
    fn propagated_covariance_matches_monte_carlo() {
        let k = Pinhole {
            fx: 1400.0,
            fy: 1400.0,
            cx: 960.0,
            cy: 540.0,
        };
        let geometry = PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap();
        let model = PatternModel::new(&geometry).unwrap();
        // Nearly face-on at 6 m: the tilt ambiguity makes a long, curved valley.
        let truth = PlanarPose {
            rotation: Rotation3::from_euler_angles(0.05, 0.2, 0.03).into_inner(),
            translation: Vector3::new(0.3, -0.2, 6.0),
        };
        // Different lines, different uncertainties: σ_d 2–5 thousandths of a pixel, as on the
        // renderer's long beams (below the whitening floor, as there).
        let covs = [
            Matrix2::new(4e-11, 1e-9, 1e-9, 9e-6),
            Matrix2::new(1e-10, -2e-9, -2e-9, 4e-6),
            Matrix2::new(2e-11, 0.0, 0.0, 1.6e-5),
            Matrix2::new(6e-11, 3e-9, 3e-9, 2.5e-5),
        ];
        let lines: Vec<BeamLine> = (0..4)
            .map(|i| beam_line(&k, &model, &truth, i, 0.6 + 0.1 * i as f64, covs[i]))
            .collect();
        let assign: Vec<(usize, usize)> = (0..4).map(|i| (i, i)).collect();
        let problem = Problem::new(k, &model, &lines, &assign).unwrap();
        let full = CovarianceParams {
            variance_factor: false,
            ..CovarianceParams::default()
        };
        let first = CovarianceParams {
            curved_directions: 0,
            ..full
        };
        let inverse = |p: &CovarianceParams| {
            pose_covariance(&problem, &model, &truth, p)
                .unwrap()
                .covariance
                .try_inverse()
                .unwrap()
        };
        let infos = [
            inverse(&full),
            inverse(&first),
            refine(&problem, &model, &truth, 40)
                .unwrap()
                .covariance
                .try_inverse()
                .unwrap(),
        ];
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(11);
        let mut gauss = || {
            let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random::<f64>());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let runs = 400;
        let mut nees = [0.0; 3];
        for _ in 0..runs {
            let noisy: Vec<BeamLine> = lines
                .iter()
                .map(|l| {
                    let c = l.covariance.cholesky().unwrap().l();
                    let dy = c * Vector2::new(gauss(), gauss());
                    l.perturbed(dy.x, dy.y)
                })
                .collect();
            let pr = Problem::new(k, &model, &noisy, &assign).unwrap();
            let r = refine(&pr, &model, &truth, 40).unwrap();
            let e = pose_difference(&truth, &r.pose);
            for (sum, info) in nees.iter_mut().zip(&infos) {
                *sum += (e.transpose() * info * e)[(0, 0)] / f64::from(runs);
            }
        }
        eprintln!(
            "mean NEES: propagated {:.2}, first order only {:.2}, the fit's own {:.2}",
            nees[0], nees[1], nees[2]
        );
        // 400 runs: the standard error of a mean χ²₆ is 0.17; the sigma points leave the cross
        // terms between the curved directions out.
        assert!((nees[0] - 6.0).abs() < 1.0, "mean NEES {}", nees[0]);
        assert!(nees[1] > 12.0, "first order: {}", nees[1]);
        assert!((nees[2] - 6.0).abs() > 1.0, "the fit's own: {}", nees[2]);
    }
}
