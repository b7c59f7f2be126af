//! Independent image families for the default estimator: frames made here, without shoal's
//! renderer (`shoal_optics`), without the other tests' generator (`precise_support`) and without
//! any of the estimator's code. This module has its own pinhole projection (`Cam`), its own
//! statement of the paper's pattern (VIOVG, Optica 2022, Fig. 3a: outlets on a 110 mm square,
//! beams in its plane, θ between the beams of a pair), its own rasteriser (distance of each pixel
//! centre from the drawn segment, through one of four cross-profiles), its own sensor (Gaussian
//! channel responses, shot and read noise, an RGGB Bayer mosaic with bilinear demosaicking) and
//! its own degradations (hull silhouettes, short beams, saturation and blooming, JPEG through the
//! `image` crate, motion blur, gradients and vignetting, a near-colour second pattern).
//!
//! Only the estimator's *inputs* come from shoal: the `Target` handed to it is built with
//! `shoal_math` (`Camera`, `PatternGeometry::paper`), and [`check_target_agrees`] checks that it
//! describes the same camera and pattern as the ones drawn here.
#![allow(dead_code, clippy::unwrap_used, clippy::too_many_arguments)]

use image::RgbImage;
use nalgebra::{Matrix3, Matrix6, Rotation3, Vector2, Vector3, Vector6};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use shoal_math::pattern::PatternGeometry;
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_vision::{Estimate, Target};

/// A pinhole camera, square pixels, principal point at the image centre.
#[derive(Debug, Clone, Copy)]
pub struct Cam {
    pub width: u32,
    pub height: u32,
    pub f: f64,
}

impl Cam {
    pub fn cx(&self) -> f64 {
        (f64::from(self.width) - 1.0) / 2.0
    }
    pub fn cy(&self) -> f64 {
        (f64::from(self.height) - 1.0) / 2.0
    }
    /// Pixel of a camera-frame point (OpenCV axes), `None` behind the camera.
    pub fn project(&self, x: &Vector3<f64>) -> Option<Vector2<f64>> {
        (x.z > 1e-9).then(|| {
            Vector2::new(
                self.f * x.x / x.z + self.cx(),
                self.f * x.y / x.z + self.cy(),
            )
        })
    }
    /// Unit ray through a pixel.
    pub fn ray(&self, u: f64, v: f64) -> Vector3<f64> {
        Vector3::new((u - self.cx()) / self.f, (v - self.cy()) / self.f, 1.0).normalize()
    }
}

/// The paper's 1080p camera (f = 5600 px).
pub const PAPER_CAM: Cam = Cam {
    width: 1920,
    height: 1080,
    f: 5600.0,
};
/// A wide 720p camera (f = 1400 px) for 3–6 m.
pub const WIDE_CAM: Cam = Cam {
    width: 1280,
    height: 720,
    f: 1400.0,
};
/// A narrow 720p camera (f = 3700 px, the paper's field of view) for 8–14 m.
pub const NARROW_CAM: Cam = Cam {
    width: 1280,
    height: 720,
    f: 3700.0,
};

/// One laser of the pattern, in the pattern frame.
#[derive(Debug, Clone, Copy)]
pub struct Laser {
    pub origin: Vector3<f64>,
    pub direction: Vector3<f64>,
}

/// The paper's pattern: outlets at the corners (±a, ±a) of a square of side `side`, beams in its
/// plane; L1 at (−a, −a) and L2 at (−a, +a) lean towards each other by θ/2 each and meet at
/// P1 = (−a − a/tan(θ/2), 0); L3 at (+a, +a) and L4 at (+a, −a) meet at P2 on +x.
pub fn paper_lasers(side: f64, theta_deg: f64) -> [Laser; 4] {
    let a = side / 2.0;
    let h = theta_deg.to_radians() / 2.0;
    let l = |x: f64, y: f64, dx: f64, dy: f64| Laser {
        origin: Vector3::new(x, y, 0.0),
        direction: Vector3::new(dx, dy, 0.0).normalize(),
    };
    [
        l(-a, -a, -h.cos(), h.sin()),
        l(-a, a, -h.cos(), -h.sin()),
        l(a, a, h.cos(), -h.sin()),
        l(a, -a, h.cos(), h.sin()),
    ]
}

