//! Clustering of near-duplicate lines (VIOVG, Fig. 2: "the detected lines are clustered so that
//! very close lines are considered to be the average of lines in the same cluster") and the choice
//! of four lines. The paper's 64 PPHT runs find each beam many times over; segments whose
//! directions differ by less than `max_angle_deg` and whose midpoints lie within `max_offset_px` of
//! the cluster's line join that cluster (greedy, in input order, so the result is deterministic).
//! A cluster's line is the average of its members: the mean of their (sign-aligned) unit
//! directions through the mean of their midpoints, spanning the extreme projections of all member
//! end points. The four lines are the four clusters with the most members (ties: more total
//! length, then first formed).

use nalgebra::{Point2, Vector2};

use super::hough::Segment;
use crate::types::ImageLine;

/// Tolerances for "very close" lines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClusterParams {
    pub max_angle_deg: f64,
    pub max_offset_px: f64,
}

impl Default for ClusterParams {
    fn default() -> Self {
        Self {
            max_angle_deg: 2.0,
            max_offset_px: 4.0,
        }
    }
}

/// A cluster of segments and its average line.
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    pub line: ImageLine,
    pub members: usize,
    pub total_length_px: f64,
    dir_sum: Vector2<f64>,
    mid_sum: Vector2<f64>,
    ends: Vec<Point2<f64>>,
}

impl Cluster {
    fn direction(&self) -> Vector2<f64> {
        self.dir_sum.normalize()
    }

    fn centre(&self) -> Point2<f64> {
        Point2::from(self.mid_sum / self.members as f64)
    }

    fn refresh(&mut self) {
        let d = self.direction();
        let c = self.centre();
        let (lo, hi) = self
            .ends
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                let s = (p - c).dot(&d);
                (lo.min(s), hi.max(s))
            });
        self.line = ImageLine {
            a: c + d * lo,
            b: c + d * hi,
            covariance: None,
        };
    }
}

/// Cluster segments (see module doc). Zero-length segments are ignored.
#[must_use]
pub fn cluster(segments: &[Segment], params: &ClusterParams) -> Vec<Cluster> {
    let cos_tol = params.max_angle_deg.to_radians().cos();
    let mut out: Vec<Cluster> = Vec::new();
    for s in segments {
        let a = Point2::new(f64::from(s[0]), f64::from(s[1]));
        let b = Point2::new(f64::from(s[2]), f64::from(s[3]));
        let v = b - a;
        let len = v.norm();
        if len <= 0.0 {
            continue;
        }
        let d = v / len;
        let mid = nalgebra::center(&a, &b);
        let found = out.iter().position(|c| {
            let cd = c.direction();
            let normal = Vector2::new(-cd.y, cd.x);
            d.dot(&cd).abs() >= cos_tol
                && (mid - c.centre()).dot(&normal).abs() <= params.max_offset_px
        });
        if let Some(k) = found {
            let c = &mut out[k];
            let aligned = if d.dot(&c.direction()) < 0.0 { -d } else { d };
            c.dir_sum += aligned;
            c.mid_sum += mid.coords;
            c.members += 1;
            c.total_length_px += len;
            c.ends.extend([a, b]);
            c.refresh();
        } else {
            let mut c = Cluster {
                line: ImageLine {
                    a,
                    b,
                    covariance: None,
                },
                members: 1,
                total_length_px: len,
                dir_sum: d,
                mid_sum: mid.coords,
                ends: vec![a, b],
            };
            c.refresh();
            out.push(c);
        }
    }
    out
}

/// The `n` strongest clusters (most members, then most length, then first formed).
#[must_use]
pub fn strongest(clusters: &[Cluster], n: usize) -> Vec<&Cluster> {
    let mut idx: Vec<usize> = (0..clusters.len()).collect();
    idx.sort_by(|&i, &j| {
        let (a, b) = (&clusters[i], &clusters[j]);
        b.members
            .cmp(&a.members)
            .then(b.total_length_px.total_cmp(&a.total_length_px))
            .then(i.cmp(&j))
    });
    idx.into_iter().take(n).map(|i| &clusters[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicates_average_and_distinct_lines_stay_apart() {
        let segs: Vec<Segment> = vec![
            [0, 0, 100, 0],
            [10, 2, 110, 2],   // same line, 2 px lower
            [120, -1, 20, -1], // same, reversed
            [0, 0, 100, 30],   // 16.7° away
            [0, 50, 100, 50],  // parallel, 50 px away
            [5, 5, 5, 5],      // degenerate
        ];
        let c = cluster(&segs, &ClusterParams::default());
        assert_eq!(c.len(), 3);
        assert_eq!(c[0].members, 3);
        let l = &c[0].line;
        // Average: through y = (0 + 2 − 1)/3, horizontal, spanning x 0..120.
        assert!((l.a.y - 1.0 / 3.0).abs() < 1e-9 && (l.b.y - 1.0 / 3.0).abs() < 1e-9);
        let (x0, x1) = (l.a.x.min(l.b.x), l.a.x.max(l.b.x));
        assert!(
            (x0 - 0.0).abs() < 1e-9 && (x1 - 120.0).abs() < 1e-9,
            "{l:?}"
        );
        let top = strongest(&c, 2);
        assert_eq!(top[0].members, 3);
        // Ties on members: the longer one first (the 104-px slanted one).
        assert!((top[1].total_length_px - 104.403_065_089_105_5).abs() < 1e-9);
    }
}
