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
//! - `Captured`: the sim's capture flag; the controller stops.
//! - Abort conditions in `Approach`/`Align`/`Homing`: the track is `Lost` or older than
//!   `abort_stale_s` (except within `blind_distance` of the mouth in `Homing`, where the camera is
//!   too close to see the pattern and the prediction is used for up to `terminal_coast_s`); a
//!   contact without capture (a rim strike).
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

use nalgebra::Vector3;

/// How far outside the turning circle the mouth must be before a re-orienting torpedo vehicle
/// that was opening the distance turns towards it (a share of the radius; hysteresis).
const OPENING_CLEARANCE: f64 = 1.1;

use crate::actuator::ActuatorCommand;
use crate::autopilot::{Autopilot, Demand};
use crate::controller::{
    ControlInput, ControlOutput, ControlStatus, Controller, Mode, StatusErrors,
};
use crate::filter::{TrackOutput, TrackState};
use crate::nav::Navigation;
use crate::safety::{LostTrackParams, LostTrackSupervisor};
use crate::{ControlError, check_positive, check_range, wrap_angle};

/// The horizontal component of `v` (NED) to starboard of `heading`, i.e. across a course of
/// that heading (+ to starboard).
fn starboard_of(v: &Vector3<f64>, heading: f64) -> f64 {
    -v.x * heading.sin() + v.y * heading.cos()
}

/// The docking phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DockingPhase {
    Searching,
    Approach,
    Align,
    Homing,
    Captured,
    BackOff,
    Reorient,
    Failed,
}

impl DockingPhase {
    /// A short name for logs.
    #[must_use]
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Searching => "docking_searching",
            Self::Approach => "docking_approach",
            Self::Align => "docking_align",
            Self::Homing => "docking_homing",
            Self::Captured => "docking_captured",
            Self::BackOff => "docking_backoff",
            Self::Reorient => "docking_reorient",
            Self::Failed => "docking_failed",
        }
    }
}

/// Parameters of a [`DockingController`]. Defaults: a REMUS 100 entering a funnel of 0.4 m
/// mouth radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockingParams {
    /// Track id of the station.
    pub station: usize,
    /// Unit axis out of the mouth, station frame (default +x).
    pub axis_in_station: Vector3<f64>,
    /// Mouth centre, station frame, m (default origin).
    pub mouth_in_station: Vector3<f64>,
    /// The vehicle's capture point (nose), body frame, m (REMUS default 0.665 m ahead).
    pub capture_point_in_body: Vector3<f64>,
    /// Phase speeds, m/s (defaults 1.2, 1.0, 0.8).
    pub approach_speed: f64,
    pub align_speed: f64,
    pub homing_speed: f64,
    /// LOS lookahead of approach/align and of homing, m (defaults 5, 3).
    pub lookahead: f64,
    pub homing_lookahead: f64,
    /// Integral LOS gain on the axis (currents; default 0.3).
    pub integral_gain: f64,
    /// Largest crab angle fed forward, rad. The LOS gives a course over ground; the heading
    /// demand is that course turned into the current by the crab angle `asin(c⊥ / U)` (`c⊥` the
    /// current across the course, `U` the speed through the water; Fossen 2011, §10.3: course
    /// vs heading), so a cross current is compensated at once instead of by the slow integral.
    /// The current is the vehicle's own: DVL bottom track minus water track
    /// ([`Navigation::current_nav`]), low-passed; without a water track nothing is fed forward.
    /// 0 disables it (default 35°). The drift angle `atan2(v, u)` was tried first and rejected:
    /// it contains a turning torpedo's own sideslip, and fed forward it raised the docking
    /// world's entry heading error from 3.6° to 8.6°.
    pub max_crab_angle: f64,
    /// Time constant of the low-pass on the current estimate, s (default 2).
    pub current_time_constant_s: f64,
    /// Above this measured current across the axis the integral LOS is off (the crab
    /// feed-forward compensates), m/s (default 0.05).
    pub integral_max_current: f64,
    /// `d` at which approach becomes align, m (default 8).
    pub align_distance: f64,
    /// Lateral offset (m) and heading error (rad) to start homing (defaults 0.3 m, 10°).
    pub homing_lateral: f64,
    pub homing_heading: f64,
    /// Still not aligned this close (m, default 2.5): commit to homing when the capture point is
    /// within `homing_lateral` of the axis, or its course over ground would bring it there at the
    /// mouth (the funnel's cone guides the rest), else abort. A
    /// torpedo vehicle cannot stop in this distance, so it turns away from the mouth after an
    /// abort and loops back (see `loop_offset`).
    pub min_align_distance: f64,
    /// A torpedo vehicle aborts early, while it can still turn away from the station (default
    /// 4.5 m; at 2.5 m a REMUS at 0.8 m/s could not and was carried into the rim): within this
    /// distance in `Align`, more than `early_abort_lateral` (default 0.6 m) off the axis and a
    /// course over ground that misses the mouth by more than `mouth_radius`.
    pub early_abort_distance: f64,
    pub early_abort_lateral: f64,
    /// A torpedo vehicle's retry loop: after an abort it turns away from the mouth to the side
    /// it was already on and flies (forward, on its own navigation, the station out of view) to
    /// the standoff point displaced this far across the axis, m (default 6: about its turning
    /// radius, so the turn back towards the station ends near the axis).
    pub loop_offset: f64,
    /// Half-width of the heading sweep while the station has never been seen, rad (default
    /// 45°): the vehicle turns upstream first (where the current leaves the station), then to
    /// the other side, widening by this much each time up to ±180°.
    pub search_sweep: f64,
    /// The sweep starts after this long without any sighting, s (default 1: a visible station
    /// gives a tentative track within a few frames).
    pub search_sweep_after_s: f64,
    /// Cone half-angle of the homing corridor, rad (default 15°).
    pub cone_half_angle: f64,
    /// Mouth radius: the corridor's half-width at the mouth, m (default 0.4).
    pub mouth_radius: f64,
    /// Abort when the track is older than this outside the blind zone, s (default 1.0).
    pub abort_stale_s: f64,
    /// Inside this `d` the camera is expected to lose the lights (too close to see the whole
    /// pattern) and homing coasts on the prediction, m (REMUS default 2.0, BlueROV2 1.2; set it a
    /// little beyond where the estimator stops working).
    pub blind_distance: f64,
    /// Longest coast on the prediction inside the blind zone, s; make it comfortably more than
    /// `blind_distance / homing_speed` (REMUS default 4.0 s for 2.5 s; BlueROV2 8.0 s for 4 s).
    pub terminal_coast_s: f64,
    /// Standoff distance on the axis for retries, m (default 12).
    pub standoff_distance: f64,
    /// Standoff point reached within this radius, m (default 3).
    pub standoff_radius: f64,
    /// Back-off speed of a fully actuated vehicle flying to the standoff point, m/s (default
    /// 0.5). Re-orientation speed, m/s (default 1.0: the fins need flow to turn a torpedo
    /// vehicle); a torpedo vehicle also loops back at this speed.
    pub backoff_speed: f64,
    pub reorient_speed: f64,
    /// A torpedo vehicle on its retry loop (turning away and flying to the standoff point) after
    /// an abort off the mouth (lateral offset beyond `mouth_radius`: heading for the rim, not
    /// the funnel) brakes to `brake_speed` (m/s, default 0.3) while its course over ground
    /// passes within `brake_clearance` (m, default 1.5) of the mouth, measured from its capture
    /// point, within `brake_horizon_s` (s, default 6). The propeller reverses to get there.
    /// An abort close to the station cannot always turn clear (turning radius about 7 m); if
    /// the vehicle then touches the rim, it does so slowly instead of at loop speed.
    pub brake_speed: f64,
    pub brake_clearance: f64,
    pub brake_horizon_s: f64,
    /// Stall recovery of a torpedo vehicle in `BackOff` and `Reorient`: when it has moved
    /// slower than `stall_speed` over ground (m/s, default 0.05) for `stall_time_s` (s, default
    /// 3) although asked to go ahead, its nose is wedged against something (the funnel, after
    /// an abort it could not turn clear of); it goes astern at `astern_speed` (m/s, default 0.5)
    /// for `astern_time_s` (s, default 8) on its heading, then resumes.
    pub stall_speed: f64,
    pub stall_time_s: f64,
    pub astern_speed: f64,
    pub astern_time_s: f64,
    /// Largest angle between the heading demand and the bearing to the mouth in approach and
    /// align, rad (default 20°: keeps the station inside the camera's view while converging on
    /// the axis from a large lateral offset).
    pub max_bearing_to_station: f64,
    /// Heading error to the station that ends the re-orientation, rad (default 15°).
    pub reorient_heading: f64,
    /// Turning radius of a torpedo vehicle at `reorient_speed` with the rudder at its limit, m
    /// (REMUS default 5; 0 turns the check off). When the mouth lies inside the circle the
    /// vehicle would turn on, turning towards it only circles it; the vehicle first flies
    /// straight on until the mouth is clear of that circle (by 10 %), then turns. Give a little
    /// less than the vehicle's real radius (shoal's REMUS 100 turns on about 6 m at 1 m/s):
    /// a larger value sends it straight on where a turn would have reached the station
    /// (`docking_coastal` with 7 m: 52 of 100 retries lost, against 98 of 100 docked without
    /// the check).
    pub turn_radius: f64,
    /// Retries before giving up (default 3).
    pub max_retries: u32,
    /// Longest re-orientation without re-acquiring the station, s; then the retry counts as
    /// used and the vehicle backs off again (default 60).
    pub reacquire_timeout_s: f64,
    /// Behaviour while the station is not (yet) seen.
    pub lost: LostTrackParams,
}

