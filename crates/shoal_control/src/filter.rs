//! The relative-pose filter: an error-state extended Kalman filter on the pose of a watched
//! vehicle (or docking station) relative to the watcher, fed by the VIOVG estimator's
//! `camera_from_pattern` (the paper's Eq. 1) and driven by the watcher's own navigation.
//!
//! **State** (in the watcher-centred navigation frame: NED axes, origin at the watcher's body
//! origin): the target's relative position `p = p_target − p_own`, the target's velocity over
//! ground `v`, its attitude `nav_from_target` (a quaternion with a 3-vector error state,
//! left/nav-frame perturbation `q = exp(δθ) q̂`, Solà 2017 "Quaternion kinematics for the
//! error-state Kalman filter" §7) and its angular velocity `ω` (nav frame). Covariance order
//! `[p, v, δθ, ω]`, 12×12.
//!
//! **Model** (constant velocity and constant angular rate, white-noise acceleration; Bar-Shalom,
//! Li & Kirubarajan 2001, §6.2): `ṗ = v − v_own`, `v̇ = w_a`, `q̇ = ½ ω ⊗ q`, `ω̇ = w_α`; the
//! watcher's own velocity `v_own` (DVL rotated by the AHRS attitude) is a known input with white
//! noise `own_velocity_sigma`. Manoeuvres of the watcher itself therefore do not look like
//! target accelerations.
//!
//! **Measurement**: a pose estimate stamped with its *capture* time. With the mounts
//! `body_from_camera` (watcher) and `target_from_pattern` (target),
//! `body_from_target = body_from_camera · camera_from_pattern · pattern_from_target`, rotated into
//! the navigation frame with the watcher's attitude at the capture time. The estimator's 6×6
//! covariance (rotation vector then translation, perturbation in the camera frame, as
//! `shoal_vision::Estimate::covariance`, whose precise mode uses exactly this left increment
//! `R ← exp(ω) R`, `t ← t + δt`) is carried through the exact Jacobian of that chain;
//! without one a range-dependent default ([`MeasurementNoise`]) is used.
//!
//! **Gating**: the normalised innovation squared `NIS = yᵀ S⁻¹ y` (6 degrees of freedom) is
//! compared with a chi-square threshold, default 22.46 (the 99.9 % point of χ²₆); a measurement
//! above it is rejected as an outlier. After `reinit_after_rejections` consecutive rejections
//! the track is re-initialised from the newest measurement (the target manoeuvred or the
//! estimate was wrong).
//!
//! **Delayed and out-of-sequence measurements**: the filter keeps a short history (`history_s`)
//! of its inputs, measurements and posterior snapshots. A measurement whose capture time lies
//! before the newest processed event rolls the filter back to the snapshot just before that
//! time, applies the measurement there and re-propagates through every later input and
//! measurement ("re-filtering", Bar-Shalom 2002, "Update with out-of-sequence measurements in
//! tracking: exact solution"). The result is the same, bit for bit, as if the measurement had
//! arrived in order. Measurements older than the history are refused ([`MeasurementOutcome::TooOld`]).
//!
//! **Track state**: `Tentative` from initialisation until `confirm_count` consecutive accepted
//! measurements, then `Tracking`; `Lost` when no measurement was accepted for `lost_after_s` or the
//! position uncertainty exceeds `max_position_sigma`. A measurement on a track lost by staleness
//! whose prediction still explains it (it passes the gate, the position σ is within
//! `max_position_sigma`) resumes the track at once; any other measurement on a lost track
//! re-initialises it (tentative again). Reaching `Tracking` after a loss is a re-acquisition.

use std::collections::VecDeque;

use nalgebra::{Matrix3, Matrix6, SMatrix, UnitQuaternion, Vector3, Vector6};
use shoal_math::Pose;

use crate::nav::Navigation;
use crate::{ControlError, check_positive, check_range};

/// 12×12 covariance over `[p, v, δθ, ω]`.
pub type Covariance12 = SMatrix<f64, 12, 12>;
type Gain = SMatrix<f64, 12, 6>;
type H = SMatrix<f64, 6, 12>;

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
    /// camera x = body y, camera y = body z, design.md's convention), and a pattern at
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

/// `body_from_camera` rotation of a forward-looking camera (camera z = body x, camera x = body y,
/// camera y = body z), as in design.md.
#[must_use]
pub fn forward_camera_rotation() -> UnitQuaternion<f64> {
    let m = Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m))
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
/// The 99 % point of the chi-square distribution with 6 degrees of freedom.
pub const CHI2_6DOF_99: f64 = 16.812;

/// One pose estimate from the estimator, stamped with its capture time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseMeasurement {
    /// Capture time of the image, s (not the time the estimate became available).
    pub stamp: f64,
    /// `camera_from_pattern`.
    pub camera_from_pattern: Pose,
    /// 6×6 covariance, rotation vector then translation, camera-frame perturbation
    /// (`R = exp(δφ) R̂`, `t = t̂ + δt`); `None`: the filter's default noise.
    pub covariance: Option<Matrix6<f64>>,
}

/// What happened to one measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MeasurementOutcome {
    /// It started (or restarted) the track.
    Initialized,
    /// Passed the gate and was fused; `nis` is its normalised innovation squared.
    Accepted { nis: f64 },
    /// Failed the gate (an outlier) and was not fused.
    Rejected { nis: f64 },
    /// Too many consecutive rejections: the track was restarted from this one.
    Reinitialized { nis: f64 },
    /// Older than the kept history; ignored.
    TooOld,
    /// No own-navigation sample at or before its capture time; ignored.
    NoNavigation,
}

/// Track quality for the controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackState {
    /// Initialised, not yet confirmed by enough consistent measurements.
    Tentative,
    /// Confirmed and recently updated.
    Tracking,
    /// Nothing accepted for too long, or too uncertain; the output is a stale prediction.
    Lost,
}

/// A change of track state, for logging.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackEvent {
    /// The first measurement started the track.
    Initialized,
    /// The track became `Tracking` for the first time.
    Confirmed,
    /// The track became `Lost`.
    Lost,
    /// The track became `Tracking` again after a loss.
    Reacquired,
    /// Re-initialised after consecutive gate rejections.
    Reinitialized,
    /// A measurement was rejected by the gate.
    OutlierRejected,
}

