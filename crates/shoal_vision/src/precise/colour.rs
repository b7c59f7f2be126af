//! Colour handling of the default mode: the matched channel direction of the target's laser
//! wavelength (the paper's Eq. 4 weights from the sensor response, as a unit vector), a test of
//! whether an image is grey (three equal channels: then colour cannot tell patterns apart), the
//! colour-rejection score that keeps another wavelength's beams out, and the removal of lens
//! distortion by resampling the image onto an ideal pinhole grid (OpenCV `initUndistortRectifyMap`
//! + `remap` with bilinear interpolation, written here in a few lines).
//!
//! **Colour groups.** The per-pixel test above passes light up to 45° off the signature, so a
//! second pattern a few tens of nanometres away passes it too. Over a whole line the colour is
//! known far better than per pixel: [`line_colour`] measures each refined line's mean excess colour
//! (core minus the flanks, saturated pixels and other lines' crossings left out) and the standard
//! error of its direction. [`select_by_colour`] joins lines whose colours agree within their
//! errors (agglomerative, closest groups first), and when two groups differ it keeps the group
//! whose colour lies nearest the signature, dropping the others only when they lie decisively
//! farther from it. It runs only when more lines are found than the pattern has beams. A
//! camera's true response differs from the modelled one by a few degrees of colour angle; two
//! patterns are told apart as long as that mismatch is under half their separation.

use image::RgbImage;
use nalgebra::Vector2;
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

/// A refined line's colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineColour {
    /// Mean excess colour of the line's core (pixel minus the local background), DN per sample.
    pub rgb: [f64; 3],
    /// One-sigma uncertainty of the colour's direction, radians (standard error from the
    /// scatter of the samples).
    pub angle_sigma: f64,
    /// Samples along the line that were used.
    pub samples: usize,
}

/// Parameters of the colour grouping ([`select_by_colour`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourGroupParams {
    /// Two colours agree when their directions lie within this many combined sigmas …
    pub agree_sigmas: f64,
    /// … or within this angle, radians (systematic differences between beams of one pattern:
    /// blur, compression, demosaicking).
    pub agree_floor: f64,
    /// A group is dropped only when its angle to the signature exceeds the kept group's by this
    /// many combined sigmas and by at least `agree_floor`.
    pub decide_sigmas: f64,
    /// Fewest samples for a line's colour to count.
    pub min_samples: usize,
    /// Smallest sigma of a line's colour direction, radians: a quantised (JPEG) line can have
    /// identical samples and so no scatter at all.
    pub min_angle_sigma: f64,
    /// Fewest lines in the group kept for any other group to be dropped (three lines make a
    /// pose; with fewer, nothing is dropped and registration decides).
    pub min_kept: usize,
}

impl Default for ColourGroupParams {
    fn default() -> Self {
        Self {
            agree_sigmas: 4.0,
            agree_floor: 1.5f64.to_radians(),
            decide_sigmas: 4.0,
            min_samples: 12,
            min_angle_sigma: 0.25f64.to_radians(),
            min_kept: 3,
        }
    }
}

