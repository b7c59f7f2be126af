//! The paper's pipeline (VIOVG, Optica 2022, Fig. 2), one module per stage:
//! [`grey`] (Eq. 4) → [`edges`] (Sobel, Eq. 5; Otsu; morphological close) → [`thinning`]
//! (Zhang–Suen) → [`hough`] (PPHT as OpenCV's `HoughLinesP`, run with the paper's 64 parameter
//! sets: ρ 1 px, θ 0.5°, threshold 50/83/117/150, minimum length 100/133/167/200, maximum gap
//! 10/40/70/100) → [`cluster`] (near-duplicate lines averaged; four lines chosen) →
//! [`crossings`] (up to six crossings, fake ones omitted) → [`registration`] (crossings to
//! wing-lights, with the symmetry rule) → [`p3p`] (Lambda Twist; the fourth point chooses).
//!
//! It is kept as the paper describes it, for comparison; shoal's default mode (`precise`) goes
//! beyond it.

pub mod cluster;
pub mod crossings;
pub mod edges;
pub mod grey;
pub mod hough;
pub mod p3p;
pub mod registration;
pub mod thinning;

use image::{GrayImage, RgbImage};
use shoal_math::pattern::CrossingTolerance;

use self::cluster::{ClusterParams, cluster, strongest};
use self::hough::{Hough, HoughParams, Segment};
use self::registration::{SymmetryRule, cycle_hypotheses, pattern_cycle, permutation_hypotheses};
use crate::types::{Estimate, EstimateError, ImageLine, Target};

/// Everything the paper's pipeline can be tuned by; [`Default`] is the paper's setting.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperParams {
    /// PPHT vote thresholds.
    pub thresholds: Vec<i32>,
    /// PPHT minimum segment lengths, px.
    pub min_line_lengths: Vec<i32>,
    /// PPHT maximum gaps, px.
    pub max_line_gaps: Vec<i32>,
    /// PPHT distance resolution, px.
    pub rho_px: f64,
    /// PPHT angle resolution, rad.
    pub theta_rad: f64,
    /// Half-width of the square structuring element of the close, px.
    pub close_radius: u8,
    pub cluster: ClusterParams,
    pub rule: SymmetryRule,
    /// Refuse a pose whose fourth point reprojects farther than this, px (the paper keeps any).
    pub max_selection_error_px: f64,
    /// Give up when the thinned edge image has more pixels than this: PPHT's cost and memory
    /// grow with them (each votes in 360 bins, 64 times; its bins are tabled at 720 bytes), and a
    /// frame that busy (noise, texture) holds no slim beams the paper's pipeline could find (four
    /// beams across a full-HD frame thin to under 10 000 pixels). Not in the paper; a guard against minutes
    /// spent on a noise frame.
    pub max_skeleton_pixels: usize,
    /// Give up when more than this fraction of the frame is edge after the close: slim beams
    /// cover a few per cent at most (four beams across a full-HD frame, 7 px bands: 3 %), noise
    /// or texture about half. Not in the paper; same purpose as `max_skeleton_pixels`.
    pub max_edge_fraction: f64,
}

impl Default for PaperParams {
    fn default() -> Self {
        Self {
            thresholds: vec![50, 83, 117, 150],
            min_line_lengths: vec![100, 133, 167, 200],
            max_line_gaps: vec![10, 40, 70, 100],
            rho_px: 1.0,
            theta_rad: 0.5_f64.to_radians(),
            close_radius: 1,
            cluster: ClusterParams::default(),
            rule: SymmetryRule::default(),
            max_selection_error_px: 50.0,
            max_skeleton_pixels: 60_000,
            max_edge_fraction: 0.10,
        }
    }
}

