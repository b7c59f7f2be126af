//! Water as an optical medium: beam attenuation `c = a + b` and scattering `b` per wavelength, the
//! Henyey–Greenstein phase function, and the veiling light (the ambient path radiance that the
//! camera sees through the water, with an optional vertical gradient).
//!
//! Wavelength dependence (a bio-optical model in the spirit of Mobley's *Light and Water*, 1994):
//! `a(λ) = a_w(λ) + a_p(λ_ref) e^(−S (λ − λ_ref))`, pure-water absorption `a_w` from Pope & Fry
//! (1997) (≈0.01 m⁻¹ at 450 nm, ≈0.04 at 520, ≈0.3 at 638), the rest of the absorption given at
//! the reference wavelength decaying with slope `S` (dissolved and detrital matter), and
//! `b(λ) = b(λ_ref) (λ_ref/λ)^n`. The presets are Petzold's (1972) waters at 514 nm (c 0.151/b 0.037
//! clear ocean, 0.398/0.219 coastal, 2.19/1.82 turbid harbour) and the VIOVG paper's pool
//! (c = 0.15 m⁻¹ measured with an AC-9).
//!
//! The Jerlov presets (`jerlov_I` … `jerlov_9C`) replace that model by the tabulated spectra of
//! [`crate::jerlov`] (Solonenko & Mobley 2015), scaled so that `c` and `b` at `reference_nm`
//! (525 nm) are the struct's. `multiple_scattering` switches the fast renderer's forward-scatter
//! halo ([`crate::render::halo`]) on, or off (single scattering only; the default until the halo
//! has been compared with the Monte Carlo reference tables of `tests/reference.rs`).

use std::f64::consts::PI;

use crate::jerlov::{JerlovType, jerlov_type};

/// Errors in water parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WaterError {
    #[error("{name} = {value} must be finite and ≥ 0")]
    Negative { name: &'static str, value: f64 },
    #[error("scattering b = {b} m⁻¹ exceeds attenuation c = {c} m⁻¹; b ≤ c since c = a + b")]
    ScatteringAboveAttenuation { b: f64, c: f64 },
    #[error("phase_g = {value} must lie strictly between −1 and 1")]
    BadPhaseG { value: f64 },
    #[error("{name} = {value} nm must be finite and within 200–2000 nm")]
    BadWavelength { name: &'static str, value: f64 },
    #[error("{name} = {value} must be finite")]
    NonFinite { name: &'static str, value: f64 },
    #[error(
        "unknown water preset `{name}`; use pool, clear_ocean, coastal, turbid_harbour or a Jerlov type: jerlov_I, jerlov_IA, jerlov_IB, jerlov_II, jerlov_III, jerlov_1C, jerlov_3C, jerlov_5C, jerlov_7C, jerlov_9C"
    )]
    UnknownPreset { name: String },
}

/// Pure-water absorption, m⁻¹, Pope & Fry (1997), every 10 nm from 380 to 720 nm.
const POPE_FRY_NM0: f64 = 380.0;
const POPE_FRY_STEP: f64 = 10.0;
const POPE_FRY: [f64; 35] = [
    0.0114, 0.00638, 0.00663, 0.00473, 0.00454, 0.00495, 0.00635, 0.00922, 0.00981, 0.0106, 0.0127,
    0.0150, 0.0204, 0.0325, 0.0409, 0.0417, 0.0452, 0.0565, 0.0619, 0.0695, 0.0896, 0.1351, 0.2224,
    0.2644, 0.2755, 0.2916, 0.3108, 0.34, 0.41, 0.439, 0.465, 0.516, 0.624, 0.827, 1.231,
];

/// Pure-water absorption at a wavelength, m⁻¹ (linear interpolation, clamped at the table ends).
#[must_use]
pub fn pure_water_absorption(wavelength_nm: f64) -> f64 {
    let x =
        ((wavelength_nm - POPE_FRY_NM0) / POPE_FRY_STEP).clamp(0.0, (POPE_FRY.len() - 1) as f64);
    let i = (x.floor() as usize).min(POPE_FRY.len() - 2);
    let f = x - i as f64;
    POPE_FRY[i] * (1.0 - f) + POPE_FRY[i + 1] * f
}