/// Mean excess colour along the segment `a`–`b` of a line of unit normal `normal`. Each sample,
/// one pixel apart, sums the pixels within `core` pixels of the line (nearest pixel) and
/// subtracts the mean of the flanks `core + 2 … core + 4` pixels out on both sides. Samples with a
/// saturated pixel (≥ 250 in a channel) or within `core + 6` pixels of one of the `avoid` lines
/// (`(normal, d)`: crossings mix colours) are skipped. `None` when fewer than `min_samples`
/// remain or the mean has no positive signal.
#[must_use]
pub fn line_colour(
    image: &RgbImage,
    a: Vector2<f64>,
    b: Vector2<f64>,
    normal: Vector2<f64>,
    core: f64,
    avoid: &[(Vector2<f64>, f64)],
    min_samples: usize,
) -> Option<LineColour> {
    let (w, h) = image.dimensions();
    let raw = image.as_raw();
    let stride = w as usize * 3;
    let len = (b - a).norm();
    if !(len >= 1.0) {
        return None;
    }
    let dir = (b - a) / len;
    let k = core.ceil().max(1.0) as i64;
    let at = |p: Vector2<f64>| -> Option<[f64; 3]> {
        let (x, y) = (p.x.round(), p.y.round());
        if !(x >= 0.0 && y >= 0.0 && x < f64::from(w) && y < f64::from(h)) {
            return None;
        }
        let i = y as usize * stride + x as usize * 3;
        let px = [raw[i], raw[i + 1], raw[i + 2]];
        if px.iter().any(|&c| c >= 250) {
            return None;
        }
        Some(px.map(f64::from))
    };
    let keep_out = core + 6.0;
    let mut samples: Vec<[f64; 3]> = Vec::new();
    let steps = len.floor() as i64;
    'sample: for s in 0..=steps {
        let p = a + dir * s as f64;
        if avoid.iter().any(|(n, d)| (n.dot(&p) - d).abs() < keep_out) {
            continue;
        }
        let mut sum = [0.0; 3];
        for o in -k..=k {
            let Some(v) = at(p + normal * o as f64) else {
                continue 'sample;
            };
            for c in 0..3 {
                sum[c] += v[c];
            }
        }
        let mut flank = [0.0; 3];
        let mut nf = 0.0;
        for o in (k + 2)..=(k + 4) {
            for side in [-1.0, 1.0] {
                let Some(v) = at(p + normal * (side * o as f64)) else {
                    continue 'sample;
                };
                for c in 0..3 {
                    flank[c] += v[c];
                }
                nf += 1.0;
            }
        }
        let n_core = (2 * k + 1) as f64;
        samples.push(std::array::from_fn(|c| sum[c] - n_core * flank[c] / nf));
    }
    let n = samples.len();
    if n < min_samples.max(2) {
        return None;
    }
    let nf = n as f64;
    let mean: [f64; 3] = std::array::from_fn(|c| samples.iter().map(|s| s[c]).sum::<f64>() / nf);
    let norm = mean.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !(norm > 0.0) || mean.iter().sum::<f64>() <= 0.0 {
        return None;
    }
    // Scatter of the samples across the mean's direction → standard error of the direction.
    let u = mean.map(|c| c / norm);
    let perp: f64 = samples
        .iter()
        .map(|s| {
            let along: f64 = (0..3).map(|c| (s[c] - mean[c]) * u[c]).sum();
            (0..3)
                .map(|c| (s[c] - mean[c] - along * u[c]).powi(2))
                .sum::<f64>()
        })
        .sum::<f64>()
        / (nf - 1.0);
    Some(LineColour {
        rgb: mean,
        angle_sigma: (perp / nf).sqrt() / norm,
        samples: n,
    })
}

/// Angle between two colour directions, radians.
fn colour_angle(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let dot: f64 = (0..3).map(|c| a[c] * b[c]).sum();
    let na = a.iter().map(|c| c * c).sum::<f64>().sqrt();
    let nb = b.iter().map(|c| c * c).sum::<f64>().sqrt();
    (dot / (na * nb)).clamp(-1.0, 1.0).acos()
}

/// A group of lines of one colour: its members, the inverse-variance weighted mean of their
/// colour directions (not normalised) and the sigma of that direction, radians.
#[derive(Debug, Clone)]
struct Group {
    members: Vec<usize>,
    sum: [f64; 3],
    weight: f64,
}

impl Group {
    fn sigma(&self) -> f64 {
        1.0 / self.weight.sqrt()
    }
}

