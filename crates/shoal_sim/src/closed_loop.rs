//! The fixed-step closed loop (issue 5): rapier dynamics at the physics rate; on the physics steps
//! where a camera is due, that camera's view (the station's lights, other vehicles' lights and
//! hulls) is rendered with `shoal_optics` and estimated with `shoal_vision` (default mode, the
//! target's pattern and wavelength); the estimate, stamped with its capture time, reaches the
//! vehicle's [`RelativePoseFilter`] after the camera's modelled latency; the controller
//! (`shoal_control`) steps every physics step on the vehicle's own navigation and the filtered
//! track, and its command drives the vehicle model.
//!
//! Truth (poses of the station and of other vehicles) is used only to render images, to report
//! to the [`Recorder`] and to compute the metrics; controllers and filters see the estimator's
//! output and their own navigation (the vehicle's own state with optional seeded sensor noise).
//!
//! Determinism: the physics is sequential; cameras due on the same step render in parallel, each
//! with its own noise seed derived from (world seed, vehicle, frame number), and results are
//! gathered in vehicle order, so the run is the same at any thread count.

use std::time::Instant;

use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use shoal_control::{
    Autopilot, ControlEvents, ControlInput, ControlStatus, Controller, DockingController,
    DockingParams, FilterGeometry, FilterParams, Navigation, PoseMeasurement, RelativePoseFilter,
    TrackOutput,
};
use shoal_dynamics::{
    ContactTarget, DockingOutcome, DockingStationParams, Dynamics, DynamicsConfig, HullParams,
    StationId, StationPart, VehicleId, VehicleSpec,
};
use shoal_hydro::VehicleModel;
use shoal_math::Pose;
use shoal_optics::{Hull, Scene};
use shoal_vision::{Estimate, Mode, Target};
use shoal_world::vehicle::RPM;
use shoal_world::world::{Role, World};

use crate::recorder::{
    CameraDescription, CameraSample, DetectionOverlay, EventKind, HullShape, LightsDescription,
    Recorder, RecorderError, SceneDescription, StationDescription, VehicleDescription,
    VehicleSample,
};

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
}

/// The outcome of one docking vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct DockingMetrics {
    pub vehicle: String,
    pub station: String,
    pub outcome: DockingOutcome,
    pub captured_at: Option<f64>,
    /// Lateral offset of the nose from the station axis when it crossed the mouth plane, m (truth).
    pub lateral_error_at_mouth_m: Option<f64>,
    /// Angle between the vehicle's axis and the station axis at the mouth crossing, rad (truth).
    pub entry_heading_error_rad: Option<f64>,
    pub touched_rim: bool,
    /// Fastest speed of the hull relative to the station at the start of a rim contact, m/s.
    pub rim_strike_speed_mps: Option<f64>,
    /// Aborted approaches (each followed by a retry or by giving up).
    pub aborts: u32,
    /// Camera frames taken and frames with a pose.
    pub frames: u32,
    pub detections: u32,
    /// The same, counting only frames taken with the nose farther than the controller's
    /// `blind_distance` from the mouth (truth), where the estimator is expected to work.
    pub frames_beyond_blind: u32,
    pub detections_beyond_blind: u32,
    /// Controller phases in the order visited.
    pub phases: Vec<String>,
}

/// The formation figures of one follower (truth, after the fact).
#[derive(Debug, Clone, PartialEq)]
pub struct FormationMetrics {
    pub vehicle: String,
}

/// One row of the trajectory: truth, then the values of [`Sim::extra_columns`].
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleRow {
    pub t: f64,
    pub vehicle: String,
    /// `x, y, z` (NED, m), `roll, pitch, yaw` (deg, ZYX), `u, v, w` (m/s), `p, q, r` (rad/s).
    pub truth: [f64; 12],
    /// One entry per extra column; empty when not applicable.
    pub extras: Vec<String>,
}

/// A frame waiting for its latency to pass.
#[derive(Debug, Clone)]
struct Pending {
    available_at: f64,
    measurement: PoseMeasurement,
}

struct Docker {
    station: usize,
    filter: RelativePoseFilter,
    controller: DockingController,
    blind_distance: f64,
    propeller: usize,
    rudder: Vec<usize>,
    stern: Vec<usize>,
    pending: Vec<Pending>,
    events: ControlEvents,
    status: Option<ControlStatus>,
    track: Option<TrackOutput>,
    command: [f64; 3],
    phases: Vec<String>,
    crossed: Option<(f64, f64)>,
    prev_nose_x: Option<(f64, f64)>,
    frames: u32,
    detections: u32,
    frames_far: u32,
    detections_far: u32,
    rng: Xoshiro256PlusPlus,
    rim_strike_speed: Option<f64>,
    aborts: u32,
}

