//! The deterministic closed loop of shoal: dynamics at the physics rate, each camera's
//! view rendered and estimated at its own rate, controllers fed only with estimates. Everything
//! the loop knows, truth included, is reported through the [`Recorder`] trait; only
//! `shoal_rerun` knows rerun.
//!
//! [`Sim`] is the loop (see [`closed_loop`]); build it from a loaded `shoal_world::world::World`,
//! call [`Sim::step`] until [`Sim::finished`], [`Sim::record`] whenever a trajectory row is
//! wanted, and read [`Sim::docking_metrics`] at the end.

pub mod closed_loop;
pub mod output;
pub mod recorder;
pub mod summary;

pub use closed_loop::{
    ActuatorLayout, DockingMetrics, DockingTruth, ExtraColumns, FormationMetrics, LinkMetrics,
    LinkTruth, Observation, Sim, SimError, Timing, VehicleRow, VehicleTruth, WatchedKind,
    WatchedObservation, build_dynamics, fin_geometry,
};

pub use recorder::{
    CameraDescription, CameraSample, DetectionOverlay, EventKind, HullOutline, LightsDescription,
    MemoryRecorder, NullRecorder, Recorder, RecorderError, SceneDescription, StationDescription,
    VehicleDescription, VehicleSample,
};
pub use summary::RunSummary;
