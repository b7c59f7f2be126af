//! Restoring forces of weight and buoyancy, g(η) (Fossen 2011, eq. 4.6), for a fully submerged
//! vehicle with its centre of gravity r_g and centre of buoyancy r_b in the body frame:
//!
//! ```text
//! f_g = Rᵀ [0, 0, W],  f_b = −Rᵀ [0, 0, B],  g(η) = −[f_g + f_b; r_g × f_g + r_b × f_b]
//! ```
//!
//! with R = world_from_body (NED). g(η) is the gradient of the potential energy
//! U = −W z_cg + B z_cb (z down), which [`Hydrostatics::potential_energy`] returns.

use crate::{Vector3, Vector6};
use nalgebra::{Isometry3, UnitQuaternion};

/// Weight, buoyancy and where they act.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hydrostatics {
    /// Weight W = m g, N.
    pub weight: f64,
    /// Buoyancy B = ρ g ∇, N.
    pub buoyancy: f64,
    /// Centre of gravity, body frame, m.
    pub r_g: Vector3,
    /// Centre of buoyancy, body frame, m.
    pub r_b: Vector3,
}

impl Hydrostatics {
    /// g(η) in the body frame for the attitude `world_from_body`.
    #[must_use]
    #[inline]
    pub fn restoring(&self, world_from_body: &UnitQuaternion<f64>) -> Vector6 {
        let down = world_from_body.inverse_transform_vector(&Vector3::z());
        let f_g = down * self.weight;
        let f_b = -down * self.buoyancy;
        -crate::join(&(f_g + f_b), &(self.r_g.cross(&f_g) + self.r_b.cross(&f_b)))
    }

    /// Potential energy U = −W z_cg + B z_cb, J (zero when both centres are at z = 0).
    #[must_use]
    pub fn potential_energy(&self, world_from_body: &Isometry3<f64>) -> f64 {
        let z_cg = (world_from_body * nalgebra::Point3::from(self.r_g)).z;
        let z_cb = (world_from_body * nalgebra::Point3::from(self.r_b)).z;
        -self.weight * z_cg + self.buoyancy * z_cb
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn remus() -> Hydrostatics {
        Hydrostatics {
            weight: 299.0,
            buoyancy: 306.0,
            r_g: Vector3::new(0.0, 0.0, 0.0196),
            r_b: Vector3::zeros(),
        }
    }

    #[test]
    fn level_vehicle_feels_only_net_buoyancy() {
        let g = remus().restoring(&UnitQuaternion::identity());
        // τ = g: a net upward (negative z) force B − W appears as g_z = W − B... with the minus
        // sign of the equation of motion the vehicle accelerates upward.
        assert!((g[2] - (-(299.0 - 306.0))).abs() < 1e-12);
        assert!(g.fixed_rows::<3>(3).norm() < 1e-12);
    }

    #[test]
    fn roll_gives_righting_moment() {
        let h = remus();
        let phi = 0.3_f64;
        let q = UnitQuaternion::from_euler_angles(phi, 0.0, 0.0);
        let g = h.restoring(&q);
        // Fossen eq. 4.15: g_K = W z_g cos θ sin φ for r_b = 0 (moment −g_K rights the roll).
        assert!((g[3] - 299.0 * 0.0196 * phi.sin()).abs() < 1e-12);
    }

    #[test]
    fn restoring_is_gradient_of_potential() {
        let h = Hydrostatics {
            weight: 100.0,
            buoyancy: 102.0,
            r_g: Vector3::new(0.02, -0.01, 0.05),
            r_b: Vector3::new(-0.01, 0.0, -0.02),
        };
        let iso = Isometry3::from_parts(
            nalgebra::Translation3::new(1.0, 2.0, 3.0),
            UnitQuaternion::from_euler_angles(0.3, -0.2, 0.7),
        );
        let g = h.restoring(&iso.rotation);
        // dU/dt = g · ν for any ν (power of restoring forces is −dU/dt; equation has +g).
        let nu = Vector6::new(0.3, -0.4, 0.2, 0.5, -0.1, 0.25);
        let dt = 1e-6;
        let v = iso.rotation * Vector3::new(nu[0], nu[1], nu[2]);
        let w = iso.rotation * Vector3::new(nu[3], nu[4], nu[5]);
        let next = Isometry3::from_parts(
            nalgebra::Translation3::from(iso.translation.vector + v * dt),
            UnitQuaternion::from_scaled_axis(w * dt) * iso.rotation,
        );
        let prev = Isometry3::from_parts(
            nalgebra::Translation3::from(iso.translation.vector - v * dt),
            UnitQuaternion::from_scaled_axis(-w * dt) * iso.rotation,
        );
        let du = (h.potential_energy(&next) - h.potential_energy(&prev)) / (2.0 * dt);
        assert!((du - g.dot(&nu)).abs() < 1e-6, "{du} vs {}", g.dot(&nu));
    }
}