/// The Henyey–Greenstein phase function (1941), normalised over the sphere, sr⁻¹:
/// `p(ψ) = (1 − g²) / (4π (1 + g² − 2g cos ψ)^(3/2))`, ψ the scattering angle.
#[must_use]
pub fn henyey_greenstein(g: f64, cos_psi: f64) -> f64 {
    let denom = (1.0 + g * g - 2.0 * g * cos_psi).max(1e-12);
    (1.0 - g * g) / (4.0 * PI * denom * denom.sqrt())
}

/// The ambient light seen through the water when no object is in the way (the path radiance to
/// infinity, `L∞`), treated as monochromatic at `wavelength_nm` for the sensor's colour response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Veiling {
    /// `L∞` looking horizontally, W m⁻² sr⁻¹.
    pub radiance_w_m2_sr: f64,
    /// Equivalent wavelength of the ambient light, nm (down-welling light at depth is blue-green).
    pub wavelength_nm: f64,
    /// Relative change of `L∞` per unit of the camera's upward ray component: a ray of unit
    /// direction `d` (camera frame, y down) sees `L∞ · max(0, 1 − gradient · d_y)`; > 0 makes the
    /// top of a level camera's image brighter. Assumes the camera's −y is up.
    pub vertical_gradient: f64,
}

impl Default for Veiling {
    fn default() -> Self {
        Self {
            radiance_w_m2_sr: 2e-5,
            wavelength_nm: 490.0,
            vertical_gradient: 0.0,
        }
    }
}

impl Veiling {
    /// `L∞` along a unit ray direction in the camera frame.
    #[must_use]
    pub fn radiance_along(&self, ray_y: f64) -> f64 {
        self.radiance_w_m2_sr * (1.0 - self.vertical_gradient * ray_y).max(0.0)
    }
}

/// Absorption, scattering and attenuation at one wavelength, m⁻¹.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    pub absorption_per_m: f64,
    pub scattering_per_m: f64,
    pub attenuation_per_m: f64,
}

/// A body of water.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Water {
    /// Beam attenuation `c` at `reference_nm`, m⁻¹.
    pub attenuation_per_m: f64,
    /// Scattering `b` at `reference_nm`, m⁻¹ (`b ≤ c`).
    pub scattering_per_m: f64,
    /// Wavelength at which `c` and `b` are given, nm.
    pub reference_nm: f64,
    /// Henyey–Greenstein asymmetry `g` (≈ 0.92 for natural waters, Petzold-like).
    pub phase_g: f64,
    /// Exponent `n` of `b ∝ λ^(−n)`.
    pub scattering_exponent: f64,
    /// Slope `S` of the non-water absorption, nm⁻¹.
    pub absorption_slope_per_nm: f64,
    pub veiling: Veiling,
    /// Tabulated spectra (a Jerlov type) instead of the bio-optical model.
    pub spectrum: Option<&'static JerlovType>,
    /// Render the multiply scattered halo of the beams; false (the default for now): single
    /// scattering, today's images unchanged.
    pub multiple_scattering: bool,
}

/// Reference wavelength of the Jerlov presets, nm.
pub const JERLOV_REFERENCE_NM: f64 = 525.0;

/// Ratio b/c of Petzold's clear ocean, used when only `c` is given.
pub const DEFAULT_SCATTERING_ALBEDO: f64 = 0.037 / 0.151;
/// Default Henyey–Greenstein asymmetry.
pub const DEFAULT_PHASE_G: f64 = 0.92;

impl Water {
    /// Water with attenuation `c` and scattering `b` at `reference_nm`, other fields default.
    pub fn new(
        attenuation_per_m: f64,
        scattering_per_m: f64,
        reference_nm: f64,
    ) -> Result<Self, WaterError> {
        let w = Self {
            attenuation_per_m,
            scattering_per_m,
            reference_nm,
            phase_g: DEFAULT_PHASE_G,
            scattering_exponent: 1.0,
            absorption_slope_per_nm: 0.014,
            veiling: Veiling::default(),
            spectrum: None,
            multiple_scattering: false,
        };
        w.validate()?;
        Ok(w)
    }

