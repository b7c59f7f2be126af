//! The verdict of one closed-loop run: success against the world's goal, the reasons in words,
//! and the headline figures by name. `shoal run` writes it to `summary.json` (docs/summary-json.md);
//! `shoal batch` aggregates the named figures over many seeds.
//!
//! Every figure is computed from truth, after the fact: the summary is a metric, never an input
//! to a controller.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The outcome of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// The run finished without error and met every goal of the world.
    pub success: bool,
    /// Why, one phrase per vehicle or goal (joined with "; " in `summary.json`'s `reason`).
    pub reasons: Vec<String>,
    /// The error that stopped the run early, if any (a divergence, a refused command).
    pub error: Option<String>,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Headline figures by name (SI units unless the name says `_deg` or `_percent`); the
    /// names are stable, `shoal batch` reports percentiles of each.
    pub metrics: BTreeMap<String, f64>,
    /// Per-vehicle detail, one JSON object each (written as `vehicles` in `summary.json`).
    pub vehicles: Vec<serde_json::Value>,
    /// One line per vehicle for a terminal.
    pub lines: Vec<String>,
    /// Each goal judged, by its key in the world's `[goal]` table (`captured` for the implicit
    /// goal of every docking vehicle, `min_separation_m` for the separation every formation
    /// keeps, `amplification` for the band `min_amplification` … `max_amplification`): whether every vehicle and link it applies to met it. A goal whose figure could
    /// not be measured (the vehicle never reached the mouth, a link has no samples) is not met.
    pub goals: BTreeMap<String, bool>,
    /// Each vehicle's navigation drift (the onboard solution against the truth), one JSON object
    /// each (written as `navigation` in `summary.json`).
    pub navigation: Vec<serde_json::Value>,
}

impl RunSummary {
    /// `reasons` joined for `summary.json`.
    #[must_use]
    pub fn reason(&self) -> String {
        let mut r = self.reasons.clone();
        if let Some(e) = &self.error {
            r.insert(0, format!("stopped: {e}"));
        }
        r.join("; ")
    }

    /// Book one judgement of goal `key`: met when `failure` is `None`, else the run fails with
    /// that reason.
    fn judge(&mut self, key: &str, failure: Option<String>) {
        let met = self.goals.entry(key.to_string()).or_insert(true);
        if let Some(msg) = failure {
            *met = false;
            self.success = false;
            self.reasons.push(msg);
        }
    }
}

