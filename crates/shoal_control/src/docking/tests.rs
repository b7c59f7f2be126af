//! Tests of the docking controller on the kinematic torpedo and holonomic models of
//! `crate::testsim`, with the relative-pose filter on simulated vision.

use super::*;
use crate::controller::ControlEvents;
use crate::filter::{Covariance12, FilterGeometry, FilterParams, RelativePoseFilter};
use crate::testsim::{Torpedo, Vehicle, Vision};
use nalgebra::UnitQuaternion;
use shoal_math::Pose;
use shoal_math::wrap_pi;

const MOUTH_RADIUS: f64 = 0.4;
/// Width of the station's face outside the mouth in the test world (its rim), m.
const RIM_WIDTH: f64 = 1.0;

/// Result of a docking run.
struct Run {
    controller: DockingController,
    /// Lateral offset and heading error (rad) when the nose crossed the mouth plane, if it did.
    at_mouth: Option<(f64, f64)>,
    final_command: Option<ControlCommand>,
    /// Every status note, in order.
    notes: Vec<String>,
    /// Steps on which the test world reported a rim contact.
    contacts: u32,
}

/// A docking run on the kinematic torpedo model: station at (0, 0, 5) with its axis north, the
/// vehicle `start` with heading `yaw`. The test world reports capture when the nose crosses
/// the mouth plane within the mouth radius, and contact (a rim strike) when it would cross
/// the rim, a ring `RIM_WIDTH` wide outside it: the rim then holds the vehicle where it was. `occluded(t)` hides the lights; `bias` shifts every estimate sideways in the
/// camera frame (m).
fn run(
    start: Vehicle,
    autopilot: Autopilot,
    params: &DockingParams,
    seconds: f64,
    occluded: &dyn Fn(f64, DockingPhase) -> bool,
    bias: f64,
    seed: u64,
) -> Run {
    let dt = 0.05;
    let station = Pose::translation(0.0, 0.0, 5.0);
    let g = FilterGeometry {
        body_from_camera: FilterGeometry::forward_camera(0.6, 0.0).body_from_camera,
        target_from_pattern: Pose::identity(),
    };
    let mut vision = Vision::new(g, seed);
    // The test camera sees nothing closer than 1 m.
    vision.min_range = 1.0;
    let mut filter = RelativePoseFilter::new(FilterParams::station(), g, 0).unwrap();
    let mut c = DockingController::new(*params, autopilot).unwrap();
    let mut v = start;
    let mut at_mouth = None;
    let mut captured = false;
    let mut contact = false;
    let mut final_command = None;
    let mut notes = Vec::new();
    let mut contacts = 0;
    for k in 0..(seconds / dt) as usize {
        let t = k as f64 * dt;
        let nav = v.nav();
        filter.propagate(t, &nav).unwrap();
        for mut m in vision.step(k, t, &v.pose(), &station, !occluded(t, c.phase())) {
            m.camera_from_pattern.translation.vector.x += bias;
            filter.update(&m).unwrap();
        }
        let tracks: Vec<_> = filter.output().into_iter().collect();
        let out = c.step(&ControlInput {
            t,
            dt,
            nav: &nav,
            tracks: &tracks,
            events: ControlEvents { contact, captured },
        });
        final_command = Some(out.command.clone());
        notes.extend(out.status.notes.iter().cloned());
        if captured || c.phase() == DockingPhase::Failed {
            break;
        }
        let before = v.clone();
        v.step(&out.command, dt);
        // The test world's capture sensor and rim.
        let nose = v.pose() * nalgebra::Point3::from(params.capture_point_in_body);
        let lateral = nose.y.hypot(nose.z - 5.0);
        let crossed = nose.x <= 0.0 && nose.x > -0.5;
        if crossed && at_mouth.is_none() {
            at_mouth = Some((lateral, wrap_pi(v.yaw() - std::f64::consts::PI)));
        }
        captured = crossed && lateral <= MOUTH_RADIUS;
        contact = crossed && lateral > MOUTH_RADIUS && lateral < MOUTH_RADIUS + RIM_WIDTH;
        if contact {
            contacts += 1;
            // The rim is solid: the vehicle's nose stays where it struck it (it may turn away).
            if let (Vehicle::T(now), Vehicle::T(was)) = (&mut v, &before) {
                now.pos = was.pos;
                now.u = now.u.min(0.0);
            }
        }
        if nose.x > 0.5 {
            at_mouth = None;
        }
    }
    Run {
        controller: c,
        at_mouth,
        final_command,
        notes,
        contacts,
    }
}

