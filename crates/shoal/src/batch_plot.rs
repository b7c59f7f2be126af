//! `batch.png` of `shoal batch`: a grid of panels — first the success rate with its Wilson 95 %
//! interval, then one histogram per metric with successful runs in green and failed runs in red
//! stacked on them, and the 5th, 50th and 95th percentiles as dashed lines. Drawn with
//! `image`/`imageproc` and the bitmap-font text of `shoal sweep`'s plots
//! ([`crate::cmd_sweep::sweep_plot::draw_text`]); linear axes, since batch metrics are often 0
//! or 1 (captured, aborts), which the sweep plots' log axes cannot show.

use std::collections::BTreeMap;

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_rect_mut, draw_line_segment_mut};
use imageproc::rect::Rect;

use super::batch_run::RunRecord;
use super::batch_stats::MetricStats;
use crate::cmd_sweep::sweep_plot::{draw_text, text_width};

const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GREY: Rgb<u8> = Rgb([120, 120, 120]);
const GRID: Rgb<u8> = Rgb([225, 225, 225]);
/// Successful runs.
pub const OK: Rgb<u8> = Rgb([60, 160, 80]);
/// Failed runs.
pub const FAILED: Rgb<u8> = Rgb([210, 60, 50]);
const PANEL_W: u32 = 420;
const PANEL_H: u32 = 300;
const COLUMNS: u32 = 4;
/// Panels beyond this many metrics are left out of the picture (all are in aggregate.json).
const MAX_METRICS: usize = 15;

/// What the success panel shows.
#[derive(Debug, Clone)]
pub struct SuccessRate {
    pub runs: u64,
    pub successes: u64,
    pub errors: u64,
    pub ci95: (f64, f64),
}

/// A short number for a label.
#[must_use]
pub fn fmt_num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{x:.2e}")
    } else if a >= 100.0 {
        format!("{x:.1}")
    } else if a >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}

fn rect(img: &mut RgbImage, x: i32, y: i32, w: i32, h: i32, c: Rgb<u8>) {
    if w > 0 && h > 0 {
        draw_filled_rect_mut(img, Rect::at(x, y).of_size(w as u32, h as u32), c);
    }
}

fn vline_dashed(img: &mut RgbImage, x: f32, y0: f32, y1: f32, c: Rgb<u8>) {
    let mut y = y0;
    while y < y1 {
        let e = (y + 6.0).min(y1);
        draw_line_segment_mut(img, (x, y), (x, e), c);
        draw_line_segment_mut(img, (x + 1.0, y), (x + 1.0, e), c);
        y += 10.0;
    }
}

/// Draw the whole figure.
#[must_use]
pub fn render(
    rate: &SuccessRate,
    stats: &BTreeMap<String, MetricStats>,
    records: &[RunRecord],
) -> RgbImage {
    let names: Vec<&String> = stats.keys().take(MAX_METRICS).collect();
    let panels = 1 + names.len() as u32;
    let cols = panels.min(COLUMNS);
    let rows = panels.div_ceil(COLUMNS);
    let mut img = RgbImage::from_pixel(cols * PANEL_W, rows * PANEL_H, WHITE);
    let origin = |k: u32| {
        (
            (k % COLUMNS * PANEL_W) as i32,
            (k / COLUMNS * PANEL_H) as i32,
        )
    };
    let (x0, y0) = origin(0);
    success_panel(&mut img, x0, y0, rate);
    for (k, name) in names.iter().enumerate() {
        let (x0, y0) = origin(k as u32 + 1);
        let values: Vec<(f64, bool)> = records
            .iter()
            .filter_map(|r| {
                r.metrics
                    .get(*name)
                    .filter(|v| v.is_finite())
                    .map(|v| (*v, r.success))
            })
            .collect();
        histogram_panel(&mut img, x0, y0, name, &stats[*name], &values);
    }
    img
}

