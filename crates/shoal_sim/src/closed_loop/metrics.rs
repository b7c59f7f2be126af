//! The truth metrics, booked after every physics step and never shown to a controller: station
//! contacts and docking outcomes (with the stop rule once every docking vehicle is done), the
//! entry at the mouth, and the formation figures — range and bearing errors per link on straight
//! legs and through turns, the closest approach, and the response to the leader's lateral step.

use nalgebra::{Point3, Vector3};
use shoal_control::{DockingPhase, Mode};
use shoal_dynamics::{ContactTarget, DockingOutcome, StationPart};
use shoal_math::wrap_pi;
use shoal_world::roles::FollowReference;
use shoal_world::world::Role;

use super::brain::Kind;
use super::{Sim, SimError};
use crate::recorder::{EventKind, Recorder};

/// Yaw rate above which a vehicle counts as turning, rad/s.
const TURN_RATE: f64 = 0.01;
/// A leg counts as straight this long after the watched vehicle's last turn, s (covers the
/// follower's lag behind it at 5–10 m).
const STRAIGHT_AFTER_S: f64 = 10.0;

/// The outcome of one docking vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct DockingMetrics {
    pub vehicle: String,
    pub station: String,
    pub outcome: DockingOutcome,
    pub captured_at: Option<f64>,
    /// Lateral offset of the nose from the station axis when it last crossed the mouth plane
    /// inward (the entry of the final approach), m (truth).
    pub lateral_error_at_mouth_m: Option<f64>,
    /// Angle between the vehicle's axis and the station axis at that crossing, rad (truth).
    pub entry_heading_error_rad: Option<f64>,
    pub touched_rim: bool,
    /// Fastest speed of the hull relative to the station at the start of a rim contact, m/s.
    pub rim_strike_speed_mps: Option<f64>,
    /// Aborted approaches (each followed by a retry or by giving up).
    pub aborts: u32,
    /// Camera frames taken and frames with a pose.
    pub frames: u32,
    pub detections: u32,
    /// The same, counting only frames taken with the nose farther than the controller's
    /// `blind_distance` from the mouth (truth), where the estimator is expected to work.
    pub frames_beyond_blind: u32,
    pub detections_beyond_blind: u32,
    /// Controller phases in the order visited.
    pub phases: Vec<String>,
}

/// The formation figures of one follower (truth, after the fact).
#[derive(Debug, Clone, PartialEq)]
pub struct FormationMetrics {
    pub vehicle: String,
    pub links: Vec<LinkMetrics>,
    /// Camera frames taken (dropped ones included) and frames in which each watched vehicle was
    /// looked for.
    pub frames: u32,
    pub dropped_frames: u32,
    /// Time spent in the lost-track safe modes (hold, search), s.
    pub safe_mode_s: f64,
    /// Time spent blind for more than the supervisor's search delay while still in formation or
    /// coast mode (should be 0: the safe behaviour must have taken over), s.
    pub blind_unsafe_s: f64,
    /// Peak displacement along the lateral step's direction after it starts, m (goal's
    /// `lateral_step`), and the ratio to the largest peak of the watched vehicles.
    pub step_peak_m: Option<f64>,
    pub amplification: Option<f64>,
    /// Modes visited, in order.
    pub modes: Vec<String>,
}

/// The figures of one follower–watched-vehicle link (truth).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkMetrics {
    pub target: String,
    /// RMS of the horizontal range error on straight legs, m, and of the bearing error, rad
    /// (from the watched vehicle's heading; its course over ground for the `course`
    /// reference); `None` without samples.
    pub range_rms_straight_m: Option<f64>,
    pub bearing_rms_straight_rad: Option<f64>,
    /// RMS of the range error through turns, m.
    pub range_rms_turn_m: Option<f64>,
    /// Largest |range error| after the settling time, m.
    pub range_error_max_m: Option<f64>,
    /// RMS of the horizontal distance from the link's slot (its commanded range and bearing
    /// from the watched vehicle) from the start of the goal's lateral step to the end, m;
    /// `None` without a step or before it.
    pub step_slot_rms_m: Option<f64>,
    /// Frames in which this vehicle was looked for, and frames with a pose.
    pub frames: u32,
    pub detections: u32,
    /// Longest time between two poses of this vehicle (or from the last pose to the end), after
    /// the first, s.
    pub longest_gap_s: f64,
    /// For each occlusion window of this camera: time from its end to the next pose, s (`None`
    /// when none came before the run ended).
    pub reacquisition_s: Vec<Option<f64>>,
}

