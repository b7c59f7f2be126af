//! Leader-follower formation on vision: a follower holds a commanded slot relative to the
//! vehicle(s) it watches, using only the filtered relative estimates ([`TrackOutput`]) and its
//! own navigation — never the other vehicle's truth.
//!
//! The slot of link i is `p_slot = p_rel + R_ref · offset` (relative to the follower, NED), with
//! `R_ref` the leader's reference frame: its heading, its course over ground, or a fixed
//! direction (level frames: the `down` offset is a depth difference), or its full attitude. The
//! slot moves with `v_slot = v_leader + ω_leader × (R_ref · offset)` (the yaw rate part, so the
//! slot swings correctly through turns). With several links (a tail follower watching two
//! vehicles) the slots are averaged with weights `wᵢ / σᵢ²` from each track's position σ.
//!
//! With the [`HeadingReference::LineOfSight`] reference (the default for a torpedo follower
//! directly behind) the reference direction is the line of sight to the leader, so the follower
//! pursues it at the commanded range and flies its trail through turns.
//!
//! Torpedo followers use the along/across decomposition of the slot error `e` in the slot's
//! direction of motion (Breivik & Fossen's guided formation, as LOS for a moving target):
//! speed `u_d = |v_slot| + k_along · e_along` (clamped), course
//! `χ_d = χ_slot + atan(e_across / Δ)`, depth `own depth + e_down`. Fully actuated followers get
//! a [`Demand::Station`] (`e`, `v_slot`) and point their camera at the watched vehicle (or hold
//! the leader's heading). The [`LostTrackSupervisor`] and the [`SeparationGuard`] wrap it.

use nalgebra::{Vector2, Vector3};
use shoal_math::wrap_pi;

use crate::autopilot::{Autopilot, Demand};
use crate::controller::{ControlInput, ControlOutput, ControlStatus, Controller, StatusErrors};
use crate::filter::{TrackOutput, TrackState};
use crate::mode::Mode;
use crate::safety::{LostTrackParams, LostTrackSupervisor, SafetyMode, SeparationGuard};
use crate::{ControlError, check_positive, check_range};

/// The commanded offset of the follower from the watched vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FormationOffset {
    /// Range (horizontal, m) and bearing (rad, from the leader's reference direction, positive
    /// to starboard; directly behind = π) plus a depth difference (m, + = follower deeper).
    RangeBearing {
        range: f64,
        bearing: f64,
        depth_offset: f64,
    },
    /// Along (+ ahead), across (+ starboard) the reference direction and down, m.
    Level { along: f64, across: f64, down: f64 },
    /// A full offset in the leader's body frame (uses the estimated attitude), m.
    LeaderBody(Vector3<f64>),
}

impl FormationOffset {
    /// The offset in the reference frame as (along, across, down).
    #[must_use]
    pub fn level_components(&self) -> Option<Vector3<f64>> {
        match *self {
            Self::RangeBearing {
                range,
                bearing,
                depth_offset,
            } => Some(Vector3::new(
                range * bearing.cos(),
                range * bearing.sin(),
                depth_offset,
            )),
            Self::Level {
                along,
                across,
                down,
            } => Some(Vector3::new(along, across, down)),
            Self::LeaderBody(_) => None,
        }
    }
}

/// Which direction the level offsets are measured from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HeadingReference {
    /// The leader's estimated heading (yaw of its attitude).
    LeaderHeading,
    /// The leader's estimated course over ground, falling back to its heading below 0.2 m/s
    /// (smoother than the vision attitude; default).
    LeaderCourse,
    /// A fixed NED direction, rad.
    Fixed(f64),
    /// The line of sight from the follower to the watched vehicle: the follower pursues it at
    /// the commanded range (only for slots directly behind: `RangeBearing` with bearing π, or
    /// `Level` with across 0 and along < 0). Through turns the follower then flies the leader's
    /// trail and keeps it centred in its camera, where a rigid slot would swing outwards and put
    /// the leader ~`atan(range·r/U)` off the bow (18° for 5 m at 0.1 rad/s and 1.5 m/s).
    LineOfSight,
}

/// One watched vehicle and the slot relative to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationLink {
    /// Id of the watched vehicle's track ([`TrackOutput::target`]).
    pub target: usize,
    pub offset: FormationOffset,
    /// Relative weight when several links are combined (default 1).
    pub weight: f64,
}

/// Where a fully actuated follower points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Facing {
    /// Its camera at the (first) watched vehicle (default: keeps the lights in view).
    #[default]
    Target,
    /// The leader's reference direction.
    Reference,
}

