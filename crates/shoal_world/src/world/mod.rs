//! World files, validated: which vehicles (each from a vehicle file, resolved relative to the
//! world file), where they start, what drives them (an open-loop command schedule or a role: see
//! [`crate::roles`]), their cameras and lights, the water and its current, docking stations, the
//! simulation settings, the goal and what a Monte Carlo batch varies. Unknown keys are refused,
//! and every size, count, rate and duration is bounded ([`crate::bounds`]). The rooms:
//! `raw` the schema as written, `camera` / `lights` the equipment (over the vehicle
//! file's own, [`crate::mounts`]), `schedule` the open-loop commands, `goal` the verdict.
//!
//! ```toml
//! [simulation]
//! duration_s = 120.0           # ≤ 86400 s
//! physics_rate_hz = 100.0      # default 100; 1 … 10000 Hz
//! substeps = 1                 # default 1; 1 … 100
//! seed = 1                     # default 0 (recorded; open-loop runs draw no random numbers)
//! record_interval_s = 0.1      # default 0.1; at least one physics step
//! roi_readout = true           # closed loop: cameras read a window around tracked targets
//!
//! [water]                      # optional (default the paper's pool, c = 0.15 m⁻¹)
//! attenuation_per_m = 0.15     # or preset = "pool" | "clear_ocean" | "coastal" | "turbid_harbour"
//!
//! [current]                    # optional; NED, m/s
//! velocity = [0.3, 0.0, 0.0]
//! # or a depth profile:
//! # [[current.profile]]
//! # depth = 0.0
//! # velocity = [0.3, 0.0, 0.0]
//!
//! [[vehicles]]
//! name = "remus"
//! file = "../vehicles/remus100.toml"
//! position = [0.0, 0.0, 20.0]  # NED, m
//! roll_deg = 0.0               # ZYX Euler angles (defaults 0)
//! pitch_deg = 0.0
//! yaw_deg = 0.0
//! velocity = [0.0, 0.0, 0.0]   # body frame u, v, w through the water (m/s; a current adds)
//! angular_velocity_deg_s = [0.0, 0.0, 0.0]   # body frame p, q, r
//! trim_neutral = false         # set buoyancy = weight (a trimmed vehicle)
//! [vehicles.commands]          # open loop, held from t = 0
//! thrusters_rpm = { propeller = 1500.0 }
//! fins_deg = { rudder = 10.0 } # a fin name or a fin group
//! [[vehicles.commands.steps]]  # later changes, in time order
//! t = 20.0
//! fins_deg = { rudder = -10.0 }
//! # A camera and lights (closed loop). Every key defaults to the vehicle file's [camera] /
//! # [lights] (crate::mounts); `camera = {}` takes the vehicle file's camera as it is.
//! camera = { fx = 1000.0, fy = 1000.0 }   # width, height, fx, fy, cx, cy (px), distortion,
//!                              # position (m), rate_hz, latency_s, noise, name
//! lights = { preset = "paper", wavelength_nm = 520.0 }   # see docs/lights.md
//! navigation = { depth_sigma_m = 0.01, heading_sigma_deg = 0.2, velocity_sigma_mps = 0.01 }
//!
//! [[docking_stations]]         # optional
//! name = "dock"
//! position = [10.0, 0.0, 20.0]
//! yaw_deg = 180.0              # station +x = out of the mouth
//! hull_diameter = 0.191        # size the funnel for this hull (or give the radii)
//! lights = { preset = "paper", wavelength_nm = 450.0, side_m = 0.72, position = [1.1015, 0.0, 0.0] }
//!
//! [goal]                       # optional: what `success` means for an open-loop run
//! steady_speed_mps = 1.51      # mean speed over the last `steady_window_s`
//! speed_tolerance = 0.03       # fraction
//! ```

mod camera;
mod goal;
mod lights;
mod raw;
mod schedule;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
use shoal_hydro::Current;
use shoal_math::forward_camera_rotation;
use shoal_optics::water::{DEFAULT_PHASE_G, DEFAULT_SCATTERING_ALBEDO, Water};

