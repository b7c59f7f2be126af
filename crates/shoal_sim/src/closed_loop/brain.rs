//! The vehicles' brains: each closed-loop vehicle's [`Onboard`] side (its relative-pose filters
//! and its controller, in `shoal_control`, a crate that cannot name the physics) stepped on the
//! [`Senses`] of the sensors stage; around it, the sim's own bookkeeping: the camera estimates in
//! flight, the modes visited and the time in safe modes (metrics), and the command applied to the
//! vehicle's actuators. Open-loop vehicles follow their command schedule.

use std::collections::VecDeque;

use shoal_control::{
    ControlEvents, ControlStatus, Controller, DockingPhase, FinChannel, Mode, Navigation, Onboard,
    PoseMeasurement, RelativePoseFilter, Senses, TrackEvent, TrackOutput,
};

use super::metrics::{DockingState, LinkAccum};
use super::{Sim, SimError};
use crate::recorder::{EventKind, Recorder};

/// A frame waiting for its latency to pass.
#[derive(Debug, Clone)]
pub(super) struct Pending {
    pub(super) available_at: f64,
    pub(super) measurement: PoseMeasurement,
}

/// What a camera watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Watched {
    Station(usize),
    Vehicle(usize),
}

/// One watched target of one vehicle: the estimates in flight, the onboard track's last output
/// (a copy, for the region-of-interest readout and the recorder) and statistics.
pub(super) struct Watch {
    pub(super) target: Watched,
    pub(super) pending: Vec<Pending>,
    pub(super) track: Option<TrackOutput>,
    pub(super) frames: u32,
    pub(super) detections: u32,
    pub(super) last_detection: Option<f64>,
    pub(super) longest_gap: f64,
    /// (end of an occlusion window, time of the first pose after it).
    pub(super) reacquisition: Vec<(f64, Option<f64>)>,
    /// The newest estimate delivered to the onboard side (for [`Sim::observation`]).
    pub(super) last_measurement: Option<PoseMeasurement>,
}

impl Watch {
    pub(super) fn new(target: Watched) -> Self {
        Self {
            target,
            pending: Vec::new(),
            track: None,
            frames: 0,
            detections: 0,
            last_detection: None,
            longest_gap: 0.0,
            reacquisition: Vec::new(),
            last_measurement: None,
        }
    }

    /// Book a pose found at `t`.
    pub(super) fn detected(&mut self, t: f64) {
        if let Some(last) = self.last_detection {
            self.longest_gap = self.longest_gap.max(t - last);
        }
        self.last_detection = Some(t);
        for (end, first) in &mut self.reacquisition {
            if first.is_none() && t >= *end {
                *first = Some(t);
            }
        }
    }
}

/// How the controller's command reaches the vehicle's actuators.
pub(super) enum Actuation {
    /// Propeller index and the rudder and stern-plane fin indices.
    Torpedo {
        propeller: usize,
        rudder: Vec<FinChannel>,
        stern: Vec<FinChannel>,
    },
    /// One rotor rate per thruster, in the vehicle file's order.
    Thrusters,
}

/// The role's truth bookkeeping (metrics only).
pub(super) enum Kind {
    Docking(DockingState),
    Leader,
    Follower(Vec<LinkAccum>),
}

/// A closed-loop vehicle: its onboard side, what it watches, how its commands reach the
/// actuators.
pub(super) struct Brain {
    pub(super) onboard: Onboard,
    pub(super) watches: Vec<Watch>,
    pub(super) actuation: Actuation,
    pub(super) kind: Kind,
    pub(super) status: Option<ControlStatus>,
    pub(super) command: Option<shoal_control::ControlCommand>,
    pub(super) modes: Vec<String>,
    pub(super) safe_mode_s: f64,
    pub(super) blind_unsafe_s: f64,
    /// Blind time after which the controller should be in its safe behaviour, s.
    safe_after_s: f64,
    /// Own navigation of the last control step (predicts where to read the camera out).
    pub(super) last_nav: Option<Navigation>,
    /// Sensed events of the last control step (for [`Sim::observation`]).
    pub(super) last_events: ControlEvents,
    /// Every `Senses` handed to the onboard side, when tapped ([`Sim::tap_senses`]).
    pub(super) tap: Option<Vec<Senses>>,
    /// Recorded `Senses` handed to the onboard side instead of the live ones
    /// ([`Sim::replay_senses`]).
    pub(super) replay: Option<VecDeque<Senses>>,
}

impl Brain {
    /// A brain that has not stepped yet: `watches` pairs each watched target with its filter.
    pub(super) fn new(
        controller: Box<dyn Controller>,
        watches: Vec<(Watch, RelativePoseFilter)>,
        actuation: Actuation,
        kind: Kind,
        safe_after_s: f64,
    ) -> Self {
        let (watches, filters): (Vec<Watch>, Vec<RelativePoseFilter>) = watches.into_iter().unzip();
        Self {
            onboard: Onboard::new(controller, filters),
            watches,
            actuation,
            kind,
            status: None,
            command: None,
            modes: Vec::new(),
            safe_mode_s: 0.0,
            blind_unsafe_s: 0.0,
            safe_after_s,
            last_nav: None,
            last_events: ControlEvents::default(),
            tap: None,
            replay: None,
        }
    }

    /// The latest time any watched target was seen, s.
    fn last_seen(&self) -> Option<f64> {
        self.watches
            .iter()
            .filter_map(|w| w.last_detection)
            .reduce(f64::max)
    }

