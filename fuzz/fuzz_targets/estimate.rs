//! Fuzz target: arbitrary bytes decoded as an image (PNG or JPEG), then the default-mode
//! estimator with a camera of the image's size. Any panic is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;
use shoal_math::pattern::PatternGeometry;
use shoal_math::{Camera, Intrinsics};
use shoal_vision::{Mode, Target, estimate};

fuzz_target!(|data: &[u8]| {
    let Ok(img) = image::load_from_memory(data) else {
        return;
    };
    let img = img.to_rgb8();
    let (w, h) = img.dimensions();
    if w == 0 || h == 0 || u64::from(w) * u64::from(h) > 4_000_000 {
        return;
    }
    let focal = f64::from(w.max(h)) * 1.5;
    let (Ok(camera), Ok(pattern)) = (
        Camera::pinhole(Intrinsics::centred(w, h, focal)),
        PatternGeometry::paper(0.11, 30f64.to_radians()),
    ) else {
        return;
    };
    let target = Target::new(camera, pattern, 450.0);
    let _ = estimate(&img, &target, Mode::Default);
});
