//! Sub-pixel beam lines on the intensity ridge. Around each coarse line the full-resolution image
//! is cut into cross-sections one pixel apart along the line's major axis (columns for a
//! near-horizontal line, rows otherwise). In each section the matched signal (excess colour along
//! the target's signature, over a local baseline: a straight line through the means of the
//! section's two outer flanks, so that a background sloping across the beam — the tail of a
//! neighbouring beam near a crossing, a veiling or vignetting gradient — does not pull the
//! centroid) gives the
//! ridge centroid, the integrated signal `S` and the width. Sections whose summed colour is not
//! the target's, that are too faint, or that come close to another beam (crossings would bias the
//! centroid) are skipped; so are clipped sections (a core pixel saturated) when they are the
//! minority and enough others remain, since a flat top carries the heaviest weight and no noise. The centroids are fitted by weighted total least squares (weights `S²`,
//! the centroid's inverse variance up to a constant) with Huber then Tukey reweighting on the
//! residuals, recentring the sections on the fit between passes. The line's covariance of
//! (angle of the normal, distance) is `s² (JᵀWJ)⁻¹` with `s²` the weighted residual variance.
//!
//! That covariance weights the line in the pose refinement. As the line's *error* it is too
//! small in two ways, and [`BeamLine::uncertainty`] adds both (the fit, its weights and so the
//! line and the pose do not change):
//!
//! - **Correlated sections.** The covariance treats the sections as independent. A systematic
//!   error that drifts slowly along the beam (a faint beam of another colour crossing at a small
//!   angle, the glow near a wing-light crossing, a ridge narrower than a pixel whose sub-pixel
//!   phase changes slowly along a line close to a pixel axis) makes neighbouring residuals
//!   alike, and `n` such residuals tell less than `n` independent ones.
//!   [`BeamLine::correlation_factor`] measures how much less by batch means (Flegal & Jones
//!   2010, the standard error of a mean of correlated samples): the whitened residuals, in their
//!   order along the line, are summed in consecutive batches of `b = ⌊√n⌋`; with independent
//!   residuals each batch sum has variance `b s²`, and the mean of `(batch sum)² / (b s²)` is the
//!   factor (the integrated autocorrelation time, at least 1) by which the variance of the fitted
//!   line exceeds the covariance.
//! - **Oblique sections on a graded beam.** A section runs along a pixel axis, at an angle `θ` to
//!   the beam's normal. Where the beam's brightness changes along its length (attenuation, range,
//!   the phase function), by `κ` in log signal per pixel, the ridge seen in the section is
//!   brighter on one side, and its centroid sits off the axis by `κ w² sin θ cos θ` (`w` the
//!   second-moment width in the section; for a ridge `I(s) g(q)` the section at offset `o` sees
//!   `s = o sin θ`, `q = o cos θ`, so the centroid moves by `κ sin θ ⟨o²⟩` along the section,
//!   `cos θ` of that across the beam). With `κ` nearly constant this offsets the whole line
//!   alike, which the residuals cannot show: [`BeamLine::gradient_bias_px`], added as an
//!   uncertainty of `d`.
//! - **Sampling phase.** A ridge only a few tenths of a pixel wide (of the colour channels'
//!   pitch: every second pixel on a Bayer mosaic) is sampled too coarsely for its centroid to be
//!   unbiased: the centroid follows the sub-pixel phase of the samples (the first harmonic of the
//!   Poisson sum of a sampled Gaussian). A line close to a pixel axis keeps nearly one phase along
//!   its length, and the offset is common to the whole line; `sampling_bias` bounds its RMS, and
//!   it is added in quadrature to the gradient term.

use image::RgbImage;
use nalgebra::{Matrix2, Vector2};

use super::coarse::CoarseLine;
use super::colour::Matched;

