//! The progressive probabilistic Hough transform (Matas, Galambos & Kittler, CVIU 78, 2000),
//! hand-written to behave as OpenCV's `HoughLinesP` (imgproc/src/hough.cpp,
//! `HoughLinesProbabilistic`), so that results are reproducible and comparable:
//!
//! - accumulator of `numangle × numrho` 32-bit counts, `numangle` = ⌊π/θ⌋ + 1 less one if the
//!   last angle would repeat the first (360 for θ = 0.5°), `numrho` = round((2(w + h) + 1)/ρ);
//!   the trigonometric table holds `cos(nθ)/ρ`, `sin(nθ)/ρ` in single precision (θ itself in single
//!   precision, as OpenCV passes it) and votes round half to even, as `cvRound`;
//! - the foreground pixels are visited in a random order drawn from OpenCV's `cv::RNG`
//!   ([`CvRng`]: multiply-with-carry, `state = (u32)state · 4164903690 + (state >> 32)`, seeded with
//!   `(uint64)-1`); `uniform(0, n)` is `next() % n`; a visited pixel is swapped with the last one;
//! - each pixel still in the mask votes; if its best bin reaches the threshold, the line through
//!   the pixel at that bin's angle is walked both ways in 16.16 fixed point along its major axis,
//!   tolerating up to `max_line_gap` empty steps; the segment is kept when either of its axis
//!   extents reaches `min_line_length`; its pixels leave the mask and, for a kept segment, their
//!   votes leave the accumulator.

/// OpenCV's `cv::RNG` (multiply-with-carry), enough of it for `HoughLinesP`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CvRng {
    pub state: u64,
}

impl CvRng {
    /// `cv::RNG(seed)`: a zero seed becomes `0xffffffff`.
    #[must_use]
    pub fn new(seed: u64) -> Self {
        Self {
            state: if seed == 0 { 0xffff_ffff } else { seed },
        }
    }

    /// `RNG::next()`.
    pub fn next_u32(&mut self) -> u32 {
        self.state = u64::from(self.state as u32) * 4_164_903_690 + (self.state >> 32);
        self.state as u32
    }

    /// `RNG::uniform(a, b)` for integers: `a` when `a == b`, else `next() % (b − a) + a`.
    pub fn uniform(&mut self, a: i32, b: i32) -> i32 {
        if a == b {
            a
        } else {
            (self.next_u32() % (b.wrapping_sub(a) as u32)) as i32 + a
        }
    }
}

/// Parameters of one PPHT run (OpenCV's `rho, theta, threshold, minLineLength, maxLineGap`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoughParams {
    /// Distance resolution, px.
    pub rho: f64,
    /// Angle resolution, rad.
    pub theta: f64,
    /// Votes needed.
    pub threshold: i32,
    /// Shortest segment kept (either axis extent), px.
    pub min_line_length: i32,
    /// Largest gap bridged while walking, px (steps).
    pub max_line_gap: i32,
}

impl HoughParams {
    /// The paper's resolutions (ρ 1 px, θ 0.5°) with the given threshold, length and gap.
    #[must_use]
    pub fn paper(threshold: i32, min_line_length: i32, max_line_gap: i32) -> Self {
        Self {
            rho: 1.0,
            theta: 0.5_f64.to_radians(),
            threshold,
            min_line_length,
            max_line_gap,
        }
    }
}

/// A detected segment `[x0, y0, x1, y1]` in integer pixels, as OpenCV's `Vec4i`.
pub type Segment = [i32; 4];

/// Reusable state of the transform (the accumulator is large: reuse it across runs).
#[derive(Debug, Default)]
pub struct Hough {
    accum: Vec<i32>,
    /// Per angle, the range of ρ bins the last run could have touched (zeroed before the next).
    dirty: Vec<(usize, usize)>,
    dims: (usize, usize),
    /// 1 + index into `base` where the pixel is still foreground, 0 elsewhere.
    mask: Vec<u32>,
    /// Foreground pixels of the prepared image, in raster order.
    base: Vec<(i32, i32)>,
    /// Indices into `base` not yet visited.
    points: Vec<u32>,
    trig: Vec<f32>,
    /// ρ bin of every base point at every angle (`index · numangle + n`), computed once per image
    /// and resolution: the 64 runs of the paper share them. 2 bytes per point and angle.
    rtab: Vec<u16>,
    rtab_key: Option<(usize, usize, u32, u32)>,
}

