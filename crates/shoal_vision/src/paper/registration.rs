//! Wing-light registration (VIOVG, Fig. 2): the one-to-one correspondence of the crossings found in
//! the image to the pattern's wing-light points, then the pose by P3P with the fourth point
//! choosing (see [`super::p3p`]).
//!
//! The rule. The image lines carry no labels, so every labelling consistent with the structure
//! found is a *hypothesis*; each is solved by P3P and scored by the reprojection error of the
//! point(s) not used to solve. For the paper's kind of pattern (four beams whose wing-lights close
//! a 4-cycle of beams, L1–L2–L3–L4–L1) the crossing cycle of [`super::crossings::omit_fake`] maps
//! onto the pattern's cycle in the 8 ways of the dihedral group of a square (4 rotations of the
//! cycle × 2 directions); for a general four-beam pattern (any number of wing-lights ≥ 4)
//! all 24 assignments of image lines to lasers are tried ([`permutation_hypotheses`]).
//!
//! Symmetries. A symmetric pattern explains the same image equally well under each of its
//! symmetries: the paper's pattern (a rhombus of wing-lights) under the 180° turns about its
//! x, y and z axes, so four poses fit exactly alike. They are told apart by a stated convention,
//! [`SymmetryRule`]: the camera looks at the pattern from its −z side (the pattern's +z axis, the
//! leading vehicle's forward direction, points away from the camera: `(R ẑ)·ẑ ≥ 0`), and the
//! pattern is not upside down (its +y axis within 90° of the camera's +y, image down:
//! `(R ŷ)·ŷ ≥ 0`). Exactly one of the four symmetric poses satisfies both. Candidates that break
//! the rule are discarded; among the rest the smallest selection error wins. The planar flip (the
//! second pose of a near face-on plane) is *not* resolved by the rule: the paper resolves it by the
//! fourth point's error only, and so does this module.

use nalgebra::{Point2, Point3, Vector3};
use shoal_math::pattern::WingLight;
use shoal_math::{Camera, Pose};

use super::crossings::{CrossingCycle, intersect};
use super::p3p::{Candidate, p3p_candidates};
use crate::types::{EstimateError, ImageLine};

/// The pattern's wing-lights as a closed cycle of lasers: `wing_light[k]` (an index into the
/// wing-light list) is the crossing of lasers `lasers[k]` and `lasers[(k + 1) % 4]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PatternCycle {
    pub lasers: [usize; 4],
    pub wing_light: [usize; 4],
}

/// The cycle of a four-laser pattern with exactly four wing-lights in which every laser meets two
/// others (the paper's structure); `None` for any other pattern.
#[must_use]
pub fn pattern_cycle(wing_lights: &[WingLight], laser_count: usize) -> Option<PatternCycle> {
    if laser_count != 4 || wing_lights.len() != 4 {
        return None;
    }
    let mut degree = [0usize; 4];
    for w in wing_lights {
        degree[w.beams.0] += 1;
        degree[w.beams.1] += 1;
    }
    if degree != [2; 4] {
        return None;
    }
    let find = |a: usize, b: usize| {
        wing_lights
            .iter()
            .position(|w| w.beams == (a.min(b), a.max(b)))
    };
    let mut lasers = [0usize; 4];
    let mut wing_light = [0usize; 4];
    let mut prev = usize::MAX;
    for k in 0..4 {
        let cur = lasers[k];
        // The neighbour of `cur` that is not the previous laser (the smaller one first at k = 0).
        let next = (0..4).find(|&n| n != cur && n != prev && find(cur, n).is_some())?;
        wing_light[k] = find(cur, next)?;
        if k < 3 {
            lasers[k + 1] = next;
        } else if next != lasers[0] {
            return None;
        }
        prev = cur;
    }
    Some(PatternCycle { lasers, wing_light })
}

/// One labelling of the image: correspondences in the pattern's wing-light order.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypothesis {
    /// `laser_of_line[i]` is the laser assigned to image line `i`.
    pub laser_of_line: Vec<usize>,
    /// Indices into the wing-light list, increasing.
    pub wing_lights: Vec<usize>,
    pub image: Vec<Point2<f64>>,
    pub pattern: Vec<Point3<f64>>,
}

