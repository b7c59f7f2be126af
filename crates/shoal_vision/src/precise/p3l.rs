//! Pose from three image lines of known 3-D lines (perspective-three-line, P3L; Dhome et al.,
//! PAMI 1989; Chen, PAMI 1990, for the formulation by interpretation planes).
//!
//! Each image line back-projects to an *interpretation plane* through the camera centre, with
//! unit normal `n_i` (camera frame). The 3-D line `O_i + s d_i` (pattern frame) lies in it when
//! `n_iᵀ R d_i = 0` and `n_iᵀ (R O_i + t) = 0`. The three rotation equations fix `R` (up to eight
//! solutions); `t` then solves the 3×3 linear system `N t = −(n_iᵀ R O_i)`.
//!
//! Written here by hand (no maintained Rust crate solves P3L), by a one-dimensional search
//! rather than the classic eighth-degree polynomial, which also covers parallel 3-D lines (the
//! paper's pattern has two parallel pairs, so every three of its four beams contain one): `R d₁`
//! runs over the unit circle `w(α)` orthogonal to `n₁`; for each `α` the rotation about `w(α)`
//! that satisfies the second equation is found in closed form (`a cos φ + b sin φ + c = 0`, up to
//! two branches), and the third equation is followed along each branch for sign changes, each
//! root refined by bisection; where a branch ends inside a search step, the step is halved toward
//! the end so that a root beside it is not lost. The solutions are polished afterwards by the joint refinement
//! ([`super::refine`]).

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use super::ippe::PlanarPose;

/// Steps of the search over `α` (a full turn).
const STEPS: usize = 720;
/// Bisection steps per root.
const BISECTIONS: usize = 50;
/// Halvings toward the end of a branch inside one search step.
const EDGE_SPLITS: u32 = 40;

/// The root of branch `branch` of `g` in `[lo, hi]` (`g(lo) = glo`, a sign change inside), by
/// bisection; its rotation.
fn bisect(
    g: &impl Fn(f64, usize) -> Option<(f64, Matrix3<f64>)>,
    branch: usize,
    mut lo: f64,
    mut hi: f64,
    mut glo: f64,
) -> Option<Matrix3<f64>> {
    let mut found = None;
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        let (gm, r) = g(mid, branch)?;
        found = Some(r);
        if gm.signum() == glo.signum() {
            lo = mid;
            glo = gm;
        } else {
            hi = mid;
        }
    }
    found
}

/// A rotation taking unit `a` to unit `b` (the shortest one).
fn align(a: &Vector3<f64>, b: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::rotation_between(a, b)
        .unwrap_or_else(|| {
            // Opposite vectors: a half-turn about any axis orthogonal to `a`.
            let axis = if a.x.abs() < 0.9 {
                a.cross(&Vector3::x())
            } else {
                a.cross(&Vector3::y())
            };
            Rotation3::from_axis_angle(&Unit::new_normalize(axis), std::f64::consts::PI)
        })
        .into_inner()
}

/// The rotations `R = Rot(w, φ) R_α` for one `α`, `R_α d₁ = w(α)`, that satisfy
/// `n₂ᵀ R d₂ = 0`: one per branch (`None` where the branch has no real root).
fn branches(
    alpha: f64,
    n: &[Vector3<f64>; 3],
    d: &[Vector3<f64>; 3],
    basis: (&Vector3<f64>, &Vector3<f64>),
) -> [Option<Matrix3<f64>>; 2] {
    let w = basis.0 * alpha.cos() + basis.1 * alpha.sin();
    let r_alpha = align(&d[0], &w);
    let v = r_alpha * d[1];
    // Rodrigues: Rot(w, φ) v = v cos φ + (w × v) sin φ + w (w·v)(1 − cos φ).
    let wv = w.dot(&v);
    let a = n[1].dot(&v) - n[1].dot(&w) * wv;
    let b = n[1].dot(&w.cross(&v));
    let c = n[1].dot(&w) * wv;
    let rho = (a * a + b * b).sqrt();
    if !(rho > 1e-12) || (c / rho).abs() > 1.0 {
        return [None, None];
    }
    let base = b.atan2(a);
    let delta = (-c / rho).acos();
    let make = |phi: f64| {
        Some(Rotation3::from_axis_angle(&Unit::new_unchecked(w), phi).into_inner() * r_alpha)
    };
    [make(base + delta), make(base - delta)]
}

