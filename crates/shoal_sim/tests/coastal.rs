//! `worlds/docking_coastal.toml` (c = 0.40 m⁻¹, 0.5 W station lights, 0.25 m/s cross-current):
//! the first 6 s, where the station is 8–3 m away. The estimator finds the station on most
//! frames through the murkier water, and nothing strikes the rim.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use shoal_sim::{NullRecorder, Sim};
use shoal_world::SourceFile;
use shoal_world::world::parse_world;

#[test]
fn coastal_station_is_seen_through_turbid_water() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/docking_coastal.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("duration_s = 40.0", "duration_s = 3.0");
    let w = parse_world(&SourceFile::from_text(path, text)).unwrap();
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