impl PaperParams {
    /// The PPHT parameter sets, threshold outermost, gap innermost.
    #[must_use]
    pub fn hough_sets(&self) -> Vec<HoughParams> {
        let mut out = Vec::new();
        for &t in &self.thresholds {
            for &l in &self.min_line_lengths {
                for &g in &self.max_line_gaps {
                    out.push(HoughParams {
                        rho: self.rho_px,
                        theta: self.theta_rad,
                        threshold: t,
                        min_line_length: l,
                        max_line_gap: g,
                    });
                }
            }
        }
        out
    }
}

/// The intermediate results of the image stages, for inspection and tests.
#[derive(Debug, Clone)]
pub struct Detection {
    /// The thinned binary edge image PPHT ran on.
    pub skeleton: GrayImage,
    /// Otsu's level on the gradient image.
    pub otsu_level: u8,
    /// Every segment of every PPHT run, in run order.
    pub segments: Vec<Segment>,
    /// The averaged clusters.
    pub clusters: Vec<cluster::Cluster>,
    /// The four chosen lines (fewer when fewer were found).
    pub lines: Vec<ImageLine>,
}

/// The image stages: grey, Sobel, Otsu, close, thinning, 64 × PPHT, clustering, four lines.
pub fn detect_lines(
    image: &RgbImage,
    target: &Target,
    params: &PaperParams,
) -> Result<Detection, EstimateError> {
    check_size(image, target)?;
    let grey = grey::to_grey(image, grey::grey_weights(target));
    let gradient = edges::sobel_magnitude(&grey);
    let (binary, otsu_level) = edges::otsu_binarise(&gradient);
    let closed = edges::close(&binary, params.close_radius);
    let edge = closed.as_raw().iter().filter(|&&v| v != 0).count();
    let fraction = edge as f64 / (closed.width() as f64 * closed.height() as f64).max(1.0);
    if fraction > params.max_edge_fraction {
        return Err(EstimateError::NoBeams {
            detail: format!(
                "{:.0} % of the frame is edge after Otsu and the close (limit {:.0} %): too busy \
                 for slim beams (noise or texture)",
                100.0 * fraction,
                100.0 * params.max_edge_fraction
            ),
        });
    }
    let skeleton = thinning::zhang_suen(&closed);
    let edge_pixels = skeleton.as_raw().iter().filter(|&&v| v != 0).count();
    if edge_pixels > params.max_skeleton_pixels {
        return Err(EstimateError::NoBeams {
            detail: format!(
                "the edge image has {edge_pixels} skeleton pixels (limit {}): too busy for slim \
                 beams (noise or texture)",
                params.max_skeleton_pixels
            ),
        });
    }
    let mut hough = Hough::new();
    let (w, h) = (skeleton.width() as usize, skeleton.height() as usize);
    let segments: Vec<Segment> = hough
        .run_many(skeleton.as_raw(), w, h, &params.hough_sets())
        .into_iter()
        .flatten()
        .collect();
    let clusters = cluster(&segments, &params.cluster);
    let lines = strongest(&clusters, 4)
        .into_iter()
        .map(|c| c.line)
        .collect();
    Ok(Detection {
        skeleton,
        otsu_level,
        segments,
        clusters,
        lines,
    })
}

fn check_size(image: &RgbImage, target: &Target) -> Result<(), EstimateError> {
    let (cw, ch) = (target.camera.width(), target.camera.height());
    if image.width() != cw || image.height() != ch {
        return Err(EstimateError::SizeMismatch {
            width: image.width(),
            height: image.height(),
            cam_width: cw,
            cam_height: ch,
        });
    }
    Ok(())
}

/// Run the paper's pipeline with its own parameters.
pub fn estimate(image: &RgbImage, target: &Target) -> Result<Estimate, EstimateError> {
    estimate_with(image, target, &PaperParams::default())
}

