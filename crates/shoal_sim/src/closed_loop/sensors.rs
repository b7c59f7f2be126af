//! The sensors stage: everything a vehicle's onboard side receives, made from the physics state
//! and seeded noise streams, and nothing else.
//!
//! Per physics step and vehicle: the navigation sensors (`shoal_nav`: AHRS, DVL, depth, gyros,
//! accelerometers, optional USBL fixes) sample the physics truth and the vehicle's own
//! dead-reckoning filter turns the readings into its navigation solution; the accelerometers'
//! gravity-compensated acceleration above a threshold is a sensed contact (Paull et al. 2014,
//! *IEEE J. Oceanic Eng.* 39(1), for the sensor classes); a docking vehicle learns the station's
//! latch switch over the docking link (`shoal_nav::LatchSensor`); and the camera estimates whose
//! latency has passed are taken from the queues the cameras room fills. Together they are one
//! [`Senses`], the only input of the vehicle's [`Onboard`](shoal_control::Onboard) side.
//!
//! The truth bookkeeping of the navigation (the drift of the onboard solution from the truth, for
//! `summary.json`) lives here too and is never handed on.

use nalgebra::{Vector2, Vector3};
use shoal_control::{ControlEvents, Navigation, PoseMeasurement, Senses};
use shoal_dynamics::DockingOutcome;
use shoal_nav::{
    AccelerationFromVelocity, LatchParams, LatchSensor, NavOutput, OnboardNav, TruthSample,
};

use super::brain::{Kind, Pending};
use super::{Sim, SimError};

/// The navigation sensors of one vehicle and the truth bookkeeping of its drift.
pub(super) struct VehicleSensors {
    nav: OnboardNav,
    acceleration: AccelerationFromVelocity,
    /// The station's latch as this (docking) vehicle learns it.
    latch: Option<LatchSensor>,
    /// The last navigation output (readings and solution).
    pub(super) last: Option<NavOutput>,
    pub(super) drift: NavDrift,
}

/// How far the onboard solution is from the truth (horizontal), and how far the vehicle went.
/// The drift is the growth of the error since the start, |e(t) − e(0)|, so a world's initial
/// navigation error (`initial_position_error_m`) is not counted as drift.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NavDrift {
    /// Horizontal distance travelled (truth), m.
    pub distance_m: f64,
    /// Horizontal error of the onboard position at the last step, m.
    pub error_m: f64,
    /// Its drift since the start at the last step, m.
    pub final_m: f64,
    /// Largest drift so far, m.
    pub max_m: f64,
    last_xy: Option<Vector2<f64>>,
    initial_error: Option<Vector2<f64>>,
}

/// One vehicle's navigation drift, for the summary (truth; never a controller input).
#[derive(Debug, Clone, PartialEq)]
pub struct NavDriftMetrics {
    pub vehicle: String,
    /// The navigation class (`mid_grade_dvl_ins`, …).
    pub class: String,
    /// Horizontal distance travelled, m.
    pub distance_m: f64,
    /// Horizontal error of the onboard position at the end (the initial error included), m.
    pub final_error_m: f64,
    /// Drift of that error since the start at the end, m, and as a share of the distance.
    pub final_drift_m: f64,
    pub final_drift_percent: Option<f64>,
    /// Largest drift during the run, m, and as a share of the distance.
    pub max_drift_m: f64,
    pub max_drift_percent: Option<f64>,
    /// The drift the class claims (CEP50 of the error over the distance), percent.
    pub claimed_drift_percent: f64,
}

impl VehicleSensors {
    pub(super) fn new(nav: OnboardNav, docking: bool) -> Self {
        Self {
            nav,
            acceleration: AccelerationFromVelocity::default(),
            latch: docking.then(|| LatchSensor::new(LatchParams::default())),
            last: None,
            drift: NavDrift::default(),
        }
    }
}

/// The solution in the controllers' type.
fn navigation_of(out: &NavOutput) -> Navigation {
    let s = &out.solution;
    Navigation {
        position: s.position,
        depth: s.depth,
        attitude: s.attitude,
        velocity_body: s.velocity_body,
        angular_velocity_body: s.angular_velocity_body,
        water_velocity_body: s.water_velocity_body,
    }
}