impl DockingParams {
    /// REMUS 100 defaults for station track `station`.
    #[must_use]
    pub fn remus100(station: usize) -> Self {
        Self {
            station,
            axis_in_station: Vector3::x(),
            mouth_in_station: Vector3::zeros(),
            capture_point_in_body: Vector3::new(0.665, 0.0, 0.0),
            approach_speed: 1.2,
            align_speed: 1.0,
            homing_speed: 0.8,
            lookahead: 5.0,
            homing_lookahead: 3.0,
            integral_gain: 0.3,
            max_crab_angle: 35f64.to_radians(),
            current_time_constant_s: 2.0,
            integral_max_current: 0.05,
            align_distance: 8.0,
            homing_lateral: 0.3,
            homing_heading: 10f64.to_radians(),
            min_align_distance: 2.5,
            loop_offset: 6.0,
            early_abort_distance: 4.5,
            early_abort_lateral: 0.6,
            search_sweep: 45f64.to_radians(),
            search_sweep_after_s: 1.0,
            cone_half_angle: 15f64.to_radians(),
            mouth_radius: 0.4,
            abort_stale_s: 1.0,
            blind_distance: 2.0,
            terminal_coast_s: 4.0,
            standoff_distance: 12.0,
            standoff_radius: 3.0,
            backoff_speed: 0.5,
            reorient_speed: 1.0,
            brake_speed: 0.3,
            brake_clearance: 1.5,
            brake_horizon_s: 6.0,
            stall_speed: 0.05,
            stall_time_s: 3.0,
            astern_speed: 0.5,
            astern_time_s: 8.0,
            max_bearing_to_station: 20f64.to_radians(),
            reorient_heading: 15f64.to_radians(),
            turn_radius: 5.0,
            max_retries: 3,
            reacquire_timeout_s: 60.0,
            lost: LostTrackParams::torpedo(),
        }
    }

    /// BlueROV2 Heavy defaults (slower, capture point 0.25 m ahead, hovering when lost).
    #[must_use]
    pub fn bluerov2_heavy(station: usize) -> Self {
        Self {
            capture_point_in_body: Vector3::new(0.25, 0.0, 0.0),
            approach_speed: 0.5,
            align_speed: 0.4,
            homing_speed: 0.3,
            backoff_speed: 0.4,
            reorient_speed: 0.0,
            standoff_distance: 5.0,
            standoff_radius: 0.5,
            align_distance: 4.0,
            min_align_distance: 1.0,
            blind_distance: 1.2,
            terminal_coast_s: 8.0,
            lost: LostTrackParams::hovering(),
            ..Self::remus100(station)
        }
    }

