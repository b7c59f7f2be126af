//! `worlds/docking_coastal.toml` (c = 0.40 m⁻¹, 0.5 W station lights, 0.25 m/s cross-current):
//! the first 3 s, where the station is 8–5 m away. The estimator finds the station on most
//! frames through the murkier water, and nothing strikes the rim. Then the nominal run to the
//! capture: the vehicle crabs into the current on its own DVL's current estimate.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use shoal_sim::{NullRecorder, Sim};
use shoal_world::SourceFile;
use shoal_world::world::{World, parse_world};

/// The shipped world, cut to `duration_s`.
fn coastal_world(duration_s: f64) -> World {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/docking_coastal.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("duration_s = 90.0", &format!("duration_s = {duration_s:?}"));
    parse_world(&SourceFile::from_text(path, text)).unwrap()
}

#[test]
fn coastal_station_is_seen_through_turbid_water() {
    let w = coastal_world(3.0);
    let mut sim = Sim::new(&w).unwrap();
    while !sim.finished() {
        sim.step(&mut NullRecorder).unwrap();
    }
    let m = &sim.docking_metrics().unwrap()[0];
    assert!(m.frames >= 30, "{m:?}");
    assert!(
        f64::from(m.detections) >= 0.8 * f64::from(m.frames),
        "{m:?}"
    );
    assert!(m.rim_strike_speed_mps.is_none(), "{m:?}");
}

/// The nominal coastal run docks: captured, no rim strike, near the axis at the mouth, and the
/// vehicle entered heading into the current (west of the station's axis, which points north)
/// by more than 5°: the crab that holds its course across a 0.25 m/s current. Without the
/// feed-forward the same run left the cone and aborted (session 2).
#[test]
fn coastal_docks_by_crabbing_into_the_current() {
    let w = coastal_world(14.0);
    let mut sim = Sim::new(&w).unwrap();
    let mut yaw_at_mouth = None;
    while !sim.finished() {
        sim.step(&mut NullRecorder).unwrap();
        let m = &sim.docking_metrics().unwrap()[0];
        if yaw_at_mouth.is_none() && m.lateral_error_at_mouth_m.is_some() {
            // truth: x y z roll pitch yaw (deg) u v w p q r
            yaw_at_mouth = Some(sim.record(&mut NullRecorder).unwrap()[0].truth[5].to_radians());
        }
    }
    let m = &sim.docking_metrics().unwrap()[0];
    assert!(m.captured_at.is_some(), "{m:?}");
    assert!(m.rim_strike_speed_mps.is_none(), "{m:?}");
    assert!(m.lateral_error_at_mouth_m.unwrap() < 0.15, "{m:?}");
    let yaw = yaw_at_mouth.unwrap();
    assert!(
        yaw < -5f64.to_radians(),
        "heading at the mouth {:.1}°",
        yaw.to_degrees()
    );
}
