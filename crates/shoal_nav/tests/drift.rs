//! The model check: in a 600 s open-loop run (straight legs and turns at 1.5 m/s, a kinematic
//! truth in closed form — no physics), the horizontal drift of each class's dead reckoning,
//! as CEP50 over 20 seeds of the final error over the distance travelled, lies within a factor
//! of 2 of the figure the class claims (mid-grade DVL-aided INS: 0.2 % CEP, Tang et al. 2013;
//! magnetic DVL: 1 %, Hench & Rosman 2010). Also: the solution depends on the readings only.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Isometry3, Translation3, Vector3};
use shoal_math::pose::rotation_from_euler;
use shoal_nav::filter::DeadReckoning;
use shoal_nav::params::NavClass;
use shoal_nav::{NavParams, OnboardNav, TruthSample};

const SPEED_MPS: f64 = 1.5;
const DT_S: f64 = 0.05;
const DURATION_S: f64 = 600.0;
const DEPTH_M: f64 = 10.0;
const SEEDS: u64 = 20;

/// (duration s, turn rate rad/s): a staircase of legs joined by 90° turns at 3 °/s.
fn segments() -> Vec<(f64, f64)> {
    let r = 3f64.to_radians();
    vec![
        (120.0, 0.0),
        (30.0, r),
        (120.0, 0.0),
        (30.0, -r),
        (120.0, 0.0),
        (30.0, r),
        (150.0, 0.0),
    ]
}

/// Position (NED), heading and turn rate at `t`, in closed form per segment.
fn kinematics(t: f64) -> (Vector3<f64>, f64, f64) {
    let (mut x, mut y, mut psi) = (0.0, 0.0, 0.0);
    let mut t0 = 0.0;
    for (d, r) in segments() {
        let tau = (t - t0).clamp(0.0, d);
        let (nx, ny, npsi) = if r == 0.0 {
            (
                x + SPEED_MPS * tau * f64::cos(psi),
                y + SPEED_MPS * tau * f64::sin(psi),
                psi,
            )
        } else {
            let p1 = psi + r * tau;
            (
                x + SPEED_MPS / r * (p1.sin() - psi.sin()),
                y - SPEED_MPS / r * (p1.cos() - psi.cos()),
                p1,
            )
        };
        if t <= t0 + d {
            return (Vector3::new(nx, ny, DEPTH_M), npsi, r);
        }
        (x, y, psi) = (nx, ny, npsi);
        t0 += d;
    }
    (Vector3::new(x, y, DEPTH_M), psi, 0.0)
}

fn truth_at(t: f64, current_ned: Vector3<f64>, altitude_m: f64) -> TruthSample {
    let (p, psi, r) = kinematics(t);
    let q = rotation_from_euler(0.0, 0.0, psi);
    let v = Vector3::new(SPEED_MPS, 0.0, 0.0);
    TruthSample {
        world_from_body: Isometry3::from_parts(Translation3::from(p), q),
        velocity_body: v,
        water_velocity_body: v - q.inverse() * current_ned,
        angular_velocity_body: Vector3::new(0.0, 0.0, r),
        // Centripetal: toward the inside of the turn, body +y for a right turn.
        acceleration_body: Vector3::new(0.0, SPEED_MPS * r, 0.0),
        altitude_m: Some(altitude_m),
    }
}

struct Run {
    final_error_m: f64,
    max_error_m: f64,
    contacts: usize,
    bottom_lock_lost: bool,
}

fn run(params: &NavParams, seed: u64, altitude: impl Fn(f64) -> f64) -> Run {
    let current = Vector3::new(0.1, 0.15, 0.0);
    let mut nav = OnboardNav::start(*params, seed, &truth_at(0.0, current, altitude(0.0))).unwrap();
    let steps = (DURATION_S / DT_S).round() as u32;
    let mut max_error_m: f64 = 0.0;
    let mut final_error_m = 0.0;
    let mut contacts = 0;
    let mut bottom_lock_lost = false;
    for k in 0..=steps {
        let t = f64::from(k) * DT_S;
        let truth = truth_at(t, current, altitude(t));
        let out = nav.step(t, &truth);
        let err =
            (out.solution.position.xy() - truth.world_from_body.translation.vector.xy()).norm();
        max_error_m = max_error_m.max(err);
        final_error_m = err;
        contacts += usize::from(out.solution.contact);
        bottom_lock_lost |= !out.solution.bottom_lock;
    }
    Run {
        final_error_m,
        max_error_m,
        contacts,
        bottom_lock_lost,
    }
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    0.5 * (xs[(n - 1) / 2] + xs[n / 2])
}

const DISTANCE_M: f64 = SPEED_MPS * DURATION_S;

