//! Zhang–Suen thinning (Zhang & Suen, CACM 27(3), 1984): peel a binary shape to a one-pixel
//! skeleton by two alternating sub-iterations until nothing changes. Hand-written (imageproc has
//! no thinning). Pixels outside the image count as background.
//!
//! Neighbours of P1 are named clockwise from north: P2 (N), P3 (NE), P4 (E), P5 (SE), P6 (S),
//! P7 (SW), P8 (W), P9 (NW). A foreground P1 is deleted when 2 ≤ B ≤ 6 (B: foreground
//! neighbours), A = 1 (A: 0→1 transitions in the sequence P2…P9, P2), and in the first
//! sub-iteration P2·P4·P6 = 0 and P4·P6·P8 = 0, in the second P2·P4·P8 = 0 and P2·P6·P8 = 0.

use image::GrayImage;

/// Thin a binary image (non-zero = foreground) to a skeleton of value 255 on 0.
#[must_use]
pub fn zhang_suen(binary: &GrayImage) -> GrayImage {
    let (w, h) = (binary.width() as usize, binary.height() as usize);
    // Padded copy: a one-pixel border of background removes all bounds checks.
    let pw = w + 2;
    let mut img = vec![0u8; pw * (h + 2)];
    let mut live: Vec<usize> = Vec::new();
    for (y, row) in binary.as_raw().chunks_exact(w.max(1)).enumerate().take(h) {
        for (x, &v) in row.iter().enumerate() {
            if v != 0 {
                let i = (y + 1) * pw + x + 1;
                img[i] = 1;
                live.push(i);
            }
        }
    }
    let offsets = [
        -(pw as isize),     // P2 N
        -(pw as isize) + 1, // P3 NE
        1,                  // P4 E
        pw as isize + 1,    // P5 SE
        pw as isize,        // P6 S
        pw as isize - 1,    // P7 SW
        -1,                 // P8 W
        -(pw as isize) - 1, // P9 NW
    ];
    let mut remove = Vec::new();
    loop {
        let mut changed = false;
        for step in 0..2 {
            remove.clear();
            for &i in &live {
                let n: [u8; 8] = offsets.map(|o| img[i.wrapping_add_signed(o)]);
                let b: u8 = n.iter().sum();
                if !(2..=6).contains(&b) {
                    continue;
                }
                let a = (0..8).filter(|&k| n[k] == 0 && n[(k + 1) % 8] == 1).count();
                if a != 1 {
                    continue;
                }
                let (p2, p4, p6, p8) = (n[0], n[2], n[4], n[6]);
                let ok = if step == 0 {
                    p2 * p4 * p6 == 0 && p4 * p6 * p8 == 0
                } else {
                    p2 * p4 * p8 == 0 && p2 * p6 * p8 == 0
                };
                if ok {
                    remove.push(i);
                }
            }
            if !remove.is_empty() {
                changed = true;
                for &i in &remove {
                    img[i] = 0;
                }
                live.retain(|&i| img[i] != 0);
            }
        }
        if !changed {
            break;
        }
    }
    let mut out = GrayImage::new(w as u32, h as u32);
    for &i in &live {
        let (y, x) = (i / pw - 1, i % pw - 1);
        out.put_pixel(x as u32, y as u32, image::Luma([255]));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    fn count(img: &GrayImage) -> usize {
        img.pixels().filter(|p| p[0] != 0).count()
    }

    /// A 7-px-wide horizontal band thins to a single row near its centre line, keeping most of
    /// its length; a diagonal band to a one-pixel-wide diagonal.
    #[test]
    fn bands_thin_to_one_pixel_lines() {
        let mut g = GrayImage::new(60, 20);
        for y in 7..14 {
            for x in 5..55 {
                g.put_pixel(x, y, Luma([255]));
            }
        }
        let t = zhang_suen(&g);
        for x in 12..48 {
            let col: Vec<u32> = (0..20).filter(|&y| t.get_pixel(x, y)[0] != 0).collect();
            assert_eq!(col, vec![10], "column {x}");
        }
        assert!(count(&t) >= 40 && count(&t) <= 52);

        let mut d = GrayImage::new(60, 60);
        for y in 0..60i32 {
            for x in 0..60i32 {
                if (x - y).abs() <= 3 && (5..55).contains(&x) {
                    d.put_pixel(x as u32, y as u32, Luma([255]));
                }
            }
        }
        let t = zhang_suen(&d);
        for x in 12..48 {
            let col: Vec<i32> = (0..60)
                .filter(|&y| t.get_pixel(x, y as u32)[0] != 0)
                .collect();
            assert!(!col.is_empty() && col.len() <= 2, "column {x}: {col:?}");
            assert!(col.iter().all(|&y| (y - x as i32).abs() <= 1));
        }
    }

    #[test]
    fn skeleton_is_idempotent_and_empty_stays_empty() {
        let mut g = GrayImage::new(30, 30);
        for i in 3..27 {
            g.put_pixel(i, 15, Luma([255]));
            g.put_pixel(15, i, Luma([255]));
        }
        let t = zhang_suen(&g);
        assert_eq!(zhang_suen(&t), t);
        assert_eq!(count(&zhang_suen(&GrayImage::new(5, 5))), 0);
        assert_eq!(count(&zhang_suen(&GrayImage::new(0, 0))), 0);
    }
}