/// Fixed-point shift of the line walk (16.16).
const SHIFT: i32 = 16;

/// `cvRound` for the values met here (|x| < 2²²): round half to even in single precision.
/// Adding and removing 1.5·2²³ rounds in the FPU's default mode (to nearest, ties to even) without
/// a libm call; equal to `round_ties_even` in that range (tested).
fn cv_round(x: f32) -> i32 {
    const MAGIC: f32 = 12_582_912.0; // 1.5 · 2^23
    ((x + MAGIC) - MAGIC) as i32
}

impl Hough {
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Run PPHT on a binary image given as row-major bytes (non-zero = foreground).
    /// Invalid parameters (non-positive resolutions) give no segments.
    pub fn run(
        &mut self,
        pixels: &[u8],
        width: usize,
        height: usize,
        p: &HoughParams,
    ) -> Vec<Segment> {
        self.run_many(pixels, width, height, std::slice::from_ref(p))
            .pop()
            .unwrap_or_default()
    }

    /// Run PPHT once per parameter set on the same image (each run starts afresh, exactly as
    /// separate `HoughLinesP` calls would); the image is scanned once. One list per set.
    pub fn run_many(
        &mut self,
        pixels: &[u8],
        width: usize,
        height: usize,
        sets: &[HoughParams],
    ) -> Vec<Vec<Segment>> {
        if width == 0 || height == 0 || pixels.len() < width * height {
            return vec![Vec::new(); sets.len()];
        }
        self.base.clear();
        for (y, row) in pixels[..width * height].chunks_exact(width).enumerate() {
            for (x, &v) in row.iter().enumerate() {
                if v != 0 {
                    self.base.push((x as i32, y as i32));
                }
            }
        }
        self.mask.clear();
        self.mask.resize(width * height, 0);
        self.rtab_key = None;
        sets.iter()
            .map(|p| self.run_prepared(width, height, p))
            .collect()
    }

