//! Safe behaviour when the watched vehicle is not seen, and the minimum-separation guard.
//!
//! [`LostTrackSupervisor`] grades the track each step from its state and staleness (time since
//! the last accepted estimate, see [`crate::filter`]):
//!
//! | condition | mode | behaviour |
//! |---|---|---|
//! | `Tracking`, staleness ≤ `fresh_s` | `Normal` | the controller's own law |
//! | `Tracking`, staleness ≤ `coast_s`, position σ ≤ `max_coast_sigma` | `Coast` | the controller's law on the filter's prediction |
//! | otherwise, blind for < `search_after_s` | `Hold` | hold the last good heading and depth, slow to `hold_speed_factor` of the last speed (not below `min_speed`, which keeps the fins effective); before the first good demand, keep the current speed |
//! | blind for ≥ `search_after_s` | `Search` | turn slowly (`search_yaw_rate`) towards where the target was last seen, at `search_speed` |
//!
//! Normal control resumes only when the filter reports `Tracking` again (a re-acquired track
//! must first be confirmed by the filter's `confirm_count` consistent estimates).
//!
//! [`SeparationGuard`] caps the speed towards the watched vehicle: full speed beyond
//! `slow_range`, linearly less down to zero at `stop_range` when the target is ahead (|bearing|
//! < 90°), so a follower never drives into the vehicle it follows.

use nalgebra::Vector3;

use crate::autopilot::Demand;
use crate::filter::{TrackOutput, TrackState};
use crate::nav::Navigation;
use crate::{ControlError, check_positive, check_range};

/// Parameters of the [`LostTrackSupervisor`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LostTrackParams {
    /// Staleness up to which the track counts as fresh, s (default 0.5: a few frames at 10 Hz).
    pub fresh_s: f64,
    /// Staleness up to which the controller coasts on the prediction, s (default 2.5).
    pub coast_s: f64,
    /// Largest position σ for coasting, m (default 1.0).
    pub max_coast_sigma: f64,
    /// Blind time after which the search starts, s (default 5.0).
    pub search_after_s: f64,
    /// Hold speed as a fraction of the last good speed demand (default 0.6).
    pub hold_speed_factor: f64,
    /// Lowest hold speed, m/s (default 0.5 for a torpedo vehicle; 0 for a hovering one).
    pub min_speed: f64,
    /// Search speed, m/s (default 0.8; 0 = turn on the spot for a hovering vehicle).
    pub search_speed: f64,
    /// Search turn rate, rad/s (default 0.1, a ~8 m radius at 0.8 m/s).
    pub search_yaw_rate: f64,
}

impl LostTrackParams {
    /// Defaults for a torpedo vehicle (REMUS 100).
    #[must_use]
    pub fn torpedo() -> Self {
        Self {
            fresh_s: 0.5,
            coast_s: 2.5,
            max_coast_sigma: 1.0,
            search_after_s: 5.0,
            hold_speed_factor: 0.6,
            min_speed: 0.5,
            search_speed: 0.8,
            search_yaw_rate: 0.1,
        }
    }

    /// Defaults for a hovering vehicle (BlueROV2 Heavy): stop and hold, search by turning on the
    /// spot.
    #[must_use]
    pub fn hovering() -> Self {
        Self {
            hold_speed_factor: 0.0,
            min_speed: 0.0,
            search_speed: 0.0,
            search_yaw_rate: 0.2,
            ..Self::torpedo()
        }
    }

    pub fn validate(&self) -> Result<(), ControlError> {
        check_range("lost_track.fresh_s", self.fresh_s, 0.0, 1e6)?;
        check_range("lost_track.coast_s", self.coast_s, self.fresh_s, 1e6)?;
        check_range("lost_track.max_coast_sigma", self.max_coast_sigma, 0.0, 1e6)?;
        check_range(
            "lost_track.search_after_s",
            self.search_after_s,
            self.coast_s,
            1e6,
        )?;
        check_range(
            "lost_track.hold_speed_factor",
            self.hold_speed_factor,
            0.0,
            1.0,
        )?;
        check_range("lost_track.min_speed", self.min_speed, 0.0, 10.0)?;
        check_range("lost_track.search_speed", self.search_speed, 0.0, 10.0)?;
        check_range("lost_track.search_yaw_rate", self.search_yaw_rate, 0.0, 2.0)
    }
}

impl Default for LostTrackParams {
    fn default() -> Self {
        Self::torpedo()
    }
}

