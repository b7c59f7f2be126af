//! `shoal.Sim`: one closed-loop run of a world, stepped from Python. It records the trajectory
//! rows `shoal run` writes to `trajectory.csv` (every `record_interval_s`, and at the end) and
//! builds the same `summary.json` content, so a Python run and a CLI run of the same world and
//! seed give the same numbers.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::{Value, json};
use shoal_control::{DockingPhase, Mode};
use shoal_sim::{NullRecorder, Sim, VehicleRow};
use shoal_world::world::{Role, World};

use crate::controller::{self, PyController, Shared};
use crate::convert;
use crate::{SimError, WorldError};

/// The loop borrows its world; this cell owns both.
type SimOf<'w> = Sim<'w>;

self_cell::self_cell!(
    struct Loop {
        owner: World,
        #[not_covariant]
        dependent: SimOf,
    }
);

fn sim_error(e: &impl std::fmt::Display) -> PyErr {
    SimError::new_err(e.to_string())
}

/// A closed-loop simulation of a world file (`shoal run WORLD` step by step).
#[pyclass(name = "Sim", module = "shoal._shoal", unsendable)]
pub struct PySim {
    cell: Loop,
    rows: Vec<VehicleRow>,
    record_every: u64,
    wall_s: f64,
    /// Why the run stopped early, for the summary.
    error: Option<String>,
    /// Python controllers by vehicle name, with the state they share with this object.
    controllers: Vec<(String, Arc<Mutex<Shared>>)>,
}

impl PySim {
    fn record(&mut self) -> PyResult<()> {
        let rows = self
            .cell
            .with_dependent(|_, sim| sim.record(&mut NullRecorder))
            .map_err(|e| sim_error(&e))?;
        self.rows.extend(rows);
        Ok(())
    }

    /// Refresh what the Python controllers see of their watched targets.
    fn refresh_controllers(&self) -> PyResult<()> {
        for (name, shared) in &self.controllers {
            let obs = self
                .cell
                .with_dependent(|_, sim| sim.observation(name))
                .map_err(|e| sim_error(&e))?;
            if let Some(o) = obs {
                controller::lock(shared).watched = o.watched;
            }
        }
        Ok(())
    }

    /// The first error a Python controller raised, if any.
    fn controller_error(&self) -> Option<PyErr> {
        self.controllers
            .iter()
            .find_map(|(_, s)| controller::lock(s).error.take())
    }

    fn one_step(&mut self) -> PyResult<()> {
        let started = Instant::now();
        let result = self
            .cell
            .with_dependent_mut(|_, sim| sim.step(&mut NullRecorder));
        self.wall_s += started.elapsed().as_secs_f64();
        if let Some(e) = self.controller_error() {
            self.error = Some(format!("stopped by the Python controller: {e}"));
            return Err(e);
        }
        if let Err(e) = result {
            let message = self
                .cell
                .with_dependent(|w, _| format!("{}: {e}", w.path.display()));
            self.error = Some(message.clone());
            return Err(SimError::new_err(message));
        }
        self.refresh_controllers()?;
        let (step, _) = self.cell.with_dependent(|_, sim| sim.progress());
        let finished = self.cell.with_dependent(|_, sim| sim.finished());
        if step.is_multiple_of(self.record_every) || finished {
            self.record()?;
        }
        Ok(())
    }

    fn is_finished(&self) -> bool {
        self.error.is_some() || self.cell.with_dependent(|_, sim| sim.finished())
    }
}

