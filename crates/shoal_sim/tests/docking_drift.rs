//! `worlds/docking_drift.toml`: the vehicle's onboard navigation starts 5 m off and 1° biased; it
//! flies its transit on that navigation, arrives off the station's axis, and docks on vision.
//! Negative control: the same world with the station's lights off does not dock.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use shoal_dynamics::DockingOutcome;
use shoal_sim::{NullRecorder, Sim};
use shoal_world::SourceFile;
use shoal_world::world::{World, parse_world};

fn drift_world(edit: impl Fn(String) -> String) -> World {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/docking_drift.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    parse_world(&SourceFile::from_text(path, edit(text))).unwrap_or_else(|e| panic!("{e}"))
}

fn run(world: &World) -> Sim<'_> {
    let mut sim = Sim::new(world).unwrap();
    while !sim.finished() {
        sim.step(&mut NullRecorder).unwrap();
    }
    sim
}

/// Docked within the goal, although the onboard position is still about 5 m wrong at the end:
/// the vision, not the navigation, put the vehicle in the funnel.
#[test]
fn docks_on_vision_despite_the_navigation_error() {
    let world = drift_world(|t| t);
    let sim = run(&world);
    let m = &sim.docking_metrics().unwrap()[0];
    assert_eq!(m.outcome, DockingOutcome::Captured, "{m:?}");
    assert!(m.lateral_error_at_mouth_m.unwrap() <= 0.15, "{m:?}");
    assert!(
        m.entry_heading_error_rad.unwrap().to_degrees() <= 5.0,
        "{m:?}"
    );
    let nav = &sim.navigation_drift()[0];
    assert!(
        nav.final_error_m > 4.0,
        "the onboard position is still off by the initial error: {nav:?}"
    );
    let s = sim.summary(None).unwrap();
    assert!(s.success, "{}", s.reason());
}

/// The station's lights off: the vehicle flies to where its navigation puts the station's axis,
/// searches, and never docks.
#[test]
fn lights_off_does_not_dock() {
    let world = drift_world(|t| {
        t.replace(
            "position = [1.1015, 0.0, 0.0] }",
            "position = [1.1015, 0.0, 0.0], enabled = false }",
        )
    });
    assert!(!world.stations[0].lights.as_ref().unwrap().enabled);
    let sim = run(&world);
    let m = &sim.docking_metrics().unwrap()[0];
    assert_ne!(m.outcome, DockingOutcome::Captured, "{m:?}");
    assert_eq!(m.detections, 0, "{m:?}");
    assert!(!sim.summary(None).unwrap().success);
}