/// The supervisor's verdict for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SafetyMode {
    /// Fresh track: normal control.
    Normal,
    /// Briefly stale: normal control on the prediction.
    Coast,
    /// Blind: hold heading and depth, slow down.
    Hold {
        heading: f64,
        depth: f64,
        speed: f64,
    },
    /// Blind for long: search turn (positive rate = to starboard).
    Search {
        yaw_rate: f64,
        depth: f64,
        speed: f64,
    },
}

impl SafetyMode {
    /// Is the controller's own law in charge?
    #[must_use]
    pub fn is_normal(&self) -> bool {
        matches!(self, Self::Normal | Self::Coast)
    }

    /// The demand of a safe mode (`None` for `Normal`/`Coast`). A hovering vehicle holds its
    /// position when its hold speed is zero.
    #[must_use]
    pub fn demand(&self, nav: &Navigation) -> Option<Demand> {
        match *self {
            Self::Normal | Self::Coast => None,
            Self::Hold {
                heading,
                depth,
                speed,
            } => Some(if speed > 0.0 {
                Demand::Course {
                    speed,
                    heading,
                    depth,
                }
            } else {
                Demand::Station {
                    position_error: Vector3::new(0.0, 0.0, depth - nav.depth),
                    velocity: Vector3::zeros(),
                    heading,
                }
            }),
            Self::Search {
                yaw_rate,
                depth,
                speed,
            } => Some(Demand::Turn {
                speed,
                yaw_rate,
                depth,
            }),
        }
    }
}

/// Grades a track and remembers the last good demand. See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct LostTrackSupervisor {
    pub params: LostTrackParams,
    last_heading: Option<f64>,
    last_depth: Option<f64>,
    /// `None` until the first good demand.
    last_speed: Option<f64>,
    /// Sign of the last good bearing (+1 starboard).
    last_bearing_sign: f64,
    /// When the track was last fresh, s.
    last_fresh_t: Option<f64>,
    blind_since: Option<f64>,
}

impl LostTrackSupervisor {
    pub fn new(params: LostTrackParams) -> Result<Self, ControlError> {
        params.validate()?;
        Ok(Self {
            params,
            last_heading: None,
            last_depth: None,
            last_speed: None,
            last_bearing_sign: 1.0,
            last_fresh_t: None,
            blind_since: None,
        })
    }

    /// Remember the demand of a normal step (what `Hold` will keep).
    pub fn record_good(&mut self, heading: f64, depth: f64, speed: f64) {
        self.last_heading = Some(heading);
        self.last_depth = Some(depth);
        self.last_speed = Some(speed);
    }

    /// How long the vehicle has been blind, s (0 when not).
    #[must_use]
    pub fn blind_time(&self, t: f64) -> f64 {
        self.blind_since.map_or(0.0, |t0| (t - t0).max(0.0))
    }

    /// Grade the track for this step.
    pub fn assess(&mut self, t: f64, nav: &Navigation, track: Option<&TrackOutput>) -> SafetyMode {
        let p = self.params;
        if let Some(tr) = track
            && tr.state == TrackState::Tracking
        {
            if tr.staleness <= p.fresh_s {
                self.blind_since = None;
                self.last_fresh_t = Some(t);
                let b = tr.bearing_body();
                self.last_bearing_sign = if b < 0.0 { -1.0 } else { 1.0 };
                return SafetyMode::Normal;
            }
            if tr.staleness <= p.coast_s && tr.position_sigma <= p.max_coast_sigma {
                self.blind_since = None;
                return SafetyMode::Coast;
            }
        }
        let since = *self.blind_since.get_or_insert(t);
        let heading = *self.last_heading.get_or_insert(nav.yaw());
        let depth = *self.last_depth.get_or_insert(nav.depth);
        // Blind time counts from the last fresh estimate when there was one.
        let blind = t - self.last_fresh_t.unwrap_or(since).min(since);
        if blind < p.search_after_s {
            // Before the first good demand the vehicle has lost nothing yet: a cruising vehicle
            // keeps the speed it was launched with while it acquires (a stop-and-hold one,
            // `hold_speed_factor` 0, stops as always).
            let speed = match self.last_speed {
                Some(s) => s * p.hold_speed_factor,
                None if p.hold_speed_factor > 0.0 => nav.surge().max(0.0),
                None => 0.0,
            };
            SafetyMode::Hold {
                heading,
                depth,
                speed: speed.max(p.min_speed),
            }
        } else {
            SafetyMode::Search {
                yaw_rate: self.last_bearing_sign * p.search_yaw_rate,
                depth,
                speed: p.search_speed,
            }
        }
    }
}

