//! Crossings of image lines and the paper's "fake point omitting" (VIOVG, Fig. 2): four lines
//! cross in up to six points, of which four are wing-lights.
//!
//! Rule used here (the paper names the step but not its rule): the six crossings of four lines
//! split into three *perfect matchings* — pairs of crossings that share no line,
//! {(0,1),(2,3)}, {(0,2),(1,3)}, {(0,3),(1,2)}. Dropping one matching leaves four crossings in
//! which every line meets exactly two others, a closed 4-cycle of lines, which is the structure of
//! the paper's pattern (L1–L2, L2–L3, L3–L4, L4–L1; L1 ∥ L3 and L2 ∥ L4). The matching dropped
//! is the one whose two line pairs are the most nearly parallel (smallest sum of |sin| of the
//! angle between the paired lines): the pattern's non-crossing pairs are parallel in 3D, so in
//! the image they are parallel (face-on, no crossing at all) or meet far away near a vanishing
//! point. Ties are broken by the larger distance of the pair's crossings from the centre of the
//! four lines.

use nalgebra::{Point2, Vector2};

use crate::types::ImageLine;

/// Unit normal `n` and offset `d` of the infinite line through a segment (`n · p = d`); `None`
/// for a zero-length segment.
#[must_use]
pub fn hesse(line: &ImageLine) -> Option<(Vector2<f64>, f64)> {
    let dir = line.b - line.a;
    let len = dir.norm();
    if !(len > 0.0 && len.is_finite()) {
        return None;
    }
    let n = Vector2::new(-dir.y, dir.x) / len;
    Some((n, n.dot(&line.a.coords)))
}

/// Sine of the angle between two lines (0 parallel, 1 perpendicular); 0 for degenerate lines.
#[must_use]
pub fn sin_angle(a: &ImageLine, b: &ImageLine) -> f64 {
    let (da, db) = (a.b - a.a, b.b - b.a);
    let denom = da.norm() * db.norm();
    if denom > 0.0 {
        (da.perp(&db) / denom).abs()
    } else {
        0.0
    }
}

/// Crossing of the infinite lines through two segments; `None` when (numerically) parallel
/// (`|sin| < 1e-9`) or degenerate.
#[must_use]
pub fn intersect(a: &ImageLine, b: &ImageLine) -> Option<Point2<f64>> {
    let (na, da) = hesse(a)?;
    let (nb, db) = hesse(b)?;
    let det = na.perp(&nb);
    if det.abs() < 1e-9 {
        return None;
    }
    // Solve [na; nb] p = [da; db] by Cramer's rule.
    let x = (da * nb.y - db * na.y) / det;
    let y = (na.x * db - nb.x * da) / det;
    let p = Point2::new(x, y);
    p.coords.iter().all(|c| c.is_finite()).then_some(p)
}

/// A crossing of lines `lines.0 < lines.1` (indices into the line list).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    pub lines: (usize, usize),
    pub point: Point2<f64>,
    /// |sin| of the angle between the two lines.
    pub sin_angle: f64,
}

/// All pairwise crossings of the lines, in pair order (0,1), (0,2), …; parallel pairs give none.
#[must_use]
pub fn all_crossings(lines: &[ImageLine]) -> Vec<Crossing> {
    let mut out = Vec::new();
    for i in 0..lines.len() {
        for j in (i + 1)..lines.len() {
            if let Some(point) = intersect(&lines[i], &lines[j]) {
                out.push(Crossing {
                    lines: (i, j),
                    point,
                    sin_angle: sin_angle(&lines[i], &lines[j]),
                });
            }
        }
    }
    out
}

/// The four crossings kept from four lines, as a closed cycle of lines:
/// `points[k]` is the crossing of `cycle[k]` and `cycle[(k + 1) % 4]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrossingCycle {
    pub cycle: [usize; 4],
    pub points: [Point2<f64>; 4],
    /// The two line pairs whose crossings were omitted as fake.
    pub omitted: [(usize, usize); 2],
}

/// The three perfect matchings of four lines.
pub const MATCHINGS: [[(usize, usize); 2]; 3] =
    [[(0, 1), (2, 3)], [(0, 2), (1, 3)], [(0, 3), (1, 2)]];

/// The cycle left when `matching` is omitted: `[p, r, q, s]` for matching {(p,q),(r,s)}.
#[must_use]
pub fn cycle_without(matching: [(usize, usize); 2]) -> [usize; 4] {
    let [(p, q), (r, s)] = matching;
    [p, r, q, s]
}

