//! The output side of the simulation, inverted through a trait: the loop calls a [`Recorder`]
//! with what happened (scene layout once, then vehicle states, camera frames with what the
//! estimator found, scalars and events, all stamped with simulation time in seconds), and the
//! recorder decides where it goes (a rerun file, memory for tests, nothing).
//!
//! Conventions: world frame NED, body frame forward-right-down, camera frame as OpenCV; poses are
//! `a_from_b`. Scalar paths are slash-separated (`vehicles/follower1/range_error_m`).

use image::RgbImage;
use nalgebra::Point2;
use shoal_math::pattern::PatternGeometry;
use shoal_math::{Camera, Pose};

/// Why a recorder could not record.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// The backend (file, network, viewer) refused the data.
    #[error("recorder backend failed: {message}")]
    Backend { message: String },
    /// The caller broke the protocol (e.g. a sample for a vehicle that the scene did not name).
    #[error("recorder misuse: {message}")]
    Protocol { message: String },
}

/// The hull, drawn as a prolate ellipsoid along the body x axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HullOutline {
    pub length_m: f64,
    pub diameter_m: f64,
}

/// A vehicle's (or station's) vector lights.
#[derive(Debug, Clone, PartialEq)]
pub struct LightsDescription {
    pub wavelength_nm: f64,
    /// Where the pattern frame sits on the carrier.
    pub body_from_pattern: Pose,
    pub pattern: PatternGeometry,
    /// How long to draw each beam, metres (the visible length in the water).
    pub beam_length_m: f64,
}

/// A camera on a vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraDescription {
    pub name: String,
    pub camera: Camera,
    pub body_from_camera: Pose,
    pub rate_hz: f64,
}

/// One vehicle of the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleDescription {
    pub name: String,
    pub hull: HullOutline,
    pub lights: Option<LightsDescription>,
    pub cameras: Vec<CameraDescription>,
}

/// The docking station: a funnel whose mouth is at the station origin, axis along station +x.
#[derive(Debug, Clone, PartialEq)]
pub struct StationDescription {
    pub name: String,
    pub world_from_station: Pose,
    pub mouth_radius_m: f64,
    pub length_m: f64,
    pub lights: Option<LightsDescription>,
}

/// Everything static, reported once before the first step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SceneDescription {
    pub name: String,
    pub vehicles: Vec<VehicleDescription>,
    pub station: Option<StationDescription>,
    /// Depth of the sea floor (NED z, metres), drawn as a grid; `None` for open water.
    pub seabed_depth_m: Option<f64>,
}

/// One vehicle's state at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleSample<'a> {
    pub name: &'a str,
    /// Truth.
    pub world_from_body: Pose,
    /// Body velocities `[u, v, w, p, q, r]` (truth).
    pub velocity: [f64; 6],
    /// Where the vehicle's own onboard navigation puts it (its dead-reckoned solution).
    pub estimated_world_from_body: Option<Pose>,
    /// Actuator commands, named (`propeller_rpm`, `rudder_deg`, `thruster_3`, …).
    pub commands: &'a [(&'a str, f64)],
}

/// What the estimator found in a frame, in the image's pixel coordinates.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DetectionOverlay {
    /// Detected beam lines as segments.
    pub lines: Vec<[Point2<f64>; 2]>,
    /// All line crossings considered.
    pub crossings: Vec<Point2<f64>>,
    /// The crossings registered to the pattern's wing-lights.
    pub wing_lights: Vec<Point2<f64>>,
    /// The pattern's beams reprojected with the estimated pose.
    pub reprojected_beams: Vec<[Point2<f64>; 2]>,
}

/// One rendered camera frame and what the estimator made of it.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraSample<'a> {
    pub vehicle: &'a str,
    pub camera: &'a str,
    /// The pixels read out: the full frame, or a region-of-interest window of it.
    pub image: &'a RgbImage,
    /// Where `image`'s top-left pixel sits in the full frame ((0, 0) for a full frame).
    pub offset: (u32, u32),
    /// `None` when the estimator gave no pose.
    pub detection: Option<DetectionOverlay>,
}

/// Discrete things that happen during a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EventKind {
    TrackLost,
    TrackReacquired,
    SafeMode,
    Abort,
    Retry,
    Capture,
    RimContact,
    /// Anything else worth a line in the log.
    Note,
}

impl EventKind {
    /// Whether the event signals trouble (drawn as a warning).
    #[must_use]
    pub fn is_warning(self) -> bool {
        matches!(
            self,
            Self::TrackLost | Self::SafeMode | Self::Abort | Self::RimContact
        )
    }

    /// A short lower-case name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::TrackLost => "track lost",
            Self::TrackReacquired => "track re-acquired",
            Self::SafeMode => "safe mode",
            Self::Abort => "abort",
            Self::Retry => "retry",
            Self::Capture => "capture",
            Self::RimContact => "rim contact",
            Self::Note => "note",
        }
    }
}