    pub fn validate(&self) -> Result<(), ControlError> {
        if self.axis_in_station.norm() < 1e-9 || !self.axis_in_station.iter().all(|x| x.is_finite())
        {
            return Err(ControlError::Invalid {
                what: "docking.axis_in_station".into(),
                message: "must be a finite non-zero vector".into(),
            });
        }
        for (w, v) in [
            ("docking.mouth_in_station", self.mouth_in_station),
            ("docking.capture_point_in_body", self.capture_point_in_body),
        ] {
            if !v.iter().all(|x| x.is_finite()) {
                return Err(ControlError::NonFinite { what: w.into() });
            }
        }
        for (w, x) in [
            ("docking.approach_speed", self.approach_speed),
            ("docking.align_speed", self.align_speed),
            ("docking.homing_speed", self.homing_speed),
            ("docking.lookahead", self.lookahead),
            ("docking.homing_lookahead", self.homing_lookahead),
            ("docking.align_distance", self.align_distance),
            ("docking.homing_lateral", self.homing_lateral),
            ("docking.homing_heading", self.homing_heading),
            ("docking.mouth_radius", self.mouth_radius),
            ("docking.abort_stale_s", self.abort_stale_s),
            ("docking.standoff_distance", self.standoff_distance),
            ("docking.standoff_radius", self.standoff_radius),
            ("docking.backoff_speed", self.backoff_speed),
            ("docking.reorient_heading", self.reorient_heading),
            (
                "docking.max_bearing_to_station",
                self.max_bearing_to_station,
            ),
            ("docking.reacquire_timeout_s", self.reacquire_timeout_s),
            (
                "docking.current_time_constant_s",
                self.current_time_constant_s,
            ),
        ] {
            check_positive(w, x)?;
        }
        check_range("docking.integral_gain", self.integral_gain, 0.0, 100.0)?;
        check_range("docking.max_crab_angle", self.max_crab_angle, 0.0, 1.2)?;
        check_range("docking.reorient_speed", self.reorient_speed, 0.0, 10.0)?;
        check_range("docking.brake_speed", self.brake_speed, 0.0, 10.0)?;
        check_range("docking.brake_clearance", self.brake_clearance, 0.0, 1e3)?;
        check_range("docking.brake_horizon_s", self.brake_horizon_s, 0.0, 1e3)?;
        check_range("docking.stall_speed", self.stall_speed, 0.0, 10.0)?;
        check_range("docking.stall_time_s", self.stall_time_s, 0.0, 1e3)?;
        check_range("docking.astern_speed", self.astern_speed, 0.0, 10.0)?;
        check_range("docking.astern_time_s", self.astern_time_s, 0.0, 1e3)?;
        check_range("docking.loop_offset", self.loop_offset, 0.0, 1e3)?;
        check_range("docking.turn_radius", self.turn_radius, 0.0, 1e3)?;
        check_range(
            "docking.early_abort_distance",
            self.early_abort_distance,
            0.0,
            1e3,
        )?;
        check_range(
            "docking.early_abort_lateral",
            self.early_abort_lateral,
            0.0,
            1e3,
        )?;
        check_range(
            "docking.search_sweep_after_s",
            self.search_sweep_after_s,
            0.0,
            1e3,
        )?;
        check_range(
            "docking.integral_max_current",
            self.integral_max_current,
            0.0,
            1e3,
        )?;
        check_range(
            "docking.search_sweep",
            self.search_sweep,
            0.0,
            std::f64::consts::PI,
        )?;
        check_range(
            "docking.min_align_distance",
            self.min_align_distance,
            0.0,
            self.align_distance,
        )?;
        check_range(
            "docking.cone_half_angle",
            self.cone_half_angle,
            1e-3,
            std::f64::consts::FRAC_PI_2 - 1e-3,
        )?;
        check_range("docking.blind_distance", self.blind_distance, 0.0, 1e3)?;
        check_range("docking.terminal_coast_s", self.terminal_coast_s, 0.0, 1e3)?;
        self.lost.validate()
    }
}

/// The station's geometry relative to the vehicle at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockingGeometry {
    /// Mouth relative to the vehicle's body origin, NED, m.
    pub mouth: Vector3<f64>,
    /// Unit axis out of the mouth, NED.
    pub axis: Vector3<f64>,
    /// Distance of the capture point to the mouth along the axis, m (+ outside).
    pub distance: f64,
    /// Lateral offset of the capture point from the axis, m.
    pub lateral: f64,
    /// Horizontal cross-track of the capture point from the axis line (+ starboard of the
    /// entry direction), m.
    pub cross_track: f64,
    /// Entry direction (−axis, horizontal), rad.
    pub entry_heading: f64,
    /// Depth demand for the body origin that puts the capture point on the axis line, m.
    pub depth_demand: f64,
    /// The capture point relative to the body origin, NED, m.
    pub capture_point: Vector3<f64>,
}

