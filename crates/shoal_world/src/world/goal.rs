//! `[goal]`: what `success` means for a run (open loop: a steady speed; docking: the errors at the
//! mouth; formation: range and bearing RMS, track loss, separation, error amplification).

use super::raw::RawGoal;
use crate::diag::{SchemaError, SourceFile, finite};

/// What success means for a run (`Default`: no goal set).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Goal {
    pub steady_speed_mps: Option<f64>,
    pub speed_tolerance: f64,
    pub steady_window_s: f64,
    /// Docking: largest lateral offset of the nose from the axis at the mouth, m.
    pub max_lateral_error_m: Option<f64>,
    /// Docking: largest entry heading error at the mouth, rad.
    pub max_heading_error_rad: Option<f64>,
    /// Docking: fastest acceptable rim strike, m/s.
    pub max_rim_strike_speed_mps: Option<f64>,
    /// Formation, on straight legs: range error RMS (m) and bearing error RMS (rad).
    pub max_range_rms_m: Option<f64>,
    pub max_bearing_rms_rad: Option<f64>,
    /// Formation, through turns: range error RMS, m.
    pub max_range_rms_turn_m: Option<f64>,
    /// Longest time without an accepted estimate of a watched vehicle, s.
    pub max_track_loss_s: Option<f64>,
    /// Smallest distance between two vehicles' origins, m (default for formation worlds: the
    /// longest hull).
    pub min_separation_m: Option<f64>,
    /// Formation figures start after this time (the initial convergence), s.
    pub settle_s: f64,
    /// A lateral step of the leader's path: when it starts and which way (NED, rad); the figure
    /// is the peak displacement of each follower over that of the vehicle(s) it watches.
    pub lateral_step: Option<(f64, f64)>,
    pub max_amplification: Option<f64>,
    /// The smallest acceptable amplification: a follower must move at least this share of what
    /// it watches moved (a follower that ignores the step has an amplification near 0).
    pub min_amplification: Option<f64>,
    /// Formation, from the lateral step's start to the end: RMS of each follower's horizontal
    /// distance from its slot (the link's commanded offset from the watched vehicle), m.
    pub max_step_slot_rms_m: Option<f64>,
    /// After each occlusion ends, the longest acceptable time to the next accepted estimate, s.
    pub max_reacquisition_s: Option<f64>,
}

/// Validate `[goal]` against the run's duration.
pub(super) fn parse_goal(
    src: &SourceFile,
    goal: Option<&RawGoal>,
    duration_s: f64,
) -> Result<Option<Goal>, SchemaError> {
    Ok(match goal {
        None => None,
        Some(g) => {
            if let Some(v) = g.steady_speed_mps {
                finite(src, &["goal", "steady_speed_mps"], v)?;
            }
            let tol = g.speed_tolerance.unwrap_or(0.03);
            finite(src, &["goal", "speed_tolerance"], tol)?;
            if tol <= 0.0 {
                return Err(src.error_at(
                    &["goal", "speed_tolerance"],
                    "must be positive (a fraction)",
                ));
            }
            let window = g
                .steady_window_s
                .unwrap_or_else(|| 30.0_f64.min(duration_s));
            finite(src, &["goal", "steady_window_s"], window)?;
            if window <= 0.0 || window > duration_s {
                return Err(src.error_at(
                    &["goal", "steady_window_s"],
                    "must be positive and at most the duration",
                ));
            }
            for (k, x) in [
                ("max_lateral_error_m", g.max_lateral_error_m),
                ("max_heading_error_deg", g.max_heading_error_deg),
                ("max_range_rms_m", g.max_range_rms_m),
                ("max_bearing_rms_deg", g.max_bearing_rms_deg),
                ("max_range_rms_turn_m", g.max_range_rms_turn_m),
                ("max_track_loss_s", g.max_track_loss_s),
                ("min_separation_m", g.min_separation_m),
                ("max_amplification", g.max_amplification),
                ("min_amplification", g.min_amplification),
                ("max_step_slot_rms_m", g.max_step_slot_rms_m),
                ("max_reacquisition_s", g.max_reacquisition_s),
                ("max_rim_strike_speed_mps", g.max_rim_strike_speed_mps),
            ] {
                if let Some(x) = x {
                    finite(src, &["goal", k], x)?;
                    if x <= 0.0 {
                        return Err(src.error_at(&["goal", k], "must be positive"));
                    }
                }
            }
            let settle = g.settle_s.unwrap_or(20.0_f64.min(duration_s / 2.0));
            finite(src, &["goal", "settle_s"], settle)?;
            if settle < 0.0 || settle >= duration_s {
                return Err(src.error_at(
                    &["goal", "settle_s"],
                    "must be ≥ 0 and shorter than the run",
                ));
            }
            let lateral_step = match (g.lateral_step_start_s, g.lateral_step_direction_deg) {
                (None, None) => None,
                (Some(t), Some(d)) => {
                    finite(src, &["goal", "lateral_step_start_s"], t)?;
                    finite(src, &["goal", "lateral_step_direction_deg"], d)?;
                    Some((t, d.to_radians()))
                }
                _ => {
                    return Err(src.error_at(
                        &["goal"],
                        "give both `lateral_step_start_s` and `lateral_step_direction_deg`",
                    ));
                }
            };
            for (k, x) in [
                ("max_amplification", g.max_amplification),
                ("min_amplification", g.min_amplification),
                ("max_step_slot_rms_m", g.max_step_slot_rms_m),
            ] {
                if x.is_some() && lateral_step.is_none() {
                    return Err(src.error_at(
                    &["goal", k],
                    "needs `lateral_step_start_s` and `lateral_step_direction_deg` (the step it measures)",
                ));
                }
            }
            Some(Goal {
                steady_speed_mps: g.steady_speed_mps,
                speed_tolerance: tol,
                steady_window_s: window,
                max_lateral_error_m: g.max_lateral_error_m,
                max_heading_error_rad: g.max_heading_error_deg.map(f64::to_radians),
                max_rim_strike_speed_mps: g.max_rim_strike_speed_mps,
                max_range_rms_m: g.max_range_rms_m,
                max_bearing_rms_rad: g.max_bearing_rms_deg.map(f64::to_radians),
                max_range_rms_turn_m: g.max_range_rms_turn_m,
                max_track_loss_s: g.max_track_loss_s,
                min_separation_m: g.min_separation_m,
                settle_s: settle,
                lateral_step,
                max_amplification: g.max_amplification,
                min_amplification: g.min_amplification,
                max_step_slot_rms_m: g.max_step_slot_rms_m,
                max_reacquisition_s: g.max_reacquisition_s,
            })
        }
    })
}