/// Arc length from an outlet to its real wing light: a / sin(θ/2).
pub fn wing_offset(side: f64, theta_deg: f64) -> f64 {
    side / 2.0 / (theta_deg.to_radians() / 2.0).sin()
}

/// The four wing-light points P1..P4 of [`paper_lasers`] (pattern frame).
pub fn paper_wings(side: f64, theta_deg: f64) -> [Vector3<f64>; 4] {
    let a = side / 2.0;
    let t = (theta_deg.to_radians() / 2.0).tan();
    [
        Vector3::new(-a - a / t, 0.0, 0.0),
        Vector3::new(a + a / t, 0.0, 0.0),
        Vector3::new(0.0, -a * (1.0 + t), 0.0),
        Vector3::new(0.0, a * (1.0 + t), 0.0),
    ]
}

/// `camera_from_pattern`: X_c = R X_p + t.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    pub r: Matrix3<f64>,
    pub t: Vector3<f64>,
}

impl Truth {
    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.r * x + self.t
    }
    /// The same pose seen from a camera turned by `angle` about its own y axis.
    pub fn turned(&self, angle: f64) -> Self {
        let q = Rotation3::from_axis_angle(&Vector3::y_axis(), angle).into_inner();
        Self {
            r: q * self.r,
            t: q * self.t,
        }
    }
}

/// Yaw β about the camera's y axis, then pitch about x, then roll about z; the pattern's origin
/// at `range` along the ray through pixel (u, v).
pub fn pose(cam: &Cam, range: f64, yaw: f64, pitch: f64, roll: f64, u: f64, v: f64) -> Truth {
    let r = Rotation3::from_axis_angle(&Vector3::y_axis(), yaw.to_radians())
        * Rotation3::from_axis_angle(&Vector3::x_axis(), pitch.to_radians())
        * Rotation3::from_axis_angle(&Vector3::z_axis(), roll.to_radians());
    Truth {
        r: r.into_inner(),
        t: cam.ray(u, v) * range,
    }
}

/// A seeded random pose: yaw ±`yaw`, pitch ±`pitch`, roll ±`roll` degrees, the origin in the
/// middle `frac` of the image.
pub fn random_pose(
    rng: &mut Xoshiro256PlusPlus,
    cam: &Cam,
    range: f64,
    yaw: f64,
    pitch: f64,
    roll: f64,
    frac: f64,
) -> Truth {
    let y = rng.random_range(-yaw..=yaw);
    let p = rng.random_range(-pitch..=pitch);
    let r = rng.random_range(-roll..=roll);
    let lo = 0.5 - frac / 2.0;
    let u = rng.random_range(lo..lo + frac) * f64::from(cam.width);
    let v = rng.random_range(lo..lo + frac) * f64::from(cam.height);
    pose(cam, range, y, p, r, u, v)
}

/// Cross-profile of a drawn line of full width `w` pixels at distance `d` from its centre.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// Area coverage of the pixel by a band `w` wide (4×4 supersampling): the anti-aliased line.
    AntiAliased,
    /// 1 if the pixel centre lies within `w/2`, else 0 (a hard, aliased line).
    Box,
    /// Gaussian of full width at half maximum `w`.
    Gaussian,
    /// Lorentzian (Cauchy) of full width at half maximum `w`: heavy tails.
    Lorentzian,
}

impl Profile {
    pub const ALL: [Profile; 4] = [
        Profile::AntiAliased,
        Profile::Box,
        Profile::Gaussian,
        Profile::Lorentzian,
    ];
    /// How far from the centre the profile is drawn, pixels.
    fn reach(self, w: f64) -> f64 {
        match self {
            Profile::AntiAliased | Profile::Box => w / 2.0 + 1.5,
            Profile::Gaussian => 3.0 * w / 2.3548 + 1.0,
            // 1/(1 + (2d/w)²) < 1/400 beyond 10 w.
            Profile::Lorentzian => 10.0 * w,
        }
    }
}