/// The 8 dihedral labellings of a crossing cycle onto the pattern's cycle.
#[must_use]
pub fn cycle_hypotheses(
    found: &CrossingCycle,
    pattern: &PatternCycle,
    wing_lights: &[WingLight],
) -> Vec<Hypothesis> {
    let mut out = Vec::with_capacity(8);
    for reflect in [false, true] {
        for r in 0..4usize {
            // Image cycle position k ↦ pattern cycle position m(k).
            let m = |k: usize| {
                if reflect {
                    (r + 4 - k % 4) % 4
                } else {
                    (k + r) % 4
                }
            };
            let mut laser_of_line = vec![0usize; 4];
            for k in 0..4 {
                laser_of_line[found.cycle[k]] = pattern.lasers[m(k)];
            }
            // Image point k joins cycle positions k, k+1 ↦ pattern positions m(k), m(k+1),
            // which is pattern point min-adjacent: m(k) for rotations, m(k+1) for reflections.
            let mut pairs: Vec<(usize, Point2<f64>)> = (0..4)
                .map(|k| {
                    let pk = if reflect { m(k + 1) } else { m(k) };
                    (pattern.wing_light[pk], found.points[k])
                })
                .collect();
            pairs.sort_by_key(|p| p.0);
            out.push(Hypothesis {
                laser_of_line,
                wing_lights: pairs.iter().map(|p| p.0).collect(),
                image: pairs.iter().map(|p| p.1).collect(),
                pattern: pairs.iter().map(|p| wing_lights[p.0].point).collect(),
            });
        }
    }
    out
}

/// All assignments of `lines` (as many as the pattern has lasers, at most 6) to lasers; each
/// hypothesis holds every wing-light whose two image lines cross. Those with fewer than four
/// correspondences are left out.
#[must_use]
pub fn permutation_hypotheses(lines: &[ImageLine], wing_lights: &[WingLight]) -> Vec<Hypothesis> {
    let n = lines.len();
    if !(1..=6).contains(&n) {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut perm: Vec<usize> = (0..n).collect();
    permute(&mut perm, 0, &mut |laser_of_line| {
        let mut line_of_laser = vec![usize::MAX; n];
        for (line, &laser) in laser_of_line.iter().enumerate() {
            line_of_laser[laser] = line;
        }
        let mut h = Hypothesis {
            laser_of_line: laser_of_line.to_vec(),
            wing_lights: Vec::new(),
            image: Vec::new(),
            pattern: Vec::new(),
        };
        for (w, wl) in wing_lights.iter().enumerate() {
            let (a, b) = wl.beams;
            if a >= n || b >= n {
                continue;
            }
            if let Some(p) = intersect(&lines[line_of_laser[a]], &lines[line_of_laser[b]]) {
                h.wing_lights.push(w);
                h.image.push(p);
                h.pattern.push(wl.point);
            }
        }
        if h.image.len() >= 4 {
            out.push(h);
        }
    });
    out
}

fn permute(v: &mut Vec<usize>, k: usize, f: &mut dyn FnMut(&[usize])) {
    if k == v.len() {
        f(v);
        return;
    }
    for i in k..v.len() {
        v.swap(k, i);
        permute(v, k + 1, f);
        v.swap(k, i);
    }
}

/// The convention that tells a symmetric pattern's equivalent poses apart (see module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SymmetryRule {
    /// Require the pattern's +z axis to point away from the camera: `(R ẑ)·ẑ ≥ 0`.
    pub normal_away_from_camera: bool,
    /// Require the pattern's +y axis within 90° of the camera's +y: `(R ŷ)·ŷ ≥ 0`.
    pub y_along_camera_y: bool,
}

impl Default for SymmetryRule {
    fn default() -> Self {
        Self {
            normal_away_from_camera: true,
            y_along_camera_y: true,
        }
    }
}

impl SymmetryRule {
    /// Whether a `camera_from_pattern` pose satisfies the rule.
    #[must_use]
    pub fn accepts(&self, pose: &Pose) -> bool {
        let z = pose.rotation * Vector3::z();
        let y = pose.rotation * Vector3::y();
        (!self.normal_away_from_camera || z.z >= 0.0) && (!self.y_along_camera_y || y.y >= 0.0)
    }
}

/// The chosen labelling and pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Registered {
    pub hypothesis: Hypothesis,
    pub candidate: Candidate,
}

/// The correspondences reordered so that the three solving P3P come first: the triple of the
/// largest triangle in the pattern (the first such in index order, so for the paper's rhombus,
/// whose four triples are all alike, the order stays as it is). Crossings that share one line are
/// collinear, which P3P cannot solve.
fn solving_triple_first(h: &Hypothesis) -> (Vec<Point2<f64>>, Vec<Point3<f64>>) {
    let n = h.pattern.len();
    let mut best = (0usize, 1usize, 2usize);
    let mut best_area = -1.0;
    for i in 0..n {
        for j in (i + 1)..n {
            for k in (j + 1)..n {
                let area = (h.pattern[j] - h.pattern[i])
                    .cross(&(h.pattern[k] - h.pattern[i]))
                    .norm();
                if area > best_area * (1.0 + 1e-9) {
                    best_area = area;
                    best = (i, j, k);
                }
            }
        }
    }
    let (i, j, k) = best;
    let mut order = vec![i, j, k];
    order.extend((0..n).filter(|m| ![i, j, k].contains(m)));
    (
        order.iter().map(|&m| h.image[m]).collect(),
        order.iter().map(|&m| h.pattern[m]).collect(),
    )
}