/// The minimum-separation guard. See the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeparationGuard {
    /// Range at and below which the speed towards the target is zero, m (REMUS default 2.0 m,
    /// 1.5 vehicle lengths).
    pub stop_range: f64,
    /// Range below which the speed is reduced, m (default 3.5 m).
    pub slow_range: f64,
}

impl SeparationGuard {
    /// REMUS 100 defaults.
    #[must_use]
    pub fn torpedo() -> Self {
        Self {
            stop_range: 2.0,
            slow_range: 3.5,
        }
    }

    /// BlueROV2 Heavy defaults (0.46 m long).
    #[must_use]
    pub fn hovering() -> Self {
        Self {
            stop_range: 1.0,
            slow_range: 2.0,
        }
    }

    pub fn validate(&self) -> Result<(), ControlError> {
        check_positive("separation.stop_range", self.stop_range)?;
        check_range(
            "separation.slow_range",
            self.slow_range,
            self.stop_range,
            1e6,
        )
    }

    /// Speed factor in [0, 1] for a target at `range` (ahead).
    #[must_use]
    pub fn factor(&self, range: f64) -> f64 {
        if range >= self.slow_range {
            1.0
        } else if self.slow_range - self.stop_range < 1e-9 {
            if range > self.stop_range { 1.0 } else { 0.0 }
        } else {
            ((range - self.stop_range) / (self.slow_range - self.stop_range)).clamp(0.0, 1.0)
        }
    }

