//! What each docking phase asks of the autopilot (see the [`crate::docking`] module docs): LOS
//! along the station's axis with the crab feed-forward, the search sweep, the retry loop
//! (back-off, re-orientation, braking, stall recovery) and the hold of the final phases.

use nalgebra::Vector3;
use shoal_math::wrap_pi;

use super::geometry::starboard_of;
use super::{DockingController, DockingGeometry, DockingPhase, StationView};
use crate::autopilot::Demand;
use crate::controller::ControlInput;
use crate::nav::Navigation;

/// How far outside the turning circle the mouth must be before a re-orienting torpedo vehicle
/// that was opening the distance turns towards it (a share of the radius; hysteresis).
const OPENING_CLEARANCE: f64 = 1.1;

impl DockingController {
    /// The demand of the current phase.
    pub(super) fn phase_demand(
        &mut self,
        input: &ControlInput<'_>,
        view: &StationView<'_>,
    ) -> Demand {
        let nav = input.nav;
        let p = self.params;
        let StationView { track, geo, .. } = *view;
        let hold = Demand::Station {
            position_error: Vector3::zeros(),
            velocity: Vector3::zeros(),
            heading: nav.yaw(),
        };
        match self.phase {
            DockingPhase::Searching
                if !self.seen
                    && let Some(plan) = p.transit
                    && self
                        .transit_arrived
                        .is_none_or(|t0| input.t - t0 < plan.along_axis_s) =>
            {
                self.transit_demand(input.t, nav, &plan)
            }
            DockingPhase::Searching
                if !self.seen
                    && !self.autopilot.is_holonomic()
                    && input.t - self.phase_t > p.search_sweep_after_s =>
            {
                self.sweep_demand(nav)
            }
            DockingPhase::Searching => self
                .supervisor
                .assess(input.t, nav, track)
                .demand(nav)
                .unwrap_or(hold),
            DockingPhase::Approach | DockingPhase::Align | DockingPhase::Homing => match geo {
                Some(g) => {
                    let (speed, look) = match self.phase {
                        DockingPhase::Approach => (p.approach_speed, p.lookahead),
                        DockingPhase::Align => (p.align_speed, p.lookahead),
                        _ => (p.homing_speed, p.homing_lookahead),
                    };
                    let d = self.axis_demand(&g, input.nav, speed, look, input.dt);
                    match d {
                        // Keep the station in view: clamp the heading around its bearing.
                        Demand::Course {
                            speed,
                            heading,
                            depth,
                        } if self.phase != DockingPhase::Homing => {
                            let to_mouth = g.mouth.y.atan2(g.mouth.x);
                            let lim = p.max_bearing_to_station;
                            let off = wrap_pi(heading - to_mouth).clamp(-lim, lim);
                            Demand::Course {
                                speed,
                                heading: wrap_pi(to_mouth + off),
                                depth,
                            }
                        }
                        other => other,
                    }
                }
                None => hold,
            },
            DockingPhase::BackOff if !self.autopilot.is_holonomic() => {
                // Fly forward to the standoff point; while it lies far behind, turn to the
                // loop's side (away from the mouth) rather than the shorter way.
                let s = self.standoff_nav.unwrap_or(nav.position);
                let d = s - nav.position;
                let course = d.y.atan2(d.x);
                let yaw = nav.yaw();
                let heading = if wrap_pi(course - yaw).abs() > std::f64::consts::FRAC_PI_2 {
                    wrap_pi(yaw + self.swerve_side * std::f64::consts::FRAC_PI_3)
                } else {
                    wrap_pi(course - self.crab(course, nav, p.reorient_speed))
                };
                let speed = if self.closing_on_mouth(nav) {
                    p.brake_speed
                } else {
                    p.reorient_speed.max(p.lost.min_speed)
                };
                Demand::Course {
                    speed,
                    heading,
                    depth: self.backoff_depth,
                }
            }
            DockingPhase::BackOff => {
                let s = self.standoff_nav.unwrap_or(nav.position);
                let m = self.mouth_nav.unwrap_or(nav.position);
                let to_station = m - s;
                let err = s - nav.position;
                let mut v = err.normalize() * p.backoff_speed;
                if !v.iter().all(|x| x.is_finite()) {
                    v = Vector3::zeros();
                }
                Demand::Station {
                    position_error: Vector3::new(err.x, err.y, 0.0),
                    velocity: Vector3::new(v.x, v.y, 0.0),
                    heading: to_station.y.atan2(to_station.x),
                }
            }
            DockingPhase::Reorient => {
                let m = self.mouth_nav.unwrap_or(nav.position);
                let d = m - nav.position;
                let heading = self.reorient_heading(nav, d.y.atan2(d.x), m);
                if self.autopilot.is_holonomic() {
                    Demand::Station {
                        position_error: Vector3::zeros(),
                        velocity: Vector3::zeros(),
                        heading,
                    }
                } else {
                    Demand::Course {
                        speed: p.reorient_speed,
                        heading,
                        depth: nav.depth,
                    }
                }
            }
            DockingPhase::Captured | DockingPhase::Failed => hold,
        }
    }

