//! Scattering phase functions for the Monte Carlo reference renderer ([`crate::reference`]):
//! evaluation `p(cos ψ)` (sr⁻¹, normalised over the sphere) and sampling of the scattering angle.
//!
//! - Henyey–Greenstein (1941), asymmetry `g`, sampled by its closed-form inverse CDF.
//! - Fournier–Forand (Fournier & Forand 1994; the normalised form and its backscatter fraction as
//!   given by Mobley, Sundman & Boss 2002, Applied Optics 41(6) 1035, Eq. 1–3; the cumulative
//!   distribution of Fournier & Jonasz 1999, Proc. SPIE 3761). Parametrised by the particles' real
//!   refractive index `n` (relative to water) and the backscatter fraction `B = b_b / b`, from
//!   which the Junge slope `μ` is solved. `n = 1.10`, `B = 0.0183` is the Fournier–Forand fit to
//!   Petzold's average particle phase function (Mobley et al. 2002), the measured phase function of
//!   natural waters. Sampled by inverting its closed-form CDF through a table.

use std::f64::consts::PI;

/// Refractive index of marine particles relative to water used with Petzold's backscatter fraction.
pub const PETZOLD_FF_INDEX: f64 = 1.10;
/// Backscatter fraction of Petzold's average particle phase function (Mobley et al. 2002).
pub const PETZOLD_BACKSCATTER_FRACTION: f64 = 0.0183;

/// Errors building a phase function.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhaseError {
    #[error("Henyey–Greenstein g = {value} must lie strictly between −1 and 1")]
    BadG { value: f64 },
    #[error(
        "Fournier–Forand backscatter fraction {value} must lie in (0.001, 0.5); Petzold's is 0.0183"
    )]
    BadBackscatter { value: f64 },
    #[error(
        "Fournier–Forand refractive index {value} must lie in (1.01, 1.3); marine particles ≈ 1.10"
    )]
    BadIndex { value: f64 },
}

/// A scattering phase function.
#[derive(Debug, Clone, PartialEq)]
pub enum PhaseFunction {
    HenyeyGreenstein { g: f64 },
    FournierForand(FournierForand),
}

impl PhaseFunction {
    pub fn henyey_greenstein(g: f64) -> Result<Self, PhaseError> {
        if !(g.is_finite() && g > -1.0 && g < 1.0) {
            return Err(PhaseError::BadG { value: g });
        }
        Ok(Self::HenyeyGreenstein { g })
    }

    /// Fournier–Forand fitted to Petzold's average particle phase function.
    pub fn petzold_fournier_forand() -> Result<Self, PhaseError> {
        Ok(Self::FournierForand(FournierForand::new(
            PETZOLD_FF_INDEX,
            PETZOLD_BACKSCATTER_FRACTION,
        )?))
    }

    /// `p(cos ψ)`, sr⁻¹.
    #[must_use]
    pub fn value(&self, cos_psi: f64) -> f64 {
        match self {
            Self::HenyeyGreenstein { g } => crate::water::henyey_greenstein(*g, cos_psi),
            Self::FournierForand(ff) => ff.value(cos_psi),
        }
    }

    /// `p` at the scattering angle `psi` (rad), sr⁻¹: the same as [`Self::value`] of `cos ψ`,
    /// but exact at the tiny angles where `1 − cos ψ` rounds away (Fournier–Forand diverges
    /// there, so a quadrature over ψ needs this form).
    #[must_use]
    pub fn value_at_angle(&self, psi: f64) -> f64 {
        match self {
            Self::HenyeyGreenstein { g } => crate::water::henyey_greenstein(*g, psi.cos()),
            Self::FournierForand(ff) => ff.value_half_angle(psi.cos(), (0.5 * psi).sin().powi(2)),
        }
    }

    /// A scattering-angle cosine drawn from the phase function, given a uniform `xi ∈ [0, 1)`.
    #[must_use]
    pub fn sample_cos(&self, xi: f64) -> f64 {
        match self {
            Self::HenyeyGreenstein { g } => sample_hg(*g, xi),
            Self::FournierForand(ff) => ff.sample_cos(xi),
        }
    }
}

/// Inverse CDF of Henyey–Greenstein.
#[must_use]
pub fn sample_hg(g: f64, xi: f64) -> f64 {
    if g.abs() < 1e-6 {
        return 2.0 * xi - 1.0;
    }
    let t = (1.0 - g * g) / (1.0 - g + 2.0 * g * xi);
    ((1.0 + g * g - t * t) / (2.0 * g)).clamp(-1.0, 1.0)
}

