//! The CPU renderer of camera views: the single-scattered radiance of every laser beam in view
//! (the single-scattering model of docs/frame-file.md's `[water]`), the veiling light, and
//! occluding hulls; then the sensor.
//!
//! For a pixel whose line of sight is `x(l) = l v` (unit `v`, camera frame) and a Gaussian beam
//! `o + s b` of power `P0`, per-axis width `σ(s)`, in water of attenuation `c`, scattering `b_λ`
//! and phase function `p`, the single-scattering radiance is
//!
//! `L = b_λ p(ψ) P0 ∫ G₂(ρ(l); σ) e^(−c (s(l) + l)) dl`,  `cos ψ = −b·v`,
//!
//! light that travelled `s` along the beam, scattered at angle ψ toward the camera and attenuated
//! over `l` on the way back. With the closest approach of the two lines at `(l0, s0)`, distance
//! `δ`, and `sin α = |b × v|`: `ρ² = δ² + u² sin²α`, `s = s0 + u cos α`, `u = l − l0`, so the
//! integral has the closed form `g₁(δ; σ_e) ∫ g₁(u sin α; σ) e^(−c(s0+l0) − c(1+cos α)u) du`
//! ([`special::gauss_exp_integral`]) over the `u` where `0 ≤ s ≤ s_end`, `l ≥ l_near` (the camera
//! plane: nothing behind it contributes) and `l` short of the first hull. It holds from a beam
//! crossing the view at right angles (`∫ → 1/sin α`) to one seen exactly end-on (a pure exponential
//! along the beam). The pixel footprint (a box of `l/f` at range `l`, variance `l²/(12 f²)`) and the
//! Gaussian defocus PSF are folded into the across-beam width, `σ_e² = σ² + (l/f)²(1/12 + σ_b²)`:
//! convolving a line's Gaussian profile with them is exact for a straight beam.
//!
//! Hulls (`crate::hull`) end the lines of sight that hit them (sharp, for the beams behind) and
//! add their own image — hull radiance minus open water — blurred by the same PSF over the hull's
//! pixel rectangle only.
//!
//! Cost scales with the pixels near beams: each beam is clipped to the view frustum (widened by
//! its band) and to the length where `e^(−c s)` falls below `min_relative_power`, projected, and a
//! band of `band_sigmas · σ_e` pixels around it is rasterised row by row; only those pixels (and
//! hull pixels) are evaluated. All other pixels are background, `L∞(row)`. Rows are independent
//! and rendered in parallel with rayon; results do not depend on the thread count.

pub mod halo;
pub mod halo_table;
pub mod special;

use image::RgbImage;
use nalgebra::{Point2, Point3, Vector3};
use rayon::prelude::*;
use shoal_math::{Camera, Pose};

use crate::hull::HullSilhouette;
use crate::laser::Pattern;
pub use crate::rows::Roi;
use crate::rows::Row;
use crate::sensor::{self, SensorParams};
use crate::water::{Water, henyey_greenstein};

/// Everything in view: the water, the patterns with `camera_from_pattern`, the hulls with
/// `camera_from_hull`.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub water: Water,
    pub patterns: Vec<(Pattern, Pose)>,
    pub hulls: Vec<(HullSilhouette, Pose)>,
}

/// Numerical controls of the renderer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Beams are followed until `e^(−c s)` falls below this.
    pub min_relative_power: f64,
    /// Hard limit on the followed beam length, m.
    pub max_beam_length_m: f64,
    /// Half-width of the rasterised band, in across-beam standard deviations `σ_e`.
    pub band_sigmas: f64,
    /// Nearest range that contributes (the camera's entrance window), m.
    pub near_m: f64,
    /// Multiple scattering ([`halo`]): the widest halo band around a beam, pixels each side.
    pub max_halo_px: f64,
    /// Halo band half-width in characteristic halo widths (before the cap).
    pub halo_band_widths: f64,
    /// Highest order of scattering summed in the halo.
    pub max_scattering_orders: u32,
    /// Tabulate each beam's halo ([`halo_table`]) instead of evaluating it at every pixel;
    /// `None` evaluates it exactly everywhere (slow; for checking the table).
    pub halo_table: Option<halo_table::HaloTableSpacing>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            min_relative_power: 1e-4,
            max_beam_length_m: 1000.0,
            band_sigmas: 5.0,
            near_m: 1e-3,
            max_halo_px: 160.0,
            halo_band_widths: 6.0,
            max_scattering_orders: 200,
            halo_table: Some(halo_table::HaloTableSpacing::default()),
        }
    }
}

/// A dense image of expected channel radiance, W m⁻² sr⁻¹ weighted by the sensor's R, G, B
/// spectral response (no vignetting, exposure or noise).
#[derive(Debug, Clone, PartialEq)]
pub struct RadianceImage {
    pub width: u32,
    pub height: u32,
    /// Row-major `[R, G, B]`.
    pub data: Vec<[f64; 3]>,
}

impl RadianceImage {
    #[must_use]
    pub fn get(&self, x: u32, y: u32) -> [f64; 3] {
        self.data[(y * self.width + x) as usize]
    }

    /// Sum of the three channels at a pixel.
    #[must_use]
    pub fn total(&self, x: u32, y: u32) -> f64 {
        self.get(x, y).iter().sum()
    }
}

/// One beam ready for rendering, in the camera frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PreparedBeam {
    origin: Vector3<f64>,
    dir: Vector3<f64>,
    s_end: f64,
    power_w: f64,
    c: f64,
    b: f64,
    g: f64,
    rgb: [f64; 3],
    w0: f64,
    half_div: f64,
    /// Small-angle Cauchy width of the phase function, rad ([`halo::hg_small_angle_width`]).
    theta0: f64,
    /// Whether this beam carries the multiple-scattering halo.
    ms: bool,
}

