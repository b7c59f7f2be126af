//! Grey from RGB, the paper's Eq. 4: `I_gray = α I_r + β I_g + γ I_b`, with the weights chosen
//! from the laser's wavelength and the camera's spectral response
//! ([`shoal_math::SpectralResponse::grey_weights`]: the channel responses at that wavelength,
//! normalised to sum to 1 — a matched filter, so a blue pattern stays bright and a red distractor
//! fades).

use image::{GrayImage, RgbImage};

use crate::types::Target;

/// The weights `[α, β, γ]` of Eq. 4 for this target (its wavelength and sensor response).
#[must_use]
pub fn grey_weights(target: &Target) -> [f64; 3] {
    target.spectral.grey_weights(target.wavelength_nm)
}

/// Apply Eq. 4 with the given weights, rounding to the nearest 8-bit level and saturating.
#[must_use]
pub fn to_grey(image: &RgbImage, weights: [f64; 3]) -> GrayImage {
    let [a, b, c] = weights;
    let mut out = GrayImage::new(image.width(), image.height());
    let dst: &mut [u8] = &mut out;
    for (o, p) in dst.iter_mut().zip(image.as_raw().chunks_exact(3)) {
        let v = a * f64::from(p[0]) + b * f64::from(p[1]) + c * f64::from(p[2]);
        // Round half up after clamping: `round()` is a libm call on baseline x86-64.
        *o = (v.clamp(0.0, 255.0) + 0.5) as u8;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;
    use shoal_math::pattern::PatternGeometry;
    use shoal_math::{Camera, Intrinsics};

    fn target(nm: f64) -> Target {
        Target::new(
            Camera::pinhole(Intrinsics::centred(4, 1, 100.0)).unwrap(),
            PatternGeometry::paper(0.11, 0.5).unwrap(),
            nm,
        )
    }

    #[test]
    fn weights_follow_the_wavelength() {
        let blue = grey_weights(&target(450.0));
        let red = grey_weights(&target(638.0));
        assert!((blue.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(blue[2] > 0.8 && blue[0] < 0.01, "{blue:?}");
        assert!(red[0] > 0.8 && red[2] < 0.01, "{red:?}");
    }

    #[test]
    fn grey_by_hand_and_distractor_suppressed() {
        let mut img = RgbImage::new(4, 1);
        img.put_pixel(0, 0, Rgb([0, 0, 255]));
        img.put_pixel(1, 0, Rgb([255, 0, 0]));
        img.put_pixel(2, 0, Rgb([255, 255, 255]));
        img.put_pixel(3, 0, Rgb([10, 20, 30]));
        let g = to_grey(&img, [0.25, 0.25, 0.5]);
        assert_eq!(g.as_raw(), &vec![128, 64, 255, 23]); // 127.5→128, 63.75→64, 22.5→23 (half away)
        let w = grey_weights(&target(450.0));
        let g = to_grey(&img, w);
        // The blue pattern stays bright, a red (638 nm) distractor almost vanishes.
        assert!(g.get_pixel(0, 0)[0] > 200);
        assert!(g.get_pixel(1, 0)[0] < 3);
    }
}