fn check_class(class: NavClass) -> f64 {
    let params = NavParams::for_class(class);
    let runs: Vec<Run> = (0..SEEDS).map(|s| run(&params, s, |_| 20.0)).collect();
    let cep = median(runs.iter().map(|r| r.final_error_m / DISTANCE_M).collect());
    let max = median(runs.iter().map(|r| r.max_error_m / DISTANCE_M).collect());
    println!(
        "{}: drift CEP50 {:.3} % of {DISTANCE_M} m (claim {:.3} %), median max {:.3} %",
        class.name(),
        cep * 100.0,
        params.claimed_drift_cep * 100.0,
        max * 100.0
    );
    assert!(
        cep >= params.claimed_drift_cep / 2.0 && cep <= params.claimed_drift_cep * 2.0,
        "{class:?}: drift {cep} vs claim {}",
        params.claimed_drift_cep
    );
    // Ordinary manoeuvres (0.08 m/s² in the turns) never trip the contact detector.
    assert!(runs.iter().all(|r| r.contacts == 0));
    assert!(runs.iter().all(|r| !r.bottom_lock_lost));
    cep
}

#[test]
fn mid_grade_drift_within_twice_its_claim() {
    check_class(NavClass::MidGradeDvlIns);
}

#[test]
fn magnetic_drift_within_twice_its_claim() {
    check_class(NavClass::MagneticDvl);
}

/// The exact class has no drift at all (up to the trapezoidal rule on the turns).
#[test]
fn exact_class_does_not_drift() {
    let r = run(&NavParams::for_class(NavClass::Exact), 0, |_| 20.0);
    assert!(r.max_error_m < 1e-3, "{}", r.max_error_m);
}

/// USBL fixes bound the error: the ROV class with fixes ends well inside its fixes' 3σ and far
/// below the same class dead-reckoning alone.
#[test]
fn usbl_fixes_bound_the_drift() {
    let with = NavParams::for_class(NavClass::Rov);
    let mut without = with;
    without.usbl = None;
    let fused = median(
        (0..SEEDS)
            .map(|s| run(&with, s, |_| 20.0).final_error_m)
            .collect(),
    );
    let dr = median(
        (0..SEEDS)
            .map(|s| run(&without, s, |_| 20.0).final_error_m)
            .collect(),
    );
    let (end, _, _) = kinematics(DURATION_S);
    let usbl = with.usbl.unwrap();
    let fix_sigma = usbl.sigma_floor_m + usbl.sigma_range_fraction * end.norm();
    println!("rov: final error with USBL {fused:.2} m (fix σ {fix_sigma:.2} m), without {dr:.2} m");
    assert!(fused < 3.0 * fix_sigma, "{fused} vs σ {fix_sigma}");
    assert!(fused < dr, "{fused} vs {dr}");
}

/// Beyond the DVL's range the vehicle keeps going on water track plus the current it learnt
/// while it had bottom lock: its error stays at the bottom-lock level, far below the 90 m that
/// ignoring the 0.18 m/s current over the 500 s without lock would give.
#[test]
fn bottom_lock_loss_falls_back_on_water_track_and_current() {
    let params = NavParams::for_class(NavClass::MidGradeDvlIns);
    let errs: Vec<f64> = (0..SEEDS)
        .map(|s| {
            let r = run(&params, s, |t| if t < 100.0 { 20.0 } else { 50.0 });
            assert!(r.bottom_lock_lost);
            r.final_error_m
        })
        .collect();
    let cep = median(errs) / DISTANCE_M;
    println!(
        "bottom lock lost after 100 s: drift CEP50 {:.3} %",
        cep * 100.0
    );
    assert!(cep < 3.0 * params.claimed_drift_cep, "{cep}");
}

/// The solution is a function of the readings only: replaying the recorded readings into a
/// fresh filter reproduces the onboard solution bit for bit, and a different truth that
/// produces the same readings (here: the same readings replayed while the truth is another
/// run's) cannot change it — the filter has no truth input to change.
#[test]
fn solution_depends_only_on_the_readings() {
    let params = NavParams::for_class(NavClass::MidGradeDvlIns);
    let current = Vector3::new(0.1, 0.15, 0.0);
    let launch = truth_at(0.0, current, 20.0);
    let mut nav = OnboardNav::start(params, 3, &launch).unwrap();
    let mut recorded = Vec::new();
    for k in 0..=2000 {
        let t = f64::from(k) * DT_S;
        recorded.push(nav.step(t, &truth_at(t, current, 20.0)));
    }
    let start = launch.world_from_body.translation.vector + params.initial_error.position_offset_m;
    let mut replay = DeadReckoning::new(params.filter, params.imu.contact_threshold_mps2, start);
    for out in &recorded {
        assert_eq!(replay.update(&out.readings), out.solution);
    }
    // A vehicle whose truth is different (another current, so other readings) ends elsewhere:
    // the check above could fail if the solution ignored the readings.
    let mut other = OnboardNav::start(params, 3, &launch).unwrap();
    let mut last = None;
    for k in 0..=2000 {
        let t = f64::from(k) * DT_S;
        last = Some(other.step(t, &truth_at(t, Vector3::new(-0.3, 0.0, 0.0), 60.0)));
    }
    assert_ne!(last.unwrap().solution, recorded.last().unwrap().solution);
}