/// Parameters of a [`FormationFollower`].
#[derive(Debug, Clone, PartialEq)]
pub struct FormationParams {
    pub links: Vec<FormationLink>,
    pub reference: HeadingReference,
    /// Speed correction per metre of along-track slot error, 1/s (default 0.3).
    pub along_gain: f64,
    /// Lookahead of the cross-track correction, m (default 5).
    pub lookahead: f64,
    /// Share of the slot's velocity across the reference direction that a torpedo follower
    /// steers along (0 … 1, default 1; not used with [`HeadingReference::LineOfSight`]). The
    /// slot's velocity comes from the filtered track and lags its manoeuvres; a follower that
    /// watches other followers turns on that lagged feed-forward and overshoots them, where
    /// with less of it the cross-track correction (over `lookahead`) does the following.
    pub velocity_feedforward: f64,
    /// Speed limits, m/s (REMUS defaults 0.3 … 2.2).
    pub min_speed: f64,
    pub max_speed: f64,
    /// Speed used before the leader's speed is known, m/s (default 1.5).
    pub nominal_speed: f64,
    /// Bearing of the camera axis from the bow, rad (for [`Facing::Target`]; default 0).
    pub camera_bearing: f64,
    pub facing: Facing,
    pub lost: LostTrackParams,
    pub separation: SeparationGuard,
}

impl FormationParams {
    /// A torpedo follower (REMUS 100) `range` m directly behind target `target`.
    #[must_use]
    pub fn remus_behind(target: usize, range: f64) -> Self {
        Self {
            links: vec![FormationLink {
                target,
                offset: FormationOffset::RangeBearing {
                    range,
                    bearing: std::f64::consts::PI,
                    depth_offset: 0.0,
                },
                weight: 1.0,
            }],
            reference: HeadingReference::LineOfSight,
            along_gain: 0.3,
            lookahead: 5.0,
            velocity_feedforward: 1.0,
            min_speed: 0.3,
            max_speed: 2.2,
            nominal_speed: 1.5,
            camera_bearing: 0.0,
            facing: Facing::Target,
            lost: LostTrackParams::torpedo(),
            separation: SeparationGuard::torpedo(),
        }
    }

    /// A fully actuated follower (BlueROV2 Heavy) at a level offset from target `target`.
    #[must_use]
    pub fn bluerov_at(target: usize, along: f64, across: f64, down: f64) -> Self {
        Self {
            links: vec![FormationLink {
                target,
                offset: FormationOffset::Level {
                    along,
                    across,
                    down,
                },
                weight: 1.0,
            }],
            reference: HeadingReference::LeaderCourse,
            min_speed: 0.0,
            max_speed: 1.0,
            nominal_speed: 0.5,
            lost: LostTrackParams::hovering(),
            separation: SeparationGuard::hovering(),
            ..Self::remus_behind(target, 1.0)
        }
    }

    pub fn validate(&self) -> Result<(), ControlError> {
        if self.links.is_empty() {
            return Err(ControlError::Invalid {
                what: "formation.links".into(),
                message: "no watched vehicle; give at least one link".into(),
            });
        }
        for (i, l) in self.links.iter().enumerate() {
            check_positive(&format!("formation.links[{i}].weight"), l.weight)?;
            let ok = match l.offset {
                FormationOffset::RangeBearing {
                    range,
                    bearing,
                    depth_offset,
                } => {
                    range.is_finite()
                        && range >= 0.0
                        && bearing.is_finite()
                        && depth_offset.is_finite()
                }
                FormationOffset::Level {
                    along,
                    across,
                    down,
                } => along.is_finite() && across.is_finite() && down.is_finite(),
                FormationOffset::LeaderBody(v) => v.iter().all(|x| x.is_finite()),
            };
            if !ok {
                return Err(ControlError::Invalid {
                    what: format!("formation.links[{i}].offset"),
                    message: "must be finite (and the range ≥ 0)".into(),
                });
            }
        }
        check_positive("formation.along_gain", self.along_gain)?;
        check_positive("formation.lookahead", self.lookahead)?;
        check_range(
            "formation.velocity_feedforward",
            self.velocity_feedforward,
            0.0,
            1.0,
        )?;
        check_range("formation.min_speed", self.min_speed, 0.0, 10.0)?;
        check_range("formation.max_speed", self.max_speed, self.min_speed, 10.0)?;
        check_range("formation.nominal_speed", self.nominal_speed, 0.0, 10.0)?;
        check_range("formation.camera_bearing", self.camera_bearing, -3.2, 3.2)?;
        if self.reference == HeadingReference::LineOfSight {
            for (i, l) in self.links.iter().enumerate() {
                let behind = match l.offset {
                    FormationOffset::RangeBearing { bearing, .. } => {
                        (wrap_pi(bearing) - std::f64::consts::PI).abs() < 1e-9
                            || (wrap_pi(bearing) + std::f64::consts::PI).abs() < 1e-9
                    }
                    FormationOffset::Level { along, across, .. } => across == 0.0 && along < 0.0,
                    FormationOffset::LeaderBody(_) => false,
                };
                if !behind {
                    return Err(ControlError::Invalid {
                        what: format!("formation.links[{i}].offset"),
                        message: "the line-of-sight reference needs a slot directly behind \
                                  (bearing 180°); use the leader's course or heading otherwise"
                            .into(),
                    });
                }
            }
        }
        if let HeadingReference::Fixed(a) = self.reference
            && !a.is_finite()
        {
            return Err(ControlError::NonFinite {
                what: "formation.reference".into(),
            });
        }
        self.lost.validate()?;
        self.separation.validate()
    }
}

/// The slot computed from one track.
#[derive(Debug, Clone, Copy)]
struct Slot {
    /// Slot relative to the follower, NED.
    error: Vector3<f64>,
    velocity: Vector3<f64>,
    /// Reference direction, rad.
    psi_ref: f64,
    weight: f64,
}

