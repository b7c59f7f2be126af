//! Guidance, relative-pose filtering, formation and docking controllers for shoal's AUVs.
//!
//! Pure math, no I/O: time is always a parameter (`t`, `dt`), units are SI, angles radians,
//! frames: world / navigation frame NED, body forward-right-down (Fossen 2011), camera as OpenCV. Controllers never see ground truth: they act on the vehicle's own onboard navigation
//! ([`Navigation`]: depth sensor, compass/AHRS, DVL, gyros) and on the filtered relative estimate
//! of the vehicle or station they watch ([`TrackOutput`] from [`RelativePoseFilter`], fed with
//! the VIOVG estimator's `camera_from_pattern`, the paper's Eq. 1).
//!
//! How the parts fit (the sim calls them in this order each control step):
//!
//! 1. For every (watcher, target) pair the sim owns a [`RelativePoseFilter`]. Each step it calls
//!    [`RelativePoseFilter::propagate`] with the watcher's own navigation, then
//!    [`RelativePoseFilter::update`] with every estimate that became available (stamped with its
//!    capture time; late and out-of-order arrivals are handled), then reads
//!    [`RelativePoseFilter::output`].
//! 2. It calls [`Controller::step`] of the vehicle's controller ([`LeaderController`],
//!    [`FormationFollower`], [`DockingController`] or a custom one) with a [`ControlInput`]
//!    and applies the returned [`ControlCommand`]; the [`ControlStatus`] goes to the recorder.
//!
//! ```
//! use shoal_control::*;
//! use nalgebra::Vector3;
//!
//! // Follower 1 watches vehicle 0 with a nose camera; the leader's lights sit 0.6 m aft.
//! let geometry = FilterGeometry::forward_camera(0.6, -0.6);
//! let mut filter = RelativePoseFilter::new(FilterParams::vehicle(), geometry, 0)?;
//! let mut follower = FormationFollower::new(
//!     FormationParams::remus_behind(0, 5.0),
//!     Autopilot::remus100()?,
//! )?;
//! let dt = 0.05;
//! for k in 0..3 {
//!     let t = k as f64 * dt;
//!     // The follower's own sensors (depth, AHRS, DVL, gyros), never the leader's truth.
//!     let nav = Navigation::from_euler(
//!         Vector3::new(1.5 * t, 0.0, 5.0), 0.0, 0.0, 0.0,
//!         Vector3::new(1.5, 0.0, 0.0), Vector3::zeros(),
//!     );
//!     let events = filter.propagate(t, &nav)?;
//!     // Estimates that became available this step, stamped with their capture time:
//!     let estimate = PoseMeasurement {
//!         stamp: t,
//!         camera_from_pattern: shoal_math::Pose::translation(0.0, 0.0, 4.0),
//!         covariance: None, // or shoal_vision's Estimate::covariance
//!     };
//!     let (_outcome, more_events) = filter.update(&estimate)?;
//!     let tracks: Vec<TrackOutput> = filter.output().into_iter().collect();
//!     let out = follower.step(&ControlInput {
//!         t,
//!         dt,
//!         nav: &nav,
//!         tracks: &tracks,
//!         events: ControlEvents::default(),
//!     });
//!     // Apply out.command to the vehicle model; log out.status.mode.as_str(), errors, events.
//!     let _ = (events, more_events, out);
//! }
//! # Ok::<(), ControlError>(())
//! ```
//!
//! Modules:
//! - [`nav`]: the vehicle's own navigation solution.
//! - [`onboard`]: one vehicle's filters and controller stepped on its sensors' [`Senses`] only.
//! - [`pid`]: PID with derivative on measurement, output limits and anti-windup.
//! - [`filter`]: the relative-pose error-state EKF with gating, delay handling and track state.
//! - [`guidance`]: waypoints, lawnmower patterns, (integral) line-of-sight path following
//!   (Fossen 2011, ch. 10).
//! - [`actuator`]: actuator commands, thruster configuration and pseudo-inverse allocation.
//! - [`autopilot`]: speed/heading/depth loops for torpedo vehicles and a wrench controller for
//!   fully actuated ones, behind one [`Autopilot`] enum driven by a [`Demand`].
//! - [`fins`]: which fins of a torpedo vehicle are its rudder and its stern planes, found from
//!   their geometry.
//! - [`safety`]: lost-track safe behaviour (coast, hold, search) and the minimum-separation guard.
//! - [`formation`], [`docking`], [`leader`]: the three controllers; [`controller`]: the trait;
//!   [`mode`]: what a controller reports it is doing (its mode, the docking phase).