/// Add a segment from `a` to `b` (pixels) with cross-profile `profile`, full width `w` pixels,
/// and amplitude `amp(s)` (s ∈ [0, 1] from `a` to `b`) into `buf` (row-major, `width` wide).
pub fn draw_segment(
    buf: &mut [f32],
    width: u32,
    height: u32,
    a: Vector2<f64>,
    b: Vector2<f64>,
    profile: Profile,
    w: f64,
    amp: &dyn Fn(f64) -> f64,
) {
    let len = (b - a).norm();
    if len.is_nan() || len <= 1e-9 {
        return;
    }
    let dir = (b - a) / len;
    let n = Vector2::new(-dir.y, dir.x);
    let reach = profile.reach(w);
    let (x0, x1) = (a.x.min(b.x) - reach, a.x.max(b.x) + reach);
    let (y0, y1) = (a.y.min(b.y) - reach, a.y.max(b.y) + reach);
    let xs = x0.floor().max(0.0) as i64;
    let xe = (x1.ceil() as i64).min(i64::from(width) - 1);
    let ys = y0.floor().max(0.0) as i64;
    let ye = (y1.ceil() as i64).min(i64::from(height) - 1);
    if xs > xe || ys > ye {
        return;
    }
    let sigma = w / 2.3548;
    for y in ys..=ye {
        // Columns of this row within `reach` of the infinite line: solve |n·(p − a)| ≤ reach.
        let (mut cs, mut ce) = (xs, xe);
        if n.x.abs() > 1e-6 {
            let c0 = (n.dot(&a) - n.y * y as f64 - reach) / n.x;
            let c1 = (n.dot(&a) - n.y * y as f64 + reach) / n.x;
            cs = cs.max(c0.min(c1).floor() as i64);
            ce = ce.min(c0.max(c1).ceil() as i64);
        }
        for x in cs..=ce {
            let p = Vector2::new(x as f64, y as f64);
            let value = if profile == Profile::AntiAliased {
                let mut cover = 0.0;
                for sy in 0..4 {
                    for sx in 0..4 {
                        let q = p + Vector2::new(
                            (f64::from(sx) - 1.5) / 4.0,
                            (f64::from(sy) - 1.5) / 4.0,
                        );
                        let t = (q - a).dot(&dir);
                        if (0.0..=len).contains(&t) && (q - a).dot(&n).abs() <= w / 2.0 {
                            cover += 1.0 / 16.0;
                        }
                    }
                }
                if cover == 0.0 {
                    continue;
                }
                cover * amp(((p - a).dot(&dir) / len).clamp(0.0, 1.0))
            } else {
                let t = (p - a).dot(&dir);
                if !(0.0..=len).contains(&t) {
                    continue;
                }
                let d = (p - a).dot(&n);
                let shape = match profile {
                    Profile::Box => {
                        if d.abs() <= w / 2.0 {
                            1.0
                        } else {
                            0.0
                        }
                    }
                    Profile::Gaussian => (-d * d / (2.0 * sigma * sigma)).exp(),
                    _ => 1.0 / (1.0 + (2.0 * d / w).powi(2)),
                };
                if shape == 0.0 {
                    continue;
                }
                shape * amp(t / len)
            };
            buf[(y as usize) * width as usize + x as usize] += value as f32;
        }
    }
}

/// Image segment of a beam from arc length `s0` to `s1` (metres), clipped to the part in front
/// of the camera (z ≥ 5 cm). `None` when no part is.
pub fn beam_segment(
    cam: &Cam,
    pose: &Truth,
    laser: &Laser,
    s0: f64,
    s1: f64,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let p0 = pose.apply(&(laser.origin + laser.direction * s0));
    let p1 = pose.apply(&(laser.origin + laser.direction * s1));
    let zmin = 0.05;
    if p0.z < zmin && p1.z < zmin {
        return None;
    }
    let clip = |p: Vector3<f64>, q: Vector3<f64>| {
        if p.z >= zmin {
            p
        } else {
            p + (q - p) * ((zmin - p.z) / (q.z - p.z))
        }
    };
    let (p0, p1) = (clip(p0, p1), clip(p1, p0));
    Some((cam.project(&p0)?, cam.project(&p1)?))
}

