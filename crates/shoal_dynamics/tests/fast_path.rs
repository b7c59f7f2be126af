//! The free-flight fast path integrates exactly as rapier would.
#![allow(clippy::unwrap_used)]
mod common;
use common::*;
use nalgebra::Vector6;
use shoal_dynamics::{Dynamics, DynamicsConfig};

fn trajectory(fast: bool) -> Vec<(nalgebra::Isometry3<f64>, Vector6<f64>)> {
    let config = DynamicsConfig {
        free_flight_fast_path: fast,
        ..DynamicsConfig::default()
    };
    let mut w = Dynamics::new(config).unwrap();
    let id = w
        .add_vehicle(spec(
            "a",
            remus(),
            pose(0.0, 0.0, 20.0, 3.0, -2.0, 30.0),
            Vector6::new(1.2, 0.1, -0.05, 0.2, 0.05, -0.1),
        ))
        .unwrap();
    w.set_command(id, remus_command(N_TRIAL, 0.1, -0.05))
        .unwrap();
    let mut out = Vec::new();
    for _ in 0..60 {
        w.advance(1.0).unwrap();
        let s = w.vehicle_state(id).unwrap();
        out.push((s.world_from_body, s.nu));
    }
    out
}

/// Integration scheme equivalence: with nothing to touch, skipping rapier's pipeline and
/// integrating with its scheme (symplectic Euler per solver substep) must reproduce rapier's
/// trajectory of a turning, rolling REMUS over 60 s (about 70 m travelled): positions within
/// 10 µm and body velocities within 1e-6 m/s at every second. The two differ only in second-order
/// details of how a substep advances the rotation and the world-frame inertia, so they agree to
/// about 1e-7 relative even though the open-loop vehicle is unstable in pitch and yaw.
#[test]
fn fast_path_matches_rapier() {
    let a = trajectory(true);
    let b = trajectory(false);
    for (k, ((pa, na), (pb, nb))) in a.iter().zip(&b).enumerate() {
        let dp = (pa.translation.vector - pb.translation.vector).norm();
        let dv = (na - nb).amax();
        println!(
            "t {} s: position difference {dp:.3e} m, velocity {dv:.3e}",
            k + 1
        );
        assert!(dp < 1e-5 && dv < 1e-6, "at {} s: {dp} m, {dv} m/s", k + 1);
    }
}