impl PreparedBeam {
    fn sigma(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, self.s_end);
        0.5 * (self.w0 * self.w0 + (s * self.half_div).powi(2)).sqrt()
    }
}

/// A hull ready for rendering.
#[derive(Debug, Clone, Copy)]
struct PreparedHull {
    hull: HullSilhouette,
    hull_from_camera: Pose,
    /// The camera centre in the hull frame, and the rotation `hull_from_camera` as a matrix.
    camera_in_hull: Point3<f64>,
    rotation: nalgebra::Matrix3<f64>,
    centre: Vector3<f64>,
}

/// Per-frame constants shared by all rows.
struct Context<'a> {
    camera: &'a Camera,
    roi: Roi,
    opts: RenderOptions,
    beams: Vec<PreparedBeam>,
    /// `[beam][roi row]` → inclusive column interval (absolute), empty when `lo > hi`.
    beam_rows: Vec<Vec<(i32, i32)>>,
    /// `[beam][roi row]` → the halo band's column interval (empty vectors without multiple
    /// scattering).
    halo_rows: Vec<Vec<(i32, i32)>>,
    /// `[beam]` → its tabulated halo, when it has one.
    halo_tables: Vec<Option<halo_table::HaloTable>>,
    /// `[beam]` → whether the row-wise pass ([`Context::add_tabulated_halos`]) adds its halo
    /// outside the core band and the hulls' rectangles: it has a table and the camera no
    /// distortion (the pass reads the columns' normalised x).
    halo_rowwise: Vec<bool>,
    hulls: Vec<PreparedHull>,
    /// `[hull]` → absolute pixel rectangle `(x0, y0, x1, y1)` inclusive (within the image).
    hull_rects: Vec<(i32, i32, i32, i32)>,
    /// `[hull]` → the hull's blurred image over its rectangle widened by the PSF.
    hull_layers: Vec<HullLayer>,
    inv_f: f64,
    blur2: f64,
    /// Normalised x of each ROI column (used when the camera has no distortion).
    col_xn: Vec<f64>,
    veil_rgb: [f64; 3],
    veil_c: f64,
}

/// What a hull changes in the image — its radiance minus the open water's — over a pixel
/// rectangle, blurred by the defocus PSF (its outline is then as soft as the beams).
#[derive(Debug, Clone)]
struct HullLayer {
    /// Absolute inclusive rectangle `(x0, y0, x1, y1)`; empty when `x0 > x1`.
    rect: (i32, i32, i32, i32),
    delta: Vec<[f64; 3]>,
}

impl HullLayer {
    fn at(&self, x: i32, y: i32) -> Option<[f64; 3]> {
        let (x0, y0, x1, y1) = self.rect;
        if x < x0 || x > x1 || y < y0 || y > y1 {
            return None;
        }
        let w = (x1 - x0 + 1) as usize;
        Some(self.delta[(y - y0) as usize * w + (x - x0) as usize])
    }
}

impl<'a> Context<'a> {
    fn new(
        scene: &Scene,
        camera: &'a Camera,
        sensor: &SensorParams,
        opts: RenderOptions,
        roi: Roi,
    ) -> Self {
        let k = camera.intrinsics;
        let inv_f = 1.0 / (k.fx * k.fy).sqrt();
        let blur2 = sensor.defocus_sigma_px * sensor.defocus_sigma_px;
        let mut beams = Vec::new();
        for (pattern, camera_from_pattern) in &scene.patterns {
            let coeff = scene.water.coefficients(pattern.wavelength_nm);
            let c = coeff.attenuation_per_m;
            let s_end = if c > 0.0 {
                (-opts.min_relative_power.ln() / c).min(opts.max_beam_length_m)
            } else {
                opts.max_beam_length_m
            };
            let rgb = sensor.response.rgb(pattern.wavelength_nm);
            for laser in pattern.lasers() {
                let l = laser.transformed(camera_from_pattern);
                beams.push(PreparedBeam {
                    origin: l.ray.origin.coords,
                    dir: l.ray.direction.into_inner(),
                    s_end,
                    power_w: l.power_w,
                    c,
                    b: coeff.scattering_per_m,
                    g: scene.water.phase_g,
                    rgb,
                    w0: l.waist_radius_m,
                    half_div: 0.5e-3 * l.divergence_mrad,
                    theta0: halo::hg_small_angle_width(scene.water.phase_g),
                    ms: scene.water.multiple_scattering,
                });
            }
        }
        let hulls: Vec<PreparedHull> = scene
            .hulls
            .iter()
            .map(|(hull, camera_from_hull)| {
                let hull_from_camera = camera_from_hull.inverse();
                PreparedHull {
                    hull: *hull,
                    hull_from_camera,
                    camera_in_hull: hull_from_camera * Point3::origin(),
                    rotation: hull_from_camera.rotation.to_rotation_matrix().into_inner(),
                    centre: camera_from_hull.translation.vector,
                }
            })
            .collect();
        let veil = scene.water.veiling;
        let veil_rgb = sensor.response.rgb(veil.wavelength_nm);
        let veil_c = scene
            .water
            .coefficients(veil.wavelength_nm)
            .attenuation_per_m;
        let mut ctx = Self {
            camera,
            roi,
            opts,
            beams,
            beam_rows: Vec::new(),
            halo_rows: Vec::new(),
            halo_tables: Vec::new(),
            halo_rowwise: Vec::new(),
            hulls,
            hull_rects: Vec::new(),
            hull_layers: Vec::new(),
            inv_f,
            blur2,
            col_xn: (roi.x0..roi.x0 + roi.width)
                .map(|x| (f64::from(x) - k.cx) / k.fx)
                .collect(),
            veil_rgb,
            veil_c,
        };
        ctx.beam_rows = (0..ctx.beams.len()).map(|i| ctx.rasterise(i)).collect();
        ctx.halo_rows = (0..ctx.beams.len())
            .map(|i| {
                if ctx.beams[i].ms {
                    ctx.rasterise_halo(i)
                } else {
                    Vec::new()
                }
            })
            .collect();
        ctx.halo_tables = (0..ctx.beams.len()).map(|i| ctx.halo_table(i)).collect();
        let undistorted = camera.distortion.is_none();
        ctx.halo_rowwise = ctx
            .halo_tables
            .iter()
            .map(|t| undistorted && t.is_some())
            .collect();
        ctx.hull_rects = ctx.hulls.iter().map(|h| ctx.hull_rect(h)).collect();
        ctx.hull_layers = (0..ctx.hulls.len())
            .map(|k| ctx.hull_layer(&scene.water, k, sensor.defocus_sigma_px))
            .collect();
        ctx
    }