fn torpedo(p: Vector3<f64>, yaw: f64) -> Vehicle {
    Vehicle::T(Torpedo::new(p, yaw, 1.0))
}

/// A fully actuated vehicle (BlueROV2-Heavy-like model, thrust allocation) docks from 5 m
/// out, 0.8 m lateral and 25° heading error with the BlueROV2 defaults: approach → align →
/// homing → captured, entering within 0.15 m of the axis.
#[test]
fn fully_actuated_docks() {
    use DockingPhase::*;
    let r = run(
        Vehicle::H(crate::testsim::Holonomic::new(
            Vector3::new(5.0, 0.8, 5.3),
            std::f64::consts::PI - 25f64.to_radians(),
        )),
        Autopilot::bluerov2_heavy().unwrap(),
        &DockingParams::bluerov2_heavy(0),
        120.0,
        &|_, _| false,
        0.0,
        4,
    );
    assert_eq!(
        r.controller.history(),
        &[Searching, Approach, Align, Homing, Captured]
    );
    let (lat, _) = r.at_mouth.unwrap();
    eprintln!("fully actuated: lateral at mouth {lat:.3} m");
    assert!(lat <= 0.15, "lateral {lat}");
}

/// The docking start (10 m out, 1 m lateral, 20° heading error) on vision (10 Hz,
/// 0.1 s latency, ±30° camera cone, blind closer than 1 m): the controller goes
/// searching → approach → align → homing → captured, entering with a lateral error
/// ≤ 0.15 m and a heading error ≤ 5°, and stops its propeller once captured.
#[test]
fn docks_from_offset_start() {
    use DockingPhase::*;
    let yaw = std::f64::consts::PI + 20f64.to_radians();
    let r = run(
        torpedo(Vector3::new(10.0, 1.0, 5.0), yaw),
        Autopilot::remus100().unwrap(),
        &DockingParams::remus100(0),
        80.0,
        &|_, _| false,
        0.0,
        1,
    );
    assert_eq!(
        r.controller.history(),
        &[Searching, Approach, Align, Homing, Captured]
    );
    let (lat, head) = r.at_mouth.unwrap();
    eprintln!(
        "lateral at mouth {lat:.3} m, heading error {:.2}°",
        head.to_degrees()
    );
    assert!(lat <= 0.15, "lateral {lat}");
    assert!(head.abs() <= 5f64.to_radians(), "heading {head}");
    assert!(matches!(
        r.final_command,
        Some(ControlCommand::Torpedo { propeller_rate, .. }) if propeller_rate == 0.0
    ));
}

/// Losing the estimate during the final approach aborts: an occlusion starting 1 s into
/// homing (outside the blind zone) and lasting 6 s makes the vehicle abort, back off to the
/// standoff point, re-orient on the station, retry once and then dock.
#[test]
fn aborts_on_lost_estimate_then_retries_and_docks() {
    use DockingPhase::*;
    let yaw = std::f64::consts::PI;
    let window = std::cell::Cell::new(None::<f64>);
    let occluded = |t: f64, phase: DockingPhase| {
        if phase == Homing && window.get().is_none() {
            window.set(Some(t + 1.0));
        }
        window.get().is_some_and(|t0| t >= t0 && t < t0 + 6.0)
    };
    let r = run(
        torpedo(Vector3::new(12.0, 0.3, 5.0), yaw),
        Autopilot::remus100().unwrap(),
        &DockingParams::remus100(0),
        240.0,
        &occluded,
        0.0,
        2,
    );
    let h = r.controller.history();
    eprintln!("{h:?}");
    assert_eq!(
        &h[..7],
        &[
            Searching, Approach, Align, Homing, BackOff, Reorient, Approach
        ]
    );
    assert_eq!(h.last(), Some(&Captured));
    assert_eq!(r.controller.retries(), 1);
    assert!(r.notes.iter().any(|n| n.contains("station estimate lost")));
}

