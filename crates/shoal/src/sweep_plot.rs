//! Small line plots for `shoal sweep`, drawn with `image`/`imageproc` and the 8×8 bitmap font of
//! the `font8x8` crate (no system fonts needed). Log-scaled y axes, so errors from 0.001 to 100
//! share one panel; failed points are marked as crosses under the axis; reported bounds are drawn
//! as dashed horizontal lines over the x range they apply to.

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_circle_mut, draw_filled_rect_mut, draw_line_segment_mut};
use imageproc::rect::Rect;

/// One series: `(x, Some(y))` for a value, `(x, None)` for a failed point.
#[derive(Debug, Clone)]
pub struct Series {
    pub name: String,
    pub colour: Rgb<u8>,
    pub points: Vec<(f64, Option<f64>)>,
}

/// A horizontal reference line over `x_from..x_to`.
#[derive(Debug, Clone)]
pub struct Bound {
    pub value: f64,
    pub x_from: f64,
    pub x_to: f64,
    pub label: String,
}

/// One panel of a figure.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_range: (f64, f64),
    /// Log10 decades shown, e.g. (−3, 2) for 0.001 … 100.
    pub decades: (i32, i32),
    pub series: Vec<Series>,
    pub bounds: Vec<Bound>,
}

const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GRID: Rgb<u8> = Rgb([225, 225, 225]);
const BOUND: Rgb<u8> = Rgb([200, 40, 40]);

/// Draw ASCII (and °) text with its top-left at `(x, y)`, each font pixel `scale` px.
pub fn draw_text(img: &mut RgbImage, x: i32, y: i32, text: &str, scale: i32, colour: Rgb<u8>) {
    let mut cx = x;
    for ch in text.chars() {
        let code = ch as u32;
        let glyph = if code < 128 {
            font8x8::legacy::BASIC_LEGACY[code as usize]
        } else if (0xA0..0x100).contains(&code) {
            font8x8::legacy::LATIN_LEGACY[(code - 0xA0) as usize]
        } else {
            font8x8::legacy::BASIC_LEGACY[b'?' as usize]
        };
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) != 0 {
                    let px = cx + col * scale;
                    let py = y + row as i32 * scale;
                    fill(img, px, py, scale, scale, colour);
                }
            }
        }
        cx += 8 * scale;
    }
}

/// Width of `text` in px at `scale`.
pub fn text_width(text: &str, scale: i32) -> i32 {
    text.chars().count() as i32 * 8 * scale
}

fn fill(img: &mut RgbImage, x: i32, y: i32, w: i32, h: i32, colour: Rgb<u8>) {
    if w > 0 && h > 0 {
        draw_filled_rect_mut(img, Rect::at(x, y).of_size(w as u32, h as u32), colour);
    }
}

fn thick_line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), colour: Rgb<u8>) {
    for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)] {
        draw_line_segment_mut(img, (a.0 + dx, a.1 + dy), (b.0 + dx, b.1 + dy), colour);
    }
}

/// Render panels side by side into one image.
#[must_use]
pub fn render(panels: &[Panel], panel_width: u32, height: u32) -> RgbImage {
    let n = panels.len().max(1) as u32;
    let mut img = RgbImage::from_pixel(panel_width * n, height, WHITE);
    for (k, p) in panels.iter().enumerate() {
        draw_panel(
            &mut img,
            p,
            (k as u32 * panel_width) as i32,
            panel_width as i32,
            height as i32,
        );
    }
    img
}