    /// Limit a demand given the track; returns the (possibly) reduced demand and whether the
    /// guard acted.
    #[must_use]
    pub fn limit(&self, demand: Demand, track: &TrackOutput) -> (Demand, bool) {
        let range = track.range();
        let f = self.factor(range);
        if f >= 1.0 {
            return (demand, false);
        }
        let behind = track.bearing_body().abs() >= std::f64::consts::FRAC_PI_2;
        match demand {
            Demand::Course { .. } | Demand::Turn { .. } if behind => (demand, false),
            Demand::Course {
                speed,
                heading,
                depth,
            } => (
                Demand::Course {
                    speed: speed.min(speed.max(0.0) * f),
                    heading,
                    depth,
                },
                true,
            ),
            Demand::Turn {
                speed,
                yaw_rate,
                depth,
            } => (
                Demand::Turn {
                    speed: speed.min(speed.max(0.0) * f),
                    yaw_rate,
                    depth,
                },
                true,
            ),
            Demand::Station {
                position_error,
                velocity,
                heading,
            } => {
                // Scale the components towards the target, keep the others.
                let u = track.position / range.max(1e-9);
                let scale = |x: Vector3<f64>| {
                    let towards = x.dot(&u);
                    if towards > 0.0 {
                        x - u * (towards * (1.0 - f))
                    } else {
                        x
                    }
                };
                (
                    Demand::Station {
                        position_error: scale(position_error),
                        velocity: scale(velocity),
                        heading,
                    },
                    true,
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::Covariance12;
    use nalgebra::UnitQuaternion;

    pub(crate) fn track(
        t: f64,
        state: TrackState,
        staleness: f64,
        pos: Vector3<f64>,
    ) -> TrackOutput {
        TrackOutput {
            target: 0,
            t,
            state,
            position: pos,
            position_body: pos,
            velocity: Vector3::zeros(),
            relative_velocity: Vector3::zeros(),
            nav_from_target: UnitQuaternion::identity(),
            angular_velocity: Vector3::zeros(),
            covariance: Covariance12::identity() * 0.01,
            position_sigma: 0.17,
            staleness,
            consecutive_rejections: 0,
        }
    }

    /// The supervisor's grading over a blind period: fresh → coast → hold (heading and depth of
    /// the last good demand, speed 60 % of it) → search after 5 s (turning towards the side the
    /// target was last seen on) → normal again only once the filter reports `Tracking`
    /// (a tentative re-initialised track keeps the safe mode).
    #[test]
    fn lost_track_sequence() {
        let mut s = LostTrackSupervisor::new(LostTrackParams::torpedo()).unwrap();
        let nav = Navigation::default();
        let port = Vector3::new(5.0, -1.0, 0.0);
        s.record_good(0.3, 6.0, 1.5);
        assert_eq!(
            s.assess(
                0.0,
                &nav,
                Some(&track(0.0, TrackState::Tracking, 0.1, port))
            ),
            SafetyMode::Normal
        );
        assert_eq!(
            s.assess(
                1.0,
                &nav,
                Some(&track(1.0, TrackState::Tracking, 1.0, port))
            ),
            SafetyMode::Coast
        );
        assert_eq!(
            s.assess(
                2.0,
                &nav,
                Some(&track(2.0, TrackState::Tracking, 2.0, port))
            ),
            SafetyMode::Coast,
            "a 2 s occlusion is coasted"
        );
        match s.assess(
            3.0,
            &nav,
            Some(&track(3.0, TrackState::Tracking, 3.0, port)),
        ) {
            SafetyMode::Hold {
                heading,
                depth,
                speed,
            } => {
                assert!((heading - 0.3).abs() < 1e-12 && (depth - 6.0).abs() < 1e-12);
                assert!((speed - 0.9).abs() < 1e-12);
            }
            m => panic!("expected hold, got {m:?}"),
        }
        assert!(matches!(
            s.assess(4.0, &nav, Some(&track(4.0, TrackState::Lost, 4.0, port))),
            SafetyMode::Hold { .. }
        ));
        match s.assess(6.0, &nav, Some(&track(6.0, TrackState::Lost, 6.0, port))) {
            SafetyMode::Search { yaw_rate, .. } => assert!(yaw_rate < 0.0, "turn to port"),
            m => panic!("expected search, got {m:?}"),
        }
        assert!(matches!(
            s.assess(
                7.0,
                &nav,
                Some(&track(7.0, TrackState::Tentative, 0.0, port))
            ),
            SafetyMode::Search { .. }
        ));
        assert_eq!(
            s.assess(
                7.2,
                &nav,
                Some(&track(7.2, TrackState::Tracking, 0.0, port))
            ),
            SafetyMode::Normal
        );
        // No track at all from the start: hold the current heading, depth and speed (the
        // vehicle has lost nothing yet); a stop-and-hold vehicle stops.
        let mut fresh = LostTrackSupervisor::new(LostTrackParams::torpedo()).unwrap();
        let cruising = Navigation {
            velocity_body: Vector3::new(1.4, 0.0, 0.0),
            ..Navigation::default()
        };
        assert!(matches!(
            fresh.assess(0.0, &cruising, None),
            SafetyMode::Hold { depth, speed, .. } if depth.abs() < 1e-12 && (speed - 1.4).abs() < 1e-12
        ));
        let mut hover = LostTrackSupervisor::new(LostTrackParams::hovering()).unwrap();
        assert!(matches!(
            hover.assess(0.0, &cruising, None),
            SafetyMode::Hold { speed, .. } if speed == 0.0
        ));
    }

    /// The separation guard: full speed beyond the slow range, linearly less inside, zero at
    /// the stop range for a target ahead; a target behind does not slow the vehicle; a hovering
    /// vehicle's approach component is removed while its sideways component is kept.
    #[test]
    fn separation_guard() {
        let g = SeparationGuard::torpedo();
        let d = Demand::Course {
            speed: 1.5,
            heading: 0.0,
            depth: 5.0,
        };
        let speed = |r: f64, ahead: bool| {
            let pos = Vector3::new(if ahead { r } else { -r }, 0.0, 0.0);
            match g.limit(d, &track(0.0, TrackState::Tracking, 0.0, pos)).0 {
                Demand::Course { speed, .. } => speed,
                _ => unreachable!(),
            }
        };
        assert!((speed(5.0, true) - 1.5).abs() < 1e-12);
        assert!((speed(2.75, true) - 0.75).abs() < 1e-12);
        assert!(speed(1.9, true).abs() < 1e-12);
        assert!((speed(1.9, false) - 1.5).abs() < 1e-12);
        let st = Demand::Station {
            position_error: Vector3::new(1.0, 1.0, 0.0),
            velocity: Vector3::zeros(),
            heading: 0.0,
        };
        let tr = track(0.0, TrackState::Tracking, 0.0, Vector3::new(1.0, 0.0, 0.0));
        match SeparationGuard::hovering().limit(st, &tr) {
            (Demand::Station { position_error, .. }, true) => {
                assert!(position_error.x.abs() < 1e-12 && (position_error.y - 1.0).abs() < 1e-12);
            }
            other => panic!("{other:?}"),
        }
        assert!(
            SeparationGuard {
                stop_range: 3.0,
                slow_range: 2.0
            }
            .validate()
            .is_err()
        );
    }
}
