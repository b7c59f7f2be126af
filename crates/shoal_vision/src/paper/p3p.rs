//! Perspective-three-point by Lambda Twist (Persson & Nordberg, ECCV 2018), and the paper's rule
//! for choosing among its up to four solutions: the solution that reprojects the fourth point
//! closest wins (VIOVG, Optica 2022, p. 2: "another point pair is used for the selection of the
//! most reasonable solution from four candidate solutions, which has the smallest reprojection
//! error").
//!
//! The corrections found since the paper was printed (a missing sign in the trace term of its
//! rank-2 eigen-decomposition, and the two middle coefficients of the cubic `det(D1 + γ D2)`
//! swapped) cannot bite here: the cubic's coefficients are computed from the adjugates of D1 and
//! D2 (`det(A + γB) = det A + γ tr(adj(A) B) + γ² tr(adj(B) A) + γ³ det B`), and the
//! eigen-decomposition of D0 by nalgebra's symmetric solver rather than the printed closed form.
//!
//! Hand-written (no maintained Rust crate offers Lambda Twist); derived in our own
//! words from the paper:
//! the unknown depths λ_i along unit bearings y_i satisfy
//! `|λ_i y_i − λ_j y_j|² = a_ij = |x_i − x_j|²`, three quadrics in Λ = (λ1, λ2, λ3). Two
//! homogeneous combinations `Λᵀ D1 Λ = 0` (a23·eq12 − a12·eq23) and `Λᵀ D2 Λ = 0`
//! (a23·eq13 − a13·eq23) share all solutions; a real root γ of `det(D1 + γ D2) = 0` makes
//! `D0 = D1 + γ D2` rank 2 and indefinite, so its zero set is two planes through the origin
//! `(e1 ± s e2)·Λ = 0`. On each plane one depth is a linear combination of the other two, their
//! ratio τ solves a quadratic from a second homogeneous quadric, and the scale follows from one
//! distance. A few Gauss–Newton steps on the three original equations then polish the depths, and
//! the rotation follows in closed form from two difference vectors and their cross product.

