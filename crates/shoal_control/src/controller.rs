//! The [`Controller`] trait the simulator calls once per control step, its input and output.
//!
//! Per step the sim builds a [`ControlInput`] from the vehicle's own navigation, the outputs of
//! the relative-pose filters this vehicle runs (one [`TrackOutput`] per watched target, absent
//! while a target has never been seen) and the contact/capture flags, calls
//! [`Controller::step`], applies [`ControlOutput::command`] and records
//! [`ControlOutput::status`]. Controllers never see ground truth.

use crate::actuator::ControlCommand;
use crate::autopilot::Demand;
use crate::filter::TrackOutput;
use crate::mode::Mode;
use crate::nav::Navigation;

/// Events from the vehicle's own sensors, for docking.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ControlEvents {
    /// The vehicle's IMU sensed a contact this step (a deceleration spike above its threshold):
    /// it does not say what was hit.
    pub contact: bool,
    /// The station's latch sensor reports the vehicle latched, as the vehicle last learnt it
    /// over the docking link.
    pub captured: bool,
}

/// Everything a controller may use for one step.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// Time, s.
    pub t: f64,
    /// Control step, s.
    pub dt: f64,
    /// The vehicle's own navigation solution.
    pub nav: &'a Navigation,
    /// Filtered tracks of the targets this vehicle watches (matched by `TrackOutput::target`).
    pub tracks: &'a [TrackOutput],
    pub events: ControlEvents,
}

impl ControlInput<'_> {
    /// The track of target `id`, if any.
    #[must_use]
    pub fn track(&self, id: usize) -> Option<&TrackOutput> {
        self.tracks.iter().find(|t| t.target == id)
    }
}

/// Errors of the current step, for logging and metrics (whichever apply; `None` otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StatusErrors {
    /// Path cross-track error, m (leader; docking: lateral offset from the station's axis).
    pub cross_track: Option<f64>,
    /// Heading error (demand − own), rad.
    pub heading: Option<f64>,
    /// Depth error (demand − own), m.
    pub depth: Option<f64>,
    /// Formation: error of the offset along the reference direction, m (+: behind the slot).
    pub along: Option<f64>,
    /// Formation: error across the reference direction, m (+: slot to starboard).
    pub across: Option<f64>,
    /// Estimated range to the watched target, m.
    pub range: Option<f64>,
    /// Formation range error (estimated − commanded), m.
    pub range_error: Option<f64>,
    /// Formation bearing error (estimated − commanded), rad.
    pub bearing_error: Option<f64>,
    /// Docking: distance of the capture point to the station's mouth along its axis, m.
    pub distance_to_mouth: Option<f64>,
}

/// The controller's report of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlStatus {
    pub mode: Mode,
    /// The guidance demand given to the autopilot.
    pub demand: Demand,
    pub errors: StatusErrors,
    /// Notable things that happened this step ("aborted: left the cone", ...).
    pub notes: Vec<String>,
}

/// A controller's answer for one step.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    pub command: ControlCommand,
    pub status: ControlStatus,
}

/// A vehicle controller. Implementations: [`crate::LeaderController`],
/// [`crate::FormationFollower`], [`crate::DockingController`]; users may plug in their own.
pub trait Controller: Send {
    /// One control step.
    fn step(&mut self, input: &ControlInput<'_>) -> ControlOutput;

    /// A short name for logs.
    fn name(&self) -> &'static str;
}