pub use camera::VehicleCamera;
pub use goal::Goal;
pub use lights::{Lights, PAPER_SIDE_M, PAPER_THETA_DEG, paper_rays, station_lights_rotation};
pub(crate) use raw::RawVehicleEntry;
use raw::{RawCurrent, RawSimulation, RawStation, RawWater, RawWorld};
pub use schedule::CommandSchedule;

use crate::diag::{SchemaError, SourceFile, finite};
use crate::vehicle::{VehicleFile, load_vehicle};
use crate::{bounds, mounts};

/// Simulation settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    pub duration_s: f64,
    pub physics_rate_hz: f64,
    pub substeps: u32,
    pub seed: u64,
    pub record_interval_s: f64,
    /// Cameras read out a window around the tracked targets once tracking (default true).
    pub roi_readout: bool,
}

/// One vehicle of the world.
#[derive(Debug, Clone)]
pub struct WorldVehicle {
    pub name: String,
    /// The vehicle file, resolved.
    pub file: PathBuf,
    pub vehicle: VehicleFile,
    /// Initial pose, world (NED) from body.
    pub world_from_body: Isometry3<f64>,
    /// Initial body velocity through the water (the simulation adds the current at the start).
    pub nu: Vector6<f64>,
    pub commands: CommandSchedule,
    /// What drives the vehicle (`OpenLoop`: the command schedule).
    pub role: Role,
    pub camera: Option<VehicleCamera>,
    pub lights: Option<Lights>,
    /// The onboard navigation model (`[vehicles.navigation]`: class, overrides, initial
    /// error, USBL fixes); see `crate::navigation`.
    pub navigation: shoal_nav::NavParams,
    /// Overrides of the lost-track behaviour (`[vehicles.lost_track]`; followers and docking
    /// vehicles only).
    pub lost_track: crate::roles::LostTrack,
}

/// What drives a vehicle.
#[derive(Debug, Clone, PartialEq)]
pub enum Role {
    /// The vehicle's `[vehicles.commands]` schedule.
    OpenLoop,
    /// Docks into `docking_stations[station]`, guided by that station's lights. With
    /// `transit_standoff_m` (`Some(d)`), the vehicle first flies on its own navigation to the
    /// point `d` metres out on the station's axis, from the station's surveyed position in the
    /// world file, and turns towards the mouth: the lights need not be in view at the start.
    Docking {
        station: usize,
        transit_standoff_m: Option<f64>,
    },
    /// Flies its mission on its own navigation.
    Leader(crate::roles::Mission),
    /// Holds a slot relative to the vehicle(s) it watches.
    Follower(crate::roles::Formation),
}

/// A docking station of the world (geometry in metres; `None`: sized from the hull).
#[derive(Debug, Clone)]
pub struct WorldStation {
    pub name: String,
    pub world_from_station: Isometry3<f64>,
    pub hull_diameter: f64,
    pub mouth_radius: Option<f64>,
    pub throat_radius: Option<f64>,
    pub funnel_length: Option<f64>,
    pub cradle_length: Option<f64>,
    pub capture_speed_mps: Option<f64>,
    pub lights: Option<Lights>,
}

/// A loaded, validated world.
#[derive(Debug, Clone)]
pub struct World {
    pub path: PathBuf,
    pub description: Option<String>,
    pub simulation: Simulation,
    pub current: Current,
    pub vehicles: Vec<WorldVehicle>,
    pub stations: Vec<WorldStation>,
    pub goal: Option<Goal>,
    /// The water the cameras look through (default: the paper's pool, c = 0.15 m⁻¹).
    pub water: Water,
    /// What `shoal batch` varies from run to run ([`World::randomized`]).
    pub monte_carlo: crate::monte_carlo::MonteCarlo,
    /// Frame drops, occlusions and changing water applied by the loop.
    pub disturbances: crate::roles::Disturbances,
    /// Depth of a flat seabed, m (`[seabed]`); `None`: no seabed (the DVL always has bottom lock).
    pub seabed_depth_m: Option<f64>,
}

impl World {
    /// Whether any vehicle runs closed loop.
    #[must_use]
    pub fn closed_loop(&self) -> bool {
        self.vehicles.iter().any(|v| v.role != Role::OpenLoop)
    }

    /// A copy of the world for one Monte Carlo run: `simulation.seed = seed` and the variations
    /// of `[monte_carlo]` drawn from that seed (none without the table). Deterministic: the same
    /// world and seed give the same copy on any machine and at any thread count.
    #[must_use]
    pub fn randomized(&self, seed: u64) -> World {
        self.randomized_with_draws(seed).0
    }

