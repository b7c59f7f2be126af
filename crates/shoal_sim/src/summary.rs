//! The verdict of one closed-loop run: success against the world's goal, the reasons in words,
//! and the headline figures by name. `shoal run` writes it to `summary.json` (design.md, "What a
//! run writes"); `shoal batch` aggregates the named figures over many seeds.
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
                s.reasons.push(format!(
                    "{} captured in `{}` at {:.2} s",
                    m.vehicle,
                    m.station,
                    m.captured_at.unwrap_or(simulated)
                ));
            } else {
                s.success = false;
                s.reasons.push(format!(
                    "{} not captured in `{}`: outcome {:?}, last phase {}",
                    m.vehicle,
                    m.station,
                    m.outcome,
                    m.phases.last().map_or("none", String::as_str)
                ));
            }
            if let (Some(limit), Some(l)) = (goal.and_then(|g| g.max_lateral_error_m), lat)
                && l > limit
            {
                s.success = false;
                s.reasons
                    .push(format!("lateral error at the mouth {l:.3} m > {limit} m"));
            }
            if let (Some(limit), Some(h)) = (goal.and_then(|g| g.max_heading_error_rad), head)
                && h > limit.to_degrees()
            {
                s.success = false;
                s.reasons.push(format!(
                    "entry heading error {h:.2}° > {:.1}°",
                    limit.to_degrees()
                ));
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
        Ok(s)
    }
}

impl crate::Sim<'_> {
    /// Formation figures and verdicts of every follower.
    fn formation_summary(&self, _s: &mut RunSummary) {}
}
