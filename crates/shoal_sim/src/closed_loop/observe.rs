//! Read-only views of the loop between two steps, for bindings and tools that drive [`Sim`]
//! themselves (the Python package): what a closed-loop vehicle knows ([`Observation`]: its own
//! navigation, the filtered tracks and the last raw estimate of what it watches, its mode — never
//! truth), what is true ([`VehicleTruth`], for evaluation and plotting only), and the actuators a
//! custom controller must drive ([`ActuatorLayout`]).
//!
//! A room of `closed_loop` so that it reads the loop's private state without widening it. Like
//! the recorder and the metrics, [`Sim::truth`] reads the physics; [`Sim::observation`] reads
//! only the onboard side and what the sensors stage delivered to it.

use nalgebra::Point3;
use shoal_control::{
    ControlCommand, ControlEvents, FinChannel, Mode, Navigation, PoseMeasurement, TrackOutput,
};
use shoal_dynamics::DockingStatus;
use shoal_math::Pose;

use super::brain::{Actuation, Kind, Watched};
use super::{Sim, SimError};

/// What a watched target is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WatchedKind {
    Station,
    Vehicle,
}

/// One target a vehicle watches, as the vehicle knows it.
#[derive(Debug, Clone, PartialEq)]
pub struct WatchedObservation {
    /// The id its track carries (station index or vehicle index in the world).
    pub target: usize,
    pub name: String,
    pub kind: WatchedKind,
    /// The filter's output at the last control step (`None` until the first pose).
    pub track: Option<TrackOutput>,
    /// The newest raw estimate delivered to the filter (after the camera's latency): capture
    /// stamp, `camera_from_pattern` and its floored covariance.
    pub last_estimate: Option<PoseMeasurement>,
    /// Camera frames in which the target was looked for, and frames with a pose.
    pub frames: u32,
    pub detections: u32,
}

/// What a closed-loop vehicle knows after the last step (never ground truth).
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Simulation time, s.
    pub t: f64,
    /// Its own navigation solution at the last control step (`None` before the first step).
    pub nav: Option<Navigation>,
    pub watched: Vec<WatchedObservation>,
    /// The controller's mode at the last control step.
    pub mode: Option<Mode>,
    /// The sensed contact and latch flags of the last control step.
    pub events: ControlEvents,
    /// The last command the controller gave.
    pub command: Option<ControlCommand>,
}

/// Docking truth of one docking vehicle (metrics only).
#[derive(Debug, Clone, PartialEq)]
pub struct DockingTruth {
    pub station: String,
    pub status: DockingStatus,
    /// The nose in the station frame (x out of the mouth), m.
    pub nose_in_station: Point3<f64>,
    /// Nose distance outside the mouth plane along the station axis (negative: inside), m.
    pub distance_to_mouth_m: f64,
    /// Nose distance from the station axis, m.
    pub lateral_m: f64,
}

/// Formation truth of one follower link (metrics only).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkTruth {
    pub target: String,
    /// Horizontal range error (true − commanded), m, and bearing error, rad, as the formation
    /// metrics compute them; `None` before the first step.
    pub range_error_m: Option<f64>,
    pub bearing_error_rad: Option<f64>,
}

/// Ground truth of one vehicle: for evaluation and plotting, never for a controller.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleTruth {
    pub t: f64,
    pub world_from_body: Pose,
    /// Body velocity over ground `[u, v, w, p, q, r]` (m/s, rad/s).
    pub nu: [f64; 6],
    /// Body velocity through the water.
    pub nu_r: [f64; 6],
    /// Rotor rates (rad/s) and fin angles (rad) as the actuators have them.
    pub thruster_rates: Vec<f64>,
    pub fin_angles: Vec<f64>,
    pub docking: Option<DockingTruth>,
    pub links: Vec<LinkTruth>,
}

/// The actuators a custom controller of a closed-loop vehicle commands.
#[derive(Debug, Clone, PartialEq)]
pub enum ActuatorLayout {
    /// Propeller rate limit (rad/s) and the rudder and stern-plane deflection limits (rad).
    Torpedo {
        max_propeller_rate: f64,
        max_rudder: f64,
        max_stern: f64,
    },
    /// One rotor per thruster, in the vehicle file's order: names, rate limits (rad/s) and thrust
    /// curves `(k_forward, k_reverse)` (N·s²/rad², `T = ±k ω²`).
    Thrusters {
        names: Vec<String>,
        max_rate: Vec<f64>,
        thrust_curves: Vec<(f64, f64)>,
    },
}