    /// The blurred image of hull `k` (see [`HullLayer`]). Computed over the image, not the ROI,
    /// so that a region of interest sees the same blurred outline.
    fn hull_layer(&self, water: &Water, k: usize, sigma_b: f64) -> HullLayer {
        let r = if sigma_b > 0.0 {
            (3.0 * sigma_b).ceil() as i32
        } else {
            0
        };
        let (w, h) = (self.camera.width() as i32, self.camera.height() as i32);
        let s = self.hull_rects[k];
        if s.0 > s.2 || s.1 > s.3 {
            return HullLayer {
                rect: (1, 1, 0, 0),
                delta: Vec::new(),
            };
        }
        let rect = (
            (s.0 - r).max(0),
            (s.1 - r).max(0),
            (s.2 + r).min(w - 1),
            (s.3 + r).min(h - 1),
        );
        let lw = (rect.2 - rect.0 + 1) as usize;
        let lh = (rect.3 - rect.1 + 1) as usize;
        let mut delta: Vec<[f64; 3]> = (rect.1..=rect.3)
            .into_par_iter()
            .flat_map_iter(|y| {
                let bg = self.background(water, y as u32);
                (rect.0..=rect.2).map(move |x| {
                    let Some(v) = self.ray(x as u32, y as u32) else {
                        return [0.0; 3];
                    };
                    match self.hull_hit(&v, x, y) {
                        Some((t, albedo, idx)) if idx == k => {
                            let tr = (-self.veil_c * t).exp();
                            let l = water.veiling.radiance_along(v.y) * (albedo * tr + (1.0 - tr));
                            [0, 1, 2].map(|c| self.veil_rgb[c] * l - bg[c])
                        }
                        _ => [0.0; 3],
                    }
                })
            })
            .collect();
        if r > 0 {
            let kernel: Vec<f64> = (-r..=r)
                .map(|i| (-0.5 * (f64::from(i) / sigma_b).powi(2)).exp())
                .collect();
            let norm: f64 = kernel.iter().sum();
            let kernel: Vec<f64> = kernel.iter().map(|v| v / norm).collect();
            let ru = r as usize;
            let mut tmp = vec![[0.0; 3]; lw * lh];
            for y in 0..lh {
                for x in 0..lw {
                    let mut acc = [0.0; 3];
                    for (t, kv) in kernel.iter().enumerate() {
                        let xx = x + t;
                        if xx >= ru && xx - ru < lw {
                            let p = delta[y * lw + xx - ru];
                            for c in 0..3 {
                                acc[c] += kv * p[c];
                            }
                        }
                    }
                    tmp[y * lw + x] = acc;
                }
            }
            for y in 0..lh {
                for x in 0..lw {
                    let mut acc = [0.0; 3];
                    for (t, kv) in kernel.iter().enumerate() {
                        let yy = y + t;
                        if yy >= ru && yy - ru < lh {
                            let p = tmp[(yy - ru) * lw + x];
                            for c in 0..3 {
                                acc[c] += kv * p[c];
                            }
                        }
                    }
                    delta[y * lw + x] = acc;
                }
            }
        }
        HullLayer { rect, delta }
    }

    /// Normalised-coordinate bounds of the ROI, padded.
    fn normalised_bounds(&self) -> (f64, f64, f64, f64) {
        let r = self.roi;
        let (x0, y0) = (f64::from(r.x0) - 0.5, f64::from(r.y0) - 0.5);
        let (x1, y1) = (x0 + f64::from(r.width), y0 + f64::from(r.height));
        let mut b = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        let n = 16;
        for i in 0..=n {
            let t = f64::from(i) / f64::from(n);
            for p in [
                Point2::new(x0 + t * (x1 - x0), y0),
                Point2::new(x0 + t * (x1 - x0), y1),
                Point2::new(x0, y0 + t * (y1 - y0)),
                Point2::new(x1, y0 + t * (y1 - y0)),
            ] {
                if let Some(q) = self.camera.pixel_to_normalized(p) {
                    b.0 = b.0.min(q.x);
                    b.1 = b.1.max(q.x);
                    b.2 = b.2.min(q.y);
                    b.3 = b.3.max(q.y);
                }
            }
        }
        if !b.0.is_finite() {
            return (-1e3, 1e3, -1e3, 1e3);
        }
        let pad = 0.02 * (b.1 - b.0).max(b.3 - b.2);
        (b.0 - pad, b.1 + pad, b.2 - pad, b.3 + pad)
    }