struct SimVehicle {
    id: VehicleId,
    hull: HullParams,
    docker: Option<Docker>,
    frame_every: Option<u64>,
    frame_count: u64,
    last_estimate: Option<Pose>,
}

/// What one camera produced on one step.
struct FrameResult {
    vehicle: usize,
    image: image::RgbImage,
    estimate: Option<Estimate>,
    /// True `camera_from_pattern` of the watched target (recorder and metrics only).
    truth: Option<Pose>,
    render_s: f64,
    estimate_s: f64,
}

/// The closed-loop simulation of one world.
pub struct Sim<'w> {
    world: &'w World,
    dynamics: Dynamics,
    stations: Vec<(StationId, DockingStationParams)>,
    vehicles: Vec<SimVehicle>,
    step: u64,
    total_steps: u64,
    extra_columns: Vec<String>,
    timing: Timing,
    stop_after: Option<f64>,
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

/// The rapier world of a [`World`], its vehicle ids in world order and its stations.
pub type Built = (
    Dynamics,
    Vec<VehicleId>,
    Vec<(StationId, DockingStationParams)>,
);

/// Build the rapier world of a [`World`]: vehicles with their initial state (and their
/// schedule's first command), stations sized from the world.
pub fn build_dynamics(world: &World) -> Result<Built, SimError> {
    let setup = |message: String| SimError::Setup {
        world: world.path.display().to_string(),
        message,
    };
    let config = DynamicsConfig {
        physics_rate_hz: world.simulation.physics_rate_hz,
        substeps: world.simulation.substeps,
        ..DynamicsConfig::default()
    };
    let mut dynamics = Dynamics::new(config)?;
    dynamics.set_current(world.current.clone());
    let mut ids = Vec::new();
    for v in &world.vehicles {
        let model = VehicleModel::new(v.vehicle.params.clone())
            .map_err(|e| setup(format!("{}: vehicle `{}`: {e}", v.file.display(), v.name)))?;
        let h = v.vehicle.hull;
        let id = dynamics.add_vehicle(VehicleSpec {
            name: v.name.clone(),
            model,
            hull: HullParams {
                length: h.length,
                diameter: h.diameter,
                center_x: h.center_x,
            },
            world_from_body: v.world_from_body,
            nu: v.nu,
            actuators: None,
        })?;
        dynamics.set_command(id, v.commands.at(0.0).clone())?;
        ids.push(id);
    }
    let mut stations = Vec::new();
    for s in &world.stations {
        let mut p = DockingStationParams::for_hull(s.world_from_station, s.hull_diameter);
        if let Some(x) = s.mouth_radius {
            p.mouth_radius = x;
        }
        if let Some(x) = s.throat_radius {
            p.throat_radius = x;
        }
        if let Some(x) = s.funnel_length {
            p.funnel_length = x;
        }
        if let Some(x) = s.cradle_length {
            p.cradle_length = x;
        }
        if let Some(x) = s.capture_speed_mps {
            p.capture_speed = x;
        }
        let id = dynamics.add_docking_station(p.clone())?;
        stations.push((id, p));
    }
    Ok((dynamics, ids, stations))
}

/// Margin between the camera's half field of view and the docking controller's largest bearing
/// to the station, rad.
const BEARING_MARGIN: f64 = 6.0 * std::f64::consts::PI / 180.0;
/// LOS lookahead distances of the docking controller, m (shoal_control's REMUS defaults are 5 and
/// 3 m). In the docking world (10 m, 1 m offset, 20° heading) a 3 m approach lookahead converges
/// on the axis before the 2.5 m alignment limit (with 5 m it did not: abort at 2.5 m), and a 5 m
/// homing lookahead damps the heading weave at the mouth (entry heading error 4.7° with 3 m,
/// 3.6° with 5 m).
const DOCKING_LOOKAHEAD_M: f64 = 3.0;
const HOMING_LOOKAHEAD_M: f64 = 5.0;

/// Floor of the estimate's uncertainty handed to the filter: σ of each rotation-vector component
/// (rad) and of each translation component (a fraction of the range, with a minimum in m).
const ROTATION_SIGMA_FLOOR: f64 = 0.5 * std::f64::consts::PI / 180.0;
const TRANSLATION_SIGMA_FRACTION: f64 = 0.002;
const TRANSLATION_SIGMA_MIN: f64 = 0.005;

