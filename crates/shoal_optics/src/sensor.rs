//! The camera sensor: spectral response of the R, G, B channels to a laser line (via
//! [`SpectralResponse`]), exposure (automatic: the brightest pixel near 80 % of full scale, or a
//! fixed full-scale radiance), vignetting (cos⁴ law or a radial polynomial), defocus blur (a
//! Gaussian PSF), photon shot noise (Poisson, in its Gaussian approximation `σ² = N_e`), read
//! noise, and 8-bit quantisation (EMVA 1288's linear camera model).
//!
//! Noise is seeded per (seed, row) with `Xoshiro256PlusPlus`, so the image depends on the seed
//! only, never on the thread count (each 64-column block of each row has its own generator, so a
//! region of interest reproduces the full frame's noise). Standard normal deviates come from a
//! table of the normal quantile function at 65536 equally likely levels, indexed by 16 random
//! bits (4 deviates per `u64`): the distribution is exact to one part in 65536 and tails reach
//! 4.3 σ; 8-bit quantisation makes the difference invisible, and it keeps whole-frame noise to a
//! few nanoseconds per pixel.

use std::sync::OnceLock;

use image::RgbImage;
use rand::{Rng, SeedableRng, rngs::Xoshiro256PlusPlus};
use rayon::prelude::*;
use shoal_math::{Camera, SpectralResponse};

use crate::rows::{Roi, Row};

/// Errors in sensor parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorError {
    #[error("{name} = {value} must be finite and > 0")]
    NotPositive { name: &'static str, value: f64 },
    #[error("{name} = {value} must be finite and ≥ 0")]
    Negative { name: &'static str, value: f64 },
    #[error("auto exposure target {value} must lie in (0, 1]")]
    BadTarget { value: f64 },
    #[error("vignetting coefficient {value} must be finite")]
    BadVignetting { value: f64 },
}

/// How the exposure is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exposure {
    /// Scale so that the brightest expected pixel lands at `target` of full scale (0.8 default).
    Auto { target: f64 },
    /// The channel-weighted radiance (W m⁻² sr⁻¹) that reaches full scale (255).
    FullScaleRadiance(f64),
}

impl Default for Exposure {
    fn default() -> Self {
        Self::Auto { target: 0.8 }
    }
}

/// Darkening towards the image corners.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Vignetting {
    /// No fall-off.
    None,
    /// Natural vignetting, `cos⁴` of the field angle.
    #[default]
    Cos4,
    /// `1 + k1 r² + k2 r⁴ + k3 r⁶`, `r` the normalised radius (`tan` of the field angle).
    Polynomial([f64; 3]),
}

impl Vignetting {
    /// Relative transmission for a ray through normalised image coordinates with `r² = x² + y²`.
    #[must_use]
    pub fn factor(&self, r2: f64) -> f64 {
        match *self {
            Self::None => 1.0,
            Self::Cos4 => {
                let c2 = 1.0 / (1.0 + r2);
                c2 * c2
            }
            Self::Polynomial([k1, k2, k3]) => (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))).max(0.0),
        }
    }
}

/// Everything about the sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorParams {
    pub response: SpectralResponse,
    pub exposure: Exposure,
    /// Electrons at full scale (255 DN).
    pub full_well_electrons: f64,
    /// Read noise, electrons rms.
    pub read_noise_electrons: f64,
    /// Whether to add shot and read noise at all (noiseless images are quantised only).
    pub noise: bool,
    pub vignetting: Vignetting,
    /// Standard deviation of the Gaussian defocus PSF, pixels (0: sharp). The renderer folds it
    /// into each beam's across-line profile (exact for straight beams) and blurs each hull's image
    /// over its own rectangle only, so the whole-frame cost stays zero. Below ~0.5 px a line narrower than a pixel is point-sampled and its summed
    /// brightness aliases with its sub-pixel position (±10 % at 0.4 px); the default 0.6 px keeps
    /// that below 0.2 %.
    pub defocus_sigma_px: f64,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            response: SpectralResponse::default(),
            exposure: Exposure::default(),
            full_well_electrons: 6000.0,
            read_noise_electrons: 4.0,
            noise: true,
            vignetting: Vignetting::default(),
            defocus_sigma_px: 0.6,
        }
    }
}

impl SensorParams {
    pub fn validate(&self) -> Result<(), SensorError> {
        if !(self.full_well_electrons.is_finite() && self.full_well_electrons > 0.0) {
            return Err(SensorError::NotPositive {
                name: "full_well_electrons",
                value: self.full_well_electrons,
            });
        }
        for (name, value) in [
            ("read_noise_electrons", self.read_noise_electrons),
            ("defocus_sigma_px", self.defocus_sigma_px),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SensorError::Negative { name, value });
            }
        }
        match self.exposure {
            Exposure::Auto { target } => {
                if !(target.is_finite() && target > 0.0 && target <= 1.0) {
                    return Err(SensorError::BadTarget { value: target });
                }
            }
            Exposure::FullScaleRadiance(value) => {
                if !(value.is_finite() && value > 0.0) {
                    return Err(SensorError::NotPositive {
                        name: "exposure",
                        value,
                    });
                }
            }
        }
        if let Vignetting::Polynomial(k) = self.vignetting
            && let Some(&value) = k.iter().find(|v| !v.is_finite())
        {
            return Err(SensorError::BadVignetting { value });
        }
        Ok(())
    }
}

