//! Conversions between rapier's glam types and our nalgebra f64 types. Only this crate sees glam.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Pose, Rotation, Vector};

pub(crate) fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

pub(crate) fn to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

pub(crate) fn quat_to_na(q: Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(q.w, q.x, q.y, q.z))
}

pub(crate) fn quat_to_glam(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::from_xyzw(q.i, q.j, q.k, q.w)
}

pub(crate) fn pose_to_na(p: &Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(to_na(p.translation)),
        quat_to_na(p.rotation),
    )
}

pub(crate) fn pose_to_glam(p: &Isometry3<f64>) -> Pose {
    Pose::from_parts(to_glam(&p.translation.vector), quat_to_glam(&p.rotation))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let iso = Isometry3::from_parts(
            Translation3::new(1.0, -2.0, 3.5),
            UnitQuaternion::from_euler_angles(0.3, -0.4, 1.2),
        );
        let back = pose_to_na(&pose_to_glam(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-15);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-12);
        let v = Vector3::new(0.1, 0.2, 0.3);
        let rotated = pose_to_glam(&iso).rotation * to_glam(&v);
        assert!((to_na(rotated) - iso.rotation * v).norm() < 1e-14);
    }
}
