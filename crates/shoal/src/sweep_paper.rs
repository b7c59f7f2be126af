//! The paper's simulation sweeps (VIOVG, Optica 2022, Fig. 3): the sweep points, the true pose of
//! each, the frames (drawn paper-style, or rendered physically), and the evaluation of one
//! estimator mode on one frame. Pure apart from the wall-clock timing of each estimate.

use std::time::Instant;

use image::RgbImage;
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use shoal_math::pattern::PatternGeometry;
use shoal_math::pose::relative_translation_error;
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_vision::{Mode, Target};

/// The paper's camera: 1920×1080, f = 5600 px, principal point at the centre.
pub const WIDTH: u32 = 1920;
pub const HEIGHT: u32 = 1080;
pub const FOCAL_PX: f64 = 5600.0;
/// The paper's square of laser outlets, m.
pub const SIDE_M: f64 = 0.110;
/// The paper's laser (its prototype: 450 nm).
pub const WAVELENGTH_NM: f64 = 450.0;

/// Which parameter a sweep varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepKind {
    /// θ, the angle between crossing beams, 10°→60° at R = 10 m, β = 0.
    Theta,
    /// R, the range, 2→20 m at θ = 30°, β = 0.
    Range,
    /// β, the pattern's yaw, 0°→70° at R = 10 m, θ = 30°.
    Yaw,
}

impl SweepKind {
    pub const ALL: [Self; 3] = [Self::Theta, Self::Range, Self::Yaw];

    /// Name used in the CSV and file names.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Theta => "theta_deg",
            Self::Range => "range_m",
            Self::Yaw => "yaw_deg",
        }
    }

    #[must_use]
    pub fn range(self) -> (f64, f64) {
        match self {
            Self::Theta => (10.0, 60.0),
            Self::Range => (2.0, 20.0),
            Self::Yaw => (0.0, 70.0),
        }
    }

    /// The paper's reported bounds `(translation %, rotation °, applies from x)`.
    #[must_use]
    pub fn paper_bounds(self) -> (f64, f64, f64) {
        match self {
            Self::Theta => (2.5, 10.0, 20.0),
            Self::Range => (4.0, 11.0, 2.0),
            Self::Yaw => (3.0, 10.0, 0.0),
        }
    }
}

/// One point of a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPoint {
    pub kind: SweepKind,
    pub value: f64,
    pub theta_deg: f64,
    pub range_m: f64,
    pub yaw_deg: f64,
}

impl SweepPoint {
    /// `camera_from_pattern`: the pattern `range_m` ahead on the optical axis, yawed by `yaw_deg`
    /// about the vertical (camera y) axis; at β = 0 its +z axis points away from the camera.
    #[must_use]
    pub fn truth(&self) -> Pose {
        Pose::from_parts(
            Translation3::new(0.0, 0.0, self.range_m),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), self.yaw_deg.to_radians()),
        )
    }

    /// A noise seed for this point's rendered frame: fixed per sweep and value, so that a run
    /// never depends on the order or the threads.
    #[must_use]
    pub fn seed(&self) -> u64 {
        let k = match self.kind {
            SweepKind::Theta => 1,
            SweepKind::Range => 2,
            SweepKind::Yaw => 3,
        };
        k * 1_000_000_000 + (self.value * 1000.0).round().max(0.0) as u64
    }

    pub fn camera() -> anyhow::Result<Camera> {
        Ok(Camera::pinhole(Intrinsics::centred(
            WIDTH, HEIGHT, FOCAL_PX,
        ))?)
    }

    pub fn pattern(&self) -> anyhow::Result<PatternGeometry> {
        Ok(PatternGeometry::paper(SIDE_M, self.theta_deg.to_radians())?)
    }
}

