//! The fast prediction of a candidate's pose error: the Cramér–Rao bound of a line-based
//! estimator, from the Fisher information of the beams' images against the sensor's noise.
//!
//! For one relative pose the noise-free radiance image is rendered (`shoal_optics`, the same
//! physics as the frames the estimator sees) and turned into expected electrons with the spec's
//! fixed exposure and vignetting. Along each beam's projected image, cross-sections one and a half
//! pixels apart are cut across the beam. In each, the matched signal (the channels weighted by the
//! sensor's response at the laser's wavelength, as the estimator's grey weights) over the section's
//! outer baseline gives the integrated signal `S` and its SNR against `var`, the shot noise of the
//! expected electrons plus the read and quantisation noise. The variance of the beam's offset along
//! the section is the Cramér–Rao bound `1 / Σ ((∂s/∂o)² / var(o))`, the information of each sample
//! being the squared slope of its expected signal over its variance (not the larger variance of a
//! windowed centroid, e.g. Alexander & Ng, Opt. Eng. 30(9), 1991, which the estimator actually
//! computes). Sections fainter than the estimator's detection threshold, off the image, or near
//! another beam (where the estimator skips them) are dropped; a beam with too few sections left is
//! not seen. Each kept section measures the beam's normal offset at its point: its sensitivity to
//! the six pose parameters (a rotation of the pattern about its origin in camera axes, then the
//! origin's translation) is the normal displacement of the section's 3-D beam point projected under
//! the perturbed pose. The Fisher information `Σ JᵀJ / σ²` over all kept sections inverts to the
//! pose covariance, and the 95th percentiles of the translation and rotation errors follow from it
//! by a fixed set of normal draws.
//!
//! A pose needs three seen beams and every outlet in view (the estimator registers the lines to
//! the lasers by their crossings near the outlets).
//!
//! This is a lower bound: the estimator adds what the bound leaves out (correlated residuals, its
//! variance factor, the bias of graded beams), so the Monte Carlo check reports the ratio.

use nalgebra::{Matrix3, Matrix6, Point2, Point3, UnitQuaternion, Vector3, Vector6};
use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
use rand_distr::{Distribution, StandardNormal};
use shoal_math::Pose;
use shoal_optics::render::{RadianceImage, Scene, render_radiance};
use shoal_optics::{Exposure, SensorParams};

use crate::candidate::Candidate;
use crate::spec::{DesignSpec, EnvelopePoint};
use crate::{DesignError, PointScore};

/// Numerical controls of the prediction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictParams {
    /// Spacing of the cross-sections along the beam's image, px.
    pub section_step_px: f64,
    /// Half-length of a cross-section, px (its outer two samples each side are the baseline).
    pub half_section_px: f64,
    /// A section's matched SNR below this is not used (the estimator's line threshold).
    pub min_section_snr: f64,
    /// Sections closer than this to another beam's image are skipped, px.
    pub crossing_clearance_px: f64,
    /// A beam with fewer sections is not seen.
    pub min_sections: usize,
    /// Beams needed for a pose (three: the estimator solves from three lines).
    pub min_beams: usize,
    /// Require every outlet in view: the estimator registers the lines to the lasers by the
    /// crossings near the outlets, and a pattern seen only by beams crossing the image's corners
    /// is refused (as the Monte Carlo check shows for a docking rim at 1 m).
    pub outlets_in_view: bool,
    /// Beams are followed until `e^(−c s)` falls below this.
    pub min_relative_power: f64,
    /// Normal draws for the percentiles.
    pub draws: usize,
}

impl Default for PredictParams {
    fn default() -> Self {
        Self {
            section_step_px: 1.5,
            half_section_px: 6.0,
            min_section_snr: 4.5,
            crossing_clearance_px: 8.0,
            min_sections: 15,
            min_beams: 3,
            outlets_in_view: true,
            min_relative_power: 1e-3,
            draws: 2000,
        }
    }
}

/// The prediction at one envelope point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointPrediction {
    pub score: PointScore,
    /// Beams seen.
    pub beams: usize,
    /// The pose covariance (rotation then translation, rad and m) when a pose is predicted.
    pub covariance: Option<Matrix6<f64>>,
    /// The faintest seen beam's median section SNR.
    pub min_beam_snr: Option<f64>,
}

