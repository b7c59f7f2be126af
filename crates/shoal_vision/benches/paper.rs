//! Paper mode on one 1080p paper-style frame (the paper's setup: θ = 30°, R = 10 m, β = 0):
//! the whole pipeline, and its stages, on one thread.
//! Run: `cargo bench -p shoal_vision --bench paper`.
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Translation3, UnitQuaternion};
use shoal_math::pattern::PatternGeometry;
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_optics::paper_style::{PaperStyle, draw};
use shoal_vision::paper::{edges, grey, hough, thinning};
use shoal_vision::{Mode, Target, estimate};

fn bench(c: &mut Criterion) {
    let cam = Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap();
    let pattern = PatternGeometry::paper(0.110, 30f64.to_radians()).unwrap();
    let truth = Pose::from_parts(
        Translation3::new(0.0, 0.0, 10.0),
        UnitQuaternion::identity(),
    );
    let img = draw(&cam, &pattern, &truth, &PaperStyle::default()).unwrap();
    let target = Target::new(cam, pattern, 450.0);
    let mut g = c.benchmark_group("paper_mode_1080p");
    g.sample_size(10);
    g.bench_function("estimate", |b| {
        b.iter(|| estimate(&img, &target, Mode::Paper).unwrap());
    });
    let gray = grey::to_grey(&img, grey::grey_weights(&target));
    g.bench_function("grey", |b| {
        b.iter(|| grey::to_grey(&img, grey::grey_weights(&target)));
    });
    g.bench_function("sobel", |b| b.iter(|| edges::sobel_magnitude(&gray)));
    let sob = edges::sobel_magnitude(&gray);
    g.bench_function("otsu", |b| b.iter(|| edges::otsu_binarise(&sob)));
    let (bin, _) = edges::otsu_binarise(&sob);
    g.bench_function("close", |b| b.iter(|| edges::close(&bin, 1)));
    let closed = edges::close(&bin, 1);
    g.bench_function("thinning", |b| b.iter(|| thinning::zhang_suen(&closed)));
    let skel = thinning::zhang_suen(&closed);
    let sets = shoal_vision::paper::PaperParams::default().hough_sets();
    g.bench_function("hough_64_runs", |b| {
        let mut h = hough::Hough::new();
        b.iter(|| h.run_many(skel.as_raw(), 1920, 1080, &sets).len());
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