/// A follower holding a formation slot. See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct FormationFollower {
    pub params: FormationParams,
    autopilot: Autopilot,
    supervisor: LostTrackSupervisor,
}

impl FormationFollower {
    pub fn new(params: FormationParams, autopilot: Autopilot) -> Result<Self, ControlError> {
        params.validate()?;
        let supervisor = LostTrackSupervisor::new(params.lost)?;
        Ok(Self {
            params,
            autopilot,
            supervisor,
        })
    }

    fn reference(&self, tr: &TrackOutput) -> f64 {
        match self.params.reference {
            HeadingReference::LeaderHeading => tr.target_yaw(),
            HeadingReference::LeaderCourse => tr.target_course(0.2).unwrap_or(tr.target_yaw()),
            HeadingReference::Fixed(a) => a,
            HeadingReference::LineOfSight => tr.position.y.atan2(tr.position.x),
        }
    }

    fn slot(&self, link: &FormationLink, tr: &TrackOutput) -> Slot {
        let psi = self.reference(tr);
        let offset_nav = match link.offset.level_components() {
            Some(o) => Vector3::new(
                o.x * psi.cos() - o.y * psi.sin(),
                o.x * psi.sin() + o.y * psi.cos(),
                o.z,
            ),
            None => match link.offset {
                FormationOffset::LeaderBody(v) => tr.nav_from_target * v,
                _ => Vector3::zeros(),
            },
        };
        // A rigid slot moves with the leader's yaw rate; a line-of-sight slot does not, nor
        // does a slot in a fixed direction (it translates with the leader without turning).
        let w_yaw = match self.params.reference {
            HeadingReference::LineOfSight | HeadingReference::Fixed(_) => Vector3::zeros(),
            _ => Vector3::new(0.0, 0.0, tr.angular_velocity.z),
        };
        let sigma2 = (tr.position_sigma * tr.position_sigma).max(1e-4);
        Slot {
            error: tr.position + offset_nav,
            velocity: tr.velocity + w_yaw.cross(&offset_nav),
            psi_ref: psi,
            weight: link.weight / sigma2,
        }
    }

    fn usable(&self, tr: &TrackOutput) -> bool {
        tr.state == TrackState::Tracking && tr.staleness <= self.params.lost.coast_s
    }

    /// The formation errors of the first link for logging.
    fn errors(&self, input: &ControlInput<'_>) -> StatusErrors {
        let mut errs = StatusErrors::default();
        let Some(link) = self.params.links.first() else {
            return errs;
        };
        let Some(tr) = input.track(link.target) else {
            return errs;
        };
        let s = self.slot(link, tr);
        let (c, si) = (s.psi_ref.cos(), s.psi_ref.sin());
        // Slot error in the reference frame: + along = slot ahead of the follower.
        errs.along = Some(s.error.x * c + s.error.y * si);
        errs.across = Some(-s.error.x * si + s.error.y * c);
        errs.range = Some(tr.range());
        if let FormationOffset::RangeBearing { range, bearing, .. } = link.offset {
            // The follower as seen from the leader, from the leader's course (its heading when
            // slow) — also for the line-of-sight reference, whose own frame would make the
            // bearing error zero by construction.
            let (c, si) = if self.params.reference == HeadingReference::LineOfSight {
                let psi = tr.target_course(0.2).unwrap_or(tr.target_yaw());
                (psi.cos(), psi.sin())
            } else {
                (c, si)
            };
            let rel = -tr.position;
            let along = rel.x * c + rel.y * si;
            let across = -rel.x * si + rel.y * c;
            errs.range_error = Some(along.hypot(across) - range);
            errs.bearing_error = Some(wrap_pi(across.atan2(along) - bearing));
        }
        errs
    }

    fn formation_demand(
        &self,
        slots: &[Slot],
        tracks: &[&TrackOutput],
        input: &ControlInput<'_>,
    ) -> Demand {
        let p = &self.params;
        let nav = input.nav;
        let wsum: f64 = slots.iter().map(|s| s.weight).sum();
        let e = slots
            .iter()
            .map(|s| s.error * s.weight)
            .sum::<Vector3<f64>>()
            / wsum;
        let v = slots
            .iter()
            .map(|s| s.velocity * s.weight)
            .sum::<Vector3<f64>>()
            / wsum;
        let psi_ref = slots[0].psi_ref;
        if self.autopilot.is_holonomic() {
            let heading = match p.facing {
                Facing::Target => {
                    let tp = tracks[0].position;
                    wrap_pi(tp.y.atan2(tp.x) - p.camera_bearing)
                }
                Facing::Reference => psi_ref,
            };
            let mut vel = v;
            if vel.norm() > p.max_speed {
                vel *= p.max_speed / vel.norm();
            }
            return Demand::Station {
                position_error: e,
                velocity: vel,
                heading,
            };
        }
        let vh = Vector2::new(v.x, v.y);
        let r = Vector2::new(psi_ref.cos(), psi_ref.sin());
        let (chi, slot_speed) = if p.reference == HeadingReference::LineOfSight {
            // Pursuit: steer along the line of sight, at the leader's speed along it.
            (psi_ref, vh.dot(&r).max(0.0))
        } else if vh.norm() > 0.2 {
            let along = r * vh.dot(&r);
            let v_ff = along + (vh - along) * p.velocity_feedforward;
            (v_ff.y.atan2(v_ff.x), vh.norm())
        } else {
            (psi_ref, vh.norm())
        };
        let t_hat = Vector2::new(chi.cos(), chi.sin());
        let n_hat = Vector2::new(-chi.sin(), chi.cos());
        let eh = Vector2::new(e.x, e.y);
        let e_along = eh.dot(&t_hat);
        let e_across = eh.dot(&n_hat);
        let speed = (slot_speed + p.along_gain * e_along).clamp(p.min_speed, p.max_speed);
        let heading = wrap_pi(chi + (e_across / p.lookahead).atan());
        let _ = nav;
        Demand::Course {
            speed,
            heading,
            depth: nav.depth + e.z,
        }
    }
}