use nalgebra::{Matrix3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use shoal_math::{Camera, Pose};

/// Solve P3P: the poses `camera_from_pattern` with `λ_i y_i = R x_i + t`, `λ_i > 0`, for unit (or
/// any non-zero) bearings `y` and pattern points `x`. Up to four solutions, in no particular order;
/// empty for degenerate input (collinear points, coincident bearings).
#[must_use]
pub fn lambda_twist(bearings: &[Vector3<f64>; 3], points: &[Point3<f64>; 3]) -> Vec<Pose> {
    let mut y = [Vector3::zeros(); 3];
    for (out, b) in y.iter_mut().zip(bearings) {
        let n = b.norm();
        if !(n.is_finite() && n > 0.0) {
            return Vec::new();
        }
        *out = b / n;
    }
    let x = points;
    let d12 = x[0] - x[1];
    let d13 = x[0] - x[2];
    let d23 = x[1] - x[2];
    let (a12, a13, a23) = (d12.norm_squared(), d13.norm_squared(), d23.norm_squared());
    let (b12, b13, b23) = (y[0].dot(&y[1]), y[0].dot(&y[2]), y[1].dot(&y[2]));
    let n12 = d12.cross(&d13);
    if !(a12 > 0.0 && a13 > 0.0 && a23 > 0.0) || n12.norm_squared() <= 1e-24 * a12 * a13 {
        return Vec::new();
    }

    // Quadric of eq_ij: λi² − 2 b_ij λi λj + λj².
    let m12 = Matrix3::new(1.0, -b12, 0.0, -b12, 1.0, 0.0, 0.0, 0.0, 0.0);
    let m13 = Matrix3::new(1.0, 0.0, -b13, 0.0, 0.0, 0.0, -b13, 0.0, 1.0);
    let m23 = Matrix3::new(0.0, 0.0, 0.0, 0.0, 1.0, -b23, 0.0, -b23, 1.0);
    let d1 = m12 * a23 - m23 * a12;
    let d2 = m13 * a23 - m23 * a13;

    // det(D1 + γ D2) = c3 γ³ + c2 γ² + c1 γ + c0 with the adjugates of D1 and D2.
    let adj1 = adjugate(&d1);
    let adj2 = adjugate(&d2);
    let c3 = d2.determinant();
    let c2 = d1.component_mul(&adj2.transpose()).sum();
    let c1 = d2.component_mul(&adj1.transpose()).sum();
    let c0 = d1.determinant();
    let roots = cubic_real_roots(c3, c2, c1, c0);

    // Use the first real root (largest first) whose D0 is indefinite of rank 2.
    let mut planes = None;
    for &gamma in &roots {
        let d0 = d1 + d2 * gamma;
        if let Some(p) = rank2_planes(&d0) {
            planes = Some((gamma, p));
            break;
        }
    }
    let Some((gamma, (e1, e2, s))) = planes else {
        return Vec::new();
    };
    // Second quadric for the ratio: the one less like D0 (D1 when γ is large, else D2).
    let h = if gamma.abs() > 1.0 { d1 } else { d2 };

    let xx = Matrix3::from_columns(&[d12, d13, n12]);
    let Some(xx_inv) = xx.try_inverse() else {
        return Vec::new();
    };
    let quads = [(m12, a12), (m13, a13), (m23, a23)];

    let mut out: Vec<Pose> = Vec::with_capacity(4);
    for sign in [1.0, -1.0] {
        let u = e1 - e2 * (sign * s);
        // Eliminate the depth with the largest coefficient: λk = −(u_i λi + u_j λj)/u_k.
        let k = u.iamax();
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        if u[k].abs() < 1e-300 {
            continue;
        }
        let mut p = Vector3::zeros();
        p[i] = 1.0;
        p[k] = -u[i] / u[k];
        let mut q = Vector3::zeros();
        q[j] = 1.0;
        q[k] = -u[j] / u[k];
        // Λ = λi (p + τ q): (p+τq)ᵀ H (p+τq) = 0.
        let qa = q.dot(&(h * q));
        let qb = 2.0 * p.dot(&(h * q));
        let qc = p.dot(&(h * p));
        for tau in quadratic_real_roots(qa, qb, qc) {
            let v = p + q * tau;
            // Scale from the best-conditioned distance equation.
            let (m, a) = quads
                .iter()
                .max_by(|l, r| qform(&l.0, &v).total_cmp(&qform(&r.0, &v)))
                .copied()
                .unwrap_or((m12, a12));
            let form = qform(&m, &v);
            if form.is_nan() || form <= 0.0 {
                continue;
            }
            let mut lambda = v * (a / form).sqrt();
            if lambda.iter().any(|l| *l < 0.0) {
                lambda = -lambda;
            }
            if lambda.iter().any(|l| l.is_nan() || *l <= 0.0) {
                continue;
            }
            refine_depths(&mut lambda, [a12, a13, a23], [b12, b13, b23]);
            if lambda.iter().any(|l| !(*l > 0.0 && l.is_finite())) {
                continue;
            }
            let r1 = y[0] * lambda[0];
            let v1 = r1 - y[1] * lambda[1];
            let v2 = r1 - y[2] * lambda[2];
            let yy = Matrix3::from_columns(&[v1, v2, v1.cross(&v2)]);
            let r = yy * xx_inv;
            if r.iter().any(|c| !c.is_finite()) {
                continue;
            }
            let rot = Rotation3::from_matrix_eps(&r, 1e-15, 32, Rotation3::identity());
            let t = r1 - rot * x[0].coords;
            let pose = Pose::from_parts(
                Translation3::from(t),
                UnitQuaternion::from_rotation_matrix(&rot),
            );
            // Both planes can give the same solution at a double root: keep one.
            let duplicate = out.iter().any(|o| {
                o.rotation.angle_to(&pose.rotation) < 1e-9
                    && (o.translation.vector - pose.translation.vector).norm()
                        < 1e-9 * (1.0 + t.norm())
            });
            if !duplicate {
                out.push(pose);
            }
        }
    }
    out
}

/// `vᵀ M v`.
fn qform(m: &Matrix3<f64>, v: &Vector3<f64>) -> f64 {
    v.dot(&(m * v))
}

/// Transpose of the cofactor matrix.
fn adjugate(m: &Matrix3<f64>) -> Matrix3<f64> {
    let c0 = m.column(1).cross(&m.column(2));
    let c1 = m.column(2).cross(&m.column(0));
    let c2 = m.column(0).cross(&m.column(1));
    // Rows of the adjugate are these cross products.
    Matrix3::from_rows(&[c0.transpose(), c1.transpose(), c2.transpose()])
}

/// Real roots of `a x³ + b x² + c x + d`, largest first, each polished by Newton steps.
fn cubic_real_roots(a: f64, b: f64, c: f64, d: f64) -> Vec<f64> {
    let scale = a.abs().max(b.abs()).max(c.abs()).max(d.abs());
    if scale == 0.0 || !scale.is_finite() {
        return Vec::new();
    }
    if a.abs() <= 1e-14 * scale {
        return quadratic_real_roots(b, c, d);
    }
    let (b, c, d) = (b / a, c / a, d / a);
    // Depressed cubic x = t − b/3: t³ + p t + q = 0.
    let p = c - b * b / 3.0;
    let q = 2.0 * b * b * b / 27.0 - b * c / 3.0 + d;
    let shift = -b / 3.0;
    let disc = q * q / 4.0 + p * p * p / 27.0;
    let mut roots = if disc > 0.0 {
        let sq = disc.sqrt();
        vec![(-q / 2.0 + sq).cbrt() + (-q / 2.0 - sq).cbrt() + shift]
    } else if p == 0.0 {
        vec![shift]
    } else {
        let m = 2.0 * (-p / 3.0).sqrt();
        let arg = (3.0 * q / (p * m)).clamp(-1.0, 1.0);
        let phi = arg.acos() / 3.0;
        (0..3)
            .map(|k| m * (phi - 2.0 * std::f64::consts::PI * f64::from(k) / 3.0).cos() + shift)
            .collect()
    };
    for r in &mut roots {
        for _ in 0..3 {
            let f = ((*r + b) * *r + c) * *r + d;
            let df = (3.0 * *r + 2.0 * b) * *r + c;
            if df == 0.0 {
                break;
            }
            let step = f / df;
            if !step.is_finite() {
                break;
            }
            *r -= step;
        }
    }
    roots.sort_by(|x, y| y.total_cmp(x));
    roots
}

/// Real roots of `a x² + b x + c`, a double root once (with a small tolerance on the discriminant).
fn quadratic_real_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    let scale = a.abs().max(b.abs()).max(c.abs());
    if scale == 0.0 || !scale.is_finite() {
        return Vec::new();
    }
    if a.abs() <= 1e-14 * scale {
        return if b == 0.0 { Vec::new() } else { vec![-c / b] };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < -1e-12 * b * b.max(4.0 * a * c).abs().max(f64::MIN_POSITIVE) {
        return Vec::new();
    }
    let sq = disc.max(0.0).sqrt();
    // Numerically stable pair.
    let qv = -0.5 * (b + b.signum() * sq);
    if qv == 0.0 {
        return vec![0.0];
    }
    let r1 = qv / a;
    let r2 = c / qv;
    if sq == 0.0 { vec![r1] } else { vec![r1, r2] }
}

/// For a symmetric 3×3 matrix of rank 2 with eigenvalues of opposite sign, `(e1, e2, s)` such
/// that its zero set is the planes `(e1 ± s e2)·Λ = 0`; `None` otherwise.
fn rank2_planes(d0: &Matrix3<f64>) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
    let eig = nalgebra::SymmetricEigen::new(*d0);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| {
        eig.eigenvalues[b]
            .abs()
            .total_cmp(&eig.eigenvalues[a].abs())
    });
    let (s1, s2, s0) = (
        eig.eigenvalues[idx[0]],
        eig.eigenvalues[idx[1]],
        eig.eigenvalues[idx[2]],
    );
    if (s1 * s2).is_nan() || s1 * s2 >= 0.0 || s0.abs() > 1e-6 * s1.abs() {
        return None;
    }
    let e1 = eig.eigenvectors.column(idx[0]).into_owned();
    let e2 = eig.eigenvectors.column(idx[1]).into_owned();
    Some((e1, e2, (-s2 / s1).sqrt()))
}

