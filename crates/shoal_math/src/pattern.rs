//! The geometry of a vector-light pattern (VIOVG paper, Fig. 1b and Fig. 3a): each laser is a ray
//! (outlet and direction) in the pattern's own frame; each pair of beams whose lines cross gives a
//! wing-light point, *real* when both beams reach it going forward, *virtual* when at least one
//! reaches it only by its backward extension. Pairs that do not cross (parallel or skew) give no
//! point. The radiometry of the lasers (power, wavelength, divergence) lives in `shoal_optics`.

use nalgebra::{Point3, Unit, Vector3};

/// Errors building a pattern.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatternError {
    #[error("laser {index} has a zero-length direction; give a non-zero direction vector")]
    ZeroDirection { index: usize },
    #[error("laser {index} has a non-finite origin or direction; give finite numbers")]
    NonFinite { index: usize },
    #[error("a pattern needs at least 2 lasers, got {count}")]
    TooFewLasers { count: usize },
    #[error(
        "the paper pattern needs side > 0 and 0 < θ < 180°, got side {side_m} m, θ {theta_rad} rad"
    )]
    BadPaperParameters { side_m: f64, theta_rad: f64 },
}

/// One laser beam as a ray: `origin + s · direction`, `s ≥ 0` along the beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserRay {
    pub origin: Point3<f64>,
    pub direction: Unit<Vector3<f64>>,
}

impl LaserRay {
    /// Point at arc length `s` (metres) along the beam.
    #[must_use]
    pub fn at(&self, s: f64) -> Point3<f64> {
        self.origin + self.direction.into_inner() * s
    }

    /// The same ray in another frame: `b_from_a * ray_a`.
    #[must_use]
    pub fn transformed(&self, b_from_a: &crate::Pose) -> Self {
        Self {
            origin: b_from_a * self.origin,
            direction: b_from_a.rotation * self.direction,
        }
    }
}

/// Whether a wing-light point is formed by the beams themselves or by their backward extensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WingLightKind {
    /// Both beams reach the crossing going forward (the paper's P1, P2).
    Real,
    /// At least one beam reaches it only by its backward extension (the paper's P3, P4).
    Virtual,
}

/// A crossing of two beams.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WingLight {
    /// Crossing point in the pattern frame (midpoint of the closest approach).
    pub point: Point3<f64>,
    pub kind: WingLightKind,
    /// Indices of the two lasers, `beams.0 < beams.1`.
    pub beams: (usize, usize),
    /// Signed arc lengths along each beam to the crossing (negative: backward extension).
    pub arc_lengths: (f64, f64),
}

/// Tolerances deciding whether two beam lines cross.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrossingTolerance {
    /// Largest closest-approach distance still counted as a crossing, metres.
    pub max_gap_m: f64,
    /// Smallest sine of the angle between two beams still counted as non-parallel.
    pub min_sin_angle: f64,
}

impl Default for CrossingTolerance {
    fn default() -> Self {
        Self {
            max_gap_m: 1e-4,
            min_sin_angle: 1e-6,
        }
    }
}

/// Closest approach of the lines `a.origin + s a.dir` and `b.origin + t b.dir`: `(s, t, gap)`.
/// `None` when the lines are parallel within `min_sin_angle`.
#[must_use]
pub fn closest_approach(a: &LaserRay, b: &LaserRay, min_sin_angle: f64) -> Option<(f64, f64, f64)> {
    let (da, db) = (a.direction.into_inner(), b.direction.into_inner());
    let w = a.origin - b.origin;
    let cross = da.cross(&db);
    let sin2 = cross.norm_squared();
    if sin2 < min_sin_angle * min_sin_angle {
        return None;
    }
    // Unit directions: a = b = 1 in the usual closest-approach formulas; denominator = sin².
    let c = da.dot(&db);
    let d = da.dot(&w);
    let e = db.dot(&w);
    let s = (c * e - d) / sin2;
    let t = (e - c * d) / sin2;
    let gap = (a.at(s) - b.at(t)).norm();
    Some((s, t, gap))
}

/// A set of lasers in the pattern's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PatternGeometry {
    pub lasers: Vec<LaserRay>,
}