/// Drawn family frame: the pattern's beams from their outlets out to `length` metres, uniform
/// brightness `level` (DN), black background, grey (R = G = B).
pub fn drawn_frame(
    cam: &Cam,
    pose: &Truth,
    lasers: &[Laser; 4],
    length: f64,
    profile: Profile,
    w: f64,
    level: f64,
) -> RgbImage {
    let mut buf = vec![0f32; (cam.width * cam.height) as usize];
    for l in lasers {
        if let Some((a, b)) = beam_segment(cam, pose, l, 0.0, length) {
            draw_segment(&mut buf, cam.width, cam.height, a, b, profile, w, &|_| {
                level
            });
        }
    }
    RgbImage::from_fn(cam.width, cam.height, |x, y| {
        let v = buf[(y * cam.width + x) as usize].clamp(0.0, 255.0).round() as u8;
        image::Rgb([v, v, v])
    })
}

/// This module's own sensor: Gaussian channel responses (peak, width nm), not shoal's
/// `SpectralResponse`. A real camera's curves differ from the estimator's default too.
pub fn sensor_rgb(wavelength_nm: f64) -> [f64; 3] {
    let g = |peak: f64, width: f64| (-((wavelength_nm - peak) / width).powi(2) / 2.0).exp();
    let rgb = [g(605.0, 40.0), g(535.0, 38.0), g(462.0, 30.0)];
    let m = rgb.iter().copied().fold(0.0, f64::max).max(1e-9);
    rgb.map(|c| c / m)
}

/// Standard normal draw (Box–Muller).
pub fn gauss(rng: &mut Xoshiro256PlusPlus) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// What a physical frame degrades by, on top of the common water and sensor model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Degradation {
    /// A dark hull disc (radius 70–140 mm, 2 cm in front of the beams' plane) over the pattern's
    /// centre: it hides the beams' roots and the virtual wing lights.
    Hull,
    /// Visible beam segments only 2–2.6 × the wing-light offset long.
    Short,
    /// Beams far brighter near their outlets, clipped at 255, with a bloom around each outlet.
    Saturation,
    /// JPEG at quality 50–95 (the `image` crate's encoder), decoded again.
    Jpeg,
    /// RGGB Bayer mosaic, bilinear demosaicking.
    Bayer,
    /// The camera turning at 10°/s about its y axis during a 10 ms exposure.
    MotionBlur,
    /// A strong veiling gradient and cos⁴ vignetting with an extra radial fall-off.
    Vignetting,
    /// A second pattern of a wavelength 25–40 nm off the target's.
    NearColour,
}

impl Degradation {
    pub const ALL: [Degradation; 8] = [
        Degradation::Hull,
        Degradation::Short,
        Degradation::Saturation,
        Degradation::Jpeg,
        Degradation::Bayer,
        Degradation::MotionBlur,
        Degradation::Vignetting,
        Degradation::NearColour,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Degradation::Hull => "hull",
            Degradation::Short => "short",
            Degradation::Saturation => "saturation",
            Degradation::Jpeg => "jpeg",
            Degradation::Bayer => "bayer",
            Degradation::MotionBlur => "motion_blur",
            Degradation::Vignetting => "vignetting",
            Degradation::NearColour => "near_colour",
        }
    }
}

/// One physical frame and what the test needs to judge the estimate.
pub struct PhysicalFrame {
    pub image: RgbImage,
    pub cam: Cam,
    pub truth: Truth,
    /// Peak SNR of each beam at the middle of its visible part (0 when not visible).
    pub beam_snr: [f64; 4],
}

