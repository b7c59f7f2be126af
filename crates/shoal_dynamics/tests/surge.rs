//! REMUS 100 at the sea trial's propeller setting.
#![allow(clippy::unwrap_used)]
mod common;
use common::*;
use nalgebra::Vector6;

/// Surge balance: at steady speed the propeller thrust X_prop = 3.86 N equals the axial drag
/// −X_u|u| u² (X_u|u| = −1.62 kg/m) plus the drag of whatever angle of attack the free vehicle
/// settles at, so u → √(3.86/1.62) ≈ 1.54 m/s; Prestero's trial measured 1.51 m/s at 1500 rpm
/// and we require ±3 %. The propeller's reaction torque K_prop = −0.543 N m is balanced by the
/// righting moment W z_G sin φ, giving φ ≈ asin(−0.543 / (299 · 0.0196)) ≈ −5.3° (the trial
/// reports about −5°). The vehicle is trimmed neutral (B = W) as the trial's depth controller
/// did; it runs open loop, free in all six degrees of freedom.
#[test]
fn remus_settles_at_trial_speed_with_roll_offset() {
    let mut p = remus_params();
    p.hydrostatics.buoyancy = p.hydrostatics.weight;
    let model = shoal_hydro::VehicleModel::new(p).unwrap();
    let (mut w, id) = world_with(model, pose(0.0, 0.0, 20.0, 0.0, 0.0, 0.0), Vector6::zeros());
    w.set_command(id, remus_command(N_TRIAL, 0.0, 0.0)).unwrap();
    w.advance(90.0).unwrap();
    // Average over the last 30 s (the open-loop vehicle has a small pitch/yaw limit cycle).
    let mut u_sum = 0.0;
    let mut roll_sum = 0.0;
    let n = 3000;
    for _ in 0..n {
        w.step().unwrap();
        let s = w.vehicle_state(id).unwrap();
        u_sum += s.nu[0];
        roll_sum += s.world_from_body.rotation.euler_angles().0;
    }
    let u = u_sum / f64::from(n);
    let roll = (roll_sum / f64::from(n)).to_degrees();
    println!("steady surge {u:.4} m/s, roll {roll:.2} deg");
    assert!(
        (u - 1.51).abs() <= 0.03 * 1.51,
        "steady surge speed {u} m/s"
    );
    assert!((-7.5..=-4.0).contains(&roll), "steady roll {roll} deg");
}