/// The filter's answer at the current time.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackOutput {
    /// The caller's id of the watched target.
    pub target: usize,
    /// Time of this output, s.
    pub t: f64,
    pub state: TrackState,
    /// Target origin relative to the watcher's body origin, NED axes, m.
    pub position: Vector3<f64>,
    /// The same in the watcher's body frame (current own attitude), m.
    pub position_body: Vector3<f64>,
    /// Target velocity over ground, NED, m/s.
    pub velocity: Vector3<f64>,
    /// Target velocity minus own velocity, NED, m/s.
    pub relative_velocity: Vector3<f64>,
    /// Target attitude `nav_from_target`.
    pub nav_from_target: UnitQuaternion<f64>,
    /// Target angular velocity, NED axes, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Covariance over `[p, v, δθ, ω]`.
    pub covariance: Covariance12,
    /// √trace of the position covariance, m.
    pub position_sigma: f64,
    /// Time since the capture time of the last accepted measurement, s.
    pub staleness: f64,
    /// Consecutive gate rejections so far.
    pub consecutive_rejections: u32,
}

impl TrackOutput {
    /// Distance to the target's origin, m.
    #[must_use]
    pub fn range(&self) -> f64 {
        self.position.norm()
    }

    /// Horizontal range, m.
    #[must_use]
    pub fn horizontal_range(&self) -> f64 {
        self.position.xy().norm()
    }

    /// Bearing of the target from the watcher's bow in the body frame, rad (positive starboard).
    #[must_use]
    pub fn bearing_body(&self) -> f64 {
        self.position_body.y.atan2(self.position_body.x)
    }

    /// Target heading (yaw of `nav_from_target`), rad.
    #[must_use]
    pub fn target_yaw(&self) -> f64 {
        self.nav_from_target.euler_angles().2
    }

    /// Target course over ground from its velocity, rad, when it moves faster than `min_speed`.
    #[must_use]
    pub fn target_course(&self, min_speed: f64) -> Option<f64> {
        let h = self.velocity.xy();
        (h.norm() > min_speed).then(|| h.y.atan2(h.x))
    }
}

/// The filter's estimate proper.
#[derive(Debug, Clone, PartialEq)]
struct Estimate {
    t: f64,
    p: Vector3<f64>,
    v: Vector3<f64>,
    q: UnitQuaternion<f64>,
    w: Vector3<f64>,
    cov: Covariance12,
}

impl Estimate {
    /// √trace of the position covariance, m.
    fn position_sigma(&self) -> f64 {
        self.cov.fixed_view::<3, 3>(0, 0).trace().max(0.0).sqrt()
    }
}

/// Track bookkeeping, rolled back and replayed with the estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Book {
    state: Option<TrackState>,
    consecutive_accepted: u32,
    consecutive_rejected: u32,
    last_accepted_stamp: f64,
    ever_lost: bool,
    // Monotonic counters; the public events are their differences across a call.
    n_initialized: u32,
    n_confirmed: u32,
    n_lost: u32,
    n_reacquired: u32,
    n_reinitialized: u32,
    n_rejected: u32,
}

impl Book {
    fn new() -> Self {
        Self {
            state: None,
            consecutive_accepted: 0,
            consecutive_rejected: 0,
            last_accepted_stamp: f64::NEG_INFINITY,
            ever_lost: false,
            n_initialized: 0,
            n_confirmed: 0,
            n_lost: 0,
            n_reacquired: 0,
            n_reinitialized: 0,
            n_rejected: 0,
        }
    }
}

/// The watcher's motion input at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OwnSample {
    attitude: UnitQuaternion<f64>,
    velocity_nav: Vector3<f64>,
}

#[derive(Debug, Clone, PartialEq)]
struct Snapshot {
    t: f64,
    est: Option<Estimate>,
    book: Book,
    own: Option<OwnSample>,
}

#[derive(Debug, Clone, PartialEq)]
enum Event {
    Input { t: f64, own: OwnSample },
    Measurement(Box<PoseMeasurement>),
}

impl Event {
    fn time(&self) -> f64 {
        match self {
            Self::Input { t, .. } => *t,
            Self::Measurement(m) => m.stamp,
        }
    }
}

/// The relative-pose filter of one (watcher, target) pair. See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct RelativePoseFilter {
    params: FilterParams,
    geometry: FilterGeometry,
    target: usize,
    /// State before the first retained event.
    base: Snapshot,
    events: VecDeque<Event>,
    /// `snapshots[i]` is the state after `events[i]`.
    snapshots: VecDeque<Snapshot>,
    /// Counters as last reported to the caller.
    reported: Book,
}

