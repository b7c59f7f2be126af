//! Every shipped torpedo vehicle file works in the closed loop, whatever its fin groups are
//! called: `worlds/docking_lauv.toml` (an LAUV, fins grouped `rudder` and `elevator`) docks on
//! vision into a funnel sized for its 0.15 m hull, and the controllers' sorting of each vehicle's
//! fins into rudder and stern planes (shoal_control's closed-form lift moment) agrees with the
//! moments shoal_hydro's fin model actually makes.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use nalgebra::Vector6;
use shoal_control::{TorpedoFins, TorpedoParams};
use shoal_dynamics::DockingOutcome;
use shoal_sim::{NullRecorder, Sim, fin_geometry};
use shoal_world::SourceFile;
use shoal_world::vehicle::load_vehicle;
use shoal_world::world::{World, parse_world};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn lauv_world() -> World {
    let path = root().join("worlds/docking_lauv.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    parse_world(&SourceFile::from_text(path, text)).unwrap_or_else(|e| panic!("{e}"))
}

/// The shipped LAUV world, whole: captured without a rim strike, crossing the mouth plane within
/// the world's goal (≤ 0.15 m off the axis, ≤ 5° off its direction, truth), after homing, with
/// the estimator giving a pose on most frames taken beyond the blind distance.
#[test]
fn lauv_docks_on_vision() {
    let world = lauv_world();
    let mut sim = Sim::new(&world).unwrap();
    while !sim.finished() {
        sim.step(&mut NullRecorder).unwrap();
    }
    let m = &sim.docking_metrics().unwrap()[0];
    assert_eq!(m.outcome, DockingOutcome::Captured, "{m:?}");
    let lateral = m.lateral_error_at_mouth_m.unwrap();
    let heading = m.entry_heading_error_rad.unwrap().to_degrees();
    assert!(lateral <= 0.15, "lateral error at the mouth {lateral} m");
    assert!(heading <= 5.0, "entry heading error {heading}°");
    assert!(m.rim_strike_speed_mps.is_none(), "{m:?}");
    assert!(
        m.phases.iter().any(|p| p == "docking_homing"),
        "{:?}",
        m.phases
    );
    assert!(m.frames_beyond_blind > 30, "{m:?}");
    assert!(
        f64::from(m.detections_beyond_blind) >= 0.9 * f64::from(m.frames_beyond_blind),
        "{m:?}"
    );
}

/// For every vehicle file with fins: each fin the controllers put on the rudder channel, moved
/// by `gain × (+δ)` in shoal_hydro's fin model at 1 m/s ahead, turns the vehicle in yaw with the
/// sign the autopilot expects (`rudder_yaw_sign`) and much more than in pitch; each on the
/// elevator channel likewise in pitch. The REMUS 100 and the LAUV both get two fins per channel.
#[test]
fn fin_channels_agree_with_the_fin_model() {
    let autopilot = TorpedoParams::remus100();
    let mut checked = 0;
    for entry in std::fs::read_dir(root().join("worlds/vehicles")).unwrap() {
        let path = entry.unwrap().path();
        let v = load_vehicle(&path).unwrap_or_else(|e| panic!("{e}"));
        if v.params.fins.is_empty() {
            continue;
        }
        let geometry = fin_geometry(&v);
        let fins = TorpedoFins::classify(&geometry, &autopilot).unwrap();
        assert_eq!(fins.rudder.len(), 2, "{}", path.display());
        assert_eq!(fins.elevator.len(), 2, "{}", path.display());
        let ahead = Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let delta = 0.05;
        for (channel, axis, other, sign) in [
            (&fins.rudder, 5, 4, autopilot.rudder_yaw_sign),
            (&fins.elevator, 4, 5, autopilot.elevator_pitch_sign),
        ] {
            for c in channel {
                let f = &v.params.fins[c.index];
                let w = f.wrench(c.gain * delta, &ahead, v.params.water_density)
                    - f.wrench(0.0, &ahead, v.params.water_density);
                assert!(
                    w[axis] * sign > 0.0 && w[axis].abs() > 3.0 * w[other].abs(),
                    "{}: fin {} gain {}: moment {w}",
                    path.display(),
                    v.fin_names[c.index].0,
                    c.gain
                );
            }
        }
        checked += 1;
    }
    assert!(checked >= 2, "{checked} vehicle files with fins");
}