impl Controller for FormationFollower {
    fn step(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let nav = input.nav;
        let mut notes = Vec::new();
        // The freshest tracking link decides the safety mode.
        let tracks: Vec<(&FormationLink, &TrackOutput)> = self
            .params
            .links
            .iter()
            .filter_map(|l| input.track(l.target).map(|t| (l, t)))
            .collect();
        let best = tracks
            .iter()
            .map(|(_, t)| *t)
            .filter(|t| t.state == TrackState::Tracking)
            .min_by(|a, b| a.staleness.total_cmp(&b.staleness))
            .or_else(|| tracks.first().map(|(_, t)| *t));
        let safety = self.supervisor.assess(input.t, nav, best);
        let (mut demand, mut mode) = if safety.is_normal() {
            let usable: Vec<(&FormationLink, &TrackOutput)> = tracks
                .iter()
                .copied()
                .filter(|(_, t)| self.usable(t))
                .collect();
            let slots: Vec<Slot> = usable.iter().map(|(l, t)| self.slot(l, t)).collect();
            let trs: Vec<&TrackOutput> = usable.iter().map(|(_, t)| *t).collect();
            if slots.is_empty() {
                // Cannot happen when the supervisor says normal, but never panic.
                (
                    Demand::Course {
                        speed: self.params.min_speed,
                        heading: nav.yaw(),
                        depth: nav.depth,
                    },
                    Mode::Hold,
                )
            } else {
                let d = self.formation_demand(&slots, &trs, input);
                let mode = if matches!(safety, SafetyMode::Coast) {
                    Mode::Coast
                } else {
                    Mode::Formation
                };
                (d, mode)
            }
        } else {
            let d = safety.demand(nav).unwrap_or(Demand::Course {
                speed: self.params.min_speed,
                heading: nav.yaw(),
                depth: nav.depth,
            });
            let m = if matches!(safety, SafetyMode::Search { .. }) {
                Mode::Search
            } else {
                Mode::Hold
            };
            (d, m)
        };
        if safety.is_normal() {
            match demand {
                Demand::Course {
                    speed,
                    heading,
                    depth,
                } => self.supervisor.record_good(heading, depth, speed),
                Demand::Station {
                    position_error,
                    heading,
                    velocity,
                } => self.supervisor.record_good(
                    heading,
                    nav.depth + position_error.z,
                    velocity.xy().norm(),
                ),
                Demand::Turn { .. } => {}
            }
        }
        // Never drive into a vehicle we still have a track of.
        for (_, tr) in &tracks {
            if tr.state != TrackState::Lost {
                let (d, acted) = self.params.separation.limit(demand, tr);
                if acted {
                    demand = d;
                    mode = Mode::SeparationGuard;
                    notes.push(format!(
                        "separation guard: target {} at {:.2} m",
                        tr.target,
                        tr.range()
                    ));
                }
            }
        }
        let command = self.autopilot.command(&demand, nav, input.dt);
        let mut errors = self.errors(input);
        if let Demand::Course { heading, depth, .. } = demand {
            errors.heading = Some(wrap_pi(heading - nav.yaw()));
            errors.depth = Some(depth - nav.depth);
        }
        ControlOutput {
            command,
            status: ControlStatus {
                mode,
                demand,
                errors,
                notes,
            },
        }
    }

    fn name(&self) -> &'static str {
        "formation_follower"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::ControlEvents;
    use crate::filter::{FilterGeometry, FilterParams, RelativePoseFilter};
    use crate::guidance::Waypoint;
    use crate::leader::{LeaderController, LeaderParams};
    use crate::testsim::{Holonomic, Torpedo, Vehicle, Vision};

    /// One follower's set-up in the test world: which vehicle it watches, its controller, filter
    /// and camera.
    struct Follower {
        watches: usize,
        controller: FormationFollower,
        filter: RelativePoseFilter,
        vision: Vision,
    }

    /// Per-step record for the metrics.
    struct Record {
        t: f64,
        /// Per follower: (true horizontal range to the watched vehicle, true bearing of the
        /// follower from the watched vehicle's heading, mode).
        links: Vec<(f64, f64, Mode)>,
        leader_turning: bool,
        /// True depth of vehicle 1 minus vehicle 0, m.
        depth_difference: f64,
    }