/// The estimator's covariance plus a floor. Workaround: shoal_vision's default-mode covariance
/// is overconfident in rotation (at 10 m it gives σ ≈ 0.02° about one axis while frame-to-frame
/// scatter is ≈ 0.3°), so the filter's χ² gate rejected every second frame as an outlier.
fn floored_covariance(
    covariance: Option<&nalgebra::Matrix6<f64>>,
    camera_from_pattern: &Pose,
) -> nalgebra::Matrix6<f64> {
    let range = camera_from_pattern.translation.vector.norm();
    let t = (TRANSLATION_SIGMA_FRACTION * range).max(TRANSLATION_SIGMA_MIN);
    let r = ROTATION_SIGMA_FLOOR;
    let floor = nalgebra::Matrix6::from_diagonal(&nalgebra::Vector6::new(
        r * r,
        r * r,
        r * r,
        t * t,
        t * t,
        t * t,
    ));
    covariance.copied().unwrap_or_else(nalgebra::Matrix6::zeros) + floor
}

fn fmt(x: f64) -> String {
    format!("{x}")
}

impl<'w> Sim<'w> {
    /// Build the loop: dynamics, and for each docking vehicle its filter and controller.
    pub fn new(world: &'w World) -> Result<Self, SimError> {
        let (dynamics, ids, stations) = build_dynamics(world)?;
        let rate = world.simulation.physics_rate_hz;
        let mut vehicles = Vec::new();
        for (k, (v, id)) in world.vehicles.iter().zip(ids).enumerate() {
            let ctl = |message: String| SimError::Control {
                vehicle: v.name.clone(),
                message,
            };
            let frame_every = v
                .camera
                .as_ref()
                .map(|c| ((rate / c.rate_hz).round() as u64).max(1));
            let docker = match v.role {
                Role::OpenLoop => None,
                Role::Docking { station } => {
                    let (Some(camera), Some(lights)) = (&v.camera, &world.stations[station].lights)
                    else {
                        return Err(ctl(
                            "a docking vehicle needs a camera and station lights".into()
                        ));
                    };
                    let geometry = FilterGeometry {
                        body_from_camera: camera.body_from_camera,
                        target_from_pattern: lights.carrier_from_pattern,
                    };
                    let filter =
                        RelativePoseFilter::new(FilterParams::station(), geometry, station)
                            .map_err(|e| ctl(e.to_string()))?;
                    let sp = &stations[station].1;
                    let h = v.vehicle.hull;
                    let mut params = DockingParams::remus100(station);
                    params.mouth_in_station = Vector3::new(sp.mouth_x(), 0.0, 0.0);
                    params.mouth_radius = sp.mouth_radius;
                    params.capture_point_in_body =
                        Vector3::new(h.center_x + h.length / 2.0, 0.0, 0.0);
                    // Keep the station inside the view while converging on the axis: the
                    // camera's horizontal half-angle minus a margin for the pattern's extent.
                    let half_fov =
                        (f64::from(camera.camera.width()) / 2.0).atan2(camera.camera.intrinsics.fx);
                    params.max_bearing_to_station =
                        (half_fov - BEARING_MARGIN).max(params.max_bearing_to_station);
                    params.lookahead = DOCKING_LOOKAHEAD_M;
                    params.homing_lookahead = HOMING_LOOKAHEAD_M;
                    let autopilot = Autopilot::remus100().map_err(|e| ctl(e.to_string()))?;
                    let controller = DockingController::new(params, autopilot)
                        .map_err(|e| ctl(e.to_string()))?;
                    let propeller = v.vehicle.thruster_index("propeller").ok_or_else(|| {
                        ctl("the docking controller drives a thruster named `propeller`".into())
                    })?;
                    let rudder = v.vehicle.fins_matching("rudder");
                    let stern = v.vehicle.fins_matching("stern");
                    if rudder.is_empty() || stern.is_empty() {
                        return Err(ctl(
                            "the docking controller drives fin groups `rudder` and `stern`".into(),
                        ));
                    }
                    Some(Docker {
                        station,
                        filter,
                        blind_distance: params.blind_distance,
                        controller,
                        propeller,
                        rudder,
                        stern,
                        pending: Vec::new(),
                        events: ControlEvents::default(),
                        status: None,
                        track: None,
                        command: [0.0; 3],
                        phases: Vec::new(),
                        crossed: None,
                        prev_nose_x: None,
                        frames: 0,
                        detections: 0,
                        frames_far: 0,
                        detections_far: 0,
                        rng: Xoshiro256PlusPlus::seed_from_u64(mix(
                            world.simulation.seed,
                            1,
                            k as u64,
                        )),
                        rim_strike_speed: None,
                        aborts: 0,
                    })
                }
            };
            let h = v.vehicle.hull;
            vehicles.push(SimVehicle {
                id,
                hull: HullParams {
                    length: h.length,
                    diameter: h.diameter,
                    center_x: h.center_x,
                },
                docker,
                frame_every,
                frame_count: 0,
                last_estimate: None,
            });
        }
        let mut extra_columns: Vec<String> = [
            "phase",
            "track_state",
            "est_station_n",
            "est_station_e",
            "est_station_d",
            "est_distance_to_mouth",
            "est_lateral",
            "est_age_s",
            "propeller_rpm_cmd",
            "rudder_deg_cmd",
            "elevator_deg_cmd",
            "propeller_rpm",
        ]
        .iter()
        .map(|s| (*s).to_string())
        .collect();
        for s in &world.stations {
            extra_columns.push(format!("dock_{}", s.name));
        }
        Ok(Self {
            world,
            dynamics,
            stations,
            vehicles,
            step: 0,
            total_steps: (world.simulation.duration_s * rate).round() as u64,
            extra_columns,
            timing: Timing::default(),
            stop_after: None,
        })
    }

