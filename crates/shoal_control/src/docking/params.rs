//! The docking controller's parameters ([`DockingParams`]) with the REMUS 100 and BlueROV2
//! Heavy defaults and their validation. The module docs of [`crate::docking`] say where each
//! one acts in the state machine.

use nalgebra::Vector3;

use crate::safety::LostTrackParams;
use crate::{ControlError, check_positive, check_range};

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
    /// ([`crate::Navigation::current_nav`]), low-passed; without a water track nothing is fed forward.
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
    /// After the IMU senses a contact, wait this long for the station's latch before calling it
    /// a rim strike and aborting, s (default 3.0: in the docking world the nose is held in the
    /// cradle up to 1.4 s after the first touch of the cone, then 0.2 s of latch debounce and
    /// 0.5 s over the docking link; with 2.0, 11 of 100 runs aborted for a moment before the
    /// latch arrived, with 3.0 still 8 of 100, all captured at the same time). The IMU cannot
    /// tell the rim from the cone.
    pub latch_wait_s: f64,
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
    /// A transit on the vehicle's own navigation to the station's axis before it has seen the
    /// station (`None`: search from where it starts).
    pub transit: Option<TransitPlan>,
}

/// The transit leg of a docking mission: fly on the vehicle's own navigation to a point on the
/// station's axis (from the station's surveyed position), then along the axis towards the mouth
/// until the lights are seen. The navigation's drift is what the vision must then correct.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransitPlan {
    /// The point to reach, navigation frame (NED), m.
    pub waypoint_nav: Vector3<f64>,
    /// Heading into the station along its axis, rad.
    pub entry_heading: f64,
    /// Transit speed, m/s (default 1.5, the REMUS 100's cruise).
    pub speed: f64,
    /// The waypoint counts as reached within this horizontal distance, m (default 3).
    pub arrive_radius: f64,
    /// After the waypoint, fly the entry heading this long before sweeping for the lights, s
    /// (default 30: long enough to close 15 m at the search speed).
    pub along_axis_s: f64,
}

impl Default for TransitPlan {
    fn default() -> Self {
        Self {
            waypoint_nav: Vector3::zeros(),
            entry_heading: 0.0,
            speed: 1.5,
            arrive_radius: 3.0,
            along_axis_s: 30.0,
        }
    }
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
            latch_wait_s: 3.0,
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
            transit: None,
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
        if let Some(t) = &self.transit {
            if !t.waypoint_nav.iter().all(|x| x.is_finite()) || !t.entry_heading.is_finite() {
                return Err(ControlError::NonFinite {
                    what: "docking.transit waypoint or entry heading".into(),
                });
            }
            check_range("docking.transit.speed", t.speed, 0.05, 10.0)?;
            check_range("docking.transit.arrive_radius", t.arrive_radius, 0.1, 1e3)?;
            check_range("docking.transit.along_axis_s", t.along_axis_s, 0.0, 1e4)?;
        }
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
            ("docking.latch_wait_s", self.latch_wait_s),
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
