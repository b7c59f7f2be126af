//! Added mass M_A. A vehicle file may give the full 6×6 matrix (Fossen 2011, eq. 6.41, with
//! M_A = −[X_u̇ X_v̇ …]); for a slender hull with no better data it can be derived from the
//! prolate spheroid of the hull's length and diameter with Lamb's k-factors (Lamb, *Hydrodynamics*,
//! §373; the formulas as in Fossen 2011, §6.4.1, and Imlay 1961).

use crate::{HydroError, Matrix6};

/// Lamb's k-factors of a prolate spheroid of semi-axes `a` (along x) ≥ `b`: (k1, k2, k′)
/// for surge, sway/heave and pitch/yaw.
pub fn lamb_k_factors(a: f64, b: f64) -> Result<(f64, f64, f64), HydroError> {
    if !(a.is_finite() && b.is_finite()) {
        return Err(HydroError::NonFinite {
            what: "spheroid semi-axes".into(),
        });
    }
    if !(b > 0.0 && a > b) {
        return Err(HydroError::Invalid {
            what: "spheroid".into(),
            message: format!("need length > diameter > 0 (got semi-axes a = {a}, b = {b})"),
        });
    }
    let e2 = 1.0 - (b / a).powi(2);
    let e = e2.sqrt();
    let log = ((1.0 + e) / (1.0 - e)).ln();
    let alpha0 = 2.0 * (1.0 - e2) / (e * e2) * (0.5 * log - e);
    let beta0 = 1.0 / e2 - (1.0 - e2) / (2.0 * e * e2) * log;
    let k1 = alpha0 / (2.0 - alpha0);
    let k2 = beta0 / (2.0 - beta0);
    let kp = e2 * e2 * (beta0 - alpha0) / ((2.0 - e2) * (2.0 * e2 - (2.0 - e2) * (beta0 - alpha0)));
    Ok((k1, k2, kp))
}

/// M_A of a prolate spheroid of the given length and diameter (m) in water of density `rho`
/// (kg/m³): diag(k1 m, k2 m, k2 m, 0, k′ I_y, k′ I_y) with m = 4/3 π ρ a b² the displaced mass
/// and I_y = 4/15 π ρ a b² (a² + b²) its pitch inertia. The roll term is zero (an ideal fluid
/// does not grip a body of revolution), so M_A is only positive semi-definite.
pub fn prolate_spheroid_added_mass(
    length: f64,
    diameter: f64,
    rho: f64,
) -> Result<Matrix6, HydroError> {
    if !(rho.is_finite() && rho > 0.0) {
        return Err(HydroError::Invalid {
            what: "water density".into(),
            message: format!("must be positive (got {rho})"),
        });
    }
    let a = 0.5 * length;
    let b = 0.5 * diameter;
    let (k1, k2, kp) = lamb_k_factors(a, b)?;
    let m = 4.0 / 3.0 * std::f64::consts::PI * rho * a * b * b;
    let iy = 4.0 / 15.0 * std::f64::consts::PI * rho * a * b * b * (a * a + b * b);
    Ok(Matrix6::from_diagonal(&crate::Vector6::new(
        k1 * m,
        k2 * m,
        k2 * m,
        0.0,
        kp * iy,
        kp * iy,
    )))
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values: zero and clamps are exact by construction
mod tests {
    use super::*;

    /// Lamb's table (Hydrodynamics, §373) of k1, k2, k′ against the axis ratio a/b, printed to three
    /// figures; the closed forms must agree to ±0.003.
    #[test]
    fn k_factors_match_lambs_table() {
        let table = [
            (2.0, 0.209, 0.702, 0.240),
            (3.99, 0.082, 0.860, 0.608),
            (6.01, 0.045, 0.918, 0.764),
            (9.97, 0.021, 0.960, 0.883),
        ];
        for (ratio, k1, k2, kp) in table {
            let (a1, a2, ap) = lamb_k_factors(ratio, 1.0).unwrap();
            assert!((a1 - k1).abs() < 3e-3, "a/b {ratio}: k1 {a1} vs {k1}");
            assert!((a2 - k2).abs() < 3e-3, "a/b {ratio}: k2 {a2} vs {k2}");
            assert!((ap - kp).abs() < 3e-3, "a/b {ratio}: k' {ap} vs {kp}");
        }
    }

    #[test]
    fn near_sphere_and_slender_limits() {
        let (k1, k2, kp) = lamb_k_factors(1.001, 1.0).unwrap();
        assert!((k1 - 0.5).abs() < 2e-3 && (k2 - 0.5).abs() < 2e-3 && kp.abs() < 2e-3);
        let (k1, k2, kp) = lamb_k_factors(200.0, 1.0).unwrap();
        assert!(k1 < 1e-3 && (k2 - 1.0).abs() < 1e-3 && kp > 0.99);
    }

    #[test]
    fn remus_sized_spheroid_is_close_to_prestero() {
        // Prestero (2001) lists X_u̇ = −0.93 kg and Y_v̇ = −35.5 kg (strip theory with fins);
        // the bare spheroid must give the same order of magnitude, a bit smaller.
        let ma = prolate_spheroid_added_mass(1.33, 0.191, 1030.0).unwrap();
        assert!(ma[(0, 0)] > 0.5 && ma[(0, 0)] < 1.0, "{}", ma[(0, 0)]);
        assert!(ma[(1, 1)] > 20.0 && ma[(1, 1)] < 35.5, "{}", ma[(1, 1)]);
        assert_eq!(ma[(3, 3)], 0.0);
    }

    #[test]
    fn bad_shapes_are_refused() {
        assert!(prolate_spheroid_added_mass(0.1, 0.2, 1000.0).is_err());
        assert!(prolate_spheroid_added_mass(1.0, f64::NAN, 1000.0).is_err());
        assert!(prolate_spheroid_added_mass(1.0, 0.2, -1.0).is_err());
    }
}
