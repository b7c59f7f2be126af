//! Every bound of `shoal_world::bounds`, one case each: a shipped world, vehicle or frame file
//! with one value pushed past its limit must be refused with `file:line: key: message`, the line
//! being the one the offending key is written on (or its table's), and the message naming the
//! limit. And the limits are not below what the shipped files use: those still load.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use shoal_world::SourceFile;
use shoal_world::frame::parse_frame;
use shoal_world::vehicle::parse_vehicle;
use shoal_world::world::parse_world;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[derive(Clone, Copy)]
enum Kind {
    World,
    Vehicle,
    Frame,
}

struct Case {
    /// File under the repository root the case starts from.
    base: &'static str,
    kind: Kind,
    /// `(from, to)`: replace the first `from` (which must be in the file) by `to`.
    edits: Vec<(&'static str, String)>,
    /// The dotted key the error must name.
    key: &'static str,
    /// A part of the message.
    message: &'static str,
}

fn case(
    base: &'static str,
    kind: Kind,
    edits: &[(&'static str, &str)],
    key: &'static str,
    message: &'static str,
) -> Case {
    Case {
        base,
        kind,
        edits: edits.iter().map(|(a, b)| (*a, (*b).to_string())).collect(),
        key,
        message,
    }
}

const DOCK: &str = "worlds/docking.toml";
const LINE3: &str = "worlds/formation_line3.toml";
const DIAMOND: &str = "worlds/formation_diamond4.toml";
const DEGRADED: &str = "worlds/degraded.toml";
const REMUS: &str = "worlds/vehicles/remus100.toml";
const FRAME: &str = "examples/frames/paper_10m.toml";
const DOCK_CAM: &str = "camera = { fx = 1400.0, fy = 1400.0 }";
const DOCK_LIGHTS: &str = "lights = { preset = \"paper\", wavelength_nm = 450.0, side_m = 0.72";

fn dock_cam(extra: &str) -> String {
    format!("camera = {{ fx = 1400.0, fy = 1400.0, {extra} }}")
}

fn repeat(n: usize, f: impl Fn(usize) -> String) -> String {
    (0..n).map(f).collect()
}

fn load(kind: Kind, path: &Path, text: String) -> Result<(), String> {
    let src = SourceFile::from_text(path, text);
    match kind {
        Kind::World => parse_world(&src).map(|_| ()),
        Kind::Vehicle => parse_vehicle(&src).map(|_| ()),
        Kind::Frame => parse_frame(&src).map(|_| ()),
    }
    .map_err(|e| e.to_string())
}

fn cases() -> Vec<Case> {
    use Kind::{Frame, Vehicle, World};
    let mut out = vec![
        // [simulation]
        case(
            DOCK,
            World,
            &[("duration_s = 40.0", "duration_s = 1e6")],
            "simulation.duration_s",
            "limit of 86400",
        ),
        case(
            DOCK,
            World,
            &[(
                "physics_rate_hz = 100.0",
                "physics_rate_hz = 18446744073709551615",
            )],
            "simulation.physics_rate_hz",
            "outside 1 … 10000",
        ),
        case(
            DOCK,
            World,
            &[("physics_rate_hz = 100.0", "physics_rate_hz = 0.5")],
            "simulation.physics_rate_hz",
            "outside",
        ),
        case(
            DOCK,
            World,
            &[("seed = 1", "seed = 1\nsubsteps = 101")],
            "simulation.substeps",
            "outside 1 … 100",
        ),
        case(
            DOCK,
            World,
            &[
                ("duration_s = 40.0", "duration_s = 86400.0"),
                (
                    "physics_rate_hz = 100.0",
                    "physics_rate_hz = 10000.0\nsubsteps = 100",
                ),
                ("record_interval_s = 0.1", "record_interval_s = 10.0"),
            ],
            "simulation.duration_s",
            "physics substeps",
        ),
        case(
            DOCK,
            World,
            &[
                ("duration_s = 40.0", "duration_s = 86400.0"),
                ("physics_rate_hz = 100.0", "physics_rate_hz = 1000.0"),
                ("record_interval_s = 0.1", "record_interval_s = 0.001"),
            ],
            "simulation.record_interval_s",
            "rows per vehicle",
        ),
        // cameras in a world
        case(
            DOCK,
            World,
            &[(DOCK_CAM, &dock_cam("width = 4000000000"))],
            "vehicles[0].camera.width",
            "limit of 8192",
        ),
        case(
            DOCK,
            World,
            &[(DOCK_CAM, &dock_cam("height = 0"))],
            "vehicles[0].camera.height",
            "zero",
        ),
        case(
            DOCK,
            World,
            &[(
                DOCK_CAM,
                &dock_cam("width = 8192, height = 8192, cx = 4096.0, cy = 4096.0"),
            )],
            "vehicles[0].camera",
            "px per image",
        ),
        case(
            DOCK,
            World,
            &[(DOCK_CAM, &dock_cam("rate_hz = 0.001"))],
            "vehicles[0].camera.rate_hz",
            "outside 0.01",
        ),
        case(
            DOCK,
            World,
            &[(DOCK_CAM, &dock_cam("latency_s = 100.0"))],
            "vehicles[0].camera.latency_s",
            "outside 0 … 10",
        ),
        case(
            DOCK,
            World,
            &[("fx = 1400.0", "fx = 1e9")],
            "vehicles[0].camera.fx",
            "limit",
        ),
        // lights in a world
        case(
            DOCK,
            World,
            &[(
                DOCK_LIGHTS,
                "lights = { preset = \"paper\", wavelength_nm = 450.0, side_m = 100.0",
            )],
            "docking_stations[0].lights.side_m",
            "limit of 10",
        ),
        case(
            DOCK,
            World,
            &[(
                DOCK_LIGHTS,
                "lights = { preset = \"paper\", wavelength_nm = 450.0, power_w = 1e6, side_m = 0.72",
            )],
            "docking_stations[0].lights.power_w",
            "outside 0 … 100",
        ),
        case(
            DOCK,
            World,
            &[(
                DOCK_LIGHTS,
                "lights = { preset = \"paper\", wavelength_nm = 450.0, divergence_mrad = 1e5, side_m = 0.72",
            )],
            "docking_stations[0].lights.divergence_mrad",
            "outside 0 … 1000",
        ),
        case(
            DOCK,
            World,
            &[(
                "position = [1.1015, 0.0, 0.0]",
                "position = [1e6, 0.0, 0.0]",
            )],
            "docking_stations[0].lights.position",
            "limit",
        ),
        // vehicles, stations and their states
        case(
            DOCK,
            World,
            &[(
                "position = [-11.7125, 1.0, 20.0]",
                "position = [-11.7125, 1e9, 20.0]",
            )],
            "vehicles[0].position",
            "limit of ±1000000",
        ),
        case(
            DOCK,
            World,
            &[("velocity = [1.0, 0.0, 0.0]", "velocity = [1e3, 0.0, 0.0]")],
            "vehicles[0].velocity",
            "limit of ±50",
        ),
        case(
            DOCK,
            World,
            &[(
                "yaw_deg = -20.0",
                "yaw_deg = -20.0\nangular_velocity_deg_s = [0.0, 0.0, 1e5]",
            )],
            "vehicles[0].angular_velocity_deg_s",
            "limit",
        ),
        case(
            DOCK,
            World,
            &[(
                "[vehicles.commands]",
                "[vehicles.navigation.ahrs]\nheading_sigma_deg = 1e3\n[vehicles.commands]",
            )],
            "vehicles[0].navigation.ahrs.heading_sigma_deg",
            "beyond the limit of 180",
        ),
        case(
            DOCK,
            World,
            &[("propeller = 1000.0", "propeller = 1e9")],
            "vehicles[0].commands.thrusters_rpm.propeller",
            "outside",
        ),
        case(
            DOCK,
            World,
            &[(
                "hull_diameter = 0.191",
                "hull_diameter = 0.191\nmouth_radius = 1e4",
            )],
            "docking_stations[0].mouth_radius",
            "limit of 100",
        ),
        case(
            DOCK,
            World,
            &[(
                "hull_diameter = 0.191",
                "hull_diameter = 0.191\ncapture_speed_mps = 1e3",
            )],
            "docking_stations[0].capture_speed_mps",
            "limit of 50",
        ),
        // [monte_carlo]
        case(
            DOCK,
            World,
            &[(
                "position_m = [0.5, 0.25, 0.2]",
                "position_m = [1e4, 0.25, 0.2]",
            )],
            "monte_carlo.vehicles[0].position_m",
            "at most 1000",
        ),
        case(
            DOCK,
            World,
            &[("surge_mps = 0.1", "surge_mps = 100.0")],
            "monte_carlo.vehicles[0].surge_mps",
            "at most 50",
        ),
        case(
            LINE3,
            World,
            &[("speed_mps = [0.15, 0.25]", "speed_mps = [0.15, 1e3]")],
            "monte_carlo.current.speed_mps",
            "limit of 50",
        ),
        // missions and formations
        case(
            LINE3,
            World,
            &[("legs = 2", "legs = 1000000000000")],
            "vehicles[0].mission.lawnmower.legs",
            "limit of 10000",
        ),
        case(
            LINE3,
            World,
            &[("leg_length_m = 100.0", "leg_length_m = 1e9")],
            "vehicles[0].mission.lawnmower.leg_length_m",
            "limit of 100000",
        ),
        case(
            LINE3,
            World,
            &[("spacing_m = 30.0", "spacing_m = 1e9")],
            "vehicles[0].mission.lawnmower.spacing_m",
            "limit",
        ),
        case(
            LINE3,
            World,
            &[(
                "end = \"continue\"",
                "end = \"continue\"\nlookahead_m = 1e9",
            )],
            "vehicles[0].mission.lookahead_m",
            "limit",
        ),
        case(
            LINE3,
            World,
            &[(
                "end = \"continue\"",
                "end = \"continue\"\nmax_heading_rate_deg_s = 1e4",
            )],
            "vehicles[0].mission.max_heading_rate_deg_s",
            "limit of 360",
        ),
        case(
            LINE3,
            World,
            &[("range_m = 5.0", "range_m = 1e9")],
            "vehicles[1].follow[0].range_m",
            "limit",
        ),
        case(
            DIAMOND,
            World,
            &[("follow_lookahead_m = 15.0", "follow_lookahead_m = 1e9")],
            "vehicles[3].follow_lookahead_m",
            "limit",
        ),
        case(
            DIAMOND,
            World,
            &[("across_m = -3.0", "across_m = -1e9")],
            "vehicles[1].follow[0].across_m",
            "outside",
        ),
    ];
    // Counts: lists one entry too long.
    let vehicles = repeat(65, |i| {
        format!(
            "[[vehicles]]\nname = \"v{i}\"\nfile = \"vehicles/remus100.toml\"\nposition = [0.0, {i}.0, 20.0]\n"
        )
    });
    let stations = repeat(17, |i| {
        format!("[[docking_stations]]\nname = \"s{i}\"\nposition = [0.0, {i}.0, 20.0]\n")
    });
    let steps = repeat(100_001, |i| {
        format!("[[vehicles.commands.steps]]\nt = {i}.0\n")
    });
    let waypoints = {
        let mut w = String::from("waypoints = [");
        for i in 0..100_001 {
            write!(w, "[{i}.0, 0.0, 20.0],").unwrap();
        }
        w.push(']');
        w
    };
    let occlusions = repeat(100_001, |_| {
        "[[disturbances.occlusions]]\nstart_s = 1.0\nend_s = 2.0\n".to_string()
    });
    let follows = repeat(9, |_| {
        "[[vehicles.follow]]\ntarget = \"leader\"\nrange_m = 5.0\n".to_string()
    });
    let lasers17 = repeat(17, |i| {
        format!(
            "[[docking_stations.lights.lasers]]\norigin = [0.0, {i}.0e-2, 0.0]\ndirection = [1.0, 0.0, 0.0]\n"
        )
    });
    let profile = repeat(100_001, |i| {
        format!("[[current.profile]]\ndepth = {i}.0\nvelocity = [0.1, 0.0, 0.0]\n")
    });
    out.extend([
        Case {
            base: DOCK,
            kind: World,
            edits: vec![("[[vehicles]]", format!("{vehicles}[[vehicles]]"))],
            key: "vehicles",
            message: "at most 64",
        },
        Case {
            base: DOCK,
            kind: World,
            edits: vec![("[[docking_stations]]", format!("{stations}[[docking_stations]]"))],
            key: "docking_stations",
            message: "at most 16",
        },
        Case {
            base: DOCK,
            kind: World,
            edits: vec![("[monte_carlo]", format!("{steps}\n[monte_carlo]"))],
            key: "vehicles[0].commands.steps",
            message: "at most 100000",
        },
        Case {
            base: DIAMOND,
            kind: World,
            edits: vec![(
                "waypoints = [[0.0, 0.0, 20.0], [40.0, 0.0, 20.0], [40.5, 1.0, 20.0], [400.0, 1.0, 20.0]]",
                waypoints,
            )],
            key: "vehicles[0].mission.waypoints",
            message: "at most 100000",
        },
        Case {
            base: DEGRADED,
            kind: World,
            edits: vec![("[disturbances.water_change]", format!("{occlusions}[disturbances.water_change]"))],
            key: "disturbances.occlusions",
            message: "at most 100000",
        },
        Case {
            base: LINE3,
            kind: World,
            edits: vec![(
                "[[vehicles.follow]]\ntarget = \"leader\"\nrange_m = 5.0\nbearing_deg = 180.0\n",
                follows,
            )],
            key: "vehicles[1].follow",
            message: "at most 8",
        },
        Case {
            base: DOCK,
            kind: World,
            edits: vec![(
                "lights = { preset = \"paper\", wavelength_nm = 450.0, side_m = 0.72, position = [1.1015, 0.0, 0.0] }",
                format!("[docking_stations.lights]\nwavelength_nm = 450.0\nposition = [1.1015, 0.0, 0.0]\n{lasers17}"),
            )],
            key: "docking_stations[0].lights.lasers",
            message: "at most 16",
        },
        Case {
            base: LINE3,
            kind: World,
            edits: vec![("[current]\nvelocity = [0.0, 0.2, 0.0]\n", profile)],
            key: "current.profile",
            message: "at most 100000",
        },
    ]);
    // Vehicle files.
    let thrusters = repeat(65, |i| {
        format!(
            "[[thrusters]]\nname = \"t{i}\"\nposition = [0.0, 0.0, 0.0]\ndirection = [1.0, 0.0, 0.0]\nthrust_coeff = 1e-4\nmax_rpm = 1000.0\n"
        )
    });
    let fins = repeat(65, |i| {
        format!(
            "[[fins]]\nname = \"f{i}\"\nposition = [0.0, 0.0, 0.0]\nspan_axis = [0.0, 0.0, 1.0]\narea = 0.001\nlift_slope = 1.0\n"
        )
    });
    out.extend([
        case(
            REMUS,
            Vehicle,
            &[("length = 1.33", "length = 1e3")],
            "hull.length",
            "limit of 100",
        ),
        case(
            REMUS,
            Vehicle,
            &[("diameter = 0.191", "diameter = 200.0")],
            "hull.diameter",
            "limit of 100",
        ),
        case(
            REMUS,
            Vehicle,
            &[("mass = 30.5", "mass = 1e9")],
            "rigid_body.mass",
            "limit",
        ),
        case(
            REMUS,
            Vehicle,
            &[("max_rpm = 1700.0", "max_rpm = 1e9")],
            "thrusters[0].max_rpm",
            "limit of 100000",
        ),
        case(
            REMUS,
            Vehicle,
            &[("time_constant_s = 0.2", "time_constant_s = 1e4")],
            "thrusters[0].time_constant_s",
            "outside 0 … 100",
        ),
        case(
            REMUS,
            Vehicle,
            &[("width = 1920", "width = 4000000000")],
            "camera.width",
            "limit of 8192",
        ),
        case(
            REMUS,
            Vehicle,
            &[("rate_hz = 10.0", "rate_hz = 1e9")],
            "camera.rate_hz",
            "outside",
        ),
        case(
            REMUS,
            Vehicle,
            &[("preset = \"paper\"", "preset = \"paper\"\nside_m = 1e3")],
            "lights.side_m",
            "limit of 10",
        ),
        Case {
            base: REMUS,
            kind: Vehicle,
            edits: vec![("[[thrusters]]", format!("{thrusters}[[thrusters]]"))],
            key: "thrusters",
            message: "at most 64",
        },
        Case {
            base: REMUS,
            kind: Vehicle,
            edits: vec![("[[fins]]", format!("{fins}[[fins]]"))],
            key: "fins",
            message: "at most 64",
        },
    ]);
    // Frame files.
    let lasers = repeat(14, |i| {
        format!("[[pattern.lasers]]\norigin = [0.0, {i}.0e-2, 0.0]\ndirection = [1.0, 0.0, 0.0]\n")
    });
    let others = repeat(65, |_| {
        "[[others]]\n[others.pattern]\nwavelength_nm = 520.0\n[[others.pattern.lasers]]\norigin = [0.0, 0.0, 0.0]\ndirection = [1.0, 0.0, 0.0]\n[[others.pattern.lasers]]\norigin = [0.0, 0.1, 0.0]\ndirection = [1.0, 0.0, 0.0]\n[others.pose]\nrotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\ntranslation = [0.0, 0.0, 8.0]\n".to_string()
    });
    let hull = "[[hulls]]\nsemi_length_m = 0.665\nradius_m = 0.0955\nrotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\ntranslation = [0.0, 0.0, 10.5]\n";
    out.extend([
        case(
            FRAME,
            Frame,
            &[("width = 1920", "width = 4000000000")],
            "camera.width",
            "limit of 8192",
        ),
        case(
            FRAME,
            Frame,
            &[
                ("width = 1920", "width = 8192"),
                ("height = 1080", "height = 8192"),
            ],
            "camera",
            "px per image",
        ),
        case(
            FRAME,
            Frame,
            &[("power_w = 0.05", "power_w = 1e6")],
            "pattern.lasers[0].power_w",
            "limit of 100",
        ),
        case(
            FRAME,
            Frame,
            &[("power_w = 0.05", "power_w = 0.05\ndivergence_mrad = 1e5")],
            "pattern.lasers[0].divergence_mrad",
            "limit of 1000",
        ),
        case(
            FRAME,
            Frame,
            &[("power_w = 0.05", "power_w = 0.05\nwaist_radius_mm = 1e5")],
            "pattern.lasers[0].waist_radius_mm",
            "outside (0, 1000]",
        ),
        case(
            FRAME,
            Frame,
            &[("defocus_sigma_px = 0.6", "defocus_sigma_px = 1e9")],
            "sensor.defocus_sigma_px",
            "outside 0 … 100",
        ),
        Case {
            base: FRAME,
            kind: Frame,
            edits: vec![("[water]", format!("{lasers}\n[water]"))],
            key: "pattern.lasers",
            message: "at most 16",
        },
    ]);
    let others_case = Case {
        base: FRAME,
        kind: Frame,
        edits: vec![],
        key: "others",
        message: "at most 64",
    };
    let hulls_case = Case {
        base: FRAME,
        kind: Frame,
        edits: vec![],
        key: "hulls",
        message: "at most 64",
    };
    let radius_case = Case {
        base: FRAME,
        kind: Frame,
        edits: vec![],
        key: "hulls[0].radius_m",
        message: "limit of 100",
    };
    // Appended at the end of the frame file (the edits replace nothing; see `appended`).
    out.push(appended(others_case, others));
    out.push(appended(hulls_case, repeat(65, |_| hull.to_string())));
    out.push(appended(
        radius_case,
        hull.replace("radius_m = 0.0955", "radius_m = 1e3"),
    ));
    out
}

/// A case whose file is the base with `extra` appended.
fn appended(mut c: Case, extra: String) -> Case {
    c.edits = vec![("\u{0}APPEND", extra)];
    c
}

#[test]
fn every_bound_is_located() {
    let cases = cases();
    assert!(cases.len() > 50, "{} cases", cases.len());
    for c in &cases {
        let path = root().join(c.base);
        let mut text = std::fs::read_to_string(&path).unwrap();
        for (from, to) in &c.edits {
            if *from == "\u{0}APPEND" {
                text.push('\n');
                text.push_str(to);
                continue;
            }
            assert!(text.contains(from), "{} has no `{from}`", c.base);
            text = text.replacen(from, to, 1);
        }
        let err = load(c.kind, &path, text.clone())
            .expect_err(&format!("{} with {:?}… loaded", c.base, c.key));
        let prefix = format!("{}:", path.display());
        assert!(err.starts_with(&prefix), "not located in the file: {err}");
        let line: usize = err[prefix.len()..]
            .split(':')
            .next()
            .and_then(|l| l.parse().ok())
            .unwrap_or_else(|| panic!("no line in {err}"));
        assert!(line >= 1 && line <= text.lines().count(), "{err}");
        assert!(
            err.contains(&format!(": `{}`: ", c.key)),
            "wanted key `{}`: {err}",
            c.key
        );
        assert!(err.contains(c.message), "wanted `{}`: {err}", c.message);
        assert!(!err.contains('\n'), "not one line: {err}");
    }
}

/// The shipped files are inside every limit.
#[test]
fn shipped_files_are_within_the_bounds() {
    // Every world shipped, found by listing the folders (a new world is covered without an edit).
    let mut worlds = Vec::new();
    for dir in ["worlds", "worlds/validation"] {
        for entry in std::fs::read_dir(root().join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                worlds.push(path);
            }
        }
    }
    assert!(worlds.len() >= 10, "{worlds:?}");
    for path in worlds {
        let text = std::fs::read_to_string(&path).unwrap();
        load(Kind::World, &path, text).unwrap_or_else(|e| panic!("{e}"));
    }
    for f in [
        "paper_10m.toml",
        "two_patterns.toml",
        "yawed45_coastal.toml",
    ] {
        let path = root().join("examples/frames").join(f);
        let text = std::fs::read_to_string(&path).unwrap();
        load(Kind::Frame, &path, text).unwrap_or_else(|e| panic!("{e}"));
    }
}
