//! Choice of the beam lines and their registration to the pattern's lasers. Every choice of up
//! to four (or, for larger patterns, up to six) of the strongest lines and every injective
//! assignment of them to lasers — one per orbit of the pattern's symmetry group, since symmetric
//! assignments give symmetric poses — is a hypothesis. For each, the crossings of the assigned
//! lines at the pattern's wing lights are solved by IPPE ([`super::ippe`]); both planar solutions
//! are scored (χ² of [`super::refine::Problem`]) and must be *physical*: every outlet in front of
//! the camera, and every measured segment on the forward half of its beam's image (light cannot
//! come from behind an outlet). The best few are refined by LM; then the symmetric twins of the
//! winner are separated by beam brightness when the powers differ and otherwise by the rule in
//! [`super`].

use std::collections::HashSet;

use nalgebra::{Matrix3, Vector2, Vector3};

use super::ippe::{self, PlanarPose};
use super::model::{PatternModel, permutations};
use super::p3l;
use super::refine::{self, Pinhole, Problem, Refined};
use super::ridge::BeamLine;

/// Parameters of the registration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegisterParams {
    /// Most lines considered (the strongest).
    pub max_lines: usize,
    /// Most hypotheses refined by LM.
    pub refine_best: usize,
    /// LM iterations.
    pub lm_iterations: usize,
    /// Tolerance of the forward-half test: a segment may start this far behind its outlet,
    /// pixels, plus `behind_fraction` of its length.
    pub behind_px: f64,
    pub behind_fraction: f64,
}

impl Default for RegisterParams {
    fn default() -> Self {
        Self {
            max_lines: 6,
            refine_best: 6,
            lm_iterations: 40,
            behind_px: 4.0,
            behind_fraction: 0.05,
        }
    }
}

/// A registered, refined candidate.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// `(line index, laser)` pairs.
    pub assign: Vec<(usize, usize)>,
    pub refined: Refined,
    pub problem: Problem,
}

/// Compose `T ∘ S` for a symmetry `S: X ↦ R_s X + t_s`.
#[must_use]
pub fn compose(t: &PlanarPose, r_s: &Matrix3<f64>, t_s: &Vector3<f64>) -> PlanarPose {
    PlanarPose {
        rotation: t.rotation * r_s,
        translation: t.rotation * t_s + t.translation,
    }
}

/// Whether every assigned segment lies on the forward half of its beam's image.
#[must_use]
pub fn physical(
    k: &Pinhole,
    model: &PatternModel,
    lines: &[BeamLine],
    assign: &[(usize, usize)],
    pose: &PlanarPose,
    params: &RegisterParams,
) -> bool {
    for &(li, laser) in assign {
        let o = pose.rotation * model.origins[laser] + pose.translation;
        let d = pose.rotation * model.directions[laser];
        if o.z <= 1e-6 {
            return false;
        }
        let op = k.project(&o);
        // Image direction of the beam at its outlet: derivative of the projection along d.
        let dir = Vector2::new(
            k.fx * (d.x * o.z - o.x * d.z) / (o.z * o.z),
            k.fy * (d.y * o.z - o.y * d.z) / (o.z * o.z),
        );
        let n = dir.norm();
        if !(n > 1e-9) {
            continue; // Beam along the line of sight: no direction to test.
        }
        let dir = dir / n;
        let l = &lines[li];
        let tol = params.behind_px + params.behind_fraction * l.length();
        let ta = (l.a - op).dot(&dir);
        let tb = (l.b - op).dot(&dir);
        if ta.min(tb) < -tol {
            return false;
        }
        if d.z > 1e-9 {
            // The image of the ray ends at its vanishing point.
            let v = k.project(&d);
            let tv = (v - op).dot(&dir);
            if ta.max(tb) > tv + tol {
                return false;
            }
        }
    }
    true
}