/// A candidate's prediction over the envelope.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    pub points: Vec<PointPrediction>,
    pub objective: f64,
}

/// Expected electrons of the matched signal and their variance, read from the radiance image
/// where the sections need them (a small part of the frame).
struct Electrons<'a> {
    rad: &'a RadianceImage,
    width: usize,
    height: usize,
    weights: [f64; 3],
    gain: f64,
    full_well: f64,
    floor: f64,
    vignetting: shoal_optics::Vignetting,
    /// (fx, fy, cx, cy) of the camera.
    k: [f64; 4],
}

impl<'a> Electrons<'a> {
    fn new(
        rad: &'a RadianceImage,
        spec: &DesignSpec,
        wavelength_nm: f64,
    ) -> Result<Self, DesignError> {
        let Exposure::FullScaleRadiance(full_scale) = spec.sensor.exposure else {
            return Err(DesignError::Invalid {
                key: "sensor.exposure".into(),
                message: "a design needs a fixed exposure (a full-scale radiance), not \"auto\""
                    .into(),
            });
        };
        let s: &SensorParams = &spec.sensor;
        let quantum = s.full_well_electrons / 255.0;
        let k = spec.camera.intrinsics;
        Ok(Self {
            rad,
            width: rad.width as usize,
            height: rad.height as usize,
            weights: s.response.grey_weights(wavelength_nm),
            gain: s.full_well_electrons / full_scale,
            full_well: s.full_well_electrons,
            floor: s.read_noise_electrons.powi(2) + quantum * quantum / 12.0,
            vignetting: s.vignetting,
            k: [k.fx, k.fy, k.cx, k.cy],
        })
    }

    /// (signal, variance) of pixel `(x, y)`: the sensor's channels weighted by the wavelength's
    /// grey weights, shot noise plus the read and quantisation floor.
    fn pixel(&self, x: usize, y: usize) -> (f64, f64) {
        let [fx, fy, cx, cy] = self.k;
        let nx = (x as f64 + 0.5 - cx) / fx;
        let ny = (y as f64 + 0.5 - cy) / fy;
        let v = self.vignetting.factor(nx * nx + ny * ny);
        let px = self.rad.data[y * self.width + x];
        let (mut g, mut var) = (0.0, 0.0);
        for (radiance, w) in px.iter().zip(self.weights) {
            let e = (radiance * self.gain * v).min(self.full_well);
            g += w * e;
            var += w * w * (e + self.floor);
        }
        (g, var)
    }

    /// Bilinear sample of (signal, variance) at a pixel position (pixel centres at +0.5).
    fn sample(&self, p: Point2<f64>) -> Option<(f64, f64)> {
        let (x, y) = (p.x - 0.5, p.y - 0.5);
        if !(x >= 0.0 && y >= 0.0) {
            return None;
        }
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        if x0 + 1 >= self.width || y0 + 1 >= self.height {
            return None;
        }
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let (a, b, c, d) = (
            self.pixel(x0, y0),
            self.pixel(x0 + 1, y0),
            self.pixel(x0, y0 + 1),
            self.pixel(x0 + 1, y0 + 1),
        );
        let lerp = |a: f64, b: f64, c: f64, d: f64| {
            (1.0 - fy) * ((1.0 - fx) * a + fx * b) + fy * ((1.0 - fx) * c + fx * d)
        };
        Some((lerp(a.0, b.0, c.0, d.0), lerp(a.1, b.1, c.1, d.1)))
    }
}

/// A beam's image: sampled 3-D points (camera frame, unperturbed) with their pixels.
struct BeamImage {
    /// (pattern-frame point, pixel).
    samples: Vec<(Point3<f64>, Point2<f64>)>,
}

impl BeamImage {
    fn segment(&self) -> Option<(Point2<f64>, Point2<f64>)> {
        Some((self.samples.first()?.1, self.samples.last()?.1))
    }
}

