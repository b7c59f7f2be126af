//! Coarse beam detection, fast: the image is block-averaged by a factor `s` (a 3-px beam keeps
//! most of its signal while the noise drops by `s`), a smooth background (per-tile channel
//! medians, bilinearly interpolated) is subtracted, which removes veiling light and its gradient,
//! and each block gets the colour score of [`super::colour::Matched`]. Blocks well above the noise
//! that are ridge maxima across at least one axis become candidates, and a Hough transform over
//! the candidates (written here: voting, peak, inlier collection, total-least-squares fit,
//! removal, repeat) yields coarse lines with their extent. Lines are returned in full-resolution
//! pixel coordinates; they are good to about one block and are refined by [`super::ridge`].

use image::RgbImage;

use super::colour::Matched;

/// Parameters of the coarse detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoarseParams {
    /// Decimated image height aimed at (the block factor is `height / target_rows`, ≥ 1).
    pub target_rows: u32,
    /// Largest block factor.
    pub max_factor: u32,
    /// Background tile side, in blocks.
    pub tile_blocks: usize,
    /// Candidate threshold, in robust noise sigmas of the block score.
    pub threshold_sigma: f32,
    /// Largest number of candidate blocks kept (the strongest).
    pub max_candidates: usize,
    /// Hough angle step, radians.
    pub theta_step: f64,
    /// Inlier distance to a Hough line, blocks.
    pub inlier_blocks: f64,
    /// Fewest candidate blocks making a line.
    pub min_votes: u32,
    /// Largest gap along a line still joining two runs, blocks.
    pub max_gap_blocks: f64,
    /// Most lines extracted.
    pub max_lines: usize,
}

impl Default for CoarseParams {
    fn default() -> Self {
        Self {
            target_rows: 270,
            max_factor: 4,
            tile_blocks: 8,
            threshold_sigma: 4.5,
            max_candidates: 12_000,
            theta_step: 0.5_f64.to_radians(),
            inlier_blocks: 1.5,
            min_votes: 9,
            max_gap_blocks: 30.0,
            max_lines: 10,
        }
    }
}

/// A coarse line: a point on it, its unit direction and the extent `[t0, t1]` of its support
/// along the direction, all in full-resolution pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoarseLine {
    pub point: [f64; 2],
    pub dir: [f64; 2],
    pub t0: f64,
    pub t1: f64,
    /// Candidate blocks supporting it.
    pub votes: u32,
}

impl CoarseLine {
    /// Point at along-line coordinate `t`.
    #[must_use]
    pub fn at(&self, t: f64) -> [f64; 2] {
        [
            self.point[0] + t * self.dir[0],
            self.point[1] + t * self.dir[1],
        ]
    }

    /// Along-line coordinate and signed normal distance of `p`.
    #[must_use]
    pub fn coords(&self, p: [f64; 2]) -> (f64, f64) {
        let dx = p[0] - self.point[0];
        let dy = p[1] - self.point[1];
        (
            dx * self.dir[0] + dy * self.dir[1],
            -dx * self.dir[1] + dy * self.dir[0],
        )
    }
}

/// What the coarse stage found, plus the noise figures later stages reuse.
#[derive(Debug, Clone, PartialEq)]
pub struct CoarseResult {
    pub lines: Vec<CoarseLine>,
    /// Robust noise sigma of the matched signal in one full-resolution pixel.
    pub pixel_sigma: f32,
    /// Candidate blocks found.
    pub candidates: usize,
}

/// Largest block factor (block sums of 255·s must fit a u16 per row).
pub const MAX_BLOCK: u32 = 255;

/// Block factor for an image of this height.
#[must_use]
pub fn block_factor(height: u32, params: &CoarseParams) -> u32 {
    (height / params.target_rows.max(1)).clamp(1, params.max_factor.clamp(1, MAX_BLOCK))
}

fn median_in_place(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
    *m
}

