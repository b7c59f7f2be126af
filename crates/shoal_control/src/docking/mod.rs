//! Docking into a funnel station guided by the station's vector lights.
//!
//! Geometry, from the filtered station track: the mouth `m` (station frame point
//! `mouth_in_station`) and the unit *axis* `a` (`axis_in_station`, pointing out of the mouth
//! towards an arriving vehicle), both rotated into the navigation frame with the estimated
//! `nav_from_target`. For the vehicle's capture point `c` (its nose, `capture_point_in_body`) the
//! distance to the mouth along the axis is `d = (c − m)·a` and the lateral offset
//! `l = |(c − m) − d a|`. The vehicle steers along the axis line towards the mouth with
//! (integral) LOS (Fossen 2011, §10.3.2, as [`crate::guidance`]), the depth of the line as depth
//! demand.
//!
//! State machine ([`DockingPhase`]):
//! - `Searching`: no confirmed track yet → the lost-track behaviour; → `Approach` on `Tracking`.
//!   With a [`TransitPlan`], before the station is first seen the vehicle flies on its own
//!   navigation to the plan's point on the station's axis, then along the axis for
//!   `along_axis_s`, then sweeps; navigation drift makes it arrive off the axis.
//! - `Approach`: LOS on the axis at `approach_speed`, the heading kept within
//!   `max_bearing_to_station` of the bearing to the mouth so the lights stay in view;
//!   → `Align` when `d ≤ align_distance`.
//! - `Align`: LOS at `align_speed`; → `Homing` when `l ≤ homing_lateral` and the heading is within
//!   `homing_heading` of the axis. Abort early (`d < early_abort_distance`) when far off the
//!   axis on a course that misses the mouth on the same side (a course converging past the
//!   axis is not a miss), while a torpedo vehicle can still turn away; at
//!   `d < min_align_distance` commit to homing if on or converging onto the axis, else abort.
//! - `Homing`: LOS at `homing_speed` with the short `homing_lookahead`; abort when the approach
//!   leaves the cone, `l > max(mouth_radius, d · tan(cone_half_angle))`, unless the course over
//!   ground brings the capture point back within `mouth_radius` at the mouth.
//! - `Captured`: the station's latch, learnt over the docking link; the controller stops.
//! - Abort conditions in `Approach`/`Align`/`Homing`: the track is `Lost` or older than
//!   `abort_stale_s` (except within `blind_distance` of the mouth in `Homing`, where the camera is
//!   too close to see the pattern and the prediction is used for up to `terminal_coast_s`); a
//!   contact without capture: the IMU sensed a contact and the station's latch has not been
//!   reported `latch_wait_s` later (a rim strike; the IMU cannot tell the rim from the cone).
//! - `BackOff`: get back to the standoff distance `standoff_distance` on the axis (the mouth
//!   and axis are frozen in the navigation frame at the abort, so this works without a track).
//!   A torpedo vehicle cannot stop or back up in the few metres left (going astern at 0.5 m/s
//!   from 2.5 m out it still ran into the rim, and a cross current carried it off while it
//!   crawled astern), so it loops: it turns away from the mouth to the side it was on and
//!   flies forward on its own navigation to the standoff point displaced `loop_offset` across
//!   the axis. After an abort off the mouth (heading for the rim) it brakes to `brake_speed`
//!   while its course still passes close to the mouth, so a rim contact it cannot turn clear
//!   of is slow; wedged (not moving although asked to go ahead, `stall_time_s`), it goes
//!   astern for `astern_time_s`. A fully actuated one flies to the standoff point
//!   `m + standoff_distance · a` facing the station. `Reorient`: turn to face the station
//!   (a torpedo vehicle with the mouth inside its turning circle first flies straight on until
//!   it is clear, else it would circle the station) until it is tracked with a heading error
//!   under `reorient_heading`, then `Approach` with
//!   one more retry used (a re-orientation longer than `reacquire_timeout_s`
//!   also uses a retry and backs off again); after `max_retries` retries, `Failed` (stop, hold
//!   depth).

//!
//! The rooms: `params.rs` (what can be tuned), `geometry.rs` (where the station is from the
//! track), the transitions of the state machine (`transitions.rs`) and the demand each phase
//! gives the autopilot (`demands.rs`); [`DockingController::step`] below runs them in that order.

mod demands;
mod geometry;
mod params;
#[cfg(test)]
mod tests;
mod transitions;

pub use geometry::DockingGeometry;
pub use params::{DockingParams, TransitPlan};

pub use crate::mode::DockingPhase;

use nalgebra::Vector3;
use shoal_math::wrap_pi;

use crate::ControlError;
use crate::actuator::ControlCommand;
use crate::autopilot::Autopilot;
use crate::controller::{ControlInput, ControlOutput, ControlStatus, Controller, StatusErrors};
use crate::filter::{TrackOutput, TrackState};
use crate::mode::Mode;
use crate::safety::LostTrackSupervisor;

