//! World files: which vehicles (each from a vehicle file, resolved relative to the world file),
//! where they start, what they are commanded to do open loop, the water current, docking
//! stations and the simulation settings. The closed-loop issue extends this schema (controllers,
//! cameras, goals); unknown keys are refused, so extensions are explicit.
//!
//! ```toml
//! [simulation]
//! duration_s = 120.0
//! physics_rate_hz = 100.0      # default 100
//! substeps = 1                 # default 1
//! seed = 1                     # default 0 (recorded; open-loop runs draw no random numbers)
//! record_interval_s = 0.1      # default 0.1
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
//! velocity = [0.0, 0.0, 0.0]   # body frame u, v, w (m/s)
//! angular_velocity_deg_s = [0.0, 0.0, 0.0]   # body frame p, q, r
//! trim_neutral = false         # set buoyancy = weight (a trimmed vehicle)
//! [vehicles.commands]          # open loop, held from t = 0
//! thrusters_rpm = { propeller = 1500.0 }
//! fins_deg = { rudder = 10.0 } # a fin name or a fin group
//! [[vehicles.commands.steps]]  # later changes, in time order
//! t = 20.0
//! fins_deg = { rudder = -10.0 }
//!
//! [[docking_stations]]         # optional
//! name = "dock"
//! position = [10.0, 0.0, 20.0]
//! yaw_deg = 180.0              # station +x = out of the mouth
//! hull_diameter = 0.191        # size the funnel for this hull (or give the radii)
//!
//! [goal]                       # optional: what `success` means for an open-loop run
//! steady_speed_mps = 1.51      # mean speed over the last `steady_window_s`
//! speed_tolerance = 0.03       # fraction
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
use serde::Deserialize;
use shoal_hydro::{ActuatorCommand, Current};