    /// One run on the prepared point list. Invariant: outside the points `mask` is 0.
    fn run_prepared(&mut self, width: usize, height: usize, p: &HoughParams) -> Vec<Segment> {
        let mut lines = Vec::new();
        let (rho, theta) = (p.rho as f32, p.theta as f32);
        if !(rho > 0.0 && theta > 0.0 && rho.is_finite() && theta.is_finite()) {
            return lines;
        }
        let irho = 1.0 / rho;
        let numangle = compute_numangle(f64::from(theta));
        let numrho = cv_round(((width + height) as f32 * 2.0 + 1.0) / rho).max(1) as usize;
        let (w, h) = (width as i32, height as i32);

        if self.dims == (numangle, numrho) {
            for (n, &(lo, hi)) in self.dirty.iter().enumerate() {
                self.accum[n * numrho + lo..=n * numrho + hi].fill(0);
            }
        } else {
            self.accum.clear();
            self.accum.resize(numangle * numrho, 0);
            self.dims = (numangle, numrho);
        }
        self.dirty.clear();
        self.trig.clear();
        for n in 0..numangle {
            let a = n as f64 * f64::from(theta);
            self.trig.push((a.cos() * f64::from(irho)) as f32);
            self.trig.push((a.sin() * f64::from(irho)) as f32);
        }
        self.points.clear();
        self.points.extend(0..self.base.len() as u32);
        for (k, &(x, y)) in self.base.iter().enumerate() {
            self.mask[y as usize * width + x as usize] = k as u32 + 1;
        }
        let half = ((numrho - 1) / 2) as i32;
        let key = (numangle, numrho, rho.to_bits(), theta.to_bits());
        if self.rtab_key != Some(key) {
            self.rtab.clear();
            self.rtab.reserve(self.base.len() * numangle);
            for &(x, y) in &self.base {
                let (xf, yf) = (x as f32, y as f32);
                for cs in self.trig.chunks_exact(2) {
                    let r = cv_round(xf * cs[0] + yf * cs[1]) + half;
                    self.rtab.push(r.clamp(0, numrho as i32 - 1) as u16);
                }
            }
            self.rtab_key = Some(key);
        }
        // Every vote and unvote is at a foreground pixel, so within the bounding box of the
        // points; ρ is linear in (x, y), so its extremes per angle are at the box corners.
        let (mut bx0, mut by0, mut bx1, mut by1) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
        for &(x, y) in &self.base {
            bx0 = bx0.min(x);
            by0 = by0.min(y);
            bx1 = bx1.max(x);
            by1 = by1.max(y);
        }
        if !self.base.is_empty() {
            for n in 0..numangle {
                let (c, s) = (self.trig[2 * n], self.trig[2 * n + 1]);
                let rs = [(bx0, by0), (bx0, by1), (bx1, by0), (bx1, by1)]
                    .map(|(x, y)| cv_round(x as f32 * c + y as f32 * s) + half);
                let lo = (rs.iter().min().copied().unwrap_or(0) - 1).max(0) as usize;
                let hi = ((rs.iter().max().copied().unwrap_or(0) + 1) as usize).min(numrho - 1);
                self.dirty.push((lo, hi));
            }
        }
        let mut rng = CvRng::new(u64::MAX);
        let mut count = self.points.len();
        while count > 0 {
            let idx = rng.uniform(0, count as i32) as usize;
            let pk = self.points[idx] as usize;
            let (j, i) = self.base[pk];
            self.points[idx] = self.points[count - 1];
            count -= 1;
            if self.mask[(i * w + j) as usize] == 0 {
                continue;
            }
            // Vote, tracking the best bin.
            let mut max_val = p.threshold - 1;
            let mut max_n = 0usize;
            let rbins = &self.rtab[pk * numangle..(pk + 1) * numangle];
            for (n, (&r, row)) in rbins
                .iter()
                .zip(self.accum.chunks_exact_mut(numrho))
                .enumerate()
            {
                let cell = &mut row[usize::from(r)];
                *cell += 1;
                if max_val < *cell {
                    max_val = *cell;
                    max_n = n;
                }
            }
            if max_val < p.threshold {
                continue;
            }
            // Walk along the line of the best angle.
            let a = -self.trig[2 * max_n + 1];
            let b = self.trig[2 * max_n];
            let (mut x0, mut y0) = (j, i);
            let (dx0, dy0, xflag);
            if a.abs() > b.abs() {
                xflag = true;
                dx0 = if a > 0.0 { 1 } else { -1 };
                dy0 = cv_round(b * (1 << SHIFT) as f32 / a.abs());
                y0 = (y0 << SHIFT) + (1 << (SHIFT - 1));
            } else {
                xflag = false;
                dy0 = if b > 0.0 { 1 } else { -1 };
                dx0 = cv_round(a * (1 << SHIFT) as f32 / b.abs());
                x0 = (x0 << SHIFT) + (1 << (SHIFT - 1));
            }
            let to_pixel = |x: i32, y: i32| {
                if xflag {
                    (x, y >> SHIFT)
                } else {
                    (x >> SHIFT, y)
                }
            };
            let mut line_end = [(0i32, 0i32); 2];
            for (k, end) in line_end.iter_mut().enumerate() {
                let (mut x, mut y) = (x0, y0);
                let (dx, dy) = if k == 0 { (dx0, dy0) } else { (-dx0, -dy0) };
                let mut gap = 0;
                loop {
                    let (j1, i1) = to_pixel(x, y);
                    if j1 < 0 || j1 >= w || i1 < 0 || i1 >= h {
                        break;
                    }
                    if self.mask[(i1 * w + j1) as usize] != 0 {
                        gap = 0;
                        *end = (j1, i1);
                    } else {
                        gap += 1;
                        if gap > p.max_line_gap {
                            break;
                        }
                    }
                    x += dx;
                    y += dy;
                }
            }
            let good = (line_end[1].0 - line_end[0].0).abs() >= p.min_line_length
                || (line_end[1].1 - line_end[0].1).abs() >= p.min_line_length;
            for (k, end) in line_end.iter().enumerate() {
                let (mut x, mut y) = (x0, y0);
                let (dx, dy) = if k == 0 { (dx0, dy0) } else { (-dx0, -dy0) };
                loop {
                    let (j1, i1) = to_pixel(x, y);
                    // OpenCV does not bounds-check here (the walk ends at the recorded end,
                    // which lies inside); guard anyway so odd input can never index out.
                    if j1 < 0 || j1 >= w || i1 < 0 || i1 >= h {
                        break;
                    }
                    let m = (i1 * w + j1) as usize;
                    if self.mask[m] != 0 {
                        if good {
                            let q = self.mask[m] as usize - 1;
                            let rbins = &self.rtab[q * numangle..(q + 1) * numangle];
                            for (&r, row) in rbins.iter().zip(self.accum.chunks_exact_mut(numrho)) {
                                row[usize::from(r)] -= 1;
                            }
                        }
                        self.mask[m] = 0;
                    }
                    if (j1, i1) == *end {
                        break;
                    }
                    x += dx;
                    y += dy;
                }
            }
            if good {
                lines.push([line_end[0].0, line_end[0].1, line_end[1].0, line_end[1].1]);
            }
        }
        lines
    }
}