/// Solve for the poses: `normals` are the interpretation-plane normals (camera frame, any
/// length), `origins` and `directions` the 3-D lines (pattern frame). Up to eight poses, in no
/// particular order; empty when the configuration is degenerate.
#[must_use]
pub fn solve(
    normals: &[Vector3<f64>; 3],
    origins: &[Vector3<f64>; 3],
    directions: &[Vector3<f64>; 3],
) -> Vec<PlanarPose> {
    let mut n = [Vector3::zeros(); 3];
    let mut d = [Vector3::zeros(); 3];
    for i in 0..3 {
        let (nn, dn) = (normals[i].norm(), directions[i].norm());
        if !(nn > 0.0 && dn > 0.0) {
            return Vec::new();
        }
        n[i] = normals[i] / nn;
        d[i] = directions[i] / dn;
    }
    // Basis of the plane orthogonal to n₁.
    let e1 = if n[0].x.abs() < 0.9 {
        n[0].cross(&Vector3::x()).normalize()
    } else {
        n[0].cross(&Vector3::y()).normalize()
    };
    let e2 = n[0].cross(&e1);
    let g = |alpha: f64, branch: usize| -> Option<(f64, Matrix3<f64>)> {
        branches(alpha, &n, &d, (&e1, &e2))[branch].map(|r| (n[2].dot(&(r * d[2])), r))
    };
    let mut rotations: Vec<Matrix3<f64>> = Vec::new();
    let step = std::f64::consts::TAU / STEPS as f64;
    for branch in 0..2 {
        let eval = |alpha: f64| g(alpha, branch).map(|(v, _)| v);
        let mut prev = eval(0.0);
        for k in 1..=STEPS {
            let alpha = step * k as f64;
            let cur = eval(alpha);
            // Intervals to examine; one end undefined means the branch ends inside: split
            // toward the end (where a root next to it may lie) until both ends are defined.
            let mut stack = vec![(alpha - step, alpha, prev, cur, 0u32)];
            while let Some((lo, hi, vlo, vhi, depth)) = stack.pop() {
                match (vlo, vhi) {
                    (Some(g0), Some(g1)) => {
                        if g0.signum() != g1.signum()
                            && let Some(r) = bisect(&g, branch, lo, hi, g0)
                            && n[2].dot(&(r * d[2])).abs() < 1e-6
                        {
                            // (A sign change through a pole of the branch is not a root.)
                            rotations.push(r);
                        }
                    }
                    (Some(_), None) | (None, Some(_)) if depth < EDGE_SPLITS => {
                        let mid = 0.5 * (lo + hi);
                        let vm = eval(mid);
                        stack.push((lo, mid, vlo, vm, depth + 1));
                        stack.push((mid, hi, vm, vhi, depth + 1));
                    }
                    _ => {}
                }
            }
            prev = cur;
        }
    }
    let nm = Matrix3::from_rows(&[n[0].transpose(), n[1].transpose(), n[2].transpose()]);
    let Some(ninv) = nm.try_inverse() else {
        return Vec::new();
    };
    let mut out: Vec<PlanarPose> = Vec::new();
    for r in rotations {
        let b = Vector3::new(
            -n[0].dot(&(r * origins[0])),
            -n[1].dot(&(r * origins[1])),
            -n[2].dot(&(r * origins[2])),
        );
        let t = ninv * b;
        if !t.iter().all(|x| x.is_finite()) {
            continue;
        }
        let dup = out.iter().any(|p| {
            (p.rotation - r).norm() < 1e-6 && (p.translation - t).norm() < 1e-6 * t.norm()
        });
        if !dup {
            out.push(PlanarPose {
                rotation: r,
                translation: t,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three of the paper's four beams (one parallel pair among them) seen from a generic pose:
    /// the true pose is among the solutions.
    #[test]
    fn recovers_a_pose_from_three_lines_with_a_parallel_pair() {
        let (a, h) = (0.055f64, 15f64.to_radians());
        let origins = [
            Vector3::new(-a, -a, 0.0),
            Vector3::new(-a, a, 0.0),
            Vector3::new(a, a, 0.0),
        ];
        let dirs = [
            Vector3::new(-h.cos(), h.sin(), 0.0),
            Vector3::new(-h.cos(), -h.sin(), 0.0),
            Vector3::new(h.cos(), -h.sin(), 0.0),
        ];
        let r = Rotation3::from_euler_angles(0.2, -0.5, 0.3).into_inner();
        let t = Vector3::new(0.3, -0.2, 5.0);
        let normals: [Vector3<f64>; 3] = std::array::from_fn(|i| {
            let p = r * origins[i] + t;
            let q = r * (origins[i] + dirs[i]) + t;
            p.cross(&q)
        });
        let sols = solve(&normals, &origins, &dirs);
        assert!(
            sols.iter()
                .any(|s| (s.rotation - r).norm() < 1e-6 && (s.translation - t).norm() < 1e-6),
            "{} solutions, none the truth",
            sols.len()
        );
    }
}
