//! Paper mode on images that hold no pattern or are odd.
//!
//! Invariant checked: whatever the image, paper mode returns (never panics), and on frames with
//! no pattern at all it returns an error that says why, never a pose.
#![allow(clippy::unwrap_used)]

use image::{Rgb, RgbImage};
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use shoal_math::pattern::PatternGeometry;
use shoal_math::{Camera, Intrinsics};
use shoal_vision::{EstimateError, Mode, Target, estimate};

fn target(w: u32, h: u32) -> Target {
    Target::new(
        Camera::pinhole(Intrinsics::centred(w, h, 800.0)).unwrap(),
        PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap(),
        450.0,
    )
}

#[test]
fn no_pattern_no_pose() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    for (w, h) in [(1, 1), (2, 3), (17, 9), (64, 48), (320, 240)] {
        let t = target(w, h);
        let black = RgbImage::new(w, h);
        let white = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
        let mut noise = RgbImage::new(w, h);
        for p in noise.pixels_mut() {
            *p = Rgb([rng.random(), rng.random(), rng.random()]);
        }
        for img in [&black, &white, &noise] {
            let r = estimate(img, &t, Mode::Paper);
            let err = r.expect_err("no pattern in view");
            assert!(!err.to_string().is_empty());
        }
    }
    // Wrong size for the camera.
    let r = estimate(&RgbImage::new(10, 10), &target(20, 20), Mode::Paper);
    assert!(matches!(r, Err(EstimateError::SizeMismatch { .. })));
}

/// A full-HD frame of pure noise is refused quickly by the busy-edge guard instead of running
/// 64 Hough transforms over hundreds of thousands of pixels.
#[test]
fn busy_frame_refused() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let mut noise = RgbImage::new(1920, 1080);
    for p in noise.pixels_mut() {
        *p = Rgb([rng.random(), rng.random(), rng.random()]);
    }
    let r = estimate(&noise, &target(1920, 1080), Mode::Paper);
    let Err(EstimateError::NoBeams { detail }) = r else {
        panic!("{r:?}");
    };
    assert!(detail.contains("too busy"), "{detail}");
}
