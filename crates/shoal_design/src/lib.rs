//! Designing vector lights before cutting metal: which crossing angle, outlet layout, wavelength
//! and power split give the most precise poses for a given water, camera and range envelope. The
//! VIOVG paper (Optica 2022) ends with this as its authors' future work ("optimizing wavelength
//! selection, designing wing-light patterns").
//!
//! - [`spec`]: what a design must serve (water, camera, sensor, carrier, envelope, objective,
//!   search grid), as plain types; `shoal_world` reads them from a spec file.
//! - [`candidate`]: the candidate patterns of the search grid, and the paper's pattern as the
//!   baseline.
//! - [`predict`]: the fast prediction: the Fisher information of each beam's image against the
//!   sensor's shot and read noise, on a noise-free radiance render, propagated to a pose
//!   covariance (the Cramér–Rao bound of a line-based estimator).
//! - [`verify`]: the Monte Carlo check: seeded noisy frames rendered and estimated by the default
//!   estimator, scored as the prediction is.
//! - [`search`]: both over the grid, the ranking, and the verdict for a spec no design can meet.
//!
//! Pure: no file, clock or console; the caller reports progress through a callback.

pub mod candidate;
pub mod predict;
pub mod search;
pub mod spec;
pub mod verify;

pub use candidate::{Candidate, Layout};
pub use predict::{PointPrediction, Prediction};
pub use search::{DesignReport, Progress, run_design};
pub use spec::{
    Carrier, DesignSpec, Envelope, EnvelopePoint, Objective, ObjectiveKind, OutletLimit, Search,
    Source,
};
pub use verify::{PointMeasurement, Verification};

/// Why a design could not be searched or met.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// A parameter of the spec is out of range (the spec reader checks these first; this guards
    /// specs built in code).
    #[error("{key}: {message}")]
    Invalid { key: String, message: String },
    /// No candidate serves the envelope: the binding constraint in words.
    #[error("no design can meet the spec: {0}")]
    Infeasible(String),
}

/// Error size that one point of the envelope contributes to an objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointScore {
    /// 95th percentile of the translation error, percent of the range (`None`: no pose).
    pub p95_translation_pct: Option<f64>,
    /// 95th percentile of the rotation error, degrees (`None`: no pose).
    pub p95_rotation_deg: Option<f64>,
    /// Share of frames with a pose (prediction: 1 or 0).
    pub availability: f64,
}

impl Objective {
    /// The objective over the envelope from each point's score, in the spec's sense: lower is
    /// better for the error objectives; for [`ObjectiveKind::MaxRange`] the value is the largest
    /// range served (higher is better, see [`Objective::better`]).
    #[must_use]
    pub fn evaluate(&self, envelope: &Envelope, scores: &[PointScore]) -> f64 {
        match self.kind {
            ObjectiveKind::P95TranslationPct | ObjectiveKind::P95RotationDeg => {
                let (mut sum, mut weights) = (0.0, 0.0);
                for (p, s) in envelope.points.iter().zip(scores) {
                    let v = match self.kind {
                        ObjectiveKind::P95TranslationPct => s.p95_translation_pct,
                        _ => s.p95_rotation_deg,
                    };
                    let v = v.map_or(self.unavailable_penalty, |v| {
                        v.min(self.unavailable_penalty)
                    });
                    sum += p.weight * v;
                    weights += p.weight;
                }
                if weights > 0.0 {
                    sum / weights
                } else {
                    f64::INFINITY
                }
            }
            ObjectiveKind::MaxRange => {
                let mut ranges: Vec<f64> = envelope.points.iter().map(|p| p.range_m).collect();
                ranges.sort_by(f64::total_cmp);
                ranges.dedup();
                let mut served = 0.0;
                for r in ranges {
                    let ok = envelope
                        .points
                        .iter()
                        .zip(scores)
                        .filter(|(p, _)| (p.range_m - r).abs() < 1e-9)
                        .all(|(_, s)| self.within_tolerance(s));
                    if !ok {
                        break;
                    }
                    served = r;
                }
                served
            }
        }
    }

    /// Whether a point's errors are within the spec's tolerances.
    #[must_use]
    pub fn within_tolerance(&self, s: &PointScore) -> bool {
        matches!(
            (s.p95_translation_pct, s.p95_rotation_deg),
            (Some(t), Some(r)) if t <= self.tolerance_translation_pct && r <= self.tolerance_rotation_deg
        )
    }

    /// Whether objective value `a` is better than `b`.
    #[must_use]
    pub fn better(&self, a: f64, b: f64) -> bool {
        match self.kind {
            ObjectiveKind::MaxRange => a > b,
            _ => a < b,
        }
    }

    /// How much better `best` is than `baseline`, as a factor > 1 when it is better: the
    /// baseline's error over the best's, or the best's range over the baseline's.
    #[must_use]
    pub fn improvement(&self, best: f64, baseline: f64) -> f64 {
        match self.kind {
            ObjectiveKind::MaxRange => best / baseline,
            _ => baseline / best,
        }
    }
}

/// The 95th percentile of a sample (nearest rank); `None` for an empty one.
#[must_use]
pub fn p95(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let rank = ((0.95 * values.len() as f64).ceil() as usize).clamp(1, values.len());
    Some(values[rank - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p95_is_the_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(p95(&mut v), Some(95.0));
        let mut v = vec![3.0, 1.0, 2.0];
        assert_eq!(p95(&mut v), Some(3.0));
        assert_eq!(p95(&mut []), None);
    }
}
