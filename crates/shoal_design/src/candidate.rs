//! Candidate patterns: the paper's four-laser layout (Optica 2022, Fig. 3a) generalised to a
//! rectangle of outlets, beams tilted out of the outlet plane, any crossing angle, any of the
//! carrier's laser modules and an unequal power split; and the paper's own pattern, the baseline.
//!
//! Lasers are numbered as the paper's L1–L4, with `ax`, `ay` the rectangle's half-sides along and
//! across the wing-light axis x, `c = cos θ/2`, `s = sin θ/2`, `τ = tan(tilt)`:
//! L1 at (−ax, −ay, 0) along (−c, +s, −τ), L2 at (−ax, +ay, 0) along (−c, −s, −τ), L3 at (+ax, +ay, 0)
//! along (+c, −s, −τ), L4 at (+ax, −ay, 0) along (+c, +s, −τ). The mirror symmetries of the layout
//! keep every pair crossing: L1 and L2 at the real wing light (−ax − ay/tan(θ/2), 0, −τ ay/s), L3 and
//! L4 at its mirror, the backward extensions of L1 and L4 (and of L2 and L3) at the virtual ones. The
//! pattern's z points away from a camera that sees it face-on, so the tilt (−z) leans the beams
//! toward that camera and makes the pattern non-planar.

use nalgebra::{Point3, Vector3};
use shoal_math::PatternGeometry;
use shoal_optics::{LaserRadiometry, Pattern};

use crate::DesignError;
use crate::spec::{Carrier, OutletLimit, Search};

/// The wavelength of the paper's prototype lasers, nm.
pub const PAPER_WAVELENGTH_NM: f64 = 450.0;
/// The paper's crossing angle, degrees.
pub const PAPER_THETA_DEG: f64 = 30.0;

/// The outlets' rectangle and the beams' directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    pub theta_deg: f64,
    /// Half-sides along (x) and across (y) the wing-light axis, m.
    pub half_x_m: f64,
    pub half_y_m: f64,
    pub tilt_deg: f64,
}

impl Layout {
    /// The four lasers (outlet, unit direction) in the pattern's frame.
    #[must_use]
    pub fn lasers(&self) -> [(Point3<f64>, Vector3<f64>); 4] {
        let (s, c) = (self.theta_deg.to_radians() / 2.0).sin_cos();
        let tau = self.tilt_deg.to_radians().tan();
        let (ax, ay) = (self.half_x_m, self.half_y_m);
        let d = |x: f64, y: f64| Vector3::new(x, y, -tau).normalize();
        [
            (Point3::new(-ax, -ay, 0.0), d(-c, s)),
            (Point3::new(-ax, ay, 0.0), d(-c, -s)),
            (Point3::new(ax, ay, 0.0), d(c, -s)),
            (Point3::new(ax, -ay, 0.0), d(c, s)),
        ]
    }
}

/// One candidate design.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Its index in the search (the paper's baseline is `usize::MAX`).
    pub id: usize,
    pub layout: Layout,
    /// The laser module (index into the carrier's sources) and its wavelength and divergence.
    pub source: usize,
    pub wavelength_nm: f64,
    pub divergence_mrad: f64,
    pub power_split: f64,
    /// Each laser's power, W.
    pub powers_w: [f64; 4],
}

impl Candidate {
    /// Whether this is the paper's pattern.
    #[must_use]
    pub fn is_paper(&self) -> bool {
        self.id == usize::MAX
    }

    /// The geometry of its lasers.
    #[must_use]
    pub fn geometry(&self) -> PatternGeometry {
        let lasers = self.layout.lasers();
        // Four finite outlets and unit directions: `new` cannot refuse them.
        PatternGeometry::new(&lasers).unwrap_or_else(|_| PatternGeometry { lasers: Vec::new() })
    }

    /// The pattern the renderer draws.
    pub fn pattern(&self) -> Result<Pattern, DesignError> {
        let radiometry = self
            .powers_w
            .iter()
            .map(|&p| LaserRadiometry {
                power_w: p,
                divergence_mrad: self.divergence_mrad,
                ..LaserRadiometry::default()
            })
            .collect();
        Pattern::new(self.geometry(), self.wavelength_nm, radiometry).map_err(|e| {
            DesignError::Invalid {
                key: format!("candidate {}", self.id),
                message: e.to_string(),
            }
        })
    }

    /// The lasers' powers relative to the first, for the estimator (`None` when equal).
    #[must_use]
    pub fn relative_power(&self) -> Option<Vec<f64>> {
        if self.power_split.abs() < 1e-12 {
            None
        } else {
            Some(self.powers_w.to_vec())
        }
    }

    /// The total optical power, W.
    #[must_use]
    pub fn total_power_w(&self) -> f64 {
        self.powers_w.iter().sum()
    }
}