/// The common model of a physical frame: the beam's side-scattered radiance falls as e^{−c s}
/// along it (Beer–Lambert; the camera-side path is common to the beam), a Gaussian cross-profile
/// of the beam's width at its range (1/e² radius 2 mm, blurred by 0.5–1.2 px of optics), a
/// veiling background, shot noise (variance `gain` × signal) and read noise.
pub fn physical_frame(index: usize, seed: u64, degradation: Degradation) -> PhysicalFrame {
    physical_frame_on(index, seed, degradation, None)
}

/// [`physical_frame`] on `camera` instead of the family's own (the poses are drawn the same way:
/// even frames at 3–6 m, odd ones at 8–14 m).
pub fn physical_frame_on(
    index: usize,
    seed: u64,
    degradation: Degradation,
    camera: Option<Cam>,
) -> PhysicalFrame {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ (index as u64).wrapping_mul(0x9E37));
    let wide = index.is_multiple_of(2);
    let cam = camera.unwrap_or(if wide { WIDE_CAM } else { NARROW_CAM });
    let range = if wide {
        rng.random_range(3.0..6.0)
    } else {
        rng.random_range(8.0..14.0)
    };
    let truth = random_pose(&mut rng, &cam, range, 55.0, 15.0, 12.0, 0.5);
    let theta = 30.0;
    let side = 0.11;
    let lasers = paper_lasers(side, theta);
    let offset = wing_offset(side, theta);
    let c = rng.random_range(0.15..0.3);
    let length = if degradation == Degradation::Short {
        offset * rng.random_range(2.0..2.6)
    } else {
        offset * rng.random_range(2.8..5.0)
    };
    // Per-beam lengths differ a little (the far end fades differently).
    let lengths: [f64; 4] = std::array::from_fn(|_| length * rng.random_range(0.85..1.15));
    let blur = rng.random_range(0.5..1.2);
    let veil: f64 = rng.random_range(6.0..16.0);
    let gain: f64 = 0.4;
    let read: f64 = 1.5;
    let peak = rng.random_range(40.0..140.0);
    let wavelength = 450.0;
    let near = if degradation == Degradation::NearColour {
        let d = rng.random_range(25.0..40.0);
        let colour = if rng.random::<bool>() {
            wavelength + d
        } else {
            wavelength - d
        };
        let other_range = range * rng.random_range(0.7..1.4);
        Some((
            colour,
            random_pose(&mut rng, &cam, other_range, 55.0, 15.0, 12.0, 0.7),
        ))
    } else {
        None
    };
    let hull_radius = rng.random_range(0.07..0.14);
    let jpeg_q = rng.random_range(50..=95u8);
    let sub_poses: Vec<Truth> = if degradation == Degradation::MotionBlur {
        // 10°/s for 10 ms: 0.1° from start to end of the exposure, truth at mid-exposure.
        let total = 0.1f64.to_radians();
        (0..12)
            .map(|k| truth.turned((f64::from(k) / 11.0 - 0.5) * total))
            .collect()
    } else {
        vec![truth]
    };
    let (w, h) = (cam.width, cam.height);
    let npx = (w * h) as usize;
    // Radiance of each pattern, DN (before colour).
    let mut target_rad = vec![0f32; npx];
    let mut other_rad = vec![0f32; npx];
    let sigma_beam = |z: f64| ((cam.f * 0.001 / z).powi(2) + blur * blur).sqrt();
    let mut beam_snr = [0.0; 4];
    let saturate = degradation == Degradation::Saturation;
    let noise_sigma = (read * read + gain * veil).sqrt();
    for (k, l) in lasers.iter().enumerate() {
        let s_end = lengths[k];
        let amp_of = move |s: f64| {
            let base = peak * (-c * s).exp();
            if saturate {
                // A bright core near the outlet: 8× at the root, falling within 12 cm.
                base * (1.0 + 7.0 * (-s / 0.12).exp())
            } else {
                base
            }
        };
        for sub in &sub_poses {
            let Some((a, b)) = beam_segment(&cam, sub, l, 0.0, s_end) else {
                continue;
            };
            let z = sub.apply(&(l.origin + l.direction * s_end * 0.5)).z;
            let sig = sigma_beam(z);
            let fwhm = sig * 2.3548;
            // Peak of a Gaussian ridge of fixed integrated radiance ∝ 1/σ; normalise so that
            // a 1 px-sigma beam peaks at `amp`.
            let scale = 1.0 / sig / sub_poses.len() as f64;
            draw_segment(&mut target_rad, w, h, a, b, Profile::Gaussian, fwhm, &|t| {
                amp_of(t * s_end) * scale
            });
        }
        // SNR at mid-beam (the hull and the image border are accounted for below).
        let mid = truth.apply(&(l.origin + l.direction * s_end * 0.5));
        if let Some(p) = cam.project(&mid)
            && p.x >= 0.0
            && p.y >= 0.0
            && p.x < f64::from(w)
            && p.y < f64::from(h)
        {
            let sig = sigma_beam(mid.z);
            beam_snr[k] = amp_of(s_end * 0.5) / sig / noise_sigma;
        }
    }
    if let Some((_, other)) = &near {
        for l in &lasers {
            let s_end = length;
            if let Some((a, b)) = beam_segment(&cam, other, l, 0.0, s_end) {
                let z = other.apply(&(l.origin + l.direction * s_end * 0.5)).z;
                let sig = sigma_beam(z);
                draw_segment(
                    &mut other_rad,
                    w,
                    h,
                    a,
                    b,
                    Profile::Gaussian,
                    sig * 2.3548,
                    &|t| peak * (-c * t * s_end).exp() / sig,
                );
            }
        }
    }
    // Hull disc: in a plane 2 cm in front of the pattern (towards the camera), radius r.
    let hull = (degradation == Degradation::Hull).then(|| {
        let normal = truth.r * Vector3::z();
        let toward = if normal.dot(&truth.t) > 0.0 {
            -normal
        } else {
            normal
        };
        (truth.t + toward * 0.02, normal)
    });
    let in_hull = |u: f64, v: f64| -> bool {
        let Some((centre, normal)) = hull else {
            return false;
        };
        let ray = cam.ray(u, v);
        let den = ray.dot(&normal);
        if den.abs() < 1e-9 {
            return false;
        }
        let s = centre.dot(&normal) / den;
        s > 0.0 && (ray * s - centre).norm() < hull_radius
    };
    if hull.is_some() {
        for (k, l) in lasers.iter().enumerate() {
            // A beam's SNR counts only its visible part: move the probe past the hull.
            let s_vis = (0..200)
                .map(|i| f64::from(i) / 200.0 * lengths[k])
                .find(|&s| {
                    let p = truth.apply(&(l.origin + l.direction * s));
                    cam.project(&p).is_some_and(|q| !in_hull(q.x, q.y))
                });
            if s_vis.is_none() {
                beam_snr[k] = 0.0;
            }
        }
    }
    let (gx, gy) = if degradation == Degradation::Vignetting {
        (rng.random_range(-0.8..0.8), rng.random_range(-0.8..0.8))
    } else {
        (rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2))
    };
    let vignette = |u: f64, v: f64| -> f64 {
        if degradation != Degradation::Vignetting {
            return 1.0;
        }
        let dx = (u - cam.cx()) / cam.f;
        let dy = (v - cam.cy()) / cam.f;
        let r2 = dx * dx + dy * dy;
        let cos2 = 1.0 / (1.0 + r2);
        let rn2 = ((u - cam.cx()) / cam.cx()).powi(2) + ((v - cam.cy()) / cam.cy()).powi(2);
        cos2 * cos2 * (1.0 - 0.25 * rn2).max(0.2)
    };
    let tc = sensor_rgb(wavelength);
    let oc = near.map_or([0.0; 3], |n| sensor_rgb(n.0));
    let veil_rgb = [0.35 * veil, 0.9 * veil, veil];
    // Bloom: a wide glow around each outlet of a saturated frame.
    let outlets: Vec<Vector2<f64>> = if saturate {
        lasers
            .iter()
            .filter_map(|l| cam.project(&truth.apply(&l.origin)))
            .collect()
    } else {
        Vec::new()
    };
    let bloom_r = rng.random_range(4.0..10.0);
    let bloom_amp = rng.random_range(80.0..200.0);
    let mut img = RgbImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let (u, v) = (f64::from(x), f64::from(y));
            let nx = (u - cam.cx()) / f64::from(w);
            let ny = (v - cam.cy()) / f64::from(h);
            let bg = (1.0 + gx * nx + gy * ny).max(0.05);
            let hidden = in_hull(u, v);
            let mut t = if hidden {
                0.0
            } else {
                f64::from(target_rad[i])
            };
            let o = if hidden { 0.0 } else { f64::from(other_rad[i]) };
            for op in &outlets {
                let d2 = (Vector2::new(u, v) - op).norm_squared();
                if d2 < 36.0 * bloom_r * bloom_r {
                    t += bloom_amp * (-d2 / (2.0 * bloom_r * bloom_r)).exp();
                }
            }
            let vig = vignette(u, v);
            let mut px = [0u8; 3];
            for ch in 0..3 {
                let back = veil_rgb[ch] * bg * if hidden { 0.6 } else { 1.0 };
                let signal = (back + t * tc[ch] + o * oc[ch]) * vig;
                let noisy =
                    signal + (gain * signal.max(0.0) + read * read).sqrt() * gauss(&mut rng);
                px[ch] = noisy.clamp(0.0, 255.0).round() as u8;
            }
            img.put_pixel(x, y, image::Rgb(px));
        }
    }
    let image = match degradation {
        Degradation::Jpeg => jpeg_roundtrip(&img, jpeg_q),
        Degradation::Bayer => bayer_roundtrip(&img),
        _ => img,
    };
    PhysicalFrame {
        image,
        cam,
        truth,
        beam_snr,
    }
}

