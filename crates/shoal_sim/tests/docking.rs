//! The closed loop on `worlds/docking.toml`: a REMUS 100 docks on what its nose camera sees of the
//! station's vector lights (rendered by shoal_optics, estimated by shoal_vision), never on the
//! station's truth.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use shoal_dynamics::DockingOutcome;
use shoal_sim::{MemoryRecorder, Sim, VehicleRow};
use shoal_world::SourceFile;
use shoal_world::world::{World, parse_world};

fn docking_world(edit: impl Fn(String) -> String) -> World {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/docking.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    parse_world(&SourceFile::from_text(path, edit(text))).unwrap_or_else(|e| panic!("{e}"))
}

/// Run to the end; every recorded row (each 10 steps) and the recorder.
fn run(world: &World) -> (Sim<'_>, Vec<VehicleRow>, MemoryRecorder) {
    let mut sim = Sim::new(world).unwrap();
    let mut rec = MemoryRecorder::default();
    let mut rows = sim.record(&mut rec).unwrap();
    while !sim.finished() {
        sim.step(&mut rec).unwrap();
        if sim.progress().0.is_multiple_of(10) {
            rows.extend(sim.record(&mut rec).unwrap());
        }
    }
    (sim, rows, rec)
}

/// The shipped docking world, whole: the vehicle is captured (nose in the cradle below the
/// capture speed), crosses the mouth plane within the world's goal (≤ 0.15 m off the axis, ≤ 5°
/// off its direction, truth), and the estimator gave a pose on every frame taken farther than
/// the controller's blind distance. The controller went through homing, no rim was struck, and
/// the run stopped one second after the capture.
#[test]
fn docking_world_captures_on_vision() {
    let world = docking_world(|t| t);
    let (sim, _, rec) = run(&world);
    let m = &sim.docking_metrics().unwrap()[0];
    assert_eq!(m.outcome, DockingOutcome::Captured, "{m:?}");
    let lateral = m.lateral_error_at_mouth_m.unwrap();
    let heading = m.entry_heading_error_rad.unwrap().to_degrees();
    assert!(lateral <= 0.15, "lateral error at the mouth {lateral} m");
    assert!(heading <= 5.0, "entry heading error {heading}°");
    assert!(m.frames_beyond_blind > 50, "{m:?}");
    assert_eq!(m.detections_beyond_blind, m.frames_beyond_blind, "{m:?}");
    assert!(
        m.phases.iter().any(|p| p == "docking_homing"),
        "{:?}",
        m.phases
    );
    let captured = m.captured_at.unwrap();
    assert!(
        (sim.time() - captured - 1.0).abs() < 0.02,
        "{} vs {captured}",
        sim.time()
    );
    // 10 Hz camera: one frame per 0.1 s from t = 0.
    assert_eq!(rec.frames.len(), (sim.time() * 10.0).ceil() as usize);
    assert!(
        rec.events
            .iter()
            .any(|e| e.2 == shoal_sim::EventKind::Capture)
    );
    assert!(
        !rec.events
            .iter()
            .any(|e| e.2 == shoal_sim::EventKind::RimContact)
    );
}

/// Same world and seed give bit-identical trajectories, whatever the number of rendering threads
/// (a 3 s run, 30 frames, in pools of 1 and 2 threads); another seed changes the sensor noise and
/// so the trajectory.
#[test]
fn deterministic_at_any_thread_count() {
    let short = |t: String| t.replace("duration_s = 40.0", "duration_s = 3.0");
    let world = docking_world(short);
    let rows = |threads: usize, world: &World| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run(world).1)
    };
    let a = rows(1, &world);
    let b = rows(2, &world);
    assert_eq!(a.len(), 31);
    assert_eq!(a.len(), b.len());
    for (ra, rb) in a.iter().zip(&b) {
        assert_eq!(
            ra.truth.map(f64::to_bits),
            rb.truth.map(f64::to_bits),
            "t = {}",
            ra.t
        );
        assert_eq!(ra.extras, rb.extras);
    }
    let other = docking_world(|t| short(t).replace("seed = 1", "seed = 2"));
    let c = rows(2, &other);
    assert_ne!(
        a.last().unwrap().truth.map(f64::to_bits),
        c.last().unwrap().truth.map(f64::to_bits)
    );
}

/// Negative control: with the station's lights switched off the camera sees only water, the
/// estimator never gives a pose, the filter never starts a track, and the vehicle is not
/// captured: the loop is closed by vision, not by the station's truth.
#[test]
fn lights_off_no_capture() {
    let world = docking_world(|t| {
        t.replace("duration_s = 40.0", "duration_s = 15.0")
            .replacen(
                "lights = { preset = \"paper\"",
                "lights = { enabled = false, preset = \"paper\"",
                1,
            )
    });
    let (sim, rows, rec) = run(&world);
    let m = &sim.docking_metrics().unwrap()[0];
    assert_ne!(m.outcome, DockingOutcome::Captured, "{m:?}");
    assert_eq!(m.detections, 0);
    assert_eq!(m.frames, 150);
    assert!(rec.frames.iter().all(|f| !f.3));
    // No track was ever reported (the track columns stay empty).
    assert!(rows.iter().all(|r| r.extras.track_state.is_none()));
    assert!(
        m.phases.iter().all(|p| p == "docking_searching"),
        "{:?}",
        m.phases
    );
}
