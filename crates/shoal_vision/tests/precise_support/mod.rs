//! A small synthetic beam-image generator for the default mode's tests (not the physical
//! renderer of `shoal_optics`): each beam is splatted as a Gaussian ridge along its image, with a
//! brightness per unit image length ∝ P·e^{−c(s + r)}·HG(ψ)/(r·sin ψ) (Beer–Lambert along the beam
//! and back to the camera, Henyey–Greenstein side-scatter, a line source seen at range r and
//! angle ψ), auto-exposed so the brightest beam peaks near 80 % of full scale, on a veiling
//! background with a linear gradient, with Gaussian-approximated shot and read noise and 8-bit
//! quantisation. A dark hull disk can hide the beam roots; a second pattern of another
//! wavelength can be drawn as a distractor. The "paper style" drawing is the paper's: anti-aliased
//! lines 3 px wide on black, no noise.
#![allow(dead_code, clippy::unwrap_used)]

use image::RgbImage;
use nalgebra::{Point2, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use shoal_math::pattern::PatternGeometry;
use shoal_math::{Camera, Intrinsics, Pose, SpectralResponse};

/// One pattern in the scene.
#[derive(Debug, Clone)]
pub struct Lights {
    pub pattern: PatternGeometry,
    pub wavelength_nm: f64,
    pub powers: Vec<f64>,
    pub camera_from_pattern: Pose,
}

/// A scene to draw.
#[derive(Debug, Clone)]
pub struct Scene {
    pub camera: Camera,
    pub target: Lights,
    pub distractor: Option<Lights>,
    pub attenuation_per_m: f64,
    pub phase_g: f64,
    /// Beam 1/e² radius at the outlet, metres, and half-angle divergence, radians.
    pub beam_radius_m: f64,
    pub divergence_rad: f64,
    /// Extra Gaussian blur (defocus), pixels.
    pub blur_px: f64,
    /// Veiling background at the image centre, DN per channel, and its gradient across the image.
    pub veiling_dn: [f64; 3],
    pub gradient: [f64; 2],
    /// Read noise, DN; shot noise: variance = gain × signal.
    pub read_noise_dn: f64,
    pub gain: f64,
    /// Radius of a dark hull disk around the target's outlets, metres (0: none).
    pub hull_radius_m: f64,
    /// Peak of the brightest beam, DN above background.
    pub peak_dn: f64,
}

pub fn paper_camera() -> Camera {
    Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap()
}

/// Henyey–Greenstein phase function (unnormalised).
fn hg(g: f64, cos: f64) -> f64 {
    (1.0 - g * g) / (1.0 + g * g - 2.0 * g * cos).max(1e-9).powf(1.5)
}

/// A splat sample: image position, sigma (px), brightness per image px (arbitrary units).
struct Sample {
    p: Vector2<f64>,
    sigma: f64,
    /// Energy per image pixel of length, and the image length this sample stands for.
    density: f64,
    len_px: f64,
}

/// Samples along the visible part of each beam, 0.4 px apart in the image.
fn beam_samples(scene: &Scene, lights: &Lights, beam: usize) -> Vec<Sample> {
    let cam = &scene.camera;
    let laser = lights.pattern.lasers[beam].transformed(&lights.camera_from_pattern);
    let f = cam.intrinsics.fx;
    let mut out = Vec::new();
    let max_len = 4.0 / scene.attenuation_per_m.max(0.05);
    let mut s = 0.0;
    let mut guard = 0;
    while s < max_len && guard < 200_000 {
        guard += 1;
        let x = laser.at(s);
        if x.z < 0.05 {
            break;
        }
        let r = x.coords.norm();
        let view = -x.coords / r;
        let d = laser.direction.into_inner();
        let cos_scatter = d.dot(&view);
        let sin_psi = (1.0 - (d.dot(&(x.coords / r))).powi(2)).max(1e-4).sqrt();
        let Some(p) = cam.project(&x) else { break };
        // Image length per metre of beam.
        let dpx_ds = (f * sin_psi / r).max(1e-3);
        let ds = (0.4 / dpx_ds).min(0.05);
        let radius = scene.beam_radius_m + scene.divergence_rad * s;
        let sigma_beam = 0.5 * radius * f / r;
        let sigma = (sigma_beam * sigma_beam + scene.blur_px * scene.blur_px + 0.16).sqrt();
        let power = lights.powers[beam]
            * (-scene.attenuation_per_m * (s + r)).exp()
            * hg(scene.phase_g, cos_scatter)
            / (r * sin_psi);
        // Energy per image px length is `power`; a splat covers ds·dpx_ds px of it.
        let margin = 4.0 * sigma + 2.0;
        let inside = p.x > -margin
            && p.y > -margin
            && p.x < f64::from(cam.width()) + margin
            && p.y < f64::from(cam.height()) + margin;
        if inside {
            out.push(Sample {
                p: Vector2::new(p.x, p.y),
                sigma,
                density: power,
                len_px: ds * dpx_ds,
            });
        }
        s += ds;
    }
    out
}

/// Per-beam peak DN (before noise) along the visible part — returned by [`render`] for SNR.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub image: RgbImage,
    /// Per target beam: median of the ridge peak (DN, matched channel) over its visible length
    /// up to 1.5× the farthest real wing light, divided by the noise sigma there.
    pub beam_snr: Vec<f64>,
}

