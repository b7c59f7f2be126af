//! The onboard side of one vehicle: its relative-pose filters and its controller, stepped on
//! what its sensors report and nothing else.
//!
//! [`Onboard::step`] takes one [`Senses`] — the vehicle's own navigation solution, the events
//! its own sensors raised (an IMU-sensed contact, the station's latch learnt over the docking
//! link) and the camera estimates whose latency has passed — and returns the controller's
//! output. The simulator builds `Senses` in its sensors stage from the physics and seeded noise;
//! this crate does not depend on the physics crates, so nothing here can name the truth
//! (checked by the workspace's dependency table, `tests/architecture.rs`). Replaying a
//! recorded sequence of `Senses` into a fresh `Onboard` gives the same commands bit for bit.
//!
//! Order inside a step (the order of the paper-era loop, kept so runs stay reproducible): for
//! each watched target in turn, propagate its filter to `t` on the navigation, then update it
//! with its estimates in arrival order; then step the controller on the tracks.

use crate::ControlError;
use crate::controller::{ControlEvents, ControlInput, ControlOutput, Controller};
use crate::filter::{PoseMeasurement, RelativePoseFilter, TrackEvent, TrackOutput};
use crate::nav::Navigation;

/// Everything one vehicle's onboard side receives for one control step.
#[derive(Debug, Clone, PartialEq)]
pub struct Senses {
    /// Time, s.
    pub t: f64,
    /// Control step, s.
    pub dt: f64,
    /// The vehicle's own navigation solution (dead reckoning from its AHRS, DVL, depth sensor
    /// and gyros).
    pub nav: Navigation,
    /// Events from the vehicle's own sensors this step.
    pub events: ControlEvents,
    /// Camera estimates that reached the vehicle this step: (index of the watched target, the
    /// estimate stamped with its capture time), in arrival order.
    pub estimates: Vec<(usize, PoseMeasurement)>,
}

/// What one onboard step gives.
#[derive(Debug, Clone)]
pub struct OnboardStep {
    pub output: ControlOutput,
    /// Track events of every filter this step, in target order.
    pub track_events: Vec<TrackEvent>,
}

/// A vehicle's filters (one per watched target) and its controller.
pub struct Onboard {
    controller: Box<dyn Controller>,
    filters: Vec<RelativePoseFilter>,
    tracks: Vec<Option<TrackOutput>>,
}

impl Onboard {
    /// An onboard side with one filter per watched target, in the order `Senses::estimates`
    /// indexes them.
    #[must_use]
    pub fn new(controller: Box<dyn Controller>, filters: Vec<RelativePoseFilter>) -> Self {
        let tracks = vec![None; filters.len()];
        Self {
            controller,
            filters,
            tracks,
        }
    }

    /// One control step on `senses`.
    ///
    /// # Errors
    /// A filter refuses a non-finite time, navigation or estimate, or an estimate names a
    /// target this vehicle does not watch.
    pub fn step(&mut self, senses: &Senses) -> Result<OnboardStep, ControlError> {
        if let Some((i, _)) = senses
            .estimates
            .iter()
            .find(|(i, _)| *i >= self.filters.len())
        {
            return Err(ControlError::Invalid {
                what: "senses.estimates".into(),
                message: format!(
                    "an estimate of target {i}, but the vehicle watches {} target(s)",
                    self.filters.len()
                ),
            });
        }
        let mut track_events = Vec::new();
        for (i, filter) in self.filters.iter_mut().enumerate() {
            track_events.extend(filter.propagate(senses.t, &senses.nav)?);
            for (_, m) in senses.estimates.iter().filter(|(j, _)| *j == i) {
                let (_, events) = filter.update(m)?;
                track_events.extend(events);
            }
            self.tracks[i] = filter.output();
        }
        let tracks: Vec<TrackOutput> = self.tracks.iter().flatten().cloned().collect();
        let output = self.controller.step(&ControlInput {
            t: senses.t,
            dt: senses.dt,
            nav: &senses.nav,
            tracks: &tracks,
            events: senses.events,
        });
        Ok(OnboardStep {
            output,
            track_events,
        })
    }

    /// The track of watched target `i` after the last step (`None` before it was first seen).
    #[must_use]
    pub fn track(&self, i: usize) -> Option<&TrackOutput> {
        self.tracks.get(i).and_then(Option::as_ref)
    }

    /// The controller's name.
    #[must_use]
    pub fn controller_name(&self) -> &str {
        self.controller.name()
    }

    /// Replace the controller (the filters keep their state).
    pub fn set_controller(&mut self, controller: Box<dyn Controller>) {
        self.controller = controller;
    }
}