    /// [`World::randomized`] and what was drawn, by name (see
    /// [`crate::monte_carlo::MonteCarlo::named`]).
    #[must_use]
    pub fn randomized_with_draws(&self, seed: u64) -> (World, BTreeMap<String, f64>) {
        let draws = self.monte_carlo.draw(seed);
        let names: Vec<&str> = self.vehicles.iter().map(|v| v.name.as_str()).collect();
        let named = self.monte_carlo.named(&draws, &names);
        let mut w = self.clone();
        w.simulation.seed = seed;
        for d in &draws.vehicles {
            let Some(v) = w.vehicles.get_mut(d.vehicle) else {
                continue;
            };
            v.world_from_body.translation.vector += d.position_m;
            if d.roll_rad != 0.0 || d.pitch_rad != 0.0 || d.yaw_rad != 0.0 {
                let (roll, pitch, yaw) = v.world_from_body.rotation.euler_angles();
                v.world_from_body.rotation = UnitQuaternion::from_euler_angles(
                    roll + d.roll_rad,
                    pitch + d.pitch_rad,
                    yaw + d.yaw_rad,
                );
            }
            v.nu[0] += d.surge_mps;
        }
        if let Some(c) = &draws.current {
            w.current = Current::Constant(c.velocity());
        }
        (w, named)
    }
}

/// Read and validate a world file and the vehicle files it names.
pub fn load_world(path: &Path) -> Result<World, SchemaError> {
    parse_world(&SourceFile::read(path)?)
}

fn euler(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(
        roll_deg.to_radians(),
        pitch_deg.to_radians(),
        yaw_deg.to_radians(),
    )
}

/// Parse and validate a world held in memory (vehicle files are read relative to its path).
pub fn parse_world(src: &SourceFile) -> Result<World, SchemaError> {
    let raw: RawWorld = src.parse()?;
    let simulation = parse_simulation(src, &raw.simulation)?;
    let current = parse_current(src, raw.current.as_ref())?;
    bounds::count_at_most(
        src,
        &["vehicles"],
        raw.vehicles.len(),
        bounds::MAX_VEHICLES,
        "vehicles",
    )?;
    let base = src.path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut vehicles: Vec<WorldVehicle> = Vec::new();
    for (i, v) in raw.vehicles.iter().enumerate() {
        let idx = i.to_string();
        if vehicles.iter().any(|w| w.name == v.name) {
            return Err(src.error_at(
                &["vehicles", &idx, "name"],
                format!("`{}` is used twice", v.name),
            ));
        }
        vehicles.push(parse_vehicle_entry(src, &base, &idx, v, &simulation)?);
    }
    if vehicles.is_empty() {
        return Err(src.error_at(
            &["vehicles"],
            "the world has no vehicles; add a [[vehicles]] table",
        ));
    }
    bounds::count_at_most(
        src,
        &["docking_stations"],
        raw.docking_stations.len(),
        bounds::MAX_STATIONS,
        "docking stations",
    )?;
    let mut stations = Vec::new();
    for (i, st) in raw.docking_stations.iter().enumerate() {
        let default_hull = vehicles[0].vehicle.hull.diameter;
        stations.push(parse_station(src, &i.to_string(), st, default_hull)?);
    }
    crate::roles::resolve::resolve_roles(src, &raw.vehicles, &mut vehicles, &stations)?;
    let goal = goal::parse_goal(src, raw.goal.as_ref(), simulation.duration_s)?;
    let names: Vec<&str> = vehicles.iter().map(|v| v.name.as_str()).collect();
    let monte_carlo = crate::monte_carlo::parse(src, raw.monte_carlo.as_ref(), &names)?;
    let water = raw
        .water
        .as_ref()
        .map_or_else(|| Ok(Water::pool()), |w| parse_water(src, w))?;
    let disturbances = crate::roles::parse_disturbances(
        src,
        raw.disturbances.as_ref(),
        &names,
        simulation.duration_s,
        &water,
    )?;
    Ok(World {
        seabed_depth_m: crate::navigation::parse_seabed(src, raw.seabed.as_ref())?,
        monte_carlo,
        disturbances,
        path: src.path.clone(),
        description: raw.description,
        simulation,
        current,
        vehicles,
        stations,
        goal,
        water,
    })
}