/// Docking-only bookkeeping (truth, metrics only).
pub(super) struct DockingState {
    pub(super) station: usize,
    pub(super) blind_distance: f64,
    /// (lateral error m, heading error rad) at the last inward crossing of the mouth plane.
    crossed: Option<(f64, f64)>,
    /// (nose x beyond the mouth, lateral offset) on the previous step, m.
    prev_nose_x: Option<(f64, f64)>,
    pub(super) frames_far: u32,
    pub(super) detections_far: u32,
    rim_strike_speed: Option<f64>,
    pub(super) aborts: u32,
}

impl DockingState {
    pub(super) fn new(station: usize, blind_distance: f64) -> Self {
        Self {
            station,
            blind_distance,
            crossed: None,
            prev_nose_x: None,
            frames_far: 0,
            detections_far: 0,
            rim_strike_speed: None,
            aborts: 0,
        }
    }
}

/// Formation figures of one link, accumulated (truth).
#[derive(Default)]
pub(super) struct LinkAccum {
    range_cmd: f64,
    bearing_cmd: f64,
    /// Sums of squared range and bearing errors on straight legs, and their count.
    straight: (f64, f64, u32),
    /// Sum of squared range errors through turns, and its count.
    turn: (f64, u32),
    range_error_max: f64,
    /// Sum of squared slot errors since the lateral step started, and its count.
    step_slot: (f64, u32),
    /// Latest errors (range m, bearing rad), for the recorder.
    pub(super) last: Option<(f64, f64)>,
}

impl LinkAccum {
    pub(super) fn new(range_cmd: f64, bearing_cmd: f64) -> Self {
        Self {
            range_cmd,
            bearing_cmd,
            ..Self::default()
        }
    }
}

