//! The docking station: funnel, rim, cradle, contact events and the outcome rules.
#![allow(clippy::unwrap_used)]
mod common;
use common::*;
use nalgebra::Vector6;
use shoal_dynamics::{
    ContactTarget, DockingOutcome, DockingStationParams, Dynamics, DynamicsConfig, StationPart,
};

/// A station at 20 m depth whose mouth faces south (station +x = world −x), and a neutrally
/// buoyant REMUS heading north toward it at 0.5 m/s with `offset` m of lateral (east) offset,
/// its propeller holding about that speed (thrust = −X_u|u| · 0.5²).
fn attempt(
    offset: f64,
    seconds: f64,
) -> (
    Dynamics,
    Vec<shoal_dynamics::ContactEvent>,
    DockingStationParams,
) {
    let mut p = remus_params();
    p.hydrostatics.buoyancy = p.hydrostatics.weight;
    let model = shoal_hydro::VehicleModel::new(p).unwrap();
    let mut w = Dynamics::new(DynamicsConfig::default()).unwrap();
    let station = DockingStationParams::for_hull(pose(0.0, 0.0, 20.0, 0.0, 0.0, 180.0), 0.191);
    let sid = w.add_docking_station(station.clone()).unwrap();
    assert_eq!(sid.0, 0);
    let nose = remus_hull().nose().x;
    let start_x = -(station.mouth_x() + 1.5 + nose);
    let mut s = spec(
        "remus",
        model,
        pose(start_x, offset, 20.0, 0.0, 0.0, 0.0),
        Vector6::new(0.5, 0.0, 0.0, 0.0, 0.0, 0.0),
    );
    let rate = N_TRIAL * (1.62 * 0.25 / 3.86_f64).sqrt();
    s.actuators = Some(shoal_hydro::ActuatorState {
        thruster_rates: vec![rate],
        fin_angles: vec![0.0; 6],
    });
    let id = w.add_vehicle(s).unwrap();
    w.set_command(id, remus_command(rate, 0.0, 0.0)).unwrap();
    let mut events = Vec::new();
    for _ in 0..(seconds * 100.0) as usize {
        events.extend(w.step().unwrap().contacts);
    }
    (w, events, station)
}

/// Driven along the funnel axis the vehicle passes the mouth without touching the cone, its nose
/// reaches the cradle and stops against the back stop under its own thrust: the nose is inside the
/// cradle with a speed below the capture speed, so the attempt is *captured*.
#[test]
fn on_axis_is_captured() {
    let (w, events, _) = attempt(0.0, 12.0);
    let st = w
        .docking_status(shoal_dynamics::VehicleId(0), shoal_dynamics::StationId(0))
        .unwrap();
    println!("on axis: {st:?}, {} contact events", events.len());
    assert_eq!(st.outcome, DockingOutcome::Captured);
    assert!(!st.touched_rim);
    assert!(st.touched_cradle, "it rests against the back stop");
    assert!(st.captured_at.unwrap() > 3.0);
}

/// 0.5 m off axis the nose meets the rim (the mouth radius is 0.5 m): rapier reports a contact
/// that starts on the rim, the nose never enters, and the attempt is classified a *rim hit*.
#[test]
fn half_metre_off_axis_hits_the_rim() {
    let (w, events, _) = attempt(0.5, 8.0);
    let st = w
        .docking_status(shoal_dynamics::VehicleId(0), shoal_dynamics::StationId(0))
        .unwrap();
    println!("0.5 m off: {st:?}; events {events:?}");
    assert!(events.iter().any(|e| e.started
        && e.other
            == ContactTarget::Station {
                station: shoal_dynamics::StationId(0),
                part: StationPart::Rim
            }));
    assert_eq!(st.outcome, DockingOutcome::RimHit);
    assert!(!st.nose_entered);
}

/// 0.2 m off axis the nose enters the mouth, touches the cone and is guided toward the throat:
/// it *slides in* (and may go on to capture).
#[test]
fn slightly_off_axis_slides_in() {
    let (w, _, _) = attempt(0.2, 12.0);
    let st = w
        .docking_status(shoal_dynamics::VehicleId(0), shoal_dynamics::StationId(0))
        .unwrap();
    println!("0.2 m off: {st:?}");
    assert!(st.touched_cone);
    assert!(st.nose_entered);
    assert!(matches!(
        st.outcome,
        DockingOutcome::SlidIn | DockingOutcome::Captured
    ));
}