/// Parameters of the ridge refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RidgeParams {
    /// Half-width of the first pass window, pixels, on top of the coarse line's uncertainty.
    pub first_half_width: f64,
    /// Smallest and largest half-width of the later passes.
    pub min_half_width: f64,
    pub max_half_width: f64,
    /// Window half-width in beam sigmas for the later passes.
    pub width_sigmas: f64,
    /// Outer (baseline) samples on each side.
    pub baseline_samples: usize,
    /// Baseline of a section: a straight line through the means of its two flanks (`true`), which
    /// removes a background that changes across the beam (the tail of a neighbouring beam near a
    /// crossing, a veiling gradient), or their common mean (`false`).
    pub linear_baseline: bool,
    /// Sampling pitch assumed for a colour image's channels, pixels: a Bayer mosaic samples each
    /// colour every second pixel, whatever the demosaicking made of it afterwards. Grey images
    /// use 1. Sets the sampling-phase bias of narrow ridges ([`sampling_bias`]).
    pub colour_sampling_pitch_px: f64,
    /// Sections with a core pixel at or above this level (DN, any channel) are clipped: their
    /// flat top has no noise left to show in the residuals, while their large signal would give
    /// them the heaviest weights. They are left out when they are the minority and at least
    /// `min_sections` unclipped ones remain (a beam saturated along most of its length keeps
    /// them all: what is unclipped there is the edge of compression ringing). Above 255 keeps
    /// every section.
    pub saturation_dn: f32,
    /// Section acceptance: integrated signal above this many noise sigmas of the window sum.
    pub min_section_sigma: f64,
    /// Extra clearance kept from other beams, pixels.
    pub clearance_px: f64,
    /// Fewest accepted sections making a line.
    pub min_sections: usize,
    /// Refinement passes.
    pub passes: usize,
    /// Tukey biweight tuning constant, robust sigmas.
    pub tukey_c: f64,
    /// Floor on the residual sigma used for reweighting, pixels.
    pub min_residual_sigma: f64,
    /// Sections set the line's extent only if their signal is at least this fraction of the
    /// median section signal.
    pub extent_fraction: f64,
    /// Sections further apart than this along the line start a new run, pixels; runs shorter
    /// than `extent_min_run` sections (or a tenth of the sections) do not count for the extent.
    pub extent_gap_px: f64,
    pub extent_min_run: usize,
}

impl Default for RidgeParams {
    fn default() -> Self {
        Self {
            first_half_width: 4.0,
            min_half_width: 2.0,
            max_half_width: 14.0,
            width_sigmas: 3.0,
            baseline_samples: 3,
            linear_baseline: true,
            colour_sampling_pitch_px: 2.0,
            saturation_dn: 250.0,
            min_section_sigma: 4.0,
            clearance_px: 3.0,
            min_sections: 12,
            passes: 3,
            tukey_c: 4.685,
            min_residual_sigma: 0.02,
            extent_fraction: 0.2,
            extent_gap_px: 12.0,
            extent_min_run: 5,
        }
    }
}

/// A refined beam line in (undistorted) pixel coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamLine {
    /// Unit normal `(cos φ, sin φ)` and distance: the line is `n · p = d`.
    pub normal: Vector2<f64>,
    pub d: f64,
    /// Covariance of `(φ, d)` from the scatter of the sections, treating them as independent
    /// (the inverse weights of the line in the pose refinement).
    pub covariance: Matrix2<f64>,
    /// Covariance of `(φ, d)` as the line's error (see the module doc):
    /// `covariance × correlation_factor`, plus `gradient_bias_px²` on `d`.
    pub uncertainty: Matrix2<f64>,
    /// Integrated autocorrelation time of the whitened centroid residuals along the line, ≥ 1.
    pub correlation_factor: f64,
    /// Size of the offset of the whole line from the beam's axis that the beam's brightness
    /// gradient causes in sections cut along a pixel axis, combined (in quadrature) with the
    /// sampling-phase offset of a narrow ridge ([`sampling_bias`]), pixels.
    pub gradient_bias_px: f64,
    /// End points of the supported part (on the line).
    pub a: Vector2<f64>,
    pub b: Vector2<f64>,
    /// Median integrated cross-section signal (matched DN × px): the beam's brightness.
    pub brightness: f64,
    /// Median peak signal over the pixel noise sigma.
    pub peak_snr: f64,
    /// Median second-moment width (sigma) of the ridge, pixels.
    pub width_px: f64,
    /// Sections used, and RMS of their centroid residuals (pixels).
    pub sections: usize,
    pub rms_px: f64,
}

impl BeamLine {
    /// Unit direction along the line (normal rotated by +90°).
    #[must_use]
    pub fn direction(&self) -> Vector2<f64> {
        Vector2::new(-self.normal.y, self.normal.x)
    }

    /// Signed distance of `p` from the line.
    #[must_use]
    pub fn distance(&self, p: Vector2<f64>) -> f64 {
        self.normal.dot(&p) - self.d
    }

    /// Angle of the normal, radians.
    #[must_use]
    pub fn phi(&self) -> f64 {
        self.normal.y.atan2(self.normal.x)
    }

    /// Along-line coordinate of `p`.
    #[must_use]
    pub fn along(&self, p: Vector2<f64>) -> f64 {
        self.direction().dot(&p)
    }

    /// Length of the supported part.
    #[must_use]
    pub fn length(&self) -> f64 {
        (self.b - self.a).norm()
    }

