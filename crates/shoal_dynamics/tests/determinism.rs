//! Bit-for-bit repeatability.
#![allow(clippy::unwrap_used)]
mod common;
use common::*;
use nalgebra::{Vector3, Vector6};
use shoal_dynamics::{DockingStationParams, Dynamics, DynamicsConfig};

fn run() -> Vec<u64> {
    let mut w = Dynamics::new(DynamicsConfig::default()).unwrap();
    w.set_current(shoal_hydro::Current::Constant(Vector3::new(0.1, 0.05, 0.0)));
    let station = DockingStationParams::for_hull(pose(0.0, 0.0, 20.0, 0.0, 0.0, 180.0), 0.191);
    w.add_docking_station(station.clone()).unwrap();
    let start = -(station.mouth_x() + 1.0 + remus_hull().nose().x);
    let a = w
        .add_vehicle(spec(
            "a",
            remus(),
            pose(start, 0.15, 20.0, 0.0, 0.0, 0.0),
            Vector6::new(0.6, 0.0, 0.0, 0.0, 0.0, 0.0),
        ))
        .unwrap();
    let b = w
        .add_vehicle(spec(
            "b",
            remus(),
            pose(start - 3.0, 0.0, 20.3, 5.0, 2.0, 10.0),
            Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.1),
        ))
        .unwrap();
    w.set_command(a, remus_command(0.4 * N_TRIAL, 0.02, 0.0))
        .unwrap();
    w.set_command(b, remus_command(N_TRIAL, -0.05, 0.03))
        .unwrap();
    let mut bits = Vec::new();
    for _ in 0..1500 {
        let r = w.step().unwrap();
        bits.push(r.contacts.len() as u64);
        for id in [a, b] {
            let s = w.vehicle_state(id).unwrap();
            bits.extend(
                s.world_from_body
                    .translation
                    .vector
                    .iter()
                    .map(|x| x.to_bits()),
            );
            bits.extend(
                s.world_from_body
                    .rotation
                    .coords
                    .iter()
                    .map(|x| x.to_bits()),
            );
            bits.extend(s.nu.iter().map(|x| x.to_bits()));
        }
    }
    bits
}

/// The same world stepped twice from scratch (two vehicles, a current, fin commands, contacts
/// with the station) gives bitwise identical trajectories: no hidden state, no time or thread
/// dependence.
#[test]
fn two_runs_are_bitwise_equal() {
    let first = run();
    let second = run();
    assert_eq!(first.len(), second.len());
    assert!(first == second, "trajectories differ");
}
