//! The camera sensor: spectral response of the R, G, B channels to a laser line (via
//! [`SpectralResponse`]), exposure (automatic: the brightest pixel near 80 % of full scale, or a
//! fixed full-scale radiance), vignetting (cos⁴ law or a radial polynomial), defocus blur (a
//! Gaussian PSF), photon shot noise (Poisson, in its Gaussian approximation `σ² = N_e`), read
//! noise, and 8-bit quantisation (EMVA 1288's linear camera model).
//!
//! Noise is seeded per (seed, row) with `Xoshiro256PlusPlus`, so the image depends on the seed
//! only, never on the thread count. Standard normal deviates come from a 4096-entry table of the
//! normal quantile function interpolated linearly with 20 further random bits (exact in
//! distribution to ~1e-4 σ, tails to 4.5 σ); 8-bit quantisation makes that difference invisible.

use shoal_math::SpectralResponse;

/// Errors in sensor parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorError {
    #[error("{name} = {value} must be finite and > 0")]
    NotPositive { name: &'static str, value: f64 },
    #[error("{name} = {value} must be finite and ≥ 0")]
    Negative { name: &'static str, value: f64 },
    #[error("auto exposure target {value} must lie in (0, 1]")]
    BadTarget { value: f64 },
    #[error("vignetting coefficient {value} must be finite")]
    BadVignetting { value: f64 },
}

/// How the exposure is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exposure {
    /// Scale so that the brightest expected pixel lands at `target` of full scale (0.8 default).
    Auto { target: f64 },
    /// The channel-weighted radiance (W m⁻² sr⁻¹) that reaches full scale (255).
    FullScaleRadiance(f64),
}

impl Default for Exposure {
    fn default() -> Self {
        Self::Auto { target: 0.8 }
    }
}

/// Darkening towards the image corners.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Vignetting {
    /// No fall-off.
    None,
    /// Natural vignetting, `cos⁴` of the field angle.
    #[default]
    Cos4,
    /// `1 + k1 r² + k2 r⁴ + k3 r⁶`, `r` the normalised radius (`tan` of the field angle).
    Polynomial([f64; 3]),
}

impl Vignetting {
    /// Relative transmission for a ray through normalised image coordinates with `r² = x² + y²`.
    #[must_use]
    pub fn factor(&self, r2: f64) -> f64 {
        match *self {
            Self::None => 1.0,
            Self::Cos4 => {
                let c2 = 1.0 / (1.0 + r2);
                c2 * c2
            }
            Self::Polynomial([k1, k2, k3]) => (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))).max(0.0),
        }
    }
}

/// Everything about the sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorParams {
    pub response: SpectralResponse,
    pub exposure: Exposure,
    /// Electrons at full scale (255 DN).
    pub full_well_electrons: f64,
    /// Read noise, electrons rms.
    pub read_noise_electrons: f64,
    /// Whether to add shot and read noise at all (noiseless images are quantised only).
    pub noise: bool,
    pub vignetting: Vignetting,
    /// Standard deviation of the Gaussian defocus PSF, pixels (0: sharp).
    pub defocus_sigma_px: f64,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            response: SpectralResponse::default(),
            exposure: Exposure::default(),
            full_well_electrons: 6000.0,
            read_noise_electrons: 4.0,
            noise: true,
            vignetting: Vignetting::default(),
            defocus_sigma_px: 0.6,
        }
    }
}

impl SensorParams {
    pub fn validate(&self) -> Result<(), SensorError> {
        if !(self.full_well_electrons.is_finite() && self.full_well_electrons > 0.0) {
            return Err(SensorError::NotPositive {
                name: "full_well_electrons",
                value: self.full_well_electrons,
            });
        }
        for (name, value) in [
            ("read_noise_electrons", self.read_noise_electrons),
            ("defocus_sigma_px", self.defocus_sigma_px),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SensorError::Negative { name, value });
            }
        }
        match self.exposure {
            Exposure::Auto { target } => {
                if !(target.is_finite() && target > 0.0 && target <= 1.0) {
                    return Err(SensorError::BadTarget { value: target });
                }
            }
            Exposure::FullScaleRadiance(value) => {
                if !(value.is_finite() && value > 0.0) {
                    return Err(SensorError::NotPositive {
                        name: "exposure",
                        value,
                    });
                }
            }
        }
        if let Vignetting::Polynomial(k) = self.vignetting
            && let Some(&value) = k.iter().find(|v| !v.is_finite())
        {
            return Err(SensorError::BadVignetting { value });
        }
        Ok(())
    }
}
