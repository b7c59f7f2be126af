//! The fixed-step closed loop: rapier dynamics at the physics rate; on the physics steps where a
//! camera is due, that camera's view (the station's lights, other vehicles' lights and hulls) is
//! rendered with `shoal_optics` and estimated with `shoal_vision` (the VIOVG pipeline of
//! Optica 2022, default mode, the target's pattern and wavelength); the estimate, stamped with
//! its capture time, reaches the vehicle's [`RelativePoseFilter`](shoal_control::RelativePoseFilter)
//! after the camera's modelled latency; the controller (`shoal_control`) steps every physics step
//! on the vehicle's own navigation and the filtered track, and its command drives the vehicle
//! model.
//!
//! One room per concern, in the order [`Sim::step`] visits them:
//! - `build`: the sim from a world (role → controller parameters, lost-track overrides);
//! - `cameras`: frames due, region-of-interest readout, render + estimate, booking a frame;
//! - `sensors`: each vehicle's navigation sensors and dead reckoning, sensed contact, the
//!   station's latch, and the estimates whose latency passed: the vehicle's `Senses`;
//! - `brain`: each vehicle's onboard side (filters, controller) on its `Senses`, and actuation;
//! - `metrics`: the truth metrics (formation and docking) and the stop rule;
//! - `observe`: read-only views between steps for bindings that drive the loop themselves
//!   (what a vehicle knows, the truth for evaluation, the actuators a custom controller drives);
//! - `recording`: the rows of `trajectory.csv` and what the [`Recorder`] is told.
//!
//! Truth (the physics state) is read only by the sensors stage (`sensors`: navigation sensors,
//! IMU contact, the station's latch; `cameras`: rendering), by the recorder and by the metrics.
//! Controllers and filters live in `shoal_control`'s [`Onboard`](shoal_control::Onboard), which
//! cannot name the physics, and receive one [`Senses`](shoal_control::Senses) per step.
//!
//! Determinism: the physics is sequential; cameras due on the same step render in parallel, each
//! with its own noise seed derived from (world seed, vehicle, frame number), and results are
//! gathered in vehicle order, so the run is the same at any thread count.

mod brain;
mod build;
mod cameras;
mod metrics;
mod observe;
mod recording;
mod sensors;

use std::time::Instant;

use rand::rngs::Xoshiro256PlusPlus;
use shoal_control::Controller;
use shoal_dynamics::{DockingStationParams, Dynamics, HullParams, StationId, VehicleId};
use shoal_math::Pose;
use shoal_world::world::World;

use crate::recorder::{Recorder, RecorderError};
use brain::{Brain, Watched};

pub use build::{Built, build_dynamics, fin_geometry};
pub use metrics::{DockingMetrics, FormationMetrics, LinkMetrics};
pub use observe::{
    ActuatorLayout, DockingTruth, LinkTruth, Observation, VehicleTruth, WatchedKind,
    WatchedObservation,
};
pub use recording::{ExtraColumns, VehicleRow};
pub use sensors::{NavDrift, NavDriftMetrics};

/// Why a simulation could not be built or stepped.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("{world}: {message}")]
    Setup { world: String, message: String },
    #[error("physics: {0}")]
    Dynamics(#[from] shoal_dynamics::DynamicsError),
    #[error("vehicle `{vehicle}`: {message}")]
    Control { vehicle: String, message: String },
    #[error(transparent)]
    Recorder(#[from] RecorderError),
}

/// Wall-clock time spent per stage, s (for the report; never used by the loop).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timing {
    pub render_s: f64,
    pub estimate_s: f64,
    pub physics_s: f64,
    pub control_s: f64,
    pub total_s: f64,
    /// Camera frames rendered, and how many of them as a region-of-interest window.
    pub frames: u64,
    pub roi_frames: u64,
}

