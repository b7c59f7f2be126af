//! No panic on any input, and no pose where there is no pattern: seeded random byte strings
//! and truncated files decoded as images, random-noise images, all-white, all-black, 1×1 and
//! odd-sized images, each run through the default estimator with a camera of the image's size.
//! Frames without a pattern must give an error (no pose), never a confident answer.
#![allow(clippy::unwrap_used)]

mod precise_support;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use shoal_math::pattern::PatternGeometry;
use shoal_math::{Camera, Intrinsics};
use shoal_vision::{Mode, Target, estimate};

fn target_for(w: u32, h: u32) -> Target {
    // The paper's camera for 1080p frames, a plausible one otherwise.
    let focal = if (w, h) == (1920, 1080) {
        5600.0
    } else {
        f64::from(w.max(h)).max(1.0) * 1.5
    };
    Target::new(
        Camera::pinhole(Intrinsics::centred(w, h, focal)).unwrap(),
        PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap(),
        450.0,
    )
}

/// Decode arbitrary bytes; when they decode, estimate. Returns whether a pose came back.
fn decode_and_estimate(bytes: &[u8]) -> Option<bool> {
    let img = image::load_from_memory(bytes).ok()?.to_rgb8();
    let (w, h) = img.dimensions();
    if w == 0 || h == 0 || u64::from(w) * u64::from(h) > 4_000_000 {
        return None;
    }
    Some(estimate(&img, &target_for(w, h), Mode::Default).is_ok())
}

fn png_bytes(img: &image::RgbImage) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

#[test]
fn random_bytes_and_truncated_files_do_not_panic() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    // A real frame, then every truncation of its PNG and JPEG encodings at 40 points.
    let cam = precise_support::paper_camera();
    let lights =
        precise_support::paper_lights(30.0, precise_support::paper_pose(10.0, 30.0), 450.0);
    let frame = precise_support::paper_style(&cam, &lights, 0.6);
    let png = png_bytes(&frame);
    let mut jpg = std::io::Cursor::new(Vec::new());
    frame.write_to(&mut jpg, image::ImageFormat::Jpeg).unwrap();
    let jpg = jpg.into_inner();
    assert_eq!(
        decode_and_estimate(&png),
        Some(true),
        "the intact frame gives a pose"
    );
    for bytes in [&png, &jpg] {
        for k in 1..40 {
            let cut = bytes.len() * k / 40;
            let _ = decode_and_estimate(&bytes[..cut]);
        }
    }
    // Random byte strings, some starting with a PNG or JPEG signature.
    for i in 0..300 {
        let n = rng.random_range(0..2000usize);
        let mut b: Vec<u8> = (0..n).map(|_| rng.random::<u8>()).collect();
        let magic: &[u8] = match i % 3 {
            0 => &[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a],
            1 => &[0xff, 0xd8, 0xff, 0xe0],
            _ => &[],
        };
        b.splice(0..0, magic.iter().copied());
        let _ = decode_and_estimate(&b);
    }
    // Random mutations of the valid PNG's body (the checksum usually catches them, the decoder
    // must still not panic).
    for _ in 0..60 {
        let mut b = png.clone();
        for _ in 0..8 {
            let at = rng.random_range(8..b.len());
            b[at] = rng.random::<u8>();
        }
        let _ = decode_and_estimate(&b);
    }
}

#[test]
fn images_without_a_pattern_give_no_pose() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
    let mut images = vec![
        image::RgbImage::from_pixel(1920, 1080, image::Rgb([255, 255, 255])),
        image::RgbImage::from_pixel(1920, 1080, image::Rgb([0, 0, 0])),
        image::RgbImage::from_pixel(1, 1, image::Rgb([10, 200, 30])),
        image::RgbImage::from_pixel(17, 9, image::Rgb([0, 0, 255])),
        image::RgbImage::from_pixel(1, 1080, image::Rgb([0, 0, 255])),
        image::RgbImage::from_pixel(1921, 3, image::Rgb([0, 0, 255])),
    ];
    for (w, h) in [(1920u32, 1080u32), (641, 479), (33, 1001), (1280, 720)] {
        let mut img = image::RgbImage::new(w, h);
        for p in img.pixels_mut() {
            *p = image::Rgb([rng.random::<u8>(), rng.random::<u8>(), rng.random::<u8>()]);
        }
        images.push(img);
        // Gaussian-ish noise around a mid level, grey.
        let mut img = image::RgbImage::new(w, h);
        for p in img.pixels_mut() {
            let v = (0..4).map(|_| f64::from(rng.random::<u8>())).sum::<f64>() / 4.0;
            let v = v as u8;
            *p = image::Rgb([v, v, v]);
        }
        images.push(img);
    }
    for img in &images {
        let (w, h) = img.dimensions();
        let r = estimate(img, &target_for(w, h), Mode::Default);
        assert!(
            r.is_err(),
            "{w}×{h}: a pose from an image with no pattern: {r:?}"
        );
    }
    // A camera that does not match the image is refused, not run.
    let r = estimate(&images[0], &target_for(640, 480), Mode::Default);
    assert!(matches!(
        r,
        Err(shoal_vision::EstimateError::SizeMismatch { .. })
    ));
}

#[test]
#[ignore = "diagnostics only"]
fn debug_file() {
    let path = std::env::var("SHOAL_FILE").unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    let (w, h) = img.dimensions();
    let target = target_for(w, h);
    for ratio in [1.0f32, 1.5, 2.0] {
        let p = shoal_vision::precise::PreciseParams {
            max_off_ratio: ratio,
            ..Default::default()
        };
        let m = shoal_vision::precise::colour::Matched::new(
            target.spectral.grey_weights(450.0),
            true,
            ratio,
        );
        let co = shoal_vision::precise::coarse::detect(&img, &m, &p.coarse);
        eprintln!("ratio {ratio}: coarse {}", co.lines.len());
        match shoal_vision::precise::detect(&img, &target, &p) {
            Ok(d) => {
                for l in &d.lines {
                    eprintln!(
                        "  line sec {} snr {:.1} a {:?} b {:?}",
                        l.sections,
                        l.peak_snr,
                        l.a.as_slice(),
                        l.b.as_slice()
                    );
                }
            }
            Err(e) => eprintln!("  {e}"),
        }
    }
}
