//! Display colour of a laser wavelength (visible spectrum approximated piecewise linearly, after
//! Dan Bruton's widely used "wavelength to RGB" approximation). For drawing only, not radiometry.

/// sRGB colour of monochromatic light, 380–780 nm (black outside).
#[must_use]
pub fn wavelength_to_srgb(wavelength_nm: f64) -> [u8; 3] {
    let w = wavelength_nm;
    let (r, g, b) = if (380.0..440.0).contains(&w) {
        (-(w - 440.0) / 60.0, 0.0, 1.0)
    } else if (440.0..490.0).contains(&w) {
        (0.0, (w - 440.0) / 50.0, 1.0)
    } else if (490.0..510.0).contains(&w) {
        (0.0, 1.0, -(w - 510.0) / 20.0)
    } else if (510.0..580.0).contains(&w) {
        ((w - 510.0) / 70.0, 1.0, 0.0)
    } else if (580.0..645.0).contains(&w) {
        (1.0, -(w - 645.0) / 65.0, 0.0)
    } else if (645.0..=780.0).contains(&w) {
        (1.0, 0.0, 0.0)
    } else {
        (0.0, 0.0, 0.0)
    };
    let to_u8 = |c: f64| (c.clamp(0.0, 1.0).powf(0.8) * 255.0).round() as u8;
    [to_u8(r), to_u8(g), to_u8(b)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laser_colours() {
        let blue = wavelength_to_srgb(450.0);
        assert!(blue[2] == 255 && blue[0] == 0);
        let green = wavelength_to_srgb(520.0);
        assert!(green[1] == 255 && green[2] == 0);
        let red = wavelength_to_srgb(638.0);
        assert!(red[0] == 255 && red[2] == 0 && red[1] < 60);
        assert_eq!(wavelength_to_srgb(900.0), [0, 0, 0]);
    }
}
