//! Planar pose from n ≥ 4 points: Infinitesimal Plane-based Pose Estimation (IPPE, Collins &
//! Bartoli, IJCV 2014), written here by hand. The homography H from the model plane (z = 0,
//! points centred on their centroid) to normalised image coordinates is found by the normalised
//! DLT (Hartley & Zisserman, Alg. 4.2); IPPE then solves the pose exactly from H's value and
//! Jacobian at the model origin and returns both solutions of the planar ambiguity (the two
//! rotations differ by a reflection of the plane's normal about the line of sight). Each rotation
//! gets its translation by linear least squares over all points.

use nalgebra::{DMatrix, Matrix2, Matrix3, Rotation3, SMatrix, Vector2, Vector3};

/// A rigid pose as rotation and translation (`X_c = R X_model + t`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarPose {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

/// Homography from plane points `(x, y)` to normalised image points by the normalised DLT.
#[must_use]
pub fn homography(plane: &[Vector2<f64>], image: &[Vector2<f64>]) -> Option<Matrix3<f64>> {
    let n = plane.len();
    if n < 4 || image.len() != n {
        return None;
    }
    let normaliser = |pts: &[Vector2<f64>]| -> Option<Matrix3<f64>> {
        let c = pts.iter().fold(Vector2::zeros(), |a, p| a + p) / n as f64;
        let mean_dist = pts.iter().map(|p| (p - c).norm()).sum::<f64>() / n as f64;
        if !(mean_dist > 1e-15) {
            return None;
        }
        let s = std::f64::consts::SQRT_2 / mean_dist;
        Some(Matrix3::new(
            s,
            0.0,
            -s * c.x,
            0.0,
            s,
            -s * c.y,
            0.0,
            0.0,
            1.0,
        ))
    };
    let tp = normaliser(plane)?;
    let ti = normaliser(image)?;
    let mut a = DMatrix::<f64>::zeros(2 * n.max(5), 9);
    for (k, (p, q)) in plane.iter().zip(image).enumerate() {
        let p = tp * Vector3::new(p.x, p.y, 1.0);
        let q = ti * Vector3::new(q.x, q.y, 1.0);
        let (x, y) = (p.x, p.y);
        let (u, v) = (q.x, q.y);
        let r0 = 2 * k;
        let row0 = [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u];
        let row1 = [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v];
        for c in 0..9 {
            a[(r0, c)] = row0[c];
            a[(r0 + 1, c)] = row1[c];
        }
    }
    // With exactly 4 points pad with a zero row so the SVD yields the full right null space.
    let svd = a.svd(false, true);
    let vt = svd.v_t?;
    let (imin, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let h = vt.row(imin);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let hm = ti.try_inverse()? * hn * tp;
    let scale = hm[(2, 2)];
    if !(scale.abs() > 1e-300) {
        return None;
    }
    let out = hm / scale;
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// The two IPPE rotations from the image point `v` of the model origin and the Jacobian `j` of
/// the (normalised-image) homography there (Collins & Bartoli 2014, Sec. 4).
fn ippe_rotations(v: Vector2<f64>, j: Matrix2<f64>) -> Option<[Matrix3<f64>; 2]> {
    let t = v.norm();
    let rv = if t < 1e-15 {
        Matrix3::identity()
    } else {
        let s = (v.norm_squared() + 1.0).sqrt();
        let costh = 1.0 / s;
        let sinth = (1.0 - 1.0 / (s * s)).max(0.0).sqrt();
        let k = Matrix3::new(0.0, 0.0, v.x, 0.0, 0.0, v.y, -v.x, -v.y, 0.0) / t;
        Matrix3::identity() + k * sinth + k * k * (1.0 - costh)
    };
    // B = [I | −v] · Rv[:, 0..2]
    let m23 = SMatrix::<f64, 2, 3>::new(1.0, 0.0, -v.x, 0.0, 1.0, -v.y);
    let b = m23 * rv.fixed_view::<3, 2>(0, 0);
    let a = b.try_inverse()? * j;
    let aat = a * a.transpose();
    let gamma = (0.5
        * (aat[(0, 0)]
            + aat[(1, 1)]
            + ((aat[(0, 0)] - aat[(1, 1)]).powi(2) + 4.0 * aat[(0, 1)].powi(2)).sqrt()))
    .sqrt();
    if !(gamma > 0.0) {
        return None;
    }
    let r22 = a / gamma;
    let hm = Matrix2::identity() - r22.transpose() * r22;
    let mut bb = Vector2::new(hm[(0, 0)].max(0.0).sqrt(), hm[(1, 1)].max(0.0).sqrt());
    if hm[(0, 1)] < 0.0 {
        bb.y = -bb.y;
    }
    let c1 = Vector3::new(r22[(0, 0)], r22[(1, 0)], bb.x);
    let c2 = Vector3::new(r22[(0, 1)], r22[(1, 1)], bb.y);
    let d = c1.cross(&c2);
    let ra = Matrix3::new(
        r22[(0, 0)],
        r22[(0, 1)],
        d.x,
        r22[(1, 0)],
        r22[(1, 1)],
        d.y,
        bb.x,
        bb.y,
        d.z,
    );
    let rb = Matrix3::new(
        r22[(0, 0)],
        r22[(0, 1)],
        -d.x,
        r22[(1, 0)],
        r22[(1, 1)],
        -d.y,
        -bb.x,
        -bb.y,
        d.z,
    );
    Some([rv * ra, rv * rb])
}

/// Least-squares translation for a known rotation: `(R X + t)` projects to `u` for every point.
fn translation_for(
    rotation: &Matrix3<f64>,
    model: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> Option<Vector3<f64>> {
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for (x, u) in model.iter().zip(image) {
        let rx = rotation * x;
        // x_c/z_c = u: (rx.x + tx) − u (rx.z + tz) = 0, same for y.
        let rows = [
            (Vector3::new(1.0, 0.0, -u.x), u.x * rx.z - rx.x),
            (Vector3::new(0.0, 1.0, -u.y), u.y * rx.z - rx.y),
        ];
        for (a, b) in rows {
            ata += a * a.transpose();
            atb += a * b;
        }
    }
    ata.try_inverse().map(|inv| inv * atb)
}

/// Both IPPE poses of a planar model (`plane` in the model's z = 0 plane) seen at normalised
/// image points `image`.
#[must_use]
pub fn solve(plane: &[Vector2<f64>], image: &[Vector2<f64>]) -> Vec<PlanarPose> {
    let n = plane.len();
    if n < 4 || image.len() != n {
        return Vec::new();
    }
    // Centre the model so the Jacobian is taken at its centroid.
    let c = plane.iter().fold(Vector2::zeros(), |a, p| a + p) / n as f64;
    let centred: Vec<Vector2<f64>> = plane.iter().map(|p| p - c).collect();
    let Some(h) = homography(&centred, image) else {
        return Vec::new();
    };
    let v = Vector2::new(h[(0, 2)], h[(1, 2)]);
    let j = Matrix2::new(
        h[(0, 0)] - h[(2, 0)] * v.x,
        h[(0, 1)] - h[(2, 1)] * v.x,
        h[(1, 0)] - h[(2, 0)] * v.y,
        h[(1, 1)] - h[(2, 1)] * v.y,
    );
    let Some(rots) = ippe_rotations(v, j) else {
        return Vec::new();
    };
    let model: Vec<Vector3<f64>> = centred
        .iter()
        .map(|p| Vector3::new(p.x, p.y, 0.0))
        .collect();
    let mut out = Vec::new();
    for r in rots {
        // Re-orthonormalise against round-off.
        let r = Rotation3::from_matrix_eps(&r, 1e-12, 32, Rotation3::from_matrix_unchecked(r))
            .into_inner();
        if let Some(t) = translation_for(&r, &model, image) {
            // Undo the centring: X_c = R (X − c) + t = R X + (t − R c).
            let t = t - r * Vector3::new(c.x, c.y, 0.0);
            if t.iter().chain(r.iter()).all(|x| x.is_finite()) {
                out.push(PlanarPose {
                    rotation: r,
                    translation: t,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn one_solution_is_exact() {
        let plane = [
            Vector2::new(-0.26, 0.0),
            Vector2::new(0.26, 0.0),
            Vector2::new(0.0, -0.07),
            Vector2::new(0.0, 0.07),
            Vector2::new(0.1, 0.03),
        ];
        for (roll, pitch, yaw, t) in [
            (0.1, 0.2, 0.5, Vector3::new(0.3, -0.2, 8.0)),
            (0.0, 0.0, 0.0, Vector3::new(0.0, 0.0, 10.0)),
            (-0.2, 0.3, -1.0, Vector3::new(-1.0, 0.5, 3.0)),
        ] {
            let r = UnitQuaternion::from_euler_angles(roll, pitch, yaw).to_rotation_matrix();
            let r = r.into_inner();
            for k in 4..=5 {
                let img: Vec<Vector2<f64>> = plane[..k]
                    .iter()
                    .map(|p| {
                        let x = r * Vector3::new(p.x, p.y, 0.0) + t;
                        Vector2::new(x.x / x.z, x.y / x.z)
                    })
                    .collect();
                let sols = solve(&plane[..k], &img);
                assert_eq!(sols.len(), 2);
                let best = sols
                    .iter()
                    .map(|s| (s.rotation - r).abs().max() + (s.translation - t).abs().max())
                    .fold(f64::MAX, f64::min);
                assert!(best < 1e-8, "best {best}");
            }
        }
    }
}
