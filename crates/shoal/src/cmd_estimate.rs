//! `shoal estimate --config FRAME.toml [--mode paper|default] [--max-rotation-sigma-deg D]
//! [--max-translation-sigma-pct P] [--overlay DIR] IMAGE...`: the relative pose of the frame
//! file's pattern in each image, one JSON object per image per line (docs/estimate-json.md).
//! Only the frame file's `[camera]` and `[pattern]` are used.
//!
//! The default mode answers with a full pose from four beams or, when one is hidden, from three
//! (`"beams": 3`); from two beams (one wing light) with the pattern's position only
//! (`"partial": "position"`: only `translation` and the translation block of `covariance` are
//! estimates). It refuses when the pose's covariance misses the tolerance given by the two sigma
//! flags. `--overlay DIR` writes `DIR/<image stem>.overlay.png` per image: the coarse lines
//! (yellow), the fitted beam lines (cyan), their crossings (magenta), the registered wing lights
//! (green rings), the pattern reprojected at the estimated pose (red) and the answer or the
//! reason for a refusal written on it (in the embedded DejaVu Sans, drawn by plotters).
//!
//! Exit codes: 0 when every image was read (found or not), 1 when an image could not be read or
//! decoded (the others are still processed), 2 when the frame file is unusable.
//!
//! Images: PNG or JPEG, any colour type the `image` crate decodes. Grey is replicated to R = G = B
//! (the estimator then skips its colour test), alpha is dropped, 16-bit samples are scaled to
//! 8 bits (v / 257, rounded), as `image`'s `to_rgb8` does.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_hollow_circle_mut, draw_line_segment_mut};
use nalgebra::{Point2, Point3, Vector2};
use shoal_vision::precise::{PreciseParams, Trace};
use shoal_vision::{Estimate, EstimateError, Mode, Target};

/// Which estimator pipeline to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// The paper's pipeline (Sobel, Otsu, thinning, Hough, P3P), for comparison.
    Paper,
    /// shoal's precise and robust pipeline.
    Default,
}

/// Arguments of `shoal estimate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Frame file (TOML) whose `[camera]` and `[pattern]` describe the images.
    #[arg(long, value_name = "FRAME.toml")]
    pub config: PathBuf,
    /// Estimator pipeline.
    #[arg(long, value_enum, default_value = "default")]
    pub mode: ModeArg,
    /// Default mode: refuse a pose whose rotation is uncertain by more than this (one sigma),
    /// degrees.
    #[arg(long, value_name = "DEG", default_value_t = 3.0, value_parser = positive, allow_hyphen_values = true)]
    pub max_rotation_sigma_deg: f64,
    /// Default mode: refuse a pose whose translation is uncertain by more than this (one sigma)
    /// percentage of the range.
    #[arg(long, value_name = "PCT", default_value_t = 1.0, value_parser = positive, allow_hyphen_values = true)]
    pub max_translation_sigma_pct: f64,
    /// Write an overlay PNG per image into this directory (created if missing): lines,
    /// crossings, wing lights, the reprojected pattern and the answer or refusal reason.
    #[arg(long, value_name = "DIR")]
    pub overlay: Option<PathBuf>,
    /// Images to process (PNG or JPEG).
    #[arg(required = true, value_name = "IMAGE")]
    pub images: Vec<PathBuf>,
}

/// A positive, finite number.
fn positive(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number (give e.g. 3 or 0.5)"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("`{s}` must be a positive, finite number"))
    }
}

/// The estimator's target from a frame file.
fn load_target(path: &Path) -> anyhow::Result<Target> {
    let frame = shoal_world::frame::load_frame(path)?;
    Ok(shoal_sim::output::frame_target(&frame))
}