    /// The world this loop runs.
    #[must_use]
    pub fn world(&self) -> &'w World {
        self.world
    }

    /// Names of the columns after the truth in [`VehicleRow::extras`].
    #[must_use]
    pub fn extra_columns(&self) -> &[String] {
        &self.extra_columns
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

    /// Whether the run is over (duration reached, or every docking vehicle captured or failed,
    /// plus one second).
    #[must_use]
    pub fn finished(&self) -> bool {
        self.step >= self.total_steps || self.stop_after.is_some_and(|t| self.time() >= t)
    }

    /// Wall-clock time per stage so far.
    #[must_use]
    pub fn timing(&self) -> Timing {
        self.timing
    }

    /// The scene, as the recorder wants it.
    #[must_use]
    pub fn scene(&self) -> SceneDescription {
        let lights = |l: &shoal_world::world::Lights| LightsDescription {
            wavelength_nm: l.pattern.wavelength_nm,
            body_from_pattern: l.carrier_from_pattern,
            pattern: l.pattern.geometry.clone(),
            beam_length_m: (1e-2_f64.ln().abs() / self.world.water.attenuation_per_m).min(50.0),
        };
        SceneDescription {
            name: self
                .world
                .description
                .clone()
                .unwrap_or_else(|| self.world.path.display().to_string()),
            vehicles: self
                .world
                .vehicles
                .iter()
                .map(|v| VehicleDescription {
                    name: v.name.clone(),
                    hull: HullShape {
                        length_m: v.vehicle.hull.length,
                        diameter_m: v.vehicle.hull.diameter,
                    },
                    lights: v.lights.as_ref().filter(|l| l.enabled).map(lights),
                    cameras: v
                        .camera
                        .iter()
                        .map(|c| CameraDescription {
                            name: c.name.clone(),
                            camera: c.camera,
                            body_from_camera: c.body_from_camera,
                            rate_hz: c.rate_hz,
                        })
                        .collect(),
                })
                .collect(),
            station: self
                .world
                .stations
                .first()
                .zip(self.stations.first())
                .map(|(s, (_, p))| StationDescription {
                    name: s.name.clone(),
                    world_from_station: s.world_from_station,
                    mouth_radius_m: p.mouth_radius,
                    length_m: p.mouth_x(),
                    lights: s.lights.as_ref().filter(|l| l.enabled).map(lights),
                }),
            seabed_depth_m: None,
        }
    }

    fn world_from_body(&self, k: usize) -> Result<Pose, SimError> {
        Ok(self
            .dynamics
            .vehicle_state(self.vehicles[k].id)?
            .world_from_body)
    }

    /// Render and estimate every camera due at this step (in parallel), in vehicle order.
    fn take_frames(&self, t: f64) -> Result<Vec<FrameResult>, SimError> {
        let world = self.world;
        let mut jobs = Vec::new();
        for (k, sv) in self.vehicles.iter().enumerate() {
            let Some(every) = sv.frame_every else {
                continue;
            };
            if !self.step.is_multiple_of(every) {
                continue;
            }
            let Some(camera) = &world.vehicles[k].camera else {
                continue;
            };
            let world_from_camera = self.world_from_body(k)? * camera.body_from_camera;
            let camera_from_world = world_from_camera.inverse();
            let mut scene = Scene {
                water: world.water,
                patterns: Vec::new(),
                hulls: Vec::new(),
            };
            for s in &world.stations {
                if let Some(l) = s.lights.as_ref().filter(|l| l.enabled) {
                    scene.patterns.push((
                        l.pattern.clone(),
                        camera_from_world * s.world_from_station * l.carrier_from_pattern,
                    ));
                }
            }
            for (j, other) in world.vehicles.iter().enumerate() {
                if j == k {
                    continue;
                }
                let world_from_other = self.world_from_body(j)?;
                if let Some(l) = other.lights.as_ref().filter(|l| l.enabled) {
                    scene.patterns.push((
                        l.pattern.clone(),
                        camera_from_world * world_from_other * l.carrier_from_pattern,
                    ));
                }
                let h = other.vehicle.hull;
                let hull = Hull::new(h.length / 2.0, h.diameter / 2.0, 0.3).map_err(|e| {
                    SimError::Setup {
                        world: world.path.display().to_string(),
                        message: format!("vehicle `{}`: hull: {e}", other.name),
                    }
                })?;
                scene.hulls.push((
                    hull,
                    camera_from_world
                        * world_from_other
                        * Pose::from_parts(
                            Translation3::new(h.center_x, 0.0, 0.0),
                            UnitQuaternion::identity(),
                        ),
                ));
            }
            let target = match world.vehicles[k].role {
                Role::Docking { station } => world.stations[station].lights.as_ref().map(|l| {
                    let mut tgt = Target::new(
                        camera.camera,
                        l.pattern.geometry.clone(),
                        l.pattern.wavelength_nm,
                    );
                    tgt.spectral = camera.sensor.response;
                    tgt
                }),
                Role::OpenLoop => None,
            };
            let truth = match world.vehicles[k].role {
                Role::Docking { station } => world.stations[station].lights.as_ref().map(|l| {
                    camera_from_world
                        * world.stations[station].world_from_station
                        * l.carrier_from_pattern
                }),
                Role::OpenLoop => None,
            };
            let seed = mix(
                world.simulation.seed,
                2 + k as u64,
                self.vehicles[k].frame_count,
            );
            jobs.push((k, scene, camera, target, seed, truth));
        }
        Ok(jobs
            .into_par_iter()
            .map(|(k, scene, camera, target, seed, truth)| {
                let t0 = Instant::now();
                let image = shoal_optics::render(&scene, &camera.camera, &camera.sensor, seed);
                let t1 = Instant::now();
                let estimate = target
                    .as_ref()
                    .and_then(|tg| shoal_vision::estimate(&image, tg, Mode::Default).ok());
                let t2 = Instant::now();
                let _ = t;
                FrameResult {
                    vehicle: k,
                    image,
                    estimate,
                    truth,
                    render_s: (t1 - t0).as_secs_f64(),
                    estimate_s: (t2 - t1).as_secs_f64(),
                }
            })
            .collect())
    }

    /// Own navigation from the vehicle's own state plus seeded sensor noise.
    fn navigation(&mut self, k: usize) -> Result<Navigation, SimError> {
        let s = self.dynamics.vehicle_state(self.vehicles[k].id)?;
        let noise = self.world.vehicles[k].navigation;
        let p = s.world_from_body.translation.vector;
        let mut attitude = s.world_from_body.rotation;
        let mut depth = p.z;
        let mut vel = Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
        if let Some(d) = self.vehicles[k].docker.as_mut() {
            let mut n = || -> f64 { StandardNormal.sample(&mut d.rng) };
            depth += noise.depth_sigma_m * n();
            attitude =
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), noise.heading_sigma_rad * n())
                    * attitude;
            vel += Vector3::new(n(), n(), n()) * noise.velocity_sigma_mps;
        }
        Ok(Navigation {
            position: p,
            depth,
            attitude,
            velocity_body: vel,
            angular_velocity_body: Vector3::new(s.nu[3], s.nu[4], s.nu[5]),
        })
    }

    /// The nose in the station frame (truth, metrics only).
    fn nose_in_station(
        &self,
        k: usize,
        station: usize,
    ) -> Result<(Point3<f64>, Vector3<f64>), SimError> {
        let w = self.world_from_body(k)?;
        let st = self.world.stations[station].world_from_station.inverse() * w;
        Ok((
            st * self.vehicles[k].hull.nose(),
            st.rotation * Vector3::x(),
        ))
    }

    /// One physics step: cameras due now, filters and controllers, then the dynamics.
    pub fn step(&mut self, recorder: &mut dyn Recorder) -> Result<(), SimError> {
        let started = Instant::now();
        let t = self.time();
        let dt = 1.0 / self.world.simulation.physics_rate_hz;
        // Cameras.
        let frames = self.take_frames(t)?;
        for f in frames {
            let k = f.vehicle;
            self.timing.render_s += f.render_s;
            self.timing.estimate_s += f.estimate_s;
            self.vehicles[k].frame_count += 1;
            let v = &self.world.vehicles[k];
            let Some(camera) = &v.camera else { continue };
            recorder.camera(
                t,
                &CameraSample {
                    vehicle: &v.name,
                    camera: &camera.name,
                    image: &f.image,
                    detection: f.estimate.as_ref().map(|e| DetectionOverlay {
                        lines: e.lines.iter().map(|l| [l.a, l.b]).collect(),
                        crossings: e.wing_lights_px.clone(),
                        wing_lights: e.wing_lights_px.clone(),
                        reprojected_beams: Vec::new(),
                    }),
                },
            )?;
            if let (Some(e), Some(truth)) = (&f.estimate, &f.truth) {
                let dt = e.camera_from_pattern.translation.vector - truth.translation.vector;
                recorder.scalar(
                    t,
                    &format!("vehicles/{}/estimate_translation_error_m", v.name),
                    dt.norm(),
                )?;
                recorder.scalar(
                    t,
                    &format!("vehicles/{}/estimate_rotation_error_deg", v.name),
                    e.camera_from_pattern
                        .rotation
                        .angle_to(&truth.rotation)
                        .to_degrees(),
                )?;
            }
            if let Some(e) = &f.estimate {
                recorder.scalar(
                    t,
                    &format!("vehicles/{}/reprojection_rms_px", v.name),
                    e.reprojection_rms_px,
                )?;
            }
            let far = match &self.vehicles[k].docker {
                Some(d) => {
                    let (nose, _) = self.nose_in_station(k, d.station)?;
                    let mouth_x = self.stations[d.station].1.mouth_x();
                    nose.x - mouth_x > d.blind_distance
                }
                None => false,
            };
            let sv = &mut self.vehicles[k];
            sv.last_estimate = f.estimate.as_ref().map(|e| e.camera_from_pattern);
            if let Some(d) = sv.docker.as_mut() {
                d.frames += 1;
                d.frames_far += u32::from(far);
                if let Some(e) = f.estimate {
                    d.detections += 1;
                    d.detections_far += u32::from(far);
                    d.pending.push(Pending {
                        available_at: t + camera.latency_s,
                        measurement: PoseMeasurement {
                            stamp: t,
                            camera_from_pattern: e.camera_from_pattern,
                            covariance: Some(floored_covariance(
                                e.covariance.as_ref(),
                                &e.camera_from_pattern,
                            )),
                        },
                    });
                }
            }
        }
        // Control.
        let c0 = Instant::now();
        for k in 0..self.vehicles.len() {
            if self.vehicles[k].docker.is_none() {
                let cmd = self.world.vehicles[k].commands.at(t).clone();
                self.dynamics.set_command(self.vehicles[k].id, cmd)?;
                continue;
            }
            let nav = self.navigation(k)?;
            let name = self.world.vehicles[k].name.clone();
            let ctl = |e: shoal_control::ControlError| SimError::Control {
                vehicle: name.clone(),
                message: e.to_string(),
            };
            let Some(d) = self.vehicles[k].docker.as_mut() else {
                continue;
            };
            let mut track_events = d.filter.propagate(t, &nav).map_err(ctl)?;
            let (due, later): (Vec<Pending>, Vec<Pending>) = d
                .pending
                .drain(..)
                .partition(|p| p.available_at <= t + 1e-9);
            d.pending = later;
            for p in due {
                let (_, ev) = d.filter.update(&p.measurement).map_err(ctl)?;
                track_events.extend(ev);
            }
            d.track = d.filter.output();
            let tracks: Vec<TrackOutput> = d.track.iter().cloned().collect();
            let out = d.controller.step(&ControlInput {
                t,
                dt,
                nav: &nav,
                tracks: &tracks,
                events: d.events,
            });
            d.events = ControlEvents::default();
            let phase = d.controller.phase().as_str().to_string();
            if d.phases.last() != Some(&phase) {
                if phase == shoal_control::DockingPhase::BackOff.as_str() {
                    d.aborts += 1;
                }
                recorder.event(t, &name, EventKind::Note, &format!("phase {phase}"))?;
                d.phases.push(phase);
            }
            for n in &out.status.notes {
                recorder.event(t, &name, EventKind::Note, n)?;
            }
            for ev in &track_events {
                recorder.event(t, &name, EventKind::Note, &format!("{ev:?}"))?;
            }
            let shoal_control::ActuatorCommand::Torpedo {
                propeller_rate,
                rudder,
                elevator,
            } = out.command
            else {
                return Err(SimError::Control {
                    vehicle: name,
                    message: "the docking controller gave a thruster command to a torpedo vehicle"
                        .into(),
                });
            };
            d.command = [propeller_rate, rudder, elevator];
            d.status = Some(out.status);
            let mut cmd = self.world.vehicles[k].commands.at(t).clone();
            cmd.thruster_rates[d.propeller] = propeller_rate;
            for &i in &d.rudder {
                cmd.fin_angles[i] = rudder;
            }
            for &i in &d.stern {
                cmd.fin_angles[i] = elevator;
            }
            self.dynamics.set_command(self.vehicles[k].id, cmd)?;
        }
        self.timing.control_s += c0.elapsed().as_secs_f64();
        // Physics.
        let p0 = Instant::now();
        let report = self.dynamics.step()?;
        self.timing.physics_s += p0.elapsed().as_secs_f64();
        self.step += 1;
        let t_now = self.time();
        for c in &report.contacts {
            if let (true, ContactTarget::Station { station, part }) = (c.started, c.other) {
                let k = c.vehicle.0;
                let nu = self.dynamics.vehicle_state(c.vehicle)?.nu;
                let speed = Vector3::new(nu[0], nu[1], nu[2]).norm();
                if let Some(d) = self.vehicles.get_mut(k).and_then(|v| v.docker.as_mut())
                    && self.stations[d.station].0 == station
                    && part == StationPart::Rim
                {
                    // Only a rim strike is a failed entry; the cone and the cradle guide the
                    // vehicle in. (Stations do not move: the hull speed is the strike speed.)
                    d.events.contact = true;
                    d.rim_strike_speed = Some(d.rim_strike_speed.map_or(speed, |m| m.max(speed)));
                }
                let name = &self.world.vehicles[k].name;
                let kind = if part == StationPart::Rim {
                    EventKind::RimContact
                } else {
                    EventKind::Note
                };
                recorder.event(
                    t_now,
                    name,
                    kind,
                    &format!("contact with the station's {part:?}"),
                )?;
            }
        }
        for e in &report.docking {
            let name = &self.world.vehicles[e.vehicle.0].name;
            let kind = if e.outcome == DockingOutcome::Captured {
                EventKind::Capture
            } else {
                EventKind::Note
            };
            recorder.event(
                t_now,
                name,
                kind,
                &format!("docking outcome {:?}", e.outcome),
            )?;
        }
        // Metrics (truth) and the stop rule.
        let mut all_done = true;
        let mut any = false;
        for k in 0..self.vehicles.len() {
            let Some(station) = self.vehicles[k].docker.as_ref().map(|d| d.station) else {
                continue;
            };
            any = true;
            let (nose, axis) = self.nose_in_station(k, station)?;
            let mouth_x = self.stations[station].1.mouth_x();
            let status = self
                .dynamics
                .docking_status(self.vehicles[k].id, self.stations[station].0)?;
            let Some(d) = self.vehicles[k].docker.as_mut() else {
                continue;
            };
            let x = nose.x - mouth_x;
            let lateral = nose.y.hypot(nose.z);
            if d.crossed.is_none()
                && let Some((px, pl)) = d.prev_nose_x
                && px > 0.0
                && x <= 0.0
            {
                let a = px / (px - x);
                let lat = pl + a * (lateral - pl);
                let heading = (-axis.x).clamp(-1.0, 1.0).acos();
                d.crossed = Some((lat, heading));
                let name = &self.world.vehicles[k].name;
                recorder.scalar(
                    t_now,
                    &format!("vehicles/{name}/docking_lateral_error_m"),
                    lat,
                )?;
                recorder.scalar(
                    t_now,
                    &format!("vehicles/{name}/docking_heading_error_deg"),
                    heading.to_degrees(),
                )?;
            }
            d.events.captured = status.outcome == DockingOutcome::Captured;
            d.prev_nose_x = Some((x, lateral));
            let phase = d.controller.phase();
            let done = status.outcome == DockingOutcome::Captured
                || phase == shoal_control::DockingPhase::Failed;
            all_done &= done;
        }
        if any && all_done && self.stop_after.is_none() {
            self.stop_after = Some(t_now + 1.0);
        }
        self.timing.total_s += started.elapsed().as_secs_f64();
        Ok(())
    }

    /// Report the vehicles' states to the recorder and return one row per vehicle.
    pub fn record(&self, recorder: &mut dyn Recorder) -> Result<Vec<VehicleRow>, SimError> {
        let t = self.time();
        let mut rows = Vec::with_capacity(self.vehicles.len());
        let mut commands: Vec<Vec<(&str, f64)>> = Vec::new();
        let mut poses = Vec::new();
        for (k, sv) in self.vehicles.iter().enumerate() {
            let v = &self.world.vehicles[k];
            let s = self.dynamics.vehicle_state(sv.id)?;
            let p = s.world_from_body.translation.vector;
            let (roll, pitch, yaw) = s.world_from_body.rotation.euler_angles();
            let mut truth = [0.0; 12];
            truth[..6].copy_from_slice(&[
                p.x,
                p.y,
                p.z,
                roll.to_degrees(),
                pitch.to_degrees(),
                yaw.to_degrees(),
            ]);
            for i in 0..6 {
                truth[6 + i] = s.nu[i];
            }
            let mut extras = vec![String::new(); self.extra_columns.len()];
            let mut cmds = Vec::new();
            if let Some(d) = &sv.docker {
                extras[0] = d.controller.phase().as_str().to_string();
                if let Some(tr) = &d.track {
                    extras[1] = format!("{:?}", tr.state);
                    extras[2] = fmt(tr.position.x);
                    extras[3] = fmt(tr.position.y);
                    extras[4] = fmt(tr.position.z);
                    extras[7] = fmt(tr.staleness);
                }
                if let Some(st) = &d.status {
                    if let Some(x) = st.errors.distance_to_mouth {
                        extras[5] = fmt(x);
                    }
                    if let Some(x) = st.errors.cross_track {
                        extras[6] = fmt(x);
                    }
                }
                extras[8] = fmt(d.command[0] / RPM);
                extras[9] = fmt(d.command[1].to_degrees());
                extras[10] = fmt(d.command[2].to_degrees());
                extras[11] = fmt(s.actuators.thruster_rates[d.propeller] / RPM);
                cmds = vec![
                    ("propeller_rpm", d.command[0] / RPM),
                    ("rudder_deg", d.command[1].to_degrees()),
                    ("elevator_deg", d.command[2].to_degrees()),
                ];
            } else if let Some(i) = v.vehicle.thruster_index("propeller") {
                extras[8] = fmt(v.commands.at(t).thruster_rates[i] / RPM);
                extras[11] = fmt(s.actuators.thruster_rates[i] / RPM);
            }
            for (si, (sid, _)) in self.stations.iter().enumerate() {
                let status = self.dynamics.docking_status(sv.id, *sid)?;
                extras[12 + si] = format!("{:?}", status.outcome);
            }
            commands.push(cmds);
            poses.push((s.world_from_body, s.nu));
            rows.push(VehicleRow {
                t,
                vehicle: v.name.clone(),
                truth,
                extras,
            });
        }
        let samples: Vec<VehicleSample<'_>> = self
            .world
            .vehicles
            .iter()
            .zip(&poses)
            .zip(&commands)
            .map(|((v, (pose, nu)), cmds)| VehicleSample {
                name: &v.name,
                world_from_body: *pose,
                velocity: [nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]],
                estimated_world_from_body: None,
                commands: cmds,
            })
            .collect();
        recorder.vehicles(t, &samples)?;
        for (k, sv) in self.vehicles.iter().enumerate() {
            if let Some(d) = &sv.docker
                && let Some(tr) = &d.track
            {
                let name = &self.world.vehicles[k].name;
                recorder.scalar(
                    t,
                    &format!("vehicles/{name}/track_position_sigma_m"),
                    tr.position_sigma,
                )?;
                recorder.scalar(t, &format!("vehicles/{name}/track_age_s"), tr.staleness)?;
            }
        }
        Ok(rows)
    }

    /// The formation figures of every follower so far.
    #[must_use]
    pub fn formation_metrics(&self) -> Vec<FormationMetrics> {
        Vec::new()
    }

    /// The docking outcome of every docking vehicle so far.
    pub fn docking_metrics(&self) -> Result<Vec<DockingMetrics>, SimError> {
        let mut out = Vec::new();
        for (k, sv) in self.vehicles.iter().enumerate() {
            let Some(d) = &sv.docker else { continue };
            let status = self
                .dynamics
                .docking_status(sv.id, self.stations[d.station].0)?;
            out.push(DockingMetrics {
                vehicle: self.world.vehicles[k].name.clone(),
                station: self.world.stations[d.station].name.clone(),
                outcome: status.outcome,
                captured_at: status.captured_at,
                lateral_error_at_mouth_m: d.crossed.map(|c| c.0),
                entry_heading_error_rad: d.crossed.map(|c| c.1),
                touched_rim: status.touched_rim,
                rim_strike_speed_mps: d.rim_strike_speed,
                aborts: d.aborts,
                frames: d.frames,
                detections: d.detections,
                frames_beyond_blind: d.frames_far,
                detections_beyond_blind: d.detections_far,
                phases: d.phases.clone(),
            });
        }
        Ok(out)
    }
}
