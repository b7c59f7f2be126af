//! What a vector-light design must serve: the water, the camera and its sensor, the carrier (where
//! outlets may sit, the lasers available, the power budget), the envelope of relative poses with
//! their weights, the objective, and the search grid. Read from a spec file by
//! `shoal_world::design` (docs/design-spec.md).

use shoal_math::Camera;
use shoal_optics::{SensorParams, Water};

/// A design problem.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSpec {
    pub water: Water,
    pub camera: Camera,
    /// The sensor; its exposure must be fixed (a full-scale radiance), so that power and
    /// attenuation show in the image.
    pub sensor: SensorParams,
    pub carrier: Carrier,
    pub envelope: Envelope,
    pub objective: Objective,
    pub search: Search,
}

/// Where the pattern is mounted and what it may be made of.
#[derive(Debug, Clone, PartialEq)]
pub struct Carrier {
    pub outlets: OutletLimit,
    /// Lasers in the pattern (4: the estimator registers four-beam patterns).
    pub lasers: usize,
    /// The laser modules available (one is chosen for all four lasers).
    pub sources: Vec<Source>,
    /// Total optical power of the pattern, W.
    pub total_power_w: f64,
}

/// Where the outlets may sit, in the pattern's plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutletLimit {
    /// Within a square of this side, m (a hull's diameter).
    Square { max_side_m: f64 },
    /// On a circle of this radius, m (a docking station's mouth rim).
    Rim { radius_m: f64 },
}

/// One laser module on offer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Source {
    pub wavelength_nm: f64,
    /// The most power one laser of this kind gives, W.
    pub max_power_w: f64,
    /// Full divergence, mrad.
    pub divergence_mrad: f64,
}

/// The relative poses the pattern must serve.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    pub points: Vec<EnvelopePoint>,
}

/// One relative pose of the envelope: the pattern `range_m` from the camera, `bearing_deg` off
/// the camera's axis (to the right), turned by `attitude_deg` about the camera's vertical axis
/// from face-on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopePoint {
    pub range_m: f64,
    pub bearing_deg: f64,
    pub attitude_deg: f64,
    pub weight: f64,
}

impl EnvelopePoint {
    /// `camera_from_pattern` of this point.
    #[must_use]
    pub fn pose(&self) -> shoal_math::Pose {
        let b = self.bearing_deg.to_radians();
        let t = nalgebra::Translation3::new(self.range_m * b.sin(), 0.0, self.range_m * b.cos());
        let r = nalgebra::UnitQuaternion::from_axis_angle(
            &nalgebra::Vector3::y_axis(),
            self.attitude_deg.to_radians(),
        );
        shoal_math::Pose::from_parts(t, r)
    }
}

/// What "better" means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Objective {
    pub kind: ObjectiveKind,
    /// The tolerances a point must meet to count as served ([`ObjectiveKind::MaxRange`]) and
    /// the estimator's refusal thresholds in the Monte Carlo check.
    pub tolerance_translation_pct: f64,
    pub tolerance_rotation_deg: f64,
    /// The value a point without a pose (or beyond it) contributes to an error objective.
    pub unavailable_penalty: f64,
}

/// The objectives a spec may ask for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectiveKind {
    /// The weighted mean over the envelope of the 95th-percentile translation error, % of the
    /// range (lower is better).
    P95TranslationPct,
    /// The same of the rotation error, degrees.
    P95RotationDeg,
    /// The largest envelope range up to which every point is within both tolerances (higher is
    /// better).
    MaxRange,
}

impl ObjectiveKind {
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::P95TranslationPct => "p95_translation_pct",
            Self::P95RotationDeg => "p95_rotation_deg",
            Self::MaxRange => "max_range_m",
        }
    }
}

/// The search grid and the Monte Carlo check's size.
#[derive(Debug, Clone, PartialEq)]
pub struct Search {
    /// Angles between the two beams of a crossing pair, degrees.
    pub theta_deg: Vec<f64>,
    /// The outlets' extent as a fraction of what the carrier allows.
    pub size_fraction: Vec<f64>,
    /// Rectangle aspect (long side across the wing-light axis over the short one), ≥ 1.
    pub aspect: Vec<f64>,
    /// Beams tilted out of the outlet plane toward the camera, degrees (0: the paper's planar
    /// pattern).
    pub tilt_deg: Vec<f64>,
    /// Power split `s`: lasers 1 and 3 get `(1 + s)`, lasers 2 and 4 `(1 − s)` of an equal share
    /// (unequal powers let the estimator tell symmetric poses apart).
    pub power_split: Vec<f64>,
    /// Side of the square the paper's baseline pattern's outlets sit on, m (the paper: 0.11).
    pub baseline_side_m: f64,
    /// How many of the best predicted designs the Monte Carlo check verifies.
    pub verify: usize,
    /// Noisy frames per envelope point in the Monte Carlo check.
    pub frames: usize,
    pub seed: u64,
}
