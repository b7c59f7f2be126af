//! Conversions to Python: JSON values to Python objects (dicts, lists, floats), and the loop's
//! observation, truth and tracks as JSON values with documented keys (SI units, radians, NED
//! world axes, body forward-right-down; quaternions `[w, x, y, z]`).

use nalgebra::{UnitQuaternion, Vector3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::{Value, json};
use shoal_control::{ControlCommand, Navigation, PoseMeasurement, TrackOutput, TrackState};
use shoal_sim::{Observation, VehicleTruth, WatchedKind, WatchedObservation};
use shoal_world::vehicle::RPM;

/// A JSON value as a Python object (`null` → `None`; integers stay `int`).
pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(to_py(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A float that JSON can hold (non-finite values become `null`, i.e. `None`).
fn f(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

fn v3(v: &Vector3<f64>) -> Value {
    Value::Array(vec![f(v.x), f(v.y), f(v.z)])
}

fn quat(q: &UnitQuaternion<f64>) -> Value {
    Value::Array(vec![f(q.w), f(q.i), f(q.j), f(q.k)])
}

fn rotation_rows(q: &UnitQuaternion<f64>) -> Value {
    let m = q.to_rotation_matrix();
    let m = m.matrix();
    Value::Array(
        (0..3)
            .map(|i| Value::Array((0..3).map(|j| f(m[(i, j)])).collect()))
            .collect(),
    )
}

/// The vehicle's own navigation.
pub fn nav(n: &Navigation) -> Value {
    let (roll, pitch, yaw) = n.euler();
    json!({
        "position": v3(&n.position),
        "depth": f(n.depth),
        "attitude": quat(&n.attitude),
        "roll": f(roll),
        "pitch": f(pitch),
        "yaw": f(yaw),
        "velocity_body": v3(&n.velocity_body),
        "angular_velocity_body": v3(&n.angular_velocity_body),
        "water_velocity_body": n.water_velocity_body.as_ref().map_or(Value::Null, v3),
    })
}

fn state(s: TrackState) -> &'static str {
    match s {
        TrackState::Tentative => "tentative",
        TrackState::Tracking => "tracking",
        TrackState::Lost => "lost",
    }
}

/// A filtered track of a watched target.
pub fn track(t: &TrackOutput) -> Value {
    let diag: Vec<Value> = (0..12).map(|i| f(t.covariance[(i, i)])).collect();
    json!({
        "target": t.target,
        "t": f(t.t),
        "state": state(t.state),
        "position": v3(&t.position),
        "position_body": v3(&t.position_body),
        "velocity": v3(&t.velocity),
        "relative_velocity": v3(&t.relative_velocity),
        "attitude": quat(&t.nav_from_target),
        "target_yaw": f(t.target_yaw()),
        "angular_velocity": v3(&t.angular_velocity),
        "range": f(t.range()),
        "bearing_body": f(t.bearing_body()),
        "position_sigma": f(t.position_sigma),
        "covariance_diag": diag,
        "staleness": f(t.staleness),
        "consecutive_rejections": t.consecutive_rejections,
    })
}

/// A raw pose estimate as delivered to the filter.
pub fn measurement(m: &PoseMeasurement) -> Value {
    let p = &m.camera_from_pattern;
    json!({
        "stamp": f(m.stamp),
        "translation": v3(&p.translation.vector),
        "rotation": rotation_rows(&p.rotation),
        "covariance_diag": m
            .covariance
            .map_or(Value::Null, |c| Value::Array((0..6).map(|i| f(c[(i, i)])).collect())),
    })
}

fn kind(k: WatchedKind) -> &'static str {
    match k {
        WatchedKind::Station => "station",
        WatchedKind::Vehicle => "vehicle",
    }
}

/// One watched target: identity, filtered track, last raw estimate, counts.
pub fn watched(w: &WatchedObservation, track_value: Option<&TrackOutput>) -> Value {
    json!({
        "target": w.target,
        "name": w.name,
        "kind": kind(w.kind),
        "track": track_value.map_or(Value::Null, track),
        "last_estimate": w.last_estimate.as_ref().map_or(Value::Null, measurement),
        "frames": w.frames,
        "detections": w.detections,
    })
}

/// A command as actuator demands in the units a Python controller gives them.
pub fn command(c: &ControlCommand) -> Value {
    match c {
        ControlCommand::Torpedo {
            propeller_rate,
            rudder,
            elevator,
        } => json!({
            "propeller_rpm": f(propeller_rate / RPM),
            "rudder_deg": f(rudder.to_degrees()),
            "stern_deg": f(elevator.to_degrees()),
        }),
        ControlCommand::Thrusters { rotor_rate, .. } => json!({
            "thrusters_rpm": rotor_rate.iter().map(|r| f(r / RPM)).collect::<Vec<_>>(),
        }),
    }
}

/// What a closed-loop vehicle knows (never truth).
pub fn observation(name: &str, o: &Observation) -> Value {
    json!({
        "t": f(o.t),
        "vehicle": name,
        "nav": o.nav.as_ref().map_or(Value::Null, nav),
        "watched": o.watched.iter().map(|w| watched(w, w.track.as_ref())).collect::<Vec<_>>(),
        "mode": o.mode.map_or(Value::Null, |m| Value::String(m.as_str().to_string())),
        "events": { "contact": o.events.contact, "captured": o.events.captured },
        "command": o.command.as_ref().map_or(Value::Null, command),
    })
}

/// Ground truth of one vehicle (evaluation only).
pub fn truth(name: &str, t: &VehicleTruth) -> Value {
    let (roll, pitch, yaw) = shoal_math::pose::euler_from_rotation(&t.world_from_body.rotation);
    let mut v = json!({
        "t": f(t.t),
        "vehicle": name,
        "position": v3(&t.world_from_body.translation.vector),
        "attitude": quat(&t.world_from_body.rotation),
        "roll": f(roll),
        "pitch": f(pitch),
        "yaw": f(yaw),
        "nu": t.nu.iter().map(|x| f(*x)).collect::<Vec<_>>(),
        "nu_r": t.nu_r.iter().map(|x| f(*x)).collect::<Vec<_>>(),
        "thrusters_rpm": t.thruster_rates.iter().map(|x| f(x / RPM)).collect::<Vec<_>>(),
        "fins_deg": t.fin_angles.iter().map(|x| f(x.to_degrees())).collect::<Vec<_>>(),
        "docking": Value::Null,
        "links": t.links.iter().map(|l| json!({
            "target": l.target,
            "range_error_m": l.range_error_m.map_or(Value::Null, f),
            "bearing_error_rad": l.bearing_error_rad.map_or(Value::Null, f),
        })).collect::<Vec<_>>(),
    });
    if let Some(d) = &t.docking {
        let n = d.nose_in_station;
        v["docking"] = json!({
            "station": d.station,
            "outcome": format!("{:?}", d.status.outcome),
            "captured": d.status.outcome == shoal_dynamics::DockingOutcome::Captured,
            "captured_at": d.status.captured_at.map_or(Value::Null, f),
            "touched_rim": d.status.touched_rim,
            "nose_entered": d.status.nose_entered,
            "nose_in_station": [f(n.x), f(n.y), f(n.z)],
            "distance_to_mouth_m": f(d.distance_to_mouth_m),
            "lateral_m": f(d.lateral_m),
        });
    }
    v
}