/// Encode as JPEG at `quality` with the `image` crate and decode again.
pub fn jpeg_roundtrip(img: &RgbImage, quality: u8) -> RgbImage {
    let mut bytes = Vec::new();
    let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality);
    img.write_with_encoder(enc).unwrap();
    image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
        .unwrap()
        .to_rgb8()
}

/// Keep one channel per pixel in an RGGB mosaic and fill the others by bilinear interpolation of
/// the nearest samples of that channel (the classic demosaicking of cheap cameras).
pub fn bayer_roundtrip(img: &RgbImage) -> RgbImage {
    let (w, h) = img.dimensions();
    let chan = |x: u32, y: u32| -> usize {
        match (y % 2, x % 2) {
            (0, 0) => 0,
            (1, 1) => 2,
            _ => 1,
        }
    };
    let raw = |x: i64, y: i64| -> Option<(usize, f64)> {
        if x < 0 || y < 0 || x >= i64::from(w) || y >= i64::from(h) {
            return None;
        }
        let (x, y) = (x as u32, y as u32);
        let c = chan(x, y);
        Some((c, f64::from(img.get_pixel(x, y)[c])))
    };
    RgbImage::from_fn(w, h, |x, y| {
        let mut out = [0u8; 3];
        let own = chan(x, y);
        for (ch, o) in out.iter_mut().enumerate() {
            if ch == own {
                *o = img.get_pixel(x, y)[ch];
                continue;
            }
            let (mut s, mut n) = (0.0_f64, 0.0_f64);
            for dy in -1..=1i64 {
                for dx in -1..=1i64 {
                    if let Some((c, v)) = raw(i64::from(x) + dx, i64::from(y) + dy)
                        && c == ch
                    {
                        s += v;
                        n += 1.0;
                    }
                }
            }
            *o = (s / n.max(1.0)).round() as u8;
        }
        image::Rgb(out)
    })
}