impl crate::Sim<'_> {
    /// The verdict so far: docking outcomes against the world's goal (and, with `error`, the
    /// reason the run stopped early).
    pub fn summary(&self, error: Option<String>) -> Result<RunSummary, crate::SimError> {
        let world = self.world();
        let simulated = self.time();
        let goal = world.goal.as_ref();
        let docking = self.docking_metrics()?;
        let mut s = RunSummary {
            success: error.is_none(),
            reasons: Vec::new(),
            error,
            simulated_s: simulated,
            metrics: BTreeMap::new(),
            vehicles: Vec::new(),
            lines: Vec::new(),
            goals: BTreeMap::new(),
            navigation: Vec::new(),
        };
        if docking.is_empty() && self.formation_metrics().is_empty() {
            s.success = false;
            s.reasons
                .push("no vehicle has a goal (no docking or follower role)".into());
        }
        for (i, m) in docking.iter().enumerate() {
            let lat = m.lateral_error_at_mouth_m;
            let head = m.entry_heading_error_rad.map(f64::to_degrees);
            let avail = f64::from(m.detections) / f64::from(m.frames.max(1));
            let avail_far =
                f64::from(m.detections_beyond_blind) / f64::from(m.frames_beyond_blind.max(1));
            let captured = m.outcome == shoal_dynamics::DockingOutcome::Captured;
            if captured {
                s.judge("captured", None);
                s.reasons.push(format!(
                    "{} captured in `{}` at {:.2} s",
                    m.vehicle,
                    m.station,
                    m.captured_at.unwrap_or(simulated)
                ));
            } else {
                s.judge(
                    "captured",
                    Some(format!(
                        "{} not captured in `{}`: outcome {:?}, last phase {}",
                        m.vehicle,
                        m.station,
                        m.outcome,
                        m.phases.last().map_or("none", String::as_str)
                    )),
                );
            }
            for (key, failure) in docking_goal_verdicts(m, goal) {
                s.judge(key, failure.map(|f| format!("{}: {f}", m.vehicle)));
            }
            // Headline figures: the first docking vehicle under plain names, others prefixed.
            let prefix = if i == 0 {
                String::new()
            } else {
                format!("{}.", m.vehicle)
            };
            let mut put = |k: &str, v: Option<f64>| {
                if let Some(v) = v {
                    s.metrics.insert(format!("{prefix}{k}"), v);
                }
            };
            put("captured", Some(if captured { 1.0 } else { 0.0 }));
            put("captured_at_s", m.captured_at);
            put("lateral_error_at_mouth_m", lat);
            put("entry_heading_error_deg", head);
            put("estimator_availability", Some(avail));
            put("rim_strike_speed_mps", m.rim_strike_speed_mps);
            put("aborts", Some(f64::from(m.aborts)));
            s.vehicles.push(serde_json::json!({
                "name": m.vehicle,
                "role": "docking",
                "station": m.station,
                "outcome": format!("{:?}", m.outcome),
                "captured_at_s": m.captured_at,
                "lateral_error_at_mouth_m": lat,
                "entry_heading_error_deg": head,
                "touched_rim": m.touched_rim,
                "rim_strike_speed_mps": m.rim_strike_speed_mps,
                "aborts": m.aborts,
                "frames": m.frames,
                "frames_with_pose": m.detections,
                "estimator_availability": avail,
                "estimator_availability_beyond_blind_distance": avail_far,
                "phases": m.phases,
            }));
            s.lines.push(format!(
                "{}: {:?}{}, lateral error at the mouth {}, entry heading error {}, estimator availability {:.0} % ({:.0} % beyond the blind distance), phases {}",
                m.vehicle,
                m.outcome,
                m.captured_at
                    .map(|t| format!(" at {t:.2} s"))
                    .unwrap_or_default(),
                lat.map_or("n/a (never reached the mouth)".into(), |l| format!("{l:.3} m")),
                head.map_or("n/a".into(), |h| format!("{h:.2}°")),
                avail * 100.0,
                avail_far * 100.0,
                m.phases.join(" → ")
            ));
        }
        self.formation_summary(&mut s);
        self.navigation_summary(&mut s);
        Ok(s)
    }

    /// Each vehicle's navigation drift: `navigation` entries, and `nav_drift_final_m`,
    /// `nav_drift_max_m`, `nav_drift_max_percent` among the metrics (the first vehicle under
    /// plain names, the others prefixed with their name).
    fn navigation_summary(&self, s: &mut RunSummary) {
        for (i, d) in self.navigation_drift().iter().enumerate() {
            let prefix = if i == 0 {
                String::new()
            } else {
                format!("{}.", d.vehicle)
            };
            s.metrics
                .insert(format!("{prefix}nav_drift_final_m"), d.final_drift_m);
            s.metrics
                .insert(format!("{prefix}nav_drift_max_m"), d.max_drift_m);
            if let Some(p) = d.max_drift_percent {
                s.metrics
                    .insert(format!("{prefix}nav_drift_max_percent"), p);
            }
            s.navigation.push(serde_json::json!({
                "name": d.vehicle,
                "class": d.class,
                "distance_m": d.distance_m,
                "final_error_m": d.final_error_m,
                "final_drift_m": d.final_drift_m,
                "final_drift_percent": d.final_drift_percent,
                "max_drift_m": d.max_drift_m,
                "max_drift_percent": d.max_drift_percent,
                "claimed_drift_percent": d.claimed_drift_percent,
            }));
        }
    }
}