/// Per-channel medians of a tile's block means (three channels and a pad lane): an odd–even
/// transposition sort of each lane at once, without branches (block means of 8-bit pixels are
/// finite and non-negative, so `<` orders them as `total_cmp` does and the middle order
/// statistic is the one [`median_in_place`] selects).
fn median_rgb(v: &mut [[f32; 4]]) -> [f32; 4] {
    let n = v.len();
    if n == 0 {
        return [0.0; 4];
    }
    for round in 0..n {
        for i in (round % 2..n - 1).step_by(2) {
            let (a, b) = (v[i], v[i + 1]);
            v[i] = std::array::from_fn(|k| if a[k] < b[k] { a[k] } else { b[k] });
            v[i + 1] = std::array::from_fn(|k| if a[k] < b[k] { b[k] } else { a[k] });
        }
    }
    v[n / 2]
}

/// Robust sigma of the matched signal in single pixels, from differences of horizontal
/// neighbours two pixels apart (beams and smooth background cancel), sampled on a sparse grid.
#[must_use]
pub fn pixel_noise_sigma(image: &RgbImage, matched: &Matched) -> f32 {
    let (w, h) = image.dimensions();
    if w < 3 || h < 1 {
        return 1.0;
    }
    let raw = image.as_raw();
    let stride = w as usize * 3;
    let step_y = (h as usize / 64).max(1);
    let step_x = (w as usize / 128).max(1);
    let mut diffs = Vec::with_capacity(64 * 128 + 16);
    for y in (0..h as usize).step_by(step_y) {
        for x in (0..w as usize - 2).step_by(step_x) {
            let p = y * stride + x * 3;
            let q = p + 6;
            let c = [
                f32::from(raw[q]) - f32::from(raw[p]),
                f32::from(raw[q + 1]) - f32::from(raw[p + 1]),
                f32::from(raw[q + 2]) - f32::from(raw[p + 2]),
            ];
            diffs.push(matched.along(c).abs());
        }
    }
    // Mean of the smallest 95 % of |d| for d = a − b of two iid N(0, σ²) samples is
    // 0.7169·σ·√2. A trimmed mean rather than the median: on dark, coarsely quantised images most
    // differences are 0 and the median would say "no noise".
    if diffs.is_empty() {
        return 1.0;
    }
    let keep = (diffs.len() * 95 / 100).max(1);
    diffs.select_nth_unstable_by(keep - 1, f32::total_cmp);
    let mean = diffs[..keep].iter().sum::<f32>() / keep as f32;
    (mean / (0.7169 * std::f32::consts::SQRT_2)).max(0.3)
}

/// Block means of the image, `s`×`s` blocks, complete blocks only. The `s` rows of a block row
/// are first summed byte-wise (a loop the compiler vectorises), then each block's pixels are
/// summed per channel once.
fn decimate(image: &RgbImage, s: u32) -> (usize, usize, Vec<[f32; 3]>) {
    let (w, h) = image.dimensions();
    let (dw, dh) = ((w / s) as usize, (h / s) as usize);
    let mut acc = vec![[0u32; 3]; dw * dh];
    let raw = image.as_raw();
    let stride = w as usize * 3;
    let s = s as usize;
    let used = dw * s * 3;
    // s ≤ MAX_BLOCK keeps 255·s within u16.
    let mut rowsum = vec![0u16; used];
    let mut hsum = vec![0u16; used];
    for by in 0..dh {
        rowsum.fill(0);
        for y in by * s..(by + 1) * s {
            for (a, &b) in rowsum.iter_mut().zip(&raw[y * stride..y * stride + used]) {
                *a += u16::from(b);
            }
        }
        let out = &mut acc[by * dw..(by + 1) * dw];
        if s <= 16 {
            // 255 s² fits a u16: sum each pixel with the next s − 1 of its channel by shifted
            // whole-row additions (vectorised), then read every block's first pixel.
            hsum.copy_from_slice(&rowsum);
            for k in 1..s {
                let (dst, src) = (&mut hsum[..used - 3 * k], &rowsum[3 * k..]);
                for (a, &b) in dst.iter_mut().zip(src) {
                    *a += b;
                }
            }
            for (cell, block) in out.iter_mut().zip(hsum.chunks_exact(3 * s)) {
                *cell = [block[0], block[1], block[2]].map(u32::from);
            }
        } else {
            for (cell, block) in out.iter_mut().zip(rowsum.chunks_exact(3 * s)) {
                for p in block.chunks_exact(3) {
                    cell[0] += u32::from(p[0]);
                    cell[1] += u32::from(p[1]);
                    cell[2] += u32::from(p[2]);
                }
            }
        }
    }
    let norm = 1.0 / (s * s) as f32;
    let mean = acc
        .iter()
        .map(|c| c.map(|v| v as f32 * norm))
        .collect::<Vec<_>>();
    (dw, dh, mean)
}