/// Which lines to keep by their colour (`true` = keep): see the module doc. The groups are
/// merged agglomeratively, closest pair first (in combined sigmas), while the closest pair's
/// colours agree; a group's sigma shrinks as lines join, so two patterns whose lines scatter into
/// each other's range one by one still separate as groups. Lines without a measured colour are
/// kept; so is everything when the colours form one group, or when no group is decisively
/// nearer the signature `unit` than another.
#[must_use]
pub fn select_by_colour(
    colours: &[Option<LineColour>],
    unit: [f32; 3],
    params: &ColourGroupParams,
) -> Vec<bool> {
    let n = colours.len();
    let mut keep = vec![true; n];
    let mut groups: Vec<Group> = colours
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let c = c.as_ref()?;
            let norm = c.rgb.iter().map(|v| v * v).sum::<f64>().sqrt();
            let weight = 1.0 / c.angle_sigma.max(params.min_angle_sigma).powi(2);
            Some(Group {
                members: vec![i],
                sum: c.rgb.map(|v| weight * v / norm),
                weight,
            })
        })
        .collect();
    if groups.len() < 2 {
        return keep;
    }
    loop {
        let mut closest: Option<(usize, usize, f64)> = None;
        for i in 0..groups.len() {
            for j in i + 1..groups.len() {
                let (a, b) = (&groups[i], &groups[j]);
                let angle = colour_angle(&a.sum, &b.sum);
                let combined = a.sigma().hypot(b.sigma());
                let tol = (params.agree_sigmas * combined).max(params.agree_floor);
                if angle <= tol {
                    let score = angle / tol;
                    if closest.is_none_or(|c| score < c.2) {
                        closest = Some((i, j, score));
                    }
                }
            }
        }
        let Some((i, j, _)) = closest else { break };
        let b = groups.swap_remove(j);
        let a = &mut groups[i];
        a.members.extend(b.members);
        for k in 0..3 {
            a.sum[k] += b.sum[k];
        }
        a.weight += b.weight;
    }
    if groups.len() < 2 {
        return keep;
    }
    // The group nearest the signature among those large enough to make a pose.
    let signature = unit.map(f64::from);
    let Some(best) = groups
        .iter()
        .filter(|g| g.members.len() >= params.min_kept)
        .min_by(|a, b| {
            colour_angle(&a.sum, &signature).total_cmp(&colour_angle(&b.sum, &signature))
        })
        .cloned()
    else {
        return keep;
    };
    let best_angle = colour_angle(&best.sum, &signature);
    for g in &groups {
        if g.members == best.members {
            continue;
        }
        let margin = (params.decide_sigmas * g.sigma().hypot(best.sigma())).max(params.agree_floor);
        if colour_angle(&g.sum, &signature) - best_angle > margin {
            for &i in &g.members {
                keep[i] = false;
            }
        }
    }
    keep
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

    /// A colour in the direction `deg` degrees from red towards green, with a direction sigma
    /// (none, as for a line whose colour could not be measured, when the sigma is not positive).
    fn colour(deg: f64, sigma_deg: f64) -> Option<LineColour> {
        let a = deg.to_radians();
        let c = LineColour {
            rgb: [100.0 * a.cos(), 100.0 * a.sin(), 0.0],
            angle_sigma: sigma_deg.to_radians(),
            samples: 100,
        };
        (sigma_deg > 0.0).then_some(c)
    }

    /// Four lines at the signature's colour and four of another pattern 8° away, interleaved:
    /// the other four go, whatever their order.
    #[test]
    fn drops_a_decisively_farther_group() {
        let params = ColourGroupParams::default();
        let unit = [1.0, 0.0, 0.0];
        let colours: Vec<_> = (0..8)
            .map(|i| {
                let jitter = 0.1 * f64::from(i % 3) - 0.1;
                colour(if i % 2 == 0 { jitter } else { 8.0 + jitter }, 0.3)
            })
            .collect();
        let keep = select_by_colour(&colours, unit, &params);
        assert_eq!(keep, (0..8).map(|i| i % 2 == 0).collect::<Vec<_>>());
        // Lines whose colour was not measured are kept.
        let mut with_none = colours.clone();
        with_none[1] = None;
        assert!(select_by_colour(&with_none, unit, &params)[1]);
    }

    /// Nothing is dropped when the colours agree within their errors, when the groups are not
    /// decisively apart, or when the nearer group is too small to make a pose.
    #[test]
    fn keeps_everything_when_undecided() {
        let params = ColourGroupParams::default();
        let unit = [1.0, 0.0, 0.0];
        // One pattern whose beams scatter by 1° with 0.5° sigmas: one group.
        let one: Vec<_> = [0.0, 1.0, -0.5, 0.7, 0.2]
            .iter()
            .map(|&d| colour(d, 0.5))
            .collect();
        assert!(select_by_colour(&one, unit, &params).iter().all(|&k| k));
        // Two groups 8° apart, but with 3° sigmas: not decisive.
        let noisy: Vec<_> = (0..8)
            .map(|i| colour(if i < 4 { 0.0 } else { 8.0 }, 3.0))
            .collect();
        assert!(select_by_colour(&noisy, unit, &params).iter().all(|&k| k));
        // The group at the signature has only two lines: registration decides.
        let small: Vec<_> = (0..6)
            .map(|i| colour(if i < 2 { 0.0 } else { 8.0 }, 0.3))
            .collect();
        assert!(select_by_colour(&small, unit, &params).iter().all(|&k| k));
    }

    /// A line of known colour drawn over a background that slopes across it and a crossing line
    /// of another colour: the measured direction is the drawn one within its sigma, and the
    /// sigma is small but not zero with noise.
    #[test]
    fn measures_a_drawn_line_colour() {
        let (w, h) = (200u32, 120u32);
        let true_rgb = [40.0, 90.0, 20.0];
        let mut img = RgbImage::new(w, h);
        let mut state = 12345u64;
        for y in 0..h {
            for x in 0..w {
                // A horizontal line at y = 60, 3 px wide; background ramps with y.
                let on = (f64::from(y) - 60.0).abs() <= 1.0;
                let vertical = (f64::from(x) - 100.0).abs() <= 1.0;
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let noise = ((state >> 33) % 5) as f64 - 2.0;
                let bg = 20.0 + 0.5 * f64::from(y) + noise;
                let px: [f64; 3] = std::array::from_fn(|c| {
                    bg + if on { true_rgb[c] } else { 0.0 }
                        + if vertical { [90.0, 0.0, 60.0][c] } else { 0.0 }
                });
                img.put_pixel(x, y, image::Rgb(px.map(|v| v.clamp(0.0, 255.0) as u8)));
            }
        }
        // The horizontal line from x = 5 to `end_x`, core 2.5 px, at least 12 samples.
        let along_line = |end_x: f64, avoid: &[(Vector2<f64>, f64)]| {
            let (a, b) = (Vector2::new(5.0, 60.0), Vector2::new(end_x, 60.0));
            line_colour(&img, a, b, Vector2::new(0.0, 1.0), 2.5, avoid, 12)
        };
        let c = along_line(195.0, &[(Vector2::new(1.0, 0.0), 100.0)]).expect("a colour");
        let angle = colour_angle(&c.rgb, &true_rgb);
        assert!(c.angle_sigma > 0.0);
        assert!(
            angle < 4.0 * c.angle_sigma + 0.01,
            "{angle} vs sigma {}",
            c.angle_sigma
        );
        // The crossing's samples were left out: 191 samples less the 2·(core + 6) around x = 100.
        assert!(c.samples < 191 - 15 && c.samples > 150, "{}", c.samples);
        // Too short a segment gives no colour.
        assert!(along_line(10.0, &[]).is_none());
    }

    #[test]
    fn grey_detection() {
        let mut img = RgbImage::from_pixel(4, 3, image::Rgb([7, 7, 7]));
        assert!(is_grey(&img));
        img.put_pixel(2, 1, image::Rgb([7, 8, 7]));
        assert!(!is_grey(&img));
    }
}