impl Sim<'_> {
    /// The nose in the station frame (truth, metrics only).
    pub(super) fn nose_in_station(
        &self,
        k: usize,
        station: usize,
    ) -> Result<(Point3<f64>, Vector3<f64>), SimError> {
        let w = self.world_from_body(k)?;
        let st = self.world.stations[station].world_from_station.inverse() * w;
        Ok((
            st * self.vehicles[k].hull.nose(),
            st.rotation * Vector3::x(),
        ))
    }

    /// Contacts with a station (rim strikes, a metric) and docking outcomes, as recorder events.
    pub(super) fn book_contacts(
        &mut self,
        t_now: f64,
        report: &shoal_dynamics::StepReport,
        recorder: &mut dyn Recorder,
    ) -> Result<(), SimError> {
        for c in &report.contacts {
            if let (true, ContactTarget::Station { station, part }) = (c.started, c.other) {
                let k = c.vehicle.0;
                let nu = self.dynamics.vehicle_state(c.vehicle)?.nu;
                let speed = Vector3::new(nu[0], nu[1], nu[2]).norm();
                if let Some(b) = self.vehicles.get_mut(k).and_then(|v| v.brain.as_mut())
                    && let Kind::Docking(d) = &mut b.kind
                    && self.stations[d.station].0 == station
                    && part == StationPart::Rim
                {
                    // Only a rim strike is a failed entry; the cone and the cradle guide the
                    // vehicle in. (Stations do not move: the hull speed is the strike speed.)
                    // A metric only: the vehicle senses contacts with its own IMU.
                    d.rim_strike_speed = Some(d.rim_strike_speed.map_or(speed, |m| m.max(speed)));
                }
                let name = &self.world.vehicles[k].name;
                let kind = if part == StationPart::Rim {
                    EventKind::RimContact
                } else {
                    EventKind::Note
                };
                recorder.event(
                    t_now,
                    name,
                    kind,
                    &format!("contact with the station's {part:?} at {speed:.2} m/s"),
                )?;
            }
        }
        for e in &report.docking {
            let name = &self.world.vehicles[e.vehicle.0].name;
            let kind = if e.outcome == DockingOutcome::Captured {
                EventKind::Capture
            } else {
                EventKind::Note
            };
            recorder.event(
                t_now,
                name,
                kind,
                &format!("docking outcome {:?}", e.outcome),
            )?;
        }
        Ok(())
    }

    /// Docking metrics (truth) and the stop rule.
    pub(super) fn docking_truth(
        &mut self,
        t_now: f64,
        recorder: &mut dyn Recorder,
    ) -> Result<(), SimError> {
        let mut all_done = true;
        let mut any = false;
        for k in 0..self.vehicles.len() {
            let station = match self.vehicles[k].brain.as_ref().map(|b| &b.kind) {
                Some(Kind::Docking(d)) => d.station,
                Some(_) => {
                    all_done = false;
                    continue;
                }
                None => continue,
            };
            any = true;
            let (nose, axis) = self.nose_in_station(k, station)?;
            let mouth_x = self.stations[station].1.mouth_x();
            let status = self
                .dynamics
                .docking_status(self.vehicles[k].id, self.stations[station].0)?;
            let Some(b) = self.vehicles[k].brain.as_mut() else {
                continue;
            };
            let mode = b.status.as_ref().map(|s| s.mode);
            let Kind::Docking(d) = &mut b.kind else {
                continue;
            };
            let x = nose.x - mouth_x;
            let lateral = nose.y.hypot(nose.z);
            // Every inward crossing overwrites the last: a pass beside the mouth on an aborted
            // approach does not count as the entry of a later retry.
            if let Some((px, pl)) = d.prev_nose_x
                && px > 0.0
                && x <= 0.0
            {
                let a = px / (px - x);
                let lat = pl + a * (lateral - pl);
                let heading = (-axis.x).clamp(-1.0, 1.0).acos();
                d.crossed = Some((lat, heading));
                let name = &self.world.vehicles[k].name;
                recorder.scalar(
                    t_now,
                    &format!("vehicles/{name}/docking_lateral_error_m"),
                    lat,
                )?;
                recorder.scalar(
                    t_now,
                    &format!("vehicles/{name}/docking_heading_error_deg"),
                    heading.to_degrees(),
                )?;
            }
            d.prev_nose_x = Some((x, lateral));
            let done = status.outcome == DockingOutcome::Captured
                || mode == Some(Mode::Docking(DockingPhase::Failed));
            all_done &= done;
        }
        if any && all_done && self.stop_after.is_none() {
            self.stop_after = Some(t_now + 1.0);
        }
        Ok(())
    }

    /// Formation metrics from truth: link errors, turns, separation, the lateral step.
    pub(super) fn formation_truth(&mut self, t: f64) -> Result<(), SimError> {
        let n = self.vehicles.len();
        let mut states = Vec::with_capacity(n);
        for sv in &self.vehicles {
            states.push(self.dynamics.vehicle_state(sv.id)?);
        }
        for (sv, s) in self.vehicles.iter_mut().zip(&states) {
            if s.nu[5].abs() > TURN_RATE {
                sv.last_turn = t;
            }
        }
        for a in 0..n {
            for b in a + 1..n {
                let d = (states[a].world_from_body.translation.vector
                    - states[b].world_from_body.translation.vector)
                    .norm();
                if self.min_separation.is_none_or(|m| d < m.0) {
                    self.min_separation = Some((d, t, a, b));
                }
            }
        }
        let goal = self.world.goal.as_ref();
        let settle = goal.map_or(0.0, |g| g.settle_s);
        let stepping = goal
            .and_then(|g| g.lateral_step)
            .is_some_and(|(t0, _)| t >= t0);
        if let Some((t0, dir)) = goal.and_then(|g| g.lateral_step)
            && t >= t0
        {
            let axis = Vector3::new(dir.cos(), dir.sin(), 0.0);
            for (sv, s) in self.vehicles.iter_mut().zip(&states) {
                let x = s.world_from_body.translation.vector.dot(&axis);
                let base = *sv.step_base.get_or_insert(x);
                sv.step_peak = sv.step_peak.max(x - base);
            }
        }
        let last_turn: Vec<f64> = self.vehicles.iter().map(|v| v.last_turn).collect();
        for k in 0..n {
            let Role::Follower(formation) = &self.world.vehicles[k].role else {
                continue;
            };
            let Some(Kind::Follower(accums)) = self.vehicles[k].brain.as_mut().map(|b| &mut b.kind)
            else {
                continue;
            };
            let pf = states[k].world_from_body.translation.vector;
            for (link, acc) in formation.links.iter().zip(accums.iter_mut()) {
                let j = link.target;
                let st = &states[j];
                let pt = st.world_from_body.translation.vector;
                let v_ned =
                    st.world_from_body.rotation * Vector3::new(st.nu[0], st.nu[1], st.nu[2]);
                // The bearing is measured from the direction the formation is defined in: the
                // watched vehicle's course over ground for `course`, its heading otherwise (a
                // follower trailing on the line of sight in a cross current sits behind the
                // leader's heading, not its course: both drift with the water).
                let heading = st.world_from_body.rotation.euler_angles().2;
                let course = match formation.reference {
                    FollowReference::Course if v_ned.x.hypot(v_ned.y) > 0.2 => {
                        v_ned.y.atan2(v_ned.x)
                    }
                    FollowReference::Fixed(a) => a,
                    _ => heading,
                };
                let d = pf - pt;
                let range = d.x.hypot(d.y);
                let bearing = wrap_pi(d.y.atan2(d.x) - course);
                let e_r = range - acc.range_cmd;
                let e_b = wrap_pi(bearing - acc.bearing_cmd);
                acc.last = Some((e_r, e_b));
                if stepping {
                    // The slot: the commanded range and bearing from the same direction.
                    let slot_dir = course + acc.bearing_cmd;
                    let ex = d.x - acc.range_cmd * slot_dir.cos();
                    let ey = d.y - acc.range_cmd * slot_dir.sin();
                    acc.step_slot.0 += ex * ex + ey * ey;
                    acc.step_slot.1 += 1;
                }
                if t < settle {
                    continue;
                }
                acc.range_error_max = acc.range_error_max.max(e_r.abs());
                if t - last_turn[j] >= STRAIGHT_AFTER_S {
                    acc.straight.0 += e_r * e_r;
                    acc.straight.1 += e_b * e_b;
                    acc.straight.2 += 1;
                } else {
                    acc.turn.0 += e_r * e_r;
                    acc.turn.1 += 1;
                }
            }
        }
        Ok(())
    }

    /// The formation figures of every follower so far.
    #[must_use]
    pub fn formation_metrics(&self) -> Vec<FormationMetrics> {
        let t_end = self.time();
        let mut out = Vec::new();
        for (k, sv) in self.vehicles.iter().enumerate() {
            let (Some(b), Role::Follower(f)) = (&sv.brain, &self.world.vehicles[k].role) else {
                continue;
            };
            let Kind::Follower(accums) = &b.kind else {
                continue;
            };
            let rms = |sum: f64, n: u32| (n > 0).then(|| (sum / f64::from(n)).sqrt());
            let links = accums
                .iter()
                .zip(&b.watches)
                .zip(&f.links)
                .map(|((acc, w), link)| LinkMetrics {
                    target: self.world.vehicles[link.target].name.clone(),
                    range_rms_straight_m: rms(acc.straight.0, acc.straight.2),
                    bearing_rms_straight_rad: rms(acc.straight.1, acc.straight.2),
                    range_rms_turn_m: rms(acc.turn.0, acc.turn.1),
                    range_error_max_m: (acc.straight.2 + acc.turn.1 > 0)
                        .then_some(acc.range_error_max),
                    step_slot_rms_m: rms(acc.step_slot.0, acc.step_slot.1),
                    frames: w.frames,
                    detections: w.detections,
                    longest_gap_s: match w.last_detection {
                        Some(last) => w.longest_gap.max(t_end - last),
                        None => t_end,
                    },
                    reacquisition_s: w
                        .reacquisition
                        .iter()
                        .filter(|(end, _)| *end <= t_end)
                        .map(|(end, first)| first.map(|f| f - end))
                        .collect(),
                })
                .collect();
            let step_peak = sv.step_base.map(|_| sv.step_peak);
            let amplification = step_peak.and_then(|p| {
                let upstream = f
                    .links
                    .iter()
                    .filter_map(|l| {
                        self.vehicles[l.target]
                            .step_base
                            .map(|_| self.vehicles[l.target].step_peak)
                    })
                    .fold(0.0_f64, f64::max);
                (upstream > 1e-3).then(|| p / upstream)
            });
            out.push(FormationMetrics {
                vehicle: self.world.vehicles[k].name.clone(),
                links,
                frames: u32::try_from(sv.frame_count).unwrap_or(u32::MAX),
                dropped_frames: sv.dropped_frames,
                safe_mode_s: b.safe_mode_s,
                blind_unsafe_s: b.blind_unsafe_s,
                step_peak_m: step_peak,
                amplification,
                modes: b.modes.clone(),
            });
        }
        out
    }

    /// Smallest distance between two vehicles' origins so far: (m, time, vehicle a, vehicle b).
    #[must_use]
    pub fn min_separation(&self) -> Option<(f64, f64, &str, &str)> {
        self.min_separation.map(|(d, t, a, b)| {
            (
                d,
                t,
                self.world.vehicles[a].name.as_str(),
                self.world.vehicles[b].name.as_str(),
            )
        })
    }

    /// The docking outcome of every docking vehicle so far.
    pub fn docking_metrics(&self) -> Result<Vec<DockingMetrics>, SimError> {
        let mut out = Vec::new();
        for (k, sv) in self.vehicles.iter().enumerate() {
            let Some(b) = &sv.brain else { continue };
            let Kind::Docking(d) = &b.kind else { continue };
            let status = self
                .dynamics
                .docking_status(sv.id, self.stations[d.station].0)?;
            let w = b.watches.first();
            out.push(DockingMetrics {
                vehicle: self.world.vehicles[k].name.clone(),
                station: self.world.stations[d.station].name.clone(),
                outcome: status.outcome,
                captured_at: status.captured_at,
                lateral_error_at_mouth_m: d.crossed.map(|c| c.0),
                entry_heading_error_rad: d.crossed.map(|c| c.1),
                touched_rim: status.touched_rim,
                rim_strike_speed_mps: d.rim_strike_speed,
                aborts: d.aborts,
                frames: w.map_or(0, |w| w.frames),
                detections: w.map_or(0, |w| w.detections),
                frames_beyond_blind: d.frames_far,
                detections_beyond_blind: d.detections_far,
                phases: b.modes.clone(),
            });
        }
        Ok(out)
    }
}