impl DockingGeometry {
    /// The geometry from a station track and the vehicle's own navigation.
    #[must_use]
    pub fn from_track(p: &DockingParams, tr: &TrackOutput, nav: &crate::Navigation) -> Self {
        let axis = (tr.nav_from_target * p.axis_in_station).normalize();
        let mouth = tr.position + tr.nav_from_target * p.mouth_in_station;
        let c = nav.attitude * p.capture_point_in_body;
        let m2c = c - mouth;
        let distance = m2c.dot(&axis);
        let lat = m2c - axis * distance;
        let entry_heading = (-axis.y).atan2(-axis.x);
        // Horizontal cross-track from the line through the mouth along the entry direction.
        let cross_track = starboard_of(&m2c, entry_heading);
        // Depth of the axis line at the capture point's along-axis position.
        let line_z = mouth.z + axis.z * distance;
        Self {
            mouth,
            axis,
            distance,
            lateral: lat.norm(),
            cross_track,
            entry_heading,
            depth_demand: nav.depth + (line_z - c.z),
            capture_point: c,
        }
    }
}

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
    axis_nav: Option<Vector3<f64>>,
    backoff_depth: f64,
    /// When the current phase was entered, s.
    phase_t: f64,
    /// Last time the station track was fresh.
    last_fresh_t: Option<f64>,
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
            axis_nav: None,
            backoff_depth: 0.0,
            phase_t: 0.0,
            last_fresh_t: None,
            history: vec![DockingPhase::Searching],
            current: None,
            sweep: None,
            swerve_side: 1.0,
            seen: false,
            brake_on_loop: false,
            stalled_since: None,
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

    fn enter(&mut self, phase: DockingPhase, notes: &mut Vec<String>, why: &str) {
        if phase != self.phase {
            notes.push(format!(
                "{} → {}: {why}",
                self.phase.as_str(),
                phase.as_str()
            ));
            self.phase = phase;
            self.history.push(phase);
            if matches!(phase, DockingPhase::Approach) {
                self.y_int = 0.0;
            }
        }
    }

    fn abort(
        &mut self,
        geo: Option<&DockingGeometry>,
        nav: &crate::Navigation,
        notes: &mut Vec<String>,
        why: &str,
    ) {
        self.brake_on_loop = geo.is_some_and(|g| g.lateral > self.params.mouth_radius);
        if let Some(g) = geo {
            self.swerve_side = if g.cross_track < 0.0 { -1.0 } else { 1.0 };
            // Starboard of the entry direction, horizontal.
            let across = Vector3::new(-g.entry_heading.sin(), g.entry_heading.cos(), 0.0);
            let offset = if self.autopilot.is_holonomic() {
                0.0
            } else {
                self.swerve_side * self.params.loop_offset
            };
            self.standoff_nav = Some(
                nav.position + g.mouth + g.axis * self.params.standoff_distance + across * offset,
            );
            self.mouth_nav = Some(nav.position + g.mouth);
            self.axis_nav = Some(g.axis);
        } else if self.standoff_nav.is_none() {
            // Never saw the geometry: back off along the reverse of the current heading.
            let fwd = nav.attitude * Vector3::x();
            let axis = -Vector3::new(fwd.x, fwd.y, 0.0).normalize();
            self.standoff_nav = Some(nav.position + axis * self.params.standoff_distance);
            self.mouth_nav = Some(nav.position);
            self.axis_nav = Some(axis);
        }
        self.backoff_depth = nav.depth;
        if self.retries >= self.params.max_retries {
            self.enter(
                DockingPhase::Failed,
                notes,
                &format!("{why}; no retries left"),
            );
        } else {
            self.enter(DockingPhase::BackOff, notes, why);
        }
    }

    /// LOS demand along the axis.
    fn axis_demand(
        &mut self,
        g: &DockingGeometry,
        nav: &Navigation,
        speed: f64,
        lookahead: f64,
        dt: f64,
    ) -> Demand {
        // With a measured cross current the crab feed-forward does the integral's work; the
        // integral then only winds up in the turn-in transient and overshoots (docking_coastal:
        // 28/40 → 36/40 on the world's goals without it), so it is off above `integral_max_current`.
        let measured_cross = self
            .current
            .map_or(0.0, |c| starboard_of(&c, g.entry_heading).abs());
        let sigma = if self.params.max_crab_angle > 0.0
            && measured_cross > self.params.integral_max_current
        {
            0.0
        } else {
            self.params.integral_gain
        };
        let e = g.cross_track;
        // Conditional integration near the axis only (anti-windup, as in guidance).
        if sigma > 0.0 && dt > 0.0 && e.abs() < 1.0 {
            let arg = e + sigma * self.y_int;
            self.y_int += dt * lookahead * e / (lookahead * lookahead + arg * arg);
            let lim = 2.0 / sigma;
            self.y_int = self.y_int.clamp(-lim, lim);
        }
        if self.autopilot.is_holonomic() {
            // A carrot on the axis `speed · 2 s` nearer the mouth than the capture point (inside
            // the funnel at the end, so the vehicle keeps moving through the mouth).
            let d_target = g.distance - speed * 2.0;
            let target = g.mouth + g.axis * d_target;
            return Demand::Station {
                position_error: target - g.capture_point,
                velocity: -g.axis * speed,
                heading: g.entry_heading,
            };
        }
        let course = g.entry_heading - ((e + sigma * self.y_int) / lookahead).atan();
        let heading = wrap_angle(course - self.crab(course, nav, speed));
        Demand::Course {
            speed,
            heading,
            depth: g.depth_demand,
        }
    }

    /// The heading sweep of a torpedo vehicle that has not yet seen the station (see
    /// [`DockingParams::search_sweep`]), at the lost-track hold speed.
    fn sweep_demand(&mut self, nav: &Navigation) -> Demand {
        let p = self.params;
        let yaw = nav.yaw();
        let (centre, side, width, depth) = *self.sweep.get_or_insert_with(|| {
            // Upstream first: the current carries the vehicle past the station downstream.
            let side = match self.current {
                Some(c) if c.xy().norm() > 0.02 && starboard_of(&c, yaw) > 0.0 => -1.0,
                _ => 1.0,
            };
            (yaw, side, p.search_sweep, nav.depth)
        });
        let target = wrap_angle(centre + side * width);
        if wrap_angle(target - yaw).abs() < 3f64.to_radians() {
            let wider = (width + p.search_sweep).min(std::f64::consts::PI);
            self.sweep = Some((centre, -side, wider, depth));
        }
        Demand::Course {
            speed: p.lost.min_speed.max(p.lost.search_speed),
            heading: target,
            depth,
        }
    }

    /// Low-pass the vehicle's own current measurement.
    fn update_current(&mut self, nav: &Navigation, dt: f64) {
        let Some(m) = nav.current_nav() else {
            return;
        };
        let m = Vector3::new(m.x, m.y, 0.0);
        self.current = Some(match self.current {
            Some(c) if dt > 0.0 => c + (m - c) * (dt / (self.params.current_time_constant_s + dt)),
            Some(c) => c,
            None => m,
        });
    }

    /// The heading a torpedo vehicle re-orients on: towards the mouth, unless the mouth lies
    /// inside the circle it would turn on (see [`DockingParams::turn_radius`]); then straight on
    /// until the mouth is 10 % outside that circle.
    fn reorient_heading(&mut self, nav: &Navigation, to_mouth: f64, mouth: Vector3<f64>) -> f64 {
        let p = &self.params;
        let yaw = nav.yaw();
        let err = wrap_angle(to_mouth - yaw);
        if self.autopilot.is_holonomic() || p.turn_radius <= 0.0 || err.abs() <= p.reorient_heading
        {
            self.opening = None;
            return to_mouth;
        }
        // Centre of the turn towards the mouth (to starboard for a positive error).
        let side = err.signum();
        let centre = nav.position.xy()
            + nalgebra::Vector2::new(-yaw.sin(), yaw.cos()) * (side * p.turn_radius);
        let from_centre = (mouth.xy() - centre).norm();
        match self.opening {
            Some(_) if from_centre >= OPENING_CLEARANCE * p.turn_radius => self.opening = None,
            None if from_centre < p.turn_radius => self.opening = Some(yaw),
            _ => {}
        }
        self.opening.unwrap_or(to_mouth)
    }

    /// Stall recovery of a torpedo vehicle in `BackOff` and `Reorient` (see
    /// [`DockingParams::stall_speed`]): replaces an ahead `demand` by going astern while wedged.
    fn unstall(
        &mut self,
        t: f64,
        nav: &Navigation,
        demand: Demand,
        notes: &mut Vec<String>,
    ) -> Demand {
        let p = &self.params;
        let retreating = matches!(self.phase, DockingPhase::BackOff | DockingPhase::Reorient);
        if self.autopilot.is_holonomic() || !retreating {
            self.stalled_since = None;
            self.astern = None;
            return demand;
        }
        if self.astern.is_some_and(|(until, _)| t >= until) {
            self.astern = None;
        }
        if self.astern.is_none() {
            let ahead =
                matches!(demand, Demand::Course { speed, .. } if speed > 2.0 * p.stall_speed);
            if !ahead || nav.velocity_nav().xy().norm() >= p.stall_speed {
                self.stalled_since = None;
                return demand;
            }
            let since = *self.stalled_since.get_or_insert(t);
            if t - since < p.stall_time_s {
                return demand;
            }
            notes.push(format!(
                "stalled for {:.1} s: astern for {:.1} s",
                t - since,
                p.astern_time_s
            ));
            self.astern = Some((t + p.astern_time_s, nav.yaw()));
            self.stalled_since = None;
        }
        self.astern.map_or(demand, |(_, heading)| Demand::Course {
            speed: -p.astern_speed,
            heading,
            depth: self.backoff_depth,
        })
    }

    /// Does the capture point's course over ground pass within `brake_clearance` of the mouth
    /// (as frozen at the abort) within `brake_horizon_s`? Only while moving towards it, and
    /// only after an abort off the mouth.
    fn closing_on_mouth(&self, nav: &Navigation) -> bool {
        let p = &self.params;
        let Some(mouth) = self.mouth_nav.filter(|_| self.brake_on_loop) else {
            return false;
        };
        let nose = nav.position + nav.attitude * p.capture_point_in_body;
        let d = (mouth - nose).xy();
        let v = nav.velocity_nav().xy();
        let v2 = v.norm_squared();
        if d.norm() <= p.brake_clearance {
            return d.dot(&v) > 0.0;
        }
        if v2 < 1e-6 {
            return false;
        }
        let t_closest = d.dot(&v) / v2;
        t_closest > 0.0
            && t_closest <= p.brake_horizon_s
            && (d - v * t_closest).norm() <= p.brake_clearance
    }

    /// The crab angle that holds `course` over ground in the estimated current at `speed`
    /// through the water, rad (heading = course − crab).
    fn crab(&self, course: f64, nav: &Navigation, speed: f64) -> f64 {
        let lim = self.params.max_crab_angle;
        let Some(c) = self.current.filter(|_| lim > 0.0) else {
            return 0.0;
        };
        let u = nav.water_velocity_body.map_or(speed, |w| w.x).max(0.2);
        (starboard_of(&c, course) / u)
            .clamp(-lim.sin(), lim.sin())
            .asin()
    }
}

