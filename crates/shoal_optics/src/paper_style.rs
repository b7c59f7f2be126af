//! The paper's idealised drawing of a vector-light pattern (VIOVG, Optica 2022, Fig. 3: "the
//! projected image of vector-light beams is generated using anti-aliased-line algorithm with a
//! linewidth of 3 pixels"): every beam projected through the camera at a pose and drawn as an
//! anti-aliased line 3 px wide in the laser's colour on black, with no water, noise or fall-off.
//! Used to reproduce the paper's Fig. 3 sweeps; the physical renderer is elsewhere in this crate.
//!
//! The line model follows OpenCV's `line(…, thickness = 3, LINE_AA)`: a capsule of radius 1.5 px
//! around the projected segment, full colour inside 1 px of the axis and a linear one-pixel ramp to
//! black at 2 px, blended over what is already drawn (`p ← p + (c − p)·coverage`).
//!
//! Beam length. The paper does not say how long its beams are; its Fig. 5 shows beams running well
//! past their real crossings. Here each beam runs from its outlet to [`BeamLength`]:
//! by default 4× the arc length from the outlet to the beam's farthest real crossing (so the beams
//! cross and carry on three times as far again), or a fixed length in metres. A beam with no real
//! crossing is drawn 1 m long in the default mode. With lens distortion the beam is drawn as 256
//! straight pieces; parts closer than 1 mm to the camera plane (or behind it) are clipped.

use image::RgbImage;
use nalgebra::{Point2, Point3};
use shoal_math::pattern::{CrossingTolerance, PatternGeometry, WingLightKind};
use shoal_math::{Camera, Pose, SpectralResponse};

/// How long each beam is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BeamLength {
    /// The same length for every beam, metres.
    Metres(f64),
    /// This multiple of the arc length from the outlet to the beam's farthest real crossing.
    CrossingMultiple(f64),
}

/// Drawing parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperStyle {
    pub beam_length: BeamLength,
    /// Line width, px (the paper: 3).
    pub line_width_px: f64,
    /// Line colour (see [`laser_colour`]).
    pub colour: [u8; 3],
}

impl Default for PaperStyle {
    fn default() -> Self {
        Self {
            beam_length: BeamLength::CrossingMultiple(4.0),
            line_width_px: 3.0,
            colour: laser_colour(&SpectralResponse::default(), 450.0),
        }
    }
}

/// Errors in the drawing parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PaperStyleError {
    #[error("line width {0} px must be finite and > 0")]
    BadWidth(f64),
    #[error("beam length {0} must be finite and > 0")]
    BadLength(f64),
}

/// The colour a sensor gives a laser line of this wavelength: the channel responses scaled so the
/// strongest channel is 255.
#[must_use]
pub fn laser_colour(spectral: &SpectralResponse, wavelength_nm: f64) -> [u8; 3] {
    let rgb = spectral.rgb(wavelength_nm);
    let max = rgb.iter().copied().fold(0.0, f64::max);
    if max > 0.0 {
        rgb.map(|c| (255.0 * c / max).round().clamp(0.0, 255.0) as u8)
    } else {
        [0, 0, 0]
    }
}

/// The length each beam is drawn, metres, in laser order.
pub fn beam_lengths(
    pattern: &PatternGeometry,
    length: BeamLength,
) -> Result<Vec<f64>, PaperStyleError> {
    match length {
        BeamLength::Metres(m) => {
            if !(m.is_finite() && m > 0.0) {
                return Err(PaperStyleError::BadLength(m));
            }
            Ok(vec![m; pattern.lasers.len()])
        }
        BeamLength::CrossingMultiple(k) => {
            if !(k.is_finite() && k > 0.0) {
                return Err(PaperStyleError::BadLength(k));
            }
            let mut farthest = vec![0.0_f64; pattern.lasers.len()];
            for w in pattern.wing_lights(CrossingTolerance::default()) {
                if w.kind == WingLightKind::Real {
                    farthest[w.beams.0] = farthest[w.beams.0].max(w.arc_lengths.0);
                    farthest[w.beams.1] = farthest[w.beams.1].max(w.arc_lengths.1);
                }
            }
            Ok(farthest
                .into_iter()
                .map(|s| if s > 0.0 { k * s } else { 1.0 })
                .collect())
        }
    }
}

