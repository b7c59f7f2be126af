//! Controllers never read ground truth: a vehicle's onboard side (filters and controller) is a
//! function of the `Senses` its sensors stage hands it, and of nothing else.
//!
//! Run the docking world once and keep every `Senses` the docking vehicle received and every
//! command it gave. Then run a world whose truth differs — the station 0.6 m east and 0.4 m
//! deeper, the vehicle starting 0.5 m further out — while replaying the recorded `Senses` into
//! that vehicle: its commands must be the same, bit for bit. If anything on the controller side
//! read the physics (a pose, rapier's contact classification, the capture state) other than
//! through the sensors stage, the moved truth would change a command. The control run checks that
//! the change of truth is felt when the senses are live, so the comparison can fail.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use nalgebra::{Translation3, Vector3};
use shoal_control::ControlCommand;
use shoal_sim::{NullRecorder, Sim};
use shoal_world::SourceFile;
use shoal_world::world::{World, parse_world};

/// Simulated time of each run, s: the approach, with about 40 camera frames.
const RUN_S: f64 = 4.0;

/// The docking world with its camera at half resolution (the estimator still finds the lights).
fn world() -> World {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/docking.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut w = parse_world(&SourceFile::from_text(path, text)).unwrap_or_else(|e| panic!("{e}"));
    for v in &mut w.vehicles {
        if let Some(c) = v.camera.as_mut() {
            let k = &mut c.camera.intrinsics;
            k.width /= 2;
            k.height /= 2;
            k.fx /= 2.0;
            k.fy /= 2.0;
            k.cx /= 2.0;
            k.cy /= 2.0;
        }
    }
    w
}

/// The same world with different truth: the station moved, the vehicle starting elsewhere.
fn moved(mut w: World) -> World {
    let s = &mut w.stations[0].world_from_station;
    s.translation = Translation3::from(s.translation.vector + Vector3::new(0.0, 0.6, 0.4));
    let v = &mut w.vehicles[0].world_from_body;
    v.translation = Translation3::from(v.translation.vector + Vector3::new(-0.5, 0.0, 0.0));
    w
}

/// Step `sim` for [`RUN_S`]; the vehicle's command after every step.
fn commands(sim: &mut Sim<'_>) -> Vec<ControlCommand> {
    let mut rec = NullRecorder;
    let mut out = Vec::new();
    while sim.time() < RUN_S - 1e-9 {
        sim.step(&mut rec).unwrap();
        out.push(sim.last_command("remus").unwrap().clone());
    }
    out
}

#[test]
fn commands_depend_on_the_senses_only() {
    let base = world();
    let mut sim = Sim::new(&base).unwrap();
    sim.tap_senses("remus").unwrap();
    let recorded_commands = commands(&mut sim);
    let senses = sim.tapped_senses("remus").unwrap();
    assert_eq!(senses.len(), recorded_commands.len());
    assert!(
        senses.iter().filter(|s| !s.estimates.is_empty()).count() > 20,
        "the run saw the station: its senses carry camera estimates"
    );

    let other = moved(world());
    // Control: with live senses the moved truth changes the commands.
    let mut live = Sim::new(&other).unwrap();
    let live_commands = commands(&mut live);
    assert_ne!(
        live_commands, recorded_commands,
        "moving the station and the start must change what the live sensors report"
    );
    // The moved truth with the recorded senses: the same commands.
    let mut replayed = Sim::new(&other).unwrap();
    replayed.replay_senses("remus", senses).unwrap();
    let replayed_commands = commands(&mut replayed);
    assert_eq!(replayed_commands.len(), recorded_commands.len());
    for (k, (a, b)) in replayed_commands.iter().zip(&recorded_commands).enumerate() {
        assert_eq!(a, b, "step {k}: the command changed with the truth alone");
    }
}

/// A replay that runs out stops the run with an error naming the vehicle, not a panic.
#[test]
fn replay_that_runs_out_is_an_error() {
    let w = world();
    let mut sim = Sim::new(&w).unwrap();
    sim.replay_senses("remus", Vec::new()).unwrap();
    let e = sim.step(&mut NullRecorder).unwrap_err().to_string();
    assert!(e.contains("remus") && e.contains("ran out"), "{e}");
    assert!(sim.replay_senses("nobody", Vec::new()).is_err());
}
