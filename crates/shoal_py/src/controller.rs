//! A Python function as a vehicle controller: [`PyController`] implements
//! `shoal_control::Controller`, so the loop calls it exactly where it calls a built-in controller
//! (every control step, after the filters have taken the estimates due), with the same inputs —
//! the vehicle's own navigation and the filtered tracks of what it watches, never truth.
//!
//! The function gets one dict (the same keys as `Sim.observation`, plus `dt`) and returns a dict
//! of actuator demands: `propeller_rpm`, `rudder_deg`, `stern_deg` for a torpedo vehicle, or
//! `thrusters_rpm` (one per thruster) for a fully actuated one, optionally `mode` (a mode name
//! such as `docking_failed`, for the logs and the stop rule). Demands are clamped to the vehicle's
//! limits. The trait has no error path, so an exception (or an answer that does not fit) is kept
//! in the shared slot, the actuators are stopped for this step, and the wrapper raises it as soon
//! as the step returns.

use std::sync::{Arc, Mutex, PoisonError};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::{Value, json};
use shoal_control::{
    ControlCommand, ControlInput, ControlOutput, ControlStatus, Controller, Demand, DockingPhase,
    Mode, StatusErrors,
};
use shoal_sim::{ActuatorLayout, WatchedObservation};
use shoal_world::vehicle::RPM;

use crate::convert;

/// State shared between the controller (inside the loop) and the Python `Sim` object.
#[derive(Default)]
pub struct Shared {
    /// The first error raised by the function or found in its answer.
    pub error: Option<PyErr>,
    /// What the vehicle watches and the raw estimates delivered so far, refreshed by the wrapper
    /// after every step (the track itself comes fresh from the loop's input).
    pub watched: Vec<WatchedObservation>,
}