fn distance_to_segment(p: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 < 1e-12 {
        return (p - a).norm();
    }
    let t = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// The pose perturbed by parameter `j` (rotation about the pattern origin in camera axes for
/// 0..3, translation for 3..6) by `eps`.
fn perturbed(pose: &Pose, j: usize, eps: f64) -> Pose {
    let mut p = *pose;
    if j < 3 {
        let mut axis = Vector3::zeros();
        axis[j] = eps;
        p.rotation = UnitQuaternion::from_scaled_axis(axis) * p.rotation;
    } else {
        p.translation.vector[j - 3] += eps;
    }
    p
}

/// Standard normal 3-vectors for the percentiles (fixed seed: the same for every candidate).
fn draws(n: usize) -> Vec<Vector3<f64>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x5eed_de51_9000_0001);
    (0..n)
        .map(|_| {
            Vector3::new(
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
            )
        })
        .collect()
}

/// The 95th percentile of the norm of a zero-mean Gaussian 3-vector with covariance `c`.
fn p95_norm(c: &Matrix3<f64>, z: &[Vector3<f64>]) -> Option<f64> {
    let l = c.cholesky()?.l();
    let mut norms: Vec<f64> = z.iter().map(|v| (l * v).norm()).collect();
    crate::p95(&mut norms)
}

