//! The pattern as the solver sees it: lasers as 3D rays, the wing-light points with the plane
//! they lie in (for IPPE), and the pattern's symmetry group — every rigid motion `S` of the
//! pattern frame that maps the set of laser rays onto itself (outlets onto outlets, directions
//! onto directions). Poses `T` and `T ∘ S` give the same image when all beams look alike, so the
//! estimator must pick one of them by a stated rule (see [`super`]). The group is found by trying
//! every permutation of the lasers (up to 6 lasers) and solving the rigid alignment (Kabsch /
//! Umeyama, via nalgebra's SVD) of outlets and outlet-plus-direction points.

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use shoal_math::pattern::{CrossingTolerance, PatternGeometry};

/// A symmetry of the pattern: `X ↦ R X + t` maps laser `i` onto laser `perm[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Symmetry {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
    pub perm: Vec<usize>,
}

/// A wing light: its beams and its point in the pattern frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wing {
    pub beams: (usize, usize),
    pub point: Vector3<f64>,
    /// The point in the wing-light plane's own 2D coordinates.
    pub plane_xy: Vector2<f64>,
}

/// Solver view of a pattern.
#[derive(Debug, Clone, PartialEq)]
pub struct PatternModel {
    pub origins: Vec<Vector3<f64>>,
    pub directions: Vec<Vector3<f64>>,
    pub wings: Vec<Wing>,
    /// Plane of the wing lights: centroid and orthonormal basis (e1, e2, normal) as columns.
    pub plane_centre: Vector3<f64>,
    pub plane_basis: Matrix3<f64>,
    /// Largest distance of a wing light from that plane, metres.
    pub plane_error_m: f64,
    /// Size of the pattern (largest wing-light distance from the centroid), metres.
    pub size_m: f64,
    pub symmetries: Vec<Symmetry>,
}

/// Most lasers for which the symmetry group is searched by permutation.
const MAX_SYMMETRY_LASERS: usize = 6;

/// All permutations of `0..n` in lexicographic order.
#[must_use]
pub fn permutations(n: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut cur: Vec<usize> = (0..n).collect();
    loop {
        out.push(cur.clone());
        // Next lexicographic permutation.
        let Some(i) = (0..n.saturating_sub(1))
            .rev()
            .find(|&i| cur[i] < cur[i + 1])
        else {
            break;
        };
        let Some(j) = (i + 1..n).rev().find(|&j| cur[j] > cur[i]) else {
            break;
        };
        cur.swap(i, j);
        cur[i + 1..].reverse();
    }
    out
}

/// Rigid alignment `dst ≈ R src + t` (Kabsch); returns the transform and the RMS residual.
fn kabsch(src: &[Vector3<f64>], dst: &[Vector3<f64>]) -> Option<(Matrix3<f64>, Vector3<f64>, f64)> {
    let n = src.len() as f64;
    let cs = src.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let cd = dst.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let mut h = Matrix3::zeros();
    for (s, d) in src.iter().zip(dst) {
        h += (d - cd) * (s - cs).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut dfix = Matrix3::identity();
    if (u * vt).determinant() < 0.0 {
        dfix[(2, 2)] = -1.0;
    }
    let r = u * dfix * vt;
    let t = cd - r * cs;
    let rss: f64 = src
        .iter()
        .zip(dst)
        .map(|(s, d)| (r * s + t - d).norm_squared())
        .sum();
    Some((r, t, (rss / n).sqrt()))
}

impl PatternModel {
    /// Build the solver's view. `None` when the pattern has fewer than four wing lights.
    #[must_use]
    pub fn new(pattern: &PatternGeometry) -> Option<Self> {
        let origins: Vec<Vector3<f64>> = pattern.lasers.iter().map(|l| l.origin.coords).collect();
        let directions: Vec<Vector3<f64>> = pattern
            .lasers
            .iter()
            .map(|l| l.direction.into_inner())
            .collect();
        let wl = pattern.wing_lights(CrossingTolerance::default());
        if wl.len() < 4 {
            return None;
        }
        let pts: Vec<Vector3<f64>> = wl.iter().map(|w| w.point.coords).collect();
        let centre = pts.iter().fold(Vector3::zeros(), |a, p| a + p) / pts.len() as f64;
        let mut scatter = Matrix3::zeros();
        for p in &pts {
            scatter += (p - centre) * (p - centre).transpose();
        }
        let eig = scatter.symmetric_eigen();
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let e1 = eig.eigenvectors.column(order[0]).into_owned();
        let e2 = eig.eigenvectors.column(order[1]).into_owned();
        let normal = e1.cross(&e2);
        let basis = Matrix3::from_columns(&[e1, e2, normal]);
        let size_m = pts.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max);
        if !(size_m > 0.0) {
            return None;
        }
        let plane_error_m = pts
            .iter()
            .map(|p| (p - centre).dot(&normal).abs())
            .fold(0.0, f64::max);
        let wings = wl
            .iter()
            .map(|w| {
                let local = basis.transpose() * (w.point.coords - centre);
                Wing {
                    beams: w.beams,
                    point: w.point.coords,
                    plane_xy: Vector2::new(local.x, local.y),
                }
            })
            .collect();
        let symmetries = find_symmetries(&origins, &directions, size_m);
        Some(Self {
            origins,
            directions,
            wings,
            plane_centre: centre,
            plane_basis: basis,
            plane_error_m,
            size_m,
            symmetries,
        })
    }
}

