//! Rigid transforms. A [`Pose`] named `a_from_b` maps points of frame b into frame a:
//! `p_a = a_from_b * p_b` (the paper's Eq. 1, `X_c = R X_w + t`, is `camera_from_pattern`).
//! Euler angles follow Fossen / SNAME: ZYX (yaw, then pitch, then roll), radians in code.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// An SE(3) transform `a_from_b`.
pub type Pose = Isometry3<f64>;

/// Errors building poses from raw numbers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    /// The matrix is not orthonormal with determinant +1.
    #[error(
        "matrix is not a rotation (|RᵀR − I| = {orthogonality_error:.2e}, det = {determinant:.6}); \
         give an orthonormal matrix with determinant +1"
    )]
    NotARotation {
        orthogonality_error: f64,
        determinant: f64,
    },
    /// A component is NaN or infinite.
    #[error("pose has a non-finite component; give finite numbers")]
    NonFinite,
}

/// Tolerance on `|RᵀR − I|` (max abs entry) when accepting a rotation matrix from a file.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// Check a 3×3 matrix is a proper rotation and re-orthonormalise it to machine precision.
pub fn rotation_from_matrix(m: &Matrix3<f64>) -> Result<Rotation3<f64>, PoseError> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(PoseError::NonFinite);
    }
    let orthogonality_error = (m.transpose() * m - Matrix3::identity()).amax();
    let determinant = m.determinant();
    if orthogonality_error > ROTATION_TOLERANCE || determinant <= 0.0 {
        return Err(PoseError::NotARotation {
            orthogonality_error,
            determinant,
        });
    }
    // Polar decomposition through the nearest rotation (SVD) removes the remaining round-off.
    Ok(Rotation3::from_matrix_eps(
        m,
        1e-15,
        64,
        Rotation3::identity(),
    ))
}

/// Build `a_from_b` from a rotation matrix and a translation, validating both.
pub fn pose_from_matrix(
    rotation: &Matrix3<f64>,
    translation: &Vector3<f64>,
) -> Result<Pose, PoseError> {
    if translation.iter().any(|x| !x.is_finite()) {
        return Err(PoseError::NonFinite);
    }
    let r = rotation_from_matrix(rotation)?;
    Ok(Isometry3::from_parts(
        Translation3::from(*translation),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}

/// Rotation from ZYX Euler angles (roll φ about x, pitch θ about y, yaw ψ about z), radians:
/// `R = Rz(ψ) Ry(θ) Rx(φ)` (Fossen 2011, Eq. 2.18).
#[must_use]
pub fn rotation_from_euler(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll, pitch, yaw)
}

/// ZYX Euler angles `(roll, pitch, yaw)` of a rotation, radians.
#[must_use]
pub fn euler_from_rotation(q: &UnitQuaternion<f64>) -> (f64, f64, f64) {
    q.euler_angles()
}

/// Angle of the rotation that takes `a` to `b` (geodesic distance on SO(3)), radians.
#[must_use]
pub fn rotation_angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

/// Relative translation error `|t_est − t_true| / |t_true|` (a fraction, not %).
#[must_use]
pub fn relative_translation_error(estimate: &Pose, truth: &Pose) -> f64 {
    let t = truth.translation.vector;
    (estimate.translation.vector - t).norm() / t.norm().max(f64::MIN_POSITIVE)
}

/// Degrees to radians.
#[must_use]
pub fn deg(x: f64) -> f64 {
    x.to_radians()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Point3;

    #[test]
    fn a_from_b_composes() {
        let world_from_body = Pose::from_parts(
            Translation3::new(1.0, 2.0, 3.0),
            rotation_from_euler(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let body_from_camera = Pose::translation(0.5, 0.0, 0.0);
        let world_from_camera = world_from_body * body_from_camera;
        // A camera 0.5 m forward on a body yawed 90° (facing east in NED) sits 0.5 m east.
        let p = world_from_camera * Point3::origin();
        assert_relative_eq!(p, Point3::new(1.0, 2.5, 3.0), epsilon = 1e-12);
        let back = world_from_camera.inverse() * p;
        assert_relative_eq!(back, Point3::origin(), epsilon = 1e-12);
    }

    #[test]
    fn euler_round_trip_zyx() {
        let (r, p, y) = (0.1, -0.4, 2.5);
        let q = rotation_from_euler(r, p, y);
        let m = q.to_rotation_matrix();
        // Hand-computed ZYX first column: [cψcθ, sψcθ, −sθ].
        assert_relative_eq!(m[(0, 0)], y.cos() * p.cos(), epsilon = 1e-12);
        assert_relative_eq!(m[(1, 0)], y.sin() * p.cos(), epsilon = 1e-12);
        assert_relative_eq!(m[(2, 0)], -p.sin(), epsilon = 1e-12);
        let (r2, p2, y2) = euler_from_rotation(&q);
        assert_relative_eq!(r2, r, epsilon = 1e-12);
        assert_relative_eq!(p2, p, epsilon = 1e-12);
        assert_relative_eq!(y2, y, epsilon = 1e-12);
    }

    #[test]
    fn non_rotations_are_refused() {
        let t = Vector3::new(0.0, 0.0, 10.0);
        assert!(pose_from_matrix(&Matrix3::identity(), &t).is_ok());
        let scaled = Matrix3::identity() * 1.01;
        assert!(matches!(
            pose_from_matrix(&scaled, &t),
            Err(PoseError::NotARotation { .. })
        ));
        let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        assert!(matches!(
            pose_from_matrix(&reflection, &t),
            Err(PoseError::NotARotation { .. })
        ));
        let mut nan = Matrix3::identity();
        nan[(0, 1)] = f64::NAN;
        assert_eq!(pose_from_matrix(&nan, &t), Err(PoseError::NonFinite));
    }

    #[test]
    fn errors_between_poses() {
        let truth = Pose::translation(0.0, 0.0, 10.0);
        let est = Pose::from_parts(
            Translation3::new(0.0, 0.1, 10.0),
            rotation_from_euler(0.0, deg(2.0), 0.0),
        );
        assert_relative_eq!(
            relative_translation_error(&est, &truth),
            0.01,
            epsilon = 1e-12
        );
        assert_relative_eq!(
            rotation_angle_between(&est.rotation, &truth.rotation),
            deg(2.0),
            epsilon = 1e-12
        );
    }
}