fn frame(img: &mut RgbImage, x0: i32, y0: i32, title: &str) -> (i32, i32, i32, i32) {
    let (left, right, top, bottom) = (
        x0 + 50,
        x0 + PANEL_W as i32 - 20,
        y0 + 50,
        y0 + PANEL_H as i32 - 50,
    );
    let t = if text_width(title, 1) > right - x0 - 10 {
        title.chars().take(48).collect::<String>()
    } else {
        title.to_string()
    };
    draw_text(
        img,
        x0 + (PANEL_W as i32 - text_width(&t, 1)) / 2,
        y0 + 14,
        &t,
        1,
        BLACK,
    );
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
    (left, right, top, bottom)
}

fn success_panel(img: &mut RgbImage, x0: i32, y0: i32, r: &SuccessRate) {
    let (left, right, top, bottom) = frame(img, x0, y0, "success rate (Wilson 95 % CI)");
    let to_y = |p: f64| bottom as f64 - p * f64::from(bottom - top);
    for pct in [0, 25, 50, 75, 100] {
        let y = to_y(f64::from(pct) / 100.0) as i32;
        draw_line_segment_mut(
            img,
            (left as f32 + 1.0, y as f32),
            (right as f32, y as f32),
            GRID,
        );
        let label = format!("{pct}%");
        draw_text(
            img,
            left - 6 - text_width(&label, 1),
            y - 4,
            &label,
            1,
            BLACK,
        );
    }
    let p = if r.runs == 0 {
        0.0
    } else {
        r.successes as f64 / r.runs as f64
    };
    let (bx0, bx1) = (left + (right - left) / 3, right - (right - left) / 3);
    let y_bar = to_y(p) as i32;
    rect(img, bx0, y_bar, bx1 - bx0, bottom - y_bar, OK);
    // The interval as a whisker.
    let (ylo, yhi) = (to_y(r.ci95.0) as f32, to_y(r.ci95.1) as f32);
    let xm = i32::midpoint(bx0, bx1) as f32;
    for dx in [0.0, 1.0] {
        draw_line_segment_mut(img, (xm + dx, ylo), (xm + dx, yhi), BLACK);
    }
    for y in [ylo, yhi] {
        draw_line_segment_mut(img, (xm - 12.0, y), (xm + 12.0, y), BLACK);
        draw_line_segment_mut(img, (xm - 12.0, y + 1.0), (xm + 12.0, y + 1.0), BLACK);
    }
    let lines = [
        format!(
            "{}/{} = {:.1} %  [{:.1}, {:.1}] %",
            r.successes,
            r.runs,
            p * 100.0,
            r.ci95.0 * 100.0,
            r.ci95.1 * 100.0
        ),
        format!("{} run(s) stopped on an error", r.errors),
        "histograms: green met the goal, red missed it".to_string(),
    ];
    for (i, l) in lines.iter().enumerate() {
        draw_text(
            img,
            (left + right - text_width(l, 1)) / 2,
            bottom + 12 + 14 * i as i32,
            l,
            1,
            BLACK,
        );
    }
}

