//! Tests of world parsing: schedules, located errors, the shipped docking world.

use std::fmt::Write as _;
use std::path::PathBuf;

use nalgebra::Vector3;

use super::*;
use crate::vehicle::{RPM, load_vehicle};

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

/// The docking world's camera table, and the same with `extra` keys.
const CAM: &str = "camera = { fx = 1400.0, fy = 1400.0 }";
fn cam(extra: &str) -> String {
    format!("camera = {{ fx = 1400.0, fy = 1400.0, {extra} }}")
}

fn docking(edit: impl Fn(String) -> String) -> Result<World, SchemaError> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/docking.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    parse_world(&SourceFile::from_text(path, edit(text)))
}

/// The shipped docking world: a docking vehicle with a forward camera at 10 Hz, the station's
/// four-laser pattern at the mouth facing the vehicle, the paper's pool water.
#[test]
fn docking_world_loads() {
    let w = docking(|t| t).unwrap_or_else(|e| panic!("{e}"));
    assert!(w.closed_loop());
    let v = &w.vehicles[0];
    assert_eq!(
        v.role,
        Role::Docking {
            station: 0,
            transit_standoff_m: None
        }
    );
    let cam = v.camera.as_ref().unwrap();
    assert_eq!(cam.camera.width(), 1920);
    assert!((cam.rate_hz - 10.0).abs() < 1e-12);
    // Camera z is body x.
    let z = cam.body_from_camera.rotation * Vector3::z();
    assert!((z - Vector3::x()).norm() < 1e-12);
    let l = w.stations[0].lights.as_ref().unwrap();
    assert_eq!(l.pattern.geometry.lasers.len(), 4);
    assert!(l.enabled);
    // The pattern faces out of the mouth: its z is station −x.
    let pz = l.carrier_from_pattern.rotation * Vector3::z();
    assert!((pz + Vector3::x()).norm() < 1e-12);
    assert!((w.water.attenuation_per_m - 0.15).abs() < 1e-12);
    assert_eq!(
        v.navigation.class,
        crate::navigation::DEFAULT_NAV_CLASS,
        "no [vehicles.navigation]: the default class"
    );
}

/// Impossible set-ups are refused with the file, the line and the key.
#[test]
fn impossible_closed_loop_setups_are_located() {
    let e = docking(|t| t.replace(CAM, &cam("rate_hz = 200.0")))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("docking.toml:")
            && e.contains("`vehicles[0].camera.rate_hz`")
            && e.contains("above the physics rate"),
        "{e}"
    );
    let e = docking(|t| t.replace(CAM, &cam("rate_hz = 30.0")))
        .unwrap_err()
        .to_string();
    assert!(e.contains("whole multiple"), "{e}");
    // Turned 90° away: the station's lights are behind the camera's field of view.
    let e = docking(|t| t.replace("yaw_deg = -20.0", "yaw_deg = 90.0"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`vehicles[0].camera`") && e.contains("not in view at the start"),
        "{e}"
    );
    // A narrow camera (the paper's f = 5600 px) cannot see a station 15° off the nose.
    let e = docking(|t| t.replace("fx = 1400.0", "fx = 5600.0"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("not in view"), "{e}");
    let e = docking(|t| t.replace("role = \"docking\"", "role = \"follower\""))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`vehicles[0].target`") && e.contains("needs role = \"docking\""),
        "{e}"
    );
    let e = docking(|t| t.replace("target = \"dock\"", "target = \"dok\""))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`vehicles[0].target`") && e.contains("no docking station"),
        "{e}"
    );
    let e = docking(|t| t.replace(CAM, &cam("latency_s = -0.1")))
        .unwrap_err()
        .to_string();
    assert!(e.contains("`vehicles[0].camera.latency_s`"), "{e}");
    let e = docking(|t| t.replace(CAM, &cam("zoom = 2")))
        .unwrap_err()
        .to_string();
    assert!(e.contains("zoom"), "{e}");
    // Lights switched off (the negative control) are not a visibility error.
    let w = docking(|t| {
        t.replace("yaw_deg = -20.0", "yaw_deg = 90.0")
            .replace("lights = { preset", "lights = { enabled = false, preset")
    })
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(!w.stations[0].lights.as_ref().unwrap().enabled);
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

/// The lasers as the shipped worlds wrote them before the preset existed (VIOVG Fig. 3a with
/// a = `half` m, directions to 8 decimals), as a `[vehicles.lights]` / station table.
fn explicit_lasers(table: &str, half: &str, power: &str) -> String {
    let mut out = String::new();
    for (o, d) in [
        (("-", "-"), ("-", "")),
        (("-", ""), ("-", "-")),
        (("", ""), ("", "-")),
        (("", "-"), ("", "")),
    ] {
        let _ = write!(
            out,
            "[[{table}.lasers]]\norigin = [{}{half}, {}{half}, 0.0]\ndirection = [{}0.96592583, {}0.25881905, 0.0]\n{power}",
            o.0, o.1, d.0, d.1
        );
    }
    out
}

