//! Steady states of the pure Fossen model (no rapier): where the acceleration vanishes.
#![allow(clippy::unwrap_used)]

use nalgebra::{Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};
use shoal_hydro::{
    ActuatorState, Damping, FinParams, Hydrostatics, PresteroDamping, RigidBodyParams,
    ThrusterParams, VehicleModel, VehicleParams,
};

const N: f64 = 1500.0 * std::f64::consts::TAU / 60.0;

/// REMUS 100 after Prestero (2001), trimmed neutral, with its propeller and the body-lift and
/// fin surfaces (as in worlds/vehicles/remus100.toml).
fn remus() -> VehicleModel {
    let mut ma = Matrix6::from_diagonal(&Vector6::new(0.93, 35.5, 35.5, 0.0704, 4.88, 4.88));
    ma[(1, 5)] = -1.93;
    ma[(5, 1)] = -1.93;
    ma[(2, 4)] = 1.93;
    ma[(4, 2)] = 1.93;
    let r_g = Vector3::new(0.0, 0.0, 0.0196);
    let fin = |x: f64, span: Vector3<f64>, area: f64, slope: f64| FinParams {
        position: Vector3::new(x, 0.0, 0.0),
        span_axis: span,
        chord_axis: Vector3::x(),
        area,
        lift_slope: slope,
        drag_cd0: 0.0,
        drag_alpha2: 0.0,
        max_deflection: 0.24,
        max_rate: 0.5,
    };
    VehicleModel::new(VehicleParams {
        rigid: RigidBodyParams {
            mass: 30.5,
            r_g,
            inertia_origin: Matrix3::from_diagonal(&Vector3::new(0.177, 3.45, 3.45)),
        },
        added_mass: ma,
        damping: Damping::prestero(&PresteroDamping {
            Xuu: -1.62,
            Yvv: -131.0,
            Yrr: 0.632,
            Zww: -131.0,
            Zqq: -0.632,
            Kpp: -0.13,
            Mww: 3.18,
            Mqq: -188.0,
            Nvv: -3.18,
            Nrr: -94.0,
        }),
        hydrostatics: Hydrostatics {
            weight: 299.0,
            buoyancy: 299.0,
            r_g,
            r_b: Vector3::zeros(),
        },
        water_density: 1030.0,
        thrusters: vec![ThrusterParams {
            position: Vector3::new(-0.72, 0.0, 0.0),
            direction: Vector3::x(),
            thrust_coeff: 3.86 / (N * N),
            thrust_coeff_reverse: 3.86 / (N * N),
            torque_coeff: -0.543 / (N * N),
            time_constant: 0.2,
            max_rate: 1.1 * N,
            dead_band: 0.0,
        }],
        fins: vec![
            fin(-0.638, Vector3::z(), 0.003, 3.12),
            fin(-0.638, Vector3::y(), 0.003, 3.12),
            fin(-0.321, Vector3::z(), 0.0365, 1.2),
            fin(-0.321, Vector3::y(), 0.0365, 1.2),
        ],
    })
    .unwrap()
}

/// Surge and roll balance of the REMUS 100 at the trial's 1500 rpm: at u* = √(X_prop / −X_u|u|)
/// = √(3.86 / 1.62) ≈ 1.544 m/s and roll φ* = asin(K_prop / (W z_G)) ≈ −5.3°, with the fins at
/// zero incidence, the surge and roll accelerations vanish; 2 % faster the vehicle decelerates,
/// 2 % slower it accelerates (the equilibrium is stable in surge).
#[test]
fn remus_surge_and_roll_equilibrium() {
    let m = remus();
    let act = ActuatorState {
        thruster_rates: vec![N],
        fin_angles: vec![0.0; 4],
    };
    let u_star = (3.86_f64 / 1.62).sqrt();
    let phi_star = (-0.543_f64 / (299.0 * 0.0196)).asin();
    let q = UnitQuaternion::from_euler_angles(phi_star, 0.0, 0.0);
    let z = Vector6::zeros();
    let acc = |u: f64| {
        let nu = Vector6::new(u, 0.0, 0.0, 0.0, 0.0, 0.0);
        let tau = m.actuator_wrench(&act, &nu);
        m.acceleration(&q, &nu, &z, &z, &tau)
    };
    let a = acc(u_star);
    assert!(a[0].abs() < 1e-12, "surge acceleration {}", a[0]);
    assert!(a[3].abs() < 1e-9, "roll acceleration {}", a[3]);
    assert!(acc(1.02 * u_star)[0] < 0.0);
    assert!(acc(0.98 * u_star)[0] > 0.0);
    println!("u* = {u_star:.4} m/s, φ* = {:.2}°", phi_star.to_degrees());
}

/// Galilean invariance: a uniform current is only a moving frame. For any state, the
/// acceleration relative to the water in a current, ν̇_r = ν̇ − ν̇_c, must equal the acceleration
/// of the same relative motion ν_r in still water (the M_A ν̇_c term accounts for the current
/// turning in the body frame as the vehicle rotates). Checked with thrust, deflected fins, a
/// tilted attitude and a vehicle drifting with the water (ν_r = 0).
#[test]
fn a_uniform_current_is_a_moving_frame() {
    let m = remus();
    let act = ActuatorState {
        thruster_rates: vec![0.7 * N],
        fin_angles: vec![0.1, -0.05, 0.0, 0.0],
    };
    let current = shoal_hydro::Current::Constant(Vector3::new(0.2, -0.1, 0.05));
    let q = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7);
    let z = Vector6::zeros();
    for nu_r in [
        Vector6::zeros(),
        Vector6::new(1.2, 0.1, -0.05, 0.02, -0.03, 0.05),
        Vector6::new(-0.3, 0.4, 0.2, 0.3, 0.1, -0.2),
    ] {
        let omega = Vector3::new(nu_r[3], nu_r[4], nu_r[5]);
        let (nu_c, nu_c_dot) = current.body_velocity_and_rate(10.0, &q, &omega, 0.0);
        let nu = nu_r + nu_c;
        let tau = m.actuator_wrench(&act, &nu_r);
        let relative = m.acceleration(&q, &nu, &nu_c, &nu_c_dot, &tau) - nu_c_dot;
        let still = m.acceleration(&q, &nu_r, &z, &z, &m.actuator_wrench(&act, &nu_r));
        assert!(
            (relative - still).amax() < 1e-12,
            "{relative:?} vs {still:?}"
        );
    }
}