impl RelativePoseFilter {
    /// A filter with no track yet for target `target` (the caller's id, echoed in the output).
    pub fn new(
        params: FilterParams,
        geometry: FilterGeometry,
        target: usize,
    ) -> Result<Self, ControlError> {
        params.validate()?;
        let finite = |p: &Pose| {
            p.translation.vector.iter().all(|x| x.is_finite())
                && p.rotation.coords.iter().all(|x| x.is_finite())
        };
        if !finite(&geometry.body_from_camera) || !finite(&geometry.target_from_pattern) {
            return Err(ControlError::NonFinite {
                what: "filter geometry (body_from_camera / target_from_pattern)".into(),
            });
        }
        Ok(Self {
            params,
            geometry,
            target,
            base: Snapshot {
                t: f64::NEG_INFINITY,
                est: None,
                book: Book::new(),
                own: None,
            },
            events: VecDeque::new(),
            snapshots: VecDeque::new(),
            reported: Book::new(),
        })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &FilterParams {
        &self.params
    }

    /// The caller's id of the watched target.
    #[must_use]
    pub fn target(&self) -> usize {
        self.target
    }

    fn latest(&self) -> &Snapshot {
        self.snapshots.back().unwrap_or(&self.base)
    }

    /// Time of the newest processed event, s (−∞ before the first).
    #[must_use]
    pub fn time(&self) -> f64 {
        self.latest().t
    }

    /// Advance to time `t` with the watcher's navigation at `t` (call once per control step,
    /// before the measurements that arrived in this step). Predicts through missed frames and
    /// marks the track lost when it has been stale or uncertain for too long. Returns the track
    /// events this caused.
    pub fn propagate(&mut self, t: f64, nav: &Navigation) -> Result<Vec<TrackEvent>, ControlError> {
        if !t.is_finite() || !nav.is_finite() {
            return Err(ControlError::NonFinite {
                what: "filter.propagate time or navigation".into(),
            });
        }
        if t < self.time() {
            return Err(ControlError::Invalid {
                what: "filter.propagate".into(),
                message: format!(
                    "time went backwards ({t} s after {} s); call with increasing t",
                    self.time()
                ),
            });
        }
        let ev = Event::Input {
            t,
            own: OwnSample {
                attitude: nav.attitude,
                velocity_nav: nav.velocity_nav(),
            },
        };
        let mut snap = self.latest().clone();
        apply(&self.params, &self.geometry, &mut snap, &ev);
        self.events.push_back(ev);
        self.snapshots.push_back(snap);
        self.trim();
        Ok(self.take_events())
    }

    /// Fuse one estimate, possibly late (its `stamp` before the filter's time) or out of
    /// sequence. The stamp must not lie in the future of the last `propagate`.
    pub fn update(
        &mut self,
        m: &PoseMeasurement,
    ) -> Result<(MeasurementOutcome, Vec<TrackEvent>), ControlError> {
        let pose_ok = m
            .camera_from_pattern
            .translation
            .vector
            .iter()
            .chain(m.camera_from_pattern.rotation.coords.iter())
            .all(|x| x.is_finite());
        let cov_ok = m.covariance.is_none_or(|c| c.iter().all(|x| x.is_finite()));
        if !m.stamp.is_finite() || !pose_ok || !cov_ok {
            return Err(ControlError::NonFinite {
                what: "pose measurement (stamp, camera_from_pattern or covariance)".into(),
            });
        }
        if self.events.is_empty() && self.base.t == f64::NEG_INFINITY {
            return Ok((MeasurementOutcome::NoNavigation, Vec::new()));
        }
        if m.stamp > self.time() + 1e-9 {
            return Err(ControlError::Invalid {
                what: "pose measurement stamp".into(),
                message: format!(
                    "{} s lies after the filter's time {} s; propagate to the current time first",
                    m.stamp,
                    self.time()
                ),
            });
        }
        // Insertion point: after every event at or before the stamp.
        let idx = self.events.partition_point(|e| e.time() <= m.stamp);
        if idx == 0 && (m.stamp < self.base.t || self.base.t == f64::NEG_INFINITY) {
            let outcome = if self.base.t == f64::NEG_INFINITY {
                MeasurementOutcome::NoNavigation
            } else {
                MeasurementOutcome::TooOld
            };
            return Ok((outcome, Vec::new()));
        }
        let ev = Event::Measurement(Box::new(*m));
        self.events.insert(idx, ev.clone());
        self.snapshots.truncate(idx);
        let mut snap = if idx == 0 {
            self.base.clone()
        } else {
            self.snapshots[idx - 1].clone()
        };
        let outcome = apply(&self.params, &self.geometry, &mut snap, &ev)
            .unwrap_or(MeasurementOutcome::NoNavigation);
        self.snapshots.push_back(snap.clone());
        for e in self.events.iter().skip(idx + 1) {
            apply(&self.params, &self.geometry, &mut snap, e);
            self.snapshots.push_back(snap.clone());
        }
        self.trim();
        Ok((outcome, self.take_events()))
    }

    /// The track at the filter's current time, or `None` before the first measurement. The
    /// watcher's latest attitude gives `position_body`.
    #[must_use]
    pub fn output(&self) -> Option<TrackOutput> {
        let s = self.latest();
        let est = s.est.as_ref()?;
        let state = s.book.state?;
        let own = s.own?;
        let cov = est.cov;
        Some(TrackOutput {
            target: self.target,
            t: s.t,
            state,
            position: est.p,
            position_body: own.attitude.inverse() * est.p,
            velocity: est.v,
            relative_velocity: est.v - own.velocity_nav,
            nav_from_target: est.q,
            angular_velocity: est.w,
            covariance: cov,
            position_sigma: est.position_sigma(),
            staleness: (s.t - s.book.last_accepted_stamp).max(0.0),
            consecutive_rejections: s.book.consecutive_rejected,
        })
    }

    /// Drop events older than the history window (keeping the snapshot before the oldest kept).
    fn trim(&mut self) {
        let horizon = self.time() - self.params.history_s;
        while self.events.len() > 1 && self.events[0].time() < horizon {
            self.events.pop_front();
            if let Some(s) = self.snapshots.pop_front() {
                self.base = s;
            }
        }
    }

    fn take_events(&mut self) -> Vec<TrackEvent> {
        let now = self.latest().book;
        let old = self.reported;
        let mut out = Vec::new();
        let mut push = |n_new: u32, n_old: u32, e: TrackEvent| {
            for _ in n_old..n_new {
                out.push(e);
            }
        };
        push(
            now.n_initialized,
            old.n_initialized,
            TrackEvent::Initialized,
        );
        push(now.n_rejected, old.n_rejected, TrackEvent::OutlierRejected);
        push(
            now.n_reinitialized,
            old.n_reinitialized,
            TrackEvent::Reinitialized,
        );
        push(now.n_confirmed, old.n_confirmed, TrackEvent::Confirmed);
        push(now.n_lost, old.n_lost, TrackEvent::Lost);
        push(now.n_reacquired, old.n_reacquired, TrackEvent::Reacquired);
        self.reported = now;
        out
    }
}

/// Apply one event to a snapshot; returns the outcome for measurements.
fn apply(
    params: &FilterParams,
    geometry: &FilterGeometry,
    snap: &mut Snapshot,
    ev: &Event,
) -> Option<MeasurementOutcome> {
    match ev {
        Event::Input { t, own } => {
            let input = snap.own.unwrap_or(*own);
            if let Some(est) = snap.est.as_mut() {
                predict(params, est, &input, *t);
            }
            snap.own = Some(*own);
            snap.t = *t;
            check_lost(params, snap);
            None
        }
        Event::Measurement(m) => {
            let Some(own) = snap.own else {
                return Some(MeasurementOutcome::NoNavigation);
            };
            snap.t = snap.t.max(m.stamp);
            let (z_p, z_q, r) = measurement_in_nav(params, geometry, &own, m);
            let outcome = match snap.est.as_mut() {
                Some(est) if snap.book.state != Some(TrackState::Lost) => {
                    predict(params, est, &own, m.stamp);
                    let (nis, k, y, s_inv_ok) = innovation(est, &z_p, &z_q, &r);
                    if s_inv_ok && nis <= params.gate_chi2 {
                        correct(est, &k, &y, &r);
                        accept(params, &mut snap.book, m.stamp);
                        MeasurementOutcome::Accepted { nis }
                    } else {
                        let b = &mut snap.book;
                        b.n_rejected += 1;
                        b.consecutive_rejected += 1;
                        b.consecutive_accepted = 0;
                        let restart = b.state == Some(TrackState::Tentative)
                            || b.consecutive_rejected >= params.reinit_after_rejections;
                        if restart {
                            *est = initial_estimate(params, &own, m.stamp, &z_p, &z_q, &r);
                            b.n_reinitialized += 1;
                            start_track(&mut snap.book, m.stamp);
                            MeasurementOutcome::Reinitialized { nis }
                        } else {
                            MeasurementOutcome::Rejected { nis }
                        }
                    }
                }
                // A track lost by staleness alone is resumed by a measurement its prediction
                // still explains (the target was hidden and carried on as predicted); any other
                // measurement without a live track starts one.
                lost => {
                    let resumed =
                        lost.and_then(|est| resume(params, est, &own, m.stamp, &z_p, &z_q, &r));
                    if let Some((est, nis)) = resumed {
                        snap.est = Some(est);
                        accept(params, &mut snap.book, m.stamp);
                        confirm(&mut snap.book);
                        MeasurementOutcome::Accepted { nis }
                    } else {
                        snap.est = Some(initial_estimate(params, &own, m.stamp, &z_p, &z_q, &r));
                        snap.book.n_initialized += 1;
                        start_track(&mut snap.book, m.stamp);
                        MeasurementOutcome::Initialized
                    }
                }
            };
            // A single measurement may already confirm (confirm_count = 1).
            if snap.book.state == Some(TrackState::Tentative)
                && snap.book.consecutive_accepted >= params.confirm_count
            {
                confirm(&mut snap.book);
            }
            Some(outcome)
        }
    }
}

/// A lost estimate predicted to `stamp` and corrected by the measurement, with its NIS, when
/// the estimate is still within `max_position_sigma` and the measurement passes the gate.
fn resume(
    params: &FilterParams,
    est: &Estimate,
    own: &OwnSample,
    stamp: f64,
    z_p: &Vector3<f64>,
    z_q: &UnitQuaternion<f64>,
    r: &Matrix6<f64>,
) -> Option<(Estimate, f64)> {
    if est.position_sigma() > params.max_position_sigma {
        return None;
    }
    let mut resumed = est.clone();
    predict(params, &mut resumed, own, stamp);
    let (nis, k, y, ok) = innovation(&resumed, z_p, z_q, r);
    if !(ok && nis <= params.gate_chi2) {
        return None;
    }
    correct(&mut resumed, &k, &y, r);
    Some((resumed, nis))
}

fn start_track(b: &mut Book, stamp: f64) {
    b.state = Some(TrackState::Tentative);
    b.consecutive_accepted = 1;
    b.consecutive_rejected = 0;
    b.last_accepted_stamp = stamp;
}

fn accept(params: &FilterParams, b: &mut Book, stamp: f64) {
    b.consecutive_accepted += 1;
    b.consecutive_rejected = 0;
    b.last_accepted_stamp = b.last_accepted_stamp.max(stamp);
    if b.state == Some(TrackState::Tentative) && b.consecutive_accepted >= params.confirm_count {
        confirm(b);
    }
}

fn confirm(b: &mut Book) {
    b.state = Some(TrackState::Tracking);
    if b.ever_lost {
        b.n_reacquired += 1;
    } else if b.n_confirmed == 0 {
        b.n_confirmed += 1;
    }
}

fn check_lost(params: &FilterParams, snap: &mut Snapshot) {
    let Some(est) = snap.est.as_ref() else {
        return;
    };
    if snap.book.state == Some(TrackState::Lost) || snap.book.state.is_none() {
        return;
    }
    let stale = snap.t - snap.book.last_accepted_stamp > params.lost_after_s;
    let sigma = est.position_sigma();
    if stale || sigma > params.max_position_sigma {
        snap.book.state = Some(TrackState::Lost);
        snap.book.ever_lost = true;
        snap.book.n_lost += 1;
        snap.book.consecutive_accepted = 0;
    }
}

/// Propagate the estimate to `t` with the watcher's motion `own` held over the interval.
fn predict(params: &FilterParams, est: &mut Estimate, own: &OwnSample, t: f64) {
    let dt = t - est.t;
    if dt <= 0.0 {
        return;
    }
    est.p += (est.v - own.velocity_nav) * dt;
    let dq = UnitQuaternion::from_scaled_axis(est.w * dt);
    est.q = dq * est.q;
    est.t = t;
    let i3 = Matrix3::identity();
    let mut f = Covariance12::identity();
    f.fixed_view_mut::<3, 3>(0, 3).copy_from(&(i3 * dt));
    f.fixed_view_mut::<3, 3>(6, 6)
        .copy_from(dq.to_rotation_matrix().matrix());
    f.fixed_view_mut::<3, 3>(6, 9).copy_from(&(i3 * dt));
    // Process noise: isotropic white acceleration, plus the roll-axis term along the target's
    // own x axis in the navigation frame (`x xᵀ`).
    let roll_axis = est.q * Vector3::x();
    let q_pos = i3 * params.accel_psd;
    let q_ang =
        i3 * params.angular_accel_psd + roll_axis * roll_axis.transpose() * params.roll_accel_psd;
    let (d2, d3) = (dt * dt, dt * dt * dt);
    let s2 = params.own_velocity_sigma * params.own_velocity_sigma;
    let mut q = Covariance12::zeros();
    for (o, psd, extra) in [
        (0usize, q_pos, i3 * (s2 * d2)),
        (6usize, q_ang, Matrix3::zeros()),
    ] {
        q.fixed_view_mut::<3, 3>(o, o)
            .copy_from(&(psd * (d3 / 3.0) + extra));
        q.fixed_view_mut::<3, 3>(o, o + 3)
            .copy_from(&(psd * (d2 / 2.0)));
        q.fixed_view_mut::<3, 3>(o + 3, o)
            .copy_from(&(psd * (d2 / 2.0)));
        q.fixed_view_mut::<3, 3>(o + 3, o + 3)
            .copy_from(&(psd * dt));
    }
    est.cov = f * est.cov * f.transpose() + q;
    est.cov = (est.cov + est.cov.transpose()) * 0.5;
}

/// The measurement in the navigation frame: relative position, attitude and its 6×6 covariance
/// `[position, rotation]`.
fn measurement_in_nav(
    params: &FilterParams,
    geometry: &FilterGeometry,
    own: &OwnSample,
    m: &PoseMeasurement,
) -> (Vector3<f64>, UnitQuaternion<f64>, Matrix6<f64>) {
    let cam_from_pat = &m.camera_from_pattern;
    let pat_from_target = geometry.target_from_pattern.inverse();
    let body_from_target = geometry.body_from_camera * cam_from_pat * pat_from_target;
    let z_p = own.attitude * body_from_target.translation.vector;
    let z_q = own.attitude * body_from_target.rotation;
    // Camera-frame covariance [δφ, δt].
    let sigma = m.covariance.unwrap_or_else(|| {
        let n = &params.default_noise;
        let d = cam_from_pat.translation.vector.norm();
        let lat = (n.lateral_fraction * d).max(n.min_sigma);
        let along = (n.along_fraction * d).max(n.min_sigma);
        let rs = n.rotation_sigma * n.rotation_sigma;
        Matrix6::from_diagonal(&Vector6::new(
            rs,
            rs,
            rs,
            lat * lat,
            lat * lat,
            along * along,
        ))
    });
    let a = (own.attitude * geometry.body_from_camera.rotation)
        .to_rotation_matrix()
        .into_inner();
    let lever = cam_from_pat.rotation * pat_from_target.translation.vector;
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-a * lever.cross_matrix()));
    j.fixed_view_mut::<3, 3>(0, 3).copy_from(&a);
    j.fixed_view_mut::<3, 3>(3, 0).copy_from(&a);
    let r = j * sigma * j.transpose();
    (z_p, z_q, (r + r.transpose()) * 0.5)
}

