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
    DockingParams, DockingPhase, FilterGeometry, FilterParams, FormationFollower, FormationLink,
    FormationOffset, FormationParams, HeadingReference, LeaderController, LeaderParams, LosParams,
    LostTrackParams, Mode, Navigation, PoseMeasurement, RelativePoseFilter, TrackOutput,
    TrackState, Waypoint,
};
use shoal_dynamics::{
    ContactTarget, DockingOutcome, DockingStationParams, Dynamics, DynamicsConfig, HullParams,
    StationId, StationPart, VehicleId, VehicleSpec,
};
use shoal_hydro::VehicleModel;
use shoal_math::Pose;
use shoal_optics::{Hull, RenderOptions, Roi, Scene};
use shoal_vision::precise::PreciseParams;
use shoal_vision::{Estimate, Target};
use shoal_world::roles::{FollowOffset, FollowReference, LostTrack, MissionEnd, MissionPath};
use shoal_world::vehicle::RPM;
use shoal_world::world::{Role, World, WorldVehicle};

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
    /// Camera frames rendered, and how many of them as a region-of-interest window.
    pub frames: u64,
    pub roi_frames: u64,
}

/// The outcome of one docking vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct DockingMetrics {
    pub vehicle: String,
    pub station: String,
    pub outcome: DockingOutcome,
    pub captured_at: Option<f64>,
    /// Lateral offset of the nose from the station axis when it last crossed the mouth plane
    /// inward (the entry of the final approach), m (truth).
    pub lateral_error_at_mouth_m: Option<f64>,
    /// Angle between the vehicle's axis and the station axis at that crossing, rad (truth).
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
    pub links: Vec<LinkMetrics>,
    /// Camera frames taken (dropped ones included) and frames in which each watched vehicle was
    /// looked for.
    pub frames: u32,
    pub dropped_frames: u32,
    /// Time spent in the lost-track safe modes (hold, search), s.
    pub safe_mode_s: f64,
    /// Time spent blind for more than the supervisor's search delay while still in formation or
    /// coast mode (should be 0: the safe behaviour must have taken over), s.
    pub blind_unsafe_s: f64,
    /// Peak displacement along the lateral step's direction after it starts, m (goal's
    /// `lateral_step`), and the ratio to the largest peak of the watched vehicles.
    pub step_peak_m: Option<f64>,
    pub amplification: Option<f64>,
    /// Modes visited, in order.
    pub modes: Vec<String>,
}

/// The figures of one follower–watched-vehicle link (truth).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkMetrics {
    pub target: String,
    /// RMS of the horizontal range error on straight legs, m, and of the bearing error, rad
    /// (from the watched vehicle's heading; its course over ground for the `course`
    /// reference); `None` without samples.
    pub range_rms_straight_m: Option<f64>,
    pub bearing_rms_straight_rad: Option<f64>,
    /// RMS of the range error through turns, m.
    pub range_rms_turn_m: Option<f64>,
    /// Largest |range error| after the settling time, m.
    pub range_error_max_m: Option<f64>,
    /// Frames in which this vehicle was looked for, and frames with a pose.
    pub frames: u32,
    pub detections: u32,
    /// Longest time between two poses of this vehicle (or from the last pose to the end), after
    /// the first, s.
    pub longest_gap_s: f64,
    /// For each occlusion window of this camera: time from its end to the next pose, s (`None`
    /// when none came before the run ended).
    pub reacquisition_s: Vec<Option<f64>>,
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

/// What a camera watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Watched {
    Station(usize),
    Vehicle(usize),
}

/// One watched target of one vehicle: its filter, the estimates in flight, and statistics.
struct Watch {
    target: Watched,
    filter: RelativePoseFilter,
    pending: Vec<Pending>,
    track: Option<TrackOutput>,
    frames: u32,
    detections: u32,
    first_detection: Option<f64>,
    last_detection: Option<f64>,
    longest_gap: f64,
    /// (end of an occlusion window, time of the first pose after it).
    reacquisition: Vec<(f64, Option<f64>)>,
}

impl Watch {
    fn new(target: Watched, filter: RelativePoseFilter) -> Self {
        Self {
            target,
            filter,
            pending: Vec::new(),
            track: None,
            frames: 0,
            detections: 0,
            first_detection: None,
            last_detection: None,
            longest_gap: 0.0,
            reacquisition: Vec::new(),
        }
    }

    /// Book a pose found at `t`.
    fn detected(&mut self, t: f64) {
        if let Some(last) = self.last_detection {
            self.longest_gap = self.longest_gap.max(t - last);
        }
        self.first_detection.get_or_insert(t);
        self.last_detection = Some(t);
        for (end, first) in &mut self.reacquisition {
            if first.is_none() && t >= *end {
                *first = Some(t);
            }
        }
    }
}

/// How the controller's command reaches the vehicle's actuators.
enum Actuation {
    /// Propeller index and the rudder and stern-plane fin indices.
    Torpedo {
        propeller: usize,
        rudder: Vec<usize>,
        stern: Vec<usize>,
    },
    /// One rotor rate per thruster, in the vehicle file's order.
    Thrusters,
}

/// Docking-only bookkeeping (truth, metrics only).
struct DockingState {
    station: usize,
    blind_distance: f64,
    crossed: Option<(f64, f64)>,
    prev_nose_x: Option<(f64, f64)>,
    frames_far: u32,
    detections_far: u32,
    rim_strike_speed: Option<f64>,
    aborts: u32,
}

/// Formation figures of one link, accumulated (truth).
#[derive(Default)]
struct LinkAccum {
    range_cmd: f64,
    bearing_cmd: f64,
    straight: (f64, f64, u32),
    turn: (f64, u32),
    range_error_max: f64,
    /// Latest errors (range m, bearing rad), for the recorder.
    last: Option<(f64, f64)>,
}

enum Kind {
    Docking(DockingState),
    Leader,
    Follower(Vec<LinkAccum>),
}

/// A closed-loop vehicle: its controller, what it watches, how its commands reach the actuators.
struct Brain {
    controller: Box<dyn Controller>,
    watches: Vec<Watch>,
    actuation: Actuation,
    kind: Kind,
    events: ControlEvents,
    status: Option<ControlStatus>,
    command: Option<shoal_control::ActuatorCommand>,
    modes: Vec<String>,
    /// Navigation-sensor noise.
    rng: Xoshiro256PlusPlus,
    /// The DVL water track's noise (its own stream, see [`Sim::navigation`]).
    water_track_rng: Xoshiro256PlusPlus,
    safe_mode_s: f64,
    blind_unsafe_s: f64,
    /// Blind time after which the controller should be in its safe behaviour, s.
    safe_after_s: f64,
    /// Own navigation of the last control step (predicts where to read the camera out).
    last_nav: Option<Navigation>,
}

