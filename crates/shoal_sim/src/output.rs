//! The machine-readable outputs that the command-line program and the Python package both give,
//! built in one place so that the two cannot drift apart: the content of `summary.json`
//! (docs/summary-json.md), the truth columns of `trajectory.csv` (docs/trajectory-csv.md), and
//! one line of `shoal estimate` (docs/estimate-json.md) with the estimator's target read from a
//! frame file.

use serde_json::{Value, json};
use shoal_vision::{Estimate, EstimateError, Target};
use shoal_world::frame::Frame;
use shoal_world::world::World;

use crate::Timing;
use crate::summary::RunSummary;

/// The columns of `trajectory.csv` before [`crate::Sim::extra_columns`]: time, vehicle, and the
/// truth of [`crate::VehicleRow::truth`] in its order.
pub const TRAJECTORY_TRUTH_COLUMNS: [&str; 14] = [
    "t",
    "vehicle",
    "x",
    "y",
    "z",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
    "u",
    "v",
    "w",
    "p",
    "q",
    "r",
];

/// The content of `summary.json` for a run of `world` so far: the verdict, the wall time the
/// caller measured (`wall_s`) and the loop's stage timing.
#[must_use]
pub fn summary_json(
    world: &World,
    verdict: &RunSummary,
    simulated_s: f64,
    wall_s: f64,
    timing: Timing,
) -> Value {
    let rtf = if wall_s > 0.0 {
        simulated_s / wall_s
    } else {
        f64::INFINITY
    };
    let first_docking = verdict.vehicles.iter().find(|v| v["role"] == "docking");
    json!({
        "success": verdict.success,
        "reason": verdict.reason(),
        "world": world.path.display().to_string(),
        "seed": world.simulation.seed,
        "duration_s": world.simulation.duration_s,
        "simulated_s": simulated_s,
        "physics_rate_hz": world.simulation.physics_rate_hz,
        "lateral_error_at_mouth_m": first_docking.map(|v| v["lateral_error_at_mouth_m"].clone()),
        "entry_heading_error_deg": first_docking.map(|v| v["entry_heading_error_deg"].clone()),
        "estimator_availability": first_docking.map(|v| v["estimator_availability"].clone()),
        "metrics": verdict.metrics,
        "goals": verdict.goals,
        "wall_time_s": wall_s,
        "real_time_factor": rtf,
        "time_s": {
            "render": timing.render_s,
            "estimate": timing.estimate_s,
            "physics": timing.physics_s,
            "control": timing.control_s,
        },
        "vehicles": verdict.vehicles,
        "navigation": verdict.navigation,
    })
}

/// The estimator's target described by a frame file's `[camera]` and `[pattern]` (with the
/// lasers' relative powers when they differ).
#[must_use]
pub fn frame_target(frame: &Frame) -> Target {
    let mut target = Target::new(
        frame.camera,
        frame.pattern.geometry.clone(),
        frame.pattern.wavelength_nm,
    );
    let powers: Vec<f64> = frame.pattern.radiometry.iter().map(|r| r.power_w).collect();
    let unequal = powers
        .iter()
        .any(|p| (p - powers[0]).abs() > 1e-9 * powers[0].abs().max(1e-12));
    if unequal && powers.len() == target.pattern.lasers.len() {
        target.relative_power = Some(powers);
    }
    target
}

/// One line of `shoal estimate` for image `name`: the pose, or why there is none.
#[must_use]
pub fn estimate_line(
    name: &str,
    result: &Result<Estimate, EstimateError>,
    elapsed_ms: f64,
) -> Value {
    match result {
        Ok(e) => estimate_found(name, e, elapsed_ms),
        Err(e) => estimate_failed(name, &e.to_string()),
    }
}

/// The line of an image whose pattern was not found or that could not be read.
#[must_use]
pub fn estimate_failed(name: &str, why: &str) -> Value {
    json!({ "image": name, "ok": false, "error": why })
}

fn estimate_found(name: &str, e: &Estimate, elapsed_ms: f64) -> Value {
    let r = e.camera_from_pattern.rotation.to_rotation_matrix();
    let m = r.matrix();
    let rows: Vec<Vec<f64>> = (0..3)
        .map(|i| (0..3).map(|j| m[(i, j)]).collect())
        .collect();
    let t = e.camera_from_pattern.translation.vector;
    let mut out = json!({
        "image": name,
        "ok": true,
        "rotation": rows,
        "translation": [t.x, t.y, t.z],
        "wing_lights_px": e.wing_lights_px.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
        "reprojection_rms_px": e.reprojection_rms_px,
        "elapsed_ms": elapsed_ms,
    });
    if let Some(map) = out.as_object_mut() {
        map.insert("beams".into(), json!(e.lines.len()));
        if let Some(p) = e.partial {
            map.insert("partial".into(), json!(p.as_str()));
        }
        if let Some(c) = &e.covariance {
            let rows: Vec<Vec<f64>> = (0..6)
                .map(|i| (0..6).map(|j| c[(i, j)]).collect())
                .collect();
            map.insert("covariance".into(), json!(rows));
        }
    }
    out
}