/// One vehicle of the loop: its body in the dynamics, its brain (closed-loop roles), its camera's
/// schedule and the truth bookkeeping of the metrics.
struct SimVehicle {
    id: VehicleId,
    hull: HullParams,
    /// The sensors stage's state for this vehicle (navigation sensors, filter, latch).
    sensors: sensors::VehicleSensors,
    brain: Option<Brain>,
    frame_every: Option<u64>,
    frame_count: u64,
    dropped_frames: u32,
    /// Frame-drop draws.
    drop_rng: Xoshiro256PlusPlus,
    /// Last time the vehicle's true yaw rate exceeded the turn threshold, s.
    last_turn: f64,
    /// Lateral step: position along the step direction when it started, and the peak since.
    step_base: Option<f64>,
    step_peak: f64,
    /// The last region-of-interest frame missed a target: read the next one out in full.
    roi_fallback: bool,
}

/// The closed-loop simulation of one world.
pub struct Sim<'w> {
    world: &'w World,
    dynamics: Dynamics,
    stations: Vec<(StationId, DockingStationParams)>,
    vehicles: Vec<SimVehicle>,
    step: u64,
    total_steps: u64,
    /// Names of the columns of [`VehicleRow::extras`] (see [`recording`]).
    extra_columns: Vec<String>,
    timing: Timing,
    stop_after: Option<f64>,
    /// Smallest distance between two vehicle origins so far: (m, t, a, b).
    min_separation: Option<(f64, f64, usize, usize)>,
}

/// The error of a closed-loop request about an open-loop vehicle.
fn open_loop(name: &str) -> SimError {
    SimError::Control {
        vehicle: name.to_string(),
        message: "the vehicle runs open loop; give it a role (leader, follower, docking) in the world file".into(),
    }
}

