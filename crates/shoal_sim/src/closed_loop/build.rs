//! Building the loop from a world: the rapier world (vehicles at their initial state, stations
//! sized from the world), and for each closed-loop vehicle its brain — the role's controller
//! with its parameters (REMUS 100 / BlueROV2 Heavy defaults of `shoal_control`, then the world's
//! overrides, the `[vehicles.lost_track]` block included), the relative-pose filters of what it
//! watches, and how its commands reach the actuators.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use shoal_control::{
    Autopilot, DockingController, DockingParams, FilterGeometry, FilterParams, FinGeometry,
    FormationFollower, FormationLink, FormationOffset, FormationParams, HeadingReference,
    LeaderController, LeaderParams, LosParams, LostTrackParams, RelativePoseFilter, TorpedoFins,
    TorpedoParams, TransitPlan, Waypoint,
};
use shoal_dynamics::{
    DockingStationParams, Dynamics, DynamicsConfig, HullParams, StationId, VehicleId, VehicleSpec,
};
use shoal_hydro::VehicleModel;
use shoal_world::roles::{
    FollowOffset, FollowReference, Formation, LostTrack, Mission, MissionEnd, MissionPath,
};
use shoal_world::vehicle::VehicleFile;
use shoal_world::world::{Role, World, WorldVehicle};