    /// LOS demand along the axis.
    fn axis_demand(
        &mut self,
        g: &DockingGeometry,
        nav: &Navigation,
        speed: f64,
        lookahead: f64,
        dt: f64,
    ) -> Demand {
        // With a measured cross current the crab feed-forward does the integral's work; the
        // integral then only winds up in the turn-in transient and overshoots (docking_coastal:
        // 28/40 → 36/40 on the world's goals without it), so it is off above `integral_max_current`.
        let measured_cross = self
            .current
            .map_or(0.0, |c| starboard_of(&c, g.entry_heading).abs());
        let sigma = if self.params.max_crab_angle > 0.0
            && measured_cross > self.params.integral_max_current
        {
            0.0
        } else {
            self.params.integral_gain
        };
        let e = g.cross_track;
        // Conditional integration near the axis only (anti-windup, as in guidance).
        if sigma > 0.0 && dt > 0.0 && e.abs() < 1.0 {
            let arg = e + sigma * self.y_int;
            self.y_int += dt * lookahead * e / (lookahead * lookahead + arg * arg);
            let lim = 2.0 / sigma;
            self.y_int = self.y_int.clamp(-lim, lim);
        }
        if self.autopilot.is_holonomic() {
            // A carrot on the axis `speed · 2 s` nearer the mouth than the capture point (inside
            // the funnel at the end, so the vehicle keeps moving through the mouth).
            let d_target = g.distance - speed * 2.0;
            let target = g.mouth + g.axis * d_target;
            return Demand::Station {
                position_error: target - g.capture_point,
                velocity: -g.axis * speed,
                heading: g.entry_heading,
            };
        }
        let course = g.entry_heading - ((e + sigma * self.y_int) / lookahead).atan();
        let heading = wrap_pi(course - self.crab(course, nav, speed));
        Demand::Course {
            speed,
            heading,
            depth: g.depth_demand,
        }
    }

    /// The transit leg (see [`TransitPlan`](super::TransitPlan)): to the waypoint on the own
    /// navigation, then along the entry heading; the sweep that may follow is centred on it.
    fn transit_demand(&mut self, t: f64, nav: &Navigation, plan: &super::TransitPlan) -> Demand {
        let d = plan.waypoint_nav - nav.position;
        if self.transit_arrived.is_none() && d.xy().norm() <= plan.arrive_radius {
            self.transit_arrived = Some(t);
            self.sweep = Some((
                plan.entry_heading,
                1.0,
                self.params.search_sweep,
                plan.waypoint_nav.z,
            ));
        }
        let heading = if self.transit_arrived.is_some() {
            plan.entry_heading
        } else {
            d.y.atan2(d.x)
        };
        let speed = if self.transit_arrived.is_some() {
            self.params
                .lost
                .min_speed
                .max(self.params.lost.search_speed)
        } else {
            plan.speed
        };
        Demand::Course {
            speed,
            heading,
            depth: plan.waypoint_nav.z,
        }
    }

    /// The heading sweep of a torpedo vehicle that has not yet seen the station (see
    /// [`DockingParams::search_sweep`]), at the lost-track hold speed.
    fn sweep_demand(&mut self, nav: &Navigation) -> Demand {
        let p = self.params;
        let yaw = nav.yaw();
        let (centre, side, width, depth) = *self.sweep.get_or_insert_with(|| {
            // Upstream first: the current carries the vehicle past the station downstream.
            let side = match self.current {
                Some(c) if c.xy().norm() > 0.02 && starboard_of(&c, yaw) > 0.0 => -1.0,
                _ => 1.0,
            };
            (yaw, side, p.search_sweep, nav.depth)
        });
        let target = wrap_pi(centre + side * width);
        if wrap_pi(target - yaw).abs() < 3f64.to_radians() {
            let wider = (width + p.search_sweep).min(std::f64::consts::PI);
            self.sweep = Some((centre, -side, wider, depth));
        }
        Demand::Course {
            speed: p.lost.min_speed.max(p.lost.search_speed),
            heading: target,
            depth,
        }
    }