    /// The same line turned by `dphi` (radians) and moved by `dd` (pixels) in `(φ, d)`, its end
    /// points keeping their along-line coordinates (for derivatives with respect to the line).
    #[must_use]
    pub fn perturbed(&self, dphi: f64, dd: f64) -> Self {
        let (ta, tb) = (self.along(self.a), self.along(self.b));
        let phi = self.phi() + dphi;
        let normal = Vector2::new(phi.cos(), phi.sin());
        let d = self.d + dd;
        let dir = Vector2::new(-normal.y, normal.x);
        Self {
            normal,
            d,
            a: normal * d + dir * ta,
            b: normal * d + dir * tb,
            ..*self
        }
    }
}

struct Section {
    p: Vector2<f64>,
    weight: f64,
    signal: f64,
    peak: f64,
    width: f64,
    /// Sample variance of the matched signal over the section's baseline samples.
    baseline_var: f64,
    /// Window length, pixels.
    window: f64,
    /// A pixel of the section's core reaches `RidgeParams::saturation_dn`.
    clipped: bool,
}

/// A line under refinement: point, unit direction, extent.
#[derive(Clone, Copy)]
struct Current {
    point: Vector2<f64>,
    dir: Vector2<f64>,
    t0: f64,
    t1: f64,
}

/// Whether `p` is too close to `other` to give an unbiased section of the line along `dir`.
/// Lines within `PARALLEL_SIN` of parallel are not crossings (they are duplicates of the same
/// beam, or beams converging far away, which the robust fit handles) and never exclude.
fn line_keepout(other: &CoarseLine, dir: Vector2<f64>, p: Vector2<f64>, clearance: f64) -> bool {
    const PARALLEL_SIN: f64 = 0.08;
    if (dir.x * other.dir[1] - dir.y * other.dir[0]).abs() < PARALLEL_SIN {
        return false;
    }
    let (t, n) = other.coords([p.x, p.y]);
    t >= other.t0 - clearance && t <= other.t1 + clearance && n.abs() < clearance
}