impl Brain {
    /// A brain that has not stepped yet.
    fn new(
        controller: Box<dyn Controller>,
        watches: Vec<Watch>,
        actuation: Actuation,
        kind: Kind,
        rng: Xoshiro256PlusPlus,
        safe_after_s: f64,
    ) -> Self {
        Self {
            controller,
            watches,
            actuation,
            kind,
            events: ControlEvents::default(),
            status: None,
            command: None,
            modes: Vec::new(),
            water_track_rng: Xoshiro256PlusPlus::seed_from_u64(rand::RngExt::random(
                &mut rng.clone(),
            )),
            rng,
            safe_mode_s: 0.0,
            blind_unsafe_s: 0.0,
            safe_after_s,
            last_nav: None,
        }
    }
}

struct SimVehicle {
    id: VehicleId,
    hull: HullParams,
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

/// What one camera produced on one step.
struct FrameResult {
    vehicle: usize,
    image: image::RgbImage,
    /// The region read out (`None`: the full frame).
    roi: Option<Roi>,
    /// Per watch: the estimate (if any) and the true `camera_from_pattern` (recorder only).
    results: Vec<(usize, Option<Estimate>, Option<Pose>)>,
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
    /// Smallest distance between two vehicle origins so far: (m, t, a, b).
    min_separation: Option<(f64, f64, usize, usize)>,
}

/// Region-of-interest readout: tracks older than this read the full frame, s.
const ROI_MAX_STALENESS_S: f64 = 0.5;
/// The window covers the beams out to this multiple of the farthest wing-light's distance.
const ROI_BEAM_REACH: f64 = 1.5;
/// Margins of the window: fixed, a fraction of its size, and this many position σ of the track.
const ROI_MARGIN_PX: f64 = 48.0;
const ROI_MARGIN_FRACTION: f64 = 0.25;
const ROI_SIGMAS: f64 = 3.0;
/// Points this close to the lens (or behind it) mean: read the full frame, m.
const ROI_NEAR_M: f64 = 0.2;
/// Windows larger than this fraction of the frame are read in full.
const ROI_MAX_AREA_FRACTION: f64 = 0.6;

/// Yaw rate above which a vehicle counts as turning, rad/s.
const TURN_RATE: f64 = 0.01;
/// A leg counts as straight this long after the watched vehicle's last turn, s (covers the
/// follower's lag behind it at 5–10 m).
const STRAIGHT_AFTER_S: f64 = 10.0;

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
            nu: over_ground_from_water(world, v),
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

/// A vehicle's initial body velocity over ground: the world file gives it through the water
/// (a vehicle cruising at the start, with no sideslip through the water in a cross current), so
/// the current at the start position is added.
fn over_ground_from_water(world: &World, v: &WorldVehicle) -> nalgebra::Vector6<f64> {
    let (nu_c, _) = world.current.body_velocity_and_rate(
        v.world_from_body.translation.vector.z,
        &v.world_from_body.rotation,
        &Vector3::zeros(),
        0.0,
    );
    v.nu + nu_c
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
/// How much longer than the coast the filter keeps a track when only `coast_s` is set, s.
const LOST_AFTER_COAST_MARGIN_S: f64 = 0.5;

/// Apply a world's `[vehicles.lost_track]` overrides to the supervisor's and the filter's
/// parameters, and check the combination (a coast longer than the filter keeps the track would
/// never happen).
fn apply_lost_track(
    lt: &LostTrack,
    lost: &mut LostTrackParams,
    filter: &mut FilterParams,
) -> Result<(), String> {
    let set = |dst: &mut f64, v: Option<f64>| {
        if let Some(x) = v {
            *dst = x;
        }
    };
    set(&mut lost.fresh_s, lt.fresh_s);
    set(&mut lost.coast_s, lt.coast_s);
    set(&mut lost.search_after_s, lt.search_after_s);
    set(&mut lost.hold_speed_factor, lt.hold_speed_factor);
    set(&mut lost.min_speed, lt.min_speed_mps);
    set(&mut lost.search_speed, lt.search_speed_mps);
    set(&mut lost.search_yaw_rate, lt.search_yaw_rate_rad_s);
    // A coast longer than the filter keeps a track takes the filter's limit with it, unless the
    // world sets both (then the world file has checked their order).
    filter.lost_after_s = lt.lost_after_s.unwrap_or(
        filter
            .lost_after_s
            .max(lost.coast_s + LOST_AFTER_COAST_MARGIN_S),
    );
    lost.validate().map_err(|e| {
        format!("[vehicles.lost_track]: {e}; keep fresh_s ≤ coast_s ≤ search_after_s")
    })?;
    if lost.coast_s > filter.lost_after_s {
        return Err(format!(
            "[vehicles.lost_track]: coast_s = {} is longer than lost_after_s = {} (the filter drops the track first); raise lost_after_s to at least coast_s",
            lost.coast_s, filter.lost_after_s
        ));
    }
    Ok(())
}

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

fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut x = (a + std::f64::consts::PI) % tau;
    if x < 0.0 {
        x += tau;
    }
    x - std::f64::consts::PI
}

/// The autopilot for a vehicle file: a torpedo (propeller, rudder, stern planes) or a fully
/// actuated thruster vehicle.
fn autopilot_for(v: &WorldVehicle) -> Result<(Autopilot, Actuation), String> {
    let rudder = v.vehicle.fins_matching("rudder");
    let stern = v.vehicle.fins_matching("stern");
    if let Some(propeller) = v.vehicle.thruster_index("propeller")
        && !rudder.is_empty()
        && !stern.is_empty()
    {
        let a = Autopilot::remus100().map_err(|e| e.to_string())?;
        return Ok((
            a,
            Actuation::Torpedo {
                propeller,
                rudder,
                stern,
            },
        ));
    }
    if v.vehicle.params.fins.is_empty() && v.vehicle.params.thrusters.len() == 8 {
        let a = Autopilot::bluerov2_heavy().map_err(|e| e.to_string())?;
        return Ok((a, Actuation::Thrusters));
    }
    Err(format!(
        "{}: the controllers drive a torpedo vehicle (a thruster `propeller`, fin groups `rudder` and `stern`) or an 8-thruster fully actuated vehicle (BlueROV2 Heavy layout); this one has thrusters {:?}",
        v.file.display(),
        v.vehicle.thruster_names
    ))
}

impl<'w> Sim<'w> {
    /// Build the loop: dynamics, and for each closed-loop vehicle its filters and controller.
    #[allow(clippy::too_many_lines)] // one constructor per role, in one place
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
            let rng = Xoshiro256PlusPlus::seed_from_u64(mix(world.simulation.seed, 1, k as u64));
            let brain = match &v.role {
                Role::OpenLoop => None,
                Role::Docking { station } => {
                    let station = *station;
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
                    let mut params = DockingParams::remus100(station);
                    let mut filter_params = FilterParams::station();
                    apply_lost_track(&v.lost_track, &mut params.lost, &mut filter_params)
                        .map_err(ctl)?;
                    let filter = RelativePoseFilter::new(filter_params, geometry, station)
                        .map_err(|e| ctl(e.to_string()))?;
                    let sp = &stations[station].1;
                    let h = v.vehicle.hull;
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
                    let (autopilot, actuation) = autopilot_for(v).map_err(ctl)?;
                    if !matches!(actuation, Actuation::Torpedo { .. }) {
                        return Err(ctl(
                            "the docking controller drives torpedo vehicles (propeller, rudder, stern planes)".into(),
                        ));
                    }
                    let blind_distance = params.blind_distance;
                    let controller = DockingController::new(params, autopilot)
                        .map_err(|e| ctl(e.to_string()))?;
                    Some(Brain::new(
                        Box::new(controller),
                        vec![Watch::new(Watched::Station(station), filter)],
                        actuation,
                        Kind::Docking(DockingState {
                            station,
                            blind_distance,
                            crossed: None,
                            prev_nose_x: None,
                            frames_far: 0,
                            detections_far: 0,
                            rim_strike_speed: None,
                            aborts: 0,
                        }),
                        rng,
                        f64::INFINITY,
                    ))
                }
                Role::Leader(mission) => {
                    let waypoints: Vec<Waypoint> = match &mission.path {
                        MissionPath::Waypoints(w) => {
                            w.iter().map(|p| Waypoint::new(p[0], p[1], p[2])).collect()
                        }
                        MissionPath::Lawnmower {
                            start_north,
                            start_east,
                            heading_rad,
                            leg_length_m,
                            spacing_m,
                            legs,
                            depth_m,
                            starboard,
                        } => shoal_control::lawnmower(&shoal_control::LawnmowerParams {
                            start_north: *start_north,
                            start_east: *start_east,
                            heading: *heading_rad,
                            leg_length: *leg_length_m,
                            spacing: *spacing_m,
                            legs: *legs,
                            depth: *depth_m,
                            starboard: *starboard,
                        })
                        .map_err(|e| ctl(e.to_string()))?,
                    };
                    let mut params = LeaderParams {
                        speed: mission.speed_mps,
                        mission_end: match mission.end {
                            MissionEnd::Continue => shoal_control::MissionEnd::ContinueStraight,
                            MissionEnd::Loop => shoal_control::MissionEnd::Loop,
                            MissionEnd::Stop => shoal_control::MissionEnd::Stop,
                        },
                        ..LeaderParams::default()
                    };
                    if let Some(r) = mission.max_heading_rate_rad_s {
                        params.max_heading_rate = r;
                    }
                    if let Some(l) = mission.lookahead_m {
                        params.los = LosParams {
                            lookahead: l,
                            ..params.los
                        };
                    }
                    let (autopilot, actuation) = autopilot_for(v).map_err(ctl)?;
                    let controller = LeaderController::new(waypoints, params, autopilot)
                        .map_err(|e| ctl(e.to_string()))?;
                    Some(Brain::new(
                        Box::new(controller),
                        Vec::new(),
                        actuation,
                        Kind::Leader,
                        rng,
                        f64::INFINITY,
                    ))
                }
                Role::Follower(formation) => {
                    let Some(camera) = &v.camera else {
                        return Err(ctl("a follower needs a camera".into()));
                    };
                    let (autopilot, actuation) = autopilot_for(v).map_err(ctl)?;
                    let first = formation.links.first().map_or(0, |l| l.target);
                    let mut params = match actuation {
                        Actuation::Torpedo { .. } => FormationParams::remus_behind(first, 5.0),
                        Actuation::Thrusters => FormationParams::bluerov_at(first, -5.0, 0.0, 0.0),
                    };
                    params.links = formation
                        .links
                        .iter()
                        .map(|l| FormationLink {
                            target: l.target,
                            offset: match l.offset {
                                FollowOffset::RangeBearing {
                                    range_m,
                                    bearing_rad,
                                    depth_offset_m,
                                } => FormationOffset::RangeBearing {
                                    range: range_m,
                                    bearing: bearing_rad,
                                    depth_offset: depth_offset_m,
                                },
                                FollowOffset::Level {
                                    along_m,
                                    across_m,
                                    down_m,
                                } => FormationOffset::Level {
                                    along: along_m,
                                    across: across_m,
                                    down: down_m,
                                },
                            },
                            weight: l.weight,
                        })
                        .collect();
                    params.reference = match formation.reference {
                        FollowReference::LineOfSight => HeadingReference::LineOfSight,
                        FollowReference::Course => HeadingReference::LeaderCourse,
                        FollowReference::Heading => HeadingReference::LeaderHeading,
                        FollowReference::Fixed(a) => HeadingReference::Fixed(a),
                    };
                    if let Some(l) = formation.lookahead_m {
                        params.lookahead = l;
                    }
                    if let Some(k) = formation.velocity_feedforward {
                        params.velocity_feedforward = k;
                    }
                    let mut filter_params = FilterParams::vehicle();
                    apply_lost_track(&v.lost_track, &mut params.lost, &mut filter_params)
                        .map_err(ctl)?;
                    let safe_after_s = params.lost.search_after_s;
                    let controller = FormationFollower::new(params, autopilot)
                        .map_err(|e| ctl(e.to_string()))?;
                    let mut watches = Vec::new();
                    let mut accums = Vec::new();
                    for l in &formation.links {
                        let watched = &world.vehicles[l.target];
                        let Some(lights) = &watched.lights else {
                            return Err(ctl(format!("`{}` has no lights to follow", watched.name)));
                        };
                        let geometry = FilterGeometry {
                            body_from_camera: camera.body_from_camera,
                            target_from_pattern: lights.carrier_from_pattern,
                        };
                        let filter = RelativePoseFilter::new(filter_params, geometry, l.target)
                            .map_err(|e| ctl(e.to_string()))?;
                        let mut w = Watch::new(Watched::Vehicle(l.target), filter);
                        for o in &world.disturbances.occlusions {
                            if o.vehicles.is_empty() || o.vehicles.contains(&k) {
                                w.reacquisition.push((o.end_s, None));
                            }
                        }
                        watches.push(w);
                        let (range_cmd, bearing_cmd) = l.offset.range_bearing();
                        accums.push(LinkAccum {
                            range_cmd,
                            bearing_cmd,
                            ..LinkAccum::default()
                        });
                    }
                    Some(Brain::new(
                        Box::new(controller),
                        watches,
                        actuation,
                        Kind::Follower(accums),
                        rng,
                        safe_after_s,
                    ))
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
                brain,
                frame_every,
                frame_count: 0,
                dropped_frames: 0,
                drop_rng: Xoshiro256PlusPlus::seed_from_u64(mix(
                    world.simulation.seed,
                    1000,
                    k as u64,
                )),
                last_turn: 0.0,
                step_base: None,
                step_peak: 0.0,
                roi_fallback: false,
            });
        }
        let mut extra_columns: Vec<String> = [
            "phase",
            "track_state",
            "est_target_n",
            "est_target_e",
            "est_target_d",
            "est_distance_to_mouth",
            "est_lateral",
            "est_age_s",
            "propeller_rpm_cmd",
            "rudder_deg_cmd",
            "elevator_deg_cmd",
            "propeller_rpm",
            "est_range_error_m",
            "est_bearing_error_deg",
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
            min_separation: None,
        })
    }

    /// Replace the controller of closed-loop vehicle `name` with a custom one (see
    /// `shoal_control::Controller`). It receives the same inputs — own navigation and the
    /// filtered tracks of what the vehicle watches — and its command is applied the same way.
    pub fn set_controller(
        &mut self,
        name: &str,
        controller: Box<dyn Controller>,
    ) -> Result<(), SimError> {
        let Some(k) = self.world.vehicles.iter().position(|v| v.name == name) else {
            return Err(SimError::Control {
                vehicle: name.to_string(),
                message: "no such vehicle in the world".into(),
            });
        };
        let Some(brain) = self.vehicles[k].brain.as_mut() else {
            return Err(SimError::Control {
                vehicle: name.to_string(),
                message: "the vehicle runs open loop; give it a role (leader, follower, docking) in the world file".into(),
            });
        };
        brain.controller = controller;
        Ok(())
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

    /// The pose of what a watch looks at, and its pattern (truth: for rendering and metrics).
    fn watched_lights(
        &self,
        target: Watched,
    ) -> Result<Option<(Pose, &'w shoal_world::world::Lights)>, SimError> {
        let Some(lights) = self.lights_of(target) else {
            return Ok(None);
        };
        let world_from_carrier = match target {
            Watched::Station(s) => self.world.stations[s].world_from_station,
            Watched::Vehicle(j) => self.world_from_body(j)?,
        };
        Ok(Some((world_from_carrier, lights)))
    }

    /// Where to read the camera of vehicle `k` out: a window around every watched pattern as the
    /// vehicle's own tracks predict it (its filters and its navigation — never truth), or `None`
    /// for the full frame (no fresh track of every target, the last window missed, or the
    /// window would cover most of the frame). Machine-vision cameras offer such a readout; the
    /// estimator falls back to full frames to acquire.
    fn readout_roi(&self, k: usize, camera: &shoal_world::world::VehicleCamera) -> Option<Roi> {
        let sv = &self.vehicles[k];
        if !self.world.simulation.roi_readout || sv.roi_fallback {
            return None;
        }
        let b = sv.brain.as_ref()?;
        let nav = b.last_nav.as_ref()?;
        if b.watches.is_empty() {
            return None;
        }
        let cam = &camera.camera;
        let (mut x0, mut y0, mut x1, mut y1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        let mut pad: f64 = 0.0;
        for w in &b.watches {
            let tr = w.track.as_ref()?;
            if tr.state != TrackState::Tracking || tr.staleness > ROI_MAX_STALENESS_S {
                return None;
            }
            // Only the pattern's design and mount are read here, not where the target is.
            let lights = self.lights_of(w.target)?;
            let body_from_target = Pose::from_parts(
                Translation3::from(tr.position_body),
                nav.attitude.inverse() * tr.nav_from_target,
            );
            let camera_from_pattern =
                camera.body_from_camera.inverse() * body_from_target * lights.carrier_from_pattern;
            let mut z_min = f64::INFINITY;
            for p in lights.pattern.geometry.outline_points(ROI_BEAM_REACH) {
                let q = camera_from_pattern * p;
                if q.z < ROI_NEAR_M {
                    return None;
                }
                z_min = z_min.min(q.z);
                let px = cam.project(&q)?;
                x0 = x0.min(px.x);
                y0 = y0.min(px.y);
                x1 = x1.max(px.x);
                y1 = y1.max(px.y);
            }
            pad = pad.max(ROI_SIGMAS * tr.position_sigma * cam.intrinsics.fx / z_min);
        }
        let size = (x1 - x0).max(y1 - y0);
        let pad = pad + ROI_MARGIN_PX + ROI_MARGIN_FRACTION * size;
        let (w, h) = (f64::from(cam.width()), f64::from(cam.height()));
        let (x0, y0) = ((x0 - pad).max(0.0), (y0 - pad).max(0.0));
        let (x1, y1) = ((x1 + pad).min(w), (y1 + pad).min(h));
        if x1 <= x0 + 16.0 || y1 <= y0 + 16.0 {
            return None;
        }
        if (x1 - x0) * (y1 - y0) > ROI_MAX_AREA_FRACTION * w * h {
            return None;
        }
        let roi = Roi {
            x0: x0.floor() as u32,
            y0: y0.floor() as u32,
            width: (x1.ceil() - x0.floor()) as u32,
            height: (y1.ceil() - y0.floor()) as u32,
        };
        Some(roi.clipped(cam))
    }

    /// Render and estimate every camera due at this step (in parallel), in vehicle order.
    #[allow(clippy::too_many_lines)] // scene assembly, then the parallel render/estimate
    fn take_frames(&mut self, t: f64) -> Result<Vec<FrameResult>, SimError> {
        let world = self.world;
        let water = world.disturbances.water_at(&world.water, t);
        let mut jobs = Vec::new();
        for k in 0..self.vehicles.len() {
            let sv = &self.vehicles[k];
            let Some(every) = sv.frame_every else {
                continue;
            };
            if !self.step.is_multiple_of(every) {
                continue;
            }
            let Some(camera) = &world.vehicles[k].camera else {
                continue;
            };
            // One draw per frame, taken or not, so the drop sequence is fixed by the seed.
            let draw: f64 = rand::RngExt::random(&mut self.vehicles[k].drop_rng);
            if draw < world.disturbances.frame_drop_probability {
                let sv = &mut self.vehicles[k];
                sv.frame_count += 1;
                sv.dropped_frames += 1;
                continue;
            }
            let world_from_camera = self.world_from_body(k)? * camera.body_from_camera;
            let camera_from_world = world_from_camera.inverse();
            let occluded = world.disturbances.occluded(k, t);
            let mut scene = Scene {
                water,
                patterns: Vec::new(),
                hulls: Vec::new(),
            };
            if !occluded {
                for s in &world.stations {
                    if let Some(l) = s.lights.as_ref().filter(|l| l.enabled) {
                        scene.patterns.push((
                            l.pattern.clone(),
                            camera_from_world * s.world_from_station * l.carrier_from_pattern,
                        ));
                    }
                }
            }
            for (j, other) in world.vehicles.iter().enumerate() {
                if j == k {
                    continue;
                }
                let world_from_other = self.world_from_body(j)?;
                if !occluded && let Some(l) = other.lights.as_ref().filter(|l| l.enabled) {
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
            let roi = self.readout_roi(k, camera);
            let roi_camera = match roi {
                Some(r) => {
                    let mut i = camera.camera.intrinsics;
                    i.width = r.width;
                    i.height = r.height;
                    i.cx -= f64::from(r.x0);
                    i.cy -= f64::from(r.y0);
                    shoal_math::Camera::new(i, camera.camera.distortion).ok()
                }
                None => None,
            };
            let roi = roi.filter(|_| roi_camera.is_some());
            let est_camera = roi_camera.unwrap_or(camera.camera);
            let mut targets = Vec::new();
            if let Some(brain) = &self.vehicles[k].brain {
                for (wi, w) in brain.watches.iter().enumerate() {
                    if let Some((world_from_carrier, l)) = self.watched_lights(w.target)? {
                        let mut tgt = Target::new(
                            est_camera,
                            l.pattern.geometry.clone(),
                            l.pattern.wavelength_nm,
                        );
                        tgt.spectral = camera.sensor.response;
                        let truth = camera_from_world * world_from_carrier * l.carrier_from_pattern;
                        targets.push((wi, tgt, truth));
                    }
                }
            }
            let seed = mix(
                world.simulation.seed,
                2 + k as u64,
                self.vehicles[k].frame_count,
            );
            jobs.push((k, scene, camera, targets, seed, roi));
        }
        Ok(jobs
            .into_par_iter()
            .map(|(k, scene, camera, targets, seed, roi)| {
                let t0 = Instant::now();
                let image = match roi {
                    Some(r) => shoal_optics::render_roi(
                        &scene,
                        &camera.camera,
                        &camera.sensor,
                        seed,
                        r,
                        &RenderOptions::default(),
                    ),
                    None => shoal_optics::render(&scene, &camera.camera, &camera.sensor, seed),
                };
                let t1 = Instant::now();
                let params = match roi {
                    Some(r) => {
                        PreciseParams::default().for_window(camera.camera.height(), r.height)
                    }
                    None => PreciseParams::default(),
                };
                let results = targets
                    .iter()
                    .map(|(wi, tg, truth)| {
                        (
                            *wi,
                            shoal_vision::precise::estimate_with(&image, tg, &params).ok(),
                            Some(*truth),
                        )
                    })
                    .collect();
                let t2 = Instant::now();
                FrameResult {
                    vehicle: k,
                    image,
                    roi,
                    results,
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
        let mut water = Vector3::new(s.nu_r[0], s.nu_r[1], s.nu_r[2]);
        if let Some(b) = self.vehicles[k].brain.as_mut() {
            let mut n = || -> f64 { StandardNormal.sample(&mut b.rng) };
            depth += noise.depth_sigma_m * n();
            attitude =
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), noise.heading_sigma_rad * n())
                    * attitude;
            vel += Vector3::new(n(), n(), n()) * noise.velocity_sigma_mps;
            // The DVL's water track, as noisy as its bottom track, from its own stream: adding
            // this sensor left the other sensors' noise as it was.
            let mut n = || -> f64 { StandardNormal.sample(&mut b.water_track_rng) };
            water += Vector3::new(n(), n(), n()) * noise.velocity_sigma_mps;
        }
        Ok(Navigation {
            position: p,
            depth,
            attitude,
            velocity_body: vel,
            angular_velocity_body: Vector3::new(s.nu[3], s.nu[4], s.nu[5]),
            water_velocity_body: Some(water),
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

    /// Reprojected beams of an estimated pattern (overlay), pixels.
    fn reprojected_beams(
        camera: &shoal_math::Camera,
        camera_from_pattern: &Pose,
        pattern: &shoal_math::PatternGeometry,
        length_m: f64,
    ) -> Vec<[nalgebra::Point2<f64>; 2]> {
        let mut out = Vec::new();
        for ray in &pattern.lasers {
            let a = camera_from_pattern * ray.origin;
            let b = camera_from_pattern * (ray.origin + ray.direction.into_inner() * length_m);
            // Clip to 5 cm in front of the lens.
            let (a, b) = match (a.z > 0.05, b.z > 0.05) {
                (true, true) => (a, b),
                (true, false) => (a, a + (b - a) * ((a.z - 0.05) / (a.z - b.z))),
                (false, true) => (b + (a - b) * ((b.z - 0.05) / (b.z - a.z)), b),
                (false, false) => continue,
            };
            if let (Some(pa), Some(pb)) = (camera.project(&a), camera.project(&b)) {
                out.push([pa, pb]);
            }
        }
        out
    }

    /// Book one camera frame: recorder, statistics, estimates into the filters' queues.
    fn book_frame(
        &mut self,
        t: f64,
        f: FrameResult,
        recorder: &mut dyn Recorder,
    ) -> Result<(), SimError> {
        let k = f.vehicle;
        self.timing.render_s += f.render_s;
        self.timing.estimate_s += f.estimate_s;
        self.vehicles[k].frame_count += 1;
        let v = &self.world.vehicles[k];
        let Some(camera) = &v.camera else {
            return Ok(());
        };
        // Window coordinates to full-frame pixels.
        let (ox, oy) = f
            .roi
            .map_or((0.0, 0.0), |r| (f64::from(r.x0), f64::from(r.y0)));
        let shift = |p: nalgebra::Point2<f64>| nalgebra::Point2::new(p.x + ox, p.y + oy);
        let mut overlay: Option<DetectionOverlay> = None;
        for (wi, est, _) in &f.results {
            let Some(e) = est else { continue };
            let Some(b) = &self.vehicles[k].brain else {
                continue;
            };
            let o = overlay.get_or_insert_with(|| DetectionOverlay {
                lines: Vec::new(),
                crossings: Vec::new(),
                wing_lights: Vec::new(),
                reprojected_beams: Vec::new(),
            });
            o.lines
                .extend(e.lines.iter().map(|l| [shift(l.a), shift(l.b)]));
            o.crossings
                .extend(e.wing_lights_px.iter().map(|p| shift(*p)));
            o.wing_lights
                .extend(e.wing_lights_px.iter().map(|p| shift(*p)));
            if let Some(l) = self.lights_of(b.watches[*wi].target) {
                let range = e.camera_from_pattern.translation.vector.norm();
                o.reprojected_beams.extend(Self::reprojected_beams(
                    &camera.camera,
                    &e.camera_from_pattern,
                    &l.pattern.geometry,
                    (2.0 * range).clamp(0.5, 5.0),
                ));
            }
        }
        if recorder.wants_images() {
            recorder.camera(
                t,
                &CameraSample {
                    vehicle: &v.name,
                    camera: &camera.name,
                    image: &f.image,
                    offset: f.roi.map_or((0, 0), |r| (r.x0, r.y0)),
                    detection: overlay,
                },
            )?;
        }
        let several = f.results.len() > 1;
        for (wi, est, truth) in &f.results {
            let suffix = match (&self.vehicles[k].brain, several) {
                (Some(b), true) => format!("_{}", self.watched_name(b.watches[*wi].target)),
                _ => String::new(),
            };
            if let (Some(e), Some(truth)) = (est, truth) {
                let dt = e.camera_from_pattern.translation.vector - truth.translation.vector;
                recorder.scalar(
                    t,
                    &format!("vehicles/{}/estimate_translation_error_m{suffix}", v.name),
                    dt.norm(),
                )?;
                recorder.scalar(
                    t,
                    &format!("vehicles/{}/estimate_rotation_error_deg{suffix}", v.name),
                    e.camera_from_pattern
                        .rotation
                        .angle_to(&truth.rotation)
                        .to_degrees(),
                )?;
                recorder.scalar(
                    t,
                    &format!("vehicles/{}/reprojection_rms_px{suffix}", v.name),
                    e.reprojection_rms_px,
                )?;
            }
        }
        let far = match self.vehicles[k].brain.as_ref().map(|b| &b.kind) {
            Some(Kind::Docking(d)) => {
                let (nose, _) = self.nose_in_station(k, d.station)?;
                let mouth_x = self.stations[d.station].1.mouth_x();
                nose.x - mouth_x > d.blind_distance
            }
            _ => false,
        };
        let latency = camera.latency_s;
        let missed = f.results.iter().any(|(_, e, _)| e.is_none());
        self.vehicles[k].roi_fallback = f.roi.is_some() && missed;
        if f.roi.is_some() {
            self.timing.roi_frames += 1;
        }
        self.timing.frames += 1;
        let Some(b) = self.vehicles[k].brain.as_mut() else {
            return Ok(());
        };
        let mut any = false;
        for (wi, est, _) in f.results {
            let w = &mut b.watches[wi];
            w.frames += 1;
            if let Some(e) = est {
                any = true;
                w.detections += 1;
                w.detected(t);
                w.pending.push(Pending {
                    available_at: t + latency,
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
        if let Kind::Docking(d) = &mut b.kind {
            d.frames_far += u32::from(far);
            d.detections_far += u32::from(far && any);
        }
        Ok(())
    }

    /// Filters and controller of closed-loop vehicle `k` for this step; returns its command.
    fn control(
        &mut self,
        k: usize,
        t: f64,
        dt: f64,
        recorder: &mut dyn Recorder,
    ) -> Result<(), SimError> {
        let nav = self.navigation(k)?;
        let name = self.world.vehicles[k].name.clone();
        let ctl = |e: shoal_control::ControlError| SimError::Control {
            vehicle: name.clone(),
            message: e.to_string(),
        };
        let mut base = self.world.vehicles[k].commands.at(t).clone();
        let Some(b) = self.vehicles[k].brain.as_mut() else {
            return Ok(());
        };
        let mut track_events = Vec::new();
        let mut tracks = Vec::with_capacity(b.watches.len());
        let mut last_seen: Option<f64> = None;
        for w in &mut b.watches {
            track_events.extend(w.filter.propagate(t, &nav).map_err(ctl)?);
            let (due, later): (Vec<Pending>, Vec<Pending>) = w
                .pending
                .drain(..)
                .partition(|p| p.available_at <= t + 1e-9);
            w.pending = later;
            for p in due {
                let (_, ev) = w.filter.update(&p.measurement).map_err(ctl)?;
                track_events.extend(ev);
            }
            w.track = w.filter.output();
            if let Some(tr) = &w.track {
                tracks.push(tr.clone());
            }
            last_seen = match (last_seen, w.last_detection) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
        }
        b.last_nav = Some(nav);
        let out = b.controller.step(&ControlInput {
            t,
            dt,
            nav: &nav,
            tracks: &tracks,
            events: b.events,
        });
        b.events = ControlEvents::default();
        let mode = out.status.mode;
        let mode_name = mode.as_str().to_string();
        if b.modes.last() != Some(&mode_name) {
            if mode == Mode::Docking(DockingPhase::BackOff)
                && let Kind::Docking(d) = &mut b.kind
            {
                d.aborts += 1;
            }
            let kind = match mode {
                Mode::Hold | Mode::Search => EventKind::SafeMode,
                Mode::Docking(DockingPhase::BackOff) => EventKind::Abort,
                _ => EventKind::Note,
            };
            recorder.event(t, &name, kind, &format!("mode {mode_name}"))?;
            b.modes.push(mode_name);
        }
        if matches!(mode, Mode::Hold | Mode::Search) {
            b.safe_mode_s += dt;
        }
        if !b.watches.is_empty() {
            let blind = t - last_seen.unwrap_or(0.0);
            if blind > b.safe_after_s + 1.0 && matches!(mode, Mode::Formation | Mode::Coast) {
                b.blind_unsafe_s += dt;
            }
        }
        for n in &out.status.notes {
            recorder.event(t, &name, EventKind::Note, n)?;
        }
        for ev in &track_events {
            let kind = match ev {
                shoal_control::TrackEvent::Lost => EventKind::TrackLost,
                shoal_control::TrackEvent::Reacquired => EventKind::TrackReacquired,
                _ => EventKind::Note,
            };
            recorder.event(t, &name, kind, &format!("track {ev:?}"))?;
        }
        match (&b.actuation, &out.command) {
            (
                Actuation::Torpedo {
                    propeller,
                    rudder,
                    stern,
                },
                shoal_control::ActuatorCommand::Torpedo {
                    propeller_rate,
                    rudder: r,
                    elevator,
                },
            ) => {
                base.thruster_rates[*propeller] = *propeller_rate;
                for &i in rudder {
                    base.fin_angles[i] = *r;
                }
                for &i in stern {
                    base.fin_angles[i] = *elevator;
                }
            }
            (
                Actuation::Thrusters,
                shoal_control::ActuatorCommand::Thrusters { rotor_rate, .. },
            ) if rotor_rate.len() == base.thruster_rates.len() => {
                base.thruster_rates.clone_from(rotor_rate);
            }
            _ => {
                return Err(SimError::Control {
                    vehicle: name,
                    message: format!(
                        "controller `{}` gave a command that does not fit the vehicle's actuators",
                        b.controller.name()
                    ),
                });
            }
        }
        b.command = Some(out.command);
        b.status = Some(out.status);
        self.dynamics.set_command(self.vehicles[k].id, base)?;
        Ok(())
    }

    /// One physics step: cameras due now, filters and controllers, then the dynamics.
    pub fn step(&mut self, recorder: &mut dyn Recorder) -> Result<(), SimError> {
        let started = Instant::now();
        let t = self.time();
        let dt = 1.0 / self.world.simulation.physics_rate_hz;
        for f in self.take_frames(t)? {
            self.book_frame(t, f, recorder)?;
        }
        let c0 = Instant::now();
        for k in 0..self.vehicles.len() {
            if self.vehicles[k].brain.is_none() {
                let cmd = self.world.vehicles[k].commands.at(t).clone();
                self.dynamics.set_command(self.vehicles[k].id, cmd)?;
            } else {
                self.control(k, t, dt, recorder)?;
            }
        }
        self.timing.control_s += c0.elapsed().as_secs_f64();
        let p0 = Instant::now();
        let report = self.dynamics.step()?;
        self.timing.physics_s += p0.elapsed().as_secs_f64();
        self.step += 1;
        let t_now = self.time();
        self.book_contacts(t_now, &report, recorder)?;
        self.docking_truth(t_now, recorder)?;
        self.formation_truth(t_now)?;
        self.timing.total_s += started.elapsed().as_secs_f64();
        Ok(())
    }

    fn book_contacts(
        &mut self,
        t_now: f64,
        report: &shoal_dynamics::StepReport,
        recorder: &mut dyn Recorder,
    ) -> Result<(), SimError> {
        for c in &report.contacts {
            if let (true, ContactTarget::Station { station, part }) = (c.started, c.other) {
                let k = c.vehicle.0;
                let nu = self.dynamics.vehicle_state(c.vehicle)?.nu;
                let speed = Vector3::new(nu[0], nu[1], nu[2]).norm();
                if let Some(b) = self.vehicles.get_mut(k).and_then(|v| v.brain.as_mut())
                    && let Kind::Docking(d) = &mut b.kind
                    && self.stations[d.station].0 == station
                    && part == StationPart::Rim
                {
                    // Only a rim strike is a failed entry; the cone and the cradle guide the
                    // vehicle in. (Stations do not move: the hull speed is the strike speed.)
                    b.events.contact = true;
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
                    &format!("contact with the station's {part:?} at {speed:.2} m/s"),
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
        Ok(())
    }

    /// Docking metrics (truth) and the stop rule.
    fn docking_truth(&mut self, t_now: f64, recorder: &mut dyn Recorder) -> Result<(), SimError> {
        let mut all_done = true;
        let mut any = false;
        for k in 0..self.vehicles.len() {
            let station = match self.vehicles[k].brain.as_ref().map(|b| &b.kind) {
                Some(Kind::Docking(d)) => d.station,
                Some(_) => {
                    all_done = false;
                    continue;
                }
                None => continue,
            };
            any = true;
            let (nose, axis) = self.nose_in_station(k, station)?;
            let mouth_x = self.stations[station].1.mouth_x();
            let status = self
                .dynamics
                .docking_status(self.vehicles[k].id, self.stations[station].0)?;
            let Some(b) = self.vehicles[k].brain.as_mut() else {
                continue;
            };
            let mode = b.status.as_ref().map(|s| s.mode);
            let Kind::Docking(d) = &mut b.kind else {
                continue;
            };
            let x = nose.x - mouth_x;
            let lateral = nose.y.hypot(nose.z);
            // Every inward crossing overwrites the last: a pass beside the mouth on an aborted
            // approach does not count as the entry of a later retry.
            if let Some((px, pl)) = d.prev_nose_x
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
            d.prev_nose_x = Some((x, lateral));
            b.events.captured = status.outcome == DockingOutcome::Captured;
            let done = status.outcome == DockingOutcome::Captured
                || mode == Some(Mode::Docking(DockingPhase::Failed));
            all_done &= done;
        }
        if any && all_done && self.stop_after.is_none() {
            self.stop_after = Some(t_now + 1.0);
        }
        Ok(())
    }

    /// Formation metrics from truth: link errors, turns, separation, the lateral step.
    fn formation_truth(&mut self, t: f64) -> Result<(), SimError> {
        let n = self.vehicles.len();
        let mut states = Vec::with_capacity(n);
        for sv in &self.vehicles {
            states.push(self.dynamics.vehicle_state(sv.id)?);
        }
        for (sv, s) in self.vehicles.iter_mut().zip(&states) {
            if s.nu[5].abs() > TURN_RATE {
                sv.last_turn = t;
            }
        }
        for a in 0..n {
            for b in a + 1..n {
                let d = (states[a].world_from_body.translation.vector
                    - states[b].world_from_body.translation.vector)
                    .norm();
                if self.min_separation.is_none_or(|m| d < m.0) {
                    self.min_separation = Some((d, t, a, b));
                }
            }
        }
        let goal = self.world.goal.as_ref();
        let settle = goal.map_or(0.0, |g| g.settle_s);
        if let Some((t0, dir)) = goal.and_then(|g| g.lateral_step)
            && t >= t0
        {
            let axis = Vector3::new(dir.cos(), dir.sin(), 0.0);
            for (sv, s) in self.vehicles.iter_mut().zip(&states) {
                let x = s.world_from_body.translation.vector.dot(&axis);
                let base = *sv.step_base.get_or_insert(x);
                sv.step_peak = sv.step_peak.max(x - base);
            }
        }
        let last_turn: Vec<f64> = self.vehicles.iter().map(|v| v.last_turn).collect();
        for k in 0..n {
            let Some(Role::Follower(formation)) = Some(&self.world.vehicles[k].role) else {
                continue;
            };
            let Some(Kind::Follower(accums)) = self.vehicles[k].brain.as_mut().map(|b| &mut b.kind)
            else {
                continue;
            };
            let pf = states[k].world_from_body.translation.vector;
            for (link, acc) in formation.links.iter().zip(accums.iter_mut()) {
                let j = link.target;
                let st = &states[j];
                let pt = st.world_from_body.translation.vector;
                let v_ned =
                    st.world_from_body.rotation * Vector3::new(st.nu[0], st.nu[1], st.nu[2]);
                // The bearing is measured from the direction the formation is defined in: the
                // watched vehicle's course over ground for `course`, its heading otherwise (a
                // follower trailing on the line of sight in a cross current sits behind the
                // leader's heading, not its course: both drift with the water).
                let heading = st.world_from_body.rotation.euler_angles().2;
                let course = match formation.reference {
                    FollowReference::Course if v_ned.x.hypot(v_ned.y) > 0.2 => {
                        v_ned.y.atan2(v_ned.x)
                    }
                    FollowReference::Fixed(a) => a,
                    _ => heading,
                };
                let d = pf - pt;
                let range = d.x.hypot(d.y);
                let bearing = wrap(d.y.atan2(d.x) - course);
                let e_r = range - acc.range_cmd;
                let e_b = wrap(bearing - acc.bearing_cmd);
                acc.last = Some((e_r, e_b));
                if t < settle {
                    continue;
                }
                acc.range_error_max = acc.range_error_max.max(e_r.abs());
                if t - last_turn[j] >= STRAIGHT_AFTER_S {
                    acc.straight.0 += e_r * e_r;
                    acc.straight.1 += e_b * e_b;
                    acc.straight.2 += 1;
                } else {
                    acc.turn.0 += e_r * e_r;
                    acc.turn.1 += 1;
                }
            }
        }
        Ok(())
    }

    /// Report the vehicles' states to the recorder and return one row per vehicle.
    #[allow(clippy::too_many_lines)] // one column after another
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
            if let Some(b) = &sv.brain {
                if let Some(st) = &b.status {
                    extras[0] = st.mode.as_str().to_string();
                    if let Some(x) = st.errors.distance_to_mouth {
                        extras[5] = fmt(x);
                    }
                    if let Some(x) = st.errors.cross_track {
                        extras[6] = fmt(x);
                    }
                    if let Some(x) = st.errors.range_error {
                        extras[12] = fmt(x);
                    }
                    if let Some(x) = st.errors.bearing_error {
                        extras[13] = fmt(x.to_degrees());
                    }
                }
                if let Some(tr) = b.watches.first().and_then(|w| w.track.as_ref()) {
                    extras[1] = format!("{:?}", tr.state);
                    extras[2] = fmt(tr.position.x);
                    extras[3] = fmt(tr.position.y);
                    extras[4] = fmt(tr.position.z);
                    extras[7] = fmt(tr.staleness);
                }
                match (&b.actuation, &b.command) {
                    (
                        Actuation::Torpedo { propeller, .. },
                        Some(shoal_control::ActuatorCommand::Torpedo {
                            propeller_rate,
                            rudder,
                            elevator,
                        }),
                    ) => {
                        extras[8] = fmt(propeller_rate / RPM);
                        extras[9] = fmt(rudder.to_degrees());
                        extras[10] = fmt(elevator.to_degrees());
                        extras[11] = fmt(s.actuators.thruster_rates[*propeller] / RPM);
                        cmds = vec![
                            ("propeller_rpm", propeller_rate / RPM),
                            ("rudder_deg", rudder.to_degrees()),
                            ("elevator_deg", elevator.to_degrees()),
                        ];
                    }
                    (_, Some(shoal_control::ActuatorCommand::Thrusters { thrust, .. })) => {
                        cmds = v
                            .vehicle
                            .thruster_names
                            .iter()
                            .zip(thrust)
                            .map(|(n, f)| (n.as_str(), *f))
                            .collect();
                    }
                    _ => {}
                }
            } else if let Some(i) = v.vehicle.thruster_index("propeller") {
                extras[8] = fmt(v.commands.at(t).thruster_rates[i] / RPM);
                extras[11] = fmt(s.actuators.thruster_rates[i] / RPM);
            }
            for (si, (sid, _)) in self.stations.iter().enumerate() {
                let status = self.dynamics.docking_status(sv.id, *sid)?;
                extras[14 + si] = format!("{:?}", status.outcome);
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
            let Some(b) = &sv.brain else { continue };
            let name = &self.world.vehicles[k].name;
            let several = b.watches.len() > 1;
            for w in &b.watches {
                let Some(tr) = &w.track else { continue };
                let suffix = if several {
                    format!("_{}", self.watched_name(w.target))
                } else {
                    String::new()
                };
                recorder.scalar(
                    t,
                    &format!("vehicles/{name}/track_position_sigma_m{suffix}"),
                    tr.position_sigma,
                )?;
                recorder.scalar(
                    t,
                    &format!("vehicles/{name}/track_age_s{suffix}"),
                    tr.staleness,
                )?;
            }
            if let (Kind::Follower(accums), Role::Follower(f)) =
                (&b.kind, &self.world.vehicles[k].role)
            {
                for (acc, link) in accums.iter().zip(&f.links) {
                    let Some((e_r, e_b)) = acc.last else { continue };
                    let suffix = if f.links.len() > 1 {
                        format!("_{}", self.world.vehicles[link.target].name)
                    } else {
                        String::new()
                    };
                    recorder.scalar(
                        t,
                        &format!("vehicles/{name}/formation_range_error_m{suffix}"),
                        e_r,
                    )?;
                    recorder.scalar(
                        t,
                        &format!("vehicles/{name}/formation_bearing_error_deg{suffix}"),
                        e_b.to_degrees(),
                    )?;
                }
            }
        }
        if let Some((d, ..)) = self.min_separation {
            recorder.scalar(t, "run/min_separation_m", d)?;
        }
        Ok(rows)
    }

    /// The formation figures of every follower so far.
    #[must_use]
    pub fn formation_metrics(&self) -> Vec<FormationMetrics> {
        let t_end = self.time();
        let mut out = Vec::new();
        for (k, sv) in self.vehicles.iter().enumerate() {
            let (Some(b), Role::Follower(f)) = (&sv.brain, &self.world.vehicles[k].role) else {
                continue;
            };
            let Kind::Follower(accums) = &b.kind else {
                continue;
            };
            let rms = |sum: f64, n: u32| (n > 0).then(|| (sum / f64::from(n)).sqrt());
            let links = accums
                .iter()
                .zip(&b.watches)
                .zip(&f.links)
                .map(|((acc, w), link)| LinkMetrics {
                    target: self.world.vehicles[link.target].name.clone(),
                    range_rms_straight_m: rms(acc.straight.0, acc.straight.2),
                    bearing_rms_straight_rad: rms(acc.straight.1, acc.straight.2),
                    range_rms_turn_m: rms(acc.turn.0, acc.turn.1),
                    range_error_max_m: (acc.straight.2 + acc.turn.1 > 0)
                        .then_some(acc.range_error_max),
                    frames: w.frames,
                    detections: w.detections,
                    longest_gap_s: match w.last_detection {
                        Some(last) => w.longest_gap.max(t_end - last),
                        None => t_end,
                    },
                    reacquisition_s: w
                        .reacquisition
                        .iter()
                        .filter(|(end, _)| *end <= t_end)
                        .map(|(end, first)| first.map(|f| f - end))
                        .collect(),
                })
                .collect();
            let step_peak = sv.step_base.map(|_| sv.step_peak);
            let amplification = step_peak.and_then(|p| {
                let upstream = f
                    .links
                    .iter()
                    .filter_map(|l| {
                        self.vehicles[l.target]
                            .step_base
                            .map(|_| self.vehicles[l.target].step_peak)
                    })
                    .fold(0.0_f64, f64::max);
                (upstream > 1e-3).then(|| p / upstream)
            });
            out.push(FormationMetrics {
                vehicle: self.world.vehicles[k].name.clone(),
                links,
                frames: u32::try_from(sv.frame_count).unwrap_or(u32::MAX),
                dropped_frames: sv.dropped_frames,
                safe_mode_s: b.safe_mode_s,
                blind_unsafe_s: b.blind_unsafe_s,
                step_peak_m: step_peak,
                amplification,
                modes: b.modes.clone(),
            });
        }
        out
    }

    /// Smallest distance between two vehicles' origins so far: (m, time, vehicle a, vehicle b).
    #[must_use]
    pub fn min_separation(&self) -> Option<(f64, f64, &str, &str)> {
        self.min_separation.map(|(d, t, a, b)| {
            (
                d,
                t,
                self.world.vehicles[a].name.as_str(),
                self.world.vehicles[b].name.as_str(),
            )
        })
    }

    /// The docking outcome of every docking vehicle so far.
    pub fn docking_metrics(&self) -> Result<Vec<DockingMetrics>, SimError> {
        let mut out = Vec::new();
        for (k, sv) in self.vehicles.iter().enumerate() {
            let Some(b) = &sv.brain else { continue };
            let Kind::Docking(d) = &b.kind else { continue };
            let status = self
                .dynamics
                .docking_status(sv.id, self.stations[d.station].0)?;
            let w = b.watches.first();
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
                frames: w.map_or(0, |w| w.frames),
                detections: w.map_or(0, |w| w.detections),
                frames_beyond_blind: d.frames_far,
                detections_beyond_blind: d.detections_far,
                phases: b.modes.clone(),
            });
        }
        Ok(out)
    }
}