/// Smooth background per channel: tile medians, bilinearly interpolated at block centres. The
/// median of a tile is taken over every other block of every other row (a quarter of them): a
/// beam covers only a few columns of a tile, so the median stays robust, at a quarter of the cost.
fn background(dw: usize, dh: usize, blocks: &[[f32; 3]], tile: usize) -> Vec<[f32; 3]> {
    let tile = tile.max(1);
    let (tw, th) = (dw.div_ceil(tile), dh.div_ceil(tile));
    let mut medians = vec![[0f32; 3]; tw * th];
    let step = if tile >= 4 { 2 } else { 1 };
    let mut buf: Vec<[f32; 4]> = Vec::with_capacity(tile * tile);
    for ty in 0..th {
        for tx in 0..tw {
            buf.clear();
            for y in (ty * tile..((ty + 1) * tile).min(dh)).step_by(step) {
                for x in (tx * tile..((tx + 1) * tile).min(dw)).step_by(step) {
                    let [r, g, b] = blocks[y * dw + x];
                    buf.push([r, g, b, 0.0]);
                }
            }
            let m = median_rgb(&mut buf);
            medians[ty * tw + tx] = [m[0], m[1], m[2]];
        }
    }
    let half = tile as f32 / 2.0;
    let weights = |i: usize, n: usize| {
        let f = ((i as f32 + 0.5 - half) / tile as f32).clamp(0.0, (n - 1) as f32);
        let i0 = f.floor() as usize;
        (i0, (i0 + 1).min(n - 1), f - i0 as f32)
    };
    let xw: Vec<(usize, usize, f32)> = (0..dw).map(|x| weights(x, tw)).collect();
    // Each tile row interpolated along x once, at every block column (rows of blocks between
    // the same two tile rows share them).
    let along_x = |ty: usize| -> Vec<[f32; 3]> {
        let r = &medians[ty * tw..(ty + 1) * tw];
        xw.iter()
            .map(|&(x0, x1, wx)| std::array::from_fn(|k| r[x0][k] * (1.0 - wx) + r[x1][k] * wx))
            .collect()
    };
    let rows: Vec<Vec<[f32; 3]>> = (0..th).map(along_x).collect();
    let mut out = vec![[0f32; 3]; dw * dh];
    for y in 0..dh {
        let (y0, y1, wy) = weights(y, th);
        for ((cell, top), bottom) in out[y * dw..(y + 1) * dw]
            .iter_mut()
            .zip(&rows[y0])
            .zip(&rows[y1])
        {
            for k in 0..3 {
                cell[k] = top[k] * (1.0 - wy) + bottom[k] * wy;
            }
        }
    }
    out
}

/// Weighted total-least-squares line through points: `(centroid, unit direction)`.
fn tls(points: &[([f64; 2], f64)]) -> Option<([f64; 2], [f64; 2])> {
    let sw: f64 = points.iter().map(|p| p.1).sum();
    if points.len() < 2 || sw <= 0.0 {
        return None;
    }
    let mx = points.iter().map(|p| p.0[0] * p.1).sum::<f64>() / sw;
    let my = points.iter().map(|p| p.0[1] * p.1).sum::<f64>() / sw;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (p, w) in points {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        sxx += w * dx * dx;
        sxy += w * dx * dy;
        syy += w * dy * dy;
    }
    // Major axis of the scatter matrix.
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some(([mx, my], [angle.cos(), angle.sin()]))
}