/// Lock the shared state; a poisoned lock (a panic elsewhere) still holds usable data.
pub fn lock(shared: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    shared.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Every mode name a controller may report.
const MODES: [Mode; 15] = [
    Mode::Transit,
    Mode::MissionComplete,
    Mode::Formation,
    Mode::Coast,
    Mode::Hold,
    Mode::Search,
    Mode::SeparationGuard,
    Mode::Docking(DockingPhase::Searching),
    Mode::Docking(DockingPhase::Approach),
    Mode::Docking(DockingPhase::Align),
    Mode::Docking(DockingPhase::Homing),
    Mode::Docking(DockingPhase::Captured),
    Mode::Docking(DockingPhase::BackOff),
    Mode::Docking(DockingPhase::Reorient),
    Mode::Docking(DockingPhase::Failed),
];

/// The controller of one vehicle, calling a Python function.
pub struct PyController {
    vehicle: String,
    fun: Py<PyAny>,
    layout: ActuatorLayout,
    /// The mode reported when the function gives none.
    default_mode: Mode,
    last_mode: Option<Mode>,
    shared: Arc<Mutex<Shared>>,
}

impl PyController {
    pub fn new(
        vehicle: String,
        fun: Py<PyAny>,
        layout: ActuatorLayout,
        default_mode: Mode,
        shared: Arc<Mutex<Shared>>,
    ) -> Self {
        Self {
            vehicle,
            fun,
            layout,
            default_mode,
            last_mode: None,
            shared,
        }
    }

    fn fail(&self, message: &str) -> PyErr {
        crate::SimError::new_err(format!("vehicle `{}`: controller: {message}", self.vehicle))
    }

    /// The observation dict of this step.
    fn observation(&self, input: &ControlInput<'_>) -> Value {
        let shared = lock(&self.shared);
        let watched: Vec<Value> = shared
            .watched
            .iter()
            .map(|w| convert::watched(w, input.track(w.target)))
            .collect();
        json!({
            "t": input.t,
            "dt": input.dt,
            "vehicle": self.vehicle,
            "nav": convert::nav(input.nav),
            "watched": watched,
            "mode": self.last_mode.map_or(Value::Null, |m| Value::String(m.as_str().to_string())),
            "events": { "contact": input.events.contact, "captured": input.events.captured },
        })
    }

    /// A float demand from the answer.
    fn number(&self, answer: &Bound<'_, PyDict>, key: &str) -> PyResult<f64> {
        let Some(v) = answer.get_item(key)? else {
            return Err(self.fail(&format!("the answer has no `{key}`")));
        };
        let x: f64 = v
            .extract()
            .map_err(|_| self.fail(&format!("`{key}` must be a number")))?;
        if !x.is_finite() {
            return Err(self.fail(&format!("`{key}` is {x}; give a finite number")));
        }
        Ok(x)
    }

    /// Call the function and turn its answer into a command.
    fn call(
        &mut self,
        py: Python<'_>,
        input: &ControlInput<'_>,
    ) -> PyResult<(ControlCommand, Option<Mode>)> {
        let obs = convert::to_py(py, &self.observation(input))?;
        let answer = self.fun.bind(py).call1((obs,))?;
        let answer = answer
            .cast::<PyDict>()
            .map_err(|_| self.fail("the function must return a dict of actuator demands"))?;
        let allowed: &[&str] = match self.layout {
            ActuatorLayout::Torpedo { .. } => &["propeller_rpm", "rudder_deg", "stern_deg", "mode"],
            ActuatorLayout::Thrusters { .. } => &["thrusters_rpm", "mode"],
        };
        for key in answer.keys() {
            let key: String = key.extract().unwrap_or_default();
            if !allowed.contains(&key.as_str()) {
                return Err(self.fail(&format!(
                    "unknown key `{key}` in the answer; this vehicle takes {}",
                    allowed
                        .iter()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        }
        let mode = match answer.get_item("mode")? {
            None => None,
            Some(m) if m.is_none() => None,
            Some(m) => {
                let name: String = m
                    .extract()
                    .map_err(|_| self.fail("`mode` must be a string"))?;
                Some(
                    MODES
                        .into_iter()
                        .find(|x| x.as_str() == name)
                        .ok_or_else(|| {
                            self.fail(&format!(
                                "unknown mode `{name}`; one of {}",
                                MODES.map(|m| m.as_str()).join(", ")
                            ))
                        })?,
                )
            }
        };
        let command = match &self.layout {
            ActuatorLayout::Torpedo {
                max_propeller_rate,
                max_rudder,
                max_stern,
            } => ControlCommand::Torpedo {
                propeller_rate: (self.number(answer, "propeller_rpm")? * RPM)
                    .clamp(-max_propeller_rate, *max_propeller_rate),
                rudder: self
                    .number(answer, "rudder_deg")?
                    .to_radians()
                    .clamp(-max_rudder, *max_rudder),
                elevator: self
                    .number(answer, "stern_deg")?
                    .to_radians()
                    .clamp(-max_stern, *max_stern),
            },
            ActuatorLayout::Thrusters {
                max_rate,
                thrust_curves,
                ..
            } => {
                let Some(v) = answer.get_item("thrusters_rpm")? else {
                    return Err(self.fail("the answer has no `thrusters_rpm`"));
                };
                let rpm: Vec<f64> = v
                    .extract()
                    .map_err(|_| self.fail("`thrusters_rpm` must be a list of numbers"))?;
                if rpm.len() != max_rate.len() {
                    return Err(self.fail(&format!(
                        "`thrusters_rpm` has {} values; the vehicle has {} thrusters",
                        rpm.len(),
                        max_rate.len()
                    )));
                }
                if let Some(x) = rpm.iter().find(|x| !x.is_finite()) {
                    return Err(
                        self.fail(&format!("`thrusters_rpm` holds {x}; give finite numbers"))
                    );
                }
                let rotor_rate: Vec<f64> = rpm
                    .iter()
                    .zip(max_rate)
                    .map(|(r, m)| (r * RPM).clamp(-m, *m))
                    .collect();
                let thrust = rotor_rate
                    .iter()
                    .zip(thrust_curves)
                    .map(|(w, (kf, kr))| if *w >= 0.0 { kf * w * w } else { -kr * w * w })
                    .collect();
                ControlCommand::Thrusters { thrust, rotor_rate }
            }
        };
        Ok((command, mode))
    }

    fn stopped(&self) -> ControlCommand {
        match &self.layout {
            ActuatorLayout::Torpedo { .. } => ControlCommand::Torpedo {
                propeller_rate: 0.0,
                rudder: 0.0,
                elevator: 0.0,
            },
            ActuatorLayout::Thrusters { max_rate, .. } => ControlCommand::Thrusters {
                thrust: vec![0.0; max_rate.len()],
                rotor_rate: vec![0.0; max_rate.len()],
            },
        }
    }
}

impl Controller for PyController {
    fn step(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let failed = lock(&self.shared).error.is_some();
        let result = if failed {
            Ok((self.stopped(), None))
        } else {
            Python::attach(|py| self.call(py, input))
        };
        let (command, mode) = result.unwrap_or_else(|e| {
            lock(&self.shared).error.get_or_insert(e);
            (self.stopped(), None)
        });
        let mode = mode.unwrap_or(if input.events.captured {
            Mode::Docking(DockingPhase::Captured)
        } else {
            self.default_mode
        });
        self.last_mode = Some(mode);
        ControlOutput {
            command,
            status: ControlStatus {
                mode,
                // A Python controller states no guidance demand: report the course it holds.
                demand: Demand::Course {
                    speed: input.nav.surge(),
                    heading: input.nav.yaw(),
                    depth: input.nav.depth,
                },
                errors: StatusErrors::default(),
                notes: Vec::new(),
            },
        }
    }

    fn name(&self) -> &'static str {
        "python"
    }
}
