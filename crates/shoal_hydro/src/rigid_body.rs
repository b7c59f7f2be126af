//! Rigid-body mass matrix M_RB about the body origin with the centre of gravity offset r_g
//! (Fossen 2011, eq. 3.44), and the Coriolis–centripetal matrix of a symmetric mass matrix in the
//! velocity-dependent skew-symmetric form of Sagatun and Fossen (Fossen 2011, Theorem 3.2,
//! eq. 3.46; the same form gives C_A(ν_r) of eq. 6.43, Munk moment included).

use crate::{Matrix3, Matrix6, Vector3, Vector6, angular, linear, skew};

/// Mass and inertia of the dry vehicle.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RigidBodyParams {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of gravity in the body frame, m.
    pub r_g: Vector3,
    /// Inertia tensor about the body origin (not the CG), body axes, kg m².
    pub inertia_origin: Matrix3,
}

impl RigidBodyParams {
    /// Inertia about the CG: I_g = I_o + m S²(r_g) (parallel-axis theorem, Fossen 2011 eq. 3.37).
    #[must_use]
    pub fn inertia_cg(&self) -> Matrix3 {
        let s = skew(&self.r_g);
        self.inertia_origin + self.mass * s * s
    }
}

/// M_RB = [[m I, −m S(r_g)], [m S(r_g), I_o]] (Fossen 2011, eq. 3.44).
#[must_use]
pub fn mass_matrix_rb(p: &RigidBodyParams) -> Matrix6 {
    let mut m = Matrix6::zeros();
    let s = skew(&p.r_g) * p.mass;
    m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * p.mass));
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-s));
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&s);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&p.inertia_origin);
    m
}

/// C(ν) = [[0, −S(M11 ν1 + M12 ν2)], [−S(M11 ν1 + M12 ν2), −S(M21 ν1 + M22 ν2)]] for a symmetric
/// mass matrix M (Fossen 2011, Theorem 3.2). C is skew-symmetric, so νᵀ C(ν) ν = 0: it does no
/// work.
#[must_use]
pub fn coriolis_matrix(mass: &Matrix6, nu: &Vector6) -> Matrix6 {
    let (a, b) = momenta(mass, nu);
    let mut c = Matrix6::zeros();
    let sa = skew(&a);
    c.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sa));
    c.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-sa));
    c.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-skew(&b)));
    c
}

/// C(ν) ν computed directly: `[ν2 × a; ν1 × a + ν2 × b]`, a = M11 ν1 + M12 ν2, b = M21 ν1 + M22 ν2.
#[must_use]
#[inline]
pub fn coriolis_times(mass: &Matrix6, nu: &Vector6) -> Vector6 {
    let (a, b) = momenta(mass, nu);
    let v1 = linear(nu);
    let v2 = angular(nu);
    crate::join(&v2.cross(&a), &(v1.cross(&a) + v2.cross(&b)))
}

#[inline]
fn momenta(mass: &Matrix6, nu: &Vector6) -> (Vector3, Vector3) {
    let h = mass * nu;
    (linear(&h), angular(&h))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> RigidBodyParams {
        RigidBodyParams {
            mass: 30.5,
            r_g: Vector3::new(0.01, -0.02, 0.0196),
            inertia_origin: Matrix3::from_diagonal(&Vector3::new(0.177, 3.45, 3.45)),
        }
    }

    #[test]
    fn coriolis_is_skew_and_matches_vector_form() {
        let m = mass_matrix_rb(&params());
        let nu = Vector6::new(1.5, -0.2, 0.1, 0.3, -0.05, 0.2);
        let c = coriolis_matrix(&m, &nu);
        assert!((c + c.transpose()).amax() < 1e-12);
        assert!((c * nu - coriolis_times(&m, &nu)).amax() < 1e-12);
        assert!(nu.dot(&(c * nu)).abs() < 1e-12);
    }

    #[test]
    fn textbook_form_without_cg_offset() {
        // With r_g = 0, C_RB ν = [m ω × v; ω × I ω].
        let mut p = params();
        p.r_g = Vector3::zeros();
        let m = mass_matrix_rb(&p);
        let nu = Vector6::new(1.0, 0.5, -0.3, 0.2, 0.1, -0.4);
        let v = linear(&nu);
        let w = angular(&nu);
        let expected = crate::join(&(p.mass * w.cross(&v)), &w.cross(&(p.inertia_origin * w)));
        assert!((coriolis_times(&m, &nu) - expected).amax() < 1e-12);
    }

    #[test]
    fn mass_matrix_is_symmetric_and_cg_inertia_is_smaller() {
        let p = params();
        let m = mass_matrix_rb(&p);
        assert!((m - m.transpose()).amax() < 1e-15);
        assert!(crate::is_symmetric_positive_definite(&m));
        let ig = p.inertia_cg();
        assert!(ig[(0, 0)] < p.inertia_origin[(0, 0)]);
    }
}