/// Read and decode one image to 8-bit RGB.
pub fn read_image(path: &Path) -> anyhow::Result<image::RgbImage> {
    let reader = image::ImageReader::open(path)
        .with_context(|| format!("{}: cannot open the image", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("{}: cannot read the image", path.display()))?;
    let img = reader.decode().with_context(|| {
        format!(
            "{}: cannot decode the image (give a PNG or JPEG file)",
            path.display()
        )
    })?;
    Ok(img.to_rgb8())
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let target = load_target(&args.config)
        .with_context(|| format!("{}: unusable frame file", args.config.display()))?;
    let params = PreciseParams {
        max_rotation_sigma: args.max_rotation_sigma_deg.to_radians(),
        max_translation_sigma: args.max_translation_sigma_pct / 100.0,
        position_only: true,
        ..PreciseParams::default()
    };
    if let Some(dir) = &args.overlay {
        std::fs::create_dir_all(dir).with_context(|| {
            format!(
                "{}: cannot create the overlay directory (give a writable path)",
                dir.display()
            )
        })?;
    }
    let mut all_read = true;
    for path in &args.images {
        let name = path.display().to_string();
        let line = match read_image(path) {
            Err(err) => {
                all_read = false;
                shoal_sim::output::estimate_failed(&name, &format!("{err:#}"))
            }
            Ok(img) => {
                let start = Instant::now();
                let (result, trace) = match args.mode {
                    ModeArg::Paper => (shoal_vision::estimate(&img, &target, Mode::Paper), None),
                    ModeArg::Default => {
                        let (r, t) = shoal_vision::precise::estimate_traced(&img, &target, &params);
                        (r, Some(t))
                    }
                };
                let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
                if let Some(dir) = &args.overlay {
                    let out = overlay_path(dir, path);
                    let picture = overlay(&img, &target, &result, trace.as_ref())?;
                    picture.save(&out).with_context(|| {
                        format!("{}: cannot write the overlay PNG", out.display())
                    })?;
                }
                shoal_sim::output::estimate_line(&name, &result, elapsed_ms)
            }
        };
        println!("{line}");
    }
    Ok(ExitCode::from(u8::from(!all_read)))
}

/// `DIR/<stem>.overlay.png` for an image path.
fn overlay_path(dir: &Path, image: &Path) -> PathBuf {
    let stem = image
        .file_stem()
        .map_or_else(|| "image".into(), |s| s.to_string_lossy().into_owned());
    dir.join(format!("{stem}.overlay.png"))
}

const YELLOW: Rgb<u8> = Rgb([255, 220, 0]);
const CYAN: Rgb<u8> = Rgb([0, 230, 255]);
const MAGENTA: Rgb<u8> = Rgb([255, 0, 255]);
const GREEN: Rgb<u8> = Rgb([40, 255, 60]);
const RED: Rgb<u8> = Rgb([255, 50, 40]);

/// The overlay of one image: what the estimator found drawn over it (see the module doc).
fn overlay(
    img: &RgbImage,
    target: &Target,
    result: &Result<Estimate, EstimateError>,
    trace: Option<&Trace>,
) -> anyhow::Result<RgbImage> {
    let mut out = img.clone();
    let cam = &target.camera;
    let ki = cam.intrinsics;
    // Undistorted pixel (the estimator's internal coordinates) → image pixel.
    let to_image = |p: Vector2<f64>| -> (f32, f32) {
        let q = cam.normalized_to_pixel(Vector2::new((p.x - ki.cx) / ki.fx, (p.y - ki.cy) / ki.fy));
        (q.x as f32, q.y as f32)
    };
    let scale = (img.height() / 540).max(1) as i32;
    if let Some(t) = trace {
        for c in &t.coarse {
            let a = c.at(c.t0);
            let b = c.at(c.t1);
            let (a, b) = (
                to_image(Vector2::new(a[0], a[1])),
                to_image(Vector2::new(b[0], b[1])),
            );
            draw_line_segment_mut(&mut out, a, b, YELLOW);
        }
        for l in &t.lines {
            let n = l.normal;
            for off in [-1.0, 0.0, 1.0] {
                let shift = n * off * f64::from(scale - 1).max(0.0) * 0.5;
                draw_line_segment_mut(&mut out, to_image(l.a + shift), to_image(l.b + shift), CYAN);
            }
        }
        for p in &t.crossings {
            let (x, y) = to_image(*p);
            let r = 4.0 * scale as f32;
            draw_line_segment_mut(&mut out, (x - r, y - r), (x + r, y + r), MAGENTA);
            draw_line_segment_mut(&mut out, (x - r, y + r), (x + r, y - r), MAGENTA);
        }
    }
    let text = match result {
        Ok(e) => {
            // The pattern reprojected: each beam from its outlet out past the farthest wing.
            let reach = target
                .pattern
                .outline_points(1.5)
                .iter()
                .map(|p| p.coords.norm())
                .fold(0.0, f64::max);
            let pose = &e.camera_from_pattern;
            for laser in &target.pattern.lasers {
                let n = 24;
                let mut prev: Option<Point2<f64>> = None;
                for k in 0..=n {
                    let s = reach * f64::from(k) / f64::from(n);
                    let p: Point3<f64> = pose * laser.at(s);
                    let q = cam.project(&p);
                    if let (Some(a), Some(b)) = (prev, q) {
                        draw_line_segment_mut(
                            &mut out,
                            (a.x as f32, a.y as f32),
                            (b.x as f32, b.y as f32),
                            RED,
                        );
                    }
                    prev = q;
                }
            }
            for w in &e.wing_lights_px {
                for dr in 0..scale {
                    draw_hollow_circle_mut(
                        &mut out,
                        (w.x.round() as i32, w.y.round() as i32),
                        6 * scale + dr,
                        GREEN,
                    );
                }
            }
            let t = pose.translation.vector;
            let (sr, st) = e.covariance.as_ref().map_or((f64::NAN, f64::NAN), |c| {
                let rot = c
                    .fixed_view::<3, 3>(0, 0)
                    .symmetric_eigen()
                    .eigenvalues
                    .max();
                let tr = c
                    .fixed_view::<3, 3>(3, 3)
                    .symmetric_eigen()
                    .eigenvalues
                    .max();
                (rot.max(0.0).sqrt().to_degrees(), tr.max(0.0).sqrt())
            });
            let range = t.norm();
            match e.partial {
                Some(_) => format!(
                    "POSITION ONLY ({} beams): range {range:.3} m, sigma {:.2} % of range",
                    e.lines.len(),
                    100.0 * st / range
                ),
                None => format!(
                    "OK ({} beams): range {range:.3} m, sigma rot {sr:.2} deg, trans {:.2} %",
                    e.lines.len(),
                    100.0 * st / range
                ),
            }
        }
        Err(err) => format!("REFUSED: {err}"),
    };
    draw_caption(&mut out, &text, scale)?;
    Ok(out)
}

/// Write `text` in white on a black band along the top, wrapped to the image's width, in the
/// embedded DejaVu Sans (plotters' `ab_glyph` text on the image's own pixel buffer).
fn draw_caption(img: &mut RgbImage, text: &str, scale: i32) -> anyhow::Result<()> {
    use plotters::prelude::{BitMapBackend, IntoDrawingArea, IntoFont, Rectangle, Text};
    use plotters::style::{Color, RGBColor};
    crate::figure::register_font()?;
    let (w, h) = img.dimensions();
    let size = 14.0 * f64::from(scale);
    let margin = (8 * scale).max(4);
    // DejaVu Sans averages about 0.55 em per character.
    let per_line = ((f64::from(w) - 2.0 * f64::from(margin)) / (0.6 * size)).max(8.0) as usize;
    let mut lines: Vec<String> = vec![String::new()];
    for word in text.split(' ') {
        let last = lines.last().map_or(0, |l| l.chars().count());
        if last > 0 && last + 1 + word.chars().count() > per_line {
            lines.push(String::new());
        }
        if let Some(l) = lines.last_mut() {
            if !l.is_empty() {
                l.push(' ');
            }
            l.push_str(word);
        }
    }
    let step = (1.3 * size) as i32;
    let band = (lines.len() as i32 * step + 2 * margin).min(h as i32);
    let buffer: &mut [u8] = img;
    let root = BitMapBackend::with_buffer(buffer, (w, h)).into_drawing_area();
    root.draw(&Rectangle::new(
        [(0, 0), (w as i32, band)],
        RGBColor(0, 0, 0).filled(),
    ))
    .map_err(|e| anyhow::anyhow!("overlay caption: {e}"))?;
    let style = (crate::figure::FONT, size)
        .into_font()
        .color(&RGBColor(255, 255, 255));
    for (i, l) in lines.iter().enumerate() {
        root.draw(&Text::new(
            l.clone(),
            (margin, margin + i as i32 * step),
            &style,
        ))
        .map_err(|e| anyhow::anyhow!("overlay caption: {e}"))?;
    }
    root.present()
        .map_err(|e| anyhow::anyhow!("overlay caption: {e}"))?;
    Ok(())
}