fn find_symmetries(
    origins: &[Vector3<f64>],
    directions: &[Vector3<f64>],
    size: f64,
) -> Vec<Symmetry> {
    let n = origins.len();
    let identity = Symmetry {
        rotation: Matrix3::identity(),
        translation: Vector3::zeros(),
        perm: (0..n).collect(),
    };
    if n > MAX_SYMMETRY_LASERS {
        return vec![identity];
    }
    let src: Vec<Vector3<f64>> = origins
        .iter()
        .copied()
        .chain(origins.iter().zip(directions).map(|(o, d)| o + d * size))
        .collect();
    let mut out = Vec::new();
    for perm in permutations(n) {
        let dst: Vec<Vector3<f64>> = perm
            .iter()
            .map(|&j| origins[j])
            .chain(perm.iter().map(|&j| origins[j] + directions[j] * size))
            .collect();
        if let Some((r, t, rms)) = kabsch(&src, &dst)
            && rms < 1e-9 * size.max(1e-3) * 1e3
        {
            let r = Rotation3::from_matrix_eps(&r, 1e-12, 16, Rotation3::from_matrix_unchecked(r))
                .into_inner();
            out.push(Symmetry {
                rotation: r,
                translation: t,
                perm,
            });
        }
    }
    if out.is_empty() {
        out.push(identity);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_pattern_has_four_rotational_symmetries() {
        let p = PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap();
        let m = PatternModel::new(&p).unwrap();
        assert_eq!(m.symmetries.len(), 4);
        // Identity, and the three half-turns about x, y, z (L1↔L3 is the half-turn about z).
        assert!(m.symmetries.iter().any(|s| s.perm == vec![2, 3, 0, 1]));
        assert!(m.symmetries.iter().any(|s| s.perm == vec![1, 0, 3, 2]));
        assert!(m.symmetries.iter().any(|s| s.perm == vec![3, 2, 1, 0]));
        assert!(m.plane_error_m < 1e-12);
        assert_eq!(m.wings.len(), 4);
    }

    #[test]
    fn an_irregular_pattern_has_only_the_identity() {
        let p = PatternGeometry::new(&[
            (
                nalgebra::Point3::new(-0.05, -0.06, 0.0),
                Vector3::new(-1.0, 0.3, 0.0),
            ),
            (
                nalgebra::Point3::new(-0.05, 0.05, 0.0),
                Vector3::new(-1.0, -0.25, 0.0),
            ),
            (
                nalgebra::Point3::new(0.05, 0.05, 0.0),
                Vector3::new(1.0, -0.27, 0.0),
            ),
            (
                nalgebra::Point3::new(0.06, -0.05, 0.0),
                Vector3::new(1.0, 0.26, 0.0),
            ),
        ])
        .unwrap();
        let m = PatternModel::new(&p).unwrap();
        assert_eq!(m.symmetries.len(), 1);
        assert_eq!(permutations(3).len(), 6);
    }
}