/// Draw the pattern's beams as the paper did (see module doc).
pub fn draw(
    camera: &Camera,
    pattern: &PatternGeometry,
    camera_from_pattern: &Pose,
    style: &PaperStyle,
) -> Result<RgbImage, PaperStyleError> {
    let width = style.line_width_px;
    if !(width.is_finite() && width > 0.0) {
        return Err(PaperStyleError::BadWidth(width));
    }
    let lengths = beam_lengths(pattern, style.beam_length)?;
    let mut img = RgbImage::new(camera.width(), camera.height());
    let pieces = if camera.distortion.is_some() { 256 } else { 1 };
    for (laser, &len) in pattern.lasers.iter().zip(&lengths) {
        let ray = laser.transformed(camera_from_pattern);
        for k in 0..pieces {
            let s0 = len * k as f64 / pieces as f64;
            let s1 = len * (k + 1) as f64 / pieces as f64;
            let Some((p, q)) = clip_near(ray.at(s0), ray.at(s1), 1e-3) else {
                continue;
            };
            if let (Some(a), Some(b)) = (camera.project(&p), camera.project(&q)) {
                draw_capsule(&mut img, a, b, width / 2.0, style.colour);
            }
        }
    }
    Ok(img)
}

/// Clip a camera-frame segment to `z ≥ near`.
fn clip_near(p: Point3<f64>, q: Point3<f64>, near: f64) -> Option<(Point3<f64>, Point3<f64>)> {
    match (p.z >= near, q.z >= near) {
        (true, true) => Some((p, q)),
        (false, false) => None,
        (pin, _) => {
            let t = (near - p.z) / (q.z - p.z);
            let m = p + (q - p) * t;
            if pin { Some((p, m)) } else { Some((m, q)) }
        }
    }
}