pub mod actuator;
pub mod autopilot;
pub mod controller;
pub mod docking;
pub mod filter;
pub mod fins;
pub mod formation;
pub mod guidance;
pub mod leader;
pub mod mode;
pub mod nav;
pub mod onboard;
pub mod pid;
pub mod safety;

pub use actuator::{ControlCommand, ThrustCurve, ThrusterAllocator, ThrusterConfig};
pub use autopilot::{
    Autopilot, Demand, FullyActuatedAutopilot, FullyActuatedParams, TorpedoAutopilot, TorpedoParams,
};

pub use controller::{
    ControlEvents, ControlInput, ControlOutput, ControlStatus, Controller, StatusErrors,
};
pub use docking::{DockingController, DockingGeometry, DockingParams, TransitPlan};
pub use filter::{
    FilterGeometry, FilterParams, MeasurementOutcome, PoseMeasurement, RelativePoseFilter,
    TrackEvent, TrackOutput, TrackState,
};
pub use fins::{FinChannel, FinGeometry, TorpedoFins, TurnAxis};
pub use formation::{
    Facing, FormationFollower, FormationLink, FormationOffset, FormationParams, HeadingReference,
};
pub use guidance::{LawnmowerParams, LosGuidance, LosOutput, LosParams, Waypoint, lawnmower};
pub use leader::{LeaderController, LeaderParams, MissionEndAction};
pub use mode::{DockingPhase, Mode};
pub use nav::Navigation;
pub use onboard::{Onboard, OnboardStep, Senses};
pub use pid::{Pid, PidParams};
pub use safety::{LostTrackParams, LostTrackSupervisor, SafetyMode, SeparationGuard};

/// Why a controller or filter could not be built or used. Every variant names the parameter and
/// what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// A parameter is NaN or infinite.
    #[error("{what} is not finite; give a finite number")]
    NonFinite { what: String },
    /// A parameter is out of its allowed range.
    #[error("{what} = {value}: {message}")]
    OutOfRange {
        what: String,
        value: f64,
        message: String,
    },
    /// Something else about the set-up is unusable.
    #[error("{what}: {message}")]
    Invalid { what: String, message: String },
}

/// Check that `value` is finite and inside `[min, max]`.
pub(crate) fn check_range(what: &str, value: f64, min: f64, max: f64) -> Result<(), ControlError> {
    if !value.is_finite() {
        return Err(ControlError::NonFinite { what: what.into() });
    }
    if value < min || value > max {
        return Err(ControlError::OutOfRange {
            what: what.into(),
            value,
            message: format!("must lie in [{min}, {max}]"),
        });
    }
    Ok(())
}

/// Check that `value` is finite and strictly positive.
pub(crate) fn check_positive(what: &str, value: f64) -> Result<(), ControlError> {
    if !value.is_finite() {
        return Err(ControlError::NonFinite { what: what.into() });
    }
    if value <= 0.0 {
        return Err(ControlError::OutOfRange {
            what: what.into(),
            value,
            message: "must be > 0".into(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Range checks refuse NaN and out-of-range values with a message naming the parameter.
    #[test]
    fn checks_name_the_parameter() {
        let e = check_positive("pid.kp", -1.0).unwrap_err();
        assert!(e.to_string().contains("pid.kp"));
        assert!(check_range("x", f64::NAN, 0.0, 1.0).is_err());
        assert!(check_range("x", 0.5, 0.0, 1.0).is_ok());
    }
}

#[cfg(test)]
pub(crate) mod testsim;