/// Omit the fake crossings of four lines by the rule in the module doc. `None` when fewer than
/// four lines are given or when a kept pair does not cross (parallel lines in the cycle).
#[must_use]
pub fn omit_fake(lines: &[ImageLine; 4]) -> Option<CrossingCycle> {
    let centre = lines
        .iter()
        .map(|l| nalgebra::center(&l.a, &l.b).coords)
        .sum::<Vector2<f64>>()
        / 4.0;
    let far = |i: usize, j: usize| {
        intersect(&lines[i], &lines[j]).map_or(f64::INFINITY, |p| (p.coords - centre).norm())
    };
    let score = |m: &[(usize, usize); 2]| {
        let s: f64 = m
            .iter()
            .map(|&(i, j)| sin_angle(&lines[i], &lines[j]))
            .sum();
        let d = m.iter().map(|&(i, j)| far(i, j)).fold(0.0, f64::max);
        (s, d)
    };
    let dropped = MATCHINGS.iter().copied().min_by(|a, b| {
        let (sa, da) = score(a);
        let (sb, db) = score(b);
        // Smaller sine first; for (near) equal sines the farther crossings go.
        if (sa - sb).abs() > 1e-9 {
            sa.total_cmp(&sb)
        } else {
            db.total_cmp(&da)
        }
    })?;
    let cycle = cycle_without(dropped);
    let mut points = [Point2::origin(); 4];
    for k in 0..4 {
        points[k] = intersect(&lines[cycle[k]], &lines[cycle[(k + 1) % 4]])?;
    }
    Some(CrossingCycle {
        cycle,
        points,
        omitted: dropped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(ax: f64, ay: f64, bx: f64, by: f64) -> ImageLine {
        ImageLine {
            a: Point2::new(ax, ay),
            b: Point2::new(bx, by),
            covariance: None,
        }
    }

    #[test]
    fn intersection_by_hand() {
        let p = intersect(&seg(0.0, 0.0, 2.0, 2.0), &seg(0.0, 2.0, 2.0, 0.0)).unwrap();
        assert!((p - Point2::new(1.0, 1.0)).norm() < 1e-12);
        // Infinite lines: the crossing may lie outside both segments.
        let p = intersect(&seg(0.0, 0.0, 1.0, 0.0), &seg(5.0, 1.0, 5.0, 2.0)).unwrap();
        assert!((p - Point2::new(5.0, 0.0)).norm() < 1e-12);
        assert!(intersect(&seg(0.0, 0.0, 1.0, 0.0), &seg(0.0, 1.0, 3.0, 1.0)).is_none());
        assert!(intersect(&seg(0.0, 0.0, 0.0, 0.0), &seg(0.0, 1.0, 3.0, 1.0)).is_none());
        let (n, d) = hesse(&seg(0.0, 3.0, 4.0, 3.0)).unwrap();
        assert!((n.y.abs() - 1.0).abs() < 1e-12 && (d.abs() - 3.0).abs() < 1e-12);
    }

    /// The paper's pattern face-on: L1 ∥ L3 and L2 ∥ L4 in the image too; of the six pairs those
    /// two do not cross, and the kept cycle is L1–L2–L3–L4 with the four wing-lights.
    #[test]
    fn paper_pattern_face_on_keeps_the_wing_lights() {
        // Lines of slope ±tan15° through the four outlets (±55, ±55) px.
        let t = 15f64.to_radians().tan();
        let l1 = seg(-55.0, -55.0, -355.0, -55.0 + 300.0 * t);
        let l2 = seg(-55.0, 55.0, -355.0, 55.0 - 300.0 * t);
        let l3 = seg(55.0, 55.0, 355.0, 55.0 - 300.0 * t);
        let l4 = seg(55.0, -55.0, 355.0, -55.0 + 300.0 * t);
        // Shuffle the order the detector might give.
        let lines = [l3, l1, l4, l2];
        assert_eq!(all_crossings(&lines).len(), 4);
        let c = omit_fake(&lines).unwrap();
        let mut omitted = c.omitted;
        omitted.sort_unstable();
        assert_eq!(omitted, [(0, 1), (2, 3)]); // (L3,L1) and (L4,L2)
        let x_real = 55.0 + 55.0 / t;
        let y_virtual = 55.0 * (1.0 + t);
        let mut found: Vec<(f64, f64)> = c.points.iter().map(|p| (p.x, p.y)).collect();
        found.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let expected = [
            (-x_real, 0.0),
            (0.0, -y_virtual),
            (0.0, y_virtual),
            (x_real, 0.0),
        ];
        for (f, e) in found.iter().zip(expected) {
            assert!(
                (f.0 - e.0).abs() < 1e-9 && (f.1 - e.1).abs() < 1e-9,
                "{f:?} vs {e:?}"
            );
        }
        // Consecutive cycle members are the crossing lines.
        for k in 0..4 {
            let (i, j) = (c.cycle[k], c.cycle[(k + 1) % 4]);
            let p = intersect(&lines[i], &lines[j]).unwrap();
            assert!((p - c.points[k]).norm() < 1e-12);
        }
    }

    /// Under perspective the parallel pairs meet far away; they are still the ones omitted.
    #[test]
    fn near_parallel_pairs_are_omitted() {
        let lines = [
            seg(0.0, 0.0, 100.0, 10.0),    // ~5.7°
            seg(0.0, 50.0, 100.0, 38.0),   // ~-6.8°
            seg(200.0, 50.0, 300.0, 61.0), // ~6.3°, near-parallel to 0
            seg(200.0, 0.0, 300.0, -9.0),  // ~-5.1°, near-parallel to 1
        ];
        let c = omit_fake(&lines).unwrap();
        let mut omitted = c.omitted;
        omitted.sort_unstable();
        assert_eq!(omitted, [(0, 2), (1, 3)]);
        assert_eq!(cycle_without([(0, 2), (1, 3)]), [0, 1, 2, 3]);
    }
}