    /// Run a world: vehicle 0 is a torpedo leader on `waypoints` at 1.5 m/s (or `leader_speed`),
    /// the followers watch the given vehicles. `occluded(t)` hides every pattern.
    fn run(
        waypoints: Vec<Waypoint>,
        leader_speed: f64,
        mut vehicles: Vec<Vehicle>,
        mut followers: Vec<(usize, Follower)>,
        seconds: f64,
        occluded: &dyn Fn(f64) -> bool,
    ) -> Vec<Record> {
        let dt = 0.05;
        let mut leader = LeaderController::new(
            waypoints,
            LeaderParams {
                speed: leader_speed,
                ..LeaderParams::default()
            },
            Autopilot::remus100().unwrap(),
        )
        .unwrap();
        let mut out = Vec::new();
        for k in 0..(seconds / dt) as usize {
            let t = k as f64 * dt;
            let poses: Vec<_> = vehicles.iter().map(Vehicle::pose).collect();
            let navs: Vec<_> = vehicles.iter().map(Vehicle::nav).collect();
            let mut cmds = Vec::new();
            let lo = leader.step(&ControlInput {
                t,
                dt,
                nav: &navs[0],
                tracks: &[],
                events: ControlEvents::default(),
            });
            cmds.push((0usize, lo.command));
            let mut links = Vec::new();
            for (me, f) in &mut followers {
                f.filter.propagate(t, &navs[*me]).unwrap();
                for m in f
                    .vision
                    .step(k, t, &poses[*me], &poses[f.watches], !occluded(t))
                {
                    f.filter.update(&m).unwrap();
                }
                let tracks: Vec<_> = f.filter.output().into_iter().collect();
                let o = f.controller.step(&ControlInput {
                    t,
                    dt,
                    nav: &navs[*me],
                    tracks: &tracks,
                    events: ControlEvents::default(),
                });
                cmds.push((*me, o.command));
                let rel = vehicles[*me].pos() - vehicles[f.watches].pos();
                let psi = vehicles[f.watches].yaw();
                let along = rel.x * psi.cos() + rel.y * psi.sin();
                let across = -rel.x * psi.sin() + rel.y * psi.cos();
                links.push((along.hypot(across), across.atan2(along), o.status.mode));
            }
            let turning = match &vehicles[0] {
                Vehicle::T(v) => v.r.abs() > 0.01,
                Vehicle::H(v) => v.r.abs() > 0.01,
            };
            for (i, c) in cmds {
                vehicles[i].step(&c, dt);
            }
            out.push(Record {
                t,
                links,
                leader_turning: turning,
                depth_difference: vehicles[1].pos().z - vehicles[0].pos().z,
            });
        }
        out
    }

    fn torpedo_follower(watches: usize, range: f64, seed: u64) -> Follower {
        let g = FilterGeometry::forward_camera(0.6, -0.6);
        Follower {
            watches,
            controller: FormationFollower::new(
                FormationParams::remus_behind(watches, range),
                Autopilot::remus100().unwrap(),
            )
            .unwrap(),
            filter: RelativePoseFilter::new(FilterParams::vehicle(), g, watches).unwrap(),
            vision: Vision::new(g, seed),
        }
    }

    fn rms(x: impl Iterator<Item = f64>) -> f64 {
        let v: Vec<f64> = x.collect();
        (v.iter().map(|a| a * a).sum::<f64>() / v.len().max(1) as f64).sqrt()
    }

    fn straight_then_turn() -> Vec<Waypoint> {
        vec![
            Waypoint::new(0.0, 0.0, 5.0),
            Waypoint::new(150.0, 0.0, 5.0),
            Waypoint::new(150.0, 200.0, 5.0),
        ]
    }

    /// A torpedo follower on vision (10 Hz estimates with 0.1 s latency, 2° / 2–8 cm noise, a
    /// ±30° camera cone) holds 5 m behind a torpedo leader on the kinematic model: starting 7 m
    /// behind and 1 m to the side, after 40 s of settling the range error RMS is ≤ 0.25 m and the
    /// bearing RMS ≤ 3° on the straight leg, the range error stays ≤ 0.75 m through the 90° turn,
    /// the separation never falls below one vehicle length (1.33 m), the follower spends the
    /// straight leg in formation mode, and its 0.4 m initial depth difference is gone (< 0.1 m).
    #[test]
    fn torpedo_follower_holds_offset_behind_leader() {
        let vehicles = vec![
            Vehicle::T(Torpedo::new(Vector3::new(0.0, 0.0, 5.0), 0.0, 1.5)),
            Vehicle::T(Torpedo::new(Vector3::new(-7.0, 1.0, 5.4), 0.0, 1.5)),
        ];
        let rec = run(
            straight_then_turn(),
            1.5,
            vehicles,
            vec![(1, torpedo_follower(0, 5.0, 11))],
            150.0,
            &|_| false,
        );
        let straight = rec.iter().filter(|r| r.t > 40.0 && r.t < 95.0);
        let range_rms = rms(straight.clone().map(|r| r.links[0].0 - 5.0));
        let bearing_rms = rms(straight
            .clone()
            .map(|r| wrap_pi(r.links[0].1 - std::f64::consts::PI)));
        let turn_max = rec
            .iter()
            .filter(|r| r.t > 95.0)
            .map(|r| (r.links[0].0 - 5.0).abs())
            .fold(0.0, f64::max);
        let min_sep = rec.iter().map(|r| r.links[0].0).fold(f64::MAX, f64::min);
        eprintln!(
            "range RMS {range_rms:.3} m, bearing RMS {:.2}°, turn max {turn_max:.3} m, min sep {min_sep:.2} m",
            bearing_rms.to_degrees()
        );
        assert!(range_rms <= 0.25, "range RMS {range_rms}");
        assert!(
            bearing_rms <= 3f64.to_radians(),
            "bearing RMS {bearing_rms}"
        );
        assert!(turn_max <= 0.75, "turn max range error {turn_max}");
        assert!(min_sep >= 1.33, "min separation {min_sep}");
        assert!(straight.clone().all(|r| r.links[0].2 == Mode::Formation));
        // The follower started 0.4 m deeper; the depth offset of 0 is held.
        assert!(rec.last().unwrap().depth_difference.abs() < 0.1);
        let _ = rec.iter().any(|r| r.leader_turning);
    }