/// Solve every hypothesis by P3P (first three correspondences solve, the rest select), keep the
/// candidates the rule accepts, and return the one with the smallest selection error.
pub fn register(
    camera: &Camera,
    hypotheses: &[Hypothesis],
    rule: SymmetryRule,
) -> Result<Registered, EstimateError> {
    if hypotheses.is_empty() {
        return Err(EstimateError::Registration {
            detail: "no labelling of the crossings has four wing-lights".into(),
        });
    }
    let mut best: Option<Registered> = None;
    let mut solved_any = false;
    for h in hypotheses {
        let (image, pattern) = solving_triple_first(h);
        for c in p3p_candidates(camera, &image, &pattern) {
            solved_any = true;
            if !rule.accepts(&c.pose) {
                continue;
            }
            if best
                .as_ref()
                .is_none_or(|b| c.selection_error_px < b.candidate.selection_error_px)
            {
                best = Some(Registered {
                    hypothesis: h.clone(),
                    candidate: c,
                });
            }
        }
    }
    best.ok_or_else(|| {
        if solved_any {
            EstimateError::Registration {
                detail: "every P3P pose shows the pattern from its front (+z) side or upside \
                         down, against the symmetry rule"
                    .into(),
            }
        } else {
            EstimateError::Solver {
                detail: "P3P found no pose with all points in front of the camera".into(),
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paper::crossings::omit_fake;
    use nalgebra::{Translation3, UnitQuaternion};
    use shoal_math::Intrinsics;
    use shoal_math::pattern::{CrossingTolerance, PatternGeometry};

    fn cam() -> Camera {
        Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap()
    }

    /// Image lines of the pattern's beams (full lines through outlet and a point 0.5 m along).
    fn beam_lines(pattern: &PatternGeometry, pose: &Pose) -> Vec<ImageLine> {
        let c = cam();
        pattern
            .lasers
            .iter()
            .map(|l| ImageLine {
                a: c.project(&(pose * l.origin)).unwrap(),
                b: c.project(&(pose * l.at(0.5))).unwrap(),
                covariance: None,
            })
            .collect()
    }

    #[test]
    fn paper_pattern_is_a_cycle() {
        let p = PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap();
        let wl = p.wing_lights(CrossingTolerance::default());
        let c = pattern_cycle(&wl, 4).unwrap();
        assert_eq!(c.lasers, [0, 1, 2, 3]);
        for k in 0..4 {
            let (a, b) = (c.lasers[k], c.lasers[(k + 1) % 4]);
            assert_eq!(wl[c.wing_light[k]].beams, (a.min(b), a.max(b)));
        }
    }

    /// Any order of the detected lines and any pose the rule accepts: registration gives back
    /// every laser's label and the true pose (noise-free lines).
    #[test]
    fn registration_recovers_labels_and_pose() {
        let p = PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap();
        let wl = p.wing_lights(CrossingTolerance::default());
        let pc = pattern_cycle(&wl, 4).unwrap();
        let poses = [
            (0.0, 0.3, 0.0, [0.0, 0.0, 10.0]),
            (0.1, -0.6, 0.2, [0.5, -0.3, 8.0]),
            (-0.3, 1.0, -0.2, [-0.4, 0.2, 5.0]),
            (0.2, 0.2, 2.5, [0.1, 0.1, 12.0]), // rolled 143°: y still down? no → rejected below
        ];
        for (roll, yaw, pitch, t) in poses {
            // Camera-frame rotation: yaw about camera y, pitch about x, roll about z.
            let rot = UnitQuaternion::from_euler_angles(pitch, yaw, roll);
            let truth = Pose::from_parts(Translation3::new(t[0], t[1], t[2]), rot);
            let lines = beam_lines(&p, &truth);
            let shuffled = [lines[2], lines[0], lines[3], lines[1]];
            let found = omit_fake(&shuffled).unwrap();
            let hyps = cycle_hypotheses(&found, &pc, &wl);
            assert_eq!(hyps.len(), 8);
            let res = register(&cam(), &hyps, SymmetryRule::default());
            if !SymmetryRule::default().accepts(&truth) {
                // The symmetric pose that the rule accepts is found instead.
                let r = res.unwrap();
                assert!(SymmetryRule::default().accepts(&r.candidate.pose));
                assert!(r.candidate.rms_px < 1e-6);
                continue;
            }
            let r = res.unwrap();
            assert_eq!(r.hypothesis.laser_of_line, vec![2, 0, 3, 1]);
            assert_eq!(r.hypothesis.wing_lights, vec![0, 1, 2, 3]);
            assert!(r.candidate.pose.rotation.angle_to(&truth.rotation) < 1e-7);
            assert!((r.candidate.pose.translation.vector - truth.translation.vector).norm() < 1e-6);
            // The same with the general 24-permutation search.
            let all = permutation_hypotheses(&shuffled, &wl);
            assert_eq!(all.len(), 24);
            let r2 = register(&cam(), &all, SymmetryRule::default()).unwrap();
            assert_eq!(r2.hypothesis.laser_of_line, vec![2, 0, 3, 1]);
        }
    }

    /// Every one of the 24 orders in which a detector could list the four beams (so both
    /// directions of the crossing cycle, i.e. the reflections of the dihedral group, occur):
    /// the labels come back right every time.
    #[test]
    fn every_line_order_is_registered() {
        let p = PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap();
        let wl = p.wing_lights(CrossingTolerance::default());
        let pc = pattern_cycle(&wl, 4).unwrap();
        let truth = Pose::from_parts(
            Translation3::new(0.2, -0.1, 9.0),
            UnitQuaternion::from_euler_angles(0.1, 0.5, 0.05),
        );
        let lines = beam_lines(&p, &truth);
        let mut order: Vec<usize> = (0..4).collect();
        let mut seen = 0;
        permute(&mut order, 0, &mut |perm| {
            let shuffled = [
                lines[perm[0]],
                lines[perm[1]],
                lines[perm[2]],
                lines[perm[3]],
            ];
            let found = omit_fake(&shuffled).unwrap();
            let r = register(
                &cam(),
                &cycle_hypotheses(&found, &pc, &wl),
                SymmetryRule::default(),
            )
            .unwrap();
            assert_eq!(r.hypothesis.laser_of_line, perm.to_vec(), "order {perm:?}");
            assert!(r.candidate.pose.rotation.angle_to(&truth.rotation) < 1e-7);
            seen += 1;
        });
        assert_eq!(seen, 24);
    }

    /// A general four-beam pattern whose six pairs all cross (no symmetry): the 24-permutation
    /// search labels every line.
    #[test]
    fn general_pattern_with_six_crossings() {
        let p = PatternGeometry::new(&[
            (Point3::new(-0.05, -0.05, 0.0), Vector3::new(-1.0, 0.3, 0.0)),
            (Point3::new(-0.05, 0.06, 0.0), Vector3::new(-1.0, -0.2, 0.0)),
            (Point3::new(0.07, 0.05, 0.0), Vector3::new(1.0, -0.35, 0.0)),
            (Point3::new(0.05, -0.04, 0.0), Vector3::new(1.0, 0.1, 0.0)),
        ])
        .unwrap();
        let wl = p.wing_lights(CrossingTolerance::default());
        assert_eq!(wl.len(), 6);
        assert!(pattern_cycle(&wl, 4).is_none());
        let truth = Pose::from_parts(
            Translation3::new(0.1, 0.05, 4.0),
            UnitQuaternion::from_euler_angles(0.2, 0.4, 0.05),
        );
        let lines = beam_lines(&p, &truth);
        let shuffled = [lines[1], lines[3], lines[0], lines[2]];
        let hyps = permutation_hypotheses(&shuffled, &wl);
        let r = register(&cam(), &hyps, SymmetryRule::default()).unwrap();
        assert_eq!(r.hypothesis.laser_of_line, vec![1, 3, 0, 2]);
        assert!(r.candidate.pose.rotation.angle_to(&truth.rotation) < 1e-6);
    }

    #[test]
    fn rule_picks_one_of_four_symmetric_poses() {
        let base = Pose::from_parts(
            Translation3::new(0.0, 0.0, 10.0),
            UnitQuaternion::from_euler_angles(0.0, 0.4, 0.1),
        );
        let flips = [
            UnitQuaternion::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
        ];
        let accepted = flips
            .iter()
            .filter(|f| {
                SymmetryRule::default()
                    .accepts(&(base * Pose::from_parts(Translation3::identity(), **f)))
            })
            .count();
        assert_eq!(accepted, 1);
        assert!(register(&cam(), &[], SymmetryRule::default()).is_err());
    }
}