    /// Half-width of the band in pixels at arc length `s`, depth `z`.
    fn band_px(&self, beam: &PreparedBeam, s: f64, z: f64) -> f64 {
        let sigma_px = beam.sigma(s) / (z.max(self.opts.near_m) * self.inv_f);
        let se = (sigma_px * sigma_px + 1.0 / 12.0 + self.blur2).sqrt();
        1.1 * self.opts.band_sigmas * se + 2.0
    }

    /// The band of rows and columns where beam `i` contributes, per ROI row.
    fn rasterise(&self, i: usize) -> Vec<(i32, i32)> {
        let beam = &self.beams[i];
        let pad_n =
            (1.1 * self.opts.band_sigmas * (1.0 / 12.0 + self.blur2).sqrt() + 2.0) * self.inv_f;
        let m_world = 1.1 * self.opts.band_sigmas * beam.sigma(beam.s_end);
        self.rasterise_band(i, pad_n, m_world, &|beam, s, z| self.band_px(beam, s, z))
    }

    /// Beam `i`'s tabulated halo over the arc its band can reach in the ROI.
    fn halo_table(&self, i: usize) -> Option<halo_table::HaloTable> {
        let beam = &self.beams[i];
        let spacing = self.opts.halo_table?;
        if !beam.ms || beam.power_w <= 0.0 || beam.b <= 0.0 {
            return None;
        }
        let pad_n = self.opts.max_halo_px * self.inv_f;
        let arc = self.clip_arc(beam, pad_n, 0.0, -beam.s_end)?;
        halo_table::HaloTable::build(beam, self.inv_f, self.blur2, &self.opts, spacing, arc)
    }

    /// The band where beam `i`'s multiple-scattering halo is evaluated, per ROI row.
    fn rasterise_halo(&self, i: usize) -> Vec<(i32, i32)> {
        let pad_n = self.opts.max_halo_px * self.inv_f;
        self.rasterise_band(i, pad_n, 0.0, &|beam, s, z| {
            halo::halo_band_px(beam, s, z, self.inv_f, &self.opts)
        })
    }

    /// The arc `s ∈ [s_from, s_end]` of a beam clipped to the ROI's frustum widened by `pad_n`
    /// (normalised) plus `m_world` (m) and to the near plane (Liang–Barsky); `None` when nothing
    /// is left.
    fn clip_arc(
        &self,
        beam: &PreparedBeam,
        pad_n: f64,
        m_world: f64,
        s_from: f64,
    ) -> Option<(f64, f64)> {
        let (xl, xh, yl, yh) = self.normalised_bounds();
        let (o, d) = (beam.origin, beam.dir);
        let mut lo = s_from;
        let mut hi = beam.s_end;
        // Each constraint: n·p − offset ≤ 0 with p = o + s d.
        let planes = [
            (Vector3::new(0.0, 0.0, -1.0), -self.opts.near_m),
            (
                Vector3::new(1.0, 0.0, -(xh + pad_n)),
                m_world * (1.0 + xh * xh).sqrt(),
            ),
            (
                Vector3::new(-1.0, 0.0, xl - pad_n),
                m_world * (1.0 + xl * xl).sqrt(),
            ),
            (
                Vector3::new(0.0, 1.0, -(yh + pad_n)),
                m_world * (1.0 + yh * yh).sqrt(),
            ),
            (
                Vector3::new(0.0, -1.0, yl - pad_n),
                m_world * (1.0 + yl * yl).sqrt(),
            ),
        ];
        for (n, offset) in planes {
            let f0 = n.dot(&o) - offset;
            let fd = n.dot(&d);
            if fd.abs() < 1e-15 {
                if f0 > 0.0 {
                    return None;
                }
                continue;
            }
            let t = -f0 / fd;
            if fd > 0.0 {
                hi = hi.min(t);
            } else {
                lo = lo.max(t);
            }
            if lo >= hi {
                return None;
            }
        }
        Some((lo, hi))
    }

    /// The band of half-width `band(beam, s, z)` pixels around beam `i`, its arc clipped to the
    /// frustum widened by `pad_n` (normalised) plus `m_world` (m).
    fn rasterise_band(
        &self,
        i: usize,
        pad_n: f64,
        m_world: f64,
        band: &dyn Fn(&PreparedBeam, f64, f64) -> f64,
    ) -> Vec<(i32, i32)> {
        let roi = self.roi;
        let mut rows = vec![(i32::MAX, i32::MIN); roi.height as usize];
        let beam = &self.beams[i];
        if beam.power_w <= 0.0 || beam.b <= 0.0 {
            return rows;
        }
        let Some((lo, hi)) = self.clip_arc(beam, pad_n, m_world, 0.0) else {
            return rows;
        };
        let (o, d) = (beam.origin, beam.dir);
        let pa = o + d * lo;
        let pb = o + d * hi;
        let (Some(qa), Some(qb)) = (
            self.camera.project(&Point3::from(pa)),
            self.camera.project(&Point3::from(pb)),
        ) else {
            return rows;
        };
        let len = (qa - qb).norm();
        let n = ((len / 48.0).ceil() as usize).clamp(1, 4096);
        let (za, zb) = (pa.z, pb.z);
        // Perspective-correct subdivision: uniform steps in the image map to these arc lengths.
        let s_of = |tau: f64| -> f64 {
            let t = tau * za / ((1.0 - tau) * zb + tau * za);
            lo + t * (hi - lo)
        };
        let mut s_prev = lo;
        let mut q_prev = qa;
        for j in 1..=n {
            let s_next = if j == n {
                hi
            } else {
                s_of(j as f64 / n as f64)
            };
            let p_next = o + d * s_next;
            let Some(q_next) = self.camera.project(&Point3::from(p_next)) else {
                s_prev = s_next;
                continue;
            };
            let z_prev = (o + d * s_prev).z;
            let hw = band(beam, s_prev, z_prev).max(band(beam, s_next, p_next.z));
            self.mark_capsule(&mut rows, q_prev, q_next, hw);
            s_prev = s_next;
            q_prev = q_next;
        }
        rows
    }

