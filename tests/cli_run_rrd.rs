//! `shoal run worlds/docking.toml --rrd FILE` writes a rerun recording that rerun's own decoder
//! reads back: the world, vehicle, camera, overlay, trajectory, plot and event entities exist; there
//! is one camera image per camera period of the simulated time (the camera renders at t = 0 and
//! every 1/rate after); and the docking lateral-error scalar in the recording is the number in
//! `summary.json`. A run stopped by SIGINT (Ctrl-C) ends with exit status 130, a summary that says
//! it was interrupted, and a recording that still decodes and holds every frame the run took.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn docking_run_records_a_readable_rrd() {
    let out = std::env::temp_dir().join(format!("shoal_cli_rrd_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let rrd = out.join("run.rrd");
    std::fs::create_dir_all(&out).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .arg("run")
        .arg(root().join("worlds/docking.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--rrd")
        .arg(&rrd)
        .output()
        .expect("run shoal");
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let mut file = std::fs::File::open(&rrd).unwrap();
    let rec = shoal_rerun::read_rrd(&mut file).unwrap();
    for entity in [
        "world",
        "world/vehicles/remus",
        "world/vehicles/remus/hull",
        "world/station/lights/beams",
        "world/station/lights/wing_lights",
        "world/trajectories/remus/truth",
        "world/trajectories/remus/onboard",
        "events",
    ] {
        assert!(
            rec.entities.contains(entity),
            "missing {entity}: {:?}",
            rec.entities
        );
    }
    // The onboard track's drift plot: the summary's final drift is the growth of the same error.
    let drift = &rec.scalars["vehicles/remus/nav_drift_m"];
    assert!(drift.len() > 10 && drift.iter().all(|(_, d)| d.is_finite() && *d >= 0.0));
    let max_logged = drift.iter().map(|(_, d)| *d).fold(0.0, f64::max);
    let max_drift = summary["navigation"][0]["max_drift_m"].as_f64().unwrap();
    assert!(
        max_logged <= max_drift + 1e-12,
        "{max_logged} vs {max_drift}"
    );
    let image = rec
        .entities
        .iter()
        .find(|e| e.starts_with("world/vehicles/remus/") && e.ends_with("/image"))
        .expect("a camera image entity")
        .clone();
    assert!(
        rec.entities
            .contains(&format!("{image}/overlay/detected_lines"))
    );
    // Camera frames: t = 0, then one per 0.1 s (the world's 10 Hz) before the simulated time
    // (the run ends on the step that reaches it, before a frame due at that instant).
    let simulated = summary["simulated_s"].as_f64().unwrap();
    let expected = (simulated * 10.0 - 1e-6).ceil() as usize;
    assert_eq!(rec.timed_rows.get(&image), Some(&expected), "{image}");
    assert_eq!(
        summary["vehicles"][0]["frames"].as_u64(),
        Some(expected as u64)
    );
    // The error scalar equals the summary's.
    let lateral = summary["lateral_error_at_mouth_m"].as_f64().unwrap();
    let series = &rec.scalars["vehicles/remus/docking_lateral_error_m"];
    let (_, logged) = *series.last().unwrap();
    assert!(
        (logged - lateral).abs() <= 1e-12 * lateral.abs().max(1.0),
        "{logged} vs {lateral}"
    );
    std::fs::remove_dir_all(&out).ok();
}

/// SIGINT mid-run: the loop stops at the next step, `summary.json` says `success: false` with the
/// reason "interrupted by the user (Ctrl-C) at t = … s" before the end of the world's duration,
/// the exit status is 130, and the `.rrd` is complete up to that step: it decodes, and its camera
/// image count equals the frames the summary counts.
#[test]
fn ctrl_c_stops_the_run_and_leaves_a_valid_recording() {
    let out = std::env::temp_dir().join(format!("shoal_cli_rrd_int_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).unwrap();
    let rrd = out.join("run.rrd");
    let mut child = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .arg("run")
        .arg(root().join("worlds/docking.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--rrd")
        .arg(&rrd)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start shoal");
    // trajectory.csv is created once the simulation is set up and the scene is recorded, right
    // before the loop starts; give the loop a few hundred milliseconds of steps after that.
    let started = Instant::now();
    while !out.join("trajectory.csv").exists() {
        assert!(
            started.elapsed() < Duration::from_mins(2),
            "shoal never started its loop"
        );
        assert!(child.try_wait().unwrap().is_none(), "shoal exited early");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_secs_f64(0.5));
    let killed = Command::new("kill")
        .arg("-INT")
        .arg(child.id().to_string())
        .status()
        .expect("run kill");
    assert!(killed.success());
    let o = child.wait_with_output().expect("wait for shoal");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}\n{stderr}",
        String::from_utf8_lossy(&o.stdout)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["success"], false);
    let reason = summary["reason"].as_str().unwrap();
    assert!(
        reason.contains("interrupted by the user (Ctrl-C) at t = "),
        "{reason}"
    );
    let simulated = summary["simulated_s"].as_f64().unwrap();
    assert!(simulated < summary["duration_s"].as_f64().unwrap());
    assert!(
        reason.contains(&format!("at t = {simulated:.2} s")),
        "{reason}"
    );
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert!(csv.lines().count() >= 2, "{csv}");
    let mut file = std::fs::File::open(&rrd).unwrap();
    let rec = shoal_rerun::read_rrd(&mut file).unwrap();
    assert!(rec.entities.contains("world/vehicles/remus"));
    let image = rec
        .entities
        .iter()
        .find(|e| e.starts_with("world/vehicles/remus/") && e.ends_with("/image"))
        .expect("a camera image entity")
        .clone();
    let frames = summary["vehicles"][0]["frames"].as_u64().unwrap();
    assert!(frames >= 1);
    assert_eq!(rec.timed_rows.get(&image).copied(), Some(frames as usize));
    // The closing real-time-factor scalar is written after the loop stopped.
    assert!(rec.scalars.contains_key("run/real_time_factor"));
    std::fs::remove_dir_all(&out).ok();
}