/// The powers of a split `s` at the carrier's budget and the module's limit.
fn powers(carrier: &Carrier, max_power_w: f64, split: f64) -> [f64; 4] {
    let total = carrier
        .total_power_w
        .min(4.0 * max_power_w / (1.0 + split.abs()));
    let share = total / 4.0;
    [
        share * (1.0 + split),
        share * (1.0 - split),
        share * (1.0 + split),
        share * (1.0 - split),
    ]
}

/// The half-sides of size fraction `f` and aspect `a` (across over along) on the carrier.
fn half_sides(limit: OutletLimit, f: f64, a: f64) -> (f64, f64) {
    match limit {
        OutletLimit::Square { max_side_m } => {
            let long = f * max_side_m / 2.0;
            if a >= 1.0 {
                (long / a, long)
            } else {
                (long, long * a)
            }
        }
        OutletLimit::Rim { radius_m } => {
            // The corners on a circle of radius f·R.
            let r = f * radius_m;
            let ax = r / (1.0 + a * a).sqrt();
            (ax, ax * a)
        }
    }
}

/// Every candidate of the search grid, in a fixed order (source, θ, size, aspect, tilt, split).
#[must_use]
pub fn candidates(carrier: &Carrier, search: &Search) -> Vec<Candidate> {
    let mut out = Vec::new();
    for (si, src) in carrier.sources.iter().enumerate() {
        for &theta in &search.theta_deg {
            for &f in &search.size_fraction {
                for &a in &search.aspect {
                    for &tilt in &search.tilt_deg {
                        for &split in &search.power_split {
                            let (half_x_m, half_y_m) = half_sides(carrier.outlets, f, a);
                            out.push(Candidate {
                                id: out.len(),
                                layout: Layout {
                                    theta_deg: theta,
                                    half_x_m,
                                    half_y_m,
                                    tilt_deg: tilt,
                                },
                                source: si,
                                wavelength_nm: src.wavelength_nm,
                                divergence_mrad: src.divergence_mrad,
                                power_split: split,
                                powers_w: powers(carrier, src.max_power_w, split),
                            });
                        }
                    }
                }
            }
        }
    }
    out
}

/// The paper's pattern on this carrier: the outlets on a square of side `side_m`, θ = 30°,
/// beams in the outlet plane, equal powers, the module closest to 450 nm at the same budget.
#[must_use]
pub fn paper_baseline(carrier: &Carrier, side_m: f64) -> Candidate {
    let (si, src) = carrier
        .sources
        .iter()
        .enumerate()
        .min_by(|a, b| {
            (a.1.wavelength_nm - PAPER_WAVELENGTH_NM)
                .abs()
                .total_cmp(&(b.1.wavelength_nm - PAPER_WAVELENGTH_NM).abs())
        })
        .map_or((0, None), |(i, s)| (i, Some(*s)));
    let (wavelength_nm, divergence_mrad, max_power_w) = src.map_or(
        (PAPER_WAVELENGTH_NM, 1.0, carrier.total_power_w / 4.0),
        |s| (s.wavelength_nm, s.divergence_mrad, s.max_power_w),
    );
    Candidate {
        id: usize::MAX,
        layout: Layout {
            theta_deg: PAPER_THETA_DEG,
            half_x_m: side_m / 2.0,
            half_y_m: side_m / 2.0,
            tilt_deg: 0.0,
        },
        source: si,
        wavelength_nm,
        divergence_mrad,
        power_split: 0.0,
        powers_w: powers(carrier, max_power_w, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_math::pattern::CrossingTolerance;

    #[test]
    fn the_untilted_square_is_the_papers_pattern() {
        let l = Layout {
            theta_deg: 30.0,
            half_x_m: 0.055,
            half_y_m: 0.055,
            tilt_deg: 0.0,
        };
        let paper = PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap();
        for ((o, d), p) in l.lasers().iter().zip(&paper.lasers) {
            assert!((o - p.origin).norm() < 1e-12);
            assert!((d - p.direction.into_inner()).norm() < 1e-12);
        }
    }

    #[test]
    fn tilted_rectangles_keep_four_crossings_at_the_closed_form_points() {
        let l = Layout {
            theta_deg: 40.0,
            half_x_m: 0.05,
            half_y_m: 0.1,
            tilt_deg: 15.0,
        };
        let g = PatternGeometry::new(&l.lasers()).unwrap();
        let wl = g.wing_lights(CrossingTolerance::default());
        assert_eq!(wl.len(), 4, "{wl:?}");
        let (s, c) = 20f64.to_radians().sin_cos();
        let tau = 15f64.to_radians().tan();
        // L1 reaches y = 0 after ay/s along its unit-free direction (−c, s, −τ).
        let p1 = Point3::new(-0.05 - 0.1 * c / s, 0.0, -tau * 0.1 / s);
        assert!(
            wl.iter().any(|w| (w.point - p1).norm() < 1e-9),
            "{p1:?} in {wl:?}"
        );
        // Non-planar: the real wing light is off the outlet plane.
        assert!(p1.z.abs() > 0.01);
    }
}