    /// A chain (leader → follower 1 → follower 2, each watching the one ahead) and a second
    /// follower on the same leader (a wing slot 7 m out at bearing 160°, on the leader's course)
    /// work with independent controllers: on the straight leg every link's range error RMS is
    /// ≤ 0.3 m.
    #[test]
    fn chain_and_two_followers_on_one_leader() {
        let vehicles = vec![
            Vehicle::T(Torpedo::new(Vector3::new(0.0, 0.0, 5.0), 0.0, 1.5)),
            Vehicle::T(Torpedo::new(Vector3::new(-5.5, 0.5, 5.0), 0.0, 1.5)),
            Vehicle::T(Torpedo::new(Vector3::new(-11.0, -0.5, 5.0), 0.0, 1.5)),
            Vehicle::T(Torpedo::new(Vector3::new(-6.5, 2.0, 5.0), 0.0, 1.5)),
        ];
        let mut wing = torpedo_follower(0, 0.0, 23);
        wing.controller.params.reference = HeadingReference::LeaderCourse;
        wing.controller.params.links[0].offset = FormationOffset::RangeBearing {
            range: 7.0,
            bearing: 160f64.to_radians(),
            depth_offset: 0.0,
        };
        let rec = run(
            vec![Waypoint::new(0.0, 0.0, 5.0), Waypoint::new(300.0, 0.0, 5.0)],
            1.5,
            vehicles,
            vec![
                (1, torpedo_follower(0, 5.0, 21)),
                (2, torpedo_follower(1, 5.0, 22)),
                (3, wing),
            ],
            90.0,
            &|_| false,
        );
        let late: Vec<_> = rec.iter().filter(|r| r.t > 40.0).collect();
        for (i, want) in [(0usize, 5.0), (1, 5.0), (2, 7.0)] {
            let e = rms(late.iter().map(|r| r.links[i].0 - want));
            eprintln!("link {i}: range RMS {e:.3} m");
            assert!(e <= 0.3, "link {i}: range RMS {e}");
        }
    }

    /// Negative control: with the leader's lights off (no estimate ever), the follower does not
    /// hold the formation — it holds its heading and depth, slows, then searches — and after 60 s
    /// it is far (> 10 m) from its slot. Vision, not truth, closes the loop.
    #[test]
    fn lights_off_does_not_hold_formation() {
        let vehicles = vec![
            Vehicle::T(Torpedo::new(Vector3::new(0.0, 0.0, 5.0), 0.0, 1.5)),
            Vehicle::T(Torpedo::new(Vector3::new(-7.0, 1.0, 5.0), 0.0, 1.5)),
        ];
        let rec = run(
            vec![Waypoint::new(0.0, 0.0, 5.0), Waypoint::new(300.0, 0.0, 5.0)],
            1.5,
            vehicles,
            vec![(1, torpedo_follower(0, 5.0, 31))],
            60.0,
            &|_| true,
        );
        let last = rec.last().unwrap();
        assert!(
            (last.links[0].0 - 5.0).abs() > 10.0,
            "range {}",
            last.links[0].0
        );
        assert!(
            rec.iter()
                .all(|r| matches!(r.links[0].2, Mode::Hold | Mode::Search))
        );
        assert!(rec.iter().any(|r| r.links[0].2 == Mode::Search));
    }

