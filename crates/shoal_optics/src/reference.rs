//! The reference renderer: a Monte Carlo photon tracer of the laser light in the water, slow and
//! exact in expectation, against which the fast renderer ([`crate::render`]) is checked.
//!
//! Photon packets leave each laser's outlet with its Gaussian waist (per-axis position spread
//! `w0/2`) and divergence (per-axis angular spread `θ/4`, θ the full 1/e² angle), so that the
//! unscattered packets reproduce the beam of [`crate::laser`] exactly. Free paths are drawn from
//! `c e^(−c s)` (analog attenuation); at each collision the packet's weight is multiplied by the
//! single-scattering albedo `b/c` (implicit capture) and a new direction is drawn from the phase
//! function ([`crate::phase`]: Henyey–Greenstein or Fournier–Forand). Packets below 10⁻³ of their
//! start weight play Russian roulette (survive with 1/10 at ten times the weight). A packet that
//! has not yet scattered ends at the fast renderer's beam length `ln(1/min_relative_power)/c` (the
//! fast renderer has no beam beyond it); a scattered packet is not cut by its path length (its
//! light still reaches the camera: with implicit capture its weight, not its path, carries the
//! losses) except by a safety cap of `ln(10²⁰)/c`, far beyond where roulette has ended it.
//!
//! Next-event (point) estimation toward the camera (e.g. Lux & Koblinger 1991, §5): at every
//! collision with weight `w` at `x`, range `l = |x|`, the camera receives the irradiance
//! `w (b/c) p(ψ) e^(−c l) / l²` from the direction of `x`, `cos ψ = u·(−x/l)` with `u` the packet's
//! direction; it lands in the pixel `x` projects to (after a Gaussian defocus jitter of
//! `defocus_sigma_px`), as radiance: irradiance divided by the pixel's solid angle
//! `cos³θ/(f_x f_y)`. The expectation of the image is the radiative-transfer solution for the
//! laser light (all orders of scattering, no veiling light, no hulls), for a pinhole camera.
//!
//! Variance reduction (directional biasing, as in lidar Monte Carlo codes): with a strongly forward
//! phase function the rare packets that happen to head for the camera carry next-event weights
//! `p(ψ ≈ 0)` thousands of times the typical `p(90°)`, and dominate the error of every halo
//! measurement. So at each collision the new direction is drawn, with probability `camera_bias`,
//! from a Henyey–Greenstein lobe of asymmetry `camera_bias_g` around the direction to the camera
//! instead of from the phase function around the packet's direction, and the packet's weight is
//! multiplied by `p / ((1 − ε) p + ε q)`, the ratio of the phase function to the mixture actually
//! sampled: the estimate stays unbiased whatever ε, only its variance changes. Collisions within `near_m` of the pinhole
//! do not contribute: the point estimator's variance diverges there (light scattered that close to
//! the camera is outside the scenes this renderer checks, whose beams pass metres away).
//!
//! Determinism: the photons of each laser are split over a fixed number of `streams`, each with its
//! own generator seeded from (seed, stream); streams run in parallel and are summed in order, so
//! the image depends on the seed and the stream count, never on the thread count. The spread of
//! the streams' images gives the standard error of any linear measurement of the image
//! ([`ReferenceImage::estimate`]).

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng, rngs::Xoshiro256PlusPlus};
use rayon::prelude::*;
use shoal_math::Camera;

use crate::phase::{PhaseFunction, sample_hg};
use crate::render::Scene;
use crate::sensor::normal_quantile;
use crate::water::henyey_greenstein;

/// Numerical controls of the reference renderer.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceOptions {
    /// Photon packets per laser (all streams together).
    pub photons_per_laser: u64,
    /// Independent streams (≥ 2): the unit of parallelism and of the error estimate.
    pub streams: u32,
    pub seed: u64,
    pub phase: PhaseFunction,
    /// Unscattered packets end where `e^(−c · path)` falls below this (the fast renderer's beam
    /// length).
    pub min_relative_power: f64,
    /// Nearest range that contributes, m.
    pub near_m: f64,
    /// Gaussian defocus of the camera, pixels.
    pub defocus_sigma_px: f64,
    /// Share ε of the scatterings whose direction is drawn toward the camera (0 = analog).
    pub camera_bias: f64,
    /// Henyey–Greenstein asymmetry of the lobe around the camera direction.
    pub camera_bias_g: f64,
}