/// Refine one coarse line; `others` are the other coarse lines (sections near them are skipped).
#[must_use]
pub fn refine(
    image: &RgbImage,
    matched: &Matched,
    pixel_sigma: f32,
    coarse: &CoarseLine,
    others: &[CoarseLine],
    block: f64,
    params: &RidgeParams,
) -> Option<BeamLine> {
    let (w, h) = image.dimensions();
    let raw = image.as_raw();
    let stride = w as usize * 3;
    let mut cur = Current {
        point: Vector2::new(coarse.point[0], coarse.point[1]),
        dir: Vector2::new(coarse.dir[0], coarse.dir[1]),
        t0: coarse.t0,
        t1: coarse.t1,
    };
    let mut half = params.first_half_width + 1.5 * block;
    let mut result = None;
    for pass in 0..params.passes.max(1) {
        let r = half.round().max(1.0) as i64;
        let nb = params.baseline_samples.max(1) as i64;
        let horizontal = cur.dir.x.abs() >= cur.dir.y.abs();
        // Walk the major axis.
        let pa = cur.point + cur.dir * cur.t0;
        let pb = cur.point + cur.dir * cur.t1;
        let (m0, m1, limit_major, limit_minor) = if horizontal {
            (pa.x.min(pb.x), pa.x.max(pb.x), w as i64, h as i64)
        } else {
            (pa.y.min(pb.y), pa.y.max(pb.y), h as i64, w as i64)
        };
        let m0 = (m0.floor() as i64).max(0);
        let m1 = (m1.ceil() as i64).min(limit_major - 1);
        let clearance_base = params.clearance_px + half;
        let mut sections = Vec::new();
        let mut values = Vec::with_capacity((2 * (r + nb) + 1) as usize);
        for m in m0..=m1 {
            // Minor coordinate of the current line at this major coordinate.
            let centre = if horizontal {
                cur.point.y + (m as f64 - cur.point.x) * cur.dir.y / cur.dir.x
            } else {
                cur.point.x + (m as f64 - cur.point.y) * cur.dir.x / cur.dir.y
            };
            if !centre.is_finite() {
                continue;
            }
            let c0 = centre.round() as i64;
            let lo = c0 - r - nb;
            let hi = c0 + r + nb;
            if lo < 0 || hi >= limit_minor {
                continue;
            }
            let centre_pt = if horizontal {
                Vector2::new(m as f64, centre)
            } else {
                Vector2::new(centre, m as f64)
            };
            if others
                .iter()
                .any(|o| line_keepout(o, cur.dir, centre_pt, clearance_base + 2.0 * block))
            {
                continue;
            }
            values.clear();
            for k in lo..=hi {
                let (x, y) = if horizontal { (m, k) } else { (k, m) };
                let i = y as usize * stride + x as usize * 3;
                values.push([
                    f32::from(raw[i]),
                    f32::from(raw[i + 1]),
                    f32::from(raw[i + 2]),
                ]);
            }
            let nbu = nb as usize;
            let flank_sum = |flank: &[[f32; 3]]| {
                let mut sum = [0f32; 3];
                for v in flank {
                    for c in 0..3 {
                        sum[c] += v[c];
                    }
                }
                sum
            };
            let left = flank_sum(&values[..nbu]);
            let right = flank_sum(&values[values.len() - nbu..]);
            // Per-pixel slope across the section (right flank mean minus left flank mean over
            // the distance between the flanks' centres), when the baseline is linear.
            let slope: [f32; 3] = if params.linear_baseline {
                let span = (2 * r + nb + 1) as f32;
                std::array::from_fn(|c| (right[c] - left[c]) / nbu as f32 / span)
            } else {
                [0.0; 3]
            };
            let mut base: [f32; 3] = std::array::from_fn(|c| left[c] + right[c]);
            let inv = 1.0 / (2 * nbu) as f32;
            // The flanks' matched values (walked twice rather than stored: no allocation per
            // section).
            let outer = || {
                values[..nbu]
                    .iter()
                    .chain(&values[values.len() - nbu..])
                    .map(|v| f64::from(matched.along(*v)))
            };
            let n_outer = (2 * nbu) as f64;
            let outer_mean = outer().sum::<f64>() / n_outer;
            let baseline_var =
                outer().map(|v| (v - outer_mean).powi(2)).sum::<f64>() / (n_outer - 1.0).max(1.0);
            base = base.map(|b| b * inv);
            let mut sum_c = [0f32; 3];
            let (mut s0, mut s1, mut s2, mut peak) = (0f64, 0f64, 0f64, f64::MIN);
            let mut clipped = false;
            for (j, v) in values[nbu..values.len() - nbu].iter().enumerate() {
                clipped |= v.iter().any(|&c| c >= params.saturation_dn);
                let x = (j as i64 - r) as f32;
                let c = [
                    v[0] - base[0] - slope[0] * x,
                    v[1] - base[1] - slope[1] * x,
                    v[2] - base[2] - slope[2] * x,
                ];
                for k in 0..3 {
                    sum_c[k] += c[k];
                }
                let a = f64::from(matched.along(c));
                let o = (c0 - r + j as i64) as f64 - centre;
                s0 += a;
                s1 += a * o;
                s2 += a * o * o;
                peak = peak.max(a);
            }
            let noise = f64::from(pixel_sigma) * ((2 * r + 1) as f64).sqrt();
            if s0 <= params.min_section_sigma * noise || !matched.accepts(sum_c) {
                continue;
            }
            let oc = s1 / s0;
            if oc.abs() > r as f64 {
                continue;
            }
            let width = (s2 / s0 - oc * oc).max(0.0).sqrt();
            let p = if horizontal {
                Vector2::new(m as f64, centre + oc)
            } else {
                Vector2::new(centre + oc, m as f64)
            };
            sections.push(Section {
                p,
                weight: s0 * s0,
                signal: s0,
                peak,
                width,
                baseline_var,
                window: (2 * r + 1) as f64,
                clipped,
            });
        }
        // The noise next to this beam (shot noise grows with the veiling and glow around it,
        // and a global estimate can be too low on dark, quantised frames): the mean baseline
        // variance of the sections, without its top decile. Sections too faint for it go.
        let local_sigma = {
            let mut v: Vec<f64> = sections.iter().map(|s| s.baseline_var).collect();
            v.sort_by(f64::total_cmp);
            let keep = (v.len() * 9 / 10).max(1).min(v.len());
            let mean = v[..keep].iter().sum::<f64>() / keep.max(1) as f64;
            mean.sqrt().max(f64::from(pixel_sigma))
        };
        sections.retain(|s| s.signal > params.min_section_sigma * local_sigma * s.window.sqrt());
        let unclipped = sections.iter().filter(|s| !s.clipped).count();
        if unclipped >= params.min_sections && 2 * unclipped > sections.len() {
            sections.retain(|s| !s.clipped);
        }
        if sections.len() < params.min_sections {
            return result;
        }
        let fit = robust_fit(&sections, params)?;
        // Next pass: recentre, narrow the window to the beam's width, trim the extent to the
        // supported sections.
        let mut widths: Vec<f64> = sections.iter().map(|s| s.width).collect();
        let width = median(&mut widths);
        let dir = fit.direction();
        // Extent from the sections carrying a real part of the beam's signal (faint sections
        // far along the line, e.g. glow near the noise floor, do not extend it).
        let mut kept_signal: Vec<f64> = fit.kept.iter().map(|&i| sections[i].signal).collect();
        let strong = params.extent_fraction * median(&mut kept_signal);
        let mut ts: Vec<f64> = fit
            .kept
            .iter()
            .filter(|&&i| sections[i].signal >= strong)
            .map(|&i| dir.dot(&sections[i].p))
            .collect();
        // Runs of sections no more than `extent_gap_px` apart; isolated sections (noise that
        // happened to pass) are not part of the extent.
        ts.sort_by(f64::total_cmp);
        let min_run = (ts.len() / 10).max(params.extent_min_run);
        let (mut tmin, mut tmax) = (f64::MAX, f64::MIN);
        let mut start = 0;
        for i in 1..=ts.len() {
            if i == ts.len() || ts[i] - ts[i - 1] > params.extent_gap_px {
                if i - start >= min_run {
                    tmin = tmin.min(ts[start]);
                    tmax = tmax.max(ts[i - 1]);
                }
                start = i;
            }
        }
        if tmin > tmax {
            return result;
        }
        let foot = fit.normal * fit.d;
        cur = Current {
            point: foot,
            dir,
            t0: tmin - 2.0 * block,
            t1: tmax + 2.0 * block,
        };
        let pitch = if matched.use_colour {
            params.colour_sampling_pitch_px
        } else {
            1.0
        };
        let lock = sampling_bias(width, dir, tmax - tmin, pitch);
        let gradient_bias_px = gradient_bias(&sections, &fit.kept, dir, width).hypot(lock);
        let mut signals: Vec<f64> = fit.kept.iter().map(|&i| sections[i].signal).collect();
        let mut snrs: Vec<f64> = fit
            .kept
            .iter()
            .map(|&i| sections[i].peak / local_sigma)
            .collect();
        result = Some(BeamLine {
            normal: fit.normal,
            d: fit.d,
            covariance: fit.covariance,
            uncertainty: fit.covariance * fit.correlation_factor
                + Matrix2::new(0.0, 0.0, 0.0, gradient_bias_px * gradient_bias_px),
            correlation_factor: fit.correlation_factor,
            gradient_bias_px,
            a: foot + dir * tmin,
            b: foot + dir * tmax,
            brightness: median(&mut signals),
            peak_snr: median(&mut snrs),
            width_px: width,
            sections: fit.kept.len(),
            rms_px: fit.rms,
        });
        if pass + 1 < params.passes {
            half =
                (params.width_sigmas * width).clamp(params.min_half_width, params.max_half_width);
        }
    }
    result
}

