//! The Monte Carlo check of a design: at each envelope point, `frames` noisy frames rendered with
//! the spec's water, camera and sensor (seeded per design, point and frame), estimated by the
//! default estimator (`shoal_vision::precise`, refusing poses whose covariance misses the spec's
//! tolerances, answering from three beams when one is lost), and scored like the prediction: the
//! 95th percentiles of the translation error (% of the range) and of the rotation error. A frame
//! without a full pose counts as an error beyond every tolerance, so a point answered in fewer
//! than 95 % of its frames has no 95th percentile and contributes the spec's penalty.

use rayon::prelude::*;
use shoal_optics::render::{Scene, render};
use shoal_vision::Target;
use shoal_vision::precise::{PreciseParams, estimate_with};

use crate::candidate::Candidate;
use crate::spec::DesignSpec;
use crate::{DesignError, PointScore};

/// The measurement at one envelope point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointMeasurement {
    pub score: PointScore,
    /// Frames with a full pose, of `frames`.
    pub answered: usize,
    pub frames: usize,
    /// Median errors of the answered frames (translation %, rotation degrees).
    pub median_translation_pct: Option<f64>,
    pub median_rotation_deg: Option<f64>,
}

/// A design's Monte Carlo check over the envelope.
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    pub points: Vec<PointMeasurement>,
    pub objective: f64,
}

/// splitmix64 of (seed, design, point, frame): each frame's noise seed.
fn frame_seed(seed: u64, design: u64, point: u64, frame: u64) -> u64 {
    let mut z = seed
        .wrapping_add(design.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(point.wrapping_mul(0xBF58_476D_1CE4_E5B9))
        .wrapping_add(frame.wrapping_mul(0x94D0_49BB_1331_11EB));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Verify one candidate. `on_frame` is called after each frame (for a progress bar).
pub fn verify(
    spec: &DesignSpec,
    candidate: &Candidate,
    on_frame: &(dyn Fn() + Sync),
) -> Result<Verification, DesignError> {
    let pattern = candidate.pattern()?;
    let mut target = Target::new(spec.camera, pattern.geometry.clone(), pattern.wavelength_nm);
    target.relative_power = candidate.relative_power();
    target.spectral = spec.sensor.response;
    let params = PreciseParams {
        max_rotation_sigma: spec.objective.tolerance_rotation_deg.to_radians(),
        max_translation_sigma: spec.objective.tolerance_translation_pct / 100.0,
        ..PreciseParams::default()
    };
    let design = if candidate.is_paper() {
        u64::MAX
    } else {
        candidate.id as u64
    };
    let frames = spec.search.frames;
    let mut points = Vec::new();
    for (pi, point) in spec.envelope.points.iter().enumerate() {
        let pose = point.pose();
        let scene = Scene {
            water: spec.water,
            patterns: vec![(pattern.clone(), pose)],
            hulls: Vec::new(),
        };
        let errors: Vec<Option<(f64, f64)>> = (0..frames)
            .into_par_iter()
            .map(|f| {
                let seed = frame_seed(spec.search.seed, design, pi as u64, f as u64);
                let image = render(&scene, &spec.camera, &spec.sensor, seed);
                let result = estimate_with(&image, &target, &params);
                on_frame();
                let e = result.ok().filter(|e| e.partial.is_none())?;
                let dt =
                    (e.camera_from_pattern.translation.vector - pose.translation.vector).norm();
                let dr = shoal_math::pose::rotation_angle_between(
                    &e.camera_from_pattern.rotation,
                    &pose.rotation,
                );
                Some((100.0 * dt / point.range_m, dr.to_degrees()))
            })
            .collect();
        let answered: Vec<(f64, f64)> = errors.iter().flatten().copied().collect();
        // Unanswered frames rank above every answer: the percentile exists only if it falls
        // among the answered ones.
        let rank = ((0.95 * frames as f64).ceil() as usize).clamp(1, frames.max(1));
        let pct = |mut v: Vec<f64>| -> Option<f64> {
            v.sort_by(f64::total_cmp);
            v.get(rank - 1).copied()
        };
        let mut t: Vec<f64> = answered.iter().map(|a| a.0).collect();
        let mut r: Vec<f64> = answered.iter().map(|a| a.1).collect();
        points.push(PointMeasurement {
            score: PointScore {
                p95_translation_pct: pct(t.clone()),
                p95_rotation_deg: pct(r.clone()),
                availability: answered.len() as f64 / frames.max(1) as f64,
            },
            answered: answered.len(),
            frames,
            median_translation_pct: median(&mut t),
            median_rotation_deg: median(&mut r),
        });
    }
    let scores: Vec<PointScore> = points.iter().map(|p| p.score).collect();
    let objective = spec.objective.evaluate(&spec.envelope, &scores);
    Ok(Verification { points, objective })
}
