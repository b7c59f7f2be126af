//! The leader's controller: a mission of waypoints (or a lawnmower) followed by (integral)
//! line-of-sight guidance ([`crate::guidance`]) at a set speed and the waypoints' depths, on the
//! vehicle's own navigation only. The leader watches no one.

use crate::actuator::ActuatorCommand;
use crate::autopilot::{Autopilot, Demand};
use crate::controller::{
    ControlInput, ControlOutput, ControlStatus, Controller, Mode, StatusErrors,
};
use crate::guidance::{LosGuidance, LosParams, Waypoint};
use crate::{ControlError, check_positive, wrap_angle};

/// What the leader does after its last waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MissionEnd {
    /// Keep following the last segment's line at mission speed (default: a formation behind it
    /// stays undisturbed).
    #[default]
    ContinueStraight,
    /// Start the mission again from its first segment.
    Loop,
    /// Stop the propeller / hover, holding heading and depth.
    Stop,
}

/// Parameters of a [`LeaderController`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaderParams {
    /// Mission speed, m/s (REMUS 100 default 1.5).
    pub speed: f64,
    pub los: LosParams,
    pub mission_end: MissionEnd,
}

impl Default for LeaderParams {
    fn default() -> Self {
        Self {
            speed: 1.5,
            los: LosParams::default(),
            mission_end: MissionEnd::ContinueStraight,
        }
    }
}

/// Follows a waypoint mission. See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct LeaderController {
    pub params: LeaderParams,
    guidance: LosGuidance,
    autopilot: Autopilot,
}

impl LeaderController {
    /// A leader flying `waypoints` with `autopilot` (e.g. [`Autopilot::remus100`]).
    pub fn new(
        waypoints: Vec<Waypoint>,
        params: LeaderParams,
        autopilot: Autopilot,
    ) -> Result<Self, ControlError> {
        check_positive("leader.speed", params.speed)?;
        Ok(Self {
            params,
            guidance: LosGuidance::new(waypoints, params.los)?,
            autopilot,
        })
    }

    /// The guidance (waypoints and progress).
    #[must_use]
    pub fn guidance(&self) -> &LosGuidance {
        &self.guidance
    }
}

impl Controller for LeaderController {
    fn step(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let nav = input.nav;
        let mut out = self.guidance.update(&nav.position, input.dt);
        let mut notes = Vec::new();
        if out.finished && self.params.mission_end == MissionEnd::Loop {
            self.guidance.restart();
            out = self.guidance.update(&nav.position, input.dt);
            notes.push("mission restarted".to_string());
        }
        let stop = out.finished && self.params.mission_end == MissionEnd::Stop;
        let speed = out.speed.unwrap_or(self.params.speed);
        let demand = if stop {
            Demand::Station {
                position_error: nalgebra::Vector3::new(0.0, 0.0, out.depth - nav.depth),
                velocity: nalgebra::Vector3::zeros(),
                heading: nav.yaw(),
            }
        } else {
            Demand::Course {
                speed,
                heading: out.heading,
                depth: out.depth,
            }
        };
        let mut command = self.autopilot.command(&demand, nav, input.dt);
        if stop && let ActuatorCommand::Torpedo { .. } = command {
            command = command.stop_like();
        }
        ControlOutput {
            command,
            status: ControlStatus {
                mode: if out.finished {
                    Mode::MissionComplete
                } else {
                    Mode::Transit
                },
                demand,
                errors: StatusErrors {
                    cross_track: Some(out.cross_track),
                    heading: Some(wrap_angle(out.heading - nav.yaw())),
                    depth: Some(out.depth - nav.depth),
                    ..StatusErrors::default()
                },
                notes,
            },
        }
    }

    fn name(&self) -> &'static str {
        "leader"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::ControlEvents;
    use crate::testsim::Torpedo;
    use nalgebra::Vector3;

    /// Through the [`Controller`] trait the leader flies a two-segment mission on the kinematic
    /// model: it reaches the end (mode `MissionComplete`), the depth follows the waypoints
    /// (within 0.2 m at the end) and, with `MissionEnd::Stop`, the propeller is stopped.
    #[test]
    fn leader_flies_mission_and_stops() {
        let wps = vec![
            Waypoint::new(0.0, 0.0, 3.0),
            Waypoint::new(60.0, 0.0, 6.0),
            Waypoint::new(60.0, 40.0, 6.0),
        ];
        let params = LeaderParams {
            mission_end: MissionEnd::Stop,
            ..LeaderParams::default()
        };
        let mut c = LeaderController::new(wps, params, Autopilot::remus100().unwrap()).unwrap();
        let mut v = Torpedo::new(Vector3::new(0.0, 0.0, 3.0), 0.0, 1.5);
        let dt = 0.05;
        let mut last = None;
        for k in 0..(90.0 / dt) as usize {
            let nav = v.nav();
            let out = c.step(&ControlInput {
                t: k as f64 * dt,
                dt,
                nav: &nav,
                tracks: &[],
                events: ControlEvents::default(),
            });
            v.step(&out.command, dt);
            last = Some(out);
        }
        let last = last.unwrap();
        assert_eq!(last.status.mode, Mode::MissionComplete);
        assert!((v.pos.z - 6.0).abs() < 0.2, "depth {}", v.pos.z);
        assert!(matches!(
            last.command,
            ActuatorCommand::Torpedo { propeller_rate, .. } if propeller_rate == 0.0
        ));
        assert_eq!(c.name(), "leader");
    }
}