    /// Mark the rows and columns of the rectangle of half-width `hw` around segment `a`–`b`,
    /// extended by `hw` at both ends.
    fn mark_capsule(&self, rows: &mut [(i32, i32)], a: Point2<f64>, b: Point2<f64>, hw: f64) {
        let roi = self.roi;
        let d = b - a;
        let len = d.norm();
        let (t, nrm) = if len > 1e-12 {
            let t = d / len;
            (t, nalgebra::Vector2::new(-t.y, t.x))
        } else {
            (nalgebra::Vector2::x(), nalgebra::Vector2::y())
        };
        let ea = a - t * hw;
        let eb = b + t * hw;
        let quad = [ea + nrm * hw, eb + nrm * hw, eb - nrm * hw, ea - nrm * hw];
        let ymin = quad.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        let ymax = quad.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
        let r0 = f64::from(roi.y0);
        let r1 = f64::from(roi.y0 + roi.height) - 1.0;
        let y_lo = ymin.ceil().max(r0);
        let y_hi = ymax.floor().min(r1);
        if y_lo > y_hi {
            return;
        }
        let c0 = i64::from(roi.x0);
        let c1 = i64::from(roi.x0 + roi.width) - 1;
        let mut y = y_lo;
        while y <= y_hi {
            let mut xmin = f64::INFINITY;
            let mut xmax = f64::NEG_INFINITY;
            for k in 0..4 {
                let (p, q) = (quad[k], quad[(k + 1) % 4]);
                let (y_a, y_b) = (p.y.min(q.y), p.y.max(q.y));
                if y < y_a || y > y_b {
                    continue;
                }
                if (q.y - p.y).abs() < 1e-12 {
                    xmin = xmin.min(p.x.min(q.x));
                    xmax = xmax.max(p.x.max(q.x));
                } else {
                    let x = p.x + (y - p.y) * (q.x - p.x) / (q.y - p.y);
                    xmin = xmin.min(x);
                    xmax = xmax.max(x);
                }
            }
            if xmin <= xmax {
                let xa = (xmin.floor() as i64).max(c0);
                let xb = (xmax.ceil() as i64).min(c1);
                if xa <= xb {
                    let r = &mut rows[(y - r0) as usize];
                    r.0 = r.0.min(xa as i32);
                    r.1 = r.1.max(xb as i32);
                }
            }
            y += 1.0;
        }
    }

    /// Pixel rectangle covering a hull (whole ROI when the camera is near or inside it).
    fn hull_rect(&self, h: &PreparedHull) -> (i32, i32, i32, i32) {
        let roi = Roi::full(self.camera);
        let full = (
            roi.x0 as i32,
            roi.y0 as i32,
            (roi.x0 + roi.width) as i32 - 1,
            (roi.y0 + roi.height) as i32 - 1,
        );
        let r = h.hull.bounding_radius();
        let camera_from_hull = h.hull_from_camera.inverse();
        let mut xmin = f64::INFINITY;
        let mut xmax = f64::NEG_INFINITY;
        let mut ymin = f64::INFINITY;
        let mut ymax = f64::NEG_INFINITY;
        let (a, b) = (h.hull.semi_length_m, h.hull.radius_m);
        for sx in [-a, a] {
            for sy in [-b, b] {
                for sz in [-b, b] {
                    let p = camera_from_hull * Point3::new(sx, sy, sz);
                    if p.z <= self.opts.near_m {
                        if h.centre.norm() < r + 1.0 || p.z > -r {
                            return full;
                        }
                        continue;
                    }
                    let Some(q) = self.camera.project(&p) else {
                        return full;
                    };
                    xmin = xmin.min(q.x);
                    xmax = xmax.max(q.x);
                    ymin = ymin.min(q.y);
                    ymax = ymax.max(q.y);
                }
            }
        }
        if !xmin.is_finite() {
            return (1, 1, 0, 0);
        }
        let clamp =
            |v: f64, lo: i32, hi: i32| (v as i64).clamp(i64::from(lo), i64::from(hi)) as i32;
        let x0 = clamp(xmin.floor() - 2.0, full.0, full.2 + 1);
        let x1 = clamp(xmax.ceil() + 2.0, full.0 - 1, full.2);
        let y0 = clamp(ymin.floor() - 2.0, full.1, full.3 + 1);
        let y1 = clamp(ymax.ceil() + 2.0, full.1 - 1, full.3);
        (x0, y0, x1, y1)
    }

    /// The unit line-of-sight through a pixel centre, camera frame.
    fn ray(&self, x: u32, y: u32) -> Option<Vector3<f64>> {
        if self.camera.distortion.is_none() {
            let k = self.camera.intrinsics;
            let xn = x
                .checked_sub(self.roi.x0)
                .and_then(|i| self.col_xn.get(i as usize))
                .copied()
                .unwrap_or_else(|| (f64::from(x) - k.cx) / k.fx);
            let yn = (f64::from(y) - k.cy) / k.fy;
            return Some(Vector3::new(xn, yn, 1.0).normalize());
        }
        let n = self
            .camera
            .pixel_to_normalized(Point2::new(f64::from(x), f64::from(y)))?;
        Some(Vector3::new(n.x, n.y, 1.0).normalize())
    }