/// The estimator's input for a frame drawn with `cam` and the paper's pattern at `theta_deg`.
pub fn target(cam: &Cam, theta_deg: f64) -> Target {
    // shoal's Intrinsics::centred puts the principal point at (w − 1)/2? Checked below against
    // this module's `Cam` by `check_target_agrees`, which says how they differ if they do.
    let intr = Intrinsics {
        width: cam.width,
        height: cam.height,
        fx: cam.f,
        fy: cam.f,
        cx: cam.cx(),
        cy: cam.cy(),
    };
    Target::new(
        Camera::pinhole(intr).unwrap(),
        PatternGeometry::paper(0.11, theta_deg.to_radians()).unwrap(),
        450.0,
    )
}

/// The target describes the camera and the pattern drawn here: the same pixel for a few points,
/// the same outlets and directions.
pub fn check_target_agrees(cam: &Cam, theta_deg: f64) {
    let t = target(cam, theta_deg);
    for p in [
        Vector3::new(0.1, -0.2, 3.0),
        Vector3::new(-1.0, 0.4, 9.0),
        Vector3::new(0.0, 0.0, 1.0),
    ] {
        let a = cam.project(&p).unwrap();
        let b = t.camera.project(&nalgebra::Point3::from(p)).unwrap();
        assert!(
            (a - b.coords).norm() < 1e-9,
            "projection differs: {a} vs {b}"
        );
    }
    for (mine, theirs) in paper_lasers(0.11, theta_deg).iter().zip(&t.pattern.lasers) {
        assert!((mine.origin - theirs.origin.coords).norm() < 1e-12);
        assert!((mine.direction - theirs.direction.into_inner()).norm() < 1e-12);
    }
}

