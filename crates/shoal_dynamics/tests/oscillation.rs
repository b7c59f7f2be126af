//! Hydrostatic restoring and damping.
#![allow(clippy::unwrap_used)]
mod common;
use common::*;
use nalgebra::Vector6;

/// Complete elliptic integral of the first kind K(k) by the arithmetic–geometric mean.
fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0, (1.0 - k * k).sqrt());
    for _ in 0..30 {
        let (an, bn) = (0.5 * (a + b), (a * b).sqrt());
        a = an;
        b = bn;
    }
    std::f64::consts::PI / (2.0 * a)
}

/// A neutrally buoyant REMUS (B = W) with the CB z_G = 19.6 mm above the CG, released at rest
/// at 30° roll, is a pendulum: the righting moment is W z_G sin φ and the effective inertia is
/// 1 / (M⁻¹)_pp (I_x + K_ṗ, slightly reduced because the body is free to sway). Its period is
/// T = 4 √(I_eff / (W z_G)) K(sin 15°) (the large-amplitude pendulum), and the quadratic roll
/// damping K_p|p| makes every swing smaller than the one before.
#[test]
fn roll_oscillation_period_and_decay() {
    let mut p = remus_params();
    p.hydrostatics.buoyancy = p.hydrostatics.weight;
    let model = shoal_hydro::VehicleModel::new(p).unwrap();
    let i_eff = 1.0 / model.mass_inverse()[(3, 3)];
    let k_restoring = 299.0 * 0.0196;
    let phi0 = 30.0_f64.to_radians();
    let expected = 4.0 * (i_eff / k_restoring).sqrt() * elliptic_k((0.5 * phi0).sin());
    let (mut w, id) = world_with(
        model,
        pose(0.0, 0.0, 30.0, 30.0, 0.0, 0.0),
        Vector6::zeros(),
    );
    // Record roll and find the downward zero crossings (interpolated) and the peaks.
    let mut prev = 30.0_f64;
    let mut crossings = Vec::new();
    let mut peaks = Vec::new();
    let mut rising = false;
    let mut last_peak = 0.0_f64;
    for _ in 0..1000 {
        w.step().unwrap();
        let roll = w
            .vehicle_state(id)
            .unwrap()
            .world_from_body
            .rotation
            .euler_angles()
            .0
            .to_degrees();
        if prev > 0.0 && roll <= 0.0 {
            let t = w.time() - w.step_dt() * roll / (roll - prev);
            crossings.push(t);
        }
        if roll > prev {
            rising = true;
        } else if rising && roll < prev {
            rising = false;
            peaks.push(prev);
        }
        last_peak = last_peak.max(roll);
        prev = roll;
    }
    assert!(crossings.len() >= 4, "it oscillates: {crossings:?}");
    let period = crossings[1] - crossings[0];
    println!("period {period:.4} s, expected {expected:.4} s, peaks {peaks:?}");
    assert!(
        (period - expected).abs() < 0.02 * expected,
        "period {period} vs {expected}"
    );
    assert!(peaks.len() >= 3);
    assert!(
        peaks.windows(2).all(|p| p[1] < p[0]),
        "swings decay: {peaks:?}"
    );
    assert!(peaks[0] < 30.0);
}

/// A BlueROV2 2 % positively buoyant (B = 1.02 W) rises; at terminal speed the net buoyancy is
/// balanced by its heave damping, B − W = Z_w |w| + Z_w|w| w² (33 N s/m, 190 N s²/m²), so
/// |w| = (−33 + √(33² + 4 · 190 · 0.02 W)) / (2 · 190) ≈ 0.060 m/s. Within 1 %.
#[test]
fn positive_buoyancy_rises_at_terminal_speed() {
    let model = bluerov_neutral();
    let mut p = model.params().clone();
    let weight = p.hydrostatics.weight;
    p.hydrostatics.buoyancy = 1.02 * weight;
    let model = shoal_hydro::VehicleModel::new(p).unwrap();
    let (mut w, id) = world_with(model, pose(0.0, 0.0, 50.0, 0.0, 0.0, 0.0), Vector6::zeros());
    w.advance(30.0).unwrap();
    let s = w.vehicle_state(id).unwrap();
    let vz = (s.world_from_body.rotation * nalgebra::Vector3::new(s.nu[0], s.nu[1], s.nu[2])).z;
    let expected =
        -(-33.0 + (33.0_f64.powi(2) + 4.0 * 190.0 * 0.02 * weight).sqrt()) / (2.0 * 190.0);
    println!("BlueROV2 rise speed {vz:.5} m/s, expected {expected:.5}");
    assert!((vz - expected).abs() < 0.01 * expected.abs());
}

/// REMUS 100 2 % positive: the pure heave balance B − W = −Z_w|w| w² gives
/// |w| = √(0.02 W / 131) ≈ 0.214 m/s. The free vehicle does not rise quite straight: the Munk
/// moment (Z_ẇ − X_u̇) u w of any small surge turns it into a slow glide (a few degrees of pitch,
/// a few cm/s of surge) whose drag also resists the rise, so the vertical speed is slightly
/// lower; it must be within 3 % of the heave balance and never above it.
#[test]
fn remus_positive_buoyancy_rises_near_heave_balance() {
    let mut p = remus_params();
    p.hydrostatics.buoyancy = 1.02 * p.hydrostatics.weight;
    let model = shoal_hydro::VehicleModel::new(p).unwrap();
    let (mut w, id) = world_with(model, pose(0.0, 0.0, 50.0, 0.0, 0.0, 0.0), Vector6::zeros());
    w.advance(30.0).unwrap();
    let s = w.vehicle_state(id).unwrap();
    let vz = (s.world_from_body.rotation * nalgebra::Vector3::new(s.nu[0], s.nu[1], s.nu[2])).z;
    let expected = -(0.02 * 299.0 / 131.0_f64).sqrt();
    println!(
        "REMUS rise speed {vz:.5} m/s, heave balance {expected:.5}, nu {:?}",
        s.nu
    );
    assert!((vz - expected).abs() < 0.03 * expected.abs());
    assert!(vz.abs() <= expected.abs() * 1.001);
}
