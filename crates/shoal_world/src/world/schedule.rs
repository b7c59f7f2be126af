//! Open-loop command schedules (`[vehicles.commands]` and its `[[…steps]]`): the thruster rates
//! and fin angles in force from each step's time on, addressed by thruster name and by fin name
//! or fin group of the vehicle file.

use std::collections::BTreeMap;

use shoal_hydro::ActuatorSetpoints;

use super::raw::RawCommands;
use crate::bounds;
use crate::diag::{SchemaError, SourceFile, finite};
use crate::vehicle::{RPM, VehicleFile};

/// An open-loop command schedule: the command in force from time `t` on.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandSchedule {
    /// `(t, command)` in increasing time; the first entry is at t = 0.
    pub entries: Vec<(f64, ActuatorSetpoints)>,
}

impl CommandSchedule {
    /// The command in force at time `t` (an empty command if the schedule is empty, which the
    /// dynamics then refuses as not matching the vehicle).
    #[must_use]
    pub fn at(&self, t: f64) -> &ActuatorSetpoints {
        static EMPTY: ActuatorSetpoints = ActuatorSetpoints {
            thruster_rates: Vec::new(),
            fin_angles: Vec::new(),
        };
        let Some(first) = self.entries.first() else {
            return &EMPTY;
        };
        let mut current = &first.1;
        for (start, cmd) in &self.entries {
            if *start <= t + 1e-12 {
                current = cmd;
            } else {
                break;
            }
        }
        current
    }
}

fn apply(
    src: &SourceFile,
    path: &[&str],
    vehicle: &VehicleFile,
    cmd: &mut ActuatorSetpoints,
    thrusters_rpm: &BTreeMap<String, f64>,
    fins_deg: &BTreeMap<String, f64>,
) -> Result<(), SchemaError> {
    for (name, rpm) in thrusters_rpm {
        let mut p: Vec<&str> = path.to_vec();
        p.extend(["thrusters_rpm", name.as_str()]);
        bounds::within(src, &p, *rpm, -bounds::MAX_RPM, bounds::MAX_RPM, "rpm")?;
        let Some(i) = vehicle.thruster_index(name) else {
            return Err(src.error_at(
                &p,
                format!(
                    "no thruster `{name}` in {}; it has {:?}",
                    vehicle.name, vehicle.thruster_names
                ),
            ));
        };
        cmd.thruster_rates[i] = rpm * RPM;
    }
    for (name, deg) in fins_deg {
        let mut p: Vec<&str> = path.to_vec();
        p.extend(["fins_deg", name.as_str()]);
        bounds::within(src, &p, *deg, -360.0, 360.0, "°")?;
        let idx = vehicle.fins_matching(name);
        if idx.is_empty() {
            let names: Vec<&str> = vehicle.fin_names.iter().map(|(n, _)| n.as_str()).collect();
            return Err(src.error_at(
                &p,
                format!(
                    "no fin or fin group `{name}` in {}; fins are {names:?}",
                    vehicle.name
                ),
            ));
        }
        for i in idx {
            cmd.fin_angles[i] = deg.to_radians();
        }
    }
    Ok(())
}

pub(super) fn schedule(
    src: &SourceFile,
    idx: &str,
    vehicle: &VehicleFile,
    raw: &RawCommands,
) -> Result<CommandSchedule, SchemaError> {
    let mut cmd = ActuatorSetpoints {
        thruster_rates: vec![0.0; vehicle.params.thrusters.len()],
        fin_angles: vec![0.0; vehicle.params.fins.len()],
    };
    apply(
        src,
        &["vehicles", idx, "commands"],
        vehicle,
        &mut cmd,
        &raw.thrusters_rpm,
        &raw.fins_deg,
    )?;
    bounds::count_at_most(
        src,
        &["vehicles", idx, "commands", "steps"],
        raw.steps.len(),
        bounds::MAX_LIST,
        "command steps",
    )?;
    let mut entries = vec![(0.0, cmd.clone())];
    let mut last_t = 0.0;
    for (j, step) in raw.steps.iter().enumerate() {
        let jdx = j.to_string();
        let path = ["vehicles", idx, "commands", "steps", jdx.as_str()];
        let mut tp: Vec<&str> = path.to_vec();
        tp.push("t");
        finite(src, &tp, step.t)?;
        if step.t < last_t {
            return Err(src.error_at(&tp, "steps must be in increasing time from t = 0"));
        }
        last_t = step.t;
        apply(
            src,
            &path,
            vehicle,
            &mut cmd,
            &step.thrusters_rpm,
            &step.fins_deg,
        )?;
        entries.push((step.t, cmd.clone()));
    }
    Ok(CommandSchedule { entries })
}