/// Columns per noise block: each block of each row has its own generator, so a region of interest
/// reproduces the full image's noise exactly.
pub const NOISE_BLOCK: u32 = 64;

/// Levels of the tabulated standard normal distribution (16 random bits per deviate).
const Z_LEVELS: usize = 1 << 16;

/// Acklam's rational approximation of the standard normal quantile (relative error < 1.2e-9).
#[must_use]
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    let p_low = 0.02425;
    if p <= 0.0 {
        f64::NEG_INFINITY
    } else if p >= 1.0 {
        f64::INFINITY
    } else if p < p_low {
        tail((-2.0 * p.ln()).sqrt())
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    }
}

/// Quantile table `Z[i] = Φ⁻¹((i + ½) / 65536)`: a 16-bit uniform index picks one of 65536
/// equally likely levels of the standard normal distribution (|Z| ≤ 4.3).
fn z_table() -> &'static [f32] {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..Z_LEVELS)
            .map(|i| normal_quantile((i as f64 + 0.5) / Z_LEVELS as f64) as f32)
            .collect()
    })
}

/// Fill `out` with the standard normal deviates of one noise block of one row: the generator is
/// seeded from (seed, row, block), 4 deviates per `u64`.
fn block_deviates(seed: u64, row: u32, block: u32, table: &[f32], out: &mut [f32]) {
    let key = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ ((u64::from(row) << 24) | u64::from(block)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(key);
    for chunk in out.chunks_mut(4) {
        let mut bits = rng.next_u64();
        for z in chunk {
            *z = table[(bits & 0xFFFF) as usize];
            bits >>= 16;
        }
    }
}

/// Round to the nearest integer in [0, 255]: adding 2²³ puts the rounded value in the low
/// mantissa bits of an f32 (branch-free, so the row loops vectorise).
#[inline]
fn quantise(dn: f32) -> u8 {
    (dn.clamp(0.0, 255.0) + 8_388_608.0).to_bits() as u8
}

/// The electronic gain, DN per unit channel radiance, for this exposure setting.
fn gain(rows: &[Row], camera: &Camera, p: &SensorParams, roi: Roi) -> f64 {
    match p.exposure {
        Exposure::FullScaleRadiance(l) => 255.0 / l,
        Exposure::Auto { target } => {
            let k = camera.intrinsics;
            let xn2 = |x: u32| ((f64::from(x) - k.cx) / k.fx).powi(2);
            // The column of the ROI nearest the principal point has the least vignetting.
            let x_best =
                (k.cx.round().max(0.0) as u32).clamp(roi.x0, roi.x0 + roi.width.max(1) - 1);
            let max = rows
                .par_iter()
                .enumerate()
                .map(|(i, row)| {
                    let y = roi.y0 + i as u32;
                    let yn2 = ((f64::from(y) - k.cy) / k.fy).powi(2);
                    let bmax = row.background.iter().copied().fold(0.0, f64::max);
                    let mut m = bmax * p.vignetting.factor(xn2(x_best) + yn2);
                    let mut j = 0;
                    for &(a, b) in &row.spans {
                        for x in a..=b {
                            let v = p.vignetting.factor(xn2(x) + yn2);
                            let c = row.values[j].iter().copied().fold(0.0, f64::max);
                            m = m.max(c * v);
                            j += 1;
                        }
                    }
                    m
                })
                .reduce(|| 0.0, f64::max);
            if max > 0.0 { target * 255.0 / max } else { 0.0 }
        }
    }
}

/// Turn rendered radiance rows into the 8-bit image: vignetting, exposure, shot and read noise,
/// quantisation. Deterministic in `seed`; independent of the thread count.
pub(crate) fn expose(
    rows: &[Row],
    camera: &Camera,
    p: &SensorParams,
    seed: u64,
    roi: Roi,
) -> RgbImage {
    let mut img = RgbImage::new(roi.width, roi.height);
    if roi.width == 0 || roi.height == 0 {
        return img;
    }
    let g = gain(rows, camera, p, roi) as f32;
    let k = camera.intrinsics;
    let xn2: Vec<f32> = (roi.x0..roi.x0 + roi.width)
        .map(|x| ((f64::from(x) - k.cx) / k.fx).powi(2) as f32)
        .collect();
    let e_per_dn = p.full_well_electrons / 255.0;
    let shot = (1.0 / e_per_dn) as f32;
    let read2 = (p.read_noise_electrons / e_per_dn).powi(2) as f32;
    let table = z_table();
    let vig = p.vignetting;
    let width = roi.width as usize;
    let block = NOISE_BLOCK as usize;
    img.par_chunks_mut(3 * width)
        .zip(rows.par_iter())
        .enumerate()
        .for_each(|(i, (out, row))| {
            let y = roi.y0 + i as u32;
            let yn2 = ((f64::from(y) - k.cy) / k.fy).powi(2) as f32;
            // Vignetting of this row.
            let vrow: Vec<f32> = match vig {
                Vignetting::None => vec![1.0; width],
                Vignetting::Cos4 => xn2
                    .iter()
                    .map(|&x2| {
                        let c2 = 1.0 / (1.0 + x2 + yn2);
                        c2 * c2
                    })
                    .collect(),
                Vignetting::Polynomial(_) => xn2
                    .iter()
                    .map(|&x2| vig.factor(f64::from(x2 + yn2)) as f32)
                    .collect(),
            };
            // Standard normal deviates for the row, interleaved R, G, B, block by block
            // (absolute columns), so a region of interest sees the same noise as the full frame.
            let mut z = Vec::with_capacity(3 * width);
            if p.noise {
                let mut buf = vec![0.0_f32; 3 * block];
                let x_end = (roi.x0 + roi.width) as usize;
                let mut x = roi.x0 as usize;
                while x < x_end {
                    let b = x / block;
                    let stop = ((b + 1) * block).min(x_end);
                    block_deviates(seed, y, b as u32, table, &mut buf);
                    z.extend_from_slice(&buf[3 * (x - b * block)..3 * (stop - b * block)]);
                    x = stop;
                }
            } else {
                z.resize(3 * width, 0.0);
            }
            // One expected value → one 8-bit sample: shot and read noise, quantisation.
            let sample = |m: f32, zv: f32| -> u8 {
                let m = m.max(0.0);
                quantise(m + (m * shot + read2).sqrt() * zv)
            };
            // Background everywhere (the veiling light times vignetting) ...
            let bg = row.background.map(|c| c as f32 * g);
            for ((px, &v), zs) in out.chunks_exact_mut(3).zip(&vrow).zip(z.chunks_exact(3)) {
                px[0] = sample(bg[0] * v, zs[0]);
                px[1] = sample(bg[1] * v, zs[1]);
                px[2] = sample(bg[2] * v, zs[2]);
            }
            // ... then the explicit pixels near beams and on hulls, with the same deviates.
            let mut j = 0;
            for &(a, b) in &row.spans {
                for x in a..=b {
                    let col = (x - roi.x0) as usize;
                    let v = vrow[col];
                    for c in 0..3 {
                        out[3 * col + c] = sample(row.values[j][c] as f32 * g * v, z[3 * col + c]);
                    }
                    j += 1;
                }
            }
        });
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn quantile_matches_tables() {
        assert_relative_eq!(normal_quantile(0.975), 1.959_963_985, max_relative = 1e-8);
        assert_relative_eq!(normal_quantile(0.001), -3.090_232_306, max_relative = 1e-8);
        assert_relative_eq!(normal_quantile(0.5), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn tabulated_normal_has_unit_moments() {
        let table = z_table();
        let n = 400_000;
        let mut zs = vec![0.0_f32; n];
        for (b, chunk) in zs.chunks_mut(192).enumerate() {
            block_deviates(3, 0, b as u32, table, chunk);
        }
        let (mut m1, mut m2, mut tail) = (0.0_f64, 0.0_f64, 0usize);
        for &z in &zs {
            let z = f64::from(z);
            m1 += z;
            m2 += z * z;
            if z > 1.96 {
                tail += 1;
            }
        }
        let mean = m1 / n as f64;
        let var = m2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.01, "{var}");
        let p = tail as f64 / n as f64;
        assert!((p - 0.025).abs() < 0.002, "{p}");
    }

    #[test]
    fn quantise_rounds_and_clamps() {
        assert_eq!(quantise(-3.0), 0);
        assert_eq!(quantise(0.4), 0);
        assert_eq!(quantise(0.6), 1);
        assert_eq!(quantise(254.7), 255);
        assert_eq!(quantise(1e9), 255);
        assert_eq!(quantise(f32::NAN.max(0.0)), 0);
    }

    #[test]
    fn vignetting_laws() {
        assert_relative_eq!(Vignetting::Cos4.factor(0.0), 1.0);
        // 30° field angle: tan² = 1/3, cos⁴ = 0.5625.
        assert_relative_eq!(Vignetting::Cos4.factor(1.0 / 3.0), 0.5625, epsilon = 1e-12);
        assert_relative_eq!(
            Vignetting::Polynomial([-0.2, 0.0, 0.0]).factor(0.5),
            0.9,
            epsilon = 1e-12
        );
        assert!(SensorParams::default().validate().is_ok());
        let bad = SensorParams {
            full_well_electrons: 0.0,
            ..SensorParams::default()
        };
        assert!(bad.validate().is_err());
    }
}