/// The paper preset gives bit for bit the lasers the worlds used to write out: the tail lights
/// of every vehicle of every shipped world (the vehicle file's preset, the world's colour) and
/// the stations' rim lights (side 0.72 m, 0.5 W in coastal water).
#[test]
fn paper_preset_is_the_written_out_pattern_bit_for_bit() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let vehicle_file = root.join("worlds/vehicles/remus100.toml");
    let mut seen = 0;
    for name in [
        "docking.toml",
        "docking_coastal.toml",
        "formation_line3.toml",
        "formation_diamond4.toml",
        "degraded.toml",
    ] {
        let w = load_world(&root.join("worlds").join(name)).unwrap_or_else(|e| panic!("{e}"));
        for v in &w.vehicles {
            let Some(l) = &v.lights else { continue };
            // The same vehicle with the lasers written out in the world.
            let text = format!(
                "[simulation]\nduration_s = 1.0\n[[vehicles]]\nname = \"a\"\nfile = {:?}\nposition = [0.0, 0.0, 20.0]\n\
                 [vehicles.lights]\nwavelength_nm = {:?}\nposition = [-0.70, 0.0, 0.0]\n{}",
                vehicle_file.display().to_string(),
                l.pattern.wavelength_nm,
                explicit_lasers("vehicles.lights", "0.055", "")
            );
            let e = parse_world(&SourceFile::from_text(root.join("worlds/e.toml"), text))
                .unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(e.vehicles[0].lights.as_ref(), Some(l), "{name} {}", v.name);
            seen += 1;
        }
        for s in &w.stations {
            let l = s.lights.as_ref().unwrap();
            let power = if l.pattern.radiometry[0].power_w > 0.1 {
                "power_w = 0.5\n"
            } else {
                ""
            };
            let text = format!(
                "[simulation]\nduration_s = 1.0\n[[vehicles]]\nname = \"a\"\nfile = {:?}\nposition = [0.0, 0.0, 20.0]\n\
                 [[docking_stations]]\nname = \"d\"\nposition = [0.0, 0.0, 20.0]\n\
                 [docking_stations.lights]\nwavelength_nm = 450.0\nposition = [1.1015, 0.0, 0.0]\n{}",
                vehicle_file.display().to_string(),
                explicit_lasers("docking_stations.lights", "0.36", power)
            );
            let e = parse_world(&SourceFile::from_text(root.join("worlds/e.toml"), text))
                .unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(e.stations[0].lights.as_ref(), Some(l), "{name} {}", s.name);
            seen += 1;
        }
    }
    assert_eq!(seen, 3 + 4 + 3 + 2, "lights compared");
}

/// The preset's geometry against the paper's closed form: the real wing-lights of L1/L2 and
/// L3/L4 at x = ∓(a + a / tan(θ/2)) on the pattern's x axis (Fig. 3a), for several sizes.
#[test]
fn paper_preset_crossings_match_the_closed_form() {
    use shoal_math::pattern::CrossingTolerance;
    for (side, theta_deg) in [(0.11, 30.0), (0.72, 30.0), (0.2, 50.0), (1.0, 90.0)] {
        let theta: f64 = f64::to_radians(theta_deg);
        let rays = lights::paper_rays(side, theta);
        let g = shoal_math::PatternGeometry::new(&rays).unwrap();
        let a = side / 2.0;
        let x = a + a / (theta / 2.0).tan();
        let wl = g.wing_lights(CrossingTolerance::default());
        for want in [-x, x] {
            let hit = wl.iter().any(|w| {
                (w.point.x - want).abs() < 1e-6 * x
                    && w.point.y.abs() < 1e-6
                    && w.point.z.abs() < 1e-12
            });
            assert!(
                hit,
                "side {side} θ {theta_deg}: no crossing at x = {want}: {wl:?}"
            );
        }
    }
}

fn remus() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../worlds/vehicles/remus100.toml")
        .display()
        .to_string()
}

fn one_vehicle(extra: &str) -> Result<World, SchemaError> {
    let text = format!(
        "[simulation]\nduration_s = 1.0\n[[vehicles]]\nname = \"a\"\nfile = {:?}\nposition = [0.0, 0.0, 20.0]\n{extra}",
        remus()
    );
    parse_world(&SourceFile::from_text(world_dir().join("one.toml"), text))
}