impl Default for ReferenceOptions {
    fn default() -> Self {
        Self {
            photons_per_laser: 1_000_000,
            streams: 16,
            seed: 1,
            phase: PhaseFunction::HenyeyGreenstein { g: 0.92 },
            min_relative_power: 1e-4,
            near_m: 0.3,
            defocus_sigma_px: 0.6,
            camera_bias: 0.5,
            camera_bias_g: 0.97,
        }
    }
}

/// The reference image: one unbiased radiance image per stream, W m⁻² sr⁻¹ (not weighted by a
/// sensor response), row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceImage {
    pub width: u32,
    pub height: u32,
    pub streams: Vec<Vec<f64>>,
}

impl ReferenceImage {
    /// The mean radiance image over the streams.
    #[must_use]
    pub fn mean(&self) -> Vec<f64> {
        let n = self.streams.len().max(1) as f64;
        let mut out = vec![0.0; (self.width * self.height) as usize];
        for s in &self.streams {
            for (o, v) in out.iter_mut().zip(s) {
                *o += v / n;
            }
        }
        out
    }

    /// A measurement of the image (any function linear in it: a pixel, a profile bin, a sum over a
    /// region), as its mean over the streams and the standard error of that mean.
    pub fn estimate(&self, measure: impl Fn(&[f64]) -> f64) -> (f64, f64) {
        let v: Vec<f64> = self.streams.iter().map(|s| measure(s)).collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        if v.len() < 2 {
            return (mean, f64::INFINITY);
        }
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, (var / n).sqrt())
    }
}

/// One laser's beam, camera frame.
#[derive(Debug, Clone, Copy)]
struct Source {
    origin: Vector3<f64>,
    dir: Vector3<f64>,
    /// Two unit vectors across the beam.
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    sigma0: f64,
    sigma_theta: f64,
    power_w: f64,
    c: f64,
    b: f64,
}

fn orthonormal(d: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if d.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = d.cross(&a).normalize();
    let e2 = d.cross(&e1);
    (e1, e2)
}

fn normal(rng: &mut Xoshiro256PlusPlus) -> f64 {
    // Inverse-CDF of a 53-bit uniform strictly inside (0, 1).
    let u = ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    normal_quantile(u)
}