/// Gauss–Newton on `λi² − 2 b_ij λi λj + λj² = a_ij`, a few steps (stops when converged).
fn refine_depths(lambda: &mut Vector3<f64>, a: [f64; 3], b: [f64; 3]) {
    let pairs = [(0usize, 1usize), (0, 2), (1, 2)];
    for _ in 0..8 {
        let mut r = Vector3::zeros();
        let mut jac = Matrix3::zeros();
        for (row, &(i, j)) in pairs.iter().enumerate() {
            let (li, lj) = (lambda[i], lambda[j]);
            r[row] = li * li - 2.0 * b[row] * li * lj + lj * lj - a[row];
            jac[(row, i)] = 2.0 * li - 2.0 * b[row] * lj;
            jac[(row, j)] = 2.0 * lj - 2.0 * b[row] * li;
        }
        let scale = a[0].max(a[1]).max(a[2]);
        if r.amax() <= 1e-15 * scale {
            return;
        }
        let Some(step) = jac.lu().solve(&r) else {
            return;
        };
        let next = *lambda - step;
        if next.iter().any(|l| !l.is_finite()) {
            return;
        }
        *lambda = next;
    }
}

/// One P3P candidate and how well it explains all given points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// `camera_from_pattern`.
    pub pose: Pose,
    /// RMS reprojection error over the points *not* used to solve (the selection points), px.
    pub selection_error_px: f64,
    /// RMS reprojection error over all points, px.
    pub rms_px: f64,
}