fn h_matrix() -> H {
    let mut h = H::zeros();
    h.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&Matrix3::identity());
    h.fixed_view_mut::<3, 3>(3, 6)
        .copy_from(&Matrix3::identity());
    h
}

/// NIS, gain, innovation and whether S was invertible.
fn innovation(
    est: &Estimate,
    z_p: &Vector3<f64>,
    z_q: &UnitQuaternion<f64>,
    r: &Matrix6<f64>,
) -> (f64, Gain, Vector6<f64>, bool) {
    let h = h_matrix();
    let dp = z_p - est.p;
    let dth = (z_q * est.q.inverse()).scaled_axis();
    let y = Vector6::new(dp.x, dp.y, dp.z, dth.x, dth.y, dth.z);
    let s = h * est.cov * h.transpose() + r;
    let Some(s_inv) = s.try_inverse() else {
        return (f64::INFINITY, Gain::zeros(), y, false);
    };
    let nis = (y.transpose() * s_inv * y)[(0, 0)];
    let k = est.cov * h.transpose() * s_inv;
    (nis, k, y, nis.is_finite())
}

/// Joseph-form update and error-state injection.
fn correct(est: &mut Estimate, k: &Gain, y: &Vector6<f64>, r: &Matrix6<f64>) {
    let dx = k * y;
    est.p += dx.fixed_rows::<3>(0);
    est.v += dx.fixed_rows::<3>(3);
    est.q = UnitQuaternion::from_scaled_axis(dx.fixed_rows::<3>(6).into_owned()) * est.q;
    est.w += dx.fixed_rows::<3>(9);
    let ikh = Covariance12::identity() - k * h_matrix();
    est.cov = ikh * est.cov * ikh.transpose() + k * r * k.transpose();
    est.cov = (est.cov + est.cov.transpose()) * 0.5;
}