/// Rotations of the paper's pattern onto itself (identity and half-turns about x, y, z): poses
/// that give the same image when the beams look alike.
fn symmetries() -> [Matrix3<f64>; 4] {
    [
        Matrix3::identity(),
        Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)),
        Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0)),
        Matrix3::from_diagonal(&Vector3::new(-1.0, -1.0, 1.0)),
    ]
}

/// The truth's symmetric twin nearest the estimate (the image cannot tell them apart).
pub fn nearest_twin(est: &Pose, truth: &Truth) -> Truth {
    let re = est.rotation.to_rotation_matrix().into_inner();
    symmetries()
        .iter()
        .map(|s| Truth {
            r: truth.r * s,
            t: truth.t,
        })
        .min_by(|a, b| angle(&re, &a.r).total_cmp(&angle(&re, &b.r)))
        .unwrap()
}

fn angle(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (((a.transpose() * b).trace() - 1.0) / 2.0)
        .clamp(-1.0, 1.0)
        .acos()
}

/// Errors of a full estimate: relative translation error and rotation error (rad), against the
/// nearest symmetric twin of the truth.
pub fn errors(est: &Pose, truth: &Truth) -> (f64, f64) {
    let tw = nearest_twin(est, truth);
    let t = est.translation.vector;
    let re = est.rotation.to_rotation_matrix().into_inner();
    ((t - tw.t).norm() / tw.t.norm(), angle(&re, &tw.r))
}

/// NEES of an estimate against the truth with its reported covariance (rotation vector of the
/// left increment, then translation): `(value, dof)`. Position-only estimates use the
/// translation block (3 dof). `None` without a covariance.
pub fn nees(est: &Estimate, truth: &Truth) -> Option<(f64, usize)> {
    let cov: Matrix6<f64> = est.covariance?;
    let pose = &est.camera_from_pattern;
    let tw = nearest_twin(pose, truth);
    let re = pose.rotation.to_rotation_matrix().into_inner();
    let dt = pose.translation.vector - tw.t;
    if est.partial.is_some() {
        let c = cov.fixed_view::<3, 3>(3, 3).into_owned();
        let v = (dt.transpose() * c.try_inverse()? * dt)[(0, 0)];
        return Some((v, 3));
    }
    let w = Rotation3::from_matrix_unchecked(re * tw.r.transpose()).scaled_axis();
    let e = Vector6::new(w.x, w.y, w.z, dt.x, dt.y, dt.z);
    let info = cov.try_inverse()?;
    Some(((e.transpose() * info * e)[(0, 0)], 6))
}
