//! `shoal estimate` as docs/estimate-json.md states it: one JSON object per image per line,
//! `camera_from_pattern` close to the truth for a drawn pattern whatever the file's encoding
//! (8-bit RGB PNG, grey PNG, RGBA PNG, 16-bit PNG, JPEG); `ok: false` with a reason for an image
//! without a pattern; exit 0 when every image was read, 1 when one could not be read or decoded
//! (the others still processed), 2 when the frame file is unusable.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The paper's pattern (110 mm square, 30° between crossing beams) as a frame file.
const FRAME: &str = r"
[camera]
width = 1920
height = 1080
fx = 5600.0
fy = 5600.0
cx = 960.0
cy = 540.0

[pattern]
wavelength_nm = 450.0
[[pattern.lasers]]
origin = [-0.055, -0.055, 0.0]
direction = [-0.9659258262890683, 0.25881904510252074, 0.0]
[[pattern.lasers]]
origin = [-0.055, 0.055, 0.0]
direction = [-0.9659258262890683, -0.25881904510252074, 0.0]
[[pattern.lasers]]
origin = [0.055, 0.055, 0.0]
direction = [0.9659258262890683, -0.25881904510252074, 0.0]
[[pattern.lasers]]
origin = [0.055, -0.055, 0.0]
direction = [0.9659258262890683, 0.25881904510252074, 0.0]
";

/// Truth: the pattern 10 m ahead, yawed 30° about its y axis.
fn truth() -> ([[f64; 3]; 3], [f64; 3]) {
    let (s, c) = 30f64.to_radians().sin_cos();
    (
        [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        [0.0, 0.0, 10.0],
    )
}

/// Draw the beams as anti-aliased 3-px lines, 0.6 m long, intensity `level` (0..1).
fn draw() -> Vec<f32> {
    let (w, h) = (1920usize, 1080usize);
    let (r, t) = truth();
    let (s, c) = 15f64.to_radians().sin_cos();
    let a = 0.055;
    let lasers = [
        ([-a, -a], [-c, s]),
        ([-a, a], [-c, -s]),
        ([a, a], [c, -s]),
        ([a, -a], [c, s]),
    ];
    let project = |p: [f64; 3]| {
        let x = [
            r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + t[0],
            r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + t[1],
            r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + t[2],
        ];
        [5600.0 * x[0] / x[2] + 960.0, 5600.0 * x[1] / x[2] + 540.0]
    };
    let mut cover = vec![0f32; w * h];
    for (o, d) in lasers {
        let pa = project([o[0], o[1], 0.0]);
        let pb = project([o[0] + 0.6 * d[0], o[1] + 0.6 * d[1], 0.0]);
        let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
        let len = (dx * dx + dy * dy).sqrt();
        let (ux, uy) = (dx / len, dy / len);
        let x0 = (pa[0].min(pb[0]) as usize).saturating_sub(3);
        let x1 = ((pa[0].max(pb[0]) as usize) + 3).min(w - 1);
        let y0 = (pa[1].min(pb[1]) as usize).saturating_sub(3);
        let y1 = ((pa[1].max(pb[1]) as usize) + 3).min(h - 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f64 - pa[0], y as f64 - pa[1]);
                let along = px * ux + py * uy;
                let across = (-px * uy + py * ux).abs();
                let v = (2.0 - across).clamp(0.0, 1.0)
                    * (along + 0.5).clamp(0.0, 1.0)
                    * (len - along + 0.5).clamp(0.0, 1.0);
                cover[y * w + x] = cover[y * w + x].max(v as f32);
            }
        }
    }
    cover
}