use crate::diag::{SchemaError, SourceFile, finite};
use crate::vehicle::{RPM, VehicleFile, load_vehicle};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorld {
    #[serde(default)]
    description: Option<String>,
    simulation: RawSimulation,
    current: Option<RawCurrent>,
    #[serde(default)]
    vehicles: Vec<RawVehicleEntry>,
    #[serde(default)]
    docking_stations: Vec<RawStation>,
    goal: Option<RawGoal>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSimulation {
    duration_s: f64,
    physics_rate_hz: Option<f64>,
    substeps: Option<u32>,
    #[serde(default)]
    seed: u64,
    record_interval_s: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCurrent {
    velocity: Option<[f64; 3]>,
    profile: Option<Vec<RawProfileSample>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProfileSample {
    depth: f64,
    velocity: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVehicleEntry {
    name: String,
    file: String,
    position: [f64; 3],
    #[serde(default)]
    roll_deg: f64,
    #[serde(default)]
    pitch_deg: f64,
    #[serde(default)]
    yaw_deg: f64,
    #[serde(default)]
    velocity: [f64; 3],
    #[serde(default)]
    angular_velocity_deg_s: [f64; 3],
    #[serde(default)]
    trim_neutral: bool,
    #[serde(default)]
    commands: RawCommands,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCommands {
    #[serde(default)]
    thrusters_rpm: BTreeMap<String, f64>,
    #[serde(default)]
    fins_deg: BTreeMap<String, f64>,
    #[serde(default)]
    steps: Vec<RawStep>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStep {
    t: f64,
    #[serde(default)]
    thrusters_rpm: BTreeMap<String, f64>,
    #[serde(default)]
    fins_deg: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStation {
    name: String,
    position: [f64; 3],
    #[serde(default)]
    roll_deg: f64,
    #[serde(default)]
    pitch_deg: f64,
    #[serde(default)]
    yaw_deg: f64,
    hull_diameter: Option<f64>,
    mouth_radius: Option<f64>,
    throat_radius: Option<f64>,
    funnel_length: Option<f64>,
    cradle_length: Option<f64>,
    capture_speed_mps: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGoal {
    steady_speed_mps: Option<f64>,
    speed_tolerance: Option<f64>,
    steady_window_s: Option<f64>,
}

/// Simulation settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    pub duration_s: f64,
    pub physics_rate_hz: f64,
    pub substeps: u32,
    pub seed: u64,
    pub record_interval_s: f64,
}

/// An open-loop command schedule: the command in force from time `t` on.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandSchedule {
    /// `(t, command)` in increasing time; the first entry is at t = 0.
    pub entries: Vec<(f64, ActuatorCommand)>,
}

impl CommandSchedule {
    /// The command in force at time `t` (an empty command if the schedule is empty, which the
    /// dynamics then refuses as not matching the vehicle).
    #[must_use]
    pub fn at(&self, t: f64) -> &ActuatorCommand {
        static EMPTY: ActuatorCommand = ActuatorCommand {
            thruster_rates: Vec::new(),
            fin_angles: Vec::new(),
        };
        let Some(first) = self.entries.first() else {
            return &EMPTY;
        };
        let mut current = &first.1;
        for (start, cmd) in &self.entries {
            if *start <= t + 1e-12 {
                current = cmd;
            } else {
                break;
            }
        }
        current
    }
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
    /// Initial body velocity.
    pub nu: Vector6<f64>,
    pub commands: CommandSchedule,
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
}

/// What success means for an open-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    pub steady_speed_mps: Option<f64>,
    pub speed_tolerance: f64,
    pub steady_window_s: f64,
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

fn finite3(src: &SourceFile, path: &[&str], v: &[f64; 3]) -> Result<Vector3<f64>, SchemaError> {
    for x in v {
        finite(src, path, *x)?;
    }
    Ok(Vector3::from(*v))
}

/// Parse and validate a world held in memory (vehicle files are read relative to its path).
pub fn parse_world(src: &SourceFile) -> Result<World, SchemaError> {
    let raw: RawWorld = src.parse()?;
    let s = &raw.simulation;
    finite(src, &["simulation", "duration_s"], s.duration_s)?;
    if s.duration_s <= 0.0 {
        return Err(src.error_at(&["simulation", "duration_s"], "must be positive (s)"));
    }
    let rate = s.physics_rate_hz.unwrap_or(100.0);
    finite(src, &["simulation", "physics_rate_hz"], rate)?;
    if rate <= 0.0 {
        return Err(src.error_at(&["simulation", "physics_rate_hz"], "must be positive (Hz)"));
    }
    let substeps = s.substeps.unwrap_or(1);
    if substeps == 0 {
        return Err(src.error_at(&["simulation", "substeps"], "must be at least 1"));
    }
    let record = s.record_interval_s.unwrap_or(0.1);
    finite(src, &["simulation", "record_interval_s"], record)?;
    if record < 1.0 / rate - 1e-12 {
        return Err(src.error_at(
            &["simulation", "record_interval_s"],
            format!("must be at least one physics step ({} s)", 1.0 / rate),
        ));
    }
    let simulation = Simulation {
        duration_s: s.duration_s,
        physics_rate_hz: rate,
        substeps,
        seed: s.seed,
        record_interval_s: record,
    };
    // Current.
    let current = match &raw.current {
        None => Current::None,
        Some(RawCurrent {
            velocity: Some(v),
            profile: None,
        }) => Current::Constant(finite3(src, &["current", "velocity"], v)?),
        Some(RawCurrent {
            velocity: None,
            profile: Some(samples),
        }) => {
            if samples.is_empty() {
                return Err(src.error_at(&["current", "profile"], "give at least one sample"));
            }
            let mut out = Vec::with_capacity(samples.len());
            for (i, p) in samples.iter().enumerate() {
                let idx = i.to_string();
                finite(src, &["current", "profile", &idx, "depth"], p.depth)?;
                let v = finite3(src, &["current", "profile", &idx, "velocity"], &p.velocity)?;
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
    };
    // Vehicles.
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
        if v.name.is_empty() || v.name.contains(',') || v.name.contains('"') {
            return Err(src.error_at(
                &["vehicles", &idx, "name"],
                "must be non-empty, without commas or quotes",
            ));
        }
        let file = base.join(&v.file);
        if !file.is_file() {
            return Err(src.error_at(
                &["vehicles", &idx, "file"],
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
        let position = finite3(src, &["vehicles", &idx, "position"], &v.position)?;
        for (k, x) in [
            ("roll_deg", v.roll_deg),
            ("pitch_deg", v.pitch_deg),
            ("yaw_deg", v.yaw_deg),
        ] {
            finite(src, &["vehicles", &idx, k], x)?;
        }
        let lin = finite3(src, &["vehicles", &idx, "velocity"], &v.velocity)?;
        let ang = finite3(
            src,
            &["vehicles", &idx, "angular_velocity_deg_s"],
            &v.angular_velocity_deg_s,
        )?
        .map(f64::to_radians);
        let world_from_body = Isometry3::from_parts(
            Translation3::from(position),
            euler(v.roll_deg, v.pitch_deg, v.yaw_deg),
        );
        let nu = shoal_hydro::join(&lin, &ang);
        let commands = schedule(src, &idx, &vehicle, &v.commands)?;
        vehicles.push(WorldVehicle {
            name: v.name.clone(),
            file,
            vehicle,
            world_from_body,
            nu,
            commands,
        });
    }
    if vehicles.is_empty() {
        return Err(src.error_at(
            &["vehicles"],
            "the world has no vehicles; add a [[vehicles]] table",
        ));
    }
    // Stations.
    let mut stations = Vec::new();
    for (i, st) in raw.docking_stations.iter().enumerate() {
        let idx = i.to_string();
        let position = finite3(src, &["docking_stations", &idx, "position"], &st.position)?;
        for (k, x) in [
            ("roll_deg", st.roll_deg),
            ("pitch_deg", st.pitch_deg),
            ("yaw_deg", st.yaw_deg),
        ] {
            finite(src, &["docking_stations", &idx, k], x)?;
        }
        let hull_diameter = st
            .hull_diameter
            .unwrap_or_else(|| vehicles[0].vehicle.hull.diameter);
        for (k, x) in [
            ("hull_diameter", Some(hull_diameter)),
            ("mouth_radius", st.mouth_radius),
            ("throat_radius", st.throat_radius),
            ("funnel_length", st.funnel_length),
            ("cradle_length", st.cradle_length),
            ("capture_speed_mps", st.capture_speed_mps),
        ] {
            if let Some(x) = x {
                finite(src, &["docking_stations", &idx, k], x)?;
                if x <= 0.0 {
                    return Err(src.error_at(&["docking_stations", &idx, k], "must be positive"));
                }
            }
        }
        stations.push(WorldStation {
            name: st.name.clone(),
            world_from_station: Isometry3::from_parts(
                Translation3::from(position),
                euler(st.roll_deg, st.pitch_deg, st.yaw_deg),
            ),
            hull_diameter,
            mouth_radius: st.mouth_radius,
            throat_radius: st.throat_radius,
            funnel_length: st.funnel_length,
            cradle_length: st.cradle_length,
            capture_speed_mps: st.capture_speed_mps,
        });
    }
    let goal = match &raw.goal {
        None => None,
        Some(g) => {
            if let Some(v) = g.steady_speed_mps {
                finite(src, &["goal", "steady_speed_mps"], v)?;
            }
            let tol = g.speed_tolerance.unwrap_or(0.03);
            finite(src, &["goal", "speed_tolerance"], tol)?;
            if tol <= 0.0 {
                return Err(src.error_at(
                    &["goal", "speed_tolerance"],
                    "must be positive (a fraction)",
                ));
            }
            let window = g.steady_window_s.unwrap_or(30.0);
            finite(src, &["goal", "steady_window_s"], window)?;
            if window <= 0.0 || window > simulation.duration_s {
                return Err(src.error_at(
                    &["goal", "steady_window_s"],
                    "must be positive and at most the duration",
                ));
            }
            Some(Goal {
                steady_speed_mps: g.steady_speed_mps,
                speed_tolerance: tol,
                steady_window_s: window,
            })
        }
    };
    Ok(World {
        path: src.path.clone(),
        description: raw.description,
        simulation,
        current,
        vehicles,
        stations,
        goal,
    })
}

fn apply(
    src: &SourceFile,
    path: &[&str],
    vehicle: &VehicleFile,
    cmd: &mut ActuatorCommand,
    thrusters_rpm: &BTreeMap<String, f64>,
    fins_deg: &BTreeMap<String, f64>,
) -> Result<(), SchemaError> {
    for (name, rpm) in thrusters_rpm {
        let mut p: Vec<&str> = path.to_vec();
        p.extend(["thrusters_rpm", name.as_str()]);
        finite(src, &p, *rpm)?;
        let Some(i) = vehicle.thruster_index(name) else {
            return Err(src.error_at(
                &p,
                format!(
                    "no thruster `{name}` in {}; it has {:?}",
                    vehicle.name, vehicle.thruster_names
                ),
            ));
        };
        cmd.thruster_rates[i] = rpm * RPM;
    }
    for (name, deg) in fins_deg {
        let mut p: Vec<&str> = path.to_vec();
        p.extend(["fins_deg", name.as_str()]);
        finite(src, &p, *deg)?;
        let idx = vehicle.fins_matching(name);
        if idx.is_empty() {
            let names: Vec<&str> = vehicle.fin_names.iter().map(|(n, _)| n.as_str()).collect();
            return Err(src.error_at(
                &p,
                format!(
                    "no fin or fin group `{name}` in {}; fins are {names:?}",
                    vehicle.name
                ),
            ));
        }
        for i in idx {
            cmd.fin_angles[i] = deg.to_radians();
        }
    }
    Ok(())
}

fn schedule(
    src: &SourceFile,
    idx: &str,
    vehicle: &VehicleFile,
    raw: &RawCommands,
) -> Result<CommandSchedule, SchemaError> {
    let mut cmd = ActuatorCommand {
        thruster_rates: vec![0.0; vehicle.params.thrusters.len()],
        fin_angles: vec![0.0; vehicle.params.fins.len()],
    };
    apply(
        src,
        &["vehicles", idx, "commands"],
        vehicle,
        &mut cmd,
        &raw.thrusters_rpm,
        &raw.fins_deg,
    )?;
    let mut entries = vec![(0.0, cmd.clone())];
    let mut last_t = 0.0;
    for (j, step) in raw.steps.iter().enumerate() {
        let jdx = j.to_string();
        let path = ["vehicles", idx, "commands", "steps", jdx.as_str()];
        let mut tp: Vec<&str> = path.to_vec();
        tp.push("t");
        finite(src, &tp, step.t)?;
        if step.t < last_t {
            return Err(src.error_at(&tp, "steps must be in increasing time from t = 0"));
        }
        last_t = step.t;
        apply(
            src,
            &path,
            vehicle,
            &mut cmd,
            &step.thrusters_rpm,
            &step.fins_deg,
        )?;
        entries.push((step.t, cmd.clone()));
    }
    Ok(CommandSchedule { entries })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world_dir() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/validation")
    }

    const W: &str = r#"
[simulation]
duration_s = 10.0
[[vehicles]]
name = "remus"
file = "../vehicles/remus100.toml"
position = [0.0, 0.0, 20.0]
yaw_deg = 90.0
[vehicles.commands]
thrusters_rpm = { propeller = 1500.0 }
fins_deg = { rudder = 5.0 }
[[vehicles.commands.steps]]
t = 5.0
fins_deg = { rudder = -5.0 }
"#;

    fn parse(text: &str) -> Result<World, SchemaError> {
        parse_world(&SourceFile::from_text(world_dir().join("t.toml"), text))
    }

    #[test]
    fn world_loads_and_schedules() {
        let w = parse(W).unwrap();
        let v = &w.vehicles[0];
        assert_eq!(v.vehicle.name, "REMUS 100");
        assert!((v.commands.at(0.0).thruster_rates[0] - 1500.0 * RPM).abs() < 1e-12);
        assert!((v.commands.at(1.0).fin_angles[0] - 5.0_f64.to_radians()).abs() < 1e-12);
        assert!(
            (v.commands.at(1.0).fin_angles[1] - 5.0_f64.to_radians()).abs() < 1e-12,
            "group"
        );
        assert!((v.commands.at(6.0).fin_angles[0] + 5.0_f64.to_radians()).abs() < 1e-12);
        assert!(
            v.commands.at(6.0).fin_angles[2].abs() < 1e-15,
            "stern planes untouched"
        );
        let (_, _, yaw) = v.world_from_body.rotation.euler_angles();
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn bad_worlds_name_the_key() {
        let e = parse(&W.replace("rudder = 5.0", "rudderr = 5.0"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`vehicles[0].commands.fins_deg.rudderr`") && e.contains("no fin"),
            "{e}"
        );
        let e = parse(&W.replace("remus100.toml", "nope.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(":6: `vehicles[0].file`"), "{e}");
        let e = parse(&W.replace("duration_s = 10.0", "duration_s = -1.0"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(":3: `simulation.duration_s`"), "{e}");
        let e = parse(&W.replace("t = 5.0", "t = inf"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`vehicles[0].commands.steps[0].t`"), "{e}");
    }

    #[test]
    fn shipped_vehicle_files_load() {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/vehicles");
        for f in ["remus100.toml", "lauv.toml", "bluerov2_heavy.toml"] {
            let v = load_vehicle(&dir.join(f)).unwrap_or_else(|e| panic!("{e}"));
            assert!(!v.name.is_empty());
        }
        let b = load_vehicle(&dir.join("bluerov2_heavy.toml")).unwrap();
        assert_eq!(b.params.thrusters.len(), 8);
    }
}