impl crate::Sim<'_> {
    /// Formation figures and verdicts of every follower; the worst link under plain names.
    fn formation_summary(&self, s: &mut RunSummary) {
        let followers = self.formation_metrics();
        if followers.is_empty() {
            return;
        }
        let world = self.world();
        let goal = world.goal.as_ref();
        let mut worst: BTreeMap<&str, f64> = BTreeMap::new();
        let mut put_worst = |k: &'static str, v: f64, smaller_is_worse: bool| {
            let e = worst.entry(k).or_insert(v);
            if (smaller_is_worse && v < *e) || (!smaller_is_worse && v > *e) {
                *e = v;
            }
        };
        for f in &followers {
            let mut links_json = Vec::new();
            let mut parts = Vec::new();
            for l in &f.links {
                let avail = f64::from(l.detections) / f64::from(l.frames.max(1));
                let rr = l.range_rms_straight_m;
                let br = l.bearing_rms_straight_rad.map(f64::to_degrees);
                let rt = l.range_rms_turn_m;
                let slot = l.step_slot_rms_m;
                let reacq: Vec<Option<f64>> = l.reacquisition_s.clone();
                let reacq_max = reacq
                    .iter()
                    .map(|r| r.unwrap_or(f64::INFINITY))
                    .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
                let key = |k: &str| format!("{}.{}.{k}", f.vehicle, l.target);
                for (k, v) in [
                    ("range_rms_straight_m", rr),
                    ("bearing_rms_straight_deg", br),
                    ("range_rms_turn_m", rt),
                    ("step_slot_rms_m", slot),
                    ("longest_track_gap_s", Some(l.longest_gap_s)),
                    ("estimator_availability", Some(avail)),
                    ("reacquisition_max_s", reacq_max),
                ] {
                    if let Some(v) = v {
                        s.metrics.insert(key(k), v);
                    }
                }
                if let Some(v) = rr {
                    put_worst("range_rms_straight_m", v, false);
                }
                if let Some(v) = br {
                    put_worst("bearing_rms_straight_deg", v, false);
                }
                if let Some(v) = rt {
                    put_worst("range_rms_turn_m", v, false);
                }
                if let Some(v) = slot {
                    put_worst("step_slot_rms_m", v, false);
                }
                put_worst("longest_track_gap_s", l.longest_gap_s, false);
                put_worst("estimator_availability", avail, true);
                if let Some(v) = reacq_max {
                    put_worst("reacquisition_max_s", v, false);
                }
                let who = format!("{} behind {}", f.vehicle, l.target);
                let g = goal.cloned().unwrap_or_default();
                // (goal key, limit, figure, what the figure is, unit, its precision).
                let bearing_limit = g.max_bearing_rms_rad.map(f64::to_degrees);
                for (key, limit, value, what, unit, digits) in [
                    (
                        "max_range_rms_m",
                        g.max_range_rms_m,
                        rr,
                        "range RMS on straight legs",
                        " m",
                        3,
                    ),
                    (
                        "max_bearing_rms_deg",
                        bearing_limit,
                        br,
                        "bearing RMS on straight legs",
                        "°",
                        2,
                    ),
                    (
                        "max_range_rms_turn_m",
                        g.max_range_rms_turn_m,
                        rt,
                        "range RMS through turns",
                        " m",
                        3,
                    ),
                    (
                        "max_step_slot_rms_m",
                        g.max_step_slot_rms_m,
                        slot,
                        "RMS slot error after the lateral step",
                        " m",
                        3,
                    ),
                ] {
                    if let Some(limit) = limit {
                        s.judge(
                            key,
                            match value {
                                Some(v) if v <= limit => None,
                                Some(v) => Some(format!(
                                    "{who}: {what} {v:.digits$}{unit} > {limit:.digits$}{unit}"
                                )),
                                None => Some(format!("{who}: no samples to judge the {what}")),
                            },
                        );
                    }
                }
                if let Some(limit) = g.max_track_loss_s {
                    s.judge(
                        "max_track_loss_s",
                        (l.longest_gap_s > limit).then(|| {
                            format!("{who}: no pose for {:.2} s > {limit} s", l.longest_gap_s)
                        }),
                    );
                }
                if let Some(limit) = g.max_reacquisition_s {
                    s.judge(
                        "max_reacquisition_s",
                        match reacq_max {
                            Some(v) if v > limit && v.is_finite() => Some(format!(
                                "{who}: re-acquired {v:.2} s after the occlusion ended > {limit} s"
                            )),
                            Some(v) if v > limit => Some(format!(
                                "{who}: no pose after the occlusion ended, to the end of the run"
                            )),
                            _ => None,
                        },
                    );
                }
                links_json.push(serde_json::json!({
                    "target": l.target,
                    "range_rms_straight_m": rr,
                    "bearing_rms_straight_deg": br,
                    "range_rms_turn_m": rt,
                    "step_slot_rms_m": slot,
                    "range_error_max_m": l.range_error_max_m,
                    "frames": l.frames,
                    "frames_with_pose": l.detections,
                    "estimator_availability": avail,
                    "longest_track_gap_s": l.longest_gap_s,
                    "reacquisition_s": reacq,
                }));
                parts.push(format!(
                    "behind {}: range RMS {} straight, {} in turns, bearing RMS {} straight, longest gap {:.2} s, availability {:.0} %",
                    l.target,
                    rr.map_or("n/a".into(), |v| format!("{v:.3} m")),
                    rt.map_or("n/a".into(), |v| format!("{v:.3} m")),
                    br.map_or("n/a".into(), |v| format!("{v:.2}°")),
                    l.longest_gap_s,
                    avail * 100.0
                ));
            }
            if let Some(a) = f.amplification {
                s.metrics.insert(format!("{}.amplification", f.vehicle), a);
                put_worst("amplification_max", a, false);
            }
            if let Some(limit) = goal.and_then(|g| g.min_amplification) {
                s.judge(
                    "amplification",
                    match f.amplification {
                        Some(a) if a >= limit => None,
                        Some(a) => Some(format!(
                            "{}: lateral-step amplification {a:.3} < {limit} (it did not follow the step)",
                            f.vehicle
                        )),
                        None => Some(format!(
                            "{}: no lateral-step response measured (did the run reach the step?)",
                            f.vehicle
                        )),
                    },
                );
            }
            if let Some(limit) = goal.and_then(|g| g.max_amplification) {
                s.judge(
                    "amplification",
                    match f.amplification {
                        Some(a) if a <= limit => None,
                        Some(a) => Some(format!(
                            "{}: lateral-step amplification {a:.3} > {limit}",
                            f.vehicle
                        )),
                        None => Some(format!(
                            "{}: no lateral-step response measured (did the run reach the step?)",
                            f.vehicle
                        )),
                    },
                );
            }
            s.metrics
                .insert(format!("{}.safe_mode_s", f.vehicle), f.safe_mode_s);
            put_worst("blind_unsafe_s", f.blind_unsafe_s, false);
            if f.blind_unsafe_s > 0.0 {
                s.success = false;
                s.reasons.push(format!(
                    "{}: still in formation mode while blind past the search delay + 1 s ({:.1} s blind limit, {:.1} s in all): no safe behaviour",
                    f.vehicle,
                    5.0,
                    f.blind_unsafe_s
                ));
            }
            s.vehicles.push(serde_json::json!({
                "name": f.vehicle,
                "role": "follower",
                "links": links_json,
                "frames": f.frames,
                "dropped_frames": f.dropped_frames,
                "safe_mode_s": f.safe_mode_s,
                "blind_unsafe_s": f.blind_unsafe_s,
                "lateral_step_peak_m": f.step_peak_m,
                "amplification": f.amplification,
                "modes": f.modes,
            }));
            s.lines.push(format!(
                "{}: {}{}; modes {}",
                f.vehicle,
                parts.join("; "),
                f.amplification
                    .map(|a| format!("; lateral-step amplification {a:.3}"))
                    .unwrap_or_default(),
                f.modes.join(" → ")
            ));
        }
        for (k, v) in worst {
            s.metrics.insert(k.to_string(), v);
        }
        let longest_hull = world
            .vehicles
            .iter()
            .map(|v| v.vehicle.hull.length)
            .fold(0.0, f64::max);
        let limit = goal
            .and_then(|g| g.min_separation_m)
            .unwrap_or(longest_hull);
        if let Some((d, t, a, b)) = self.min_separation() {
            s.metrics.insert("min_separation_m".into(), d);
            s.lines.push(format!(
                "closest approach {d:.2} m between {a} and {b} at {t:.1} s (limit {limit:.2} m)"
            ));
            s.judge(
                "min_separation_m",
                (d < limit).then(|| {
                    format!("{a} and {b} came within {d:.2} m at {t:.1} s (< {limit:.2} m)")
                }),
            );
        }
        if s.reasons.is_empty() || s.success {
            s.reasons.push(format!(
                "{} follower(s) held formation within the goal",
                followers.len()
            ));
        }
    }
}