impl Sim<'_> {
    /// The index of vehicle `name` in the world.
    pub fn vehicle_index(&self, name: &str) -> Result<usize, SimError> {
        self.world
            .vehicles
            .iter()
            .position(|v| v.name == name)
            .ok_or_else(|| SimError::Control {
                vehicle: name.to_string(),
                message: format!(
                    "no such vehicle in the world; it has {}",
                    self.world
                        .vehicles
                        .iter()
                        .map(|v| format!("`{}`", v.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    }

    /// What closed-loop vehicle `name` knows now; `Ok(None)` for an open-loop vehicle.
    pub fn observation(&self, name: &str) -> Result<Option<Observation>, SimError> {
        let k = self.vehicle_index(name)?;
        let Some(b) = &self.vehicles[k].brain else {
            return Ok(None);
        };
        let watched = b
            .watches
            .iter()
            .enumerate()
            .map(|(i, w)| {
                let (target, kind) = match w.target {
                    Watched::Station(i) => (i, WatchedKind::Station),
                    Watched::Vehicle(i) => (i, WatchedKind::Vehicle),
                };
                WatchedObservation {
                    target,
                    name: self.watched_name(w.target).to_string(),
                    kind,
                    track: b.onboard.track(i).cloned(),
                    last_estimate: w.last_measurement,
                    frames: w.frames,
                    detections: w.detections,
                }
            })
            .collect();
        Ok(Some(Observation {
            t: self.time(),
            nav: b.last_nav,
            watched,
            mode: b.status.as_ref().map(|s| s.mode),
            events: b.last_events,
            command: b.command.clone(),
        }))
    }

    /// Ground truth of vehicle `name` now (evaluation only).
    pub fn truth(&self, name: &str) -> Result<VehicleTruth, SimError> {
        let k = self.vehicle_index(name)?;
        let sv = &self.vehicles[k];
        let s = self.dynamics.vehicle_state(sv.id)?;
        let nu: [f64; 6] = std::array::from_fn(|i| s.nu[i]);
        let nu_r: [f64; 6] = std::array::from_fn(|i| s.nu_r[i]);
        let mut docking = None;
        let mut links = Vec::new();
        match sv.brain.as_ref().map(|b| &b.kind) {
            Some(Kind::Docking(d)) => {
                let (nose, _) = self.nose_in_station(k, d.station)?;
                let (sid, sp) = &self.stations[d.station];
                docking = Some(DockingTruth {
                    station: self.world.stations[d.station].name.clone(),
                    status: self.dynamics.docking_status(sv.id, *sid)?.clone(),
                    nose_in_station: nose,
                    distance_to_mouth_m: nose.x - sp.mouth_x(),
                    lateral_m: nose.y.hypot(nose.z),
                });
            }
            Some(Kind::Follower(accums)) => {
                if let shoal_world::world::Role::Follower(f) = &self.world.vehicles[k].role {
                    links = f
                        .links
                        .iter()
                        .zip(accums)
                        .map(|(l, a)| LinkTruth {
                            target: self.world.vehicles[l.target].name.clone(),
                            range_error_m: a.last.map(|e| e.0),
                            bearing_error_rad: a.last.map(|e| e.1),
                        })
                        .collect();
                }
            }
            _ => {}
        }
        Ok(VehicleTruth {
            t: self.time(),
            world_from_body: s.world_from_body,
            nu,
            nu_r,
            thruster_rates: s.actuators.thruster_rates.clone(),
            fin_angles: s.actuators.fin_angles.clone(),
            docking,
            links,
        })
    }

    /// The actuators of closed-loop vehicle `name`, for a custom controller.
    pub fn actuator_layout(&self, name: &str) -> Result<ActuatorLayout, SimError> {
        let k = self.vehicle_index(name)?;
        let v = &self.world.vehicles[k];
        let Some(b) = &self.vehicles[k].brain else {
            return Err(super::open_loop(name));
        };
        let p = &v.vehicle.params;
        Ok(match &b.actuation {
            Actuation::Torpedo {
                propeller,
                rudder,
                stern,
            } => {
                // The command's limit: the tightest fin of the channel (angle = gain · command).
                let max = |fins: &[FinChannel]| {
                    fins.iter()
                        .map(|c| p.fins[c.index].max_deflection / c.gain.abs().max(f64::EPSILON))
                        .fold(f64::INFINITY, f64::min)
                };
                ActuatorLayout::Torpedo {
                    max_propeller_rate: p.thrusters[*propeller].max_rate,
                    max_rudder: max(rudder),
                    max_stern: max(stern),
                }
            }
            Actuation::Thrusters => ActuatorLayout::Thrusters {
                names: v.vehicle.thruster_names.clone(),
                max_rate: p.thrusters.iter().map(|t| t.max_rate).collect(),
                thrust_curves: p
                    .thrusters
                    .iter()
                    .map(|t| (t.thrust_coeff, t.thrust_coeff_reverse))
                    .collect(),
            },
        })
    }
}
