//! Edge extraction (VIOVG, Fig. 2): the Sobel gradient magnitude of the grey image (Eq. 5),
//! binarised by Otsu's threshold, then a morphological close that fills the one- or two-pixel
//! valley between the two edges of each slim beam so that thinning leaves one centre line.
//!
//! Eq. 5 is printed as `|S_x * I + S_y * I|`; we use the gradient magnitude
//! `sqrt((S_x * I)² + (S_y * I)²)`, saturated to 8 bits as OpenCV's `convertScaleAbs` would, which
//! is what "|∇I|" means and does not depend on the beam's direction. The values are those of
//! imageproc's `sobel_gradients` (replicated border, magnitude in f32 truncated), computed by a
//! direct loop that skips all-black bands of rows (5–10× faster on beam images; tested equal).

use image::GrayImage;
use imageproc::contrast::otsu_level;
use imageproc::distance_transform::Norm;

/// Sobel gradient magnitude (Eq. 5), saturated to 0..255.
#[must_use]
pub fn sobel_magnitude(grey: &GrayImage) -> GrayImage {
    let (w, h) = (grey.width() as usize, grey.height() as usize);
    let mut out = GrayImage::new(grey.width(), grey.height());
    if w == 0 || h == 0 {
        return out;
    }
    let src = grey.as_raw();
    let row_has = |y: usize| src[y * w..(y + 1) * w].iter().any(|&v| v != 0);
    let nonzero: Vec<bool> = (0..h).map(row_has).collect();
    let dst: &mut [u8] = &mut out;
    for y in 0..h {
        let (ya, yb) = (y.saturating_sub(1), (y + 1).min(h - 1));
        if !(nonzero[ya] || nonzero[y] || nonzero[yb]) {
            continue;
        }
        let (r0, r1, r2) = (&src[ya * w..][..w], &src[y * w..][..w], &src[yb * w..][..w]);
        for x in 0..w {
            let (xa, xb) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let p = |r: &[u8], i: usize| i32::from(r[i]);
            let gx =
                (p(r0, xb) - p(r0, xa)) + 2 * (p(r1, xb) - p(r1, xa)) + (p(r2, xb) - p(r2, xa));
            let gy = (p(r2, xa) - p(r0, xa)) + 2 * (p(r2, x) - p(r0, x)) + (p(r2, xb) - p(r0, xb));
            let (fx, fy) = (gx as f32, gy as f32);
            let mag = (fx * fx + fy * fy).sqrt() as u16;
            dst[y * w + x] = mag.min(255) as u8;
        }
    }
    out
}

/// Otsu's binarisation: 255 where the value is above Otsu's level, else 0. Also returns the level.
#[must_use]
pub fn otsu_binarise(image: &GrayImage) -> (GrayImage, u8) {
    let level = otsu_level(image);
    let mut out = image.clone();
    for v in out.iter_mut() {
        *v = if *v > level { 255 } else { 0 };
    }
    (out, level)
}

/// Morphological close (dilate then erode) with a square of half-width `radius` px; pixels
/// outside the image are ignored. Radius 1 (the paper pipeline's 3×3) runs as separable 3-tap
/// max/min filters; other radii use imageproc's `close` (`Norm::LInf`). Both give the same result
/// (tested).
#[must_use]
pub fn close(binary: &GrayImage, radius: u8) -> GrayImage {
    if radius != 1 {
        return imageproc::morphology::close(binary, Norm::LInf, radius);
    }
    let (w, h) = (binary.width() as usize, binary.height() as usize);
    let dilated = filter3(binary.as_raw(), w, h, u8::max);
    let closed = filter3(&dilated, w, h, u8::min);
    GrayImage::from_raw(binary.width(), binary.height(), closed)
        .unwrap_or_else(|| GrayImage::new(binary.width(), binary.height()))
}

/// 3×3 separable max or min filter over the in-image neighbours.
fn filter3(src: &[u8], w: usize, h: usize, op: fn(u8, u8) -> u8) -> Vec<u8> {
    let mut tmp = vec![0u8; w * h];
    for (srow, trow) in src
        .chunks_exact(w.max(1))
        .zip(tmp.chunks_exact_mut(w.max(1)))
        .take(h)
    {
        for x in 0..w {
            let mut v = srow[x];
            if x > 0 {
                v = op(v, srow[x - 1]);
            }
            if x + 1 < w {
                v = op(v, srow[x + 1]);
            }
            trow[x] = v;
        }
    }
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        let row = &mut out[y * w..(y + 1) * w];
        row.copy_from_slice(&tmp[y * w..(y + 1) * w]);
        if y > 0 {
            for (o, &a) in row.iter_mut().zip(&tmp[(y - 1) * w..y * w]) {
                *o = op(*o, a);
            }
        }
        if y + 1 < h {
            for (o, &a) in row.iter_mut().zip(&tmp[(y + 1) * w..(y + 2) * w]) {
                *o = op(*o, a);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    /// A vertical 3-px bright bar on black: the gradient peaks on both flanks and vanishes in
    /// the bar's centre and far away; Otsu separates the flanks; closing fills the centre.
    /// The direct loop gives exactly imageproc's Sobel magnitudes (saturated), border included.
    #[test]
    fn sobel_matches_imageproc() {
        let mut g = GrayImage::new(37, 23);
        let mut s: u32 = 12345;
        for p in g.pixels_mut() {
            s = s.wrapping_mul(1_103_515_245).wrapping_add(12345);
            p[0] = if (s >> 16).is_multiple_of(3) {
                0
            } else {
                (s >> 20) as u8
            };
        }
        // A black band of rows exercises the skip.
        for y in 10..16 {
            for x in 0..37 {
                g.put_pixel(x, y, Luma([0]));
            }
        }
        let ours = sobel_magnitude(&g);
        let theirs = imageproc::gradients::sobel_gradients(&g);
        for (a, b) in ours.pixels().zip(theirs.pixels()) {
            assert_eq!(a[0], b[0].min(255) as u8);
        }
    }

    /// The separable 3×3 close equals imageproc's, borders included.
    #[test]
    fn close_matches_imageproc() {
        let mut g = GrayImage::new(41, 29);
        let mut s: u32 = 99;
        for p in g.pixels_mut() {
            s = s.wrapping_mul(1_103_515_245).wrapping_add(12345);
            p[0] = if (s >> 16) % 7 < 3 { 255 } else { 0 };
        }
        for x in 0..41 {
            g.put_pixel(x, 0, Luma([255]));
        }
        let ours = close(&g, 1);
        let theirs = imageproc::morphology::close(&g, Norm::LInf, 1);
        assert_eq!(ours, theirs);
        assert_eq!(close(&GrayImage::new(0, 0), 1).width(), 0);
    }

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