impl PatternGeometry {
    /// Build from outlets and (not necessarily unit) directions.
    pub fn new(lasers: &[(Point3<f64>, Vector3<f64>)]) -> Result<Self, PatternError> {
        if lasers.len() < 2 {
            return Err(PatternError::TooFewLasers {
                count: lasers.len(),
            });
        }
        let mut out = Vec::with_capacity(lasers.len());
        for (index, (origin, direction)) in lasers.iter().enumerate() {
            if origin
                .iter()
                .chain(direction.iter())
                .any(|x| !x.is_finite())
            {
                return Err(PatternError::NonFinite { index });
            }
            let norm = direction.norm();
            if norm <= 1e-12 {
                return Err(PatternError::ZeroDirection { index });
            }
            out.push(LaserRay {
                origin: *origin,
                direction: Unit::new_unchecked(direction / norm),
            });
        }
        Ok(Self { lasers: out })
    }

    /// The paper's pattern (Fig. 3a): four outlets on the corners of a square of side `side_m` in
    /// the pattern's xy-plane, beams in that plane, the two beams of each crossing pair `theta_rad`
    /// apart. Lasers are numbered as the paper's L1..L4:
    /// L1 at (−a, −a) and L2 at (−a, +a) cross at the real point P1 = (−a − a/tan(θ/2), 0, 0);
    /// L3 at (+a, +a) and L4 at (+a, −a) cross at P2 = (+a + a/tan(θ/2), 0, 0);
    /// the backward extensions of L1 and L4 cross at the virtual point P3 = (0, −a(1 + tan(θ/2)), 0),
    /// those of L2 and L3 at P4 = (0, +a(1 + tan(θ/2)), 0). L1–L3 and L2–L4 are parallel.
    /// Here a = side/2. The pattern's normal is +z.
    pub fn paper(side_m: f64, theta_rad: f64) -> Result<Self, PatternError> {
        if !(side_m > 0.0
            && side_m.is_finite()
            && theta_rad > 0.0
            && theta_rad < std::f64::consts::PI)
        {
            return Err(PatternError::BadPaperParameters { side_m, theta_rad });
        }
        let a = side_m / 2.0;
        let (s, c) = (theta_rad / 2.0).sin_cos();
        Self::new(&[
            (Point3::new(-a, -a, 0.0), Vector3::new(-c, s, 0.0)),
            (Point3::new(-a, a, 0.0), Vector3::new(-c, -s, 0.0)),
            (Point3::new(a, a, 0.0), Vector3::new(c, -s, 0.0)),
            (Point3::new(a, -a, 0.0), Vector3::new(c, s, 0.0)),
        ])
    }

    /// All wing-light points, in pair order (0,1), (0,2), …, (1,2), …
    #[must_use]
    pub fn wing_lights(&self, tol: CrossingTolerance) -> Vec<WingLight> {
        let mut out = Vec::new();
        for i in 0..self.lasers.len() {
            for j in (i + 1)..self.lasers.len() {
                let (a, b) = (&self.lasers[i], &self.lasers[j]);
                let Some((s, t, gap)) = closest_approach(a, b, tol.min_sin_angle) else {
                    continue;
                };
                if gap > tol.max_gap_m {
                    continue;
                }
                let point = nalgebra::center(&a.at(s), &b.at(t));
                let kind = if s >= 0.0 && t >= 0.0 {
                    WingLightKind::Real
                } else {
                    WingLightKind::Virtual
                };
                out.push(WingLight {
                    point,
                    kind,
                    beams: (i, j),
                    arc_lengths: (s, t),
                });
            }
        }
        out
    }

    /// Points that outline what a camera sees of the pattern, in its frame: the wing lights
    /// (default tolerance), then each laser's outlet and the point of its beam at `reach` times
    /// the farthest wing light's distance from the pattern origin (that distance at least
    /// [`MIN_OUTLINE_DISTANCE_M`]). A region-of-interest readout bounds its window by their
    /// projections.
    #[must_use]
    pub fn outline_points(&self, reach: f64) -> Vec<Point3<f64>> {
        let wings = self.wing_lights(CrossingTolerance::default());
        let length = wings
            .iter()
            .map(|w| w.point.coords.norm())
            .fold(0.0, f64::max)
            .max(MIN_OUTLINE_DISTANCE_M)
            * reach;
        let mut points: Vec<Point3<f64>> = wings.iter().map(|w| w.point).collect();
        for l in &self.lasers {
            points.push(l.origin);
            points.push(l.origin + l.direction.into_inner() * length);
        }
        points
    }
}