/// `[simulation]`: positive, bounded times and rates, and a run of bounded length.
fn parse_simulation(src: &SourceFile, s: &RawSimulation) -> Result<Simulation, SchemaError> {
    let at = |k: &'static str| ["simulation", k];
    bounds::positive_at_most(
        src,
        &at("duration_s"),
        s.duration_s,
        bounds::MAX_DURATION_S,
        "s",
    )?;
    let rate = s.physics_rate_hz.unwrap_or(100.0);
    bounds::within(
        src,
        &at("physics_rate_hz"),
        rate,
        bounds::MIN_PHYSICS_RATE_HZ,
        bounds::MAX_PHYSICS_RATE_HZ,
        "Hz",
    )?;
    let substeps = s.substeps.unwrap_or(1);
    if substeps == 0 || substeps > bounds::MAX_SUBSTEPS {
        return Err(src.error_at(
            &at("substeps"),
            format!(
                "{substeps} is outside 1 … {}; give a count in that range",
                bounds::MAX_SUBSTEPS
            ),
        ));
    }
    let total = s.duration_s * rate * f64::from(substeps);
    if total > bounds::MAX_TOTAL_SUBSTEPS {
        return Err(src.error_at(
            &at("duration_s"),
            format!(
                "{total:.3e} physics substeps (duration_s · physics_rate_hz · substeps) are above the limit of {:.0e}; shorten the run or lower the rate",
                bounds::MAX_TOTAL_SUBSTEPS
            ),
        ));
    }
    let record = s.record_interval_s.unwrap_or(0.1);
    finite(src, &at("record_interval_s"), record)?;
    if record < 1.0 / rate - 1e-12 {
        return Err(src.error_at(
            &at("record_interval_s"),
            format!("must be at least one physics step ({} s)", 1.0 / rate),
        ));
    }
    if s.duration_s / record > bounds::MAX_RECORDED_ROWS {
        return Err(src.error_at(
            &at("record_interval_s"),
            format!(
                "{} rows per vehicle (duration_s / record_interval_s) are above the limit of {:.0e}; record less often",
                (s.duration_s / record).ceil(),
                bounds::MAX_RECORDED_ROWS
            ),
        ));
    }
    Ok(Simulation {
        duration_s: s.duration_s,
        physics_rate_hz: rate,
        substeps,
        seed: s.seed,
        record_interval_s: record,
        roi_readout: s.roi_readout.unwrap_or(true),
    })
}

/// `[current]`: one velocity or a depth profile (depths increasing), bounded speeds.
fn parse_current(src: &SourceFile, c: Option<&RawCurrent>) -> Result<Current, SchemaError> {
    let speed = |path: &[&str], v: &[f64; 3]| {
        bounds::vector_within(src, path, v, bounds::MAX_SPEED_MPS, "m/s")
            .map(|()| Vector3::from(*v))
    };
    Ok(match c {
        None => Current::None,
        Some(RawCurrent {
            velocity: Some(v),
            profile: None,
        }) => Current::Constant(speed(&["current", "velocity"], v)?),
        Some(RawCurrent {
            velocity: None,
            profile: Some(samples),
        }) => {
            if samples.is_empty() {
                return Err(src.error_at(&["current", "profile"], "give at least one sample"));
            }
            bounds::count_at_most(
                src,
                &["current", "profile"],
                samples.len(),
                bounds::MAX_LIST,
                "samples",
            )?;
            let mut out = Vec::with_capacity(samples.len());
            for (i, p) in samples.iter().enumerate() {
                let idx = i.to_string();
                bounds::within(
                    src,
                    &["current", "profile", &idx, "depth"],
                    p.depth,
                    -bounds::MAX_POSITION_M,
                    bounds::MAX_POSITION_M,
                    "m",
                )?;
                let v = speed(&["current", "profile", &idx, "velocity"], &p.velocity)?;
                if let Some((d, _)) = out.last()
                    && p.depth <= *d
                {
                    return Err(src.error_at(
                        &["current", "profile", &idx, "depth"],
                        "depths must increase down the list",
                    ));
                }
                out.push((p.depth, v));
            }
            Current::DepthProfile(out)
        }
        Some(_) => {
            return Err(src.error_at(
                &["current"],
                "give exactly one of `velocity` or `[[current.profile]]`",
            ));
        }
    })
}