    /// Check every field.
    pub fn validate(&self) -> Result<(), WaterError> {
        for (name, value) in [
            ("attenuation_per_m", self.attenuation_per_m),
            ("scattering_per_m", self.scattering_per_m),
            ("veiling_radiance", self.veiling.radiance_w_m2_sr),
            ("scattering_exponent", self.scattering_exponent),
            ("absorption_slope_per_nm", self.absorption_slope_per_nm),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(WaterError::Negative { name, value });
            }
        }
        if self.scattering_per_m > self.attenuation_per_m {
            return Err(WaterError::ScatteringAboveAttenuation {
                b: self.scattering_per_m,
                c: self.attenuation_per_m,
            });
        }
        if !(self.phase_g.is_finite() && self.phase_g > -1.0 && self.phase_g < 1.0) {
            return Err(WaterError::BadPhaseG {
                value: self.phase_g,
            });
        }
        for (name, value) in [
            ("reference_nm", self.reference_nm),
            ("veiling_wavelength_nm", self.veiling.wavelength_nm),
        ] {
            if !(value.is_finite() && (200.0..=2000.0).contains(&value)) {
                return Err(WaterError::BadWavelength { name, value });
            }
        }
        if !self.veiling.vertical_gradient.is_finite() {
            return Err(WaterError::NonFinite {
                name: "veiling_gradient",
                value: self.veiling.vertical_gradient,
            });
        }
        Ok(())
    }

    /// The paper's pool: c = 0.15 m⁻¹ (at its 450 nm lasers), b = 0.04 m⁻¹.
    #[must_use]
    pub fn pool() -> Self {
        Self::preset_unchecked(0.15, 0.04, 450.0)
    }

    /// Petzold's clear ocean at 514 nm: c = 0.151, b = 0.037 m⁻¹.
    #[must_use]
    pub fn clear_ocean() -> Self {
        Self::preset_unchecked(0.151, 0.037, 514.0)
    }

    /// Petzold's coastal water at 514 nm: c = 0.398, b = 0.219 m⁻¹.
    #[must_use]
    pub fn coastal() -> Self {
        Self::preset_unchecked(0.398, 0.219, 514.0)
    }

    /// Petzold's turbid harbour at 514 nm: c = 2.19, b = 1.82 m⁻¹.
    #[must_use]
    pub fn turbid_harbour() -> Self {
        Self::preset_unchecked(2.19, 1.82, 514.0)
    }

    /// A preset by name: `pool`, `clear_ocean`, `coastal`, `turbid_harbour`, or `jerlov_<type>`
    /// with type I, IA, IB, II, III, 1C, 3C, 5C, 7C or 9C (case-insensitive).
    pub fn preset(name: &str) -> Result<Self, WaterError> {
        match name {
            "pool" => Ok(Self::pool()),
            "clear_ocean" => Ok(Self::clear_ocean()),
            "coastal" => Ok(Self::coastal()),
            "turbid_harbour" | "turbid_harbor" => Ok(Self::turbid_harbour()),
            _ => name
                .strip_prefix("jerlov_")
                .and_then(Self::jerlov)
                .ok_or_else(|| WaterError::UnknownPreset {
                    name: name.to_string(),
                }),
        }
    }

    /// A Jerlov water type by its name (`IB`, `5C`, …), spectra from [`crate::jerlov`].
    #[must_use]
    pub fn jerlov(type_name: &str) -> Option<Self> {
        let t = jerlov_type(type_name)?;
        let (a, b) = t.absorption_scattering(JERLOV_REFERENCE_NM);
        let mut w = Self::preset_unchecked(a + b, b, JERLOV_REFERENCE_NM);
        w.spectrum = Some(t);
        Some(w)
    }

    fn preset_unchecked(c: f64, b: f64, reference_nm: f64) -> Self {
        Self {
            attenuation_per_m: c,
            scattering_per_m: b,
            reference_nm,
            phase_g: DEFAULT_PHASE_G,
            scattering_exponent: 1.0,
            absorption_slope_per_nm: 0.014,
            veiling: Veiling::default(),
            spectrum: None,
            multiple_scattering: false,
        }
    }

    /// `a`, `b` and `c` at a wavelength. At `reference_nm` this returns the given `c` and `b`.
    #[must_use]
    pub fn coefficients(&self, wavelength_nm: f64) -> Coefficients {
        if let Some(t) = self.spectrum {
            // The table's shape, scaled to the struct's a and b at the reference wavelength.
            let (a_t, b_t) = t.absorption_scattering(self.reference_nm);
            let (a, b) = t.absorption_scattering(wavelength_nm);
            let a_ref = (self.attenuation_per_m - self.scattering_per_m).max(0.0);
            let absorption = if a_t > 0.0 { a * a_ref / a_t } else { 0.0 };
            let scattering = if b_t > 0.0 {
                b * self.scattering_per_m / b_t
            } else {
                0.0
            };
            return Coefficients {
                absorption_per_m: absorption,
                scattering_per_m: scattering,
                attenuation_per_m: absorption + scattering,
            };
        }
        let a_ref = (self.attenuation_per_m - self.scattering_per_m).max(0.0);
        let a_w_ref = pure_water_absorption(self.reference_nm);
        // Absorption at the reference not explained by pure water is attributed to dissolved and
        // detrital matter. If the given absorption is below pure water's, pure water's shape is
        // scaled down instead (keeps a(λ_ref) exact).
        let absorption = if a_ref >= a_w_ref {
            pure_water_absorption(wavelength_nm)
                + (a_ref - a_w_ref)
                    * (-self.absorption_slope_per_nm * (wavelength_nm - self.reference_nm)).exp()
        } else if a_w_ref > 0.0 {
            pure_water_absorption(wavelength_nm) * a_ref / a_w_ref
        } else {
            0.0
        };
        let scattering = self.scattering_per_m
            * (self.reference_nm / wavelength_nm).powf(self.scattering_exponent);
        Coefficients {
            absorption_per_m: absorption,
            scattering_per_m: scattering,
            attenuation_per_m: absorption + scattering,
        }
    }

    /// The phase function at a scattering angle, sr⁻¹.
    #[must_use]
    pub fn phase(&self, cos_psi: f64) -> f64 {
        henyey_greenstein(self.phase_g, cos_psi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn pure_water_matches_design_values() {
        assert_relative_eq!(pure_water_absorption(450.0), 0.00922);
        assert!((pure_water_absorption(520.0) - 0.04).abs() < 0.005);
        assert!((pure_water_absorption(638.0) - 0.3).abs() < 0.02);
    }

    #[test]
    fn presets_reproduce_petzold_at_514() {
        for (w, c, b) in [
            (Water::clear_ocean(), 0.151, 0.037),
            (Water::coastal(), 0.398, 0.219),
            (Water::turbid_harbour(), 2.19, 1.82),
        ] {
            let k = w.coefficients(514.0);
            assert_relative_eq!(k.attenuation_per_m, c, epsilon = 1e-12);
            assert_relative_eq!(k.scattering_per_m, b, epsilon = 1e-12);
            w.validate().unwrap();
        }
        assert_relative_eq!(Water::pool().coefficients(450.0).attenuation_per_m, 0.15);
    }

    #[test]
    fn red_is_absorbed_more_blue_scattered_more() {
        let w = Water::clear_ocean();
        let (blue, red) = (w.coefficients(450.0), w.coefficients(638.0));
        assert!(red.absorption_per_m > blue.absorption_per_m);
        assert!(red.attenuation_per_m > blue.attenuation_per_m);
        assert!(blue.scattering_per_m > red.scattering_per_m);
        // In turbid water red keeps more of its power over a short path relative to its
        // scattering (the paper's advice): lower b at 638 nm.
        let t = Water::turbid_harbour();
        assert!(t.coefficients(638.0).scattering_per_m < t.coefficients(450.0).scattering_per_m);
    }

    #[test]
    fn henyey_greenstein_is_normalised_and_forward() {
        // ∫ p dΩ = 2π ∫ p(μ) dμ over μ ∈ [−1, 1] = 1 (midpoint rule, fine grid).
        let n = 200_000;
        let mut sum = 0.0;
        for i in 0..n {
            let mu = -1.0 + (i as f64 + 0.5) * 2.0 / n as f64;
            sum += henyey_greenstein(0.92, mu) * 2.0 / n as f64;
        }
        assert_relative_eq!(2.0 * PI * sum, 1.0, epsilon = 1e-3);
        assert!(henyey_greenstein(0.92, 0.9) > 10.0 * henyey_greenstein(0.92, 0.0));
        assert_relative_eq!(henyey_greenstein(0.0, 0.3), 1.0 / (4.0 * PI));
    }

    #[test]
    fn bad_water_is_refused() {
        assert!(matches!(
            Water::new(-0.1, 0.0, 450.0),
            Err(WaterError::Negative { .. })
        ));
        assert!(matches!(
            Water::new(0.1, 0.2, 450.0),
            Err(WaterError::ScatteringAboveAttenuation { .. })
        ));
        assert!(Water::preset("bathtub").is_err());
    }
}