/// Distance from `p` to the segment `a`–`b`.
fn segment_distance(p: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// Anti-aliased capsule of radius `r` around `a`–`b`, scanned along the major axis.
fn draw_capsule(img: &mut RgbImage, a: Point2<f64>, b: Point2<f64>, r: f64, colour: [u8; 3]) {
    let (w, h) = (f64::from(img.width()), f64::from(img.height()));
    if ![a.x, a.y, b.x, b.y].iter().all(|c| c.is_finite()) {
        return;
    }
    let reach = r + 0.5;
    let x_major = (b.x - a.x).abs() >= (b.y - a.y).abs();
    // Swap axes so that the scan runs along u (major) and spans v (minor).
    let (au, av, bu, bv) = if x_major {
        (a.x, a.y, b.x, b.y)
    } else {
        (a.y, a.x, b.y, b.x)
    };
    let (u_size, v_size) = if x_major { (w, h) } else { (h, w) };
    let (u_lo, u_hi) = (au.min(bu) - reach, au.max(bu) + reach);
    let u0 = u_lo.ceil().max(0.0);
    let u1 = u_hi.floor().min(u_size - 1.0);
    if u1 < u0 {
        return;
    }
    let slope = if (bu - au).abs() > 0.0 {
        (bv - av) / (bu - au)
    } else {
        0.0
    };
    let half_span = reach * (1.0 + slope * slope).sqrt() + 1.0;
    let mut u = u0;
    while u <= u1 {
        let uc = u.clamp(au.min(bu), au.max(bu));
        let vc = av + (uc - au) * slope;
        let v0 = (vc - half_span).ceil().max(0.0);
        let v1 = (vc + half_span).floor().min(v_size - 1.0);
        let mut v = v0;
        while v <= v1 {
            let (x, y) = if x_major { (u, v) } else { (v, u) };
            let d = segment_distance(Point2::new(x, y), a, b);
            let cov = (r + 0.5 - d).clamp(0.0, 1.0);
            if cov > 0.0 {
                let px = img.get_pixel_mut(x as u32, y as u32);
                for c in 0..3 {
                    let old = f64::from(px[c]);
                    px[c] = (old + (f64::from(colour[c]) - old) * cov).round() as u8;
                }
            }
            v += 1.0;
        }
        u += 1.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;
    use nalgebra::{Translation3, UnitQuaternion};
    use shoal_math::Intrinsics;

    fn cam() -> Camera {
        Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap()
    }

    fn paper() -> PatternGeometry {
        PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap()
    }

    #[test]
    fn blue_laser_is_blue() {
        let c = laser_colour(&SpectralResponse::default(), 450.0);
        assert_eq!(c[2], 255);
        assert!(c[0] < 2 && c[1] < 40, "{c:?}");
    }

    /// Face-on at 10 m: every beam is lit along its projected axis, the real crossings are lit,
    /// the profile across a beam is 3 px at full colour with soft edges, and black elsewhere.
    #[test]
    fn face_on_drawing() {
        let pose = Pose::from_parts(
            Translation3::new(0.0, 0.0, 10.0),
            UnitQuaternion::identity(),
        );
        let style = PaperStyle::default();
        let img = draw(&cam(), &paper(), &pose, &style).unwrap();
        let c = cam();
        let p = paper();
        let lengths = beam_lengths(&p, style.beam_length).unwrap();
        for (l, &len) in p.lasers.iter().zip(&lengths) {
            for s in [0.1, 0.5, 0.9] {
                let px = c.project(&(pose * l.at(s * len))).unwrap();
                let v = img.get_pixel(px.x.round() as u32, px.y.round() as u32);
                assert!(v[2] >= 200, "beam pixel {px:?} = {v:?}");
            }
        }
        for w in p.wing_lights(CrossingTolerance::default()) {
            let px = c.project(&(pose * w.point)).unwrap();
            let v = img.get_pixel(px.x.round() as u32, px.y.round() as u32)[2];
            if w.kind == WingLightKind::Real {
                assert_eq!(v, 255, "real crossing lit");
            } else {
                assert_eq!(v, 0, "virtual crossing (between the outlets) stays dark");
            }
        }
        // Across the L1 beam 0.1 m from its outlet (15° from horizontal): the column's summed
        // coverage is the width over cos 15°, spread over at most 5 pixels.
        let px = c.project(&(pose * p.lasers[0].at(0.1))).unwrap();
        let (x, yc) = (px.x.round() as u32, px.y.round() as u32);
        let col: Vec<u8> = (yc - 10..yc + 10).map(|y| img.get_pixel(x, y)[2]).collect();
        let sum: f64 = col.iter().map(|&v| f64::from(v) / 255.0).sum();
        let expected = 3.0 / 15f64.to_radians().cos();
        assert!((sum - expected).abs() < 0.15, "{col:?}");
        assert!(
            col.iter().map(|&v| usize::from(v > 0)).sum::<usize>() <= 5,
            "{col:?}"
        );
        assert!(
            col.iter().map(|&v| usize::from(v == 255)).sum::<usize>() >= 2,
            "{col:?}"
        );
        assert_eq!(img.get_pixel(5, 5), &Rgb([0, 0, 0]));
        // Beam length: 4× the arc to the real crossing.
        let arc = p.wing_lights(CrossingTolerance::default())[0].arc_lengths.0;
        assert!((lengths[0] - 4.0 * arc).abs() < 1e-12);
    }

    #[test]
    fn behind_camera_and_bad_parameters() {
        let behind = Pose::from_parts(
            Translation3::new(0.0, 0.0, -5.0),
            UnitQuaternion::identity(),
        );
        let img = draw(&cam(), &paper(), &behind, &PaperStyle::default()).unwrap();
        assert!(img.pixels().all(|p| p == &Rgb([0, 0, 0])));
        let bad = PaperStyle {
            line_width_px: 0.0,
            ..PaperStyle::default()
        };
        assert!(draw(&cam(), &paper(), &behind, &bad).is_err());
        let bad = PaperStyle {
            beam_length: BeamLength::Metres(f64::NAN),
            ..PaperStyle::default()
        };
        assert!(draw(&cam(), &paper(), &behind, &bad).is_err());
        // Crossing the near plane: drawn, no panic.
        let edge = Pose::from_parts(
            Translation3::new(0.0, 0.0, 0.1),
            UnitQuaternion::from_euler_angles(0.0, 1.4, 0.0),
        );
        assert!(draw(&cam(), &paper(), &edge, &PaperStyle::default()).is_ok());
    }
}