/// Run the coarse detector.
#[must_use]
pub fn detect(image: &RgbImage, matched: &Matched, params: &CoarseParams) -> CoarseResult {
    let pixel_sigma = pixel_noise_sigma(image, matched);
    let s = block_factor(image.height(), params);
    let (dw, dh, blocks) = decimate(image, s);
    let empty = CoarseResult {
        lines: Vec::new(),
        pixel_sigma,
        candidates: 0,
    };
    if dw < 4 || dh < 4 {
        return empty;
    }
    let bg = background(dw, dh, &blocks, params.tile_blocks);
    let score: Vec<f32> = blocks
        .iter()
        .zip(&bg)
        .map(|(b, g)| matched.score([b[0] - g[0], b[1] - g[1], b[2] - g[2]]))
        .collect();
    // Noise of the block score: robust sigma of the along-signature signal.
    let mut along: Vec<f32> = blocks
        .iter()
        .zip(&bg)
        .step_by(7)
        .map(|(b, g)| matched.along([b[0] - g[0], b[1] - g[1], b[2] - g[2]]).abs())
        .collect();
    let block_sigma = (median_in_place(&mut along) / 0.6745).max(0.05);
    let threshold = params.threshold_sigma * block_sigma;

    // Candidates: above threshold and a ridge maximum across x or y.
    let mut cands: Vec<(f32, usize, usize)> = Vec::new();
    for y in 1..dh - 1 {
        for x in 1..dw - 1 {
            let v = score[y * dw + x];
            if v <= threshold {
                continue;
            }
            let ridge_x = v >= score[y * dw + x - 1] && v >= score[y * dw + x + 1];
            let ridge_y = v >= score[(y - 1) * dw + x] && v >= score[(y + 1) * dw + x];
            if ridge_x || ridge_y {
                cands.push((v, x, y));
            }
        }
    }
    let n_cands = cands.len();
    if cands.len() > params.max_candidates {
        cands.select_nth_unstable_by(params.max_candidates, |a, b| b.0.total_cmp(&a.0));
        cands.truncate(params.max_candidates);
        // Deterministic order regardless of selection internals.
        cands.sort_by_key(|a| (a.2, a.1));
    }
    let lines_dec = hough_lines(&cands, dw, dh, params);
    let sf = f64::from(s);
    let to_full = |p: [f64; 2]| [(p[0] + 0.5) * sf - 0.5, (p[1] + 0.5) * sf - 0.5];
    let lines = lines_dec
        .into_iter()
        .map(|l| CoarseLine {
            point: to_full(l.point),
            dir: l.dir,
            t0: l.t0 * sf - sf,
            t1: l.t1 * sf + sf,
            votes: l.votes,
        })
        .collect();
    CoarseResult {
        lines,
        pixel_sigma,
        candidates: n_cands,
    }
}