fn normal_table(rng: &mut Xoshiro256PlusPlus) -> Vec<f32> {
    (0..65_536)
        .map(|_| {
            let u1: f64 = rng.random::<f64>().max(1e-12);
            let u2: f64 = rng.random::<f64>();
            ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
        })
        .collect()
}

/// Draw the scene.
pub fn render(scene: &Scene, seed: u64) -> Rendered {
    let (w, h) = (
        scene.camera.width() as usize,
        scene.camera.height() as usize,
    );
    let resp = SpectralResponse::default();
    let mut lights = vec![(&scene.target, true)];
    if let Some(d) = &scene.distractor {
        lights.push((d, false));
    }
    // Accumulate beam signal per channel in a float buffer.
    let mut sig = vec![[0f32; 3]; w * h];
    let mut beams: Vec<(Vec<Sample>, [f64; 3], bool)> = Vec::new();
    for (l, is_target) in &lights {
        let rgb = resp.rgb(l.wavelength_nm);
        for b in 0..l.pattern.lasers.len() {
            beams.push((beam_samples(scene, l, b), rgb, *is_target));
        }
    }
    // Exposure: peak of the brightest beam's ridge (value per px / (√(2π) σ)).
    let peak_of = |s: &Sample| s.density / ((std::f64::consts::TAU).sqrt() * s.sigma);
    let max_peak = beams
        .iter()
        .filter(|b| b.2)
        .flat_map(|b| b.0.iter().map(peak_of))
        .fold(0.0, f64::max)
        .max(1e-300);
    let scale = scene.peak_dn / max_peak;
    for (samples, rgb, _) in &beams {
        let rgbmax = rgb.iter().copied().fold(0.0, f64::max).max(1e-12);
        for s in samples {
            let amp = s.density * s.len_px * scale / (std::f64::consts::TAU * s.sigma * s.sigma);
            let rad = (3.5 * s.sigma).ceil() as i64;
            let (cx, cy) = (s.p.x.round() as i64, s.p.y.round() as i64);
            let inv = -0.5 / (s.sigma * s.sigma);
            for y in (cy - rad).max(0)..=(cy + rad).min(h as i64 - 1) {
                for x in (cx - rad).max(0)..=(cx + rad).min(w as i64 - 1) {
                    let dx = x as f64 - s.p.x;
                    let dy = y as f64 - s.p.y;
                    let v = amp * ((dx * dx + dy * dy) * inv).exp();
                    let cell = &mut sig[y as usize * w + x as usize];
                    for c in 0..3 {
                        cell[c] += (v * rgb[c] / rgbmax) as f32;
                    }
                }
            }
        }
    }
    // Hull disk (dark grey) over the target's outlets.
    let hull = if scene.hull_radius_m > 0.0 {
        let c = scene.target.camera_from_pattern * Point3::origin();
        scene.camera.project(&c).map(|p| {
            let r_px = scene.hull_radius_m * scene.camera.intrinsics.fx / c.z;
            (p, r_px)
        })
    } else {
        None
    };
    // SNR of each target beam.
    let wl = scene
        .target
        .pattern
        .wing_lights(shoal_math::pattern::CrossingTolerance::default());
    let reach = wl
        .iter()
        .filter(|w| w.kind == shoal_math::WingLightKind::Real)
        .map(|w| w.arc_lengths.0.max(w.arc_lengths.1))
        .fold(0.3, f64::max)
        * 1.5;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let table = normal_table(&mut rng);
    let bg_at = |x: usize, y: usize, c: usize| {
        let gx = (x as f64 / w as f64 - 0.5) * scene.gradient[0];
        let gy = (y as f64 / h as f64 - 0.5) * scene.gradient[1];
        scene.veiling_dn[c] * (1.0 + gx + gy)
    };
    let mut beam_snr = Vec::new();
    for b in 0..scene.target.pattern.lasers.len() {
        let laser = scene.target.pattern.lasers[b].transformed(&scene.target.camera_from_pattern);
        let mut snrs = Vec::new();
        let mut s = 0.0;
        while s <= reach {
            if let Some(p) = scene.camera.project(&laser.at(s))
                && scene.camera.contains(p)
                && !hull.is_some_and(|(c, r)| (p - c).norm() < r)
            {
                let (x, y) = (p.x.round() as usize, p.y.round() as usize);
                let v = sig[y * w + x];
                let vmax = v.iter().copied().fold(0.0, f32::max) as f64;
                let bg = bg_at(x, y, 2).max(bg_at(x, y, 1));
                let sigma = (scene.read_noise_dn.powi(2) + scene.gain * (vmax + bg)).sqrt();
                snrs.push(vmax / sigma);
            }
            s += reach / 200.0;
        }
        snrs.sort_by(f64::total_cmp);
        beam_snr.push(snrs.get(snrs.len() / 2).copied().unwrap_or(0.0));
    }
    let mut image = RgbImage::new(w as u32, h as u32);
    let raw: &mut [u8] = &mut image;
    let mut bits = 0u64;
    let mut left = 0;
    for y in 0..h {
        for x in 0..w {
            let in_hull = hull.is_some_and(|(c, r)| {
                let dx = x as f64 - c.x;
                let dy = y as f64 - c.y;
                dx * dx + dy * dy < r * r
            });
            for c in 0..3 {
                let mean = if in_hull {
                    0.4 * bg_at(x, y, c)
                } else {
                    bg_at(x, y, c) + f64::from(sig[y * w + x][c])
                };
                if left == 0 {
                    bits = rng.random::<u64>();
                    left = 4;
                }
                let z = table[(bits & 0xffff) as usize];
                bits >>= 16;
                left -= 1;
                let sd = (scene.read_noise_dn.powi(2) + scene.gain * mean.max(0.0)).sqrt();
                let v = mean + f64::from(z) * sd;
                raw[(y * w + x) * 3 + c] = v.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    Rendered { image, beam_snr }
}

/// The paper's drawing: each beam an anti-aliased 3 px line from its outlet to `length_m`
/// along it, full white in the target's colour channels, on black.
pub fn paper_style(camera: &Camera, lights: &Lights, length_m: f64) -> RgbImage {
    let (w, h) = (camera.width() as i64, camera.height() as i64);
    let mut img = RgbImage::new(w as u32, h as u32);
    let resp = SpectralResponse::default();
    let rgb = resp.rgb(lights.wavelength_nm);
    let m = rgb.iter().copied().fold(0.0, f64::max);
    let colour = rgb.map(|c| c / m);
    let mut cover = vec![0f32; (w * h) as usize];
    for laser in &lights.pattern.lasers {
        let l = laser.transformed(&lights.camera_from_pattern);
        let (Some(a), Some(b)) = (camera.project(&l.at(0.0)), camera.project(&l.at(length_m)))
        else {
            continue;
        };
        let a = Vector2::new(a.x, a.y);
        let b = Vector2::new(b.x, b.y);
        let d = b - a;
        let len = d.norm();
        let u = d / len;
        let n = Vector2::new(-u.y, u.x);
        let (x0, x1) = (
            a.x.min(b.x).floor() as i64 - 3,
            a.x.max(b.x).ceil() as i64 + 3,
        );
        let (y0, y1) = (
            a.y.min(b.y).floor() as i64 - 3,
            a.y.max(b.y).ceil() as i64 + 3,
        );
        for y in y0.max(0)..=y1.min(h - 1) {
            for x in x0.max(0)..=x1.min(w - 1) {
                let p = Vector2::new(x as f64, y as f64) - a;
                let t = p.dot(&u);
                let dist = p.dot(&n).abs();
                // Coverage of the pixel by a 3-px-wide band (box-filtered), clipped at the ends.
                let across = (2.0 - dist).clamp(0.0, 1.0);
                let along = (t + 0.5).clamp(0.0, 1.0) * (len - t + 0.5).clamp(0.0, 1.0);
                let c = (across * along) as f32;
                let cell = &mut cover[(y * w + x) as usize];
                *cell = cell.max(c);
            }
        }
    }
    for (i, px) in img.pixels_mut().enumerate() {
        let c = f64::from(cover[i]);
        *px = image::Rgb(colour.map(|k| (255.0 * k * c).round() as u8));
    }
    img
}

/// The paper pattern (110 mm square, θ between crossing beams) at a pose.
pub fn paper_lights(theta_deg: f64, pose: Pose, wavelength_nm: f64) -> Lights {
    Lights {
        pattern: PatternGeometry::paper(0.110, theta_deg.to_radians()).unwrap(),
        wavelength_nm,
        powers: vec![1.0; 4],
        camera_from_pattern: pose,
    }
}

/// `camera_from_pattern` for the paper's sweeps: the pattern at range R on the optical axis,
/// yawed by β about its own y axis (vertical), facing the camera.
pub fn paper_pose(range_m: f64, yaw_deg: f64) -> Pose {
    Pose::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, range_m),
        nalgebra::UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw_deg.to_radians()),
    )
}

