//! Shared set-up of the multiple-scattering tests (`reference.rs`, `halo_table.rs`): the water of
//! the comparison (Henyey–Greenstein g = 0.92, b/c = 0.8, 450 nm, no veiling light) and a sensor
//! without noise.
#![allow(clippy::unwrap_used)]

use shoal_optics::SensorParams;
use shoal_optics::water::{Veiling, Water};

pub const WAVELENGTH_NM: f64 = 450.0;
pub const G: f64 = 0.92;
pub const ALBEDO: f64 = 0.8;

/// Water of attenuation `c` with the comparison's albedo, phase function and wavelength.
pub fn water(c: f64, multiple_scattering: bool) -> Water {
    let mut w = Water::new(c, ALBEDO * c, WAVELENGTH_NM).unwrap();
    w.phase_g = G;
    w.veiling = Veiling {
        radiance_w_m2_sr: 0.0,
        ..Veiling::default()
    };
    w.multiple_scattering = multiple_scattering;
    w
}

/// The default sensor without noise.
pub fn sensor() -> SensorParams {
    SensorParams {
        noise: false,
        ..SensorParams::default()
    }
}
