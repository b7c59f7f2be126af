//! Added mass reaches rapier correctly: rapier's body carries only m + a share of M_A, the rest is
//! in the wrench we hand it, so the observed motion must follow the full Fossen mass matrix.
#![allow(clippy::unwrap_used)]
mod common;
use common::*;
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use shoal_hydro::{Damping, Hydrostatics, RigidBodyParams, VehicleModel, VehicleParams};

/// A neutrally buoyant body with CG = CB = origin, no damping, diagonal added mass
/// (Prestero's REMUS values).
fn plain() -> VehicleModel {
    VehicleModel::new(VehicleParams {
        rigid: RigidBodyParams {
            mass: 30.5,
            r_g: Vector3::zeros(),
            inertia_origin: Matrix3::from_diagonal(&Vector3::new(0.177, 3.45, 3.45)),
        },
        added_mass: Matrix6::from_diagonal(&Vector6::new(0.93, 35.5, 35.5, 0.0704, 4.88, 4.88)),
        damping: Damping::zero(),
        hydrostatics: Hydrostatics {
            weight: 299.0,
            buoyancy: 299.0,
            r_g: Vector3::zeros(),
            r_b: Vector3::zeros(),
        },
        water_density: RHO,
        thrusters: vec![],
        fins: vec![],
    })
    .unwrap()
}

/// Newton with added mass: a step force F along one body axis on a body at rest gives
/// u̇ = F / (m + X_u̇) (and likewise m + Y_v̇, m + Z_ẇ), whatever rapier's own mass is; a step
/// torque M gives ṗ = M / (I_x + K_ṗ) (and I_y + M_q̇, I_z + N_ṙ). Checked over 0.2 s (the
/// body is still slow, so the Coriolis terms stay negligible) in an attitude that mixes the
/// world axes, within 1 %.
#[test]
fn step_force_and_torque_follow_the_full_mass_matrix() {
    let m = 30.5;
    let inertia = [0.177, 3.45, 3.45];
    let added = [0.93, 35.5, 35.5, 0.0704, 4.88, 4.88];
    for axis in 0..6 {
        let (mut w, id) = world_with(
            plain(),
            pose(1.0, 2.0, 30.0, 10.0, -20.0, 40.0),
            Vector6::zeros(),
        );
        let mut tau = Vector6::zeros();
        tau[axis] = if axis < 3 { 10.0 } else { 0.5 };
        w.set_external_wrench(id, tau).unwrap();
        w.advance(0.2).unwrap();
        let s = w.vehicle_state(id).unwrap();
        let rigid = if axis < 3 { m } else { inertia[axis - 3] };
        let expected = tau[axis] / (rigid + added[axis]);
        let got = s.nu[axis] / 0.2;
        println!("axis {axis}: {got:.6} vs {expected:.6}");
        assert!(
            (got - expected).abs() < 0.01 * expected,
            "axis {axis}: {got} vs {expected}"
        );
    }
}

/// With the full REMUS added-mass matrix (the Y_ṙ = N_v̇ and Z_q̇ = M_ẇ couplings) and the CG
/// below the origin, a sway force also makes the body yaw and roll: the acceleration must be
/// M⁻¹ τ with M = M_RB + M_A, not τ / m per axis.
#[test]
fn coupled_added_mass_produces_coupled_acceleration() {
    let mut p = remus_params();
    p.hydrostatics.buoyancy = p.hydrostatics.weight;
    p.hydrostatics.r_g = nalgebra::Vector3::zeros();
    p.rigid.r_g = nalgebra::Vector3::zeros();
    let model = VehicleModel::new(p).unwrap();
    let expected = model.mass_inverse() * Vector6::new(0.0, 10.0, 0.0, 0.0, 0.0, 0.0);
    let (mut w, id) = world_with(model, pose(0.0, 0.0, 30.0, 0.0, 0.0, 0.0), Vector6::zeros());
    w.set_external_wrench(id, Vector6::new(0.0, 10.0, 0.0, 0.0, 0.0, 0.0))
        .unwrap();
    w.step().unwrap();
    let s = w.vehicle_state(id).unwrap();
    let got = s.nu / w.step_dt();
    assert!(expected[5].abs() > 1e-3, "the coupling exists");
    for i in [1, 5] {
        assert!(
            (got[i] - expected[i]).abs() < 0.01 * expected[i].abs(),
            "dof {i}: {} vs {}",
            got[i],
            expected[i]
        );
    }
}