/// Each docking goal of the world's `[goal]` that applies, by its key: `None` met, else why not.
/// Figures measured at the mouth fail when the vehicle never reached it; a rim-strike limit (a
/// gentle docking) is met by a captured vehicle that struck no faster, and failed by one that was
/// not captured.
fn docking_goal_verdicts(
    m: &crate::DockingMetrics,
    goal: Option<&shoal_world::world::Goal>,
) -> Vec<(&'static str, Option<String>)> {
    const NEVER: &str = "never reached the station's mouth";
    let mut out = Vec::new();
    let Some(goal) = goal else {
        return out;
    };
    let captured = m.outcome == shoal_dynamics::DockingOutcome::Captured;
    if let Some(limit) = goal.max_lateral_error_m {
        out.push((
            "max_lateral_error_m",
            match m.lateral_error_at_mouth_m {
                Some(l) if l <= limit => None,
                Some(l) => Some(format!("lateral error at the mouth {l:.3} m > {limit} m")),
                None => Some(format!("lateral error at the mouth not measured: {NEVER}")),
            },
        ));
    }
    if let Some(limit) = goal.max_heading_error_rad {
        out.push((
            "max_heading_error_deg",
            match m.entry_heading_error_rad {
                Some(h) if h <= limit => None,
                Some(h) => Some(format!(
                    "entry heading error {:.2}° > {:.1}°",
                    h.to_degrees(),
                    limit.to_degrees()
                )),
                None => Some(format!("entry heading error not measured: {NEVER}")),
            },
        ));
    }
    if let Some(limit) = goal.max_rim_strike_speed_mps {
        out.push((
            "max_rim_strike_speed_mps",
            match m.rim_strike_speed_mps {
                Some(v) if v > limit => Some(format!("rim strike at {v:.2} m/s > {limit} m/s")),
                _ if captured => None,
                _ => Some("not captured: no docking to judge the rim strikes by".to_string()),
            },
        ));
    }
    out
}