    /// Book the controller's mode at `t`: modes visited (with an event on each change), aborts,
    /// time in the safe modes, and time still in formation while blind past the safe delay.
    fn book_mode(
        &mut self,
        t: f64,
        dt: f64,
        mode: Mode,
        last_seen: Option<f64>,
        name: &str,
        recorder: &mut dyn Recorder,
    ) -> Result<(), SimError> {
        let mode_name = mode.as_str().to_string();
        if self.modes.last() != Some(&mode_name) {
            if mode == Mode::Docking(DockingPhase::BackOff)
                && let Kind::Docking(d) = &mut self.kind
            {
                d.aborts += 1;
            }
            let kind = match mode {
                Mode::Hold | Mode::Search => EventKind::SafeMode,
                Mode::Docking(DockingPhase::BackOff) => EventKind::Abort,
                _ => EventKind::Note,
            };
            recorder.event(t, name, kind, &format!("mode {mode_name}"))?;
            self.modes.push(mode_name);
        }
        if matches!(mode, Mode::Hold | Mode::Search) {
            self.safe_mode_s += dt;
        }
        if !self.watches.is_empty() {
            let blind = t - last_seen.unwrap_or(0.0);
            if blind > self.safe_after_s + 1.0 && matches!(mode, Mode::Formation | Mode::Coast) {
                self.blind_unsafe_s += dt;
            }
        }
        Ok(())
    }

    /// Apply the controller's command to the actuators `base` (the schedule's command at this
    /// time); `false` when the command does not fit the vehicle's actuators.
    fn actuate(
        &self,
        command: &shoal_control::ControlCommand,
        base: &mut shoal_hydro::ActuatorSetpoints,
    ) -> bool {
        match (&self.actuation, command) {
            (
                Actuation::Torpedo {
                    propeller,
                    rudder,
                    stern,
                },
                shoal_control::ControlCommand::Torpedo {
                    propeller_rate,
                    rudder: r,
                    elevator,
                },
            ) => {
                base.thruster_rates[*propeller] = *propeller_rate;
                for c in rudder {
                    base.fin_angles[c.index] = c.gain * *r;
                }
                for c in stern {
                    base.fin_angles[c.index] = c.gain * *elevator;
                }
                true
            }
            (Actuation::Thrusters, shoal_control::ControlCommand::Thrusters { rotor_rate, .. })
                if rotor_rate.len() == base.thruster_rates.len() =>
            {
                base.thruster_rates.clone_from(rotor_rate);
                true
            }
            _ => false,
        }
    }
}

impl Sim<'_> {
    /// Vehicle `k`'s command for this step: its brain's (see [`Sim::control`]) or, open loop,
    /// its schedule's.
    pub(super) fn drive(
        &mut self,
        k: usize,
        t: f64,
        dt: f64,
        recorder: &mut dyn Recorder,
    ) -> Result<(), SimError> {
        self.sample_navigation(k, t)?;
        if self.vehicles[k].brain.is_none() {
            let cmd = self.world.vehicles[k].commands.at(t).clone();
            self.dynamics.set_command(self.vehicles[k].id, cmd)?;
            Ok(())
        } else {
            self.control(k, t, dt, recorder)
        }
    }

    /// Navigation, filters and controller of closed-loop vehicle `k` for this step; its command
    /// goes to the dynamics.
    fn control(
        &mut self,
        k: usize,
        t: f64,
        dt: f64,
        recorder: &mut dyn Recorder,
    ) -> Result<(), SimError> {
        let live = self.senses(k, t, dt)?;
        let name = self.world.vehicles[k].name.clone();
        let ctl = |e: shoal_control::ControlError| SimError::Control {
            vehicle: name.clone(),
            message: e.to_string(),
        };
        let mut base = self.world.vehicles[k].commands.at(t).clone();
        let Some(b) = self.vehicles[k].brain.as_mut() else {
            return Ok(());
        };
        let senses = match b.replay.as_mut() {
            Some(recorded) => recorded.pop_front().ok_or_else(|| SimError::Control {
                vehicle: name.clone(),
                message: format!("the replayed senses ran out at t = {t} s"),
            })?,
            None => live,
        };
        let step = b.onboard.step(&senses).map_err(ctl)?;
        for (i, w) in b.watches.iter_mut().enumerate() {
            w.track = b.onboard.track(i).cloned();
        }
        b.last_nav = Some(senses.nav);
        b.last_events = senses.events;
        for (i, m) in &senses.estimates {
            if let Some(w) = b.watches.get_mut(*i) {
                w.last_measurement = Some(*m);
            }
        }
        if let Some(tap) = b.tap.as_mut() {
            tap.push(senses);
        }
        let track_events = step.track_events;
        let out = step.output;
        let last_seen = b.last_seen();
        b.book_mode(t, dt, out.status.mode, last_seen, &name, recorder)?;
        for n in &out.status.notes {
            recorder.event(t, &name, EventKind::Note, n)?;
        }
        for ev in &track_events {
            let kind = match ev {
                TrackEvent::Lost => EventKind::TrackLost,
                TrackEvent::Reacquired => EventKind::TrackReacquired,
                _ => EventKind::Note,
            };
            recorder.event(t, &name, kind, &format!("track {ev:?}"))?;
        }
        if !b.actuate(&out.command, &mut base) {
            return Err(SimError::Control {
                vehicle: name,
                message: format!(
                    "controller `{}` gave a command that does not fit the vehicle's actuators",
                    b.onboard.controller_name()
                ),
            });
        }
        b.command = Some(out.command);
        b.status = Some(out.status);
        self.dynamics.set_command(self.vehicles[k].id, base)?;
        Ok(())
    }
}