/// Giving up: when every estimate is 1.2 m off sideways, the vehicle homes on the wrong
/// axis and strikes the rim (contact without capture); no retry docks, and after
/// `max_retries` = 2 retries the docking fails and the propeller stops. In this test model
/// the loop back ends 6 m off the axis inside the vehicle's turning circle (radius about
/// 8 m at 1 m/s, given as `turn_radius`): the re-orientation flies straight on until the
/// mouth is clear of it and then faces the station, so no retry is lost to a
/// re-orientation timeout. With the check off (`turn_radius` 0) the re-orientation circles
/// the station until its timeout.
#[test]
fn gives_up_after_max_retries() {
    use DockingPhase::*;
    let attempt = |turn_radius: f64| {
        let params = DockingParams {
            max_retries: 2,
            turn_radius,
            ..DockingParams::remus100(0)
        };
        run(
            torpedo(Vector3::new(10.0, 0.0, 5.0), std::f64::consts::PI),
            Autopilot::remus100().unwrap(),
            &params,
            600.0,
            &|_, _| false,
            1.2,
            3,
        )
    };
    // The test model's steady turn at 1 m/s and full rudder: r = 1.2 · 13.6° · (1/1.5)².
    let model_radius = 1.0 / (1.2 * 13.6f64.to_radians() / 2.25);
    let r = attempt(model_radius);
    let h = r.controller.history();
    eprintln!("{h:?}");
    assert_eq!(h.last(), Some(&Failed));
    assert_eq!(r.controller.retries(), 2);
    let aborts = r
        .notes
        .iter()
        .filter(|n| n.contains("→ docking_backoff") || n.contains("→ docking_failed"))
        .collect::<Vec<_>>();
    assert_eq!(aborts.len(), 3, "{:?}", r.notes);
    // Held at the rim, the camera is too close to see the lights: the track goes stale before
    // the latch is overdue, and either ends the attempt.
    assert!(
        aborts[0].contains("contact without capture")
            || aborts[0].contains("station estimate lost"),
        "{aborts:?}"
    );
    assert!(r.contacts > 0, "the first attempt struck the rim");
    assert!(
        !aborts.iter().any(|n| n.contains("not re-acquired")),
        "{aborts:?}"
    );
    assert_eq!(h.iter().filter(|p| **p == Approach).count(), 3, "{h:?}");
    assert!(!h.contains(&Captured));
    assert!(matches!(
        r.final_command,
        Some(ControlCommand::Torpedo { propeller_rate, .. }) if propeller_rate == 0.0
    ));
    let circling = attempt(0.0);
    assert!(
        circling
            .notes
            .iter()
            .any(|n| n.contains("station not re-acquired")),
        "{:?}",
        circling.notes
    );
}

/// A synthetic station track: station `ahead` m north of the vehicle (at the origin, heading
/// north) and `lateral` m east, its axis pointing south at the vehicle.
fn station_track(ahead: f64, lateral: f64, staleness: f64, state: TrackState) -> TrackOutput {
    let p = Vector3::new(ahead, lateral, 0.0);
    TrackOutput {
        target: 0,
        t: 0.0,
        state,
        position: p,
        position_body: p,
        velocity: Vector3::zeros(),
        relative_velocity: Vector3::zeros(),
        nav_from_target: UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::PI),
        angular_velocity: Vector3::zeros(),
        covariance: Covariance12::identity() * 1e-4,
        position_sigma: 0.02,
        staleness,
        consecutive_rejections: 0,
    }
}