/// The reasons of the goals `m` missed (for the tests).
#[cfg(test)]
fn docking_goal_failures(
    m: &crate::DockingMetrics,
    goal: Option<&shoal_world::world::Goal>,
) -> Vec<String> {
    docking_goal_verdicts(m, goal)
        .into_iter()
        .filter_map(|(_, f)| f)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics() -> crate::DockingMetrics {
        crate::DockingMetrics {
            vehicle: "remus".into(),
            station: "dock".into(),
            outcome: shoal_dynamics::DockingOutcome::Captured,
            captured_at: Some(10.0),
            lateral_error_at_mouth_m: Some(0.1),
            entry_heading_error_rad: Some(3f64.to_radians()),
            touched_rim: false,
            rim_strike_speed_mps: None,
            aborts: 0,
            frames: 100,
            detections: 80,
            frames_beyond_blind: 80,
            detections_beyond_blind: 80,
            phases: Vec::new(),
        }
    }

    /// Each goal key fails the run only when its figure is over the limit; a key that is not
    /// set is not checked; a strike below the limit passes.
    #[test]
    fn docking_goal_keys_are_enforced() {
        let goal = shoal_world::world::Goal {
            max_lateral_error_m: Some(0.15),
            max_heading_error_rad: Some(5f64.to_radians()),
            max_rim_strike_speed_mps: Some(0.5),
            ..shoal_world::world::Goal::default()
        };
        assert!(docking_goal_failures(&metrics(), Some(&goal)).is_empty());
        let mut m = metrics();
        m.rim_strike_speed_mps = Some(0.4);
        assert!(docking_goal_failures(&m, Some(&goal)).is_empty());
        m.rim_strike_speed_mps = Some(0.9);
        m.lateral_error_at_mouth_m = Some(0.2);
        m.entry_heading_error_rad = Some(6f64.to_radians());
        let f = docking_goal_failures(&m, Some(&goal));
        assert_eq!(f.len(), 3, "{f:?}");
        assert!(f[2].contains("rim strike at 0.90 m/s"), "{f:?}");
        assert!(docking_goal_failures(&m, None).is_empty());
        let strike_only = shoal_world::world::Goal {
            max_rim_strike_speed_mps: Some(0.5),
            ..shoal_world::world::Goal::default()
        };
        assert_eq!(docking_goal_failures(&m, Some(&strike_only)).len(), 1);
    }
}
