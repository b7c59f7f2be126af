//! Types shared by both estimator modes: what is looked for ([`Target`]), what comes back
//! ([`Estimate`]) and why nothing came back ([`EstimateError`]).

use nalgebra::{Matrix6, Point2};
use shoal_math::pattern::PatternGeometry;
use shoal_math::{Camera, Pose, SpectralResponse};

/// Which pipeline to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// The paper's pipeline, for comparison.
    Paper,
    /// shoal's precise and robust pipeline.
    #[default]
    Default,
}

/// What the estimator looks for: a calibrated camera and a known pattern of one wavelength.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    pub camera: Camera,
    pub pattern: PatternGeometry,
    /// The pattern's laser wavelength, nm (chooses the grey weights, Eq. 4).
    pub wavelength_nm: f64,
    /// Relative optical power of each laser (same order as `pattern.lasers`); `None` when all are
    /// equal. Unequal powers let the estimator tell the pattern's symmetric poses apart.
    pub relative_power: Option<Vec<f64>>,
    /// The camera's spectral response (default: a typical colour CMOS sensor).
    pub spectral: SpectralResponse,
}

impl Target {
    /// A target with equal beam powers and the default sensor response.
    #[must_use]
    pub fn new(camera: Camera, pattern: PatternGeometry, wavelength_nm: f64) -> Self {
        Self {
            camera,
            pattern,
            wavelength_nm,
            relative_power: None,
            spectral: SpectralResponse::default(),
        }
    }
}

/// A detected beam line in the image: a segment with, optionally, its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageLine {
    /// Segment end points, pixels.
    pub a: Point2<f64>,
    pub b: Point2<f64>,
    /// Line in Hesse normal form `n · p = d` (|n| = 1), pixels; `covariance` is of (angle of n, d).
    pub covariance: Option<nalgebra::Matrix2<f64>>,
}

/// A successful estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// `camera_from_pattern` (X_c = R X_p + t, the paper's Eq. 1).
    pub camera_from_pattern: Pose,
    /// The registered wing-light points in the image, in the order of
    /// `target.pattern.wing_lights(..)`, pixels.
    pub wing_lights_px: Vec<Point2<f64>>,
    /// The beam lines used, in laser order where registered.
    pub lines: Vec<ImageLine>,
    /// RMS reprojection error of the wing-lights, pixels.
    pub reprojection_rms_px: f64,
    /// Covariance of the pose (rotation vector then translation, rad and m), when known.
    pub covariance: Option<Matrix6<f64>>,
    /// `None` for a full 6-DoF pose. `Some(Partial::Position)` when only the pattern's position
    /// is known (two beams seen): then only `camera_from_pattern.translation` is an estimate,
    /// the rotation is the solver's best guess and must not be used, and the covariance's
    /// rotation block is set to [`UNKNOWN_ROTATION_VARIANCE`] on its diagonal (zero cross terms)
    /// so that a consumer that ignores this flag still weights the rotation as unknown.
    pub partial: Option<Partial>,
}

/// What a partial estimate gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Partial {
    /// The position of the pattern's origin in the camera frame (3 DoF) and its 3×3 covariance
    /// (the translation block of [`Estimate::covariance`]).
    Position,
}

impl Partial {
    /// The name used in the CLI's JSON (`"partial": "position"`).
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Partial::Position => "position",
        }
    }
}

/// Variance (rad²) put on the rotation diagonal of a position-only estimate's covariance: π², a
/// rotation known to no better than half a turn.
pub const UNKNOWN_ROTATION_VARIANCE: f64 = std::f64::consts::PI * std::f64::consts::PI;

/// Why the estimator gave no pose. Every variant says so in words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimateError {
    #[error("image is {width}×{height}, but the camera is {cam_width}×{cam_height}")]
    SizeMismatch {
        width: u32,
        height: u32,
        cam_width: u32,
        cam_height: u32,
    },
    #[error("no beam of the target's wavelength found ({detail})")]
    NoBeams { detail: String },
    #[error("found {found} beam lines, need {needed}")]
    TooFewLines { found: usize, needed: usize },
    #[error("could not register the crossings to the pattern ({detail})")]
    Registration { detail: String },
    #[error("pose solver failed ({detail})")]
    Solver { detail: String },
    #[error("pose rejected as unreliable ({detail})")]
    Unreliable { detail: String },
}