use super::brain::{Actuation, Brain, Kind, Watch, Watched};
use super::metrics::{DockingState, LinkAccum};
use super::{SimError, SimVehicle, mix};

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
        let id = dynamics.add_vehicle(VehicleSpec {
            name: v.name.clone(),
            model,
            hull: hull_params(v),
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

/// The dynamics' hull of a world vehicle (its collider and nose).
fn hull_params(v: &WorldVehicle) -> HullParams {
    let h = v.vehicle.hull;
    HullParams {
        length: h.length,
        diameter: h.diameter,
        center_x: h.center_x,
    }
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

/// The loop's vehicles, in world order: each one's brain (by role), camera schedule and seeds.
pub(super) fn vehicles(
    world: &World,
    ids: Vec<VehicleId>,
    stations: &[(StationId, DockingStationParams)],
) -> Result<Vec<SimVehicle>, SimError> {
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
        let brain = match &v.role {
            Role::OpenLoop => None,
            Role::Docking {
                station,
                transit_standoff_m,
            } => Some(
                docking_brain(world, v, *station, *transit_standoff_m, stations).map_err(ctl)?,
            ),
            Role::Leader(mission) => Some(leader_brain(v, mission).map_err(ctl)?),
            Role::Follower(formation) => Some(follower_brain(world, k, v, formation).map_err(ctl)?),
        };
        let sensors = navigation_sensors(world, k, v).map_err(ctl)?;
        vehicles.push(SimVehicle {
            id,
            hull: hull_params(v),
            sensors,
            brain,
            frame_every,
            frame_count: 0,
            dropped_frames: 0,
            drop_rng: Xoshiro256PlusPlus::seed_from_u64(mix(world.simulation.seed, 1000, k as u64)),
            last_turn: 0.0,
            step_base: None,
            step_peak: 0.0,
            roi_fallback: false,
        });
    }
    Ok(vehicles)
}

/// Vehicle `k`'s sensors stage: its navigation model started at the launch pose (plus the
/// world's initial navigation error), seeded from (world seed, vehicle); a docking vehicle also
/// learns the station's latch.
fn navigation_sensors(
    world: &World,
    k: usize,
    v: &WorldVehicle,
) -> Result<super::sensors::VehicleSensors, String> {
    let nu = over_ground_from_water(world, v);
    let launch = shoal_nav::TruthSample {
        world_from_body: v.world_from_body,
        velocity_body: Vector3::new(nu[0], nu[1], nu[2]),
        water_velocity_body: Vector3::new(v.nu[0], v.nu[1], v.nu[2]),
        angular_velocity_body: Vector3::new(nu[3], nu[4], nu[5]),
        acceleration_body: Vector3::zeros(),
        altitude_m: world
            .seabed_depth_m
            .map(|d| d - v.world_from_body.translation.vector.z),
    };
    let seed = mix(world.simulation.seed, NAVIGATION_STREAM, k as u64);
    let nav = shoal_nav::OnboardNav::start(v.navigation, seed, &launch)
        .map_err(|e| format!("navigation: {e}"))?;
    Ok(super::sensors::VehicleSensors::new(
        nav,
        matches!(v.role, Role::Docking { .. }),
    ))
}

/// The seed stream of the vehicles' navigation sensors (see [`mix`]).
const NAVIGATION_STREAM: u64 = 2;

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

/// How much longer than the coast the filter keeps a track when only `coast_s` is set, s.
const LOST_AFTER_COAST_MARGIN_S: f64 = 0.5;

/// A docking vehicle: the REMUS 100 docking controller homing on station `station`'s lights,
/// its funnel's geometry and the camera's field of view.
fn docking_brain(
    world: &World,
    v: &WorldVehicle,
    station: usize,
    transit_standoff_m: Option<f64>,
    stations: &[(StationId, DockingStationParams)],
) -> Result<Brain, String> {
    let (Some(camera), Some(lights)) = (&v.camera, &world.stations[station].lights) else {
        return Err("a docking vehicle needs a camera and station lights".into());
    };
    let geometry = FilterGeometry {
        body_from_camera: camera.body_from_camera,
        target_from_pattern: lights.carrier_from_pattern,
    };
    let mut params = DockingParams::remus100(station);
    let mut filter_params = FilterParams::station();
    apply_lost_track(&v.lost_track, &mut params.lost, &mut filter_params)?;
    let filter =
        RelativePoseFilter::new(filter_params, geometry, station).map_err(|e| e.to_string())?;
    let sp = &stations[station].1;
    let h = v.vehicle.hull;
    params.mouth_in_station = Vector3::new(sp.mouth_x(), 0.0, 0.0);
    params.mouth_radius = sp.mouth_radius;
    params.capture_point_in_body = Vector3::new(h.center_x + h.length / 2.0, 0.0, 0.0);
    // Keep the station inside the view while converging on the axis: the camera's horizontal
    // half-angle minus a margin for the pattern's extent.
    let half_fov = (f64::from(camera.camera.width()) / 2.0).atan2(camera.camera.intrinsics.fx);
    params.max_bearing_to_station = (half_fov - BEARING_MARGIN).max(params.max_bearing_to_station);
    params.lookahead = DOCKING_LOOKAHEAD_M;
    params.homing_lookahead = HOMING_LOOKAHEAD_M;
    if let Some(d) = transit_standoff_m {
        // The mission plan: the station's surveyed pose from the world file, fixed at the
        // start (a plan, not a live feed of truth; the vehicle flies it on its own navigation).
        let world_from_station = world.stations[station].world_from_station;
        let axis = world_from_station.rotation * Vector3::x();
        let mouth = world_from_station * nalgebra::Point3::from(params.mouth_in_station);
        let into_station = -axis;
        params.transit = Some(TransitPlan {
            waypoint_nav: mouth.coords + axis * d,
            entry_heading: into_station.y.atan2(into_station.x),
            ..TransitPlan::default()
        });
    }
    let (autopilot, actuation) = autopilot_for(v)?;
    if !matches!(actuation, Actuation::Torpedo { .. }) {
        return Err(
            "the docking controller drives torpedo vehicles (propeller, rudder, stern planes)"
                .into(),
        );
    }
    let blind_distance = params.blind_distance;
    let controller = DockingController::new(params, autopilot).map_err(|e| e.to_string())?;
    Ok(Brain::new(
        Box::new(controller),
        vec![(Watch::new(Watched::Station(station)), filter)],
        actuation,
        Kind::Docking(DockingState::new(station, blind_distance)),
        f64::INFINITY,
    ))
}

/// A leader: its mission's waypoints (or lawnmower) under the LOS leader controller.
fn leader_brain(v: &WorldVehicle, mission: &Mission) -> Result<Brain, String> {
    let waypoints: Vec<Waypoint> = match &mission.path {
        MissionPath::Waypoints(w) => w.iter().map(|p| Waypoint::new(p[0], p[1], p[2])).collect(),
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
        .map_err(|e| e.to_string())?,
    };
    let mut params = LeaderParams {
        speed: mission.speed_mps,
        mission_end: match mission.end {
            MissionEnd::Continue => shoal_control::MissionEndAction::ContinueStraight,
            MissionEnd::Loop => shoal_control::MissionEndAction::Loop,
            MissionEnd::Stop => shoal_control::MissionEndAction::Stop,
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
    let (autopilot, actuation) = autopilot_for(v)?;
    let controller =
        LeaderController::new(waypoints, params, autopilot).map_err(|e| e.to_string())?;
    Ok(Brain::new(
        Box::new(controller),
        Vec::new(),
        actuation,
        Kind::Leader,
        f64::INFINITY,
    ))
}

/// A follower (vehicle `k`): the formation controller with one link, filter and watch per
/// vehicle it keeps station on.
fn follower_brain(
    world: &World,
    k: usize,
    v: &WorldVehicle,
    formation: &Formation,
) -> Result<Brain, String> {
    let Some(camera) = &v.camera else {
        return Err("a follower needs a camera".into());
    };
    let (autopilot, actuation) = autopilot_for(v)?;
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
    apply_lost_track(&v.lost_track, &mut params.lost, &mut filter_params)?;
    let safe_after_s = params.lost.search_after_s;
    let controller = FormationFollower::new(params, autopilot).map_err(|e| e.to_string())?;
    let mut watches = Vec::new();
    let mut accums = Vec::new();
    for l in &formation.links {
        let watched = &world.vehicles[l.target];
        let Some(lights) = &watched.lights else {
            return Err(format!("`{}` has no lights to follow", watched.name));
        };
        let geometry = FilterGeometry {
            body_from_camera: camera.body_from_camera,
            target_from_pattern: lights.carrier_from_pattern,
        };
        let filter = RelativePoseFilter::new(filter_params, geometry, l.target)
            .map_err(|e| e.to_string())?;
        let mut w = Watch::new(Watched::Vehicle(l.target));
        for o in &world.disturbances.occlusions {
            if o.vehicles.is_empty() || o.vehicles.contains(&k) {
                w.reacquisition.push((o.end_s, None));
            }
        }
        watches.push((w, filter));
        let (range_cmd, bearing_cmd) = l.offset.range_bearing();
        accums.push(LinkAccum::new(range_cmd, bearing_cmd));
    }
    Ok(Brain::new(
        Box::new(controller),
        watches,
        actuation,
        Kind::Follower(accums),
        safe_after_s,
    ))
}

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

/// The autopilot for a vehicle file: a torpedo (propeller, rudder, stern planes) or a fully
/// actuated thruster vehicle.
/// The fins of a vehicle file as the controllers see them (name, group, geometry), in the
/// vehicle file's order: what [`TorpedoFins::classify`] sorts into rudder and stern planes.
#[must_use]
pub fn fin_geometry(vehicle: &VehicleFile) -> Vec<FinGeometry<'_>> {
    vehicle
        .params
        .fins
        .iter()
        .zip(&vehicle.fin_names)
        .map(|(f, (name, group))| FinGeometry {
            name,
            group: group.as_deref(),
            position: f.position,
            span_axis: f.span_axis,
            area: f.area,
            lift_slope: f.lift_slope,
            max_deflection: f.max_deflection,
        })
        .collect()
}

fn autopilot_for(v: &WorldVehicle) -> Result<(Autopilot, Actuation), String> {
    let fins = fin_geometry(&v.vehicle);
    let TorpedoFins {
        rudder,
        elevator: stern,
    } = TorpedoFins::classify(&fins, &TorpedoParams::remus100())
        .map_err(|e| format!("{}: {e}", v.file.display()))?;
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
        "{}: the controllers drive a torpedo vehicle (a thruster `propeller`, fins that turn it in yaw and fins that turn it in pitch) or an 8-thruster fully actuated vehicle (BlueROV2 Heavy layout); this one has thrusters {:?}",
        v.file.display(),
        v.vehicle.thruster_names
    ))
}
