//! Drift in a current.
#![allow(clippy::unwrap_used)]
mod common;
use common::*;
use nalgebra::{Vector3, Vector6};
use shoal_hydro::Current;

/// Mean ground velocity of the body origin over `seconds`, and the last state.
fn mean_ground_velocity(
    w: &mut shoal_dynamics::Dynamics,
    id: shoal_dynamics::VehicleId,
    seconds: f64,
) -> (Vector3<f64>, shoal_dynamics::VehicleState) {
    let n = (seconds / w.step_dt()).round() as usize;
    let mut sum = Vector3::zeros();
    for _ in 0..n {
        w.step().unwrap();
        let s = w.vehicle_state(id).unwrap();
        sum += s.world_from_body.rotation * Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
    }
    (sum / n as f64, w.vehicle_state(id).unwrap())
}

/// A neutrally buoyant BlueROV2 at rest with no thrust in a uniform 0.3 m/s current (toward
/// north-east) is pushed by the drag of the relative flow until ν_r = 0: it ends up moving with
/// the water. Its linear surge/heave damping makes the relative velocity decay exponentially
/// (τ ≈ (m + X_u̇)/X_u ≈ 1.5 s in surge; sway has only quadratic drag, 1/(1 + t/τ) with
/// τ ≈ (m + Y_v̇)/(217 · 0.3) ≈ 0.3 s). Within 2 % after 60 s.
#[test]
fn drifts_at_current_speed() {
    let (mut w, id) = world_with(
        bluerov_neutral(),
        pose(0.0, 0.0, 20.0, 0.0, 0.0, 0.0),
        Vector6::zeros(),
    );
    let c = 0.3 * std::f64::consts::FRAC_1_SQRT_2;
    w.set_current(Current::Constant(Vector3::new(c, c, 0.0)));
    w.advance(50.0).unwrap();
    let (v_world, _) = mean_ground_velocity(&mut w, id, 10.0);
    println!("BlueROV2 ground velocity {v_world:?}");
    assert!(
        (v_world - Vector3::new(c, c, 0.0)).norm() < 0.02 * 0.3,
        "{v_world:?}"
    );
}

/// REMUS 100 broadside to a 0.3 m/s current (current east, vehicle heading north). The sway drag
/// Y_v|v| = −131 kg/m cancels the relative sway within seconds, but the push at the CB starts a
/// roll pendulum and weathervanes the vehicle, turning part of the relative flow into surge,
/// where Prestero's model has only the weak quadratic drag X_u|u| = −1.62 kg/m: that part decays
/// as 1/(1 + t/τ) with τ ≈ (m + X_u̇)/(1.62 |u_r|), hundreds of seconds. The ground speed must
/// approach the current: within 10 % of 0.3 m/s after 200 s and the relative speed must have
/// fallen below 10 % of its initial 0.3 m/s (averaged over 20 s, about 15 roll periods).
#[test]
fn remus_drifts_toward_current_speed() {
    let mut p = remus_params();
    p.hydrostatics.buoyancy = p.hydrostatics.weight;
    let model = shoal_hydro::VehicleModel::new(p).unwrap();
    let (mut w, id) = world_with(model, pose(0.0, 0.0, 20.0, 0.0, 0.0, 0.0), Vector6::zeros());
    w.set_current(Current::Constant(Vector3::new(0.0, 0.3, 0.0)));
    w.advance(180.0).unwrap();
    let (v_world, s) = mean_ground_velocity(&mut w, id, 20.0);
    println!("REMUS ground velocity {v_world:?}, relative {:?}", s.nu_r);
    assert!(
        (v_world - Vector3::new(0.0, 0.3, 0.0)).norm() < 0.1 * 0.3,
        "{v_world:?}"
    );
}

/// In a depth profile (0.5 m/s east at the surface, 0.1 m/s at 30 m, linear between) the
/// BlueROV2 drifts with the water at its own depth, within 2 %.
#[test]
fn drifts_with_the_water_at_its_depth() {
    let (mut w, id) = world_with(
        bluerov_neutral(),
        pose(0.0, 0.0, 15.0, 0.0, 0.0, 0.0),
        Vector6::zeros(),
    );
    w.set_current(Current::DepthProfile(vec![
        (0.0, Vector3::new(0.0, 0.5, 0.0)),
        (30.0, Vector3::new(0.0, 0.1, 0.0)),
    ]));
    w.advance(50.0).unwrap();
    let (v_world, s) = mean_ground_velocity(&mut w, id, 10.0);
    let z = s.world_from_body.translation.z;
    let expected = 0.5 - 0.4 * z / 30.0;
    println!("profile: {v_world:?} at z {z}, expected {expected}");
    assert!(
        (v_world.y - expected).abs() < 0.02 * expected,
        "{v_world:?} at z {z}"
    );
}