/// `n` evenly spaced points (n ≥ 2) of each of the three sweeps, θ first, then R, then β.
#[must_use]
pub fn paper_points(n: usize) -> Vec<SweepPoint> {
    let n = n.max(2);
    let mut out = Vec::with_capacity(3 * n);
    for kind in SweepKind::ALL {
        let (a, b) = kind.range();
        for k in 0..n {
            let value = a + (b - a) * k as f64 / (n - 1) as f64;
            let value = (value * 1e9).round() / 1e9;
            let (theta_deg, range_m, yaw_deg) = match kind {
                SweepKind::Theta => (value, 10.0, 0.0),
                SweepKind::Range => (30.0, value, 0.0),
                SweepKind::Yaw => (30.0, 10.0, value),
            };
            out.push(SweepPoint {
                kind,
                value,
                theta_deg,
                range_m,
                yaw_deg,
            });
        }
    }
    out
}

/// The result of one mode on one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub ok: bool,
    pub translation_pct: Option<f64>,
    pub rotation_deg: Option<f64>,
    pub elapsed_ms: f64,
    /// RMS distance of the registered wing-lights from their true images, px (the error the
    /// image stages leave for P3P).
    pub wing_light_rms_px: Option<f64>,
    /// Why it failed, in words (empty when ok).
    pub error: String,
}

/// Run one mode on one frame and compare with the truth.
#[must_use]
pub fn evaluate(image: &RgbImage, target: &Target, truth: &Pose, mode: Mode) -> Outcome {
    let start = Instant::now();
    let result = shoal_vision::estimate(image, target, mode);
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    match result {
        Ok(est) => Outcome {
            ok: true,
            wing_light_rms_px: wing_light_rms(&est.wing_lights_px, target, truth),
            translation_pct: Some(
                relative_translation_error(&est.camera_from_pattern, truth) * 100.0,
            ),
            rotation_deg: Some(
                est.camera_from_pattern
                    .rotation
                    .angle_to(&truth.rotation)
                    .to_degrees(),
            ),
            elapsed_ms,
            error: String::new(),
        },
        Err(e) => Outcome {
            ok: false,
            translation_pct: None,
            rotation_deg: None,
            elapsed_ms,
            wing_light_rms_px: None,
            error: e.to_string(),
        },
    }
}

/// RMS image distance of estimated wing-lights (in the pattern's wing-light order) from the
/// projections of the true ones; `None` when the counts differ or a point is not in view.
fn wing_light_rms(found: &[nalgebra::Point2<f64>], target: &Target, truth: &Pose) -> Option<f64> {
    let wl = target
        .pattern
        .wing_lights(shoal_math::pattern::CrossingTolerance::default());
    if wl.len() != found.len() || wl.is_empty() {
        return None;
    }
    let mut sum = 0.0;
    for (w, px) in wl.iter().zip(found) {
        let p = target.camera.project(&(truth * w.point))?;
        sum += (p - px).norm_squared();
    }
    Some((sum / wl.len() as f64).sqrt())
}

/// Median and maximum of a list (None when empty).
#[must_use]
pub fn median_max(values: &[f64]) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    Some((median, v[n - 1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_cover_the_paper_ranges() {
        let p = paper_points(21);
        assert_eq!(p.len(), 63);
        assert_eq!((p[0].theta_deg, p[20].theta_deg), (10.0, 60.0));
        assert!(
            p[..21]
                .iter()
                .all(|q| (q.range_m - 10.0).abs() < 1e-12 && q.yaw_deg.abs() < 1e-12)
        );
        assert_eq!((p[21].range_m, p[41].range_m), (2.0, 20.0));
        assert!(
            p[21..42]
                .iter()
                .all(|q| (q.theta_deg - 30.0).abs() < 1e-12 && q.yaw_deg.abs() < 1e-12)
        );
        assert_eq!((p[42].yaw_deg, p[62].yaw_deg), (0.0, 70.0));
        let t = p[62].truth();
        // Yawed 70° about camera y: the pattern's +z stays pointing away from the camera.
        assert!((t.rotation * Vector3::z()).z > 0.3);
        assert_eq!(median_max(&[3.0, 1.0, 2.0, 10.0]), Some((2.5, 10.0)));
        assert_eq!(median_max(&[]), None);
    }
}