fn initial_estimate(
    params: &FilterParams,
    own: &OwnSample,
    t: f64,
    z_p: &Vector3<f64>,
    z_q: &UnitQuaternion<f64>,
    r: &Matrix6<f64>,
) -> Estimate {
    let v = match params.initial_velocity {
        InitialVelocity::Zero => Vector3::zeros(),
        InitialVelocity::OwnVelocity => own.velocity_nav,
    };
    let mut cov = Covariance12::zeros();
    cov.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&r.fixed_view::<3, 3>(0, 0));
    cov.fixed_view_mut::<3, 3>(0, 6)
        .copy_from(&r.fixed_view::<3, 3>(0, 3));
    cov.fixed_view_mut::<3, 3>(6, 0)
        .copy_from(&r.fixed_view::<3, 3>(3, 0));
    cov.fixed_view_mut::<3, 3>(6, 6)
        .copy_from(&r.fixed_view::<3, 3>(3, 3));
    let sv = params.initial_velocity_sigma.powi(2);
    let sw = params.initial_angular_rate_sigma.powi(2);
    cov.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(Matrix3::identity() * sv));
    cov.fixed_view_mut::<3, 3>(9, 9)
        .copy_from(&(Matrix3::identity() * sw));
    Estimate {
        t,
        p: *z_p,
        v,
        q: *z_q,
        w: Vector3::zeros(),
        cov,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::Translation3;
    use rand::SeedableRng;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand_distr::{Distribution, StandardNormal};

    /// Test geometry: nose camera 0.6 m ahead, pattern 0.5 m behind the target's origin.
    pub(crate) fn geometry() -> FilterGeometry {
        FilterGeometry::forward_camera(0.6, -0.5)
    }

    /// The true `camera_from_pattern` for given world poses of watcher and target.
    pub(crate) fn true_measurement(
        g: &FilterGeometry,
        world_from_own: &Pose,
        world_from_target: &Pose,
    ) -> Pose {
        (world_from_own * g.body_from_camera).inverse() * world_from_target * g.target_from_pattern
    }

    /// Perturb a pose with camera-frame noise of diagonal σ `[rot; trans]`.
    pub(crate) fn perturb(pose: &Pose, sigma: &Vector6<f64>, rng: &mut Xoshiro256PlusPlus) -> Pose {
        let mut n = [0.0; 6];
        for (k, x) in n.iter_mut().enumerate() {
            let z: f64 = StandardNormal.sample(rng);
            *x = z * sigma[k];
        }
        let dr = UnitQuaternion::from_scaled_axis(Vector3::new(n[0], n[1], n[2]));
        Pose::from_parts(
            Translation3::from(pose.translation.vector + Vector3::new(n[3], n[4], n[5])),
            dr * pose.rotation,
        )
    }

    pub(crate) fn sigma6() -> Vector6<f64> {
        let r = 2.0_f64.to_radians();
        Vector6::new(r, r, r, 0.02, 0.02, 0.08)
    }

    /// A scenario: the watcher at 1.5 m/s turning slowly (0.05 rad/s), the target 8 m ahead on a
    /// straight line at 1.4 m/s; both integrated with the same zero-order hold as the filter.
    pub(crate) struct Scenario {
        pub dt: f64,
        pub k: usize,
        own_pos: Vector3<f64>,
        own_yaw: f64,
        target_pos: Vector3<f64>,
        target_vel: Vector3<f64>,
        pub yaw_rate: f64,
        /// Target white-noise acceleration PSD (m²/s³) and its generator, if any.
        process: Option<(f64, Xoshiro256PlusPlus)>,
        /// Target roll oscillation: amplitude (rad) and period (s).
        pub roll: Option<(f64, f64)>,
    }

    impl Scenario {
        pub fn new() -> Self {
            Self {
                dt: 0.05,
                k: 0,
                own_pos: Vector3::new(0.0, 0.0, 5.0),
                own_yaw: 0.0,
                target_pos: Vector3::new(8.0, 0.5, 5.3),
                target_vel: Vector3::new(1.4, 0.1, 0.0),
                yaw_rate: 0.05,
                process: None,
                roll: None,
            }
        }
        /// The same with a target that accelerates randomly (white noise of PSD `psd`).
        pub fn with_process_noise(psd: f64, seed: u64) -> Self {
            Self {
                process: Some((psd, Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5eed))),
                ..Self::new()
            }
        }
        pub fn t(&self) -> f64 {
            self.k as f64 * self.dt
        }
        pub fn nav(&self) -> Navigation {
            Navigation::from_euler(
                self.own_pos,
                0.0,
                0.0,
                self.own_yaw,
                Vector3::new(1.5, 0.0, 0.0),
                Vector3::new(0.0, 0.0, self.yaw_rate),
            )
        }
        pub fn world_from_own(&self) -> Pose {
            Pose::from_parts(
                Translation3::from(self.own_pos),
                UnitQuaternion::from_euler_angles(0.0, 0.0, self.own_yaw),
            )
        }
        pub fn world_from_target(&self) -> Pose {
            Pose::from_parts(
                Translation3::from(self.target_pos),
                UnitQuaternion::from_euler_angles(
                    self.roll.map_or(0.0, |(a, period)| {
                        a * (std::f64::consts::TAU * self.t() / period).sin()
                    }),
                    0.0,
                    self.target_vel.y.atan2(self.target_vel.x),
                ),
            )
        }
        pub fn true_relative(&self) -> Vector3<f64> {
            self.target_pos - self.own_pos
        }
        pub fn step(&mut self) {
            let v_own = self.nav().velocity_nav();
            self.own_pos += v_own * self.dt;
            self.own_yaw += self.yaw_rate * self.dt;
            self.target_pos += self.target_vel * self.dt;
            if let Some((psd, rng)) = self.process.as_mut() {
                let sd = (*psd * self.dt).sqrt();
                for i in 0..3 {
                    let z: f64 = StandardNormal.sample(rng);
                    self.target_vel[i] += sd * z;
                }
            }
            self.k += 1;
        }
    }

    fn measurement(s: &Scenario, rng: &mut Xoshiro256PlusPlus) -> PoseMeasurement {
        let g = geometry();
        let truth = true_measurement(&g, &s.world_from_own(), &s.world_from_target());
        let sig = sigma6();
        PoseMeasurement {
            stamp: s.t(),
            camera_from_pattern: perturb(&truth, &sig, rng),
            covariance: Some(Matrix6::from_diagonal(&sig.component_mul(&sig))),
        }
    }

    /// NEES of `[p, v]` of an output against the scenario's truth.
    fn nees_pv(out: &TrackOutput, s: &Scenario) -> f64 {
        let dp = out.position - s.true_relative();
        let dv = out.velocity - s.target_vel;
        let e = Vector6::new(dp.x, dp.y, dp.z, dv.x, dv.y, dv.z);
        let p6: Matrix6<f64> = out.covariance.fixed_view::<6, 6>(0, 0).into_owned();
        (e.transpose() * p6.try_inverse().unwrap() * e)[(0, 0)]
    }

    /// Statistics of 30 seeded runs of 20 s (10 Hz estimates, 20 Hz propagation, watcher
    /// turning), averaged over the seeds; "late" is the last 10 s.
    struct RunStats {
        early_position_error: f64,
        late_position_error: f64,
        late_raw_error: f64,
        final_velocity_error: f64,
        final_velocity_sigma: f64,
        mean_nees: f64,
    }

    fn run_seeds(params: FilterParams, truth_psd: Option<f64>) -> RunStats {
        let mut st = RunStats {
            early_position_error: 0.0,
            late_position_error: 0.0,
            late_raw_error: 0.0,
            final_velocity_error: 0.0,
            final_velocity_sigma: 0.0,
            mean_nees: 0.0,
        };
        let (mut nees_n, mut raw_n, mut late_n) = (0usize, 0usize, 0usize);
        let runs = 30;
        for seed in 0..runs {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut f = RelativePoseFilter::new(params, geometry(), 7).unwrap();
            let mut s = match truth_psd {
                Some(psd) => Scenario::with_process_noise(psd, seed),
                None => Scenario::new(),
            };
            let (mut early, mut n_early) = (0.0, 0.0);
            for _ in 0..400 {
                f.propagate(s.t(), &s.nav()).unwrap();
                let measured = s.k.is_multiple_of(2);
                if measured {
                    let m = measurement(&s, &mut rng);
                    f.update(&m).unwrap();
                    if s.t() >= 10.0 {
                        let nav = s.nav();
                        let own = OwnSample {
                            attitude: nav.attitude,
                            velocity_nav: nav.velocity_nav(),
                        };
                        let (zp, _, _) = measurement_in_nav(&params, &geometry(), &own, &m);
                        st.late_raw_error += (zp - s.true_relative()).norm();
                        raw_n += 1;
                    }
                }
                let out = f.output().unwrap();
                let err = (out.position - s.true_relative()).norm();
                if s.t() < 1.0 {
                    early += err;
                    n_early += 1.0;
                }
                if s.t() >= 10.0 {
                    st.late_position_error += err;
                    late_n += 1;
                    st.mean_nees += nees_pv(&out, &s);
                    nees_n += 1;
                }
                s.step();
            }
            let out = f.output().unwrap();
            assert_eq!(out.state, TrackState::Tracking);
            assert_eq!(out.target, 7);
            st.early_position_error += early / n_early / runs as f64;
            st.final_velocity_error += (out.velocity - s.target_vel).norm() / runs as f64;
            st.final_velocity_sigma +=
                out.covariance.fixed_view::<3, 3>(3, 3).trace().sqrt() / runs as f64;
        }
        st.late_position_error /= late_n as f64;
        st.late_raw_error /= raw_n as f64;
        st.mean_nees /= nees_n as f64;
        st
    }

    /// Convergence on noisy constant-velocity data, with a filter tuned for a steady target
    /// (accel PSD 1e-4): the track is confirmed, the position error over the last 10 s is below
    /// half the first second's and below 40 % of the raw estimates' own error, and the velocity
    /// (never measured; its prior, the watcher's own, is 0.14 m/s off) ends within 0.03 m/s.
    #[test]
    fn converges_on_constant_velocity_data() {
        let params = FilterParams {
            accel_psd: 1e-4,
            ..FilterParams::vehicle()
        };
        let st = run_seeds(params, None);
        eprintln!(
            "early {:.4} late {:.4} raw {:.4} v {:.4} nees {:.2}",
            st.early_position_error,
            st.late_position_error,
            st.late_raw_error,
            st.final_velocity_error,
            st.mean_nees
        );
        assert!(st.late_position_error < 0.5 * st.early_position_error);
        assert!(st.late_position_error < 0.4 * st.late_raw_error);
        assert!(st.final_velocity_error < 0.03);
    }

    /// Consistency: when the target really accelerates as the filter's model says (white noise of
    /// the default PSD 0.02 m²/s³), the mean NEES of `[p, v]` over 30 seeds and the last 10 s
    /// lies in a plausible band for 6 degrees of freedom (4 … 8, expected 6), the velocity error
    /// is within 1.5× its own σ, and the filtered position beats the raw estimates.
    #[test]
    fn covariance_is_consistent() {
        let params = FilterParams::vehicle();
        let st = run_seeds(params, Some(params.accel_psd));
        eprintln!(
            "late {:.4} raw {:.4} v {:.4} (σ {:.4}) nees {:.2}",
            st.late_position_error,
            st.late_raw_error,
            st.final_velocity_error,
            st.final_velocity_sigma,
            st.mean_nees
        );
        assert!(
            (4.0..8.0).contains(&st.mean_nees),
            "mean NEES {}",
            st.mean_nees
        );
        assert!(st.final_velocity_error < 1.5 * st.final_velocity_sigma);
        assert!(st.late_position_error < st.late_raw_error);
    }

    /// A gross outlier (the pose 3 m off) is rejected by the chi-square gate, counted as an
    /// outlier event, and does not move the estimate; the next good measurement is accepted.
    #[test]
    fn rejects_gross_outlier() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut f = RelativePoseFilter::new(FilterParams::vehicle(), geometry(), 0).unwrap();
        let mut s = Scenario::new();
        for _ in 0..100 {
            f.propagate(s.t(), &s.nav()).unwrap();
            f.update(&measurement(&s, &mut rng)).unwrap();
            s.step();
        }
        f.propagate(s.t(), &s.nav()).unwrap();
        let before = f.output().unwrap().position;
        let mut bad = measurement(&s, &mut rng);
        bad.camera_from_pattern.translation.vector += Vector3::new(3.0, 0.0, 0.0);
        let (outcome, events) = f.update(&bad).unwrap();
        assert!(
            matches!(outcome, MeasurementOutcome::Rejected { nis } if nis > 100.0),
            "{outcome:?}"
        );
        assert_eq!(events, vec![TrackEvent::OutlierRejected]);
        assert_eq!(f.output().unwrap().position, before);
        let (ok, _) = f.update(&measurement(&s, &mut rng)).unwrap();
        assert!(matches!(ok, MeasurementOutcome::Accepted { .. }));
        assert_eq!(f.output().unwrap().state, TrackState::Tracking);
    }

    /// Through a gap of missed frames the filter keeps predicting: staleness grows with the time
    /// since the last accepted estimate, the position σ grows, the prediction stays within
    /// 0.3 m of the truth for 1.5 s; after `lost_after_s` = 3 s the track is lost (one `Lost`
    /// event), and when estimates of the target, which carried on as predicted, return, the
    /// first one resumes the track (`Reacquired` at once).
    /// A torpedo target rolling ±10° with a 1.5 s period (what a REMUS does after a throttle
    /// change) stays tracked with the default roll-axis process noise: no re-initialisation and
    /// hardly any rejection in 20 s. Without it (`roll_accel_psd` 0) the gate rejects the roll
    /// and the track is re-initialised.
    #[test]
    fn rolling_target_stays_tracked() {
        let run = |params: FilterParams| {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
            let mut f = RelativePoseFilter::new(params, geometry(), 0).unwrap();
            let mut s = Scenario {
                roll: Some((10f64.to_radians(), 1.5)),
                ..Scenario::new()
            };
            let (mut rejected, mut reinit) = (0, 0);
            for k in 0..400 {
                f.propagate(s.t(), &s.nav()).unwrap();
                if k % 2 == 0 {
                    for e in f.update(&measurement(&s, &mut rng)).unwrap().1 {
                        rejected += usize::from(e == TrackEvent::OutlierRejected);
                        reinit += usize::from(e == TrackEvent::Reinitialized);
                    }
                }
                s.step();
            }
            (rejected, reinit)
        };
        let (rejected, reinit) = run(FilterParams::vehicle());
        assert_eq!(reinit, 0);
        assert!(rejected <= 2, "{rejected} of 200 rejected");
        let (rejected, reinit) = run(FilterParams {
            roll_accel_psd: 0.0,
            ..FilterParams::vehicle()
        });
        assert!(
            reinit > 0 && rejected > 20,
            "{rejected} rejected, {reinit} re-initialised"
        );
    }

    /// A lost track whose target did *not* carry on as predicted (here it moved 3 m sideways
    /// while hidden) is not resumed: the measurement fails the gate, the track is re-initialised
    /// and re-acquired only after `confirm_count` = 3 consistent measurements.
    #[test]
    fn lost_track_of_a_moved_target_is_reinitialised() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut f = RelativePoseFilter::new(FilterParams::vehicle(), geometry(), 0).unwrap();
        let mut s = Scenario::new();
        for _ in 0..100 {
            f.propagate(s.t(), &s.nav()).unwrap();
            f.update(&measurement(&s, &mut rng)).unwrap();
            s.step();
        }
        for _ in 0..65 {
            f.propagate(s.t(), &s.nav()).unwrap();
            s.step();
        }
        assert_eq!(f.output().unwrap().state, TrackState::Lost);
        s.target_pos.y += 3.0;
        let mut events = Vec::new();
        for _ in 0..3 {
            events.extend(f.propagate(s.t(), &s.nav()).unwrap());
            events.extend(f.update(&measurement(&s, &mut rng)).unwrap().1);
            s.step();
        }
        assert_eq!(
            events,
            vec![TrackEvent::Initialized, TrackEvent::Reacquired]
        );
        let out = f.output().unwrap();
        assert_eq!(out.state, TrackState::Tracking);
        assert!((out.position - s.true_relative()).norm() < 0.3);
    }

    #[test]
    fn predicts_through_gap_then_loses_and_reacquires() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let mut f = RelativePoseFilter::new(FilterParams::vehicle(), geometry(), 0).unwrap();
        let mut s = Scenario::new();
        let mut all_events = Vec::new();
        for _ in 0..200 {
            all_events.extend(f.propagate(s.t(), &s.nav()).unwrap());
            all_events.extend(f.update(&measurement(&s, &mut rng)).unwrap().1);
            s.step();
        }
        assert_eq!(
            all_events,
            vec![TrackEvent::Initialized, TrackEvent::Confirmed]
        );
        let t_last = s.t() - s.dt;
        let mut prev_stale = 0.0;
        let mut prev_sigma = 0.0;
        let mut lost_at = None;
        for _ in 0..80 {
            let ev = f.propagate(s.t(), &s.nav()).unwrap();
            let out = f.output().unwrap();
            approx::assert_relative_eq!(out.staleness, s.t() - t_last, epsilon = 1e-9);
            assert!(out.staleness > prev_stale && out.position_sigma > prev_sigma);
            prev_stale = out.staleness;
            prev_sigma = out.position_sigma;
            if out.staleness <= 1.5 {
                let err = (out.position - s.true_relative()).norm();
                assert!(
                    err < 0.3,
                    "prediction error {err} at staleness {}",
                    out.staleness
                );
            }
            if ev.contains(&TrackEvent::Lost) {
                assert!(lost_at.is_none());
                lost_at = Some(out.staleness);
                assert_eq!(out.state, TrackState::Lost);
            }
            s.step();
        }
        let lost_at = lost_at.expect("track must be lost after 3 s");
        assert!((3.0..3.1).contains(&lost_at), "lost at {lost_at}");
        let mut events = Vec::new();
        for _ in 0..3 {
            events.extend(f.propagate(s.t(), &s.nav()).unwrap());
            let (o, e) = f.update(&measurement(&s, &mut rng)).unwrap();
            events.extend(e);
            let _ = o;
            s.step();
        }
        // The target carried on as predicted: the first measurement resumes the track.
        assert_eq!(events, vec![TrackEvent::Reacquired]);
        assert_eq!(f.output().unwrap().state, TrackState::Tracking);
    }

    /// A delayed measurement (arriving 150 ms = 3 steps after capture) and out-of-sequence
    /// arrivals (two estimates swapped) give exactly the same filter state, bit for bit, as the
    /// same measurements processed in order.
    #[test]
    fn delayed_measurements_equal_in_order() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut s = Scenario::new();
        let mut navs = Vec::new();
        let mut meas = Vec::new();
        for _ in 0..120 {
            navs.push((s.t(), s.nav()));
            meas.push((s.k.is_multiple_of(2)).then(|| measurement(&s, &mut rng)));
            s.step();
        }
        let mut in_order = RelativePoseFilter::new(FilterParams::vehicle(), geometry(), 0).unwrap();
        for (k, (t, nav)) in navs.iter().enumerate() {
            in_order.propagate(*t, nav).unwrap();
            if let Some(m) = &meas[k] {
                in_order.update(m).unwrap();
            }
        }
        let mut delayed = RelativePoseFilter::new(FilterParams::vehicle(), geometry(), 0).unwrap();
        let latency = 3;
        for (k, (t, nav)) in navs.iter().enumerate() {
            delayed.propagate(*t, nav).unwrap();
            // Deliver what was captured `latency` steps ago; swap the pair at steps 40/42.
            let order: Vec<usize> = match k.checked_sub(latency) {
                Some(44) => vec![42, 44],
                Some(j) if j != 42 => vec![j],
                _ => vec![],
            };
            for j in order {
                if let Some(m) = &meas[j] {
                    delayed.update(m).unwrap();
                }
            }
        }
        for m in meas.iter().skip(navs.len() - latency).flatten() {
            delayed.update(m).unwrap();
        }
        let (a, b) = (in_order.output().unwrap(), delayed.output().unwrap());
        assert_eq!(a.position, b.position);
        assert_eq!(a.velocity, b.velocity);
        assert_eq!(a.nav_from_target, b.nav_from_target);
        assert_eq!(a.covariance, b.covariance);
        assert_eq!(a.state, b.state);
    }

    /// Measurements older than the history are refused; bad input gives an error, not a panic.
    #[test]
    fn too_old_and_bad_input() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        let mut f = RelativePoseFilter::new(FilterParams::vehicle(), geometry(), 0).unwrap();
        let mut s = Scenario::new();
        let early = measurement(&s, &mut rng);
        let (o, _) = f.update(&early).unwrap();
        assert_eq!(o, MeasurementOutcome::NoNavigation);
        for _ in 0..60 {
            f.propagate(s.t(), &s.nav()).unwrap();
            s.step();
        }
        assert_eq!(f.update(&early).unwrap().0, MeasurementOutcome::TooOld);
        let mut future = early;
        future.stamp = 100.0;
        assert!(f.update(&future).is_err());
        let mut nan = early;
        nan.stamp = f64::NAN;
        assert!(f.update(&nan).is_err());
        assert!(f.propagate(0.0, &s.nav()).is_err());
        let mut p = FilterParams::vehicle();
        p.gate_chi2 = -1.0;
        assert!(
            RelativePoseFilter::new(p, geometry(), 0)
                .unwrap_err()
                .to_string()
                .contains("gate_chi2")
        );
    }

    /// The covariance Jacobian matches a numerical one: perturbing `camera_from_pattern` in the
    /// camera frame moves the nav-frame measurement as `J δ` predicts.
    #[test]
    fn measurement_jacobian_matches_finite_differences() {
        let g = geometry();
        let own = OwnSample {
            attitude: UnitQuaternion::from_euler_angles(0.1, -0.05, 0.7),
            velocity_nav: Vector3::zeros(),
        };
        let base = Pose::from_parts(
            Translation3::new(0.3, -0.2, 7.0),
            UnitQuaternion::from_euler_angles(0.2, 0.4, -0.3),
        );
        let params = FilterParams::vehicle();
        let mk = |p: Pose, cov: Matrix6<f64>| PoseMeasurement {
            stamp: 0.0,
            camera_from_pattern: p,
            covariance: Some(cov),
        };
        let (zp0, zq0, _) = measurement_in_nav(&params, &g, &own, &mk(base, Matrix6::zeros()));
        let h = 1e-6;
        for i in 0..6 {
            // Covariance e_i e_iᵀ gives R = J e_i (J e_i)ᵀ: its diagonal square-roots are |J e_i|.
            let mut e = Matrix6::zeros();
            e[(i, i)] = 1.0;
            let (_, _, r) = measurement_in_nav(&params, &g, &own, &mk(base, e));
            let mut d = [0.0; 6];
            d[i] = h;
            let dr = UnitQuaternion::from_scaled_axis(Vector3::new(d[0], d[1], d[2]));
            let pert = Pose::from_parts(
                Translation3::from(base.translation.vector + Vector3::new(d[3], d[4], d[5])),
                dr * base.rotation,
            );
            let (zp, zq, _) = measurement_in_nav(&params, &g, &own, &mk(pert, Matrix6::zeros()));
            let dp = (zp - zp0) / h;
            let dq = (zq * zq0.inverse()).scaled_axis() / h;
            let num = Vector6::new(dp.x, dp.y, dp.z, dq.x, dq.y, dq.z);
            let num_outer = num * num.transpose();
            approx::assert_relative_eq!(r, num_outer, epsilon = 1e-4);
        }
    }
}