    /// Low-pass the vehicle's own current measurement.
    pub(super) fn update_current(&mut self, nav: &Navigation, dt: f64) {
        let Some(m) = nav.current_nav() else {
            return;
        };
        let m = Vector3::new(m.x, m.y, 0.0);
        self.current = Some(match self.current {
            Some(c) if dt > 0.0 => c + (m - c) * (dt / (self.params.current_time_constant_s + dt)),
            Some(c) => c,
            None => m,
        });
    }

    /// The heading a torpedo vehicle re-orients on: towards the mouth, unless the mouth lies
    /// inside the circle it would turn on (see [`DockingParams::turn_radius`]); then straight on
    /// until the mouth is 10 % outside that circle.
    fn reorient_heading(&mut self, nav: &Navigation, to_mouth: f64, mouth: Vector3<f64>) -> f64 {
        let p = &self.params;
        let yaw = nav.yaw();
        let err = wrap_pi(to_mouth - yaw);
        if self.autopilot.is_holonomic() || p.turn_radius <= 0.0 || err.abs() <= p.reorient_heading
        {
            self.opening = None;
            return to_mouth;
        }
        // Centre of the turn towards the mouth (to starboard for a positive error).
        let side = err.signum();
        let centre = nav.position.xy()
            + nalgebra::Vector2::new(-yaw.sin(), yaw.cos()) * (side * p.turn_radius);
        let from_centre = (mouth.xy() - centre).norm();
        match self.opening {
            Some(_) if from_centre >= OPENING_CLEARANCE * p.turn_radius => self.opening = None,
            None if from_centre < p.turn_radius => self.opening = Some(yaw),
            _ => {}
        }
        self.opening.unwrap_or(to_mouth)
    }

    /// Stall recovery of a torpedo vehicle in `BackOff` and `Reorient` (see
    /// [`DockingParams::stall_speed`]): replaces an ahead `demand` by going astern while wedged.
    pub(super) fn unstall(
        &mut self,
        t: f64,
        nav: &Navigation,
        demand: Demand,
        notes: &mut Vec<String>,
    ) -> Demand {
        let p = &self.params;
        let retreating = matches!(self.phase, DockingPhase::BackOff | DockingPhase::Reorient);
        if self.autopilot.is_holonomic() || !retreating {
            self.stalled_since = None;
            self.astern = None;
            return demand;
        }
        if self.astern.is_some_and(|(until, _)| t >= until) {
            self.astern = None;
        }
        if self.astern.is_none() {
            let ahead =
                matches!(demand, Demand::Course { speed, .. } if speed > 2.0 * p.stall_speed);
            if !ahead || nav.velocity_nav().xy().norm() >= p.stall_speed {
                self.stalled_since = None;
                return demand;
            }
            let since = *self.stalled_since.get_or_insert(t);
            if t - since < p.stall_time_s {
                return demand;
            }
            notes.push(format!(
                "stalled for {:.1} s: astern for {:.1} s",
                t - since,
                p.astern_time_s
            ));
            self.astern = Some((t + p.astern_time_s, nav.yaw()));
            self.stalled_since = None;
        }
        self.astern.map_or(demand, |(_, heading)| Demand::Course {
            speed: -p.astern_speed,
            heading,
            depth: self.backoff_depth,
        })
    }

    /// Does the capture point's course over ground pass within `brake_clearance` of the mouth
    /// (as frozen at the abort) within `brake_horizon_s`? Only while moving towards it, and
    /// only after an abort off the mouth.
    fn closing_on_mouth(&self, nav: &Navigation) -> bool {
        let p = &self.params;
        let Some(mouth) = self.mouth_nav.filter(|_| self.brake_on_loop) else {
            return false;
        };
        let nose = nav.position + nav.attitude * p.capture_point_in_body;
        let d = (mouth - nose).xy();
        let v = nav.velocity_nav().xy();
        let v2 = v.norm_squared();
        if d.norm() <= p.brake_clearance {
            return d.dot(&v) > 0.0;
        }
        if v2 < 1e-6 {
            return false;
        }
        let t_closest = d.dot(&v) / v2;
        t_closest > 0.0
            && t_closest <= p.brake_horizon_s
            && (d - v * t_closest).norm() <= p.brake_clearance
    }

    /// The crab angle that holds `course` over ground in the estimated current at `speed`
    /// through the water, rad (heading = course − crab).
    pub(super) fn crab(&self, course: f64, nav: &Navigation, speed: f64) -> f64 {
        let lim = self.params.max_crab_angle;
        let Some(c) = self.current.filter(|_| lim > 0.0) else {
            return 0.0;
        };
        let u = nav.water_velocity_body.map_or(speed, |w| w.x).max(0.2);
        (starboard_of(&c, course) / u)
            .clamp(-lim.sin(), lim.sin())
            .asin()
    }
}