fn shoal(args: &[&str]) -> (i32, Vec<serde_json::Value>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .output()
        .unwrap();
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (
        out.status.code().unwrap_or(-1),
        lines,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn dir() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_estimate");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn assert_near_truth(v: &serde_json::Value) {
    assert_eq!(v["ok"], true, "{v}");
    let (r, t) = truth();
    let tr: Vec<f64> = v["translation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let err = ((tr[0] - t[0]).powi(2) + (tr[1] - t[1]).powi(2) + (tr[2] - t[2]).powi(2)).sqrt();
    assert!(err / 10.0 < 0.005, "translation {tr:?}: {v}");
    let rot = v["rotation"].as_array().unwrap();
    for i in 0..3 {
        for j in 0..3 {
            let e = rot[i][j].as_f64().unwrap();
            assert!((e - r[i][j]).abs() < 0.02, "rotation[{i}][{j}] = {e}: {v}");
        }
    }
    assert_eq!(v["wing_lights_px"].as_array().unwrap().len(), 4);
    assert!(v["reprojection_rms_px"].as_f64().unwrap() < 0.5);
    assert!(v["elapsed_ms"].as_f64().unwrap() >= 0.0);
}

/// The drawn coverage `cover` (1920×1080, from [`draw`]) as blue beams for 450 nm (the sensor's blue channel, a little
/// green).
fn blue_frame(cover: &[f32]) -> image::RgbImage {
    let (w, h) = (1920u32, 1080u32);
    image::RgbImage::from_fn(w, h, |x, y| {
        let c = cover[(y * w + x) as usize];
        image::Rgb([0, (c * 30.0) as u8, (c * 255.0) as u8])
    })
}

#[test]
fn estimates_every_encoding_and_reports_each_image() {
    let d = dir();
    let frame = d.join("frame.toml");
    std::fs::write(&frame, FRAME).unwrap();
    let (w, h) = (1920u32, 1080u32);
    let cover = draw();
    let rgb = blue_frame(&cover);
    let paths = [
        "rgb.png",
        "grey.png",
        "rgba.png",
        "deep.png",
        "photo.jpg",
        "empty.png",
    ]
    .map(|n| d.join(n));
    rgb.save(&paths[0]).unwrap();
    image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([(cover[(y * w + x) as usize] * 255.0) as u8])
    })
    .save(&paths[1])
    .unwrap();
    image::RgbaImage::from_fn(w, h, |x, y| {
        let p = rgb.get_pixel(x, y);
        image::Rgba([p[0], p[1], p[2], 128])
    })
    .save(&paths[2])
    .unwrap();
    image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
        let c = cover[(y * w + x) as usize];
        image::Rgb([0, (c * 7000.0) as u16, (c * 65535.0) as u16])
    })
    .save(&paths[3])
    .unwrap();
    rgb.save(&paths[4]).unwrap();
    image::RgbImage::new(w, h).save(&paths[5]).unwrap();
    let mut args = vec!["estimate", "--config", frame.to_str().unwrap()];
    args.extend(paths.iter().map(|p| p.to_str().unwrap()));
    let (code, lines, stderr) = shoal(&args);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(lines.len(), 6);
    for (i, v) in lines.iter().enumerate() {
        assert_eq!(v["image"], paths[i].to_str().unwrap());
    }
    for v in &lines[..5] {
        assert_near_truth(v);
    }
    assert_eq!(lines[5]["ok"], false);
    assert!(!lines[5]["error"].as_str().unwrap().is_empty());
    // Paper mode runs through the same interface.
    let (code, lines, _) = shoal(&[
        "estimate",
        "--config",
        frame.to_str().unwrap(),
        "--mode",
        "paper",
        paths[0].to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    assert_eq!(lines.len(), 1);
}

#[test]
fn unreadable_images_exit_1_and_bad_frames_exit_2() {
    let d = dir();
    let frame = d.join("frame1.toml");
    std::fs::write(&frame, FRAME).unwrap();
    let good = d.join("black.png");
    image::RgbImage::new(1920, 1080).save(&good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let truncated = d.join("truncated.png");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let missing = d.join("missing.png");
    let (code, lines, _) = shoal(&[
        "estimate",
        "--config",
        frame.to_str().unwrap(),
        truncated.to_str().unwrap(),
        missing.to_str().unwrap(),
        good.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert_eq!(lines.len(), 3, "every image is reported");
    assert_eq!(lines[0]["ok"], false);
    assert!(
        lines[0]["error"]
            .as_str()
            .unwrap()
            .contains("truncated.png")
    );
    assert_eq!(lines[1]["ok"], false);
    assert_eq!(lines[2]["ok"], false, "a black frame has no pattern");
    // A frame file with an unknown key and one that does not exist: exit 2, message names it.
    let bad = d.join("bad.toml");
    std::fs::write(
        &bad,
        FRAME.replace("fx = 5600.0", "fx = 5600.0\nfocal = 1.0"),
    )
    .unwrap();
    for f in [bad, d.join("nothing.toml")] {
        let (code, lines, stderr) = shoal(&[
            "estimate",
            "--config",
            f.to_str().unwrap(),
            good.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{stderr}");
        assert!(lines.is_empty());
        assert!(
            stderr.contains(f.file_name().unwrap().to_str().unwrap()),
            "{stderr}"
        );
    }
}

/// `--overlay DIR` writes one PNG per image, the image's size, with the fitted lines, the
/// reprojected pattern and the answer drawn on it (cyan, red and white pixels the input did not
/// have), and the refusal written on a frame without a pattern; the sigma flags are the
/// tolerance: a tight one refuses the same frame, saying so; a bad value exits 2, naming the
/// flag.
#[test]
fn overlay_and_tolerance_flags() {
    let d = dir().join("overlay");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let frame = d.join("frame.toml");
    std::fs::write(&frame, FRAME).unwrap();
    let (w, h) = (1920u32, 1080u32);
    let rgb = blue_frame(&draw());
    let beams = d.join("beams.png");
    rgb.save(&beams).unwrap();
    let empty = d.join("empty.png");
    image::RgbImage::new(w, h).save(&empty).unwrap();
    let out = d.join("out");
    let (code, lines, stderr) = shoal(&[
        "estimate",
        "--config",
        frame.to_str().unwrap(),
        "--overlay",
        out.to_str().unwrap(),
        beams.to_str().unwrap(),
        empty.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert_near_truth(&lines[0]);
    assert_eq!(lines[0]["beams"], 4);
    assert!(
        lines[0].get("partial").is_none(),
        "a full pose: {}",
        lines[0]
    );
    assert_eq!(lines[0]["covariance"].as_array().unwrap().len(), 6);
    assert_eq!(lines[1]["ok"], false);
    let count = |img: &image::RgbImage, c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    let over = image::open(out.join("beams.overlay.png"))
        .unwrap()
        .to_rgb8();
    assert_eq!(over.dimensions(), (w, h));
    assert!(count(&over, [0, 230, 255]) > 500, "fitted lines drawn");
    assert!(
        count(&over, [255, 50, 40]) > 500,
        "reprojected pattern drawn"
    );
    assert!(count(&over, [40, 255, 60]) > 50, "wing lights drawn");
    assert!(count(&over, [255, 255, 255]) > 200, "caption written");
    let refused = image::open(out.join("empty.overlay.png"))
        .unwrap()
        .to_rgb8();
    assert!(count(&refused, [255, 255, 255]) > 200, "refusal written");
    assert_eq!(
        count(&refused, [255, 50, 40]),
        0,
        "no pose, no pattern drawn"
    );

    // A tolerance tighter than the frame allows refuses it and says which.
    let (code, lines, _) = shoal(&[
        "estimate",
        "--config",
        frame.to_str().unwrap(),
        "--max-rotation-sigma-deg",
        "0.0001",
        beams.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    assert_eq!(lines[0]["ok"], false, "{}", lines[0]);
    assert!(
        lines[0]["error"].as_str().unwrap().contains("0.00°"),
        "{}",
        lines[0]
    );
    let (code, lines, _) = shoal(&[
        "estimate",
        "--config",
        frame.to_str().unwrap(),
        "--max-translation-sigma-pct",
        "5",
        "--max-rotation-sigma-deg",
        "10",
        beams.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    assert_near_truth(&lines[0]);
    for bad in ["-1", "nan", "abc"] {
        let (code, lines, stderr) = shoal(&[
            "estimate",
            "--config",
            frame.to_str().unwrap(),
            "--max-rotation-sigma-deg",
            bad,
            beams.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{stderr}");
        assert!(lines.is_empty());
        assert!(stderr.contains("--max-rotation-sigma-deg"), "{stderr}");
    }
}
