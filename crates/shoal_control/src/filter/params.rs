//! The filter's parameters: where the camera and the pattern sit ([`FilterGeometry`]), the
//! default measurement noise ([`MeasurementNoise`]), the tuning of the model, the gate and the
//! track logic ([`FilterParams`]), with the vehicle and station defaults.

use shoal_math::{Pose, forward_camera_rotation};

use crate::{ControlError, check_positive, check_range};

/// Where the camera sits on the watcher and the pattern on the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterGeometry {
    /// The watcher's camera mount, `body_from_camera`.
    pub body_from_camera: Pose,
    /// The target's pattern mount, `target_from_pattern` (the target frame is the watched
    /// vehicle's body frame, or the docking station's frame).
    pub target_from_pattern: Pose,
}

impl FilterGeometry {
    /// A camera looking forward from `camera_x` m ahead of the body origin (camera z = body x,
    /// camera x = body y, camera y = body z, the convention of docs/frame-file.md), and a pattern at
    /// `pattern_x` m on the target's x axis whose frame is the target frame rotated the same way
    /// (pattern z along target x). Real mounts come from the world file.
    #[must_use]
    pub fn forward_camera(camera_x: f64, pattern_x: f64) -> Self {
        Self {
            body_from_camera: Pose::from_parts(
                nalgebra::Translation3::new(camera_x, 0.0, 0.0),
                forward_camera_rotation(),
            ),
            target_from_pattern: Pose::from_parts(
                nalgebra::Translation3::new(pattern_x, 0.0, 0.0),
                forward_camera_rotation(),
            ),
        }
    }
}

/// Measurement noise used when an estimate comes without a covariance: standard deviations in
/// the camera frame growing with range `d` (the estimator's error grows with distance, the paper's
/// Fig. 3e–f: < 4 % at 2–20 m; shoal's precise mode is far better).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasurementNoise {
    /// σ along the optical axis = `along_fraction · d` (default 0.01).
    pub along_fraction: f64,
    /// σ across the optical axis = `lateral_fraction · d` (default 0.002).
    pub lateral_fraction: f64,
    /// Floor of both σ, m (default 0.01).
    pub min_sigma: f64,
    /// σ of each rotation-vector component, rad (default 3°).
    pub rotation_sigma: f64,
}

impl Default for MeasurementNoise {
    fn default() -> Self {
        Self {
            along_fraction: 0.01,
            lateral_fraction: 0.002,
            min_sigma: 0.01,
            rotation_sigma: 3.0_f64.to_radians(),
        }
    }
}

/// How the target's velocity is initialised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InitialVelocity {
    /// At rest (a docking station).
    Zero,
    /// Moving like the watcher (a leader ahead in formation).
    #[default]
    OwnVelocity,
}

/// Parameters of a [`RelativePoseFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterParams {
    /// Power spectral density of the target's white-noise acceleration, m²/s³ (default 0.02:
    /// a cruising AUV; use ~1e-6 for a docking station).
    pub accel_psd: f64,
    /// PSD of the target's angular acceleration, rad²/s³ (default 0.005).
    pub angular_accel_psd: f64,
    /// Extra PSD of the angular acceleration about the target's own roll (x) axis, rad²/s³
    /// (default 1.0 for a vehicle, 0 for a station). A torpedo AUV has little roll damping and
    /// a small metacentric height: throttle changes set it rolling ±10° with a period of about
    /// 1.5 s (angular accelerations of several rad/s²), while its yaw and pitch change slowly.
    /// Without this term such a roll fails the gate and the track is re-initialised again and
    /// again.
    pub roll_accel_psd: f64,
    /// σ of the watcher's own velocity (DVL), m/s (default 0.02).
    pub own_velocity_sigma: f64,
    /// Chi-square gate on the 6-DoF NIS (default 22.46, 99.9 % of χ²₆).
    pub gate_chi2: f64,
    /// Velocity initialisation and its σ, m/s (default own velocity, 0.5 m/s).
    pub initial_velocity: InitialVelocity,
    pub initial_velocity_sigma: f64,
    /// σ of the initial angular rate, rad/s (default 0.1).
    pub initial_angular_rate_sigma: f64,
    /// Consecutive accepted measurements to confirm a track (default 3).
    pub confirm_count: u32,
    /// Time without an accepted measurement after which the track is lost, s (default 3.0: longer than the supervisor's `coast_s`, so a brief occlusion is coasted).
    pub lost_after_s: f64,
    /// Position σ (√trace of its covariance) beyond which the track is lost, m (default 3.0).
    pub max_position_sigma: f64,
    /// Consecutive rejections after which a confirmed track is re-initialised (default 5).
    pub reinit_after_rejections: u32,
    /// How far back delayed measurements are accepted, s (default 1.0).
    pub history_s: f64,
    /// Noise for estimates that carry no covariance.
    pub default_noise: MeasurementNoise,
}