impl Controller for DockingController {
    fn step(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let nav = input.nav;
        let p = self.params;
        let mut notes = Vec::new();
        let track = input.track(p.station);
        let tracking = track.is_some_and(|t| t.state == TrackState::Tracking);
        // Any sighting, even a tentative one, ends the sweep's excuse.
        self.seen |= track.is_some_and(|t| t.state != TrackState::Lost);
        if let Some(t) = track
            && t.state == TrackState::Tracking
            && t.staleness <= p.lost.fresh_s
        {
            self.last_fresh_t = Some(input.t);
        }
        self.update_current(nav, input.dt);
        let phase_before = self.phase;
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
        if input.events.captured && self.phase != DockingPhase::Captured {
            self.enter(DockingPhase::Captured, &mut notes, "capture reported");
        }
        // Transitions.
        match self.phase {
            DockingPhase::Searching => {
                if tracking {
                    self.enter(DockingPhase::Approach, &mut notes, "station tracked");
                }
            }
            DockingPhase::Approach | DockingPhase::Align | DockingPhase::Homing => {
                let stale = track
                    .is_none_or(|t| t.state == TrackState::Lost || t.staleness > p.abort_stale_s);
                if input.events.contact && !input.events.captured {
                    self.abort(geo.as_ref(), nav, &mut notes, "contact without capture");
                } else if stale && !in_blind {
                    self.abort(geo.as_ref(), nav, &mut notes, "station estimate lost");
                } else if let Some(g) = geo {
                    // Against the heading that holds the entry course in the current.
                    let crab = self.crab(g.entry_heading, nav, p.homing_speed);
                    let heading_err = wrap_angle(g.entry_heading - crab - nav.yaw()).abs();
                    // Cross-track at the mouth if the course over ground were held (within 45°
                    // of the entry direction; otherwise no prediction).
                    let v = nav.velocity_nav();
                    let course_err = wrap_angle(v.y.atan2(v.x) - g.entry_heading);
                    let predicted_miss = if course_err.abs() < std::f64::consts::FRAC_PI_4 {
                        g.cross_track + g.distance.max(0.0) * course_err.tan()
                    } else {
                        f64::INFINITY
                    };
                    match self.phase {
                        DockingPhase::Approach if g.distance <= p.align_distance => {
                            self.enter(DockingPhase::Align, &mut notes, "near the axis entry");
                        }
                        DockingPhase::Align => {
                            if g.lateral <= p.homing_lateral && heading_err <= p.homing_heading {
                                self.enter(DockingPhase::Homing, &mut notes, "aligned");
                            } else if !self.autopilot.is_holonomic()
                                && g.distance < p.early_abort_distance
                                && g.lateral > p.early_abort_lateral
                                && predicted_miss * g.cross_track > 0.0
                                && predicted_miss.abs() > p.mouth_radius
                            {
                                self.abort(geo.as_ref(), nav, &mut notes, "will miss the mouth");
                            } else if g.distance < p.min_align_distance {
                                if g.lateral <= p.homing_lateral
                                    || predicted_miss.abs() <= p.homing_lateral
                                {
                                    self.enter(
                                        DockingPhase::Homing,
                                        &mut notes,
                                        "committed on the axis",
                                    );
                                } else {
                                    self.abort(
                                        geo.as_ref(),
                                        nav,
                                        &mut notes,
                                        "not aligned in time",
                                    );
                                }
                            }
                        }
                        DockingPhase::Homing => {
                            let corridor = p
                                .mouth_radius
                                .max(g.distance.max(0.0) * p.cone_half_angle.tan());
                            // Off the cone and not converging back onto the mouth.
                            if g.lateral > corridor && predicted_miss.abs() > p.mouth_radius {
                                self.abort(geo.as_ref(), nav, &mut notes, "left the cone");
                            }
                        }
                        _ => {}
                    }
                }
            }
            DockingPhase::BackOff => {
                let reached = self
                    .standoff_nav
                    .is_none_or(|s| (s - nav.position).xy().norm() <= p.standoff_radius)
                    || input.t - self.phase_t > p.reacquire_timeout_s;
                if reached {
                    self.enter(DockingPhase::Reorient, &mut notes, "standoff reached");
                }
            }
            DockingPhase::Reorient => {
                let facing = self.mouth_nav.is_some_and(|m| {
                    let d = m - nav.position;
                    wrap_angle(d.y.atan2(d.x) - nav.yaw()).abs() <= p.reorient_heading
                });
                if tracking && facing {
                    self.retries += 1;
                    let n = self.retries;
                    self.enter(DockingPhase::Approach, &mut notes, &format!("retry {n}"));
                } else if input.t - self.phase_t > p.reacquire_timeout_s {
                    self.retries += 1;
                    self.abort(None, nav, &mut notes, "station not re-acquired");
                }
            }
            DockingPhase::Captured | DockingPhase::Failed => {}
        }
        if self.phase != phase_before {
            self.phase_t = input.t;
            self.opening = None;
        }
        // Demands.
        let hold = Demand::Station {
            position_error: Vector3::zeros(),
            velocity: Vector3::zeros(),
            heading: nav.yaw(),
        };
        let demand = match self.phase {
            DockingPhase::Searching
                if !self.seen
                    && !self.autopilot.is_holonomic()
                    && input.t - self.phase_t > p.search_sweep_after_s =>
            {
                self.sweep_demand(nav)
            }
            DockingPhase::Searching => self
                .supervisor
                .assess(input.t, nav, track)
                .demand(nav)
                .unwrap_or(hold),
            DockingPhase::Approach | DockingPhase::Align | DockingPhase::Homing => match geo {
                Some(g) => {
                    let (speed, look) = match self.phase {
                        DockingPhase::Approach => (p.approach_speed, p.lookahead),
                        DockingPhase::Align => (p.align_speed, p.lookahead),
                        _ => (p.homing_speed, p.homing_lookahead),
                    };
                    let d = self.axis_demand(&g, input.nav, speed, look, input.dt);
                    match d {
                        // Keep the station in view: clamp the heading around its bearing.
                        Demand::Course {
                            speed,
                            heading,
                            depth,
                        } if self.phase != DockingPhase::Homing => {
                            let to_mouth = g.mouth.y.atan2(g.mouth.x);
                            let lim = p.max_bearing_to_station;
                            let off = wrap_angle(heading - to_mouth).clamp(-lim, lim);
                            Demand::Course {
                                speed,
                                heading: wrap_angle(to_mouth + off),
                                depth,
                            }
                        }
                        other => other,
                    }
                }
                None => hold,
            },
            DockingPhase::BackOff if !self.autopilot.is_holonomic() => {
                // Fly forward to the standoff point; while it lies far behind, turn to the
                // loop's side (away from the mouth) rather than the shorter way.
                let s = self.standoff_nav.unwrap_or(nav.position);
                let d = s - nav.position;
                let course = d.y.atan2(d.x);
                let yaw = nav.yaw();
                let heading = if wrap_angle(course - yaw).abs() > std::f64::consts::FRAC_PI_2 {
                    wrap_angle(yaw + self.swerve_side * std::f64::consts::FRAC_PI_3)
                } else {
                    wrap_angle(course - self.crab(course, nav, p.reorient_speed))
                };
                let speed = if self.closing_on_mouth(nav) {
                    p.brake_speed
                } else {
                    p.reorient_speed.max(p.lost.min_speed)
                };
                Demand::Course {
                    speed,
                    heading,
                    depth: self.backoff_depth,
                }
            }
            DockingPhase::BackOff => {
                let s = self.standoff_nav.unwrap_or(nav.position);
                let m = self.mouth_nav.unwrap_or(nav.position);
                let to_station = m - s;
                let err = s - nav.position;
                let mut v = err.normalize() * p.backoff_speed;
                if !v.iter().all(|x| x.is_finite()) {
                    v = Vector3::zeros();
                }
                Demand::Station {
                    position_error: Vector3::new(err.x, err.y, 0.0),
                    velocity: Vector3::new(v.x, v.y, 0.0),
                    heading: to_station.y.atan2(to_station.x),
                }
            }
            DockingPhase::Reorient => {
                let m = self.mouth_nav.unwrap_or(nav.position);
                let d = m - nav.position;
                let heading = self.reorient_heading(nav, d.y.atan2(d.x), m);
                if self.autopilot.is_holonomic() {
                    Demand::Station {
                        position_error: Vector3::zeros(),
                        velocity: Vector3::zeros(),
                        heading,
                    }
                } else {
                    Demand::Course {
                        speed: p.reorient_speed,
                        heading,
                        depth: nav.depth,
                    }
                }
            }
            DockingPhase::Captured | DockingPhase::Failed => hold,
        };
        let demand = self.unstall(input.t, nav, demand, &mut notes);
        let mut command = self.autopilot.command(&demand, nav, input.dt);
        if matches!(self.phase, DockingPhase::Captured | DockingPhase::Failed)
            && let ActuatorCommand::Torpedo { .. } = command
        {
            command = command.stop_like();
        }
        let mut errors = StatusErrors::default();
        if let Some(g) = geo {
            errors.cross_track = Some(g.cross_track);
            errors.distance_to_mouth = Some(g.distance);
            errors.range = track.map(TrackOutput::range);
            errors.heading = Some(wrap_angle(g.entry_heading - nav.yaw()));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::ControlEvents;
    use crate::filter::{Covariance12, FilterGeometry, FilterParams, RelativePoseFilter};
    use crate::testsim::{Torpedo, Vehicle, Vision};
    use nalgebra::UnitQuaternion;
    use shoal_math::Pose;

    const MOUTH_RADIUS: f64 = 0.4;

    /// Result of a docking run.
    struct Run {
        controller: DockingController,
        /// Lateral offset and heading error (rad) when the nose crossed the mouth plane, if it did.
        at_mouth: Option<(f64, f64)>,
        final_command: Option<ActuatorCommand>,
        /// Every status note, in order.
        notes: Vec<String>,
    }

    /// A docking run on the kinematic torpedo model: station at (0, 0, 5) with its axis north, the
    /// vehicle `start` with heading `yaw`. The test world reports capture when the nose crosses
    /// the mouth plane within the mouth radius, and contact (a rim strike) when it crosses
    /// outside it. `occluded(t)` hides the lights; `bias` shifts every estimate sideways in the
    /// camera frame (m).
    fn run(
        start: Vehicle,
        autopilot: Autopilot,
        params: &DockingParams,
        seconds: f64,
        occluded: &dyn Fn(f64, DockingPhase) -> bool,
        bias: f64,
        seed: u64,
    ) -> Run {
        let dt = 0.05;
        let station = Pose::translation(0.0, 0.0, 5.0);
        let g = FilterGeometry {
            body_from_camera: FilterGeometry::forward_camera(0.6, 0.0).body_from_camera,
            target_from_pattern: Pose::identity(),
        };
        let mut vision = Vision::new(g, seed);
        // The test camera sees nothing closer than 1 m.
        vision.min_range = 1.0;
        let mut filter = RelativePoseFilter::new(FilterParams::station(), g, 0).unwrap();
        let mut c = DockingController::new(*params, autopilot).unwrap();
        let mut v = start;
        let mut at_mouth = None;
        let mut captured = false;
        let mut contact = false;
        let mut final_command = None;
        let mut notes = Vec::new();
        for k in 0..(seconds / dt) as usize {
            let t = k as f64 * dt;
            let nav = v.nav();
            filter.propagate(t, &nav).unwrap();
            for mut m in vision.step(k, t, &v.pose(), &station, !occluded(t, c.phase())) {
                m.camera_from_pattern.translation.vector.x += bias;
                filter.update(&m).unwrap();
            }
            let tracks: Vec<_> = filter.output().into_iter().collect();
            let out = c.step(&ControlInput {
                t,
                dt,
                nav: &nav,
                tracks: &tracks,
                events: ControlEvents { contact, captured },
            });
            final_command = Some(out.command.clone());
            notes.extend(out.status.notes.iter().cloned());
            if captured || c.phase() == DockingPhase::Failed {
                break;
            }
            v.step(&out.command, dt);
            // The test world's capture sensor and rim.
            let nose = v.pose() * nalgebra::Point3::from(params.capture_point_in_body);
            let lateral = nose.y.hypot(nose.z - 5.0);
            let crossed = nose.x <= 0.0 && nose.x > -0.5;
            if crossed && at_mouth.is_none() {
                at_mouth = Some((lateral, wrap_angle(v.yaw() - std::f64::consts::PI)));
            }
            captured = crossed && lateral <= MOUTH_RADIUS;
            contact = crossed && lateral > MOUTH_RADIUS;
            if nose.x > 0.5 {
                at_mouth = None;
            }
        }
        Run {
            controller: c,
            at_mouth,
            final_command,
            notes,
        }
    }

    fn torpedo(p: Vector3<f64>, yaw: f64) -> Vehicle {
        Vehicle::T(Torpedo::new(p, yaw, 1.0))
    }

    /// A fully actuated vehicle (BlueROV2-Heavy-like model, thrust allocation) docks from 5 m
    /// out, 0.8 m lateral and 25° heading error with the BlueROV2 defaults: approach → align →
    /// homing → captured, entering within 0.15 m of the axis.
    #[test]
    fn fully_actuated_docks() {
        use DockingPhase::*;
        let r = run(
            Vehicle::H(crate::testsim::Holonomic::new(
                Vector3::new(5.0, 0.8, 5.3),
                std::f64::consts::PI - 25f64.to_radians(),
            )),
            Autopilot::bluerov2_heavy().unwrap(),
            &DockingParams::bluerov2_heavy(0),
            120.0,
            &|_, _| false,
            0.0,
            4,
        );
        assert_eq!(
            r.controller.history(),
            &[Searching, Approach, Align, Homing, Captured]
        );
        let (lat, _) = r.at_mouth.unwrap();
        eprintln!("fully actuated: lateral at mouth {lat:.3} m");
        assert!(lat <= 0.15, "lateral {lat}");
    }

    /// The docking start (10 m out, 1 m lateral, 20° heading error) on vision (10 Hz,
    /// 0.1 s latency, ±30° camera cone, blind closer than 1 m): the controller goes
    /// searching → approach → align → homing → captured, entering with a lateral error
    /// ≤ 0.15 m and a heading error ≤ 5°, and stops its propeller once captured.
    #[test]
    fn docks_from_offset_start() {
        use DockingPhase::*;
        let yaw = std::f64::consts::PI + 20f64.to_radians();
        let r = run(
            torpedo(Vector3::new(10.0, 1.0, 5.0), yaw),
            Autopilot::remus100().unwrap(),
            &DockingParams::remus100(0),
            80.0,
            &|_, _| false,
            0.0,
            1,
        );
        assert_eq!(
            r.controller.history(),
            &[Searching, Approach, Align, Homing, Captured]
        );
        let (lat, head) = r.at_mouth.unwrap();
        eprintln!(
            "lateral at mouth {lat:.3} m, heading error {:.2}°",
            head.to_degrees()
        );
        assert!(lat <= 0.15, "lateral {lat}");
        assert!(head.abs() <= 5f64.to_radians(), "heading {head}");
        assert!(matches!(
            r.final_command,
            Some(ActuatorCommand::Torpedo { propeller_rate, .. }) if propeller_rate == 0.0
        ));
    }

    /// Losing the estimate during the final approach aborts: an occlusion starting 1 s into
    /// homing (outside the blind zone) and lasting 6 s makes the vehicle abort, back off to the
    /// standoff point, re-orient on the station, retry once and then dock.
    #[test]
    fn aborts_on_lost_estimate_then_retries_and_docks() {
        use DockingPhase::*;
        let yaw = std::f64::consts::PI;
        let window = std::cell::Cell::new(None::<f64>);
        let occluded = |t: f64, phase: DockingPhase| {
            if phase == Homing && window.get().is_none() {
                window.set(Some(t + 1.0));
            }
            window.get().is_some_and(|t0| t >= t0 && t < t0 + 6.0)
        };
        let r = run(
            torpedo(Vector3::new(12.0, 0.3, 5.0), yaw),
            Autopilot::remus100().unwrap(),
            &DockingParams::remus100(0),
            240.0,
            &occluded,
            0.0,
            2,
        );
        let h = r.controller.history();
        eprintln!("{h:?}");
        assert_eq!(
            &h[..7],
            &[
                Searching, Approach, Align, Homing, BackOff, Reorient, Approach
            ]
        );
        assert_eq!(h.last(), Some(&Captured));
        assert_eq!(r.controller.retries(), 1);
        assert!(r.notes.iter().any(|n| n.contains("station estimate lost")));
    }

    /// Giving up: when every estimate is 1.2 m off sideways, the vehicle homes on the wrong
    /// axis and strikes the rim (contact without capture); no retry docks, and after
    /// `max_retries` = 2 retries the docking fails and the propeller stops. In this test model
    /// the loop back ends 6 m off the axis inside the vehicle's turning circle (radius about
    /// 8 m at 1 m/s, given as `turn_radius`): the re-orientation flies straight on until the
    /// mouth is clear of it and then faces the station, so no retry is lost to a
    /// re-orientation timeout. With the check off (`turn_radius` 0) the re-orientation circles
    /// the station until its timeout.
    #[test]
    fn gives_up_after_max_retries() {
        use DockingPhase::*;
        let attempt = |turn_radius: f64| {
            let params = DockingParams {
                max_retries: 2,
                turn_radius,
                ..DockingParams::remus100(0)
            };
            run(
                torpedo(Vector3::new(10.0, 0.0, 5.0), std::f64::consts::PI),
                Autopilot::remus100().unwrap(),
                &params,
                600.0,
                &|_, _| false,
                1.2,
                3,
            )
        };
        // The test model's steady turn at 1 m/s and full rudder: r = 1.2 · 13.6° · (1/1.5)².
        let model_radius = 1.0 / (1.2 * 13.6f64.to_radians() / 2.25);
        let r = attempt(model_radius);
        let h = r.controller.history();
        eprintln!("{h:?}");
        assert_eq!(h.last(), Some(&Failed));
        assert_eq!(r.controller.retries(), 2);
        let aborts = r
            .notes
            .iter()
            .filter(|n| n.contains("→ docking_backoff") || n.contains("→ docking_failed"))
            .collect::<Vec<_>>();
        assert_eq!(aborts.len(), 3, "{:?}", r.notes);
        assert!(aborts[0].contains("contact without capture"), "{aborts:?}");
        assert!(
            !aborts.iter().any(|n| n.contains("not re-acquired")),
            "{aborts:?}"
        );
        assert_eq!(h.iter().filter(|p| **p == Approach).count(), 3, "{h:?}");
        assert!(!h.contains(&Captured));
        assert!(matches!(
            r.final_command,
            Some(ActuatorCommand::Torpedo { propeller_rate, .. }) if propeller_rate == 0.0
        ));
        let circling = attempt(0.0);
        assert!(
            circling
                .notes
                .iter()
                .any(|n| n.contains("station not re-acquired")),
            "{:?}",
            circling.notes
        );
    }

    /// A synthetic station track: station `ahead` m north of the vehicle (at the origin, heading
    /// north) and `lateral` m east, its axis pointing south at the vehicle.
    fn station_track(ahead: f64, lateral: f64, staleness: f64, state: TrackState) -> TrackOutput {
        let p = Vector3::new(ahead, lateral, 0.0);
        TrackOutput {
            target: 0,
            t: 0.0,
            state,
            position: p,
            position_body: p,
            velocity: Vector3::zeros(),
            relative_velocity: Vector3::zeros(),
            nav_from_target: UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::PI),
            angular_velocity: Vector3::zeros(),
            covariance: Covariance12::identity() * 1e-4,
            position_sigma: 0.02,
            staleness,
            consecutive_rejections: 0,
        }
    }

    fn step(c: &mut DockingController, t: f64, tr: Option<TrackOutput>) -> ControlOutput {
        let nav = crate::Navigation::default();
        let tracks: Vec<_> = tr.into_iter().collect();
        c.step(&ControlInput {
            t,
            dt: 0.05,
            nav: &nav,
            tracks: &tracks,
            events: ControlEvents::default(),
        })
    }

    /// State-machine transitions on synthetic tracks: tracked → approach; within the align
    /// distance → align; aligned → homing; an approach off the cone (1 m lateral at 2.6 m, where
    /// the corridor is max(0.4, 2.6·tan 15°) = 0.70 m) aborts with "left the cone"; a stale
    /// estimate in approach aborts; a stale one inside the blind zone during homing does not
    /// (until the terminal coast time); a contact without capture aborts; capture ends it.
    #[test]
    fn transitions_on_synthetic_tracks() {
        use DockingPhase::*;
        let mk = || {
            DockingController::new(DockingParams::remus100(0), Autopilot::remus100().unwrap())
                .unwrap()
        };
        let mut c = mk();
        step(
            &mut c,
            0.0,
            Some(station_track(10.0, 0.0, 0.0, TrackState::Tracking)),
        );
        assert_eq!(c.phase(), Approach);
        step(
            &mut c,
            0.1,
            Some(station_track(8.0, 0.0, 0.0, TrackState::Tracking)),
        );
        assert_eq!(c.phase(), Align);
        step(
            &mut c,
            0.2,
            Some(station_track(7.0, 0.1, 0.0, TrackState::Tracking)),
        );
        assert_eq!(c.phase(), Homing);
        let out = step(
            &mut c,
            0.3,
            Some(station_track(3.265, 1.0, 0.0, TrackState::Tracking)),
        );
        assert_eq!(c.phase(), BackOff);
        assert!(out.status.notes.iter().any(|n| n.contains("left the cone")));
        assert_eq!(out.status.mode.as_str(), "docking_backoff");

        let mut c = mk();
        step(
            &mut c,
            0.0,
            Some(station_track(10.0, 0.0, 0.0, TrackState::Tracking)),
        );
        let out = step(
            &mut c,
            0.1,
            Some(station_track(10.0, 0.0, 1.5, TrackState::Tracking)),
        );
        assert_eq!(c.phase(), BackOff);
        assert!(out.status.notes.iter().any(|n| n.contains("estimate lost")));

        let mut c = mk();
        step(
            &mut c,
            0.0,
            Some(station_track(10.0, 0.0, 0.0, TrackState::Tracking)),
        );
        step(
            &mut c,
            0.1,
            Some(station_track(8.0, 0.0, 0.0, TrackState::Tracking)),
        );
        step(
            &mut c,
            0.2,
            Some(station_track(7.0, 0.0, 0.0, TrackState::Tracking)),
        );
        assert_eq!(c.phase(), Homing);
        // Nose 1.0 m from the mouth (capture point 0.665 m ahead, inside the 2 m blind zone),
        // estimate 2 s old: coast on.
        step(
            &mut c,
            0.3,
            Some(station_track(1.665, 0.0, 2.0, TrackState::Tracking)),
        );
        assert_eq!(c.phase(), Homing);
        // … but not beyond the terminal coast time.
        step(
            &mut c,
            0.4,
            Some(station_track(1.665, 0.0, 4.5, TrackState::Tracking)),
        );
        assert_eq!(c.phase(), BackOff);
        // A contact without capture (a rim strike) aborts.
        let mut c = mk();
        step(
            &mut c,
            0.0,
            Some(station_track(10.0, 0.0, 0.0, TrackState::Tracking)),
        );
        let nav = crate::Navigation::default();
        let tracks = [station_track(9.0, 0.0, 0.0, TrackState::Tracking)];
        let out = c.step(&ControlInput {
            t: 0.1,
            dt: 0.05,
            nav: &nav,
            tracks: &tracks,
            events: ControlEvents {
                contact: true,
                captured: false,
            },
        });
        assert_eq!(c.phase(), BackOff);
        assert!(
            out.status
                .notes
                .iter()
                .any(|n| n.contains("contact without capture"))
        );
        // Capture ends it from any phase.
        let out = c.step(&ControlInput {
            t: 0.2,
            dt: 0.05,
            nav: &nav,
            tracks: &tracks,
            events: ControlEvents {
                contact: true,
                captured: true,
            },
        });
        assert_eq!(c.phase(), Captured);
        assert_eq!(out.status.mode, Mode::Docking(Captured));
        assert!(
            DockingParams {
                cone_half_angle: 2.0,
                ..DockingParams::remus100(0)
            }
            .validate()
            .unwrap_err()
            .to_string()
            .contains("cone_half_angle")
        );
    }

    /// A torpedo vehicle wedged after an abort (it does not move over ground although asked to
    /// go ahead) goes astern after `stall_time_s`, for `astern_time_s`, then goes ahead again;
    /// and it brakes on the loop only after an abort off the mouth.
    #[test]
    fn wedged_torpedo_goes_astern_then_resumes() {
        use DockingPhase::*;
        let p = DockingParams::remus100(0);
        let mut c = DockingController::new(p, Autopilot::remus100().unwrap()).unwrap();
        let nav = crate::Navigation::default();
        // Tracked 3 m ahead, 1 m off the axis (off the mouth), then a contact: abort.
        step(
            &mut c,
            0.0,
            Some(station_track(3.0, 1.0, 0.0, TrackState::Tracking)),
        );
        c.step(&ControlInput {
            t: 0.05,
            dt: 0.05,
            nav: &nav,
            tracks: &[station_track(3.0, 1.0, 0.0, TrackState::Tracking)],
            events: ControlEvents {
                contact: true,
                captured: false,
            },
        });
        assert_eq!(c.phase(), BackOff);
        assert!(
            c.brake_on_loop,
            "aborted 1 m off the axis, beyond the mouth radius"
        );
        let rate = |out: &ControlOutput| match out.command {
            ActuatorCommand::Torpedo { propeller_rate, .. } => propeller_rate,
            ActuatorCommand::Thrusters { .. } => f64::NAN,
        };
        let mut first_astern = None;
        let mut ahead_again = None;
        let mut t = 0.1;
        while t < 20.0 {
            let out = step(&mut c, t, None);
            let r = rate(&out);
            if r < 0.0 && first_astern.is_none() {
                first_astern = Some(t);
                assert!(out.status.notes.iter().any(|n| n.contains("stalled")));
            }
            if r > 0.0 && first_astern.is_some() && ahead_again.is_none() {
                ahead_again = Some(t);
            }
            t += 0.05;
        }
        let t_astern = first_astern.expect("never went astern");
        assert!(
            (t_astern - (0.1 + p.stall_time_s)).abs() < 0.1,
            "astern at {t_astern} s"
        );
        let resumed = ahead_again.expect("never went ahead again");
        assert!(
            resumed >= t_astern + p.astern_time_s - 0.1,
            "ahead at {resumed} s"
        );
        // An abort on the axis (lost estimate, inside the mouth radius) does not brake.
        let mut c = DockingController::new(p, Autopilot::remus100().unwrap()).unwrap();
        step(
            &mut c,
            0.0,
            Some(station_track(3.0, 0.1, 0.0, TrackState::Tracking)),
        );
        step(
            &mut c,
            0.05,
            Some(station_track(3.0, 0.1, 5.0, TrackState::Lost)),
        );
        assert_eq!(c.phase(), BackOff);
        assert!(!c.brake_on_loop);
    }
}
