//! The physics of light in water for shoal: water (attenuation, scattering, the Henyey–Greenstein
//! phase function, veiling light), the radiometry of lasers (power, wavelength, divergence), the
//! camera sensor (spectral response, exposure, noise, quantisation, vignetting, defocus), vehicle
//! hulls that occlude, and the CPU renderer of single-scattered beam radiance. Also the paper's own
//! idealised line drawing ([`paper_style`]) used to reproduce its Fig. 3. Pure computation, no I/O.

pub mod hull;
pub mod jerlov;
pub mod laser;
pub mod paper_style;
pub mod phase;
pub mod reference;
pub mod render;
pub mod rows;
pub mod sensor;
pub mod water;

pub use hull::{HullError, HullSilhouette};
pub use laser::{Laser, LaserError, LaserRadiometry, Pattern};
pub use phase::{PhaseError, PhaseFunction};
pub use reference::{ReferenceImage, ReferenceOptions, render_reference};
pub use render::{
    RadianceImage, RenderOptions, Roi, Scene, render, render_radiance, render_radiance_roi,
    render_roi,
};
pub use sensor::{Exposure, SensorError, SensorParams, Vignetting};
pub use water::{Veiling, Water, WaterError};