/// Where the simulation reports. All times are simulation time, seconds.
pub trait Recorder {
    /// The static scene, once, before anything else.
    fn scene(&mut self, scene: &SceneDescription) -> Result<(), RecorderError>;
    /// Vehicle states at time `t`.
    fn vehicles(&mut self, t: f64, samples: &[VehicleSample<'_>]) -> Result<(), RecorderError>;
    /// A camera frame at time `t`.
    fn camera(&mut self, t: f64, sample: &CameraSample<'_>) -> Result<(), RecorderError>;
    /// A named scalar at time `t` (errors, uncertainties, latencies, real-time factor).
    fn scalar(&mut self, t: f64, path: &str, value: f64) -> Result<(), RecorderError>;
    /// An event at time `t`, from `source` (a vehicle or the station).
    fn event(
        &mut self,
        t: f64,
        source: &str,
        kind: EventKind,
        message: &str,
    ) -> Result<(), RecorderError>;
    /// Make everything recorded so far durable (called at the end and on early stops).
    fn flush(&mut self) -> Result<(), RecorderError>;

    /// Whether [`Recorder::camera`] should be called at all (the loop skips building images
    /// for a recorder that throws them away).
    fn wants_images(&self) -> bool {
        true
    }
}

/// Records nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn scene(&mut self, _: &SceneDescription) -> Result<(), RecorderError> {
        Ok(())
    }
    fn vehicles(&mut self, _: f64, _: &[VehicleSample<'_>]) -> Result<(), RecorderError> {
        Ok(())
    }
    fn camera(&mut self, _: f64, _: &CameraSample<'_>) -> Result<(), RecorderError> {
        Ok(())
    }
    fn scalar(&mut self, _: f64, _: &str, _: f64) -> Result<(), RecorderError> {
        Ok(())
    }
    fn event(&mut self, _: f64, _: &str, _: EventKind, _: &str) -> Result<(), RecorderError> {
        Ok(())
    }
    fn wants_images(&self) -> bool {
        false
    }

    fn flush(&mut self) -> Result<(), RecorderError> {
        Ok(())
    }
}

/// Keeps counts, scalars and events in memory (tests, metrics).
#[derive(Debug, Default, Clone)]
pub struct MemoryRecorder {
    pub scene: Option<SceneDescription>,
    /// Number of `vehicles` calls.
    pub steps: usize,
    /// `(t, vehicle, camera, detected)` per camera frame.
    pub frames: Vec<(f64, String, String, bool)>,
    /// `(t, path, value)`.
    pub scalars: Vec<(f64, String, f64)>,
    /// `(t, source, kind, message)`.
    pub events: Vec<(f64, String, EventKind, String)>,
    pub flushed: bool,
}

impl MemoryRecorder {
    /// The last value logged under `path`.
    #[must_use]
    pub fn last_scalar(&self, path: &str) -> Option<f64> {
        self.scalars
            .iter()
            .rev()
            .find(|(_, p, _)| p == path)
            .map(|&(_, _, v)| v)
    }
}

impl Recorder for MemoryRecorder {
    fn scene(&mut self, scene: &SceneDescription) -> Result<(), RecorderError> {
        self.scene = Some(scene.clone());
        Ok(())
    }
    fn vehicles(&mut self, _: f64, samples: &[VehicleSample<'_>]) -> Result<(), RecorderError> {
        if let Some(scene) = &self.scene
            && let Some(bad) = samples
                .iter()
                .find(|s| !scene.vehicles.iter().any(|v| v.name == s.name))
        {
            return Err(RecorderError::Protocol {
                message: format!("vehicle `{}` is not in the scene", bad.name),
            });
        }
        self.steps += 1;
        Ok(())
    }
    fn camera(&mut self, t: f64, sample: &CameraSample<'_>) -> Result<(), RecorderError> {
        self.frames.push((
            t,
            sample.vehicle.to_string(),
            sample.camera.to_string(),
            sample.detection.is_some(),
        ));
        Ok(())
    }
    fn scalar(&mut self, t: f64, path: &str, value: f64) -> Result<(), RecorderError> {
        self.scalars.push((t, path.to_string(), value));
        Ok(())
    }
    fn event(
        &mut self,
        t: f64,
        source: &str,
        kind: EventKind,
        message: &str,
    ) -> Result<(), RecorderError> {
        self.events
            .push((t, source.to_string(), kind, message.to_string()));
        Ok(())
    }
    fn flush(&mut self) -> Result<(), RecorderError> {
        self.flushed = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_recorder_checks_vehicle_names() {
        let mut rec = MemoryRecorder::default();
        let scene = SceneDescription {
            name: "t".into(),
            vehicles: vec![VehicleDescription {
                name: "leader".into(),
                hull: HullOutline {
                    length_m: 1.33,
                    diameter_m: 0.19,
                },
                lights: None,
                cameras: vec![],
            }],
            station: None,
            seabed_depth_m: None,
        };
        rec.scene(&scene).unwrap();
        let ok = VehicleSample {
            name: "leader",
            world_from_body: Pose::identity(),
            velocity: [0.0; 6],
            estimated_world_from_body: None,
            commands: &[],
        };
        rec.vehicles(0.0, std::slice::from_ref(&ok)).unwrap();
        let bad = VehicleSample {
            name: "ghost",
            ..ok
        };
        assert!(matches!(
            rec.vehicles(0.1, &[bad]),
            Err(RecorderError::Protocol { .. })
        ));
        assert_eq!(rec.steps, 1);
        rec.scalar(0.0, "a", 1.0).unwrap();
        rec.scalar(1.0, "a", 2.0).unwrap();
        assert_eq!(rec.last_scalar("a"), Some(2.0));
        assert_eq!(rec.last_scalar("b"), None);
        assert!(EventKind::Abort.is_warning() && !EventKind::Capture.is_warning());
    }
}