fn draw_panel(img: &mut RgbImage, p: &Panel, x0: i32, w: i32, h: i32) {
    let (left, right, top, bottom) = (x0 + 90, x0 + w - 20, 50, h - 70);
    let (xa, xb) = p.x_range;
    let (da, db) = p.decades;
    let to_x = |x: f64| left as f64 + (x - xa) / (xb - xa) * f64::from(right - left);
    let to_y = |y: f64| {
        let l = y.max(10f64.powi(da)).log10().min(f64::from(db));
        bottom as f64 - (l - f64::from(da)) / f64::from(db - da) * f64::from(bottom - top)
    };
    // Title.
    draw_text(
        img,
        x0 + (w - text_width(&p.title, 2)) / 2,
        12,
        &p.title,
        2,
        BLACK,
    );
    // Grid and y labels (decades).
    for d in da..=db {
        let y = to_y(10f64.powi(d)) as i32;
        draw_line_segment_mut(img, (left as f32, y as f32), (right as f32, y as f32), GRID);
        let label = if d >= 0 {
            format!("{}", 10i64.pow(d as u32))
        } else {
            format!("{:.*}", (-d) as usize, 10f64.powi(d))
        };
        draw_text(
            img,
            left - 8 - text_width(&label, 1),
            y - 4,
            &label,
            1,
            BLACK,
        );
    }
    // x ticks: about 6.
    let step = nice_step((xb - xa) / 6.0);
    let mut x = (xa / step).ceil() * step;
    while x <= xb + 1e-9 {
        let px = to_x(x) as i32;
        draw_line_segment_mut(
            img,
            (px as f32, top as f32),
            (px as f32, bottom as f32),
            GRID,
        );
        let label = format!("{x}");
        draw_text(
            img,
            px - text_width(&label, 1) / 2,
            bottom + 8,
            &label,
            1,
            BLACK,
        );
        x += step;
    }
    // Axes.
    draw_line_segment_mut(
        img,
        (left as f32, bottom as f32),
        (right as f32, bottom as f32),
        BLACK,
    );
    draw_line_segment_mut(
        img,
        (left as f32, top as f32),
        (left as f32, bottom as f32),
        BLACK,
    );
    draw_text(
        img,
        (left + right - text_width(&p.x_label, 1)) / 2,
        bottom + 24,
        &p.x_label,
        1,
        BLACK,
    );
    // y label, written horizontally above the axis.
    draw_text(img, x0 + 8, top - 16, &p.y_label, 1, BLACK);
    // Bounds, dashed.
    for b in &p.bounds {
        let y = to_y(b.value) as f32;
        let (bx0, bx1) = (to_x(b.x_from.max(xa)), to_x(b.x_to.min(xb)));
        let mut s = bx0;
        while s < bx1 {
            let e = (s + 8.0).min(bx1);
            thick_line(img, (s as f32, y), (e as f32, y), BOUND);
            s += 14.0;
        }
        draw_text(
            img,
            (bx1 as i32) - text_width(&b.label, 1) - 2,
            y as i32 - 12,
            &b.label,
            1,
            BOUND,
        );
    }
    // Series.
    for s in &p.series {
        let mut prev: Option<(f32, f32)> = None;
        for &(x, y) in &s.points {
            let px = to_x(x) as f32;
            if let Some(v) = y {
                let py = to_y(v) as f32;
                if let Some(q) = prev {
                    thick_line(img, q, (px, py), s.colour);
                }
                draw_filled_circle_mut(img, (px as i32, py as i32), 3, s.colour);
                prev = Some((px, py));
            } else {
                // A cross under the x axis marks a failure.
                let (cx, cy) = (px, bottom as f32 + 40.0);
                thick_line(img, (cx - 4.0, cy - 4.0), (cx + 4.0, cy + 4.0), s.colour);
                thick_line(img, (cx - 4.0, cy + 4.0), (cx + 4.0, cy - 4.0), s.colour);
                prev = None;
            }
        }
    }
    // Legend.
    let mut ly = top + 6;
    for s in &p.series {
        let fails = s.points.iter().filter(|p| p.1.is_none()).count();
        let text = if fails > 0 {
            format!("{} ({fails} failed: x)", s.name)
        } else {
            s.name.clone()
        };
        fill(img, right - 230, ly + 2, 14, 4, s.colour);
        draw_text(img, right - 210, ly, &text, 1, BLACK);
        ly += 14;
    }
}

fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let r = raw / mag;
    let m = if r <= 1.0 {
        1.0
    } else if r <= 2.0 {
        2.0
    } else if r <= 5.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_and_plot_draw_pixels() {
        let mut img = RgbImage::from_pixel(40, 10, WHITE);
        draw_text(&mut img, 0, 0, "1°", 1, BLACK);
        let dark = img.pixels().filter(|p| p[0] == 0).count();
        assert!(dark > 10);
        let panel = Panel {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            x_range: (0.0, 10.0),
            decades: (-2, 1),
            series: vec![Series {
                name: "s".into(),
                colour: Rgb([0, 0, 255]),
                points: vec![(0.0, Some(0.1)), (5.0, None), (10.0, Some(5.0))],
            }],
            bounds: vec![Bound {
                value: 1.0,
                x_from: 0.0,
                x_to: 10.0,
                label: "< 1".into(),
            }],
        };
        let img = render(&[panel], 400, 300);
        assert!(img.pixels().any(|p| *p == Rgb([0, 0, 255])));
        assert!(img.pixels().any(|p| *p == BOUND));
        assert!((nice_step(0.83) - 1.0).abs() < 1e-12 && (nice_step(3.0) - 5.0).abs() < 1e-12);
    }
}