/// The Fournier–Forand phase function with a sampling table.
#[derive(Debug, Clone, PartialEq)]
pub struct FournierForand {
    pub index: f64,
    pub backscatter_fraction: f64,
    /// Junge slope `μ` solved from `B` and `n`.
    pub mu: f64,
    nu: f64,
    k: f64,
    delta180: f64,
    /// `(F(ψ_i), ψ_i)` increasing, for inversion.
    table: Vec<(f64, f64)>,
}

impl FournierForand {
    pub fn new(index: f64, backscatter_fraction: f64) -> Result<Self, PhaseError> {
        if !(index.is_finite() && index > 1.01 && index < 1.3) {
            return Err(PhaseError::BadIndex { value: index });
        }
        if !(backscatter_fraction.is_finite()
            && backscatter_fraction > 0.001
            && backscatter_fraction < 0.5)
        {
            return Err(PhaseError::BadBackscatter {
                value: backscatter_fraction,
            });
        }
        let k = 3.0 * (index - 1.0).powi(2);
        // B(μ) is monotone in μ over the Junge slopes of natural waters (3 < μ < 5): bisection.
        let b_of = |mu: f64| {
            let nu = (3.0 - mu) / 2.0;
            let d90 = 4.0 * 0.5 / k;
            1.0 - (1.0 - d90.powf(nu + 1.0) - 0.5 * (1.0 - d90.powf(nu)))
                / ((1.0 - d90) * d90.powf(nu))
        };
        let (mut lo, mut hi) = (3.0001, 4.9999);
        let (b_lo, b_hi) = (b_of(lo), b_of(hi));
        let bracket = (b_lo - backscatter_fraction) * (b_hi - backscatter_fraction);
        if bracket.is_nan() || bracket >= 0.0 {
            return Err(PhaseError::BadBackscatter {
                value: backscatter_fraction,
            });
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if (b_of(mid) - backscatter_fraction) * (b_lo - backscatter_fraction) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let mu = 0.5 * (lo + hi);
        let nu = (3.0 - mu) / 2.0;
        let delta180 = 4.0 / k;
        let mut ff = Self {
            index,
            backscatter_fraction,
            mu,
            nu,
            k,
            delta180,
            table: Vec::new(),
        };
        // ψ from 1e-7 rad to π, log-spaced near zero where the function is steep.
        let n = 4000;
        let (l0, l1) = (1e-7_f64.ln(), PI.ln());
        ff.table.push((0.0, 0.0));
        for i in 0..=n {
            let psi = (l0 + (l1 - l0) * f64::from(i) / f64::from(n)).exp();
            ff.table.push((ff.cdf(psi).clamp(0.0, 1.0), psi));
        }
        Ok(ff)
    }

    fn delta(&self, psi: f64) -> f64 {
        4.0 * (0.5 * psi).sin().powi(2) / self.k
    }

    /// `p(cos ψ)`, sr⁻¹ (Mobley et al. 2002, Eq. 1).
    #[must_use]
    pub fn value(&self, cos_psi: f64) -> f64 {
        let cos_psi = cos_psi.clamp(-1.0, 1.0);
        self.value_half_angle(cos_psi, 0.5 * (1.0 - cos_psi))
    }

    /// `p` from `cos ψ` and `sin²(ψ/2)` (given separately: the latter is exact at tiny angles
    /// when computed from ψ itself).
    fn value_half_angle(&self, cos_psi: f64, sin2_half: f64) -> f64 {
        let s2 = sin2_half.max(1e-30);
        let d = 4.0 * s2 / self.k;
        let nu = self.nu;
        let dn = d.powf(nu);
        let main = (nu * (1.0 - d) - (1.0 - dn) + (d * (1.0 - dn) - nu * (1.0 - d)) / s2)
            / (4.0 * PI * (1.0 - d).powi(2) * dn);
        let d180n = self.delta180.powf(nu);
        let back = (1.0 - d180n) / (16.0 * PI * (self.delta180 - 1.0) * d180n)
            * (3.0 * cos_psi * cos_psi - 1.0);
        main + back
    }

    /// Fraction of scattering into angles `[0, ψ]` (Fournier & Jonasz 1999).
    #[must_use]
    pub fn cdf(&self, psi: f64) -> f64 {
        let d = self.delta(psi);
        let nu = self.nu;
        let dn = d.powf(nu);
        let s2 = (0.5 * psi).sin().powi(2);
        let d180n = self.delta180.powf(nu);
        (1.0 - d.powf(nu + 1.0) - (1.0 - dn) * s2) / ((1.0 - d) * dn)
            + (1.0 - d180n) / (8.0 * (self.delta180 - 1.0) * d180n) * psi.cos() * psi.sin().powi(2)
    }

    /// Inverse CDF through the table (linear between entries).
    #[must_use]
    pub fn sample_cos(&self, xi: f64) -> f64 {
        let i = self.table.partition_point(|&(f, _)| f < xi);
        let psi = if i == 0 {
            0.0
        } else if i >= self.table.len() {
            PI
        } else {
            let (f0, p0) = self.table[i - 1];
            let (f1, p1) = self.table[i];
            if f1 > f0 {
                p0 + (p1 - p0) * (xi - f0) / (f1 - f0)
            } else {
                p1
            }
        };
        psi.cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// ∫ p dΩ over [ψ0, ψ1] by the midpoint rule in log ψ.
    fn integral(p: &PhaseFunction, psi0: f64, psi1: f64) -> f64 {
        let n = 400_000;
        let (l0, l1) = (psi0.ln(), psi1.ln());
        let h = (l1 - l0) / f64::from(n);
        let mut s = 0.0;
        for i in 0..n {
            let psi = (l0 + (f64::from(i) + 0.5) * h).exp();
            s += p.value_at_angle(psi) * 2.0 * PI * psi.sin() * psi * h;
        }
        s
    }

    #[test]
    fn fournier_forand_is_normalised_with_the_stated_backscatter() {
        let p = PhaseFunction::petzold_fournier_forand().unwrap();
        let PhaseFunction::FournierForand(ff) = &p else {
            unreachable!()
        };
        // Mobley et al. (2002): n = 1.10, μ = 3.5835 gives B = 0.0183.
        assert!((ff.mu - 3.5835).abs() < 0.002, "μ = {}", ff.mu);
        // Normalisation and backscatter by quadrature of the phase function itself (the CDF's
        // closed form is not used here).
        let total = integral(&p, 1e-9, PI);
        assert_relative_eq!(total, 1.0, max_relative = 2e-3);
        let back = integral(&p, PI / 2.0, PI);
        assert_relative_eq!(back, PETZOLD_BACKSCATTER_FRACTION, max_relative = 1e-3);
        assert_relative_eq!(ff.cdf(PI / 2.0), 1.0 - back, max_relative = 1e-4);
    }

    #[test]
    fn samples_follow_the_phase_function() {
        // Mean cosine of the samples against quadrature of the function.
        for p in [
            PhaseFunction::henyey_greenstein(0.92).unwrap(),
            PhaseFunction::petzold_fournier_forand().unwrap(),
        ] {
            let n = 200_000;
            let mut m = 0.0;
            for i in 0..n {
                m += p.sample_cos((f64::from(i) + 0.5) / f64::from(n));
            }
            m /= f64::from(n);
            let nq = 200_000;
            let mut q = 0.0;
            let (l0, l1) = (1e-9_f64.ln(), PI.ln());
            let h = (l1 - l0) / f64::from(nq);
            for i in 0..nq {
                let psi = (l0 + (f64::from(i) + 0.5) * h).exp();
                q += p.value_at_angle(psi) * psi.cos() * 2.0 * PI * psi.sin() * psi * h;
            }
            assert!(
                (m - q).abs() < 2e-3,
                "{p:?}: sampled ⟨cos⟩ {m}, quadrature {q}"
            );
        }
        // HG's mean cosine is g.
        let hg = PhaseFunction::henyey_greenstein(0.92).unwrap();
        let n = 100_000;
        let m: f64 = (0..n)
            .map(|i| hg.sample_cos((f64::from(i) + 0.5) / f64::from(n)))
            .sum::<f64>()
            / f64::from(n);
        assert!((m - 0.92).abs() < 1e-3, "{m}");
    }

    #[test]
    fn bad_parameters_are_refused() {
        assert!(PhaseFunction::henyey_greenstein(1.0).is_err());
        assert!(FournierForand::new(1.10, 0.9).is_err());
        assert!(FournierForand::new(2.0, 0.02).is_err());
    }
}
