//! Hydrodynamic damping D(ν_r) ν_r = D_l ν_r + D_q (|ν_r| ∘ ν_r) (Fossen 2011, §6.5 and §7.1):
//! a linear matrix D_l and a quadratic matrix D_q whose entry (i, j) multiplies |ν_j| ν_j in
//! row i. Both hold *positive* numbers for resistance (D = −[X_u X_v …]).
//!
//! Two ways to fill it: the diagonal form (one linear and one quadratic coefficient per degree of
//! freedom, as for the BlueROV2) and Prestero's coefficient form (Prestero 2001, §4.3: axial drag
//! X_u|u| and the cross-flow drag terms Y_v|v|, Y_r|r|, Z_w|w|, Z_q|q|, K_p|p|, M_w|w|, M_q|q|,
//! N_v|v|, N_r|r|; signs as in the thesis, e.g. X_u|u| = −1.62 kg/m).

use crate::{HydroError, Matrix6, Vector6};

/// Linear and quadratic damping matrices, positive for resistance.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Damping {
    /// D_l, N s/m (and N m s/rad...).
    pub linear: Matrix6,
    /// D_q: row i, column j multiplies |ν_j| ν_j.
    pub quadratic: Matrix6,
}

/// Prestero's quadratic coefficients, with the signs of the thesis (negative for resistance).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[allow(non_snake_case)]
pub struct PresteroDamping {
    pub Xuu: f64,
    pub Yvv: f64,
    pub Yrr: f64,
    pub Zww: f64,
    pub Zqq: f64,
    pub Kpp: f64,
    pub Mww: f64,
    pub Mqq: f64,
    pub Nvv: f64,
    pub Nrr: f64,
}

impl Damping {
    /// No damping at all.
    #[must_use]
    pub fn zero() -> Self {
        Self {
            linear: Matrix6::zeros(),
            quadratic: Matrix6::zeros(),
        }
    }

    /// Diagonal form: `linear[i]` N s/m and `quadratic[i]` N s²/m², positive for resistance.
    #[must_use]
    pub fn diagonal(linear: [f64; 6], quadratic: [f64; 6]) -> Self {
        Self {
            linear: Matrix6::from_diagonal(&Vector6::from(linear)),
            quadratic: Matrix6::from_diagonal(&Vector6::from(quadratic)),
        }
    }

    /// Prestero's form (coefficients negative for resistance, as printed in the thesis).
    #[must_use]
    pub fn prestero(c: &PresteroDamping) -> Self {
        let mut q = Matrix6::zeros();
        q[(0, 0)] = -c.Xuu;
        q[(1, 1)] = -c.Yvv;
        q[(1, 5)] = -c.Yrr;
        q[(2, 2)] = -c.Zww;
        q[(2, 4)] = -c.Zqq;
        q[(3, 3)] = -c.Kpp;
        q[(4, 2)] = -c.Mww;
        q[(4, 4)] = -c.Mqq;
        q[(5, 1)] = -c.Nvv;
        q[(5, 5)] = -c.Nrr;
        Self {
            linear: Matrix6::zeros(),
            quadratic: q,
        }
    }

    /// D(ν_r) ν_r: the damping force and moment (to be subtracted from τ).
    #[must_use]
    #[inline]
    pub fn force(&self, nu_r: &Vector6) -> Vector6 {
        let abs_sq = nu_r.map(|x| x * x.abs());
        self.linear * nu_r + self.quadratic * abs_sq
    }

    /// The damping matrix D(ν_r) itself, D_l + D_q diag(|ν_r|).
    #[must_use]
    pub fn matrix(&self, nu_r: &Vector6) -> Matrix6 {
        self.linear + self.quadratic * Matrix6::from_diagonal(&nu_r.abs())
    }

    /// Refuse NaN and damping that could feed energy in: the diagonal must be ≥ 0 and the
    /// symmetric part of D_l positive semi-definite.
    pub fn validate(&self) -> Result<(), HydroError> {
        if self
            .linear
            .iter()
            .chain(self.quadratic.iter())
            .any(|x| !x.is_finite())
        {
            return Err(HydroError::NonFinite {
                what: "damping".into(),
            });
        }
        for i in 0..6 {
            if self.linear[(i, i)] < 0.0 || self.quadratic[(i, i)] < 0.0 {
                return Err(HydroError::Invalid {
                    what: "damping".into(),
                    message: format!(
                        "diagonal term {i} is negative (it would push the vehicle, not resist it)"
                    ),
                });
            }
        }
        let sym = 0.5 * (self.linear + self.linear.transpose());
        if !crate::is_symmetric_positive_semidefinite(&sym) {
            return Err(HydroError::Invalid {
                what: "linear damping".into(),
                message: "its symmetric part is not positive semi-definite".into(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prestero_form_gives_the_thesis_terms() {
        let c = PresteroDamping {
            Xuu: -1.62,
            Yvv: -131.0,
            Nrr: -94.0,
            Yrr: 0.632,
            ..Default::default()
        };
        let d = Damping::prestero(&c);
        let nu = Vector6::new(1.5, -0.1, 0.0, 0.0, 0.0, 0.2);
        let f = d.force(&nu);
        assert!((f[0] - 1.62 * 1.5 * 1.5).abs() < 1e-12);
        // Y = −(Y_v|v| v|v| + Y_r|r| r|r|) appears with the sign flipped because D is subtracted.
        assert!((f[1] - (131.0 * -0.1 * 0.1 - 0.632 * 0.2 * 0.2)).abs() < 1e-12);
        assert!((f[5] - 94.0 * 0.04).abs() < 1e-12);
        assert!((d.matrix(&nu) * nu - f).amax() < 1e-12);
    }

    #[test]
    fn diagonal_damping_dissipates() {
        let d = Damping::diagonal(
            [13.7, 0.0, 33.0, 0.0, 0.8, 0.0],
            [141.0, 217.0, 190.0, 1.19, 0.47, 1.5],
        );
        d.validate().unwrap();
        let nu = Vector6::new(0.3, -0.2, 0.1, 0.5, -0.4, 0.2);
        assert!(nu.dot(&d.force(&nu)) > 0.0);
    }

    #[test]
    fn negative_damping_is_refused() {
        let d = Damping::diagonal([-1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0; 6]);
        assert!(d.validate().is_err());
        let mut d = Damping::zero();
        d.quadratic[(2, 2)] = f64::NAN;
        assert!(d.validate().is_err());
    }
}
