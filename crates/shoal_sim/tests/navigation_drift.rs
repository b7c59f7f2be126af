//! The model check in the loop: a REMUS 100 flies 600 s through the physics on its own
//! navigation, without vision (a survey line with one dog-leg, about 900 m), its default navigation
//! (`mid_grade_dvl_ins`) dead-reckons, and over 20 seeds the median drift of the onboard
//! position, as a share of the distance travelled, lies within a factor of 2 of the 0.2 % the
//! class claims (Tang et al., *Sensors* 13(11), 2013, a figure for survey tracks: the heading
//! bias rotates the track about its start, so the drift scales with the displacement, and a
//! track that doubles back on itself drifts less than the claim for its distance: a 600 s
//! lawn of 180° turns gave a median of 0.035 %). The physics, not a kinematic truth, drives the sensors here; the
//! crate-level check on a closed-form track is `crates/shoal_nav/tests/drift.rs`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use shoal_sim::{NullRecorder, Sim};
use shoal_world::SourceFile;
use shoal_world::world::parse_world;

/// A 600 s survey line flown on the vehicle's own navigation, no camera (a leader with three
/// waypoints, a 20° dog-leg at 450 m, 1.5 m/s), physics at 20 Hz (the sensors sample at their
/// own rates up to it; the drift is dominated by the run-constant heading bias and scale
/// factor, not by the step). The REMUS model is not straight-running with the rudder fixed (it
/// circles at 1500 rpm), so the line is held by the leader's autopilot on the onboard heading.
fn world(seed: u64) -> String {
    format!(
        r#"
[simulation]
duration_s = 600.0
physics_rate_hz = 20.0
seed = {seed}
record_interval_s = 1.0

[[vehicles]]
name = "remus"
file = "vehicles/remus100.toml"
position = [0.0, 0.0, 20.0]
velocity = [1.5, 0.0, 0.0]
trim_neutral = true
role = "leader"
[vehicles.mission]
speed_mps = 1.5
end = "continue"
waypoints = [[0.0, 0.0, 20.0], [450.0, 0.0, 20.0], [1000.0, 200.0, 20.0]]
[vehicles.commands]
thrusters_rpm = {{ propeller = 1500.0 }}
"#
    )
}

#[test]
fn open_loop_drift_within_twice_the_claim() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/nav_check.toml");
    let mut shares = Vec::new();
    let mut claimed = 0.0;
    for seed in 1..=20 {
        let w = parse_world(&SourceFile::from_text(path.clone(), world(seed)))
            .unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Sim::new(&w).unwrap();
        while !sim.finished() {
            sim.step(&mut NullRecorder).unwrap();
        }
        let d = &sim.navigation_drift()[0];
        assert!(d.distance_m > 700.0, "{d:?}");
        if seed == 1 {
            let last = sim.onboard_navigation(0).unwrap();
            eprintln!("seed 1: {d:?}, onboard at {:?}", last.position);
        }
        shares.push(d.final_drift_percent.unwrap());
        claimed = d.claimed_drift_percent;
    }
    shares.sort_by(f64::total_cmp);
    let median = 0.5 * (shares[9] + shares[10]);
    eprintln!(
        "600 s open loop, 20 seeds: median drift {median:.3} % of the distance (claim {claimed} %), range {:.3}–{:.3} %",
        shares[0], shares[19]
    );
    assert!(
        median >= claimed / 2.0 && median <= claimed * 2.0,
        "median drift {median} % against the claimed {claimed} %"
    );
}
