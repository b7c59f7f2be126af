//! `shoal design` as docs/design-spec.md states it: the outputs of a small search (every
//! candidate in `designs.csv`, the best one's `[pattern]` in `best.toml` usable as a frame file's,
//! `summary.json` with the best design, the paper's pattern, the improvement and the prediction
//! check), a located error for a malformed spec, and the binding constraint named for a spec no
//! design can meet.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn shoal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shoal-cli-design-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small clear-water search: two modules, two angles, tilted or not, two ranges.
const SPEC: &str = r#"
[water]
preset = "jerlov_I"

[camera]
width = 1280
height = 720
fx = 1000.0
fy = 1000.0
cx = 640.0
cy = 360.0

[sensor]
exposure = 2.0e-4

[carrier]
max_outlet_spacing_m = 0.19
total_power_w = 0.2
[[carrier.sources]]
wavelength_nm = 450.0
max_power_w = 0.1
[[carrier.sources]]
wavelength_nm = 638.0
max_power_w = 0.1

[envelope]
ranges_m = [4.0, 8.0]

[search]
theta_deg = [30.0, 45.0]
size_fraction = [1.0]
aspect = [1.0]
tilt_deg = [0.0, 15.0]
power_split = [0.0]
verify = 2
frames = 8
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_small_search_writes_every_output_and_its_best_pattern_estimates() {
    let dir = tmp("small");
    let spec = write(&dir, "spec.toml", SPEC);
    let out = dir.join("out");
    let run = shoal()
        .args([
            "design",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // Every candidate and the paper's pattern.
    let csv = std::fs::read_to_string(out.join("designs.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 1 + 1 + 2 * 2 * 2, "{csv}");
    assert!(rows[1].starts_with("paper,"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["candidates"], 8);
    let best = &summary["best"];
    for key in [
        "wavelength_nm",
        "theta_deg",
        "outlets",
        "objective",
        "lasers",
    ] {
        assert!(!best[key].is_null(), "best.{key} missing: {best}");
    }
    // The physics chooses the blue module in clear water: red fades by e^(−0.6 m⁻¹ · range).
    assert_eq!(best["wavelength_nm"], 450.0);
    assert_eq!(summary["paper_pattern"]["theta_deg"], 30.0);
    let improvement = summary["improvement"].as_f64().unwrap();
    let paper = summary["paper_pattern"]["objective"].as_f64().unwrap();
    let b = best["objective"].as_f64().unwrap();
    assert!((improvement - paper / b).abs() < 1e-9 * improvement);
    assert_eq!(summary["prediction_check"].as_array().unwrap().len(), 3);
    for p in [
        "error_vs_range.png",
        "error_vs_range.svg",
        "objective_theta_wavelength.png",
    ] {
        assert!(std::fs::metadata(out.join(p)).unwrap().len() > 1000, "{p}");
    }
    // best.toml's [pattern] makes a frame file whose render `shoal estimate` reads back.
    let best_toml = std::fs::read_to_string(out.join("best.toml")).unwrap();
    let pattern = &best_toml[best_toml.find("\n[pattern]\n").unwrap() + 1..];
    let frame = format!(
        "[camera]\nwidth = 1280\nheight = 720\nfx = 1000.0\nfy = 1000.0\ncx = 640.0\ncy = 360.0\n\n{pattern}\n\
         [water]\npreset = \"jerlov_I\"\n\n[pose]\nrotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\ntranslation = [0.2, 0.1, 6.0]\n"
    );
    let frame = write(&dir, "frame.toml", &frame);
    let png = dir.join("frame.png");
    let r = shoal()
        .args([
            "render",
            "--config",
            frame.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let e = shoal()
        .args([
            "estimate",
            "--config",
            frame.to_str().unwrap(),
            png.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let line: serde_json::Value = serde_json::from_slice(&e.stdout).unwrap();
    assert_eq!(line["ok"], true, "{line}");
    let t: Vec<f64> = line["translation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let err = ((t[0] - 0.2).powi(2) + (t[1] - 0.1).powi(2) + (t[2] - 6.0).powi(2)).sqrt();
    assert!(err < 0.01 * 6.0, "{t:?}");
}

#[test]
fn an_auto_exposure_is_a_located_error() {
    let dir = tmp("auto");
    let text = SPEC.replace("exposure = 2.0e-4", "exposure = \"auto\"");
    let line = text
        .lines()
        .position(|l| l.starts_with("exposure"))
        .unwrap()
        + 1;
    let spec = write(&dir, "spec.toml", &text);
    let run = shoal()
        .args([
            "design",
            spec.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains(&format!("spec.toml:{line}")), "{err}");
    assert!(
        err.contains("sensor.exposure") && err.contains("fixed"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

#[test]
fn an_envelope_beyond_the_waters_visibility_names_the_binding_constraint() {
    let dir = tmp("far");
    let text = SPEC
        .replace("preset = \"jerlov_I\"", "preset = \"turbid_harbour\"")
        .replace("ranges_m = [4.0, 8.0]", "ranges_m = [40.0, 60.0]");
    let spec = write(&dir, "spec.toml", &text);
    let run = shoal()
        .args([
            "design",
            spec.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("no design can meet the spec: visibility"),
        "{err}"
    );
    assert!(err.contains("c = "), "{err}");
}