    /// Veiling light along the row's central line of sight.
    fn background(&self, water: &Water, y: u32) -> [f64; 3] {
        let k = self.camera.intrinsics;
        let yn = (f64::from(y) - k.cy) / k.fy;
        let dy = yn / (1.0 + yn * yn).sqrt();
        let l = water.veiling.radiance_along(dy);
        self.veil_rgb.map(|c| c * l)
    }

    /// Distance to the first hull along a ray, if any.
    fn hull_hit(&self, v: &Vector3<f64>, x: i32, y: i32) -> Option<(f64, f64, usize)> {
        let mut best: Option<(f64, f64, usize)> = None;
        for (idx, (h, rect)) in self.hulls.iter().zip(&self.hull_rects).enumerate() {
            if x < rect.0 || x > rect.2 || y < rect.1 || y > rect.3 {
                continue;
            }
            let d = h.rotation * v;
            if let Some(t) = h.hull.intersect(&h.camera_in_hull, &d)
                && best.is_none_or(|(bt, _, _)| t < bt)
            {
                best = Some((t, h.hull.albedo, idx));
            }
        }
        best
    }

    fn render_row(&self, water: &Water, y: u32) -> Row {
        let yi = y as i32;
        let ri = (y - self.roi.y0) as usize;
        let background = self.background(water, y);
        // Intervals that need the per-pixel path (beams' core bands, the halo bands without a
        // table, hulls), and the tabulated halo bands, added row-wise afterwards; merge.
        let mut work: Vec<(i32, i32)> = Vec::with_capacity(self.beams.len() + self.hulls.len());
        let mut tabulated: Vec<(i32, i32)> = Vec::new();
        for rows in &self.beam_rows {
            let r = rows[ri];
            if r.0 <= r.1 {
                work.push(r);
            }
        }
        for (k, rows) in self.halo_rows.iter().enumerate() {
            if let Some(&r) = rows.get(ri)
                && r.0 <= r.1
            {
                if self.halo_rowwise[k] {
                    tabulated.push(r);
                } else {
                    work.push(r);
                }
            }
        }
        let (c0, c1) = (
            self.roi.x0 as i32,
            (self.roi.x0 + self.roi.width) as i32 - 1,
        );
        for layer in &self.hull_layers {
            let rect = layer.rect;
            let (a, b) = (rect.0.max(c0), rect.2.min(c1));
            if yi >= rect.1 && yi <= rect.3 && a <= b {
                work.push((a, b));
            }
        }
        let work = merge_intervals(work);
        tabulated.extend(work.iter().map(|&(a, b)| (a as i32, b as i32)));
        let spans = merge_intervals(tabulated);
        let n: usize = spans.iter().map(|(a, b)| (b - a + 1) as usize).sum();
        let mut values = Vec::with_capacity(n);
        let mut w = 0;
        for &(a, b) in &spans {
            for x in a..=b {
                while w < work.len() && work[w].1 < x {
                    w += 1;
                }
                if w < work.len() && work[w].0 <= x {
                    values.push(self.pixel(x, y, ri, background));
                } else {
                    values.push(background);
                }
            }
        }
        self.add_tabulated_halos(y, ri, &spans, &mut values);
        Row {
            background,
            spans,
            values,
        }
    }

    /// Whether any hull's rectangle covers the pixel.
    fn in_hull_rect(&self, xi: i32, yi: i32) -> bool {
        self.hull_rects
            .iter()
            .any(|h| xi >= h.0 && xi <= h.2 && yi >= h.1 && yi <= h.3)
    }

    /// Whether the row-wise pass ([`Self::add_tabulated_halos`]) adds beam `k`'s halo at this
    /// pixel: the beam is [`Context::halo_rowwise`], and the pixel is outside its core band and
    /// outside every hull's rectangle (`in_hull`, from [`Self::in_hull_rect`]).
    fn halo_by_rows(&self, k: usize, xi: i32, ri: usize, in_hull: bool) -> bool {
        let r = self.beam_rows[k][ri];
        self.halo_rowwise[k] && !in_hull && !(xi >= r.0 && xi <= r.1)
    }

    /// Add the tabulated halos over their bands in one row, beam by beam (the pixels
    /// [`Self::halo_by_rows`] leaves to this pass).
    fn add_tabulated_halos(
        &self,
        y: u32,
        ri: usize,
        spans: &[(u32, u32)],
        values: &mut [[f64; 3]],
    ) {
        let k_int = self.camera.intrinsics;
        let yn = (f64::from(y) - k_int.cy) / k_int.fy;
        // Columns outside the ROI are sampled too (the coarse samples sit on absolute columns).
        let xn = |col: i32| (f64::from(col) - k_int.cx) / k_int.fx;
        let yi = y as i32;
        // Columns left to the per-pixel path: the hulls' rectangles on this row.
        let hull_cols: Vec<(i32, i32)> = self
            .hull_rects
            .iter()
            .filter(|h| yi >= h.1 && yi <= h.3 && h.0 <= h.2)
            .map(|h| (h.0, h.2))
            .collect();
        let mut buf = Vec::new();
        for (k, beam) in self.beams.iter().enumerate() {
            let Some(Some(table)) = self.halo_tables.get(k) else {
                continue;
            };
            if !self.halo_rowwise[k] {
                continue;
            }
            let Some(&(h0, h1)) = self.halo_rows[k].get(ri) else {
                continue;
            };
            if h0 > h1 {
                continue;
            }
            let mut excluded = hull_cols.clone();
            let core = self.beam_rows[k][ri];
            if core.0 <= core.1 {
                excluded.push(core);
            }
            let mut base = 0usize;
            for &(a, b) in spans {
                let (a, b) = (a as i32, b as i32);
                for (lo, hi) in subtract(a.max(h0), b.min(h1), &excluded) {
                    buf.resize((hi - lo + 1) as usize, 0.0);
                    table.halo_along_row(yn, (lo, hi), &xn, &mut buf);
                    let start = base + (lo - a) as usize;
                    for (out, &h) in values[start..].iter_mut().zip(&buf) {
                        if h > 0.0 {
                            for (o, c) in out.iter_mut().zip(beam.rgb) {
                                *o += h * c;
                            }
                        }
                    }
                }
                base += (b - a + 1) as usize;
            }
        }
    }