/// Canonical form of an assignment modulo the symmetry group (smallest relabelling).
fn canonical(assign: &[(usize, usize)], model: &PatternModel) -> Vec<(usize, usize)> {
    let mut best: Option<Vec<(usize, usize)>> = None;
    for s in &model.symmetries {
        let mut a: Vec<(usize, usize)> = assign.iter().map(|&(l, j)| (l, s.perm[j])).collect();
        a.sort_unstable();
        if best.as_ref().is_none_or(|b| a < *b) {
            best = Some(a);
        }
    }
    best.unwrap_or_default()
}

fn combinations(n: usize, k: usize) -> Vec<Vec<usize>> {
    fn rec(start: usize, n: usize, k: usize, cur: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if cur.len() == k {
            out.push(cur.clone());
            return;
        }
        for i in start..n {
            if n - i < k - cur.len() {
                break;
            }
            cur.push(i);
            rec(i + 1, n, k, cur, out);
            cur.pop();
        }
    }
    let mut out = Vec::new();
    let mut cur = Vec::with_capacity(k);
    rec(0, n, k, &mut cur, &mut out);
    out
}

/// IPPE initial poses (camera_from_pattern) for an assignment.
fn initial_poses(
    k: &Pinhole,
    model: &PatternModel,
    lines: &[BeamLine],
    assign: &[(usize, usize)],
) -> Vec<PlanarPose> {
    let mut plane = Vec::new();
    let mut image = Vec::new();
    for wing in &model.wings {
        let find = |laser: usize| assign.iter().find(|a| a.1 == laser).map(|a| a.0);
        let (Some(a), Some(b)) = (find(wing.beams.0), find(wing.beams.1)) else {
            continue;
        };
        let Some((p, _)) = refine::crossing(&lines[a], &lines[b]) else {
            continue;
        };
        plane.push(wing.plane_xy);
        image.push(k.normalise(&p));
    }
    if plane.len() < 4 {
        return Vec::new();
    }
    let b = model.plane_basis;
    let c = model.plane_centre;
    ippe::solve(&plane, &image)
        .into_iter()
        .map(|p| {
            // camera_from_plane ∘ plane_from_pattern, plane_from_pattern: X ↦ Bᵀ (X − c).
            let r = p.rotation * b.transpose();
            PlanarPose {
                rotation: r,
                translation: p.translation - r * c,
            }
        })
        .collect()
}

/// The interpretation plane of an image line (pixels, `n · p = d`): its normal in the camera
/// frame, the homogeneous line in normalised coordinates.
#[must_use]
pub fn interpretation_normal(k: &Pinhole, l: &BeamLine) -> Vector3<f64> {
    Vector3::new(
        l.normal.x * k.fx,
        l.normal.y * k.fy,
        l.normal.x * k.cx + l.normal.y * k.cy - l.d,
    )
}

/// P3L initial poses for an assignment of three lines ([`super::p3l`]).
fn p3l_poses(
    k: &Pinhole,
    model: &PatternModel,
    lines: &[BeamLine],
    assign: &[(usize, usize)],
) -> Vec<PlanarPose> {
    if assign.len() != 3 {
        return Vec::new();
    }
    let normals: [Vector3<f64>; 3] =
        std::array::from_fn(|i| interpretation_normal(k, &lines[assign[i].0]));
    let origins: [Vector3<f64>; 3] = std::array::from_fn(|i| model.origins[assign[i].1]);
    let dirs: [Vector3<f64>; 3] = std::array::from_fn(|i| model.directions[assign[i].1]);
    p3l::solve(&normals, &origins, &dirs)
}

/// All refined, physical candidates from the strongest lines taken four at a time (or, for
/// larger patterns, up to six), best χ² first.
#[must_use]
pub fn candidates(
    k: &Pinhole,
    model: &PatternModel,
    lines: &[BeamLine],
    params: &RegisterParams,
) -> Vec<Candidate> {
    let use_lines = lines.len().min(params.max_lines);
    let m = use_lines.min(model.origins.len()).min(6);
    candidates_of(k, model, lines, params, m)
}