/// Run the paper's pipeline with the given parameters.
pub fn estimate_with(
    image: &RgbImage,
    target: &Target,
    params: &PaperParams,
) -> Result<Estimate, EstimateError> {
    let pattern = &target.pattern;
    if pattern.lasers.len() != 4 {
        return Err(EstimateError::Registration {
            detail: format!(
                "paper mode handles four-beam patterns; this one has {} lasers",
                pattern.lasers.len()
            ),
        });
    }
    let detection = detect_lines(image, target, params)?;
    if detection.segments.is_empty() {
        return Err(EstimateError::NoBeams {
            detail: format!(
                "no PPHT run found a segment in the edge image ({} skeleton pixels, Otsu level {})",
                detection.skeleton.pixels().filter(|p| p[0] != 0).count(),
                detection.otsu_level
            ),
        });
    }
    if detection.lines.len() < 4 {
        return Err(EstimateError::TooFewLines {
            found: detection.lines.len(),
            needed: 4,
        });
    }
    let lines = [
        detection.lines[0],
        detection.lines[1],
        detection.lines[2],
        detection.lines[3],
    ];
    let wing_lights = pattern.wing_lights(CrossingTolerance::default());
    let hypotheses = match pattern_cycle(&wing_lights, pattern.lasers.len()) {
        Some(cycle) => {
            let found =
                crossings::omit_fake(&lines).ok_or_else(|| EstimateError::Registration {
                    detail: "two of the four lines that should cross are parallel".into(),
                })?;
            cycle_hypotheses(&found, &cycle, &wing_lights)
        }
        None => permutation_hypotheses(&lines, &wing_lights),
    };
    let reg = registration::register(&target.camera, &hypotheses, params.rule)?;
    let err = reg.candidate.selection_error_px;
    if err > params.max_selection_error_px {
        return Err(EstimateError::Unreliable {
            detail: format!(
                "the point not used by P3P reprojects {err:.1} px from its crossing (limit {:.1} px)",
                params.max_selection_error_px
            ),
        });
    }
    let mut lines_by_laser = vec![lines[0]; 4];
    for (line, &laser) in reg.hypothesis.laser_of_line.iter().enumerate() {
        lines_by_laser[laser] = lines[line];
    }
    Ok(Estimate {
        camera_from_pattern: reg.candidate.pose,
        wing_lights_px: reg.hypothesis.image.clone(),
        lines: lines_by_laser,
        reprojection_rms_px: reg.candidate.rms_px,
        covariance: None,
        partial: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_math::pattern::PatternGeometry;
    use shoal_math::{Camera, Intrinsics};

    fn target(w: u32, h: u32) -> Target {
        Target::new(
            Camera::pinhole(Intrinsics::centred(w, h, 5600.0)).unwrap(),
            PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap(),
            450.0,
        )
    }

    #[test]
    fn sixty_four_sets_in_paper_order() {
        let sets = PaperParams::default().hough_sets();
        assert_eq!(sets.len(), 64);
        assert_eq!(
            (
                sets[0].threshold,
                sets[0].min_line_length,
                sets[0].max_line_gap
            ),
            (50, 100, 10)
        );
        assert_eq!(
            (
                sets[1].threshold,
                sets[1].min_line_length,
                sets[1].max_line_gap
            ),
            (50, 100, 40)
        );
        assert_eq!(
            (
                sets[63].threshold,
                sets[63].min_line_length,
                sets[63].max_line_gap
            ),
            (150, 200, 100)
        );
    }

    #[test]
    fn clear_failures() {
        let t = target(64, 48);
        let black = RgbImage::new(64, 48);
        assert!(matches!(
            estimate(&black, &t),
            Err(EstimateError::NoBeams { .. })
        ));
        let wrong = RgbImage::new(10, 10);
        assert!(matches!(
            estimate(&wrong, &t),
            Err(EstimateError::SizeMismatch { .. })
        ));
        let white = RgbImage::from_pixel(64, 48, image::Rgb([255, 255, 255]));
        assert!(estimate(&white, &t).is_err());
        let t1 = target(1, 1);
        assert!(estimate(&RgbImage::new(1, 1), &t1).is_err());
    }
}