    fn pixel(&self, x: u32, y: u32, ri: usize, background: [f64; 3]) -> [f64; 3] {
        let (xi, yi) = (x as i32, y as i32);
        let mut out = background;
        // The hulls' own (blurred) image.
        for layer in &self.hull_layers {
            if let Some(d) = layer.at(xi, yi) {
                for c in 0..3 {
                    out[c] += d[c];
                }
            }
        }
        let in_band = |rows: &Vec<(i32, i32)>| rows.get(ri).is_some_and(|r| xi >= r.0 && xi <= r.1);
        let in_hull = self.in_hull_rect(xi, yi);
        // Whether any beam is evaluated here (a tabulated halo outside its core band is added by
        // the row-wise pass instead).
        let covered = (0..self.beams.len()).any(|k| {
            in_band(&self.beam_rows[k])
                || self.halo_rows.get(k).is_some_and(in_band)
                    && !self.halo_by_rows(k, xi, ri, in_hull)
        });
        if !covered {
            return out;
        }
        let Some(v) = self.ray(x, y) else {
            return out;
        };
        // Beams end at the (sharp) hull surface.
        let l_max = if self.hulls.is_empty() {
            f64::INFINITY
        } else {
            self.hull_hit(&v, xi, yi).map_or(f64::INFINITY, |h| h.0)
        };
        for (k, (beam, rows)) in self.beams.iter().zip(&self.beam_rows).enumerate() {
            let r = rows[ri];
            let in_core = xi >= r.0 && xi <= r.1;
            if beam.ms {
                if !self.halo_rows.get(k).is_some_and(in_band) && !in_core
                    || self.halo_by_rows(k, xi, ri, in_hull)
                {
                    continue;
                }
                let (core_gain, halo) = match self.halo_tables.get(k) {
                    // A hull ends the line of sight: the halo is hidden when the beam passes
                    // behind it (as in `halo_radiance`).
                    Some(Some(_)) if l_max.is_finite() && closest_approach(beam, &v).l0 > l_max => {
                        (0.0, 0.0)
                    }
                    Some(Some(table)) => table.lookup(v.x / v.z, v.y / v.z),
                    _ => halo::halo_radiance(beam, &v, l_max, self.inv_f, self.blur2, &self.opts),
                };
                let direct = if in_core {
                    beam_radiance(beam, &v, l_max, self.inv_f, self.blur2, &self.opts)
                } else {
                    0.0
                };
                let l = direct * (1.0 + core_gain) + halo;
                if l > 0.0 {
                    for (o, c) in out.iter_mut().zip(beam.rgb) {
                        *o += l * c;
                    }
                }
                continue;
            }
            if !in_core {
                continue;
            }
            let l = beam_radiance(beam, &v, l_max, self.inv_f, self.blur2, &self.opts);
            if l > 0.0 {
                for (o, c) in out.iter_mut().zip(beam.rgb) {
                    *o += l * c;
                }
            }
        }
        out
    }
}

/// Sort and merge column intervals (touching ones join).
fn merge_intervals(mut iv: Vec<(i32, i32)>) -> Vec<(u32, u32)> {
    iv.sort_unstable();
    let mut spans: Vec<(u32, u32)> = Vec::new();
    for (a, b) in iv {
        match spans.last_mut() {
            Some(last) if a as i64 <= i64::from(last.1) + 1 => last.1 = last.1.max(b as u32),
            _ => spans.push((a as u32, b as u32)),
        }
    }
    spans
}

/// The parts of the column interval `[lo, hi]` outside every interval of `excluded`.
fn subtract(lo: i32, hi: i32, excluded: &[(i32, i32)]) -> Vec<(i32, i32)> {
    let mut parts = vec![(lo, hi)];
    for &(a, b) in excluded {
        let mut next = Vec::with_capacity(parts.len() + 1);
        for (p, q) in parts {
            if b < p || a > q {
                next.push((p, q));
                continue;
            }
            if a > p {
                next.push((p, a - 1));
            }
            if b < q {
                next.push((b + 1, q));
            }
        }
        parts = next;
    }
    parts.retain(|&(p, q)| p <= q);
    parts
}

/// Where the line of sight `l v` passes closest to a beam `o + s b`: the angle between them
/// (`cos_a`, `sin2` = sin²) and the parameters `l0` (along the sight line) and `s0` (along the
/// beam) of the two closest points; a sight line parallel to the beam takes the beam's origin.
pub(crate) struct ClosestApproach {
    pub cos_a: f64,
    pub sin2: f64,
    pub l0: f64,
    pub s0: f64,
}