/// All refined, physical candidates from `m` of the strongest lines, best χ² first. With
/// `m = 3` the initial poses come from P3L ([`super::p3l`]) instead of IPPE on the crossings.
#[must_use]
pub fn candidates_of(
    k: &Pinhole,
    model: &PatternModel,
    lines: &[BeamLine],
    params: &RegisterParams,
    m: usize,
) -> Vec<Candidate> {
    let n_lasers = model.origins.len();
    let use_lines = lines.len().min(params.max_lines);
    if m < 3 || m > use_lines.min(n_lasers) {
        return Vec::new();
    }
    let mut seen = HashSet::new();
    let mut scored: Vec<(f64, Vec<(usize, usize)>, PlanarPose)> = Vec::new();
    let laser_choices = combinations(n_lasers, m);
    let perms = permutations(m);
    for subset in combinations(use_lines, m) {
        for lasers in &laser_choices {
            for perm in &perms {
                let assign: Vec<(usize, usize)> = subset
                    .iter()
                    .zip(perm)
                    .map(|(&l, &p)| (l, lasers[p]))
                    .collect();
                if !seen.insert(canonical(&assign, model)) {
                    continue;
                }
                let Some(problem) = Problem::new(*k, model, lines, &assign) else {
                    continue;
                };
                let starts = if m == 3 {
                    p3l_poses(k, model, lines, &assign)
                } else {
                    initial_poses(k, model, lines, &assign)
                };
                for pose in starts {
                    if !physical(k, model, lines, &assign, &pose, params) {
                        continue;
                    }
                    if let Some(c) = refine::chi2(&problem, model, &pose) {
                        scored.push((c, assign.clone(), pose));
                    }
                }
            }
        }
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Candidate> = Vec::new();
    // Three lines have no redundancy: every solution fits exactly, so keep them all for the
    // refinement and the physical test to sort out.
    let keep = if m == 3 {
        params.refine_best * 4
    } else {
        params.refine_best
    };
    for (_, assign, pose) in scored.into_iter().take(keep) {
        let Some(problem) = Problem::new(*k, model, lines, &assign) else {
            continue;
        };
        let Some(refined) = refine::refine(&problem, model, &pose, params.lm_iterations) else {
            continue;
        };
        if !physical(k, model, lines, &assign, &refined.pose, params) {
            continue;
        }
        out.push(Candidate {
            assign,
            refined,
            problem,
        });
    }
    out.sort_by(|a, b| a.refined.chi2.total_cmp(&b.refined.chi2));
    out
}

/// Brightness consistency of labels with the lasers' relative powers: mean over pairs of beams
/// seen under similar scattering angles (|Δcos| < `max_dcos`) of
/// `(ln(b/b') − ln(P/P'))²`. `None` when no pair is comparable.
#[must_use]
pub fn power_mismatch(
    model: &PatternModel,
    lines: &[BeamLine],
    assign: &[(usize, usize)],
    pose: &PlanarPose,
    powers: &[f64],
    max_dcos: f64,
) -> Option<f64> {
    let info: Vec<(f64, f64, f64)> = assign
        .iter()
        .filter_map(|&(li, laser)| {
            let o = pose.rotation * model.origins[laser] + pose.translation;
            let d = pose.rotation * model.directions[laser];
            let p = *powers.get(laser)?;
            let b = lines[li].brightness;
            (p > 0.0 && b > 0.0).then(|| (d.dot(&o.normalize()), b.ln(), p.ln()))
        })
        .collect();
    let (mut sum, mut n) = (0.0, 0usize);
    for i in 0..info.len() {
        for j in i + 1..info.len() {
            if (info[i].0 - info[j].0).abs() < max_dcos {
                sum += ((info[i].1 - info[j].1) - (info[i].2 - info[j].2)).powi(2);
                n += 1;
            }
        }
    }
    (n > 0).then(|| sum / n as f64)
}