impl FilterParams {
    /// Defaults for a moving target (another AUV).
    #[must_use]
    pub fn vehicle() -> Self {
        Self {
            accel_psd: 0.02,
            angular_accel_psd: 0.005,
            roll_accel_psd: 1.0,
            own_velocity_sigma: 0.02,
            gate_chi2: CHI2_6DOF_999,
            initial_velocity: InitialVelocity::OwnVelocity,
            initial_velocity_sigma: 0.5,
            initial_angular_rate_sigma: 0.1,
            confirm_count: 3,
            lost_after_s: 3.0,
            max_position_sigma: 3.0,
            reinit_after_rejections: 5,
            history_s: 1.0,
            default_noise: MeasurementNoise::default(),
        }
    }

    /// Defaults for a fixed target (a docking station): near-zero process noise, starts at rest.
    #[must_use]
    pub fn station() -> Self {
        Self {
            accel_psd: 1e-6,
            angular_accel_psd: 1e-7,
            roll_accel_psd: 0.0,
            initial_velocity: InitialVelocity::Zero,
            initial_velocity_sigma: 0.02,
            initial_angular_rate_sigma: 0.005,
            ..Self::vehicle()
        }
    }

    /// Check every number.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_positive("filter.accel_psd", self.accel_psd)?;
        check_positive("filter.angular_accel_psd", self.angular_accel_psd)?;
        check_range("filter.roll_accel_psd", self.roll_accel_psd, 0.0, 1e3)?;
        check_range(
            "filter.own_velocity_sigma",
            self.own_velocity_sigma,
            0.0,
            10.0,
        )?;
        check_positive("filter.gate_chi2", self.gate_chi2)?;
        check_positive("filter.initial_velocity_sigma", self.initial_velocity_sigma)?;
        check_positive(
            "filter.initial_angular_rate_sigma",
            self.initial_angular_rate_sigma,
        )?;
        check_positive("filter.lost_after_s", self.lost_after_s)?;
        check_positive("filter.max_position_sigma", self.max_position_sigma)?;
        check_positive("filter.history_s", self.history_s)?;
        if self.confirm_count == 0 {
            return Err(ControlError::Invalid {
                what: "filter.confirm_count".into(),
                message: "must be at least 1".into(),
            });
        }
        let n = &self.default_noise;
        check_range(
            "filter.default_noise.along_fraction",
            n.along_fraction,
            0.0,
            1.0,
        )?;
        check_range(
            "filter.default_noise.lateral_fraction",
            n.lateral_fraction,
            0.0,
            1.0,
        )?;
        check_positive("filter.default_noise.min_sigma", n.min_sigma)?;
        check_positive("filter.default_noise.rotation_sigma", n.rotation_sigma)
    }
}

impl Default for FilterParams {
    fn default() -> Self {
        Self::vehicle()
    }
}

/// The 99.9 % point of the chi-square distribution with 6 degrees of freedom.
pub const CHI2_6DOF_999: f64 = 22.458;