/// Predict one candidate at one envelope point.
pub fn predict_point(
    spec: &DesignSpec,
    candidate: &Candidate,
    point: &EnvelopePoint,
    params: &PredictParams,
    z: &[Vector3<f64>],
) -> Result<PointPrediction, DesignError> {
    let pattern = candidate.pattern()?;
    let pose = point.pose();
    let scene = Scene {
        water: spec.water,
        patterns: vec![(pattern.clone(), pose)],
        hulls: Vec::new(),
    };
    let rad = render_radiance(&scene, &spec.camera, &spec.sensor);
    let e = Electrons::new(&rad, spec, candidate.wavelength_nm)?;
    let c = spec
        .water
        .coefficients(candidate.wavelength_nm)
        .attenuation_per_m;
    let reach = if c > 0.0 {
        (1.0 / params.min_relative_power).ln() / c
    } else {
        200.0
    }
    .min(200.0);
    let margin = params.half_section_px + 2.0;
    let (w, h) = (e.width as f64, e.height as f64);
    // Each beam's image, sampled finely enough that consecutive samples are about a pixel apart
    // (refined where the projection stretches).
    let mut beams = Vec::new();
    for laser in &pattern.geometry.lasers {
        let mut samples = Vec::new();
        let (mut s, mut ds) = (0.0, 1e-3);
        let mut last: Option<Point2<f64>> = None;
        let step = params.section_step_px;
        for _ in 0..200_000 {
            if s > reach {
                break;
            }
            let xp = laser.at(s);
            let Some(u) = spec.camera.project(&(pose * xp)) else {
                s += ds;
                ds *= 1.5;
                continue;
            };
            let d = last.map_or(step, |l| (u - l).norm());
            if d > 2.0 * step && ds > 1e-7 {
                // Too far from the last sample: step back and halve.
                s -= ds;
                ds *= 0.5;
                s += ds;
                continue;
            }
            if d >= step {
                let inside = u.x > margin && u.y > margin && u.x < w - margin && u.y < h - margin;
                if inside {
                    samples.push((xp, u));
                }
                last = Some(u);
            } else {
                ds *= 1.5;
            }
            s += ds;
        }
        beams.push(BeamImage { samples });
    }
    let segments: Vec<Option<(Point2<f64>, Point2<f64>)>> =
        beams.iter().map(BeamImage::segment).collect();
    let mut fisher = Matrix6::<f64>::zeros();
    let mut seen = 0;
    let mut min_snr: Option<f64> = None;
    let eps = 1e-6;
    let perturbed_poses: Vec<Pose> = (0..6).map(|j| perturbed(&pose, j, eps)).collect();
    let half = params.half_section_px.round() as i32;
    for (i, beam) in beams.iter().enumerate() {
        let mut info = Matrix6::<f64>::zeros();
        let mut snrs = Vec::new();
        for k in 0..beam.samples.len() {
            let (xp, u) = beam.samples[k];
            let prev = beam.samples[k.saturating_sub(1)].1;
            let next = beam.samples[(k + 1).min(beam.samples.len() - 1)].1;
            let t = next - prev;
            if t.norm() < 1e-9 {
                continue;
            }
            let t = t.normalize();
            let n = nalgebra::Vector2::new(-t.y, t.x);
            let near_other = segments.iter().enumerate().any(|(j, seg)| {
                j != i
                    && seg.is_some_and(|(a, b)| {
                        distance_to_segment(u, a, b) < params.crossing_clearance_px
                    })
            });
            if near_other {
                continue;
            }
            let mut profile = Vec::with_capacity((2 * half + 1) as usize);
            let mut ok = true;
            for o in -half..=half {
                if let Some(sv) = e.sample(u + n * f64::from(o)) {
                    profile.push((f64::from(o), sv.0, sv.1));
                } else {
                    ok = false;
                    break;
                }
            }
            if !ok {
                continue;
            }
            let m = profile.len();
            let bg = (profile[0].1 + profile[1].1 + profile[m - 1].1 + profile[m - 2].1) / 4.0;
            let sum: f64 = profile.iter().map(|p| p.1 - bg).sum();
            if sum <= 0.0 {
                continue;
            }
            let noise: f64 = profile.iter().map(|p| p.2).sum::<f64>().sqrt();
            let snr = sum / noise;
            if snr < params.min_section_snr {
                continue;
            }
            // The Cramér–Rao bound of the beam's offset along the section: the information of
            // each pixel is the squared slope of its expected signal over its variance.
            let mut info_c = 0.0;
            for &(o, _, var) in &profile {
                let at = |x: f64| e.sample(u + n * x).map_or(0.0, |sv| sv.0);
                let slope = at(o + 0.5) - at(o - 0.5);
                info_c += slope * slope / var;
            }
            if info_c <= 0.0 {
                continue;
            }
            let var_c = 1.0 / info_c;
            let mut jac = Vector6::zeros();
            for (j, pp) in perturbed_poses.iter().enumerate() {
                let Some(u2) = spec.camera.project(&(pp * xp)) else {
                    continue;
                };
                jac[j] = n.dot(&(u2 - u)) / eps;
            }
            info += jac * jac.transpose() / var_c;
            snrs.push(snr);
        }
        if snrs.len() >= params.min_sections {
            seen += 1;
            fisher += info;
            snrs.sort_by(f64::total_cmp);
            let median = snrs[snrs.len() / 2];
            min_snr = Some(min_snr.map_or(median, |m: f64| m.min(median)));
        }
    }
    let unavailable = PointPrediction {
        score: PointScore {
            p95_translation_pct: None,
            p95_rotation_deg: None,
            availability: 0.0,
        },
        beams: seen,
        covariance: None,
        min_beam_snr: min_snr,
    };
    let outlet_hidden = pattern.geometry.lasers.iter().any(|l| {
        spec.camera
            .project(&(pose * l.origin))
            .is_none_or(|u| !(u.x >= 0.0 && u.y >= 0.0 && u.x < w && u.y < h))
    });
    if seen < params.min_beams || (params.outlets_in_view && outlet_hidden) {
        return Ok(unavailable);
    }
    let Some(cov) = fisher.try_inverse() else {
        return Ok(unavailable);
    };
    if !cov.iter().all(|x| x.is_finite()) || (0..6).any(|i| cov[(i, i)] <= 0.0) {
        return Ok(unavailable);
    }
    let rot: Matrix3<f64> = cov.fixed_view::<3, 3>(0, 0).into();
    let tra: Matrix3<f64> = cov.fixed_view::<3, 3>(3, 3).into();
    let (Some(r95), Some(t95)) = (p95_norm(&rot, z), p95_norm(&tra, z)) else {
        return Ok(unavailable);
    };
    Ok(PointPrediction {
        score: PointScore {
            p95_translation_pct: Some(100.0 * t95 / point.range_m),
            p95_rotation_deg: Some(r95.to_degrees()),
            availability: 1.0,
        },
        beams: seen,
        covariance: Some(cov),
        min_beam_snr: min_snr,
    })
}

/// Predict a candidate over the whole envelope.
pub fn predict(
    spec: &DesignSpec,
    candidate: &Candidate,
    params: &PredictParams,
) -> Result<Prediction, DesignError> {
    let z = draws(params.draws);
    let points = spec
        .envelope
        .points
        .iter()
        .map(|p| predict_point(spec, candidate, p, params, &z))
        .collect::<Result<Vec<_>, _>>()?;
    let scores: Vec<PointScore> = points.iter().map(|p| p.score).collect();
    let objective = spec.objective.evaluate(&spec.envelope, &scores);
    Ok(Prediction { points, objective })
}