pub(crate) fn closest_approach(beam: &PreparedBeam, v: &Vector3<f64>) -> ClosestApproach {
    let o = beam.origin;
    let bd = beam.dir;
    let cos_a = v.dot(&bd);
    let sin2 = (1.0 - cos_a * cos_a).max(0.0);
    // w = 0 − o.
    let d = -v.dot(&o);
    let e = -bd.dot(&o);
    let (l0, s0) = if sin2 > 1e-24 {
        ((cos_a * e - d) / sin2, (e - cos_a * d) / sin2)
    } else {
        (-d, 0.0)
    };
    ClosestApproach {
        cos_a,
        sin2,
        l0,
        s0,
    }
}

/// The single-scattered radiance of one beam along one line of sight (see the module doc), W
/// m⁻² sr⁻¹ before the sensor's spectral weighting. `l_max` is where the line of sight ends
/// (a hull, or infinity).
pub(crate) fn beam_radiance(
    beam: &PreparedBeam,
    v: &Vector3<f64>,
    l_max: f64,
    inv_f: f64,
    blur2: f64,
    opts: &RenderOptions,
) -> f64 {
    let o = beam.origin;
    let bd = beam.dir;
    let ClosestApproach {
        cos_a,
        sin2,
        l0,
        s0,
    } = closest_approach(beam, v);
    let delta2 = (v * l0 - o - bd * s0).norm_squared();
    // Limits on u = l − l0.
    let mut lo = opts.near_m - l0;
    let mut hi = l_max - l0;
    if cos_a > 1e-15 {
        lo = lo.max(-s0 / cos_a);
        hi = hi.min((beam.s_end - s0) / cos_a);
    } else if cos_a < -1e-15 {
        lo = lo.max((beam.s_end - s0) / cos_a);
        hi = hi.min(-s0 / cos_a);
    } else if s0 < 0.0 || s0 > beam.s_end {
        return 0.0;
    }
    if lo >= hi || lo.is_nan() || hi.is_nan() {
        return 0.0;
    }
    let uc = 0.0_f64.clamp(
        lo,
        if hi.is_finite() {
            hi
        } else {
            lo.max(0.0) + 1.0
        },
    );
    let sigma = beam.sigma(s0 + cos_a * uc);
    let lc = l0 + uc;
    let sigma_e2 = sigma * sigma + lc * lc * inv_f * inv_f * (1.0 / 12.0 + blur2);
    if delta2 > opts.band_sigmas * opts.band_sigmas * sigma_e2 {
        return 0.0;
    }
    let a = sin2 / (2.0 * sigma * sigma);
    let k = beam.c * (1.0 + cos_a);
    let e0 = -beam.c * (s0 + l0);
    let integral = special::gauss_exp_integral(a, k, lo, hi, e0);
    let sqrt_2pi = (2.0 * std::f64::consts::PI).sqrt();
    let g_delta = (-delta2 / (2.0 * sigma_e2)).exp() / (sqrt_2pi * sigma_e2.sqrt());
    let phase = henyey_greenstein(beam.g, -cos_a);
    beam.b * phase * beam.power_w * g_delta * integral / (sqrt_2pi * sigma)
}

fn render_rows(
    scene: &Scene,
    camera: &Camera,
    sensor: &SensorParams,
    roi: Roi,
    opts: &RenderOptions,
) -> Vec<Row> {
    let ctx = Context::new(scene, camera, sensor, *opts, roi);
    (roi.y0..roi.y0 + roi.height)
        .into_par_iter()
        .map(|y| ctx.render_row(&scene.water, y))
        .collect()
}

/// The noiseless expected radiance of the whole image.
#[must_use]
pub fn render_radiance(scene: &Scene, camera: &Camera, sensor: &SensorParams) -> RadianceImage {
    render_radiance_roi(
        scene,
        camera,
        sensor,
        Roi::full(camera),
        &RenderOptions::default(),
    )
}

/// The noiseless expected radiance of a pixel rectangle (output is `roi.width × roi.height`).
#[must_use]
pub fn render_radiance_roi(
    scene: &Scene,
    camera: &Camera,
    sensor: &SensorParams,
    roi: Roi,
    opts: &RenderOptions,
) -> RadianceImage {
    let roi = roi.clipped(camera);
    let rows = render_rows(scene, camera, sensor, roi, opts);
    let mut data = Vec::with_capacity((roi.width * roi.height) as usize);
    for row in &rows {
        let mut x = roi.x0;
        let mut k = 0;
        for &(a, b) in &row.spans {
            while x < a {
                data.push(row.background);
                x += 1;
            }
            while x <= b {
                data.push(row.values[k]);
                k += 1;
                x += 1;
            }
        }
        while x < roi.x0 + roi.width {
            data.push(row.background);
            x += 1;
        }
    }
    RadianceImage {
        width: roi.width,
        height: roi.height,
        data,
    }
}

/// Render the camera's 8-bit RGB image: radiance, then the sensor (vignetting, exposure, shot and
/// read noise, quantisation), noise seeded by `seed`.
#[must_use]
pub fn render(scene: &Scene, camera: &Camera, sensor: &SensorParams, seed: u64) -> RgbImage {
    render_roi(
        scene,
        camera,
        sensor,
        seed,
        Roi::full(camera),
        &RenderOptions::default(),
    )
}

/// [`render`] restricted to a pixel rectangle (output is `roi.width × roi.height`). With a fixed
/// exposure the result equals the same rectangle cut from the full image, bit for bit; with auto
/// exposure the brightest pixel of the rectangle sets the exposure.
#[must_use]
pub fn render_roi(
    scene: &Scene,
    camera: &Camera,
    sensor: &SensorParams,
    seed: u64,
    roi: Roi,
    opts: &RenderOptions,
) -> RgbImage {
    let roi = roi.clipped(camera);
    let rows = render_rows(scene, camera, sensor, roi, opts);
    sensor::expose(&rows, camera, sensor, seed, roi)
}
