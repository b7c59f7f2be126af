//! Spectral response of a typical colour CMOS sensor (Bayer R, G, B), used by the renderer to
//! turn a laser wavelength into channel signals and by the estimator to choose the grey weights
//! of the paper's Eq. 4. Each channel is modelled as a Gaussian in wavelength fitted by eye to
//! published quantum-efficiency curves of Sony IMX-class sensors (peaks near 460, 535 and 610 nm).
//! Users with a calibrated camera replace it with their own [`SpectralResponse`].

use serde::{Deserialize, Serialize};

/// One channel's response: a Gaussian of peak value `peak` at `centre_nm`, std-dev `sigma_nm`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChannelResponse {
    pub centre_nm: f64,
    pub sigma_nm: f64,
    pub peak: f64,
}

impl ChannelResponse {
    #[must_use]
    pub fn at(&self, wavelength_nm: f64) -> f64 {
        let z = (wavelength_nm - self.centre_nm) / self.sigma_nm;
        self.peak * (-0.5 * z * z).exp()
    }
}

/// R, G, B responses of a sensor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpectralResponse {
    pub red: ChannelResponse,
    pub green: ChannelResponse,
    pub blue: ChannelResponse,
}

impl Default for SpectralResponse {
    fn default() -> Self {
        Self {
            red: ChannelResponse {
                centre_nm: 610.0,
                sigma_nm: 40.0,
                peak: 0.9,
            },
            green: ChannelResponse {
                centre_nm: 535.0,
                sigma_nm: 40.0,
                peak: 1.0,
            },
            blue: ChannelResponse {
                centre_nm: 460.0,
                sigma_nm: 30.0,
                peak: 0.95,
            },
        }
    }
}

impl SpectralResponse {
    /// Relative `[R, G, B]` signal of monochromatic light of this wavelength.
    #[must_use]
    pub fn rgb(&self, wavelength_nm: f64) -> [f64; 3] {
        [
            self.red.at(wavelength_nm),
            self.green.at(wavelength_nm),
            self.blue.at(wavelength_nm),
        ]
    }

    /// The grey weights `(α, β, γ)` of the paper's Eq. 4 that best pass this wavelength: the
    /// channel responses themselves, normalised to sum to 1 (a matched filter for a
    /// monochromatic source under channel noise of equal variance).
    #[must_use]
    pub fn grey_weights(&self, wavelength_nm: f64) -> [f64; 3] {
        let rgb = self.rgb(wavelength_nm);
        let sum: f64 = rgb.iter().sum();
        if sum > 0.0 {
            rgb.map(|c| c / sum)
        } else {
            [1.0 / 3.0; 3]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laser_lines_land_in_different_channels() {
        let s = SpectralResponse::default();
        let argmax = |v: [f64; 3]| (0..3).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap_or(0);
        assert_eq!(argmax(s.rgb(450.0)), 2, "450 nm is mostly blue");
        assert_eq!(argmax(s.rgb(520.0)), 1, "520 nm is mostly green");
        assert_eq!(argmax(s.rgb(638.0)), 0, "638 nm is mostly red");
        let w = s.grey_weights(520.0);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // 520 nm still leaks into blue more than into red on this sensor.
        assert!(w[2] > w[0]);
    }
}