fn step(c: &mut DockingController, t: f64, tr: Option<TrackOutput>) -> ControlOutput {
    let nav = crate::Navigation::default();
    let tracks: Vec<_> = tr.into_iter().collect();
    c.step(&ControlInput {
        t,
        dt: 0.05,
        nav: &nav,
        tracks: &tracks,
        events: ControlEvents::default(),
    })
}

/// State-machine transitions on synthetic tracks: tracked → approach; within the align
/// distance → align; aligned → homing; an approach off the cone (1 m lateral at 2.6 m, where
/// the corridor is max(0.4, 2.6·tan 15°) = 0.70 m) aborts with "left the cone"; a stale
/// estimate in approach aborts; a stale one inside the blind zone during homing does not
/// (until the terminal coast time); a contact without capture aborts; capture ends it.
#[test]
fn transitions_on_synthetic_tracks() {
    use DockingPhase::*;
    let mk = || {
        DockingController::new(DockingParams::remus100(0), Autopilot::remus100().unwrap()).unwrap()
    };
    let mut c = mk();
    step(
        &mut c,
        0.0,
        Some(station_track(10.0, 0.0, 0.0, TrackState::Tracking)),
    );
    assert_eq!(c.phase(), Approach);
    step(
        &mut c,
        0.1,
        Some(station_track(8.0, 0.0, 0.0, TrackState::Tracking)),
    );
    assert_eq!(c.phase(), Align);
    step(
        &mut c,
        0.2,
        Some(station_track(7.0, 0.1, 0.0, TrackState::Tracking)),
    );
    assert_eq!(c.phase(), Homing);
    let out = step(
        &mut c,
        0.3,
        Some(station_track(3.265, 1.0, 0.0, TrackState::Tracking)),
    );
    assert_eq!(c.phase(), BackOff);
    assert!(out.status.notes.iter().any(|n| n.contains("left the cone")));
    assert_eq!(out.status.mode.as_str(), "docking_backoff");

    let mut c = mk();
    step(
        &mut c,
        0.0,
        Some(station_track(10.0, 0.0, 0.0, TrackState::Tracking)),
    );
    let out = step(
        &mut c,
        0.1,
        Some(station_track(10.0, 0.0, 1.5, TrackState::Tracking)),
    );
    assert_eq!(c.phase(), BackOff);
    assert!(out.status.notes.iter().any(|n| n.contains("estimate lost")));

    let mut c = mk();
    step(
        &mut c,
        0.0,
        Some(station_track(10.0, 0.0, 0.0, TrackState::Tracking)),
    );
    step(
        &mut c,
        0.1,
        Some(station_track(8.0, 0.0, 0.0, TrackState::Tracking)),
    );
    step(
        &mut c,
        0.2,
        Some(station_track(7.0, 0.0, 0.0, TrackState::Tracking)),
    );
    assert_eq!(c.phase(), Homing);
    // Nose 1.0 m from the mouth (capture point 0.665 m ahead, inside the 2 m blind zone),
    // estimate 2 s old: coast on.
    step(
        &mut c,
        0.3,
        Some(station_track(1.665, 0.0, 2.0, TrackState::Tracking)),
    );
    assert_eq!(c.phase(), Homing);
    // … but not beyond the terminal coast time.
    step(
        &mut c,
        0.4,
        Some(station_track(1.665, 0.0, 4.5, TrackState::Tracking)),
    );
    assert_eq!(c.phase(), BackOff);
    // A contact without capture (a rim strike) aborts once the latch is overdue.
    let mut c = mk();
    step(
        &mut c,
        0.0,
        Some(station_track(10.0, 0.0, 0.0, TrackState::Tracking)),
    );
    let nav = crate::Navigation::default();
    let tracks = [station_track(9.0, 0.0, 0.0, TrackState::Tracking)];
    let at = |c: &mut DockingController, t: f64, contact: bool| {
        c.step(&ControlInput {
            t,
            dt: 0.05,
            nav: &nav,
            tracks: &tracks,
            events: ControlEvents {
                contact,
                captured: false,
            },
        })
    };
    at(&mut c, 0.1, true);
    let wait = c.params.latch_wait_s;
    at(&mut c, 0.1 + 0.5 * wait, false);
    assert_ne!(c.phase(), BackOff, "still waiting for the latch");
    let out = at(&mut c, 0.1 + wait, false);
    assert_eq!(c.phase(), BackOff);
    assert!(
        out.status
            .notes
            .iter()
            .any(|n| n.contains("contact without capture"))
    );
    // Capture ends it from any phase.
    let out = c.step(&ControlInput {
        t: 0.2,
        dt: 0.05,
        nav: &nav,
        tracks: &tracks,
        events: ControlEvents {
            contact: true,
            captured: true,
        },
    });
    assert_eq!(c.phase(), Captured);
    assert_eq!(out.status.mode, Mode::Docking(Captured));
    assert!(
        DockingParams {
            cone_half_angle: 2.0,
            ..DockingParams::remus100(0)
        }
        .validate()
        .unwrap_err()
        .to_string()
        .contains("cone_half_angle")
    );
}