/// OpenCV's `computeNumangle(0, π, θ)`.
fn compute_numangle(theta: f64) -> usize {
    let pi = std::f64::consts::PI;
    let mut n = (pi / theta).floor() as i64 + 1;
    if n > 1 && (pi - (n - 1) as f64 * theta).abs() < theta / 2.0 {
        n -= 1;
    }
    n.max(1) as usize
}

/// One PPHT run on a binary image (convenience wrapper).
#[must_use]
pub fn hough_lines_p(binary: &image::GrayImage, p: &HoughParams) -> Vec<Segment> {
    Hough::new().run(
        binary.as_raw(),
        binary.width() as usize,
        binary.height() as usize,
        p,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{GrayImage, Luma};

    #[test]
    fn rng_matches_opencv_multiply_with_carry() {
        // By hand from the recurrence with state = 2^64 − 1:
        // (u32)state = 0xffffffff; 0xffffffff · 4164903690 + 0xffffffff = 4164903690 · 2^32 − 4164903690 + 2^32 − 1
        let mut r = CvRng::new(u64::MAX);
        let s1: u64 = 0xffff_ffff_u64 * 4_164_903_690 + 0xffff_ffff;
        assert_eq!(r.next_u32(), s1 as u32);
        assert_eq!(r.state, s1);
        let s2 = u64::from(s1 as u32) * 4_164_903_690 + (s1 >> 32);
        assert_eq!(r.next_u32(), s2 as u32);
        assert_eq!(CvRng::new(0).state, 0xffff_ffff);
        let mut r = CvRng::new(u64::MAX);
        assert_eq!(r.uniform(0, 10), (s1 as u32 % 10) as i32);
        assert_eq!(r.uniform(5, 5), 5);
    }

    #[test]
    fn fast_round_is_round_half_even() {
        for x in [
            0.5f32, 1.5, 2.5, -0.5, -1.5, -2.5, 3.49, 3.51, -3.51, 2999.5, -2999.5, 1234.25,
        ] {
            assert_eq!(cv_round(x), x.round_ties_even() as i32, "{x}");
        }
        let mut v = -6000.0f32;
        while v < 6000.0 {
            assert_eq!(cv_round(v), v.round_ties_even() as i32, "{v}");
            v += 0.125 / 3.0;
        }
    }

    /// Reusing one transform across images of different content gives the same as fresh runs
    /// (the partial clearing of the accumulator is complete).
    #[test]
    fn reuse_equals_fresh() {
        let mut a = GrayImage::new(300, 200);
        draw(&mut a, (10, 10), (290, 150));
        draw(&mut a, (20, 190), (250, 5));
        let mut b = GrayImage::new(300, 200);
        draw(&mut b, (150, 0), (160, 199));
        draw(&mut b, (0, 100), (299, 90));
        let p = HoughParams::paper(30, 60, 10);
        let mut h = Hough::new();
        let ra = h.run(a.as_raw(), 300, 200, &p);
        let rb = h.run(b.as_raw(), 300, 200, &p);
        let ra2 = h.run(a.as_raw(), 300, 200, &p);
        assert_eq!(ra, hough_lines_p(&a, &p));
        assert_eq!(rb, hough_lines_p(&b, &p));
        assert_eq!(ra, ra2);
        assert!(!ra.is_empty() && !rb.is_empty());
    }

    #[test]
    fn numangle_for_half_degree() {
        assert_eq!(
            compute_numangle(f64::from(0.5_f64.to_radians() as f32)),
            360
        );
        assert_eq!(compute_numangle(1f64.to_radians()), 180);
    }

    fn draw(img: &mut GrayImage, (x0, y0): (i32, i32), (x1, y1): (i32, i32)) {
        let n = (x1 - x0).abs().max((y1 - y0).abs());
        for k in 0..=n {
            let t = f64::from(k) / f64::from(n.max(1));
            let x = (f64::from(x0) + t * f64::from(x1 - x0)).round() as u32;
            let y = (f64::from(y0) + t * f64::from(y1 - y0)).round() as u32;
            img.put_pixel(x, y, Luma([255]));
        }
    }

    /// Two long straight lines are found, each as segments whose end points lie on it and which
    /// cover most of it; a short one below the minimum length is not; the run is deterministic.
    /// (With 1-px lines the walk follows the quantised angle through the seed pixel and can leave
    /// the digital line before its end, as OpenCV's does: hence "most of it", not "all".)
    #[test]
    fn finds_lines_with_their_ends() {
        let mut img = GrayImage::new(400, 300);
        draw(&mut img, (20, 30), (380, 130));
        draw(&mut img, (50, 280), (300, 20));
        draw(&mut img, (300, 250), (340, 260));
        let p = HoughParams::paper(50, 100, 40);
        let lines = hough_lines_p(&img, &p);
        assert_eq!(lines, hough_lines_p(&img, &p));
        let truth = [
            ((20.0, 30.0), (380.0, 130.0)),
            ((50.0, 280.0), (300.0, 20.0)),
        ];
        let dist = |(ax, ay): (f64, f64), (bx, by): (f64, f64), (px, py): (f64, f64)| {
            let (dx, dy) = (bx - ax, by - ay);
            ((px - ax) * dy - (py - ay) * dx).abs() / dx.hypot(dy)
        };
        let mut covered = [0.0f64; 2];
        for l in &lines {
            let (p, q) = (
                (f64::from(l[0]), f64::from(l[1])),
                (f64::from(l[2]), f64::from(l[3])),
            );
            let k = (0..2)
                .find(|&k| {
                    dist(truth[k].0, truth[k].1, p) < 2.0 && dist(truth[k].0, truth[k].1, q) < 2.0
                })
                .unwrap_or_else(|| panic!("segment {l:?} on no true line"));
            covered[k] += (q.0 - p.0).hypot(q.1 - p.1);
        }
        assert!(covered[0] > 0.6 * 370.0, "{lines:?}");
        assert!(covered[1] > 0.6 * 360.0, "{lines:?}");
    }

    /// A gap wider than max_line_gap splits a line; a narrower one is bridged.
    #[test]
    fn gap_rule() {
        let mut img = GrayImage::new(500, 50);
        draw(&mut img, (10, 25), (200, 25));
        draw(&mut img, (231, 25), (480, 25)); // 30 empty pixels
        let bridged = hough_lines_p(&img, &HoughParams::paper(50, 100, 40));
        assert_eq!(bridged.len(), 1, "{bridged:?}");
        let xs = [bridged[0][0], bridged[0][2]];
        assert_eq!((xs[0].min(xs[1]), xs[0].max(xs[1])), (10, 480));
        let split = hough_lines_p(&img, &HoughParams::paper(50, 100, 10));
        assert_eq!(split.len(), 2, "{split:?}");
    }

    #[test]
    fn empty_and_degenerate_input() {
        let img = GrayImage::new(10, 10);
        assert!(hough_lines_p(&img, &HoughParams::paper(1, 1, 1)).is_empty());
        let mut bad = HoughParams::paper(1, 1, 1);
        bad.rho = 0.0;
        let mut one = GrayImage::new(1, 1);
        one.put_pixel(0, 0, Luma([255]));
        assert!(hough_lines_p(&one, &bad).is_empty());
        assert!(
            Hough::new()
                .run(&[], 0, 0, &HoughParams::paper(1, 1, 1))
                .is_empty()
        );
        // A single pixel with threshold 1: a degenerate segment of length 0 < 1 is not kept.
        assert!(hough_lines_p(&one, &HoughParams::paper(1, 1, 1)).is_empty());
    }
}
