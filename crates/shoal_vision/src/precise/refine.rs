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
//! is `R ← exp([ω]×) R`, `t ← t + δt`; the Jacobian is by forward differences. The pose covariance
//! (rotation vector ω, then t) is `s² (JᵀJ)⁻¹` with `s² = max(1, χ²/(m − 6))`.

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
}

/// Floor on the measurement sigma, pixels (keeps the whitening finite on perfect lines).
pub const SIGMA_FLOOR_PX: f64 = 0.005;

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
        for &(li, laser) in assign {
            let l = &lines[li];
            let dir = l.direction();
            let (ta, tb) = (dir.dot(&l.a), dir.dot(&l.b));
            let g = Matrix2::new(-ta, 1.0, -tb, 1.0);
            let w = sqrt_info(&(g * l.covariance * g.transpose()), SIGMA_FLOOR_PX)?;
            beams.push((laser, l.a, l.b, w));
        }
        let mut points = Vec::new();
        for (wi, wing) in model.wings.iter().enumerate() {
            let find = |laser: usize| assign.iter().find(|a| a.1 == laser).map(|a| a.0);
            let (Some(a), Some(b)) = (find(wing.beams.0), find(wing.beams.1)) else {
                continue;
            };
            if let Some((p, cov)) = crossing(&lines[a], &lines[b]) {
                points.push((wi, p, sqrt_info(&cov, SIGMA_FLOOR_PX)?));
            }
        }
        Some(Self { k, beams, points })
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
        let half = std::f64::consts::FRAC_1_SQRT_2;
        for &(laser, a, b, w) in &self.beams {
            let o = pose.rotation * model.origins[laser] + pose.translation;
            let d = pose.rotation * model.directions[laser];
            let l = self.k.homogeneous(&o).cross(&self.k.homogeneous(&d));
            let norm = (l.x * l.x + l.y * l.y).sqrt();
            if !(norm > 0.0) || o.z <= 0.0 {
                return false;
            }
            let l = l / norm;
            let r = Vector2::new(l.x * a.x + l.y * a.y + l.z, l.x * b.x + l.y * b.y + l.z);
            let rw = w * r * half;
            out.push(rw.x);
            out.push(rw.y);
        }
        for &(wi, m, w) in &self.points {
            let x = pose.rotation * model.wings[wi].point + pose.translation;
            if x.z <= 0.0 {
                return false;
            }
            let rw = w * (self.k.project(&x) - m) * half;
            out.push(rw.x);
            out.push(rw.y);
        }
        true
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