/// A torpedo vehicle wedged after an abort (it does not move over ground although asked to
/// go ahead) goes astern after `stall_time_s`, for `astern_time_s`, then goes ahead again;
/// and it brakes on the loop only after an abort off the mouth.
#[test]
fn wedged_torpedo_goes_astern_then_resumes() {
    use DockingPhase::*;
    let p = DockingParams::remus100(0);
    let mut c = DockingController::new(p, Autopilot::remus100().unwrap()).unwrap();
    let nav = crate::Navigation::default();
    // Tracked 3 m ahead, 1 m off the axis (off the mouth), then a contact: abort.
    step(
        &mut c,
        0.0,
        Some(station_track(3.0, 1.0, 0.0, TrackState::Tracking)),
    );
    for (t, contact) in [(0.05, true), (0.05 + p.latch_wait_s, false)] {
        c.step(&ControlInput {
            t,
            dt: 0.05,
            nav: &nav,
            tracks: &[station_track(3.0, 1.0, 0.0, TrackState::Tracking)],
            events: ControlEvents {
                contact,
                captured: false,
            },
        });
    }
    assert_eq!(c.phase(), BackOff);
    assert!(
        c.brake_on_loop,
        "aborted 1 m off the axis, beyond the mouth radius"
    );
    let rate = |out: &ControlOutput| match out.command {
        ControlCommand::Torpedo { propeller_rate, .. } => propeller_rate,
        ControlCommand::Thrusters { .. } => f64::NAN,
    };
    let mut first_astern = None;
    let mut ahead_again = None;
    let mut t = 0.1 + p.latch_wait_s;
    while t < 20.0 + p.latch_wait_s {
        let out = step(&mut c, t, None);
        let r = rate(&out);
        if r < 0.0 && first_astern.is_none() {
            first_astern = Some(t);
            assert!(out.status.notes.iter().any(|n| n.contains("stalled")));
        }
        if r > 0.0 && first_astern.is_some() && ahead_again.is_none() {
            ahead_again = Some(t);
        }
        t += 0.05;
    }
    let t_astern = first_astern.expect("never went astern");
    assert!(
        (t_astern - (0.1 + p.latch_wait_s + p.stall_time_s)).abs() < 0.1,
        "astern at {t_astern} s"
    );
    let resumed = ahead_again.expect("never went ahead again");
    assert!(
        resumed >= t_astern + p.astern_time_s - 0.1,
        "ahead at {resumed} s"
    );
    // An abort on the axis (lost estimate, inside the mouth radius) does not brake.
    let mut c = DockingController::new(p, Autopilot::remus100().unwrap()).unwrap();
    step(
        &mut c,
        0.0,
        Some(station_track(3.0, 0.1, 0.0, TrackState::Tracking)),
    );
    step(
        &mut c,
        0.05,
        Some(station_track(3.0, 0.1, 5.0, TrackState::Lost)),
    );
    assert_eq!(c.phase(), BackOff);
    assert!(!c.brake_on_loop);
}
