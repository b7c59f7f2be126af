//! Edge extraction (VIOVG, Fig. 2): the Sobel gradient magnitude of the grey image (Eq. 5),
//! binarised by Otsu's threshold, then a morphological close that fills the one- or two-pixel
//! valley between the two edges of each slim beam so that thinning leaves one centre line.
//!
//! Eq. 5 is printed as `|S_x * I + S_y * I|`; we use the gradient magnitude
//! `sqrt((S_x * I)² + (S_y * I)²)` (imageproc's `sobel_gradients`), saturated to 8 bits as OpenCV's
//! `convertScaleAbs` would, which is what "|∇I|" means and does not depend on the beam's direction.

use image::GrayImage;
use imageproc::contrast::{ThresholdType, otsu_level, threshold};
use imageproc::distance_transform::Norm;

/// Sobel gradient magnitude (Eq. 5), saturated to 0..255.
#[must_use]
pub fn sobel_magnitude(grey: &GrayImage) -> GrayImage {
    let g = imageproc::gradients::sobel_gradients(grey);
    let mut out = GrayImage::new(grey.width(), grey.height());
    for (o, p) in out.pixels_mut().zip(g.pixels()) {
        o[0] = p[0].min(255) as u8;
    }
    out
}

/// Otsu's binarisation: 255 where the value is above Otsu's level, else 0. Also returns the level.
#[must_use]
pub fn otsu_binarise(image: &GrayImage) -> (GrayImage, u8) {
    let level = otsu_level(image);
    (threshold(image, level, ThresholdType::Binary), level)
}

/// Morphological close (dilate then erode) with a square of half-width `radius` px.
#[must_use]
pub fn close(binary: &GrayImage, radius: u8) -> GrayImage {
    imageproc::morphology::close(binary, Norm::LInf, radius)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    /// A vertical 3-px bright bar on black: the gradient peaks on both flanks and vanishes in
    /// the bar's centre and far away; Otsu separates the flanks; closing fills the centre.
    #[test]
    fn bar_edges_binarise_and_close() {
        let mut g = GrayImage::new(21, 9);
        for y in 0..9 {
            for x in 9..12 {
                g.put_pixel(x, y, Luma([200]));
            }
        }
        let s = sobel_magnitude(&g);
        assert_eq!(s.get_pixel(10, 4)[0], 0, "centre of a symmetric bar");
        assert_eq!(s.get_pixel(2, 4)[0], 0, "flat background");
        assert_eq!(s.get_pixel(8, 4)[0], 255, "flank saturates (4·200)");
        let (b, level) = otsu_binarise(&s);
        assert!(level < 255);
        assert_eq!(b.get_pixel(8, 4)[0], 255);
        assert_eq!(b.get_pixel(10, 4)[0], 0);
        assert_eq!(b.get_pixel(2, 4)[0], 0);
        let c = close(&b, 1);
        assert_eq!(c.get_pixel(10, 4)[0], 255, "valley filled");
        assert_eq!(c.get_pixel(2, 4)[0], 0);
    }
}
