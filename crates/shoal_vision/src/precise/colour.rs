//! Colour handling of the default mode: the matched channel direction of the target's laser
//! wavelength (the paper's Eq. 4 weights from the sensor response, as a unit vector), a test of
//! whether an image is grey (three equal channels: then colour cannot tell patterns apart), the
//! colour-rejection score that keeps another wavelength's beams out, and the removal of lens
//! distortion by resampling the image onto an ideal pinhole grid (OpenCV `initUndistortRectifyMap`
//! + `remap` with bilinear interpolation, written here in a few lines).

use image::RgbImage;
use shoal_math::Camera;

/// The colour signature of the target's light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Matched {
    /// Unit vector along the sensor's (R, G, B) response to the laser wavelength.
    pub unit: [f32; 3],
    /// Whether colour rejection is active (off for grey images).
    pub use_colour: bool,
    /// Largest tolerated ratio of off-signature to on-signature signal (`tan` of the largest angle
    /// between a pixel's excess colour and the signature).
    pub max_off_ratio: f32,
}

impl Matched {
    /// The signature for a target wavelength under `response`, with colour rejection on or off.
    #[must_use]
    pub fn new(rgb_response: [f64; 3], use_colour: bool, max_off_ratio: f32) -> Self {
        let norm = rgb_response.iter().map(|c| c * c).sum::<f64>().sqrt();
        let unit = if use_colour && norm > 0.0 && norm.is_finite() {
            rgb_response.map(|c| (c / norm) as f32)
        } else {
            // Grey images (or a degenerate response): plain mean of the channels.
            [1.0 / 3f32.sqrt(); 3]
        };
        Self {
            unit,
            use_colour,
            max_off_ratio,
        }
    }

    /// Signal along the signature of an excess colour `c` (pixel minus background).
    #[inline]
    #[must_use]
    pub fn along(&self, c: [f32; 3]) -> f32 {
        self.unit[0] * c[0] + self.unit[1] * c[1] + self.unit[2] * c[2]
    }

    /// The off-signature part of `c` (length of its component orthogonal to the signature).
    #[inline]
    #[must_use]
    pub fn off(&self, c: [f32; 3], along: f32) -> f32 {
        let r = [
            c[0] - along * self.unit[0],
            c[1] - along * self.unit[1],
            c[2] - along * self.unit[2],
        ];
        (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt()
    }

    /// Detection score: the signal along the signature, minus the off-signature part scaled so
    /// that light of another wavelength scores below zero.
    #[inline]
    #[must_use]
    pub fn score(&self, c: [f32; 3]) -> f32 {
        let a = self.along(c);
        if self.use_colour {
            a - self.off(c, a) / self.max_off_ratio
        } else {
            a
        }
    }

    /// Whether a summed excess colour has the target's signature.
    #[must_use]
    pub fn accepts(&self, c: [f32; 3]) -> bool {
        let a = self.along(c);
        a > 0.0 && (!self.use_colour || self.off(c, a) <= self.max_off_ratio * a)
    }
}

/// Whether every pixel has R = G = B (a grey image stored as RGB).
#[must_use]
pub fn is_grey(image: &RgbImage) -> bool {
    image
        .as_raw()
        .chunks_exact(3)
        .all(|p| p[0] == p[1] && p[1] == p[2])
}

/// Resample a distorted image onto the ideal pinhole grid of the same intrinsics: output pixel
/// (x, y) takes the bilinear sample of the input at `camera.normalized_to_pixel(K⁻¹ (x, y, 1))`.
/// Pixels that map outside the input are black.
#[must_use]
pub fn undistort(image: &RgbImage, camera: &Camera) -> RgbImage {
    let (w, h) = image.dimensions();
    let k = camera.intrinsics;
    let mut out = RgbImage::new(w, h);
    let raw = image.as_raw();
    let stride = w as usize * 3;
    for y in 0..h {
        for x in 0..w {
            let n =
                nalgebra::Vector2::new((f64::from(x) - k.cx) / k.fx, (f64::from(y) - k.cy) / k.fy);
            let src = camera.normalized_to_pixel(n);
            if !(src.x >= 0.0
                && src.y >= 0.0
                && src.x <= f64::from(w) - 1.0
                && src.y <= f64::from(h) - 1.0)
            {
                continue;
            }
            let x0 = (src.x.floor() as usize).min(w as usize - 1);
            let y0 = (src.y.floor() as usize).min(h as usize - 1);
            let x1 = (x0 + 1).min(w as usize - 1);
            let y1 = (y0 + 1).min(h as usize - 1);
            let fx = (src.x - x0 as f64) as f32;
            let fy = (src.y - y0 as f64) as f32;
            let mut px = [0u8; 3];
            for (c, slot) in px.iter_mut().enumerate() {
                let at = |xx: usize, yy: usize| f32::from(raw[yy * stride + xx * 3 + c]);
                let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
                let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
                *slot = (top * (1.0 - fy) + bottom * fy).round().clamp(0.0, 255.0) as u8;
            }
            out.put_pixel(x, y, image::Rgb(px));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_math::SpectralResponse;

    #[test]
    fn another_wavelength_scores_below_zero() {
        let s = SpectralResponse::default();
        let m = Matched::new(s.rgb(450.0), true, 1.0);
        let blue = s.rgb(450.0).map(|c| (c * 100.0) as f32);
        let green = s.rgb(520.0).map(|c| (c * 100.0) as f32);
        assert!(m.score(blue) > 90.0);
        assert!(m.score(green) < 0.0);
        assert!(m.accepts(blue));
        assert!(!m.accepts(green));
        // Grey mode accepts anything bright.
        let g = Matched::new(s.rgb(450.0), false, 1.0);
        assert!(g.score(green) > 0.0);
    }

    #[test]
    fn grey_detection() {
        let mut img = RgbImage::from_pixel(4, 3, image::Rgb([7, 7, 7]));
        assert!(is_grey(&img));
        img.put_pixel(2, 1, image::Rgb([7, 8, 7]));
        assert!(!is_grey(&img));
    }
}
