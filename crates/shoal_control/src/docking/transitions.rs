//! The docking state machine's transitions (see the [`crate::docking`] module docs): entering a
//! phase, aborting to the retry loop, and the checks of each phase.

use nalgebra::Vector3;
use shoal_math::wrap_pi;

use super::{DockingController, DockingGeometry, DockingPhase, StationView};
use crate::controller::ControlInput;
use crate::filter::TrackState;
use crate::nav::Navigation;

impl DockingController {
    /// Enter `phase` (a note says why), resetting what the new phase starts afresh.
    pub(super) fn enter(&mut self, phase: DockingPhase, notes: &mut Vec<String>, why: &str) {
        if phase != self.phase {
            notes.push(format!(
                "{} → {}: {why}",
                self.phase.as_str(),
                phase.as_str()
            ));
            self.phase = phase;
            self.history.push(phase);
            self.contact_since = None;
            if matches!(phase, DockingPhase::Approach) {
                self.y_int = 0.0;
            }
        }
    }

    /// Abort the attempt: freeze the mouth and the standoff point in the navigation frame and
    /// back off (or fail when no retries are left).
    fn abort(
        &mut self,
        geo: Option<&DockingGeometry>,
        nav: &Navigation,
        notes: &mut Vec<String>,
        why: &str,
    ) {
        self.brake_on_loop = geo.is_some_and(|g| g.lateral > self.params.mouth_radius);
        if let Some(g) = geo {
            self.swerve_side = if g.cross_track < 0.0 { -1.0 } else { 1.0 };
            // Starboard of the entry direction, horizontal.
            let across = Vector3::new(-g.entry_heading.sin(), g.entry_heading.cos(), 0.0);
            let offset = if self.autopilot.is_holonomic() {
                0.0
            } else {
                self.swerve_side * self.params.loop_offset
            };
            self.standoff_nav = Some(
                nav.position + g.mouth + g.axis * self.params.standoff_distance + across * offset,
            );
            self.mouth_nav = Some(nav.position + g.mouth);
        } else if self.standoff_nav.is_none() {
            // Never saw the geometry: back off along the reverse of the current heading.
            let fwd = nav.attitude * Vector3::x();
            let axis = -Vector3::new(fwd.x, fwd.y, 0.0).normalize();
            self.standoff_nav = Some(nav.position + axis * self.params.standoff_distance);
            self.mouth_nav = Some(nav.position);
        }
        self.backoff_depth = nav.depth;
        if self.retries >= self.params.max_retries {
            self.enter(
                DockingPhase::Failed,
                notes,
                &format!("{why}; no retries left"),
            );
        } else {
            self.enter(DockingPhase::BackOff, notes, why);
        }
    }

    /// The phase changes of one step.
    pub(super) fn transition(
        &mut self,
        input: &ControlInput<'_>,
        view: &StationView<'_>,
        notes: &mut Vec<String>,
    ) {
        let nav = input.nav;
        let p = self.params;
        let StationView {
            track,
            tracking,
            in_blind,
            geo,
        } = *view;
        match self.phase {
            DockingPhase::Searching => {
                if tracking {
                    self.enter(DockingPhase::Approach, notes, "station tracked");
                }
            }
            DockingPhase::Approach | DockingPhase::Align | DockingPhase::Homing => {
                let stale = track
                    .is_none_or(|t| t.state == TrackState::Lost || t.staleness > p.abort_stale_s);
                if input.events.contact && self.contact_since.is_none() {
                    self.contact_since = Some(input.t);
                }
                let latch_overdue = self
                    .contact_since
                    .is_some_and(|t0| input.t - t0 >= p.latch_wait_s);
                if latch_overdue && !input.events.captured {
                    self.abort(geo.as_ref(), nav, notes, "contact without capture");
                } else if stale && !in_blind {
                    self.abort(geo.as_ref(), nav, notes, "station estimate lost");
                } else if let Some(g) = geo {
                    // Against the heading that holds the entry course in the current.
                    let crab = self.crab(g.entry_heading, nav, p.homing_speed);
                    let heading_err = wrap_pi(g.entry_heading - crab - nav.yaw()).abs();
                    // Cross-track at the mouth if the course over ground were held (within 45°
                    // of the entry direction; otherwise no prediction).
                    let v = nav.velocity_nav();
                    let course_err = wrap_pi(v.y.atan2(v.x) - g.entry_heading);
                    let predicted_miss = if course_err.abs() < std::f64::consts::FRAC_PI_4 {
                        g.cross_track + g.distance.max(0.0) * course_err.tan()
                    } else {
                        f64::INFINITY
                    };
                    match self.phase {
                        DockingPhase::Approach if g.distance <= p.align_distance => {
                            self.enter(DockingPhase::Align, notes, "near the axis entry");
                        }
                        DockingPhase::Align => {
                            if g.lateral <= p.homing_lateral && heading_err <= p.homing_heading {
                                self.enter(DockingPhase::Homing, notes, "aligned");
                            } else if !self.autopilot.is_holonomic()
                                && g.distance < p.early_abort_distance
                                && g.lateral > p.early_abort_lateral
                                && predicted_miss * g.cross_track > 0.0
                                && predicted_miss.abs() > p.mouth_radius
                            {
                                self.abort(geo.as_ref(), nav, notes, "will miss the mouth");
                            } else if g.distance < p.min_align_distance {
                                if g.lateral <= p.homing_lateral
                                    || predicted_miss.abs() <= p.homing_lateral
                                {
                                    self.enter(
                                        DockingPhase::Homing,
                                        notes,
                                        "committed on the axis",
                                    );
                                } else {
                                    self.abort(geo.as_ref(), nav, notes, "not aligned in time");
                                }
                            }
                        }
                        DockingPhase::Homing => {
                            let corridor = p
                                .mouth_radius
                                .max(g.distance.max(0.0) * p.cone_half_angle.tan());
                            // Off the cone and not converging back onto the mouth.
                            if g.lateral > corridor && predicted_miss.abs() > p.mouth_radius {
                                self.abort(geo.as_ref(), nav, notes, "left the cone");
                            }
                        }
                        _ => {}
                    }
                }
            }
            DockingPhase::BackOff => {
                let reached = self
                    .standoff_nav
                    .is_none_or(|s| (s - nav.position).xy().norm() <= p.standoff_radius)
                    || input.t - self.phase_t > p.reacquire_timeout_s;
                if reached {
                    self.enter(DockingPhase::Reorient, notes, "standoff reached");
                }
            }
            DockingPhase::Reorient => {
                let facing = self.mouth_nav.is_some_and(|m| {
                    let d = m - nav.position;
                    wrap_pi(d.y.atan2(d.x) - nav.yaw()).abs() <= p.reorient_heading
                });
                if tracking && facing {
                    self.retries += 1;
                    let n = self.retries;
                    self.enter(DockingPhase::Approach, notes, &format!("retry {n}"));
                } else if input.t - self.phase_t > p.reacquire_timeout_s {
                    self.retries += 1;
                    self.abort(None, nav, notes, "station not re-acquired");
                }
            }
            DockingPhase::Captured | DockingPhase::Failed => {}
        }
    }
}