/// Smallest wing-light distance [`PatternGeometry::outline_points`] scales its beams by, m (a
/// pattern whose beams barely cross, or do not, still shows some length of beam).
pub const MIN_OUTLINE_DISTANCE_M: f64 = 0.2;

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_wing_lights_match_closed_form() {
        for theta_deg in [10.0_f64, 30.0, 60.0] {
            let theta = theta_deg.to_radians();
            let side = 0.110;
            let a = side / 2.0;
            let pattern = PatternGeometry::paper(side, theta).unwrap();
            let wl = pattern.wing_lights(CrossingTolerance::default());
            assert_eq!(wl.len(), 4, "two real and two virtual points");
            let find = |i, j| wl.iter().find(|w| w.beams == (i, j)).copied().unwrap();
            let half_tan = (theta / 2.0).tan();
            let p1 = find(0, 1);
            assert_eq!(p1.kind, WingLightKind::Real);
            assert_relative_eq!(
                p1.point,
                Point3::new(-a - a / half_tan, 0.0, 0.0),
                epsilon = 1e-12
            );
            let p2 = find(2, 3);
            assert_eq!(p2.kind, WingLightKind::Real);
            assert_relative_eq!(
                p2.point,
                Point3::new(a + a / half_tan, 0.0, 0.0),
                epsilon = 1e-12
            );
            let p3 = find(0, 3);
            assert_eq!(p3.kind, WingLightKind::Virtual);
            assert_relative_eq!(
                p3.point,
                Point3::new(0.0, -a * (1.0 + half_tan), 0.0),
                epsilon = 1e-12
            );
            let p4 = find(1, 2);
            assert_eq!(p4.kind, WingLightKind::Virtual);
            assert_relative_eq!(
                p4.point,
                Point3::new(0.0, a * (1.0 + half_tan), 0.0),
                epsilon = 1e-12
            );
            // L1–L3 and L2–L4 are parallel: no point.
            assert!(wl.iter().all(|w| w.beams != (0, 2) && w.beams != (1, 3)));
        }
    }

    #[test]
    fn design_example_direction_is_the_paper_l1() {
        // docs/frame-file.md's example: origin (−0.055, −0.055), direction (−0.966, 0.259).
        let p = PatternGeometry::paper(0.110, 30f64.to_radians()).unwrap();
        let d = p.lasers[0].direction;
        assert_relative_eq!(d.x, -0.966, epsilon = 1e-3);
        assert_relative_eq!(d.y, 0.259, epsilon = 1e-3);
    }

    #[test]
    fn skew_beams_do_not_cross() {
        let p = PatternGeometry::new(&[
            (Point3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0)),
            (Point3::new(0.0, 0.0, 0.01), Vector3::new(0.0, 1.0, 0.0)),
        ])
        .unwrap();
        assert!(p.wing_lights(CrossingTolerance::default()).is_empty());
        let (s, t, gap) = closest_approach(&p.lasers[0], &p.lasers[1], 1e-9).unwrap();
        assert_relative_eq!(s, 0.0, epsilon = 1e-12);
        assert_relative_eq!(t, 0.0, epsilon = 1e-12);
        assert_relative_eq!(gap, 0.01, epsilon = 1e-12);
    }

    #[test]
    fn one_backward_beam_is_virtual() {
        let p = PatternGeometry::new(&[
            (Point3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0)),
            (Point3::new(1.0, 1.0, 0.0), Vector3::new(0.0, 1.0, 0.0)),
        ])
        .unwrap();
        let wl = p.wing_lights(CrossingTolerance::default());
        assert_eq!(wl.len(), 1);
        assert_eq!(wl[0].kind, WingLightKind::Virtual);
        assert_relative_eq!(wl[0].arc_lengths.0, 1.0, epsilon = 1e-12);
        assert_relative_eq!(wl[0].arc_lengths.1, -1.0, epsilon = 1e-12);
    }

    #[test]
    fn bad_patterns_are_refused() {
        let zero = PatternGeometry::new(&[
            (Point3::origin(), Vector3::new(1.0, 0.0, 0.0)),
            (Point3::origin(), Vector3::zeros()),
        ]);
        assert_eq!(zero, Err(PatternError::ZeroDirection { index: 1 }));
        assert!(matches!(
            PatternGeometry::paper(0.11, 0.0),
            Err(PatternError::BadPaperParameters { .. })
        ));
        assert!(matches!(
            PatternGeometry::new(&[(Point3::origin(), Vector3::x())]),
            Err(PatternError::TooFewLasers { count: 1 })
        ));
    }
}
