//! The leader's controller: a mission of waypoints (or a lawnmower) followed by (integral)
//! line-of-sight guidance ([`crate::guidance`]) at a set speed and the waypoints' depths, on the
//! vehicle's own navigation only. The leader watches no one.

use crate::actuator::ControlCommand;
use crate::autopilot::{Autopilot, Demand};
use crate::controller::{ControlInput, ControlOutput, ControlStatus, Controller, StatusErrors};
use crate::guidance::{LosGuidance, LosParams, Waypoint};
use crate::mode::Mode;
use crate::{ControlError, check_positive};
use shoal_math::wrap_pi;

/// What the leader does after its last waypoint (the world file's `mission.end`, which
/// shoal_world parses into its own `roles::MissionEnd`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MissionEndAction {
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
    pub mission_end: MissionEndAction,
    /// Largest rate of change of the heading demand, rad/s (default 0.1: a ~15 m turning radius
    /// at 1.5 m/s, gentle enough for followers 5 m behind to keep the leader in a narrow camera
    /// view; `f64::INFINITY` = no limit).
    pub max_heading_rate: f64,
}

impl Default for LeaderParams {
    fn default() -> Self {
        Self {
            speed: 1.5,
            los: LosParams::default(),
            mission_end: MissionEndAction::ContinueStraight,
            max_heading_rate: 0.1,
        }
    }
}

/// Follows a waypoint mission. See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct LeaderController {
    pub params: LeaderParams,
    guidance: LosGuidance,
    autopilot: Autopilot,
    heading_cmd: Option<f64>,
}

impl LeaderController {
    /// A leader flying `waypoints` with `autopilot` (e.g. [`Autopilot::remus100`]).
    pub fn new(
        waypoints: Vec<Waypoint>,
        params: LeaderParams,
        autopilot: Autopilot,
    ) -> Result<Self, ControlError> {
        check_positive("leader.speed", params.speed)?;
        if params.max_heading_rate.is_nan() || params.max_heading_rate <= 0.0 {
            return Err(ControlError::OutOfRange {
                what: "leader.max_heading_rate".into(),
                value: params.max_heading_rate,
                message: "must be > 0 (infinity for no limit)".into(),
            });
        }
        Ok(Self {
            params,
            guidance: LosGuidance::new(waypoints, params.los)?,
            autopilot,
            heading_cmd: None,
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
        if out.finished && self.params.mission_end == MissionEndAction::Loop {
            self.guidance.restart();
            out = self.guidance.update(&nav.position, input.dt);
            notes.push("mission restarted".to_string());
        }
        let stop = out.finished && self.params.mission_end == MissionEndAction::Stop;
        let speed = out.speed.unwrap_or(self.params.speed);
        // Rate-limit the heading demand.
        let prev = *self.heading_cmd.get_or_insert(nav.yaw());
        let max_step = self.params.max_heading_rate * input.dt.max(0.0);
        let heading = wrap_pi(prev + wrap_pi(out.heading - prev).clamp(-max_step, max_step));
        self.heading_cmd = Some(heading);
        let demand = if stop {
            Demand::Station {
                position_error: nalgebra::Vector3::new(0.0, 0.0, out.depth - nav.depth),
                velocity: nalgebra::Vector3::zeros(),
                heading: nav.yaw(),
            }
        } else {
            Demand::Course {
                speed,
                heading,
                depth: out.depth,
            }
        };
        let mut command = self.autopilot.command(&demand, nav, input.dt);
        if stop && let ControlCommand::Torpedo { .. } = command {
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
                    heading: Some(wrap_pi(heading - nav.yaw())),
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

    fn fly(params: LeaderParams, seconds: f64) -> (Vec<ControlOutput>, Torpedo) {
        let wps = vec![
            Waypoint::new(0.0, 0.0, 3.0),
            Waypoint::new(60.0, 0.0, 6.0),
            Waypoint::new(60.0, 40.0, 6.0),
        ];
        let mut c = LeaderController::new(wps, params, Autopilot::remus100().unwrap()).unwrap();
        assert_eq!(c.name(), "leader");
        let mut v = Torpedo::new(Vector3::new(0.0, 0.0, 3.0), 0.0, 1.5);
        let dt = 0.05;
        let mut outs = Vec::new();
        for k in 0..(seconds / dt) as usize {
            let nav = v.nav();
            let out = c.step(&ControlInput {
                t: k as f64 * dt,
                dt,
                nav: &nav,
                tracks: &[],
                events: ControlEvents::default(),
            });
            v.step(&out.command, dt);
            outs.push(out);
        }
        (outs, v)
    }

    /// Through the [`Controller`] trait the leader flies a two-segment mission on the kinematic
    /// model: it completes the mission, then follows the last line at the last waypoint's depth
    /// (within 0.1 m, 40 s later), and its heading demand never changes faster than
    /// `max_heading_rate` (0.1 rad/s).
    #[test]
    fn leader_flies_mission() {
        let (outs, v) = fly(LeaderParams::default(), 120.0);
        assert_eq!(outs.last().unwrap().status.mode, Mode::MissionComplete);
        assert!((v.pos.z - 6.0).abs() < 0.1, "depth {}", v.pos.z);
        let headings: Vec<f64> = outs
            .iter()
            .filter_map(|o| match o.status.demand {
                Demand::Course { heading, .. } => Some(heading),
                _ => None,
            })
            .collect();
        assert!(
            headings
                .windows(2)
                .all(|w| wrap_pi(w[1] - w[0]).abs() <= 0.1 * 0.05 + 1e-12)
        );
    }

    /// With `MissionEndAction::Stop` the propeller is stopped once the mission is complete.
    #[test]
    fn leader_stops_at_end() {
        let (outs, _) = fly(
            LeaderParams {
                mission_end: MissionEndAction::Stop,
                ..LeaderParams::default()
            },
            100.0,
        );
        let last = outs.last().unwrap();
        assert_eq!(last.status.mode, Mode::MissionComplete);
        assert!(matches!(
            last.command,
            ControlCommand::Torpedo { propeller_rate, .. } if propeller_rate == 0.0
        ));
    }
}