    /// Lost track → safe mode → re-acquisition in the closed loop: a 4 s occlusion on the straight
    /// leg takes the follower through coast into hold (never search, never closer than one
    /// vehicle length); within 1 s of the lights being visible again it is back in formation, and
    /// from 40 s after the occlusion its range error RMS is back under 0.3 m (slowed down in hold,
    /// it can only catch up slowly: the 1700 rpm propeller limit gives ~1.64 m/s on this model
    /// against the leader's 1.5).
    #[test]
    fn occlusion_safe_mode_and_reacquisition() {
        let vehicles = vec![
            Vehicle::T(Torpedo::new(Vector3::new(0.0, 0.0, 5.0), 0.0, 1.5)),
            Vehicle::T(Torpedo::new(Vector3::new(-5.0, 0.0, 5.0), 0.0, 1.5)),
        ];
        let rec = run(
            vec![Waypoint::new(0.0, 0.0, 5.0), Waypoint::new(300.0, 0.0, 5.0)],
            1.5,
            vehicles,
            vec![(1, torpedo_follower(0, 5.0, 41))],
            110.0,
            &|t| (40.0..44.0).contains(&t),
        );
        let during: Vec<Mode> = rec
            .iter()
            .filter(|r| (40.0..44.0).contains(&r.t))
            .map(|r| r.links[0].2)
            .collect();
        assert!(during.contains(&Mode::Coast), "{during:?}");
        assert!(during.contains(&Mode::Hold));
        assert!(!during.contains(&Mode::Search));
        let back = rec
            .iter()
            .find(|r| r.t >= 44.0 && r.links[0].2 == Mode::Formation)
            .map(|r| r.t)
            .unwrap();
        assert!(back - 44.0 <= 1.0, "re-acquired after {} s", back - 44.0);
        let min_sep = rec.iter().map(|r| r.links[0].0).fold(f64::MAX, f64::min);
        assert!(min_sep >= 1.33, "min separation {min_sep}");
        let e = rms(rec
            .iter()
            .filter(|r| r.t > 84.0)
            .map(|r| r.links[0].0 - 5.0));
        eprintln!("range RMS after recovery {e:.3} m");
        assert!(e <= 0.3, "range RMS after recovery {e}");
    }

    /// A fully actuated follower (BlueROV2-Heavy-like model, thrust allocation) holds a level
    /// offset 3 m behind and 1.5 m to starboard of a torpedo leader moving at 0.8 m/s, pointing
    /// its camera at the leader: slot error RMS ≤ 0.2 m after 30 s.
    #[test]
    fn fully_actuated_follower_holds_slot() {
        let vehicles = vec![
            Vehicle::T(Torpedo::new(Vector3::new(0.0, 0.0, 5.0), 0.0, 0.8)),
            Vehicle::H(Holonomic::new(Vector3::new(-4.0, 0.5, 5.5), 0.0)),
        ];
        let g = FilterGeometry::forward_camera(0.2, -0.6);
        let f = Follower {
            watches: 0,
            controller: FormationFollower::new(
                FormationParams::bluerov_at(0, -3.0, 1.5, 0.0),
                Autopilot::bluerov2_heavy().unwrap(),
            )
            .unwrap(),
            filter: RelativePoseFilter::new(FilterParams::vehicle(), g, 0).unwrap(),
            vision: Vision::new(g, 51),
        };
        let rec = run(
            vec![Waypoint::new(0.0, 0.0, 5.0), Waypoint::new(300.0, 0.0, 5.0)],
            0.8,
            vehicles,
            vec![(1, f)],
            70.0,
            &|_| false,
        );
        let want_range = 3.0f64.hypot(1.5);
        let want_bearing = 1.5f64.atan2(-3.0);
        let late: Vec<_> = rec.iter().filter(|r| r.t > 30.0).collect();
        let e = rms(late.iter().map(|r| {
            let (rng, b) = (r.links[0].0, r.links[0].1);
            let p = Vector2::new(rng * b.cos(), rng * b.sin());
            let w = Vector2::new(
                want_range * want_bearing.cos(),
                want_range * want_bearing.sin(),
            );
            (p - w).norm()
        }));
        eprintln!("slot error RMS {e:.3} m");
        assert!(e <= 0.2, "slot error RMS {e}");
        assert!(late.iter().all(|r| r.links[0].2 == Mode::Formation));
    }

    fn synthetic(target: usize, pos: Vector3<f64>, sigma: f64, state: TrackState) -> TrackOutput {
        TrackOutput {
            target,
            t: 0.0,
            state,
            position: pos,
            position_body: pos,
            velocity: Vector3::new(0.5, 0.0, 0.0),
            relative_velocity: Vector3::zeros(),
            nav_from_target: nalgebra::UnitQuaternion::identity(),
            angular_velocity: Vector3::zeros(),
            covariance: crate::filter::Covariance12::identity() * (sigma * sigma / 3.0),
            position_sigma: sigma,
            staleness: 0.1,
            consecutive_rejections: 0,
        }
    }