/// Hough transform over candidate blocks (coordinates in blocks).
fn hough_lines(
    cands: &[(f32, usize, usize)],
    dw: usize,
    dh: usize,
    params: &CoarseParams,
) -> Vec<CoarseLine> {
    let n_theta = ((std::f64::consts::PI / params.theta_step).round() as usize).max(1);
    let diag = ((dw * dw + dh * dh) as f64).sqrt().ceil() as usize + 1;
    let n_rho = 2 * diag + 1;
    let trig: Vec<(f64, f64)> = (0..n_theta)
        .map(|i| {
            let th = i as f64 * std::f64::consts::PI / n_theta as f64;
            (th.cos(), th.sin())
        })
        .collect();
    let mut acc = vec![0u32; n_theta * n_rho];
    let rho_max = (n_rho - 1) as f64;
    // ρ + diag + ½ is ≥ 0 for every point of the image, so truncation rounds to nearest.
    let rho_bin = |x: f64, y: f64, (c, s): (f64, f64)| -> usize {
        (x * c + y * s + diag as f64 + 0.5).clamp(0.0, rho_max) as usize
    };
    // Votes of many points at once, angle by angle: one angle's row of cells stays in cache
    // while every point votes in it (the counts are the same in any order; a cell cleared to
    // zero below cannot go negative, and `max(v − k, 0)` does not depend on the order either).
    // `row_max` holds each row's maximum after the first vote and an upper bound after votes
    // are removed (counts only fall); a row is rescanned only when its bound leads.
    let vote = |acc: &mut [u32], points: &[(f64, f64)], add: bool| {
        for (i, &cs) in trig.iter().enumerate() {
            let row = &mut acc[i * n_rho..(i + 1) * n_rho];
            for &(x, y) in points {
                let cell = &mut row[rho_bin(x, y, cs)];
                if add {
                    *cell += 1;
                } else {
                    *cell = cell.saturating_sub(1);
                }
            }
        }
    };
    let row_peak = |acc: &[u32], i: usize| acc[i * n_rho..(i + 1) * n_rho].iter().copied().max();
    let points: Vec<(f64, f64)> = cands
        .iter()
        .map(|&(_, x, y)| (x as f64, y as f64))
        .collect();
    vote(&mut acc, &points, true);
    let mut row_max: Vec<u32> = (0..n_theta)
        .map(|i| row_peak(&acc, i).unwrap_or(0))
        .collect();
    let mut exact = vec![true; n_theta];
    let mut alive = vec![true; cands.len()];
    let mut lines = Vec::new();
    'lines: while lines.len() < params.max_lines {
        // First cell (angle-major order) with the most votes. The first row whose bound leads
        // is rescanned until it is exact; then no earlier row can reach its maximum.
        let (ti, votes) = loop {
            let mut lead = 0;
            for (i, &b) in row_max.iter().enumerate() {
                if b > row_max[lead] {
                    lead = i;
                }
            }
            if row_max[lead] < params.min_votes {
                break 'lines;
            }
            if exact[lead] {
                break (lead, row_max[lead]);
            }
            row_max[lead] = row_peak(&acc, lead).unwrap_or(0);
            exact[lead] = true;
        };
        let ri = acc[ti * n_rho..(ti + 1) * n_rho]
            .iter()
            .position(|&v| v == votes)
            .unwrap_or(0);
        let best = ti * n_rho + ri;
        let (c, s) = trig[ti];
        let rho = ri as f64 - diag as f64;
        // Inliers of the peak, then a weighted TLS fit and a second collection around it.
        let mut point = [rho * c, rho * s];
        let mut dir = [-s, c];
        let mut inliers: Vec<usize> = Vec::new();
        for _ in 0..2 {
            inliers.clear();
            for (k, &(_, x, y)) in cands.iter().enumerate() {
                if !alive[k] {
                    continue;
                }
                let dx = x as f64 - point[0];
                let dy = y as f64 - point[1];
                if (-dx * dir[1] + dy * dir[0]).abs() <= params.inlier_blocks {
                    inliers.push(k);
                }
            }
            let pts: Vec<([f64; 2], f64)> = inliers
                .iter()
                .map(|&k| {
                    (
                        [cands[k].1 as f64, cands[k].2 as f64],
                        f64::from(cands[k].0),
                    )
                })
                .collect();
            if let Some((p, d)) = tls(&pts) {
                point = p;
                dir = d;
            }
        }
        // Remove the inliers whatever happens, so the loop always progresses.
        for &k in &inliers {
            alive[k] = false;
        }
        let removed: Vec<(f64, f64)> = inliers.iter().map(|&k| points[k]).collect();
        vote(&mut acc, &removed, false);
        exact.fill(false);
        // Cell of the peak itself may keep votes from points that were not inliers of the fitted
        // line; clear it so it is not picked again.
        acc[best] = 0;
        let mut ts: Vec<f64> = inliers
            .iter()
            .map(|&k| {
                (cands[k].1 as f64 - point[0]) * dir[0] + (cands[k].2 as f64 - point[1]) * dir[1]
            })
            .collect();
        ts.sort_by(f64::total_cmp);
        // Longest chain of runs joined across gaps ≤ max_gap.
        let mut best_run: Option<(usize, usize)> = None;
        let mut start = 0;
        for i in 1..=ts.len() {
            if i == ts.len() || ts[i] - ts[i - 1] > params.max_gap_blocks {
                let len = i - start;
                if best_run.is_none_or(|(a, b)| len > b - a) {
                    best_run = Some((start, i));
                }
                start = i;
            }
        }
        let Some((a, b)) = best_run else { continue };
        if (b - a) as u32 >= params.min_votes {
            lines.push(CoarseLine {
                point,
                dir,
                t0: ts[a],
                t1: ts[b - 1],
                votes: (b - a) as u32,
            });
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_line_on_a_gradient() {
        // A diagonal beam of 40 DN on a background ramping from 20 to 120 DN.
        let (w, h) = (640u32, 360u32);
        let mut img = RgbImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let bg = 20.0 + 100.0 * f64::from(x) / f64::from(w);
                let d = (0.3 * f64::from(x) - f64::from(y) + 100.0) / (1.0f64 + 0.09).sqrt();
                let v = bg + 40.0 * (-0.5 * d * d / 1.2).exp();
                let v = v.round() as u8;
                img.put_pixel(x, y, image::Rgb([v, v, v]));
            }
        }
        let m = Matched::new([1.0, 1.0, 1.0], false, 1.0);
        let r = detect(&img, &m, &CoarseParams::default());
        assert_eq!(r.lines.len(), 1, "{:?}", r.lines);
        let l = r.lines[0];
        // Direction (1, 0.3) normalised, up to sign.
        let slope = l.dir[1] / l.dir[0];
        assert!((slope - 0.3).abs() < 0.02, "slope {slope}");
        let y_at_0 = l.point[1] - l.point[0] * slope;
        assert!((y_at_0 - 100.0).abs() < 3.0, "{y_at_0}");
    }

    /// A small xorshift generator, so that the tests below need no seeded-RNG dependency.
    fn xorshift(state: &mut u64) -> u64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        *state
    }

    /// The branchless tile median against a full sort of each channel, on block means of 8-bit
    /// pixels (multiples of 1/16), ties included, for every tile size up to 20 values.
    #[test]
    fn tile_medians_match_a_full_sort() {
        let mut state = 0x9E37_79B9_7F4A_7C15;
        for n in 1..=20 {
            for _ in 0..50 {
                let mut v: Vec<[f32; 4]> = (0..n)
                    .map(|_| {
                        std::array::from_fn(|k| {
                            if k == 3 {
                                0.0
                            } else {
                                // Few distinct values, so that ties are common.
                                (xorshift(&mut state) % 64) as f32 * 4.0 / 16.0
                            }
                        })
                    })
                    .collect();
                let want: [f32; 3] = std::array::from_fn(|k| {
                    let mut c: Vec<f32> = v.iter().map(|p| p[k]).collect();
                    c.sort_by(f32::total_cmp);
                    c[n / 2]
                });
                let got = median_rgb(&mut v);
                // The same values bit for bit.
                assert_eq!(
                    [got[0], got[1], got[2]].map(f32::to_bits),
                    want.map(f32::to_bits),
                    "n = {n}"
                );
            }
        }
    }

    /// Block means by shifted row sums (and, above 16, the plain path) against each block's
    /// pixels summed one by one.
    #[test]
    fn block_means_match_direct_sums() {
        let mut state = 0x2545_F491_4F6C_DD1D;
        let (w, h) = (103u32, 61u32);
        let img = RgbImage::from_fn(w, h, |_, _| {
            image::Rgb(std::array::from_fn(|_| (xorshift(&mut state) % 256) as u8))
        });
        for s in [1u32, 2, 3, 4, 5, 16, 17] {
            let (dw, dh, got) = decimate(&img, s);
            assert_eq!((dw, dh), ((w / s) as usize, (h / s) as usize));
            for by in 0..dh {
                for bx in 0..dw {
                    let mut sum = [0u32; 3];
                    for y in by as u32 * s..(by as u32 + 1) * s {
                        for x in bx as u32 * s..(bx as u32 + 1) * s {
                            for (c, acc) in sum.iter_mut().enumerate() {
                                *acc += u32::from(img.get_pixel(x, y)[c]);
                            }
                        }
                    }
                    let norm = 1.0 / (s * s) as f32;
                    let want = sum.map(|v| v as f32 * norm);
                    assert_eq!(
                        got[by * dw + bx].map(f32::to_bits),
                        want.map(f32::to_bits),
                        "s = {s}, block ({bx}, {by})"
                    );
                }
            }
        }
    }

    #[test]
    fn flat_noise_free_image_has_no_lines() {
        let img = RgbImage::from_pixel(320, 240, image::Rgb([30, 60, 90]));
        let m = Matched::new([0.0, 0.1, 0.9], true, 1.0);
        assert!(detect(&img, &m, &CoarseParams::default()).lines.is_empty());
    }
}
