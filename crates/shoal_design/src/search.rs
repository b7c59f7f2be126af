//! The design search: every candidate of the grid predicted over the envelope (in parallel), the
//! best few and the paper's pattern checked by Monte Carlo, the best design chosen on the
//! measurement, and the binding constraint named when no design serves the envelope.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::DesignError;
use crate::candidate::{self, Candidate};
use crate::predict::{PredictParams, Prediction, predict};
use crate::spec::{DesignSpec, ObjectiveKind};
use crate::verify::{Verification, verify};

/// Where the search is, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// Candidates predicted so far, of `total`.
    Predicting { done: usize, total: usize },
    /// Monte Carlo frames rendered and estimated so far, of `total`.
    Verifying { done: usize, total: usize },
}

/// A verified design: the candidate, its prediction and its measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct Verified {
    pub candidate: Candidate,
    pub prediction: Prediction,
    pub verification: Verification,
}

/// Everything the search found.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignReport {
    pub candidates: Vec<Candidate>,
    /// One per candidate, same order.
    pub predictions: Vec<Prediction>,
    /// Candidate indices, best predicted first.
    pub ranking: Vec<usize>,
    /// The best predicted designs after the Monte Carlo check, best measured first.
    pub verified: Vec<Verified>,
    /// The paper's pattern, predicted and measured.
    pub paper: Verified,
    /// How much better the best measured design is than the paper's pattern on the objective
    /// (the paper's error over the best's; for `max_range_m` the best's range over the paper's);
    /// 1 when the paper's pattern is the best.
    pub improvement: f64,
    /// The objective the report was ranked on.
    pub objective: crate::Objective,
}

impl DesignReport {
    /// The best design by the Monte Carlo check, the paper's pattern included: when no verified
    /// candidate beats it, the paper's pattern is the answer (and the improvement is 1).
    #[must_use]
    pub fn best(&self) -> &Verified {
        match self.verified.first() {
            Some(v) if !self.objective_better(&self.paper, v) => v,
            _ => &self.paper,
        }
    }

    /// Whether the paper's pattern is the best measured design.
    #[must_use]
    pub fn best_is_paper(&self) -> bool {
        self.best().candidate.is_paper()
    }

    fn objective_better(&self, a: &Verified, b: &Verified) -> bool {
        self.objective
            .better(a.verification.objective, b.verification.objective)
    }
}

/// The farthest envelope range at which a prediction has a pose.
fn farthest_seen(spec: &DesignSpec, p: &Prediction) -> Option<f64> {
    spec.envelope
        .points
        .iter()
        .zip(&p.points)
        .filter(|(_, q)| q.score.availability > 0.0)
        .map(|(e, _)| e.range_m)
        .reduce(f64::max)
}