/// splitmix64: decorrelated seeds from (world seed, stream, index).
fn mix(seed: u64, a: u64, b: u64) -> u64 {
    let mut z = seed
        .wrapping_add(a.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(b.wrapping_mul(0xBF58_476D_1CE4_E5B9));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl<'w> Sim<'w> {
    /// Build the loop: dynamics, and for each closed-loop vehicle its filters and controller
    /// (see `build`).
    pub fn new(world: &'w World) -> Result<Self, SimError> {
        let (dynamics, ids, stations) = build_dynamics(world)?;
        let vehicles = build::vehicles(world, ids, &stations)?;
        Ok(Self {
            world,
            dynamics,
            stations,
            vehicles,
            step: 0,
            total_steps: (world.simulation.duration_s * world.simulation.physics_rate_hz).round()
                as u64,
            extra_columns: recording::extra_columns(world),
            timing: Timing::default(),
            stop_after: None,
            min_separation: None,
        })
    }

    /// One physics step: cameras due now, filters and controllers, then the dynamics, then the
    /// truth metrics.
    pub fn step(&mut self, recorder: &mut dyn Recorder) -> Result<(), SimError> {
        let started = Instant::now();
        let t = self.time();
        let dt = 1.0 / self.world.simulation.physics_rate_hz;
        // Cameras: render and estimate every frame due now, queue the estimates.
        for f in self.take_frames(t)? {
            self.book_frame(t, f, recorder)?;
        }
        // Brains: navigation, filters, controller, actuators (open loop: the schedule).
        let c0 = Instant::now();
        for k in 0..self.vehicles.len() {
            self.drive(k, t, dt, recorder)?;
        }
        self.timing.control_s += c0.elapsed().as_secs_f64();
        // Physics.
        let p0 = Instant::now();
        let report = self.dynamics.step()?;
        self.timing.physics_s += p0.elapsed().as_secs_f64();
        self.step += 1;
        // Truth metrics and the stop rule.
        let t_now = self.time();
        self.book_contacts(t_now, &report, recorder)?;
        self.docking_truth(t_now, recorder)?;
        self.formation_truth(t_now)?;
        self.timing.total_s += started.elapsed().as_secs_f64();
        Ok(())
    }

    /// Replace the controller of closed-loop vehicle `name` with a custom one (see
    /// `shoal_control::Controller`). It receives the same inputs — own navigation and the
    /// filtered tracks of what the vehicle watches — and its command is applied the same way.
    pub fn set_controller(
        &mut self,
        name: &str,
        controller: Box<dyn Controller>,
    ) -> Result<(), SimError> {
        let k = self.vehicle_index(name)?;
        let Some(brain) = self.vehicles[k].brain.as_mut() else {
            return Err(open_loop(name));
        };
        brain.onboard.set_controller(controller);
        Ok(())
    }

    /// The closed-loop vehicle `name`'s brain, or an error naming the vehicle.
    fn brain_mut(&mut self, name: &str) -> Result<&mut Brain, SimError> {
        let k = self.world.vehicles.iter().position(|v| v.name == name);
        k.and_then(|k| self.vehicles[k].brain.as_mut())
            .ok_or_else(|| SimError::Control {
                vehicle: name.to_string(),
                message: "no closed-loop vehicle of that name (give it a role in the world file)"
                    .into(),
            })
    }

    /// Keep every [`Senses`](shoal_control::Senses) handed to vehicle `name`'s onboard side,
    /// for [`Sim::tapped_senses`].
    pub fn tap_senses(&mut self, name: &str) -> Result<(), SimError> {
        self.brain_mut(name)?.tap = Some(Vec::new());
        Ok(())
    }

    /// The `Senses` kept since [`Sim::tap_senses`], one per control step.
    pub fn tapped_senses(&mut self, name: &str) -> Result<Vec<shoal_control::Senses>, SimError> {
        Ok(self.brain_mut(name)?.tap.take().unwrap_or_default())
    }

    /// Hand vehicle `name`'s onboard side these recorded `Senses`, one per control step, instead
    /// of what its sensors report (replaying a sensor log; the physics still runs on the
    /// commands). The run stops with an error when they run out.
    pub fn replay_senses(
        &mut self,
        name: &str,
        senses: Vec<shoal_control::Senses>,
    ) -> Result<(), SimError> {
        self.brain_mut(name)?.replay = Some(senses.into());
        Ok(())
    }

    /// The command vehicle `name`'s controller gave at the last step.
    #[must_use]
    pub fn last_command(&self, name: &str) -> Option<&shoal_control::ControlCommand> {
        let k = self.world.vehicles.iter().position(|v| v.name == name)?;
        self.vehicles[k].brain.as_ref()?.command.as_ref()
    }

    /// The world this loop runs.
    #[must_use]
    pub fn world(&self) -> &'w World {
        self.world
    }

    /// Simulation time, s.
    #[must_use]
    pub fn time(&self) -> f64 {
        self.step as f64 / self.world.simulation.physics_rate_hz
    }

    /// Physics steps taken and planned.
    #[must_use]
    pub fn progress(&self) -> (u64, u64) {
        (self.step, self.total_steps)
    }

    /// Whether the run is over (duration reached, or every vehicle is docking and each one
    /// captured or failed, plus one second).
    #[must_use]
    pub fn finished(&self) -> bool {
        self.step >= self.total_steps || self.stop_after.is_some_and(|t| self.time() >= t)
    }

    /// Wall-clock time per stage so far.
    #[must_use]
    pub fn timing(&self) -> Timing {
        self.timing
    }

    fn world_from_body(&self, k: usize) -> Result<Pose, SimError> {
        Ok(self
            .dynamics
            .vehicle_state(self.vehicles[k].id)?
            .world_from_body)
    }

    /// The lights a watch looks at: the pattern's design and mount, not where it is.
    fn lights_of(&self, target: Watched) -> Option<&'w shoal_world::world::Lights> {
        match target {
            Watched::Station(s) => self.world.stations[s].lights.as_ref(),
            Watched::Vehicle(j) => self.world.vehicles[j].lights.as_ref(),
        }
    }

    /// The name of what a watch looks at (suffix of its recorder paths).
    fn watched_name(&self, target: Watched) -> &'w str {
        match target {
            Watched::Station(s) => &self.world.stations[s].name,
            Watched::Vehicle(j) => &self.world.vehicles[j].name,
        }
    }
}