/// The ZYX Euler angles of a `[[vehicles]]` or `[[docking_stations]]` table, checked.
fn attitude(
    src: &SourceFile,
    table: &[&str],
    roll_deg: f64,
    pitch_deg: f64,
    yaw_deg: f64,
) -> Result<UnitQuaternion<f64>, SchemaError> {
    for (k, x) in [
        ("roll_deg", roll_deg),
        ("pitch_deg", pitch_deg),
        ("yaw_deg", yaw_deg),
    ] {
        let mut p = table.to_vec();
        p.push(k);
        bounds::within(src, &p, x, -3600.0, 3600.0, "°")?;
    }
    Ok(euler(roll_deg, pitch_deg, yaw_deg))
}

/// One `[[vehicles]]` table (its role is resolved later, once every vehicle is known).
fn parse_vehicle_entry(
    src: &SourceFile,
    base: &Path,
    idx: &str,
    v: &RawVehicleEntry,
    simulation: &Simulation,
) -> Result<WorldVehicle, SchemaError> {
    let at = |k: &'static str| ["vehicles", idx, k];
    if v.name.is_empty() || v.name.contains(',') || v.name.contains('"') {
        return Err(src.error_at(&at("name"), "must be non-empty, without commas or quotes"));
    }
    let file = base.join(&v.file);
    if !file.is_file() {
        return Err(src.error_at(
            &at("file"),
            format!(
                "{} does not exist (paths are relative to the world file)",
                file.display()
            ),
        ));
    }
    let mut vehicle = load_vehicle(&file)?;
    if v.trim_neutral {
        vehicle.params.hydrostatics.buoyancy = vehicle.params.hydrostatics.weight;
    }
    bounds::vector_within(
        src,
        &at("position"),
        &v.position,
        bounds::MAX_POSITION_M,
        "m",
    )?;
    let position = Vector3::from(v.position);
    let rotation = attitude(src, &["vehicles", idx], v.roll_deg, v.pitch_deg, v.yaw_deg)?;
    bounds::vector_within(
        src,
        &at("velocity"),
        &v.velocity,
        bounds::MAX_SPEED_MPS,
        "m/s",
    )?;
    let lin = Vector3::from(v.velocity);
    bounds::vector_within(
        src,
        &at("angular_velocity_deg_s"),
        &v.angular_velocity_deg_s,
        bounds::MAX_TURN_RATE_DEG_S,
        "°/s",
    )?;
    let ang = Vector3::from(v.angular_velocity_deg_s).map(f64::to_radians);
    let world_from_body = Isometry3::from_parts(Translation3::from(position), rotation);
    let nu = shoal_hydro::join(&lin, &ang);
    let commands = schedule::schedule(src, idx, &vehicle, &v.commands)?;
    let vehicle_file = format!(" or in the vehicle file {}", file.display());
    let camera = v
        .camera
        .as_ref()
        .map(|c| {
            let keys = mounts::camera_keys(src, &["vehicles", idx, "camera"], c)?;
            camera::build_camera(
                src,
                idx,
                &v.name,
                &keys.or(&vehicle.camera),
                &file.display().to_string(),
                simulation.physics_rate_hz,
            )
        })
        .transpose()?;
    let lights = v
        .lights
        .as_ref()
        .map(|l| {
            let at = ["vehicles", idx, "lights"];
            let keys = mounts::lights_keys(src, &at, l)?;
            lights::build_lights(
                src,
                &at,
                &keys.or(&vehicle.lights),
                &format!("{vehicle_file}'s [lights]"),
                forward_camera_rotation(),
            )
        })
        .transpose()?;
    let navigation = crate::navigation::parse_navigation(src, idx, &v.navigation)?;
    Ok(WorldVehicle {
        name: v.name.clone(),
        file,
        vehicle,
        world_from_body,
        nu,
        commands,
        role: Role::OpenLoop,
        camera,
        lights,
        navigation,
        lost_track: v
            .lost_track
            .as_ref()
            .map(|l| crate::roles::parse_lost_track(src, idx, l))
            .transpose()?
            .unwrap_or_default(),
    })
}