/// `camera = {}` is the vehicle file's camera; a world key wins over the file's.
#[test]
fn world_camera_keys_override_the_vehicle_file() {
    let w = one_vehicle("camera = {}\n").unwrap();
    let c = w.vehicles[0].camera.as_ref().unwrap();
    assert_eq!((c.camera.width(), c.camera.height()), (1920, 1080));
    assert!((c.camera.intrinsics.fx - 1400.0).abs() < 1e-12);
    assert!((c.rate_hz - 10.0).abs() < 1e-12 && (c.latency_s - 0.1).abs() < 1e-12);
    assert!((c.body_from_camera.translation.vector.x - 0.6).abs() < 1e-12);
    let w = one_vehicle("camera = { fx = 1000.0, latency_s = 0.15, name = \"eye\" }\n").unwrap();
    let c = w.vehicles[0].camera.as_ref().unwrap();
    assert!((c.camera.intrinsics.fx - 1000.0).abs() < 1e-12);
    assert!(
        (c.camera.intrinsics.fy - 1400.0).abs() < 1e-12,
        "fy from the file"
    );
    assert!((c.latency_s - 0.15).abs() < 1e-12);
    assert_eq!(c.name, "eye");
    // No camera unless the world asks for one.
    assert!(one_vehicle("").unwrap().vehicles[0].camera.is_none());
}

/// The lights keys: the vehicle file's preset and position, resized or replaced by the world.
#[test]
fn world_lights_keys_over_the_vehicle_file() {
    let w = one_vehicle("lights = { wavelength_nm = 520.0, side_m = 0.2, theta_deg = 40.0 }\n")
        .unwrap();
    let l = w.vehicles[0].lights.as_ref().unwrap();
    let want = lights::paper_rays(0.2, 40.0_f64.to_radians());
    let got = shoal_math::PatternGeometry::new(&want).unwrap();
    assert_eq!(l.pattern.geometry, got);
    assert!((l.carrier_from_pattern.translation.vector.x + 0.70).abs() < 1e-12);
    let w = one_vehicle(
        "[vehicles.lights]\nwavelength_nm = 520.0\npower_w = 0.2\nposition = [-0.5, 0.0, 0.0]\n\
         [[vehicles.lights.lasers]]\norigin = [0.0, 0.0, 0.0]\ndirection = [1.0, 0.0, 0.0]\npower_w = 0.1\n\
         [[vehicles.lights.lasers]]\norigin = [0.0, 0.1, 0.0]\ndirection = [1.0, 0.1, 0.0]\n",
    )
    .unwrap();
    let l = w.vehicles[0].lights.as_ref().unwrap();
    assert_eq!(
        l.pattern.geometry.lasers.len(),
        2,
        "the world's lasers replace the preset"
    );
    assert!(
        (l.pattern.radiometry[0].power_w - 0.1).abs() < 1e-15,
        "a laser's own power"
    );
    assert!(
        (l.pattern.radiometry[1].power_w - 0.2).abs() < 1e-15,
        "the table's power"
    );
    assert!((l.carrier_from_pattern.translation.vector.x + 0.5).abs() < 1e-12);
}

/// What is missing or contradictory is located, and names where it could be given.
#[test]
fn lights_and_camera_errors_are_located() {
    let cases = [
        (
            "lights = { preset = \"paper\" }\n",
            "`vehicles[0].lights.wavelength_nm`",
            "missing",
        ),
        (
            "lights = { wavelength_nm = 520.0, preset = \"spiral\" }\n",
            "`vehicles[0].lights.preset`",
            "not a pattern preset",
        ),
        (
            "[vehicles.lights]\nwavelength_nm = 520.0\npreset = \"paper\"\n[[vehicles.lights.lasers]]\norigin = [0.0, 0.0, 0.0]\ndirection = [1.0, 0.0, 0.0]\n",
            "`vehicles[0].lights.lasers`",
            "not both",
        ),
        (
            "lights = { wavelength_nm = 520.0, theta_deg = 180.0 }\n",
            "`vehicles[0].lights.theta_deg`",
            "outside (0, 180)",
        ),
        (
            "camera = { fx = -3.0 }\n",
            "`vehicles[0].camera.fx`",
            "positive",
        ),
        ("camera = { zoom = 2.0 }\n", "zoom", "unknown field"),
    ];
    for (extra, key, message) in cases {
        let e = one_vehicle(extra).unwrap_err().to_string();
        assert!(e.contains("one.toml:"), "{e}");
        assert!(e.contains(key) && e.contains(message), "{extra}: {e}");
    }
    // A station has no vehicle file to take a position from.
    let e = one_vehicle(
        "[[docking_stations]]\nname = \"d\"\nposition = [5.0, 0.0, 20.0]\nlights = { preset = \"paper\", wavelength_nm = 450.0 }\n",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("`docking_stations[0].lights.position`") && e.contains("missing"),
        "{e}"
    );
}