/// Why no design serves the envelope, in words naming the binding constraint.
fn infeasible(spec: &DesignSpec, candidates: &[Candidate], predictions: &[Prediction]) -> String {
    let nearest = spec
        .envelope
        .points
        .iter()
        .map(|p| p.range_m)
        .fold(f64::INFINITY, f64::min);
    let best_reach = candidates
        .iter()
        .zip(predictions)
        .filter_map(|(c, p)| farthest_seen(spec, p).map(|r| (r, c)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let c_of = |nm: f64| spec.water.coefficients(nm).attenuation_per_m;
    let waters: Vec<String> = spec
        .carrier
        .sources
        .iter()
        .map(|s| {
            format!(
                "c = {:.3} m⁻¹ at {} nm",
                c_of(s.wavelength_nm),
                s.wavelength_nm
            )
        })
        .collect();
    match best_reach {
        None => format!(
            "visibility: no candidate's beams are seen at any envelope point (nearest {nearest} m; the water has {}) with {} W in all at the sensor's exposure; bring the envelope closer, raise carrier.total_power_w or lower sensor.exposure",
            waters.join(", "),
            spec.carrier.total_power_w
        ),
        Some((r, c)) => format!(
            "tolerance: the best-seen candidate ({} nm, θ = {}°) gives a pose out to {r} m, but none meets translation ≤ {} % and rotation ≤ {}° at the nearest range {nearest} m; loosen objective.tolerance_translation_pct / tolerance_rotation_deg or bring the envelope closer",
            c.wavelength_nm,
            c.layout.theta_deg,
            spec.objective.tolerance_translation_pct,
            spec.objective.tolerance_rotation_deg
        ),
    }
}

/// Run the design search on `spec`, reporting progress to `progress`.
pub fn run_design(
    spec: &DesignSpec,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<DesignReport, DesignError> {
    let candidates = candidate::candidates(&spec.carrier, &spec.search);
    if candidates.is_empty() {
        return Err(DesignError::Invalid {
            key: "search".into(),
            message: "the grid is empty: give at least one value for every search list and one carrier source".into(),
        });
    }
    let params = PredictParams::default();
    let total = candidates.len();
    let done = AtomicUsize::new(0);
    let predictions = candidates
        .par_iter()
        .map(|c| {
            let p = predict(spec, c, &params);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(Progress::Predicting { done: d, total });
            p
        })
        .collect::<Result<Vec<_>, _>>()?;
    let obj = spec.objective;
    let mut ranking: Vec<usize> = (0..candidates.len()).collect();
    ranking.sort_by(|&a, &b| {
        let (x, y) = (predictions[a].objective, predictions[b].objective);
        if obj.better(x, y) {
            std::cmp::Ordering::Less
        } else if obj.better(y, x) {
            std::cmp::Ordering::Greater
        } else {
            a.cmp(&b)
        }
    });
    let any_pose = predictions
        .iter()
        .any(|p| p.points.iter().any(|q| q.score.availability > 0.0));
    let best_pred = predictions[ranking[0]].objective;
    let served = match obj.kind {
        ObjectiveKind::MaxRange => best_pred > 0.0,
        _ => best_pred < obj.unavailable_penalty,
    };
    if !any_pose || !served {
        return Err(DesignError::Infeasible(infeasible(
            spec,
            &candidates,
            &predictions,
        )));
    }
    let to_verify: Vec<usize> = ranking.iter().copied().take(spec.search.verify).collect();
    let frames_total = (to_verify.len() + 1) * spec.envelope.points.len() * spec.search.frames;
    let frames_done = AtomicUsize::new(0);
    let tick = || {
        let d = frames_done.fetch_add(1, Ordering::Relaxed) + 1;
        progress(Progress::Verifying {
            done: d,
            total: frames_total,
        });
    };
    let paper = candidate::paper_baseline(&spec.carrier, spec.search.baseline_side_m);
    let paper_prediction = predict(spec, &paper, &params)?;
    let paper = Verified {
        verification: verify(spec, &paper, &tick)?,
        prediction: paper_prediction,
        candidate: paper,
    };
    let mut verified = Vec::new();
    for &i in &to_verify {
        verified.push(Verified {
            candidate: candidates[i].clone(),
            prediction: predictions[i].clone(),
            verification: verify(spec, &candidates[i], &tick)?,
        });
    }
    verified.sort_by(|a, b| {
        let (x, y) = (a.verification.objective, b.verification.objective);
        if obj.better(x, y) {
            std::cmp::Ordering::Less
        } else if obj.better(y, x) {
            std::cmp::Ordering::Greater
        } else {
            a.candidate.id.cmp(&b.candidate.id)
        }
    });
    let mut report = DesignReport {
        candidates,
        predictions,
        ranking,
        verified,
        paper,
        improvement: 1.0,
        objective: obj,
    };
    report.improvement = obj.improvement(
        report.best().verification.objective,
        report.paper.verification.objective,
    );
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{Carrier, Objective, OutletLimit, Source};

    fn verified(c: Candidate, measured: f64) -> Verified {
        Verified {
            candidate: c,
            prediction: Prediction {
                points: Vec::new(),
                objective: measured / 2.0,
            },
            verification: Verification {
                points: Vec::new(),
                objective: measured,
            },
        }
    }

    #[test]
    fn the_papers_pattern_is_the_answer_when_no_candidate_beats_it() {
        let carrier = Carrier {
            outlets: OutletLimit::Rim { radius_m: 0.5 },
            lasers: 4,
            sources: vec![Source {
                wavelength_nm: 450.0,
                max_power_w: 0.1,
                divergence_mrad: 1.0,
            }],
            total_power_w: 0.2,
        };
        let paper = candidate::paper_baseline(&carrier, 0.72);
        let mut other = paper.clone();
        other.id = 7;
        let objective = Objective {
            kind: crate::ObjectiveKind::P95TranslationPct,
            tolerance_translation_pct: 1.0,
            tolerance_rotation_deg: 3.0,
            unavailable_penalty: 10.0,
        };
        let mut r = DesignReport {
            candidates: Vec::new(),
            predictions: Vec::new(),
            ranking: Vec::new(),
            verified: vec![verified(other, 1.0)],
            paper: verified(paper, 0.01),
            improvement: 1.0,
            objective,
        };
        assert!(r.best_is_paper());
        assert!(r.best().candidate.is_paper());
        r.verified[0].verification.objective = 0.005;
        assert!(!r.best_is_paper());
        assert_eq!(r.best().candidate.id, 7);
    }
}
