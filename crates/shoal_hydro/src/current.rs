//! Ocean current (Fossen 2011, §10.3). The current is a velocity field of the water in the world
//! frame (NED), irrotational, constant in time; it may vary with depth. The vehicle feels the
//! relative velocity ν_r = ν − ν_c with ν_c = [Rᵀ v_c; 0] (R = world_from_body).

use crate::{Vector3, Vector6};
use nalgebra::UnitQuaternion;

/// The water's velocity, world frame (NED), m/s.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, Default)]
pub enum Current {
    /// Still water.
    #[default]
    None,
    /// The same velocity everywhere.
    Constant(Vector3),
    /// Piecewise linear in depth between samples `(depth_m, velocity)`, sorted by depth, held
    /// constant above the first and below the last sample.
    DepthProfile(Vec<(f64, Vector3)>),
}

impl Current {
    /// Velocity of the water at depth `z` (m, positive down), world frame.
    #[must_use]
    pub fn velocity_at(&self, z: f64) -> Vector3 {
        self.velocity_and_gradient(z).0
    }

    /// Velocity at depth `z` and its derivative with respect to depth.
    #[must_use]
    #[inline]
    pub fn velocity_and_gradient(&self, z: f64) -> (Vector3, Vector3) {
        match self {
            Self::None => (Vector3::zeros(), Vector3::zeros()),
            Self::Constant(v) => (*v, Vector3::zeros()),
            Self::DepthProfile(samples) => {
                let Some(first) = samples.first() else {
                    return (Vector3::zeros(), Vector3::zeros());
                };
                if z <= first.0 || samples.len() == 1 {
                    return (first.1, Vector3::zeros());
                }
                for pair in samples.windows(2) {
                    let (z0, v0) = pair[0];
                    let (z1, v1) = pair[1];
                    if z <= z1 {
                        let span = z1 - z0;
                        if span <= 0.0 {
                            return (v1, Vector3::zeros());
                        }
                        let grad = (v1 - v0) / span;
                        return (v0 + grad * (z - z0), grad);
                    }
                }
                (samples[samples.len() - 1].1, Vector3::zeros())
            }
        }
    }

    /// ν_c = [Rᵀ v_c; 0] in the body frame, and its time derivative seen from the body,
    /// ν̇_c = [Rᵀ (∂v_c/∂z) ż − ω × Rᵀ v_c; 0], for the vehicle at `z` with attitude
    /// `world_from_body`, body angular rate `omega` and depth rate `z_dot`.
    #[must_use]
    #[inline]
    pub fn body_velocity_and_rate(
        &self,
        z: f64,
        world_from_body: &UnitQuaternion<f64>,
        omega: &Vector3,
        z_dot: f64,
    ) -> (Vector6, Vector6) {
        let (v, grad) = self.velocity_and_gradient(z);
        let vb = world_from_body.inverse_transform_vector(&v);
        let rate = world_from_body.inverse_transform_vector(&(grad * z_dot)) - omega.cross(&vb);
        (
            crate::join(&vb, &Vector3::zeros()),
            crate::join(&rate, &Vector3::zeros()),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_interpolates_and_clamps() {
        let c = Current::DepthProfile(vec![
            (0.0, Vector3::new(0.5, 0.0, 0.0)),
            (10.0, Vector3::new(0.1, 0.2, 0.0)),
        ]);
        assert!((c.velocity_at(-3.0) - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
        assert!((c.velocity_at(5.0) - Vector3::new(0.3, 0.1, 0.0)).norm() < 1e-15);
        assert!((c.velocity_at(50.0) - Vector3::new(0.1, 0.2, 0.0)).norm() < 1e-15);
        let (_, g) = c.velocity_and_gradient(5.0);
        assert!((g - Vector3::new(-0.04, 0.02, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn body_frame_current_rotates_with_the_vehicle() {
        let c = Current::Constant(Vector3::new(0.3, 0.0, 0.0));
        let yaw90 = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let (nu_c, _) = c.body_velocity_and_rate(0.0, &yaw90, &Vector3::zeros(), 0.0);
        // Heading east, a northward current comes from the left: v_c body = (0, −0.3, 0).
        assert!((nu_c - Vector6::new(0.0, -0.3, 0.0, 0.0, 0.0, 0.0)).norm() < 1e-12);
    }
}