fn uniform(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// Render the reference image of a scene's laser light (hulls and veiling light are ignored).
#[must_use]
pub fn render_reference(scene: &Scene, camera: &Camera, opts: &ReferenceOptions) -> ReferenceImage {
    let (w, h) = (camera.width(), camera.height());
    let mut sources = Vec::new();
    for (pattern, camera_from_pattern) in &scene.patterns {
        let k = scene.water.coefficients(pattern.wavelength_nm);
        for laser in pattern.lasers() {
            if laser.power_w <= 0.0 {
                continue;
            }
            let l = laser.transformed(camera_from_pattern);
            let dir = l.ray.direction.into_inner();
            let (e1, e2) = orthonormal(&dir);
            sources.push(Source {
                origin: l.ray.origin.coords,
                dir,
                e1,
                e2,
                sigma0: 0.5 * l.waist_radius_m,
                sigma_theta: 0.25e-3 * l.divergence_mrad,
                power_w: l.power_w,
                c: k.attenuation_per_m,
                b: k.scattering_per_m,
            });
        }
    }
    let streams = opts.streams.max(2);
    let images: Vec<Vec<f64>> = (0..streams)
        .into_par_iter()
        .map(|k| {
            let mut img = vec![0.0; (w * h) as usize];
            for (li, src) in sources.iter().enumerate() {
                let key = opts.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    ^ (((li as u64) << 32) | u64::from(k)).wrapping_mul(0xD1B5_4A32_D192_ED03);
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(key);
                let n_total = opts.photons_per_laser.max(u64::from(streams));
                let base = n_total / u64::from(streams);
                let extra = u64::from(u64::from(k) < n_total % u64::from(streams));
                let n_here = base + extra;
                // Each stream is an unbiased estimate on its own: weight P / (N / streams).
                let w0 = src.power_w * f64::from(streams) / n_total as f64;
                for _ in 0..n_here {
                    trace(src, w0, camera, opts, &mut rng, &mut img);
                }
            }
            img
        })
        .collect();
    ReferenceImage {
        width: w,
        height: h,
        streams: images,
    }
}

fn trace(
    src: &Source,
    w0: f64,
    camera: &Camera,
    opts: &ReferenceOptions,
    rng: &mut Xoshiro256PlusPlus,
    img: &mut [f64],
) {
    if src.c <= 0.0 || src.b <= 0.0 {
        return;
    }
    let (x1, x2) = (normal(rng) * src.sigma0, normal(rng) * src.sigma0);
    let (t1, t2) = (normal(rng) * src.sigma_theta, normal(rng) * src.sigma_theta);
    let mut p = src.origin + src.e1 * x1 + src.e2 * x2;
    let mut u = (src.dir + src.e1 * t1 + src.e2 * t2).normalize();
    let mut weight = w0;
    let albedo = src.b / src.c;
    let beam_end = -opts.min_relative_power.ln() / src.c;
    let path_cap = 20.0 * std::f64::consts::LN_10 / src.c;
    let mut scattered = false;
    let mut path = 0.0;
    let k = camera.intrinsics;
    let inv_ff = 1.0 / (k.fx * k.fy);
    loop {
        let step = -(1.0 - uniform(rng)).ln() / src.c;
        path += step;
        if path > path_cap || (!scattered && path > beam_end) {
            return;
        }
        p += u * step;
        // Next-event estimate toward the camera.
        if p.z > opts.near_m {
            let l = p.norm();
            let to_cam = -p / l;
            let cos_psi = u.dot(&to_cam);
            let e = weight * albedo * opts.phase.value(cos_psi) * (-src.c * l).exp() / (l * l);
            if let Some(q) = camera.project(&Point3::from(p)) {
                let (mut qx, mut qy) = (q.x, q.y);
                if opts.defocus_sigma_px > 0.0 {
                    qx += normal(rng) * opts.defocus_sigma_px;
                    qy += normal(rng) * opts.defocus_sigma_px;
                }
                let (ix, iy) = ((qx + 0.5).floor(), (qy + 0.5).floor());
                if ix >= 0.0
                    && iy >= 0.0
                    && ix < f64::from(camera.width())
                    && iy < f64::from(camera.height())
                {
                    let xn = p.x / p.z;
                    let yn = p.y / p.z;
                    let cos2 = 1.0 / (1.0 + xn * xn + yn * yn);
                    let omega = inv_ff * cos2 * cos2.sqrt();
                    img[(iy as usize) * camera.width() as usize + ix as usize] += e / omega;
                }
            }
        }
        // Scatter (implicit capture).
        weight *= albedo;
        if weight < 1e-3 * w0 {
            if uniform(rng) < 0.1 {
                weight *= 10.0;
            } else {
                return;
            }
        }
        let eps = opts.camera_bias.clamp(0.0, 1.0);
        let to_cam = -p / p.norm().max(1e-12);
        let biased = eps > 0.0 && uniform(rng) < eps;
        let new_u = if biased {
            turn(
                &to_cam,
                sample_hg(opts.camera_bias_g, uniform(rng)),
                uniform(rng),
            )
        } else {
            turn(&u, opts.phase.sample_cos(uniform(rng)), uniform(rng))
        };
        if eps > 0.0 {
            let pf = opts.phase.value(u.dot(&new_u));
            let q = henyey_greenstein(opts.camera_bias_g, to_cam.dot(&new_u));
            weight *= pf / ((1.0 - eps) * pf + eps * q);
        }
        u = new_u;
        scattered = true;
    }
}

/// The unit vector at polar angle `acos(cos_t)` from `axis` and azimuth `2π xi`.
fn turn(axis: &Vector3<f64>, cos_t: f64, xi: f64) -> Vector3<f64> {
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = 2.0 * std::f64::consts::PI * xi;
    let (a, b) = orthonormal(axis);
    (axis * cos_t + (a * phi.cos() + b * phi.sin()) * sin_t).normalize()
}