/// The docking controller. See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct DockingController {
    pub params: DockingParams,
    autopilot: Autopilot,
    supervisor: LostTrackSupervisor,
    phase: DockingPhase,
    retries: u32,
    y_int: f64,
    /// Standoff point and station mouth in the navigation frame (absolute, own-nav positions),
    /// frozen at the abort.
    standoff_nav: Option<Vector3<f64>>,
    mouth_nav: Option<Vector3<f64>>,
    backoff_depth: f64,
    /// When the current phase was entered, s.
    phase_t: f64,
    /// Phase history for logging.
    history: Vec<DockingPhase>,
    /// Low-passed current estimate, NED m/s (`None` until the first water-track sample).
    current: Option<Vector3<f64>>,
    /// The heading sweep before the first sighting: (centre heading rad, current side ±1,
    /// current half-width rad, depth m).
    sweep: Option<(f64, f64, f64, f64)>,
    /// Side (±1, starboard of the entry direction) a torpedo vehicle loops to after an abort.
    swerve_side: f64,
    /// Has the station ever been seen (a tentative track or better)?
    seen: bool,
    /// The last abort came off the mouth: brake on the loop while closing on it.
    brake_on_loop: bool,
    /// Since when a torpedo vehicle asked to go ahead has not moved (stall recovery), s.
    stalled_since: Option<f64>,
    /// When the IMU sensed the first contact of this phase, s (a latch is awaited).
    contact_since: Option<f64>,
    /// When the transit's waypoint was reached, s.
    transit_arrived: Option<f64>,
    /// Going astern out of a stall until this time, s, on this heading, rad.
    astern: Option<(f64, f64)>,
    /// Re-orienting with the mouth inside the turning circle: the heading held while opening
    /// the distance, rad.
    opening: Option<f64>,
}

impl DockingController {
    pub fn new(params: DockingParams, autopilot: Autopilot) -> Result<Self, ControlError> {
        params.validate()?;
        Ok(Self {
            params,
            autopilot,
            supervisor: LostTrackSupervisor::new(params.lost)?,
            phase: DockingPhase::Searching,
            retries: 0,
            y_int: 0.0,
            standoff_nav: None,
            mouth_nav: None,
            backoff_depth: 0.0,
            phase_t: 0.0,
            history: vec![DockingPhase::Searching],
            current: None,
            sweep: None,
            swerve_side: 1.0,
            seen: false,
            brake_on_loop: false,
            stalled_since: None,
            contact_since: None,
            transit_arrived: None,
            astern: None,
            opening: None,
        })
    }

    /// The current phase.
    #[must_use]
    pub fn phase(&self) -> DockingPhase {
        self.phase
    }

    /// Retries used so far.
    #[must_use]
    pub fn retries(&self) -> u32 {
        self.retries
    }

    /// Every phase entered so far, in order (repeats when retried).
    #[must_use]
    pub fn history(&self) -> &[DockingPhase] {
        &self.history
    }
}

/// What the controller knows of the station at one step, from its track.
#[derive(Debug, Clone, Copy)]
struct StationView<'a> {
    /// The station's track, if the filter has one.
    track: Option<&'a TrackOutput>,
    /// The track is confirmed (`Tracking`).
    tracking: bool,
    /// Homing inside the blind zone: steering on the prediction (the camera is too close to see
    /// the lights).
    in_blind: bool,
    /// The geometry to steer on: from a track that is not lost, or the prediction in the blind
    /// zone.
    geo: Option<DockingGeometry>,
}

impl DockingController {
    /// Read the station's track for this step (and low-pass the vehicle's current measurement).
    fn observe<'i>(&mut self, input: &'i ControlInput<'_>) -> StationView<'i> {
        let nav = input.nav;
        let p = self.params;
        let track = input.track(p.station);
        let tracking = track.is_some_and(|t| t.state == TrackState::Tracking);
        // Any sighting, even a tentative one, ends the sweep's excuse.
        self.seen |= track.is_some_and(|t| t.state != TrackState::Lost);
        self.update_current(nav, input.dt);
        // The prediction, even of a track the filter calls lost: homing inside the blind zone
        // coasts on it (the camera is too close to see the lights).
        let predicted = track.map(|t| DockingGeometry::from_track(&p, t, nav));
        let in_blind = self.phase == DockingPhase::Homing
            && predicted.is_some_and(|g| g.distance < p.blind_distance)
            && track.is_some_and(|t| t.staleness <= p.terminal_coast_s);
        let geo = if in_blind {
            predicted
        } else {
            track
                .filter(|t| t.state != TrackState::Lost)
                .map(|t| DockingGeometry::from_track(&p, t, nav))
        };
        StationView {
            track,
            tracking,
            in_blind,
            geo,
        }
    }
}

impl Controller for DockingController {
    fn step(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let nav = input.nav;
        let mut notes = Vec::new();
        let view = self.observe(input);
        let phase_before = self.phase;
        if input.events.captured && self.phase != DockingPhase::Captured {
            self.enter(DockingPhase::Captured, &mut notes, "capture reported");
        }
        self.transition(input, &view, &mut notes);
        if self.phase != phase_before {
            self.phase_t = input.t;
            self.opening = None;
        }
        let demand = self.phase_demand(input, &view);
        let demand = self.unstall(input.t, nav, demand, &mut notes);
        let mut command = self.autopilot.command(&demand, nav, input.dt);
        if matches!(self.phase, DockingPhase::Captured | DockingPhase::Failed)
            && let ControlCommand::Torpedo { .. } = command
        {
            command = command.stop_like();
        }
        let mut errors = StatusErrors::default();
        if let Some(g) = view.geo {
            errors.cross_track = Some(g.cross_track);
            errors.distance_to_mouth = Some(g.distance);
            errors.range = view.track.map(TrackOutput::range);
            errors.heading = Some(wrap_pi(g.entry_heading - nav.yaw()));
            errors.depth = Some(g.depth_demand - nav.depth);
        }
        ControlOutput {
            command,
            status: ControlStatus {
                mode: Mode::Docking(self.phase),
                demand,
                errors,
                notes,
            },
        }
    }

    fn name(&self) -> &'static str {
        "docking"
    }
}