/// RMS offset of a whole line that the sampling phase of a narrow ridge leaves, pixels. The
/// centroid of a Gaussian ridge of sigma `w` sampled every `p` pixels at sub-pixel phase `δ` is
/// off by `4π p (w/p)² e^{−2π² (w/p)²} sin(2π δ / p)` (first harmonic of the Poisson sum; point
/// samples, which bounds pixel-integrated ones). Along a line the phase moves by
/// `length · sin α / p` cycles (`α` the angle to the nearer pixel axis); the offsets of its
/// sections average to a `sinc` of that, and what is left is common to the whole line, so the
/// residuals cannot show it.
fn sampling_bias(width: f64, dir: Vector2<f64>, length: f64, pitch: f64) -> f64 {
    use std::f64::consts::PI;
    let q = (width / pitch).powi(2);
    let amplitude = 4.0 * PI * pitch * q * (-2.0 * PI * PI * q).exp();
    let cycles = length.max(0.0) * dir.x.abs().min(dir.y.abs()) / pitch;
    let average = if cycles < 1e-9 {
        1.0
    } else {
        ((PI * cycles).sin() / (PI * cycles)).abs()
    };
    amplitude * average / 2f64.sqrt()
}

/// The offset of the centroids from the beam's axis that a brightness gradient along the beam
/// causes in sections cut along a pixel axis rather than across the beam (see the module doc):
/// `|κ| w² |sin θ cos θ|`, with `κ` the slope of the log section signal along the line (per
/// pixel, signal-weighted least squares over the kept sections), `w` the ridge's second-moment
/// width in the section and `θ` the angle between the line and the section's normal axis
/// (`sin θ cos θ = dir_x dir_y` for the unit direction).
fn gradient_bias(sections: &[Section], kept: &[usize], dir: Vector2<f64>, width: f64) -> f64 {
    let (mut sw, mut st, mut sy) = (0.0, 0.0, 0.0);
    for &i in kept {
        let s = &sections[i];
        if s.signal > 0.0 {
            sw += s.weight;
            st += s.weight * dir.dot(&s.p);
            sy += s.weight * s.signal.ln();
        }
    }
    if !(sw > 0.0) {
        return 0.0;
    }
    let (tm, ym) = (st / sw, sy / sw);
    let (mut stt, mut sty) = (0.0, 0.0);
    for &i in kept {
        let s = &sections[i];
        if s.signal > 0.0 {
            let dt = dir.dot(&s.p) - tm;
            stt += s.weight * dt * dt;
            sty += s.weight * dt * (s.signal.ln() - ym);
        }
    }
    let kappa = if stt > 0.0 { sty / stt } else { 0.0 };
    let b = kappa.abs() * width * width * (dir.x * dir.y).abs();
    if b.is_finite() { b } else { 0.0 }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

struct Fit {
    normal: Vector2<f64>,
    d: f64,
    covariance: Matrix2<f64>,
    correlation_factor: f64,
    kept: Vec<usize>,
    rms: f64,
}

/// Batch-means estimate of the integrated autocorrelation time of residuals `u` (whitened, in
/// their order along the line) whose independent-sample variance is `s2` (see the module doc).
/// The fit has taken two parameters out of the residuals, so the sum of the squared batch
/// statistics is divided by the number of batches less two. At least 1.
fn correlation_factor(u: &[f64], s2: f64) -> f64 {
    let n = u.len();
    let b = (n as f64).sqrt().floor().max(1.0) as usize;
    let batches = n / b;
    if batches < 4 || !(s2 > 0.0) {
        return 1.0;
    }
    // Batches centred on the run of residuals: the n − b·batches left over are split between
    // the two ends.
    let skip = (n - b * batches) / 2;
    let sum: f64 = u[skip..skip + b * batches]
        .chunks_exact(b)
        .map(|c| c.iter().sum::<f64>().powi(2) / (b as f64 * s2))
        .sum();
    let tau = sum / (batches - 2) as f64;
    if tau.is_finite() { tau.max(1.0) } else { 1.0 }
}

impl Fit {
    fn direction(&self) -> Vector2<f64> {
        Vector2::new(-self.normal.y, self.normal.x)
    }
}

/// Weighted TLS with Huber (first iteration) then Tukey reweighting.
fn robust_fit(sections: &[Section], params: &RidgeParams) -> Option<Fit> {
    let n = sections.len();
    let mut robust = vec![1.0f64; n];
    let mut fit: Option<Fit> = None;
    for iter in 0..6 {
        let weights: Vec<f64> = sections
            .iter()
            .zip(&robust)
            .map(|(s, r)| s.weight * r)
            .collect();
        let sw: f64 = weights.iter().sum();
        if !(sw > 0.0) {
            return fit;
        }
        let c = sections
            .iter()
            .zip(&weights)
            .fold(Vector2::zeros(), |acc, (s, w)| acc + s.p * *w)
            / sw;
        let mut scatter = Matrix2::zeros();
        for (s, w) in sections.iter().zip(&weights) {
            let d = s.p - c;
            scatter += d * d.transpose() * *w;
        }
        let angle = 0.5 * (2.0 * scatter[(0, 1)]).atan2(scatter[(0, 0)] - scatter[(1, 1)]);
        let dir = Vector2::new(angle.cos(), angle.sin());
        let normal = Vector2::new(-dir.y, dir.x);
        let d0 = normal.dot(&c);
        let residuals: Vec<f64> = sections.iter().map(|s| normal.dot(&s.p) - d0).collect();
        let mut abs: Vec<f64> = residuals.iter().map(|r| r.abs()).collect();
        let sigma = (1.4826 * median(&mut abs)).max(params.min_residual_sigma);
        // Covariance about the centroid: parameters (φ, d0) with n = (cos φ, sin φ), residual
        // r = n·p − d, so J_i = [n'·(p − c), −1] with n' = ∂n/∂φ = (−sin φ, cos φ).
        let nprime = Vector2::new(-normal.y, normal.x);
        let (mut jtj, mut rss, mut wsum, mut kept) = (Matrix2::zeros(), 0.0, 0.0, Vec::new());
        for (i, (s, w)) in sections.iter().zip(&weights).enumerate() {
            if *w <= 0.0 {
                continue;
            }
            let t = nprime.dot(&(s.p - c));
            let j = Vector2::new(t, -1.0);
            jtj += j * j.transpose() * *w;
            rss += w * residuals[i] * residuals[i];
            wsum += w;
            kept.push(i);
        }
        let m = kept.len();
        if m < params.min_sections {
            return fit;
        }
        let s2 = rss / (m as f64 - 2.0).max(1.0);
        // Whitened residuals of the kept sections in their order along the line (sections are
        // made walking the line's major axis, so their index order is the along-line order).
        let u: Vec<f64> = kept
            .iter()
            .map(|&i| weights[i].sqrt() * residuals[i])
            .collect();
        let tau = correlation_factor(&u, s2);
        let cov0 = jtj.try_inverse()? * s2;
        // Move d from the centroid to the origin: d = d0 + n(φ)·c, ∂d/∂φ = n'·c.
        let tr = Matrix2::new(1.0, 0.0, nprime.dot(&c), 1.0);
        let covariance = tr * cov0 * tr.transpose();
        let rms = (rss / wsum).sqrt();
        // Canonical sign: d ≥ 0.
        let (normal, d, covariance) = if d0 < 0.0 {
            // φ → φ + π, d → −d: the cross term changes sign.
            let mut c = covariance;
            c[(0, 1)] = -c[(0, 1)];
            c[(1, 0)] = -c[(1, 0)];
            (-normal, -d0, c)
        } else {
            (normal, d0, covariance)
        };
        fit = Some(Fit {
            normal,
            d,
            covariance,
            correlation_factor: tau,
            kept,
            rms,
        });
        // Reweight for the next iteration.
        for (r, res) in robust.iter_mut().zip(&residuals) {
            let u = res / sigma;
            *r = if iter == 0 {
                let k = 1.345;
                if u.abs() <= k { 1.0 } else { k / u.abs() }
            } else {
                let v = u / params.tukey_c;
                if v.abs() < 1.0 {
                    (1.0 - v * v).powi(2)
                } else {
                    0.0
                }
            };
        }
    }
    fit
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sampling-phase bias against a direct computation: the centroid of a Gaussian ridge
    /// point-sampled every `p` pixels, over all sub-pixel phases, for a line along a pixel axis
    /// (no averaging along it). The formula is the first harmonic only, so it agrees where the
    /// higher ones are negligible (w/p ≥ 0.3).
    #[test]
    fn sampling_bias_matches_direct_centroids() {
        for pitch in [1.0, 2.0] {
            for ratio in [0.3, 0.4, 0.5] {
                let w: f64 = ratio * pitch;
                let phases = 400;
                let mut sum2 = 0.0;
                for k in 0..phases {
                    let delta = pitch * f64::from(k) / f64::from(phases);
                    let (mut s0, mut s1) = (0.0, 0.0);
                    for j in -40..=40 {
                        let x = f64::from(j) * pitch - delta;
                        let v = (-0.5 * (x / w).powi(2)).exp();
                        s0 += v;
                        s1 += v * x;
                    }
                    sum2 += (s1 / s0).powi(2);
                }
                let rms = (sum2 / f64::from(phases)).sqrt();
                let model = sampling_bias(w, Vector2::new(1.0, 0.0), 300.0, pitch);
                assert!(
                    (model / rms - 1.0).abs() < 0.1,
                    "p {pitch} w {w}: {model} vs {rms}"
                );
            }
        }
        // A tilted line sweeps the phase and averages the offset away; a wide ridge has none.
        let tilted = sampling_bias(0.6, Vector2::new(0.8, 0.6), 301.0, 2.0);
        assert!(tilted < 0.01 * sampling_bias(0.6, Vector2::new(1.0, 0.0), 300.0, 2.0));
        assert!(sampling_bias(2.0, Vector2::new(1.0, 0.0), 300.0, 1.0) < 1e-30);
    }

    /// A Gaussian ridge of known line gives back that line to a small fraction of a pixel, with
    /// a covariance whose scale matches the actual error.
    #[test]
    fn recovers_a_gaussian_ridge() {
        let (w, h) = (400u32, 300u32);
        let phi: f64 = 1.3;
        let n = Vector2::new(phi.cos(), phi.sin());
        let d = 180.0;
        let mut img = RgbImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let dist = n.dot(&Vector2::new(f64::from(x), f64::from(y))) - d;
                let v = 10.0 + 120.0 * (-0.5 * dist * dist / 1.5).exp();
                let v = v.round() as u8;
                img.put_pixel(x, y, image::Rgb([v, v, v]));
            }
        }
        let dir = [-n.y, n.x];
        // A coarse line off by 2 px and 1°.
        let p0 = n * (d + 2.0);
        let rot = 1f64.to_radians();
        let cdir = [
            dir[0] * rot.cos() - dir[1] * rot.sin(),
            dir[0] * rot.sin() + dir[1] * rot.cos(),
        ];
        let coarse = CoarseLine {
            point: [p0.x, p0.y],
            dir: cdir,
            t0: -150.0,
            t1: 150.0,
            votes: 50,
        };
        let m = Matched::new([1.0, 1.0, 1.0], false, 1.0);
        let line = refine(&img, &m, 1.0, &coarse, &[], 4.0, &RidgeParams::default()).unwrap();
        let sign = line.normal.dot(&n).signum();
        assert!((line.phi() - phi).abs() < 1e-3 || sign < 0.0);
        assert!((line.d * sign - d).abs() < 0.05, "d = {}", line.d);
        assert!(line.sections > 200);
        assert!(
            (line.width_px - 1.5f64.sqrt()).abs() < 0.3,
            "{}",
            line.width_px
        );
        // The covariance is tightest inside the supported segment: the along-line coordinate
        // where the normal-offset variance C_dd − 2t C_φd + t² C_φφ is least lies within it.
        let tc = line.covariance[(0, 1)] / line.covariance[(0, 0)];
        let (ta, tb) = (line.along(line.a), line.along(line.b));
        assert!(
            tc > ta.min(tb) && tc < ta.max(tb),
            "{tc} outside {ta}..{tb}"
        );
    }

    /// A graded ridge seen in oblique sections: the fitted line sits off the beam's axis by the
    /// predicted `κ w² sin θ cos θ`, and the uncertainty of `d` covers that offset.
    #[test]
    fn a_brightness_gradient_offsets_the_line_as_predicted() {
        let (w, h) = (500u32, 400u32);
        // Line at 30° to the x axis through the image centre, σ = 3 px across, brightness
        // e^{κ s} along it.
        let theta: f64 = 30f64.to_radians();
        let dir = Vector2::new(theta.cos(), theta.sin());
        let n = Vector2::new(-dir.y, dir.x);
        let centre = Vector2::new(250.0, 200.0);
        let (sigma, kappa) = (3.0, 0.006);
        let mut img = RgbImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let p = Vector2::new(f64::from(x), f64::from(y)) - centre;
                let (s, q) = (dir.dot(&p), n.dot(&p));
                let v = 10.0 + 70.0 * (kappa * s).exp() * (-0.5 * q * q / (sigma * sigma)).exp();
                let v = v.round().min(255.0) as u8;
                img.put_pixel(x, y, image::Rgb([v, v, v]));
            }
        }
        let coarse = CoarseLine {
            point: [centre.x + n.x, centre.y + n.y],
            dir: [dir.x, dir.y],
            t0: -190.0,
            t1: 190.0,
            votes: 50,
        };
        let m = Matched::new([1.0, 1.0, 1.0], false, 1.0);
        let line = refine(&img, &m, 1.0, &coarse, &[], 4.0, &RidgeParams::default()).unwrap();
        let offset = line.distance(centre);
        // Width in the (vertical) section: σ / cos θ; predicted offset κ w² sin θ cos θ.
        let predicted = kappa * (sigma / theta.cos()).powi(2) * theta.sin() * theta.cos();
        eprintln!(
            "offset {offset:.4} px, predicted {predicted:.4} px, estimated {:.4} px",
            line.gradient_bias_px
        );
        assert!(
            (line.gradient_bias_px - predicted).abs() < 0.2 * predicted,
            "estimated bias {} px, predicted {predicted} px",
            line.gradient_bias_px
        );
        assert!(
            (offset.abs() - predicted).abs() < 0.3 * predicted,
            "line off the axis by {offset} px, predicted {predicted} px"
        );
        // The offset is within two sigma of the line's uncertainty at the centre (and well
        // outside that of its section covariance).
        let g = nalgebra::RowVector2::new(-line.along(centre), 1.0);
        let sigma_u = (g * line.uncertainty * g.transpose())[(0, 0)].sqrt();
        let sigma_c = (g * line.covariance * g.transpose())[(0, 0)].sqrt();
        assert!(
            offset.abs() < 2.0 * sigma_u && offset.abs() > 3.0 * sigma_c,
            "offset {offset} px, σ {sigma_u} px (sections alone {sigma_c} px)"
        );
    }

    /// Batch means: about 1 for independent residuals, `(1 + ρ)/(1 − ρ)` for AR(1) ones.
    #[test]
    fn correlation_factor_of_white_and_correlated_residuals() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(3);
        let mut gauss = || {
            // Box–Muller.
            let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random::<f64>());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let n = 40_000;
        let white: Vec<f64> = (0..n).map(|_| gauss()).collect();
        let tau = correlation_factor(&white, 1.0);
        assert!(tau < 1.3, "white: {tau}");
        let rho: f64 = 0.8;
        let mut x = 0.0;
        let ar: Vec<f64> = (0..n)
            .map(|_| {
                x = rho * x + (1.0 - rho * rho).sqrt() * gauss();
                x
            })
            .collect();
        let expected = (1.0 + rho) / (1.0 - rho);
        let tau = correlation_factor(&ar, 1.0);
        assert!(
            (tau - expected).abs() < 0.25 * expected,
            "AR(1): {tau}, expected {expected}"
        );
    }
}