#[pymethods]
impl PySim {
    #[new]
    #[pyo3(signature = (world_path, seed = None, randomize = false, duration_s = None))]
    #[allow(clippy::needless_pass_by_value)] // pyo3 hands arguments over by value
    fn new(
        world_path: PathBuf,
        seed: Option<u64>,
        randomize: bool,
        duration_s: Option<f64>,
    ) -> PyResult<Self> {
        let mut world = shoal_world::world::load_world(&world_path)
            .map_err(|e| WorldError::new_err(e.to_string()))?;
        if let Some(seed) = seed {
            world.simulation.seed = seed;
        }
        if randomize {
            world = world.randomized(world.simulation.seed);
        }
        if let Some(d) = duration_s {
            if !(d.is_finite() && d > 0.0) {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "duration_s = {d}: give a positive number of seconds"
                )));
            }
            world.simulation.duration_s = d;
        }
        let rate = world.simulation.physics_rate_hz;
        let record_every = ((world.simulation.record_interval_s * rate).round() as u64).max(1);
        let cell = Loop::try_new(world, |w| Sim::new(w)).map_err(|e| sim_error(&e))?;
        let mut sim = Self {
            cell,
            rows: Vec::new(),
            record_every,
            wall_s: 0.0,
            error: None,
            controllers: Vec::new(),
        };
        sim.record()?;
        Ok(sim)
    }

    /// Advance up to `n` physics steps (fewer when the run ends); returns the steps taken.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<u64> {
        let mut taken = 0;
        while taken < n && !self.is_finished() {
            self.one_step()?;
            taken += 1;
            if taken.is_multiple_of(256) {
                py.check_signals()?;
            }
        }
        Ok(taken)
    }

    /// Step until the run is over; returns the summary.
    fn run<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut k: u64 = 0;
        while !self.is_finished() {
            self.one_step()?;
            k += 1;
            if k.is_multiple_of(256) {
                py.check_signals()?;
            }
        }
        self.summary(py)
    }

    /// Whether the run is over (duration reached, docking done, or stopped by an error).
    #[getter]
    fn finished(&self) -> bool {
        self.is_finished()
    }

    /// Simulation time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.cell.with_dependent(|_, sim| sim.time())
    }

    /// Physics step, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.cell
            .with_dependent(|w, _| 1.0 / w.simulation.physics_rate_hz)
    }

    /// The world's duration, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.cell.with_dependent(|w, _| w.simulation.duration_s)
    }

    /// Vehicle names, in world order.
    #[getter]
    fn vehicles(&self) -> Vec<String> {
        self.cell
            .with_dependent(|w, _| w.vehicles.iter().map(|v| v.name.clone()).collect())
    }

    /// Each vehicle's role: `open_loop`, `docking`, `leader` or `follower`.
    #[getter]
    fn roles(&self) -> Vec<(String, String)> {
        self.cell.with_dependent(|w, _| {
            w.vehicles
                .iter()
                .map(|v| {
                    let role = match v.role {
                        Role::OpenLoop => "open_loop",
                        Role::Docking { .. } => "docking",
                        Role::Leader(_) => "leader",
                        Role::Follower(_) => "follower",
                    };
                    (v.name.clone(), role.to_string())
                })
                .collect()
        })
    }

    /// What vehicle `name` knows (navigation, tracks, last raw estimates, mode): never truth.
    fn observation<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let obs = self
            .cell
            .with_dependent(|_, sim| sim.observation(name))
            .map_err(|e| sim_error(&e))?;
        let Some(o) = obs else {
            return Err(SimError::new_err(format!(
                "vehicle `{name}`: runs open loop and observes nothing; give it a role in the world file"
            )));
        };
        convert::to_py(py, &convert::observation(name, &o))
    }

    /// Ground truth of vehicle `name`, for evaluation and plotting only.
    fn truth<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let t = self
            .cell
            .with_dependent(|_, sim| sim.truth(name))
            .map_err(|e| sim_error(&e))?;
        convert::to_py(py, &convert::truth(name, &t))
    }

    /// The actuators of closed-loop vehicle `name` and their limits.
    fn actuators<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let layout = self
            .cell
            .with_dependent(|_, sim| sim.actuator_layout(name))
            .map_err(|e| sim_error(&e))?;
        let rpm = shoal_world::vehicle::RPM;
        let v = match layout {
            shoal_sim::ActuatorLayout::Torpedo {
                max_propeller_rate,
                max_rudder,
                max_stern,
            } => json!({
                "kind": "torpedo",
                "max_propeller_rpm": max_propeller_rate / rpm,
                "max_rudder_deg": max_rudder.to_degrees(),
                "max_stern_deg": max_stern.to_degrees(),
            }),
            shoal_sim::ActuatorLayout::Thrusters {
                names, max_rate, ..
            } => json!({
                "kind": "thrusters",
                "thrusters": names,
                "max_thrusters_rpm": max_rate.iter().map(|r| r / rpm).collect::<Vec<_>>(),
            }),
        };
        convert::to_py(py, &v)
    }

    /// Replace the controller of closed-loop vehicle `name` by `fn(observation) -> dict`.
    fn set_controller(&mut self, name: &str, fun: Bound<'_, PyAny>) -> PyResult<()> {
        if !fun.is_callable() {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "vehicle `{name}`: the controller must be callable: fn(observation) -> dict"
            )));
        }
        let layout = self
            .cell
            .with_dependent(|_, sim| sim.actuator_layout(name))
            .map_err(|e| sim_error(&e))?;
        let default_mode = self.cell.with_dependent(|w, _| {
            match w.vehicles.iter().find(|v| v.name == name).map(|v| &v.role) {
                Some(Role::Docking { .. }) => Mode::Docking(DockingPhase::Approach),
                Some(Role::Follower(_)) => Mode::Formation,
                _ => Mode::Transit,
            }
        });
        let shared = Arc::new(Mutex::new(Shared::default()));
        let c = PyController::new(
            name.to_string(),
            fun.unbind(),
            layout,
            default_mode,
            Arc::clone(&shared),
        );
        self.cell
            .with_dependent_mut(|_, sim| sim.set_controller(name, Box::new(c)))
            .map_err(|e| sim_error(&e))?;
        self.controllers.retain(|(n, _)| n != name);
        self.controllers.push((name.to_string(), shared));
        self.refresh_controllers()
    }

    /// The content of `summary.json` for the run so far.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = self
            .cell
            .with_dependent(|world, sim| -> Result<Value, shoal_sim::SimError> {
                let verdict = sim.summary(self.error.clone())?;
                Ok(shoal_sim::output::summary_json(
                    world,
                    &verdict,
                    sim.time(),
                    self.wall_s,
                    sim.timing(),
                ))
            })
            .map_err(|e| sim_error(&e))?;
        convert::to_py(py, &v)
    }

    /// The `trajectory.csv` columns recorded so far: `(names, columns)`, each column a list
    /// (floats, or strings for `vehicle`, `phase`, `track_state` and `dock_*`).
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let extra: Vec<String> = self
            .cell
            .with_dependent(|_, sim| sim.extra_columns().to_vec());
        let d = PyDict::new(py);
        d.set_item("t", self.rows.iter().map(|r| r.t).collect::<Vec<_>>())?;
        d.set_item(
            "vehicle",
            self.rows
                .iter()
                .map(|r| r.vehicle.clone())
                .collect::<Vec<_>>(),
        )?;
        // `t` and `vehicle` are set above; the truth follows in the row's order.
        let truth = &shoal_sim::output::TRAJECTORY_TRUTH_COLUMNS[2..];
        for (i, name) in truth.iter().enumerate() {
            d.set_item(
                *name,
                self.rows.iter().map(|r| r.truth[i]).collect::<Vec<_>>(),
            )?;
        }
        let cells: Vec<Vec<String>> = self.rows.iter().map(|r| r.extras.cells()).collect();
        for (i, name) in extra.iter().enumerate() {
            let text = name == "phase" || name == "track_state" || name.starts_with("dock_");
            let column = cells.iter().map(|c| c.get(i).map_or("", String::as_str));
            if text {
                d.set_item(name, column.map(str::to_string).collect::<Vec<_>>())?;
            } else {
                // The CSV's cells are Rust's shortest round-trip decimals: parsing gives the
                // very f64 the CLI wrote; an empty cell is NaN.
                d.set_item(
                    name,
                    column
                        .map(|s| s.parse::<f64>().unwrap_or(f64::NAN))
                        .collect::<Vec<_>>(),
                )?;
            }
        }
        Ok(d)
    }
}