/// Reprojection of `pattern` points through `pose` compared with `image` points: RMS in px over
/// the given index range, `f64::INFINITY` if a point falls behind the camera.
#[must_use]
pub fn reprojection_rms(
    camera: &Camera,
    pose: &Pose,
    image: &[Point2<f64>],
    pattern: &[Point3<f64>],
) -> f64 {
    if image.is_empty() {
        return 0.0;
    }
    let mut sum = 0.0;
    for (px, p) in image.iter().zip(pattern) {
        let Some(proj) = camera.project(&(pose * p)) else {
            return f64::INFINITY;
        };
        sum += (proj - px).norm_squared();
    }
    (sum / image.len().min(pattern.len()) as f64).sqrt()
}

/// The paper's P3P step: solve with the first three correspondences, score every solution by the
/// reprojection error of the remaining ones (the fourth point, for four), and return all
/// candidates sorted by that score (best first). Needs ≥ 4 correspondences; bearings come from
/// `camera.backproject` (so distortion is honoured).
#[must_use]
pub fn p3p_candidates(
    camera: &Camera,
    image: &[Point2<f64>],
    pattern: &[Point3<f64>],
) -> Vec<Candidate> {
    if image.len() < 4 || pattern.len() != image.len() {
        return Vec::new();
    }
    let mut bearings = [Vector3::zeros(); 3];
    for (b, px) in bearings.iter_mut().zip(image) {
        let Some(ray) = camera.backproject(*px) else {
            return Vec::new();
        };
        *b = ray.into_inner();
    }
    let pts = [pattern[0], pattern[1], pattern[2]];
    let mut out: Vec<Candidate> = lambda_twist(&bearings, &pts)
        .into_iter()
        .map(|pose| Candidate {
            pose,
            selection_error_px: reprojection_rms(camera, &pose, &image[3..], &pattern[3..]),
            rms_px: reprojection_rms(camera, &pose, image, pattern),
        })
        .filter(|c| c.selection_error_px.is_finite())
        .collect();
    out.sort_by(|a, b| a.selection_error_px.total_cmp(&b.selection_error_px));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
    use shoal_math::Intrinsics;

    fn random_rotation(rng: &mut Xoshiro256PlusPlus) -> UnitQuaternion<f64> {
        let axis = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let angle = rng.random_range(0.0..std::f64::consts::PI);
        UnitQuaternion::from_scaled_axis(axis.normalize() * angle)
    }

    /// Noise-free correspondences from random poses: one of the returned solutions equals the
    /// ground truth to 1e-9 (relative translation, rotation angle in rad), and every solution
    /// reproduces the three bearings exactly.
    #[test]
    fn random_poses_recovered_to_1e_9() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut worst: f64 = 0.0;
        let trials = 2000;
        for _ in 0..trials {
            // Points in the camera frame, in front, spread in a box; then a random pattern pose.
            let pc: Vec<Point3<f64>> = (0..3)
                .map(|_| {
                    Point3::new(
                        rng.random_range(-2.0..2.0),
                        rng.random_range(-2.0..2.0),
                        rng.random_range(2.0..10.0),
                    )
                })
                .collect();
            // Skip near-collinear triples (P3P is degenerate there).
            let area = (pc[1] - pc[0]).cross(&(pc[2] - pc[0])).norm();
            if area < 0.5 {
                continue;
            }
            let rot = random_rotation(&mut rng);
            let t = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let truth = Pose::from_parts(Translation3::from(t), rot);
            // pattern points x = truth⁻¹ · pc
            let inv = truth.inverse();
            let xs = [inv * pc[0], inv * pc[1], inv * pc[2]];
            let ys = [pc[0].coords, pc[1].coords, pc[2].coords];
            let sols = lambda_twist(&ys, &xs);
            assert!(!sols.is_empty() && sols.len() <= 4);
            for s in &sols {
                for (x, y) in xs.iter().zip(&ys) {
                    let p = s * x;
                    assert!(p.coords.normalize().dot(&y.normalize()) > 1.0 - 1e-9);
                }
            }
            let best = sols
                .iter()
                .map(|s| {
                    let dt = (s.translation.vector - t).norm() / (1.0 + t.norm());
                    dt.max(s.rotation.angle_to(&rot))
                })
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(best);
        }
        assert!(worst < 1e-9, "worst error {worst:e}");
    }

    /// The fourth point picks the true pose out of the candidates (paper setup, 10 m face-on).
    #[test]
    fn fourth_point_selects_truth() {
        let cam = Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap();
        let pattern = [
            Point3::new(-0.26, 0.0, 0.0),
            Point3::new(0.0, -0.07, 0.0),
            Point3::new(0.0, 0.07, 0.0),
            Point3::new(0.26, 0.0, 0.0),
        ];
        let truth = Pose::from_parts(
            Translation3::new(0.3, -0.2, 10.0),
            UnitQuaternion::from_euler_angles(0.1, 0.5, 0.2),
        );
        let image: Vec<Point2<f64>> = pattern
            .iter()
            .map(|p| cam.project(&(truth * p)).unwrap())
            .collect();
        let c = p3p_candidates(&cam, &image, &pattern);
        assert!(!c.is_empty());
        assert!(c[0].selection_error_px < 1e-6);
        assert!(c[0].rms_px < 1e-6);
        assert!(c[0].pose.rotation.angle_to(&truth.rotation) < 1e-8);
        assert!((c[0].pose.translation.vector - truth.translation.vector).norm() < 1e-7);
    }

    #[test]
    fn degenerate_input_gives_no_solution() {
        let ys = [Vector3::z(), Vector3::z(), Vector3::new(0.1, 0.0, 1.0)];
        let collinear = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(2.0, 0.0, 0.0),
        ];
        assert!(lambda_twist(&ys, &collinear).is_empty());
        let zero = [Vector3::zeros(), Vector3::z(), Vector3::x()];
        let pts = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ];
        assert!(lambda_twist(&zero, &pts).is_empty());
    }

    #[test]
    fn cubic_roots_by_hand() {
        // (x − 1)(x − 2)(x + 3) = x³ − 7x + 6
        let r = cubic_real_roots(1.0, 0.0, -7.0, 6.0);
        assert_eq!(r.len(), 3);
        for (a, b) in r.iter().zip([2.0, 1.0, -3.0]) {
            assert!((a - b).abs() < 1e-12);
        }
        // x³ + x + 1: one real root ≈ −0.6823278
        let r = cubic_real_roots(2.0, 0.0, 2.0, 2.0);
        assert_eq!(r.len(), 1);
        assert!((r[0] + 0.682_327_803_828_019_3).abs() < 1e-12);
    }
}