impl Sim<'_> {
    /// Sample vehicle `k`'s navigation sensors at `t` from the physics state (every vehicle,
    /// every physics step) and book the drift.
    pub(super) fn sample_navigation(&mut self, k: usize, t: f64) -> Result<(), SimError> {
        let s = self.dynamics.vehicle_state(self.vehicles[k].id)?;
        let velocity_body = Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
        let sv = &mut self.vehicles[k];
        let acceleration_body =
            sv.sensors
                .acceleration
                .update(t, &s.world_from_body, &velocity_body);
        let truth = TruthSample {
            world_from_body: s.world_from_body,
            velocity_body,
            water_velocity_body: Vector3::new(s.nu_r[0], s.nu_r[1], s.nu_r[2]),
            angular_velocity_body: Vector3::new(s.nu[3], s.nu[4], s.nu[5]),
            acceleration_body,
            altitude_m: self
                .world
                .seabed_depth_m
                .map(|d| d - s.world_from_body.translation.vector.z),
        };
        let out = sv.sensors.nav.step(t, &truth);
        let xy = s.world_from_body.translation.vector.xy();
        let d = &mut sv.sensors.drift;
        if let Some(last) = d.last_xy {
            d.distance_m += (xy - last).norm();
        }
        d.last_xy = Some(xy);
        let e = out.solution.position.xy() - xy;
        let e0 = *d.initial_error.get_or_insert(e);
        d.error_m = e.norm();
        d.final_m = (e - e0).norm();
        d.max_m = d.max_m.max(d.final_m);
        sv.sensors.last = Some(out);
        Ok(())
    }

    /// Everything closed-loop vehicle `k`'s onboard side receives at `t`: its navigation, its
    /// sensed events and the estimates whose latency has passed (taken off the queues).
    pub(super) fn senses(&mut self, k: usize, t: f64, dt: f64) -> Result<Senses, SimError> {
        let nose_held = match self.vehicles[k].brain.as_ref().map(|b| &b.kind) {
            Some(Kind::Docking(d)) => {
                let station = self.stations[d.station].0;
                self.dynamics
                    .docking_status(self.vehicles[k].id, station)?
                    .outcome
                    == DockingOutcome::Captured
            }
            _ => false,
        };
        let sv = &mut self.vehicles[k];
        let Some(out) = sv.sensors.last else {
            return Err(SimError::Control {
                vehicle: self.world.vehicles[k].name.clone(),
                message: "navigation was not sampled before the controller step".into(),
            });
        };
        let captured = sv
            .sensors
            .latch
            .as_mut()
            .is_some_and(|l| l.step(t, nose_held));
        let mut estimates: Vec<(usize, PoseMeasurement)> = Vec::new();
        if let Some(b) = sv.brain.as_mut() {
            for (i, w) in b.watches.iter_mut().enumerate() {
                let (due, later): (Vec<Pending>, Vec<Pending>) = w
                    .pending
                    .drain(..)
                    .partition(|p| p.available_at <= t + 1e-9);
                w.pending = later;
                estimates.extend(due.into_iter().map(|p| (i, p.measurement)));
            }
        }
        Ok(Senses {
            t,
            dt,
            nav: navigation_of(&out),
            events: ControlEvents {
                contact: out.solution.contact,
                captured,
            },
            estimates,
        })
    }

    /// The onboard navigation solution of vehicle `k` at the last step (`None` before the
    /// first step).
    #[must_use]
    pub fn onboard_navigation(&self, k: usize) -> Option<Navigation> {
        self.vehicles
            .get(k)?
            .sensors
            .last
            .as_ref()
            .map(navigation_of)
    }

    /// Each vehicle's navigation drift so far (truth, for reports).
    #[must_use]
    pub fn navigation_drift(&self) -> Vec<NavDriftMetrics> {
        self.vehicles
            .iter()
            .zip(&self.world.vehicles)
            .map(|(sv, v)| {
                let d = sv.sensors.drift;
                let share = |x: f64| (d.distance_m > 0.0).then(|| 100.0 * x / d.distance_m);
                let p = sv.sensors.nav.params();
                NavDriftMetrics {
                    vehicle: v.name.clone(),
                    class: p.class.name().to_string(),
                    distance_m: d.distance_m,
                    final_error_m: d.error_m,
                    final_drift_m: d.final_m,
                    final_drift_percent: share(d.final_m),
                    max_drift_m: d.max_m,
                    max_drift_percent: share(d.max_m),
                    claimed_drift_percent: 100.0 * p.claimed_drift_cep,
                }
            })
            .collect()
    }
}