    /// A tail follower watching two vehicles combines their slots weighted by `w/σ²`: with
    /// slot errors (+1, 0, 0) m from a track of σ 0.1 m and (0, 0, 0) from one of σ 1 m the
    /// demanded error is 100/101 m; a lost track is left out; a depth offset enters as a depth
    /// difference; the leader's body-frame offset uses its estimated attitude.
    #[test]
    fn multi_link_weighting_and_offsets() {
        let mut params = FormationParams::bluerov_at(1, -5.0, 0.0, 0.0);
        params.reference = HeadingReference::Fixed(0.0);
        params.links.push(FormationLink {
            target: 2,
            offset: FormationOffset::Level {
                along: -5.0,
                across: 0.0,
                down: 0.0,
            },
            weight: 1.0,
        });
        let mut f = FormationFollower::new(params, Autopilot::bluerov2_heavy().unwrap()).unwrap();
        let nav = crate::Navigation::default();
        let demand_of = |f: &mut FormationFollower, tracks: &[TrackOutput]| {
            let out = f.step(&ControlInput {
                t: 0.0,
                dt: 0.05,
                nav: &nav,
                tracks,
                events: ControlEvents::default(),
            });
            match out.status.demand {
                Demand::Station { position_error, .. } => position_error,
                d => panic!("{d:?}"),
            }
        };
        // Slots: target 1 at 6 m ahead → slot 1 m ahead; target 2 at 5 m → slot here.
        let a = synthetic(1, Vector3::new(6.0, 0.0, 0.0), 0.1, TrackState::Tracking);
        let b = synthetic(2, Vector3::new(5.0, 0.0, 0.0), 1.0, TrackState::Tracking);
        let e = demand_of(&mut f, &[a.clone(), b.clone()]);
        approx::assert_relative_eq!(e.x, 100.0 / 101.0, epsilon = 1e-9);
        let lost = synthetic(2, Vector3::new(5.0, 0.0, 0.0), 1.0, TrackState::Lost);
        let e = demand_of(&mut f, &[a.clone(), lost]);
        approx::assert_relative_eq!(e.x, 1.0, epsilon = 1e-9);

        // Depth offset: follower 2 m deeper than a leader at the same depth → error +2 m down.
        let mut p = FormationParams::remus_behind(1, 5.0);
        p.links[0].offset = FormationOffset::RangeBearing {
            range: 5.0,
            bearing: std::f64::consts::PI,
            depth_offset: 2.0,
        };
        let mut f = FormationFollower::new(p, Autopilot::remus100().unwrap()).unwrap();
        let out = f.step(&ControlInput {
            t: 0.0,
            dt: 0.05,
            nav: &nav,
            tracks: std::slice::from_ref(&a),
            events: ControlEvents::default(),
        });
        match out.status.demand {
            Demand::Course { depth, .. } => approx::assert_relative_eq!(depth, 2.0, epsilon = 1e-9),
            d => panic!("{d:?}"),
        }

        // Leader-body offset: a leader yawed 90° (facing east) with offset 5 m behind in its
        // body frame puts the slot 5 m west of it.
        let mut p = FormationParams::bluerov_at(1, -5.0, 0.0, 0.0);
        p.links[0].offset = FormationOffset::LeaderBody(Vector3::new(-5.0, 0.0, 0.0));
        let mut f = FormationFollower::new(p, Autopilot::bluerov2_heavy().unwrap()).unwrap();
        let mut t = synthetic(1, Vector3::new(0.0, 5.0, 0.0), 0.1, TrackState::Tracking);
        t.nav_from_target =
            nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let e = demand_of(&mut f, &[t]);
        approx::assert_relative_eq!(e, Vector3::new(0.0, 0.0, 0.0), epsilon = 1e-9);

        // A line-of-sight reference with a wing slot is refused.
        let mut p = FormationParams::remus_behind(1, 5.0);
        p.links[0].offset = FormationOffset::RangeBearing {
            range: 5.0,
            bearing: 2.0,
            depth_offset: 0.0,
        };
        assert!(FormationFollower::new(p, Autopilot::remus100().unwrap()).is_err());
    }

    /// The share of the slot's sideways velocity a torpedo follower steers along: a slot 5 m
    /// ahead on the reference (north) that moves north at 1.5 m/s and east at 0.5 m/s gives
    /// the heading of that velocity with all of it, north with none of it, and in between with
    /// half; a share outside 0 … 1 is refused.
    #[test]
    fn sideways_velocity_feedforward_share() {
        let nav = crate::Navigation::default();
        let heading_with = |share: f64| {
            let mut p = FormationParams::remus_behind(1, 5.0);
            p.reference = HeadingReference::Fixed(0.0);
            p.links[0].offset = FormationOffset::Level {
                along: -5.0,
                across: 0.0,
                down: 0.0,
            };
            p.velocity_feedforward = share;
            let mut f = FormationFollower::new(p, Autopilot::remus100().unwrap()).unwrap();
            let mut tr = synthetic(1, Vector3::new(5.0, 0.0, 0.0), 0.1, TrackState::Tracking);
            tr.velocity = Vector3::new(1.5, 0.5, 0.0);
            let out = f.step(&ControlInput {
                t: 0.0,
                dt: 0.05,
                nav: &nav,
                tracks: std::slice::from_ref(&tr),
                events: ControlEvents::default(),
            });
            match out.status.demand {
                Demand::Course { heading, .. } => heading,
                d => panic!("{d:?}"),
            }
        };
        approx::assert_relative_eq!(heading_with(1.0), (0.5f64 / 1.5).atan(), epsilon = 1e-9);
        approx::assert_relative_eq!(heading_with(0.0), 0.0, epsilon = 1e-9);
        approx::assert_relative_eq!(heading_with(0.5), (0.25f64 / 1.5).atan(), epsilon = 1e-9);
        let mut p = FormationParams::remus_behind(1, 5.0);
        p.velocity_feedforward = 1.5;
        assert!(FormationFollower::new(p, Autopilot::remus100().unwrap()).is_err());
    }
}