/// Errors of an estimate: relative translation error (fraction) and rotation error (rad).
pub fn errors(est: &Pose, truth: &Pose) -> (f64, f64) {
    (
        shoal_math::pose::relative_translation_error(est, truth),
        est.rotation.angle_to(&truth.rotation),
    )
}

/// How far [`random_pose`] spreads a pattern's pose: attitude half-ranges about the camera's
/// axes (yaw about y, then pitch about x, then roll about z), degrees, and where its origin may
/// project, as a range of fractions of the image's width and height.
#[derive(Debug, Clone, Copy)]
pub struct PoseSpread {
    pub yaw_deg: f64,
    pub pitch_deg: f64,
    pub roll_deg: f64,
    pub centre: (f64, f64),
}

/// A pattern pose `range` metres out along a random ray of `camera`, drawn from `spread`.
pub fn random_pose(
    rng: &mut Xoshiro256PlusPlus,
    camera: &Camera,
    range: f64,
    spread: &PoseSpread,
) -> Pose {
    let yaw = rng
        .random_range(-spread.yaw_deg..spread.yaw_deg)
        .to_radians();
    let pitch = rng
        .random_range(-spread.pitch_deg..spread.pitch_deg)
        .to_radians();
    let roll = rng
        .random_range(-spread.roll_deg..spread.roll_deg)
        .to_radians();
    let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), pitch)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
    let (lo, hi) = spread.centre;
    let u = rng.random_range(lo..hi) * f64::from(camera.width());
    let v = rng.random_range(lo..hi) * f64::from(camera.height());
    let ray = camera.backproject(Point2::new(u, v)).unwrap();
    Pose::from_parts(Translation3::from(ray.into_inner() * range), q)
}
