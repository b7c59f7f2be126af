//! Passivity: without input the mechanical energy can only fall.
#![allow(clippy::unwrap_used)]
mod common;
use common::*;
use nalgebra::Vector6;
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};

/// With no thrust, no current and no contacts, the energy E = ½ νᵀ M_RB ν + ½ νᵀ M_A ν + U
/// (U the potential of weight and buoyancy) obeys dE/dt = −νᵀ D(ν) ν − (fin drag power) ≤ 0:
/// C_RB and C_A are skew-symmetric and fin lift is perpendicular to the flow, so they do no
/// work. Checked over 600 s at 100 Hz for REMUS 100, as built (7 N positive, it rises) and
/// trimmed neutral (then only kinetic energy and the roll/pitch pendulum remain), with random
/// initial velocities from three seeds. The step-to-step energy may wobble by the integrator's
/// O(dt²) error in the restoring pendulum, so we require E(t) ≤ E(0) + 1e-3·|E(0)| at every
/// step, E(600 s) < E(0), and E never higher than 0.1 % of E(0) above its value 10 s earlier.
#[test]
fn energy_never_grows_without_input() {
    for (seed, neutral) in [(1_u64, false), (2, false), (3, true), (4, true), (5, true)] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut nu = Vector6::zeros();
        for i in 0..6 {
            let scale = if i < 3 { 1.0 } else { 0.5 };
            nu[i] = scale * (2.0 * rng.random::<f64>() - 1.0);
        }
        let mut p = remus_params();
        if neutral {
            p.hydrostatics.buoyancy = p.hydrostatics.weight;
        }
        let model = shoal_hydro::VehicleModel::new(p).unwrap();
        let (mut w, _) = world_with(model, pose(0.0, 0.0, 100.0, 0.0, 0.0, 0.0), nu);
        let e0 = w.total_energy().unwrap();
        let scale = e0.abs().max(1.0);
        let mut history = Vec::with_capacity(60_001);
        history.push(e0);
        let mut max_excess = f64::NEG_INFINITY;
        for _ in 0..60_000 {
            w.step().unwrap();
            let e = w.total_energy().unwrap();
            max_excess = max_excess.max(e - e0);
            assert!(
                e <= e0 + 1e-3 * scale,
                "seed {seed}: E rose from {e0} to {e} at t = {}",
                w.time()
            );
            if history.len() >= 1000 {
                let before = history[history.len() - 1000];
                assert!(
                    e <= before + 1e-3 * scale,
                    "seed {seed}: E rose over 10 s at t = {}",
                    w.time()
                );
            }
            history.push(e);
        }
        let e_end = *history.last().unwrap();
        println!(
            "seed {seed} neutral {neutral}: nu0 {nu:?}, E0 {e0:.4} J, E(600 s) {e_end:.4} J, max excess over E0 {max_excess:.3e} J"
        );
        assert!(e_end < e0);
    }
}