fn histogram_panel(
    img: &mut RgbImage,
    x0: i32,
    y0: i32,
    name: &str,
    s: &MetricStats,
    values: &[(f64, bool)],
) {
    let (left, right, top, bottom) = frame(img, x0, y0, name);
    let (mut lo, mut hi) = (s.min, s.max);
    if hi - lo <= f64::EPSILON * lo.abs().max(1.0) {
        let pad = (lo.abs() * 0.05).max(0.5);
        lo -= pad;
        hi += pad;
    }
    let bins = (values.len() as f64).sqrt().ceil().clamp(5.0, 20.0) as usize;
    let mut ok = vec![0u32; bins];
    let mut bad = vec![0u32; bins];
    for &(v, success) in values {
        let k = (((v - lo) / (hi - lo)) * bins as f64)
            .floor()
            .clamp(0.0, bins as f64 - 1.0) as usize;
        if success {
            ok[k] += 1;
        } else {
            bad[k] += 1;
        }
    }
    let top_count = ok
        .iter()
        .zip(&bad)
        .map(|(a, b)| a + b)
        .max()
        .unwrap_or(1)
        .max(1);
    let to_x = |v: f64| left as f64 + (v - lo) / (hi - lo) * f64::from(right - left);
    let to_y =
        |c: u32| bottom as f64 - f64::from(c) / f64::from(top_count) * f64::from(bottom - top);
    // y ticks: 0 and the tallest bin.
    for c in [0, top_count] {
        let y = to_y(c) as i32;
        draw_line_segment_mut(
            img,
            (left as f32 + 1.0, y as f32),
            (right as f32, y as f32),
            GRID,
        );
        let label = c.to_string();
        draw_text(
            img,
            left - 6 - text_width(&label, 1),
            y - 4,
            &label,
            1,
            BLACK,
        );
    }
    let bw = f64::from(right - left) / bins as f64;
    for k in 0..bins {
        let xa = (left as f64 + k as f64 * bw) as i32 + 1;
        let xb = (left as f64 + (k + 1) as f64 * bw) as i32 - 1;
        let y_ok = to_y(ok[k]) as i32;
        let y_all = to_y(ok[k] + bad[k]) as i32;
        rect(img, xa, y_ok, xb - xa, bottom - y_ok, OK);
        rect(img, xa, y_all, xb - xa, y_ok - y_all, FAILED);
    }
    // Percentiles.
    for (v, label, c) in [
        (s.p5, "p5", GREY),
        (s.p50, "p50", BLACK),
        (s.p95, "p95", GREY),
    ] {
        let x = to_x(v) as f32;
        vline_dashed(img, x, top as f32, bottom as f32, c);
        // Above the plot: p50 centred on its line, one row higher than p5 (ending at its
        // line) and p95 (starting at its line), so the three never overlap; kept in the panel.
        let w = text_width(label, 1);
        let (lx, ly) = match label {
            "p5" => (x as i32 - w - 2, top - 11),
            "p95" => (x as i32 + 3, top - 11),
            _ => (x as i32 - w / 2, top - 22),
        };
        let lx = lx.clamp(x0 + 2, x0 + PANEL_W as i32 - w - 2);
        draw_text(img, lx, ly, label, 1, c);
    }
    // x labels at the ends and the median.
    for (v, x) in [(lo, left), (hi, right)] {
        let l = fmt_num(v);
        let w = text_width(&l, 1);
        let xl = if x == left { x } else { x - w };
        draw_text(img, xl, bottom + 6, &l, 1, BLACK);
    }
    let line = format!(
        "n {}  mean {}  p50 {}  p95 {}",
        s.count,
        fmt_num(s.mean),
        fmt_num(s.p50),
        fmt_num(s.p95)
    );
    draw_text(
        img,
        (left + right - text_width(&line, 1)) / 2,
        bottom + 24,
        &line,
        1,
        BLACK,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_show_successes_failures_and_the_rate() {
        let mut records = Vec::new();
        for i in 0..20u32 {
            let mut metrics = BTreeMap::new();
            metrics.insert("err_m".to_string(), f64::from(i) * 0.01);
            records.push(RunRecord {
                run: u64::from(i),
                seed: u64::from(i),
                success: i < 15,
                reason: String::new(),
                error: None,
                metrics,
                simulated_s: 1.0,
                varied: BTreeMap::new(),
                wall_s: 0.0,
            });
        }
        let stats = super::super::batch_stats::metric_stats(records.iter().map(|r| &r.metrics));
        let rate = SuccessRate {
            runs: 20,
            successes: 15,
            errors: 0,
            ci95: (0.53, 0.89),
        };
        let img = render(&rate, &stats, &records);
        assert_eq!(img.dimensions(), (2 * PANEL_W, PANEL_H));
        // Green and red bars in the histogram panel, green in the success panel.
        let in_panel = |k: u32, c: Rgb<u8>| {
            (k * PANEL_W..(k + 1) * PANEL_W)
                .flat_map(|x| (0..PANEL_H).map(move |y| (x, y)))
                .filter(|&(x, y)| *img.get_pixel(x, y) == c)
                .count()
        };
        assert!(in_panel(0, OK) > 1000);
        assert!(in_panel(1, OK) > in_panel(1, FAILED) && in_panel(1, FAILED) > 200);
        assert_eq!(fmt_num(0.1234), "0.123");
        assert_eq!(fmt_num(12.345), "12.35");
        assert_eq!(fmt_num(2.5e-5), "2.50e-5");
    }
}