/// One `[[docking_stations]]` table; the funnel is sized for `default_hull` (the first
/// vehicle's diameter) unless it gives `hull_diameter` or the radii.
fn parse_station(
    src: &SourceFile,
    idx: &str,
    st: &RawStation,
    default_hull: f64,
) -> Result<WorldStation, SchemaError> {
    let at = |k: &'static str| ["docking_stations", idx, k];
    bounds::vector_within(
        src,
        &at("position"),
        &st.position,
        bounds::MAX_POSITION_M,
        "m",
    )?;
    let position = Vector3::from(st.position);
    let rotation = attitude(
        src,
        &["docking_stations", idx],
        st.roll_deg,
        st.pitch_deg,
        st.yaw_deg,
    )?;
    let hull_diameter = st.hull_diameter.unwrap_or(default_hull);
    for (k, x, max, unit) in [
        (
            "hull_diameter",
            Some(hull_diameter),
            bounds::MAX_HULL_SIZE_M,
            "m",
        ),
        (
            "mouth_radius",
            st.mouth_radius,
            bounds::MAX_STATION_SIZE_M,
            "m",
        ),
        (
            "throat_radius",
            st.throat_radius,
            bounds::MAX_STATION_SIZE_M,
            "m",
        ),
        (
            "funnel_length",
            st.funnel_length,
            bounds::MAX_STATION_SIZE_M,
            "m",
        ),
        (
            "cradle_length",
            st.cradle_length,
            bounds::MAX_STATION_SIZE_M,
            "m",
        ),
        (
            "capture_speed_mps",
            st.capture_speed_mps,
            bounds::MAX_SPEED_MPS,
            "m/s",
        ),
    ] {
        if let Some(x) = x {
            bounds::positive_at_most(src, &at(k), x, max, unit)?;
        }
    }
    let lights = st
        .lights
        .as_ref()
        .map(|l| {
            let at = ["docking_stations", idx, "lights"];
            let keys = mounts::lights_keys(src, &at, l)?;
            lights::build_lights(src, &at, &keys, "", station_lights_rotation())
        })
        .transpose()?;
    Ok(WorldStation {
        name: st.name.clone(),
        world_from_station: Isometry3::from_parts(Translation3::from(position), rotation),
        hull_diameter,
        mouth_radius: st.mouth_radius,
        throat_radius: st.throat_radius,
        funnel_length: st.funnel_length,
        cradle_length: st.cradle_length,
        capture_speed_mps: st.capture_speed_mps,
        lights,
    })
}

fn parse_water(src: &SourceFile, w: &RawWater) -> Result<Water, SchemaError> {
    let mut water = if let Some(name) = &w.preset {
        Water::preset(name).map_err(|e| src.error_at(&["water", "preset"], e.to_string()))?
    } else {
        let Some(c) = w.attenuation_per_m else {
            return Err(src.error_at(
                &["water"],
                "give `attenuation_per_m` (c, m⁻¹) or a `preset` (pool, clear_ocean, coastal, turbid_harbour)",
            ));
        };
        let mut water = Water::pool();
        water.attenuation_per_m = c;
        water.scattering_per_m = c * DEFAULT_SCATTERING_ALBEDO;
        water.phase_g = DEFAULT_PHASE_G;
        water
    };
    if let Some(c) = w.attenuation_per_m {
        finite(src, &["water", "attenuation_per_m"], c)?;
        if w.preset.is_some() && water.attenuation_per_m > 0.0 {
            water.scattering_per_m *= c / water.attenuation_per_m;
        }
        water.attenuation_per_m = c;
    }
    if let Some(b) = w.scattering_per_m {
        water.scattering_per_m = finite(src, &["water", "scattering_per_m"], b)?;
    }
    if let Some(g) = w.phase_g {
        water.phase_g = finite(src, &["water", "phase_g"], g)?;
    }
    // Multiple scattering is on unless the file turns it off (docs/turbid-water.md).
    water.multiple_scattering = w.multiple_scattering.unwrap_or(true);
    water
        .validate()
        .map_err(|e| src.error_at(&["water"], e.to_string()))?;
    Ok(water)
}
