//! The physics of light in water for shoal: water (attenuation, scattering, the Henyey–Greenstein
//! phase function, veiling light), the radiometry of lasers (power, wavelength, divergence), the
//! camera sensor (spectral response, exposure, noise, quantisation, vignetting, defocus), and the
//! CPU renderer of single-scattered beam radiance. Also the paper's own idealised line drawing
//! ([`paper_style`]) used to reproduce its Fig. 3.

pub mod paper_style;
